"""A run-in through the live node over real DDS (issue 10): ``athena play`` of ``athena simulate``'s
``run/`` bag of a wireline run-in → the node with sim time; its recorded ``downhole/md`` (tool depth)
and hook load equal ``athena replay``'s of the same bag at every stamp (and so the simulation's:
test_replay_moving.py), and its ``string/md`` is republished for every new node count.  Private
domain, graph conditions and deadlines, no fixed sleeps."""

from __future__ import annotations

import signal
from collections.abc import Iterator
from pathlib import Path

import numpy as np
import pytest
from domain_coordinator import domain_id
from test_replay_moving import write_run_in

from athena_ros import bag as bags
from athena_ros.replay import replay_bag
from athena_ros.ros.testing import RosPeer, TwinProcess
from athena_ros.scenario import load_scenario
from athena_ros.simulate import simulate
from athena_ros.twin import params, topics
from athena_ros.twin.core import TwinSettings
from athena_ros.twin.messages import write_simulation_bag

pytestmark = pytest.mark.ros

STARTUP = 60.0
RATE = 100.0  # samples per second of model time (the bag's output interval, 10 ms)


class MovingRun:
    """The twin (sim time, recording) fed by ``athena play`` of a simulated run-in's bag, then stopped."""

    def __init__(self, tmp: Path) -> None:
        self.tmp = tmp
        self.scenario = write_run_in(tmp)
        self.result = simulate(load_scenario(self.scenario))
        self.bag = write_simulation_bag(self.result, tmp / "run")
        self.record_dir = tmp / "runs"

    def run(self, domain: int) -> None:
        values = {"scenario": self.scenario, "dt": 0.001, "publish_rate": RATE, "use_sim_time": True,
                  "record": True, "record_dir": self.record_dir, "max_lag": 60.0}
        # the node runs input_delay behind its clock: when the clock stops it has stepped that much less
        self.expected = self.result.time.size - round(params.BY_NAME["input_delay"].default * RATE)
        with TwinProcess(domain, values, log=self.tmp / "twin.log") as twin, RosPeer(domain) as peer:
            tool = peer.subscribe(topics.DOWNHOLE_MD)
            peer.wait_until(lambda: peer.node.count_subscribers(topics.WINCH_VELOCITY.name) > 0
                            and peer.node.count_subscribers("/clock") > 0, STARTUP, "the twin's subscriptions")
            self.player_rc, self.player_output = peer.play(self.bag, "--wait", "30", timeout=120.0)
            peer.wait_until(lambda: len(tool) >= self.expected, 60.0, f"{self.expected} downhole/md samples")
            self.twin_rc = twin.stop(signal.SIGINT)
            self.output = twin.output()
        found = [p for p in self.record_dir.iterdir() if p.is_dir()]
        assert len(found) == 1, found
        self.recorded = bags.read_bag(found[0])


@pytest.fixture(scope="module")
def moving(tmp_path_factory: pytest.TempPathFactory) -> Iterator[MovingRun]:
    run = MovingRun(tmp_path_factory.mktemp("moving"))
    with domain_id() as free:
        run.run(int(free))
    yield run


def test_live_run_in_gives_the_replays_tool_depth_and_hook_load(moving: MovingRun) -> None:
    """Every live sample (by stamp) equals the replay's to 1e-9: downhole/md and the predicted hook load;
    the tool went down by the simulation's travel."""
    assert moving.player_rc == 0, moving.player_output
    assert moving.twin_rc == 0, moving.output
    replayed = replay_bag(moving.bag, load_scenario(moving.scenario, live=True),
                          TwinSettings(dt=0.001, publish_interval=1.0 / RATE))
    expected = {s.stamp_ns: s for s in replayed.samples}
    for spec, field in ((topics.DOWNHOLE_MD, "tool_md"), (topics.HOOKLOAD_PREDICTED, "hookload")):
        live = {m.timestamp_ns: m.value.data for m in moving.recorded if m.topic == spec.bag_name}
        assert len(live) == moving.expected and sorted(live) == sorted(expected)[: moving.expected]
        scale = max(abs(getattr(s, field)) for s in replayed.samples)
        worst = max(abs(live[t] - getattr(expected[t], field)) for t in live)
        assert worst <= 1e-9 * scale, f"{spec.name}: live and replay differ by {worst}"
    tool = [m.value.data for m in moving.recorded if m.topic == topics.DOWNHOLE_MD.bag_name]
    simulated = moving.result["tool_md"][: len(tool)]
    assert tool[-1] - tool[0] == pytest.approx(float(simulated[-1] - simulated[0]), abs=1e-6)
    assert tool[-1] - tool[0] > 4.0


def test_live_string_md_follows_the_node_count(moving: MovingRun) -> None:
    """string/md at the start and again whenever nodes entered: every string/tension profile is as long
    as the string/md before it, and there is more than one node count in the run."""
    current = None
    sizes = []
    for m in moving.recorded:
        if m.topic == topics.STRING_MD.bag_name:
            current = len(m.value.data)
            sizes.append(current)
        elif m.topic == topics.STRING_TENSION.bag_name:
            assert len(m.value.data) == current
    assert len(sizes) >= 2 and len(set(sizes)) >= 2, sizes
    assert np.all(np.diff(sizes) > 0)  # a run-in only adds nodes
