"""rosbag2 MCAP bags of the twin's topics, written and read without rclpy.

A bag is a directory with ``metadata.yaml`` (rosbag2 format version 9) and
one ``.mcap`` file: profile ``ros2``, schemas ``ros2msg`` (the concatenated
message definitions rosbag2 writes), messages ``cdr``, zstd-compressed
chunks.  ``rosbags``, ``mcap`` + ``mcap-ros2-support`` and ``ros2 bag`` read it.

Crash safety.  :class:`BagWriter` closes the open chunk and flushes the file
every ``flush_interval`` seconds of wall time (and whenever a chunk reaches
``chunk_size`` bytes), and rewrites ``metadata.yaml`` atomically at each
flush.  A process killed between flushes leaves a file that ends in the middle
of a record but whose complete chunks are intact; :func:`read_bag` reads those
and reports where the readable part ends (:class:`BagError`, or a
:class:`BagTruncatedWarning` with ``allow_truncated=True``).

Values are SI throughout (REP 103).  Message objects are ``rosbags``
typestore classes (ROS 2 Jazzy definitions).
"""

from __future__ import annotations

import math
import os
import struct
import time
import warnings
from collections.abc import Iterable, Iterator, Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from types import TracebackType
from typing import TYPE_CHECKING, Any, NamedTuple, Protocol

import numpy as np
import yaml
import zstandard
from mcap.exceptions import McapError
from mcap.records import Channel, Chunk, DataEnd, Footer, Message, Schema
from mcap.stream_reader import StreamReader, breakup_chunk
from mcap.writer import CompressionType
from mcap.writer import Writer as McapWriter
from rosbags.interfaces import Qos, QosDurability, QosHistory, QosLiveliness, QosReliability, QosTime
from rosbags.rosbag2.metadata import dump_qos_v9
from rosbags.typesys import Stores, get_types_from_msg, get_typestore

from athena_ros.errors import BagError
from athena_ros.ros import topics
from athena_ros.ros.topics import QosKind, TopicSpec

if TYPE_CHECKING:
    from rosbags.typesys.store import Typestore

    from athena_ros.model.config import Scenario
    from athena_ros.simulate import SimulationResult

__all__ = [
    "BagMessage",
    "BagScan",
    "BagTruncatedWarning",
    "BagWriter",
    "DiagnosticEntry",
    "bag_files",
    "clock",
    "diagnostic_array",
    "float64",
    "float64_array",
    "qos_profiles",
    "read_bag",
    "scan_bag",
    "string",
    "typestore",
    "write_simulation_bag",
]

#: rosbag2 metadata format version written (Jazzy).
BAG_VERSION = 9
#: Nanoseconds per second (time stamps in bags are integer ns).
NS = 1_000_000_000
_ROS2_MSG_SEPARATOR = "=" * 80 + "\n"
#: rclpy's "infinite" QoS duration as rosbag2 writes it.
_INFINITE = QosTime(sec=9223372036, nsec=854775807)

_TYPESTORE: Typestore | None = None


def typestore() -> Typestore:
    """The shared ROS 2 Jazzy typestore (with any types registered from read bags)."""
    global _TYPESTORE
    if _TYPESTORE is None:
        _TYPESTORE = get_typestore(Stores.ROS2_JAZZY)
    return _TYPESTORE


# --------------------------------------------------------------------------- messages


def float64(value: float) -> Any:
    """std_msgs/msg/Float64."""
    return typestore().types[topics.FLOAT64](data=float(value))


def string(text: str) -> Any:
    """std_msgs/msg/String."""
    return typestore().types[topics.STRING](data=str(text))


def float64_array(values: Sequence[float] | np.ndarray, label: str = "md") -> Any:
    """std_msgs/msg/Float64MultiArray with one dimension ``label`` (node order, top to bottom)."""
    types = typestore().types
    data = np.ascontiguousarray(values, dtype=np.float64)
    dim = types["std_msgs/msg/MultiArrayDimension"](label=label, size=data.size, stride=data.size)
    layout = types["std_msgs/msg/MultiArrayLayout"](dim=[dim], data_offset=0)
    return types[topics.FLOAT64_ARRAY](layout=layout, data=data)


def _time(stamp_ns: int) -> Any:
    sec, nanosec = divmod(int(stamp_ns), NS)
    return typestore().types["builtin_interfaces/msg/Time"](sec=sec, nanosec=nanosec)


def clock(stamp_ns: int) -> Any:
    """rosgraph_msgs/msg/Clock at ``stamp_ns``."""
    return typestore().types[topics.CLOCK](clock=_time(stamp_ns))


class DiagnosticEntry(NamedTuple):
    """One diagnostic_msgs/DiagnosticStatus: level 0 OK, 1 WARN, 2 ERROR, 3 STALE."""

    level: int
    name: str
    message: str
    values: Mapping[str, str]
    hardware_id: str = "athena_twin"


def diagnostic_array(stamp_ns: int, entries: Iterable[DiagnosticEntry]) -> Any:
    """diagnostic_msgs/msg/DiagnosticArray of ``entries``."""
    types = typestore().types
    header = types["std_msgs/msg/Header"](stamp=_time(stamp_ns), frame_id="")
    status = [
        types["diagnostic_msgs/msg/DiagnosticStatus"](
            level=int(e.level),
            name=e.name,
            message=e.message,
            hardware_id=e.hardware_id,
            values=[types["diagnostic_msgs/msg/KeyValue"](key=k, value=v) for k, v in e.values.items()],
        )
        for e in entries
    ]
    return types[topics.DIAGNOSTIC_ARRAY](header=header, status=status)


def qos_profiles(kind: QosKind) -> list[Qos]:
    """The offered QoS a bag records for a topic of ``kind`` (as rosbag2 does, one profile)."""
    reliability = QosReliability.BEST_EFFORT if kind is QosKind.SENSOR else QosReliability.RELIABLE
    durability = QosDurability.TRANSIENT_LOCAL if kind is QosKind.LATCHED else QosDurability.VOLATILE
    depth = 1 if kind is QosKind.LATCHED else 10
    return [
        Qos(
            history=QosHistory.KEEP_LAST,
            depth=depth,
            reliability=reliability,
            durability=durability,
            deadline=_INFINITE,
            lifespan=_INFINITE,
            liveliness=QosLiveliness.AUTOMATIC,
            liveliness_lease_duration=_INFINITE,
            avoid_ros_namespace_conventions=False,
        )
    ]


# --------------------------------------------------------------------------- writing


@dataclass
class _Topic:
    name: str
    msgtype: str
    channel_id: int
    qos: list[Qos]
    type_hash: str
    count: int = 0


class BagWriter:
    """Write a rosbag2 MCAP directory; a context manager that closes (finalizes) on exit.

    >>> with BagWriter("runs/demo") as bag:
    ...     bag.add_topic("/downhole/tension", "std_msgs/msg/Float64")
    ...     bag.write("/downhole/tension", 1_000_000, float64(1234.5))

    ``path`` must not exist.  Each chunk is closed and the file flushed at
    least every ``flush_interval`` seconds of wall time and at ``chunk_size``
    bytes of uncompressed data, so a crash loses at most that much.
    """

    def __init__(
        self,
        path: str | os.PathLike[str],
        *,
        flush_interval: float = 1.0,
        chunk_size: int = 512 * 1024,
        compression: bool = True,
        custom_data: Mapping[str, str] | None = None,
    ) -> None:
        self.path = Path(path)
        self.flush_interval = flush_interval
        self.chunk_size = chunk_size
        self.compression = CompressionType.ZSTD if compression else CompressionType.NONE
        self.custom_data = dict(custom_data or {})
        self.mcap_path = self.path / f"{self.path.name}_0.mcap"
        self._topics: dict[str, _Topic] = {}
        self._schemas: dict[str, int] = {}
        self._writer: McapWriter | None = None
        self._stream: Any = None
        self._start_ns: int | None = None
        self._end_ns: int | None = None
        self._last_flush = time.monotonic()

    # -- lifecycle
    def open(self) -> BagWriter:
        if self.path.exists():
            msg = f"cannot record to {self.path}: it exists already; choose a new directory"
            raise BagError(msg)
        try:
            self.path.mkdir(parents=True)
            self._stream = self.mcap_path.open("xb")
        except OSError as err:
            msg = f"cannot create bag {self.path}: {err.strerror}"
            raise BagError(msg) from err
        self._writer = McapWriter(self._stream, chunk_size=self.chunk_size, compression=self.compression)
        self._writer.start(profile="ros2", library="athena_ros")
        self._stream.flush()
        self._write_metadata()
        self._last_flush = time.monotonic()
        return self

    def close(self) -> None:
        """Finish the MCAP file (summary, footer) and write the final ``metadata.yaml``."""
        if self._writer is None:
            return
        writer, self._writer = self._writer, None
        writer.add_metadata("rosbag2", {"serialized_metadata": yaml.safe_dump(self._metadata()["rosbag2_bagfile_information"])})
        writer.finish()
        self._stream.flush()
        os.fsync(self._stream.fileno())
        self._stream.close()
        self._write_metadata()

    def __enter__(self) -> BagWriter:
        return self.open()

    def __exit__(
        self, exc_type: type[BaseException] | None, exc: BaseException | None, tb: TracebackType | None
    ) -> None:
        self.close()

    @property
    def is_open(self) -> bool:
        return self._writer is not None

    @property
    def message_count(self) -> int:
        return sum(t.count for t in self._topics.values())

    def topic_counts(self) -> dict[str, int]:
        return {name: t.count for name, t in self._topics.items()}

    # -- topics and messages
    def add_topic(self, name: str, msgtype: str, qos: Sequence[Qos] | QosKind = QosKind.RELIABLE) -> None:
        """Register ``name`` (resolved, e.g. ``/downhole/tension``) with ``msgtype``; again is a no-op."""
        writer = self._require_open()
        if name in self._topics:
            if self._topics[name].msgtype != msgtype:
                msg = f"topic {name} is already in {self.path} as {self._topics[name].msgtype}, not {msgtype}"
                raise BagError(msg)
            return
        store = typestore()
        if msgtype not in self._schemas:
            msgdef, _ = store.generate_msgdef(msgtype, ros_version=2)
            self._schemas[msgtype] = writer.register_schema(msgtype, "ros2msg", msgdef.encode())
        profiles = qos_profiles(qos) if isinstance(qos, QosKind) else list(qos)
        channel_id = writer.register_channel(
            name,
            "cdr",
            self._schemas[msgtype],
            {"offered_qos_profiles": yaml.safe_dump(dump_qos_v9(profiles), sort_keys=False).strip()},
        )
        self._topics[name] = _Topic(name, msgtype, channel_id, profiles, store.hash_rihs01(msgtype))

    def add_topics(self, specs: Iterable[TopicSpec]) -> None:
        for spec in specs:
            self.add_topic(spec.bag_name, spec.msgtype, spec.qos)

    def write(self, topic: str, timestamp_ns: int, msg: Any) -> None:
        """Serialize ``msg`` (a typestore message of the topic's type) to CDR and write it."""
        entry = self._topics.get(topic)
        if entry is None:
            msg_text = f"topic {topic} was not added to {self.path}"
            raise BagError(msg_text)
        self.write_raw(topic, timestamp_ns, bytes(typestore().serialize_cdr(msg, entry.msgtype)))

    def write_raw(self, topic: str, timestamp_ns: int, data: bytes) -> None:
        """Write an already CDR-serialized message (e.g. from an rclpy raw subscription)."""
        writer = self._require_open()
        entry = self._topics.get(topic)
        if entry is None:
            msg = f"topic {topic} was not added to {self.path}"
            raise BagError(msg)
        stamp = int(timestamp_ns)
        if stamp < 0:
            msg = f"negative time stamp {stamp} ns on {topic} in {self.path}"
            raise BagError(msg)
        writer.add_message(entry.channel_id, log_time=stamp, data=data, publish_time=stamp, sequence=entry.count)
        entry.count += 1
        self._start_ns = stamp if self._start_ns is None else min(self._start_ns, stamp)
        self._end_ns = stamp if self._end_ns is None else max(self._end_ns, stamp)
        if time.monotonic() - self._last_flush >= self.flush_interval:
            self.flush()

    def flush(self) -> None:
        """Close the open chunk, flush the file to the OS and refresh ``metadata.yaml``."""
        writer = self._require_open()
        writer.flush()
        self._write_metadata()
        self._last_flush = time.monotonic()

    # -- internals
    def _require_open(self) -> McapWriter:
        if self._writer is None:
            msg = f"bag {self.path} is not open for writing"
            raise BagError(msg)
        return self._writer

    def _metadata(self) -> dict[str, Any]:
        start = self._start_ns or 0
        duration = (self._end_ns - start) if self._end_ns is not None else 0
        count = self.message_count
        return {
            "rosbag2_bagfile_information": {
                "version": BAG_VERSION,
                "storage_identifier": "mcap",
                "duration": {"nanoseconds": duration},
                "starting_time": {"nanoseconds_since_epoch": start},
                "message_count": count,
                "topics_with_message_count": [
                    {
                        "topic_metadata": {
                            "name": t.name,
                            "type": t.msgtype,
                            "serialization_format": "cdr",
                            "offered_qos_profiles": dump_qos_v9(t.qos),
                            "type_description_hash": t.type_hash,
                        },
                        "message_count": t.count,
                    }
                    for t in self._topics.values()
                ],
                "compression_format": "",
                "compression_mode": "",
                "relative_file_paths": [self.mcap_path.name],
                "files": [
                    {
                        "path": self.mcap_path.name,
                        "starting_time": {"nanoseconds_since_epoch": start},
                        "duration": {"nanoseconds": duration},
                        "message_count": count,
                    }
                ],
                "custom_data": self.custom_data or None,
                "ros_distro": "jazzy",
            }
        }

    def _write_metadata(self) -> None:
        target = self.path / "metadata.yaml"
        tmp = target.with_suffix(".yaml.tmp")
        tmp.write_text(yaml.safe_dump(self._metadata(), sort_keys=False), encoding="utf-8")
        tmp.replace(target)


# --------------------------------------------------------------------------- reading


class BagMessage(NamedTuple):
    """One recorded message: resolved ``topic``, log time (ns), type, decoded ``value``, CDR ``data``."""

    topic: str
    timestamp_ns: int
    msgtype: str
    value: Any
    data: bytes

    @property
    def time(self) -> float:
        """Log time in seconds."""
        return self.timestamp_ns / NS


class BagScan(NamedTuple):
    """Everything readable in a bag, in log-time order, and what (if anything) stopped the read."""

    messages: list[BagMessage]
    problem: str | None


class BagTruncatedWarning(UserWarning):
    """A bag ended early or is corrupt; the readable part was used."""


def bag_files(path: str | os.PathLike[str]) -> list[Path]:
    """The MCAP files of a bag: a ``.mcap`` file itself, or a rosbag2 directory's files.

    A directory's ``metadata.yaml`` names its files; without one (a recorder
    killed before writing it) every ``*.mcap`` in it is used, in name order.
    """
    root = Path(path)
    if root.is_file():
        if root.suffix != ".mcap":
            msg = f"{root} is not an MCAP file or a rosbag2 directory"
            raise BagError(msg)
        return [root]
    if not root.is_dir():
        msg = f"bag {root} does not exist"
        raise BagError(msg)
    meta = root / "metadata.yaml"
    files: list[Path] = []
    if meta.is_file():
        try:
            info = yaml.safe_load(meta.read_text(encoding="utf-8"))["rosbag2_bagfile_information"]
            storage = info.get("storage_identifier", "")
            names = info.get("relative_file_paths") or []
        except (yaml.YAMLError, KeyError, TypeError) as err:
            msg = f"{meta} is not rosbag2 metadata: {err}"
            raise BagError(msg) from err
        if storage != "mcap":
            msg = f"{root} uses storage {storage!r}; athena reads only 'mcap' bags"
            raise BagError(msg)
        files = [root / name for name in names]
    if not files:
        files = sorted(root.glob("*.mcap"))
    missing = [f for f in files if not f.is_file()]
    if missing or not files:
        msg = f"bag {root} has no MCAP file" + (f" ({missing[0].name} is missing)" if missing else "")
        raise BagError(msg)
    return files


class _Decoder(Protocol):
    def __call__(self, data: bytes, msgtype: str) -> Any: ...


def _register_schema(schema: Schema) -> None:
    """Add the types of an unknown ``ros2msg`` schema (concatenated definitions) to the typestore."""
    store = typestore()
    if schema.name in store.types or schema.encoding != "ros2msg":
        return
    text = schema.data.decode()
    parts = text.split(_ROS2_MSG_SEPARATOR)
    found = dict(get_types_from_msg(parts[0], schema.name))
    for part in parts[1:]:
        header, _, body = part.partition("\n")
        name = header.removeprefix("MSG: ").strip()
        if "/msg/" not in name and name.count("/") == 1:
            name = name.replace("/", "/msg/")
        found.update(get_types_from_msg(body, name))
    store.register({k: v for k, v in found.items() if k not in store.types})


def _scan_file(
    path: Path, wanted: set[str] | None, decode: bool, out: list[BagMessage]
) -> str | None:
    """Append the readable messages of one MCAP file to ``out``; return the problem, if any."""
    schemas: dict[int, Schema] = {}
    channels: dict[int, Channel] = {}
    store = typestore()
    size = path.stat().st_size
    good_offset = 0
    last_ns: int | None = None
    finished = False
    with path.open("rb") as stream:
        reader = StreamReader(stream, emit_chunks=True, record_size_limit=max(size, 1))
        try:
            for record in reader.records:
                records = breakup_chunk(record, validate_crc=True) if isinstance(record, Chunk) else [record]
                for rec in records:
                    if isinstance(rec, Schema):
                        schemas[rec.id] = rec
                    elif isinstance(rec, Channel):
                        channels[rec.id] = rec
                    elif isinstance(rec, Message):
                        channel = channels.get(rec.channel_id)
                        if channel is None:
                            continue
                        if wanted is not None and channel.topic not in wanted:
                            continue
                        schema = schemas.get(channel.schema_id)
                        msgtype = schema.name if schema else ""
                        value: Any = None
                        if decode and schema is not None:
                            _register_schema(schema)
                            value = store.deserialize_cdr(rec.data, msgtype)
                        out.append(BagMessage(channel.topic, rec.log_time, msgtype, value, bytes(rec.data)))
                        last_ns = rec.log_time if last_ns is None else max(last_ns, rec.log_time)
                    elif isinstance(rec, (DataEnd, Footer)):
                        finished = True
                good_offset = stream.tell()
        except (McapError, ValueError, EOFError, OSError, struct.error, zstandard.ZstdError) as err:
            where = f"{path}: unreadable from byte {good_offset} of {size}"
            last = f"last good message at t = {last_ns / NS:.6f} s" if last_ns is not None else "no message"
            return f"{where} ({type(err).__name__}: {err}); {last}; the part before it is usable"
    if not finished:
        return f"{path}: ends at byte {size} without the MCAP footer (recorder stopped early)"
    return None


def scan_bag(
    path: str | os.PathLike[str], *, topics: Iterable[str] | None = None, decode: bool = True
) -> BagScan:
    """Read every readable message of a bag (optionally only ``topics``), sorted by log time.

    Never raises for a damaged file: the problem is returned in
    :attr:`BagScan.problem`.  Missing files and wrong formats raise
    :class:`BagError`.
    """
    wanted = set(topics) if topics is not None else None
    messages: list[BagMessage] = []
    problems: list[str] = []
    for file in bag_files(path):
        problem = _scan_file(file, wanted, decode, messages)
        if problem:
            problems.append(problem)
    messages.sort(key=lambda m: m.timestamp_ns)
    return BagScan(messages, "; ".join(problems) if problems else None)


def read_bag(
    path: str | os.PathLike[str],
    *,
    topics: Iterable[str] | None = None,
    allow_truncated: bool = False,
    decode: bool = True,
) -> list[BagMessage]:
    """The messages of a bag in log-time order.

    A truncated or corrupt file raises :class:`BagError` naming the file, the
    byte where reading stopped and the last good time; with
    ``allow_truncated=True`` it warns (:class:`BagTruncatedWarning`) and
    returns the readable part instead.
    """
    scan = scan_bag(path, topics=topics, decode=decode)
    if scan.problem:
        if not allow_truncated:
            raise BagError(scan.problem)
        warnings.warn(scan.problem, BagTruncatedWarning, stacklevel=2)
    return scan.messages


def iter_topic(messages: Iterable[BagMessage], topic: str) -> Iterator[BagMessage]:
    """The messages of one resolved topic."""
    return (m for m in messages if m.topic == topic)


# --------------------------------------------------------------------------- simulated runs


def write_simulation_bag(
    result: SimulationResult,
    path: str | os.PathLike[str],
    *,
    downhole_node: int | None = None,
    scenario: Scenario | None = None,
) -> Path:
    """Write a simulation as the live node's topics (scenario.md ``run/``); stamps are sim time.

    One message per output sample on every sample output, the commanded
    surface motion on ``surface/winch/velocity`` (and ``surface/top_drive/speed``
    where the run rotates), and ``string/md`` once at t = 0.  The downhole
    probe is ``downhole_node``, else the default of
    :func:`athena_ros.ros.twin.default_downhole_node` (needs ``scenario``),
    else the bottom node.
    """
    from athena_ros.ros.twin import default_downhole_node, jar_state_text

    node_md = np.asarray(result.node_md, dtype=float)
    if downhole_node is None:
        sc = scenario if scenario is not None else getattr(result, "scenario", None)
        downhole_node = default_downhole_node(sc, node_md) if sc is not None else node_md.size - 1
    times = np.asarray(result.time, dtype=float)
    stamps = np.rint(times * NS).astype(np.int64)
    tension = np.asarray(result.tension_profile, dtype=float)
    torque = np.asarray(result.torque_profile, dtype=float)
    ch = result.channels
    velocity = np.asarray(result.surface_velocity, dtype=float)
    rotary = result.surface_rotary_speed
    rotary_arr = None if rotary is None else np.asarray(rotary, dtype=float)
    rotating = rotary_arr is not None and bool(np.any(np.isfinite(rotary_arr)))
    jar_states = ch.get("jar.state")
    hookload = np.asarray(ch["hookload"], dtype=float)
    surface_torque = np.asarray(ch["surface_torque"], dtype=float)
    jar_force = np.asarray(ch["jar.force"], dtype=float) if "jar.force" in ch else np.zeros_like(times)
    # The bottom probe's values (README "What each probe reports"): the bottom's applied load.
    bottom_torque = np.asarray(ch["bottom.torque"], dtype=float) if "bottom.torque" in ch else torque[:, -1]
    downhole_tension = tension[:, downhole_node]
    if downhole_node == node_md.size - 1 and "bottom.tension" in ch:
        downhole_tension = np.asarray(ch["bottom.tension"], dtype=float)
    out = Path(path)
    with BagWriter(out, flush_interval=math.inf, custom_data={"source": "athena simulate"}) as bag:
        inputs = [topics.WINCH_VELOCITY] + ([topics.TOP_DRIVE_SPEED] if rotating else [])
        bag.add_topics(inputs)
        bag.add_topics(topics.SAMPLE_OUTPUTS + (topics.STRING_MD,))
        bag.write(topics.STRING_MD.bag_name, int(stamps[0]) if stamps.size else 0, float64_array(node_md))
        for k, stamp in enumerate(stamps.tolist()):
            bag.write(topics.WINCH_VELOCITY.bag_name, stamp, float64(velocity[k]))
            if rotating and rotary_arr is not None and math.isfinite(rotary_arr[k]):
                bag.write(topics.TOP_DRIVE_SPEED.bag_name, stamp, float64(rotary_arr[k]))
            bag.write(topics.DOWNHOLE_TENSION.bag_name, stamp, float64(downhole_tension[k]))
            bag.write(topics.DOWNHOLE_TORQUE.bag_name, stamp, float64(bottom_torque[k]))
            bag.write(topics.HOOKLOAD_PREDICTED.bag_name, stamp, float64(hookload[k]))
            bag.write(topics.TORQUE_PREDICTED.bag_name, stamp, float64(surface_torque[k]))
            state = jar_state_text(jar_states[k]) if jar_states is not None else "none"
            bag.write(topics.JAR_STATUS.bag_name, stamp, string(state))
            bag.write(topics.JAR_FORCE.bag_name, stamp, float64(jar_force[k]))
            bag.write(topics.STRING_TENSION.bag_name, stamp, float64_array(tension[k]))
            bag.write(topics.STRING_TORQUE.bag_name, stamp, float64_array(torque[k]))
    return out
