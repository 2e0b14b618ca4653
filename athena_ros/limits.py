"""Physical and computational bounds on every input, in one place (SI units).

Two kinds of bound live here, each with the reason it has the value it has:

* **Physical**: what no real surface equipment, fluid, tubular or tool can do
  or be.  A value beyond one is a typo or a unit slip (``"300 ft/s"`` for
  ``"300 ft/min"``, ``"12 kg/m^3"`` for ``"12 ppg"``), so it is refused with
  the key and line rather than simulated.  The bounds are generous: several
  times the most extreme equipment in service, so that no real job is
  refused.  The scenario loader (:mod:`athena_ros.scenario`) and the live
  input plausibility checks of the twin share them.
* **Computational**: sizes that would take absurd memory or time (a node
  count, a step count, a file size).  A legitimate job stays far inside them.

Nothing here imports pint or ROS: the physics core and the node may import it.
Where a bound is quoted in oilfield units the SI value is computed from the
exact definitions of :mod:`athena_ros.model.si`.
"""

from __future__ import annotations

import math
from typing import Final

from athena_ros.model import si

# --- surface equipment ---------------------------------------------------------------------------

#: Fastest axial surface speed of a winch, drawworks or injector head, m/s (≈ 5900 ft/min).
#: The fastest wireline winches spool at a few m/s; a drawworks tripping pipe moves the
#: block at 1–2 m/s.  A depth-counter reading or a scenario profile implying more is
#: not a real motion.
MAX_SURFACE_SPEED: Final[float] = 30.0

#: Largest axial surface acceleration, m/s²: 3 g.  A loaded drum or block cannot change
#: speed faster; a profile (or a pair of live readings) implying more is a glitch.
MAX_SURFACE_ACCELERATION: Final[float] = 3.0 * si.STANDARD_GRAVITY

#: Fastest surface rotation, rad/s: 600 RPM, twice the fastest top drive or rotary table.
MAX_ROTARY_SPEED: Final[float] = 600.0 * 2.0 * math.pi / si.MINUTE

#: Largest force anywhere in the inputs (releases, weights on bit, stuck-until forces), N:
#: 10 Mlbf, five times the hook rating of the largest rigs (about 2 Mlbf).
MAX_FORCE: Final[float] = 10e6 * si.POUND_FORCE

#: Largest torque anywhere in the inputs (torque limits, bit torque, make-up torque), N·m:
#: 1,000,000 ft·lbf, ten times the strongest top drive (about 100,000 ft·lbf).
MAX_TORQUE: Final[float] = 1e6 * si.FOOT * si.POUND_FORCE

#: Stiffest spring of the inputs (bottom spring, accelerator), N/m: 1e12 N/m, a thousand times
#: the axial stiffness of a 1 ft length of 5½ in drill pipe (about 1e9 N/m).
MAX_STIFFNESS: Final[float] = 1e12

#: Softest spring of the inputs (accelerator, bottom spring), N/m: 100 N/m (0.57 lbf/in), about a
#: hundredth of the softest accelerator spring.  A softer one cannot hold the string below it and
#: leaves the initial equilibrium without a solution.
MIN_STIFFNESS: Final[float] = 100.0

#: Largest viscous damping per length of string, N·s/m²: 1e4, a thousand times the drag of a heavy
#: mud on a pipe in a narrow annulus (about 10 N·s/m²).  More would hold the string in treacle.
MAX_VISCOUS_DAMPING: Final[float] = 1e4

#: Largest stiffness-proportional damping β, s: 1 s.  ζ = β·ω/2 is then above 0.5 for every mode
#: above 1 rad/s, an overdamped string; the useful values are around 1e-4 s (config.DampingSpec).
MAX_STIFFNESS_DAMPING: Final[float] = 1.0

# --- well and fluid ------------------------------------------------------------------------------

#: Deepest measured depth, m: 50 km, over three times the longest well drilled (about 15 km).
MAX_MEASURED_DEPTH: Final[float] = 50_000.0

#: Largest hole diameter, m: 2 m, about twice the widest conductor (36–42 in).
MAX_HOLE_DIAMETER: Final[float] = 2.0

#: Densest well fluid, kg/m³ (≈ 25 ppg): heavier than any drilling mud (weighted muds reach
#: about 22 ppg ≈ 2640 kg/m³) and any completion brine.
MAX_FLUID_DENSITY: Final[float] = 3000.0

#: Largest tortuosity amplitude, rad: 10°.  Measured tortuosity is a fraction of a degree to a
#: few degrees; 10° over a 100 ft period is already a 60°/100 ft dogleg.
MAX_TORTUOSITY_AMPLITUDE: Final[float] = math.radians(10.0)

# --- string --------------------------------------------------------------------------------------

#: Largest Coulomb friction coefficient (static or dynamic): 1.5.  Steel on rock or casing, wet
#: or dry, is 0.1–0.6; 1.5 leaves room for lumped "effective" factors, not for typos.
MAX_FRICTION: Final[float] = 1.5

#: Thinnest string item (cable diameter, tube OD), m: 1 mm (the thinnest slickline is 0.066 in,
#: 1.7 mm).
MIN_DIAMETER: Final[float] = 1e-3

#: Thinnest tube wall (OD − ID)/2, m: 0.1 mm (coiled tubing walls are 2–8 mm).
MIN_WALL_THICKNESS: Final[float] = 1e-4

#: Shortest string section and shortest element length, m: 1 cm (the shortest sub is a few
#: inches).  Below it the element's stiffness EA/L and its mass part by more than the
#: solver's precision allows.
MIN_SECTION_LENGTH: Final[float] = 0.01

#: Lightest string material, kg/m³, and the lightest an item's given weight may make it:
#: 500 kg/m³ (synthetic fibre rope is about 970 kg/m³; nothing in a string is lighter).
MIN_MATERIAL_DENSITY: Final[float] = 500.0

#: Densest string material, kg/m³, and the densest an item's given weight may make it
#: (weight over the volume of a *solid* cylinder of its OD): 23,000 kg/m³, osmium (22,590),
#: the densest element.  A heavier tool of that size cannot exist.
MAX_MATERIAL_DENSITY: Final[float] = 23_000.0

#: Young's modulus bounds, Pa: 0.1 GPa (soft polymers) to 1.2 TPa (diamond).  A cable's
#: equivalent modulus 1/(stretch·A) must lie within them too.
MIN_YOUNGS_MODULUS: Final[float] = 1e8
MAX_YOUNGS_MODULUS: Final[float] = 1.2e12

# --- solver and files: computational bounds ------------------------------------------------------

#: Most nodes of a mesh: 200,000 (a 50 km string at 25 cm; memory and time per step grow with it).
MAX_NODES: Final[int] = 200_000

#: Most model steps of an offline run: 1e8 (a day of 1 ms steps).
MAX_STEPS: Final[int] = 100_000_000

#: Most values an offline run keeps: output samples × nodes, 5e7 (a few GB with every profile).
MAX_OUTPUT_VALUES: Final[int] = 50_000_000

#: Smallest time step, s: 1 µs.  Time t advances by dt in float64; for t + dt ≠ t through an
#: open-ended (live) run of 30 years (t ≈ 1e9 s, spacing ≈ 1.2e-7 s) dt must stay above 1e-7 s.
MIN_TIME_STEP: Final[float] = 1e-6

#: Most Newton iterations per step (solver.max_iterations): 1000.
MAX_ITERATIONS: Final[int] = 1000

#: Most points of a surface profile (velocity, position, rpm): 10,000.  The timeline interpolates
#: a profile every step, at a cost that grows with its points.
MAX_PROFILE_POINTS: Final[int] = 10_000

#: Most refine windows: 1,000 (each step looks up the windows that hold it).
MAX_REFINE_WINDOWS: Final[int] = 1_000

#: Most ``probes``: 1,000 (each adds seven output channels to every sample).
MAX_PROBES: Final[int] = 1_000

#: Most ``friction.intervals``: 1,000 (a well has a few: casing strings, open hole; each costs a pass over
#: the nodes at set-up).
MAX_FRICTION_INTERVALS: Final[int] = 1_000

#: Most survey stations, read or generated (tortuosity resamples at a spacing ≤ period / 8): 200,000.
MAX_SURVEY_STATIONS: Final[int] = 200_000

#: Largest scenario file, bytes: 4 MiB (the examples are about 2 kB).
MAX_SCENARIO_BYTES: Final[int] = 4 * 1024 * 1024

#: Largest survey file, bytes: 32 MiB (200,000 stations of a few columns).
MAX_SURVEY_BYTES: Final[int] = 32 * 1024 * 1024

#: Deepest YAML nesting of a scenario: 32 levels (the format needs six).
MAX_YAML_DEPTH: Final[int] = 32

#: Most YAML nodes of a scenario, aliases counted as the nodes they repeat: 1,000,000.
MAX_YAML_NODES: Final[int] = 1_000_000
