"""rosbag2 MCAP bags: write → read round trips with three readers, crash safety, truncation, run/ bags."""

from __future__ import annotations

import os
import subprocess
import sys
import textwrap
import warnings
from pathlib import Path
from typing import Any

import numpy as np
import pytest
import yaml
from mcap.reader import make_reader
from mcap_ros2.decoder import DecoderFactory
from rosbags.rosbag2 import Reader

from athena_ros import bag as bags
from athena_ros.errors import BagError
from athena_ros.twin import topics
from athena_ros.twin.diagnostics import DiagnosticEntry, diagnostic_array
from athena_ros.twin.messages import write_simulation_bag

DATA = Path(__file__).parent / "data" / "bags"
T0 = 1_704_067_200 * bags.NS


def _value(kind: str, i: int) -> Any:
    if kind == topics.FLOAT64:
        return bags.float64(0.25 * i - 3.0)
    if kind == topics.STRING:
        return bags.string(f"line {i}: jar latched")
    if kind == topics.FLOAT64_ARRAY:
        return bags.float64_array(np.linspace(0.0, 100.0 * i, 7))
    if kind == topics.DIAGNOSTIC_ARRAY:
        entry = DiagnosticEntry(i % 4, "athena_twin: timing", f"window {i}", {"real_time_factor": f"{i}"})
        return diagnostic_array(T0 + i, [entry])
    return bags.clock(T0 + i * 1000)


def _same(kind: str, a: Any, b: Any) -> bool:
    """Equality of a decoded message with the one written, for each message kind."""
    if kind == topics.FLOAT64_ARRAY:
        return bool(np.array_equal(np.asarray(a.data), np.asarray(b.data))) and a.layout.dim[0].label == "md"
    if kind == topics.DIAGNOSTIC_ARRAY:
        sa, sb = a.status[0], b.status[0]
        return (int(sa.level), sa.name, sa.values[0].value) == (int(sb.level), sb.name, sb.values[0].value)
    if kind == topics.CLOCK:
        return (a.clock.sec, a.clock.nanosec) == (b.clock.sec, b.clock.nanosec)
    return bool(a.data == b.data)


def _mcap_messages(path: Path) -> list[Any]:
    """(schema, channel, message, decoded) with the mcap reader and mcap-ros2-support's decoder."""
    with path.open("rb") as stream:
        reader = make_reader(stream, decoder_factories=[DecoderFactory()])
        return list(reader.iter_decoded_messages(log_time_order=True))


KINDS = (topics.FLOAT64, topics.STRING, topics.FLOAT64_ARRAY, topics.DIAGNOSTIC_ARRAY, topics.CLOCK)


@pytest.mark.parametrize("msgtype", KINDS)
def test_round_trip_with_rosbags_mcap_and_our_reader(tmp_path: Path, msgtype: str) -> None:
    """Every message kind the twin records reads back equal, with the same type, count and stamps."""
    path = tmp_path / "bag"
    stamps = [T0 + k * 10_000_000 + (k % 3) for k in range(57)]
    written = [_value(msgtype, k) for k in range(len(stamps))]
    with bags.BagWriter(path, chunk_size=2048) as writer:
        writer.add_topic("/x", msgtype)
        for stamp, msg in zip(stamps, written, strict=True):
            writer.write("/x", stamp, msg)

    ours = bags.read_bag(path)
    assert [m.timestamp_ns for m in ours] == stamps
    assert {m.msgtype for m in ours} == {msgtype}
    assert all(_same(msgtype, m.value, w) for m, w in zip(ours, written, strict=True))

    store = bags.typestore()
    with Reader(path) as reader:
        assert reader.message_count == len(stamps)
        assert [(c.topic, c.msgtype) for c in reader.connections] == [("/x", msgtype)]
        got = [(t, store.deserialize_cdr(raw, c.msgtype)) for c, t, raw in reader.messages()]
    assert [t for t, _ in got] == stamps
    assert all(_same(msgtype, m, w) for (_, m), w in zip(got, written, strict=True))

    mcap_msgs = _mcap_messages(path / f"{path.name}_0.mcap")
    assert [m.log_time for _, _, m, _ in mcap_msgs] == stamps
    assert {schema.name for schema, _, _, _ in mcap_msgs} == {msgtype}
    assert {channel.message_encoding for _, channel, _, _ in mcap_msgs} == {"cdr"}
    assert all(_same(msgtype, d, w) for (_, _, _, d), w in zip(mcap_msgs, written, strict=True))


def test_metadata_yaml_is_rosbag2_version_9(tmp_path: Path) -> None:
    path = tmp_path / "bag"
    with bags.BagWriter(path) as writer:
        writer.add_topics([topics.WINCH_VELOCITY, topics.STRING_MD])
        for k in range(5):
            writer.write(topics.WINCH_VELOCITY.bag_name, T0 + k * 1000, bags.float64(k))
        writer.write(topics.STRING_MD.bag_name, T0 + 500, bags.float64_array([0.0, 15.24]))
    info = yaml.safe_load((path / "metadata.yaml").read_text())["rosbag2_bagfile_information"]
    assert info["version"] == 9
    assert info["storage_identifier"] == "mcap"
    assert info["message_count"] == 6
    assert info["starting_time"]["nanoseconds_since_epoch"] == T0
    assert info["duration"]["nanoseconds"] == 4000
    assert info["relative_file_paths"] == ["bag_0.mcap"]
    by_topic = {t["topic_metadata"]["name"]: t for t in info["topics_with_message_count"]}
    assert by_topic["/surface/winch/velocity"]["message_count"] == 5
    assert by_topic["/surface/winch/velocity"]["topic_metadata"]["offered_qos_profiles"][0]["reliability"] == "best_effort"
    latched = by_topic["/string/md"]["topic_metadata"]
    assert latched["offered_qos_profiles"][0]["durability"] == "transient_local"
    assert latched["offered_qos_profiles"][0]["depth"] == 1
    assert latched["type_description_hash"].startswith("RIHS01_")


def test_writer_refuses_existing_directory_and_unknown_topic(tmp_path: Path) -> None:
    (tmp_path / "taken").mkdir()
    with pytest.raises(BagError, match="exists already"):
        bags.BagWriter(tmp_path / "taken").open()
    with bags.BagWriter(tmp_path / "b") as writer, pytest.raises(BagError, match="not added"):
        writer.write("/nope", T0, bags.float64(1.0))


def test_killed_writer_leaves_everything_up_to_the_last_flush_readable(tmp_path: Path) -> None:
    """A recorder SIGKILLed after 3 flushes: 30 messages flushed, 7 more lost with the process.

    The file ends validly after every flush (bag.py, BagWriter's flush policy), so our reader,
    rosbags and mcap's reader all read exactly the 30 flushed messages, with no error."""
    path = tmp_path / "crashed"
    script = textwrap.dedent(
        f"""
        import os, signal
        from athena_ros import bag as bags
        w = bags.BagWriter({str(path)!r}, flush_interval=float("inf")).open()
        w.add_topic("/surface/winch/velocity", "std_msgs/msg/Float64")
        for k in range(37):
            w.write("/surface/winch/velocity", {T0} + k * 10_000_000, bags.float64(k))
            if k % 10 == 9:
                w.flush()
        os.kill(os.getpid(), signal.SIGKILL)
        """
    )
    proc = subprocess.run([sys.executable, "-c", script], capture_output=True, timeout=60)
    assert proc.returncode == -9
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        messages = bags.read_bag(path)
    assert [int(m.value.data) for m in messages] == list(range(30))
    meta = yaml.safe_load((path / "metadata.yaml").read_text())["rosbag2_bagfile_information"]
    assert meta["message_count"] == 30
    store = bags.typestore()
    with Reader(path) as reader:
        assert reader.message_count == 30
        assert [int(store.deserialize_cdr(raw, c.msgtype).data) for c, _, raw in reader.messages()] == list(range(30))
    decoded = _mcap_messages(path / "crashed_0.mcap")
    assert [int(d.data) for _, _, _, d in decoded] == list(range(30))


@pytest.mark.parametrize("fraction", [0.2, 0.5, 0.8, 0.95, 0.999])
def test_truncated_file_yields_a_prefix_and_names_the_byte(tmp_path: Path, fraction: float) -> None:
    """Cutting the committed bag anywhere: the readable part is a prefix of the whole, the error says where."""
    full = bags.read_bag(DATA / "cable_pickup")
    src = next((DATA / "cable_pickup").glob("*.mcap"))
    data = src.read_bytes()
    cut = tmp_path / "cut"
    cut.mkdir()
    (cut / src.name).write_bytes(data[: int(len(data) * fraction)])
    scan = bags.scan_bag(cut)
    assert scan.problem is not None and src.name in scan.problem
    assert "byte" in scan.problem
    n = len(scan.messages)
    assert n <= len(full)
    if fraction <= 0.5:
        assert n < len(full)
    key = [(m.topic, m.timestamp_ns, m.data) for m in full]
    assert [(m.topic, m.timestamp_ns, m.data) for m in scan.messages] == sorted(key[:n], key=lambda k: k[1])
    with pytest.raises(BagError, match="cut_0.mcap|" + src.name):
        bags.read_bag(cut)


def test_corrupt_chunk_is_detected_by_its_crc(tmp_path: Path) -> None:
    """A flipped byte inside the middle chunk: the chunks before it are read, the damage is reported."""
    dst = tmp_path / "bag"
    with bags.BagWriter(dst, chunk_size=1024, compression=False) as writer:
        writer.add_topic("/x", topics.FLOAT64)
        for k in range(400):
            writer.write("/x", T0 + k, bags.float64(k))
    mcap = next(dst.glob("*.mcap"))
    data = bytearray(mcap.read_bytes())
    with mcap.open("rb") as stream:
        summary = make_reader(stream).get_summary()
    assert summary is not None
    chunks = summary.chunk_indexes
    assert len(chunks) >= 5
    middle = chunks[len(chunks) // 2]
    data[middle.chunk_start_offset + middle.chunk_length - 20] ^= 0xFF
    mcap.write_bytes(bytes(data))
    scan = bags.scan_bag(dst)
    assert scan.problem is not None and "CRC" in scan.problem.upper()
    assert [int(m.value.data) for m in scan.messages] == list(range(len(scan.messages)))
    assert 0 < len(scan.messages) < 400


def test_missing_or_foreign_bags_are_clear_errors(tmp_path: Path) -> None:
    with pytest.raises(BagError, match="does not exist"):
        bags.read_bag(tmp_path / "nothing")
    (tmp_path / "sqlite").mkdir()
    (tmp_path / "sqlite" / "metadata.yaml").write_text(
        "rosbag2_bagfile_information: {storage_identifier: sqlite3, relative_file_paths: [a.db3]}\n"
    )
    with pytest.raises(BagError, match="sqlite3"):
        bags.read_bag(tmp_path / "sqlite")


def test_committed_bags_read_with_rosbags_and_mcap() -> None:
    """The bags scripts/make_test_bags.py wrote: types, counts per topic and 10 ms stamps."""
    store = bags.typestore()
    for name, topic in (("cable_pickup", "/surface/winch/velocity"), ("topdrive_bit_stick", "/surface/top_drive/speed")):
        path = DATA / name
        with Reader(path) as reader:
            counts = {c.topic: c.msgcount for c in reader.connections}
            stamps = [t for c, t, _ in reader.messages() if c.topic == topic]
            first: Any = next(
                store.deserialize_cdr(raw, c.msgtype) for c, _, raw in reader.messages() if c.topic == topic
            )
        assert set(counts.values()) == {len(stamps)}
        assert np.allclose(np.diff(stamps), 10_000_000, atol=1)
        assert stamps[0] == T0
        assert isinstance(first.data, float)
        mcap_count = sum(1 for _, ch, _, _ in _mcap_messages(next(path.glob("*.mcap"))) if ch.topic == topic)
        assert mcap_count == len(stamps)


def test_simulation_bag_has_the_live_topics_at_sim_times(tmp_path: Path) -> None:
    """athena simulate's run/: one message per sample per output topic, stamps = sim time, values = result."""
    from athena_ros.scenario import load_scenario
    from athena_ros.simulate import simulate

    result = simulate(load_scenario(DATA / "scenarios" / "cable_pickup.yaml"))
    path = write_simulation_bag(result, tmp_path / "run")
    messages = bags.read_bag(path)
    n = result.time.size
    counts: dict[str, int] = {}
    for m in messages:
        counts[m.topic] = counts.get(m.topic, 0) + 1
    for spec in topics.SAMPLE_OUTPUTS + (topics.WINCH_VELOCITY,):
        assert counts[spec.bag_name] == n, spec.name
    assert counts[topics.STRING_MD.bag_name] == 1
    hook = [m for m in messages if m.topic == topics.HOOKLOAD_PREDICTED.bag_name]
    assert [m.timestamp_ns for m in hook] == [round(t * bags.NS) for t in result.time]
    assert np.array_equal([m.value.data for m in hook], result["hookload"])
    bottom = [m.value.data for m in messages if m.topic == topics.DOWNHOLE_TENSION.bag_name]
    assert np.array_equal(bottom, result["bottom.tension"])
    profile = next(m for m in messages if m.topic == topics.STRING_TENSION.bag_name and m.timestamp_ns > 0)
    assert np.array_equal(profile.value.data, result.tension_profile[1])


def test_bag_and_offline_modules_do_not_import_rclpy() -> None:
    code = (
        "import sys, athena_ros.bag, athena_ros.replay, athena_ros.twin.core, athena_ros.twin.params;"
        "assert 'rclpy' not in sys.modules, 'rclpy imported'"
    )
    env = {k: v for k, v in os.environ.items()}
    assert subprocess.run([sys.executable, "-c", code], env=env, timeout=60).returncode == 0
