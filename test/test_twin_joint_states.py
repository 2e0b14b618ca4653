"""surface/joint_states without ROS: a sensor_msgs/JointState as the twin's inputs, and its replay.

* :func:`joint_state_inputs` maps joints ``winch`` / ``top_drive`` and their fields to the inputs,
  with missing arrays and joints allowed, NaN ignored, malformed arrays and unknown joints reported,
  and the depth counter taking precedence over the winch velocity;
* :func:`effective_stamp` keeps the header stamp unless it is unset or beyond the clock skew limit;
* a JointState bag made from a committed Float64 bag (same stamps) replays to the very same samples,
  and header stamps, not bag times, decide when an input takes effect.
"""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest

from athena_ros import bag as bags
from athena_ros.replay import replay_bag
from athena_ros.scenario import load_scenario
from athena_ros.twin import topics
from athena_ros.twin.core import NS, InputKind, TwinSettings
from athena_ros.twin.joint_states import (
    MAX_STAMP_AHEAD,
    effective_stamp,
    joint_state,
    joint_state_bag,
    joint_state_inputs,
)

DATA = Path(__file__).parents[1] / "test" / "data" / "bags"
T = 1_704_067_200 * NS


def test_fields_map_to_inputs() -> None:
    msg = joint_state(T, {"winch": {"velocity": -1.5, "effort": 2.0e4}, "top_drive": {"velocity": 10.0,
                                                                                      "effort": 800.0}})
    found = joint_state_inputs(msg)
    assert found.stamp_ns == T
    assert dict(found.values) == {InputKind.WINCH_VELOCITY: -1.5, InputKind.HOOKLOAD: 2.0e4,
                                  InputKind.TOP_DRIVE_SPEED: 10.0, InputKind.TORQUE: 800.0}
    assert found.unknown == () and found.problems == ()


def test_missing_arrays_and_joints_and_nan_entries_are_no_values() -> None:
    """Only the winch's effort given (position and velocity arrays empty); the top drive's NaN velocity
    (a field it does not report) is ignored; an unknown joint is listed, never taken."""
    msg = joint_state(T, {"winch": {"effort": 1.0e4}, "top_drive": {"effort": math.nan}, "crown": {"effort": 5.0}})
    assert len(msg.position) == 0 and len(msg.velocity) == 0
    found = joint_state_inputs(msg)
    assert dict(found.values) == {InputKind.HOOKLOAD: 1.0e4}
    assert found.unknown == ("crown",)
    empty = joint_state_inputs(joint_state(T, {}))
    assert empty.values == () and empty.problems == ()


def test_infinite_values_are_passed_on_to_be_rejected() -> None:
    found = joint_state_inputs(joint_state(T, {"winch": {"velocity": math.inf}}))
    assert dict(found.values) == {InputKind.WINCH_VELOCITY: math.inf}


def test_an_array_of_the_wrong_length_is_ignored_whole() -> None:
    msg = joint_state(T, {"winch": {"velocity": -1.0, "effort": 3.0e4}, "top_drive": {"velocity": 2.0}})
    msg.effort = np.array([3.0e4], dtype=np.float64)  # 1 entry for 2 names
    found = joint_state_inputs(msg)
    assert dict(found.values) == {InputKind.WINCH_VELOCITY: -1.0, InputKind.TOP_DRIVE_SPEED: 2.0}
    assert found.problems == ("effort has 1 entries for 2 names: ignored",)


def test_the_depth_counter_takes_precedence_over_the_winch_velocity() -> None:
    both = joint_state_inputs(joint_state(T, {"winch": {"position": 1500.0, "velocity": -1.0}}))
    assert dict(both.values) == {InputKind.WINCH_POSITION: 1500.0}
    counter_nan = joint_state_inputs(joint_state(T, {"winch": {"position": math.nan, "velocity": -1.0}}))
    assert dict(counter_nan.values) == {InputKind.WINCH_VELOCITY: -1.0}


def test_the_stamp_is_the_header_unless_unset_or_too_far_ahead() -> None:
    assert effective_stamp(T, T + 5 * NS) == (T, None)  # late: kept (the twin counts it)
    assert effective_stamp(T + NS // 2, T) == (T + NS // 2, None)  # ahead, within the limit
    stamp, why = effective_stamp(0, T)
    assert stamp == T and why is not None and "unset" in why
    ahead = T + round(MAX_STAMP_AHEAD * NS) + 1
    stamp, why = effective_stamp(ahead, T)
    assert stamp == T and why is not None and "ahead of the clock" in why


@pytest.mark.ros
def test_rclpy_messages_read_alike() -> None:
    """The node hands over rclpy messages (array.array fields): the same inputs."""
    from rclpy.serialization import deserialize_message
    from sensor_msgs.msg import JointState

    msg = joint_state(T + 7, {"winch": {"velocity": -0.5, "effort": 1.2e4}})
    raw = bytes(bags.typestore().serialize_cdr(msg, topics.JOINT_STATE))
    assert joint_state_inputs(deserialize_message(raw, JointState)) == joint_state_inputs(msg)


@pytest.mark.parametrize(("name", "dt", "publish"), [("cable_pickup", 0.001, 0.01), ("cable_pickup", 0.0005, 0.01),
                                                     ("topdrive_bit_stick", 0.001, 0.01)])
def test_a_joint_state_bag_replays_as_its_float64_source(tmp_path: Path, name: str, dt: float,
                                                         publish: float) -> None:
    """The committed Float64 bag and its JointState copy (same stamps): every sample identical, the measured
    signal compared alike."""
    copy = tmp_path / "joint_states"
    count = joint_state_bag(DATA / name, copy)
    scenario = load_scenario(DATA / "scenarios" / f"{name}.yaml", live=True)
    settings = TwinSettings(dt=dt, publish_interval=publish)
    source = replay_bag(DATA / name, scenario, settings)
    stamped = replay_bag(copy, scenario, settings)
    assert count == len(source.samples) and len(stamped.samples) == len(source.samples)
    for a, b in zip(source.samples, stamped.samples, strict=True):
        assert a.stamp_ns == b.stamp_ns and a.hookload == b.hookload and a.surface_torque == b.surface_torque
        assert np.array_equal(a.tension, b.tension) and np.array_equal(a.torque, b.torque)
    assert source.inputs_used == stamped.inputs_used
    assert [c.as_dict() for c in source.comparisons] == [c.as_dict() for c in stamped.comparisons]


def _pickup_bag(path: Path, latency_ns: int = 0, *, joint_states: bool = False) -> Path:
    """Winch velocity at 100 Hz stamped T + k·10 ms: 0.1 s at rest, then 1.5 s of pick-up at 300 ft/min,
    each written ``latency_ns`` after its stamp, as Float64 (stamp = log time) or as JointStates (stamp in
    the header).  A first message on another topic at T makes model time 0 the same in every bag."""
    with bags.BagWriter(path, flush_interval=math.inf) as bag:
        bag.add_topics([topics.WINCH_VELOCITY, topics.JOINT_STATES, topics.ALARMS])
        bag.write(topics.ALARMS.bag_name, T, bags.string("start"))
        for k in range(161):
            velocity = 0.0 if k < 10 else -1.524
            stamp = T + k * 10_000_000
            if joint_states:
                bag.write(topics.JOINT_STATES.bag_name, stamp + latency_ns,
                          joint_state(stamp, {"winch": {"velocity": velocity}}))
            else:
                bag.write(topics.WINCH_VELOCITY.bag_name, stamp + latency_ns, bags.float64(velocity))
    return path


def test_header_stamps_not_bag_times_decide_when_inputs_take_effect(tmp_path: Path) -> None:
    """The same pick-up as JointStates received 3 ms after their stamps (log time = stamp + 3 ms) replays
    to the samples of the Float64 source (inputs at their stamps) exactly: each input took effect at its
    header stamp.  The Float64 inputs at those late log times (stamped on arrival) take effect 3 ms later:
    the hook load differs by hundreds of newtons."""
    scenario = load_scenario(DATA / "scenarios" / "cable_pickup.yaml", live=True)
    settings = TwinSettings(dt=0.001, publish_interval=0.001)
    source = replay_bag(_pickup_bag(tmp_path / "source"), scenario, settings).samples
    stamped = replay_bag(_pickup_bag(tmp_path / "late", 3_000_000, joint_states=True), scenario, settings).samples
    on_arrival = replay_bag(_pickup_bag(tmp_path / "arrival", 3_000_000), scenario, settings).samples
    assert len(source) == 1601 and len(stamped) == len(on_arrival) == 1604  # the late bags end 3 ms later
    for a, b in zip(source, stamped, strict=False):
        assert a.stamp_ns == b.stamp_ns and a.hookload == b.hookload and np.array_equal(a.tension, b.tension)
    assert max(abs(a.hookload - b.hookload) for a, b in zip(source, on_arrival, strict=False)) > 100.0
