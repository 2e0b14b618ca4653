"""The one driver: an engine stepped in model time, with its statistics, output cadence and events.

Every run of the model goes through :class:`Run`: ``athena simulate``
(:func:`athena_ros.simulate.simulate`, scenario profiles → commands) and the twin core
(:class:`athena_ros.twin.core.TwinCore`, live topics or a bag's inputs → commands; the live
node and ``athena replay`` both drive it).  A :class:`Run` owns

* the engine (replaced, not patched, on a re-initialisation: :meth:`Run.replace_engine`);
* model time, ``time`` (s, the end of the last step) and the step count ``steps``;
* the iteration statistics (:class:`RunStatistics`: steps, non-converged steps, the most
  iterations of a step, wall time spent stepping, events);
* the output cadence (:class:`Cadence`: one sample every ``output_interval`` of model time,
  declared once, and the last step of a run);
* the engine's events: drained with ``Engine.pop_events()`` after every step and returned with
  that step's :class:`StepResult` (those of the engine's set-up come with the first step), so
  nothing grows for the life of a long run;

and emits one stream of :class:`Sample`: the values the twin publishes (downhole tension and
torque at the engine's node points, hook load, surface torque, jar, the string profiles).  The
bag export of a simulation and the twin's messages are built from these
(:func:`athena_ros.twin.messages.sample_messages`), so live, replay, bag and CSV report the same
numbers.

What each caller keeps: the twin its clock lock, inputs, plausibility and alarms; ``simulate``
its profiles and the CSV/plot channels.  No I/O and no ROS here.
"""

from __future__ import annotations

import math
import time as wallclock
from dataclasses import dataclass
from typing import NamedTuple

import numpy as np

import athena_ros.depth as depth
from athena_ros.errors import ConvergenceError, PulledOutError
from athena_ros.model import kernel
from athena_ros.model.engine import Engine, Event, Snapshot, SurfaceCommand
from athena_ros.model.si import NS as NS  # stamps are integer ns; callers take it from here too

#: An output time counts as reached when the model is within this fraction of the step before it
#: (t ≥ t_out − CADENCE_TOLERANCE·dt): model times are sums of steps, not exact multiples.
CADENCE_TOLERANCE = 1e-6


class Cadence:
    """One output every ``interval`` s of model time, and at the last step of a run.

    The k-th output is due at the first step ending at or after ``k·interval`` (within
    :data:`CADENCE_TOLERANCE` of the step); a step longer than the interval produces one output
    and moves on to the next output time after it.  With ``interval = m·dt`` and fixed steps
    this is every m-th step (the twin's ``publish_every``).
    """

    def __init__(self, interval: float) -> None:
        if not interval > 0:
            msg = f"output interval must be positive, got {interval!r}"
            raise ValueError(msg)
        self.interval = float(interval)
        self._count = 1  # the next output is the count-th (t = 0 is output 0)

    @property
    def next_time(self) -> float:
        """Model time of the next output, s."""
        return self._count * self.interval

    def steps_to_due(self, steps: int, dt: float, most: int) -> int:
        """How many of the next ``most`` fixed steps of ``dt`` (the k-th ending at ``(steps + k)·dt``) to
        take up to and including the first with an output due (``most`` if none is), by :meth:`due`'s rule."""
        due_at = self.next_time - CADENCE_TOLERANCE * dt
        for k in range(1, most + 1):
            if (steps + k) * dt >= due_at:
                return k
        return most

    def due(self, t: float, dt: float, *, final: bool = False) -> bool:
        """Whether the step ending at ``t`` (of length ``dt``) produces an output; ``final``: the run's last."""
        slack = CADENCE_TOLERANCE * dt
        if t < self.next_time - slack:
            return final
        while self.next_time <= t + slack:
            self._count += 1
        return True


@dataclass
class RunStatistics:
    """What the steps of a run cost and how they converged."""

    steps: int = 0
    nonconverged_steps: int = 0
    max_iterations: int = 0
    step_wall_time: float = 0.0  # s, in Engine.step (failed steps included)
    events: int = 0  # engine events drained so far

    def add(self, iterations: int, converged: bool) -> None:
        self.max_iterations = max(self.max_iterations, iterations)
        if not converged:
            self.nonconverged_steps += 1


class StepResult(NamedTuple):
    """One step: model time at its end, how it converged, its events, whether an output is due.

    ``error`` is the :class:`ConvergenceError` of a step that diverged (the step counts; the
    engine's state is unusable until :meth:`Run.replace_engine`); the caller decides: ``simulate``
    raises it, the twin re-initialises.
    """

    time: float
    iterations: int
    converged: bool
    events: list[Event]
    due: bool
    error: ConvergenceError | None = None


class Sample(NamedTuple):
    """One output sample: ROS stamp (ns), model time (s), the loads the twin publishes (SI).

    ``downhole_tension`` is the tension at the downhole node's own point and ``downhole_torque``
    the bottom's torque (``Snapshot.tension_at_node`` / ``torque_at_node``, what the probes of the
    CSV report: a free bottom reads 0); ``tension``/``torque`` are the string profiles of the
    CSV (``Snapshot.tension``/``torque``, per node the element above).
    """

    stamp_ns: int
    model_time: float
    downhole_tension: float
    downhole_torque: float
    hookload: float
    surface_torque: float
    jar_state: str
    jar_force: float
    tension: np.ndarray
    torque: np.ndarray
    iterations: int
    converged: bool
    #: Where the string is (athena_ros/depth.py): the tool's current MD (``downhole/md``), m; the rest
    #: length of string in the hole, m; every node's current MD (``string/md``), m; the engine's
    #: topology version (``string/md`` is republished when it changes).
    tool_md: float = math.nan
    length_in_hole: float = math.nan
    node_md: np.ndarray | None = None
    topology_version: int = 0


def sample_of(snapshot: Snapshot, *, stamp_ns: int, model_time: float, downhole_node: int,
              node_md: np.ndarray | None = None, tool_md: float | None = None,
              length_in_hole: float = math.nan, topology_version: int = 0) -> Sample:
    """The :class:`Sample` of one snapshot (the downhole values at node points, module docstring)."""
    tension = np.asarray(snapshot.tension, dtype=float)
    torque = np.asarray(snapshot.torque, dtype=float)
    at_tension = tension if snapshot.tension_at_node is None else np.asarray(snapshot.tension_at_node, dtype=float)
    at_torque = torque if snapshot.torque_at_node is None else np.asarray(snapshot.torque_at_node, dtype=float)
    return Sample(
        stamp_ns=int(stamp_ns),
        model_time=float(model_time),
        downhole_tension=float(at_tension[downhole_node]),
        downhole_torque=float(at_torque[-1]),
        hookload=float(snapshot.hookload),
        surface_torque=float(snapshot.surface_torque),
        jar_state=str(snapshot.jar_state),
        jar_force=float(snapshot.jar_force),
        tension=tension.copy(),
        torque=torque.copy(),
        iterations=int(snapshot.iterations),
        converged=bool(snapshot.converged),
        tool_md=float(tool_md) if tool_md is not None else (math.nan if node_md is None else float(node_md[-1])),
        length_in_hole=float(length_in_hole),
        node_md=node_md,
        topology_version=int(topology_version),
    )


class Run:
    """An engine advanced step by step (module docstring).

    >>> run = Run(engine, output_interval=0.01, downhole_node=n)
    >>> result = run.step(1e-3, SurfaceCommand(velocity=-1.0))
    >>> if result.due: sample = run.sample(stamp_ns=...)
    """

    def __init__(self, engine: Engine, *, output_interval: float, downhole_node: int | None = None,
                 downhole_probe: str | None = None) -> None:
        self.engine = engine
        self.cadence = Cadence(output_interval)
        self.statistics = RunStatistics()
        self.time = 0.0
        n_nodes = depth.node_count(engine)
        #: The downhole node counted from the bottom: nodes enter and leave at the surface
        #: (payout / pull-in), so a node below the top section keeps this count.
        self._downhole_from_bottom = 0 if downhole_node is None else n_nodes - 1 - int(downhole_node)
        #: A named downhole probe follows its node (``Engine.probe_nodes``, kept current).
        self._downhole_probe = downhole_probe or None
        self._snapshot: Snapshot | None = None
        #: Steps the last :meth:`advance` took, and the pull-out it refused (None: none).
        self.advanced = 0
        self.refused: PulledOutError | None = None

    @property
    def downhole_node(self) -> int:
        """The node ``downhole/tension`` reads now (it follows the string as nodes enter at the surface)."""
        if self._downhole_probe is not None:
            node = self.engine.probe_nodes.get(self._downhole_probe)
            if node is not None:
                return int(node)
        return max(0, depth.node_count(self.engine) - 1 - self._downhole_from_bottom)

    @property
    def steps(self) -> int:
        return self.statistics.steps

    @property
    def snapshot(self) -> Snapshot:
        """The engine's :class:`Snapshot` of the current state (made once per step, when asked)."""
        if self._snapshot is None:
            self._snapshot = self.engine.snapshot()
        return self._snapshot

    def step(self, dt: float, command: SurfaceCommand, *, time: float | None = None,
             final: bool = False) -> StepResult:
        """One engine step of ``dt`` under ``command``; model time becomes ``time`` (default: + dt).

        ``final`` marks the run's last step (an output is due whatever the cadence).
        """
        stats = self.statistics
        wall = wallclock.perf_counter()
        error: ConvergenceError | None = None
        try:
            self.engine.step(dt, command)
        except ConvergenceError as err:
            error = err
        stats.step_wall_time += wallclock.perf_counter() - wall
        stats.steps += 1
        self.time = self.time + dt if time is None else float(time)
        self._snapshot = None
        due = self.cadence.due(self.time, dt, final=final)
        if error is not None:
            return StepResult(self.time, 0, False, [], due, error)
        iterations, converged = _convergence(self.engine)
        stats.add(iterations, converged)
        return StepResult(self.time, iterations, converged, self._drain(), due)

    def advance(self, dt: float, position: np.ndarray, velocity: np.ndarray, rotary: np.ndarray,
                record: np.ndarray, *, screen: tuple[np.ndarray, np.ndarray] | None = None) -> StepResult | None:
        """Up to ``len(position)`` steps of ``dt`` in compiled runs (``Engine.advance``: each step exactly
        :meth:`step`'s), stopping after the first step with an output due; None when no step was taken.

        The k-th step runs under ``position[k]``, ``velocity[k]``, ``rotary[k]`` (SurfaceCommand fields,
        NaN: not given; rotary 0: held) and ends at model time ``(steps + k + 1)·dt`` (a fixed-step run:
        the twin's clock).  ``record`` (``(len(position), kernel.REC_COLUMNS)``) receives each step's
        hook load, iterations, convergence and, with ``screen``, the twin's load screen; the engine
        stops after a step the screen flags or that did not converge, after a split or merge, and
        before a step that would pull the string out: that step is not taken and its
        :class:`PulledOutError` is left in :attr:`refused` for the caller (the engine has recorded its
        ``pulled_out`` event; the twin holds the surface, ``simulate`` ends).  :attr:`advanced` is the
        number of steps taken.  The result is that of the last step, with the
        events of all of them (in order) and ``due`` for it (no earlier one was due); a step that
        diverged is the last, with its ``error``, as :meth:`step` returns it.
        """
        stats = self.statistics
        steps = stats.steps
        m = self.cadence.steps_to_due(steps, dt, len(position))
        wall = wallclock.perf_counter()
        error: ConvergenceError | None = None
        self.refused = None
        try:
            self.engine.advance(dt, position[:m], velocity[:m], rotary[:m], record=record[:m], screen=screen)
        except ConvergenceError as err:
            error = err
        except PulledOutError as err:
            self.refused = err
        done = self.advanced = int(self.engine.advanced)
        stats.step_wall_time += wallclock.perf_counter() - wall
        if done == 0:
            return None
        stats.steps += done
        self.time = (steps + done) * dt
        self._snapshot = None
        due = self.cadence.due(self.time, dt)
        counted = done - 1 if error is not None else done
        for k in range(counted):
            stats.add(int(record[k, kernel.REC_ITER]), bool(record[k, kernel.REC_CONV]))
        if error is not None:
            return StepResult(self.time, 0, False, self._drain(), due, error)
        last = record[done - 1]
        return StepResult(self.time, int(last[kernel.REC_ITER]), bool(last[kernel.REC_CONV]), self._drain(), due)

    def sample(self, *, stamp_ns: int = 0, model_time: float | None = None) -> Sample:
        """The :class:`Sample` of the current state (``stamp_ns``: its ROS time; offline, sim time).

        From ``Engine.sample_values`` (what a sample reads, no Snapshot) unless this step's snapshot was
        made already or the engine is another kind; both give the same sample bit for bit
        (test/test_twin_runs.py).
        """
        when = self.time if model_time is None else model_time
        engine = self.engine
        if self._snapshot is None and isinstance(engine, Engine) and depth.is_moving_engine(engine):
            # the compiled engine's lean read: a Snapshot only when something else asks for one
            values = engine.sample_values()
            node_md = depth.current_node_md(engine)
            return Sample(
                stamp_ns=int(stamp_ns), model_time=float(when),
                downhole_tension=values.tension_at(self.downhole_node, engine.below_share),
                downhole_torque=values.bottom_torque, hookload=values.hookload,
                surface_torque=values.surface_torque, jar_state=values.jar_state, jar_force=values.jar_force,
                tension=values.tension, torque=values.torque, iterations=values.iterations,
                converged=values.converged, tool_md=depth.tool_md(engine, node_md),
                length_in_hole=depth.length_in_hole(engine), node_md=node_md,
                topology_version=depth.topology_version(engine))
        snapshot = self.snapshot
        node_md = depth.current_node_md(self.engine, snapshot)
        return sample_of(snapshot, stamp_ns=stamp_ns, model_time=when, downhole_node=self.downhole_node,
                         node_md=node_md, tool_md=depth.tool_md(self.engine, node_md),
                         length_in_hole=depth.length_in_hole(self.engine),
                         topology_version=depth.topology_version(self.engine))

    def replace_engine(self, engine: Engine) -> list[Event]:
        """Go on with ``engine`` (a re-initialisation); model time, statistics and cadence carry on.

        Returns the new engine's events so far (its set-up), drained like a step's.
        """
        self.engine = engine
        self._snapshot = None
        return self._drain()

    def _drain(self) -> list[Event]:
        events = list(self.engine.pop_events())
        self.statistics.events += len(events)
        return events


def _convergence(engine: Engine) -> tuple[int, bool]:
    """Iterations and convergence of the engine's last step.

    An engine that reports them directly (``Engine.iterations`` / ``converged``, the compiled
    engine: its ``state`` is a copy built on demand) is asked for them; else ``Engine.state``.
    """
    iterations = getattr(engine, "iterations", None)
    converged = getattr(engine, "converged", None)
    if iterations is not None and converged is not None:
        return int(iterations), bool(converged)
    state = engine.state
    return int(state.iterations), bool(state.converged)
