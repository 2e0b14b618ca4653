"""Measured against predicted: residuals, their statistics and the deviation alarm (no rclpy).

The twin receives the rig's measured hook load and surface torque
(``surface/hookload``, ``surface/torque``, or the efforts of
``surface/joint_states``) and only compares them with its prediction; they
never drive the model.  :class:`ResidualTracker` is that comparison, shared
by the live node and ``athena replay`` through :class:`~athena_ros.twin.core.TwinCore`:

Residual.  ``r = measured − predicted`` (N, N·m), the prediction being the
model state at the measurement's time: the first model state at or after its
stamp (model states end on the grid ``t0 + k·dt``; a measurement stamped on
the grid is compared with the state of that instant, one between two states
with the next, at most ``dt`` later).  Live, the model runs ``input_delay``
behind the clock, so a measurement waits (:meth:`ResidualTracker.measurement`
queues it) until the model reaches its stamp; in a replay it is usually
compared at once.  (``athena replay``'s older ``*_comparison.csv`` report
``predicted − measured`` with the prediction interpolated between output
samples; the residuals here are the twin's own, the same live and offline.)

Statistics.  Per signal, over the whole run: count, mean, RMS and max
|residual| (running sums: bounded memory), in ``/diagnostics``
(``athena_twin: residuals``) and in ``athena replay``'s ``summary.json``
(``residuals``).

Deviation alarm.  ``DEVIATION surface/hookload`` (``… surface/torque``) is
raised when |r| has been above its threshold at every measurement for at
least ``hold`` seconds (a spell: consecutive measurements above it, none more
than ``hold`` apart), and cleared when |r| has stayed below it for ``hold``.

Defaults (:class:`ResidualSettings`, the node's ``residual_threshold_hookload``,
``residual_threshold_torque``, ``residual_hold``).  The threshold is five
standard deviations of a typical rig measurement's noise, so that noise alone
never raises it (a 5σ excursion has a probability of 6·10⁻⁷ per reading, and
the alarm needs ``hold`` seconds of them in a row):

* hook load: σ ≈ 2 kN (≈ 450 lbf, 0.2 % of the 1 MN range of a deadline-anchor
  load cell) → **10 kN**;
* surface torque: σ ≈ 200 N·m (≈ 150 ft·lbf, 0.3 % of a 68 kN·m (50 kft·lbf)
  top drive's range, read from the motor current) → **1 kN·m**;
* hold **2 s**: tens of readings at any rig rate (10–50 Hz), longer than the
  acceleration transients of starting and stopping a trip, which a rigid-surface
  model reproduces only roughly.

A wireline unit's line-tension sensor reads a few kN with ~50 N of noise:
lower ``residual_threshold_hookload`` there (5σ ≈ 250 N).  The committed test
bags carry 50–150 N and 10 N·m of noise (scripts/make_test_bags.py).
"""

from __future__ import annotations

import math
from collections import deque
from collections.abc import Mapping
from dataclasses import dataclass
from typing import NamedTuple

from athena_ros.errors import InputError
from athena_ros.model.si import NS
from athena_ros.twin.diagnostics import DiagnosticEntry

OK, WARN = 0, 1

#: The compared signals: name → (measured topic, unit, threshold field of :class:`ResidualSettings`).
SIGNALS: Mapping[str, tuple[str, str]] = {
    "hookload": ("surface/hookload", "N"),
    "torque": ("surface/torque", "N*m"),
}
#: Alarm code prefix (a condition the tracker sets and clears, never expired by the core's hold).
ALARM_PREFIX = "DEVIATION "
#: Residuals kept for :meth:`ResidualTracker.pop` between two calls at most (the oldest are dropped).
MAX_PENDING = 4096

#: Defaults (module docstring): 5σ of a rig hook-load cell (σ ≈ 2 kN) and top-drive torque (σ ≈ 200 N·m).
DEFAULT_THRESHOLD_HOOKLOAD = 10.0e3
DEFAULT_THRESHOLD_TORQUE = 1.0e3
DEFAULT_HOLD = 2.0


@dataclass(frozen=True, kw_only=True)
class ResidualSettings:
    """Deviation alarm thresholds (N, N·m) and hold time (s); see the module docstring for the defaults."""

    threshold_hookload: float = DEFAULT_THRESHOLD_HOOKLOAD
    threshold_torque: float = DEFAULT_THRESHOLD_TORQUE
    hold: float = DEFAULT_HOLD

    def __post_init__(self) -> None:
        for name in ("threshold_hookload", "threshold_torque"):
            value = getattr(self, name)
            if not (math.isfinite(value) and value > 0):
                raise InputError(f"residual settings: {name} must be a positive number (got {value!r})")
        if not (math.isfinite(self.hold) and self.hold >= 0):
            raise InputError(f"residual settings: hold must be a number of seconds ≥ 0 (got {self.hold!r})")

    def threshold(self, signal: str) -> float:
        return self.threshold_hookload if signal == "hookload" else self.threshold_torque


class Residual(NamedTuple):
    """One residual: the measurement's stamp (ns), its signal, measured, predicted and r = measured − predicted."""

    stamp_ns: int
    signal: str
    measured: float
    predicted: float
    value: float

    @property
    def topic(self) -> str:
        """The output topic (``surface/hookload/residual``, ``surface/torque/residual``)."""
        return SIGNALS[self.signal][0] + "/residual"


@dataclass
class ResidualStats:
    """Running count, mean, RMS and max |r| of one signal's residuals."""

    count: int = 0
    total: float = 0.0
    total_sq: float = 0.0
    max_abs: float = 0.0

    def add(self, r: float) -> None:
        self.count += 1
        self.total += r
        self.total_sq += r * r
        self.max_abs = max(self.max_abs, abs(r))

    @property
    def mean(self) -> float:
        return self.total / self.count if self.count else math.nan

    @property
    def rms(self) -> float:
        return math.sqrt(self.total_sq / self.count) if self.count else math.nan

    def as_dict(self) -> dict[str, float | int | None]:
        """count, mean, rms, max_abs (mean and rms None before the first residual: JSON has no NaN)."""
        empty = self.count == 0
        return {"count": self.count, "mean": None if empty else self.mean, "rms": None if empty else self.rms,
                "max_abs": self.max_abs}


class AlarmChange(NamedTuple):
    """A deviation alarm to raise (``active``) or clear, at ``stamp_ns``."""

    code: str
    active: bool
    text: str
    stamp_ns: int


@dataclass
class _Deviation:
    """The alarm state of one signal."""

    active: bool = False
    over_since: int | None = None  # stamp of the first reading of the current spell above the threshold
    under_since: int | None = None  # stamp of the first reading below it, while active
    last_ns: int | None = None


class ResidualTracker:
    """Residuals of the measured signals against the model (module docstring).

    >>> tracker = ResidualTracker(ResidualSettings())
    >>> tracker.measurement("hookload", 512e3, stamp_ns)      # queued until the model reaches stamp_ns
    >>> tracker.state(model_stamp_ns, hookload=..., torque=...)  # after each model step (cheap when idle)
    >>> tracker.pop(); tracker.pop_alarms()
    """

    def __init__(self, settings: ResidualSettings | None = None) -> None:
        self.settings = settings or ResidualSettings()
        self.stats = {signal: ResidualStats() for signal in SIGNALS}
        self._waiting: deque[tuple[int, str, float]] = deque()
        #: The stamp of the oldest waiting measurement (a large number when none): the core's per-step test.
        self.next_due_ns = math.inf
        self._out: deque[Residual] = deque()
        self._changes: list[AlarmChange] = []
        self._deviation = {signal: _Deviation() for signal in SIGNALS}
        self.dropped = 0
        self.last: dict[str, Residual] = {}

    def measurement(self, signal: str, measured: float, stamp_ns: int) -> None:
        """A measured value of ``signal`` (``hookload`` or ``torque``) stamped ``stamp_ns``: compared with
        the first model state at or after the stamp (:meth:`state`)."""
        self._waiting.append((int(stamp_ns), signal, float(measured)))
        if stamp_ns < self.next_due_ns:
            self.next_due_ns = int(stamp_ns)

    def state(self, model_stamp_ns: int, *, hookload: float, torque: float) -> None:
        """The model state at ``model_stamp_ns``: every waiting measurement stamped at or before it is compared."""
        if model_stamp_ns < self.next_due_ns:
            return
        keep: deque[tuple[int, str, float]] = deque()
        due = math.inf
        for stamp, signal, measured in self._waiting:
            if stamp > model_stamp_ns:
                keep.append((stamp, signal, measured))
                due = min(due, stamp)
                continue
            predicted = hookload if signal == "hookload" else torque
            self._add(Residual(stamp, signal, measured, predicted, measured - predicted))
        self._waiting = keep
        self.next_due_ns = due

    def _add(self, r: Residual) -> None:
        self.stats[r.signal].add(r.value)
        self.last[r.signal] = r
        if len(self._out) >= MAX_PENDING:
            self._out.popleft()
            self.dropped += 1
        self._out.append(r)
        self._check(r)

    def _check(self, r: Residual) -> None:
        """The deviation alarm of ``r``'s signal (module docstring)."""
        d = self._deviation[r.signal]
        threshold = self.settings.threshold(r.signal)
        hold = round(self.settings.hold * NS)
        if d.last_ns is not None and r.stamp_ns - d.last_ns > hold:  # a gap in the readings breaks a spell
            d.over_since = d.under_since = None
        d.last_ns = r.stamp_ns
        topic, unit = SIGNALS[r.signal]
        code = ALARM_PREFIX + topic
        if abs(r.value) > threshold:
            d.under_since = None
            if d.over_since is None:
                d.over_since = r.stamp_ns
            if not d.active and r.stamp_ns - d.over_since >= hold:
                d.active = True
                self._changes.append(AlarmChange(code, True, (
                    f"measured − predicted {r.signal} {r.value:+.4g} {unit} (measured {r.measured:.6g}, predicted "
                    f"{r.predicted:.6g}) beyond ±{threshold:g} {unit} for {(r.stamp_ns - d.over_since) / NS:.2f} s "
                    f"(residual_threshold_{r.signal}, residual_hold {self.settings.hold:g} s): the well disagrees "
                    "with the model (friction, weight, a sensor?)"), r.stamp_ns))
            return
        d.over_since = None
        if not d.active:
            return
        if d.under_since is None:
            d.under_since = r.stamp_ns
        if r.stamp_ns - d.under_since >= hold:
            d.active = False
            d.under_since = None
            self._changes.append(AlarmChange(code, False, "", r.stamp_ns))

    def pop(self) -> list[Residual]:
        """Residuals computed since the last call (stamp order per signal)."""
        out = list(self._out)
        self._out.clear()
        return out

    def pop_alarms(self) -> list[AlarmChange]:
        out = self._changes
        self._changes = []
        return out

    @property
    def active(self) -> dict[str, bool]:
        return {signal: d.active for signal, d in self._deviation.items()}

    def summary(self) -> dict[str, object]:
        """The statistics (SI) and settings, as ``athena replay``'s ``summary.json`` ``residuals`` block."""
        return {
            "definition": "measured - predicted, the prediction at the measurement's time (model state at or after it)",
            "threshold_hookload_N": self.settings.threshold_hookload,
            "threshold_torque_Nm": self.settings.threshold_torque,
            "hold_s": self.settings.hold,
            "hookload_N": self.stats["hookload"].as_dict(),
            "torque_Nm": self.stats["torque"].as_dict(),
        }

    def diagnostic(self) -> DiagnosticEntry:
        """``athena_twin: residuals``: WARN while a deviation alarm is active."""
        values: dict[str, str] = {}
        notes = []
        for signal, (topic, unit) in SIGNALS.items():
            s = self.stats[signal]
            suffix = "N" if unit == "N" else "Nm"
            values[f"{signal}_count"] = str(s.count)
            values[f"{signal}_mean_{suffix}"] = f"{s.mean:.6g}" if s.count else "none"
            values[f"{signal}_rms_{suffix}"] = f"{s.rms:.6g}" if s.count else "none"
            values[f"{signal}_max_abs_{suffix}"] = f"{s.max_abs:.6g}"
            values[f"{signal}_threshold_{suffix}"] = f"{self.settings.threshold(signal):g}"
            last = self.last.get(signal)
            values[f"{signal}_last_{suffix}"] = "none" if last is None else f"{last.value:.6g}"
            if self._deviation[signal].active:
                notes.append(f"{topic} deviates from the model")
        values["hold_s"] = f"{self.settings.hold:g}"
        counted = any(s.count for s in self.stats.values())
        message = "; ".join(notes) if notes else ("within thresholds" if counted else "no measurements yet")
        return DiagnosticEntry(WARN if notes else OK, "athena_twin: residuals", message, values)


def summary_lines(summary: Mapping[str, object]) -> list[str]:
    """One printed line per signal with residuals, from :meth:`ResidualTracker.summary` (SI)."""
    lines = []
    for signal, key, unit in (("hook load", "hookload_N", "N"), ("surface torque", "torque_Nm", "N·m")):
        stats = summary.get(key)
        if isinstance(stats, Mapping) and stats.get("count"):
            lines.append(f"residual {signal} (measured − predicted): {stats['count']} readings, mean "
                         f"{stats['mean']:+.4g} {unit}, RMS {stats['rms']:.4g} {unit}, max |r| {stats['max_abs']:.4g} {unit}")
    return lines
