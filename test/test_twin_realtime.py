"""The live loop's hot path: the compiled per-step screen, the kept command, the tick thread and the recorder.

No timing is asserted here (never): these check that the fast paths give the same answers as the
plain ones (twin/fastcheck.py, TwinCore.command, twin/realtime.py).
"""

from __future__ import annotations

import math
import threading
from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest

from athena_ros import bag as bags
from athena_ros.errors import BagError
from athena_ros.model import si
from athena_ros.model.engine import Engine, SurfaceCommand
from athena_ros.scenario import load_scenario
from athena_ros.twin import cdr, fastcheck, topics
from athena_ros.twin.core import NS, InputKind, TwinCore, TwinSettings
from athena_ros.twin.realtime import BagRecorder, TickLoop

SCENARIOS = Path(__file__).parent / "data" / "bags" / "scenarios"
DEMO_WELL = Path(__file__).parents[1] / "config" / "bags" / "demo_wireline_jarring.yaml"
T0 = 1_704_067_200 * NS
MS = NS // 1000
PICKUP = 300 * si.FOOT / si.MINUTE  # m/s (test_replay.py's alarm cases)


def _screen(tension: list[float], torque: list[float], *, hookload: float = 1.0, inverse: float = 1e-3,
            factor: float = 3.0, makeup: tuple[tuple[int, int, float], ...] = (), cablehead: int = -1,
            swl: float = math.nan) -> tuple[int, float]:
    t = np.asarray(tension, dtype=float)
    return fastcheck.screen(t, np.asarray(torque, dtype=float), hookload, np.full(t.size, inverse), factor,
                            np.array([m[0] for m in makeup], dtype=np.int64),
                            np.array([m[1] for m in makeup], dtype=np.int64),
                            np.array([m[2] for m in makeup], dtype=float), cablehead, swl)


def test_screen_of_a_clean_state_is_zero_with_numpys_load_ratio() -> None:
    rng = np.random.default_rng(3)
    tension = rng.normal(scale=1e3, size=1000)
    inverse = rng.uniform(1e-6, 1e-4, size=1000)
    bits, ratio = fastcheck.screen(tension, rng.normal(size=1000), 5.0, inverse, 3.0, np.zeros(0, np.int64),
                                   np.zeros(0, np.int64), np.zeros(0), -1, math.nan)
    assert bits == 0
    assert ratio == float(np.max(np.abs(tension) * inverse))  # the same products, the same maximum


@pytest.mark.parametrize(("tension", "torque", "hookload"), [
    ([1.0, math.nan, 2.0], [0.0, 0.0, 0.0], 1.0),
    ([1.0, 2.0, 3.0], [0.0, math.inf, 0.0], 1.0),
    ([1.0, 2.0, 3.0], [0.0, 1e301, 0.0], 1.0),  # finite, but Σ torque is left to the full check
    ([1.0, 2.0, 3.0], [0.0, 0.0, 0.0], math.nan),
    ([1.0, 3001.0, 3.0], [0.0, 0.0, 0.0], 1.0),  # 3001 N × 1e-3 /N = 3.001 > 3
])
def test_screen_flags_what_the_plausibility_check_would_look_at(tension: list[float], torque: list[float],
                                                                hookload: float) -> None:
    bits, _ = _screen(tension, torque, hookload=hookload)
    assert bits & fastcheck.IMPLAUSIBLE


def test_screen_at_exactly_the_breaking_load_multiple_is_plausible() -> None:
    assert _screen([1.0, 3000.0], [0.0, 0.0])[0] == 0


def test_screen_make_up_torque_only_inside_the_sections_elements() -> None:
    torque = [0.0, 0.0, 1500.0, 0.0]
    assert _screen([0.0] * 4, torque, makeup=((0, 2, 1000.0),))[0] == 0  # element 2 is not the section's
    assert _screen([0.0] * 4, torque, makeup=((0, 3, 1000.0),))[0] == fastcheck.MAKEUP
    assert _screen([0.0] * 4, [0.0, -1500.0, 0.0, 0.0], makeup=((0, 2, 1000.0),))[0] == fastcheck.MAKEUP
    assert _screen([0.0] * 4, torque, makeup=((0, 3, 1500.0),))[0] == 0  # at the limit is not beyond it


def test_screen_cablehead_compression_and_safe_working_load() -> None:
    tension = [500.0, 200.0, -1.0, 300.0]
    assert _screen(tension, [0.0] * 4, cablehead=3)[0] == fastcheck.CABLE_COMPRESSION  # element 2, above node 3
    assert _screen(tension, [0.0] * 4, cablehead=2)[0] == 0
    assert _screen(tension, [0.0] * 4, cablehead=-1)[0] == 0
    assert _screen(tension, [0.0] * 4, swl=499.0)[0] == fastcheck.SAFE_WORKING_LOAD
    assert _screen(tension, [0.0] * 4, swl=500.0)[0] == 0


def _run(core: TwinCore, kind: InputKind, value: float, seconds: float, *, full: bool) -> tuple[list, list]:
    """Feed ``value`` every 20 ms for ``seconds`` (as a replay); with ``full`` every step runs the numpy checks."""
    if full:
        core._screen = lambda *args, **kwargs: False  # type: ignore[method-assign]
    alarms, samples = [], []
    for k in range(round(seconds / 0.02)):
        stamp = T0 + k * 20 * MS
        core.advance_to(stamp, skip=False)
        core.receive(kind, value, stamp)
        alarms += core.pop_alarms()
        samples += [(s.stamp_ns, s.hookload, s.downhole_tension, s.jar_state) for s in core.pop_samples()]
    return alarms, samples + [("load_ratio", core.load_ratio, core.steps, core.reinitialisations)]


def _cases() -> list[tuple[str, object]]:
    pickup = load_scenario(SCENARIOS / "cable_pickup.yaml", live=True)
    topdrive = load_scenario(SCENARIOS / "topdrive_bit_stick.yaml", live=True)
    pipe = replace(topdrive.string[0], makeup_torque=1000.0)
    return [
        ("safe working load", (pickup, {"safe_working_load": 21_000.0}, InputKind.WINCH_VELOCITY, -PICKUP, 2.6)),
        ("make-up torque", (replace(topdrive, string=(pipe,)), {}, InputKind.TOP_DRIVE_SPEED,
                            100 * 2 * math.pi / si.MINUTE, 0.4)),
        ("cable compression", (load_scenario(DEMO_WELL, live=True), {}, InputKind.WINCH_VELOCITY, 3.0, 1.2)),
        ("implausible", (pickup, {}, InputKind.WINCH_VELOCITY, -PICKUP, 0.5)),
    ]


class _TorqueGoesInfinite(Engine):
    """The real engine whose element torque turns infinite after its 200th step (once per test run)."""

    poisoned = 0

    def step(self, dt: float, command: SurfaceCommand) -> None:
        super().step(dt, command)
        if _TorqueGoesInfinite.poisoned == 0 and self.time >= 0.1995:
            _TorqueGoesInfinite.poisoned += 1
            torque = self.state.torque.copy()
            torque[2] = math.inf
            self.state = replace(self.state, torque=torque)


@pytest.mark.parametrize(("name", "case"), _cases(), ids=[c[0] for c in _cases()])
def test_the_screen_misses_no_alarm_and_changes_no_output(name: str, case: tuple) -> None:
    """Each alarm case run with the compiled screen and with the full numpy checks at every step:
    the same alarm lines (codes, texts, stamps), the same samples, the same load ratio."""
    scenario, settings, kind, value, seconds = case
    runs = []
    for full in (False, True):
        _TorqueGoesInfinite.poisoned = 0
        factory = _TorqueGoesInfinite if name == "implausible" else Engine
        core = TwinCore(scenario, TwinSettings(dt=1e-3, max_lag=60.0, **settings), engine_factory=factory)
        core.start(T0)
        runs.append(_run(core, kind, value, seconds, full=full))
    (alarms, samples), (alarms_full, samples_full) = runs
    codes = {a.code for a in alarms if a.raised}
    assert codes >= {{"safe working load": "SAFE WORKING LOAD", "make-up torque": "MAKE-UP TORQUE pipe",
                      "cable compression": "CABLE COMPRESSION", "implausible": "MODEL IMPLAUSIBLE"}[name]}
    assert alarms == alarms_full
    assert samples == samples_full


def test_the_kept_command_is_the_fresh_one_on_both_sides_of_the_stale_edge() -> None:
    """A velocity received at 0.1 s goes stale at 0.1 s + input_timeout: the kept command must follow."""
    core = TwinCore(load_scenario(SCENARIOS / "cable_pickup.yaml", live=True),
                    TwinSettings(dt=1e-3, max_lag=60.0, input_timeout=0.2))
    core.start(T0)
    core.receive(InputKind.WINCH_VELOCITY, -1.0, T0 + 100 * MS)
    core.advance_to(T0 + 150 * MS)
    edge = T0 + 300 * MS
    for at in (T0 + 150 * MS, edge - 1, edge, edge + 1, edge + 50 * MS, edge, T0 + 160 * MS):
        kept = core.command(at)
        core._command = None
        assert kept == core.command(at), at
    assert core.command(edge).velocity == -1.0
    assert core.command(edge + 1).velocity == 0.0
    core.receive(InputKind.WINCH_VELOCITY, -2.0, T0 + 400 * MS)
    core.advance_to(T0 + 420 * MS)
    assert core.command(T0 + 420 * MS).velocity == -2.0


# --------------------------------------------------------------------------- threads


def test_the_tick_loop_ticks_under_the_lock_and_stops() -> None:
    lock = threading.RLock()
    ticks: list[bool] = []
    enough = threading.Event()

    def tick() -> None:
        ticks.append(lock._is_owned())  # type: ignore[attr-defined]
        if len(ticks) >= 5:
            enough.set()

    loop = TickLoop(tick, lambda: 0.001, lock)
    loop.start()
    assert enough.wait(30.0)
    loop.stop()
    assert not loop.running
    assert all(ticks) and loop.error is None


def test_a_failing_tick_stops_the_loop_and_is_kept() -> None:
    def tick() -> None:
        raise BagError("disk full")

    loop = TickLoop(tick, lambda: 0.0, threading.RLock())
    loop.start()
    loop._thread.join(30.0)
    assert isinstance(loop.error, BagError) and not loop.running


def test_the_recorder_writes_every_message_in_order_and_closes_the_bag(tmp_path: Path) -> None:
    writer = bags.BagWriter(tmp_path / "bag")
    writer.open()
    writer.add_topic(topics.HOOKLOAD_PREDICTED.name, topics.HOOKLOAD_PREDICTED.msgtype, topics.HOOKLOAD_PREDICTED.qos)
    recorder = BagRecorder(writer, period=0.001)
    values = [float(k) for k in range(500)]

    def feed(part: list[float], offset: int) -> None:
        for k, v in enumerate(part):
            recorder.write_raw(topics.HOOKLOAD_PREDICTED.name, T0 + (offset + k) * MS, cdr.float64(v))

    other = threading.Thread(target=feed, args=(values[250:], 250))
    feed(values[:250], 0)
    other.start()
    other.join()
    recorder.close()
    recorder.close()  # idempotent
    assert not writer.is_open
    messages = bags.read_bag(tmp_path / "bag")
    assert [m.value.data for m in messages] == values
    assert [m.timestamp_ns for m in messages] == [T0 + k * MS for k in range(500)]


def test_a_recorder_error_is_raised_by_check(tmp_path: Path) -> None:
    writer = bags.BagWriter(tmp_path / "bag")
    writer.open()
    recorder = BagRecorder(writer, period=0.001)
    recorder.write_raw("/not/added", T0, b"\x00\x01\x00\x00")
    recorder._thread.join(30.0)
    with pytest.raises(BagError, match="was not added"):
        recorder.check()
    recorder.close()
    assert not writer.is_open


def test_a_refused_tick_priority_warns_and_keeps_normal_scheduling() -> None:
    """Priority 200 is outside SCHED_FIFO's 1-99 (refused by the kernel whatever the capabilities)."""
    warnings: list[str] = []
    ticked = threading.Event()
    loop = TickLoop(ticked.set, lambda: 0.001, threading.RLock(), priority=200, warn=warnings.append)
    loop.start()
    assert ticked.wait(30.0)
    loop.stop()
    assert loop.applied_priority == 0
    assert len(warnings) == 1 and warnings[0].startswith("tick_priority 200: the tick thread keeps normal scheduling")


def test_tick_priority_0_asks_for_nothing() -> None:
    warnings: list[str] = []
    ticked = threading.Event()
    loop = TickLoop(ticked.set, lambda: 0.001, threading.RLock(), warn=warnings.append)
    loop.start()
    assert ticked.wait(30.0)
    loop.stop()
    assert loop.applied_priority == 0 and warnings == []
