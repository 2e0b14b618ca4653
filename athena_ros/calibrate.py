"""``athena calibrate``: fit friction (and damping) factors to a bag's measured hook load and torque.

    athena calibrate BAG --scenario S.yaml --fit friction.dynamic[,friction.static|friction.static_factor,...]
                     [--window T0:T1] [--sensor offset|linear|none] --out DIR

The problem.  θ = the named scenario parameters (:data:`PARAMETERS`).  One
*evaluation* replays the bag's inputs on the fast engine exactly as ``athena
replay`` does (:func:`athena_ros.replay.replay_bag` on the messages read once,
so the twin core, its input rules and its residuals are the ones the live node
uses) with the scenario's values replaced by θ, and returns the residuals
``r = measured − predicted`` of every ``surface/hookload`` and
``surface/torque`` reading in the window (:mod:`athena_ros.twin.residuals`:
the model state at the reading's time).  :func:`scipy.optimize.least_squares`
(trust-region reflective, box bounds) minimises

    Σ_i (r_i − c_i)² / σ²_signal(i)

* σ_signal, the noise of each signal (``--noise-hookload``, ``--noise-torque``;
  by default estimated from the measurement itself: 1.4826·MAD(Δ²m)/√6, the
  robust standard deviation of its second differences, which a smooth signal
  does not feed): scaled so, hook load (kN) and torque (kN·m) both count, each by
  what its readings can tell.
* c, the sensor's own error, fitted in closed form at every evaluation
  (variable projection, so it is not a parameter of the search): ``--sensor
  offset`` (default) a constant offset of each signal (a load cell's tare, a
  torque zero that drifts); ``linear`` also the hook load's gain (c = (a−1)·p +
  b: the reeving and calibration of a deadline-anchor cell), with the torque's
  gain trusted (friction torque is proportional to μ, so a free torque gain
  would leave μ undetermined: the torque then fixes μ and the hook load its
  gain); ``none`` compares the readings as they are.  An uncorrected gain error
  g biases μ by about (g − 1) on the hook load's share of the fit.

Bounds from the scenario schema (:mod:`athena_ros.limits`): friction factors in
[0, 1.5] (``MAX_FRICTION``), μ_d at most the fixed μ_s where the scenario gives
``static`` (and 1.5 / factor where it gives ``static_factor``), a static factor in
[1, 1.5/μ_d], damping in [0, ``MAX_VISCOUS_DAMPING``] / [0,
``MAX_STIFFNESS_DAMPING``].  Fitting ``friction.dynamic`` alone keeps the
scenario's ``static_factor`` (μ_s follows μ_d) or its ``static`` (fixed); fitting
both ``friction.dynamic`` and ``friction.static``, an evaluation with μ_s < μ_d
takes μ_s = μ_d.  ``friction.dynamic`` is the factor where no
``friction.intervals`` entry applies (the intervals keep theirs).

μ_s.  The static factor shapes only the breakaway peaks and the tension held
after a stop, and the objective is piecewise in it (each node sticks or slips):
a gradient fit of ``friction.static`` / ``friction.static_factor`` can stop in a
local minimum, with a σ that does not cover the truth.  Compare the signals'
``rms_after`` with their noise (``calibration.json``): an RMS well above the noise
says so.  μ_d (and damping) are smooth and recovered to their σ (test_calibrate.py).

Jacobian and uncertainty.  Forward differences, step ``h_j = diff_step ·
max(|θ_j|, floor_j)`` (1 % by default: the model has stick/slip thresholds, so
a much smaller step sees their switching, not the slope), away from a bound.
The p columns are p independent replays, computed by ``mapper`` (default the
built-in serial :func:`map`; ``athena calibrate --scheduler`` hands them to a Dask
cluster).  The 1-σ of each fitted value is from the Jacobian J of the scaled
residual at the solution and the residual variance s² = Σr̃²/(n − p − k) (n
readings, k sensor terms): σ² = s²·diag((JᵀJ)⁻¹).  It is the statistical
uncertainty under the model; a model error the fit cannot absorb shows up as a
larger s², not as a bias estimate.

Outputs in ``DIR`` (:func:`athena_ros.outdir.output_folder`: staged, moved into
place when complete): ``calibration.json`` (SI: ``fitted`` {name: {value,
sigma, initial, bounds}}, ``rms_before`` / ``rms_after`` — the RMS of the
noise-scaled residual, in units of σ — and per signal in N / N·m
(``signals``), the sensor terms, the noise levels, evaluations, the window),
``calibration.png`` (measured and predicted hook load and torque before and
after), and ``calibrated.yaml``: the scenario file with the fitted values written
in place (comments, layout and units kept; a value in a unit stays in that unit),
which :func:`~athena_ros.scenario.load_scenario` loads back.
"""

from __future__ import annotations

import argparse
import dataclasses
import json
import math
import re
import sys
from collections.abc import Callable, Iterable, Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from athena_ros import bag as bags
from athena_ros import limits
from athena_ros.errors import AthenaError, InputError
from athena_ros.model.config import DampingSpec, Scenario
from athena_ros.run import NS

#: Mapper of the Jacobian's columns: ``mapper(function, points)`` → the function's value at each point, in order.
Mapper = Callable[[Callable[[np.ndarray], np.ndarray], Iterable[np.ndarray]], Iterable[np.ndarray]]

#: Relative finite-difference step of the Jacobian (module docstring).
DEFAULT_DIFF_STEP = 1e-2
#: Most evaluations of the fit (each a replay of the bag).
DEFAULT_MAX_EVALUATIONS = 60
#: 1.4826 · MAD is the standard deviation of normal noise; Δ²m of white noise has variance 6σ².
MAD_TO_SIGMA = 1.4826
SECOND_DIFFERENCE_VARIANCE = 6.0
SENSORS = ("offset", "linear", "none")
SIGNALS = ("hookload", "torque")
_UNITS = {"hookload": "N", "torque": "N*m"}
_SUFFIX = {"hookload": "N", "torque": "Nm"}


# --------------------------------------------------------------------------- parameters


@dataclass(frozen=True)
class Parameter:
    """A fittable scenario value: its YAML key path, the range the schema allows, a step floor and its dimension."""

    name: str
    path: tuple[str, str]
    low: float
    high: float
    floor: float
    dimension: str | None = None  # units.Dimension name of a quantity; None: a plain number


PARAMETERS: Mapping[str, Parameter] = {
    p.name: p
    for p in (
        Parameter("friction.dynamic", ("friction", "dynamic"), 0.0, limits.MAX_FRICTION, 0.01),
        Parameter("friction.static", ("friction", "static"), 0.0, limits.MAX_FRICTION, 0.01),
        Parameter("friction.static_factor", ("friction", "static_factor"), 1.0, limits.MAX_FRICTION / 0.01, 0.1),
        Parameter("friction.sticking_velocity", ("friction", "sticking_velocity"), 1e-9, limits.MAX_SURFACE_SPEED,
                  1e-5, "VELOCITY"),
        Parameter("damping.viscous", ("damping", "viscous"), 0.0, limits.MAX_VISCOUS_DAMPING, 0.1, "DAMPING"),
        Parameter("damping.stiffness_proportional", ("damping", "stiffness_proportional"), 0.0,
                  limits.MAX_STIFFNESS_DAMPING, 1e-5, "TIME"),
    )
}


class StaticMode:
    """How the scenario file states μ_s: ``static`` (fixed), ``static_factor`` (follows μ_d) or not at all."""

    FIXED, FACTOR, NONE = "static", "static_factor", "none"


def static_mode(document: Any) -> str:
    friction = document.get("friction") if isinstance(document, dict) else None
    if isinstance(friction, dict):
        if "static_factor" in friction:
            return StaticMode.FACTOR
        if "static" in friction:
            return StaticMode.FIXED
    return StaticMode.NONE


def current_values(scenario: Scenario, names: Sequence[str]) -> np.ndarray:
    """θ of ``scenario`` (SI)."""
    friction, damping = scenario.friction, scenario.damping
    out = []
    for name in names:
        if name.startswith("friction.") and friction is None:
            raise InputError(f"--fit {name}: the scenario has no friction block to calibrate")
        if name == "friction.dynamic":
            out.append(friction.dynamic)  # type: ignore[union-attr]
        elif name == "friction.static":
            if friction.static is None:  # type: ignore[union-attr]
                raise InputError("--fit friction.static: the scenario has no static friction (no stick-slip); "
                                 "give friction.static or friction.static_factor in it first")
            out.append(friction.static)  # type: ignore[union-attr]
        elif name == "friction.static_factor":
            if friction.static is None or friction.dynamic <= 0:  # type: ignore[union-attr]
                raise InputError("--fit friction.static_factor: the scenario has no static friction (or μ_d = 0)")
            out.append(friction.static / friction.dynamic)  # type: ignore[union-attr,operator]
        elif name == "friction.sticking_velocity":
            out.append(friction.sticking_velocity)  # type: ignore[union-attr]
        elif name == "damping.viscous":
            out.append(damping.viscous)
        elif name == "damping.stiffness_proportional":
            out.append(damping.stiffness_proportional)
    return np.array(out, dtype=float)


def bounds(scenario: Scenario, names: Sequence[str], mode: str) -> tuple[np.ndarray, np.ndarray]:
    """(low, high) of θ (module docstring)."""
    low = np.array([PARAMETERS[n].low for n in names], dtype=float)
    high = np.array([PARAMETERS[n].high for n in names], dtype=float)
    friction = scenario.friction
    if "friction.dynamic" in names and friction is not None and friction.static is not None:
        i = list(names).index("friction.dynamic")
        if mode == StaticMode.FIXED and "friction.static" not in names and "friction.static_factor" not in names:
            high[i] = min(high[i], friction.static)
        elif mode == StaticMode.FACTOR and "friction.static_factor" not in names and friction.dynamic > 0:
            high[i] = min(high[i], limits.MAX_FRICTION / (friction.static / friction.dynamic))
    if "friction.static" in names and "friction.dynamic" not in names and friction is not None:
        low[list(names).index("friction.static")] = friction.dynamic  # μ_s ≥ μ_d
    if "friction.static_factor" in names and friction is not None and friction.dynamic > 0:
        i = list(names).index("friction.static_factor")
        high[i] = min(high[i], limits.MAX_FRICTION / friction.dynamic)
    return low, high


def with_values(scenario: Scenario, names: Sequence[str], theta: Sequence[float] | np.ndarray, mode: str) -> Scenario:
    """``scenario`` with θ (module docstring: how μ_s follows)."""
    values = dict(zip(names, (float(v) for v in theta), strict=True))
    friction, damping = scenario.friction, scenario.damping
    if friction is not None and any(n.startswith("friction.") for n in names):
        dynamic = values.get("friction.dynamic", friction.dynamic)
        static = friction.static
        if static is not None:
            if "friction.static" in values:
                static = max(values["friction.static"], dynamic)
            elif "friction.static_factor" in values:
                static = min(values["friction.static_factor"] * dynamic, limits.MAX_FRICTION)
            elif mode == StaticMode.FACTOR and friction.dynamic > 0:
                static = min(static / friction.dynamic * dynamic, limits.MAX_FRICTION)
            else:
                static = max(static, dynamic)
        friction = dataclasses.replace(
            friction, dynamic=dynamic, static=static,
            sticking_velocity=values.get("friction.sticking_velocity", friction.sticking_velocity))
    if any(n.startswith("damping.") for n in names):
        damping = DampingSpec(viscous=values.get("damping.viscous", damping.viscous),
                              stiffness_proportional=values.get("damping.stiffness_proportional",
                                                                damping.stiffness_proportional))
    return dataclasses.replace(scenario, friction=friction, damping=damping)


def parse_fit(text: str) -> tuple[str, ...]:
    names = tuple(n.strip() for n in text.split(",") if n.strip())
    if not names:
        raise InputError("--fit: name at least one parameter, e.g. --fit friction.dynamic")
    for n in names:
        if n not in PARAMETERS:
            import difflib

            close = difflib.get_close_matches(n, list(PARAMETERS), n=1)
            hint = f" (did you mean {close[0]!r}?)" if close else ""
            raise InputError(f"--fit: unknown parameter {n!r}{hint}; fittable: {', '.join(PARAMETERS)}")
    if len(set(names)) != len(names):
        raise InputError(f"--fit: a parameter is named twice in {text!r}")
    if "friction.static" in names and "friction.static_factor" in names:
        raise InputError("--fit: give friction.static or friction.static_factor, not both")
    return names


def parse_start(text: str | None, names: Sequence[str]) -> dict[str, float]:
    """``--start NAME=VALUE[,NAME=VALUE]``: starting values (SI) of fitted parameters instead of the scenario's."""
    if not text:
        return {}
    out: dict[str, float] = {}
    for item in text.split(","):
        name, sep, value = item.partition("=")
        name = name.strip()
        if not sep or name not in names:
            raise InputError(f"--start {text!r}: expected NAME=VALUE for parameters named in --fit ({', '.join(names)})")
        try:
            number = float(value)
        except ValueError:
            raise InputError(f"--start {item!r}: {value!r} is not a number (SI)") from None
        param = PARAMETERS[name]
        if not (math.isfinite(number) and param.low <= number <= param.high):
            raise InputError(f"--start {item!r}: {name} must be in [{param.low:g}, {param.high:g}]")
        out[name] = number
    return out


def parse_window(text: str | None) -> tuple[float, float] | None:
    if text is None:
        return None
    parts = text.split(":")
    try:
        if len(parts) != 2:
            raise ValueError
        start = float(parts[0]) if parts[0].strip() else 0.0
        end = float(parts[1]) if parts[1].strip() else math.inf
    except ValueError:
        raise InputError(f"--window {text!r}: expected T0:T1 in seconds since the bag's start, e.g. 10:60") from None
    if not (math.isfinite(start) and start >= 0 and end > start and not math.isnan(end)):
        raise InputError(f"--window {text!r}: need 0 <= T0 < T1 (seconds since the bag's start)")
    return start, end


# --------------------------------------------------------------------------- the problem


def noise_level(measured: np.ndarray) -> float:
    """Robust noise σ of a sampled signal: 1.4826·MAD(Δ²m)/√6 (module docstring)."""
    if measured.size < 5:
        return math.nan
    second = np.diff(measured, 2)
    mad = float(np.median(np.abs(second - np.median(second))))
    return MAD_TO_SIGMA * mad / math.sqrt(SECOND_DIFFERENCE_VARIANCE)


@dataclass(frozen=True)
class Readings:
    """The measured readings in the window, per signal: stamps (ns) and values (SI)."""

    stamps: Mapping[str, np.ndarray]
    values: Mapping[str, np.ndarray]

    @property
    def count(self) -> int:
        return sum(v.size for v in self.values.values())


def sensor_terms(signal: str, measured: np.ndarray, predicted: np.ndarray, sensor: str) -> tuple[float, float]:
    """(gain, offset) of the sensor model of ``signal`` fitted in closed form (module docstring)."""
    if sensor == "none" or measured.size == 0:
        return 1.0, 0.0
    if sensor == "linear" and signal == "hookload" and measured.size > 2 and float(np.var(predicted)) > 0:
        gain, offset = np.polyfit(predicted, measured, 1)
        return float(gain), float(offset)
    return 1.0, float(np.mean(measured - predicted))


def sensor_count(readings: Readings, sensor: str) -> int:
    """How many sensor terms the fit takes (degrees of freedom)."""
    if sensor == "none":
        return 0
    return sum((2 if sensor == "linear" and s == "hookload" else 1) for s, v in readings.values.items() if v.size)


@dataclass(frozen=True)
class Problem:
    """One calibration: the bag's messages, the scenario, what is fitted and how residuals are weighed.

    Calling it with θ replays the bag and returns the scaled residual vector (picklable, for a cluster).
    """

    scenario: Scenario
    names: tuple[str, ...]
    messages: tuple[bags.BagMessage, ...]
    bag_path: str
    mode: str
    dt: float
    window_ns: tuple[int, int]
    readings: Readings
    noise: Mapping[str, float]
    sensor: str

    def predictions(self, theta: Sequence[float] | np.ndarray) -> dict[str, np.ndarray]:
        """Predicted value at each reading of the window (SI), per signal, for θ."""
        from athena_ros.replay import replay_bag
        from athena_ros.twin.core import TwinSettings

        scenario = with_values(self.scenario, self.names, theta, self.mode)
        # samples are not needed (the residuals are per reading): one a second keeps the replay lean
        settings = TwinSettings(dt=self.dt, publish_interval=max(1.0, self.dt))
        result = replay_bag(self.bag_path, scenario, settings, messages=self.messages, plot_buckets=2)
        lo, hi = self.window_ns
        found: dict[str, dict[int, float]] = {s: {} for s in SIGNALS}
        for r in result.residual_series:
            if lo <= r.stamp_ns <= hi:
                found[r.signal][r.stamp_ns] = r.predicted
        out = {}
        for signal in SIGNALS:
            stamps = self.readings.stamps[signal]
            out[signal] = np.array([found[signal].get(int(t), math.nan) for t in stamps.tolist()], dtype=float)
        return out

    def scaled(self, predicted: Mapping[str, np.ndarray]) -> np.ndarray:
        """The residual vector (measured − predicted − sensor terms) / σ, hook load readings then torque."""
        parts = []
        for signal in SIGNALS:
            m, p = self.readings.values[signal], predicted[signal]
            if m.size == 0:
                continue
            gain, offset = sensor_terms(signal, m, p, self.sensor)
            parts.append((m - gain * p - offset) / self.noise[signal])
        vector = np.concatenate(parts) if parts else np.zeros(0)
        if not np.all(np.isfinite(vector)):
            bad = int(np.count_nonzero(~np.isfinite(vector)))
            raise AthenaError(f"calibration: {bad} readings of {self.bag_path} got no prediction (the model "
                              "diverged, or skipped a gap in the bag)")
        return vector

    def __call__(self, theta: np.ndarray) -> np.ndarray:
        return self.scaled(self.predictions(theta))


def read_problem(bag_path: str | Path, scenario: Scenario, names: Sequence[str], *, mode: str,
                 window: tuple[float, float] | None, sensor: str = "offset",
                 noise: Mapping[str, float | None] | None = None, dt: float | None = None) -> Problem:
    """Read the bag once and set the problem up (InputError / BagError for what cannot be fitted)."""
    path = Path(bag_path)
    if sensor not in SENSORS:
        raise InputError(f"--sensor {sensor!r}: one of {', '.join(SENSORS)}")
    messages = bags.read_bag(path, allow_truncated=True, decode=False)  # bytes: a Problem pickles (a cluster)
    if not messages:
        raise InputError(f"bag {path}: no readable messages")
    t0 = messages[0].timestamp_ns
    start, end = window if window is not None else (0.0, math.inf)
    lo = t0 + round(start * NS)
    hi = t0 + round(end * NS) if math.isfinite(end) else 2**62
    kept = tuple(m for m in messages if m.timestamp_ns <= hi)
    # the readings the twin compares: replay once at the scenario's values (the same rules decide what is taken)
    from athena_ros.replay import replay_bag
    from athena_ros.twin.core import TwinSettings

    step = dt or scenario.solver.dt
    result = replay_bag(path, scenario, TwinSettings(dt=step, publish_interval=max(1.0, step)), messages=kept,
                        plot_buckets=2)
    stamps: dict[str, list[int]] = {s: [] for s in SIGNALS}
    values: dict[str, list[float]] = {s: [] for s in SIGNALS}
    for r in result.residual_series:
        if lo <= r.stamp_ns <= hi:
            stamps[r.signal].append(r.stamp_ns)
            values[r.signal].append(r.measured)
    readings = Readings({s: np.array(v, dtype=np.int64) for s, v in stamps.items()},
                        {s: np.array(v, dtype=float) for s, v in values.items()})
    if readings.count == 0:
        where = "" if window is None else f" in --window {start:g}:{end:g} s"
        raise InputError(f"bag {path}: no surface/hookload or surface/torque readings{where}: nothing to fit to")
    given = dict(noise or {})
    levels: dict[str, float] = {}
    for signal in SIGNALS:
        v = readings.values[signal]
        if v.size == 0:
            levels[signal] = 1.0
            continue
        level = given.get(signal)
        if level is None:
            level = noise_level(v)
            if not (math.isfinite(level) and level > 0):
                raise InputError(f"bag {path}: cannot estimate the {signal} noise from {v.size} readings; "
                                 f"give --noise-{signal}")
        levels[signal] = float(level)
    n_params = len(names)
    if readings.count <= n_params + sensor_count(readings, sensor):
        raise InputError(f"bag {path}: {readings.count} readings cannot fit {n_params} parameters and the sensor terms")
    return Problem(scenario=scenario, names=tuple(names), messages=kept, bag_path=str(path), mode=mode, dt=step,
                   window_ns=(lo, hi), readings=readings, noise=levels, sensor=sensor)


# --------------------------------------------------------------------------- the fit


@dataclass
class Fit:
    """The outcome of :func:`calibrate` (SI)."""

    names: tuple[str, ...]
    initial: np.ndarray
    value: np.ndarray
    sigma: np.ndarray
    low: np.ndarray
    high: np.ndarray
    rms_before: float
    rms_after: float
    signals_before: dict[str, float]
    signals_after: dict[str, float]
    sensor_before: dict[str, tuple[float, float]]
    sensor_after: dict[str, tuple[float, float]]
    residual_variance: float
    evaluations: int
    status: str
    predicted_before: dict[str, np.ndarray]
    predicted_after: dict[str, np.ndarray]
    #: s²·(JᵀJ)⁻¹ of the fitted values (SI), in the order of ``names``.
    covariance: np.ndarray = dataclasses.field(default_factory=lambda: np.zeros((0, 0)))

    def as_dict(self, problem: Problem) -> dict[str, Any]:
        t0 = problem.messages[0].timestamp_ns
        lo, hi = problem.window_ns
        return {
            "fitted": {
                name: {"value": float(v), "sigma": _finite(s), "initial": float(i), "bounds": [float(a), float(b)]}
                for name, v, s, i, a, b in zip(self.names, self.value, self.sigma, self.initial, self.low, self.high,
                                                strict=True)
            },
            "covariance": [[_finite(c) for c in row] for row in np.asarray(self.covariance).tolist()],
            "rms_before": self.rms_before,
            "rms_after": self.rms_after,
            "rms_unit": "noise sigma (residuals scaled by each signal's noise level, after the sensor terms)",
            "signals": {
                f"{s}_{_SUFFIX[s]}": {
                    "readings": int(problem.readings.values[s].size),
                    "noise": problem.noise[s],
                    "rms_before": self.signals_before.get(s),
                    "rms_after": self.signals_after.get(s),
                    "sensor_gain_before": self.sensor_before[s][0],
                    "sensor_offset_before": self.sensor_before[s][1],
                    "sensor_gain_after": self.sensor_after[s][0],
                    "sensor_offset_after": self.sensor_after[s][1],
                }
                for s in SIGNALS if problem.readings.values[s].size
            },
            "sensor": problem.sensor,
            "residual_variance": self.residual_variance,
            "evaluations": self.evaluations,
            "status": self.status,
            "window_s": [(lo - t0) / NS, None if hi >= 2**62 else (hi - t0) / NS],
            "bag": problem.bag_path,
            "scenario": problem.scenario.name,
            "sigma_from": "s^2 * diag((J^T J)^-1), J the Jacobian of the noise-scaled residual at the solution",
        }


def _finite(x: float) -> float | None:
    """``x`` for JSON: None where it is not finite (a singular JᵀJ leaves σ undetermined)."""
    return float(x) if math.isfinite(x) else None


def jacobian(problem: Callable[[np.ndarray], np.ndarray], theta: np.ndarray, f0: np.ndarray, steps: np.ndarray,
             mapper: Mapper = map) -> np.ndarray:
    """Forward-difference Jacobian, one replay per column, the columns computed by ``mapper``."""
    points = []
    for j, h in enumerate(steps):
        point = theta.copy()
        point[j] += h
        points.append(point)
    columns = list(mapper(problem, points))
    return np.column_stack([(np.asarray(fj, dtype=float) - f0) / h for fj, h in zip(columns, steps, strict=True)])


def _steps(theta: np.ndarray, names: Sequence[str], low: np.ndarray, high: np.ndarray, diff_step: float) -> np.ndarray:
    floors = np.array([PARAMETERS[n].floor for n in names], dtype=float)
    h = diff_step * np.maximum(np.abs(theta), floors)
    return np.where(theta + h > high, -h, h)  # step away from an upper bound


def _rms(signal_values: Mapping[str, np.ndarray], predicted: Mapping[str, np.ndarray]) -> dict[str, float]:
    return {s: float(np.sqrt(np.mean((signal_values[s] - predicted[s]) ** 2)))
            for s in SIGNALS if signal_values[s].size}


def calibrate(problem: Problem, *, mapper: Mapper = map, diff_step: float = DEFAULT_DIFF_STEP,
              max_evaluations: int = DEFAULT_MAX_EVALUATIONS) -> Fit:
    """Fit ``problem`` (module docstring); ``mapper`` computes the Jacobian's columns (default serial)."""
    from scipy.optimize import least_squares

    if "friction.dynamic" in problem.names and "friction.static" in problem.names:
        return _static_via_factor(problem, mapper=mapper, diff_step=diff_step, max_evaluations=max_evaluations)
    names = problem.names
    theta0 = current_values(problem.scenario, names)
    low, high = bounds(problem.scenario, names, problem.mode)
    theta0 = np.clip(theta0, low, high)
    cache: dict[bytes, np.ndarray] = {}
    predicted: dict[bytes, dict[str, np.ndarray]] = {}
    evaluations = 0

    def fun(theta: np.ndarray) -> np.ndarray:
        nonlocal evaluations
        key = np.asarray(theta, dtype=float).tobytes()
        if key not in cache:
            evaluations += 1
            p = problem.predictions(theta)
            predicted[key] = p
            cache[key] = problem.scaled(p)
        return cache[key]

    def jac(theta: np.ndarray) -> np.ndarray:
        nonlocal evaluations
        f0 = fun(theta)
        steps = _steps(np.asarray(theta, dtype=float), names, low, high, diff_step)
        evaluations += len(steps)
        return jacobian(problem, np.asarray(theta, dtype=float), f0, steps, mapper)

    f_before = fun(theta0)
    pred_before = predicted[theta0.tobytes()]
    result = least_squares(fun, theta0, jac=jac, bounds=(low, high), x_scale="jac", method="trf",
                           xtol=1e-8, ftol=1e-10, gtol=1e-10, max_nfev=max_evaluations)
    theta = np.asarray(result.x, dtype=float)
    f_after = fun(theta)
    pred_after = predicted[theta.tobytes()]
    J = jac(theta)
    n, p = f_after.size, len(names)
    dof = max(1, n - p - sensor_count(problem.readings, problem.sensor))
    s2 = float(f_after @ f_after) / dof
    try:
        covariance = s2 * np.linalg.inv(J.T @ J)
        sigma = np.sqrt(np.clip(np.diag(covariance), 0.0, None))
    except np.linalg.LinAlgError:
        covariance = np.full((p, p), math.inf)
        sigma = np.full(p, math.inf)

    def terms(pred: Mapping[str, np.ndarray]) -> dict[str, tuple[float, float]]:
        return {s: sensor_terms(s, problem.readings.values[s], pred[s], problem.sensor) for s in SIGNALS}

    def corrected(pred: Mapping[str, np.ndarray]) -> dict[str, np.ndarray]:
        t = terms(pred)
        return {s: t[s][0] * pred[s] + t[s][1] for s in SIGNALS}

    return Fit(
        names=names, initial=theta0, value=theta, sigma=sigma, low=low, high=high,
        rms_before=float(np.sqrt(np.mean(f_before**2))), rms_after=float(np.sqrt(np.mean(f_after**2))),
        signals_before=_rms(problem.readings.values, corrected(pred_before)),
        signals_after=_rms(problem.readings.values, corrected(pred_after)),
        sensor_before=terms(pred_before), sensor_after=terms(pred_after),
        residual_variance=s2, evaluations=evaluations, status=str(result.message),
        predicted_before=pred_before, predicted_after=pred_after, covariance=covariance,
    )


def _static_via_factor(problem: Problem, *, mapper: Mapper, diff_step: float, max_evaluations: int) -> Fit:
    """μ_d and μ_s together: fitted as μ_d and the factor f = μ_s/μ_d ∈ [1, 1.5/μ_d] (so μ_s ≥ μ_d holds
    inside the box, without a flat region where μ_s would be clamped), reported as μ_s = f·μ_d with the
    covariance carried over: Σ_user = T Σ Tᵀ, T the Jacobian of (μ_d, f) → (μ_d, f·μ_d)."""
    names = problem.names
    inner = dataclasses.replace(problem, names=tuple("friction.static_factor" if n == "friction.static" else n
                                                     for n in names))
    fit = calibrate(inner, mapper=mapper, diff_step=diff_step, max_evaluations=max_evaluations)
    d, k = names.index("friction.dynamic"), names.index("friction.static")
    transform = np.eye(len(names))
    transform[k, d], transform[k, k] = fit.value[k], fit.value[d]
    value, initial = fit.value.copy(), fit.initial.copy()
    value[k] = fit.value[k] * fit.value[d]
    initial[k] = fit.initial[k] * fit.initial[d]
    covariance = transform @ fit.covariance @ transform.T
    low, high = fit.low.copy(), fit.high.copy()
    low[k], high[k] = PARAMETERS["friction.static"].low, PARAMETERS["friction.static"].high
    return dataclasses.replace(fit, names=names, value=value, initial=initial, low=low, high=high,
                               covariance=covariance, sigma=np.sqrt(np.clip(np.diag(covariance), 0.0, None)))


# --------------------------------------------------------------------------- outputs


def calibrated_yaml(source: str, problem: Problem, fit: Fit) -> str:
    """The scenario file ``source`` with the fitted values written in place (module docstring)."""
    import yaml

    document = yaml.safe_load(source)
    values = dict(zip(fit.names, fit.value.tolist(), strict=True))
    edits: list[tuple[int, int, str]] = []
    missing: list[tuple[tuple[str, str], str]] = []
    root = yaml.compose(source)
    for name, value in values.items():
        param = PARAMETERS[name]
        path = param.path
        if name == "friction.static_factor" and static_mode(document) == StaticMode.FIXED:
            path, value = ("friction", "static"), value * values.get("friction.dynamic", problem.scenario.friction.dynamic)  # type: ignore[union-attr]
        elif name == "friction.static" and static_mode(document) == StaticMode.FACTOR:
            path, value = ("friction", "static_factor"), value / values.get("friction.dynamic", problem.scenario.friction.dynamic)  # type: ignore[union-attr]
        node = _find(root, path)
        if node is None:
            missing.append((path, _written(value, None, param.dimension)))
            continue
        edits.append((node.start_mark.index, node.end_mark.index, _written(value, node.value, param.dimension)))
    text = source
    for start, end, new in sorted(edits, reverse=True):
        text = text[:start] + new + text[end:]
    if missing:  # keys the file does not have: the whole document rewritten (comments are lost)
        data = yaml.safe_load(text)
        for (block, key), written in missing:
            data.setdefault(block, {})[key] = _number_or_text(written)
        text = yaml.safe_dump(data, sort_keys=False, allow_unicode=True)
    fitted = ", ".join(f"{n} = {v:.6g} ± {s:.2g}" for n, v, s in zip(fit.names, fit.value, fit.sigma, strict=True))
    header = f"# Calibrated by athena calibrate from {problem.bag_path}: {fitted} (calibration.json)\n"
    return header + text


def _find(root: Any, path: tuple[str, str]) -> Any:
    import yaml

    node = root
    for key in path:
        if not isinstance(node, yaml.MappingNode):
            return None
        for k, v in node.value:
            if isinstance(k, yaml.ScalarNode) and k.value == key:
                node = v
                break
        else:
            return None
    return node if isinstance(node, yaml.ScalarNode) else None


_QUANTITY = re.compile(r"^\s*[-+]?(?:\d+\.?\d*|\.\d+)(?:[eE][-+]?\d+)?\s*(.*?)\s*$")


def _written(value: float, original: str | None, dimension: str | None) -> str:
    """``value`` (SI) as the file wrote the original: a plain number, or a quoted quantity in its unit."""
    if dimension is None:
        return f"{value:.10g}"
    from athena_ros.units import SLOTS, Dimension, ureg

    unit = ""
    if original is not None:
        match = _QUANTITY.match(original)
        unit = match.group(1) if match else ""
    slot = SLOTS[Dimension[dimension]]
    if not unit:
        unit = slot.bare_unit or slot.si
    shown = ureg.Quantity(value, slot.si).to(unit).magnitude
    return f'"{shown:.10g} {unit}"'


def _number_or_text(written: str) -> Any:
    try:
        return float(written)
    except ValueError:
        return written.strip('"')


def plot_calibration(problem: Problem, fit: Fit, path: Path) -> Path:
    """Measured hook load and torque (dots) against the prediction before and after (with the sensor terms)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from athena_ros.plottext import literal_text, plot_text
    from athena_ros.units import DISPLAY_UNITS, Quantity, UnitSystem

    shown = [s for s in SIGNALS if problem.readings.values[s].size]
    t0 = problem.messages[0].timestamp_ns
    with literal_text():
        fig, axes = plt.subplots(len(shown), 1, figsize=(10, 3.4 * len(shown)), sharex=True, squeeze=False)
        for ax, signal in zip(axes[:, 0], shown, strict=True):
            unit = DISPLAY_UNITS[UnitSystem.SI][Quantity.FORCE if signal == "hookload" else Quantity.TORQUE]
            t = (problem.readings.stamps[signal] - t0) / NS
            m = problem.readings.values[signal]
            ax.plot(t, m * unit.factor, ".", ms=2, alpha=0.5, color="0.3", label="measured")
            for label, pred, terms, style in (("before", fit.predicted_before, fit.sensor_before, "--"),
                                              ("after", fit.predicted_after, fit.sensor_after, "-")):
                gain, offset = terms[signal]
                ax.plot(t, (gain * pred[signal] + offset) * unit.factor, style, lw=1.3, label=f"predicted {label}")
            ax.set_ylabel(f"{'hook load' if signal == 'hookload' else 'surface torque'}, {unit.label}")
            ax.grid(True, alpha=0.3)
            ax.legend(loc="best", fontsize=8)
        axes[-1, 0].set_xlabel("time since bag start, s")
        fitted = ", ".join(f"{n} {i:.4g} → {v:.4g} ± {s:.2g}"
                           for n, i, v, s in zip(fit.names, fit.initial, fit.value, fit.sigma, strict=True))
        fig.suptitle(plot_text(f"athena calibrate: {problem.scenario.name}\n{fitted}"), fontsize=10)
        fig.tight_layout()
        fig.savefig(path, dpi=110)
        plt.close(fig)
    return path


# --------------------------------------------------------------------------- command line


def build_parser() -> argparse.ArgumentParser:
    from athena_ros.cliutil import OneLineParser, bounded_float

    parser = OneLineParser(prog="athena calibrate",
                           description="fit friction/damping factors to a bag's measured hook load and torque")
    parser.add_argument("bag", help="rosbag2 MCAP directory (or .mcap file) with surface/hookload and/or surface/torque")
    parser.add_argument("--scenario", required=True, help="scenario YAML (its values are the fit's starting point)")
    parser.add_argument("--fit", required=True, help=f"comma-separated parameters: {', '.join(PARAMETERS)}")
    parser.add_argument("--window", help="T0:T1, seconds since the bag's first message (the readings fitted)")
    parser.add_argument("--start", help="NAME=VALUE[,...]: start the fit there (SI) instead of at the scenario's values")
    parser.add_argument("--out", required=True, help="output folder (athena_ros/outdir.py)")
    parser.add_argument("--sensor", choices=SENSORS, default="offset",
                        help="sensor terms fitted with the model: offset (default), linear (hook load gain too), none")
    parser.add_argument("--noise-hookload", dest="noise_hookload",
                        type=bounded_float("hook load noise", low=0.0, high=1e7, low_open=True, unit=" N"),
                        help="hook load noise sigma, N (default: estimated from the readings)")
    parser.add_argument("--noise-torque", dest="noise_torque",
                        type=bounded_float("torque noise", low=0.0, high=1e6, low_open=True, unit=" N*m"),
                        help="torque noise sigma, N*m (default: estimated from the readings)")
    parser.add_argument("--dt", type=bounded_float("dt", low=limits.MIN_TIME_STEP, high=0.05, unit=" s"),
                        help="model step, s (default the scenario's)")
    parser.add_argument("--max-evaluations", dest="max_evaluations", type=int, default=DEFAULT_MAX_EVALUATIONS,
                        help=f"most replays of the bag (default {DEFAULT_MAX_EVALUATIONS})")
    parser.add_argument("--no-plots", action="store_true", help="skip calibration.png")
    parser.add_argument("--scheduler", metavar="ADDRESS",
                        help="evaluate the Jacobian's columns as Dask tasks on the scheduler at ADDRESS "
                             "(tcp://HOST:8786; docs/ensembles.md); default: one after the other here")
    return parser


def run(args: argparse.Namespace, mapper: Mapper = map) -> int:
    """``athena calibrate`` with parsed ``args``; ``mapper`` computes the Jacobian's columns."""
    import yaml

    from athena_ros.outdir import output_folder, writing
    from athena_ros.scenario import load_scenario

    names = parse_fit(args.fit)
    window = parse_window(args.window)
    if args.max_evaluations < 2:
        raise InputError(f"--max-evaluations {args.max_evaluations}: at least 2")
    scenario_path = Path(args.scenario)
    scenario = load_scenario(scenario_path)
    source = scenario_path.read_text(encoding="utf-8")
    mode = static_mode(yaml.safe_load(source))
    current_values(scenario, names)  # refuses what the scenario cannot fit, before the bag is read
    start = parse_start(args.start, names)
    if start:
        start_names = tuple(start)
        scenario = with_values(scenario, start_names, [start[n] for n in start_names], mode)
    bag_path = Path(args.bag)
    if not bag_path.exists():
        raise InputError(f"bag {bag_path}: no such file or directory")
    out = Path(args.out)
    with output_folder(out, command="athena calibrate") as staging:
        problem = read_problem(bag_path, scenario, names, mode=mode, window=window, sensor=args.sensor,
                               noise={"hookload": args.noise_hookload, "torque": args.noise_torque}, dt=args.dt)
        fit = calibrate(problem, mapper=mapper, max_evaluations=args.max_evaluations)
        with writing(staging / "calibration.json"):
            (staging / "calibration.json").write_text(json.dumps(fit.as_dict(problem), indent=2) + "\n",
                                                      encoding="utf-8")
        text = calibrated_yaml(source, problem, fit)
        with writing(staging / "calibrated.yaml"):
            (staging / "calibrated.yaml").write_text(text, encoding="utf-8")
        if not args.no_plots:
            with writing(staging / "calibration.png"):
                plot_calibration(problem, fit, staging / "calibration.png")
    for name, value, sigma, initial in zip(fit.names, fit.value, fit.sigma, fit.initial, strict=True):
        print(f"athena calibrate: {name} = {value:.6g} ± {sigma:.2g} (1-σ; started at {initial:.6g})")
    print(f"athena calibrate: RMS residual {fit.rms_before:.4g} → {fit.rms_after:.4g} noise σ, "
          f"{fit.evaluations} replays of {bag_path}; wrote {out / 'calibration.json'}, {out / 'calibrated.yaml'}"
          + ("" if args.no_plots else f", {out / 'calibration.png'}"))
    return 0


def main(argv: Sequence[str] | None = None) -> int:
    """``athena calibrate ...``: 0 ok, 2 bad input (one line), 1 a failure of the fit."""
    from athena_ros.cliutil import print_error

    args = build_parser().parse_args(list(sys.argv[1:] if argv is None else argv))
    try:
        if args.scheduler is None:
            return run(args)
        from athena_ros.cluster import dask_mapper  # the Dask cluster at --scheduler (athena_ros/cluster.py)

        with dask_mapper(args.scheduler) as mapper:
            return run(args, mapper)
    except AthenaError as error:
        print_error("athena calibrate", error)
        return error.exit_code
