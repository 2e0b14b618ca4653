"""The live forecast over real DDS (issue 11): ``forecast/*`` at ``forecast_rate``, predicting the jar.

One ``athena_twin`` process in its own domain, sim time driven by this test's ``/clock``, on the
one-blow jarring well (config/scenarios/wireline_jarring.yaml: the jar fires ~1.2 s into a 60 ft/min
pickup).  Every wait has a deadline, nothing sleeps a fixed time, nothing asserts wall-clock speed.
The clock is held at most one forecast period (+ a quarter) past the stamp of the last forecast
received, so no forecast is ever still running when the next is due (on a loaded machine too): the
node then publishes one forecast per period of model time, and the count over a model-time window
is exact.  Checked:

* the five forecast topics, each once per forecast, stamped one period (0.5 s) of model time apart;
* the series: label ``dt=0.1``, horizon/0.1 + 1 values, starting at the state forked;
* ``forecast/jar/fire_in`` of a forecast made under the held pickup predicts when the live twin's
  ``jar/status`` turns ``firing`` (its recorded bag), to one output sample: the fork under ``hold``
  is the live model's own future while the input stays;
* after the blow, ``fire_in`` is NaN (the jar is open: it does not fire within the horizon).
"""

from __future__ import annotations

import math
from collections.abc import Iterator
from pathlib import Path

import pytest
from domain_coordinator import domain_id

from athena_ros import bag as bags
from athena_ros.model import si
from athena_ros.ros.testing import RosPeer, TwinProcess
from athena_ros.twin import topics
from athena_ros.twin.core import NS
from athena_ros.twin.forecast import parse_series_label

pytestmark = pytest.mark.ros

ROOT = Path(__file__).parents[1]
SCENARIO = ROOT / "config" / "scenarios" / "wireline_jarring.yaml"
STARTUP = 60.0  # s: engine build and DDS discovery on a loaded 2-core machine
RATE = 2.0  # Hz: forecast_rate
PERIOD = 1.0 / RATE
HORIZON = 3.0  # s: forecast_horizon
SAMPLE = 0.01  # s: publish_rate 100 Hz
CLOCK_STEP = 0.005  # s of /clock per publication
T0 = 10 * NS  # the clock starts here
PICKUP = -60 * si.FOOT / si.MINUTE


@pytest.fixture(scope="module")
def run(tmp_path_factory: pytest.TempPathFactory) -> Iterator[dict[str, object]]:
    """The twin driven 4 s of model time: held 0.5 s, then the pickup; its forecasts and its bag."""
    tmp = tmp_path_factory.mktemp("forecast")
    with domain_id() as free:
        domain = int(free)
        values = {"scenario": SCENARIO, "dt": 0.001, "publish_rate": 1.0 / SAMPLE, "use_sim_time": True,
                  "record": True, "record_dir": tmp, "forecast_rate": RATE, "forecast_horizon": HORIZON}
        with TwinProcess(domain, values, log=tmp / "twin.log") as twin, RosPeer(domain) as peer:
            received = {spec.name: peer.subscribe(spec) for spec in topics.FORECAST_OUTPUTS}
            peer.wait_for_subscribers([topics.WINCH_VELOCITY], STARTUP)
            peer.wait_until(lambda: all(peer.node.count_publishers(s.name) > 0 for s in topics.FORECAST_OUTPUTS),
                            STARTUP, "the forecast publishers")
            clock = {"ns": T0}
            hookload = received[topics.FORECAST_HOOKLOAD.name]
            stamps: list[int] = []  # ROS stamps of the forecasts received (from the bag afterwards)

            def gate() -> int:
                """The clock may run to one period (+ a quarter) past the last forecast received."""
                if not hookload:
                    return T0 + round(1.25 * PERIOD * NS)
                return T0 + round((len(hookload) - 1 + 1.25) * PERIOD * NS) + round(0.2 * NS)

            def drive() -> None:
                if clock["ns"] - T0 >= round(0.5 * NS):
                    peer.publish_float(topics.WINCH_VELOCITY, PICKUP)
                if clock["ns"] + round(CLOCK_STEP * NS) <= gate():
                    clock["ns"] += round(CLOCK_STEP * NS)
                peer.publish_clock(clock["ns"])

            # the first forecast (at model time 0) comes once the worker process has its compiled kernel
            peer.wait_until(lambda: len(hookload) > 0, 300.0, "the first forecast", every=drive)
            end = T0 + round(4.2 * NS)
            peer.wait_until(lambda: clock["ns"] >= end, 240.0, "4 s of model time", every=drive)
            count = len(hookload)
            peer.wait_until(lambda: all(len(v) >= count for v in received.values()), 20.0, "every forecast topic")
            assert twin.running, twin.output()
        assert twin.proc.returncode in (0, -2, 130), twin.output()
        found = [p for p in Path(tmp).iterdir() if p.is_dir()]
        assert len(found) == 1, found
        messages = bags.read_bag(found[0])
        stamps = [m.timestamp_ns for m in messages if m.topic == topics.FORECAST_HOOKLOAD.bag_name]
        yield {"received": received, "messages": messages, "stamps": stamps, "log": twin.output()}


def test_each_forecast_topic_once_per_period_of_model_time(run: dict[str, object]) -> None:
    messages = run["messages"]
    stamps = run["stamps"]
    assert isinstance(messages, list) and isinstance(stamps, list)
    assert len(stamps) >= 7, run["log"]
    for spec in topics.FORECAST_OUTPUTS:
        assert [m.timestamp_ns for m in messages if m.topic == spec.bag_name] == stamps, spec.name
    gaps = [(b - a) / NS for a, b in zip(stamps[:-1], stamps[1:], strict=True)]
    # due every PERIOD of model time, taken at the first tick after (a tick advances at most a clock step)
    assert all(PERIOD - 1e-9 <= g <= PERIOD + CLOCK_STEP + 0.001 + 1e-9 for g in gaps), gaps
    window = (stamps[-1] - stamps[0]) / NS
    assert len(stamps) == 1 + math.floor(window / PERIOD + 1e-9)


def test_series_layout_and_length(run: dict[str, object]) -> None:
    received = run["received"]
    assert isinstance(received, dict)
    for spec in (topics.FORECAST_HOOKLOAD, topics.FORECAST_DOWNHOLE_TENSION):
        for _, msg in received[spec.name]:
            (dim,) = msg.layout.dim
            assert parse_series_label(dim.label) == pytest.approx(0.1)
            assert dim.size == len(msg.data) == round(HORIZON / 0.1) + 1
    # the downhole maximum over the horizon is at least every value of its series
    maxima = [m.data for _, m in received[topics.FORECAST_DOWNHOLE_TENSION_MAX.name]]
    series = [max(m.data) for _, m in received[topics.FORECAST_DOWNHOLE_TENSION.name]]
    assert all(a >= b - 1e-6 for a, b in zip(maxima, series, strict=True))


def test_fire_in_predicts_the_live_jar_and_is_nan_after_the_blow(run: dict[str, object]) -> None:
    messages = run["messages"]
    assert isinstance(messages, list)
    firing = [m.timestamp_ns for m in messages if m.topic == topics.JAR_STATUS.bag_name and m.value.data == "firing"]
    assert firing, "the jar fires in the live run"
    fired = firing[0]
    fire_in = [(m.timestamp_ns, float(m.value.data)) for m in messages if m.topic == topics.FORECAST_JAR_FIRE_IN.bag_name]
    # forecasts made under the held pickup (it starts at 0.5 s: from 0.6 s on) and before the blow
    pickup = T0 + round(0.6 * NS)
    before = [(s, v) for s, v in fire_in if pickup <= s < fired]
    assert before, fire_in
    for stamp, value in before:
        assert math.isfinite(value), (stamp, fire_in)
        assert abs(stamp + value * NS - fired) <= (SAMPLE + 0.001) * NS, (stamp, value, fired)
    after = [v for s, v in fire_in if s > fired + round(0.5 * NS)]
    assert after and all(math.isnan(v) for v in after), fire_in
    alarms = [m.value.data for m in messages if m.topic == topics.FORECAST_ALARMS.bag_name]
    assert alarms and all(text == f"none within {HORIZON:g} s" for text in alarms), alarms
