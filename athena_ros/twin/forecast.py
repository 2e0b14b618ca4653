"""The forecast: a fork of the engine projected ahead under an assumed surface motion (no ROS here).

"At this speed the jar fires in 12 s; the cablehead passes its safe working load in 40 s."  A
:class:`Forecaster` takes an independent copy of the engine (:meth:`Engine.fork
<athena_ros.model.engine.Engine.fork>`, ~0.2 ms for 1,000 elements), steps it ``horizon`` seconds
ahead under a surface command and returns a :class:`ForecastResult`:

* the predicted hook load and downhole tension, one point every ``series_step`` of model time
  (the first point is the state forked, "now"); the series the node publishes on
  ``forecast/hookload`` and ``forecast/downhole/tension``;
* the largest downhole tension over the horizon and when, taken at *every* step (a jar blow
  lasts milliseconds; a sampled series would miss it);
* the engine's events (``jar_firing``, ``torque_limit`` = top-drive stall, ``bottom_release``,
  ``td_tag`` where the engine has it, ...), with their model times;
* the first time each load limit is passed (:class:`LoadLimits`, the twin core's load alarms:
  ``SAFE WORKING LOAD`` anywhere in the string, ``MAKE-UP TORQUE`` of a section,
  ``CABLE COMPRESSION`` at the cablehead), checked at every step;
* ``jar_fire_in`` (s from now to the first ``jar_firing``; NaN when the jar does not fire within
  the horizon) and the alarm lines of ``forecast/alarms`` (:meth:`ForecastResult.alarm_text`).

The projection runs the engine's own step (``Engine.step``, the compiled ``nogil`` kernel), so a
forecast under the motion that then really happens is the run itself, bit for bit
(test_forecast.py).  The live node (:mod:`athena_ros.ros.node`) forks at a tick and runs the
forecast under :func:`hold_command` (the current inputs held) in a background worker
(:class:`LiveForecast`: a process at a lower CPU priority by default, or a thread), so the live
loop keeps stepping meanwhile.  ``athena forecast``
(:mod:`athena_ros.forecast`) projects a scenario offline and writes simulate's layout.

Assumptions about the surface (the offline verb offers all three; the node uses ``hold``):

* ``hold``: the current axial speed and rotary speed are kept;
* ``stop``: both are brought to zero at a constant deceleration, :data:`STOP_DECELERATION`
  (0.5 m/s², ~100 ft/min per second: a winch or drawworks brought to a controlled stop) and
  :data:`STOP_ROTARY_DECELERATION` (2 rad/s², 100 RPM to rest in ~5 s);
* a planned profile of speed (and RPM) against time from now (``athena forecast --assume profile``).
"""

from __future__ import annotations

import math
import time as wallclock
from collections.abc import Callable, Iterable, Mapping, Sequence
from concurrent.futures import Executor, Future, ProcessPoolExecutor, ThreadPoolExecutor
from concurrent.futures import TimeoutError as FutureTimeout
from dataclasses import dataclass, field
from typing import TYPE_CHECKING, Any, NamedTuple

import numpy as np

from athena_ros.errors import ConvergenceError
from athena_ros.model import kernel
from athena_ros.model.commands import command_arrays
from athena_ros.model.config import Scenario, SectionKind
from athena_ros.model.engine import Engine, Event, SurfaceCommand
from athena_ros.twin import topics
from athena_ros.twin.topics import TopicSpec
from athena_ros.twin.workers import stop_pool, worker_setup

if TYPE_CHECKING:
    from athena_ros.twin.core import TwinCore, TwinSettings

#: Defaults of the node's ``forecast_rate`` (Hz; 0 = off) and ``forecast_horizon`` (s) parameters.
DEFAULT_RATE = 1.0
DEFAULT_HORIZON = 30.0
#: Model time between the points of the predicted series, s (rounded to whole steps).
SERIES_STEP = 0.1
#: ``stop``: axial deceleration of the surface, m/s² (~100 ft/min per second).
STOP_DECELERATION = 0.5
#: ``stop``: rotary deceleration of the top drive, rad/s² (100 RPM to rest in about 5 s).
STOP_ROTARY_DECELERATION = 2.0
#: Event kind of the jar firing (Engine: ``jar_`` + the state entered).
JAR_FIRE = "jar_firing"

CommandAt = Callable[[float], SurfaceCommand]


# --------------------------------------------------------------------------- limits


class LimitPass(NamedTuple):
    """The first time a load limit is passed: model time (s), alarm code (as the twin core's), text."""

    time: float
    code: str
    text: str


@dataclass(frozen=True, kw_only=True, eq=False)
class LoadLimits:
    """The twin core's load alarms (twin/core.py ``_check_loads``) as arrays for a per-step check.

    ``safe_working_load`` (N, None = off): tension anywhere above it.  Per section with a
    ``makeup_torque``: |torque| of its elements above it.  ``cablehead_element``: the last cable
    element, whose tension below zero is the cable in compression at the cablehead.
    """

    safe_working_load: float | None
    section_first: np.ndarray  # (k,) first element of each section with a make-up torque
    section_last: np.ndarray  # (k,) one past its last element
    section_limit: np.ndarray  # (k,) make-up torque, N·m
    section_names: tuple[str, ...]
    cablehead_element: int  # -1: none
    element_md: np.ndarray

    @classmethod
    def of(cls, scenario: Scenario, engine: Engine, *, safe_working_load: float | None = None) -> LoadLimits:
        """The limits of ``scenario`` on ``engine``'s current nodes (``Engine.section_nodes``)."""
        node_md = np.asarray(engine.node_md, dtype=float)
        first, last, limit, names = [], [], [], []
        cablehead = -1
        seen_cable = False
        for index, (section, nodes) in enumerate(zip(scenario.string, engine.section_nodes().values(), strict=True)):
            a, b = int(nodes.start), int(nodes.stop) - 1  # its elements: a .. b-1
            if section.makeup_torque is not None and b > a:
                first.append(a)
                last.append(b)
                limit.append(section.makeup_torque)
                names.append(section.name or f"#{index + 1} ({section.kind.value})")
            if section.kind is SectionKind.CABLE:
                seen_cable = True
            elif seen_cable and cablehead < 0 and a > 0:
                cablehead = a - 1  # the last cable element, above the first section below the cable
        return cls(
            safe_working_load=safe_working_load,
            section_first=np.asarray(first, dtype=np.int64),
            section_last=np.asarray(last, dtype=np.int64),
            section_limit=np.asarray(limit, dtype=float),
            section_names=tuple(names),
            cablehead_element=cablehead,
            element_md=0.5 * (node_md[:-1] + node_md[1:]),
        )


def downhole_node_of(scenario: Scenario, engine: Engine, probe: str = "") -> int:
    """The node of ``downhole/tension`` on ``engine`` now: ``probe``'s, else the top node of the first
    tool-like section (tool, jar, accelerator, fish; the twin's default), else the bottom node."""
    if probe:
        return int(engine.probe_nodes[probe])
    for section, nodes in zip(scenario.string, engine.section_nodes().values(), strict=True):
        if section.kind not in (SectionKind.CABLE, SectionKind.PIPE):
            return int(nodes.start)
    return int(np.asarray(engine.node_md).size) - 1


# --------------------------------------------------------------------------- results


@dataclass(eq=False)
class ForecastResult:
    """What a forecast predicts (SI, model times absolute; see the module docstring)."""

    start_time: float
    horizon: float
    series_step: float
    time: np.ndarray
    hookload: np.ndarray
    downhole_tension: np.ndarray
    max_downhole_tension: float
    max_downhole_tension_time: float
    events: list[Event] = field(default_factory=list)
    limits: list[LimitPass] = field(default_factory=list)
    steps: int = 0
    wall_seconds: float = 0.0
    end_time: float = 0.0
    error: str | None = None  # the step diverged: the forecast ends there

    @property
    def jar_fire_time(self) -> float | None:
        """Model time of the first jar firing within the horizon, s (None: it does not fire)."""
        return next((e.time for e in self.events if e.kind == JAR_FIRE), None)

    @property
    def jar_fire_in(self) -> float:
        """Seconds from now to the first jar firing; NaN if it does not fire within the horizon."""
        fire = self.jar_fire_time
        return math.nan if fire is None else fire - self.start_time

    def event_time(self, kind: str) -> float | None:
        """Model time of the first event of ``kind`` (``torque_limit``, ``td_tag``, ...), or None."""
        return next((e.time for e in self.events if e.kind == kind), None)

    def alarm_text(self) -> str:
        """The ``forecast/alarms`` line: each limit passed with its time from now, ``;``-separated
        (``none within 30 s`` when nothing is passed); a stall or a diverging step is named too."""
        parts = [f"{p.code} in {p.time - self.start_time:.2f} s: {p.text}" for p in self.limits]
        stall = self.event_time("torque_limit")
        if stall is not None:
            parts.append(f"TOP-DRIVE STALL in {stall - self.start_time:.2f} s: surface torque reaches its limit")
        if self.error is not None:
            parts.append(f"SOLVER DIVERGES in {self.end_time - self.start_time:.2f} s: {self.error}")
        return "; ".join(parts) if parts else f"none within {self.horizon:g} s"


# --------------------------------------------------------------------------- projection


def downhole_share(engine: Engine, node: int) -> float:
    """s_i of ``node`` (Engine.below_share): its tension at its own point, from the elements around it."""
    return float(np.asarray(engine.below_share)[node])


class _Watch:
    """What :func:`project` reads from the engine each step, set up again when nodes enter or leave
    (a moving string's ``topology_version`` changes): views of the element tension and torque, the
    downhole node (kept at its distance from the bottom node) and its share, the limits' ranges."""

    def __init__(self, engine: Engine, downhole_node: int, limits: LoadLimits) -> None:
        self.version = getattr(engine, "topology_version", None)
        self.limits = limits
        self.node = int(downhole_node)
        self._setup(engine)

    def _setup(self, engine: Engine) -> None:
        self.last_node = int(np.asarray(engine.node_md).size) - 1
        self.node = min(max(self.node, 0), self.last_node)
        self.share = downhole_share(engine, self.node)
        self.interior = 0 < self.node < self.last_node
        lim = self.limits
        #: kernel.watch_loads' arrays (Engine.advance's ``watch``).
        self.arrays = (
            np.concatenate([[self.node, lim.cablehead_element, lim.section_first.size], lim.section_first,
                            lim.section_last]).astype(np.int64),
            np.concatenate([[self.share, lim.safe_working_load or 0.0], lim.section_limit]).astype(float),
        )

    def refresh(self, engine: Engine) -> None:
        """After a topology change: the node at the same distance from the bottom, the limits on the new nodes."""
        from_bottom = self.last_node - self.node
        self.version = getattr(engine, "topology_version", None)
        if self.limits.section_names or self.limits.cablehead_element >= 0 or self.limits.safe_working_load:
            self.limits = LoadLimits.of(engine.scenario, engine, safe_working_load=self.limits.safe_working_load)
        self.last_node = int(np.asarray(engine.node_md).size) - 1
        self.node = self.last_node - from_bottom
        self._setup(engine)


#: Steps per ``Engine.advance`` call of a projection (its per-step record is this many rows).
CHUNK_STEPS = 4096


def project(
    engine: Engine,
    *,
    start_time: float,
    steps: Iterable[tuple[float, float]],
    command: SurfaceCommand | CommandAt,
    downhole_node: int,
    limits: LoadLimits | None = None,
    series_step: float = SERIES_STEP,
    horizon: float | None = None,
) -> ForecastResult:
    """Step ``engine`` (a fork: it is consumed) through ``steps`` = (t_end, dt) under ``command``
    (one :class:`SurfaceCommand` for every step, or ``command(t_end)``).

    Model time starts at ``start_time`` (the engine's state); points of the series every
    ``series_step`` (the first at ``start_time``).  A diverging step ends the forecast (``error``
    says why).  The steps run in compiled runs (``Engine.advance``, the same arithmetic as
    ``Engine.step``) with the load watch in the same loop (kernel.watch_loads: the downhole tension,
    the safe working load, make-up torques and the cablehead, every step); Python reads the per-step
    record of each run (the largest downhole tension, the first pass of each limit, the series).
    """
    wall = wallclock.perf_counter()
    passes: list[LimitPass] = []
    done: set[str] = set()
    events: list[Event] = list(engine.pop_events())
    w = _Watch(engine, downhole_node, limits if limits is not None else _NO_LIMITS)
    schedule = np.array([(t, dt) for t, dt in steps], dtype=float).reshape(-1, 2)

    def downhole(record: np.ndarray) -> np.ndarray:
        if w.interior:
            return record[:, kernel.REC_DOWN]
        return record[:, kernel.REC_HOOK] if w.node == 0 else record[:, kernel.REC_BOTTOM]

    now = np.zeros((1, kernel.REC_COLUMNS))
    now[0, kernel.REC_HOOK], now[0, kernel.REC_BOTTOM] = engine.hookload, engine.bottom_force
    kernel.watch_loads(engine._nodes, *w.arrays, now, 0)
    times = [start_time]
    hook = [engine.hookload]
    worst = float(downhole(now)[0])
    worst_time = start_time
    down = [worst]
    next_point = start_time + series_step - 1e-9 * series_step
    count = 0
    t = start_time
    error: str | None = None
    i = 0
    while i < len(schedule) and error is None:
        dt = schedule[i, 1]
        j = i + 1
        while j < len(schedule) and j - i < CHUNK_STEPS and schedule[j, 1] == dt:
            j += 1
        ends = schedule[i:j, 0]
        record = np.zeros((j - i, kernel.REC_COLUMNS))
        commands = [command] * ends.size if isinstance(command, SurfaceCommand) else [command(t) for t in ends]
        try:
            n = engine.advance(dt, *command_arrays(commands), record=record, watch=w.arrays)
        except ConvergenceError as err:
            n, error = engine.advanced - 1, str(err)  # the diverged step is not part of the forecast
        if n <= 0:
            break
        ends, record = ends[:n], record[:n]
        values = downhole(record)
        best = int(np.argmax(values))
        if values[best] > worst:
            worst, worst_time = float(values[best]), float(ends[best])
        for row in np.flatnonzero(record[:, kernel.REC_FLAGS]):
            _note_limits(int(record[row, kernel.REC_FLAGS]), record[row], w.limits, float(ends[row]), done, passes)
        k = int(np.searchsorted(ends, next_point))
        while k < n:
            times.append(float(ends[k]))
            hook.append(float(record[k, kernel.REC_HOOK]))
            down.append(float(values[k]))
            while next_point <= ends[k]:
                next_point += series_step
            k = int(np.searchsorted(ends, next_point))
        if engine.events:
            events.extend(engine.pop_events())
        count += n
        t = float(ends[-1])
        i += n
        if getattr(engine, "topology_version", None) != w.version:
            w.refresh(engine)
    return ForecastResult(
        start_time=start_time,
        horizon=horizon if horizon is not None else t - start_time,
        series_step=series_step,
        time=np.asarray(times),
        hookload=np.asarray(hook),
        downhole_tension=np.asarray(down),
        max_downhole_tension=worst,
        max_downhole_tension_time=worst_time,
        events=events,
        limits=passes,
        steps=count,
        wall_seconds=wallclock.perf_counter() - wall,
        end_time=t,
        error=error,
    )


def _note_limits(flags: int, out: np.ndarray, limits: LoadLimits, t: float, done: set[str],
                 passes: list[LimitPass]) -> None:
    """The first pass of each limit (the core's alarm codes and wording); ``out`` a row of the record."""
    md = limits.element_md
    if flags & 1 and "SAFE WORKING LOAD" not in done:
        done.add("SAFE WORKING LOAD")
        e = int(out[kernel.REC_MAX_T_E])
        passes.append(LimitPass(t, "SAFE WORKING LOAD",
                                f"tension {out[kernel.REC_MAX_T]:.0f} N at {md[e]:.1f} m exceeds the safe working load "
                                f"{limits.safe_working_load:.0f} N"))
    if flags & 2:
        k = int(out[kernel.REC_SECTION])
        code = f"MAKE-UP TORQUE {limits.section_names[k]}"
        if code not in done:
            done.add(code)
            e = int(out[kernel.REC_TORQUE_E])
            passes.append(LimitPass(t, code, f"torque {out[kernel.REC_TORQUE]:.0f} N·m at {md[e]:.1f} m exceeds the "
                                             f"make-up torque {limits.section_limit[k]:.0f} N·m of section "
                                             f"{limits.section_names[k]}"))
    if flags & 4 and "CABLE COMPRESSION" not in done:
        done.add("CABLE COMPRESSION")
        passes.append(LimitPass(t, "CABLE COMPRESSION",
                                f"cable in compression at the cablehead: tension {out[kernel.REC_CABLE]:.0f} N"))


#: No limits watched (``project(limits=None)``) and no events (shared, never appended to).
_NO_LIMITS = LoadLimits(safe_working_load=None, section_first=np.zeros(0, dtype=np.int64),
                        section_last=np.zeros(0, dtype=np.int64), section_limit=np.zeros(0), section_names=(),
                        cablehead_element=-1, element_md=np.zeros(0))
_NO_EVENTS: list[Event] = []


def fixed_steps(start_time: float, dt: float, horizon: float) -> list[tuple[float, float]]:
    """(t_end, dt) of the ``round(horizon/dt)`` fixed steps after ``start_time`` (the live twin's grid)."""
    count = max(1, round(horizon / dt))
    return [(start_time + (k + 1) * dt, dt) for k in range(count)]


class Forecaster:
    """The live forecast: a fork of the twin's engine, ``horizon`` s ahead at the twin's ``dt``.

    >>> forecaster = Forecaster(dt=1e-3, horizon=30.0, downhole_node=downhole_node_of(scenario, engine),
    ...                         limits=LoadLimits.of(scenario, engine, safe_working_load=swl))
    >>> result = forecaster.run(core.engine.fork(), start_time=core.model_time, command=hold_command(core))
    """

    def __init__(self, *, dt: float, horizon: float, downhole_node: int, limits: LoadLimits | None = None,
                 series_step: float = SERIES_STEP) -> None:
        if not (dt > 0 and horizon > 0 and series_step > 0):
            msg = "forecaster: dt, horizon and series_step must be positive"
            raise ValueError(msg)
        self.dt = float(dt)
        self.horizon = float(horizon)
        self.downhole_node = int(downhole_node)
        self.limits = limits
        self.series_step = max(1, round(series_step / dt)) * self.dt

    def run(self, engine: Engine, *, start_time: float, command: SurfaceCommand | CommandAt) -> ForecastResult:
        """Project ``engine`` (a fork, consumed) from model time ``start_time`` under ``command``."""
        return project(engine, start_time=start_time, steps=fixed_steps(start_time, self.dt, self.horizon),
                       command=command, downhole_node=self.downhole_node, limits=self.limits,
                       series_step=self.series_step, horizon=self.horizon)


def hold_command(core: TwinCore) -> SurfaceCommand:
    """``hold`` for the live twin: the command its current inputs give, with speeds held.

    A winch velocity input is held as it is (stale rules applied, as the next step would); a
    depth counter becomes the surface speed the model has now (it would hold the surface still
    otherwise); the top-drive speed is held.
    """
    now = core.command(core.model_stamp_ns)
    if now.position is not None:
        velocity = float(core.snapshot.probe("surface").velocity)
        return SurfaceCommand(velocity=velocity, rotary_speed=now.rotary_speed)
    return SurfaceCommand(velocity=now.velocity, rotary_speed=now.rotary_speed)


# --------------------------------------------------------------------------- the live twin's background forecast


class ForecastMessages(NamedTuple):
    """How a transport builds the forecast topics' messages (the node: rclpy; a test: anything)."""

    float64: Callable[[float], Any]
    string: Callable[[str], Any]
    series: Callable[[np.ndarray, float], Any]  # values, step (s) → Float64MultiArray with label ``dt=STEP``


def forecast_messages(result: ForecastResult, make: ForecastMessages) -> list[tuple[TopicSpec, Any]]:
    """(topic, message) of one forecast, in publishing order (ros.md "Topics")."""
    return [
        (topics.FORECAST_HOOKLOAD, make.series(result.hookload, result.series_step)),
        (topics.FORECAST_DOWNHOLE_TENSION, make.series(result.downhole_tension, result.series_step)),
        (topics.FORECAST_DOWNHOLE_TENSION_MAX, make.float64(result.max_downhole_tension)),
        (topics.FORECAST_JAR_FIRE_IN, make.float64(result.jar_fire_in)),
        (topics.FORECAST_ALARMS, make.string(result.alarm_text())),
    ]


def warm_up(scenario: Scenario, dt: float) -> None:
    """First job of a worker process: one step of the scenario's engine, so that the compiled kernel is
    loaded (or compiled) before the first forecast, not during it."""
    Engine(scenario).step(dt, SurfaceCommand())


def run_job(engine: Engine, start: float, command: SurfaceCommand, node: int, swl: float | None, dt: float,
            horizon: float) -> ForecastResult:
    """One live forecast (in the worker thread or process): :class:`Forecaster` on ``engine`` (a fork)."""
    limits = LoadLimits.of(engine.scenario, engine, safe_working_load=swl)
    return Forecaster(dt=dt, horizon=horizon, downhole_node=node, limits=limits).run(
        engine, start_time=start, command=command)


class LiveForecast:
    """The node's forecast beside the live loop (``forecast_rate`` > 0, ``forecast_horizon``).

    Every ``1/rate`` s of *model* time, at a tick, :meth:`tick` forks the twin's engine (between two
    steps, in the thread that steps it: ~1 ms) and hands the fork with :func:`hold_command` of the
    current inputs to the worker, which runs the :class:`Forecaster`.  A later tick :meth:`take` s
    the finished result, with the ROS stamp of the state it started from, for the node to publish.
    A forecast still running when the next is due makes that one skipped (counted): the live loop
    never waits.  Scheduling by model time makes a sim-time run publish one forecast per ``1/rate`` s
    of its clock.

    ``worker``: ``"process"`` (the node's default) runs the forecasts in one worker process at a
    lower CPU priority (``workers.WORKER_NICE``; the fork is pickled to it, ~0.5 MB and a few ms for
    1,000 elements, in the pool's own feeder thread): the live loop shares neither the GIL nor, on a
    busy machine, its CPU priority with the forecast.  ``"thread"`` runs them in a thread of this
    process (the kernel is ``nogil``, but the forecaster's Python between steps holds the GIL, and a
    worker descheduled while it holds it delays the live loop: measured on a loaded 2-core machine,
    docs/forecast.md).
    """

    def __init__(self, scenario: Scenario, *, dt: float, rate: float, horizon: float,
                 safe_working_load: float | None = None, worker: str = "process") -> None:
        if not (rate > 0 and horizon > 0):
            msg = "LiveForecast: rate and horizon must be positive"
            raise ValueError(msg)
        if worker not in ("process", "thread"):
            msg = f"LiveForecast: worker must be 'process' or 'thread', got {worker!r}"
            raise ValueError(msg)
        self.scenario = scenario
        self.dt = float(dt)
        self.period = 1.0 / float(rate)
        self.horizon = float(horizon)
        self.safe_working_load = safe_working_load
        self.worker = worker
        self.started = 0
        self.completed = 0
        self.skipped = 0
        self.failures = 0  # forecasts that raised (``last_error`` says why); the worker goes on
        self.last_error = ""
        self.last_wall = 0.0  # s of wall time the last forecast took
        self._next = 0.0  # model time of the next forecast
        self._stamp = 0
        self._taken = True
        if worker == "process":
            import multiprocessing

            self._pool: Executor = ProcessPoolExecutor(max_workers=1, mp_context=multiprocessing.get_context("spawn"),
                                                       initializer=worker_setup)
            self._pool.submit(warm_up, scenario, self.dt)  # queued before the first forecast
        else:
            self._pool = ThreadPoolExecutor(max_workers=1, thread_name_prefix="athena-forecast")
        self._future: Future[ForecastResult] | None = None

    @classmethod
    def from_params(cls, values: Mapping[str, object], scenario: Scenario, settings: TwinSettings) -> LiveForecast | None:
        """The node's forecast from its parameters (``forecast_rate``, ``forecast_horizon``); None when off."""
        rate = float(values.get("forecast_rate", DEFAULT_RATE))  # type: ignore[arg-type]
        horizon = float(values.get("forecast_horizon", DEFAULT_HORIZON))  # type: ignore[arg-type]
        if rate <= 0.0:
            return None
        return cls(scenario, dt=settings.dt_ns / 1e9, rate=rate, horizon=horizon,
                   safe_working_load=settings.safe_working_load)

    @property
    def busy(self) -> bool:
        """A forecast is running (or finished and not yet taken)."""
        return self._future is not None and (not self._future.done() or not self._taken)

    def tick(self, core: TwinCore) -> bool:
        """Start a forecast if one is due and none is running; True when one was started."""
        now = core.model_time
        if not core.started or now < self._next - 1e-9:
            return False
        self._next = now + self.period
        if self._future is not None and not self._future.done():
            self.skipped += 1
            return False
        engine = core.engine.fork()
        node = int(getattr(core, "downhole_node", downhole_node_of(self.scenario, engine)))
        swl = core.settings.safe_working_load  # the parameter now: a run-time change counts from the next one
        self.started += 1
        self._stamp = core.model_stamp_ns
        self._taken = False
        self._future = self._pool.submit(run_job, engine, now, hold_command(core), node, swl, self.dt, self.horizon)
        return True

    def take(self) -> tuple[int, ForecastResult] | None:
        """The forecast finished since the last call: (ROS stamp of its start, result), or None."""
        future = self._future
        if future is None or self._taken or not future.done():
            return None
        self._taken = True
        try:
            result = future.result()
        except Exception as err:  # a bug must not stop the node: counted, the next one runs
            self.failures += 1
            self.last_error = f"{type(err).__name__}: {' '.join(str(err).split())}"
            return None
        self.completed += 1
        self.last_wall = result.wall_seconds
        return self._stamp, result

    def wait(self, timeout: float) -> bool:
        """Wait until the forecast started last has ended; False after ``timeout`` s (tests, shutdown)."""
        if self._future is None:
            return True
        try:
            self._future.exception(timeout)
        except FutureTimeout:
            return False
        return True

    def close(self) -> None:
        """Stop the worker now (a forecast still running, or the worker's warm-up, is abandoned).

        ProcessPoolExecutor has no terminate before Python 3.14, and its exit handler waits for the job
        at hand: the node's process did not end until its worker had finished the warm-up compile (24-54 s
        after SIGINT on a loaded 2-core machine, past the tests' 20 s stop).  The worker process is
        stopped by hand, as the calibration worker's is (twin/workers.py)."""
        stop_pool(self._pool)


def series_layout_label(step: float) -> str:
    """The ``layout.dim[0].label`` of a forecast series: ``dt=STEP`` (s; ros.md, docs/ros.md "Forecast")."""
    return f"dt={step:.9g}"


def parse_series_label(label: str) -> float:
    """The step of a forecast series from its layout label (``dt=0.1`` → 0.1); ValueError otherwise."""
    name, _, value = label.partition("=")
    if name != "dt":
        msg = f"not a forecast series label: {label!r}"
        raise ValueError(msg)
    return float(value)


def limit_summary(result: ForecastResult) -> list[dict[str, object]]:
    """The limits passed, as JSON-ready rows (time from the start and absolute)."""
    return [{"code": p.code, "time_s": p.time, "in_s": p.time - result.start_time, "detail": p.text}
            for p in result.limits]


__all__: Sequence[str] = (
    "DEFAULT_HORIZON",
    "DEFAULT_RATE",
    "ForecastResult",
    "ForecastMessages",
    "Forecaster",
    "LimitPass",
    "LiveForecast",
    "LoadLimits",
    "fixed_steps",
    "forecast_messages",
    "hold_command",
    "parse_series_label",
    "project",
    "run_job",
    "series_layout_label",
)
