"""The live view: the node's embedded Foxglove WebSocket server, read by a real protocol client.

The client (``websockets``) speaks the Foxglove WebSocket protocol as the app
does: subprotocol ``foxglove.sdk.v1`` (the name the foxglove-sdk server
accepts; its older name ``foxglove.websocket.v1`` is refused with HTTP 400),
``serverInfo`` and ``advertise`` as JSON text frames, a ``subscribe``
request, then binary ``messageData`` frames (opcode 1: subscription id u32,
log time u64, the message) and ``time`` frames (opcode 2), little-endian.
The messages are ROS 2 CDR (channel encoding ``cdr``, schema ``ros2msg``),
decoded here with rclpy as the app decodes them.

Also checked without ROS: every series of the bundled layout
``config/foxglove/athena.json`` names a topic the node advertises and a field
its message type has.
"""

from __future__ import annotations

import json
import math
import re
import socket
import struct
import time
from collections.abc import Iterator
from pathlib import Path
from typing import Any

import pytest
from domain_coordinator import domain_id

from athena_ros.ros.foxglove_view import MESSAGE_ENCODING, SCHEMA_ENCODING, SUBPROTOCOL, message_definition
from athena_ros.ros.testing import RosPeer, TwinProcess
from athena_ros.twin import topics

ROOT = Path(__file__).parents[1]
SCENARIO = ROOT / "test" / "data" / "bags" / "scenarios" / "cable_pickup.yaml"
LAYOUT = ROOT / "config" / "foxglove" / "athena.json"
STARTUP = 60.0
MESSAGE_DATA, TIME = 0x01, 0x02


def free_port() -> int:
    """A TCP port nobody listens on now (the kernel's choice for port 0 on loopback)."""
    with socket.socket(socket.AF_INET, socket.SOCK_STREAM) as sock:
        sock.bind(("127.0.0.1", 0))
        return int(sock.getsockname()[1])


class FoxgloveClient:
    """A minimal Foxglove WebSocket client: connect, read the advertisements, subscribe, take frames."""

    def __init__(self, port: int, timeout: float) -> None:
        from websockets.sync.client import connect

        deadline = time.monotonic() + timeout
        while True:  # the node opens the port while it starts: retry until then, with a deadline
            try:
                self._connection = connect(f"ws://127.0.0.1:{port}", subprotocols=[SUBPROTOCOL],  # type: ignore[list-item]
                                           open_timeout=5.0)
                self.ws = self._connection.__enter__()  # websockets: a connection is used as a context manager
                break
            except OSError:
                if time.monotonic() > deadline:
                    raise
                time.sleep(0.1)
        self.info = self._json()
        self.channels: dict[str, dict[str, Any]] = {}
        self.subscriptions: dict[int, str] = {}
        self.messages: dict[str, list[tuple[int, bytes]]] = {}
        self.times: list[int] = []

    def _json(self) -> dict[str, Any]:
        frame = self.ws.recv(timeout=10.0)
        assert isinstance(frame, str), f"expected a JSON text frame, got {frame[:20]!r}"
        return dict(json.loads(frame))

    def read_advertisements(self, wanted: int) -> None:
        while len(self.channels) < wanted:
            msg = self._json()
            if msg["op"] == "advertise":
                for channel in msg["channels"]:
                    self.channels[channel["topic"]] = channel

    def subscribe(self, names: list[str]) -> None:
        subs = []
        for index, name in enumerate(names):
            self.subscriptions[100 + index] = name
            subs.append({"id": 100 + index, "channelId": self.channels[name]["id"]})
        self.ws.send(json.dumps({"op": "subscribe", "subscriptions": subs}))

    def take(self, timeout: float) -> None:
        """Read one frame (binary: messageData or time) into :attr:`messages` / :attr:`times`."""
        frame = self.ws.recv(timeout=timeout)
        if isinstance(frame, str):
            return  # status, further advertisements
        if frame[0] == MESSAGE_DATA:
            subscription, log_time = struct.unpack_from("<IQ", frame, 1)
            self.messages.setdefault(self.subscriptions[subscription], []).append((log_time, bytes(frame[13:])))
        elif frame[0] == TIME:
            self.times.append(struct.unpack_from("<Q", frame, 1)[0])

    def until(self, condition: Any, timeout: float, what: str, every: Any = None) -> None:
        end = time.monotonic() + timeout
        while not condition():
            if time.monotonic() > end:
                raise AssertionError(f"timed out after {timeout:g} s waiting for {what}")
            if every is not None:
                every()
            try:
                self.take(0.2)
            except TimeoutError:
                pass

    def close(self) -> None:
        self._connection.__exit__(None, None, None)


def _decode(data: bytes, msgtype: str) -> Any:
    from rclpy.serialization import deserialize_message

    from athena_ros.ros.player import message_class

    return deserialize_message(data, message_class(msgtype))


@pytest.fixture(scope="module")
def view(tmp_path_factory: pytest.TempPathFactory) -> Iterator[tuple[TwinProcess, RosPeer, FoxgloveClient]]:
    tmp = tmp_path_factory.mktemp("foxglove")
    port = free_port()
    with domain_id() as free:
        domain = int(free)
        params = {"scenario": SCENARIO, "record": False, "publish_rate": 50.0, "foxglove_port": port,
                  "max_lag": 60.0}  # never skip model time (the stamps below are on the 20 ms grid)
        with TwinProcess(domain, params, log=tmp / "twin.log") as twin, RosPeer(domain) as peer:
            client = FoxgloveClient(port, STARTUP)
            try:
                yield twin, peer, client
            finally:
                client.close()
            assert twin.running, twin.output()


def test_server_advertises_every_topic_as_ros2_cdr(view: tuple[TwinProcess, RosPeer, FoxgloveClient]) -> None:
    _, _, client = view
    assert client.info["op"] == "serverInfo" and client.info["name"] == "/athena_twin"
    assert "time" in client.info["capabilities"]
    client.read_advertisements(len(topics.ALL_TOPICS))
    assert set(client.channels) == {spec.bag_name for spec in topics.ALL_TOPICS}
    for spec in topics.ALL_TOPICS:
        channel = client.channels[spec.bag_name]
        assert (channel["encoding"], channel["schemaEncoding"], channel["schemaName"]) == (
            MESSAGE_ENCODING, SCHEMA_ENCODING, spec.msgtype)
        assert channel["schema"] == message_definition(spec.msgtype).decode()
    assert client.channels["/downhole/tension"]["schema"].strip() == "float64 data"


def test_subscribed_topics_arrive_and_decode(view: tuple[TwinProcess, RosPeer, FoxgloveClient]) -> None:
    """Outputs at their model stamps, string/md on subscription, and the measured hook load the twin took
    from either input topic (surface/hookload and surface/joint_states)."""
    from sensor_msgs.msg import JointState
    from std_msgs.msg import Float64

    _, peer, client = view
    client.read_advertisements(len(topics.ALL_TOPICS))
    wanted = ["/downhole/tension", "/surface/hookload/predicted", "/string/md", "/string/tension", "/jar/status",
              "/surface/hookload", "/diagnostics"]
    client.subscribe(wanted)
    peer.wait_for_subscribers([topics.HOOKLOAD_MEASURED], STARTUP)
    joints = peer.node.create_publisher(JointState, topics.JOINT_STATES.name, 10)
    peer.wait_until(lambda: joints.get_subscription_count() > 0, STARTUP, "the twin to subscribe to joint states")
    hookload = peer.publisher(topics.HOOKLOAD_MEASURED)

    def send() -> None:
        hookload.publish(Float64(data=12_345.0))
        msg = JointState(name=["winch"], effort=[23_456.0])
        msg.header.stamp = peer.node.get_clock().now().to_msg()
        joints.publish(msg)
        peer.spin_for(0.0)

    def measured() -> set[float]:
        return {_decode(d, topics.FLOAT64).data for _, d in client.messages.get("/surface/hookload", [])}

    client.until(lambda: {12_345.0, 23_456.0} <= measured() and len(client.messages.get("/downhole/tension", [])) >= 20
                 and "/string/md" in client.messages and "/diagnostics" in client.messages, 30.0,
                 "outputs, string/md and both measured hook loads", every=send)
    tension = [(t, _decode(d, topics.FLOAT64).data) for t, d in client.messages["/downhole/tension"]]
    stamps = [t for t, _ in tension]
    # the pickup well's downhole probe is its stuck bottom: the hold's reaction, 0 while the string hangs
    # at rest (the bottom is anchored where the free string hangs; README "What each probe reports")
    assert tension and all(math.isfinite(v) and abs(v) < 1.0 for _, v in tension)
    # samples every 20 ms of model time (publish_rate 50), their log time being the model stamp
    assert all((b - a) % 20_000_000 == 0 and b > a for a, b in zip(stamps, stamps[1:], strict=False))
    md = _decode(client.messages["/string/md"][0][1], topics.FLOAT64_ARRAY)
    profile = _decode(client.messages["/string/tension"][-1][1], topics.FLOAT64_ARRAY)
    assert md.layout.dim[0].label == "md" and len(md.data) == len(profile.data) > 100
    assert md.data[0] == 0.0 and all(b > a for a, b in zip(md.data, md.data[1:], strict=False))
    assert _decode(client.messages["/jar/status"][-1][1], topics.STRING).data in {"none", "latched", "firing",
                                                                                   "open", "closed"}
    names = {s.name for s in _decode(client.messages["/diagnostics"][-1][1], topics.DIAGNOSTIC_ARRAY).status}
    assert "athena_twin: timing" in names and "athena_twin: input surface/joint_states" in names
    assert client.times and client.times == sorted(client.times)


def _paths(layout: dict[str, Any]) -> list[str]:
    out = []
    for config in layout["configById"].values():
        out += [p["value"] for p in config.get("paths", [])]
        if "topicPath" in config:
            out.append(config["topicPath"])
        if "topicToRender" in config:
            out.append(config["topicToRender"])
    return out


def _panels(node: Any) -> list[str]:
    if isinstance(node, str):
        return [node]
    return _panels(node["first"]) + _panels(node["second"])


def test_layout_names_topics_and_fields_the_node_serves() -> None:
    """Every series of config/foxglove/athena.json is ``/topic.field`` of an advertised topic, the field
    in that topic's message definition; every panel is placed; the panels the issue asks for are there."""
    layout = json.loads(LAYOUT.read_text(encoding="utf-8"))
    assert set(_panels(layout["layout"])) == set(layout["configById"])
    served = {spec.bag_name: spec.msgtype for spec in topics.ALL_TOPICS}
    paths = _paths(layout)
    for path in paths:
        match = re.fullmatch(r"(/[a-z_/]+?)(?:\.([a-z_]+)(\[:\])?)?", path)
        assert match, path
        topic, field = match.group(1), match.group(2)
        assert topic in served, f"{path}: the node does not serve {topic}"
        if field is not None:
            fields = {line.split()[1] for line in message_definition(served[topic]).decode().split("=" * 80)[0]
                      .splitlines() if line.strip() and not line.startswith("#")}
            assert field in fields, f"{path}: {served[topic]} has no field {field}"
    for needed in ("/surface/hookload.data", "/surface/hookload/predicted.data", "/downhole/tension.data",
                   "/downhole/torque.data", "/jar/status.data", "/string/tension.data[:]", "/string/torque.data[:]",
                   "/alarms.data", "/diagnostics"):
        assert needed in paths, needed
    index_plots = [c for c in layout["configById"].values() if c.get("xAxisVal") == "index"]
    assert {p["value"] for c in index_plots for p in c["paths"]} == {"/string/tension.data[:]", "/string/torque.data[:]"}


def test_a_port_in_use_stops_the_node_with_one_line(tmp_path: Path) -> None:
    with socket.socket(socket.AF_INET, socket.SOCK_STREAM) as busy, domain_id() as free:
        busy.bind(("127.0.0.1", 0))
        busy.listen()
        port = int(busy.getsockname()[1])
        node = TwinProcess(int(free), {"scenario": SCENARIO, "record": False, "foxglove_port": port},
                           log=tmp_path / "twin.log")
        rc = node.wait(timeout=STARTUP)
    output = node.output()
    assert rc == 2, output
    lines = [line for line in output.splitlines() if line.startswith("athena_twin: error:")]
    assert len(lines) == 1 and f"foxglove_port {port}: cannot listen on 127.0.0.1:{port}" in lines[0], output
    assert "Traceback" not in output
