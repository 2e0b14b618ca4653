"""The athena_twin node over Fast DDS under bad live input and bad parameters (docs/ros.md "Robustness").

One node per test, in a domain of its own.  Every wait has a deadline and waits on a condition
(graph, diagnostics, alarm lines); nothing sleeps a fixed time and nothing asserts wall-clock speed.
Counts are asserted as deltas over a fresh node.  The ROS-free rules behind each case are tested
in test/test_twin_robust.py.
"""

from __future__ import annotations

import os
import signal
import time
from collections.abc import Iterator
from pathlib import Path
from typing import Any

import pytest
from domain_coordinator import domain_id

from athena_ros.ros.testing import (
    RosPeer,
    TwinProcess,
    diagnostic_level,
    diagnostic_message,
    diagnostic_values,
)
from athena_ros.twin import topics

pytestmark = pytest.mark.ros

SCENARIOS = Path(__file__).parent / "data" / "bags" / "scenarios"
STARTUP = 90.0  # s: engine build and DDS discovery on a loaded 2-core machine
WAIT = 45.0  # s: any later condition
OK, WARN, ERROR = 0, 1, 2
POSITION = "athena_twin: input surface/winch/position"
VELOCITY = "athena_twin: input surface/winch/velocity"


@pytest.fixture
def domain() -> Iterator[int]:
    with domain_id() as free:
        yield int(free)


def _params(**changes: object) -> dict[str, object]:
    values: dict[str, object] = {"scenario": SCENARIOS / "cable_pickup.yaml", "dt": 0.001, "publish_rate": 50.0,
                                 "record": False}
    values.update(changes)
    return values


def _latest(store: list[tuple[float, Any]]) -> Any:
    return store[-1][1] if store else None


def _value(store: list[tuple[float, Any]], status: str, key: str, default: str = "0") -> str:
    msg = _latest(store)
    values = diagnostic_values(msg, status) if msg is not None else None
    return values.get(key, default) if values else default


def _lines(store: list[tuple[float, Any]], prefix: str) -> list[str]:
    return [m.data for _, m in store if m.data.startswith(prefix)]


# --------------------------------------------------------------------------- live input plausibility


def test_a_depth_counter_glitch_is_rejected_the_model_holds_and_the_input_recovers_to_ok(
    domain: int, tmp_path: Path
) -> None:
    """The issue's case over DDS: 100 m at 20 Hz with one reading of 19,000 m.  It is rejected
    (alarm line, count), the hook load stays at its static value (the defect sent it to ~1e8 N),
    and the input's status is OK again once the following readings were taken."""
    with TwinProcess(domain, _params(), log=tmp_path / "twin.log") as twin, RosPeer(domain) as peer:
        hook = peer.subscribe(topics.HOOKLOAD_PREDICTED)
        alarms = peer.subscribe(topics.ALARMS)
        diagnostics = peer.subscribe(topics.DIAGNOSTICS)
        peer.wait_for_subscribers([topics.WINCH_POSITION], STARTUP)

        def counter() -> None:
            peer.publish_float(topics.WINCH_POSITION, 100.0)

        peer.wait_until(lambda: int(_value(diagnostics, POSITION, "received")) >= 5 and len(hook) > 0, STARTUP,
                        "the first depth-counter readings to be taken", every=counter, period=0.05)
        static = hook[-1][1].data
        start = len(hook)
        sent = {"at": -1e9}

        def counter_and_one_glitch() -> None:
            counter()
            # one glitch between good readings; sent again only if the first was lost on the way
            if int(_value(diagnostics, POSITION, "rejected")) == 0 and time.monotonic() - sent["at"] > 5.0:
                peer.publish_float(topics.WINCH_POSITION, 19_000.0)
                sent["at"] = time.monotonic()

        peer.wait_until(lambda: bool(_lines(alarms, "ALARM INPUT REJECTED surface/winch/position")), WAIT,
                        "the INPUT REJECTED alarm", every=counter_and_one_glitch, period=0.05)
        rejected_line = _lines(alarms, "ALARM INPUT REJECTED surface/winch/position")[0]
        assert "surface speed" in rejected_line and "beyond the limit 30 m/s" in rejected_line

        def recovered() -> bool:
            msg = _latest(diagnostics)
            return (msg is not None and diagnostic_level(msg, POSITION) == OK
                    and int(_value(diagnostics, POSITION, "rejected")) >= 1)

        peer.wait_until(recovered, WAIT, "the depth counter's status back to OK", every=counter, period=0.05)
        assert "rejected before" in (diagnostic_message(_latest(diagnostics), POSITION) or "")
        assert len(hook) > start
        assert max(abs(m.data - static) for _, m in hook[start:]) < 1.0  # N
        model = diagnostic_values(_latest(diagnostics), "athena_twin: model")
        assert model is not None and model["reinitialisations"] == "0"
        assert twin.running, twin.output()


# --------------------------------------------------------------------------- parameters that disable the twin


@pytest.mark.parametrize(
    ("name", "value", "reason"),
    [
        ("use_sim_time", True, "use_sim_time can only be chosen at start-up"),
        ("max_lag", 0.011, "max_lag = 0.011 s is below 5 tick periods + 2 dt"),
    ],
)
def test_run_time_changes_that_would_stop_the_model_are_refused(
    domain: int, tmp_path: Path, name: str, value: object, reason: str
) -> None:
    """use_sim_time on at run time with no /clock froze the model; max_lag below a tick skipped every step.
    Both are refused with the reason, and model time goes on advancing."""
    from rclpy.parameter import Parameter
    from rclpy.parameter_client import AsyncParameterClient

    with TwinProcess(domain, _params(), log=tmp_path / "twin.log") as twin, RosPeer(domain) as peer:
        diagnostics = peer.subscribe(topics.DIAGNOSTICS)
        client = AsyncParameterClient(peer.node, "athena_twin")
        assert client.wait_for_services(timeout_sec=STARTUP)
        peer.wait_until(lambda: len(diagnostics) > 0, STARTUP, "the first diagnostics")
        result = peer.result(client.set_parameters([Parameter(name, value=value)])).results[0]
        assert not result.successful and reason in result.reason
        before = float(_value(diagnostics, "athena_twin: timing", "model_time_s"))
        peer.wait_until(lambda: float(_value(diagnostics, "athena_twin: timing", "model_time_s")) > before + 1.0,
                        WAIT, "model time to go on advancing")
        got = peer.result(client.get_parameters([name])).values[0]
        unchanged = got.bool_value is False if name == "use_sim_time" else got.double_value == 0.5
        assert unchanged
        assert twin.running, twin.output()


def test_input_timeout_below_the_input_period_is_an_error_and_the_stale_alarm_does_not_flap(
    domain: int, tmp_path: Path
) -> None:
    """Velocity at ~10 Hz with input_timeout 0.05 s: stale between every two messages.  The input's
    status is ERROR naming input_timeout, INPUT TIMEOUT is raised, and there are a few stale alarm
    lines at most, not one per message."""
    with TwinProcess(domain, _params(input_timeout=0.05), log=tmp_path / "twin.log") as twin, \
            RosPeer(domain) as peer:
        alarms = peer.subscribe(topics.ALARMS)
        diagnostics = peer.subscribe(topics.DIAGNOSTICS)
        peer.wait_for_subscribers([topics.WINCH_VELOCITY], STARTUP)
        sent = [0]

        def velocity() -> None:
            peer.publish_float(topics.WINCH_VELOCITY, 0.0)
            sent[0] += 1

        def diagnosed() -> bool:
            msg = _latest(diagnostics)
            if msg is None:
                return False
            text = diagnostic_message(msg, VELOCITY) or ""
            return diagnostic_level(msg, VELOCITY) == ERROR and "input_timeout" in text

        peer.wait_until(diagnosed, WAIT, "the ERROR on the velocity input", every=velocity, period=0.1)
        first = sent[0]
        peer.wait_until(lambda: sent[0] >= first + 30, WAIT, "30 more messages", every=velocity, period=0.1)
        assert "below its period" in (diagnostic_message(_latest(diagnostics), VELOCITY) or "")
        assert _lines(alarms, "ALARM INPUT TIMEOUT surface/winch/velocity")
        stale = _lines(alarms, "ALARM STALE INPUT surface/winch/velocity")
        assert 1 <= len(stale) <= 3 < sent[0] // 10
        assert twin.running, twin.output()


@pytest.mark.parametrize(
    ("args", "params_file", "expect"),
    [
        (["-p", "publish_rte:=50.0"], None, "unknown parameter 'publish_rte' (did you mean 'publish_rate'?)"),
        (["-p", "bogus:=1"], None, "unknown parameter 'bogus'"),
        (["-p", "scenario"], None, "a parameter is set as NAME:=VALUE"),
        (["-p", "max_lag:=0.01"], None, "max_lag = 0.01 s is below 5 tick periods + 2 dt"),
        ([], "missing", "no such file"),
        ([], "athena_twin:\n  ros__parameters:\n    dt: [\n", "not valid YAML"),
        ([], "athena_twin:\n  ros__parameters:\n    max_lagg: 1.0\n", "unknown parameter 'max_lagg'"),
    ],
)
def test_bad_parameters_at_start_are_one_line_and_exit_2(
    domain: int, tmp_path: Path, args: list[str], params_file: str | None, expect: str
) -> None:
    file = None
    if params_file is not None:
        file = tmp_path / "params.yaml"
        if params_file != "missing":
            file.write_text(params_file)
    twin = TwinProcess(domain, _params(), params_file=file, log=tmp_path / "twin.log", extra_args=args)
    rc = twin.wait(timeout=STARTUP)
    out = twin.output()
    assert rc == 2, out
    text = [line for line in out.splitlines() if line.strip()]
    assert len(text) == 1 and text[0].startswith("athena_twin: error: ") and expect in text[0], out


def test_use_sim_time_without_a_clock_is_an_error_until_the_clock_comes(domain: int, tmp_path: Path) -> None:
    """With use_sim_time and no /clock the model cannot run: an ERROR timing status and NO CLOCK (not
    silence).  When /clock comes the model starts and NO CLOCK clears."""
    with TwinProcess(domain, _params(use_sim_time=True), log=tmp_path / "twin.log") as twin, \
            RosPeer(domain) as peer:
        alarms = peer.subscribe(topics.ALARMS)
        diagnostics = peer.subscribe(topics.DIAGNOSTICS)

        def waiting() -> bool:
            msg = _latest(diagnostics)
            if msg is None or diagnostic_level(msg, "athena_twin: timing") != ERROR:
                return False
            active = diagnostic_values(msg, "athena_twin: alarms") or {}
            return "no /clock" in (diagnostic_message(msg, "athena_twin: timing") or "") and "NO CLOCK" in active

        peer.wait_until(waiting, STARTUP, "the NO CLOCK error")
        peer.wait_until(lambda: peer.node.count_publishers("/alarms") > 0, WAIT, "the alarms publisher")
        clock = {"ns": 100 * 1_000_000_000}

        def tick() -> None:
            clock["ns"] += 50_000_000
            peer.publish_clock(clock["ns"])

        peer.wait_until(lambda: float(_value(diagnostics, "athena_twin: timing", "model_time_s")) > 0.5, WAIT,
                        "the model to run on /clock", every=tick, period=0.05)
        peer.wait_until(lambda: bool(_lines(alarms, "CLEARED NO CLOCK")), WAIT, "NO CLOCK to clear",
                        every=tick, period=0.05)
        assert twin.running, twin.output()


def test_a_dt_that_cannot_run_in_real_time_warns_at_start(domain: int, tmp_path: Path) -> None:
    """dt = 1 µs on the pickup well meshed at 5 ft (2,283 elements): one step is O(n) work on every node (a
    tri-diagonal solve over 2,284 nodes at least), far more than 1 µs on any machine (not a timing of this
    one), so the node says so at once (log warning,
    REAL TIME alarm, a WARN or ERROR timing status with the measured cost)."""
    fine = tmp_path / "cable_pickup_5ft.yaml"
    text = (SCENARIOS / "cable_pickup.yaml").read_text()
    assert 'element_length: "50 ft"' in text
    fine.write_text(text.replace('element_length: "50 ft"', 'element_length: "5 ft"'))
    with TwinProcess(domain, _params(scenario=fine, dt=1e-6), log=tmp_path / "twin.log") as twin, \
            RosPeer(domain) as peer:
        diagnostics = peer.subscribe(topics.DIAGNOSTICS)
        peer.wait_until(lambda: "cannot run in real time" in twin.output(), STARTUP, "the start-up warning")

        def diagnosed() -> bool:
            msg = _latest(diagnostics)
            return (msg is not None and (diagnostic_level(msg, "athena_twin: timing") or 0) >= WARN
                    and "REAL TIME" in (diagnostic_values(msg, "athena_twin: alarms") or {}))

        peer.wait_until(diagnosed, WAIT, "REAL TIME in /diagnostics")
        assert float(_value(diagnostics, "athena_twin: timing", "startup_step_cost_us")) > 1.0
        assert twin.running, twin.output()


# --------------------------------------------------------------------------- diagnostics


def test_messages_lost_in_a_burst_are_counted(domain: int, tmp_path: Path) -> None:
    """The node is stopped (SIGSTOP) while 300 velocity messages are sent, then continued: its
    queue (depth 10) keeps the last few.  Every message sent is then either taken or counted as
    lost (a gap in the publisher's sequence numbers): received + dropped grows by the number sent."""
    with TwinProcess(domain, _params(), log=tmp_path / "twin.log") as twin, RosPeer(domain) as peer:
        diagnostics = peer.subscribe(topics.DIAGNOSTICS)
        peer.wait_for_subscribers([topics.WINCH_VELOCITY], STARTUP)
        sent = [0]

        def velocity() -> None:
            peer.publish_float(topics.WINCH_VELOCITY, 0.0)
            sent[0] += 1

        def total() -> int:
            return int(_value(diagnostics, VELOCITY, "received")) + int(_value(diagnostics, VELOCITY, "dropped"))

        peer.wait_until(lambda: total() >= 3, STARTUP, "the first velocities", every=velocity, period=0.1)
        # a baseline once every message sent so far is accounted for (two diagnostics agree)
        seen = {"count": len(diagnostics), "total": total()}

        def settled() -> bool:
            if len(diagnostics) == seen["count"]:
                return False
            same = total() == seen["total"]
            seen["count"], seen["total"] = len(diagnostics), total()
            return same

        peer.wait_until(settled, WAIT, "the counts to settle")
        base_total, base_sent = total(), sent[0]
        base_dropped = int(_value(diagnostics, VELOCITY, "dropped"))
        os.kill(twin.proc.pid, signal.SIGSTOP)
        try:
            for _ in range(300):
                velocity()
        finally:
            os.kill(twin.proc.pid, signal.SIGCONT)
        last = {"sent": time.monotonic(), "diagnostics": len(diagnostics)}

        def balanced() -> bool:
            fresh = bool(diagnostics) and diagnostics[-1][0] > last["sent"]
            return fresh and total() - base_total == sent[0] - base_sent

        def tail() -> None:
            # a gap shows only when a later message arrives: after the burst, and again whenever a
            # diagnostics message came well after the last one sent and the books still do not balance
            late = bool(diagnostics) and diagnostics[-1][0] > last["sent"] + 0.5
            if len(diagnostics) > last["diagnostics"] and late and not balanced():
                velocity()
                last["sent"], last["diagnostics"] = time.monotonic(), len(diagnostics)

        velocity()
        last["sent"] = time.monotonic()
        peer.wait_until(balanced, WAIT, "every message taken or counted as lost", every=tail, period=0.1)
        assert int(_value(diagnostics, VELOCITY, "dropped")) > base_dropped
        assert twin.running, twin.output()
