"""Steady-state soft-string torque and drag, from the bit up (model.md §3).

The string slides (and/or turns) at a constant speed, so every node is in
equilibrium between its buoyed weight, the tensions of the elements above and
below it and dynamic Coulomb friction ``μ·N`` — the classic soft-string
(Johancsik) torque-and-drag model, on the same mesh and with the same normal
force law as the dynamic model.

**Recursion.**  Element e joins nodes e and e+1 (e = 0 at the surface).  At
the bottom the effective tension is ``T_b = bottom_tension − weight_on_bit``
and the torque ``M_b`` the bit torque (rotating on bottom, in the direction
of rotation) or 0.  Going up node by node (i = n … 1), with T_b, M_b the
tension and torque of the element below node i (or the bottom values) and
T, M those of the element above::

    T = T_b + W_i·cos I_i + μ·a_i·N_i(T)        a_i = −v_ax/|v_i|
    M = M_b + μ·b_i·N_i(T)                       b_i = r_i·(ω·r_i)/|v_i|
    |v_i| = sqrt(v_ax² + (ω·r_i)²)

with W_i the node's buoyed weight, I_i its inclination, v_ax the axial speed
(+ into the hole) and ω the rotary speed (+ clockwise from above), r_i the
node's contact radius (model.md §3: axial friction ``μN·v_ax/|v_res|``,
friction torque ``r·μN·(ωr)/|v_res|``).  So tripping out (v_ax < 0) friction
adds to the tension, tripping in it subtracts, and pure rotation (v_ax = 0)
gives no axial drag and the full torque.  Where nothing slides (|v_i| = 0,
the ``static`` operation) there is no friction: the friction-free weight.

**Normal force.**  N_i is the contact law of contact.py (one compiled kernel,
:func:`~athena_ros.model.contact.node_normal_force`, shared with the dynamic
model's :meth:`ContactModel.normal_force`) at the node's tension,
``Σ_p |W_i·(Δs_p/ΔL_i)·ĝ⊥_p + T·Δt̂_p| + buckling + tool bending`` over the pieces
of the node's share of hole (so a tortuous hole's capstan is kept whatever the
element length), evaluated at the node tension of the dynamic model's convention: **the tension of the element
above the node** (node 0 takes element 0's).  So the tension of the element
above node i appears on both sides and each node is an implicit scalar
equation ``g(T) = T − c − k·N_i(T) = 0`` (c = T_b + W_i cos I_i, k = μ·a_i),
solved exactly (to rounding) by Newton's method: N_i is convex in T on each
buckling branch, so from T = c the iterates approach the root monotonically
(from above when tripping in, k < 0; from below when pulling, k > 0).  The
buckling contact jumps at the critical loads F_s and F_h; where the root
falls on such a jump (only possible when pulling a string in compression)
the node's tension is put at the critical load and its friction is whatever
balances it.  With this convention the steady state is an exact sliding
equilibrium of the dynamic model's discrete equations (the steady start of
``initial: steady``).  It makes the capstan product ``Π 1/(1 − μ·|Δt̂_i|)``
first-order accurate in the element length: a 90° bend at μ = 0.3 with 5 m
elements on a 318 m radius is 0.11% above ``e^(μ·Δφ)`` (0.22% at 10 m); an
8,000 ft pipe pulled out of a vertical hole with a 0.5°/100 ft helical
tortuosity (μ 0.25) is 0.31% above the continuous soft-string drag at 12.5 ft
elements, 0.62% at 25 ft and 2.5% at 100 ft (test_tortuosity.py).

**Lockup.**  Pushing a string in compression (tripping in), the helical
buckling contact ``r_c·F²/(4EI)`` grows faster than the compression can be
pushed through it; where ``g`` has no root the string locks up: the node's
md is reported as ``lockup_md``, everything above it is NaN (buckling reads
helical), and the hook load and surface torque are NaN.

**Results at nodes.**  ``tension[i]`` and ``torque[i]`` are those of the
element above node i (node 0: element 0), the convention of the dynamic
model; ``element_tension``/``element_torque`` give the elements themselves.
``hookload`` and ``surface_torque`` are what the surface holds: element 0's
tension or torque plus node 0's own weight and friction (node 0's
half-element), so the whole string's weight is on the hook.  Torque is
positive when the upper end leads in the + (clockwise from above) direction:
a top drive turning right against drag reads positive torque.

**Friction by interval.**  μ is a per-node array (``friction.intervals``,
:func:`~athena_ros.model.friction.node_factors`: each node the mean factor of
the hole it stands for), the same as the dynamic model's, so the steady state
stays an exact sliding equilibrium of its equations.  A friction sweep (the
``friction`` argument, the broomstick's ``frictions``) sets the largest factor
that applies in the hole and scales the others with it (see
:func:`solve_steady`); the intervals stay where they are in the hole as the
broomstick moves the string up.

**Rotation.**  A node turns only if every element between it and the
surface carries torque (a cable section stops the rotation below it); only
turning nodes have the ω·r sliding component and friction torque.
"""

from __future__ import annotations

import enum
import math
from dataclasses import dataclass, replace

import numba
import numpy as np
from numpy.typing import ArrayLike, NDArray

from athena_ros.errors import InputError
from athena_ros.model import si
from athena_ros.model.config import Scenario, Section
from athena_ros.model.contact import (
    BucklingState,
    ContactArrays,
    ContactModel,
    build_contact_model,
    node_normal_force,
)
from athena_ros.model.friction import node_factors, reference_factor
from athena_ros.model.mesh import Mesh, build_mesh
from athena_ros.model.well import NodeGeometry, WellPath, node_geometry

FloatArray = NDArray[np.float64]
IntArray = NDArray[np.int64]

#: Default tripping speed: 60 ft/min, in m/s.
DEFAULT_TRIP_SPEED = 60.0 * si.FOOT / si.MINUTE
#: Default rotary speed while rotating: 100 RPM (2π rad per revolution), in rad/s.
DEFAULT_ROTARY_SPEED = 100.0 * 2.0 * math.pi / si.MINUTE
#: Friction factors of the default broomstick chart.
DEFAULT_FRICTIONS = (0.0, 0.1, 0.2, 0.3, 0.4)
#: Bit depths of the default broomstick chart (evenly spaced to the deepest).
DEFAULT_BROOMSTICK_POINTS = 40

_MAX_NEWTON = 200
_NEWTON_RTOL = 1e-14


class Operation(enum.Enum):
    """The steady operations: how the string moves and where its bottom is."""

    TRIP_IN = "trip_in"
    TRIP_OUT = "trip_out"
    ROTATE_ON_BOTTOM = "rotate_on_bottom"
    ROTATE_OFF_BOTTOM = "rotate_off_bottom"
    STATIC = "static"

    @property
    def rotating(self) -> bool:
        return self in (Operation.ROTATE_ON_BOTTOM, Operation.ROTATE_OFF_BOTTOM)


#: Operations that may carry weight on bit (the bottom pushed on).
_WEIGHT_ON_BIT_OPERATIONS = (Operation.TRIP_IN, Operation.ROTATE_ON_BOTTOM, Operation.STATIC)


@dataclass(frozen=True, kw_only=True, eq=False)
class SteadyResult:
    """Steady tension and torque along the string for one operation (SI; see the module docstring).

    Node arrays (n+1,) hold the element above each node (node 0: element 0);
    element arrays (n,) the elements, top to bottom.  ``buckling`` is a
    :class:`~athena_ros.model.contact.BucklingState` code per node.
    ``axial_speed`` (m/s, + into the hole) and ``rotary_speed`` (rad/s, +
    clockwise from above) are the motion solved for.
    """

    node_md: FloatArray
    tension: FloatArray
    torque: FloatArray
    normal_force: FloatArray
    buckling: IntArray
    element_tension: FloatArray
    element_torque: FloatArray
    hookload: float
    surface_torque: float
    operation: Operation
    friction: float
    axial_speed: float
    rotary_speed: float
    lockup_md: float | None = None

    @property
    def locked_up(self) -> bool:
        return self.lockup_md is not None


@dataclass(frozen=True, kw_only=True, eq=False)
class SteadyModel:
    """The parts of a scenario the steady solve needs: its mesh, node geometry and contact model."""

    mesh: Mesh
    geometry: NodeGeometry
    contact: ContactModel


@dataclass(frozen=True, kw_only=True, eq=False)
class BroomstickResult:
    """Hook load (and surface torque) against bit depth for each operation and friction factor.

    ``hookload[o, f, d]`` is for ``operations[o]``, ``frictions[f]`` and
    ``bit_depth[d]`` (N); NaN where the string locks up.
    """

    bit_depth: FloatArray
    frictions: tuple[float, ...]
    operations: tuple[Operation, ...]
    hookload: FloatArray
    surface_torque: FloatArray

    def curve(self, operation: Operation, friction: float) -> FloatArray:
        """Hook load (N) against ``bit_depth`` for one operation and friction factor."""
        return self.hookload[self._index(operation, friction)]

    def torque_curve(self, operation: Operation, friction: float) -> FloatArray:
        """Surface torque (N·m) against ``bit_depth`` for one operation and friction factor."""
        return self.surface_torque[self._index(operation, friction)]

    def _index(self, operation: Operation, friction: float) -> tuple[int, int]:
        if operation not in self.operations:
            names = [o.value for o in self.operations]
            raise KeyError(f"{operation.value} is not in this broomstick ({names})")
        matches = [i for i, mu in enumerate(self.frictions) if math.isclose(mu, friction, abs_tol=1e-12)]
        if not matches:
            raise KeyError(f"friction {friction} is not in this broomstick ({list(self.frictions)})")
        return self.operations.index(operation), matches[0]


# --- the per-node kernel --------------------------------------------------------------------------


@numba.njit(cache=True)
def _node_tension(i: int, c0: float, k: float, c: ContactArrays) -> tuple[float, bool]:
    """The root T of ``g(T) = T − c0 − k·N_i(T)`` nearest c0, and False where there is none (lockup).

    Newton from T = c0; convexity of N_i on each buckling branch keeps the iterates
    on one side of the root.  Pulling (k > 0) a string in compression, an iterate
    that would cross a critical load −F_h or −F_s stops there: if g ≥ 0 on the
    lighter branch at that load, the root is on the jump and T is the critical load.
    """
    if k == 0.0:
        return c0, True
    t = c0
    for _ in range(_MAX_NEWTON):
        normal, slope = node_normal_force(i, t, c)
        g = t - c0 - k * normal
        g_slope = 1.0 - k * slope
        if g_slope <= 0.0:
            return t, False
        t_new = t - g / g_slope
        if k > 0.0:
            for critical in (-c.helical_load[i], -c.sinusoidal_load[i]):
                if t < critical <= t_new:
                    lighter, _ = node_normal_force(i, critical, c)
                    if critical - c0 - k * lighter >= 0.0:
                        return critical, True
                    t_new = critical
                    break
        if abs(t_new - t) <= _NEWTON_RTOL * (abs(t_new) + abs(c0) + 1.0):
            return t_new, True
        t = t_new
    return t, False


@numba.njit(cache=True)
def _bit_up(
    weight_along: FloatArray,
    axial_share: FloatArray,
    torque_share: FloatArray,
    friction: FloatArray,
    bottom_tension: float,
    bottom_torque: float,
    c: ContactArrays,
) -> tuple[FloatArray, FloatArray, float, float, int]:
    """(element tension, element torque, hook load, surface torque, lockup node or −1): the recursion.

    ``friction`` (n+1,) is each node's μ_d."""
    n_nodes = weight_along.size
    element_tension = np.full(n_nodes - 1, np.nan)
    element_torque = np.full(n_nodes - 1, np.nan)
    t_below = bottom_tension
    m_below = bottom_torque
    for i in range(n_nodes - 1, 0, -1):
        t, ok = _node_tension(i, t_below + weight_along[i], friction[i] * axial_share[i], c)
        if not ok:
            return element_tension, element_torque, np.nan, np.nan, i
        normal, _ = node_normal_force(i, t, c)
        m = m_below + friction[i] * torque_share[i] * normal
        element_tension[i - 1] = t
        element_torque[i - 1] = m
        t_below = t
        m_below = m
    normal, _ = node_normal_force(0, t_below, c)
    hookload = t_below + weight_along[0] + friction[0] * axial_share[0] * normal
    surface_torque = m_below + friction[0] * torque_share[0] * normal
    return element_tension, element_torque, hookload, surface_torque, -1


# --- the solve ------------------------------------------------------------------------------------


def steady_model(scenario: Scenario, *, mesh: Mesh | None = None) -> SteadyModel:
    """Mesh (``scenario.solver.element_length`` unless given), node geometry and contact model."""
    if mesh is None:
        mesh = build_mesh(
            scenario.string,
            element_length=scenario.solver.element_length,
            fluid_density=scenario.well.fluid_density,
        )
    geometry = node_geometry(WellPath.from_spec(scenario.well), mesh.node_md)
    contact = build_contact_model(mesh, geometry, hole_diameter=scenario.well.hole_diameter)
    return SteadyModel(mesh=mesh, geometry=geometry, contact=contact)


def turning_nodes(mesh: Mesh) -> NDArray[np.bool_]:
    """Nodes that turn with the surface: every element above them carries torque (node 0: element 0)."""
    carries = np.array([mesh.properties[s].carries_torque for s in mesh.element_section], dtype=bool)
    connected = np.logical_and.accumulate(carries)
    return np.concatenate([connected[:1], connected])


def _motion(
    operation: Operation, axial_speed: float | None, rotary_speed: float | None
) -> tuple[float, float]:
    """(v_ax, ω): signed axial speed (+ into the hole) and rotary speed of ``operation``.

    Tripping takes ``axial_speed`` as a magnitude (default 60 ft/min) in the
    trip's direction, with ``rotary_speed`` (default 0) for rotating while
    tripping; rotating takes ``rotary_speed`` (default 100 RPM) and a signed
    ``axial_speed`` (default 0, e.g. a rate of penetration); static neither.
    """
    if operation is Operation.STATIC:
        if axial_speed or rotary_speed:
            raise InputError("steady 'static': the string does not move; give no axial or rotary speed")
        return 0.0, 0.0
    if operation.rotating:
        speed = DEFAULT_ROTARY_SPEED if rotary_speed is None else rotary_speed
        return (0.0 if axial_speed is None else axial_speed), speed
    trip = DEFAULT_TRIP_SPEED if axial_speed is None else abs(axial_speed)
    if trip == 0.0:
        raise InputError(f"steady {operation.value!r} needs a non-zero axial speed")
    sign = 1.0 if operation is Operation.TRIP_IN else -1.0
    return sign * trip, (0.0 if rotary_speed is None else rotary_speed)


def solve_steady(
    scenario: Scenario,
    operation: Operation,
    *,
    friction: float | None = None,
    weight_on_bit: float = 0.0,
    bit_torque: float | None = None,
    axial_speed: float | None = None,
    rotary_speed: float | None = None,
    bottom_tension: float = 0.0,
    mesh: Mesh | None = None,
    model: SteadyModel | None = None,
) -> SteadyResult:
    """Steady tension and torque of ``scenario``'s string in ``operation`` (see the module docstring).

    * ``friction``: μ_d, a sweep factor f (default: the scenario's factors as given, 0 without
      friction).  Without ``friction.intervals`` it is the one μ_d of every node.  With intervals
      f sets the largest factor that applies in the hole (:func:`~athena_ros.model.friction.reference_factor`,
      usually the open hole's) and every node's factor keeps its ratio to it:
      ``μ_i = f·(μ_i / μ_ref)`` (μ_ref = 0: f everywhere).  ``SteadyResult.friction`` is f
      (μ_ref by default), so f = μ_ref reproduces the scenario.
    * ``weight_on_bit`` (N, ≥ 0; trip in, rotate on bottom, static) and
      ``bottom_tension`` (N, an applied pull at the bottom, e.g. an overpull):
      the bottom effective tension is ``bottom_tension − weight_on_bit``.
    * ``bit_torque`` (N·m, rotate on bottom only; default ``scenario.bottom.bit_torque``
      or 0) resists the rotation: the bottom torque is ``bit_torque·sign(ω)``,
      and 0 where the bottom does not turn (a cable above it).
    * ``axial_speed``/``rotary_speed``: see :func:`_motion` (m/s, rad/s).
    * ``mesh``: the mesh to solve on (e.g. the dynamic model's), or a prebuilt ``model``.
    """
    reference = reference_factor(scenario.friction, scenario.well.depth)
    if friction is None:
        friction = reference
    if not (math.isfinite(friction) and friction >= 0.0):
        raise InputError(f"steady friction factor must be a non-negative number; got {friction}")
    if weight_on_bit < 0.0:
        raise InputError(f"weight on bit must be ≥ 0 (use bottom_tension for a pull); got {weight_on_bit} N")
    if weight_on_bit and operation not in _WEIGHT_ON_BIT_OPERATIONS:
        raise InputError(f"steady {operation.value!r} is off bottom: it takes no weight on bit")
    if bit_torque is not None and operation is not Operation.ROTATE_ON_BOTTOM:
        raise InputError(f"steady {operation.value!r}: a bit torque needs 'rotate_on_bottom'")
    if model is None:
        model = steady_model(scenario, mesh=mesh)
    velocity, omega = _motion(operation, axial_speed, rotary_speed)
    mesh = model.mesh
    scenario_factors, _ = node_factors(mesh, scenario.friction)
    # f·(μ_i/μ_ref): μ/μ is exactly 1.0, so one factor everywhere gives f in every node, bit for bit.
    factors = friction * (scenario_factors / reference) if reference > 0.0 else np.full(mesh.n_nodes, friction)

    turning = turning_nodes(mesh)
    surface_speed = np.where(turning, omega * mesh.node_radius, 0.0)
    sliding = np.hypot(velocity, surface_speed)
    moving = sliding > 0.0
    safe = np.where(moving, sliding, 1.0)
    axial_share = np.where(moving, -velocity / safe, 0.0)
    torque_share = np.where(moving, mesh.node_radius * surface_speed / safe, 0.0)

    if operation is Operation.ROTATE_ON_BOTTOM and turning[-1]:
        magnitude = scenario.bottom.bit_torque if bit_torque is None else bit_torque
        bottom_torque = (magnitude or 0.0) * float(np.sign(omega))
    else:
        bottom_torque = 0.0
    weight_along = np.ascontiguousarray(mesh.node_buoyed_weight * model.geometry.cos_inclination)
    element_tension, element_torque, hookload, surface_torque, lockup = _bit_up(
        weight_along,
        np.ascontiguousarray(axial_share),
        np.ascontiguousarray(torque_share),
        np.ascontiguousarray(factors, dtype=np.float64),
        float(bottom_tension - weight_on_bit),
        float(bottom_torque),
        model.contact.arrays,
    )
    tension = np.concatenate([element_tension[:1], element_tension])
    torque = np.concatenate([element_torque[:1], element_torque])
    buckling = model.contact.buckling_state(tension)
    buckling[np.isnan(tension)] = BucklingState.HELICAL
    return SteadyResult(
        node_md=mesh.node_md,
        tension=tension,
        torque=torque,
        normal_force=model.contact.normal_force(tension),
        buckling=buckling,
        element_tension=element_tension,
        element_torque=element_torque,
        hookload=float(hookload),
        surface_torque=float(surface_torque),
        operation=operation,
        friction=float(friction),
        axial_speed=velocity,
        rotary_speed=omega,
        lockup_md=None if lockup < 0 else float(mesh.node_md[lockup]),
    )


def steady_for_motion(
    scenario: Scenario,
    *,
    axial_speed: float,
    rotary_speed: float,
    mesh: Mesh | None = None,
    model: SteadyModel | None = None,
) -> SteadyResult:
    """The steady state of the string moving at ``axial_speed`` (m/s, + into the hole) and turning at
    ``rotary_speed`` (rad/s): the ``initial: steady`` start of the dynamic model.

    Turning: ``rotate_on_bottom`` with the scenario's bit torque if it has one, else
    ``rotate_off_bottom``, at the signed axial speed; not turning: ``trip_in`` (v > 0),
    ``trip_out`` (v < 0) or ``static``.  Friction: the scenario's dynamic μ.
    """
    if rotary_speed != 0.0:
        operation = Operation.ROTATE_ON_BOTTOM if scenario.bottom.bit_torque else Operation.ROTATE_OFF_BOTTOM
        return solve_steady(scenario, operation, axial_speed=axial_speed, rotary_speed=rotary_speed,
                            mesh=mesh, model=model)
    if axial_speed == 0.0:
        return solve_steady(scenario, Operation.STATIC, mesh=mesh, model=model)
    operation = Operation.TRIP_IN if axial_speed > 0.0 else Operation.TRIP_OUT
    return solve_steady(scenario, operation, axial_speed=abs(axial_speed), mesh=mesh, model=model)


# --- broomstick -----------------------------------------------------------------------------------


def bottom_of_string(string: tuple[Section, ...], length: float) -> tuple[Section, ...]:
    """The lowest ``length`` m of ``string``: whole sections from the bottom up, the topmost one cut short.

    A cut item with a whole-item ``weight`` keeps its weight per length.
    """
    if not 0.0 < length:
        raise InputError(f"bit depth must be positive; got {length} m")
    kept: list[Section] = []
    left = length
    for section in reversed(string):
        if left <= 0.0:
            break
        if section.length <= left:
            kept.append(section)
        else:
            weight = None if section.weight is None else section.weight * left / section.length
            kept.append(replace(section, length=left, weight=weight))
        left -= section.length
    return tuple(reversed(kept))


def broomstick(
    scenario: Scenario,
    *,
    frictions: tuple[float, ...] = DEFAULT_FRICTIONS,
    bit_depths: ArrayLike | None = None,
    operations: tuple[Operation, ...] = (Operation.TRIP_IN, Operation.TRIP_OUT, Operation.ROTATE_OFF_BOTTOM),
) -> BroomstickResult:
    """Hook load against bit depth, one curve per operation and friction factor (the "broomstick" chart).

    At bit depth d the string is shifted up the hole by (string length − d) and
    what would stand above the surface is not there: the string is its lowest
    d metres (:func:`bottom_of_string`), from md 0 to d, meshed at the
    scenario's element length.  Default bit depths: 40 even steps to the
    string length (or the hole depth, if shorter).  Off bottom throughout
    (no weight on bit); speeds are the :func:`solve_steady` defaults.

    Each friction factor f is :func:`solve_steady`'s ``friction``: with
    ``friction.intervals`` it is the largest factor in the hole (usually the
    open hole's) and the others scale with it (casing 0.18 and open hole 0.32:
    the 0.4 curve has 0.225 and 0.4).  The intervals are fixed in the hole: a
    node at md s of the shortened string takes the factor of md s.
    """
    total = scenario.string_length
    if bit_depths is None:
        deepest = min(total, scenario.well.depth)
        depths = np.linspace(0.0, deepest, DEFAULT_BROOMSTICK_POINTS + 1)[1:]
    else:
        depths = np.atleast_1d(np.asarray(bit_depths, dtype=np.float64))
    outside = ~np.isfinite(depths) | (depths <= 0.0) | (depths > total * (1.0 + 1e-12))
    if depths.size == 0 or np.any(outside):
        raise InputError(f"broomstick bit depths must lie in (0, {total:g}] m, the string length")
    for mu in frictions:
        if not (math.isfinite(mu) and mu >= 0.0):
            raise InputError(f"broomstick friction factors must be non-negative numbers; got {mu}")
    hookload = np.full((len(operations), len(frictions), depths.size), np.nan)
    torque = np.full_like(hookload, np.nan)
    for d, depth in enumerate(depths):
        string = scenario.string if depth >= total else bottom_of_string(scenario.string, float(depth))
        model = steady_model(replace(scenario, string=string, probes=()))
        for o, operation in enumerate(operations):
            for f, mu in enumerate(frictions):
                result = solve_steady(scenario, operation, friction=mu, model=model)
                hookload[o, f, d] = result.hookload
                torque[o, f, d] = result.surface_torque
    return BroomstickResult(
        bit_depth=depths,
        frictions=tuple(float(mu) for mu in frictions),
        operations=tuple(operations),
        hookload=hookload,
        surface_torque=torque,
    )


# --- lock-up depth --------------------------------------------------------------------------------


def lockup_depth(
    scenario: Scenario,
    *,
    friction: float | None = None,
    resolution: float | None = None,
    points: int = DEFAULT_BROOMSTICK_POINTS,
) -> float | None:
    """The shallowest bit depth (m) at which tripping in locks up, or None if the string runs to the end.

    Running a string in (coiled tubing into a horizontal well), the bit at depth d: the string
    is its lowest d metres from md 0 (the broomstick's string, :func:`bottom_of_string`; the
    top section paid in at surface), tripping in off bottom (:func:`solve_steady` ``trip_in``,
    no surface force limit: an injector may snub).  Beyond some depth no steady sliding state
    exists: in a helically buckled stretch the extra contact ``r_c·F²/(4EI)`` grows faster than
    the compression F can push through it, the recursion from the bit finds no tension at some
    node (``SteadyResult.lockup_md``) and the string stops, however hard the surface pushes.
    That depth is where the dynamic model's tool stops too (test_td_contact.py).

    In a straight horizontal hole the soft-string equation ``dF/ds = μ·(w + c·F²)`` (c = r_c/(8EI)
    sinusoidal, r_c/(4EI) helical) gives the closed form this converges to at first order in the
    element length (test_steady_lockup.py: −5.4% at 50 ft, −3.1% at 25 ft elements): ``F = μ·w·s`` up to the sinusoidal load F_s, then
    ``atan(F/a)`` grows at the rate ``μ·sqrt(w·c)`` (``a = sqrt(w/c)``) and F is unbounded when it
    reaches π/2: ``L = F_s/(μw) + [atan(F_h/a₁) − atan(F_s/a₁)]/(μ·sqrt(w·c₁)) + [π/2 − atan(F_h/a₂)]/(μ·sqrt(w·c₂))``.

    The top section is the spooled one (model.md §8): it is lengthened to reach TD, so the scan
    covers the whole hole whatever is in it at t = 0.  Found by scanning ``points`` depths evenly to
    the well depth and bisecting
    between the last free and the first locked one to ``resolution`` (default a tenth of the
    element length).  ``friction``: :func:`solve_steady`'s (default the scenario's factors).
    """
    step = scenario.solver.element_length / 10.0 if resolution is None else resolution
    if not (step > 0.0 and math.isfinite(step)):
        raise InputError(f"lock-up depth resolution must be a positive length; got {resolution} m")
    top = scenario.string[0]
    reach = scenario.well.depth - scenario.string_length  # the top section is spooled: it can reach TD
    if reach > 0.0:
        weight = None if top.weight is None else top.weight * (top.length + reach) / top.length
        scenario = replace(scenario, string=(replace(top, length=top.length + reach, weight=weight),
                                             *scenario.string[1:]))
    total = scenario.well.depth

    def locked(depth: float) -> bool:
        string = scenario.string if depth >= scenario.string_length else bottom_of_string(scenario.string, depth)
        model = steady_model(replace(scenario, string=string, probes=()))
        return solve_steady(scenario, Operation.TRIP_IN, friction=friction, model=model).locked_up

    depths = np.linspace(0.0, total, max(int(points), 1) + 1)[1:]
    free = 0.0
    for depth in depths:
        if locked(float(depth)):
            stuck = float(depth)
            break
        free = float(depth)
    else:
        return None
    while stuck - free > step:
        middle = 0.5 * (free + stuck)
        if locked(middle):
            stuck = middle
        else:
            free = middle
    return stuck
