"""The scenario as the physics sees it: frozen dataclasses, SI units only.

The YAML loader (:mod:`athena_ros.scenario`) turns a user's file, with its
oilfield or SI unit strings, into these objects; nothing in
:mod:`athena_ros.model` ever sees a unit string.  Units here:

* lengths m, times s, forces N, torques N·m, masses kg
* angles rad, angular speeds rad/s (the loader converts RPM)
* E, G in Pa; densities kg/m³; weights per length N/m
* cable stretch coefficient in (m/m)/N
"""

from __future__ import annotations

import enum
import math
from dataclasses import dataclass, field
from pathlib import Path

from athena_ros.model import si

#: Standard gravity, m/s².
GRAVITY = si.STANDARD_GRAVITY


@dataclass(frozen=True, kw_only=True)
class Material:
    """An isotropic elastic material: Young's modulus E (Pa), Poisson's ratio ν, density ρ (kg/m³)."""

    youngs_modulus: float
    poisson_ratio: float
    density: float

    @property
    def shear_modulus(self) -> float:
        """G = E / (2(1+ν)) (model.md §1)."""
        return self.youngs_modulus / (2.0 * (1.0 + self.poisson_ratio))


#: Steel of model.md §7: E = 30e6 psi, ν = 0.3, 0.2833 lb/in³.
STEEL = Material(
    youngs_modulus=30e6 * si.PSI,
    poisson_ratio=0.3,
    density=0.2833 * si.POUND_MASS / si.INCH**3,
)


class WellShape(enum.Enum):
    VERTICAL = "vertical"
    SLANT = "slant"
    L_SHAPE = "l_shape"
    S_SHAPE = "s_shape"
    SURVEY = "survey"


@dataclass(frozen=True, kw_only=True)
class Tortuosity:
    """A helical perturbation of the survey: amplitude (rad) and period (m of MD)."""

    amplitude: float
    period: float


@dataclass(frozen=True, kw_only=True)
class WellSpec:
    """The hole: its path (a named shape or a survey), diameter and fluid.

    Shape parameters (m of measured depth, rad):

    * ``slant``: ``kickoff``, ``inclination`` (a build at ``build_rate`` from
      the kickoff to the tangent inclination, then straight)
    * ``l_shape``: ``kickoff``, ``build_end`` (inclination reaches 90° there)
    * ``s_shape``: ``kickoff``, ``build_end``, ``inclination``, ``drop_start``,
      ``drop_end`` (back to vertical at ``drop_end``)
    * ``survey``: ``stations`` as (md, inclination, azimuth) rows
    """

    shape: WellShape
    depth: float
    hole_diameter: float
    fluid_density: float = 0.0
    kickoff: float | None = None
    build_end: float | None = None
    inclination: float | None = None
    drop_start: float | None = None
    drop_end: float | None = None
    stations: tuple[tuple[float, float, float], ...] = ()
    tortuosity: Tortuosity | None = None


class SectionKind(enum.Enum):
    CABLE = "cable"
    PIPE = "pipe"
    TOOL = "tool"
    JAR = "jar"
    ACCELERATOR = "accelerator"
    FISH = "fish"


@dataclass(frozen=True, kw_only=True)
class Section:
    """One length of the string, top to bottom (scenario.md ``string:`` item).

    * ``cable``: ``od`` is the cable diameter, ``weight_per_length`` (N/m in
      air) and ``stretch`` ((m/m)/N) give the equivalent bar (model.md §1);
      ``id`` is 0 and ``material`` is unused.
    * ``pipe``: steel tube ``od``/``id`` of ``material``; its weight per length
      is ρ·g·A unless ``weight_per_length`` is given (e.g. with upsets).
    * ``tool``/``fish``/``jar``/``accelerator``: a tube ``od``/``id``; if
      ``weight`` (N in air, the whole item) is given, the section's mass is
      that weight spread evenly over its length, else the steel tube's mass.
    * ``jar``: ``stroke`` (m), ``up_release``/``down_release`` (N).
    * ``accelerator``: ``stroke`` (m), ``stiffness`` (N/m) of its spring.
    * ``makeup_torque`` (N·m): connection make-up torque, for alarms.
    """

    kind: SectionKind
    length: float
    od: float
    id: float = 0.0
    name: str | None = None
    material: Material = STEEL
    weight_per_length: float | None = None
    stretch: float | None = None
    weight: float | None = None
    stroke: float | None = None
    up_release: float | None = None
    down_release: float | None = None
    stiffness: float | None = None
    makeup_torque: float | None = None


class BottomCondition(enum.Enum):
    FREE = "free"
    STUCK = "stuck"
    STUCK_UNTIL = "stuck_until"
    SPRING = "spring"


@dataclass(frozen=True, kw_only=True)
class BitStick:
    """The bottom node stops rotating at ``at`` (s) and, optionally, turns free at ``release_at``."""

    at: float
    release_at: float | None = None


@dataclass(frozen=True, kw_only=True)
class BottomSpec:
    """What holds the bottom node.  ``at_depth`` (m, ``stuck`` only): free until the bottom node lands at
    that MD (a compression-only contact there, as on TD), then stuck where it landed (docs/scenario.md)."""

    condition: BottomCondition = BottomCondition.FREE
    release_force: float | None = None
    stiffness: float | None = None
    bit_torque: float | None = None
    bit_stick: BitStick | None = None
    at_depth: float | None = None


#: A piecewise-linear profile: ((t0, y0), (t1, y1), ...) with t increasing.
#: Before t0 the value is y0; after the last point it holds the last value.
Profile = tuple[tuple[float, float], ...]


@dataclass(frozen=True, kw_only=True)
class SurfaceSpec:
    """What the surface does.  Axial: ``velocity`` (m/s, + into the hole) or
    ``position`` (m, + into the hole) profile, or neither (held).  Rotation:
    ``rotary_speed`` profile in rad/s (+ clockwise from above) and an optional
    top-drive ``torque_limit`` (N·m)."""

    velocity: Profile | None = None
    position: Profile | None = None
    rotary_speed: Profile | None = None
    torque_limit: float | None = None


@dataclass(frozen=True, kw_only=True)
class FrictionInterval:
    """A stretch of the hole with its own friction: measured depths ``start`` < ``end`` (m, fixed in the
    hole, not on the string; ``end`` ∞ = to the bottom of the hole, what the loader stores for an interval
    that reaches well.depth), μ_d ``dynamic`` and μ_s ``static`` (None = no stick-slip there: μ_s = μ_d).

    The loader resolves inheritance: an interval without ``static`` in a file whose ``friction`` gives
    ``static_factor`` (or ``static``) gets ``static = factor · dynamic`` (factor = static / dynamic of the
    default).  ``name`` is for messages and outputs only.
    """

    start: float = 0.0
    end: float = math.inf
    dynamic: float
    static: float | None = None
    name: str | None = None


@dataclass(frozen=True, kw_only=True)
class FrictionSpec:
    """Coulomb friction (model.md §3–4): μ_d, μ_s (None = no stick-slip), sticking velocity (m/s).

    ``dynamic``/``static`` apply where no interval does; ``intervals`` (ascending, not overlapping) give
    cased and open hole their own factors by measured depth.  Each node takes the mean factor over its
    share of hole (:func:`athena_ros.model.friction.node_factors`).  Without intervals every node has
    exactly ``dynamic``/``static`` (the scalar path, bit for bit).
    """

    dynamic: float
    static: float | None = None
    sticking_velocity: float = 0.01 * si.FOOT / si.MINUTE
    intervals: tuple[FrictionInterval, ...] = ()


@dataclass(frozen=True, kw_only=True)
class DampingSpec:
    """Viscous damping per length of string (N·s/m², axial; also applied to
    rotation as N·m·s/m per m² of contact radius) and stiffness-proportional
    damping ``stiffness_proportional`` β (s): B += β·K.

    Both default to 0: scenario.md says an omitted ``damping`` means "none beyond
    the scheme's own" (the contract wins over model.md's "default small").  A β
    of about 1e-4 s damps mesh-scale ringing (ζ = β·ω/2 ≈ 0.1 at 2000 rad/s) while
    leaving the string's low modes untouched (ζ ≈ 1e-4); use it with the
    ``forward`` scheme when a section ends in a short element (e.g. 10 ft after
    many 50 ft ones), which traps a local vibration above the mesh's cut-off.
    """

    viscous: float = 0.0
    stiffness_proportional: float = 0.0


class InitialState(enum.Enum):
    REST = "rest"
    STEADY = "steady"


class SchemeName(enum.Enum):
    SIMPLE = "simple"
    FORWARD = "forward"


@dataclass(frozen=True, kw_only=True)
class RefineWindow:
    """Use ``dt`` (s) for model time in [start, end)."""

    start: float
    end: float
    dt: float


@dataclass(frozen=True, kw_only=True)
class SolverSpec:
    element_length: float
    dt: float
    duration: float
    scheme: SchemeName = SchemeName.SIMPLE
    refine: tuple[RefineWindow, ...] = ()
    output_interval: float | None = None
    tolerance: float = 1e-7
    max_iterations: int = 20


@dataclass(frozen=True, kw_only=True)
class Probe:
    """A named measured depth of the string at rest (m)."""

    name: str
    md: float


@dataclass(frozen=True, kw_only=True)
class Scenario:
    """A whole job: everything :func:`athena_ros.simulate` needs."""

    name: str
    well: WellSpec
    string: tuple[Section, ...]
    solver: SolverSpec
    bottom: BottomSpec = field(default_factory=BottomSpec)
    surface: SurfaceSpec = field(default_factory=SurfaceSpec)
    friction: FrictionSpec | None = None
    damping: DampingSpec = field(default_factory=DampingSpec)
    initial: InitialState = InitialState.REST
    probes: tuple[Probe, ...] = ()
    source: Path | None = None

    @property
    def string_length(self) -> float:
        return sum(s.length for s in self.string)
