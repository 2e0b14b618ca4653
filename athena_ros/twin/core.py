"""The twin core: the engine in fixed steps locked to a clock, with inputs, alarms and diagnostics.

No rclpy here.  The live node (:mod:`athena_ros.ros.node`) and the offline
replay (:mod:`athena_ros.replay`) drive this same object, so a bag fed
through the node with sim time and through ``athena replay`` gives the same
predictions.  The engine itself is stepped by the one driver, :class:`athena_ros.run.Run`
(as ``athena simulate`` steps it): model steps, iteration statistics (every
completed step counts, an implausible one too), the output cadence (every
``publish_every``-th step) and the engine's events (returned with each step)
are the run's; this core adds the clock lock, inputs, plausibility and alarms.
The rules it implements are written down in ``docs/ros.md``:

Time.  All times are integer nanoseconds of the ROS clock.  :meth:`TwinCore.start`
pins model time 0 to a clock time ``t0``; step k of the model ends at ROS
time ``t0 + offset + k·dt``.  :meth:`TwinCore.advance_to` takes fixed steps
of ``dt`` while the next step's end is not later than the clock, so after it
the model trails the clock by less than one step.  Model time is never
dropped silently: if, before stepping, the model trails the clock by more than
``max_lag`` (a slow machine, a long pause), the whole steps of the lag are
skipped (``offset`` grows by them; the engine state is held), and the skip is
counted as an overrun, added to ``skipped_time`` and raised as an alarm.

Inputs.  A received value takes effect for the steps that start at or after
its stamp (the clock time at which it was received; bag time in replay), so
the order of inputs and steps is the same live and offline.  A value that is
NaN, infinite or beyond :class:`InputLimits` is rejected, counted and
reported, and never reaches the engine.

Plausibility (jumps).  A motion reading is also compared with the last
reading accepted on its topic: the change over the time between them (taken
as at least ``InputLimits.jump_interval``, so that a burst bunched by the
transport is not mistaken for a jump) may not imply a surface speed beyond
``InputLimits.velocity`` (depth counter), a surface acceleration beyond
``InputLimits.acceleration`` (winch velocity) or an angular acceleration
beyond ``InputLimits.rotary_acceleration`` (top-drive speed).  A reading that
does is rejected like a bad value and the last good command is held; the next
plausible reading is accepted as usual.  ``InputLimits.reanchor_readings``
consecutive rejected readings that are plausible among themselves (each
against the one before it) re-anchor the input at the new level: a depth
counter that was reset is re-referenced so that the surface does not jump
(the motion during the rejected readings is lost, not replayed as a jump); a
velocity or rotary speed takes the new level.  The first reading of a topic
has nothing to be compared with (the twin may start during a move).

Model plausibility.  After every step the element tensions are compared with
a multiple (``breaking_load_factor``) of each section's estimated breaking
load (steel area × :data:`YIELD_STRESS`), and tension, torque and hook load
must be finite.  A state that fails is never published: it raises the
``MODEL IMPLAUSIBLE`` alarm, an ERROR in ``/diagnostics`` and the engine is
re-initialised (at rest) under the current inputs, as after a divergence.

Memory.  Nothing grows for the life of the twin: the engine's event list is
drained after every step into a bounded deque, pending inputs are coalesced
when the model does not advance, and with ``max_pending`` set (the live node)
samples and alarm lines not collected in time are dropped and counted.

Stale inputs.  An input whose last valid value is older than
``input_timeout`` is stale (WARN); older than ``stale_error_factor`` ×
``input_timeout`` it is ERROR.  The alarm line is debounced: it is raised
once per stale spell (and once more on escalation to ERROR); a message ends
the alarm at once after an outage of at least ``alarm_clear_hold``, but after
a shorter stale spell only once the input has stayed fresh for
``alarm_clear_hold`` (an ``input_timeout`` below the input's period would
otherwise make it flap at the input rate).  That case is also diagnosed: the
median interval of the last messages above ``input_timeout`` raises
``INPUT TIMEOUT <topic>`` and an ERROR on the input.  A stale winch velocity is replaced by 0 (the
surface is held where it is: we no longer know the motion, and integrating an
old speed would walk the string away); a stale depth counter is held (same
effect); a stale top-drive speed is held at its last value (a false stop
would inject a torsional transient that did not happen).  Measurements
(hook load, torque) are only compared, so they are flagged and never fed.

Alarms (lines on ``alarms``): torque above a section's make-up torque; the
cable in compression at the cablehead; tension above the safe working load;
solver non-convergence or divergence (the engine is then rebuilt from its
initial state and the run goes on); a stale input; a rejected input; an
overrun.  A line is sent when a condition starts and when it has been clear
for ``alarm_clear_hold`` seconds of model time.
"""

from __future__ import annotations

import dataclasses
import enum
import functools
import math
import time
from collections import deque
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass, field
from typing import NamedTuple

import numpy as np

import athena_ros.depth as depth
from athena_ros import limits
from athena_ros.errors import ConvergenceError, InputError, PulledOutError
from athena_ros.model import kernel, si
from athena_ros.model.config import Scenario, SectionKind
from athena_ros.model.engine import Engine, Event, Snapshot, SurfaceCommand
from athena_ros.run import NS, Cadence, Run, Sample, StepResult
from athena_ros.twin import fastcheck, topics
from athena_ros.twin.calibration import CalibrationSettings, Estimate, LiveCalibrator, applicable, friction_with
from athena_ros.twin.depth import (
    PULLED_OUT,
    DepthAlarms,
    DepthAlarmSettings,
    node_caches,
    payout,
    surface_position,
    topology_changed,
)
from athena_ros.twin.diagnostics import DiagnosticEntry
from athena_ros.twin.residuals import Residual, ResidualSettings, ResidualTracker
from athena_ros.twin.topics import TopicSpec

OK, WARN, ERROR, STALE = 0, 1, 2, 3
_LEVEL_NAMES = {OK: "OK", WARN: "WARN", ERROR: "ERROR", STALE: "STALE"}

# --------------------------------------------------------------------------- settings


class InputKind(enum.Enum):
    WINCH_VELOCITY = "surface/winch/velocity"
    WINCH_POSITION = "surface/winch/position"
    TOP_DRIVE_SPEED = "surface/top_drive/speed"
    HOOKLOAD = "surface/hookload"
    TORQUE = "surface/torque"

    @property
    def topic(self) -> TopicSpec:
        return _INPUT_TOPICS[self]

    @property
    def drives_model(self) -> bool:
        return self in _DRIVES_MODEL


#: Each input's topic, and the inputs that drive the model (the others are measurements): looked up at
#: every step and tick, so kept as plain tables rather than found through ``topics.BY_NAME``.
_INPUT_TOPICS = {kind: topics.BY_NAME[kind.value] for kind in InputKind}
_DRIVES_MODEL = frozenset(kind for kind in InputKind if _INPUT_TOPICS[kind].role is topics.Role.INPUT)


#: Yield stress used to estimate a section's breaking load, Pa: 135 ksi, API grade S-135, the
#: strongest common drill-pipe steel.  For a cable the "steel area" is its whole cross-section,
#: which over-estimates a 0.464 in cable (≈ 102 kN against ≈ 80 kN rated): an upper estimate,
#: as a plausibility limit should be.
YIELD_STRESS = 135e3 * si.PSI


@dataclass(frozen=True, kw_only=True)
class InputLimits:
    """The believable range of each input (SI); beyond it a value is rejected.

    Magnitudes (the surface-equipment bounds are those of :mod:`athena_ros.limits`, shared
    with the scenario loader):

    * winch speed ``velocity`` 30 m/s (``MAX_SURFACE_SPEED``, ≈ 5,900 ft/min; real winches and
      injectors stay under ~5 m/s)
    * depth counter 20,000 m (deeper than any well)
    * top-drive speed ``rotary_speed`` 62.8 rad/s (``MAX_ROTARY_SPEED``, 600 RPM; top drives
      stay under ~300 RPM)
    * hook load 10 MN (≈ 2.2 Mlbf) and surface torque 1 MN·m (≈ 740 kft·lbf), as measured

    Jumps between a motion reading and the last accepted one (see the module docstring):

    * the depth counter may not imply a speed beyond ``velocity``;
    * the winch velocity may not change faster than ``acceleration``, 3 g
      (``MAX_SURFACE_ACCELERATION``; a winch drum or injector reaches well under 1 g);
    * the top-drive speed may not change faster than ``rotary_acceleration``, 300 rad/s²
      (0 → 100 RPM in 35 ms; a top drive takes seconds);
    * time differences count as at least ``jump_interval`` (0.1 s): live stamps are reception
      times, and a burst sent 20 ms apart may arrive within a millisecond;
    * ``reanchor_readings`` (5) consecutive rejected readings consistent among themselves
      re-anchor the input at the new level (a depth counter reset).

    The depth counter gets no acceleration test: second differences of a counter with 1 cm
    resolution read at 50 Hz are already 25 m/s² of noise.
    """

    velocity: float = limits.MAX_SURFACE_SPEED
    acceleration: float = limits.MAX_SURFACE_ACCELERATION
    position: float = 20_000.0
    rotary_speed: float = limits.MAX_ROTARY_SPEED
    rotary_acceleration: float = 300.0
    hookload: float = 1.0e7
    torque: float = 1.0e6
    jump_interval: float = 0.1
    reanchor_readings: int = 5

    def __post_init__(self) -> None:
        rates = (self.velocity, self.acceleration, self.position, self.rotary_speed, self.rotary_acceleration,
                 self.hookload, self.torque, self.jump_interval)
        if not all(math.isfinite(x) and x > 0 for x in rates):
            raise InputError("input limits: every limit must be a positive finite number")
        if self.reanchor_readings < 2:
            raise InputError("input limits: reanchor_readings must be at least 2")

    def limit(self, kind: InputKind) -> float:
        return {
            InputKind.WINCH_VELOCITY: self.velocity,
            InputKind.WINCH_POSITION: self.position,
            InputKind.TOP_DRIVE_SPEED: self.rotary_speed,
            InputKind.HOOKLOAD: self.hookload,
            InputKind.TORQUE: self.torque,
        }[kind]

    def rate_limit(self, kind: InputKind) -> tuple[float, str, str] | None:
        """(limit, what it limits, unit) of the change of a motion input; None for measurements."""
        return {
            InputKind.WINCH_POSITION: (self.velocity, "surface speed", "m/s"),
            InputKind.WINCH_VELOCITY: (self.acceleration, "surface acceleration", "m/s²"),
            InputKind.TOP_DRIVE_SPEED: (self.rotary_acceleration, "top-drive acceleration", "rad/s²"),
        }.get(kind)


@dataclass(frozen=True, kw_only=True)
class TwinSettings:
    """How the twin runs (the node's parameters, ros.md "Parameters"); SI.

    ``publish_interval`` is the model time between output samples (1 /
    ``publish_rate``), rounded to a whole number of steps.  ``downhole_probe``
    empty means :func:`athena_ros.depth.downhole_node` (the top of the first tool-like section).  ``safe_working_load`` None
    switches that alarm off.  ``breaking_load_factor``: a tension beyond this
    multiple of a section's estimated breaking load is an implausible model
    state.  ``max_pending`` bounds the samples and alarm lines kept for
    :meth:`TwinCore.pop_samples` / :meth:`TwinCore.pop_alarms` (the oldest are
    dropped and counted); None (offline replay) keeps them all.
    """

    dt: float
    publish_interval: float = 0.02
    input_timeout: float = 1.0
    stale_error_factor: float = 5.0
    max_lag: float = 0.5
    downhole_probe: str = ""
    safe_working_load: float | None = None
    alarm_clear_hold: float = 1.0
    breaking_load_factor: float = 3.0
    max_pending: int | None = None
    limits: InputLimits = field(default_factory=InputLimits)
    #: Tool near TD / near the surface: the alarm distances (:mod:`athena_ros.twin.depth`).
    depth_alarms: DepthAlarmSettings = field(default_factory=DepthAlarmSettings)
    #: Measured vs predicted: deviation thresholds and hold (:mod:`athena_ros.twin.residuals`).
    residuals: ResidualSettings = field(default_factory=ResidualSettings)
    #: Live calibration: rolling friction estimate (:mod:`athena_ros.twin.calibration`; window 0 = off).
    calibration: CalibrationSettings = field(default_factory=CalibrationSettings)

    def __post_init__(self) -> None:
        checks = [
            (self.dt > 0 and math.isfinite(self.dt), "dt must be a positive number of seconds"),
            (self.publish_interval > 0, "publish_interval must be positive"),
            (self.input_timeout > 0, "input_timeout must be positive"),
            (self.stale_error_factor >= 1, "stale_error_factor must be at least 1"),
            (self.max_lag >= 2 * self.dt, "max_lag must be at least 2 dt (else every step would be skipped)"),
            (self.safe_working_load is None or self.safe_working_load > 0, "safe_working_load must be > 0"),
            (self.breaking_load_factor > 1, "breaking_load_factor must be above 1"),
            (self.max_pending is None or self.max_pending >= 16, "max_pending must be at least 16"),
        ]
        for ok, text in checks:
            if not ok:
                raise InputError(f"twin settings: {text}")

    @property
    def dt_ns(self) -> int:
        return max(1, round(self.dt * NS))

    @property
    def publish_every(self) -> int:
        """Steps between output samples (at least 1)."""
        return max(1, round(self.publish_interval / (self.dt_ns / NS)))


EngineFactory = Callable[[Scenario], Engine]


# --------------------------------------------------------------------------- geometry helpers


def section_node_ranges(scenario: Scenario, node_md: np.ndarray) -> list[tuple[int, int]]:
    """First and last node index of each section (nodes at both of its ends), top to bottom."""
    ranges = []
    top = 0.0
    for section in scenario.string:
        bottom = top + section.length
        first = int(np.argmin(np.abs(node_md - top)))
        last = int(np.argmin(np.abs(node_md - bottom)))
        ranges.append((first, last))
        top = bottom
    return ranges


def cablehead_node(scenario: Scenario, node_md: np.ndarray) -> int | None:
    """The node at the bottom of the cable (top of the first section below a cable), if any."""
    md = 0.0
    seen_cable = False
    for section in scenario.string:
        if section.kind is SectionKind.CABLE:
            seen_cable = True
            md += section.length
            continue
        return int(np.argmin(np.abs(node_md - md))) if seen_cable else None
    return None


# --------------------------------------------------------------------------- records


class AlarmEvent(NamedTuple):
    """An alarm line: ``raised`` True when the condition starts, False when it clears."""

    stamp_ns: int
    code: str
    raised: bool
    text: str

    @property
    def line(self) -> str:
        head = "ALARM" if self.raised else "CLEARED"
        return f"{head} {self.code}: {self.text}"


class Rejection(NamedTuple):
    kind: InputKind
    value: float
    reason: str


class AdvanceReport(NamedTuple):
    steps: int
    skipped_ns: int
    lag_ns: int


class _Pending(NamedTuple):
    """An accepted input waiting for the step that starts at or after ``stamp_ns``."""

    stamp_ns: int
    kind: InputKind
    value: float
    reanchor: bool


#: Seconds per microsecond (the ``*_us`` diagnostics).
US = 1e-6
#: Floor of an element's steel area, m² (a zero-area element would have no breaking load).
MIN_STEEL_AREA = 1e-12
#: Inter-arrival intervals kept per input to measure its period (median).
PERIOD_WINDOW = 16
#: Intervals needed before the period is compared with ``input_timeout``.
PERIOD_MIN_SAMPLES = 8
#: Pending inputs beyond which they are coalesced (the model is not advancing: no /clock, a stall).
MAX_PENDING_INPUTS = 1024
#: Engine events kept for inspection (the engine's own list is drained after every step).
RECENT_EVENTS = 256
#: The most steps :meth:`TwinCore._advance_run` takes in one compiled run (Engine.advance): a live tick is
#: a few steps and a replay's runs end at every output sample, so this only bounds a catch-up.
MAX_RUN_STEPS = 64
#: How long (model time) the model status stays ERROR after a re-initialisation, s.
MODEL_ERROR_HOLD = 10.0
#: Alarm codes (prefixes) that are conditions set and cleared explicitly, never by the hold time.
HELD_ALARMS = ("STALE INPUT ", "INPUT TIMEOUT ", "NO CLOCK", "REAL TIME", "DEVIATION ")
#: The measured inputs and the residual signal each is (:mod:`athena_ros.twin.residuals`).
_RESIDUAL_SIGNAL = {InputKind.HOOKLOAD: "hookload", InputKind.TORQUE: "torque"}


@dataclass
class _Input:
    """Mutable bookkeeping of one input channel (internal)."""

    kind: InputKind
    value: float | None = None  # the value the model uses now (applied)
    stamp_ns: int | None = None  # when it took effect
    received: int = 0
    rejected: int = 0
    dropped: int = 0
    reanchors: int = 0
    last_rejection: str = ""
    rejecting: bool = False  # the latest reading was rejected
    level: int = OK  # by age
    # plausibility: the last accepted reading (receive order) and the current streak of rejected ones
    good: tuple[float, int | None] | None = None
    candidate: tuple[float, int | None] | None = None
    streak: int = 0
    # period measurement
    last_arrival_ns: int | None = None
    intervals: deque[int] = field(default_factory=lambda: deque(maxlen=PERIOD_WINDOW))
    period_too_long: bool = False
    # stale alarm (debounced)
    alarm_level: int = OK
    stale_since_ns: int | None = None
    clear_due_ns: int | None = None

    @property
    def period_s(self) -> float | None:
        """Median interval between the last messages, s (None until enough of them)."""
        if len(self.intervals) < PERIOD_MIN_SAMPLES:
            return None
        return float(sorted(self.intervals)[len(self.intervals) // 2]) / NS


@dataclass
class _Alarm:
    text: str
    last_active_ns: int


# --------------------------------------------------------------------------- the core


class TwinCore:
    """The engine advanced in fixed steps up to a clock, fed by validated inputs.

    >>> core = TwinCore(scenario, TwinSettings(dt=1e-3))
    >>> core.start(t0_ns)
    >>> core.receive(InputKind.WINCH_VELOCITY, -1.5, stamp_ns)
    >>> core.advance_to(clock_ns); samples = core.pop_samples(); alarms = core.pop_alarms()
    """

    def __init__(
        self,
        scenario: Scenario,
        settings: TwinSettings,
        *,
        engine_factory: EngineFactory = Engine,
    ) -> None:
        self.scenario = scenario
        self._settings = settings
        self._factory = engine_factory
        engine = engine_factory(scenario)
        self.node_md = np.asarray(engine.node_md, dtype=float).copy()
        self.probe_nodes = dict(engine.probe_nodes)
        if settings.downhole_probe:
            if settings.downhole_probe not in self.probe_nodes:
                names = ", ".join(sorted(self.probe_nodes))
                msg = f"downhole_probe {settings.downhole_probe!r} is not a probe of the scenario (probes: {names})"
                raise InputError(msg)
            downhole = self.probe_nodes[settings.downhole_probe]
        else:
            downhole = depth.downhole_node(scenario, engine)
        self.bottom_node = int(self.node_md.size - 1)
        caches = node_caches(scenario, engine)  # twin/depth.py: refreshed when nodes enter or leave
        self._sections, self._cablehead, self._topology = caches.sections, caches.cablehead, caches.topology_version
        self._depth_alarms = DepthAlarms(scenario.well.depth)
        self._dt_ns = settings.dt_ns
        self._dt = self._dt_ns / NS
        self._t0_ns: int | None = None
        self._offset_ns = 0
        self._inputs = {kind: _Input(kind) for kind in InputKind}
        self._pending: list[_Pending] = []
        self._axial_mode = InputKind.WINCH_VELOCITY
        self._position_offset = 0.0
        self._samples: deque[Sample] = deque()
        self._alarm_events: deque[AlarmEvent] = deque()
        self._alarms: dict[str, _Alarm] = {}
        #: The one driver: engine, model steps, iteration statistics, output cadence, events.
        self._run = Run(engine, output_interval=self._publish_interval(settings), downhole_node=downhole,
                        downhole_probe=settings.downhole_probe or None)
        self._element_md = 0.5 * (self.node_md[:-1] + self.node_md[1:])
        #: Engine.advance's per-step commands and record for :meth:`_advance_run` (no allocation per run).
        self._run_buffers = (np.empty(MAX_RUN_STEPS), np.empty(MAX_RUN_STEPS), np.empty(MAX_RUN_STEPS),
                             np.zeros((MAX_RUN_STEPS, kernel.REC_COLUMNS)))
        #: :meth:`_screen_arrays`' cache and what it was built from (the mesh's breaking loads, the settings).
        self._screen_key: tuple[float, float | None] | None = None
        self._screen_cache: tuple[np.ndarray, np.ndarray] | None = None
        self.breaking_load = element_breaking_load(self.engine)
        self._inverse_breaking = 1.0 / self.breaking_load
        self._screen_setup()
        #: The last :meth:`command` and the ROS times (ns) it holds for (see there).
        self._command: SurfaceCommand | None = None
        self._command_span = (0, -1)
        #: Recent engine events (jar fire, bit stick, ...), oldest dropped.
        self.recent_events: deque[Event] = deque(maxlen=RECENT_EVENTS)
        # statistics
        #: Steps taken in compiled runs (:meth:`_advance_run`); the others were single :meth:`_step` calls.
        self.compiled_steps = 0
        self.overruns = 0
        self.skipped_ns = 0
        self.divergences = 0
        self.reinitialisations = 0
        self.last_reinitialisation: tuple[int, str] | None = None  # (model step, reason)
        self.late_inputs = 0
        self.dropped_samples = 0
        self.dropped_alarms = 0
        self.coalesced_inputs = 0
        self.load_ratio = 0.0
        self.startup_step_cost: float | None = None
        #: Measured − predicted hook load and torque, their statistics and the DEVIATION alarms.
        self.residuals = ResidualTracker(settings.residuals)
        #: Live calibration (twin/calibration.py), None while calibration_window is 0.
        self.calibrator: LiveCalibrator | None = None
        if settings.calibration.enabled:
            self.calibrator = LiveCalibrator(scenario, settings.calibration,
                                             make_core=functools.partial(trial_core, settings))
        self._estimates: deque[Estimate] = deque(maxlen=RECENT_EVENTS)

    # -- the run
    @property
    def engine(self) -> Engine:
        return self._run.engine

    @property
    def topology_version(self) -> int:
        """The engine's topology version of :attr:`node_md` (twin/depth.py)."""
        return self._topology

    @property
    def downhole_node(self) -> int:
        """The node ``downhole/tension`` reads now (it follows the string: :attr:`Run.downhole_node`)."""
        return self._run.downhole_node

    def _refresh_nodes(self) -> None:
        """Nodes entered or left at the surface (payout / pull-in) or a new engine: rebuild what depends on
        the node count (twin/depth.py :class:`~athena_ros.twin.depth.NodeCaches`)."""
        caches = node_caches(self.scenario, self.engine)
        self.node_md = caches.node_md
        self.bottom_node = int(caches.node_md.size - 1)
        self._sections, self._cablehead, self._topology = caches.sections, caches.cablehead, caches.topology_version
        self._element_md = caches.element_md
        self.breaking_load = element_breaking_load(self.engine)
        self._inverse_breaking = 1.0 / self.breaking_load
        self._screen_setup()

    @property
    def settings(self) -> TwinSettings:
        return self._settings

    @settings.setter
    def settings(self, settings: TwinSettings) -> None:
        """New settings at run time (``ros2 param set``): a new ``publish_rate`` takes effect from now on."""
        if settings.publish_every != self._settings.publish_every:
            cadence = Cadence(self._publish_interval(settings))
            cadence.due(self.model_time, self._dt)  # the next output after the current state
            self._run.cadence = cadence
        self._settings = settings
        self._command = None  # input_timeout may have changed
        self.residuals.settings = settings.residuals
        if self.calibrator is not None:
            self.calibrator.settings = settings.calibration
            self.calibrator.make_core = functools.partial(trial_core, settings)

    def _publish_interval(self, settings: TwinSettings) -> float:
        """Model time between samples: a whole number of steps (every ``publish_every``-th step)."""
        return settings.publish_every * (settings.dt_ns / NS)

    @property
    def _steps(self) -> int:
        return self._run.steps

    @property
    def nonconverged_steps(self) -> int:
        return self._run.statistics.nonconverged_steps

    @property
    def max_iterations(self) -> int:
        return self._run.statistics.max_iterations

    @property
    def step_wall_time(self) -> float:
        """Wall time spent in engine steps, s."""
        return self._run.statistics.step_wall_time

    @property
    def engine_events(self) -> int:
        """Engine events drained so far (the last :data:`RECENT_EVENTS` are in :attr:`recent_events`)."""
        return self._run.statistics.events

    # -- time
    @property
    def started(self) -> bool:
        return self._t0_ns is not None

    @property
    def t0_ns(self) -> int | None:
        return self._t0_ns

    @property
    def steps(self) -> int:
        return self._steps

    @property
    def model_time(self) -> float:
        """Model time (s): steps taken × dt."""
        return self._steps * self._dt

    @property
    def model_stamp_ns(self) -> int:
        """ROS time (ns) of the model's current state."""
        if self._t0_ns is None:
            return 0
        return self._t0_ns + self._offset_ns + self._steps * self._dt_ns

    @property
    def snapshot(self) -> Snapshot:
        """The engine's :class:`Snapshot` of the current state (made when asked: it costs ~40 µs)."""
        return self._run.snapshot

    def start(self, t0_ns: int) -> None:
        """Pin model time 0 to clock time ``t0_ns`` and emit the t = 0 sample.

        Alarm lines raised before (no clock yet, a slow start-up step) are stamped ``t0_ns``.
        """
        if self._t0_ns is not None:
            return
        self._t0_ns = int(t0_ns)
        self._pending = [p._replace(stamp_ns=max(p.stamp_ns, self._t0_ns)) for p in self._pending]
        self._alarm_events = deque(e._replace(stamp_ns=self._t0_ns) if e.stamp_ns <= 0 else e
                                   for e in self._alarm_events)
        for alarm in self._alarms.values():
            alarm.last_active_ns = max(alarm.last_active_ns, self._t0_ns)
        self._emit_sample()

    def lag_ns(self, clock_ns: int) -> int:
        """How far the model trails the clock (ns)."""
        return int(clock_ns) - self.model_stamp_ns

    def advance_to(self, clock_ns: int, *, deadline: float | None = None, skip: bool = True) -> AdvanceReport:
        """Step the model in whole steps of dt until its next step would pass ``clock_ns``.

        Beyond ``max_lag`` behind, skip the lag's whole steps first (an overrun);
        ``skip=False`` (offline replay: bag time, no wall clock) never skips.
        ``deadline`` (a :func:`time.perf_counter` value) stops early, leaving
        the rest for the next call (the live node keeps its executor responsive).
        """
        if self._t0_ns is None:
            msg = "TwinCore.advance_to before start()"
            raise RuntimeError(msg)
        clock_ns = int(clock_ns)
        skipped = 0
        lag = clock_ns - self.model_stamp_ns
        if skip and lag > round(self.settings.max_lag * NS):
            skipped = (lag // self._dt_ns) * self._dt_ns
            self._skip(skipped, clock_ns)
        start = self._steps
        while self.model_stamp_ns + self._dt_ns <= clock_ns:
            if not self._advance_run(clock_ns):
                self._step()
            if deadline is not None and time.perf_counter() > deadline:
                break
        steps = self._steps - start
        self._update_input_levels(clock_ns)
        if self.calibrator is not None:
            self._calibrate()
        return AdvanceReport(steps, skipped, clock_ns - self.model_stamp_ns)

    def _skip(self, skipped: int, clock_ns: int) -> None:
        self.overruns += 1
        self.skipped_ns += skipped
        self._offset_ns += skipped
        self._apply_pending(self.model_stamp_ns)
        self._raise_alarm(
            "OVERRUN",
            f"model fell {skipped / NS:.3f} s behind the clock (max_lag {self.settings.max_lag:g} s); "
            f"skipped {skipped / NS:.3f} s, {self.skipped_ns / NS:.3f} s in all",
        )

    # -- start-up check
    def measure_step_cost(self, steps: int = 20) -> float:
        """Wall time of one engine step (s, median of ``steps``) on a copy of the engine, surface held.

        The live node calls it at start-up to warn at once when ``dt`` cannot run in real time
        (:meth:`check_real_time`).  The copy leaves the twin's own engine untouched.
        """
        import copy

        engine = copy.deepcopy(self.engine)
        command = SurfaceCommand()
        engine.step(self._dt, command)  # first call: caches, numba dispatch
        costs = []
        for _ in range(max(1, steps)):
            wall = time.perf_counter()
            engine.step(self._dt, command)
            costs.append(time.perf_counter() - wall)
        self.startup_step_cost = float(np.median(costs))
        return self.startup_step_cost

    def check_real_time(self, step_cost: float, *, margin: float = 0.8, stamp_ns: int | None = None) -> bool:
        """Raise (or clear) ``REAL TIME`` when one step costs more than ``margin`` × dt; True if it fits."""
        fits = step_cost <= margin * self._dt
        self.set_condition(
            "REAL TIME",
            not fits,
            f"one model step costs {step_cost / US:.0f} µs, more than {margin:.0%} of dt = {self._dt / US:.0f} µs: "
            "the twin cannot keep up with the clock and will skip model time (overruns); "
            "raise dt or coarsen the mesh (solver.element_length)",
            stamp_ns,
        )
        return fits

    # -- inputs
    def receive(self, kind: InputKind, value: float, stamp_ns: int | None) -> Rejection | None:
        """Take one input value (SI) received at clock time ``stamp_ns`` (None: before start).

        Returns the :class:`Rejection` if the value is not finite, beyond its limit,
        or an implausible jump from the last accepted reading (module docstring).
        """
        entry = self._inputs[kind]
        stamp = None if stamp_ns is None else int(stamp_ns)
        self._measure_period(entry, stamp)
        reason = self._validate(kind, value)
        reanchor = False
        if reason is not None:
            entry.candidate, entry.streak = None, 0
        elif kind.drives_model:
            number = float(value)
            reason = self._jump(kind, entry.good, number, stamp)
            if reason is not None:
                consistent = entry.candidate is not None and self._jump(kind, entry.candidate, number, stamp) is None
                entry.streak = entry.streak + 1 if consistent else 1
                entry.candidate = (number, stamp)
                if entry.streak >= self.settings.limits.reanchor_readings:
                    reanchor, reason = True, None
        if reason is not None:
            entry.rejected += 1
            entry.rejecting = True
            entry.last_rejection = reason
            self._raise_alarm(
                f"INPUT REJECTED {kind.value}",
                f"{reason}; {entry.rejected} rejected on {kind.value}, never fed to the model",
                stamp,
            )
            return Rejection(kind, value, reason)
        number = float(value)
        entry.received += 1
        entry.rejecting = False
        entry.good = (number, stamp)
        entry.candidate, entry.streak = None, 0
        if reanchor:
            entry.reanchors += 1
            what = ("re-referenced so that the surface does not jump" if kind is InputKind.WINCH_POSITION
                    else "taken as the new level")
            self._raise_alarm(
                f"INPUT RE-ANCHORED {kind.value}",
                f"{self.settings.limits.reanchor_readings} consecutive consistent readings at "
                f"{number:g} {kind.topic.unit}: {what} ({entry.reanchors} so far)",
                stamp,
                reraise=True,
            )
        if self._t0_ns is None or stamp is None:
            at = self._t0_ns if self._t0_ns is not None else -1
        else:
            at = stamp
            if at < self.model_stamp_ns:
                self.late_inputs += 1
                at = self.model_stamp_ns
        if self.calibrator is not None and self._t0_ns is not None:
            self.calibrator.record(at, kind, number)
        if kind.drives_model:
            self._pending.append(_Pending(at, kind, number, reanchor))
            if len(self._pending) > MAX_PENDING_INPUTS:
                self._coalesce_pending()
        else:
            entry.value = number
            entry.stamp_ns = at
            if self._t0_ns is not None:
                self.residuals.measurement(_RESIDUAL_SIGNAL[kind], number, at)
                self._compare_measured()  # at once when the model is at its stamp already (a replay)
        return None

    def count_dropped(self, kind: InputKind, count: int) -> None:
        """Messages of ``kind`` the transport lost (a gap in the publisher's sequence numbers)."""
        if count > 0:
            self._inputs[kind].dropped += int(count)

    def _validate(self, kind: InputKind, value: float) -> str | None:
        try:
            number = float(value)
        except (TypeError, ValueError):
            return f"value {value!r} is not a number"
        if not math.isfinite(number):
            return f"value {number} is not finite"
        limit = self.settings.limits.limit(kind)
        if abs(number) > limit:
            return f"value {number:g} {kind.topic.unit} is beyond the believable limit ±{limit:g} {kind.topic.unit}"
        return None

    def _jump(self, kind: InputKind, reference: tuple[float, int | None] | None, value: float,
              stamp: int | None) -> str | None:
        """Why going from ``reference`` (value, stamp) to ``value`` at ``stamp`` is implausible, or None."""
        rate = self.settings.limits.rate_limit(kind)
        if rate is None or reference is None:
            return None
        limit, what, rate_unit = rate
        before, then = reference
        floor = self.settings.limits.jump_interval
        interval = floor if then is None or stamp is None else max((stamp - then) / NS, floor)
        implied = abs(value - before) / interval
        if implied <= limit:
            return None
        unit = kind.topic.unit
        return (f"reading {value:g} {unit} after {before:g} {unit} implies a {what} of at least {implied:.3g} "
                f"{rate_unit}, beyond the limit {limit:g} {rate_unit}")

    def _measure_period(self, entry: _Input, stamp: int | None) -> None:
        """Track the input's period; diagnose an ``input_timeout`` below it (the stale state would flap)."""
        if stamp is None:
            return
        if entry.last_arrival_ns is not None and stamp >= entry.last_arrival_ns:
            entry.intervals.append(stamp - entry.last_arrival_ns)
        entry.last_arrival_ns = stamp
        period = entry.period_s
        too_long = period is not None and period > self.settings.input_timeout
        if too_long != entry.period_too_long:
            entry.period_too_long = too_long
            self.set_condition(
                f"INPUT TIMEOUT {entry.kind.value}",
                too_long,
                f"input_timeout {self.settings.input_timeout:g} s is below the period of {entry.kind.value} "
                f"({period or 0.0:.3g} s between messages): the input goes stale between messages; "
                "raise input_timeout above the period",
                stamp,
            )

    def _coalesce_pending(self) -> None:
        """Keep the latest pending value of each input (the model is not advancing to take them).

        A dropped depth-counter re-anchor moves to the kept reading, so the surface still does not jump.
        """
        latest: dict[InputKind, int] = {}
        reanchor = False
        for index, item in enumerate(self._pending):
            latest[item.kind] = index
            reanchor = reanchor or (item.kind is InputKind.WINCH_POSITION and item.reanchor)
        keep = sorted(latest.values())
        self.coalesced_inputs += len(self._pending) - len(keep)
        kept = [self._pending[i] for i in keep]
        self._pending = [p._replace(reanchor=p.reanchor or (reanchor and p.kind is InputKind.WINCH_POSITION))
                         for p in kept]

    def _apply_pending(self, start_ns: int) -> None:
        """Make the inputs stamped at or before ``start_ns`` current (in arrival order)."""
        if not self._pending:
            return
        keep = []
        for item in self._pending:
            if item.stamp_ns > start_ns:
                keep.append(item)
                continue
            kind, value = item.kind, item.value
            entry = self._inputs[kind]
            self._command = None
            if kind in (InputKind.WINCH_VELOCITY, InputKind.WINCH_POSITION) and kind is not self._axial_mode:
                self._switch_axial_mode(kind, value)
            elif item.reanchor and kind is InputKind.WINCH_POSITION and entry.value is not None:
                # a counter reset: the commanded surface position stays where it is
                self._position_offset = entry.value + self._position_offset - value
            entry.value = value
            entry.stamp_ns = max(item.stamp_ns, self._t0_ns or 0)
        self._pending = keep

    def _switch_axial_mode(self, kind: InputKind, value: float) -> None:
        """Switching velocity ↔ depth counter: re-reference the counter so the surface does not jump."""
        self._axial_mode = kind
        if kind is InputKind.WINCH_POSITION:
            self._position_offset = surface_position(self.engine, self.snapshot) - value

    def _age_ns(self, kind: InputKind, at_ns: int) -> int | None:
        stamp = self._inputs[kind].stamp_ns
        return None if stamp is None else at_ns - stamp

    def _is_stale(self, kind: InputKind, at_ns: int) -> bool:
        age = self._age_ns(kind, at_ns)
        return age is not None and age > round(self.settings.input_timeout * NS)

    def command(self, at_ns: int) -> SurfaceCommand:
        """The :class:`SurfaceCommand` for a step starting at ROS time ``at_ns`` (stale rules applied).

        Kept between steps (it is asked for at every step, 1 kHz): the command depends only on the
        applied inputs, the axial mode, the depth-counter offset and, for the winch velocity, on
        whether it is stale at ``at_ns``.  So it holds for the span of ``at_ns`` on the same side of the
        velocity's stale time, until one of those changes; whatever changes them (:meth:`_apply_pending`,
        a re-initialisation, new settings) sets ``self._command = None``.
        """
        cached = self._command
        if cached is not None and self._command_span[0] <= at_ns <= self._command_span[1]:
            return cached
        span = (-(2**63), 2**63 - 1)
        velocity: float | None = None
        position: float | None = None
        if self._axial_mode is InputKind.WINCH_POSITION:
            counter = self._inputs[InputKind.WINCH_POSITION].value
            if counter is not None:
                position = counter + self._position_offset
        else:
            v = self._inputs[InputKind.WINCH_VELOCITY].value
            if v is not None:
                stale = self._is_stale(InputKind.WINCH_VELOCITY, at_ns)
                velocity = 0.0 if stale else v
                stamp = self._inputs[InputKind.WINCH_VELOCITY].stamp_ns
                if stamp is not None:  # stale once at_ns − stamp > input_timeout
                    edge = stamp + round(self.settings.input_timeout * NS)
                    span = (edge + 1, span[1]) if stale else (span[0], edge)
        rotary = self._inputs[InputKind.TOP_DRIVE_SPEED].value
        self._command = SurfaceCommand(velocity=velocity, position=position, rotary_speed=rotary)
        self._command_span = span
        return self._command

    def _update_input_levels(self, clock_ns: int) -> None:
        timeout = round(self.settings.input_timeout * NS)
        hold = round(self.settings.alarm_clear_hold * NS)
        for kind, entry in self._inputs.items():
            age = self._age_ns(kind, clock_ns)
            if age is None:
                level = OK
            elif age > timeout * self.settings.stale_error_factor:
                level = ERROR
            elif age > timeout:
                level = WARN
            else:
                level = OK
            entry.level = level
            if kind.drives_model and entry.stamp_ns is not None:
                self._debounce_stale(entry, level, age or 0, clock_ns, timeout, hold)

    def _debounce_stale(self, entry: _Input, level: int, age: int, clock_ns: int, timeout: int, hold: int) -> None:
        """The ``STALE INPUT`` alarm of one input, with hysteresis (module docstring)."""
        code = f"STALE INPUT {entry.kind.value}"
        assert entry.stamp_ns is not None
        if level > OK:
            entry.clear_due_ns = None
            entry.stale_since_ns = entry.stamp_ns + timeout
            if level > entry.alarm_level:
                policy = {
                    InputKind.WINCH_VELOCITY: "surface held (velocity 0)",
                    InputKind.WINCH_POSITION: "depth counter held",
                    InputKind.TOP_DRIVE_SPEED: "rotary speed held at its last value",
                }[entry.kind]
                self._raise_alarm(
                    code,
                    f"{_LEVEL_NAMES[level]}: no valid message for {age / NS:.2f} s "
                    f"(input_timeout {self.settings.input_timeout:g} s); {policy}",
                    clock_ns,
                    reraise=True,
                )
                entry.alarm_level = level
            return
        if entry.alarm_level == OK:
            return
        if entry.clear_due_ns is None:
            spell = entry.stamp_ns - (entry.stale_since_ns if entry.stale_since_ns is not None else entry.stamp_ns)
            # after a real outage a message clears at once; after a short spell it must stay fresh for `hold`
            entry.clear_due_ns = entry.stamp_ns if spell >= hold else entry.stamp_ns + hold
        if clock_ns >= entry.clear_due_ns:
            self._clear_alarm(code, clock_ns)
            entry.alarm_level = OK
            entry.clear_due_ns = entry.stale_since_ns = None

    # -- stepping
    def _step(self) -> None:
        """One step under the command of its start (the inputs stamped by then applied)."""
        start_ns = self.model_stamp_ns
        self._apply_pending(start_ns)
        command = self.command(start_ns)
        try:
            step = self._run.step(self._dt, command, time=(self._steps + 1) * self._dt)
        except PulledOutError as err:  # raised before the step: the state is intact
            step = self._pulled_out(err, command)
        self._took(step)

    def _advance_run(self, clock_ns: int) -> bool:
        """The steps up to ``clock_ns`` that need no Python between them as one compiled run
        (``Run.advance``); False when none could be taken that way (the caller takes a :meth:`_step`).

        A run starts like :meth:`_step` (the inputs stamped by its start applied, the command of its start)
        and holds that command: it ends before the step at which the next pending input is applied, or
        at which the command's stale edge lies (:meth:`command`'s span), after the step at which the
        measured-vs-predicted comparison is due, after the step with an output sample due (Run.advance),
        and after any step that needs a look: the load screen (kernel.screen_step, the same tests as
        :meth:`_screen`) flagged it or it did not converge, events, a split or merge, a divergence.
        That last step then gets exactly :meth:`_step`'s treatment (:meth:`_took`); the steps before it
        were clean, and what :meth:`_step` would have done after each of them is only the load ratio,
        which the last one overwrites.  Engine.advance takes each step exactly as Engine.step, so the
        model, its samples, alarms and stamps are those of step-by-step stepping, bit for bit
        (test/test_twin_runs.py).  Test engines that override ``step`` are stepped one by one.
        """
        engine = self.engine
        if type(engine).step is not Engine.step or type(engine).advance is not Engine.advance:
            return False
        start_ns = self.model_stamp_ns
        dt_ns = self._dt_ns
        steps = min((clock_ns - start_ns) // dt_ns, MAX_RUN_STEPS)
        if steps < 2:
            return False
        self._apply_pending(start_ns)
        command = self.command(start_ns)
        # the steps whose start (start_ns + k·dt) still holds the command: before the stale edge and the
        # next pending input
        limit = self._command_span[1]
        if self._pending:
            limit = min(limit, min(p.stamp_ns for p in self._pending) - 1)
        steps = min(steps, 1 + max(0, (limit - start_ns) // dt_ns))
        # the comparison of measured and predicted: after the first step that ends at or after it is due
        due = self.residuals.next_due_ns
        if due < start_ns + steps * dt_ns:
            steps = max(1, int(-((start_ns - due) // dt_ns)))
        if steps < 2:
            return False
        screen = self._screen_arrays()
        position, velocity, rotary, record = self._run_buffers
        position[:steps] = math.nan if command.position is None else command.position
        velocity[:steps] = math.nan if command.velocity is None else command.velocity
        rotary[:steps] = 0.0 if command.rotary_speed is None else command.rotary_speed
        run = self._run
        step = run.advance(self._dt, position[:steps], velocity[:steps], rotary[:steps], record[:steps],
                           screen=screen)
        self.compiled_steps += run.advanced
        if step is not None:
            last = record[run.advanced - 1]
            self._took(step, None if screen is None else (int(last[kernel.REC_SCREEN]), float(last[kernel.REC_RATIO])))
        if run.refused is not None:  # the next step would pull the string out: as _step does
            refused, run.refused = run.refused, None
            self._took(self._pulled_out(refused, command))
        return True

    def _screen_fits(self, elements: int) -> bool:
        """Whether the screen's arrays (:meth:`_screen_setup`) are those of a mesh of ``elements``."""
        return (elements == self._inverse_breaking.shape[0] and self._screen_end <= elements
                and self._screen_cablehead <= elements)

    def _screen_arrays(self) -> tuple[np.ndarray, np.ndarray] | None:
        """kernel.screen_step's arrays for the current mesh and settings (cached until :meth:`_screen_setup`
        or new settings; None: no screen, the mesh is not the one the screen was set up for)."""
        if not self._screen_fits(self.engine.n_nodes - 1):
            return None
        swl = self.settings.safe_working_load
        key = (self.settings.breaking_load_factor, swl)
        if self._screen_key != key:
            sections = self._makeup_limit.size
            screen_i = np.concatenate([[self._screen_cablehead, sections], self._makeup_first,
                                       self._makeup_last]).astype(np.int64)
            screen_f = np.concatenate([[self.settings.breaking_load_factor, math.nan if swl is None else swl],
                                       self._makeup_limit, self._inverse_breaking]).astype(np.float64)
            self._screen_cache = (screen_i, screen_f)
            self._screen_key = key
        return self._screen_cache

    def _took(self, step: StepResult, screened: tuple[int, float] | None = None) -> None:
        """What follows a step: events, a divergence, the node caches, the load checks, the comparison of
        measured and predicted, the sample.  ``screened``: the step's load screen (bits, ratio), already
        computed by kernel.screen_step on this state (unused when the nodes changed: the screen is then
        recomputed, as :meth:`_screen` decides)."""
        self._note_events(step.events)
        if step.error is not None:
            self._diverged(step.error, step)
            return
        if topology_changed(self.engine, self._topology):
            self._refresh_nodes()
            screened = None
        # Views of the engine's flat state, not a State copy: this runs every step at 1 kHz.
        tension, torque = self.engine.element_tension, self.engine.element_torque
        if screened is not None:
            clean = screened[0] == 0
            if clean:
                self.load_ratio = screened[1]
        else:
            clean = self._screen(tension, torque)
        if clean:  # one compiled pass found nothing to report (twin/fastcheck.py)
            if not step.converged:
                self._check_loads(tension, torque, step.converged, step.iterations)
        else:  # the full checks decide and word the alarms
            problem = self._implausible(tension, torque, self.engine.hookload)
            if problem is not None:
                self._reinitialise("MODEL IMPLAUSIBLE", problem, step)
                return
            self._check_loads(tension, torque, step.converged, step.iterations)
        if self.residuals.next_due_ns <= self.model_stamp_ns:
            self._compare_measured()
        if step.due:
            self._emit_sample()

    def _compare_measured(self) -> None:
        """Measurements stamped at or before the current state against it (:mod:`athena_ros.twin.residuals`)."""
        tracker = self.residuals
        now = self.model_stamp_ns
        if tracker.next_due_ns > now:
            return
        snapshot = self._run.snapshot
        tracker.state(now, hookload=float(snapshot.hookload), torque=float(snapshot.surface_torque))
        for change in tracker.pop_alarms():
            self.set_condition(change.code, change.active, change.text, change.stamp_ns)

    def _calibrate(self) -> None:
        """Live calibration (twin/calibration.py): checkpoints and refits when due; apply a new estimate
        when ``calibration_apply`` (logged and recorded as a ``CALIBRATION`` line on ``alarms``)."""
        calibrator = self.calibrator
        assert calibrator is not None
        command = self.command(self.model_stamp_ns)
        in_force: list[tuple[InputKind, float]] = []
        if self._axial_mode is InputKind.WINCH_POSITION:
            counter = self._inputs[InputKind.WINCH_POSITION].value
            if counter is not None:
                in_force.append((InputKind.WINCH_POSITION, counter))
        elif command.velocity is not None:
            in_force.append((InputKind.WINCH_VELOCITY, command.velocity))
        if command.rotary_speed is not None:
            in_force.append((InputKind.TOP_DRIVE_SPEED, command.rotary_speed))
        calibrator.after_advance(self.model_stamp_ns, self.engine, in_force)
        for estimate in calibrator.poll():
            self._estimates.append(estimate)
            friction = self.scenario.friction
            if not (self.settings.calibration.apply and applicable(estimate)) or friction is None:
                continue
            before = friction.dynamic
            friction = friction_with(friction, estimate.values[0])
            self.engine.set_friction(friction)
            self.scenario = dataclasses.replace(self.scenario, friction=friction)  # a re-initialisation keeps it
            calibrator.scenario = self.scenario
            self._append_alarm_event(AlarmEvent(self.model_stamp_ns, "CALIBRATION", True, estimate.line(before)))

    def pop_estimates(self) -> list[Estimate]:
        """Live calibration estimates (``friction/estimate``) since the last call."""
        out = list(self._estimates)
        self._estimates.clear()
        return out

    def pop_residuals(self) -> list[Residual]:
        """Residuals (measured − predicted) computed since the last call."""
        return self.residuals.pop()

    def _screen_setup(self) -> None:
        """The section ranges with a make-up torque and the cablehead as arrays for :func:`fastcheck.screen`
        (the same ranges :meth:`_check_loads` walks), and its first call (numba's cache load) now, not at a step."""
        rows = [(first, last, float(section.makeup_torque))
                for section, (first, last) in zip(self.scenario.string, self._sections, strict=True)
                if section.makeup_torque is not None and last > first]
        self._makeup_first = np.array([r[0] for r in rows], dtype=np.int64)
        self._makeup_last = np.array([r[1] for r in rows], dtype=np.int64)
        self._makeup_limit = np.array([r[2] for r in rows], dtype=np.float64)
        self._screen_end = max((r[1] for r in rows), default=0)
        self._screen_cablehead = self._cablehead if self._cablehead is not None else -1
        self._screen(self.engine.element_tension, self.engine.element_torque, set_ratio=False)
        self._screen_key = None  # _screen_arrays' cache

    def _screen(self, tension: np.ndarray, torque: np.ndarray, *, set_ratio: bool = True) -> bool:
        """True when :func:`fastcheck.screen` finds nothing to report on this step (``load_ratio`` is set);
        False: run the full checks (:meth:`_implausible`, :meth:`_check_loads`), which decide."""
        n = tension.shape[0]
        if torque.shape[0] != n or not self._screen_fits(n):
            return False  # not the mesh the screen was set up for: the full checks
        swl = self.settings.safe_working_load
        bits, ratio = fastcheck.screen(tension, torque, self.engine.hookload, self._inverse_breaking,
                                       self.settings.breaking_load_factor, self._makeup_first, self._makeup_last,
                                       self._makeup_limit, self._screen_cablehead, math.nan if swl is None else swl)
        if bits:
            return False
        if set_ratio:
            self.load_ratio = ratio
        return True

    def _pulled_out(self, err: PulledOutError, command: SurfaceCommand) -> StepResult:
        """The command would pull the string out past its top section: ``PULLED OUT`` alarm and the step
        taken with the surface held where it is (twin/depth.py; offline this ends the run, exit 1)."""
        self._raise_alarm(PULLED_OUT, f"{err}; the surface is held where it is until the motion reverses")
        return self._run.step(self._dt, SurfaceCommand(rotary_speed=command.rotary_speed),
                              time=(self._steps + 1) * self._dt)

    def _note_events(self, events: list[Event]) -> None:
        """Keep a step's engine events in the bounded :attr:`recent_events` (the run drained them)."""
        self.recent_events.extend(events)

    def _implausible(self, tension: np.ndarray, torque: np.ndarray, hookload: float) -> str | None:
        """Why the state is not believable (non-finite, or tension beyond the breaking-load multiple), or None."""
        ratios = np.abs(tension) * self._inverse_breaking
        ratio = float(np.max(ratios))
        if ratio <= self.settings.breaking_load_factor and math.isfinite(float(np.sum(torque))) \
                and math.isfinite(hookload):
            self.load_ratio = ratio
            return None
        if not (math.isfinite(ratio) and math.isfinite(float(np.sum(torque))) and math.isfinite(hookload)):
            bad = np.flatnonzero(~(np.isfinite(tension) & np.isfinite(torque)))
            where = f" at {self._element_md[bad[0]]:.1f} m" if bad.size else ""
            return f"non-finite tension, torque or hook load{where} at model time {self.model_time:.4f} s"
        e = int(np.argmax(ratios))
        return (f"tension {tension[e]:.4g} N at {self._element_md[e]:.1f} m is {ratio:.3g} × the estimated breaking "
                f"load {self.breaking_load[e]:.4g} N there (limit {self.settings.breaking_load_factor:g} ×) at model "
                f"time {self.model_time:.4f} s")

    def _diverged(self, err: ConvergenceError, step: StepResult) -> None:
        """Divergence: alarm, rebuild the engine from its initial state, go on."""
        self.divergences += 1
        self._reinitialise("SOLVER DIVERGED", str(err), step)

    def _reinitialise(self, code: str, reason: str, step: StepResult) -> None:
        """Alarm ``code``, then rebuild the engine at rest under the current inputs (ERROR in /diagnostics)."""
        self.reinitialisations += 1
        self.last_reinitialisation = (self._steps, f"{code}: {reason}")
        self._raise_alarm(
            code,
            f"{reason}; model re-initialised from its initial state under the current inputs "
            f"({self.reinitialisations} re-initialisations so far)",
            reraise=True,
        )
        self._note_events(self._run.replace_engine(self._factory(self.scenario)))
        self._refresh_nodes()
        if self._axial_mode is InputKind.WINCH_POSITION:
            counter = self._inputs[InputKind.WINCH_POSITION].value or 0.0
            self._position_offset = -counter
        self._command = None
        if step.due:
            self._emit_sample()

    def _emit_sample(self) -> None:
        """The current state as a :class:`~athena_ros.run.Sample`, stamped with its ROS time."""
        limit = self.settings.max_pending
        if limit is not None and len(self._samples) >= limit:
            self._samples.popleft()
            self.dropped_samples += 1
        sample = self._run.sample(stamp_ns=self.model_stamp_ns, model_time=self.model_time)
        self._samples.append(sample)
        moved = payout(sample.length_in_hole, sample.node_md)
        for code, text in self._depth_alarms.active(sample.tool_md, moved, self.settings.depth_alarms):
            self._raise_alarm(code, text, sample.stamp_ns)

    def pop_samples(self) -> list[Sample]:
        """Output samples produced since the last call (model time order)."""
        out = list(self._samples)
        self._samples.clear()
        return out

    @property
    def pending_counts(self) -> dict[str, int]:
        """Lengths of the core's buffers (bounded; the memory test and bench read them)."""
        return {
            "samples": len(self._samples),
            "alarm_lines": len(self._alarm_events),
            "active_alarms": len(self._alarms),
            "pending_inputs": len(self._pending),
            "engine_events": len(getattr(self.engine, "events", ())),
            "recent_events": len(self.recent_events),
            "period_intervals": max(len(e.intervals) for e in self._inputs.values()),
        }

    # -- alarms
    def _check_loads(self, tension: np.ndarray, torque: np.ndarray, converged: bool, iterations: int) -> None:
        """The load alarms on one state (docs/ros.md "Alarms"), on the element values of the step.

        Element e joins nodes e and e+1 (its node-value twin is node e+1's); a
        section's connections are its elements, the cablehead tension is that of
        the last cable element.
        """
        for index, (section, (first, last)) in enumerate(zip(self.scenario.string, self._sections, strict=True)):
            limit = section.makeup_torque
            if limit is None or last <= first:
                continue
            part = np.abs(torque[first:last])
            worst = int(np.argmax(part))
            if part[worst] > limit:
                name = section.name or f"#{index + 1} ({section.kind.value})"
                self._raise_alarm(
                    f"MAKE-UP TORQUE {name}",
                    f"torque {part[worst]:.0f} N·m at {self._element_md[first + worst]:.1f} m exceeds the make-up "
                    f"torque {limit:.0f} N·m of section {name}",
                )
        if self._cablehead is not None and self._cablehead > 0 and tension[self._cablehead - 1] < 0.0:
            self._raise_alarm(
                "CABLE COMPRESSION",
                f"cable in compression at the cablehead ({self.node_md[self._cablehead]:.1f} m): "
                f"tension {tension[self._cablehead - 1]:.0f} N",
            )
        swl = self.settings.safe_working_load
        if swl is not None:
            worst = int(np.argmax(tension))
            if tension[worst] > swl:
                self._raise_alarm(
                    "SAFE WORKING LOAD",
                    f"tension {tension[worst]:.0f} N at {self._element_md[worst]:.1f} m exceeds the safe working "
                    f"load {swl:.0f} N",
                )
        if not converged:
            self._raise_alarm(
                "SOLVER",
                f"no convergence at model time {self.model_time:.4f} s after {iterations} iterations",
            )

    def _append_alarm_event(self, event: AlarmEvent) -> None:
        limit = self.settings.max_pending
        if limit is not None and len(self._alarm_events) >= limit:
            self._alarm_events.popleft()
            self.dropped_alarms += 1
        self._alarm_events.append(event)

    def _raise_alarm(self, code: str, text: str, stamp_ns: int | None = None, *, reraise: bool = False) -> None:
        stamp = self.model_stamp_ns if stamp_ns is None else int(stamp_ns)
        current = self._alarms.get(code)
        if current is None or reraise:
            self._append_alarm_event(AlarmEvent(stamp, code, True, text))
            self._alarms[code] = _Alarm(text, stamp)
        else:
            current.last_active_ns = max(current.last_active_ns, stamp)

    def _clear_alarm(self, code: str, stamp_ns: int) -> None:
        if self._alarms.pop(code, None) is not None:
            self._append_alarm_event(AlarmEvent(stamp_ns, code, False, "back to normal"))

    def set_condition(self, code: str, active: bool, text: str = "", stamp_ns: int | None = None) -> None:
        """Raise (once) or clear an alarm whose condition the caller tracks (codes in :data:`HELD_ALARMS`)."""
        if active:
            if code not in self._alarms:
                self._raise_alarm(code, text, stamp_ns)
        else:
            self._clear_alarm(code, self.model_stamp_ns if stamp_ns is None else int(stamp_ns))

    def _expire_alarms(self) -> None:
        hold = round(self.settings.alarm_clear_hold * NS)
        now = self.model_stamp_ns
        for code in list(self._alarms):
            if code.startswith(HELD_ALARMS):
                continue
            if now - self._alarms[code].last_active_ns > hold:
                self._clear_alarm(code, now)

    def pop_alarms(self) -> list[AlarmEvent]:
        """Alarm lines produced since the last call."""
        if self._t0_ns is not None:
            self._expire_alarms()
        out = list(self._alarm_events)
        self._alarm_events.clear()
        return out

    @property
    def active_alarms(self) -> dict[str, str]:
        return {code: a.text for code, a in self._alarms.items()}

    # -- reporting
    def input_status(self, kind: InputKind, clock_ns: int) -> tuple[int, float | None, int, int]:
        """(level by age, age s or None, received, rejected) of one input.

        The age is at least 0: the live node asks at its model target, ``input_delay`` behind the clock,
        where an input received just now is still in the future."""
        entry = self._inputs[kind]
        age = self._age_ns(kind, clock_ns)
        return entry.level, (None if age is None else max(0, age) / NS), entry.received, entry.rejected

    def input_value(self, kind: InputKind) -> float | None:
        return self._inputs[kind].value

    def input_counts(self, kind: InputKind) -> dict[str, int]:
        """received, rejected, dropped and reanchors of one input."""
        e = self._inputs[kind]
        return {"received": e.received, "rejected": e.rejected, "dropped": e.dropped, "reanchors": e.reanchors}

    def diagnostics(self, clock_ns: int, window: Mapping[str, float] | None = None) -> list[DiagnosticEntry]:
        """The ``/diagnostics`` statuses: timing (with ``window`` values the node measures), inputs, solver,
        model, alarms.

        Levels: timing ERROR when the window skipped more than half of its clock time (the model
        cannot keep up: ``max_lag`` too small for the tick, or ``dt`` too small for the machine),
        WARN after any overrun or with ``REAL TIME`` active; an input ERROR when its period is above
        ``input_timeout`` or it is stale beyond 5 × ``input_timeout``, WARN while stale, while its latest
        reading was rejected or while its stale alarm waits to clear; model ERROR for
        :data:`MODEL_ERROR_HOLD` s after a re-initialisation, then WARN.
        """
        window = window or {}
        values = {k: f"{v:.6g}" for k, v in window.items()}
        values.update(
            {
                "model_time_s": f"{self.model_time:.6f}",
                "steps": str(self._steps),
                "dt_s": f"{self._dt:.6g}",
                "lag_s": f"{self.lag_ns(clock_ns) / NS:.6f}",
                "overruns": str(self.overruns),
                "skipped_time_s": f"{self.skipped_ns / NS:.6f}",
                "max_lag_s": f"{self.settings.max_lag:g}",
                "step_cost_us": f"{(self.step_wall_time / self._steps / US) if self._steps else 0.0:.3f}",
                "dropped_samples": str(self.dropped_samples),
                "dropped_alarm_lines": str(self.dropped_alarms),
                "coalesced_inputs": str(self.coalesced_inputs),
            }
        )
        if self.startup_step_cost is not None:
            values["startup_step_cost_us"] = f"{self.startup_step_cost / US:.3f}"
        timing_level, timing_text = OK, "on time"
        if self.overruns:
            timing_level = WARN
            timing_text = f"{self.overruns} overruns, {self.skipped_ns / NS:.3f} s skipped"
        if "REAL TIME" in self._alarms:
            timing_level = max(timing_level, WARN)
            timing_text += "; a step costs more than dt allows (REAL TIME)"
        clock_window = window.get("window_clock_s", 0.0)
        if clock_window > 0 and window.get("window_skipped_s", 0.0) > 0.5 * clock_window:
            timing_level = ERROR
            timing_text = (f"the model skipped {window['window_skipped_s']:.3f} s of the last {clock_window:.3f} s: "
                           f"it cannot keep up (max_lag {self.settings.max_lag:g} s, dt {self._dt:g} s); "
                           + timing_text)
        entries = [DiagnosticEntry(timing_level, "athena_twin: timing", timing_text, values)]
        for kind in InputKind:
            entries.append(self._input_diagnostic(kind, clock_ns))
        svalues = {
            "iterations": str(self.engine.iterations),
            "max_iterations": str(self.max_iterations),
            "nonconverged_steps": str(self.nonconverged_steps),
            "divergences": str(self.divergences),
        }
        solver_level = ERROR if self.divergences else (WARN if self.nonconverged_steps else OK)
        entries.append(DiagnosticEntry(solver_level, "athena_twin: solver", "converging" if solver_level == OK
                                       else "convergence problems", svalues))
        entries.append(self._model_diagnostic())
        entries.append(self.residuals.diagnostic())
        if self.calibrator is not None:
            entries.append(self.calibrator.diagnostic())
        active = self.active_alarms
        entries.append(
            DiagnosticEntry(
                WARN if active else OK,
                "athena_twin: alarms",
                f"{len(active)} active" if active else "none",
                {code: text for code, text in active.items()},
            )
        )
        return entries

    def _input_diagnostic(self, kind: InputKind, clock_ns: int) -> DiagnosticEntry:
        level, age, received, rejected = self.input_status(kind, clock_ns)
        entry = self._inputs[kind]
        if age is None:
            text = "no data yet" + (" (surface held)" if kind is InputKind.WINCH_VELOCITY else "")
        else:
            text = {OK: "ok", WARN: "stale", ERROR: "stale (error)"}[level]
        if entry.alarm_level > OK and level == OK:
            text += "; fresh again, stale alarm clears after a steady spell"
            level = WARN
        if entry.rejecting:
            text += f"; latest reading rejected ({entry.last_rejection})"
            level = max(level, WARN)
        elif rejected:
            text += f"; {rejected} rejected before (last: {entry.last_rejection})"
        if entry.dropped:
            text += f"; {entry.dropped} lost by the transport"
        period = entry.period_s
        if entry.period_too_long:
            text += (f"; input_timeout {self.settings.input_timeout:g} s is below its period {period or 0.0:.3g} s "
                     "(raise input_timeout)")
            level = ERROR
        ivalues = {
            "age_s": "never" if age is None else f"{age:.6f}",
            "received": str(received),
            "rejected": str(rejected),
            "dropped": str(entry.dropped),
            "reanchors": str(entry.reanchors),
            "period_s": "unknown" if period is None else f"{period:.6f}",
            "value": "none" if entry.value is None else f"{entry.value:.6g}",
        }
        return DiagnosticEntry(level, f"athena_twin: input {kind.value}", text, ivalues)

    def _model_diagnostic(self) -> DiagnosticEntry:
        mvalues = {
            "reinitialisations": str(self.reinitialisations),
            "load_ratio": f"{self.load_ratio:.6g}",
            "breaking_load_factor": f"{self.settings.breaking_load_factor:g}",
            "engine_events": str(self.engine_events),
        }
        if self.last_reinitialisation is None:
            return DiagnosticEntry(OK, "athena_twin: model", "plausible", mvalues)
        step, reason = self.last_reinitialisation
        ago = (self._steps - step) * self._dt
        mvalues["last_reinitialisation_s"] = f"{step * self._dt:.6f}"
        level = ERROR if ago <= MODEL_ERROR_HOLD else WARN
        return DiagnosticEntry(level, "athena_twin: model",
                               f"re-initialised {ago:.1f} s ago ({self.reinitialisations} in all): {reason}", mvalues)


def element_breaking_load(engine: Engine) -> np.ndarray:
    """Estimated breaking load of each element, N: its section's steel area × :data:`YIELD_STRESS`.

    ``A = π(OD² − ID²)/4`` for a tube, ``π d²/4`` for a cable (its whole cross-section), as
    :mod:`athena_ros.model.sections` computes it.
    """
    area = np.asarray(engine.mesh.element_property("area"), dtype=float)
    return np.maximum(area, MIN_STEEL_AREA) * YIELD_STRESS


def trial_core(settings: TwinSettings, scenario: Scenario, engine: Engine) -> TwinCore:
    """A twin core on ``engine`` with ``settings``, without calibration (a live refit's trial run; a module
    function, so that ``functools.partial(trial_core, settings)`` pickles to the refit's worker process)."""
    settings = dataclasses.replace(settings, calibration=CalibrationSettings(), max_pending=None)
    return TwinCore(scenario, settings, engine_factory=lambda _scenario: engine)


def window_stats(lags: Sequence[float]) -> dict[str, float]:
    """max and 99th percentile of a window of lag samples (s)."""
    if not lags:
        return {"lag_max_s": 0.0, "lag_p99_s": 0.0}
    arr = np.asarray(lags, dtype=float)
    return {"lag_max_s": float(arr.max()), "lag_p99_s": float(np.percentile(arr, 99))}
