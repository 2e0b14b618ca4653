"""Stamped inputs over real DDS: the live node fed ``surface/joint_states`` by ``athena play`` equals
``athena replay`` of the same bag, on the 90 s demo (a wireline run: ~176 ft run in, the tool landing on
the fish and sticking there, then two pick-up / slack-off cycles, the jar latching, firing and re-cocking).

The JointState bag is made here from the committed demo bag (``config/bags/demo_surface_motion``,
Float64 winch velocity and measured hook load at 50 Hz) by
:func:`athena_ros.twin.joint_states.joint_state_bag`: one JointState per time t, joint ``winch``
(velocity, effort), header stamp t, written at log time t + 1 ms (as a recorder receives it a
little later).  ``athena play`` publishes each at its log time with ``/clock``, so a node that
stamped its inputs on arrival would take every one 1 ms late (and a 1 ms shift of a 1.5 m/s pick-up
moves the tension by far more than 1e-9); the node takes the header stamps, as the replay does.

The node runs with ``use_sim_time`` and ``max_lag`` 60 s: on a loaded machine its model may fall
behind the clock, but it never skips, and inputs that wait for it still take effect at their
stamps (``input_delay`` covers the transport).  So the comparison is exact whatever the load.
"""

from __future__ import annotations

import signal
from collections.abc import Iterator
from pathlib import Path
from typing import Any

import numpy as np
import pytest
from domain_coordinator import domain_id

from athena_ros import bag as bags
from athena_ros.replay import replay_bag
from athena_ros.ros.testing import RosPeer, TwinProcess, diagnostic_values
from athena_ros.scenario import load_scenario
from athena_ros.twin import params, topics
from athena_ros.twin.core import NS
from athena_ros.twin.joint_states import header_stamp_ns, joint_state_bag

pytestmark = pytest.mark.ros

ROOT = Path(__file__).parents[1]
DEMO_BAG = ROOT / "config" / "bags" / "demo_surface_motion"
SCENARIO = ROOT / "config" / "bags" / "demo_wireline_jarring.yaml"
STARTUP = 60.0
LATENCY_NS = 1_000_000
#: The twin's parameters, live and (through params.settings_from) in the replay.
VALUES: dict[str, Any] = {"dt": 0.001, "publish_rate": 50.0, "max_lag": 60.0, "input_timeout": 1.0}


class StampedRun:
    """The JointState demo bag, played to a sim-time twin that records; then the twin is stopped."""

    def __init__(self, tmp: Path) -> None:
        self.tmp = tmp
        self.joint_bag = tmp / "demo_joint_states"
        self.count = joint_state_bag(DEMO_BAG, self.joint_bag, latency_ns=LATENCY_NS)
        messages = bags.read_bag(self.joint_bag, decode=False)
        self.t0, self.end = messages[0].timestamp_ns, messages[-1].timestamp_ns
        self.diagnostics: list[Any] = []

    def run(self, domain: int) -> None:
        values = {"scenario": SCENARIO, "use_sim_time": True, "record": True, "record_dir": self.tmp / "runs",
                  **VALUES}
        delay = round(params.BY_NAME["input_delay"].default * NS)
        with TwinProcess(domain, values, log=self.tmp / "twin.log") as twin, RosPeer(domain) as peer:
            self.diagnostics = peer.subscribe(topics.DIAGNOSTICS)
            peer.wait_until(lambda: peer.node.count_subscribers(topics.JOINT_STATES.name) > 0
                            and peer.node.count_subscribers("/clock") > 0, STARTUP, "the twin's subscriptions")
            self.player_rc, self.player_output = peer.play(self.joint_bag, "--wait", "30", timeout=200.0)
            # the model steps up to the clock's end less input_delay; wait until it is there
            last = (self.end - delay - self.t0) / NS - 0.0015

            def model_time() -> float:
                timing = diagnostic_values(self.diagnostics[-1][1], "athena_twin: timing") if self.diagnostics else None
                return float(timing["model_time_s"]) if timing and "model_time_s" in timing else 0.0

            def taken() -> int:
                joints = (diagnostic_values(self.diagnostics[-1][1], "athena_twin: input surface/joint_states")
                          if self.diagnostics else None)
                return int(joints["received"]) if joints and "received" in joints else 0

            peer.wait_until(lambda: model_time() >= last and taken() == self.count, 120.0,
                            f"the model to reach {last:.3f} s with every JointState taken")
            self.twin_rc = twin.stop(signal.SIGINT)
            self.output = twin.output()
        found = [p for p in (self.tmp / "runs").iterdir() if p.is_dir()]
        assert len(found) == 1, found
        self.recorded = bags.read_bag(found[0])


@pytest.fixture(scope="module")
def stamped(tmp_path_factory: pytest.TempPathFactory) -> Iterator[StampedRun]:
    run = StampedRun(tmp_path_factory.mktemp("stamped"))
    with domain_id() as free:
        run.run(int(free))
    yield run


def test_player_and_twin_ran(stamped: StampedRun) -> None:
    assert stamped.count == 4501  # 90 s at 50 Hz and t = 0
    assert stamped.player_rc == 0, stamped.player_output
    assert f"athena play: {stamped.count} messages" in stamped.player_output
    assert stamped.twin_rc == 0, stamped.output


def test_live_node_fed_joint_states_equals_the_replay_on_the_demo_bag(stamped: StampedRun) -> None:
    """Every output sample of the live run equals the replay's at the same stamp, to 1e-9 of the signal's
    range, over the whole demo (the jar fires in it), profiles along the string included."""
    scenario = load_scenario(SCENARIO, live=True)
    replayed = replay_bag(stamped.joint_bag, scenario, params.settings_from(VALUES, scenario))
    assert replayed.inputs_used["surface/winch/velocity"] == 4501 and replayed.inputs_used["surface/hookload"] == 4501
    assert {"firing", "open"} <= {s.jar_state for s in replayed.samples}  # the jar fires: a demanding comparison
    # the tool runs in ~176 ft and lands on the fish at the demo well's bottom.at_depth, held there from then on
    landing = scenario.bottom.at_depth
    assert landing is not None and replayed.samples[0].tool_md < landing - 50.0
    held = [s for s in replayed.samples if s.tool_md >= landing - 1e-6]
    assert held and all(abs(s.tool_md - landing) < 1e-6 for s in replayed.samples if s.stamp_ns >= held[0].stamp_ns)
    expected = {s.stamp_ns: s for s in replayed.samples}
    live_count = 0
    for spec, field in ((topics.DOWNHOLE_TENSION, "downhole_tension"), (topics.HOOKLOAD_PREDICTED, "hookload"),
                        (topics.JAR_FORCE, "jar_force"), (topics.DOWNHOLE_TORQUE, "downhole_torque"),
                        (topics.DOWNHOLE_MD, "tool_md")):
        live = {m.timestamp_ns: float(m.value.data) for m in stamped.recorded if m.topic == spec.bag_name}
        assert sorted(live) == sorted(expected)[:len(live)]
        live_count = len(live)
        scale = max(abs(getattr(s, field)) for s in replayed.samples) or 1.0
        worst = max(abs(live[t] - getattr(expected[t], field)) for t in live)
        assert worst <= 1e-9 * scale, f"{spec.name}: live and replay differ by {worst:g} (scale {scale:g})"
    # 90 s at 50 samples/s, less the last input_delay of clock time (and t = 0 counted)
    assert live_count >= round((90.0 - params.BY_NAME["input_delay"].default) * 50)
    states = {m.timestamp_ns: m.value.data for m in stamped.recorded if m.topic == topics.JAR_STATUS.bag_name}
    assert all(states[t] == expected[t].jar_state for t in states)
    profiles = {m.timestamp_ns: np.asarray(m.value.data) for m in stamped.recorded
                if m.topic == topics.STRING_TENSION.bag_name}
    scale = max(float(np.max(np.abs(s.tension))) for s in replayed.samples)
    assert max(float(np.max(np.abs(profiles[t] - expected[t].tension))) for t in profiles) <= 1e-9 * scale


def test_recorded_joint_states_keep_their_stamps(stamped: StampedRun) -> None:
    """The node records each JointState as received: log time = its reception (/clock) time, the header
    stamp inside unchanged; its diagnostics took every stamp as given (only the first, 1 ms before model
    time 0, was already passed)."""
    source = {header_stamp_ns(m.value) for m in bags.read_bag(stamped.joint_bag)}
    recorded = [(m.timestamp_ns, header_stamp_ns(m.value)) for m in stamped.recorded
                if m.topic == topics.JOINT_STATES.bag_name]
    assert len(recorded) == stamped.count and {h for _, h in recorded} == source
    assert all(stamped.t0 <= log <= stamped.end for log, _ in recorded)  # /clock times: the bag's span
    joints = diagnostic_values(stamped.diagnostics[-1][1], "athena_twin: input surface/joint_states")
    assert joints is not None
    assert (joints["received"], joints["stamps_replaced"], joints["late"]) == (str(stamped.count), "0", "1")
    velocity = diagnostic_values(stamped.diagnostics[-1][1], "athena_twin: input surface/winch/velocity")
    assert velocity is not None and velocity["received"] == str(stamped.count)
