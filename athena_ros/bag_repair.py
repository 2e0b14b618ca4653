"""``athena bag repair BAG [--out NEW]``: rewrite a damaged bag as a valid one from what is readable.

A bag written by :class:`~athena_ros.bag.BagWriter` stays readable by every
tool after a crash (it ends validly after every commit), but it has no
summary (no chunk index, no statistics) until it is closed, and bags from
elsewhere can be cut short, have a corrupt chunk, or a ``metadata.yaml`` that
is wrong (bad YAML, wrong types, counts that do not match).  Repair reads
every MCAP file of the bag with :class:`~athena_ros.bag.McapScan` up to its
first damage (complete, CRC-checked chunks only), and writes:

* one MCAP file (also for a bag split into several) with the same schemas
  (as recorded, byte for byte), channels (topic, encoding, offered QoS),
  messages (log and publish times, data), attachments, metadata records and
  the recorded scenario (``athena.scenario``), in file order, ending with a full summary
  (schemas, channels, statistics, chunk, attachment and metadata indexes);
* a ``metadata.yaml`` made from what was written (counts, times, topics),
  keeping the old file's ``custom_data`` where it is readable.

Where: with ``--out NEW``, a new bag directory ``NEW`` (which must not exist).
Without it, in place: the repaired bag takes ``BAG``'s name and the original
is kept beside it as ``BAG.orig`` (refused if that exists).  A single
``.mcap`` file is repaired into a file of the same name (``FILE.orig`` kept).
Everything is written into a staging folder beside the target first and
moved into place by rename when complete (:mod:`athena_ros.outdir`).

Nothing after the first damage of a file is recovered (a chunk that fails its
CRC ends the readable part, as in :func:`~athena_ros.bag.read_bag`).  The
report says what was wrong and what was kept.
"""

from __future__ import annotations

import os
from collections.abc import Mapping
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import yaml
from mcap.records import Attachment, Channel, Message, Metadata, Schema
from rosbags.rosbag2.metadata import dump_qos_v9

from athena_ros import bag as bags
from athena_ros import outdir
from athena_ros.errors import BagError, InputError
from athena_ros.twin.topics import QosKind

__all__ = ["RepairReport", "repair_bag"]


@dataclass
class RepairReport:
    """What :func:`repair_bag` read and wrote."""

    source: Path
    output: Path
    backup: Path | None
    files: list[Path]
    problems: list[str] = field(default_factory=list)
    topics: dict[str, int] = field(default_factory=dict)
    attachments: int = 0
    start_ns: int | None = None
    end_ns: int | None = None

    @property
    def messages(self) -> int:
        return sum(self.topics.values())

    def lines(self) -> list[str]:
        span = ""
        if self.start_ns is not None and self.end_ns is not None:
            span = f", log time {self.start_ns / bags.NS:.6f} s to {self.end_ns / bags.NS:.6f} s"
        head = (f"wrote {self.output}: {self.messages} messages on {len(self.topics)} topics{span}"
                + (f", {self.attachments} attachments" if self.attachments else ""))
        out = [head]
        if self.backup is not None:
            out.append(f"the original is kept as {self.backup}")
        out += [f"was: {p}" for p in self.problems] or ["the bag had no damage; rewritten with a full summary"]
        return out


def _qos_of(channel: Channel) -> list[dict[str, Any]]:
    """The channel's offered QoS profiles (rosbag2 writes them as YAML in its metadata), else the default."""
    text = channel.metadata.get("offered_qos_profiles", "")
    try:
        parsed = yaml.safe_load(text) if text else None
    except yaml.YAMLError:
        parsed = None
    if isinstance(parsed, list) and all(isinstance(p, dict) for p in parsed):
        return parsed
    return [dict(q) for q in dump_qos_v9(bags.qos_profiles(QosKind.RELIABLE))]


def _type_hash(schema: Schema | None) -> str:
    if schema is None:
        return ""
    try:
        bags.register_schema(schema)
        return str(bags.typestore().hash_rihs01(schema.name))
    except Exception:  # a schema athena cannot parse keeps no hash; its bytes are copied all the same
        return ""


def _custom_data(root: Path) -> dict[str, str]:
    try:
        document = yaml.safe_load((root / "metadata.yaml").read_text(encoding="utf-8-sig"))
        custom = document["rosbag2_bagfile_information"].get("custom_data")
    except Exception:  # unreadable metadata: nothing to keep
        return {}
    if isinstance(custom, Mapping):
        return {str(k): str(v) for k, v in custom.items()}
    return {}


#: MCAP metadata records the repaired file gets anew rather than copied: the writer's own ``rosbag2`` record
#: (at its close) and the bag's scenario (once, right after the header, as :class:`~athena_ros.bag.BagWriter` writes it).
_REWRITTEN_METADATA = ("rosbag2", bags.SCENARIO_RECORD)


def _copy_file(path: Path, writer: bags.BagWriter, report: RepairReport) -> None:
    schemas: dict[int, Schema] = {}
    channels: dict[int, tuple[str, str]] = {}
    scan = bags.McapScan(path)
    for rec in scan.records():
        if isinstance(rec, Schema):
            schemas[rec.id] = rec
        elif isinstance(rec, Channel):
            schema = schemas.get(rec.schema_id)
            msgtype = schema.name if schema is not None else ""
            writer.add_channel(
                rec.topic,
                msgtype,
                schema_encoding=schema.encoding if schema is not None else "",
                schema=bytes(schema.data) if schema is not None else None,
                qos_profiles=_qos_of(rec),
                type_hash=_type_hash(schema),
                message_encoding=rec.message_encoding,
            )
            channels[rec.id] = (rec.topic, msgtype)
        elif isinstance(rec, Message):
            known = channels.get(rec.channel_id)
            if known is None:
                report.problems.append(f"{path}: a message on unknown channel {rec.channel_id} (dropped)")
                continue
            topic = known[0]
            writer.write_raw(topic, rec.log_time, bytes(rec.data), publish_time_ns=rec.publish_time)
            report.topics[topic] = report.topics.get(topic, 0) + 1
            report.start_ns = rec.log_time if report.start_ns is None else min(report.start_ns, rec.log_time)
            report.end_ns = rec.log_time if report.end_ns is None else max(report.end_ns, rec.log_time)
        elif isinstance(rec, Attachment):
            writer.add_attachment(rec.name, rec.media_type, bytes(rec.data), log_time_ns=rec.log_time,
                                  create_time_ns=rec.create_time)
            report.attachments += 1
        elif isinstance(rec, Metadata) and rec.name not in _REWRITTEN_METADATA:
            writer.add_metadata(rec.name, rec.metadata)
    if scan.problem:
        report.problems.append(scan.problem)


def repair_bag(source: str | os.PathLike[str], out: str | os.PathLike[str] | None = None) -> RepairReport:
    """Rewrite the bag ``source`` as a valid bag (module docstring); in place unless ``out`` is given."""
    src = Path(source)
    files = bags.bag_files(src, strict=False)
    single_file = src.is_file()
    option = "--out" if out is not None else "BAG"
    target = outdir.absolute(out if out is not None else src, option)
    backup = None
    if out is None:
        backup = target.with_name(target.name + ".orig")
        if os.path.lexists(backup):
            msg = f"{option} {src}: the backup {backup} exists already; move it away or give --out NEW"
            raise InputError(msg)
    else:
        if os.path.lexists(target):
            msg = f"--out {target}: exists already; a repaired bag goes to a new folder"
            raise InputError(msg)
        outdir.check_target(target, option)
    report = RepairReport(source=src, output=target, backup=backup, files=files)
    if not single_file:
        try:
            bags.bag_files(src, strict=True)
        except BagError as err:
            report.problems.append(str(err).split("; `athena bag repair", 1)[0])
    stem = target.stem if single_file and out is None else target.name
    custom = _custom_data(src) if not single_file else {}
    custom.setdefault("repaired_by", "athena bag repair")
    with outdir.staging_beside(target, option) as staging:
        writer = bags.BagWriter(staging / "bag", flush_interval=float("inf"), custom_data=custom, file_stem=stem,
                                scenario=bags.recorded_scenario(src, strict=False))
        writer.open()
        try:
            for path in files:
                _copy_file(path, writer, report)
        finally:
            writer.close()
        if single_file and out is None:
            outdir.install(writer.mcap_path, target, backup=backup, option=option)
        else:
            outdir.install(staging / "bag", target, backup=backup, option=option)
    return report
