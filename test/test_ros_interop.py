"""Interoperability over Fast DDS: integer values for double parameters, best-effort and reliable
publishers of the measured inputs, and publishers that cannot reach the twin shown in ``/diagnostics``.

One twin (wall time, no recording) in a domain of its own, started with integers for double
parameters (``publish_rate: 50`` in its params file, ``-p max_lag:=2``) and with its
``surface/torque`` subscription made reliable through ``qos_overrides`` (what an integrator who
wants reliable delivery sets), so that a best-effort torque publisher is one that cannot match.
Every wait has a deadline; nothing sleeps a fixed time.
"""

from __future__ import annotations

from collections.abc import Iterator
from pathlib import Path
from typing import Any

import pytest
from domain_coordinator import domain_id

from athena_ros.ros.testing import RosPeer, TwinProcess, diagnostic_level, diagnostic_message, diagnostic_values
from athena_ros.twin import topics

pytestmark = pytest.mark.ros

ROOT = Path(__file__).parents[1]
SCENARIO = ROOT / "test" / "data" / "bags" / "scenarios" / "cable_pickup.yaml"
STARTUP = 60.0
WAIT = 20.0
TORQUE_RELIABILITY = "qos_overrides./surface/torque.subscription.reliability"
OK, ERROR = 0, 2


@pytest.fixture(scope="module")
def twin(tmp_path_factory: pytest.TempPathFactory) -> Iterator[tuple[TwinProcess, RosPeer]]:
    tmp = tmp_path_factory.mktemp("interop")
    params = tmp / "params.yaml"
    params.write_text("athena_twin:\n  ros__parameters:\n"
                      f"    scenario: {SCENARIO}\n    publish_rate: 50\n    input_timeout: 2\n    record: false\n")
    with domain_id() as free:
        domain = int(free)
        with TwinProcess(domain, {"max_lag": 2, TORQUE_RELIABILITY: "reliable"}, params_file=params,
                         log=tmp / "twin.log") as node, RosPeer(domain) as peer:
            peer.subscribe(topics.DIAGNOSTICS)
            peer.wait_for_subscribers([topics.HOOKLOAD_MEASURED], STARTUP)
            yield node, peer
            assert node.running, node.output()


def _latest(peer: RosPeer) -> Any:
    diagnostics = peer.received[topics.DIAGNOSTICS.name]
    return diagnostics[-1][1] if diagnostics else None


def _input(peer: RosPeer, spec: topics.TopicSpec) -> dict[str, str]:
    msg = _latest(peer)
    values = diagnostic_values(msg, f"athena_twin: input {spec.name}") if msg is not None else None
    return values or {}


def test_integer_values_for_double_parameters(twin: tuple[TwinProcess, RosPeer]) -> None:
    """``publish_rate: 50`` (params file), ``-p max_lag:=2`` and a run-time set of ``publish_rate`` to 20
    (an integer) are the doubles 50.0, 2.0 and 20.0; a text for a double is still refused."""
    from rcl_interfaces.msg import ParameterType
    from rclpy.parameter import Parameter
    from rclpy.parameter_client import AsyncParameterClient

    _, peer = twin
    client = AsyncParameterClient(peer.node, "athena_twin")
    assert client.wait_for_services(timeout_sec=STARTUP)
    names = ["publish_rate", "input_timeout", "max_lag", TORQUE_RELIABILITY]
    got = peer.result(client.get_parameters(names)).values
    assert [v.type for v in got[:3]] == [ParameterType.PARAMETER_DOUBLE] * 3
    assert [v.double_value for v in got[:3]] == [50.0, 2.0, 2.0]
    assert got[3].string_value == "reliable"
    results = peer.result(client.set_parameters([Parameter("publish_rate", value=20)])).results
    assert results[0].successful, results[0].reason
    after = peer.result(client.get_parameters(["publish_rate"])).values[0]
    assert (after.type, after.double_value) == (ParameterType.PARAMETER_DOUBLE, 20.0)
    refused = peer.result(client.set_parameters([Parameter("publish_rate", value="fast")])).results
    assert not refused[0].successful
    assert peer.result(client.get_parameters(["publish_rate"])).values[0].double_value == 20.0


def test_best_effort_and_reliable_hookload_publishers_are_received(twin: tuple[TwinProcess, RosPeer]) -> None:
    """A sensor-data (best-effort) publisher and a reliable one on surface/hookload both reach the
    twin, and so does a best-effort JointState; none of them is reported as unmatched."""
    from rclpy.qos import qos_profile_sensor_data
    from sensor_msgs.msg import JointState
    from std_msgs.msg import Float64

    from athena_ros.ros.node import qos_profile
    from athena_ros.twin.topics import QosKind

    _, peer = twin
    best_effort = peer.node.create_publisher(Float64, topics.HOOKLOAD_MEASURED.name, qos_profile_sensor_data)
    reliable = peer.node.create_publisher(Float64, topics.HOOKLOAD_MEASURED.name, qos_profile(QosKind.RELIABLE))
    joints = peer.node.create_publisher(JointState, topics.JOINT_STATES.name, qos_profile_sensor_data)
    for publisher, value in ((best_effort, 11_000.0), (reliable, 22_000.0)):
        peer.wait_until(lambda: publisher.get_subscription_count() > 0, STARTUP,  # noqa: B023
                        f"the twin to match the {value:g} N publisher")
        peer.wait_until(lambda: _input(peer, topics.HOOKLOAD_MEASURED).get("value") == f"{value:g}", WAIT,  # noqa: B023
                        f"the twin to take {value:g} N", every=lambda: publisher.publish(Float64(data=value)))  # noqa: B023

    def joint_state() -> None:
        msg = JointState(name=["winch"], effort=[33_000.0])
        msg.header.stamp = peer.node.get_clock().now().to_msg()
        joints.publish(msg)

    peer.wait_until(lambda: _input(peer, topics.HOOKLOAD_MEASURED).get("value") == "33000", WAIT,
                    "the twin to take the JointState's hook load", every=joint_state)
    assert int(_input(peer, topics.JOINT_STATES).get("received", "0")) >= 1
    assert diagnostic_level(_latest(peer), "athena_twin: input surface/hookload") == OK
    assert _input(peer, topics.HOOKLOAD_MEASURED).get("unmatched_publishers", "0") == "0"


def test_publishers_that_cannot_reach_the_twin_show_in_diagnostics(twin: tuple[TwinProcess, RosPeer]) -> None:
    """A best-effort publisher on the (reliable, by qos_overrides) surface/torque subscription, and a
    std_msgs/String publisher on surface/winch/position: both inputs turn ERROR, naming the cause."""
    from rclpy.qos import qos_profile_sensor_data
    from std_msgs.msg import Float64, String

    _, peer = twin
    torque = peer.node.create_publisher(Float64, topics.TORQUE_MEASURED.name, qos_profile_sensor_data)
    wrong_type = peer.node.create_publisher(String, topics.WINCH_POSITION.name, qos_profile_sensor_data)

    def reported() -> bool:
        msg = _latest(peer)
        return (msg is not None
                and diagnostic_level(msg, "athena_twin: input surface/torque") == ERROR
                and diagnostic_level(msg, "athena_twin: input surface/winch/position") == ERROR)

    def send() -> None:
        torque.publish(Float64(data=500.0))
        wrong_type.publish(String(data="1500 m"))

    peer.wait_until(reported, WAIT, "both inputs to report their unmatched publishers", every=send, period=0.2)
    msg = _latest(peer)
    text = diagnostic_message(msg, "athena_twin: input surface/torque") or ""
    assert "1 publisher cannot reach the twin" in text and "QoS incompatible" in text and "athena_test_peer" in text
    values = _input(peer, topics.TORQUE_MEASURED)
    assert values["unmatched_publishers"] == "1" and values["received"] == "0"
    position = diagnostic_message(msg, "athena_twin: input surface/winch/position") or ""
    assert "publishes std_msgs/msg/String, not std_msgs/msg/Float64" in position
    # the middleware's own event, once it has fired (Fast DDS reports it on discovery)
    peer.wait_until(lambda: int(_input(peer, topics.TORQUE_MEASURED).get("incompatible_qos_events", "0")) >= 1,
                    WAIT, "the incompatible-QoS event")
    assert _input(peer, topics.TORQUE_MEASURED)["last_incompatible_policy"] == "reliability"
    peer.node.destroy_publisher(torque)
    peer.node.destroy_publisher(wrong_type)
    peer.wait_until(lambda: diagnostic_level(_latest(peer), "athena_twin: input surface/torque") == OK, WAIT,
                    "surface/torque to be OK once the publisher is gone")
