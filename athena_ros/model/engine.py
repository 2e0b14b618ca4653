"""The dynamic string model: one explicit state, one generic implicit step (model.md §2–§5).

At every node ``M·a + B·v + K·u = R`` axially and ``J·α + B_r·ω + K_r·θ = R_r``
in rotation.  A scheme (:mod:`athena_ros.model.schemes`) writes a and v as
weighted sums of u_j … u_{j−3}, which turns each step into

    (K + c₀·M + d₀·B + H)·u_j = R + H·u_hold − M·Σ c_k·u_{j−k} − B·Σ d_k·u_{j−k}

with H the diagonal hold springs (held surface, stuck nodes, stuck bottom).
The matrix stays tri-diagonal; one O(n) solve per iteration.  R holds the
along-hole component of the buoyed weight, dynamic friction of sliding nodes,
jar/accelerator loads and applied torques.

Each step iterates (model.md §3): solve axial and torsional → recompute
tension, wall contact force and friction → check the discrete modes (jar and
accelerator modes, a sliding node that would reverse within the step sticks,
a run of stuck nodes whose summed hold reaction exceeds Σμ_s,i·N_i slips, the top-drive torque
limit, a ``stuck_until`` bottom breaking free) → solve again, until the
displacement change is below the tolerance and no mode changed.  The
iteration count is reported; hitting the cap flags non-convergence.

Events between steps (PyBaMM-style, explicit): a sliding node whose resultant
velocity ``sqrt(v² + (ω·r)²)`` (two-point difference) falls below the sticking
velocity sticks at its position; the jar fires, impacts and re-cocks; the top
drive returns from torque limit to speed control once the surface turns at
the commanded speed again; a bit stick starts or ends.

Sign conventions: u positive downhole; tension ``r_e = k_e·(u_{e+1} − u_e)``
positive when stretched; torque ``τ_e = k_r,e·(θ_e − θ_{e+1})`` positive when
the upper end leads clockwise (a top drive turning right against drag reads
positive).  A node's tension and torque are those of the element above it
(node 0: element 0).  The hook load and the surface torque are the reactions
of the surface hold (what the hook and the top drive carry, including node 0's
own half-element); in torque limit the surface torque is the limit.  Reported
displacements are relative to t = 0.

``initial: steady`` solves the FE equations at rest with every contact node
sliding in the direction of the t = 0 surface motion (μ_d·N opposing it, N
iterated with T), with the viscous drag of that motion and the bit torque as
the step applies it: the same sliding equilibrium that
:func:`athena_ros.model.steady.solve_steady` integrates from the bit up, so the
dynamic run starts without a transient (test_steady_vs_dynamic checks the two,
test_steady_rotation that the start holds to 1e-3 for 2 s).  The history rows
are the uniform motion, so the first step sees the same velocities and no
acceleration.  The torsional static solve regularises only what is singular
(cable nodes, a torque-carrying piece hanging on cable); a fixed point that
does not converge raises :class:`ConvergenceError`.

Friction of a sliding node acts with magnitude μ_d·N against its direction of
motion at the start of the step (or, right after a slip, against the hold
reaction that broke it free); the split between axial force and torque is
``v_ax/|v_res|`` and ``ω·r/|v_res|``.  Taking the direction from the start of
the step and sticking a node that would reverse makes the law free of
chatter.  Without a static coefficient (``friction.static`` omitted) the
threshold to slip is μ_d·N: plain Coulomb friction with no stick-slip jump.
A node touches the wall when N exceeds :attr:`Engine.contact_floor` (a
numerical zero, 1e-9 of the heaviest node's weight).

**Friction by interval** (``friction.intervals``: cased and open hole by md,
fixed in the hole).  μ_d and μ_s are per-node arrays, computed once in
``__init__`` by :func:`~athena_ros.model.friction.node_factors` (each node the
mean factor over its share of hole): ``Engine.mu_dynamic`` (n+1,) multiplies N
wherever the scalar did (the step's friction, the equilibrium of the initial
state); the stuck-run test takes ``Engine.mu_static`` (now the largest μ_s, a
float) and ``Engine.static_ratio`` (n+1,) = μ_s,i / that, so a run's capacity
is Σ μ_s,i·N_i.  Without intervals the arrays hold the scalars and the ratio is
exactly 1.0: the same floating-point results as the scalar code.

Breakaway is tested on stuck runs, not nodes (model.md §4 "Mesh independence").
A stuck node is held by a hold spring, a numerical device 1e6 times stiffer
than any element.  Between stuck nodes nothing moves, so the elements of a
stuck stretch keep the forces they had when it stuck and any new load lands on
the hold spring of the first stuck node it reaches: the static friction of a
stuck stretch is statically indeterminate, and the hold springs resolve it in
the worst way, all on one node.  Tested node by node, a stiff BHA then peels
off one node at a time at μ_s·N_i above its dynamic drag, and its breakaway
falls towards μ_d·ΣN·r as the elements shrink.  Physically a stretch spreads
the load over its contacts as far as their tangential compliance lets it: a
contact slides after a presliding displacement δ (wall climbing of a pipe
turned on the low side, shear of the mud cake), and a stretch of length L
spreads a load at its end over the transfer length ``ℓ = sqrt(δ/(μ_s·n·c))``
(n the normal force per length, c = 1/EA axially, r²/GJ in rotation: a bar on
an elastic foundation of stiffness μ_s·n/δ).  A stretch shorter than ℓ
mobilises all its contacts together and breaks away as one body at μ_s·ΣN; a
longer one first slips at its loaded end, at μ_s·n·ℓ, and yields piece by
piece.  So (:func:`athena_ros.model.kernel.slipping_runs`): consecutive stuck nodes that
the string holds together form a run, cut from its top into pieces no longer
than that transfer length; a piece slips when the resultant of its summed hold
reactions exceeds its summed capacity, and all its nodes slide against it.
The step's own solve then sorts out what moves with the load: a stiff piece
moves as one, nodes that feel only their own friction reverse and stick again
(the rule above).  δ = :data:`PRESLIDING_DISPLACEMENT` (1 cm, not measured)
makes ℓ ~140 m of 8 in drill collars in torsion and 90–290 m of wireline
cable: a BHA of a few hundred feet breaks away as one body, a stuck cable in
pieces.  test_breakaway.py checks breakaway, stick-slip period and
peak speed against the torsional pendulum at 100, 50 and 25 ft elements;
docs/physics-notes.md gives the argument and the numbers.
"""

from __future__ import annotations

import copy
import enum
import math
from dataclasses import dataclass, field
from typing import NamedTuple

import numpy as np
from numpy.typing import NDArray

from athena_ros.errors import ConvergenceError
from athena_ros.model import geometry_update, kernel, payout
from athena_ros.model.commands import Event, SurfaceCommand
from athena_ros.model.config import BottomCondition, FrictionSpec, InitialState, Scenario, SectionKind
from athena_ros.model.contact import ContactModel, build_contact_model
from athena_ros.model.elements import (
    AcceleratorModel,
    JarCondition,
    JarModel,
    JarState,
    accelerator_linearisation,
    accelerator_mode,
    jar_linearisation,
    jar_position,
)
from athena_ros.model.friction import node_factors
from athena_ros.model.mesh import Mesh, build_mesh, node_below_share
from athena_ros.model.schemes import weights
from athena_ros.model.timeline import profile_value
from athena_ros.model.tridiag import solve_tridiagonal, stiffness_bands
from athena_ros.model.well import WellPath, node_geometry

FloatArray = NDArray[np.float64]
IntArray = NDArray[np.int64]
BoolArray = NDArray[np.bool_]

#: Hold springs are this many times the stiffest element spring (model.md §1 "a very large spring").
HOLD_FACTOR = 1e6
#: Below this bottom speed (rad/s) a bit torque is applied as a linear (viscous) law, to avoid chatter.
BIT_TORQUE_REFERENCE_SPEED = 0.1
#: Presliding displacement δ of a wall contact, m: how far a stuck stretch may deform under its own static
#: friction and still break away as one body (the length it holds together; module docstring).
PRESLIDING_DISPLACEMENT = 0.01
#: Fixed-point iterations the initial equilibrium may take (T ↔ N) before it raises.
EQUILIBRIUM_ITERATIONS = 200


class TopDriveMode(enum.Enum):
    SPEED = "speed"
    TORQUE_LIMIT = "torque_limit"


class ProbeValues(NamedTuple):
    tension: float
    torque: float
    displacement: float
    velocity: float
    rotary_speed: float
    normal_force: float
    stuck: bool


@dataclass(frozen=True, kw_only=True, eq=False)
class Snapshot:
    """The model's outputs at one instant (model.md §6), SI."""

    time: float
    hookload: float
    surface_torque: float
    tension: FloatArray
    torque: FloatArray
    displacement: FloatArray
    velocity: FloatArray
    rotary_speed: FloatArray
    normal_force: FloatArray
    stuck: BoolArray
    jar_state: str
    jar_force: float
    jar_position: float
    max_tension: float
    max_tension_md: float
    max_torque: float
    max_torque_md: float
    stuck_nodes: int
    iterations: int
    converged: bool
    top_drive_mode: str
    buckling: NDArray[np.int64]  # (n+1,) 0 none, 1 sinusoidal, 2 helical
    probe_nodes: dict[str, int] = field(default_factory=dict)
    #: (n+1,) tension and torque *at* each node's point (see :func:`point_values`); node 0 the surface
    #: reactions, node n the bottom's applied load.  ``tension``/``torque`` are the element above.
    tension_at_node: FloatArray | None = None
    torque_at_node: FloatArray | None = None
    bottom_held: bool = False  # a stuck / stuck_until bottom holds the bottom node axially

    def probe(self, name: str) -> ProbeValues:
        """What probe ``name`` reports (README "What each probe reports").

        Tension and torque at the probe's node point (surface: the hook load
        and the top-drive torque; bottom: the bottom's applied load; a section
        top: the force just below the top, the section's own); the kinematics,
        normal force and stuck flag of the node (the bottom reads stuck while
        a stuck bottom holds it).
        """
        i = self.probe_nodes[name]
        tension = self.tension if self.tension_at_node is None else self.tension_at_node
        torque = self.torque if self.torque_at_node is None else self.torque_at_node
        stuck = bool(self.stuck[i]) or (self.bottom_held and i == self.stuck.size - 1)
        return ProbeValues(
            tension=float(tension[i]),
            torque=float(torque[i]),
            displacement=float(self.displacement[i]),
            velocity=float(self.velocity[i]),
            rotary_speed=float(self.rotary_speed[i]),
            normal_force=float(self.normal_force[i]),
            stuck=stuck,
        )


@dataclass(frozen=True, kw_only=True, eq=False)
class State:
    """Everything the step needs from the past: the integrator state (model.md §2, §4, §5).

    ``u``/``theta`` rows are (u_{j}, u_{j−1}, u_{j−2}) after step j, i.e. the
    history of the next step.  ``dts`` are (dt_j, dt_{j−1}).
    """

    time: float
    u: FloatArray  # (3, n+1) m
    theta: FloatArray  # (3, n+1) rad
    dts: tuple[float, float]
    surface_position: float  # hold position of node 0, m
    surface_angle: float  # hold angle of node 0 in speed control, rad
    top_drive: TopDriveMode
    top_drive_sign: float  # sign of the limit torque while in torque limit
    stuck: BoolArray  # (n+1,)
    stick_u: FloatArray
    stick_theta: FloatArray
    slide_direction: FloatArray  # (n+1, 2) unit (axial, tangential) direction of motion
    bottom_axial_hold: float | None  # hold position of the bottom node, m
    bottom_angle_hold: float | None  # hold angle of the bottom node, rad
    jar: JarCondition
    accelerator: int
    tension: FloatArray  # (n,) element tension, N
    torque: FloatArray  # (n,) element torque, N·m
    normal_force: FloatArray  # (n+1,) N
    hookload: float  # surface reaction, N (+ = the surface holds the string up)
    surface_torque: float  # torque the top drive applies at node 0, N·m
    bottom_force: float = 0.0  # what the bottom condition pulls the bottom node downhole with, N
    bottom_torque: float = 0.0  # what the bottom condition resists the bottom node's rotation with, N·m
    iterations: int = 0
    converged: bool = True
    on_bottom: bool = False  # the bottom node stands on TD (held there by bottom_axial_hold; it can lift off)


class Engine:
    """The string model of one scenario, stepped by the caller (``simulate`` or the live twin).

    **A string that moves through the surface** (model.md §8, issue 10; :mod:`athena_ros.model.payout`,
    docs/moving-string.md): ``SurfaceCommand.velocity``/``position`` pays rest length of the top
    section in (+) or pulls it out (−).  Between splits no matrix changes: node 0 is a material node
    held by the surface hold and the material above it (the *stub*, < one element) moves with the
    surface, its weight on the hook and its stretch in the hold target; past one element of payout
    the stub becomes a new top element (split), pulled half an element out of the hole the top
    element leaves the mesh (merge), with momentum and the tension field carried over (payout.py).
    The API that follows the string (all current after every step):

    * :attr:`node_md` (n_nodes,) current MD of every node, m (node 0: the stub's length below the
      surface, in [−h/2, h)); :attr:`n_nodes`; :attr:`tool_md` (= ``node_md[-1]``);
      :attr:`length_in_hole` (rest length in the hole = initial + :attr:`payout`, exact);
    * :attr:`topology_version` (+1 on every split/merge: a caller caching per-node or per-element
      arrays, e.g. ``section_nodes()`` ranges or breaking loads from ``mesh``, refreshes them then);
      ``mesh`` is replaced by the mesh of the string now in the hole (``mesh.node_md``: rest length
      from node 0), ``probe_nodes`` updated in place (named sections, cablehead and bottom follow
      their material node; ``md`` probes the node nearest their fixed MD);
    * after every split/merge :meth:`refresh_geometry` is called (the geometry at the nodes' MDs);
    * pulling out past the top section records the event ``pulled_out`` and raises
      :class:`~athena_ros.errors.PulledOutError` (exit 1) before the step.
    """

    def __init__(self, scenario: Scenario, *, fast_arithmetic: bool = True) -> None:
        """Set the model of ``scenario`` up at t = 0.

        ``fast_arithmetic`` (the default): step with :func:`kernel.step_fast`
        (cached static matrices, factorisations kept while the holds and modes
        stay, fused substitutions, the skipped redundant iteration; kernel.py
        "Arithmetic"): the same model to rounding and within the solver
        tolerance.  ``False``: :func:`kernel.step`, version 1's arithmetic,
        which reproduces main's pure-Python engine (the reference golden
        outputs) to 1e-9; a stick-slip run diverges between the two in detail
        (thresholds), not in its statistics (test_golden.py).
        """
        self.scenario = scenario
        self._fast_arithmetic = fast_arithmetic
        self.mesh: Mesh = build_mesh(
            scenario.string,
            element_length=scenario.solver.element_length,
            fluid_density=scenario.well.fluid_density,
        )
        mesh = self.mesh
        self.path = WellPath.from_spec(scenario.well)
        self.geometry = node_geometry(self.path, mesh.node_md)
        self.contact: ContactModel = build_contact_model(
            mesh, self.geometry, hole_diameter=scenario.well.hole_diameter
        )
        self.gravity = mesh.node_buoyed_weight * self.geometry.cos_inclination
        self.k_axial = mesh.axial_stiffness.copy()
        self.k_torsion = mesh.torsional_stiffness.copy()
        self.axial_bands = stiffness_bands(self.k_axial)
        self.torsion_bands = stiffness_bands(self.k_torsion)
        self.hold_axial = HOLD_FACTOR * float(self.k_axial.max())
        self.hold_torsion = HOLD_FACTOR * float(self.k_torsion.max()) if self.k_torsion.max() > 0 else 1.0
        self.rotation = bool(mesh.rotation_active.any())
        self.inactive_rotation = (~mesh.rotation_active).astype(float)
        #: Nodes the surface turns: joined to node 0 by an unbroken chain of torque-carrying elements.
        self.driven_rotation = np.concatenate([[True], np.cumprod(self.k_torsion > 0.0).astype(bool)])
        self.driven_rotation &= mesh.rotation_active

        damping = scenario.damping
        self.damping_axial = damping.viscous * mesh.node_length
        self.damping_torsion = damping.viscous * mesh.node_length * mesh.node_radius**2
        self.beta = damping.stiffness_proportional
        # B = β·K over the ordinary elements only: a jar in free travel or an accelerator on its
        # spring must not keep the dashpot of its steel stiffness (it would hold the jar shut).
        k_damped = self.k_axial.copy()
        for special in (mesh.jar_element, mesh.accelerator_element):
            if special is not None:
                k_damped[special] = 0.0
        self.axial_damping_bands = stiffness_bands(self.beta * k_damped)
        self.torsion_damping_bands = stiffness_bands(self.beta * self.k_torsion)

        friction = scenario.friction
        #: (n+1,) μ_d and μ_s of each node (friction.intervals by md; the scalars in every node without them).
        self.mu_dynamic, mu_static = node_factors(mesh, friction)
        #: The stuck-run test takes μ_s,i = mu_static · static_ratio[i] (kernel.slipping_runs): the largest μ_s
        #: and each node's share of it, exactly 1.0 everywhere with one factor.
        self.mu_static = float(mu_static.max()) if mu_static.size else 0.0
        self.static_ratio = mu_static / self.mu_static if self.mu_static > 0.0 else np.ones_like(mu_static)
        self.sticking_velocity = friction.sticking_velocity if friction else 0.0
        self.friction_on = friction is not None and bool(np.any(self.mu_dynamic > 0.0))
        #: A node touches the wall (and can stick) when its normal force exceeds this numerical zero, N:
        #: round-off of T·Δt̂ on a straight hole or of a weightless piece must not make a contact.
        self.contact_floor = 1e-9 * max(float(np.max(np.abs(mesh.node_buoyed_weight))), 1e-300)
        self.rigid_measure = self._rigid_measure()
        self.stick_slip = friction is not None and (
            friction.static is not None or any(i.static is not None for i in friction.intervals)
        )

        self.jar = self._jar_model()
        self.accelerator_model = self._accelerator_model()
        #: Without friction, special elements, a torque limit or a breakable bottom one solve is exact.
        self.linear = not (
            self.friction_on
            or self.jar is not None
            or self.accelerator_model is not None
            or scenario.surface.torque_limit is not None
            or scenario.bottom.condition is BottomCondition.STUCK_UNTIL
        )
        self.probe_nodes = self._probe_nodes()
        self.below_share = node_below_share(mesh)
        self.events: list[Event] = []
        self._weight_cache: dict[tuple[float, float, float], FloatArray] = {}
        self._state_view: State | None = None
        self._build_arrays()
        initial = self._initial_state()
        self._load_state(initial)
        self.initial_u = initial.u[0].copy()
        self.initial_theta = initial.theta[0].copy()
        self.surface_origin = float(initial.u[0][0])
        self._scalars[kernel.P_U0_BOTTOM] = self.initial_u_bottom
        # Issue 10: the hole bottom (kernel.hole_bottom) and the geometry that follows the nodes (refresh_geometry).
        self._scalars[kernel.P_TD_U] = geometry_update.td_displacement(self)
        #: The hole bottom's P_TD_U; with ``bottom.at_depth`` the landing depth's stands in for it until the tool
        #: lands there and sticks (:meth:`_land`; both at set-up, as td_displacement: the bottom node's u never shifts).
        self._td_u = float(self._scalars[kernel.P_TD_U])
        at_depth = scenario.bottom.at_depth
        if at_depth is not None:
            self._scalars[kernel.P_TD_U] = self.initial_u_bottom + max(at_depth - float(mesh.node_md[-1]), 0.0)
        self._geometry_follower = geometry_update.GeometryFollower(self)
        # Issue 10: payout and pull-in at the surface, material coordinates (payout.py; must come last).
        self._spool = payout.Spool(self)
        self._last_dt = scenario.solver.dt
        #: Steps done by the last :meth:`advance` (also when it raised).
        self.advanced = 0

    # ------------------------------------------------------------------ set-up

    @property
    def time(self) -> float:
        return float(self._scalars[kernel.S_TIME])

    @property
    def node_md(self) -> FloatArray:
        """Current MD of every node, m, shape (n_nodes,): rest MD plus the displacement since (payout.py)."""
        return self._spool.node_md(self)

    @property
    def n_nodes(self) -> int:
        """Nodes in the mesh now (changes as elements split and merge at the surface)."""
        return self.mesh.n_nodes

    @property
    def length_in_hole(self) -> float:
        """Rest length of string in the hole, m: the initial length plus the payout (exact)."""
        return self._spool.length_in_hole

    @property
    def payout(self) -> float:
        """Rest length of the top section paid into the hole since t = 0, m (− pulled out)."""
        return self._spool.payout

    @property
    def surface_travel(self) -> float:
        """The surface's travel since t = 0, m (+ into the hole): ``SurfaceCommand.position``'s measure (the depth
        counter: string through the sheave, stretched at the surface tension; payout.py)."""
        return self._spool.travel

    @property
    def tool_md(self) -> float:
        """Current MD of the bottom node, m (``node_md[-1]``)."""
        nodes, index = self._nodes, self._index
        return float(self._spool.offset[-1] + nodes[kernel.R_U + index[kernel.I_RING_U], -1])

    @property
    def topology_version(self) -> int:
        """Incremented on every split/merge at the surface: a caller caching per-node arrays refreshes them."""
        return self._spool.version

    def set_friction(self, friction: FrictionSpec) -> None:
        """Friction factors from the next step on (live calibration, twin/calibration.py): each node's μ_d
        and μ_s as set-up computes them (:func:`~athena_ros.model.friction.node_factors`); the state (stuck
        nodes, slide directions, the string's position) is kept.  The engine must have been built with
        friction (a friction-free engine skips the contact work): ValueError otherwise, or if ``friction``
        switches stick-slip on or off.
        """
        mu_dynamic, mu_static = node_factors(self.mesh, friction)
        stick_slip = friction.static is not None or any(i.static is not None for i in friction.intervals)
        if not self.friction_on or not bool(np.any(mu_dynamic > 0.0)) or stick_slip != self.stick_slip:
            msg = "set_friction: the engine's friction can be changed, not switched on or off (nor its stick-slip)"
            raise ValueError(msg)
        self.mu_dynamic = mu_dynamic
        self.mu_static = float(mu_static.max()) if mu_static.size else 0.0
        self.static_ratio = mu_static / self.mu_static if self.mu_static > 0.0 else np.ones_like(mu_static)
        self.sticking_velocity = friction.sticking_velocity
        self._nodes[kernel.R_MU_D] = self.mu_dynamic
        self._nodes[kernel.R_SRATIO] = self.static_ratio
        self._scalars[kernel.P_MU_S] = self.mu_static
        self._scalars[kernel.P_VSTICK] = self.sticking_velocity
        # Issue 10: intervals are fixed in the hole: each node takes those of its current depth (geometry_update).
        self._geometry_follower.set_friction(friction)
        if friction.intervals:
            self.refresh_geometry()

    def pop_events(self) -> list[Event]:
        """The events (:class:`Event`) recorded since the last call, oldest first, and forget them.

        ``events`` keeps every event until drained: an offline run reads the
        whole list at its end, a long-lived caller (the live twin) drains it
        now and then so that it does not grow without bound.
        """
        drained, self.events = self.events, []
        return drained

    # ------------------------------------------------------------------ copies (forecast, what-if)

    #: Attributes a fork shares with its original instead of copying: the scenario and the well path
    #: (immutable: the hole does not change).  Everything else (every flat array, the mesh, geometry and
    #: contact model a moving string updates, the caches, the events, any attribute added later) is copied.
    FORK_SHARED = ("scenario", "path")

    def fork(self) -> Engine:
        """An independent engine in this engine's state, now (``athena forecast``, the live forecast).

        ``copy.deepcopy`` of the engine with the :data:`FORK_SHARED` objects shared: every numpy
        array (the kernel's flat state with its cached factorisations, the model rows), the Python-side
        state (events, weight cache, whatever attributes the engine has) is copied, so stepping the
        fork N steps gives bit for bit what stepping this engine N steps gives, and never changes this
        engine (test_forecast.py).  Generic on purpose: a new attribute is copied without a change here;
        one that must be shared for speed has to be immutable during a step to join FORK_SHARED.
        About 0.5 ms for 1,000 elements.
        """
        memo: dict[int, object] = {}
        for name in self.FORK_SHARED:
            if name in self.__dict__:
                value = self.__dict__[name]
                memo[id(value)] = value
        return copy.deepcopy(self, memo)

    @property
    def bottom_force(self) -> float:
        """What the bottom condition pulls the bottom node downhole with after the last step, N (a scalar read)."""
        return float(self._scalars[kernel.S_BOT_F])

    def checkpoint(self) -> Engine:
        """A saved copy of the current state (a :meth:`fork` not to be stepped): :meth:`restore` returns to it."""
        return self.fork()

    def restore(self, checkpoint: Engine) -> None:
        """Go back to ``checkpoint`` (from :meth:`checkpoint`; it stays usable for another restore).

        Arrays of the same shape are written in place (views of them stay valid); anything else
        (an array whose size changed with the string's length, a Python attribute) is replaced by a copy.
        """
        if not isinstance(checkpoint, Engine) or checkpoint.scenario is not self.scenario:
            msg = "restore takes a checkpoint of an engine of the same scenario"
            raise ValueError(msg)
        copied = checkpoint.fork().__dict__
        for name in [n for n in self.__dict__ if n not in copied]:
            del self.__dict__[name]
        for name, value in copied.items():
            mine = self.__dict__.get(name)
            if (isinstance(mine, np.ndarray) and isinstance(value, np.ndarray) and mine.shape == value.shape
                    and mine.dtype == value.dtype and mine.flags.writeable):
                np.copyto(mine, value)
            else:
                self.__dict__[name] = value

    def _jar_model(self) -> JarModel | None:
        e = self.mesh.jar_element
        if e is None:
            return None
        section = self.mesh.sections[int(self.mesh.element_section[e])]
        return JarModel(
            element=e,
            stiffness=float(self.k_axial[e]),
            stroke=section.stroke or 0.0,
            up_release=section.up_release if section.up_release is not None else math.inf,
            down_release=section.down_release if section.down_release is not None else math.inf,
        )

    def _accelerator_model(self) -> AcceleratorModel | None:
        e = self.mesh.accelerator_element
        if e is None:
            return None
        section = self.mesh.sections[int(self.mesh.element_section[e])]
        return AcceleratorModel(
            element=e,
            steel_stiffness=float(self.k_axial[e]),
            spring_stiffness=section.stiffness or float(self.k_axial[e]),
            stroke=section.stroke or 0.0,
        )

    def section_nodes(self) -> dict[str, slice]:
        """Node range of each section by label (its name, else ``KIND_INDEX``, e.g. ``pipe_2``)."""
        mesh = self.mesh
        ranges = {}
        for index, section in enumerate(mesh.sections):
            top = int(mesh.section_top_node[index])
            bottom = top + int(np.count_nonzero(mesh.element_section == index))
            ranges[section.name or f"{section.kind.value}_{index + 1}"] = slice(top, bottom + 1)
        return ranges

    def _probe_nodes(self) -> dict[str, int]:
        mesh = self.mesh
        nodes = {"surface": 0, "bottom": mesh.n_nodes - 1}
        kinds = [s.kind for s in mesh.sections]
        for index, section in enumerate(mesh.sections):
            if index > 0 and kinds[index - 1] is SectionKind.CABLE and section.kind is not SectionKind.CABLE:
                nodes.setdefault("cablehead", int(mesh.section_top_node[index]))
            if section.name:
                nodes[section.name] = int(mesh.section_top_node[index])
        for probe in self.scenario.probes:
            nodes[probe.name] = int(np.argmin(np.abs(mesh.node_md - probe.md)))
        return nodes

    def _initial_state(self) -> State:
        """Static equilibrium (``rest``) or steady motion (``steady``) at t = 0 (scenario.md "Initial state").

        ``steady``: every node moves with the surface's axial velocity V and,
        where the surface turns it, its rotary speed ω.  The history rows are
        that uniform motion (``u_{−k} = u₀ − k·dt·V``, ``θ_{−k} = θ₀ − k·dt·ω``),
        so every scheme reads v = V, ω and zero acceleration at t = 0; the
        forces are the equilibrium of :meth:`_equilibrium` with the loads of
        that motion (μ_d·N against the sliding direction, the viscous drag B·v,
        the bit torque as the step applies it at ω).  The first step then
        finds the same forces and the start holds.
        """
        scenario = self.scenario
        n1 = self.mesh.n_nodes
        steady = scenario.initial is InitialState.STEADY
        velocity = profile_value(scenario.surface.velocity, 0.0) if steady else 0.0
        rotary = profile_value(scenario.surface.rotary_speed, 0.0) if steady else 0.0
        radius = self.mesh.node_radius
        turning = rotary * self.driven_rotation  # (n+1,) rad/s: what the surface turns
        direction = np.zeros((n1, 2))
        if steady and (velocity != 0.0 or rotary != 0.0):
            vx = np.full(n1, velocity)
            vt = turning * radius
            norm = np.hypot(vx, vt)
            moving = norm > 0
            direction[moving, 0] = vx[moving] / norm[moving]
            direction[moving, 1] = vt[moving] / norm[moving]
        bit_torque = scenario.bottom.bit_torque or 0.0
        omega_bit = float(turning[-1])
        # The step's bit law (τ = −T_bit·ω/max(|ω|, ω_ref)) at the steady bit speed.
        static_bit = -bit_torque * omega_bit / max(abs(omega_bit), BIT_TORQUE_REFERENCE_SPEED) if steady else 0.0
        drag = (self.damping_axial * velocity, self.damping_torsion * turning)
        u0, theta0, tension, torque, normal = self._equilibrium(direction, static_bit, drag)
        dt = scenario.solver.dt
        history = np.arange(3)[:, None] * dt
        u = u0[None, :] - history * velocity
        theta = theta0[None, :] - history * turning
        friction_possible = self.friction_on and not steady
        stuck = (normal > self.contact_floor) & friction_possible
        stuck[0] = False
        condition = scenario.bottom.condition
        held = condition in (BottomCondition.STUCK, BottomCondition.STUCK_UNTIL) and scenario.bottom.at_depth is None
        bottom_axial = float(u0[-1]) if held else None
        bottom_angle = float(theta0[-1]) if held else None
        stick = scenario.bottom.bit_stick
        if stick is not None and stick.at <= 0.0 and (stick.release_at is None or stick.release_at > 0.0):
            bottom_angle = float(theta0[-1])
        if bottom_axial is not None or bottom_angle is not None:
            stuck[-1] = False
        accel = 0
        if self.accelerator_model is not None:
            e = self.accelerator_model.element
            accel = accelerator_mode(self.accelerator_model, float(u0[e + 1] - u0[e]))
        return State(
            time=0.0,
            u=u,
            theta=theta,
            dts=(dt, dt),
            surface_position=float(u0[0]),
            surface_angle=float(theta0[0]),
            top_drive=TopDriveMode.SPEED,
            top_drive_sign=1.0,
            stuck=stuck,
            stick_u=u0.copy(),
            stick_theta=theta0.copy(),
            slide_direction=direction,
            bottom_axial_hold=bottom_axial,
            bottom_angle_hold=bottom_angle,
            jar=JarCondition() if self.jar is not None else JarCondition(state=JarState.NONE),
            accelerator=accel,
            tension=tension,
            torque=torque,
            normal_force=normal,
            # The equilibrium held node 0 at u = 0, θ = 0 by the hold springs: their reactions.
            hookload=self.hold_axial * float(u0[0]),
            surface_torque=-self.hold_torsion * float(theta0[0]) if self.mesh.rotation_active[0] else 0.0,
            # Every bottom hold starts where the free string puts it: only the bit torque acts.
            bottom_torque=-static_bit if bottom_angle is None else 0.0,
        )

    def _equilibrium(
        self,
        direction: FloatArray,
        bit_torque: float,
        drag: tuple[FloatArray | float, FloatArray | float] = (0.0, 0.0),
    ) -> tuple[FloatArray, FloatArray, FloatArray, FloatArray, FloatArray]:
        """Static (or steady-sliding) equilibrium with the surface held at 0 and the bottom free.

        Axially ``K·u = W − μ_d·N(T)·d_ax − B·V`` and in rotation
        ``K_r·θ = −μ_d·N·r·d_tan − B_r·ω + τ_bit`` (μ_d the per-node array) (``drag`` = (B·V, B_r·ω), the
        viscous forces of the steady motion).  Sliding nodes (``direction`` ≠ 0)
        carry dynamic friction μ_d·N(T) against their direction; N depends on
        T, so the axial solve is a fixed point, iterated until the displacement
        changes by less than ``1e-9 m + 1e-12·|u|``; if it does not within
        :data:`EQUILIBRIUM_ITERATIONS` it raises :class:`ConvergenceError`
        rather than starting the run from a state that is not an equilibrium.

        The torsional solve has node 0 held by the surface hold spring and is
        regular wherever the surface's chain of torque-carrying elements
        reaches.  Only what is singular is regularised: nodes that carry no
        torque (cable) get a unit diagonal and no load, and a torque-carrying
        piece that hangs on cable (a tool below a wireline: nothing turns it)
        is held at θ = 0 by the hold spring with no load.  No spring to ground
        touches the driven string, so the torque it carries is exactly the
        load below (a spring on every node would leak torque to ground: ~n²).
        """
        mesh = self.mesh
        n1 = mesh.n_nodes
        lower, diag, upper = (b.copy() for b in self.axial_bands)
        diag[0] += self.hold_axial
        # A spring bottom is anchored where the free string hangs: it carries no load at t = 0.
        tension = np.zeros(mesh.n_elements)
        normal = np.zeros(n1)
        u = np.zeros(n1)
        axial_drag, torsion_drag = drag
        change = math.inf
        for _ in range(EQUILIBRIUM_ITERATIONS):
            node_tension = _node_values(tension)
            normal = self.contact.normal_force(node_tension) if self.friction_on else np.zeros(n1)
            friction = self.mu_dynamic * normal
            rhs = self.gravity - friction * direction[:, 0] - axial_drag
            accel_mode = (
                accelerator_mode(self.accelerator_model, float(u[self.accelerator_model.element + 1]
                                                               - u[self.accelerator_model.element]))
                if self.accelerator_model
                else 0
            )
            lo, di, up, r_add = self._assemble_special(lower, diag, upper, None, accel_mode)
            u_new = solve_tridiagonal(lo, di, up, rhs + r_add)
            tension_new = self._element_tension(u_new, None, accel_mode)
            change = float(np.max(np.abs(u_new - u)))
            u, tension = u_new, tension_new
            if not (math.isfinite(change) and change < 1e3 * self.scenario.string_length):
                break
            if change < 1e-9 + 1e-12 * float(np.max(np.abs(u))):
                break
        else:
            change = math.nan
        if not change < 1e-9 + 1e-12 * float(np.max(np.abs(u))):
            raise ConvergenceError(
                f"the initial equilibrium (initial: {self.scenario.initial.value}) did not converge in "
                f"{EQUILIBRIUM_ITERATIONS} iterations: wall contact and tension feed each other without a "
                "fixed point (a string pushed into lock-up?); try initial: rest, less friction or a lighter string"
            )
        theta = np.zeros(n1)
        torque = np.zeros(mesh.n_elements)
        if self.rotation:
            lo_r, di_r, up_r = (b.copy() for b in self.torsion_bands)
            driven = self.driven_rotation
            floating = mesh.rotation_active & ~driven
            di_r = di_r + self.inactive_rotation + floating * self.hold_torsion
            di_r[0] += self.hold_torsion
            rhs_r = -self.mu_dynamic * normal * mesh.node_radius * direction[:, 1] - torsion_drag
            rhs_r[-1] += bit_torque
            theta = solve_tridiagonal(lo_r, di_r, up_r, rhs_r * driven)
            torque = self.k_torsion * (theta[:-1] - theta[1:])
        return u, theta, tension, torque, normal

    # ------------------------------------------------------------------ step pieces

    def _assemble_special(
        self,
        lower: FloatArray,
        diag: FloatArray,
        upper: FloatArray,
        jar: JarCondition | None,
        accel_mode: int,
    ) -> tuple[FloatArray, FloatArray, FloatArray, FloatArray]:
        """Patch the bands for the jar's and accelerator's current modes; return their R loads."""
        r_add = np.zeros(diag.size)
        patched = False
        for element, k_base, (k_mode, r0) in self._special_modes(jar, accel_mode):
            if not patched:
                lower, diag, upper = lower.copy(), diag.copy(), upper.copy()
                patched = True
            dk = k_mode - k_base
            diag[element] += dk
            diag[element + 1] += dk
            upper[element] -= dk
            lower[element + 1] -= dk
            r_add[element] += r0
            r_add[element + 1] -= r0
        return lower, diag, upper, r_add

    def _special_modes(
        self, jar: JarCondition | None, accel_mode: int
    ) -> list[tuple[int, float, tuple[float, float]]]:
        modes: list[tuple[int, float, tuple[float, float]]] = []
        if self.jar is not None and jar is not None and jar.state is not JarState.NONE:
            modes.append((self.jar.element, self.jar.stiffness, jar_linearisation(self.jar, jar)))
        if self.accelerator_model is not None:
            a = self.accelerator_model
            modes.append((a.element, a.steel_stiffness, accelerator_linearisation(a, accel_mode)))
        return modes

    def _element_tension(self, u: FloatArray, jar: JarCondition | None, accel_mode: int) -> FloatArray:
        tension = self.k_axial * (u[1:] - u[:-1])
        for element, _, (k_mode, r0) in self._special_modes(jar, accel_mode):
            tension[element] = k_mode * (u[element + 1] - u[element]) + r0
        return tension

    def _rigid_measure(self) -> FloatArray:
        """(n,) ``L_e²·c_e/δ`` per element: its share of the rigid-length measure of a stuck run.

        Contacts that slide after a presliding displacement δ at μ_s·n per
        length are an elastic foundation of stiffness μ_s·n/δ per length under
        a string of compliance c per length (``1/EA`` axially, ``r²/GJ`` in
        rotation, a twist θ sliding the surface by r·θ; the larger counts).  A
        load at one end spreads over the transfer length
        ``ℓ = sqrt(δ/(μ_s·n·c))``: a stretch shorter than ℓ moves as one body
        (its own deformation under its static friction, ~μ_s·n·c·L²/2, stays
        below δ/2), a longer one first slips at its loaded end, at
        ``μ_s·n·ℓ = sqrt(μ_s·n·δ/c)``.  A stretch holds together while
        ``Σ_e L_e·sqrt(μ_s·n_e·c_e/δ) ≤ 1`` over its elements; this returns
        ``L_e²·c_e/δ``, which :func:`kernel.slipping_runs` multiplies by μ_s·n_e
        under the root.
        """
        mesh = self.mesh
        length = mesh.element_length
        axial = 1.0 / np.maximum(self.k_axial * length, 1e-300)  # 1/EA
        radius = mesh.element_property("outer_radius")
        torsion = np.where(self.k_torsion > 0.0, radius**2 / np.maximum(self.k_torsion * length, 1e-300), 0.0)
        compliance = np.maximum(axial, torsion)
        return np.asarray(length**2 * compliance / PRESLIDING_DISPLACEMENT, dtype=float)

    # ------------------------------------------------------------------ the flat state

    def _build_arrays(self) -> None:
        """Allocate the kernel's arrays (kernel.py) and fill the model rows and parameters."""
        mesh = self.mesh
        n1 = mesh.n_nodes
        nodes = np.zeros((kernel.ROWS, n1))
        nodes[kernel.R_MASS] = mesh.node_mass
        nodes[kernel.R_INERTIA] = mesh.node_inertia
        nodes[kernel.R_GRAVITY] = self.gravity
        nodes[kernel.R_DAMP_AX] = self.damping_axial
        nodes[kernel.R_DAMP_TO] = self.damping_torsion
        nodes[kernel.R_RADIUS] = mesh.node_radius
        nodes[kernel.R_ACTIVE] = mesh.rotation_active
        nodes[kernel.R_INACTIVE] = self.inactive_rotation
        nodes[kernel.R_K_AX, :-1] = self.k_axial
        nodes[kernel.R_K_TO, :-1] = self.k_torsion
        bands = (
            (kernel.R_KL_AX, self.axial_bands),
            (kernel.R_KL_TO, self.torsion_bands),
            (kernel.R_BL_AX, self.axial_damping_bands),
            (kernel.R_BL_TO, self.torsion_damping_bands),
        )
        for row, (lower, diag, upper) in bands:
            nodes[row], nodes[row + 1], nodes[row + 2] = lower, diag, upper
        contact = self.contact
        nodes[kernel.R_NODE_LEN] = contact.node_length
        nodes[kernel.R_EI] = contact.bending_stiffness
        nodes[kernel.R_CLEAR] = contact.clearance
        nodes[kernel.R_F_S] = contact.sinusoidal_load
        nodes[kernel.R_F_H] = contact.helical_load
        nodes[kernel.R_TOOL] = contact.tool_bending_force
        self._nodes = nodes
        # The contact pieces of each node's share of hole (contact.py): (a_p, Δt̂_p) rows.
        self._pieces = np.ascontiguousarray(np.hstack([contact.piece_weight_normal, contact.piece_delta_tangent]))
        # The same pieces for the fast path: each node's first as rows, the others as (node, a, Δt̂) rows.
        counts = np.diff(np.append(contact.piece_offset, self._pieces.shape[0]))
        slots = np.zeros((6, n1))
        has = counts > 0
        slots[:, has] = self._pieces[contact.piece_offset[has]].T
        extra = [np.concatenate([[float(i)], self._pieces[contact.piece_offset[i] + k]])
                 for i in range(n1) for k in range(1, int(counts[i]))]
        self._slots = slots
        self._extra = np.array(extra, dtype=float).reshape(-1, 7)
        ei = contact.bending_stiffness
        nodes[kernel.R_MU_D] = self.mu_dynamic
        nodes[kernel.R_SRATIO] = self.static_ratio
        nodes[kernel.R_RIGID, :-1] = self.rigid_measure
        nodes[kernel.R_BQ] = np.divide(contact.clearance * contact.node_length, ei, out=np.zeros(n1), where=ei > 0)
        index = np.zeros(kernel.I_PIECES + n1 + 1, dtype=np.int64)
        index[kernel.I_PIECES:kernel.I_PIECES + n1] = contact.piece_offset
        index[-1] = self._pieces.shape[0]
        self._index = index

        s = np.zeros(kernel.SCALARS)
        scenario = self.scenario
        bottom = scenario.bottom
        stick = bottom.bit_stick
        s[kernel.P_HOLD_AX] = self.hold_axial
        s[kernel.P_HOLD_TO] = self.hold_torsion
        s[kernel.P_MU_S] = self.mu_static
        s[kernel.P_VSTICK] = self.sticking_velocity
        s[kernel.P_FRICTION] = self.friction_on
        s[kernel.P_LINEAR] = self.linear
        s[kernel.P_ROTATION] = self.rotation
        s[kernel.P_BETA] = self.beta > 0.0
        spring = bottom.condition is BottomCondition.SPRING and bool(bottom.stiffness)
        s[kernel.P_SPRING_K] = bottom.stiffness if spring and bottom.stiffness else 0.0
        s[kernel.P_BIT_TORQUE] = bottom.bit_torque or 0.0
        s[kernel.P_BIT_REF] = BIT_TORQUE_REFERENCE_SPEED
        limit = scenario.surface.torque_limit
        s[kernel.P_LIMIT] = limit if limit is not None else math.nan
        s[kernel.P_STUCK_UNTIL] = bottom.condition is BottomCondition.STUCK_UNTIL
        s[kernel.P_RELEASE] = bottom.release_force or 0.0
        s[kernel.P_STICK_AT] = stick.at if stick is not None else math.nan
        release = stick.release_at if stick is not None else None
        s[kernel.P_STICK_RELEASE] = release if release is not None else math.nan
        s[kernel.P_BOTTOM_STUCK] = (bottom.condition in (BottomCondition.STUCK, BottomCondition.STUCK_UNTIL)
                                    and bottom.at_depth is None)  # at_depth: 0 until it lands (_land)
        s[kernel.P_TOL] = scenario.solver.tolerance
        s[kernel.P_MAXIT] = scenario.solver.max_iterations
        s[kernel.P_JAR_E] = self.jar.element if self.jar is not None else -1
        if self.jar is not None:
            s[kernel.P_JAR_K] = self.jar.stiffness
            s[kernel.P_JAR_STROKE] = self.jar.stroke
            s[kernel.P_JAR_UP] = self.jar.up_release
            s[kernel.P_JAR_DOWN] = self.jar.down_release
        accel = self.accelerator_model
        s[kernel.P_ACC_E] = accel.element if accel is not None else -1
        if accel is not None:
            s[kernel.P_ACC_KS] = accel.steel_stiffness
            s[kernel.P_ACC_KA] = accel.spring_stiffness
            s[kernel.P_ACC_STROKE] = accel.stroke
        s[kernel.P_FAST] = self._fast_arithmetic
        s[kernel.P_CONTACT_FLOOR] = self.contact_floor
        s[kernel.P_RMAX1] = 1.0 + float(np.max(mesh.node_radius))
        self._scalars = s

    def _load_state(self, state: State) -> None:
        """Write ``state`` into the flat arrays (the kernel's factorisation caches are invalidated)."""
        nodes, s, index = self._nodes, self._scalars, self._index
        index[kernel.I_RING_U:kernel.I_RING_U + kernel.RING] = np.arange(kernel.RING)
        index[kernel.I_RING_T:kernel.I_RING_T + kernel.RING] = np.arange(kernel.RING)
        nodes[kernel.R_U:kernel.R_U + 3] = state.u
        nodes[kernel.R_T:kernel.R_T + 3] = state.theta
        nodes[kernel.R_STICK_U] = state.stick_u
        nodes[kernel.R_STICK_T] = state.stick_theta
        nodes[kernel.R_DIR_AX] = state.slide_direction[:, 0]
        nodes[kernel.R_DIR_TAN] = state.slide_direction[:, 1]
        nodes[kernel.R_STUCK] = state.stuck
        nodes[kernel.R_NORMAL] = state.normal_force
        nodes[kernel.R_TENSION, :-1] = state.tension
        nodes[kernel.R_TORQUE, :-1] = state.torque
        for row in (kernel.R_FAX, kernel.R_FTO):
            nodes[row:row + kernel.FACTOR_ROWS] = math.nan
        s[kernel.S_TIME] = state.time
        s[kernel.S_DT1], s[kernel.S_DT2] = state.dts
        s[kernel.S_SURF_POS] = state.surface_position
        s[kernel.S_SURF_ANG] = state.surface_angle
        s[kernel.S_TD_LIMIT] = state.top_drive is TopDriveMode.TORQUE_LIMIT
        s[kernel.S_TD_SIGN] = state.top_drive_sign
        s[kernel.S_BOT_AX] = math.nan if state.bottom_axial_hold is None else state.bottom_axial_hold
        s[kernel.S_BOT_ANG] = math.nan if state.bottom_angle_hold is None else state.bottom_angle_hold
        jar = state.jar
        s[kernel.S_JAR_STATE] = _JAR_CODES[jar.state]
        s[kernel.S_JAR_DIR] = jar.direction
        s[kernel.S_JAR_FREE] = jar.free
        s[kernel.S_JAR_STOP] = jar.stop
        s[kernel.S_ACCEL] = state.accelerator
        s[kernel.S_HOOK] = state.hookload
        s[kernel.S_SURF_TQ] = state.surface_torque
        s[kernel.S_BOT_F] = state.bottom_force
        s[kernel.S_BOT_TQ] = state.bottom_torque
        s[kernel.S_ITER] = state.iterations
        s[kernel.S_CONV] = state.converged
        s[kernel.S_TD_DOWN] = state.on_bottom
        s[kernel.S_DIRTY] = 1.0
        s[kernel.S_NCUR] = 0.0
        s[kernel.S_WKEY:kernel.S_WKEY + 8] = math.nan
        self._state_view = None

    def _rows(self) -> tuple[FloatArray, FloatArray, FloatArray, FloatArray]:
        """(u_j, u_{j−1}, θ_j, θ_{j−1}): views of the current history rows."""
        nodes, index = self._nodes, self._index
        ring_u, ring_t = kernel.I_RING_U, kernel.I_RING_T
        return (
            nodes[kernel.R_U + index[ring_u]],
            nodes[kernel.R_U + index[ring_u + 1]],
            nodes[kernel.R_T + index[ring_t]],
            nodes[kernel.R_T + index[ring_t + 1]],
        )

    @property
    def state(self) -> State:
        """The state after the last step, as a :class:`State` (copies of the flat arrays, built on demand)."""
        if self._state_view is None:
            self._state_view = self._make_state()
        return self._state_view

    @state.setter
    def state(self, state: State) -> None:
        self._load_state(state)

    def _make_state(self) -> State:
        nodes, s, index = self._nodes, self._scalars, self._index
        ring_u, ring_t = kernel.I_RING_U, kernel.I_RING_T
        u = np.stack([nodes[kernel.R_U + index[ring_u + k]] for k in range(3)])
        theta = np.stack([nodes[kernel.R_T + index[ring_t + k]] for k in range(3)])
        bottom_axial = float(s[kernel.S_BOT_AX])
        bottom_angle = float(s[kernel.S_BOT_ANG])
        return State(
            time=float(s[kernel.S_TIME]),
            u=u,
            theta=theta,
            dts=(float(s[kernel.S_DT1]), float(s[kernel.S_DT2])),
            surface_position=float(s[kernel.S_SURF_POS]),
            surface_angle=float(s[kernel.S_SURF_ANG]),
            top_drive=TopDriveMode.TORQUE_LIMIT if s[kernel.S_TD_LIMIT] else TopDriveMode.SPEED,
            top_drive_sign=float(s[kernel.S_TD_SIGN]),
            stuck=nodes[kernel.R_STUCK] != 0.0,
            stick_u=nodes[kernel.R_STICK_U].copy(),
            stick_theta=nodes[kernel.R_STICK_T].copy(),
            slide_direction=np.stack([nodes[kernel.R_DIR_AX], nodes[kernel.R_DIR_TAN]], axis=1),
            bottom_axial_hold=None if math.isnan(bottom_axial) else bottom_axial,
            bottom_angle_hold=None if math.isnan(bottom_angle) else bottom_angle,
            jar=JarCondition(
                state=_JAR_STATES[int(s[kernel.S_JAR_STATE])],
                direction=int(s[kernel.S_JAR_DIR]),
                free=bool(s[kernel.S_JAR_FREE]),
                stop=float(s[kernel.S_JAR_STOP]),
            ),
            accelerator=int(s[kernel.S_ACCEL]),
            tension=nodes[kernel.R_TENSION, :-1].copy(),
            torque=nodes[kernel.R_TORQUE, :-1].copy(),
            normal_force=nodes[kernel.R_NORMAL].copy(),
            hookload=float(s[kernel.S_HOOK]),
            surface_torque=float(s[kernel.S_SURF_TQ]),
            bottom_force=float(s[kernel.S_BOT_F]),
            bottom_torque=float(s[kernel.S_BOT_TQ]),
            iterations=int(s[kernel.S_ITER]),
            converged=bool(s[kernel.S_CONV]),
            on_bottom=bool(s[kernel.S_TD_DOWN]),
        )

    @property
    def iterations(self) -> int:
        """Iterations of the last step (cheaper than ``state.iterations``)."""
        return int(self._scalars[kernel.S_ITER])

    @property
    def hookload(self) -> float:
        """The surface reaction after the last step, N (as ``snapshot().hookload``)."""
        return float(self._scalars[kernel.S_HOOK])

    @property
    def converged(self) -> bool:
        """Whether the last step converged within the iteration cap."""
        return bool(self._scalars[kernel.S_CONV])

    @property
    def element_tension(self) -> FloatArray:
        """Element tension after the last step, N: a read-only view of the flat state, no copy.

        For a caller that checks every step (the live twin's load alarms); valid until the next
        step, so keep a copy if it must outlive it.  ``state.tension`` is the same values, copied.
        """
        view = self._nodes[kernel.R_TENSION, :-1]
        view.flags.writeable = False
        return view

    @property
    def element_torque(self) -> FloatArray:
        """Element torque after the last step, N·m: a read-only view, as :attr:`element_tension`."""
        view = self._nodes[kernel.R_TORQUE, :-1]
        view.flags.writeable = False
        return view

    # ------------------------------------------------------------------ the step

    def _weights(self, dt: float, dt1: float, dt2: float) -> FloatArray:
        """(c₀…c₃, d₀…d₃) of the scheme for this step history, cached (a run uses few distinct histories)."""
        key = (dt, dt1, dt2)
        w = self._weight_cache.get(key)
        if w is None:
            if len(self._weight_cache) > _WEIGHT_CACHE_SIZE:
                self._weight_cache.clear()
            scheme = weights(self.scenario.solver.scheme, dt, dt1, dt2)
            w = np.ascontiguousarray(np.concatenate([scheme.acceleration, scheme.velocity]))
            self._weight_cache[key] = w
        return w

    def step(self, dt: float, command: SurfaceCommand) -> None:
        """Advance the model by ``dt`` (s) under ``command`` (kernel.step; see the module docstring).

        On :class:`ConvergenceError` (a non-finite solution) the engine's state is
        left part-way through the step: build a new engine to go on.
        """
        if not (dt > 0.0 and math.isfinite(dt)):
            raise ValueError(f"time step must be positive and finite, got {dt!r}")
        s = self._scalars
        # Payout (+) / pull-in (−) of the top section: node 0's hold target (payout.py; may raise PulledOutError).
        surface_position = self._spool.target(self, dt, command)
        rotary = command.rotary_speed if command.rotary_speed is not None else 0.0
        w = self._weights(dt, float(s[kernel.S_DT1]), float(s[kernel.S_DT2]))
        if self._fast_arithmetic:
            bad = kernel.step_fast(self._nodes, self._slots, self._extra, self._index, s, w, dt, surface_position, rotary)
        else:
            bad = kernel.step(self._nodes, self._pieces, self._index, s, w, dt, surface_position, rotary)
        self._after_steps(dt, bad=bool(bad), topology=not bad and kernel.stub_after_step(s, self._spool.state))

    def _after_steps(self, dt: float, *, bad: bool, topology: bool) -> None:
        """What Python does after the kernel's step(s): the geometry refresh, a split or merge at the
        surface (payout.py: the stub's weight is already on the hook load), the events, a divergence."""
        s = self._scalars
        self._state_view = None
        self._last_dt = dt
        if not bad and (s[kernel.S_GEO_DUE] or self._nodes.shape[1] != self._geometry_follower.n_nodes):
            self.refresh_geometry()
        if topology:
            self._spool.split_or_merge(self)
        if s[kernel.S_NEV]:
            self._collect_events()
        if bad:
            node = int(s[kernel.S_BAD_NODE])
            t = float(s[kernel.S_TIME]) + dt
            raise ConvergenceError(
                f"the solution diverged at t = {t:.6g} s, node {node} (md {self.mesh.node_md[node]:.1f} m): "
                "try a smaller dt or element length"
            )

    def advance(self, dt: float, position: FloatArray, velocity: FloatArray, rotary: FloatArray, *,
                record: FloatArray | None = None, watch: tuple[IntArray, FloatArray] | None = None,
                screen: tuple[IntArray, FloatArray] | None = None) -> int:
        """Up to ``len(position)`` steps of ``dt``, the k-th under (``position[k]``, ``velocity[k]``,
        ``rotary[k]``) as :class:`SurfaceCommand` fields (NaN: not given), in compiled runs of steps.

        Each step is exactly :meth:`step` (the same compiled functions in the same order, so the
        results are the same bit for bit); what differs is that the per-step Python (the payout target,
        the stub, the dispatch: ~2.5 µs) is paid once per run of steps (kernel.advance), a run ending
        at a step that needs Python (events, a geometry refresh, a split or merge).  The first steps
        after a change of dt are :meth:`step` calls (the scheme's weights depend on the last two dt).

        ``rotary`` is finite (0: the surface held in rotation, as ``rotary_speed=None``).
        ``record`` (``(len(position), kernel.REC_COLUMNS)``, optional) receives each step's hook load,
        bottom force, iterations and convergence and, with ``watch`` (kernel.watch_loads' integer and float
        arrays), its downhole tension and load-limit flags; with ``screen`` (kernel.screen_step's arrays,
        the live twin's load screen) its screen bits and load ratio.  Returns the steps done: all of them,
        or fewer when the topology changed (a split or merge: per-node arrays a caller holds, such as a
        watch, are stale; call again for the rest) or after a step the screen flagged or that did not
        converge (the caller looks at that state before going on).  Raises as :meth:`step`
        (ConvergenceError, PulledOutError) with :attr:`advanced` = the steps done before.
        """
        if not (dt > 0.0 and math.isfinite(dt)):
            raise ValueError(f"time step must be positive and finite, got {dt!r}")
        m = len(position)
        if record is None:
            record = np.empty((m, kernel.REC_COLUMNS))
        watch_i, watch_f = watch if watch is not None else (_NO_WATCH_I, _NO_WATCH_F)
        screen_i, screen_f = screen if screen is not None else (_NO_WATCH_I, _NO_WATCH_F)
        s = self._scalars
        version = self._spool.version
        k = 0
        self.advanced = 0
        while k < m and self._spool.version == version:
            if s[kernel.S_DT1] != dt or s[kernel.S_DT2] != dt:  # the weights change over the next steps
                self.step(dt, SurfaceCommand(position=_given(position[k]), velocity=_given(velocity[k]),
                                             rotary_speed=float(rotary[k])))
                record[k, kernel.REC_HOOK] = s[kernel.S_HOOK]
                record[k, kernel.REC_BOTTOM] = s[kernel.S_BOT_F]
                record[k, kernel.REC_ITER] = s[kernel.S_ITER]
                record[k, kernel.REC_CONV] = s[kernel.S_CONV]
                if watch is not None:
                    kernel.watch_loads(self._nodes, watch_i, watch_f, record, k)
                k += 1
                self.advanced = k
                if screen is not None and kernel.screen_step(self._nodes, s, screen_i, screen_f, record, k - 1):
                    break
                continue
            w = self._weights(dt, dt, dt)
            done, why = kernel.advance(self._fast_arithmetic, self._nodes, self._slots, self._extra, self._pieces,
                                       self._index, s, w, self._spool.state, dt, position[k:], velocity[k:],
                                       rotary[k:], watch_i, watch_f, screen_i, screen_f, record[k:])
            k += done
            self.advanced = k
            if why == kernel.ADV_PULLED_OUT:
                self._spool.pulled_out(self, float(s[kernel.S_TIME]) + dt)
            if why == kernel.ADV_DONE:
                self._state_view = None
                self._last_dt = dt
                continue
            bad = why == kernel.ADV_DIVERGED
            topology = not bad and self._spool.stub_out_of_range
            self._after_steps(dt, bad=bad, topology=topology)
            self.advanced = k
            if why == kernel.ADV_SCREEN:
                break
        return k

    def refresh_geometry(self) -> None:
        """Recompute every per-node row that depends on where the node is in the hole (issue 10).

        From each node's current MD (:func:`geometry_update.current_node_md`): the along-hole
        weight, the contact pieces, buckling loads, tool bending and the friction factors of
        ``friction.intervals``; no matrix depends on them (nothing is re-factored).  :meth:`step`
        calls it when some node has moved by more than ``geometry_update.REFRESH_FRACTION`` of
        the smallest geometry scale since the last refresh (geometry_update.py: the rule, its
        cost and why it does not move results); a caller may call it any time (after moving
        nodes itself, e.g. a split or merge at the surface).
        """
        self._state_view = None
        self._geometry_follower.refresh(self)

    def _collect_events(self) -> None:
        s = self._scalars
        limit = self.scenario.surface.torque_limit
        for k in range(int(s[kernel.S_NEV])):
            code, time, value = (float(x) for x in s[kernel.S_EVENTS + 3 * k:kernel.S_EVENTS + 3 * k + 3])
            code_int = int(code)
            if code_int == kernel.EV_BIT_STICK:
                event = Event(time=time, kind="bit_stick", detail="bit stops rotating")
            elif code_int == kernel.EV_BIT_RELEASE:
                event = Event(time=time, kind="bit_release", detail="bit turns free")
            elif code_int == kernel.EV_TORQUE_LIMIT:
                event = Event(time=time, kind="torque_limit", detail=f"surface torque reached {limit or 0.0:.0f} N·m")
            elif code_int == kernel.EV_BOTTOM_RELEASE:
                event = Event(time=time, kind="bottom_release", detail=f"bottom broke free at {value:.0f} N")
            elif code_int == kernel.EV_TD_TAG and self.scenario.bottom.at_depth is not None \
                    and s[kernel.P_BOTTOM_STUCK] == 0.0:
                event = self._land(time)
            elif code_int == kernel.EV_TD_TAG:
                event = Event(time=time, kind="td_tag", detail="the tool sets down on TD")
            elif code_int == kernel.EV_TD_LIFT_OFF:
                event = Event(time=time, kind="td_lift_off", detail="the tool lifts off TD")
            elif code_int == kernel.EV_SPEED_CONTROL:
                event = Event(time=time, kind="speed_control", detail="top drive back to speed control")
            else:
                state = _JAR_STATES[code_int - kernel.EV_JAR]
                event = Event(time=time, kind=f"jar_{state.value}", detail=f"jar force {value:.0f} N")
            self.events.append(event)

    def _land(self, time: float) -> Event:
        """``bottom.at_depth``: the tool has landed there (the kernel's TD contact, set at that depth, tagged in
        this step and holds it there); from now on it is stuck where it landed.

        The contact becomes the stuck hold: same hold target (the landing depth) and spring, so the reaction
        goes on continuously, but no lift-off (``S_TD_DOWN`` 0, as a ``stuck`` bottom's hold); the rotation is
        held where it is, ``P_BOTTOM_STUCK`` set (a bit stick no longer releases it; it also marks the landing
        done, in the flat state that fork/checkpoint/restore copy), the true TD back in ``P_TD_U``, and the
        fast path's matrices marked for re-assembly (``S_DIRTY``).  Python only, at the end of the step the
        kernel reported the tag in, whichever way it was stepped: exact to the step.
        """
        s, nodes, index = self._scalars, self._nodes, self._index
        s[kernel.S_TD_DOWN] = 0.0
        if math.isnan(s[kernel.S_BOT_ANG]):
            s[kernel.S_BOT_ANG] = nodes[kernel.R_T + index[kernel.I_RING_T], -1]
        s[kernel.P_BOTTOM_STUCK] = 1.0
        s[kernel.P_TD_U] = self._td_u
        s[kernel.S_DIRTY] = 1.0
        self._state_view = None
        return Event(time=time, kind="bottom_stuck",
                     detail=f"the tool lands at md {self.tool_md:.3f} m and is stuck there")

    @property
    def initial_u_bottom(self) -> float:
        return float(self.initial_u[-1])

    # ------------------------------------------------------------------ outputs

    def sample_values(self) -> SampleValues:
        """The part of :meth:`snapshot` a twin sample reads (run.Run.sample), without the rest
        (displacements, velocities, normal force, buckling, maxima: ~60 µs at 1,000 elements, at every
        published sample).  Like :meth:`snapshot` it first brings the ``md`` probes to the nodes now
        at their depths."""
        nodes, s = self._nodes, self._scalars
        if self._spool.payout != 0.0 or self._spool.version:  # the string moved through the surface
            self._spool.update_md_probes(self)
        element_tension = nodes[kernel.R_TENSION, :-1]
        jar_state = _JAR_STATES[int(s[kernel.S_JAR_STATE])]
        return SampleValues(
            tension=_node_values(element_tension),
            torque=_node_values(nodes[kernel.R_TORQUE, :-1]),
            hookload=float(s[kernel.S_HOOK]),
            bottom_force=float(s[kernel.S_BOT_F]),
            surface_torque=float(s[kernel.S_SURF_TQ]),
            bottom_torque=float(s[kernel.S_BOT_TQ]),
            jar_state=jar_state.value,
            jar_force=float(element_tension[self.jar.element]) if self.jar is not None else 0.0,
            iterations=int(s[kernel.S_ITER]),
            converged=bool(s[kernel.S_CONV]),
        )

    def snapshot(self) -> Snapshot:
        nodes, s = self._nodes, self._scalars
        mesh = self.mesh
        u, u_prev, theta, theta_prev = self._rows()
        element_tension = nodes[kernel.R_TENSION, :-1]
        element_torque = nodes[kernel.R_TORQUE, :-1]
        tension = _node_values(element_tension)
        torque = _node_values(element_torque)
        dt = float(s[kernel.S_DT1])
        i_t = int(np.argmax(element_tension))
        i_q = int(np.argmax(np.abs(element_torque)))
        element_md = mesh.element_md
        if self._spool.payout != 0.0 or self._spool.version:  # the string moved through the surface
            current = self.node_md
            element_md = 0.5 * (current[:-1] + current[1:])
            self._spool.update_md_probes(self)
        jar_force = 0.0
        jar_pos = 0.0
        jar_state = _JAR_STATES[int(s[kernel.S_JAR_STATE])]
        if self.jar is not None:
            e = self.jar.element
            jar_force = float(element_tension[e])
            condition = JarCondition(
                state=jar_state,
                direction=int(s[kernel.S_JAR_DIR]),
                free=bool(s[kernel.S_JAR_FREE]),
                stop=float(s[kernel.S_JAR_STOP]),
            )
            jar_pos = jar_position(self.jar, condition, float(u[e + 1] - u[e]))
        stuck = nodes[kernel.R_STUCK] != 0.0
        tension_at_node = point_values(float(s[kernel.S_HOOK]), element_tension, float(s[kernel.S_BOT_F]),
                                       self.below_share)
        torque_at_node = point_values(float(s[kernel.S_SURF_TQ]), element_torque, float(s[kernel.S_BOT_TQ]),
                                      self.below_share)
        return Snapshot(
            time=float(s[kernel.S_TIME]),
            hookload=float(s[kernel.S_HOOK]),
            surface_torque=float(s[kernel.S_SURF_TQ]),
            tension=tension,
            torque=torque,
            displacement=u - self.initial_u,
            velocity=(u - u_prev) / dt,
            rotary_speed=(theta - theta_prev) / dt,
            normal_force=nodes[kernel.R_NORMAL].copy(),
            stuck=stuck,
            jar_state=jar_state.value,
            jar_force=jar_force,
            jar_position=jar_pos,
            max_tension=float(element_tension[i_t]),
            max_tension_md=float(element_md[i_t]),
            max_torque=float(element_torque[i_q]),
            max_torque_md=float(element_md[i_q]),
            stuck_nodes=int(np.count_nonzero(stuck)),
            iterations=int(s[kernel.S_ITER]),
            converged=bool(s[kernel.S_CONV]),
            top_drive_mode=(TopDriveMode.TORQUE_LIMIT if s[kernel.S_TD_LIMIT] else TopDriveMode.SPEED).value,
            buckling=self.contact.buckling_state(tension),
            probe_nodes=dict(self.probe_nodes),  # a copy: splits and merges renumber the nodes
            tension_at_node=tension_at_node,
            torque_at_node=torque_at_node,
            bottom_held=not math.isnan(s[kernel.S_BOT_AX]) and not s[kernel.S_TD_DOWN],
        )


class SampleValues(NamedTuple):
    """What a twin sample reads of the state (:meth:`Engine.sample_values`): the node-value profiles
    (``Snapshot.tension`` / ``torque``, copies), the surface and bottom reactions, the jar, convergence."""

    tension: FloatArray
    torque: FloatArray
    hookload: float
    bottom_force: float
    surface_torque: float
    bottom_torque: float
    jar_state: str
    jar_force: float
    iterations: int
    converged: bool

    def tension_at(self, node: int, below_share: FloatArray) -> float:
        """``Snapshot.tension_at_node[node]`` (:func:`point_values`, the same arithmetic): the surface
        reaction at node 0, the bottom's applied load at the last node, else
        ``T_below + s·(T_above − T_below)`` of the elements around the node."""
        last = self.tension.size - 1
        if node == 0:
            return self.hookload
        if node == last:
            return self.bottom_force
        above, below = float(self.tension[node]), float(self.tension[node + 1])  # elements node − 1, node
        return below + float(below_share[node]) * (above - below)


def _node_values(element_values: FloatArray) -> FloatArray:
    """Per-node value = the element above the node (node 0: element 0)."""
    return np.concatenate([element_values[:1], element_values])


_JAR_CODES = {
    JarState.NONE: kernel.JAR_NONE,
    JarState.LATCHED: kernel.JAR_LATCHED,
    JarState.FIRING: kernel.JAR_FIRING,
    JarState.OPEN: kernel.JAR_OPEN,
    JarState.CLOSED: kernel.JAR_CLOSED,
}
_JAR_STATES = {code: state for state, code in _JAR_CODES.items()}
#: Distinct (dt, dt₁, dt₂) step histories whose scheme weights are kept.
_WEIGHT_CACHE_SIZE = 64

#: ``Engine.advance`` without a load watch (kernel.watch_loads).
_NO_WATCH_I = np.zeros(0, dtype=np.int64)
_NO_WATCH_F = np.zeros(0)


def _given(value: float) -> float | None:
    """A command field of ``Engine.advance``'s arrays: NaN is "not given"."""
    return None if math.isnan(value) else float(value)


def point_values(top: float, element_values: FloatArray, bottom: float, below_share: FloatArray) -> FloatArray:
    """Tension (or torque) at each node's own point, from the element values around it.

    Node i stands for the half-elements on either side of it; its lumped load
    ``L_i = T_above − T_below`` (weight, friction, inertia) is theirs.  At the
    node's point the tension is the one below plus the below half's share
    ``T_i = T_below + s_i·(T_above − T_below)``, with the share s_i of the
    buoyed weight.  It is the soft string's continuous T(s) at the node: exact
    in static equilibrium (``T = weight below``, any inclination), and the same
    from either side, so a section top reads its own section's force, not the
    element of the section above.  ``top`` is the tension "above" node 0 (the
    surface reaction, so node 0 reads the hook load) and ``bottom`` the one
    "below" node n (the bottom's applied load, so node n reads it).
    """
    extended = np.concatenate([[top], element_values, [bottom]])
    above, below = extended[:-1], extended[1:]
    values = below + below_share * (above - below)
    values[0], values[-1] = top, bottom  # s₀ = 1, s_n = 0 exactly
    return np.asarray(values, dtype=float)
