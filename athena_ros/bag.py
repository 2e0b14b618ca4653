"""rosbag2 MCAP bags of the twin's topics, written and read without rclpy.

A bag is a directory with ``metadata.yaml`` (rosbag2 format version 9) and
one ``.mcap`` file, or several (``NAME_0.mcap``, ``NAME_1.mcap``, … when
:class:`BagWriter` splits a long recording by size or duration, as rosbag2
does): profile ``ros2``, schemas ``ros2msg`` (the concatenated message
definitions rosbag2 writes), messages ``cdr``, zstd-compressed chunks.
``rosbags``, ``mcap`` + ``mcap-ros2-support`` and ``ros2 bag`` read it.
Every file carries the :class:`ScenarioRecord` of the run (MCAP metadata
``athena.scenario``) where the writer was given one.

Reading in bounded memory.  :func:`iter_bag` (:class:`BagStream`) yields a
bag's messages in log-time order chunk by chunk, whatever the bag's length;
:func:`read_bag` / :func:`scan_bag` return the same messages as a list (for
small bags and tests).

Crash safety.  :class:`BagWriter` commits the open chunk every
``flush_interval`` seconds of wall time (1 s) and whenever it reaches
``chunk_size`` bytes (512 KiB), and after every commit the file ends with a
valid MCAP end (Data End, Footer, magic) and ``metadata.yaml`` holds the
committed counts: a recorder killed at any moment leaves a bag that rosbags,
mcap's reader and ``ros2 bag`` read up to the last commit (the class
docstring gives the details).  Files damaged otherwise (cut short, a bad
chunk, from another recorder): :func:`read_bag` reads the complete chunks
before the damage and reports where the readable part ends
(:class:`BagError`, or a :class:`BagTruncatedWarning` with
``allow_truncated=True``), and :func:`athena_ros.bag_repair.repair_bag`
(``athena bag repair``) rewrites them as valid bags with a full summary.

Bad files are :class:`BagError` (exit 2) naming the file and what is wrong:
not MCAP (a text file named ``.mcap``), an unusable ``metadata.yaml`` (wrong
types, bad YAML), a schema that cannot be parsed or a message that cannot be
decoded (naming the topic and time).

Values are SI throughout (REP 103).  Message objects are ``rosbags``
typestore classes (ROS 2 Jazzy definitions).
"""

from __future__ import annotations

import heapq
import math
import os
import struct
import time
import warnings
from array import array
from collections import deque
from collections.abc import Callable, Iterable, Iterator, Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from types import TracebackType
from typing import TYPE_CHECKING, Any, NamedTuple

import numpy as np
import yaml
import zstandard
from mcap.data_stream import RecordBuilder
from mcap.exceptions import McapError
from mcap.reader import SeekingReader
from mcap.records import Channel, Chunk, DataEnd, Footer, Message, Schema
from mcap.records import Metadata as McapMetadata
from mcap.stream_reader import StreamReader, breakup_chunk
from mcap.writer import MCAP0_MAGIC, CompressionType
from mcap.writer import Writer as McapWriter
from rosbags.interfaces import Qos, QosDurability, QosHistory, QosLiveliness, QosReliability, QosTime
from rosbags.rosbag2.metadata import dump_qos_v9
from rosbags.typesys import Stores, get_types_from_msg, get_typestore

from athena_ros.errors import BagError
from athena_ros.model.si import NS
from athena_ros.twin import topics
from athena_ros.twin.topics import QosKind, TopicSpec

if TYPE_CHECKING:
    from rosbags.typesys.store import Typestore


__all__ = [
    "SCENARIO_RECORD",
    "BagMessage",
    "BagScan",
    "BagStream",
    "BagTruncatedWarning",
    "BagWriter",
    "ScenarioRecord",
    "bag_files",
    "bag_topics",
    "iter_bag",
    "recorded_scenario",
    "clock",
    "float64",
    "float64_array",
    "qos_profiles",
    "McapScan",
    "decode",
    "read_bag",
    "register_schema",
    "scan_bag",
    "string",
    "time_msg",
    "typestore",
]

#: rosbag2 metadata format version written (Jazzy).
BAG_VERSION = 9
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


def time_msg(stamp_ns: int) -> Any:
    sec, nanosec = divmod(int(stamp_ns), NS)
    return typestore().types["builtin_interfaces/msg/Time"](sec=sec, nanosec=nanosec)


def clock(stamp_ns: int) -> Any:
    """rosgraph_msgs/msg/Clock at ``stamp_ns``."""
    return typestore().types[topics.CLOCK](clock=time_msg(stamp_ns))


def qos_profiles(kind: QosKind) -> list[Qos]:
    """The offered QoS a bag records for a topic of ``kind`` (as rosbag2 does, one profile)."""
    policy = topics.QOS[kind]  # the one QoS table
    reliability = QosReliability.RELIABLE if policy.reliable else QosReliability.BEST_EFFORT
    durability = QosDurability.TRANSIENT_LOCAL if policy.transient_local else QosDurability.VOLATILE
    depth = policy.recorded_depth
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
    qos: list[dict[str, Any]]  # offered_qos_profiles as metadata.yaml (version 9) writes them
    type_hash: str
    encoding: str = "cdr"
    count: int = 0  # messages written (accepted)
    committed: int = 0  # of them, in the file (what metadata.yaml counts)
    schema_encoding: str = ""
    schema: bytes | None = None  # registered again in every file of a split bag


#: libyaml's safe dumper where PyYAML has it (metadata.yaml is rewritten at commits: ~20× faster).
_YamlDumper: Any = getattr(yaml, "CSafeDumper", yaml.SafeDumper)

#: Bytes of messages waiting in the reorder window beyond which a commit takes them all (bounds memory).
_WAITING_LIMIT = 16 * 1024 * 1024


class _Pending(NamedTuple):
    """A message waiting for its commit (sorted by log time, then arrival)."""

    stamp: int
    arrival: int
    topic: _Topic
    publish_time: int
    data: bytes


def _record(write: Callable[[RecordBuilder], None]) -> bytes:
    builder = RecordBuilder()
    write(builder)
    return bytes(builder.end())


#: What ends the file after every commit while a bag is open: a Data End record, a Footer
#: without a summary (summary_start 0, CRC 0 = not computed) and the closing magic.  Readers
#: (rosbags, mcap, ros2 bag) then read the data section linearly; the final close writes the
#: full summary with its indexes instead.
_OPEN_TAIL = (
    _record(DataEnd(data_section_crc=0).write)
    + _record(Footer(summary_start=0, summary_offset_start=0, summary_crc=0).write)
    + MCAP0_MAGIC
)


class _PendingStream:
    """The stream the mcap writer writes to: bytes wait here, in memory, until :class:`BagWriter` commits them.

    ``tell()`` is the file offset the next byte will have, so the mcap
    writer's chunk and summary offsets are file offsets.
    """

    def __init__(self) -> None:
        self.committed = 0
        self.buffer = bytearray()

    def write(self, data: bytes | bytearray | memoryview) -> int:
        self.buffer += data
        return len(data)

    def tell(self) -> int:
        return self.committed + len(self.buffer)

    def flush(self) -> None:
        """Nothing: :meth:`BagWriter._commit` decides when bytes reach the file."""


def _pwrite_all(fd: int, data: bytes, offset: int) -> None:
    view = memoryview(data)
    while view:
        written = os.pwrite(fd, view, offset)
        view = view[written:]
        offset += written


@dataclass(frozen=True)
class ScenarioRecord:
    """The scenario a bag was recorded with: its YAML ``text`` and the ``path`` it was read from.

    Written into every MCAP file of a bag as the metadata record
    :data:`SCENARIO_RECORD` (keys ``path`` and ``text``), so that ``athena
    replay BAG`` can rebuild the same well and string without ``--scenario``
    (:func:`recorded_scenario`).  A survey ``file:`` in it is looked up beside
    ``path``, as when the file itself is loaded.
    """

    path: str
    text: str

    @classmethod
    def read(cls, path: str | os.PathLike[str]) -> ScenarioRecord:
        """The record of the scenario file at ``path`` (its absolute path and its text)."""
        file = Path(path)
        try:
            text = file.read_text(encoding="utf-8-sig")
        except (OSError, UnicodeDecodeError) as err:
            msg = f"cannot record the scenario {file}: {err}"
            raise BagError(msg) from err
        return cls(os.path.abspath(file), text)

    def as_metadata(self) -> dict[str, str]:
        return {"path": self.path, "text": self.text}


#: Name of the MCAP metadata record that holds the :class:`ScenarioRecord` of a bag.
SCENARIO_RECORD = "athena.scenario"
#: Smallest ``max_bag_size`` (bytes) accepted: a smaller one would split at every commit.
MIN_SPLIT_SIZE = 16 * 1024
#: Smallest ``max_bag_duration`` (s) accepted (rosbag2 counts whole seconds).
MIN_SPLIT_DURATION = 1.0


@dataclass
class _FileInfo:
    """One MCAP file of a bag: its name and what it holds (metadata.yaml ``files``)."""

    name: str
    start_ns: int | None = None
    end_ns: int | None = None
    count: int = 0
    topics: dict[str, int] = field(default_factory=dict)  # messages per topic in this file

    def as_metadata(self) -> dict[str, Any]:
        start = self.start_ns or 0
        duration = (self.end_ns - start) if self.end_ns is not None else 0
        return {
            "path": self.name,
            "starting_time": {"nanoseconds_since_epoch": start},
            "duration": {"nanoseconds": duration},
            "message_count": self.count,
        }


class BagWriter:
    """Write a rosbag2 MCAP directory; a context manager that closes (finalizes) on exit.

    >>> with BagWriter("runs/demo") as bag:
    ...     bag.add_topic("/downhole/tension", "std_msgs/msg/Float64")
    ...     bag.write("/downhole/tension", 1_000_000, float64(1234.5))

    ``path`` must not exist.  The MCAP files are ``NAME_0.mcap``,
    ``NAME_1.mcap``, … (``NAME`` the folder's name, or ``file_stem`` where the
    folder is a staging folder that will be renamed).

    Splitting (long jobs), as ``ros2 bag record --max-bag-size / --max-bag-duration``
    does: with ``max_bag_size`` (bytes, at least :data:`MIN_SPLIT_SIZE`) or
    ``max_bag_duration`` (s of log time, at least :data:`MIN_SPLIT_DURATION`)
    set (0 = no limit), the file in progress is finished (summary, fsync) and
    the next one started before the first message that would take it to the
    size (the file so far plus the open chunk, uncompressed, plus the message)
    or whose log time is ``max_bag_duration`` or more after the file's first
    message.  Every file is a complete MCAP file with every topic's schema
    and channel and the bag's :class:`ScenarioRecord`; ``metadata.yaml``
    lists them all in ``relative_file_paths`` and ``files`` (each with its
    own start, duration and message count).  A file may pass
    ``max_bag_size`` by one message and its summary (a few KiB); the chunk
    size is capped at a quarter of ``max_bag_size`` so that the estimate
    stays close.

    Flush policy (crash safety).  Written messages wait in memory and are
    *committed* (closed into a chunk and written to the file) when
    ``chunk_size`` bytes (default 512 KiB) have come since the last commit,
    when a message comes ``flush_interval`` seconds of wall time (default
    1 s) after the last commit, at :meth:`flush` and at :meth:`close`.  A commit writes the new
    chunk (with its message indexes) followed by a valid end of file
    (:data:`_OPEN_TAIL`: Data End, a Footer without summary, the magic) in
    one ``pwrite`` at the end of the data, over the previous end of file, and
    then rewrites ``metadata.yaml`` (atomically, by rename) with the committed
    counts (rosbags takes the counts from it).  So between commits the file on disk is a complete, valid MCAP
    file holding every committed message: a process killed at any moment
    leaves a bag that rosbags, mcap's reader and ``ros2 bag`` open as is,
    with everything up to the last commit (only a kill inside the commit's
    ``pwrite`` itself leaves a file without its end; :func:`read_bag` reads
    that up to its last complete chunk and ``athena bag repair`` rewrites
    it).  The clean close writes the full summary (schemas, channels,
    statistics, chunk and metadata indexes) and fsyncs the file.  A new
    file of a split bag is listed in ``metadata.yaml`` as soon as it exists.

    Order.  A file without an index is read in file order, and rosbags
    refuses one whose messages are not in log-time order.  The live node's
    messages come slightly out of order (a sample stamped with model time
    after a diagnostic stamped with the clock), so a commit sorts the waiting
    messages by log time and writes only those older than the newest by
    more than ``reorder_window`` (default 1 s, more than the node's
    ``max_lag``); the younger ones wait for the next commit.  A message that
    arrives older than what is committed already (more than the window
    late, or after :meth:`flush`, which commits everything) is written all the
    same and :attr:`in_order` becomes False (as when more than
    max(8 × ``chunk_size``, 16 MiB) wait, which commits them all to bound
    memory): mcap's reader and ours still
    read such a crashed file, rosbags only after ``athena bag repair`` (or
    the clean close, whose index orders it).  What a crash loses is what was
    waiting: at most ``flush_interval`` + ``reorder_window`` seconds (or
    ``chunk_size`` bytes) of messages; :meth:`flush` bounds it explicitly.
    """

    def __init__(
        self,
        path: str | os.PathLike[str],
        *,
        flush_interval: float = 1.0,
        chunk_size: int = 512 * 1024,
        compression: bool = True,
        custom_data: Mapping[str, str] | None = None,
        file_stem: str | None = None,
        reorder_window: float = 1.0,
        max_bag_size: int = 0,
        max_bag_duration: float = 0.0,
        scenario: ScenarioRecord | None = None,
    ) -> None:
        self.path = Path(path)
        if isinstance(max_bag_size, bool) or not isinstance(max_bag_size, int) or not (
            max_bag_size == 0 or max_bag_size >= MIN_SPLIT_SIZE
        ):
            msg = (f"max_bag_size {max_bag_size!r}: give 0 (no split) or at least {MIN_SPLIT_SIZE} bytes "
                   f"({MIN_SPLIT_SIZE // 1024} KiB)")
            raise BagError(msg)
        if not (math.isfinite(max_bag_duration) and (max_bag_duration == 0.0 or max_bag_duration >= MIN_SPLIT_DURATION)):
            msg = f"max_bag_duration {max_bag_duration!r}: give 0 (no split) or at least {MIN_SPLIT_DURATION:g} s"
            raise BagError(msg)
        self.max_bag_size = max_bag_size
        self.max_bag_duration_ns = round(max_bag_duration * NS)
        self.flush_interval = flush_interval
        self.chunk_size = min(chunk_size, max_bag_size // 4) if max_bag_size else chunk_size
        self.reorder_window_ns = max(0, round(reorder_window * NS))
        self.compression = CompressionType.ZSTD if compression else CompressionType.NONE
        self.custom_data = dict(custom_data or {})
        self.scenario = scenario
        self._stem = file_stem or self.path.name
        self.mcap_path = self._file_path(0)
        self._closed_files: list[_FileInfo] = []
        self._file = _FileInfo(self.mcap_path.name)
        self._topics: dict[str, _Topic] = {}
        self._schemas: dict[tuple[str, str, bytes], int] = {}
        self._writer: McapWriter | None = None
        self._stream = _PendingStream()
        self._fd: int | None = None
        self._open_chunk_bytes = 0  # message bytes in the mcap writer's open chunk (size estimate)
        self._start_ns: int | None = None
        self._end_ns: int | None = None
        self._last_flush = time.monotonic()
        self._failed = False
        self._pending: list[_Pending] = []
        self._pending_bytes = 0
        self._new_bytes = 0  # written since the last commit
        self._arrivals = 0
        self._newest_ns: int | None = None
        self._committed_max_ns: int | None = None
        #: False once a message had to be committed after a newer one (see the class docstring).
        self.in_order = True
        self.commits = 0

    def _file_path(self, index: int) -> Path:
        return self.path / f"{self._stem}_{index}.mcap"

    @property
    def files(self) -> list[Path]:
        """The bag's MCAP files so far, in order (the last one is being written while open)."""
        return [self.path / f.name for f in self._closed_files] + ([self.mcap_path] if self._writer else [])

    # -- lifecycle
    def open(self) -> BagWriter:
        if os.path.lexists(self.path):
            msg = f"cannot record to {self.path}: it exists already; choose a new directory"
            raise BagError(msg)
        try:
            self.path.mkdir(parents=True)
        except OSError as err:
            msg = f"cannot create bag {self.path}: {err.strerror}"
            raise BagError(msg) from err
        self._open_file(0)
        return self

    def _open_file(self, index: int) -> None:
        """Create ``NAME_<index>.mcap``: header, the scenario record, every topic's schema and channel."""
        path = self._file_path(index)
        try:
            fd = os.open(path, os.O_WRONLY | os.O_CREAT | os.O_EXCL | getattr(os, "O_CLOEXEC", 0), 0o644)
        except OSError as err:
            self._failed = True
            msg = f"cannot create bag file {path}: {err.strerror}"
            raise BagError(msg) from err
        self._fd = fd
        self.mcap_path = path
        self._file = _FileInfo(path.name)
        self._stream = _PendingStream()
        self._schemas = {}
        self._open_chunk_bytes = 0
        writer = McapWriter(self._stream, chunk_size=self.chunk_size, compression=self.compression)  # type: ignore[arg-type]
        writer.start(profile="ros2", library="athena_ros")
        if self.scenario is not None:
            writer.add_metadata(SCENARIO_RECORD, self.scenario.as_metadata())
        self._writer = writer
        for topic in self._topics.values():
            topic.channel_id = self._register(writer, topic)
        self._commit()
        self._write_metadata()
        self._last_flush = time.monotonic()

    def _finish_file(self) -> None:
        """Close the file in progress: the rest of its chunk, the ``rosbag2`` metadata record, the summary, fsync."""
        writer, fd = self._writer, self._fd
        assert writer is not None and fd is not None
        self._writer, self._fd = None, None
        try:
            serialized = yaml.safe_dump(self._metadata(only=self._file)["rosbag2_bagfile_information"])
            writer.add_metadata("rosbag2", {"serialized_metadata": serialized})
            writer.finish()
            self._commit(final=True, fd=fd)
            try:
                os.fsync(fd)
            except OSError as err:
                self._raise_write_error(err)
        finally:
            os.close(fd)
        self._closed_files.append(self._file)

    def _split(self) -> None:
        """Finish the file in progress and go on in the next one (the class docstring)."""
        self._finish_file()
        self._open_file(len(self._closed_files))

    def close(self) -> None:
        """Finish the MCAP file (summary, footer), fsync it and write the final ``metadata.yaml``."""
        if self._writer is None:
            return
        if self._failed:  # a commit failed (disk full): the file holds the last good commit; don't write over it
            fd, self._writer, self._fd = self._fd, None, None
            if fd is not None:
                os.close(fd)
            return
        try:
            self._feed(everything=True)
        except BaseException:
            fd, self._writer, self._fd = self._fd, None, None
            if fd is not None:
                os.close(fd)
            raise
        self._finish_file()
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
        store = typestore()
        msgdef, _ = store.generate_msgdef(msgtype, ros_version=2)
        profiles = qos_profiles(qos) if isinstance(qos, QosKind) else list(qos)
        self.add_channel(name, msgtype, schema_encoding="ros2msg", schema=msgdef.encode(),
                         qos_profiles=[dict(q) for q in dump_qos_v9(profiles)], type_hash=store.hash_rihs01(msgtype))

    def add_channel(
        self,
        name: str,
        msgtype: str,
        *,
        schema_encoding: str,
        schema: bytes | None,
        qos_profiles: list[dict[str, Any]],
        type_hash: str = "",
        message_encoding: str = "cdr",
    ) -> None:
        """Register a topic with its schema as given (e.g. copied from another bag; None: schemaless);
        again with the same type is a no-op."""
        writer = self._require_open()
        if name in self._topics:
            if self._topics[name].msgtype != msgtype:
                msg = f"topic {name} is already in {self.path} as {self._topics[name].msgtype}, not {msgtype}"
                raise BagError(msg)
            return
        topic = _Topic(name, msgtype, 0, qos_profiles, type_hash, message_encoding, schema_encoding=schema_encoding,
                       schema=None if schema is None else bytes(schema))
        topic.channel_id = self._register(writer, topic)
        self._topics[name] = topic

    def _register(self, writer: McapWriter, topic: _Topic) -> int:
        """The topic's schema (once per file) and channel in the file in progress; its channel id there."""
        schema_id = 0
        if topic.schema is not None:
            key = (topic.msgtype, topic.schema_encoding, topic.schema)
            if key not in self._schemas:
                self._schemas[key] = writer.register_schema(topic.msgtype, topic.schema_encoding, topic.schema)
            schema_id = self._schemas[key]
        return writer.register_channel(
            topic.name,
            topic.encoding,
            schema_id,
            {"offered_qos_profiles": yaml.safe_dump(topic.qos, sort_keys=False).strip()},
        )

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

    def write_raw(self, topic: str, timestamp_ns: int, data: bytes, *, publish_time_ns: int | None = None) -> None:
        """Write an already CDR-serialized message (e.g. from an rclpy raw subscription)."""
        self._require_open()
        entry = self._topics.get(topic)
        if entry is None:
            msg = f"topic {topic} was not added to {self.path}"
            raise BagError(msg)
        stamp = int(timestamp_ns)
        if not 0 <= stamp < 2**64:
            msg = f"time stamp {stamp} ns on {topic} in {self.path} is outside 0 … 2^64 ns"
            raise BagError(msg)
        published = stamp if publish_time_ns is None else int(publish_time_ns)
        self._pending.append(_Pending(stamp, self._arrivals, entry, published, bytes(data)))
        self._arrivals += 1
        self._pending_bytes += len(data) + 32
        self._new_bytes += len(data) + 32
        entry.count += 1
        self._newest_ns = stamp if self._newest_ns is None else max(self._newest_ns, stamp)
        if self._new_bytes >= self.chunk_size or time.monotonic() - self._last_flush >= self.flush_interval:
            self._commit_waiting(everything=self._pending_bytes >= max(8 * self.chunk_size, _WAITING_LIMIT))

    def add_attachment(self, name: str, media_type: str, data: bytes, *, log_time_ns: int, create_time_ns: int) -> None:
        """An MCAP attachment (committed with the next chunk)."""
        self._require_open().add_attachment(create_time_ns, log_time_ns, name, media_type, data)

    def add_metadata(self, name: str, data: Mapping[str, str]) -> None:
        """An MCAP metadata record in the file in progress (committed with the next chunk)."""
        self._require_open().add_metadata(name, dict(data))

    def flush(self) -> None:
        """Commit every waiting message (a chunk and a valid end of file) and refresh ``metadata.yaml``."""
        self._require_open()
        self._commit_waiting(everything=True)

    # -- internals
    def _commit_waiting(self, *, everything: bool) -> None:
        self._feed(everything=everything)
        writer = self._require_open()
        writer.flush()
        self._open_chunk_bytes = 0
        self._commit()
        self._write_metadata()
        self._last_flush = time.monotonic()

    def _split_before(self, p: _Pending) -> bool:
        """Whether ``p`` starts the next file (the class docstring, "Splitting")."""
        file = self._file
        if file.count == 0:
            return False
        if self.max_bag_duration_ns and file.start_ns is not None and p.stamp - file.start_ns >= self.max_bag_duration_ns:
            return True
        size = self._stream.tell() + self._open_chunk_bytes + len(p.data) + 32
        return bool(self.max_bag_size) and size > self.max_bag_size

    def _feed(self, *, everything: bool) -> None:
        """Hand the waiting messages to the mcap writer in log-time order: all, or those older than the
        newest by more than the reorder window (the class docstring); split files on the way."""
        if not self._pending:
            return
        self._pending.sort()
        if everything or self._newest_ns is None:
            cut = len(self._pending)
        else:
            watermark = self._newest_ns - self.reorder_window_ns
            cut = next((i for i, p in enumerate(self._pending) if p.stamp > watermark), len(self._pending))
        ready, self._pending = self._pending[:cut], self._pending[cut:]
        self._pending_bytes = sum(len(p.data) + 32 for p in self._pending)
        self._new_bytes = 0
        splitting = bool(self.max_bag_size or self.max_bag_duration_ns)
        for p in ready:
            if splitting and self._split_before(p):
                self._split()
            writer = self._require_open()
            if self._committed_max_ns is not None and p.stamp < self._committed_max_ns:
                self.in_order = False
            before = self._stream.tell()
            writer.add_message(p.topic.channel_id, log_time=p.stamp, data=p.data, publish_time=p.publish_time,
                               sequence=p.topic.committed % 2**32)
            self._open_chunk_bytes = 0 if self._stream.tell() != before else self._open_chunk_bytes + len(p.data) + 32
            p.topic.committed += 1
            self._committed_max_ns = p.stamp if self._committed_max_ns is None else max(self._committed_max_ns, p.stamp)
            self._start_ns = p.stamp if self._start_ns is None else min(self._start_ns, p.stamp)
            self._end_ns = p.stamp if self._end_ns is None else max(self._end_ns, p.stamp)
            file = self._file
            file.start_ns = p.stamp if file.start_ns is None else min(file.start_ns, p.stamp)
            file.end_ns = p.stamp if file.end_ns is None else max(file.end_ns, p.stamp)
            file.count += 1
            file.topics[p.topic.name] = file.topics.get(p.topic.name, 0) + 1

    def _require_open(self) -> McapWriter:
        if self._failed:
            msg = f"bag {self.path} stopped recording after a failed write"
            raise BagError(msg)
        if self._writer is None:
            msg = f"bag {self.path} is not open for writing"
            raise BagError(msg)
        return self._writer

    def _raise_write_error(self, err: OSError) -> None:
        self._failed = True
        msg = f"cannot write bag {self.mcap_path}: {err.strerror or err}"
        raise BagError(msg) from err

    def _commit(self, *, final: bool = False, fd: int | None = None) -> None:
        """Write the pending bytes at the end of the data, then a valid end of file (see the class docstring)."""
        fd = self._fd if fd is None else fd
        stream = self._stream
        data = bytes(stream.buffer)
        if not data and not final and stream.committed:
            return
        try:
            assert fd is not None
            _pwrite_all(fd, data if final else data + _OPEN_TAIL, stream.committed)
            if final:
                os.ftruncate(fd, stream.committed + len(data))
        except OSError as err:
            self._raise_write_error(err)
        stream.committed += len(data)
        stream.buffer.clear()
        self.commits += 1

    def _metadata(self, *, only: _FileInfo | None = None) -> dict[str, Any]:
        """metadata.yaml of the bag so far; with ``only``, of that one file as if it were the bag (the
        ``rosbag2`` record each MCAP file ends with: its size does not grow with the number of files)."""
        start = self._start_ns or 0
        duration = (self._end_ns - start) if self._end_ns is not None else 0
        count = sum(t.committed for t in self._topics.values())
        counts = {name: t.committed for name, t in self._topics.items()}
        files = list(self._closed_files) + ([self._file] if self._writer is not None else [])
        if only is not None:
            files = [only]
            start = only.start_ns or 0
            duration, count = only.as_metadata()["duration"]["nanoseconds"], only.count
            counts = {name: only.topics.get(name, 0) for name in self._topics}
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
                            "serialization_format": t.encoding,
                            "offered_qos_profiles": t.qos,
                            "type_description_hash": t.type_hash,
                        },
                        "message_count": counts[t.name],
                    }
                    for t in self._topics.values()
                ],
                "compression_format": "",
                "compression_mode": "",
                "relative_file_paths": [f.name for f in files],
                "files": [f.as_metadata() for f in files],
                "custom_data": self.custom_data or None,
                "ros_distro": "jazzy",
            }
        }

    def _write_metadata(self) -> None:
        target = self.path / "metadata.yaml"
        tmp = target.with_suffix(".yaml.tmp")
        try:
            tmp.write_text(yaml.dump(self._metadata(), Dumper=_YamlDumper, sort_keys=False), encoding="utf-8")
            tmp.replace(target)
        except OSError as err:
            msg = f"cannot write {target}: {err.strerror or err}"
            raise BagError(msg) from err


# --------------------------------------------------------------------------- reading


class BagMessage(NamedTuple):
    """One recorded message: resolved ``topic``, log time (ns), type, decoded ``value``, CDR ``data``.

    ``value`` is None when the bag was read with ``decode=False`` (:func:`decode` decodes it then).
    """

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


#: The largest metadata.yaml read (a rosbag2 file lists topics and files: kilobytes).
METADATA_LIMIT = 16 * 1024 * 1024


def _metadata_error(meta: Path, text: str) -> BagError:
    return BagError(f"{meta}: {text}; `athena bag repair {meta.parent}` rewrites it from the MCAP file")


def _listed_files(root: Path) -> list[Path] | None:
    """The MCAP files ``root/metadata.yaml`` lists (None without a metadata file); BagError if it is unusable.

    Checks what athena relies on: a mapping ``rosbag2_bagfile_information``
    with ``storage_identifier`` ``mcap`` and ``relative_file_paths`` a list
    of file names inside the bag directory.
    """
    meta = root / "metadata.yaml"
    if not os.path.lexists(meta):
        return None
    if not meta.is_file():
        raise _metadata_error(meta, "is not a regular file")
    if meta.stat().st_size > METADATA_LIMIT:
        raise _metadata_error(meta, f"is larger than {METADATA_LIMIT // 2**20} MiB: not rosbag2 metadata")
    try:
        document = yaml.safe_load(meta.read_text(encoding="utf-8-sig"))
    except yaml.YAMLError as err:
        mark = getattr(err, "problem_mark", None)
        where = f" at line {mark.line + 1}" if mark is not None else ""
        problem = getattr(err, "problem", None) or type(err).__name__
        raise _metadata_error(meta, f"is not valid YAML{where} ({problem})") from err
    except (OSError, UnicodeDecodeError, RecursionError) as err:
        raise _metadata_error(meta, f"cannot be read ({err})") from err
    info = document.get("rosbag2_bagfile_information") if isinstance(document, dict) else None
    if not isinstance(info, dict):
        raise _metadata_error(meta, "has no mapping rosbag2_bagfile_information")
    storage = info.get("storage_identifier", "")
    if not isinstance(storage, str):
        raise _metadata_error(meta, f"storage_identifier must be text, not {type(storage).__name__}")
    if storage != "mcap":
        msg = f"{root} uses storage {storage!r}; athena reads only 'mcap' bags"
        raise BagError(msg)
    names = info.get("relative_file_paths")
    if names is None:
        names = []
    if not isinstance(names, list) or not all(isinstance(n, str) for n in names):
        raise _metadata_error(meta, f"relative_file_paths must be a list of file names, not {names!r:.60}")
    files = []
    for name in names:
        rel = Path(name)
        if not name or rel.is_absolute() or ".." in rel.parts:
            raise _metadata_error(meta, f"relative_file_paths entry {name!r} is not a file name inside the bag")
        files.append(root / rel)
    return files


def _split_order(path: Path) -> tuple[str, int, str]:
    """Files of a split bag in their order (``NAME_2.mcap`` before ``NAME_10.mcap``), others by name."""
    stem, sep, index = path.stem.rpartition("_")
    return (stem, int(index), path.name) if sep and index.isdigit() else (path.stem, -1, path.name)


def bag_files(path: str | os.PathLike[str], *, strict: bool = True) -> list[Path]:
    """The MCAP files of a bag: a ``.mcap`` file itself, or a rosbag2 directory's files.

    A directory's ``metadata.yaml`` names its files; without one (a recorder
    killed before writing it) every ``*.mcap`` in it is used, in name order
    (the parts of a split bag by their number).
    A metadata file that is not usable is a :class:`BagError` naming the key;
    with ``strict=False`` (repair) it is ignored and the ``*.mcap`` files are used.
    """
    root = Path(path)
    if root.is_file():
        if root.suffix != ".mcap":
            msg = f"{root} is not an MCAP file or a rosbag2 directory"
            raise BagError(msg)
        return [root]
    if not root.is_dir():
        msg = f"bag {root} does not exist" if not os.path.lexists(root) else f"bag {root} is not a file or directory"
        raise BagError(msg)
    try:
        listed = _listed_files(root)
    except BagError:
        if strict:
            raise
        listed = None
    files = listed or sorted((p for p in root.glob("*.mcap") if p.is_file()), key=_split_order)
    missing = [f for f in files if not f.is_file()]
    if missing or not files:
        msg = f"bag {root} has no MCAP file" + (f" ({missing[0].name} is missing)" if missing else "")
        raise BagError(msg)
    return files


def register_schema(schema: Schema) -> None:
    """Add the types of an unknown ``ros2msg`` schema (concatenated definitions) to the typestore."""
    store = typestore()
    if schema.name in store.types or schema.encoding != "ros2msg":
        return
    text = bytes(schema.data).decode()
    parts = text.split(_ROS2_MSG_SEPARATOR)
    found = dict(get_types_from_msg(parts[0], schema.name))
    for part in parts[1:]:
        header, _, body = part.partition("\n")
        name = header.removeprefix("MSG: ").strip()
        if "/msg/" not in name and name.count("/") == 1:
            name = name.replace("/", "/msg/")
        found.update(get_types_from_msg(body, name))
    store.register({k: v for k, v in found.items() if k not in store.types})


def _deserialize(data: bytes, msgtype: str, topic: str, stamp_ns: int, where: str) -> Any:
    """CDR ``data`` of ``msgtype`` decoded; BagError naming the topic and time if it cannot be.

    Catches every exception: the bytes come from a file, and the typestore's
    decoder fails on bad bytes with whatever Python raises first
    (``struct.error``, ``IndexError``, ``UnicodeDecodeError``…).
    """
    store = typestore()
    if msgtype not in store.types:
        msg = f"{where}: topic {topic}: type {msgtype!r} is not known and its schema gave no definition"
        raise BagError(msg)
    try:
        return store.deserialize_cdr(data, msgtype)
    except KeyError as err:  # a field of a type the schema did not define
        msg = (f"{where}: topic {topic}: the message schema of {msgtype} refers to a type it does not define "
               f"({err}); its messages cannot be decoded")
        raise BagError(msg) from err
    except Exception as err:
        why = " ".join(str(err).split())
        msg = (f"{where}: topic {topic} at t = {stamp_ns / NS:.9f} s: the {msgtype} message cannot be decoded "
               f"({type(err).__name__}: {why})")
        raise BagError(msg) from err


def decode(message: BagMessage) -> Any:
    """The decoded value of ``message`` (read with ``decode=False``); BagError naming topic and time."""
    if message.value is not None:
        return message.value
    return _deserialize(message.data, message.msgtype, message.topic, message.timestamp_ns, "bag message")


class McapScan:
    """The readable records of one MCAP file in file order, stopping cleanly at the first damage.

    Iterate :meth:`records` (chunks are opened, their CRCs checked, and their
    records yielded; a chunk that fails is yielded not at all), or
    :meth:`units` (the same, one list per top-level record: a chunk's
    records, or one record outside a chunk).  Afterwards
    :attr:`problem` says why the read stopped early, if it did (truncation,
    corruption, no footer), and :attr:`finished` whether the file ended
    with its Data End / Footer.  A file that is not MCAP at all raises
    :class:`BagError`.
    """

    def __init__(self, path: Path) -> None:
        self.path = path
        self.problem: str | None = None
        self.finished = False
        self.last_ns: int | None = None
        self.good_offset = 0

    def records(self) -> Iterator[Any]:
        for unit, _ in self.units():
            yield from unit

    def units(self) -> Iterator[tuple[list[Any], bool]]:
        """(records, timed) per top-level record in file order; ``timed``: a chunk or a message outside one
        (the units :func:`_unit_starts` lists)."""
        path = self.path
        size = path.stat().st_size
        with path.open("rb") as stream:
            if not _check_magic(path, stream):
                self.problem = f"{path}: is empty (0 bytes): the recorder stopped before writing anything"
                return
            reader = StreamReader(stream, emit_chunks=True, record_size_limit=max(size, 1))
            try:
                for record in reader.records:
                    timed = isinstance(record, (Chunk, Message))
                    parts = breakup_chunk(record, validate_crc=True) if isinstance(record, Chunk) else [record]
                    for rec in parts:
                        if isinstance(rec, Message):
                            self.last_ns = rec.log_time if self.last_ns is None else max(self.last_ns, rec.log_time)
                        elif isinstance(rec, (DataEnd, Footer)):
                            self.finished = True
                    self.good_offset = stream.tell()
                    yield parts, timed
            except _READ_ERRORS as err:
                where = f"{path}: unreadable from byte {self.good_offset} of {size}"
                last = f"last good message at t = {self.last_ns / NS:.6f} s" if self.last_ns is not None else "no message"
                self.problem = f"{where} ({type(err).__name__}: {err}); {last}; the part before it is usable"
                return
        if not self.finished:
            self.problem = f"{path}: ends at byte {size} without the MCAP footer (recorder stopped early)"


_READ_ERRORS = (McapError, ValueError, EOFError, OSError, struct.error, zstandard.ZstdError)


def _check_magic(path: Path, stream: Any) -> bool:
    """False for an empty file; BagError for one that is not MCAP; the stream is rewound."""
    magic = stream.read(len(MCAP0_MAGIC))
    if not magic:
        return False
    if magic != MCAP0_MAGIC[: len(magic)]:
        msg = f"{path} is not an MCAP file (it starts with {magic!r}, not the MCAP magic)"
        raise BagError(msg)
    stream.seek(0)
    return True


#: Log times are unsigned 64-bit: this is "later than any message".
_NEVER = 2**64 - 1


def _unit_starts(path: Path) -> tuple[array[int], int]:
    """For each timed unit of the file (a chunk, or a message outside one), in file order, the earliest
    log time of the units *after* it (:data:`_NEVER` after the last); and the file's earliest log time.

    Read from the chunk records' ``message_start_time`` without decompressing anything, up to the end
    or the first damage.  A message of unit k may be yielded in log-time order once unit k is read and
    its time is not later than this bound: no later unit holds an earlier message.
    """
    starts: array[int] = array("Q")
    size = path.stat().st_size
    with path.open("rb") as stream:
        if not _check_magic(path, stream):
            return starts, _NEVER
        reader = StreamReader(stream, emit_chunks=True, record_size_limit=max(size, 1))
        try:
            for record in reader.records:
                if isinstance(record, Chunk):
                    starts.append(min(max(record.message_start_time, 0), _NEVER))
                elif isinstance(record, Message):
                    starts.append(min(max(record.log_time, 0), _NEVER))
                elif isinstance(record, (DataEnd, Footer)):
                    break
        except _READ_ERRORS:
            pass
    later = _NEVER
    for k in range(len(starts) - 1, -1, -1):
        here = starts[k]
        starts[k] = later
        later = min(later, here)
    return starts, later


class BagStream:
    """The messages of a bag in log-time order, read lazily: memory stays bounded whatever the bag's length.

    ``for message in BagStream(path): ...`` yields :class:`BagMessage` s (only
    ``topics``, decoded unless ``decode=False``) in the order of a stable
    sort by log time of all files' messages in file order (what
    :func:`read_bag` returns as a list).  Each file is read twice: once
    without decompressing (the start time of every chunk), then chunk by
    chunk; a message waits in a heap only until no later chunk can hold an
    earlier one, so a file in log-time order (every athena bag, a rosbag2
    recording) holds at most one chunk's messages at a time, and a file that
    is not holds what its disorder needs.  Files of a split bag are opened
    only when the log time reaches their first message: the files whose
    times overlap are open at once, not all.  :attr:`max_held` is the
    largest number of messages held at once.

    Damage never raises here (as in :func:`scan_bag`): once iterated,
    :attr:`problem` says what stopped the read of which file, if anything.
    Missing files, not MCAP, an unusable ``metadata.yaml`` and, with
    ``decode``, schemas or messages that cannot be decoded raise
    :class:`BagError` (naming file and topic) when they are met.
    """

    def __init__(
        self, path: str | os.PathLike[str], *, topics: Iterable[str] | None = None, decode: bool = True
    ) -> None:
        self.path = Path(path)
        self.files = bag_files(path)
        self.wanted = set(topics) if topics is not None else None
        self.decode = decode
        self.problem: str | None = None
        self.held = 0
        self.max_held = 0
        self.count = 0

    def __iter__(self) -> Iterator[BagMessage]:
        self.problem, self.held, self.max_held, self.count = None, 0, 0, 0
        problems: dict[int, str] = {}
        read = [_unit_starts(f) for f in self.files]
        layouts = [layout for layout, _ in read]
        # a file without messages is read at once (for its problem, if any); the others from their first time
        firsts = [earliest if layout else 0 for layout, earliest in read]
        pending = deque(sorted(range(len(self.files)), key=lambda i: (firsts[i], i)))
        heap: list[tuple[int, int, int, BagMessage, Iterator[BagMessage]]] = []
        order = 0

        def activate(index: int) -> None:
            nonlocal order
            stream = self._file_messages(self.files[index], layouts[index], problems, index)
            first = next(stream, None)
            if first is not None:
                heapq.heappush(heap, (first.timestamp_ns, index, order, first, stream))
                order += 1
                self._hold(1)

        while heap or pending:
            if pending and (not heap or firsts[pending[0]] <= heap[0][0]):
                activate(pending.popleft())
                continue
            _, index, _, message, stream = heapq.heappop(heap)
            self._hold(-1)
            self.count += 1
            yield message
            following = next(stream, None)
            if following is not None:
                heapq.heappush(heap, (following.timestamp_ns, index, order, following, stream))
                order += 1
                self._hold(1)
        self.problem = "; ".join(problems[i] for i in sorted(problems)) or None

    def _hold(self, change: int) -> None:
        self.held += change
        self.max_held = max(self.max_held, self.held)

    def _file_messages(
        self, path: Path, later: array[int], problems: dict[int, str], index: int
    ) -> Iterator[BagMessage]:
        """One file's wanted messages in log-time order (stable), held only as long as needed."""
        schemas: dict[int, Schema] = {}
        channels: dict[int, Channel] = {}
        registered: set[int] = set()
        waiting: list[tuple[int, int, BagMessage]] = []
        sequence = 0
        unit = -1
        scan = McapScan(path)
        try:
            for records, timed in scan.units():
                for rec in records:
                    if isinstance(rec, Schema):
                        schemas[rec.id] = rec
                    elif isinstance(rec, Channel):
                        channels[rec.id] = rec
                    elif isinstance(rec, Message):
                        message = self._message(path, rec, schemas, channels, registered)
                        if message is not None:
                            heapq.heappush(waiting, (message.timestamp_ns, sequence, message))
                            sequence += 1
                            self._hold(1)
                if timed:
                    unit += 1
                # past the units the first pass saw (it cannot happen: same parser): hold until the end
                bound = later[unit] if 0 <= unit < len(later) else -1
                while waiting and waiting[0][0] <= bound:
                    self._hold(-1)
                    yield heapq.heappop(waiting)[2]
            if scan.problem:
                problems[index] = scan.problem
            while waiting:
                self._hold(-1)
                yield heapq.heappop(waiting)[2]
        finally:
            self._hold(-len(waiting))

    def _message(
        self, path: Path, rec: Message, schemas: dict[int, Schema], channels: dict[int, Channel], registered: set[int]
    ) -> BagMessage | None:
        channel = channels.get(rec.channel_id)
        if channel is None:
            return None
        if self.wanted is not None and channel.topic not in self.wanted:
            return None
        schema = schemas.get(channel.schema_id)
        msgtype = schema.name if schema else ""
        value: Any = None
        if self.decode:
            if schema is None or channel.message_encoding != "cdr":
                what = "no schema" if schema is None else f"message encoding {channel.message_encoding!r}"
                msg = f"{path}: topic {channel.topic} has {what}; athena decodes only ros2msg/cdr topics"
                raise BagError(msg)
            if schema.id not in registered:
                try:
                    register_schema(schema)
                except Exception as err:
                    why = " ".join(str(err).split())
                    msg = (f"{path}: topic {channel.topic}: the message schema of {schema.name!r} "
                           f"({schema.encoding}) cannot be parsed ({type(err).__name__}: {why})")
                    raise BagError(msg) from err
                registered.add(schema.id)
            value = _deserialize(bytes(rec.data), msgtype, channel.topic, rec.log_time, str(path))
        return BagMessage(channel.topic, rec.log_time, msgtype, value, bytes(rec.data))


def iter_bag(
    path: str | os.PathLike[str], *, topics: Iterable[str] | None = None, decode: bool = True
) -> BagStream:
    """The messages of a bag in log-time order, streamed in bounded memory (:class:`BagStream`)."""
    return BagStream(path, topics=topics, decode=decode)


def scan_bag(
    path: str | os.PathLike[str], *, topics: Iterable[str] | None = None, decode: bool = True
) -> BagScan:
    """Read every readable message of a bag (optionally only ``topics``), sorted by log time, into a list.

    Never raises for a damaged file: the problem is returned in
    :attr:`BagScan.problem`.  Missing files, wrong formats (not MCAP,
    unusable ``metadata.yaml``) and, with ``decode``, schemas or messages that
    cannot be decoded raise :class:`BagError` naming the file and topic.
    For a bag of any length, iterate :func:`iter_bag` instead.
    """
    stream = BagStream(path, topics=topics, decode=decode)
    messages = list(stream)
    return BagScan(messages, stream.problem)


def read_bag(
    path: str | os.PathLike[str],
    *,
    topics: Iterable[str] | None = None,
    allow_truncated: bool = False,
    decode: bool = True,
) -> list[BagMessage]:
    """The messages of a bag in log-time order, as a list (small bags; :func:`iter_bag` streams).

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


def bag_topics(path: str | os.PathLike[str]) -> dict[str, tuple[str, int]]:
    """Every topic of a bag with messages: resolved name → (type, message count), in first-seen order.

    From each file's summary (channels and statistics) where it has one, else
    from one pass over its records (in bounded memory).  Damage is not an
    error here: what is readable counts.
    """
    found: dict[str, tuple[str, int]] = {}

    def add(topic: str, msgtype: str, count: int) -> None:
        if count > 0:
            previous = found.get(topic, (msgtype, 0))
            found[topic] = (previous[0], previous[1] + count)

    for file in bag_files(path):
        summary = _summary(file)
        if summary is not None:
            counts = summary.statistics.channel_message_counts if summary.statistics else {}
            for cid, channel in summary.channels.items():
                schema = summary.schemas.get(channel.schema_id)
                add(channel.topic, schema.name if schema else "", int(counts.get(cid, 0)))
            continue
        schemas: dict[int, Schema] = {}
        channels: dict[int, Channel] = {}
        per_channel: dict[int, int] = {}
        for rec in McapScan(file).records():
            if isinstance(rec, Schema):
                schemas[rec.id] = rec
            elif isinstance(rec, Channel):
                channels[rec.id] = rec
            elif isinstance(rec, Message) and rec.channel_id in channels:
                per_channel[rec.channel_id] = per_channel.get(rec.channel_id, 0) + 1
        for cid, count in per_channel.items():
            schema = schemas.get(channels[cid].schema_id)
            add(channels[cid].topic, schema.name if schema else "", count)
    return found


def _summary(path: Path) -> Any:
    """The summary of a finished MCAP file with statistics, or None (no summary, damage, not MCAP)."""
    try:
        with path.open("rb") as stream:
            if not _check_magic(path, stream):
                return None
            summary = SeekingReader(stream).get_summary()
    except (BagError, *_READ_ERRORS):
        return None
    if summary is None or summary.statistics is None:
        return None
    return summary


def recorded_scenario(path: str | os.PathLike[str], *, strict: bool = True) -> ScenarioRecord | None:
    """The :class:`ScenarioRecord` a bag was recorded with (the first file that has one), or None.

    Read without decompressing: athena writes the record right after each file's header.
    ``strict`` as for :func:`bag_files`.
    """
    for file in bag_files(path, strict=strict):
        try:
            with file.open("rb") as stream:
                if not _check_magic(file, stream):
                    continue
                reader = StreamReader(stream, emit_chunks=True, record_size_limit=max(file.stat().st_size, 1))
                for record in reader.records:
                    if isinstance(record, McapMetadata) and record.name == SCENARIO_RECORD:
                        text, where = record.metadata.get("text"), record.metadata.get("path")
                        if isinstance(text, str) and isinstance(where, str):
                            return ScenarioRecord(where, text)
                    elif isinstance(record, (DataEnd, Footer)):
                        break
        except _READ_ERRORS:
            continue
    return None
