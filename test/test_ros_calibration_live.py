"""Forecast and live calibration together over real DDS (issue 11): rates, convergence, the live loop's timing.

One ``athena_twin`` process in its own domain, sim time, on the calibration trip
(config/bags/calibration_trip.yaml: S-shaped well, true μ_d 0.27) started at μ_d = 0.15, with
``forecast_rate`` 1 Hz (horizon 10 s) and ``calibration_window`` 20 s, ``calibration_period`` 10 s,
``calibration_apply`` on.  This test plays the bundled bag config/bags/calibration_trip/ (winch and
top-drive speed, measured hook load and torque every 50 ms; hook load gain 1.02, offset 200 N, noise
50 N) to it: ``/clock`` on the bag's own stamps, each stamp's messages sent while the clock stands at it.

Every wait has a deadline, nothing sleeps a fixed time, nothing asserts wall-clock speed.  The clock
is gated so that the test never depends on how fast the machine is:

* at most :data:`LEAD` s of clock ahead of the model time in the node's latest ``/diagnostics``
  (with ``max_lag`` :data:`MAX_LAG` > LEAD the overrun policy never has to skip, on a loaded machine
  too: "no overrun" is then a property of the twin's accounting, not of the machine's speed);
* half a forecast period until the first forecast has come (the worker process compiles its kernel
  first; the second must not be due meanwhile);
* short of the next refit's due time until the previous estimate has arrived (none is skipped).

Forecasts are not gated after the first (one takes a few ms here; one still running when the next is
due is skipped, on a machine that starves the worker): their count is checked within bounds from the
rate.  Checked: every forecast topic once per forecast, never more often than once per period of
model time, at least half of the periods served over the run (recorded stamps, the bag clock);
``friction/estimate`` once per ``calibration_period`` of model time from the first full window on,
five of them (the windows ending at ~20, 30, 40, 50, 60 s), each within 2 % of 0.27 and applied
(``CALIBRATION`` lines); the timing status stays finite, the model never runs ahead of its clock less
``input_delay``, never skips, and its model time ends exactly where the bag clock stopped (less
``input_delay``); the windows' real-time factor against the ROS clock (model time per clock time)
adds up to 1.
"""

from __future__ import annotations

import math
from collections.abc import Iterator
from pathlib import Path
from typing import Any

import pytest
from domain_coordinator import domain_id

from athena_ros import bag as bags
from athena_ros.ros.testing import RosPeer, TwinProcess, diagnostic_values
from athena_ros.twin import topics
from athena_ros.twin.core import NS

pytestmark = [pytest.mark.ros, pytest.mark.timeout(1200)]

ROOT = Path(__file__).parents[1]
TRIP = ROOT / "config" / "bags" / "calibration_trip.yaml"
BAG = ROOT / "config" / "bags" / "calibration_trip"
MU_D = 0.27  # the bag's friction
START_MU = 0.15  # the twin's at start
STARTUP = 60.0  # s: engine build and DDS discovery on a loaded 2-core machine
RATE = 1.0  # Hz: forecast_rate
PERIOD = 1.0 / RATE
HORIZON = 10.0  # s: forecast_horizon
WINDOW = 20.0  # s: calibration_window
REFIT = 10.0  # s: calibration_period
INPUT_DELAY = 0.05  # s: the node's default input_delay
DT = 0.005  # s: the scenario's solver.dt
MAX_LAG = 5.0  # s: the node's max_lag (overrun policy)
LEAD = 2.0  # s: most clock ahead of the model the test lets it run (< MAX_LAG)
CLOCK_STEP = 0.025  # s of /clock per publication (the bag's stamps are 50 ms apart)
BAG_SPAN = 60.0  # s: the bag's length
END = 61.0  # s past the bag's first stamp: the clock stops here or, if the fifth estimate comes later, there
REFITS = 5  # estimates expected: the windows ending at 20, 30, 40, 50, 60 s (each a tick's advance late at most)
TIMING = "athena_twin: timing"
CALIBRATION = "athena_twin: calibration"


def _start_scenario(folder: Path) -> Path:
    text = TRIP.read_text(encoding="utf-8")
    assert f"dynamic: {MU_D}" in text
    path = folder / "trip_start.yaml"
    path.write_text(text.replace(f"dynamic: {MU_D}", f"dynamic: {START_MU}"), encoding="utf-8")
    return path


def _bag_by_stamp() -> tuple[int, list[tuple[int, list[tuple[topics.TopicSpec, float]]]]]:
    """The bag's first stamp and its messages grouped by stamp: [(stamp, [(input topic, value)])]."""
    by_bag_name = {spec.bag_name: spec for spec in topics.INPUTS}
    grouped: dict[int, list[tuple[topics.TopicSpec, float]]] = {}
    for m in bags.read_bag(BAG):
        grouped.setdefault(m.timestamp_ns, []).append((by_bag_name[m.topic], float(m.value.data)))
    stamps = sorted(grouped)
    assert (stamps[-1] - stamps[0]) / NS == pytest.approx(BAG_SPAN)
    assert {spec.name for spec, _ in grouped[stamps[0]]} == {
        topics.WINCH_VELOCITY.name, topics.TOP_DRIVE_SPEED.name, topics.HOOKLOAD_MEASURED.name,
        topics.TORQUE_MEASURED.name}
    return stamps[0], [(s, grouped[s]) for s in stamps]


@pytest.fixture(scope="module")
def run(tmp_path_factory: pytest.TempPathFactory) -> Iterator[dict[str, Any]]:
    """The twin driven through the bag and 1 s past it; what it published (DDS) and recorded (its bag)."""
    tmp = tmp_path_factory.mktemp("calibration_live")
    t0, schedule = _bag_by_stamp()
    end_ns = t0 + round(END * NS)
    with domain_id() as free:
        domain = int(free)
        values = {"scenario": _start_scenario(tmp), "use_sim_time": True, "record": True, "record_dir": tmp,
                  "publish_rate": 20.0, "max_lag": MAX_LAG, "input_delay": INPUT_DELAY,
                  "forecast_rate": RATE, "forecast_horizon": HORIZON,
                  "calibration_window": WINDOW, "calibration_period": REFIT, "calibration_apply": True}
        with TwinProcess(domain, values, log=tmp / "twin.log") as twin, RosPeer(domain) as peer:
            watched = topics.FORECAST_OUTPUTS + (topics.FRICTION_ESTIMATE, topics.DIAGNOSTICS, topics.ALARMS)
            received = {spec.name: peer.subscribe(spec) for spec in watched}
            peer.wait_for_subscribers([topics.WINCH_VELOCITY, topics.TOP_DRIVE_SPEED, topics.HOOKLOAD_MEASURED,
                                       topics.TORQUE_MEASURED], STARTUP)
            peer.wait_until(lambda: all(peer.node.count_publishers(s.name) > 0 for s in watched), STARTUP,
                            "the twin's publishers")
            forecasts = received[topics.FORECAST_HOOKLOAD.name]
            estimates = received[topics.FRICTION_ESTIMATE.name]
            diagnostics = received[topics.DIAGNOSTICS.name]
            state = {"clock": t0, "next": 0, "sent": False}

            def timing() -> tuple[int, dict[str, str]] | None:
                """(clock stamp, values) of the latest timing status of a started model."""
                for _, msg in reversed(diagnostics):
                    found = diagnostic_values(msg, TIMING)
                    if found is not None and "real_time_factor" in found:
                        return msg.header.stamp.sec * NS + msg.header.stamp.nanosec, found
                return None

            def model_time() -> float | None:
                """Model time in the latest timing status of a started model, s."""
                last = timing()
                return None if last is None else float(last[1]["model_time_s"])

            def caught_up() -> bool:
                """A timing status taken at the stopped clock, the model at it less input_delay (in whole steps), and
                the calibration status with all five estimates."""
                last = timing()
                if last is None or last[0] < state["clock"] or float(last[1]["lag_s"]) >= DT:
                    return False
                status = diagnostic_values(diagnostics[-1][1], CALIBRATION)
                return status is not None and status["estimates"] == str(REFITS)

            def gate() -> int:
                """How far the clock may run now (module docstring)."""
                model = model_time()
                # END, or while the fifth estimate is still to come, the estimate gate below (a refit starts at
                # the first tick after it is due, so the due times drift by a tick's advance each)
                limits = [max(end_ns, state["clock"])] if len(estimates) >= REFITS else []
                limits.append(t0 + round(((model if model is not None else 0.0) + INPUT_DELAY + LEAD) * NS))
                if not forecasts:  # the first (model time 0) waits for the worker's compile: none skipped meanwhile
                    limits.append(t0 + round((0.5 * PERIOD + INPUT_DELAY) * NS))
                limits.append(t0 + round((WINDOW + REFIT * len(estimates) + 0.9 * REFIT + INPUT_DELAY) * NS))
                return min(limits)

            def drive() -> None:
                """Send the messages of the stamp the clock stands at, else move the clock on (not past the
                next stamp with messages, nor past the gate)."""
                clock = state["clock"]
                k = state["next"]
                if k < len(schedule) and schedule[k][0] == clock and not state["sent"]:
                    for spec, value in schedule[k][1]:
                        peer.publish_float(spec, value)
                    state["sent"] = True
                    state["next"] = k + 1
                else:
                    target = min(clock + round(CLOCK_STEP * NS), gate())
                    if k < len(schedule):
                        target = min(target, schedule[k][0])
                    if target > clock:
                        state["clock"], state["sent"] = target, False
                peer.publish_clock(state["clock"])

            # the first forecast comes once the worker process has its compiled kernel
            peer.wait_until(lambda: len(forecasts) > 0, 300.0, "the first forecast", every=drive)
            peer.wait_until(lambda: state["clock"] >= end_ns and len(estimates) >= REFITS, 900.0,
                            "the bag played and five friction estimates", every=drive)
            try:
                peer.wait_until(caught_up, 60.0, "the model at the stopped clock", every=drive)
            except AssertionError as err:
                raise AssertionError(f"{err}; the last timing status: {timing()}") from None
            count = len(forecasts)
            peer.wait_until(lambda: all(len(received[s.name]) >= count for s in topics.FORECAST_OUTPUTS), 20.0,
                            "every forecast topic")
            assert twin.running, twin.output()
        assert twin.proc.returncode in (0, -2, 130), twin.output()
        found = [p for p in Path(tmp).iterdir() if p.is_dir()]
        assert len(found) == 1, found
        messages = bags.read_bag(found[0], topics=[s.bag_name for s in watched + (topics.STRING_MD,)])
        # model time 0 is the clock at the first tick that saw one (string/md is published then)
        start = next(m.timestamp_ns for m in messages if m.topic == topics.STRING_MD.bag_name)
        yield {"t0": t0, "start": start, "end": (state["clock"] - t0) / NS, "received": received,
               "messages": messages, "log": twin.output()}


def _stamps(run: dict[str, Any], spec: topics.TopicSpec) -> list[float]:
    """The recorded stamps of ``spec``, s of model time (after the clock the model started at)."""
    return [(m.timestamp_ns - run["start"]) / NS for m in run["messages"] if m.topic == spec.bag_name]


def test_forecast_topics_once_per_period_of_the_bag_clock(run: dict[str, Any]) -> None:
    stamps = _stamps(run, topics.FORECAST_HOOKLOAD)
    assert stamps and stamps[0] == pytest.approx(0.0, abs=0.05), (stamps[:3], run["log"][-3000:])
    for spec in topics.FORECAST_OUTPUTS:
        assert _stamps(run, spec) == stamps, spec.name
        assert len(run["received"][spec.name]) == len(stamps), spec.name
    gaps = [b - a for a, b in zip(stamps[:-1], stamps[1:], strict=True)]
    # due one period of model time after the last was due, taken at the first tick after: never sooner
    assert all(g >= PERIOD - 1e-9 for g in gaps), gaps
    # over the run (model time: the clock's end less input_delay): at most one a period, at least half the periods
    span = run["end"] - INPUT_DELAY
    assert 0.5 * span / PERIOD <= len(stamps) <= span / PERIOD + 1, (len(stamps), gaps)
    assert stamps[-1] <= span + 1e-6
    for _, msg in run["received"][topics.FORECAST_HOOKLOAD.name]:
        (dim,) = msg.layout.dim
        assert dim.size == len(msg.data) == round(HORIZON / 0.1) + 1
        assert all(math.isfinite(v) and v > 0 for v in msg.data)


def test_friction_estimate_once_per_refit_period_converging_on_the_bag(run: dict[str, Any]) -> None:
    stamps = _stamps(run, topics.FRICTION_ESTIMATE)
    # one per calibration_period of model time from the first full window on (20 s), each started at the first
    # tick after it was due (a tick advances the model at most LEAD here; ~a clock step when the machine keeps up)
    assert len(stamps) == REFITS, (stamps, run["log"][-3000:])
    assert WINDOW <= stamps[0] <= WINDOW + LEAD, stamps
    gaps = [b - a for a, b in zip(stamps[:-1], stamps[1:], strict=True)]
    assert all(REFIT - 1e-9 <= g <= REFIT + LEAD for g in gaps), stamps
    values = [list(msg.data) for _, msg in run["received"][topics.FRICTION_ESTIMATE.name]]
    assert len(values) == REFITS
    for mu, sigma in values:
        assert math.isfinite(mu) and 0.0 < sigma < 0.01 * MU_D, values
    # from 0.15: the first full window already lands near the truth, and each later one is within 2 %
    assert all(abs(mu - MU_D) < 0.02 * MU_D for mu, _ in values), values
    assert all(abs(mu - MU_D) < 0.1 * abs(START_MU - MU_D) for mu, _ in values)
    applied = [m.value.data for m in run["messages"]
               if m.topic == topics.ALARMS.bag_name and m.value.data.startswith("ALARM CALIBRATION")]
    assert len(applied) == REFITS, applied
    assert f"(was {START_MU:g};" in applied[0]
    # the last calibration status agrees with the last estimate
    status = [diagnostic_values(msg, CALIBRATION) for _, msg in run["received"][topics.DIAGNOSTICS.name]]
    last = [s for s in status if s is not None and "friction.dynamic" in s][-1]
    assert last["estimates"] == str(REFITS) and last["failed_refits"] == "0", last
    assert float(last["friction.dynamic"]) == pytest.approx(values[-1][0], rel=1e-5)


def test_timing_finite_model_follows_the_bag_clock(run: dict[str, Any]) -> None:
    rows: list[tuple[int, dict[str, str]]] = []
    for _, msg in run["received"][topics.DIAGNOSTICS.name]:
        found = diagnostic_values(msg, TIMING)
        if found is not None and "real_time_factor" in found:
            stamp = msg.header.stamp.sec * NS + msg.header.stamp.nanosec
            rows.append((stamp, found))
    assert len(rows) >= 5, run["log"][-3000:]
    keys = ("real_time_factor", "lag_p99_s", "lag_max_s", "window_clock_s", "model_time_s")
    for _, row in rows:
        for key in keys:
            assert math.isfinite(float(row[key])) and float(row[key]) >= 0.0, (key, row)
        # lag_s is taken against the clock less input_delay: −input_delay while the clock stands at the start
        assert math.isfinite(float(row["lag_s"])) and float(row["lag_s"]) >= -INPUT_DELAY - 1e-9, row
    for stamp, row in rows:
        # the model is never ahead of the clock less input_delay (it takes each input at its stamp), nor
        # of its start (a status of the first tick: model time 0 at the clock it started at) ...
        clock = (stamp - run["start"]) / NS
        assert float(row["model_time_s"]) <= max(clock - INPUT_DELAY, 0.0) + 1e-6, (clock, row)
        # ... and never further behind than the overrun policy allows: it never had to skip
        assert float(row["lag_max_s"]) < MAX_LAG and float(row["lag_s"]) < MAX_LAG, row
        assert row["overruns"] == "0" and float(row["skipped_time_s"]) == 0.0, row
    times = [float(row["model_time_s"]) for _, row in rows]
    assert times == sorted(times)
    # the clock stopped: the model is where the clock less input_delay is, in whole steps from its start
    started = (run["start"] - run["t0"]) / NS
    assert 0.0 <= started <= LEAD, started
    assert END <= run["end"] < END + 9.0
    assert times[-1] == pytest.approx(math.floor((run["end"] - INPUT_DELAY - started) / DT + 1e-6) * DT, abs=1e-6)
    # the windows' real-time factor against the ROS clock, weighted by their clock time, adds up to the
    # model time over the clock time: 1 but for the lag at the two ends (≤ LEAD over ~60 s)
    clock_total = sum(float(row["window_clock_s"]) for _, row in rows)
    model_total = sum(float(row["real_time_factor"]) * float(row["window_clock_s"]) for _, row in rows)
    assert clock_total > 0.9 * run["end"]
    assert model_total / clock_total == pytest.approx(1.0, abs=(LEAD + 1.0) / END), (model_total, clock_total)
