"""Live calibration: a rolling estimate of the well's friction factor (no rclpy).

With ``calibration_window`` W > 0 (s; 0 = off, the default) the twin core
(:class:`~athena_ros.twin.core.TwinCore`) keeps, every ``calibration_period`` P
of model time, a *checkpoint*: a copy of the engine's state (``Engine.fork``)
and the inputs in force then.  Every P, once a checkpoint at least W old exists,
the friction is refitted over the last window: from the newest checkpoint at
least W old (so the window spans W to W + P), the recorded inputs are fed
again to a twin core built on a copy of that state with a trial μ_d
(:meth:`~athena_ros.model.engine.Engine.set_friction`; μ_s follows μ_d by the
scenario's ratio μ_s/μ_d), and μ_d is fitted to the window's hook load and
torque readings by :func:`scipy.optimize.least_squares` — the residuals of
:mod:`athena_ros.twin.residuals`, each signal scaled by its noise (robust
estimate from the readings, as ``athena calibrate``: 1.4826·MAD(Δ²m)/√6) and
less the sensor's own error, fitted in closed form at every evaluation as
``athena calibrate --sensor linear`` does (variable projection,
:func:`sensor_terms`): the hook load's gain and offset (measured ≈ a·predicted +
b: a deadline-anchor cell's reeving and calibration, its tare), the torque's
offset (its gain is trusted: friction torque is proportional to μ, so a free
torque gain would leave μ undetermined; the torque fixes μ and the hook load its
gain).  ``CalibrationSettings.sensor`` = ``"offset"`` takes only each signal's
offset (the live fit before session 4): a hook-load gain error g then pulls μ_d by
about (g − 1) on the hook load's share of the fit, 1–2 % of μ_d for the 2 % gain
of the bundled trip (test_calibrate.py measures both).  A window without
rotation carries little torque to separate gain from friction: its σ says so.
The 1-σ is from the Jacobian and the residual variance, σ² = s²·(JᵀJ)⁻¹ with
the sensor terms counted out of the degrees of freedom (athena_ros/calibrate.py).

The refit runs in the background in the live node and inline in ``athena
replay`` (``background=False``: deterministic, the estimate lands at the model
time the refit was started).  In the background, ``worker="process"`` (the
default) runs it in one worker process at a lower CPU priority
(``workers.WORKER_NICE``, as the forecast's worker: twin/workers.py), started at
the model's start and warmed up with a trial core's steps (its compiled kernels
loaded before the first window is due; a refit due sooner waits behind it, in
the pool's queue); the window's start state and inputs are
pickled to it (~1 MB at 1,000 elements, in the pool's own feeder thread) and the
estimate comes back.  A refit is mostly Python between short runs of the
compiled step (the trial core's inputs, residuals and checks): as a thread of the
node it holds the GIL for most of its time, and on a loaded 2-core machine it
raised the live tick's p99 lag by several ms (docs/forecast.md "Forecast and live
calibration together"); in its own niced process it shares neither the GIL nor
the live loop's priority.  ``worker="thread"`` keeps it in a thread of this
process.  One refit at a time; a refit still running when the next is due is
not queued (the next one takes the newer window).  :meth:`LiveCalibrator.close`
stops the worker (a refit still running is abandoned); a worker that dies (killed,
out of memory) fails its refit, and the next one starts a new worker.

Each estimate is published on ``friction/estimate`` (Float64MultiArray
``[μ, σ]`` per fitted factor; layout: dim 0 labelled with the factors' names,
dim 1 ``value,sigma``).  With ``calibration_apply`` true it is also applied to
the live model (``Engine.set_friction``; the core's scenario takes it too, so a
re-initialisation keeps it), logged and recorded as a ``CALIBRATION`` line on
``alarms`` (so it is in the bag).  An estimate whose σ is not finite or which
sits on a bound is published but never applied.

Where the window holds no readings, or the model diverged in a trial, there is
no estimate for that window.  The window's start state carries the friction the
model had then, so the first part of a window sees a short transient of the old
factor: a window several times the string's settling time (tens of seconds for a
trip) keeps it small.
"""

from __future__ import annotations

import dataclasses
import math
import threading
import time
from collections import deque
from collections.abc import Callable, Sequence
from concurrent.futures import Future, ProcessPoolExecutor
from concurrent.futures import wait as futures_wait
from concurrent.futures.process import BrokenProcessPool
from dataclasses import dataclass
from typing import TYPE_CHECKING, Any, NamedTuple

import numpy as np

from athena_ros import limits
from athena_ros.errors import InputError
from athena_ros.model.config import FrictionSpec, Scenario
from athena_ros.model.si import NS
from athena_ros.twin.diagnostics import DiagnosticEntry
from athena_ros.twin.workers import stop_pool, worker_setup

if TYPE_CHECKING:
    from athena_ros.model.engine import Engine

OK, WARN = 0, 1
#: The factor the live calibration fits (``friction.dynamic``; μ_s follows it).
FACTORS = ("friction.dynamic",)
#: Relative forward-difference step of the live fit's Jacobian (as athena calibrate's).
DIFF_STEP = 1e-2
#: Most trial replays of one window.
MAX_EVALUATIONS = 20
#: 1.4826 · MAD = σ for normal noise; the second difference of white noise has variance 6σ².
MAD_TO_SIGMA = 1.4826
#: The sensor models of the live fit (``CalibrationSettings.sensor``; as athena calibrate's ``--sensor``).
SENSORS = ("linear", "offset")
#: Where a background refit runs (``LiveCalibrator.worker``, module docstring).
WORKERS = ("process", "thread")


@dataclass(frozen=True, kw_only=True)
class CalibrationSettings:
    """``calibration_window`` (s, 0 = off), ``calibration_period`` (s), ``calibration_apply``; ``sensor``: the
    sensor terms the fit takes out (module docstring; no node parameter: ``linear``, the hook load's gain too)."""

    window: float = 0.0
    period: float = 10.0
    apply: bool = False
    sensor: str = "linear"

    def __post_init__(self) -> None:
        if not (math.isfinite(self.window) and self.window >= 0):
            raise InputError(f"calibration settings: window must be ≥ 0 s (got {self.window!r})")
        if not (math.isfinite(self.period) and self.period > 0):
            raise InputError(f"calibration settings: period must be > 0 s (got {self.period!r})")
        if self.sensor not in SENSORS:
            raise InputError(f"calibration settings: sensor must be one of {', '.join(SENSORS)} (got {self.sensor!r})")

    @property
    def enabled(self) -> bool:
        return self.window > 0


class Estimate(NamedTuple):
    """One rolling estimate: at ``stamp_ns`` (the window's end), over [window_start_ns, stamp_ns]."""

    stamp_ns: int
    window_start_ns: int
    names: tuple[str, ...]
    values: tuple[float, ...]
    sigmas: tuple[float, ...]
    readings: int
    evaluations: int
    #: Wall time the refit took, s (where it ran: the worker process, the thread, or inline).
    wall_s: float = 0.0

    @property
    def data(self) -> list[float]:
        """``[μ, σ]`` per factor (the ``friction/estimate`` message's data)."""
        out: list[float] = []
        for v, s in zip(self.values, self.sigmas, strict=True):
            out += [v, s]
        return out

    @property
    def labels(self) -> tuple[str, str]:
        """The layout labels: dim 0 the factors, dim 1 ``value,sigma``."""
        return ",".join(self.names), "value,sigma"

    def line(self, before: float) -> str:
        return (f"friction.dynamic set to {self.values[0]:.4g} ± {self.sigmas[0]:.2g} (was {before:.4g}; fitted to "
                f"{self.readings} readings over the last {(self.stamp_ns - self.window_start_ns) / NS:.1f} s, "
                "calibration_apply)")


class _Checkpoint(NamedTuple):
    stamp_ns: int
    engine: Engine
    inputs: tuple[tuple[Any, float], ...]  # (InputKind, value) of the motion inputs in force


class _Window(NamedTuple):
    """What one refit needs: the start state and everything received after it, up to ``end_ns``; the
    readings compared are those after ``compare_from_ns`` (the lead-in before it settles the start state)."""

    start: _Checkpoint
    end_ns: int
    inputs: tuple[tuple[int, Any, float], ...]  # (stamp, InputKind, value), arrival order
    compare_from_ns: int = 0


#: Builds the trial twin core of a window: (scenario, engine) → a started-less TwinCore (core.py supplies it).
CoreFactory = Callable[[Scenario, "Engine"], Any]


def noise_level(values: np.ndarray) -> float:
    if values.size < 5:
        return math.nan
    second = np.diff(values, 2)
    return MAD_TO_SIGMA * float(np.median(np.abs(second - np.median(second)))) / math.sqrt(6.0)


def sensor_terms(signal: str, measured: np.ndarray, predicted: np.ndarray, sensor: str) -> tuple[float, float]:
    """(gain, offset) of ``signal``'s sensor, fitted in closed form (least squares; athena_ros.calibrate's
    ``sensor_terms``, kept here: the twin does not import the offline tool): ``linear`` gives the hook load a
    gain (where its predictions vary), everything else an offset only."""
    if sensor == "linear" and signal == "hookload" and measured.size > 2 and float(np.var(predicted)) > 0:
        gain, offset = np.polyfit(predicted, measured, 1)
        return float(gain), float(offset)
    return 1.0, float(np.mean(measured - predicted))


def sensor_count(signals: Sequence[str], sensor: str) -> int:
    """The sensor terms a fit of ``signals`` takes (degrees of freedom)."""
    return sum(2 if sensor == "linear" and s == "hookload" else 1 for s in signals)


def friction_with(friction: FrictionSpec, dynamic: float) -> FrictionSpec:
    """``friction`` with μ_d = ``dynamic`` and μ_s in the same ratio to it (capped at MAX_FRICTION)."""
    static = friction.static
    if static is not None:
        ratio = static / friction.dynamic if friction.dynamic > 0 else 1.0
        static = min(max(ratio * dynamic, dynamic), limits.MAX_FRICTION)
    return dataclasses.replace(friction, dynamic=float(dynamic), static=static)


class LiveCalibrator:
    """The rolling friction estimate of one twin core (module docstring)."""

    def __init__(self, scenario: Scenario, settings: CalibrationSettings, *, make_core: CoreFactory,
                 background: bool = True, worker: str = "process") -> None:
        if scenario.friction is None or scenario.friction.dynamic <= 0:
            raise InputError("calibration_window > 0 needs a scenario with friction (friction.dynamic > 0)")
        if worker not in WORKERS:
            raise ValueError(f"LiveCalibrator: worker must be one of {', '.join(WORKERS)}, got {worker!r}")
        self.scenario = scenario
        self.settings = settings
        #: False: refit inline (athena replay); True: in the background, in a ``worker`` process or thread.
        self.background = background
        self.worker = worker
        #: (scenario, engine) → trial core; pickled to the worker process (core.py gives a picklable one).
        self.make_core = make_core
        self._pool: ProcessPoolExecutor | None = None  # one worker process, from the model's start
        self._job: Future[Any] | None = None  # the refit running (or queued) there
        self._warm: Future[Any] | None = None  # its warm-up (a refit due meanwhile is queued behind it)
        self._closed = False
        self._checkpoints: deque[_Checkpoint] = deque()
        self._inputs: deque[tuple[int, Any, float]] = deque()
        self._next_checkpoint_ns: int | None = None
        self._next_refit_ns: int | None = None
        self._thread: threading.Thread | None = None
        self._lock = threading.Lock()
        self._done: list[Estimate] = []
        self.estimates = 0
        self.failures = 0
        self.last: Estimate | None = None
        self.last_problem = ""

    # -- fed by the core
    def record(self, stamp_ns: int, kind: Any, value: float) -> None:
        """An accepted input (motion or measurement) at its effective stamp."""
        self._inputs.append((int(stamp_ns), kind, float(value)))

    def after_advance(self, stamp_ns: int, engine: Engine, inputs: Sequence[tuple[Any, float]]) -> None:
        """The model is at ``stamp_ns``: take a checkpoint / start a refit when due (cheap otherwise)."""
        period = round(self.settings.period * NS)
        if self._job is not None or self._warm is not None:
            self._harvest()
        if self._next_checkpoint_ns is None:
            self._next_checkpoint_ns = stamp_ns
            self._next_refit_ns = stamp_ns + round(self.settings.window * NS)
            if self.background and self.worker == "process":
                self._start_pool()
        if stamp_ns >= self._next_checkpoint_ns:
            fork = getattr(engine, "fork", None)
            copy = fork() if fork is not None else _deepcopy(engine)
            self._checkpoints.append(_Checkpoint(stamp_ns, copy, tuple(inputs)))
            self._next_checkpoint_ns = stamp_ns + period
        assert self._next_refit_ns is not None
        if stamp_ns >= self._next_refit_ns and not self.busy:
            self._next_refit_ns = stamp_ns + period
            window = self._window(stamp_ns)
            if window is not None:
                self._start(window)
        self._forget(stamp_ns)

    @property
    def busy(self) -> bool:
        """A refit is running (or, in the worker process, finished and not yet taken by an advance)."""
        return self._job is not None or (self._thread is not None and self._thread.is_alive())

    def poll(self) -> list[Estimate]:
        """Estimates finished since the last call."""
        with self._lock:
            out, self._done = self._done, []
        return out

    def wait(self, timeout: float | None = None) -> None:
        """Wait for a running background refit (tests, shutdown); its estimate is taken at the next advance."""
        if self._job is not None:
            futures_wait([self._job], timeout)
        if self._thread is not None:
            self._thread.join(timeout)

    def close(self) -> None:
        """Stop the worker process (a refit still running is abandoned; none is started after; idempotent)."""
        self._closed = True
        self._stop_pool()

    def _stop_pool(self) -> None:
        """Shut the worker process down now: a refit (a minute at 1,000 elements) is not waited for.
        ProcessPoolExecutor has no terminate before Python 3.14: its processes are stopped by hand."""
        pool, self._pool, self._job, self._warm = self._pool, None, None, None
        if pool is None:
            return
        stop_pool(pool)  # twin/workers.py

    def diagnostic(self) -> DiagnosticEntry:
        """``athena_twin: calibration``: the last estimate; WARN after a failed refit until the next estimate."""
        last = self.last
        values = {"window_s": f"{self.settings.window:g}", "period_s": f"{self.settings.period:g}",
                  "apply": str(self.settings.apply).lower(), "estimates": str(self.estimates),
                  "failed_refits": str(self.failures), "running": str(self.busy).lower()}
        if last is None:
            message = self.last_problem or "waiting for the first full window"
            level = WARN if self.last_problem else OK
        else:
            values.update({"friction.dynamic": f"{last.values[0]:.6g}", "friction.dynamic_sigma": f"{last.sigmas[0]:.3g}",
                           "last_estimate_s": f"{last.stamp_ns / NS:.6f}", "readings": str(last.readings),
                           "last_evaluations": str(last.evaluations), "last_refit_wall_s": f"{last.wall_s:.3f}"})
            message = f"friction.dynamic {last.values[0]:.4g} ± {last.sigmas[0]:.2g}"
            level = OK
        if self.last_problem:
            values["last_problem"] = self.last_problem
        return DiagnosticEntry(level, "athena_twin: calibration", message, values)

    # -- the window
    def _window(self, end_ns: int) -> _Window | None:
        """Readings of the last ``window`` s; the trial starts at the newest checkpoint at least a lead-in
        (``period``) before them, or at the first checkpoint (which has no history to forget)."""
        compare_from = end_ns - round(self.settings.window * NS)
        lead_in = compare_from - round(self.settings.period * NS)
        if not self._checkpoints or self._checkpoints[0].stamp_ns > compare_from:
            return None
        start = self._checkpoints[0]
        for checkpoint in self._checkpoints:
            if checkpoint.stamp_ns <= lead_in:
                start = checkpoint
        inputs = tuple(item for item in self._inputs if start.stamp_ns <= item[0] <= end_ns)
        return _Window(start, end_ns, inputs, compare_from)

    def _forget(self, stamp_ns: int) -> None:
        """Drop checkpoints and inputs older than any future window can start (bounded memory)."""
        keep_from = stamp_ns - round((self.settings.window + 3 * self.settings.period) * NS)
        while len(self._checkpoints) > 1 and self._checkpoints[1].stamp_ns <= keep_from:
            self._checkpoints.popleft()
        first = self._checkpoints[0].stamp_ns if self._checkpoints else stamp_ns
        while self._inputs and self._inputs[0][0] < first:
            self._inputs.popleft()

    def _start_pool(self) -> None:
        """The worker process (module docstring), warmed up at once: its first job."""
        import multiprocessing

        if self._closed or self._pool is not None:
            return
        self._pool = ProcessPoolExecutor(max_workers=1, mp_context=multiprocessing.get_context("spawn"),
                                         initializer=worker_setup)
        self._warm = self._pool.submit(warm_up, self.scenario, self.make_core)

    def _start(self, window: _Window) -> None:
        if not self.background:
            self._refit(window)
            return
        if self.worker == "process":
            for _ in range(2):  # a pool whose worker died refuses work: a new one takes it
                self._start_pool()
                if self._pool is None:  # closed
                    return
                try:
                    self._job = self._pool.submit(fit_window, self.scenario, window, self.make_core,
                                                  sensor=self.settings.sensor)
                    return
                except BrokenProcessPool:
                    self._stop_pool()
            return
        self._thread = threading.Thread(target=self._refit, args=(window,), name="athena-calibration", daemon=True)
        self._thread.start()

    def _harvest(self) -> None:
        """Take the worker process's finished jobs (in the thread that advances the model).

        A worker process that died (killed, out of memory) fails its jobs with BrokenProcessPool: that
        refit counts as failed and the next one starts a new worker, so calibration goes on.
        """
        warm = self._warm
        if warm is not None and warm.done():
            self._warm = None
            error = None if warm.cancelled() else warm.exception()
            if isinstance(error, BrokenProcessPool):
                if self._job is None:  # else the refit queued behind it reports the death
                    self._stop_pool()
            elif error is not None:
                self._finish(None, f"warm-up: {type(error).__name__}: {error}")
        job = self._job
        if job is None or not job.done():
            return
        self._job = None
        try:
            estimate = job.result()
        except BrokenProcessPool as err:
            self._stop_pool()
            self._finish(None, f"the calibration worker process died: {err}")
            return
        except Exception as err:
            self._finish(None, f"{type(err).__name__}: {err}")
            return
        self._finish(estimate)

    def _refit(self, window: _Window) -> None:
        try:
            estimate = fit_window(self.scenario, window, self.make_core, sensor=self.settings.sensor)
        except Exception as err:
            self._finish(None, f"{type(err).__name__}: {err}")
            return
        self._finish(estimate)

    def _finish(self, estimate: Estimate | None, problem: str = "") -> None:
        if problem:
            self.failures += 1
            self.last_problem = problem
            return
        if estimate is None:
            self.failures += 1
            self.last_problem = "no readings in the window"
            return
        with self._lock:
            self._done.append(estimate)
            self.estimates += 1
            self.last = estimate
            self.last_problem = ""


def warm_up(scenario: Scenario, make_core: CoreFactory) -> None:
    """First job of the worker process: a few steps of a trial core, so that the compiled kernels are loaded
    (or compiled) before the first refit, not during it."""
    from athena_ros.model.engine import Engine

    core = make_core(scenario, Engine(scenario))
    core.start(0)
    core.advance_to(round(10 * scenario.solver.dt * NS), skip=False)


def _deepcopy(engine: Engine) -> Engine:
    import copy

    return copy.deepcopy(engine)


def _predict(scenario: Scenario, window: _Window, dynamic: float,
             make_core: CoreFactory) -> dict[str, dict[int, tuple[float, float]]]:
    """Replay the window on a copy of its start state with μ_d = ``dynamic``: {signal: {stamp: (measured, predicted)}}."""
    assert scenario.friction is not None
    fork = getattr(window.start.engine, "fork", None)
    engine = fork() if fork is not None else _deepcopy(window.start.engine)
    engine.set_friction(friction_with(scenario.friction, dynamic))
    core = make_core(scenario, engine)
    core.start(window.start.stamp_ns)
    for kind, value in window.start.inputs:
        core.receive(kind, value, window.start.stamp_ns)
    out: dict[str, dict[int, tuple[float, float]]] = {"hookload": {}, "torque": {}}
    for stamp, kind, value in window.inputs:
        core.advance_to(stamp, skip=False)
        core.receive(kind, value, stamp)
        for r in core.pop_residuals():
            out[r.signal][r.stamp_ns] = (r.measured, r.predicted)
        core.pop_samples()
        core.pop_alarms()
    core.advance_to(window.end_ns, skip=False)
    for r in core.pop_residuals():
        out[r.signal][r.stamp_ns] = (r.measured, r.predicted)
    return out


def fit_window(scenario: Scenario, window: _Window, make_core: CoreFactory,
               sensor: str = "linear") -> Estimate | None:
    """Fit μ_d over one window (module docstring; ``sensor``: the sensor terms); None without readings."""
    from scipy.optimize import least_squares

    assert scenario.friction is not None
    began = time.perf_counter()
    first = _predict(scenario, window, scenario.friction.dynamic, make_core)
    keys = {signal: [k for k in sorted(found) if k > window.compare_from_ns] for signal, found in first.items()}
    keys = {signal: stamps for signal, stamps in keys.items() if len(stamps) >= 5}
    if not keys:
        return None
    measured = {s: np.array([first[s][k][0] for k in keys[s]]) for s in keys}
    noise = {}
    for s, m in measured.items():
        level = noise_level(m)
        noise[s] = level if math.isfinite(level) and level > 0 else max(float(np.std(m)), 1.0)
    evaluations = 0

    def residual(theta: np.ndarray) -> np.ndarray:
        nonlocal evaluations
        evaluations += 1
        found = _predict(scenario, window, float(theta[0]), make_core)
        parts = []
        for s in keys:
            p = np.array([found[s].get(k, (math.nan, math.nan))[1] for k in keys[s]])
            if not np.all(np.isfinite(p)):
                raise ArithmeticError("a trial replay gave no prediction for some readings (diverged?)")
            gain, offset = sensor_terms(s, measured[s], p, sensor)
            parts.append((measured[s] - gain * p - offset) / noise[s])  # less the sensor's own error
        vector = np.concatenate(parts)
        if not np.all(np.isfinite(vector)):
            raise ArithmeticError("a trial replay gave no prediction for some readings (diverged?)")
        return vector

    cache: dict[bytes, np.ndarray] = {}

    def fun(theta: np.ndarray) -> np.ndarray:
        key = np.asarray(theta, dtype=float).tobytes()
        if key not in cache:
            cache[key] = residual(np.asarray(theta, dtype=float))
        return cache[key]

    ratio = scenario.friction.static / scenario.friction.dynamic if scenario.friction.static else 1.0
    high = limits.MAX_FRICTION / max(ratio, 1.0)

    def jac(theta: np.ndarray) -> np.ndarray:
        f0 = fun(theta)
        h = DIFF_STEP * max(abs(float(theta[0])), 0.01)
        h = -h if theta[0] + h > high else h
        return ((fun(theta + h) - f0) / h).reshape(-1, 1)

    theta0 = np.array([min(scenario.friction.dynamic, high)])
    result = least_squares(fun, theta0, jac=jac, bounds=([0.0], [high]), x_scale="jac", method="trf",
                           xtol=1e-6, ftol=1e-8, max_nfev=MAX_EVALUATIONS)
    theta = np.asarray(result.x, dtype=float)
    f = fun(theta)
    J = jac(theta)
    dof = max(1, f.size - 1 - sensor_count(tuple(keys), sensor))
    s2 = float(f @ f) / dof
    jtj = float((J.T @ J)[0, 0])
    sigma = math.sqrt(s2 / jtj) if jtj > 0 else math.inf
    return Estimate(stamp_ns=window.end_ns, window_start_ns=window.compare_from_ns, names=FACTORS,
                    values=(float(theta[0]),), sigmas=(sigma,), readings=int(f.size), evaluations=evaluations,
                    wall_s=time.perf_counter() - began)


def applicable(estimate: Estimate) -> bool:
    """Whether an estimate may be applied to the live model (finite σ, inside the bounds)."""
    value, sigma = estimate.values[0], estimate.sigmas[0]
    return math.isfinite(sigma) and 0.0 < value < limits.MAX_FRICTION
