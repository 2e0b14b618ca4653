"""The live view: a Foxglove WebSocket server inside the node (``foxglove_port``; 0 = off).

Foxglove (the app, web or desktop) connects to ``ws://HOST:PORT`` ("Open
connection" → "Foxglove WebSocket") and shows the twin's topics with the
layout ``config/foxglove/athena.json`` (docs/ros.md "Live view").

Encoding: every channel is a ROS 2 topic as ``foxglove_bridge`` would serve
it: schema encoding ``ros2msg`` (the message definition with its dependencies,
as rosbag2 writes it into MCAP files), message encoding ``cdr``, the resolved
topic name (``/downhole/tension``, ``/rig1/downhole/tension`` under a
namespace).  So the node sends the very CDR bytes it publishes and records (no
second serialisation), the app decodes them with its built-in ROS 2 support,
and the same layout works on a recorded bag opened in the app and on a
``foxglove_bridge`` of a ROS install.  (JSON channels would need a JSON copy
of every message and a different layout for the recorded bags.)

What goes out: every output as published (stamped with its model time),
``/diagnostics``, ``string/md`` (to every client on connection: the server
keeps no history, so the node sends it again when a client subscribes), and
every input as received.  The Float64 input channels (``/surface/hookload``
...) also carry the values the twin took from ``surface/joint_states``, so
"measured vs predicted" plots work whichever topic the rig uses.  Log times
are ROS time (sim time with ``use_sim_time``), and the server advertises its
time (capability ``time``), so the app's timeline follows the twin's clock.

Nothing here needs rclpy; :mod:`athena_ros.ros.node` calls :meth:`FoxgloveView.log`.
"""

from __future__ import annotations

from collections.abc import Callable, Iterable, Mapping
from typing import Any

from athena_ros.errors import InputError
from athena_ros.twin.topics import TopicSpec

#: WebSocket subprotocol of the Foxglove protocol that the foxglove-sdk server (0.30) accepts; it refuses
#: the protocol's older name ``foxglove.websocket.v1`` (HTTP 400), so a client must be a current Foxglove app.
SUBPROTOCOL = "foxglove.sdk.v1"
SCHEMA_ENCODING = "ros2msg"
MESSAGE_ENCODING = "cdr"


def message_definition(msgtype: str) -> bytes:
    """The ``ros2msg`` schema of ``msgtype``: its definition and its dependencies', as rosbag2 writes."""
    from athena_ros import bag as bags

    msgdef, _ = bags.typestore().generate_msgdef(msgtype, ros_version=2)
    return msgdef.encode()


class FoxgloveView:
    """A Foxglove WebSocket server with one ``ros2msg``/``cdr`` channel per topic.

    ``channels`` maps each resolved topic name to its spec.  ``on_subscribe(topic)`` is called
    (from the server's thread) when a client subscribes to a channel, so the node can send a
    latched message (``string/md``) again.
    """

    def __init__(self, channels: Mapping[str, TopicSpec], *, host: str, port: int, name: str = "athena_twin",
                 on_subscribe: Callable[[str], None] | None = None) -> None:
        import foxglove
        from foxglove.websocket import Capability

        self._context = foxglove.Context()
        self._channels: dict[str, Any] = {}
        for topic, spec in channels.items():
            schema = foxglove.Schema(name=spec.msgtype, encoding=SCHEMA_ENCODING, data=message_definition(spec.msgtype))
            self._channels[topic] = foxglove.Channel(topic, schema=schema, message_encoding=MESSAGE_ENCODING,
                                                     context=self._context)
        listener: Any = _Listener(on_subscribe) if on_subscribe is not None else None
        self.server: Any = None
        try:
            self.server = foxglove.start_server(name=name, host=host, port=port, context=self._context,
                                                capabilities=[Capability.Time], server_listener=listener)
        except Exception as err:  # the SDK raises its own error types (address in use, bad host)
            text = " ".join(str(err).split()) or type(err).__name__
            msg = f"foxglove_port {port}: cannot listen on {host}:{port}: {text}"
            raise InputError(msg) from err
        self.host = host
        self.port = int(self.server.port)

    @property
    def topics(self) -> Iterable[str]:
        return self._channels.keys()

    def log(self, topic: str, data: bytes, stamp_ns: int) -> None:
        """Send CDR ``data`` on ``topic`` to the subscribed clients (nothing if none), at ROS time ``stamp_ns``."""
        channel = self._channels.get(topic)
        if channel is not None and channel.has_sinks():
            channel.log(data, log_time=max(0, int(stamp_ns)))

    def time(self, stamp_ns: int) -> None:
        """Tell the clients the twin's ROS time."""
        self.server.broadcast_time(max(0, int(stamp_ns)))

    def close(self) -> None:
        """Stop the server (idempotent)."""
        server, self.server = self.server, None
        if server is not None:
            server.stop()


class _Listener:
    """The SDK's ServerListener protocol: only subscriptions matter here."""

    def __init__(self, on_subscribe: Callable[[str], None]) -> None:
        self._on_subscribe = on_subscribe

    def on_subscribe(self, client: Any, channel: Any) -> None:
        self._on_subscribe(str(channel.topic))
