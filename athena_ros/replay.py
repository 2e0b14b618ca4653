"""``athena replay``: feed a bag's input topics to the twin core in bag time, offline.

No rclpy.  The messages of the bag are taken in log-time order; before each
input the model is advanced (in whole steps of ``dt``, never skipping) to the
input's time, then the input is received with the bag time as its stamp —
exactly what the live node does with ``use_sim_time`` while ``athena play``
plays the same bag (:mod:`athena_ros.ros.twin`).  Model time 0 is the bag's
first message.  The run is deterministic and as fast as the engine goes.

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

It writes into ``OUT``:

* ``replay/`` — a rosbag2 MCAP bag with the bag's inputs and the predicted
  outputs (the live node's topics, stamped with bag time) and alarm lines;
* ``predictions.csv`` — the output samples (SI);
* ``hookload_comparison.csv`` / ``torque_comparison.csv`` — where the bag
  has ``surface/hookload`` / ``surface/torque``: each measurement and the
  prediction at its time (linear between output samples);
* ``replay.png`` — predicted (and measured) hook load, surface torque,
  downhole tension and torque against time;
* ``summary.json`` — counts, timing, comparison statistics (bias, RMS, max
  error, R²), alarms, and any problem with the bag.
"""

from __future__ import annotations

import csv
import json
import math
import os
import time
from collections.abc import Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from athena_ros import bag as bags
from athena_ros.errors import BagError, InputError
from athena_ros.model.config import Scenario
from athena_ros.outdir import writing
from athena_ros.plottext import literal_text, plot_text
from athena_ros.ros import topics
from athena_ros.ros.twin import NS, AlarmEvent, InputKind, Sample, TwinCore, TwinSettings

_KIND_BY_TOPIC = {kind.topic: kind for kind in InputKind}

#: Bag time (s) without any message that a replay steps through before it holds the model (module docstring).
DEFAULT_MAX_GAP = 10.0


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

    def as_dict(self) -> dict[str, Any]:
        return {
            "signal": self.signal,
            "unit": self.unit,
            "count": self.count,
            "bias": self.bias,
            "rms_error": self.rms,
            "max_abs_error": self.max_abs,
            "r_squared": self.r_squared,
            "measured_range": self.measured_range,
        }


@dataclass
class ReplayResult:
    """What a replay produced (SI); ``samples`` are the output samples in model-time order."""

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

    @property
    def time(self) -> np.ndarray:
        """Sample times, s since the bag's first message."""
        return np.array([(s.stamp_ns - self.t0_ns) / NS for s in self.samples])

    def series(self, name: str) -> np.ndarray:
        """One scalar output over the samples: a :class:`Sample` field name, e.g. ``hookload``."""
        return np.array([getattr(s, name) for s in self.samples], dtype=float)


def _compare(signal: str, unit: str, t_meas: np.ndarray, measured: np.ndarray, t_pred: np.ndarray,
             predicted: np.ndarray) -> tuple[Comparison, np.ndarray] | None:
    """Prediction at each measurement time (linear between samples); inside the predicted span only."""
    inside = (t_meas >= t_pred[0]) & (t_meas <= t_pred[-1]) if t_pred.size else np.zeros(t_meas.size, bool)
    if not np.any(inside):
        return None
    tm, ym = t_meas[inside], measured[inside]
    yp = np.interp(tm, t_pred, predicted)
    err = yp - ym
    ss_tot = float(np.sum((ym - ym.mean()) ** 2))
    r2 = 1.0 - float(np.sum(err**2)) / ss_tot if ss_tot > 0 else math.nan
    comp = Comparison(
        signal=signal,
        unit=unit,
        count=int(tm.size),
        bias=float(err.mean()),
        rms=float(np.sqrt(np.mean(err**2))),
        max_abs=float(np.max(np.abs(err))),
        r_squared=r2,
        measured_range=float(ym.max() - ym.min()),
    )
    return comp, np.column_stack([tm, ym, yp, err])


def replay_bag(
    bag_path: str | os.PathLike[str],
    scenario: Scenario,
    settings: TwinSettings,
    *,
    allow_truncated: bool = True,
    output_bag: str | os.PathLike[str] | None = None,
    max_gap: float = DEFAULT_MAX_GAP,
) -> ReplayResult:
    """Run the twin core over a bag's inputs in bag time (see the module docstring).

    A damaged bag: with ``allow_truncated`` the readable part is replayed and
    :attr:`ReplayResult.problem` says what was wrong; without, :class:`BagError`.
    ``max_gap`` (s of bag time) bounds how much of an empty stretch is stepped.
    """
    if not (math.isfinite(max_gap) and max_gap >= 0.0):
        msg = f"max_gap must be a finite number of seconds, at least 0 (got {max_gap!r})"
        raise InputError(msg)
    path = Path(bag_path)
    scan = bags.scan_bag(path, decode=False)
    if scan.problem and not allow_truncated:
        raise BagError(scan.problem)
    messages = scan.messages
    if not messages:
        msg = f"bag {path} has no readable messages" + (f" ({scan.problem})" if scan.problem else "")
        raise BagError(msg)
    routed: list[tuple[bags.BagMessage, InputKind, float]] = []
    for m in messages:
        spec = topics.match_topic(m.topic, topics.INPUTS)
        if spec is not None and m.msgtype == spec.msgtype:
            routed.append((m, _KIND_BY_TOPIC[spec], _input_value(bags.decode(m), m)))
    if not any(kind.drives_model for _, kind, _ in routed):
        names = ", ".join(t.name for t in topics.MOTION_INPUTS)
        found = ", ".join(sorted({m.topic for m in messages}))
        msg = f"bag {path} has no motion input ({names}); its topics are: {found}"
        raise BagError(msg)
    t0 = messages[0].timestamp_ns
    end = messages[-1].timestamp_ns
    core = TwinCore(scenario, settings)
    core.start(t0)
    samples: list[Sample] = []
    alarms: list[AlarmEvent] = []
    gaps: list[Gap] = []
    used = {kind.value: 0 for kind in InputKind}
    rejected = {kind.value: 0 for kind in InputKind}
    meas: dict[str, list[tuple[float, float]]] = {InputKind.HOOKLOAD.value: [], InputKind.TORQUE.value: []}
    gap_ns = round(max_gap * NS)
    lag_ns = round(settings.max_lag * NS)

    def advance(target_ns: int) -> None:
        """Step to ``target_ns``; beyond ``max_gap`` of empty bag time, step ``max_gap`` and hold the rest."""
        start = core.model_stamp_ns
        if target_ns - start - gap_ns <= lag_ns:
            core.advance_to(target_ns, skip=False)
            return
        core.advance_to(start + gap_ns, skip=False)
        stepped = core.model_stamp_ns - start
        _drain(core, samples, alarms, writer)
        report = core.advance_to(target_ns, skip=True)
        gaps.append(Gap((start - t0) / NS, (target_ns - t0) / NS, stepped / NS, report.skipped_ns / NS))
        _drain(core, samples, alarms, writer, gap_line=gaps[-1].line(max_gap))

    writer = None
    if output_bag is not None:
        writer = bags.BagWriter(output_bag, flush_interval=math.inf, custom_data={"source": f"athena replay {path}"})
        writer.open()
        writer.add_topics(topics.INPUTS)
        writer.add_topics(topics.OUTPUTS)
        writer.write(topics.STRING_MD.bag_name, t0, bags.float64_array(core.node_md))
    wall = time.perf_counter()
    try:
        for m, kind, value in routed:
            advance(m.timestamp_ns)
            rejection = core.receive(kind, value, m.timestamp_ns)
            if rejection is None:
                used[kind.value] += 1
                if kind.value in meas:
                    meas[kind.value].append(((m.timestamp_ns - t0) / NS, value))
            else:
                rejected[kind.value] += 1
            if writer is not None:
                writer.write_raw(kind.topic.bag_name, m.timestamp_ns, m.data)
            _drain(core, samples, alarms, writer)
        advance(end)
        _drain(core, samples, alarms, writer)
    finally:
        if writer is not None:
            writer.close()
    wall = time.perf_counter() - wall
    t_pred = np.array([(s.stamp_ns - t0) / NS for s in samples])
    comparisons: list[Comparison] = []
    measurements: dict[str, tuple[np.ndarray, np.ndarray]] = {}
    for signal, field_name, unit in (
        (InputKind.HOOKLOAD.value, "hookload", "N"),
        (InputKind.TORQUE.value, "surface_torque", "N*m"),
    ):
        pts = np.array(meas[signal], dtype=float).reshape(-1, 2)
        measurements[signal] = (pts[:, 0], pts[:, 1])
        if pts.size:
            pred = np.array([getattr(s, field_name) for s in samples])
            result = _compare(signal, unit, pts[:, 0], pts[:, 1], t_pred, pred)
            if result is not None:
                comparisons.append(result[0])
    return ReplayResult(
        bag=path,
        samples=samples,
        alarms=alarms,
        t0_ns=t0,
        end_ns=end,
        inputs_used=used,
        rejected=rejected,
        measurements=measurements,
        comparisons=comparisons,
        wall_seconds=wall,
        steps=core.steps,
        problem=scan.problem,
        divergences=core.divergences,
        node_md=core.node_md,
        gaps=gaps,
    )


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


def _drain(core: TwinCore, samples: list[Sample], alarms: list[AlarmEvent], writer: bags.BagWriter | None,
           *, gap_line: str | None = None) -> None:
    new = core.pop_samples()
    events = [
        a._replace(code=_GAP_ALARM, text=gap_line if a.raised and gap_line else a.text) if a.code == _SKIP_ALARM else a
        for a in core.pop_alarms()
    ]
    samples.extend(new)
    alarms.extend(events)
    if writer is None:
        return
    for s in new:
        write_sample(writer, s)
    for a in events:
        writer.write(topics.ALARMS.bag_name, a.stamp_ns, bags.string(a.line))


def write_sample(writer: bags.BagWriter, s: Sample) -> None:
    """One output sample on the sample topics (the live node writes the same)."""
    stamp = s.stamp_ns
    writer.write(topics.DOWNHOLE_TENSION.bag_name, stamp, bags.float64(s.downhole_tension))
    writer.write(topics.DOWNHOLE_TORQUE.bag_name, stamp, bags.float64(s.downhole_torque))
    writer.write(topics.HOOKLOAD_PREDICTED.bag_name, stamp, bags.float64(s.hookload))
    writer.write(topics.TORQUE_PREDICTED.bag_name, stamp, bags.float64(s.surface_torque))
    writer.write(topics.JAR_STATUS.bag_name, stamp, bags.string(s.jar_state))
    writer.write(topics.JAR_FORCE.bag_name, stamp, bags.float64(s.jar_force))
    writer.write(topics.STRING_TENSION.bag_name, stamp, bags.float64_array(s.tension))
    writer.write(topics.STRING_TORQUE.bag_name, stamp, bags.float64_array(s.torque))


# --------------------------------------------------------------------------- files


def write_outputs(result: ReplayResult, out: Path, *, scenario_name: str, plot: bool = True) -> dict[str, Path]:
    """predictions.csv, the comparison CSVs, replay.png and summary.json into ``out``."""
    files: dict[str, Path] = {}
    t = result.time
    pred = out / "predictions.csv"
    with writing(pred), pred.open("w", newline="", encoding="utf-8") as fh:
        w = csv.writer(fh)
        w.writerow(["time_s", "downhole_tension_N", "downhole_torque_Nm", "hookload_N", "surface_torque_Nm",
                    "jar_state", "jar_force_N", "iterations", "converged"])
        for ti, s in zip(t.tolist(), result.samples, strict=True):
            w.writerow([f"{ti:.6f}", f"{s.downhole_tension:.6g}", f"{s.downhole_torque:.6g}", f"{s.hookload:.6g}",
                        f"{s.surface_torque:.6g}", s.jar_state, f"{s.jar_force:.6g}", s.iterations, int(s.converged)])
    files["predictions"] = pred
    for signal, field_name, unit, stem in (
        (InputKind.HOOKLOAD.value, "hookload", "N", "hookload"),
        (InputKind.TORQUE.value, "surface_torque", "Nm", "torque"),
    ):
        tm, ym = result.measurements.get(signal, (np.empty(0), np.empty(0)))
        if tm.size == 0 or t.size == 0:
            continue
        compared = _compare(signal, unit, tm, ym, t, result.series(field_name))
        if compared is None:
            continue
        path = out / f"{stem}_comparison.csv"
        with writing(path), path.open("w", newline="", encoding="utf-8") as fh:
            w = csv.writer(fh)
            w.writerow(["time_s", f"measured_{unit}", f"predicted_{unit}", f"error_{unit}"])
            for row in compared[1]:
                w.writerow([f"{row[0]:.6f}"] + [f"{v:.6g}" for v in row[1:]])
        files[f"{stem}_comparison"] = path
    if plot:
        with writing(out / "replay.png"):
            files["plot"] = plot_replay(result, out / "replay.png", title=scenario_name)
    summary = out / "summary.json"
    with writing(summary):
        summary.write_text(json.dumps(summary_dict(result, scenario_name), indent=2) + "\n", encoding="utf-8")
    files["summary"] = summary
    result.files.update(files)
    return files


def summary_dict(result: ReplayResult, scenario_name: str) -> dict[str, Any]:
    span = (result.end_ns - result.t0_ns) / NS
    return {
        "bag": str(result.bag),
        "scenario": scenario_name,
        "bag_start_ns": result.t0_ns,
        "replayed_seconds": span,
        "steps": result.steps,
        "samples": len(result.samples),
        "wall_seconds": result.wall_seconds,
        "speed_vs_real_time": span / result.wall_seconds if result.wall_seconds > 0 else None,
        "inputs_used": result.inputs_used,
        "inputs_rejected": result.rejected,
        "comparisons": [c.as_dict() for c in result.comparisons],
        "alarms": [{"time_s": (a.stamp_ns - result.t0_ns) / NS, "line": a.line} for a in result.alarms],
        "divergences": result.divergences,
        "gaps": [g.as_dict() for g in result.gaps],
        "bag_problem": result.problem,
    }


def plot_replay(result: ReplayResult, path: Path, *, title: str) -> Path:
    """Hook load and surface torque (predicted, measured), downhole tension and torque vs time.

    The title is plain text whatever the scenario's name holds (no matplotlib math)."""
    with literal_text():
        return _plot_replay(result, path, title=plot_text(title))


def _plot_replay(result: ReplayResult, path: Path, *, title: str) -> Path:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    t = result.time
    fig, axes = plt.subplots(4, 1, figsize=(10, 10), sharex=True)
    panels: Sequence[tuple[str, str, str | None, str]] = (
        ("hookload", "hook load, kN", InputKind.HOOKLOAD.value, "kN"),
        ("surface_torque", "surface torque, kN·m", InputKind.TORQUE.value, "kN"),
        ("downhole_tension", "downhole tension, kN", None, "kN"),
        ("downhole_torque", "downhole torque, kN·m", None, "kN"),
    )
    kilo = 1e-3
    for ax, (name, label, measured, _) in zip(axes, panels, strict=True):
        ax.plot(t, result.series(name) * kilo, label="predicted", lw=1.2)
        if measured is not None:
            tm, ym = result.measurements.get(measured, (np.empty(0), np.empty(0)))
            if tm.size:
                ax.plot(tm, ym * kilo, ".", ms=2, label="measured", alpha=0.6)
                ax.legend(loc="best", fontsize=8)
        ax.set_ylabel(label)
        ax.grid(True, alpha=0.3)
    axes[-1].set_xlabel("time since bag start, s")
    fig.suptitle(f"athena replay: {title}")
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path
