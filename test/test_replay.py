"""The twin core (no ROS) and the offline replay: timing, input rules, alarms, replay = simulate."""

from __future__ import annotations

import json
import math
import shutil
from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest

from athena_ros import bag as bags
from athena_ros.cli import main as athena
from athena_ros.errors import ConvergenceError, InputError
from athena_ros.model import si
from athena_ros.model.config import Scenario
from athena_ros.model.engine import Engine, SurfaceCommand
from athena_ros.replay import replay_bag
from athena_ros.scenario import load_scenario
from athena_ros.simulate import simulate
from athena_ros.twin.core import ERROR, NS, OK, WARN, InputKind, TwinCore, TwinSettings
from athena_ros.twin.messages import write_simulation_bag

DATA = Path(__file__).parent / "data" / "bags"
SCENARIOS = DATA / "scenarios"
DEMO_WELL = Path(__file__).parents[1] / "config" / "bags" / "demo_wireline_jarring.yaml"
T0 = 1_704_067_200 * NS
MS = NS // 1000

#: 0.464 in cable of model.md §1/§7: w = 0.321 lbf/ft, stretch 0.770 ft/kft/klb.
CABLE_WEIGHT = 0.321 * si.POUND_FORCE / si.FOOT  # N/m
CABLE_EA = 1.0 / (0.770 * si.FOOT / (1000 * si.FOOT) / (1000 * si.POUND_FORCE))  # N
PICKUP = 300 * si.FOOT / si.MINUTE  # m/s


def live(path: Path) -> Scenario:
    return load_scenario(path, live=True)


def core_for(path: Path, **settings: object) -> TwinCore:
    """A started core; max_lag 60 s unless given, so that tests may jump the clock without overruns."""
    settings.setdefault("max_lag", 60.0)
    core = TwinCore(live(path), TwinSettings(dt=1e-3, **settings))  # type: ignore[arg-type]
    core.start(T0)
    return core


def feed(core: TwinCore, kind: InputKind, value: float, until_s: float, every_s: float = 0.1) -> None:
    """Receive ``value`` every ``every_s`` s and advance, up to ``until_s`` after T0 (as a replay does)."""
    k = 0
    while k * every_s <= until_s + 1e-12:
        stamp = T0 + round(k * every_s * NS)
        core.advance_to(stamp, skip=False)
        core.receive(kind, value, stamp)
        k += 1
    core.advance_to(T0 + round(until_s * NS), skip=False)


# --------------------------------------------------------------------------- timing


def test_advance_to_takes_whole_steps_up_to_the_clock() -> None:
    """Model time k·dt may not pass the clock: 1.0005 s of clock is 1000 steps of 1 ms, lag 0.5 ms."""
    core = core_for(SCENARIOS / "cable_pickup.yaml")
    report = core.advance_to(T0 + 1_000_500_000, skip=False)
    assert (report.steps, core.steps, report.lag_ns) == (1000, 1000, 500_000)
    assert core.advance_to(T0 + 1_000_999_999).steps == 0
    assert core.advance_to(T0 + 1_001_000_000).steps == 1
    assert core.model_stamp_ns == T0 + 1_001_000_000
    assert core.engine.time == pytest.approx(1.001, abs=1e-9)


def test_gaps_and_bursts_never_drift_beyond_max_lag() -> None:
    """Clock ticks of 4 ms with gaps of 0.15–1.5 s and bursts of 50 inputs at one instant:
    after every advance the model trails the clock by less than one step, no tick starts more than
    max_lag behind without an overrun, and model time + skipped time = clock time exactly."""
    core = core_for(SCENARIOS / "cable_pickup.yaml", max_lag=0.2)
    rng = np.random.default_rng(7)
    clock = T0
    expected_overruns = 0
    for tick in range(400):
        if tick % 40 == 39:
            gap = int(rng.uniform(0.15, 1.5) * NS)
            expected_overruns += gap - core.lag_ns(clock) > 200 * MS
            clock += gap
        else:
            clock += 4 * MS + int(rng.integers(0, MS))
        if tick % 25 == 0:
            for _ in range(50):
                core.receive(InputKind.WINCH_VELOCITY, -0.5, clock)
        before = core.lag_ns(clock)
        report = core.advance_to(clock)
        assert 0 <= report.lag_ns < MS
        assert report.skipped_ns == 0 or before > 200 * MS
        assert core.steps * MS + core.skipped_ns + report.lag_ns == clock - T0
    assert core.overruns == expected_overruns >= 5
    assert any("OVERRUN" in a.code for a in core.pop_alarms())


def test_replay_mode_never_skips() -> None:
    core = core_for(SCENARIOS / "cable_pickup.yaml", max_lag=0.01)
    core.advance_to(T0 + 2 * NS, skip=False)
    assert (core.steps, core.overruns, core.skipped_ns) == (2000, 0, 0)


# --------------------------------------------------------------------------- inputs


@pytest.mark.parametrize(
    ("kind", "bad", "why"),
    [
        (InputKind.WINCH_VELOCITY, math.nan, "not finite"),
        (InputKind.WINCH_VELOCITY, math.inf, "not finite"),
        (InputKind.WINCH_VELOCITY, -math.inf, "not finite"),
        (InputKind.WINCH_VELOCITY, 31.0, "beyond"),
        (InputKind.WINCH_POSITION, 2.5e4, "beyond"),
        (InputKind.TOP_DRIVE_SPEED, -150.0, "beyond"),
        (InputKind.HOOKLOAD, 2.0e7, "beyond"),
        (InputKind.TORQUE, math.nan, "not finite"),
    ],
)
def test_bad_input_values_are_rejected_counted_and_never_fed(kind: InputKind, bad: float, why: str) -> None:
    core = core_for(SCENARIOS / "cable_pickup.yaml")
    core.receive(kind, 1.0, T0)
    core.advance_to(T0 + 10 * MS)
    rejection = core.receive(kind, bad, T0 + 10 * MS)
    assert rejection is not None and why in rejection.reason
    core.advance_to(T0 + 20 * MS)
    assert core.input_value(kind) == 1.0
    level, _, received, rejected = core.input_status(kind, T0 + 20 * MS)
    assert (received, rejected) == (1, 1)
    status = next(e for e in core.diagnostics(T0 + 20 * MS) if e.name == f"athena_twin: input {kind.value}")
    assert status.level == WARN and status.values["rejected"] == "1" and why in status.message
    lines = [a.line for a in core.pop_alarms()]
    assert any(line.startswith(f"ALARM INPUT REJECTED {kind.value}") for line in lines)


def test_rejection_alarm_clears_after_the_hold_time() -> None:
    core = core_for(SCENARIOS / "cable_pickup.yaml", alarm_clear_hold=0.5)
    core.receive(InputKind.WINCH_VELOCITY, math.nan, T0)
    core.advance_to(T0 + 400 * MS)
    assert [a.raised for a in core.pop_alarms()] == [True]
    core.advance_to(T0 + 600 * MS)
    cleared = core.pop_alarms()
    assert [(a.raised, a.code) for a in cleared] == [(False, "INPUT REJECTED surface/winch/velocity")]


def test_stale_winch_velocity_holds_the_surface_then_escalates() -> None:
    """-1 m/s received once at t = 0 (input_timeout 1 s): the surface moves 1 m, then is held;
    WARN after 1 s, ERROR after 5 s, cleared by the next message."""
    core = core_for(SCENARIOS / "cable_pickup.yaml", input_timeout=1.0)
    core.receive(InputKind.WINCH_VELOCITY, -1.0, T0)
    core.advance_to(T0 + 900 * MS)
    assert core.command(T0 + 900 * MS).velocity == -1.0
    assert core.engine.surface_travel == pytest.approx(-0.9, abs=1e-9)  # what the surface has moved (pulled out)
    core.advance_to(T0 + 3 * NS)
    assert core.command(T0 + 3 * NS).velocity == 0.0
    assert core.engine.surface_travel == pytest.approx(-1.001, abs=1e-9)
    assert core.input_status(InputKind.WINCH_VELOCITY, T0 + 3 * NS)[0] == WARN
    warn = [a for a in core.pop_alarms() if a.code == "STALE INPUT surface/winch/velocity"]
    assert len(warn) == 1 and warn[0].text.startswith("WARN") and "surface held" in warn[0].text
    core.advance_to(T0 + 5_500 * MS)
    assert core.input_status(InputKind.WINCH_VELOCITY, T0 + 5_500 * MS)[0] == ERROR
    error = [a for a in core.pop_alarms() if a.code == "STALE INPUT surface/winch/velocity"]
    assert len(error) == 1 and error[0].text.startswith("ERROR")
    core.receive(InputKind.WINCH_VELOCITY, -0.5, T0 + 5_500 * MS)
    core.advance_to(T0 + 5_600 * MS)
    assert core.command(T0 + 5_600 * MS).velocity == -0.5
    assert core.input_status(InputKind.WINCH_VELOCITY, T0 + 5_600 * MS)[0] == OK
    assert [(a.raised, a.code) for a in core.pop_alarms()] == [(False, "STALE INPUT surface/winch/velocity")]


def test_stale_top_drive_speed_is_held_at_its_last_value() -> None:
    core = core_for(SCENARIOS / "topdrive_bit_stick.yaml", input_timeout=0.2)
    core.receive(InputKind.TOP_DRIVE_SPEED, 5.0, T0)
    core.advance_to(T0 + 1_100 * MS)
    assert core.command(T0 + 1_100 * MS).rotary_speed == 5.0
    assert core.input_status(InputKind.TOP_DRIVE_SPEED, T0 + 1_100 * MS)[0] == ERROR
    assert core.snapshot.probe("surface").rotary_speed == pytest.approx(5.0, rel=1e-6)


def test_depth_counter_switch_does_not_jump_the_surface() -> None:
    """Velocity for 0.5 s, then a depth counter reading 1000 m: the surface continues from where it was
    (the surface's travel, ``Engine.surface_travel``: the surface node itself carries the hold's stretch)."""
    core = core_for(SCENARIOS / "cable_pickup.yaml")
    feed(core, InputKind.WINCH_VELOCITY, -1.0, 0.5)
    before = core.engine.surface_travel
    assert before == pytest.approx(-0.5, abs=1e-9)
    core.receive(InputKind.WINCH_POSITION, 1000.0, T0 + 500 * MS)
    core.advance_to(T0 + 600 * MS)
    assert core.engine.surface_travel == pytest.approx(before, abs=1e-9)
    core.receive(InputKind.WINCH_POSITION, 999.9, T0 + 600 * MS)
    core.advance_to(T0 + 700 * MS)
    assert core.engine.surface_travel == pytest.approx(before - 0.1, abs=1e-9)


# --------------------------------------------------------------------------- alarms


def test_safe_working_load_alarm_when_the_reflection_reaches_the_surface() -> None:
    """Pickup against the stuck tool: hook load 18.8 kN until the reflection returns at 2 s, then
    ≈ 23.9 kN (model.md §7 case 1); with a 21 kN safe working load the alarm comes at ≈ 2 s, once."""
    core = core_for(SCENARIOS / "cable_pickup.yaml", safe_working_load=21_000.0)
    feed(core, InputKind.WINCH_VELOCITY, -PICKUP, 2.3)
    alarms = [a for a in core.pop_alarms() if a.raised]
    assert [a.code for a in alarms] == ["SAFE WORKING LOAD"]
    assert 1.9 <= (alarms[0].stamp_ns - T0) / NS <= 2.1
    assert "exceeds the safe working load 21000 N" in alarms[0].text


def test_makeup_torque_alarm_names_the_section() -> None:
    """Top drive to 100 RPM against a stuck bit: surface torque ≈ 1130 N·m at once (model.md §7 case 2),
    above a make-up torque of 1000 N·m."""
    scenario = live(SCENARIOS / "topdrive_bit_stick.yaml")
    pipe = replace(scenario.string[0], makeup_torque=1000.0)
    core = TwinCore(replace(scenario, string=(pipe,)), TwinSettings(dt=1e-3))
    core.start(T0)
    feed(core, InputKind.TOP_DRIVE_SPEED, 100 * 2 * math.pi / si.MINUTE, 0.3)
    alarms = [a for a in core.pop_alarms() if a.raised]
    assert [a.code for a in alarms] == ["MAKE-UP TORQUE pipe"]
    assert (alarms[0].stamp_ns - T0) / NS < 0.05
    assert "make-up torque 1000 N·m of section pipe" in alarms[0].text


def test_cable_compression_alarm_when_slacking_off_fast() -> None:
    """Slack off at 3 m/s on the demo well: the compression wave, (w/g)·V·C ≈ 5.0 kN, exceeds the
    4.2 kN the toolstring hangs on the cablehead when it arrives (≈ 0.7 s for 2438 m at 3478 m/s)."""
    core = core_for(DEMO_WELL)
    hanging = core.snapshot.tension[core.downhole_node]
    wave = math.sqrt(CABLE_WEIGHT / si.STANDARD_GRAVITY * CABLE_EA) * 3.0
    assert wave > hanging
    feed(core, InputKind.WINCH_VELOCITY, 3.0, 1.0)
    alarms = [a for a in core.pop_alarms() if a.raised]
    # the demo string hangs 354 ft above TD (beyond td_alarm_distance 30 m), its landing depth 176 ft below
    # the tool: 3 m of running in raises the compression alone
    assert [a.code for a in alarms] == ["CABLE COMPRESSION"]
    travel = 2438.4 / math.sqrt(CABLE_EA / (CABLE_WEIGHT / si.STANDARD_GRAVITY))
    assert travel - 0.05 <= (alarms[0].stamp_ns - T0) / NS <= travel + 0.1


SLANT_STICK_SLIP = Path(__file__).parents[1] / "config" / "scenarios" / "wireline_yoyo_slant_stick_slip.yaml"


def test_solver_non_convergence_alarm() -> None:
    """A step that hits the iteration cap counts and alarms.  The cap must bind for real: a frictionless
    string converges in one solve (with the modes fixed a second would repeat it exactly, so the engine
    stops there), so this is a slant well with wall friction (N depends on T) held stuck at rest."""
    scenario = live(SLANT_STICK_SLIP)
    scenario = replace(scenario, solver=replace(scenario.solver, max_iterations=1))
    core = TwinCore(scenario, TwinSettings(dt=1e-3))
    core.start(T0)
    core.receive(InputKind.WINCH_VELOCITY, -3.0, T0)
    core.advance_to(T0 + 50 * MS, skip=False)
    assert core.nonconverged_steps == 50
    assert [a.code for a in core.pop_alarms() if a.raised] == ["SOLVER"]
    solver = next(e for e in core.diagnostics(T0 + 50 * MS) if e.name == "athena_twin: solver")
    assert solver.level == WARN and solver.values["nonconverged_steps"] == "50"


class _DivergesOnce(Engine):
    """The real engine, made to raise ConvergenceError at its 100th step (once per process)."""

    failed = False

    def step(self, dt: float, command: SurfaceCommand) -> None:
        if not _DivergesOnce.failed and self.time >= 0.0995:
            _DivergesOnce.failed = True
            raise ConvergenceError("non-finite displacement at node 12, t = 0.1 s")
        super().step(dt, command)


def test_divergence_alarms_and_rebuilds_the_engine() -> None:
    _DivergesOnce.failed = False
    core = TwinCore(live(SCENARIOS / "cable_pickup.yaml"), TwinSettings(dt=1e-3), engine_factory=_DivergesOnce)
    core.start(T0)
    first = core.engine
    core.advance_to(T0 + 300 * MS)
    assert core.divergences == 1 and core.engine is not first
    # the failed step still counts as model time; the rebuilt engine took the 199 steps after it
    assert core.steps == 300 and core.engine.time == pytest.approx(0.199, abs=1e-9)
    assert [a.code for a in core.pop_alarms() if a.raised] == ["SOLVER DIVERGED"]
    assert next(e for e in core.diagnostics(T0) if e.name == "athena_twin: solver").level == ERROR


def test_unknown_downhole_probe_is_an_input_error() -> None:
    with pytest.raises(InputError, match="not a probe"):
        TwinCore(live(SCENARIOS / "cable_pickup.yaml"), TwinSettings(dt=1e-3, downhole_probe="nowhere"))


# --------------------------------------------------------------------------- replay


def _same_as_simulate(replayed: list, result) -> None:  # type: ignore[no-untyped-def]
    """Same samples as ``simulate`` to 1e-6 of each signal's range.  Not bit-equal: simulate's step is
    t_{k+1} − t_k (1 ms ± rounding), the twin's exactly 1 ms, and the undamped model carries that
    1e-16 difference into ~1e-7 relative wiggles."""
    t = np.array([(s.stamp_ns - replayed[0].stamp_ns) / NS for s in replayed])
    assert t.size == result.time.size
    np.testing.assert_allclose(t, result.time, atol=1e-9)
    for name, channel in (("hookload", "hookload"), ("surface_torque", "surface_torque"),
                          ("downhole_torque", "bottom.torque")):
        ours = np.array([getattr(s, name) for s in replayed])
        theirs = result[channel]
        scale = max(1.0, float(np.max(np.abs(theirs))))
        assert np.max(np.abs(ours - theirs)) <= 1e-6 * scale, name
    profile = np.array([s.tension for s in replayed])
    assert np.max(np.abs(profile - result.tension_profile)) <= 1e-6 * np.max(np.abs(result.tension_profile))


@pytest.mark.parametrize("name", ["cable_pickup", "topdrive_bit_stick"])
def test_replay_of_committed_bag_equals_simulate_on_the_same_motion(name: str) -> None:
    scenario_file = SCENARIOS / f"{name}.yaml"
    result = simulate(load_scenario(scenario_file))
    settings = TwinSettings(dt=1e-3, publish_interval=0.01)
    replayed = replay_bag(DATA / name, live(scenario_file), settings)
    assert replayed.problem is None and replayed.steps == round(result.time[-1] / 1e-3)
    _same_as_simulate(replayed.samples, result)


def test_simulate_run_bag_replays_to_the_simulation(tmp_path: Path) -> None:
    """athena simulate's run/ bag (stamps from t = 0) fed back through the replay gives the run again."""
    scenario_file = SCENARIOS / "topdrive_bit_stick.yaml"
    scenario = load_scenario(scenario_file)
    scenario = replace(scenario, solver=replace(scenario.solver, duration=1.5))
    result = simulate(scenario)
    run = write_simulation_bag(result, tmp_path / "run")
    replayed = replay_bag(run, live(scenario_file), TwinSettings(dt=1e-3, publish_interval=0.01))
    _same_as_simulate(replayed.samples, result)


def test_replay_recovers_the_known_measurement_error() -> None:
    """The committed hook load is 1.02 × simulated + 200 N + N(0, 50 N) (scripts/make_test_bags.py).

    The comparison's statistics are those of prediction − measurement at the measurement times,
    and its bias is −mean(0.02·H + 200 N) within noise (4σ/√n) plus 20 N for changes of the model
    since the bag was made."""
    replayed = replay_bag(DATA / "cable_pickup", live(SCENARIOS / "cable_pickup.yaml"),
                          TwinSettings(dt=1e-3, publish_interval=0.01))
    comparison = next(c for c in replayed.comparisons if c.signal == "surface/hookload")
    t_meas, measured = replayed.measurements["surface/hookload"]
    predicted = np.interp(t_meas, replayed.time, replayed.series("hookload"))
    error = predicted - measured
    assert comparison.count == t_meas.size == 251
    assert comparison.bias == pytest.approx(float(error.mean()), abs=1e-9)
    assert comparison.rms == pytest.approx(float(np.sqrt(np.mean(error**2))), abs=1e-9)
    assert comparison.max_abs == pytest.approx(float(np.max(np.abs(error))), abs=1e-9)
    expected_bias = -float(np.mean(0.02 * predicted + 200.0))
    assert comparison.bias == pytest.approx(expected_bias, abs=4 * 50.0 / math.sqrt(251) + 20.0)
    assert comparison.r_squared > 0.9


def test_replay_is_deterministic() -> None:
    scenario = live(DEMO_WELL)
    settings = TwinSettings(dt=1e-3, publish_interval=0.02)
    a = replay_bag(DATA / "cable_pickup", scenario, settings)
    b = replay_bag(DATA / "cable_pickup", scenario, settings)
    assert [s.stamp_ns for s in a.samples] == [s.stamp_ns for s in b.samples]
    assert all(np.array_equal(x.tension, y.tension) for x, y in zip(a.samples, b.samples, strict=True))


def test_cli_replay_writes_bag_csv_plot_and_summary(tmp_path: Path) -> None:
    out = tmp_path / "out"
    code = athena(["replay", str(DATA / "cable_pickup"), "--scenario", str(SCENARIOS / "cable_pickup.yaml"),
                   "--out", str(out), "--publish-rate", "100"])
    assert code == 0
    for name in ("predictions.csv", "hookload_comparison.csv", "replay.png", "summary.json"):
        assert (out / name).stat().st_size > 0, name
    summary = json.loads((out / "summary.json").read_text())
    assert summary["steps"] == 2500 and summary["samples"] == 251 and summary["bag_problem"] is None
    recorded = bags.read_bag(out / "replay")
    hook = [m for m in recorded if m.topic == "/surface/hookload/predicted"]
    assert len(hook) == 251 and hook[0].timestamp_ns == T0
    assert sum(m.topic == "/surface/hookload" for m in recorded) == 251


def test_cli_replay_of_a_truncated_bag_reports_and_uses_the_readable_part(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    src = DATA / "cable_pickup"
    cut = tmp_path / "cut"
    shutil.copytree(src, cut)
    mcap = next(cut.glob("*.mcap"))
    data = mcap.read_bytes()
    mcap.write_bytes(data[: len(data) // 3])
    code = athena(["replay", str(cut), "--scenario", str(SCENARIOS / "cable_pickup.yaml"), "--out",
                   str(tmp_path / "out")])
    err = capsys.readouterr().err
    assert code == 2
    assert "error" in err and mcap.name in err and "byte" in err and "readable part" in err
    summary = json.loads((tmp_path / "out" / "summary.json").read_text())
    assert summary["bag_problem"] and 0.0 < summary["replayed_seconds"] < 2.5
    code = athena(["replay", str(cut), "--scenario", str(SCENARIOS / "cable_pickup.yaml"), "--out",
                   str(tmp_path / "out2"), "--allow-truncated"])
    assert code == 0 and "warning" in capsys.readouterr().err


def test_cli_replay_bad_inputs_exit_2(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    empty = tmp_path / "measurements_only"
    with bags.BagWriter(empty) as writer:
        writer.add_topic("/surface/hookload", "std_msgs/msg/Float64")
        writer.write("/surface/hookload", T0, bags.float64(1.0))
    assert athena(["replay", str(empty), "--scenario", str(SCENARIOS / "cable_pickup.yaml"), "--out",
                   str(tmp_path / "o1")]) == 2
    assert "no motion input" in capsys.readouterr().err
    assert athena(["replay", str(tmp_path / "missing"), "--scenario", str(SCENARIOS / "cable_pickup.yaml"),
                   "--out", str(tmp_path / "o2")]) == 2
    assert athena(["replay", str(DATA / "cable_pickup"), "--scenario", str(SCENARIOS / "cable_pickup.yaml"),
                   "--out", str(tmp_path / "o3"), "--publish-rate", "-1"]) == 2
    assert "publish_rate" in capsys.readouterr().err
