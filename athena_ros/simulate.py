"""Offline runs: drive the engine through a scenario's surface motion and collect the outputs.

``simulate(scenario)`` steps :class:`~athena_ros.model.engine.Engine` over the
scenario's timeline (:mod:`athena_ros.model.timeline`) and samples the model
at the output interval into a :class:`SimulationResult`: SI channels named
``PROBE.QUANTITY`` (quantities ``tension``, ``torque``, ``displacement``,
``velocity``, ``rpm``, ``normal_force``, ``stuck``) and the global channels
``hookload``, ``surface_torque``, ``jar.state``, ``jar.force``,
``jar.position``, ``max_tension``, ``max_tension_md``, ``max_torque``,
``max_torque_md``, ``stuck_nodes``, ``iterations``, ``converged`` and, per section,
``buckling.SECTION`` (0 none, 1 sinusoidal, 2 helical: the worst over the
section's nodes; SECTION is its name or ``KIND_INDEX``).  The first
sample is the initial state at t = 0, before any motion acts.

A position profile is commanded as such; a velocity profile is commanded as
its exact integral (so a velocity step at t = 0 moves the surface by V·dt in
the first step, as a winch would).  The channel ``rpm`` is the node's rotary
speed in revolutions per minute (the one non-SI channel, as scenario.md
names it).
"""

from __future__ import annotations

import math
import time as wallclock
from collections.abc import Callable
from dataclasses import dataclass, field

import numpy as np
from numpy.typing import NDArray

import athena_ros.depth as depth
from athena_ros.errors import PulledOutError
from athena_ros.model.config import Scenario
from athena_ros.model.engine import Engine, Event, Snapshot, SurfaceCommand
from athena_ros.model.timeline import profile_integral, profile_value, step_times
from athena_ros.run import NS, Run, Sample

FloatArray = NDArray[np.float64]

#: Half-width of the central difference that estimates a position profile's velocity, s.
VELOCITY_DIFFERENCE_STEP = 1e-6
#: The engine event of a string pulled out past its top section's length: the run ends there.
PULLED_OUT = "pulled_out"
#: A step ending within this fraction of its dt after ``simulate(start_time=...)`` is before the start.
START_SLACK = 1e-9
#: Wall-clock seconds between ``progress`` calls.
PROGRESS_INTERVAL = 0.2

#: rad/s → rev/min: one revolution is 2π rad, one minute 60 s (exact).
RAD_PER_S_TO_RPM = 60.0 / (2.0 * math.pi)

PROBE_QUANTITIES = ("tension", "torque", "displacement", "velocity", "rpm", "normal_force", "stuck")
GLOBAL_CHANNELS = (
    "hookload",
    "surface_torque",
    "jar.state",
    "jar.force",
    "jar.position",
    "max_tension",
    "max_tension_md",
    "max_torque",
    "max_torque_md",
    "stuck_nodes",
    "iterations",
    "converged",
)


@dataclass(eq=False)
class SimulationResult:
    """Sampled outputs of one run (SI).  ``result["surface.tension"]`` is a numpy array."""

    scenario: Scenario
    time: FloatArray
    channels: dict[str, NDArray]  # type: ignore[type-arg]
    probe_names: tuple[str, ...]
    probe_md: dict[str, float]
    node_md: FloatArray  # every node's MD at t = 0, m
    tension_profile: FloatArray  # (samples, nodes) N; NaN past a sample's last node (the node count changes)
    torque_profile: FloatArray  # (samples, nodes) N·m; as tension_profile
    surface_velocity: FloatArray  # commanded at each sample, m/s
    surface_rotary_speed: FloatArray  # commanded at each sample, rad/s
    events: list[Event] = field(default_factory=list)
    #: The twin's ``downhole/tension`` and ``downhole/torque`` at each sample (run.Sample: node points).
    downhole_node: int = 0
    downhole_tension: FloatArray = field(default_factory=lambda: np.zeros(0))
    downhole_torque: FloatArray = field(default_factory=lambda: np.zeros(0))
    steps: int = 0
    wall_seconds: float = 0.0
    nonconverged_steps: int = 0
    max_iterations: int = 0
    warnings: list[str] = field(default_factory=list)
    #: Where the string is at each sample (athena_ros/depth.py), m: ``PROBE.md`` for every probe,
    #: ``length_in_hole`` and ``tool_md`` (kept apart from ``channels``: the golden outputs' key set).
    depth: dict[str, FloatArray] = field(default_factory=dict)
    #: (samples, nodes) every node's current MD, m, NaN past a sample's last node; and the node count.
    node_md_profile: FloatArray = field(default_factory=lambda: np.zeros((0, 0)))
    node_count: NDArray[np.int64] = field(default_factory=lambda: np.zeros(0, dtype=np.int64))
    #: The engine's topology version at each sample (it changes when nodes enter or leave at the surface).
    topology_version: NDArray[np.int64] = field(default_factory=lambda: np.zeros(0, dtype=np.int64))

    def __getitem__(self, name: str) -> NDArray:  # type: ignore[type-arg]
        try:
            return self.channels[name]
        except KeyError:
            if name in self.depth:
                return self.depth[name]
            known = ", ".join([*self.channels, *self.depth])
            raise KeyError(f"no channel {name!r}; channels are: {known}") from None

    def profile(self, k: int) -> tuple[FloatArray, FloatArray, FloatArray]:
        """Sample ``k``'s (node MD, tension, torque) along the string, its own nodes only."""
        n = int(self.node_count[k]) if self.node_count.size else self.tension_profile.shape[1]
        md = self.node_md_profile[k, :n] if self.node_md_profile.size else self.node_md
        return md, self.tension_profile[k, :n], self.torque_profile[k, :n]

    @property
    def real_time_factor(self) -> float:
        """Simulated seconds per wall-clock second."""
        return float(self.time[-1]) / self.wall_seconds if self.wall_seconds > 0 else math.inf


class _Sampler:
    """Collects each sample's values as it comes (probes read at their node *then*: nodes enter at the
    surface, so indices shift); turned into arrays once at the end."""

    def __init__(self, probe_names: tuple[str, ...], sections: dict[str, slice], fixed: dict[str, float]) -> None:
        self.probe_names = probe_names
        self.sections = sections
        self.fixed = fixed  # md probes: name → depth in the hole
        self.rows: list[Snapshot] = []
        self.readings: list[dict[str, depth.ProbeReading]] = []
        self.node_md: list[FloatArray] = []
        self.length_in_hole: list[float] = []
        self.tool_md: list[float] = []
        self.topology_version: list[int] = []
        self.buckling: list[dict[str, int]] = []
        self.velocity: list[float] = []
        self.rotary: list[float] = []
        self.downhole_tension: list[float] = []
        self.downhole_torque: list[float] = []

    def add(self, snap: Snapshot, sample: Sample, velocity: float, rotary: float, sections: dict[str, slice]) -> None:
        node_md = sample.node_md if sample.node_md is not None else np.zeros(0)
        self.rows.append(snap)
        self.readings.append(depth.read_probes(snap, node_md, snap.probe_nodes, self.fixed))
        self.node_md.append(node_md)
        self.length_in_hole.append(sample.length_in_hole)
        self.tool_md.append(sample.tool_md)
        self.topology_version.append(sample.topology_version)
        self.buckling.append({label: int(snap.buckling[nodes].max()) if snap.buckling[nodes].size else 0
                              for label, nodes in sections.items()})
        self.velocity.append(velocity)
        self.rotary.append(rotary)
        self.downhole_tension.append(sample.downhole_tension)
        self.downhole_torque.append(sample.downhole_torque)

    def channels(self) -> dict[str, NDArray]:  # type: ignore[type-arg]
        rows = self.rows
        out: dict[str, NDArray] = {}  # type: ignore[type-arg]
        for name in self.probe_names:
            values = [r[name].values for r in self.readings]  # what each probe reports: depth.read_probes
            out[f"{name}.tension"] = np.array([v.tension for v in values])
            out[f"{name}.torque"] = np.array([v.torque for v in values])
            out[f"{name}.displacement"] = np.array([v.displacement for v in values])
            out[f"{name}.velocity"] = np.array([v.velocity for v in values])
            out[f"{name}.rpm"] = np.array([v.rotary_speed for v in values]) * RAD_PER_S_TO_RPM
            out[f"{name}.normal_force"] = np.array([v.normal_force for v in values])
            if name in self.fixed:  # empty (NaN) while no string is at the probe's depth
                out[f"{name}.stuck"] = np.array([float(v.stuck) if r[name].present else math.nan
                                                 for v, r in zip(values, self.readings, strict=True)])
            else:
                out[f"{name}.stuck"] = np.array([int(v.stuck) for v in values])
        out["hookload"] = np.array([r.hookload for r in rows])
        out["surface_torque"] = np.array([r.surface_torque for r in rows])
        out["jar.state"] = np.array([r.jar_state for r in rows])
        out["jar.force"] = np.array([r.jar_force for r in rows])
        out["jar.position"] = np.array([r.jar_position for r in rows])
        out["max_tension"] = np.array([r.max_tension for r in rows])
        out["max_tension_md"] = np.array([r.max_tension_md for r in rows])
        out["max_torque"] = np.array([r.max_torque for r in rows])
        out["max_torque_md"] = np.array([r.max_torque_md for r in rows])
        out["stuck_nodes"] = np.array([r.stuck_nodes for r in rows])
        out["iterations"] = np.array([r.iterations for r in rows])
        out["converged"] = np.array([int(r.converged) for r in rows])
        for label in self.sections:
            out[f"buckling.{label}"] = np.array([b.get(label, 0) for b in self.buckling])
        return out

    def depth_channels(self) -> dict[str, FloatArray]:
        """``PROBE.md`` (where each probe is in the hole), ``length_in_hole`` and ``tool_md``, m."""
        out: dict[str, FloatArray] = {}
        for name in self.probe_names:
            out[f"{name}.md"] = np.array([r[name].md for r in self.readings], dtype=float)
        out["length_in_hole"] = np.array(self.length_in_hole, dtype=float)
        out["tool_md"] = np.array(self.tool_md, dtype=float)
        return out


class _SectionNodes:
    """``Engine.section_nodes()``, asked again only when the topology version changes (nodes entered or left)."""

    def __init__(self, engine: Engine) -> None:
        self.engine = engine
        self.version = depth.topology_version(engine)
        self.nodes = engine.section_nodes()

    def now(self, sample: Sample) -> dict[str, slice]:
        if sample.topology_version != self.version:
            self.version, self.nodes = sample.topology_version, self.engine.section_nodes()
        return self.nodes


def padded(rows: list[FloatArray]) -> FloatArray:
    """Rows of (possibly) different lengths as one (samples, most nodes) array, NaN past each row's end."""
    width = max((np.asarray(r).size for r in rows), default=0)
    out = np.full((len(rows), width), math.nan)
    for k, row in enumerate(rows):
        values = np.asarray(row, dtype=float)
        out[k, : values.size] = values
    return out


def surface_command(scenario: Scenario, t: float) -> SurfaceCommand:
    """The surface command at time t from the scenario's profiles."""
    surface = scenario.surface
    position: float | None = None
    if surface.position is not None:
        position = profile_value(surface.position, t) - profile_value(surface.position, 0.0)
    elif surface.velocity is not None:
        position = profile_integral(surface.velocity, t)
    rotary = profile_value(surface.rotary_speed, t) if surface.rotary_speed is not None else None
    return SurfaceCommand(position=position, rotary_speed=rotary)


def simulate(
    scenario: Scenario,
    *,
    progress: Callable[[float, float], None] | None = None,
    engine: Engine | None = None,
    start_time: float = 0.0,
) -> SimulationResult:
    """Run ``scenario`` from t = 0 to its duration; ``progress(t, duration)`` is called now and then.

    ``start_time`` > 0: ``engine`` is already at model time ``start_time`` (a fork of a run of the same steps,
    ``athena forecast``): the run goes on from there over the steps that end after it, the first
    sample is the state at ``start_time`` and the samples after it fall where the whole run's do.

    The stepping, cadence, statistics and events are :class:`athena_ros.run.Run`'s (the twin's too).
    """
    engine = engine or Engine(scenario)
    solver = scenario.solver
    interval = solver.output_interval or solver.dt
    probe_names = tuple(engine.probe_nodes)
    sampler = _Sampler(probe_names, engine.section_nodes(), depth.md_probes(scenario))
    velocity_profile = scenario.surface.velocity
    position_profile = scenario.surface.position
    run = Run(engine, output_interval=interval, downhole_node=depth.downhole_node(scenario, engine))

    def commanded_velocity(t: float) -> float:
        if velocity_profile is not None:
            return profile_value(velocity_profile, t)
        if position_profile is not None:
            h = VELOCITY_DIFFERENCE_STEP
            return (profile_value(position_profile, t + h) - profile_value(position_profile, max(t - h, 0.0))) / (
                t + h - max(t - h, 0.0)
            )
        return 0.0

    def commanded_rotary(t: float) -> float:
        return profile_value(scenario.surface.rotary_speed, t) if scenario.surface.rotary_speed else 0.0

    sections = _SectionNodes(engine)

    def record(t: float) -> None:
        sample = run.sample(stamp_ns=round(t * NS), model_time=t)
        sampler.add(run.snapshot, sample, commanded_velocity(t), commanded_rotary(t), sections.now(sample))

    record(start_time)
    if start_time > 0.0:
        run.cadence.due(start_time, solver.dt)  # the next sample after it, on the whole run's grid
    events: list[Event] = []
    start = wallclock.perf_counter()
    last_report = start
    for t, dt in step_times(solver):
        if t <= start_time + START_SLACK * dt:
            continue
        final = t >= solver.duration and t > sampler.rows[-1].time
        try:
            step = run.step(dt, surface_command(scenario, t), time=t, final=final)
        except PulledOutError:
            # The engine refused a step that would pull the string out past its top section
            # (model.md §8): the run ends at the last state in the hole, its outputs complete to there,
            # with the ``pulled_out`` event and a warning (a user's job ending, not a failure: exit 0).
            events.extend(run.engine.pop_events())
            if sampler.rows[-1].time < run.time:
                record(run.time)
            break
        if step.error is not None:
            raise step.error
        events.extend(step.events)
        if step.due:
            record(t)
        if progress is not None:
            now = wallclock.perf_counter()
            if now - last_report > PROGRESS_INTERVAL:
                progress(t, solver.duration)
                last_report = now
    wall = wallclock.perf_counter() - start
    if progress is not None:
        progress(solver.duration, solver.duration)

    rows = sampler.rows
    stats = run.statistics
    warnings = [f"the string was pulled out of the hole at t = {e.time:.6g} s ({e.detail}): the run ends there"
                for e in events if e.kind == PULLED_OUT]
    if stats.nonconverged_steps:
        warnings.append(
            f"{stats.nonconverged_steps} of {stats.steps} steps did not converge within {solver.max_iterations} "
            f"iterations (tolerance {solver.tolerance:g} m); see the 'iterations' and 'converged' channels"
        )
    return SimulationResult(
        scenario=scenario,
        time=np.array([r.time for r in rows]),
        channels=sampler.channels(),
        probe_names=probe_names,
        probe_md={name: float(reading.md) for name, reading in sampler.readings[0].items()},
        node_md=np.asarray(sampler.node_md[0], dtype=float).copy(),
        tension_profile=padded([r.tension for r in rows]),
        torque_profile=padded([r.torque for r in rows]),
        surface_velocity=np.array(sampler.velocity),
        surface_rotary_speed=np.array(sampler.rotary),
        events=events,
        downhole_node=run.downhole_node,
        downhole_tension=np.array(sampler.downhole_tension),
        downhole_torque=np.array(sampler.downhole_torque),
        steps=stats.steps,
        wall_seconds=wall,
        nonconverged_steps=stats.nonconverged_steps,
        max_iterations=stats.max_iterations,
        warnings=warnings,
        depth=sampler.depth_channels(),
        node_md_profile=padded(sampler.node_md),
        node_count=np.array([np.asarray(m).size for m in sampler.node_md], dtype=np.int64),
        topology_version=np.array(sampler.topology_version, dtype=np.int64),
    )
