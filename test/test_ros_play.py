"""``athena play`` over real DDS (Fast DDS, a domain of its own): namespace and remapping, the end of ``/clock``.

The player runs as its own process (``python -m athena_ros.ros.player``); a peer on a private context
subscribes to the names the arguments should give and waits on graph conditions and message counts,
never on fixed sleeps, and asserts no timing.
"""

from __future__ import annotations

import subprocess
import sys
from collections.abc import Iterator
from pathlib import Path
from typing import Any

import pytest
from domain_coordinator import domain_id

from athena_ros import bag as bags
from athena_ros.cli import main as athena
from athena_ros.ros.node import qos_profile
from athena_ros.ros.testing import RosPeer, ros_environment
from athena_ros.twin import topics
from athena_ros.twin.topics import QosKind

pytestmark = pytest.mark.ros

DATA = Path(__file__).parent / "data" / "bags"
PICKUP = DATA / "cable_pickup"


@pytest.fixture
def domain() -> Iterator[int]:
    with domain_id() as free:
        yield int(free)


def test_play_with_a_namespace_and_a_remap_publishes_under_them(domain: int, tmp_path: Path) -> None:
    """``athena play BAG --topics surface/winch/velocity surface/hookload --ros-args -r __ns:=/rig1
    -r surface/hookload:=hookload_raw``: every recorded winch velocity (with its value) arrives on
    ``/rig1/surface/winch/velocity`` and every hook load on ``/rig1/hookload_raw``; the player's node is
    ``/rig1/athena_player``."""
    from std_msgs.msg import Float64

    recorded = {name: [m.value.data for m in bags.read_bag(PICKUP, topics=[name])]
                for name in (topics.WINCH_VELOCITY.bag_name, topics.HOOKLOAD_MEASURED.bag_name)}
    assert all(len(v) == 251 for v in recorded.values())
    with RosPeer(domain) as peer:
        got: dict[str, list[float]] = {"/rig1/surface/winch/velocity": [], "/rig1/hookload_raw": []}
        for name, store in got.items():
            peer.node.create_subscription(Float64, name, lambda msg, s=store: s.append(msg.data),
                                          qos_profile(QosKind.RELIABLE))
        player = subprocess.Popen(
            [sys.executable, "-m", "athena_ros.ros.player", str(PICKUP), "--no-clock", "--rate", "1", "--wait", "60",
             "--topics", "surface/winch/velocity", "surface/hookload",
             "--ros-args", "-r", "__ns:=/rig1", "-r", "surface/hookload:=hookload_raw"],
            env=ros_environment(domain), stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True,
        )
        try:
            nodes: list[tuple[str, str]] = []

            def player_seen() -> bool:
                nodes[:] = peer.node.get_node_names_and_namespaces()
                return ("athena_player", "/rig1") in nodes or player.poll() is not None

            peer.wait_until(player_seen, 60.0, "the player's node in the graph")
            assert ("athena_player", "/rig1") in nodes, (nodes, player.poll())
            peer.wait_until(lambda: player.poll() is not None, 120.0, "athena play to finish")
            peer.wait_until(lambda: all(len(v) == 251 for v in got.values()), 30.0, "all 2 × 251 messages")
        finally:
            if player.poll() is None:
                player.kill()
            output: Any = player.communicate()[0]
        assert player.returncode == 0, output
        assert "athena play: 502 messages" in output
        assert got["/rig1/surface/winch/velocity"] == recorded[topics.WINCH_VELOCITY.bag_name]
        assert got["/rig1/hookload_raw"] == recorded[topics.HOOKLOAD_MEASURED.bag_name]


@pytest.mark.parametrize("ros_args", [["-r", "no_separator"], ["-r", ":=/rig1"], ["--remap"], ["-p", "x"],
                                      ["-r", "__ns:=not a namespace"]])
def test_bad_ros_arguments_are_one_line_and_exit_2(ros_args: list[str], domain: int) -> None:
    """What rcl would refuse, as the player's process prints it: one line naming the problem, exit 2, no
    traceback and no rcl log line."""
    done = subprocess.run(
        [sys.executable, "-m", "athena_ros.ros.player", str(PICKUP), "--no-clock", "--wait", "0", "--ros-args",
         *ros_args], env=ros_environment(domain), capture_output=True, text=True, timeout=120)
    lines = [line for line in (done.stdout + done.stderr).splitlines() if line.strip()]
    assert done.returncode == 2, lines
    assert len(lines) == 1 and lines[0].startswith("athena play: error: ") and "Traceback" not in lines[0], lines


def test_athena_play_passes_ros_args_through(capsys: pytest.CaptureFixture[str]) -> None:
    """``athena play BAG ... --ros-args ...`` (the athena command): the same check, in process."""
    assert athena(["play", str(PICKUP), "--no-clock", "--wait", "0", "--ros-args", "-r", "no_separator"]) == 2
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1 and "a remapping is FROM:=TO" in err


def test_the_last_clock_is_held_at_the_end(domain: int) -> None:
    """The bag's last time goes out on ``/clock`` again and again at the end (player.END_HOLD), so that a
    best-effort reader that lost it still gets it (a sim-time twin would otherwise stop short of the end)."""
    from rclpy.qos import qos_profile_sensor_data
    from rosgraph_msgs.msg import Clock

    recorded = bags.read_bag(PICKUP)
    last_ns = max(m.timestamp_ns for m in recorded)
    with RosPeer(domain) as peer:
        for spec in topics.ALL_TOPICS:  # the player waits for a subscriber on every topic it plays
            if spec.bag_name in {m.topic for m in recorded}:
                peer.subscribe(spec)
        stamps: list[int] = []
        peer.node.create_subscription(Clock, "/clock", lambda m: stamps.append(m.clock.sec * bags.NS + m.clock.nanosec),
                                      qos_profile_sensor_data)
        rc, output = peer.play(PICKUP, "--rate", "5", "--wait", "60", timeout=120.0)
        assert rc == 0, output
        peer.wait_until(lambda: stamps.count(last_ns) >= 3, 10.0, "the held last /clock")
    assert max(stamps) == last_ns  # held at the end, never beyond it


def test_the_node_splits_its_recording_and_records_its_scenario(domain: int, tmp_path: Path) -> None:
    """The twin (sim time, ``record_max_duration:=1.0``) fed by ``athena play`` of the 2.5 s pickup bag: its
    recording is NAME_0.mcap … NAME_k.mcap (k ≥ 2), every file listed in metadata.yaml with counts adding up
    to the bag's (which rosbags reads whole), each carrying the scenario; ``athena replay`` of the
    recording without --scenario uses that scenario."""
    import yaml
    from rosbags.rosbag2 import Reader

    from athena_ros.ros.testing import TwinProcess

    scenario = DATA / "scenarios" / "cable_pickup.yaml"
    values = {"scenario": scenario, "dt": 0.001, "publish_rate": 100.0, "use_sim_time": True, "record": True,
              "record_dir": tmp_path / "runs", "record_max_duration": 1.0, "max_lag": 60.0}
    with TwinProcess(domain, values, log=tmp_path / "twin.log") as twin, RosPeer(domain) as peer:
        peer.wait_until(lambda: peer.node.count_subscribers(topics.WINCH_VELOCITY.name) > 0
                        and peer.node.count_subscribers("/clock") > 0, 60.0, "the twin's subscriptions")
        done = subprocess.run([sys.executable, "-m", "athena_ros.ros.player", str(PICKUP), "--wait", "30"],
                              env=ros_environment(domain), capture_output=True, text=True, timeout=120)
        assert done.returncode == 0, done.stdout + done.stderr
        assert twin.stop() == 0, twin.output()
    (bag,) = [p for p in (tmp_path / "runs").iterdir() if p.is_dir()]
    info = yaml.safe_load((bag / "metadata.yaml").read_text())["rosbag2_bagfile_information"]
    names = [f"{bag.name}_{k}.mcap" for k in range(len(info["relative_file_paths"]))]
    assert info["relative_file_paths"] == names and len(names) >= 3
    assert sorted(p.name for p in bag.glob("*.mcap")) == sorted(names)
    assert sum(f["message_count"] for f in info["files"]) == info["message_count"] > 500
    with Reader(bag) as reader:
        assert sum(1 for _ in reader.messages()) == info["message_count"]
    record = bags.recorded_scenario(bag)
    assert record is not None and record.text == scenario.read_text()
    assert athena(["replay", str(bag), "--out", str(tmp_path / "replayed"), "--no-plots", "--publish-rate", "100"]) == 0
