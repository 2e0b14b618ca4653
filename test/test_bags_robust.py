"""Bad and damaged bags (issue 8 "Bags"): one clear line and exit 2, or fast processing; never a traceback or hang.

* ``metadata.yaml`` with wrong types or bad YAML: a BagError naming the file and key; ``athena bag repair``
  rewrites it and rosbags reads the result.
* Schemas athena cannot parse, messages that cannot be decoded, a text file named ``.mcap``.
* Hours and years without messages: ``athena replay`` steps ``max_gap`` of it and holds the model for the
  rest (the work done is bounded: counted in steps, never timed), ``athena play`` makes its /clock lazily.
* ``athena play --clock-rate`` / ``--rate``: NaN, infinite, zero, negative or absurd refused in one line.
* A recorder killed with SIGKILL while writing: rosbags' Reader and AnyReader and mcap's reader (with
  mcap-ros2-support's decoder) read every committed message as is; ``athena bag repair`` adds the summary.
"""

from __future__ import annotations

import itertools
import json
import math
import os
import signal
import subprocess
import sys
import textwrap
import time
import warnings
from pathlib import Path
from typing import Any

import numpy as np
import pytest
import yaml
from mcap.reader import make_reader
from mcap_ros2.decoder import DecoderFactory
from rosbags.highlevel import AnyReader
from rosbags.rosbag2 import Reader
from rosbags.rosbag2.errors import ReaderError
from rosbags.rosbag2.metadata import dump_qos_v9

from athena_ros import bag as bags
from athena_ros.bag_repair import repair_bag
from athena_ros.cli import main as athena
from athena_ros.errors import BagError, InputError
from athena_ros.replay import DEFAULT_MAX_GAP, replay_bag
from athena_ros.ros import player
from athena_ros.scenario import load_scenario
from athena_ros.twin import topics
from athena_ros.twin.core import NS, TwinSettings

DATA = Path(__file__).parent / "data" / "bags"
SCENARIO = DATA / "scenarios" / "cable_pickup.yaml"
T0 = 1_704_067_200 * NS
VELOCITY = topics.WINCH_VELOCITY.bag_name
HOUR = 3600 * NS
YEAR = 365 * 24 * HOUR


def one_line(capsys: pytest.CaptureFixture[str], *fragments: str) -> str:
    err = capsys.readouterr().err.strip()
    assert err and "\n" not in err and "Traceback" not in err, err
    for fragment in fragments:
        assert fragment in err, (fragment, err)
    return err


def velocity_bag(path: Path, stamps_ns: list[int], value: float = -0.5) -> Path:
    """A bag with surface/winch/velocity = ``value`` at ``stamps_ns`` (and a hook load at each)."""
    with bags.BagWriter(path) as writer:
        writer.add_topics([topics.WINCH_VELOCITY, topics.HOOKLOAD_MEASURED])
        for stamp in stamps_ns:
            writer.write(VELOCITY, stamp, bags.float64(value))
            writer.write(topics.HOOKLOAD_MEASURED.bag_name, stamp, bags.float64(18_000.0))
    return path


def every_10_ms(start_ns: int, seconds: float) -> list[int]:
    return [start_ns + k * 10_000_000 for k in range(round(seconds * 100) + 1)]


def replay_cli(bag: Path, out: Path, *more: str) -> int:
    return athena(["replay", str(bag), "--scenario", str(SCENARIO), "--out", str(out), *more])


def rosbags_values(path: Path, topic: str = VELOCITY) -> list[float]:
    store = bags.typestore()
    with Reader(path) as reader:
        return [store.deserialize_cdr(raw, c.msgtype).data for c, _, raw in reader.messages() if c.topic == topic]


def anyreader_values(path: Path, topic: str = VELOCITY) -> list[float]:
    with AnyReader([path]) as reader:
        return [reader.deserialize(raw, c.msgtype).data for c, _, raw in reader.messages() if c.topic == topic]


def mcap_values(file: Path, topic: str = VELOCITY) -> list[float]:
    with file.open("rb") as stream:
        reader = make_reader(stream, decoder_factories=[DecoderFactory()])
        return [d.data for _, ch, _, d in reader.iter_decoded_messages(log_time_order=False) if ch.topic == topic]


# --------------------------------------------------------------------------- metadata.yaml


def _info_with(**changes: Any) -> str:
    info: dict[str, Any] = {"version": 9, "storage_identifier": "mcap", "relative_file_paths": ["bag_0.mcap"]}
    info.update(changes)
    return yaml.safe_dump({"rosbag2_bagfile_information": info})


BROKEN_METADATA = [
    pytest.param("rosbag2_bagfile_information: 5\n", "rosbag2_bagfile_information", id="info_not_a_mapping"),
    pytest.param("- a\n- b\n", "rosbag2_bagfile_information", id="document_a_list"),
    pytest.param(_info_with(relative_file_paths=5), "relative_file_paths", id="paths_a_number"),
    pytest.param(_info_with(relative_file_paths=[1, 2]), "relative_file_paths", id="paths_numbers"),
    pytest.param(_info_with(relative_file_paths=["../../etc/passwd"]), "not a file name inside", id="path_escapes"),
    pytest.param(_info_with(storage_identifier=["mcap"]), "storage_identifier", id="storage_a_list"),
    pytest.param("rosbag2_bagfile_information: {storage_identifier: mcap, relative_file_paths: [\n",
                 "not valid YAML", id="unclosed_yaml"),
    pytest.param(b"\xff\xfe\x00\x81garbage", "cannot be read", id="not_utf8"),
]


def _bag_with_metadata(tmp_path: Path, metadata: str | bytes) -> Path:
    path = velocity_bag(tmp_path / "bag", every_10_ms(T0, 0.5))
    meta = path / "metadata.yaml"
    if isinstance(metadata, bytes):
        meta.write_bytes(metadata)
    else:
        meta.write_text(metadata)
    return path


@pytest.mark.parametrize(("metadata", "named"), BROKEN_METADATA)
def test_broken_metadata_is_one_line_exit_2_and_repair_rewrites_it(
    metadata: str | bytes, named: str, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    path = _bag_with_metadata(tmp_path, metadata)
    with pytest.raises(BagError, match=named) as info:
        bags.read_bag(path)
    assert "metadata.yaml" in str(info.value) and "athena bag repair" in str(info.value)
    assert replay_cli(path, tmp_path / "out") == 2
    one_line(capsys, "metadata.yaml", named)
    assert not (tmp_path / "out").exists()

    assert athena(["bag", "repair", str(path), "--out", str(tmp_path / "fixed")]) == 0
    assert "metadata.yaml" in capsys.readouterr().out
    fixed = tmp_path / "fixed"
    assert rosbags_values(fixed) == [-0.5] * 51
    info_fixed = yaml.safe_load((fixed / "metadata.yaml").read_text())["rosbag2_bagfile_information"]
    assert info_fixed["message_count"] == 102 and info_fixed["relative_file_paths"] == ["fixed_0.mcap"]
    assert info_fixed["duration"]["nanoseconds"] == 500_000_000


def test_wrong_types_in_fields_athena_does_not_use_are_read_and_repaired_for_rosbags(tmp_path: Path) -> None:
    """``duration: {nanoseconds: x}``: athena reads the bag (it takes times from the MCAP file); rosbags
    fails on it (TypeError); after ``athena bag repair`` (in place) rosbags reads the bag, the original is kept."""
    path = velocity_bag(tmp_path / "bag", every_10_ms(T0, 0.5))
    document = yaml.safe_load((path / "metadata.yaml").read_text())
    document["rosbag2_bagfile_information"]["duration"] = {"nanoseconds": "x"}
    document["rosbag2_bagfile_information"]["message_count"] = "lots"
    (path / "metadata.yaml").write_text(yaml.safe_dump(document))
    assert len(bags.read_bag(path)) == 102
    with pytest.raises(TypeError):
        rosbags_values(path)
    report = repair_bag(path)
    assert report.messages == 102 and report.backup == path.with_name("bag.orig")
    assert (path.with_name("bag.orig") / "metadata.yaml").read_text().count("lots") == 1
    assert rosbags_values(path) == [-0.5] * 51
    with Reader(path) as reader:
        assert reader.duration == 500_000_001 and reader.message_count == 102


# --------------------------------------------------------------------------- not MCAP, schemas, messages


@pytest.mark.parametrize("content", [b"hello, this is a text file\n", b"", b"\x89MCAP"], ids=["text", "empty", "cut_magic"])
def test_a_text_or_empty_file_named_mcap(content: bytes, tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    """A text file (or an empty one, or the first bytes of the magic) named ``.mcap``: read_bag, replay, play and
    repair are one line, exit 2."""
    fake = tmp_path / "run.mcap"
    fake.write_bytes(content)
    with pytest.raises(BagError, match="run.mcap"):
        bags.read_bag(fake)
    assert replay_cli(fake, tmp_path / "out") == 2
    one_line(capsys, "run.mcap")
    assert athena(["play", str(fake), "--wait", "0"]) == 2
    one_line(capsys, "run.mcap")
    if content == b"hello, this is a text file\n":
        assert athena(["bag", "repair", str(fake)]) == 2
        one_line(capsys, "not an MCAP file")
        assert fake.read_bytes() == content and not fake.with_name("run.mcap.orig").exists()


def _bag_with_channel(tmp_path: Path, *, msgtype: str, schema: bytes | None, encoding: str = "ros2msg",
                      message_encoding: str = "cdr", data: bytes = b"\x00\x01\x00\x00abcd") -> Path:
    """The velocity inputs of 0.5 s plus one topic /weird of ``msgtype`` with the given schema and data."""
    path = tmp_path / "bag"
    qos = [dict(q) for q in dump_qos_v9(bags.qos_profiles(topics.QosKind.RELIABLE))]
    with bags.BagWriter(path) as writer:
        writer.add_topics([topics.WINCH_VELOCITY])
        writer.add_channel("/weird", msgtype, schema_encoding=encoding, schema=schema, qos_profiles=qos,
                           message_encoding=message_encoding)
        for stamp in every_10_ms(T0, 0.5):
            writer.write(VELOCITY, stamp, bags.float64(-0.5))
        writer.write_raw("/weird", T0 + 250_000_000, data)
    return path


WEIRD_CHANNELS = [
    pytest.param({"msgtype": "weird_pkg/msg/Broken", "schema": b"[[[ not a .msg definition"},
                 "cannot be parsed", id="unparseable_schema"),
    pytest.param({"msgtype": "weird_pkg/msg/Bytes", "schema": b"\xff\xfe\x00 float64 data"},
                 "cannot be parsed", id="schema_not_utf8"),
    pytest.param({"msgtype": "weird_pkg/msg/Unknown", "schema": b"other_pkg/Nowhere field\n"},
                 "refers to a type", id="schema_with_unknown_type"),
    pytest.param({"msgtype": "weird_pkg/msg/Loop", "schema": b"weird_pkg/Loop next\n"},
                 "weird_pkg/msg/Loop", id="self_referential_schema"),
    pytest.param({"msgtype": "weird_pkg/msg/Json", "schema": b"{}", "encoding": "jsonschema"},
                 "is not known", id="foreign_schema_encoding"),
    pytest.param({"msgtype": "std_msgs/msg/Float64", "schema": b"float64 data", "message_encoding": "json"},
                 "message encoding 'json'", id="json_messages"),
    pytest.param({"msgtype": "weird_pkg/msg/None", "schema": None}, "no schema", id="schemaless"),
    pytest.param({"msgtype": "std_msgs/msg/String", "schema": b"string data", "data": b"\x00\x01\x00\x00\xff\xff\xff\x7f"},
                 "cannot be decoded", id="garbage_message"),
]


@pytest.mark.parametrize(("channel", "named"), WEIRD_CHANNELS)
def test_topics_athena_cannot_decode_are_clear_errors_but_do_not_stop_a_replay(
    channel: dict[str, Any], named: str, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    """Decoding /weird fails with a BagError naming the file, /weird and why; the replay, which needs only
    the inputs, runs (exit 0) and replays all 0.5 s; the bag can be repaired (schema bytes kept) for rosbags."""
    path = _bag_with_channel(tmp_path, **channel)
    with pytest.raises(BagError, match=named) as info:
        bags.read_bag(path)
    assert "/weird" in str(info.value) and "bag_0.mcap" in str(info.value)
    assert len(bags.read_bag(path, decode=False)) == 52
    assert replay_cli(path, tmp_path / "out", "--no-plots") == 0
    summary = json.loads((tmp_path / "out" / "summary.json").read_text())
    assert summary["replayed_seconds"] == pytest.approx(0.5) and summary["steps"] == 500
    report = repair_bag(path, tmp_path / "fixed")
    assert report.topics == {VELOCITY: 51, "/weird": 1}
    repaired = bags.read_bag(tmp_path / "fixed", decode=False)
    assert [(m.topic, m.data) for m in repaired] == [(m.topic, m.data) for m in bags.read_bag(path, decode=False)]
    schema = channel["schema"]
    utf8 = schema is None or schema.decode("utf-8", errors="replace").encode() == schema
    if utf8 and channel.get("encoding", "ros2msg") == "ros2msg" and channel.get("message_encoding", "cdr") == "cdr":
        assert rosbags_values(tmp_path / "fixed") == [-0.5] * 51  # rosbags reads only UTF-8 ros2msg/cdr bags


def test_an_input_message_that_cannot_be_decoded_stops_the_replay_in_one_line(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    """Two bytes where a Float64 should be on surface/winch/velocity at 0.25 s: exit 2 naming topic and time."""
    path = tmp_path / "bag"
    with bags.BagWriter(path) as writer:
        writer.add_topics([topics.WINCH_VELOCITY])
        for stamp in every_10_ms(T0, 0.5):
            writer.write_raw(VELOCITY, stamp, b"\x00\x01" if stamp == T0 + 250_000_000 else
                             bytes(bags.typestore().serialize_cdr(bags.float64(-0.5), topics.FLOAT64)))
    assert replay_cli(path, tmp_path / "out") == 2
    one_line(capsys, "/surface/winch/velocity", f"t = {(T0 + 250_000_000) / NS:.9f} s", "cannot be decoded")
    assert not (tmp_path / "out").exists()


# --------------------------------------------------------------------------- gaps


@pytest.mark.parametrize("gap_ns", [10 * HOUR, 100 * YEAR], ids=["10_hours", "100_years"])
def test_replay_steps_max_gap_of_a_long_gap_and_holds_the_rest(gap_ns: int, tmp_path: Path) -> None:
    """Inputs every 10 ms for 1 s, nothing for ``gap``, inputs for 1 s more.  The replay takes
    1 s + max_gap (10 s) + 1 s of 1 ms steps — 12,000, not 3.6e7 (10 h) or 3.2e12 (100 years) — reports
    the gap (stepped 10 s, held gap − 10 s), raises BAG GAP once, has no sample inside the held part and
    samples again at the publish cadence after it."""
    before = every_10_ms(T0, 1.0)
    after = every_10_ms(before[-1] + gap_ns, 1.0)
    path = velocity_bag(tmp_path / "bag", before + after)
    result = replay_bag(path, load_scenario(SCENARIO, live=True), TwinSettings(dt=1e-3, publish_interval=0.01))
    assert abs(result.steps - 12_000) <= 2
    assert len(result.gaps) == 1
    gap = result.gaps[0]
    assert gap.start_s == pytest.approx(1.0, abs=1e-3)
    assert gap.end_s == pytest.approx(1.0 + gap_ns / NS, rel=1e-12)
    assert gap.stepped_s == pytest.approx(DEFAULT_MAX_GAP, abs=1e-3)
    assert gap.held_s == pytest.approx(gap_ns / NS - DEFAULT_MAX_GAP, abs=2e-3)
    raised = [a for a in result.alarms if a.code == "BAG GAP" and a.raised]
    assert len(raised) == 1 and f"no message for {gap_ns / NS:.3f} s" in raised[0].text
    assert not any(a.code == "OVERRUN" for a in result.alarms)
    stamps = np.array([s.stamp_ns for s in result.samples], dtype=object)
    held_from = before[-1] + round(DEFAULT_MAX_GAP * NS) + 10_000_000
    assert not any(held_from < s < after[0] for s in stamps)
    resumed = [s for s in stamps if s >= after[0]]
    assert len(resumed) == pytest.approx(100, abs=2)
    assert all(np.isfinite(s.hookload) for s in result.samples)


def test_a_gap_shorter_than_max_gap_is_stepped_in_full(tmp_path: Path) -> None:
    before = every_10_ms(T0, 0.5)
    after = every_10_ms(before[-1] + 3 * NS, 0.5)
    path = velocity_bag(tmp_path / "bag", before + after)
    result = replay_bag(path, load_scenario(SCENARIO, live=True), TwinSettings(dt=1e-3), max_gap=5.0)
    assert result.gaps == [] and result.steps == 4000


def test_max_gap_on_the_command_line(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    """``--max-gap 2``: the summary lists the 1 h gap, 2 s stepped; NaN, negative or infinite: one line, exit 2."""
    before = every_10_ms(T0, 0.5)
    path = velocity_bag(tmp_path / "bag", before + every_10_ms(before[-1] + HOUR, 0.5))
    assert replay_cli(path, tmp_path / "out", "--max-gap", "2", "--no-plots") == 0
    summary = json.loads((tmp_path / "out" / "summary.json").read_text())
    assert summary["steps"] == pytest.approx(3000, abs=2)
    assert [round(g["stepped_s"], 3) for g in summary["gaps"]] == [2.0]
    capsys.readouterr()
    for bad in ("nan", "-1", "inf", "ten"):
        with pytest.raises(SystemExit) as exit_info:
            replay_cli(path, tmp_path / "o2", "--max-gap", bad)
        assert exit_info.value.code == 2
        one_line(capsys, "--max-gap")


def test_play_timeline_is_lazy_over_a_100_year_gap() -> None:
    """/clock ticks every 10 ms between messages: the first ones come at once, however long the gap
    (a list of the 3.2e11 ticks would never finish)."""
    messages = [bags.BagMessage(VELOCITY, T0, topics.FLOAT64, None, b""),
                bags.BagMessage(VELOCITY, T0 + 100 * YEAR, topics.FLOAT64, None, b"")]
    first = list(itertools.islice(player.timeline(messages, player.PlayOptions(clock_rate=100.0)), 4))
    assert [t for t, _ in first] == [T0 + k * 10_000_000 for k in range(4)]
    assert [len(group) for _, group in first] == [1, 0, 0, 0]


def test_play_timeline_merges_ticks_with_message_times() -> None:
    """Ticks at start + k·step below the last message; a tick at a message's time is that message's entry."""
    messages = [bags.BagMessage(VELOCITY, T0 + t, topics.FLOAT64, None, b"") for t in (0, 20_000_000, 25_000_000)]
    got = [(t - T0, len(g)) for t, g in player.timeline(messages, player.PlayOptions(clock_rate=100.0))]
    assert got == [(0, 1), (10_000_000, 0), (20_000_000, 1), (25_000_000, 1)]


# --------------------------------------------------------------------------- athena play arguments


@pytest.mark.parametrize(("option", "value"), [
    ("--clock-rate", "nan"), ("--clock-rate", "inf"), ("--clock-rate", "-100"), ("--clock-rate", "0"),
    ("--clock-rate", "1e12"), ("--clock-rate", "1e-300"), ("--clock-rate", "fast"),
    ("--rate", "nan"), ("--rate", "0"), ("--rate", "-1"), ("--rate", "1e300"),
    ("--start-delay", "nan"), ("--wait", "-5"),
])
def test_play_refuses_bad_rates_in_one_line(option: str, value: str, capsys: pytest.CaptureFixture[str]) -> None:
    with pytest.raises(SystemExit) as info:
        athena(["play", str(DATA / "cable_pickup"), option, value])
    assert info.value.code == 2
    one_line(capsys, option, "athena play: error")


def test_play_run_refuses_bad_rates_given_programmatically() -> None:
    import argparse

    args = argparse.Namespace(rate=1.0, clock=True, clock_rate=math.nan, start_delay=0.5, wait=1.0, topics=None,
                              inputs_only=False, domain_id=None, bag=str(DATA / "cable_pickup"))
    with pytest.raises(InputError, match="--clock-rate"):
        player.run(args)


# --------------------------------------------------------------------------- crash safety and repair


def test_committed_chunks_are_readable_by_every_tool_while_the_writer_is_open(tmp_path: Path) -> None:
    """chunk_size 2 KiB, no timer, reorder window 1 s, a message every 10 ms: after every commit the open bag
    reads, with rosbags and mcap, as exactly the committed messages — those older than the newest by more
    than the window — in order; the rest waits in memory; flush() commits it all; close() adds the index."""
    path = tmp_path / "open"
    writer = bags.BagWriter(path, chunk_size=2048, flush_interval=math.inf, reorder_window=1.0).open()
    writer.add_topics([topics.WINCH_VELOCITY])
    seen = 0
    for k in range(600):
        commits = writer.commits
        writer.write(VELOCITY, T0 + k * 10_000_000, bags.float64(k))
        if writer.commits > commits:
            committed = k - 100 + 1  # stamps up to the newest − 1 s (100 messages of 10 ms)
            assert rosbags_values(path) == list(range(committed))
            assert mcap_values(writer.mcap_path) == list(range(committed))
            seen += 1
    assert seen >= 5 and writer.in_order
    assert len(rosbags_values(path)) <= 500
    writer.flush()
    assert anyreader_values(path) == list(range(600))
    writer.close()
    with writer.mcap_path.open("rb") as stream:
        summary = make_reader(stream).get_summary()
    assert summary is not None and summary.statistics is not None and summary.statistics.message_count == 600
    assert summary.chunk_indexes


def test_messages_slightly_out_of_order_are_committed_in_order(tmp_path: Path) -> None:
    """Stamps jittered by up to ±30 ms (as the live node's samples and diagnostics are): the commits sort
    them, so the unfinished file is in log-time order and rosbags reads it; one message 5 s late (beyond the
    1 s window) is still kept, and in_order says the unfinished file needs its index (close or repair)."""
    rng = np.random.default_rng(3)
    path = tmp_path / "jitter"
    writer = bags.BagWriter(path, chunk_size=1024, flush_interval=math.inf).open()
    writer.add_topics([topics.WINCH_VELOCITY])
    stamps = [T0 + k * 10_000_000 + int(rng.integers(-30, 31)) * 1_000_000 for k in range(1000)]
    for k, stamp in enumerate(stamps):
        writer.write(VELOCITY, stamp, bags.float64(k))
    assert writer.in_order and writer.commits > 5
    store = bags.typestore()
    with Reader(path) as reader:
        got = [(t, store.deserialize_cdr(raw, c.msgtype).data) for c, t, raw in reader.messages()]
    assert [t for t, _ in got] == sorted(t for t, _ in got) and len(got) > 500
    assert [t for t, _ in got] == sorted(stamps)[: len(got)]
    writer.write(VELOCITY, stamps[-1] - 5 * NS, bags.float64(-1.0))
    writer.flush()
    assert not writer.in_order
    writer.close()
    assert len(rosbags_values(path)) == 1001  # the closed file is indexed: rosbags orders it


CHILD = """
import itertools, sys
from athena_ros import bag as bags
w = bags.BagWriter(sys.argv[1], flush_interval=0.02, chunk_size=8192).open()
w.add_topic("/surface/winch/velocity", "std_msgs/msg/Float64")
w.add_topic("/string/tension", "std_msgs/msg/Float64MultiArray")
for k in itertools.count():
    w.write("/surface/winch/velocity", {t0} + k * 1_000_000, bags.float64(k))
    if k % 10 == 0:
        w.write("/string/tension", {t0} + k * 1_000_000, bags.float64_array([float(k)] * 50))
"""


def _committed_count(path: Path) -> int:
    """Committed messages on surface/winch/velocity, as the recorder's metadata.yaml says."""
    try:
        info = yaml.safe_load((path / "metadata.yaml").read_text())["rosbag2_bagfile_information"]
        return next(int(t["message_count"]) for t in info["topics_with_message_count"]
                    if t["topic_metadata"]["name"] == VELOCITY)
    except (OSError, TypeError, KeyError, StopIteration, yaml.YAMLError):
        return 0


def test_sigkilled_recorder_leaves_a_bag_every_tool_reads_and_repair_adds_the_summary(tmp_path: Path) -> None:
    """A child records without end until it is SIGKILLed (after ≥ 3000 committed messages, read from its
    metadata.yaml): rosbags' Reader and AnyReader, mcap's reader with mcap-ros2-support's decoder, and
    ours read the same n messages 0 … n−1, n at least what metadata.yaml said before the kill, without any
    repair.  ``athena bag repair --out`` then writes the same messages with a full summary (chunk indexes,
    statistics n) and a metadata.yaml of n."""
    path = tmp_path / "crashed"
    proc = subprocess.Popen([sys.executable, "-c", CHILD.format(t0=T0), str(path)], stderr=subprocess.PIPE)
    try:
        deadline = time.monotonic() + 120.0
        while _committed_count(path) < 3000 and proc.poll() is None and time.monotonic() < deadline:
            time.sleep(0.005)
        assert proc.poll() is None, proc.stderr.read() if proc.stderr else ""
        seen = _committed_count(path)
        os.kill(proc.pid, signal.SIGKILL)
    finally:
        proc.wait(timeout=60)
    assert proc.returncode == -signal.SIGKILL
    values = rosbags_values(path)
    n = len(values)
    assert n >= seen >= 3000 and values == list(range(n))
    assert anyreader_values(path) == values
    assert mcap_values(path / "crashed_0.mcap") == values
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        ours = [m.value.data for m in bags.read_bag(path, topics=[VELOCITY])]
    assert ours == values
    profiles = anyreader_values(path, "/string/tension")
    assert [p[0] for p in profiles] == [float(k) for k in range(0, n, 10)][: len(profiles)]

    report = repair_bag(path, tmp_path / "repaired")
    fixed = tmp_path / "repaired"
    assert report.topics[VELOCITY] == n and report.problems == []
    with (fixed / "repaired_0.mcap").open("rb") as stream:
        summary = make_reader(stream).get_summary()
    assert summary is not None and summary.statistics is not None
    assert summary.statistics.message_count == report.messages and summary.chunk_indexes
    assert rosbags_values(fixed) == values
    meta = yaml.safe_load((fixed / "metadata.yaml").read_text())["rosbag2_bagfile_information"]
    assert meta["message_count"] == report.messages


def test_a_file_cut_inside_a_chunk_is_read_up_to_it_and_repaired(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    """A bag cut in the middle of its 4th chunk (as a kill inside a commit, or a copy cut short, leaves it):
    rosbags refuses it (no footer); ours reads the 3 complete chunks and says where it stopped;
    ``athena bag repair`` (in place) makes a bag that rosbags and mcap read with exactly those messages."""
    path = tmp_path / "cut"
    with bags.BagWriter(path, chunk_size=1024, compression=False) as writer:
        writer.add_topics([topics.WINCH_VELOCITY])
        for k in range(400):
            writer.write(VELOCITY, T0 + k * 1_000_000, bags.float64(k))
    mcap = path / "cut_0.mcap"
    with mcap.open("rb") as stream:
        summary = make_reader(stream).get_summary()
    assert summary is not None
    fourth = summary.chunk_indexes[3]
    data = mcap.read_bytes()
    mcap.write_bytes(data[: fourth.chunk_start_offset + fourth.chunk_length // 2])
    with pytest.raises(ReaderError):
        rosbags_values(path)
    scan = bags.scan_bag(path)
    kept = [int(m.value.data) for m in scan.messages]
    assert scan.problem is not None and "cut_0.mcap" in scan.problem and kept == list(range(len(kept))) and kept
    assert athena(["bag", "repair", str(path)]) == 0
    out = capsys.readouterr().out
    assert "cut.orig" in out and "cut_0.mcap" in out
    assert rosbags_values(path) == kept
    assert mcap_values(mcap) == kept
    assert (tmp_path / "cut.orig" / "cut_0.mcap").stat().st_size == fourth.chunk_start_offset + fourth.chunk_length // 2


def test_repair_of_a_single_mcap_file_in_place_and_its_refusals(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    """A lone ``.mcap`` file is repaired into a file of the same name (``FILE.orig`` kept); a second repair
    in place is refused while the backup exists, as is an ``--out`` that exists: one line, exit 2."""
    src = velocity_bag(tmp_path / "bag", every_10_ms(T0, 0.2))
    file = tmp_path / "lone.mcap"
    data = (src / "bag_0.mcap").read_bytes()
    file.write_bytes(data[: len(data) - 200])  # no summary, no footer
    assert athena(["bag", "repair", str(file)]) == 0
    capsys.readouterr()
    assert (tmp_path / "lone.mcap.orig").read_bytes() == data[: len(data) - 200]
    assert mcap_values(file) == [-0.5] * len(mcap_values(file)) and mcap_values(file)
    assert athena(["bag", "repair", str(file)]) == 2
    one_line(capsys, "lone.mcap.orig", "exists already")
    assert athena(["bag", "repair", str(src), "--out", str(tmp_path / "lone.mcap")]) == 2
    one_line(capsys, "exists already")
    assert not list(tmp_path.glob(".*.tmp-*"))


def test_replay_of_a_bag_killed_mid_recording_uses_every_committed_message(tmp_path: Path) -> None:
    """The SIGKILL case of test_bag.py, replayed: no bag problem (the file ends validly), the 37 − 7 flushed inputs."""
    path = tmp_path / "crashed"
    script = textwrap.dedent(
        f"""
        import os, signal
        from athena_ros import bag as bags
        w = bags.BagWriter({str(path)!r}, flush_interval=float("inf")).open()
        w.add_topic("{VELOCITY}", "std_msgs/msg/Float64")
        for k in range(37):
            w.write("{VELOCITY}", {T0} + k * 10_000_000, bags.float64(-0.5))
            if k % 10 == 9:
                w.flush()
        os.kill(os.getpid(), signal.SIGKILL)
        """
    )
    assert subprocess.run([sys.executable, "-c", script], timeout=60).returncode == -9
    result = replay_bag(path, load_scenario(SCENARIO, live=True), TwinSettings(dt=1e-3))
    assert result.problem is None and result.inputs_used["surface/winch/velocity"] == 30
    assert result.steps == 290


def test_repair_leaves_nothing_beside_on_failure(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    """A failure while writing the repaired bag (disk full): BagError/InputError, no target, no staging folder."""
    import errno

    src = velocity_bag(tmp_path / "bag", every_10_ms(T0, 0.2))

    def full(*_: object) -> int:
        raise OSError(errno.ENOSPC, os.strerror(errno.ENOSPC))

    monkeypatch.setattr(bags.os, "pwrite", full)
    with pytest.raises(InputError, match="No space left on device"):
        repair_bag(src, tmp_path / "fixed")
    assert not (tmp_path / "fixed").exists() and not list(tmp_path.glob(".fixed.tmp-*"))
