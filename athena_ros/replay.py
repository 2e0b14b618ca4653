"""``athena replay``: feed a bag's input topics to the twin core in bag time, offline.

No rclpy.  The messages of the bag are taken in log-time order; before each
input the model is advanced (in whole steps of ``dt``, never skipping) to the
input's time, then the input is received with the bag time as its stamp —
exactly what the live node does with ``use_sim_time`` while ``athena play``
plays the same bag (:mod:`athena_ros.twin.core`).  Model time 0 is the bag's
first message.  The run is deterministic and as fast as the engine goes.

Bounded memory.  The bag is streamed (:func:`athena_ros.bag.iter_bag`: chunk
by chunk, every file of a split bag in turn), and nothing the replay keeps
grows with the bag's length unless asked to: output samples go to the
output bag and ``predictions.csv`` as they come, each measurement is
compared with the prediction at its time as soon as the next sample exists
(:class:`OnlineComparison`: running sums for bias, RMS, max and R²), and
the plot keeps a min/max envelope of at most :data:`PLOT_BUCKETS` buckets per
signal (:class:`Envelope`; every point while there are fewer).
``keep_samples=True`` (the default of :func:`replay_bag`, for the Python
API and tests) also keeps every :class:`~athena_ros.run.Sample` and
measurement in :class:`ReplayResult`; ``athena replay`` does not.

Gaps.  A bag may have hours (or years, with a broken clock) of nothing
between two messages.  Stepping through them would take hours and show
nothing: the inputs are stale there, so the surface is held.  Where more than
``max_gap`` (default :data:`DEFAULT_MAX_GAP`, ``--max-gap``) of bag time
passes without a message, the first ``max_gap`` seconds are stepped as usual
(the stale-input rules hold the surface and the string settles), and the
rest is skipped with the model state held (the twin core's skip, counted in
``skipped_ns``); the replay then goes on at the next message.  Each such gap
is listed in ``summary.json`` (``gaps``) and raised as a ``BAG GAP`` alarm
(the core's ``OVERRUN`` alarm, renamed: in a replay the only skips are gaps).
No output samples exist inside the skipped part.  The live node fed by
``athena play`` steps through a gap in full, so after a gap longer than
``max_gap`` the two may differ.

Decoding.  The bag is read without decoding; only the messages of the
input topics are decoded (so a topic with a schema athena cannot parse does
not stop a replay that does not need it).  An input message that cannot be
decoded is a :class:`~athena_ros.errors.BagError` naming the topic and time.
Before the run the bag is read up to its first motion input (a bag without
one is refused at once, not after stepping through it).
``surface/joint_states`` (sensor_msgs/JointState) is taken as the live node
takes it (:mod:`athena_ros.twin.joint_states`): each of its inputs at its
header stamp, the model stepped to that stamp (if before the bag time) first.

It writes into ``OUT`` (``out_dir``), in the units of ``--units``
(:mod:`athena_ros.units`; docs/outputs.md "Units"):

* ``replay/`` — a rosbag2 MCAP bag with the bag's inputs and the predicted
  outputs (the live node's topics, stamped with bag time), alarm lines, and
  the scenario used (:class:`~athena_ros.bag.ScenarioRecord`);
* ``predictions.csv`` — the output samples (columns ``downhole_tension_N`` …,
  ``_lbf`` / ``_ftlbf`` in oilfield units);
* ``hookload_comparison.csv`` / ``torque_comparison.csv`` — where the bag
  has ``surface/hookload`` / ``surface/torque``: each measurement and the
  prediction at its time (linear between output samples);
* ``replay.png`` — predicted (and measured) hook load, surface torque,
  downhole tension and torque against time (klbf and ft·lbf, or kN and kN·m);
* ``summary.json`` — counts, timing, comparison statistics (bias, RMS, max
  error, R²; in the CSV unit, with a ``display`` block in klbf / kN), the twin
  core's residuals (``residuals``: measured − predicted at each reading's time,
  count / mean / RMS / max in SI, as the live node's ``/diagnostics``;
  :mod:`athena_ros.twin.residuals`), the live calibration's estimates
  (``friction_estimates``, with ``calibration_window`` > 0), alarms, and any
  problem with the bag.  The output bag also holds ``surface/hookload/residual``,
  ``surface/torque/residual`` and ``friction/estimate``.
"""

from __future__ import annotations

import csv
import json
import math
import os
import time
from collections.abc import Iterator, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import IO, Any

import numpy as np

from athena_ros import bag as bags
from athena_ros.errors import BagError, InputError
from athena_ros.model.config import Scenario
from athena_ros.outdir import writing
from athena_ros.plottext import literal_text, plot_text
from athena_ros.run import NS, Sample
from athena_ros.twin import joint_states, topics
from athena_ros.twin.calibration import Estimate
from athena_ros.twin.core import AlarmEvent, InputKind, TwinCore, TwinSettings
from athena_ros.twin.messages import StringMdWatch, write_sample
from athena_ros.twin.residuals import Residual
from athena_ros.units import DISPLAY_UNITS, OUTPUT_UNITS, Quantity, UnitSystem

_KIND_BY_TOPIC = {kind.topic: kind for kind in InputKind}

#: Bag time (s) without any message that a replay steps through before it holds the model (module docstring).
DEFAULT_MAX_GAP = 10.0
#: Buckets of the plot envelope of each signal (two points each once the signal has more samples).
PLOT_BUCKETS = 8192

#: The compared signals: (input kind, sample field, quantity, file stem, SI unit named in the summary).
_COMPARED: tuple[tuple[InputKind, str, Quantity, str, str], ...] = (
    (InputKind.HOOKLOAD, "hookload", Quantity.FORCE, "hookload", "N"),
    (InputKind.TORQUE, "surface_torque", Quantity.TORQUE, "torque", "N*m"),
)
#: The plotted sample fields (in this order) and their quantities.
_PLOTTED: tuple[tuple[str, Quantity], ...] = (
    ("hookload", Quantity.FORCE),
    ("surface_torque", Quantity.TORQUE),
    ("downhole_tension", Quantity.FORCE),
    ("downhole_torque", Quantity.TORQUE),
)


@dataclass(frozen=True)
class Gap:
    """A stretch of bag time without messages, s since the bag's first message."""

    start_s: float
    end_s: float
    stepped_s: float
    held_s: float

    def as_dict(self) -> dict[str, float]:
        return {"start_s": self.start_s, "end_s": self.end_s, "stepped_s": self.stepped_s, "held_s": self.held_s}

    def line(self, max_gap: float) -> str:
        return (f"no message for {self.end_s - self.start_s:.3f} s of bag time (t = {self.start_s:.3f} s to "
                f"{self.end_s:.3f} s): stepped {self.stepped_s:.3f} s with the inputs held, then held the model for "
                f"{self.held_s:.3f} s (max_gap {max_gap:g} s)")


@dataclass(frozen=True)
class Comparison:
    """Predicted vs measured for one signal (SI): error = predicted − measured."""

    signal: str
    unit: str
    count: int
    bias: float
    rms: float
    max_abs: float
    r_squared: float
    measured_range: float
    quantity: Quantity = Quantity.FORCE

    def as_dict(self, units: UnitSystem = UnitSystem.SI) -> dict[str, Any]:
        """The statistics in the CSV unit of ``units`` (SI: ``unit``), with a ``display`` block (klbf, kN...)."""
        factor = 1.0 if units is UnitSystem.SI else OUTPUT_UNITS[units][self.quantity].factor
        shown = DISPLAY_UNITS[units][self.quantity]
        return {
            "signal": self.signal,
            "unit": self.unit if units is UnitSystem.SI else OUTPUT_UNITS[units][self.quantity].suffix,
            "count": self.count,
            "bias": self.bias * factor,
            "rms_error": self.rms * factor,
            "max_abs_error": self.max_abs * factor,
            "r_squared": self.r_squared,
            "measured_range": self.measured_range * factor,
            "display": {
                "unit": shown.label,
                "bias": self.bias * shown.factor,
                "rms_error": self.rms * shown.factor,
                "max_abs_error": self.max_abs * shown.factor,
                "measured_range": self.measured_range * shown.factor,
            },
        }

    def line(self, units: UnitSystem) -> str:
        """One printed line, in the display unit (klbf / ft·lbf in oilfield units, kN / kN·m in SI)."""
        shown = DISPLAY_UNITS[units][self.quantity]
        return (f"{self.signal}: {self.count} measurements, bias {self.bias * shown.factor:+.4g} {shown.label}, "
                f"RMS error {self.rms * shown.factor:.4g} {shown.label}, max |error| "
                f"{self.max_abs * shown.factor:.4g} {shown.label}, R² {self.r_squared:.4f}")


class OnlineComparison:
    """Measurements against the prediction at their time, one sample at a time (bounded memory).

    Predictions are linear between consecutive output samples (as
    ``numpy.interp``); a measurement is compared once the first sample at or
    after its time exists, and only inside the predicted span (from the first
    to the last sample).  Bias, RMS and max |error| are running sums and
    extremes; R² uses Welford's running variance of the measurements.
    ``rows`` (if given) receives each (t, measured, predicted, error).
    """

    def __init__(self, signal: str, unit: str, quantity: Quantity, rows: Any = None) -> None:
        self.signal, self.unit, self.quantity, self.rows = signal, unit, quantity, rows
        self._previous: tuple[float, float] | None = None
        self._waiting: list[tuple[float, float]] = []
        self.count = 0
        self._sum = 0.0
        self._sum_sq = 0.0
        self._max_abs = 0.0
        self._mean = 0.0
        self._m2 = 0.0
        self._low = math.inf
        self._high = -math.inf

    def measurement(self, t: float, measured: float) -> None:
        previous = self._previous
        if previous is not None and t <= previous[0]:  # at the latest sample's time (or, never, before it)
            if t == previous[0]:
                self._add(t, measured, previous[1])
            return
        self._waiting.append((t, measured))

    def sample(self, t: float, predicted: float) -> None:
        previous = self._previous
        keep = 0
        for tm, ym in self._waiting:
            if tm > t:
                self._waiting[keep] = (tm, ym)
                keep += 1
            elif tm == t:
                self._add(tm, ym, predicted)
            elif previous is not None:  # previous[0] < tm < t
                slope = (predicted - previous[1]) / (t - previous[0])
                self._add(tm, ym, slope * (tm - previous[0]) + previous[1])
            # else: before the first sample, outside the predicted span
        del self._waiting[keep:]
        self._previous = (t, predicted)

    def _add(self, t: float, measured: float, predicted: float) -> None:
        err = predicted - measured
        self.count += 1
        self._sum += err
        self._sum_sq += err * err
        self._max_abs = max(self._max_abs, abs(err))
        delta = measured - self._mean
        self._mean += delta / self.count
        self._m2 += delta * (measured - self._mean)
        self._low, self._high = min(self._low, measured), max(self._high, measured)
        if self.rows is not None:
            self.rows(t, measured, predicted, err)

    def result(self) -> Comparison | None:
        if self.count == 0:
            return None
        n = self.count
        r2 = 1.0 - self._sum_sq / self._m2 if self._m2 > 0 else math.nan
        return Comparison(signal=self.signal, unit=self.unit, count=n, bias=self._sum / n,
                          rms=math.sqrt(self._sum_sq / n), max_abs=self._max_abs, r_squared=r2,
                          measured_range=self._high - self._low, quantity=self.quantity)


class Envelope:
    """A min/max envelope of a signal in at most ``buckets`` buckets (for plots, bounded memory).

    Every point is kept while there are at most ``buckets``; beyond, adjacent
    buckets merge pairwise (each keeps its lowest and highest point, in time
    order), so peaks are never lost.
    """

    def __init__(self, buckets: int = PLOT_BUCKETS) -> None:
        self.limit = max(2, buckets)
        self.width = 1
        self._buckets: list[list[float]] = []  # [t_low, y_low, t_high, y_high, n]

    def add(self, t: float, y: float) -> None:
        last = self._buckets[-1] if self._buckets else None
        if last is not None and last[4] < self.width:
            if y < last[1]:
                last[0], last[1] = t, y
            if y > last[3]:
                last[2], last[3] = t, y
            last[4] += 1
            return
        self._buckets.append([t, y, t, y, 1])
        if len(self._buckets) > self.limit:
            self.width *= 2
            merged = []
            for i in range(0, len(self._buckets), 2):
                a = self._buckets[i]
                if i + 1 == len(self._buckets):
                    merged.append(a)
                    continue
                b = self._buckets[i + 1]
                low = a if a[1] <= b[1] else b
                high = a if a[3] >= b[3] else b
                merged.append([low[0], low[1], high[2], high[3], a[4] + b[4]])
            self._buckets = merged

    def __len__(self) -> int:
        return len(self._buckets)

    def points(self) -> tuple[np.ndarray, np.ndarray]:
        """(t, y) to draw: one point per single-sample bucket, else its low and high points in time order."""
        ts: list[float] = []
        ys: list[float] = []
        for t_low, y_low, t_high, y_high, n in self._buckets:
            if n == 1 or (t_low == t_high and y_low == y_high):
                ts.append(t_low)
                ys.append(y_low)
            elif t_low <= t_high:
                ts += [t_low, t_high]
                ys += [y_low, y_high]
            else:
                ts += [t_high, t_low]
                ys += [y_high, y_low]
        return np.array(ts, dtype=float), np.array(ys, dtype=float)


@dataclass
class ReplayResult:
    """What a replay produced (SI); ``samples`` are the output samples in model-time order.

    ``samples`` and ``measurements`` are filled only with ``keep_samples``
    (:func:`replay_bag`); the counts, comparisons and plot envelopes always.
    """

    bag: Path
    samples: list[Sample]
    alarms: list[AlarmEvent]
    t0_ns: int
    end_ns: int
    inputs_used: dict[str, int]
    rejected: dict[str, int]
    measurements: dict[str, tuple[np.ndarray, np.ndarray]]
    comparisons: list[Comparison]
    wall_seconds: float
    steps: int
    problem: str | None
    divergences: int
    node_md: np.ndarray
    files: dict[str, Path] = field(default_factory=dict)
    gaps: list[Gap] = field(default_factory=list)
    sample_count: int = 0
    plot: dict[str, Envelope] = field(default_factory=dict)
    units: UnitSystem = UnitSystem.SI
    max_messages_held: int = 0
    #: The twin core's residual statistics (measured − predicted at the measurement's time, SI):
    #: :meth:`athena_ros.twin.residuals.ResidualTracker.summary`, as the live node's ``/diagnostics``.
    residuals: dict[str, Any] = field(default_factory=dict)
    #: Every residual, with ``keep_samples`` (:class:`~athena_ros.twin.residuals.Residual`, stamp order per signal).
    residual_series: list[Residual] = field(default_factory=list)
    #: Live calibration estimates (``calibration_window`` > 0; athena_ros.twin.calibration), in bag time.
    estimates: list[Estimate] = field(default_factory=list)

    @property
    def time(self) -> np.ndarray:
        """Sample times, s since the bag's first message (kept samples)."""
        return np.array([(s.stamp_ns - self.t0_ns) / NS for s in self.samples])

    def series(self, name: str) -> np.ndarray:
        """One scalar output over the kept samples: a :class:`Sample` field name, e.g. ``hookload``."""
        return np.array([getattr(s, name) for s in self.samples], dtype=float)


class ReplayFiles:
    """``predictions.csv`` and the comparison CSVs, written row by row while the replay runs.

    Columns carry the unit suffixes of ``units`` (scenario.md: ``N``, ``Nm`` /
    ``lbf``, ``ftlbf``); a comparison file is created with its first row.
    """

    def __init__(self, out: Path, units: UnitSystem = UnitSystem.SI) -> None:
        self.out, self.units = out, units
        self.paths: dict[str, Path] = {}
        self._handles: dict[str, IO[str]] = {}
        self._writers: dict[str, Any] = {}
        force = OUTPUT_UNITS[units][Quantity.FORCE]
        torque = OUTPUT_UNITS[units][Quantity.TORQUE]
        self._force, self._torque = force.factor, torque.factor
        self._open("predictions", "predictions.csv",
                   ["time_s", f"downhole_tension_{force.suffix}", f"downhole_torque_{torque.suffix}",
                    f"hookload_{force.suffix}", f"surface_torque_{torque.suffix}", "jar_state",
                    f"jar_force_{force.suffix}", "iterations", "converged"])

    def _open(self, key: str, name: str, header: list[str]) -> Any:
        path = self.out / name
        with writing(path):
            handle = path.open("w", newline="", encoding="utf-8")
            self._handles[key] = handle
            self._writers[key] = csv.writer(handle)
            self._writers[key].writerow(header)
        self.paths[key] = path
        return self._writers[key]

    def sample(self, t: float, s: Sample) -> None:
        f, q = self._force, self._torque
        with writing(self.paths["predictions"]):
            self._writers["predictions"].writerow(
                [f"{t:.6f}", f"{s.downhole_tension * f:.6g}", f"{s.downhole_torque * q:.6g}", f"{s.hookload * f:.6g}",
                 f"{s.surface_torque * q:.6g}", s.jar_state, f"{s.jar_force * f:.6g}", s.iterations, int(s.converged)])

    def comparison_rows(self, stem: str, quantity: Quantity) -> Any:
        """A callback writing ``STEM_comparison.csv`` rows (t, measured, predicted, error; SI in)."""
        unit = OUTPUT_UNITS[self.units][quantity]
        key = f"{stem}_comparison"

        def row(t: float, measured: float, predicted: float, err: float) -> None:
            writer = self._writers.get(key) or self._open(
                key, f"{key}.csv", ["time_s", f"measured_{unit.suffix}", f"predicted_{unit.suffix}", f"error_{unit.suffix}"])
            with writing(self.paths[key]):
                writer.writerow([f"{t:.6f}"] + [f"{v * unit.factor:.6g}" for v in (measured, predicted, err)])

        return row

    def close(self) -> None:
        for key, handle in self._handles.items():
            with writing(self.paths[key]):
                handle.close()
        self._handles.clear()


def _first_motion_input(path: Path, messages: Sequence[bags.BagMessage] | None = None) -> tuple[bool, set[str], int]:
    """Whether the bag has a motion input (read up to the first one), else the topics seen and how many messages."""
    seen: set[str] = set()
    count = 0
    for m in bags.iter_bag(path, decode=False) if messages is None else messages:
        kind = _route(m)
        if (kind is not None and kind.drives_model) or _is_joint_state(m):
            return True, seen, count + 1
        seen.add(m.topic)
        count += 1
    return False, seen, count


def _route(m: bags.BagMessage) -> InputKind | None:
    """The input a message is (by its trailing topic name and type), or None."""
    spec = topics.match_topic(m.topic, topics.INPUTS)
    if spec is not None and m.msgtype == spec.msgtype:
        return _KIND_BY_TOPIC.get(spec)  # None for surface/joint_states (_Run.joint_state)
    return None


def _is_joint_state(m: bags.BagMessage) -> bool:
    return m.msgtype == topics.JOINT_STATE and topics.match_topic(m.topic, topics.INPUTS) is topics.JOINT_STATES


def replay_bag(
    bag_path: str | os.PathLike[str],
    scenario: Scenario,
    settings: TwinSettings,
    *,
    allow_truncated: bool = True,
    output_bag: str | os.PathLike[str] | None = None,
    max_gap: float = DEFAULT_MAX_GAP,
    keep_samples: bool = True,
    files: ReplayFiles | None = None,
    units: UnitSystem = UnitSystem.SI,
    scenario_record: bags.ScenarioRecord | None = None,
    plot_buckets: int = PLOT_BUCKETS,
    messages: Sequence[bags.BagMessage] | None = None,
) -> ReplayResult:
    """Run the twin core over a bag's inputs in bag time (see the module docstring).

    A damaged bag: with ``allow_truncated`` the readable part is replayed and
    :attr:`ReplayResult.problem` says what was wrong; without, :class:`BagError`
    (after the run: the damage is found where the stream reaches it).
    ``max_gap`` (s of bag time) bounds how much of an empty stretch is stepped.
    ``files`` streams the CSVs; ``keep_samples`` keeps every sample in the result;
    ``scenario_record`` goes into the output bag.  ``messages``: the bag's messages read already (in
    log-time order; decoded ones are not decoded again), replayed instead of reading ``bag_path``
    (``athena calibrate`` replays one bag many times).
    """
    if not (math.isfinite(max_gap) and max_gap >= 0.0):
        msg = f"max_gap must be a finite number of seconds, at least 0 (got {max_gap!r})"
        raise InputError(msg)
    path = Path(bag_path)
    has_motion, seen, count = _first_motion_input(path, messages)
    if count == 0:
        msg = f"bag {path} has no readable messages"
        raise BagError(msg)
    if not has_motion:
        names = ", ".join(t.name for t in topics.MOTION_INPUTS)
        msg = f"bag {path} has no motion input ({names}); its topics are: {', '.join(sorted(seen))}"
        raise BagError(msg)
    run = _Run(scenario, settings, path, max_gap=max_gap, keep_samples=keep_samples, files=files,
               units=units, plot_buckets=plot_buckets)
    stream: Any = bags.iter_bag(path, decode=False) if messages is None else _Listed(messages)
    writer = None
    wall = time.perf_counter()
    try:
        for m in stream:
            if run.core is None:
                run.start(m.timestamp_ns)
                if output_bag is not None:
                    writer = bags.BagWriter(output_bag, flush_interval=math.inf, scenario=scenario_record,
                                            custom_data={"source": f"athena replay {path}"})
                    writer.open()
                    writer.add_topics(topics.INPUTS)
                    writer.add_topics(topics.OUTPUTS)
                    assert run.core is not None
                    writer.write(topics.STRING_MD.bag_name, m.timestamp_ns, bags.float64_array(run.core.node_md))
                    run.writer = writer
            run.end_ns = m.timestamp_ns
            kind = _route(m)
            if kind is not None:
                run.input(kind, m)
            elif _is_joint_state(m):
                run.joint_state(m)
        run.finish()
    finally:
        if writer is not None:
            writer.close()
    wall = time.perf_counter() - wall
    if stream.problem and not allow_truncated:
        raise BagError(stream.problem)
    return run.result(wall, stream.problem, stream.max_held)


class _Listed:
    """Messages read already, iterated as a :class:`~athena_ros.bag.BagStream` (no problem, nothing held)."""

    def __init__(self, messages: Sequence[bags.BagMessage]) -> None:
        self.messages, self.problem, self.max_held = messages, None, 0

    def __iter__(self) -> Iterator[bags.BagMessage]:
        return iter(self.messages)


class _Run:
    """The state of one replay: the core, its drains into the sinks, the comparisons and the plot envelopes."""

    def __init__(self, scenario: Scenario, settings: TwinSettings, path: Path, *, max_gap: float,
                 keep_samples: bool, files: ReplayFiles | None, units: UnitSystem, plot_buckets: int) -> None:
        self.scenario, self.settings, self.path, self.max_gap = scenario, settings, path, max_gap
        self.keep, self.files, self.units = keep_samples, files, units
        self.core: TwinCore | None = None
        self.writer: bags.BagWriter | None = None
        self.t0 = 0
        self.end_ns = 0
        self.samples: list[Sample] = []
        self.residual_list: list[Residual] = []
        self.estimates: list[Estimate] = []
        self.sample_count = 0
        self.alarms: list[AlarmEvent] = []
        self.gaps: list[Gap] = []
        self.used = {kind.value: 0 for kind in InputKind}
        self.rejected = {kind.value: 0 for kind in InputKind}
        self.kept_meas: dict[str, list[tuple[float, float]]] = {kind.value: [] for kind, *_ in _COMPARED}
        self.comparisons = {
            kind.value: OnlineComparison(kind.value, unit, quantity,
                                         files.comparison_rows(stem, quantity) if files is not None else None)
            for kind, _, quantity, stem, unit in _COMPARED
        }
        self.plot = {name: Envelope(plot_buckets) for name, _ in _PLOTTED}
        self.plot.update({f"measured:{kind.value}": Envelope(plot_buckets) for kind, *_ in _COMPARED})
        self.gap_ns = round(max_gap * NS)
        self.lag_ns = round(settings.max_lag * NS)

    def start(self, t0: int) -> None:
        self.t0 = t0
        self.core = TwinCore(self.scenario, self.settings)
        #: string/md again in the output bag when nodes enter or leave (the live node's rule)
        self.md_watch = StringMdWatch(initial=self.core.topology_version)
        if self.core.calibrator is not None:  # live calibration inline: deterministic, in bag time
            self.core.calibrator.background = False
        self.core.start(t0)

    def input(self, kind: InputKind, m: bags.BagMessage, value: float | None = None,
              stamp_ns: int | None = None) -> None:
        """One input: a Float64 message at its bag time, or (``value``, ``stamp_ns``) of a JointState."""
        core = self.core
        assert core is not None
        stamp = m.timestamp_ns if stamp_ns is None else stamp_ns
        if value is None:
            value = _input_value(bags.decode(m), m)
        self.advance(min(m.timestamp_ns, stamp))
        rejection = core.receive(kind, value, stamp)
        if rejection is None:
            self.used[kind.value] += 1
            if kind.value in self.comparisons:
                t = (stamp - self.t0) / NS
                self.comparisons[kind.value].measurement(t, value)
                self.plot[f"measured:{kind.value}"].add(t, value)
                if self.keep:
                    self.kept_meas[kind.value].append((t, value))
        else:
            self.rejected[kind.value] += 1
        if self.writer is not None and stamp_ns is None:
            self.writer.write_raw(kind.topic.bag_name, m.timestamp_ns, m.data)
        self.drain()

    def joint_state(self, m: bags.BagMessage) -> None:
        """``surface/joint_states``: its inputs at its header stamp, as the live node takes them
        (:mod:`athena_ros.twin.joint_states`); a stamp before the bag time is stepped to first."""
        found = joint_states.joint_state_inputs(bags.decode(m))
        stamp, _ = joint_states.effective_stamp(found.stamp_ns, m.timestamp_ns)
        for kind, value in found.values:
            self.input(kind, m, value, stamp)
        if self.writer is not None:
            self.writer.write_raw(topics.JOINT_STATES.bag_name, m.timestamp_ns, m.data)

    def advance(self, target_ns: int) -> None:
        """Step to ``target_ns``; beyond ``max_gap`` of empty bag time, step ``max_gap`` and hold the rest."""
        core = self.core
        assert core is not None
        start = core.model_stamp_ns
        if target_ns - start - self.gap_ns <= self.lag_ns:
            core.advance_to(target_ns, skip=False)
            return
        core.advance_to(start + self.gap_ns, skip=False)
        stepped = core.model_stamp_ns - start
        self.drain()
        report = core.advance_to(target_ns, skip=True)
        self.gaps.append(Gap((start - self.t0) / NS, (target_ns - self.t0) / NS, stepped / NS, report.skipped_ns / NS))
        self.drain(gap_line=self.gaps[-1].line(self.max_gap))

    def finish(self) -> None:
        if self.core is not None:
            self.advance(self.end_ns)
            self.drain()

    def drain(self, *, gap_line: str | None = None) -> None:
        core = self.core
        assert core is not None
        events = [
            a._replace(code=_GAP_ALARM, text=gap_line if a.raised and gap_line else a.text) if a.code == _SKIP_ALARM else a
            for a in core.pop_alarms()
        ]
        for s in core.pop_samples():
            t = (s.stamp_ns - self.t0) / NS
            self.sample_count += 1
            if self.keep:
                self.samples.append(s)
            if self.files is not None:
                self.files.sample(t, s)
            for name, _ in _PLOTTED:
                self.plot[name].add(t, getattr(s, name))
            for kind, field_name, *_ in _COMPARED:
                self.comparisons[kind.value].sample(t, getattr(s, field_name))
            if self.writer is not None:
                md = self.md_watch.due(s)
                if md is not None:
                    self.writer.write(topics.STRING_MD.bag_name, s.stamp_ns, bags.float64_array(md))
                write_sample(self.writer, s)
        self.alarms.extend(events)
        residuals = core.pop_residuals()
        estimates = core.pop_estimates()
        self.estimates.extend(estimates)
        if self.keep:
            self.residual_list.extend(residuals)
        if self.writer is not None:
            for e in estimates:
                self.writer.write(topics.FRICTION_ESTIMATE.bag_name, e.stamp_ns, estimate_message(e))
            for r in residuals:
                self.writer.write(r.topic if r.topic.startswith("/") else "/" + r.topic, r.stamp_ns,
                                  bags.float64(r.value))
            for a in events:
                self.writer.write(topics.ALARMS.bag_name, a.stamp_ns, bags.string(a.line))

    def result(self, wall: float, problem: str | None, held: int) -> ReplayResult:
        core = self.core
        assert core is not None
        measurements = {
            signal: (np.array([p[0] for p in pts], dtype=float), np.array([p[1] for p in pts], dtype=float))
            for signal, pts in self.kept_meas.items()
        }
        comparisons = [c for c in (oc.result() for oc in self.comparisons.values()) if c is not None]
        return ReplayResult(
            bag=self.path,
            samples=self.samples,
            alarms=self.alarms,
            t0_ns=self.t0,
            end_ns=self.end_ns,
            inputs_used=self.used,
            rejected=self.rejected,
            measurements=measurements,
            comparisons=comparisons,
            wall_seconds=wall,
            steps=core.steps,
            problem=problem,
            divergences=core.divergences,
            node_md=core.node_md,
            gaps=self.gaps,
            sample_count=self.sample_count,
            plot=self.plot,
            units=self.units,
            max_messages_held=held,
            residuals=core.residuals.summary(),
            residual_series=self.residual_list,
            estimates=self.estimates,
        )


def estimate_message(estimate: Estimate) -> Any:
    """``friction/estimate`` as a rosbags std_msgs/Float64MultiArray: [μ, σ] per factor, two labelled dims."""
    types = bags.typestore().types
    dim = types["std_msgs/msg/MultiArrayDimension"]
    factors, columns = estimate.labels
    n = len(estimate.values)
    layout = types["std_msgs/msg/MultiArrayLayout"](dim=[dim(label=factors, size=n, stride=2 * n),
                                                         dim(label=columns, size=2, stride=2)], data_offset=0)
    return types[topics.FLOAT64_ARRAY](layout=layout, data=np.array(estimate.data, dtype=np.float64))


def _input_value(value: Any, message: bags.BagMessage) -> float:
    """The ``data`` of a decoded std_msgs/Float64 input, as a float (BagError if it has none)."""
    try:
        return float(value.data)
    except (AttributeError, TypeError, ValueError) as err:
        msg = f"{message.topic} at t = {message.time:.9f} s: not a number in its data field ({err})"
        raise BagError(msg) from err


#: The twin core's alarm for skipped model time; in a replay the only skips are bag gaps.
_SKIP_ALARM = "OVERRUN"
_GAP_ALARM = "BAG GAP"


# --------------------------------------------------------------------------- files


def replay_to_folder(
    bag_path: str | os.PathLike[str],
    scenario: Scenario,
    settings: TwinSettings,
    out: Path,
    *,
    scenario_name: str,
    plot: bool = True,
    units: UnitSystem = UnitSystem.SI,
    max_gap: float = DEFAULT_MAX_GAP,
    scenario_record: bags.ScenarioRecord | None = None,
    scenario_from: str | None = None,
) -> ReplayResult:
    """``athena replay``: stream the bag through the twin into ``out`` (an existing, empty folder):
    ``replay/``, the CSVs as the samples come, then ``replay.png`` and ``summary.json``.  Bounded memory."""
    files = ReplayFiles(out, units)
    try:
        result = replay_bag(bag_path, scenario, settings, allow_truncated=True, output_bag=out / "replay",
                            max_gap=max_gap, keep_samples=False, files=files, units=units,
                            scenario_record=scenario_record)
    finally:
        files.close()
    result.files.update(files.paths)
    result.files["bag"] = out / "replay"
    write_outputs(result, out, scenario_name=scenario_name, plot=plot, units=units, scenario_from=scenario_from,
                  scenario_path=scenario_record.path if scenario_record is not None else None)
    return result


def write_outputs(result: ReplayResult, out: Path, *, scenario_name: str, plot: bool = True,
                  units: UnitSystem | None = None, scenario_from: str | None = None,
                  scenario_path: str | None = None) -> dict[str, Path]:
    """``replay.png`` and ``summary.json`` into ``out`` (plus the CSVs of kept samples, where the replay did
    not stream them); returns every file of the output."""
    system = result.units if units is None else units
    files: dict[str, Path] = {}
    if "predictions" not in result.files:  # a replay that kept its samples and wrote no CSVs yet
        sink = ReplayFiles(out, system)
        try:
            comparisons = {kind.value: OnlineComparison(kind.value, unit, quantity, sink.comparison_rows(stem, quantity))
                           for kind, _, quantity, stem, unit in _COMPARED}
            measured = {kind.value: _points(result.measurements.get(kind.value)) for kind, *_ in _COMPARED}
            _replay_rows(result, sink, comparisons, measured)
        finally:
            sink.close()
        files.update(sink.paths)
    if plot:
        with writing(out / "replay.png"):
            files["plot"] = plot_replay(result, out / "replay.png", title=scenario_name, units=system)
    summary = out / "summary.json"
    with writing(summary):
        text = json.dumps(summary_dict(result, scenario_name, units=system, scenario_from=scenario_from,
                                       scenario_path=scenario_path), indent=2)
        summary.write_text(text + "\n", encoding="utf-8")
    files["summary"] = summary
    result.files.update(files)
    return dict(result.files)


def _points(series: tuple[np.ndarray, np.ndarray] | None) -> Iterator[tuple[float, float]]:
    if series is None:
        return iter(())
    return iter(zip(series[0].tolist(), series[1].tolist(), strict=True))


def _replay_rows(result: ReplayResult, sink: ReplayFiles, comparisons: dict[str, OnlineComparison],
                 measured: dict[str, Iterator[tuple[float, float]]]) -> None:
    """The CSV rows of kept samples and measurements, in the order the replay met them."""
    nxt = {signal: next(it, None) for signal, it in measured.items()}
    for s in result.samples:
        t = (s.stamp_ns - result.t0_ns) / NS
        for kind, field_name, *_ in _COMPARED:
            while (m := nxt[kind.value]) is not None and m[0] <= t:
                comparisons[kind.value].measurement(*m)
                nxt[kind.value] = next(measured[kind.value], None)
            comparisons[kind.value].sample(t, getattr(s, field_name))
        sink.sample(t, s)


def summary_dict(result: ReplayResult, scenario_name: str, *, units: UnitSystem = UnitSystem.SI,
                 scenario_from: str | None = None, scenario_path: str | None = None) -> dict[str, Any]:
    span = (result.end_ns - result.t0_ns) / NS
    return {
        "bag": str(result.bag),
        "scenario": scenario_name,
        "scenario_source": scenario_path,
        "scenario_from": scenario_from,
        "units": units.value,
        "bag_start_ns": result.t0_ns,
        "replayed_seconds": span,
        "steps": result.steps,
        "samples": result.sample_count,
        "wall_seconds": result.wall_seconds,
        "speed_vs_real_time": span / result.wall_seconds if result.wall_seconds > 0 else None,
        "inputs_used": result.inputs_used,
        "inputs_rejected": result.rejected,
        "comparisons": [c.as_dict(units) for c in result.comparisons],
        "residuals": result.residuals,
        "friction_estimates": [{"time_s": (e.stamp_ns - result.t0_ns) / NS,
                                "window_start_s": (e.window_start_ns - result.t0_ns) / NS,
                                "names": list(e.names), "values": list(e.values),
                                "sigmas": [x if math.isfinite(x) else None for x in e.sigmas]}
                               for e in result.estimates],
        "alarms": [{"time_s": (a.stamp_ns - result.t0_ns) / NS, "line": a.line} for a in result.alarms],
        "divergences": result.divergences,
        "gaps": [g.as_dict() for g in result.gaps],
        "bag_problem": result.problem,
    }


def plot_replay(result: ReplayResult, path: Path, *, title: str, units: UnitSystem | None = None) -> Path:
    """Hook load and surface torque (predicted, measured), downhole tension and torque vs time, in the
    display units (klbf and ft·lbf in oilfield units, kN and kN·m in SI).

    Drawn from the bounded envelopes of :class:`ReplayResult` (every point of a short replay).
    The title is plain text whatever the scenario's name holds (no matplotlib math)."""
    with literal_text():
        return _plot_replay(result, path, title=plot_text(title), units=result.units if units is None else units)


def _plot_replay(result: ReplayResult, path: Path, *, title: str, units: UnitSystem) -> Path:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, axes = plt.subplots(4, 1, figsize=(10, 10), sharex=True)
    measured_of = {field_name: kind.value for kind, field_name, *_ in _COMPARED}
    labels: Sequence[str] = ("hook load", "surface torque", "downhole tension", "downhole torque")
    for ax, (name, quantity), label in zip(axes, _PLOTTED, labels, strict=True):
        unit = DISPLAY_UNITS[units][quantity]
        t, y = result.plot[name].points()
        ax.plot(t, y * unit.factor, label="predicted", lw=1.2)
        signal = measured_of.get(name)
        if signal is not None:
            tm, ym = result.plot[f"measured:{signal}"].points()
            if tm.size:
                ax.plot(tm, ym * unit.factor, ".", ms=2, label="measured", alpha=0.6)
                ax.legend(loc="best", fontsize=8)
        ax.set_ylabel(f"{label}, {unit.label}")
        ax.grid(True, alpha=0.3)
    axes[-1].set_xlabel("time since bag start, s")
    fig.suptitle(f"athena replay: {title}")
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path
