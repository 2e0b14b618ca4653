"""Recording for long jobs: split bags (size, duration), streaming in bounded memory, the recorded scenario.

* ``BagWriter(max_bag_size=…)`` / ``max_bag_duration`` write ``NAME_0.mcap``, ``NAME_1.mcap``, … like
  ``ros2 bag record``: metadata.yaml lists every file (``relative_file_paths`` and ``files`` with each
  file's own start, duration and count), and rosbags, mcap and athena read every part.
* A split bag replays equal (to 1e-12) to the same messages in one file, through the API and the CLI.
* ``iter_bag`` holds at most about a chunk of messages at a time whatever the bag's length (the stream's own
  count, and a generator check that the replay never reads ahead of the input it feeds), and still yields
  a file written out of log-time order in order.
* The scenario is recorded in every file; ``athena replay`` without ``--scenario`` uses it and says so, or
  refuses in one line.
"""

from __future__ import annotations

import json
from collections.abc import Iterator
from dataclasses import replace
from pathlib import Path
from typing import Any

import numpy as np
import pytest
import yaml
from mcap.reader import make_reader
from mcap_ros2.decoder import DecoderFactory
from rosbags.rosbag2 import Reader

from athena_ros import bag as bags
from athena_ros.bag_repair import repair_bag
from athena_ros.cli import main as athena
from athena_ros.errors import BagError
from athena_ros.replay import replay_bag
from athena_ros.scenario import load_scenario
from athena_ros.simulate import simulate
from athena_ros.twin import topics
from athena_ros.twin.core import TwinCore, TwinSettings
from athena_ros.twin.messages import write_simulation_bag

DATA = Path(__file__).parent / "data" / "bags"
SCENARIOS = DATA / "scenarios"
PICKUP = SCENARIOS / "cable_pickup.yaml"
T0 = 1_704_067_200 * bags.NS
MS = bags.NS // 1000
VELOCITY = topics.WINCH_VELOCITY.bag_name
HOOKLOAD = topics.HOOKLOAD_MEASURED.bag_name
SETTINGS = TwinSettings(dt=1e-3, publish_interval=0.01)


def _info(bag: Path) -> dict[str, Any]:
    return yaml.safe_load((bag / "metadata.yaml").read_text())["rosbag2_bagfile_information"]  # type: ignore[no-any-return]


def _pickup_bag(path: Path, seconds: float, *, rate_hz: float = 100.0, **writer: Any) -> Path:
    """A pickup at −1 m/s after 0.1 s with a measured hook load, both at ``rate_hz``, for ``seconds``."""
    period = round(bags.NS / rate_hz)
    with bags.BagWriter(path, flush_interval=float("inf"), **writer) as w:
        w.add_topics([topics.WINCH_VELOCITY, topics.HOOKLOAD_MEASURED])
        for k in range(round(seconds * rate_hz) + 1):
            stamp = T0 + k * period
            w.write(VELOCITY, stamp, bags.float64(0.0 if k * period < 100 * MS else -1.0))
            w.write(HOOKLOAD, stamp, bags.float64(5000.0 + 10.0 * np.sin(0.05 * k)))
    return path


def _copy(src: Path, dst: Path, **writer: Any) -> Path:
    """Every message of ``src`` into a new bag ``dst`` written with ``writer`` options (e.g. split)."""
    with bags.BagWriter(dst, flush_interval=float("inf"), **writer) as w:
        for topic, (msgtype, _) in bags.bag_topics(src).items():
            spec = topics.match_topic(topic)
            w.add_topic(topic, msgtype, spec.qos if spec is not None else topics.QosKind.RELIABLE)
        for m in bags.iter_bag(src, decode=False):
            w.write_raw(m.topic, m.timestamp_ns, m.data)
    return dst


# --------------------------------------------------------------------------- splitting


def test_a_size_limit_splits_the_bag_and_every_reader_reads_every_part(tmp_path: Path) -> None:
    """30 s at 100 Hz (6002 messages, ~230 kB) with max_bag_size 32 KiB: ≥ 5 files NAME_0 … NAME_k, each at most
    the limit plus one chunk's worth of overshoot (one message, the summary), listed in order in
    relative_file_paths and files, whose counts (= each file's MCAP statistics and its own ``rosbag2`` metadata
    record) add up to the bag's; each
    file's start and duration are those of its own messages; rosbags, mcap (every part, decoded) and athena
    read all 6002 messages with the same values."""
    limit = 32 * 1024
    bag = _pickup_bag(tmp_path / "long", 30.0, max_bag_size=limit, compression=False)
    info = _info(bag)
    names = [f"long_{k}.mcap" for k in range(len(info["relative_file_paths"]))]
    assert info["relative_file_paths"] == names and len(names) >= 5
    assert [f["path"] for f in info["files"]] == names
    assert sorted(p.name for p in bag.glob("*.mcap")) == sorted(names)
    assert info["message_count"] == 6002 == sum(f["message_count"] for f in info["files"])
    ours = bags.read_bag(bag)
    assert len(ours) == 6002
    mcap_total = 0
    for entry in info["files"]:
        file = bag / entry["path"]
        assert file.stat().st_size <= limit + 8 * 1024, (file.name, file.stat().st_size)
        with file.open("rb") as stream:
            reader = make_reader(stream, decoder_factories=[DecoderFactory()])
            summary = reader.get_summary()
            decoded = list(reader.iter_decoded_messages(log_time_order=True))
            own = [yaml.safe_load(m.metadata["serialized_metadata"]) for m in reader.iter_metadata() if m.name == "rosbag2"]
        assert summary is not None and summary.statistics is not None
        assert [(o["message_count"], o["relative_file_paths"]) for o in own] == [(entry["message_count"], [entry["path"]])]
        assert summary.statistics.message_count == entry["message_count"] == len(decoded)
        stamps = [message.log_time for _, _, message, _ in decoded]
        assert entry["starting_time"]["nanoseconds_since_epoch"] == min(stamps)
        assert entry["duration"]["nanoseconds"] == max(stamps) - min(stamps)
        mcap_total += len(decoded)
    assert mcap_total == 6002
    with Reader(bag) as reader:
        assert sum(c.msgcount for c in reader.connections) == 6002
        store = bags.typestore()
        theirs = [(c.topic, t, store.deserialize_cdr(raw, c.msgtype).data) for c, t, raw in reader.messages()]
    assert sorted(theirs) == sorted((m.topic, m.timestamp_ns, m.value.data) for m in ours)
    assert [m.timestamp_ns for m in ours] == sorted(m.timestamp_ns for m in ours)


def test_a_duration_limit_starts_a_file_every_max_bag_duration_of_log_time(tmp_path: Path) -> None:
    """5.5 s of messages with max_bag_duration 1 s: six files, each spanning less than 1 s and starting where
    the one before ended (every 10 ms message in exactly one file)."""
    bag = _pickup_bag(tmp_path / "timed", 5.5, max_bag_duration=1.0)
    files = _info(bag)["files"]
    assert len(files) == 6
    starts = [f["starting_time"]["nanoseconds_since_epoch"] - T0 for f in files]
    assert starts == [k * bags.NS for k in range(6)]
    assert all(f["duration"]["nanoseconds"] < bags.NS for f in files)
    assert [f["message_count"] for f in files] == [200] * 5 + [102]


def test_split_limits_below_the_minimum_are_refused_in_one_line(tmp_path: Path) -> None:
    for options, what in (({"max_bag_size": 1000}, "max_bag_size"), ({"max_bag_duration": 0.2}, "max_bag_duration"),
                          ({"max_bag_duration": float("nan")}, "max_bag_duration")):
        with pytest.raises(BagError, match=what) as info:
            bags.BagWriter(tmp_path / "x", **options)
        assert "\n" not in str(info.value)


def test_a_split_bag_replays_equal_to_one_bag(tmp_path: Path) -> None:
    """The topdrive bit-stick run/ bag of athena simulate (1.5 s, profiles on every sample) rewritten with
    max_bag_size 16 KiB (≥ 10 files) replays to the same samples as the one-file bag, to 1e-12 of each
    signal's range (they are in fact bit-equal: same messages in the same order); athena replay of both gives
    the same predictions.csv and comparison statistics."""
    scenario = load_scenario(SCENARIOS / "topdrive_bit_stick.yaml")
    result = simulate(replace(scenario, solver=replace(scenario.solver, duration=1.5)))
    one = write_simulation_bag(result, tmp_path / "one")
    split = _copy(one, tmp_path / "split", max_bag_size=16 * 1024)
    assert len(_info(split)["relative_file_paths"]) >= 10 and len(_info(one)["relative_file_paths"]) == 1
    live = load_scenario(SCENARIOS / "topdrive_bit_stick.yaml", live=True)
    a, b = replay_bag(one, live, SETTINGS), replay_bag(split, live, SETTINGS)
    assert [s.stamp_ns for s in a.samples] == [s.stamp_ns for s in b.samples] and len(a.samples) == 151
    for name in ("hookload", "surface_torque", "downhole_tension", "downhole_torque", "jar_force"):
        x, y = a.series(name), b.series(name)
        assert np.max(np.abs(x - y)) <= 1e-12 * max(1.0, float(np.ptp(x))), name
    assert all(np.array_equal(p.tension, q.tension) for p, q in zip(a.samples, b.samples, strict=True))
    for bag, out in ((one, tmp_path / "out_one"), (split, tmp_path / "out_split")):
        assert athena(["replay", str(bag), "--scenario", str(SCENARIOS / "topdrive_bit_stick.yaml"), "--out", str(out),
                       "--publish-rate", "100", "--no-plots"]) == 0
    assert (tmp_path / "out_one" / "predictions.csv").read_text() == (tmp_path / "out_split" / "predictions.csv").read_text()
    summaries = [json.loads((tmp_path / d / "summary.json").read_text()) for d in ("out_one", "out_split")]
    assert summaries[0]["comparisons"] == summaries[1]["comparisons"]
    assert summaries[0]["samples"] == summaries[1]["samples"] == 151


def test_a_split_bag_is_repaired_into_one_file_with_its_scenario(tmp_path: Path) -> None:
    bag = _pickup_bag(tmp_path / "split", 10.0, max_bag_size=16 * 1024, compression=False,
                      scenario=bags.ScenarioRecord.read(PICKUP))
    report = repair_bag(bag, tmp_path / "fixed")
    assert report.messages == 2002 and len(report.files) >= 3
    assert [m.data for m in bags.read_bag(tmp_path / "fixed", decode=False)] == [
        m.data for m in bags.read_bag(bag, decode=False)]
    record = bags.recorded_scenario(tmp_path / "fixed")
    assert record is not None and record.text == PICKUP.read_text()


# --------------------------------------------------------------------------- bounded memory


def test_the_stream_holds_about_one_chunk_whatever_the_bag_length(tmp_path: Path) -> None:
    """A 60 s bag (12,002 messages in ~190 chunks of 4 KiB) and the same split into ≥ 20 files: iter_bag never
    holds more than a chunk's messages (~100) plus one per open file, while yielding all 12,002 in order."""
    long = _pickup_bag(tmp_path / "long", 60.0, chunk_size=4096, compression=False)
    split = _copy(long, tmp_path / "split", max_bag_size=16 * 1024, chunk_size=4096, compression=False)
    assert len(_info(split)["relative_file_paths"]) >= 20
    per_chunk = 4096 // 40 + 1  # a Float64 message is 16 bytes of CDR + 32 of record overhead at least
    for bag in (long, split):
        stream = bags.iter_bag(bag, decode=False)
        stamps = [m.timestamp_ns for m in stream]
        assert len(stamps) == 12_002 and stamps == sorted(stamps)
        assert 1 <= stream.max_held <= per_chunk + 2, (bag.name, stream.max_held)


def test_a_file_written_out_of_order_is_still_yielded_in_log_time_order(tmp_path: Path) -> None:
    """Three commits of 10 messages, the second 5 s *before* the first and the third overlapping both (a
    crashed recorder's file is in commit order): iter_bag yields the stable sort by log time, as read_bag did."""
    path = tmp_path / "unordered"
    writer = bags.BagWriter(path, flush_interval=float("inf"), compression=False).open()
    writer.add_topics([topics.WINCH_VELOCITY])
    for offset_s, value in ((10.0, 1.0), (5.0, 2.0), (7.5, 3.0)):
        for k in range(10):
            writer.write(VELOCITY, T0 + round((offset_s + 0.4 * k) * bags.NS), bags.float64(value))
        writer.flush()
    assert not writer.in_order
    writer.close()
    got = [(m.timestamp_ns, m.value.data) for m in bags.iter_bag(path)]
    assert got == sorted(got, key=lambda x: x[0]) and len(got) == 30
    assert got == [(m.timestamp_ns, m.value.data) for m in bags.read_bag(path)]


class _Spy:
    """A bags.iter_bag stand-in that remembers the last message the consumer pulled from the stream."""

    made: list[_Spy] = []

    def __init__(self, real: bags.BagStream) -> None:
        self.real = real
        self.last_ns: int | None = None
        self.pulled = 0
        _Spy.made.append(self)

    def __iter__(self) -> Iterator[bags.BagMessage]:
        for m in self.real:
            self.pulled += 1
            self.last_ns = m.timestamp_ns
            yield m

    @property
    def problem(self) -> str | None:
        return self.real.problem

    @property
    def max_held(self) -> int:
        return self.real.max_held


def test_replay_streams_the_bag_and_keeps_nothing_that_grows(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    """A 20 s bag (4002 messages) replayed with keep_samples=False: every input is fed while it is the newest
    message pulled from the stream (the replay never reads ahead), the stream holds ≤ a chunk, no sample is
    kept, the plot envelopes stay at their 64 buckets (for 2001 samples), and the comparison equals the one
    of a replay that kept everything (to 1e-9)."""
    bag = _pickup_bag(tmp_path / "long", 20.0, chunk_size=4096)
    real_iter = bags.iter_bag
    monkeypatch.setattr(bags, "iter_bag", lambda *a, **k: _Spy(real_iter(*a, **k)))
    real_receive = TwinCore.receive
    fed: list[tuple[int, int | None]] = []

    def receive(self: TwinCore, kind: Any, value: float, stamp_ns: int) -> Any:
        fed.append((stamp_ns, _Spy.made[-1].last_ns))
        return real_receive(self, kind, value, stamp_ns)

    monkeypatch.setattr(TwinCore, "receive", receive)
    scenario = load_scenario(PICKUP, live=True)
    streamed = replay_bag(bag, scenario, SETTINGS, keep_samples=False, plot_buckets=64)
    assert len(fed) == 4002 and all(stamp == last for stamp, last in fed)
    assert streamed.samples == [] and streamed.sample_count == 2001
    assert all(len(envelope) <= 64 for envelope in streamed.plot.values())
    assert 1 <= streamed.max_messages_held <= 4096 // 40 + 2
    monkeypatch.setattr(TwinCore, "receive", real_receive)
    kept = replay_bag(bag, scenario, SETTINGS)
    assert len(kept.samples) == 2001
    (c1,), (c2,) = streamed.comparisons, kept.comparisons
    assert c1.count == c2.count == 2001
    for name in ("bias", "rms", "max_abs", "r_squared", "measured_range"):
        assert getattr(c1, name) == pytest.approx(getattr(c2, name), rel=1e-12, abs=1e-9), name
    t_meas, measured = kept.measurements["surface/hookload"]
    error = np.interp(t_meas, kept.time, kept.series("hookload")) - measured
    assert c1.bias == pytest.approx(float(error.mean()), abs=1e-9)
    assert c1.rms == pytest.approx(float(np.sqrt(np.mean(error**2))), abs=1e-9)


def test_the_plot_envelope_keeps_every_point_then_the_extremes() -> None:
    """Up to its size every point; beyond, each bucket's lowest and highest point, so a one-sample spike in
    10,000 samples of a sine is still drawn at its height and time."""
    from athena_ros.replay import Envelope

    small = Envelope(100)
    for k in range(50):
        small.add(0.01 * k, float(k))
    t, y = small.points()
    assert np.array_equal(y, np.arange(50.0)) and np.allclose(t, 0.01 * np.arange(50))
    big = Envelope(100)
    for k in range(10_000):
        big.add(0.001 * k, 1e6 if k == 6543 else float(np.sin(0.01 * k)))
    t, y = big.points()
    assert len(big) <= 100 and y.size <= 200
    assert float(y.max()) == 1e6 and float(t[np.argmax(y)]) == pytest.approx(6.543)
    assert float(y.min()) == pytest.approx(-1.0, abs=1e-4)


# --------------------------------------------------------------------------- the recorded scenario


def test_every_file_records_the_scenario_and_replay_uses_it(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    """The record (path, text) is an MCAP metadata record ``athena.scenario`` in every file; ``athena replay``
    without --scenario says on stderr it uses it and predicts what the run with --scenario predicts."""
    bag = _pickup_bag(tmp_path / "rec", 3.0, max_bag_duration=1.0, scenario=bags.ScenarioRecord.read(PICKUP))
    files = sorted(bag.glob("*.mcap"))
    assert len(files) == 4
    for file in files:
        with file.open("rb") as stream:
            records = [m for m in make_reader(stream).iter_metadata() if m.name == bags.SCENARIO_RECORD]
        assert [(r.metadata["path"], r.metadata["text"]) for r in records] == [(str(PICKUP.resolve()), PICKUP.read_text())]
    capsys.readouterr()
    assert athena(["replay", str(bag), "--out", str(tmp_path / "from_bag"), "--no-plots"]) == 0
    err = capsys.readouterr().err
    assert f"using the scenario recorded in {bag}" in err and str(PICKUP.resolve()) in err
    assert athena(["replay", str(bag), "--scenario", str(PICKUP), "--out", str(tmp_path / "given"), "--no-plots"]) == 0
    assert (tmp_path / "from_bag" / "predictions.csv").read_text() == (tmp_path / "given" / "predictions.csv").read_text()
    summary = json.loads((tmp_path / "from_bag" / "summary.json").read_text())
    assert summary["scenario_from"] == "bag" and summary["scenario"] == load_scenario(PICKUP).name
    assert bags.recorded_scenario(tmp_path / "from_bag" / "replay") == bags.ScenarioRecord.read(PICKUP)


def test_simulate_records_its_scenario_so_its_run_bag_replays_without_one(tmp_path: Path) -> None:
    out = tmp_path / "sim"
    assert athena(["simulate", str(PICKUP), "--out", str(out), "--no-plots", "--quiet"]) == 0
    record = bags.recorded_scenario(out / "run")
    assert record is not None and record.path == str(PICKUP.resolve())
    assert athena(["replay", str(out / "run"), "--out", str(tmp_path / "replayed"), "--no-plots"]) == 0


def test_replay_of_a_bag_without_a_scenario_is_refused_in_one_line(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    """The committed bags predate the record: exit 2, one line naming the bag and --scenario, no output folder."""
    capsys.readouterr()
    assert athena(["replay", str(DATA / "cable_pickup"), "--out", str(tmp_path / "out")]) == 2
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1 and "records no scenario" in err and "--scenario" in err
    assert str(DATA / "cable_pickup") in err and "Traceback" not in err
    assert not (tmp_path / "out").exists()


def test_a_recorded_scenario_with_an_error_names_its_recorded_path_and_line(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    bad = tmp_path / "bad.yaml"
    bad.write_text(PICKUP.read_text().replace("well:", "wel:", 1))
    bag = _pickup_bag(tmp_path / "rec", 0.5, scenario=bags.ScenarioRecord.read(bad))
    capsys.readouterr()
    assert athena(["replay", str(bag), "--out", str(tmp_path / "out")]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert err[0].startswith("athena replay: using the scenario recorded in")
    assert len(err) == 2 and str(bad.resolve()) in err[1] and "wel" in err[1]


def test_a_split_bag_without_metadata_is_read_in_part_order(tmp_path: Path) -> None:
    """A recorder killed before its metadata.yaml: the parts are taken by their number (_2 before _10), and
    every message is read, in order."""
    bag = _pickup_bag(tmp_path / "split", 12.0, max_bag_duration=1.0)
    (bag / "metadata.yaml").unlink()
    files = bags.bag_files(bag)
    assert [f.name for f in files] == [f"split_{k}.mcap" for k in range(13)]
    stamps = [m.timestamp_ns for m in bags.iter_bag(bag, decode=False)]
    assert len(stamps) == 2402 and stamps == sorted(stamps)
