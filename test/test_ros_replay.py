"""Recording and replay over real DDS: athena play → live node (sim time) = athena replay; bags survive signals."""

from __future__ import annotations

import signal
import time
from collections.abc import Iterator
from pathlib import Path
from typing import Any

import numpy as np
import pytest
import yaml
from domain_coordinator import domain_id
from mcap.reader import make_reader
from mcap_ros2.decoder import DecoderFactory
from rosbags.rosbag2 import Reader
from rosbags.rosbag2.errors import ReaderError

from athena_ros import bag as bags
from athena_ros.bag_repair import repair_bag
from athena_ros.replay import replay_bag
from athena_ros.ros.testing import RosPeer, TwinProcess, diagnostic_values
from athena_ros.scenario import load_scenario
from athena_ros.twin import params, topics
from athena_ros.twin.core import TwinSettings

pytestmark = pytest.mark.ros

ROOT = Path(__file__).parents[1]
DATA = ROOT / "test" / "data" / "bags"
SCENARIO = DATA / "scenarios" / "cable_pickup.yaml"
STARTUP = 60.0
SAMPLES = 251  # 2.5 s of bag at 100 samples per second, plus t = 0
#: The live node runs input_delay (0.05 s) behind its clock, so when the clock stops at the bag's end it has
#: stepped 2.45 s: 246 samples.
LIVE_SAMPLES = SAMPLES - round(params.BY_NAME["input_delay"].default * 100)


def _only_bag(directory: Path) -> Path:
    found = [p for p in directory.iterdir() if p.is_dir()]
    assert len(found) == 1, found
    return found[0]


class LiveRun:
    """The twin with use_sim_time fed by ``athena play`` of the committed pickup bag, then stopped."""

    def __init__(self, tmp: Path) -> None:
        self.tmp = tmp
        self.record_dir = tmp / "runs"
        self.samples: list[Any] = []
        self.player_rc: int | None = None
        self.twin_rc: int | None = None
        self.output = ""

    def run(self, domain: int) -> None:
        # max_lag 60 s: a loaded machine delays the model but never makes it skip (the inputs carry their
        # /clock stamps), so the comparison with the replay is exact whatever the load
        values = {"scenario": SCENARIO, "dt": 0.001, "publish_rate": 100.0, "use_sim_time": True,
                  "record": True, "record_dir": self.record_dir, "max_lag": 60.0}
        with TwinProcess(domain, values, log=self.tmp / "twin.log") as twin, RosPeer(domain) as peer:
            self.samples = peer.subscribe(topics.DOWNHOLE_TENSION)
            peer.subscribe(topics.DIAGNOSTICS)
            peer.wait_until(lambda: peer.node.count_subscribers(topics.WINCH_VELOCITY.name) > 0
                            and peer.node.count_subscribers("/clock") > 0, STARTUP, "the twin's subscriptions")
            self.player_rc, self.player_output = peer.play(DATA / "cable_pickup", "--wait", "30", timeout=90.0)
            diagnostics = peer.received[topics.DIAGNOSTICS.name]

            def stepped_to_the_end() -> bool:
                """The model at the stopped clock less input_delay, by its own timing status (every 1 s of
                steady time): a count of samples received over DDS can stay short for good on a loaded
                machine (a reliable keep-last-10 writer replaces samples a slow reader has not taken), while
                the recorded bag, which the tests read, has them all."""
                for _, msg in reversed(diagnostics):
                    found = diagnostic_values(msg, "athena_twin: timing")
                    if found is not None and "model_time_s" in found:
                        return float(found["model_time_s"]) >= (LIVE_SAMPLES - 1) / 100 - 1e-6
                return False

            peer.wait_until(lambda: len(self.samples) >= LIVE_SAMPLES or stepped_to_the_end(), 60.0,
                            f"{LIVE_SAMPLES} output samples (model time {(LIVE_SAMPLES - 1) / 100:g} s)")
            self.twin_rc = twin.stop(signal.SIGINT)
            self.output = twin.output()
        self.bag = _only_bag(self.record_dir)


@pytest.fixture(scope="module")
def live_run(tmp_path_factory: pytest.TempPathFactory) -> Iterator[LiveRun]:
    run = LiveRun(tmp_path_factory.mktemp("live"))
    with domain_id() as free:
        run.run(int(free))
    yield run


def test_play_publishes_every_message(live_run: LiveRun) -> None:
    assert live_run.player_rc == 0, live_run.player_output
    assert "athena play: 502 messages" in live_run.player_output
    assert live_run.twin_rc == 0, live_run.output


def test_live_node_with_sim_time_matches_the_offline_replay(live_run: LiveRun) -> None:
    """Same bag, same core: every output sample of the live run equals the replay's at the same stamp."""
    recorded = bags.read_bag(live_run.bag)
    replayed = replay_bag(DATA / "cable_pickup", load_scenario(SCENARIO, live=True),
                          TwinSettings(dt=0.001, publish_interval=0.01))
    expected = {s.stamp_ns: s for s in replayed.samples}
    for spec, field in ((topics.DOWNHOLE_TENSION, "downhole_tension"), (topics.HOOKLOAD_PREDICTED, "hookload")):
        live = {m.timestamp_ns: m.value.data for m in recorded if m.topic == spec.bag_name}
        assert len(live) == LIVE_SAMPLES and sorted(live) == sorted(expected)[:LIVE_SAMPLES]
        scale = max(abs(getattr(s, field)) for s in replayed.samples)
        worst = max(abs(live[t] - getattr(expected[t], field)) for t in live)
        assert worst <= 1e-9 * scale, f"{spec.name}: live and replay differ by {worst} N"
    profile = {m.timestamp_ns: np.asarray(m.value.data) for m in recorded if m.topic == topics.STRING_TENSION.bag_name}
    assert all(np.array_equal(profile[t], expected[t].tension) for t in profile)


def test_recorded_bag_reads_back_with_rosbags_and_mcap(live_run: LiveRun) -> None:
    """Types, counts (metadata = rosbags = mcap), and stamps: outputs on the 10 ms model grid in bag time,
    inputs at the /clock time they were received."""
    info = yaml.safe_load((live_run.bag / "metadata.yaml").read_text())["rosbag2_bagfile_information"]
    meta_counts = {t["topic_metadata"]["name"]: t["message_count"] for t in info["topics_with_message_count"]}
    meta_types = {t["topic_metadata"]["name"]: t["topic_metadata"]["type"] for t in info["topics_with_message_count"]}
    for spec in topics.ALL_TOPICS:
        assert meta_types[spec.bag_name] == spec.msgtype
    with Reader(live_run.bag) as reader:
        rosbags_counts = {c.topic: c.msgcount for c in reader.connections}
        stamps: dict[str, list[int]] = {}
        store = bags.typestore()
        for connection, stamp, raw in reader.messages():
            stamps.setdefault(connection.topic, []).append(stamp)
            store.deserialize_cdr(raw, connection.msgtype)
    assert rosbags_counts == meta_counts
    with next(live_run.bag.glob("*.mcap")).open("rb") as stream:
        reader_mcap = make_reader(stream, decoder_factories=[DecoderFactory()])
        mcap_counts: dict[str, int] = {}
        for schema, channel, _, decoded in reader_mcap.iter_decoded_messages():
            mcap_counts[channel.topic] = mcap_counts.get(channel.topic, 0) + 1
            assert schema is not None and schema.name == meta_types[channel.topic] and decoded is not None
    assert {k: v for k, v in mcap_counts.items()} == {k: v for k, v in meta_counts.items() if v}
    t0 = bags.read_bag(DATA / "cable_pickup")[0].timestamp_ns
    tension = stamps["/downhole/tension"]
    assert tension[0] == t0 and np.all(np.diff(tension) == 10_000_000)
    velocity = stamps["/surface/winch/velocity"]
    assert meta_counts["/surface/winch/velocity"] == 251
    assert t0 <= velocity[0] and velocity[-1] <= t0 + 2_500_000_000
    assert meta_counts["/string/md"] == 1 and meta_counts["/diagnostics"] >= 1


def test_sigterm_mid_run_leaves_a_valid_bag(tmp_path: Path) -> None:
    with domain_id() as free:
        domain = int(free)
        params = {"scenario": SCENARIO, "record": True, "record_dir": tmp_path}
        with TwinProcess(domain, params, log=tmp_path / "twin.log") as twin, RosPeer(domain) as peer:
            diagnostics = peer.subscribe(topics.DIAGNOSTICS)
            peer.wait_for_subscribers([topics.WINCH_VELOCITY], STARTUP)
            peer.wait_until(lambda: len(diagnostics) >= 2, 20.0, "two diagnostics",
                            every=lambda: peer.publish_float(topics.WINCH_VELOCITY, -1.0))
            rc = twin.stop(signal.SIGTERM)
            assert rc == 0, twin.output()
    bag = _only_bag(tmp_path)
    with Reader(bag) as reader:
        counts = {c.topic: c.msgcount for c in reader.connections}
    assert counts["/surface/winch/velocity"] > 10 and counts["/downhole/tension"] > 50
    assert len(bags.read_bag(bag)) == sum(counts.values())


def test_killed_node_leaves_the_recording_readable_up_to_the_last_flush(tmp_path: Path) -> None:
    with domain_id() as free:
        domain = int(free)
        params = {"scenario": SCENARIO, "record": True, "record_dir": tmp_path}
        with TwinProcess(domain, params, log=tmp_path / "twin.log") as twin, RosPeer(domain) as peer:
            diagnostics = peer.subscribe(topics.DIAGNOSTICS)
            # five at ~1 Hz: the first is ~4 s older than the kill, beyond what a kill may lose (below), so it
            # must be on disk (with three it was ~2 s old: exactly the loss window, a race)
            peer.wait_until(lambda: len(diagnostics) >= 5, STARTUP, "five diagnostics")
            header = diagnostics[-1][1].header.stamp
            seen = header.sec + header.nanosec / bags.NS  # the node's clock when it wrote its last diagnostics seen
            killed_at = time.time()
            assert twin.stop(signal.SIGKILL) == -signal.SIGKILL
    bag = _only_bag(tmp_path)
    scan = bags.scan_bag(bag)
    assert scan.problem is None  # the recorder ends the file validly at every commit (bag.py, BagWriter)
    try:  # rosbags reads it as is unless a message came later than the reorder window
        with Reader(bag) as reader:
            assert sum(1 for _ in reader.messages()) == len(scan.messages)
    except ReaderError as error:  # a starved node wrote one more than the window late (bag.py "Order"): mcap's
        # reader and ours read it; rosbags after ``athena bag repair``, with every message
        assert "not in timestamp order" in str(error)
        report = repair_bag(bag, tmp_path / "repaired")
        with Reader(report.output) as reader:
            assert sum(1 for _ in reader.messages()) == len(scan.messages) == report.messages
    last = max(m.timestamp_ns for m in scan.messages) / bags.NS
    # lost: what waited for its commit, at most flush_interval (1 s) + reorder_window (1 s) of the node's own
    # clock before its last write (bag.py, BagWriter), plus the recorder thread's RECORD_PERIOD (0.05 s,
    # twin/realtime.py), measured from what the node wrote, not from the test's
    # wall clock (a loaded machine may starve the node for seconds before the kill, losing nothing)
    assert seen - 2.5 < last <= killed_at
    assert sum(m.topic == "/diagnostics" for m in scan.messages) >= 1
