"""Payout and pull-in at the surface: the string's material coordinates (model.md §8, issue 10).

The surface point (the sheave, the injector, the rotary table) is at MD 0;
surface motion pays the top section of the string into the hole (+) or pulls
it out (−).  ``SurfaceCommand.velocity``/``position`` is the string's speed and
travel at the surface as a depth counter measures them: the length passing the
sheave, stretched at the surface tension T_s.  Each step's travel ``dX`` pays in
the rest length ``dP = dX/(1 + T_s/EA)`` (the payout P, :attr:`Spool.payout`);
the rest length of string in the hole is always ``L(0) + P``
(:attr:`Spool.length_in_hole`, exact by construction).  So in a vertical hole,
where paying out changes no material point's tension, every node moves with the
counter's speed, as the material at the sheave does.

**Formulation: a fixed top element and a stub above it.**  Between splits and
merges no matrix changes.  The kernel's node 0 is a material node of the top
section, held by the surface hold spring; the material between the surface
and that node is the *stub*, of rest length ``s`` (:attr:`Spool.stub`):

* a travel ``dX`` moves node 0's hold target into the hole by ``dX`` and lengthens
  the stub by the rest length ``dP = dX/(1 + T_s/EA)`` (T_s the tension at the
  surface: the top element's, node 0's weight and the stub's, i.e. the static hook
  load): material passes the sheave at that tension, so it enters stretched
  (taking ``dX`` as rest length would add the stretch of all string paid in,
  ~T·P/EA, a metre over 2,000 ft of cable, and move every node faster than the
  sheave); pulling out (``dX < 0``) does the reverse and the stub goes negative
  (node 0 above the surface);
* the stub's buoyed weight ``w·s`` (s < 0: the part of the top element that is
  out of the hole, taken away) is added to the hook load after each step: the
  hook carries it directly (the stub hangs from the sheave; node 0 is held, so
  where in the stub the weight acts does not matter to the hook).  Static hook
  loads are therefore exact for any payout, e.g. ``w·L(t) + tool`` in a vertical
  dry hole;
* the stub has no mass, compliance change or contact of its own until it
  becomes an element: it moves with the surface, at most one element long.

**Split** (``s ≥ h``, h the scenario's element length): the lower ``h`` of the
stub becomes a new element (rest length h: every element paid in has the
user's element length) with a new node 0 at its top; the old node 0 becomes a
free node.  State transfer, written so that momentum and the tension field are
conserved:

* the old node 0 keeps its whole history (it moved with the surface, so it
  goes on with the surface's velocity and acceleration: no jump);
* the new element carries the tension that keeps the old node 0 in balance,
  ``T' = T₀ + W₁`` (T₀ the element below it, W₁ its along-hole weight), so the
  new node 0 is put ``T'·h/EA`` above it (every history row, and the hold
  target, shifted by the same amount: its velocity is the surface's); the
  same for torque (``τ' = τ₀``, twist ``τ'·h/GJ``, the surface angle shifted);
* masses: the new element's ``m'h/2`` to each of its nodes.  The mesh's
  momentum ``Σ m_i·v_i`` grows by exactly the stub material's, ``m'·h·v`` at the
  surface velocity: the momentum of mesh plus stub is conserved, and every
  other element keeps its tension (test_payout.py checks both to round-off).

**Merge** (``s ≤ −λ₀/2``, λ₀ the top element's rest length; only inside the top
section): node 0 leaves the mesh (its element is half out of the hole), node 1
becomes the surface node, held at its current position, with the surface's
motion history (its own position kept; the velocity difference it takes is
the surface's), and the stub becomes ``s + λ₀ ≥ λ₀/2``.  All other nodes and
elements keep their state: the momentum of the free nodes and every remaining
tension are unchanged.  The hysteresis between the two (split at s = h, merge
at s = −λ₀/2) is at least half an element of travel each way, so a yo-yo at
the surface cannot make the mesh flip every step.

**Pull-out** (model.md §8): the top section's rest length in the hole is
``L_top + P``; a command that would take it below zero records the event
``pulled_out`` and raises :class:`~athena_ros.errors.PulledOutError` before the step (the engine
keeps the last state in the hole; ``athena simulate`` ends the run there, writes its outputs and a
one-line warning, exit 0; the live twin raises a PULLED OUT alarm and holds the surface).  The spool itself (drum, reel, stands)
is unlimited: any payout of the top section's material is allowed.

**Why not the spec-literal form** (the top element's rest length and stiffness
growing every step): the fast path keeps its factorisations until a matrix
changes and re-factors from the first changed row, and the top element is row
0, so a changing k₀ re-factors the whole top half of both systems every step:
measured +7 µs (pickup) and +22 µs (rotating) per step at 1,000 elements.
Here nothing is factored between splits; the stub's compliance enters through
the stretched payout (its quasi-static stretch exact, its dynamic compliance
and mass missing: at most one element of string, its wave travel time h/C).

**Cost of a split or merge**: every per-node row of the kernel (``ROWS`` ≈ 100
of them) is shifted by one column inside a preallocated buffer (capacity
headroom, grown by half when full: no allocation per split), i.e.
≈ ``(kernel.ROWS + 13)·8·n`` bytes moved (≈ 0.9 MB at 1,000 elements, ~0.3 ms),
plus the small piece arrays and a new :class:`~athena_ros.model.mesh.Mesh`
(allocated: ~20 arrays of n); the factorisations are redone on the next step.
One split per element length of payout: at 1 m/s, 1 ms steps and 30 m elements
that is ~10 ns per step amortised (docs/moving-string.md has the measurements).
"""

from __future__ import annotations

import dataclasses
import math
from typing import TYPE_CHECKING

import numpy as np
from numpy.typing import NDArray

from athena_ros.errors import PulledOutError
from athena_ros.model import kernel
from athena_ros.model.commands import Event, SurfaceCommand
from athena_ros.model.contact import ContactModel
from athena_ros.model.mesh import Mesh, node_below_share
from athena_ros.model.tridiag import stiffness_bands

if TYPE_CHECKING:
    from athena_ros.model.engine import Engine

FloatArray = NDArray[np.float64]
IntArray = NDArray[np.int64]

#: Kind of the event recorded when the string is pulled out past its top section.
PULLED_OUT = "pulled_out"
#: A merge happens when the stub is this fraction of the top element's rest length out of the hole.
MERGE_FRACTION = 0.5
#: Spare node columns allocated beyond the mesh (at least), and the growth factor when full.
HEADROOM = 64
GROWTH = 1.5


class _Columns:
    """A C-contiguous ``(rows, n)`` array that lives in a larger flat buffer: a column can be inserted or
    removed at the front by moving the rows in place (no allocation until the capacity is reached)."""

    def __init__(self, array: FloatArray, capacity: int) -> None:
        self.rows = array.shape[0]
        self.buffer = np.empty(self.rows * capacity, dtype=array.dtype)
        self.view = self._view(array.shape[1])
        self.view[...] = array

    def _view(self, n: int) -> FloatArray:
        return self.buffer[: self.rows * n].reshape(self.rows, n)

    def adopt(self, array: FloatArray) -> None:
        """Make ``array`` the content (a fork or restore may have replaced the engine's array by a copy)."""
        if array is self.view and array.base is self.buffer:
            return  # (a deep copy of the engine copies the view apart from the buffer: copy it back in)
        n = array.shape[1]
        if self.rows * (n + 1) > self.buffer.size:
            self.buffer = np.empty(self.rows * max(int(n * GROWTH), n + HEADROOM), dtype=array.dtype)
        self.view = self._view(n)
        self.view[...] = array

    def insert_front(self) -> FloatArray:
        """One column more at the front (column 0 a copy of the old column 0); returns the new view."""
        old = self.view
        n = old.shape[1]
        if self.rows * (n + 1) > self.buffer.size:
            fresh = np.empty(self.rows * max(int(n * GROWTH), n + HEADROOM), dtype=old.dtype)
            new = fresh[: self.rows * (n + 1)].reshape(self.rows, n + 1)
            new[:, 1:] = old
            new[:, 0] = old[:, 0]
            self.buffer = fresh
        else:
            flat = self.buffer
            for r in range(self.rows - 1, -1, -1):  # from the last row: a row's target lies beyond its source
                start = r * (n + 1)
                flat[start + 1:start + n + 1] = flat[r * n:(r + 1) * n]
                flat[start] = flat[start + 1]
            new = self._view(n + 1)
        self.view = new
        return new

    def remove_front(self) -> FloatArray:
        """Drop column 0; returns the new view."""
        n = self.view.shape[1]
        flat = self.buffer
        for r in range(self.rows):  # from the first row: a row's target lies before its source
            flat[r * (n - 1):(r + 1) * (n - 1)] = flat[r * n + 1:(r + 1) * n]
        self.view = self._view(n - 1)
        return self.view


class _Slot:
    """A float of :attr:`Spool.state` (kernel.SP_*) as an attribute: the compiled step reads and updates
    the same numbers (kernel.payout_target, kernel.stub_after_step), Python reads them by name."""

    def __init__(self, index: int) -> None:
        self.index = index

    def __get__(self, spool: Spool, owner: type | None = None) -> float:
        return float(spool.state[self.index])

    def __set__(self, spool: Spool, value: float) -> None:
        spool.state[self.index] = value


class Spool:
    """The payout bookkeeping of one engine and its splits and merges (module docstring).

    The numbers a step reads and updates live in the float array :attr:`state` (``kernel.SP_*``), so that
    the compiled step (``Engine.step`` and the many-step ``Engine.advance``) and Python share them.
    """

    travel = _Slot(kernel.SP_TRAVEL)
    payout = _Slot(kernel.SP_PAYOUT)
    stub = _Slot(kernel.SP_STUB)
    top_length = _Slot(kernel.SP_TOP_LENGTH)
    stub_weight_per_length = _Slot(kernel.SP_W_STUB)
    compliance = _Slot(kernel.SP_COMPLIANCE)
    element_length = _Slot(kernel.SP_H)
    merge_at = _Slot(kernel.SP_MERGE_AT)

    def __init__(self, engine: Engine) -> None:
        scenario = engine.scenario
        mesh = engine.mesh
        top = mesh.properties[0]
        self.top = top
        self.state = np.zeros(kernel.SP_SIZE)
        self.element_length = float(scenario.solver.element_length)
        #: The surface's travel since t = 0, m (+ into the hole): the length of string that passed the sheave
        #: as the depth counter measures it (stretched at the surface tension): what the command gives.
        self.travel = 0.0
        #: Rest length paid in since t = 0, m (+ into the hole): the travel unstretched by T_s/EA.
        self.payout = 0.0
        #: Rest length between the surface and node 0, m (< 0: node 0 above the surface).
        self.stub = 0.0
        self.initial_length = float(scenario.string_length)
        self.top_length = float(scenario.string[0].length)
        self.version = 0
        self.splits = 0
        self.merges = 0
        #: The along-hole share of the weight at the surface (the stub hangs there).
        self.cos_top = float(engine.geometry.cos_inclination[0])
        self.stub_weight_per_length = float(top.buoyed_weight_per_length) * self.cos_top
        #: 1/EA of the top section: material passes the sheave stretched by T_s/EA.
        self.compliance = 1.0 / float(top.axial_stiffness)
        self.merge_at = -math.inf
        self._merge_limit(engine)
        #: x_i = offset_i + u_i: each node's current MD from its kernel displacement.
        self.offset = mesh.node_md - engine.initial_u
        #: The stub weight already added to the hook load of the last step (N).
        self.viscous = float(scenario.damping.viscous)
        capacity = mesh.n_nodes + max(HEADROOM, mesh.n_nodes // 2)
        self._nodes = _Columns(engine._nodes, capacity)
        engine._nodes = self._nodes.view
        self._slots = _Columns(engine._slots, capacity)
        engine._slots = self._slots.view
        self.material_probes = {name: node for name, node in engine.probe_nodes.items()
                                if name not in {p.name for p in scenario.probes}}
        self.md_probes = {p.name: float(p.md) for p in scenario.probes}

    # ------------------------------------------------------------------ per step

    @property
    def length_in_hole(self) -> float:
        """Rest length of string in the hole, m: the initial length plus the payout."""
        return self.initial_length + self.payout

    @property
    def top_in_hole(self) -> float:
        """Rest length of the top (spooled) section in the hole, m."""
        return self.top_length + self.payout

    def target(self, engine: Engine, dt: float, command: SurfaceCommand) -> float:
        """Node 0's hold target for this step from the command (the payout it makes), kernel coordinates.

        Raises :class:`PulledOutError` (after recording the ``pulled_out`` event) when the command would
        pull the top section out of the hole.  The arithmetic is :func:`kernel.payout_target`'s (the many-step
        ``Engine.advance`` runs the same function): the rest length paid in is ``ΔX/(1 + T_s/EA)``, with the
        tension at the surface from the top element's tension, node 0's weight and the stub's (the static hook
        load: the hook load itself, a hold-spring reaction K_hold·Δu, carries ~0.1 N of rounding that would
        couple the two arithmetics' round-off into the target; fast vs exact parted by 2.5e-5 of range).
        """
        position = command.position
        velocity = command.velocity
        target = kernel.payout_target(engine._nodes, engine._scalars, self.state, dt,
                                      math.nan if position is None else float(position),
                                      math.nan if velocity is None else float(velocity))
        if math.isnan(target):
            self.pulled_out(engine, engine._scalars.item(kernel.S_TIME) + dt)
        return target

    def pulled_out(self, engine: Engine, t: float) -> None:
        """Record the ``pulled_out`` event of the step ending at ``t`` that the kernel refused, and raise."""
        payout = float(self.state[kernel.SP_PULLED])
        detail = (f"pulled out past the top section: {self.top_length:.2f} m of it was in the hole, "
                  f"the surface has pulled {-payout:.2f} m")
        engine.events.append(Event(time=t, kind=PULLED_OUT, detail=detail))
        raise PulledOutError(f"the string was pulled out of the hole at t = {t:.6g} s ({detail})")

    def after_step(self, engine: Engine) -> None:
        """The stub's weight onto the hook load (kernel.stub_after_step); split or merge when the stub is out
        of its range."""
        if kernel.stub_after_step(engine._scalars, self.state):
            self.split_or_merge(engine)

    @property
    def stub_out_of_range(self) -> bool:
        """Whether a split or merge is due (what kernel.stub_after_step returned after the last step)."""
        stub = self.stub
        return stub != 0.0 and not (self.merge_at < stub < self.element_length)

    def split_or_merge(self, engine: Engine) -> None:
        """Split or merge the top element until the stub is within its range (kernel.stub_after_step said so)."""
        while self.stub >= self.element_length:
            self._split(engine)
            self._merge_limit(engine)
        while self.stub <= self.merge_at:
            self._merge(engine)
            self._merge_limit(engine)
        self._changed(engine)

    def _merge_limit(self, engine: Engine) -> None:
        """The stub at which the top element merges (−inf where it may not: the top section's last element)."""
        mesh = engine.mesh
        if mesh.n_elements < 2 or int(mesh.element_section[1]) != 0:
            self.merge_at = -math.inf  # the top section's last element stays (pull-out ends the run)
        else:
            self.merge_at = -MERGE_FRACTION * float(mesh.element_length[0])

    def node_md(self, engine: Engine) -> FloatArray:
        """Current MD of every node, m."""
        nodes, index = engine._nodes, engine._index
        return self.offset + nodes[kernel.R_U + index[kernel.I_RING_U]]

    def update_md_probes(self, engine: Engine) -> None:
        """Probes at a fixed MD in the hole: the node nearest that MD now."""
        if not self.md_probes:
            return
        md = self.node_md(engine)
        for name, where in self.md_probes.items():
            engine.probe_nodes[name] = int(np.argmin(np.abs(md - where)))

    # ------------------------------------------------------------------ split and merge

    def _split(self, engine: Engine) -> None:
        h = self.element_length
        top = self.top
        ea = float(top.axial_stiffness)
        gj = float(top.torsional_stiffness) if top.carries_torque else 0.0
        self._adopt(engine)
        old = engine._nodes
        r0 = float(old[kernel.R_TENSION, 0])
        tau0 = float(old[kernel.R_TORQUE, 0])
        mesh = _mesh_insert(engine.mesh, h)
        weight_new = float(mesh.node_buoyed_weight[1]) * self.cos_top
        tension = r0 + weight_new
        nodes = self._nodes.insert_front()
        engine._nodes = nodes
        du = tension * h / ea
        dtheta = tau0 * h / gj if gj > 0.0 else 0.0
        for k in range(kernel.RING):
            nodes[kernel.R_U + k, 0] = nodes[kernel.R_U + k, 1] - du
            nodes[kernel.R_T + k, 0] = nodes[kernel.R_T + k, 1] + dtheta
        nodes[kernel.R_STICK_U, 0] = nodes[kernel.R_STICK_U, 1] - du
        nodes[kernel.R_STICK_T, 0] = nodes[kernel.R_STICK_T, 1] + dtheta
        nodes[kernel.R_STUCK, 0] = 0.0
        nodes[kernel.R_TENSION, 0] = tension
        nodes[kernel.R_TORQUE, 0] = tau0
        s = engine._scalars
        s[kernel.S_SURF_POS] -= du
        s[kernel.S_SURF_ANG] += dtheta
        for p in (kernel.P_JAR_E, kernel.P_ACC_E):
            if s[p] >= 0:
                s[p] += 1
        # Rest coordinate h above the old node 0 (x = offset + u): the new element spans h + its stretch du.
        # The initial displacement is the old node 0's: displacement = MD now − material MD at t = 0.
        self.offset = np.concatenate([[self.offset[0] - h], self.offset])
        engine.initial_u = np.concatenate([[engine.initial_u[0]], engine.initial_u])
        engine.initial_theta = np.concatenate([[engine.initial_theta[0]], engine.initial_theta])
        self.stub -= h
        self.splits += 1
        self._pieces_insert(engine)
        self._slots_insert(engine)
        engine.mesh = mesh
        self._model_rows(engine, (0, 1))
        self.material_probes = {k: (v + 1 if v > 0 or k != "surface" else 0)
                                for k, v in self.material_probes.items()}

    def _merge(self, engine: Engine) -> None:
        self._adopt(engine)
        old = engine._nodes
        index = engine._index
        cur_u = kernel.R_U + int(index[kernel.I_RING_U])
        cur_t = kernel.R_T + int(index[kernel.I_RING_T])
        removed_u = old[kernel.R_U:kernel.R_U + kernel.RING, 0] - old[cur_u, 0]
        removed_t = old[kernel.R_T:kernel.R_T + kernel.RING, 0] - old[cur_t, 0]
        s = engine._scalars
        target_offset = float(s[kernel.S_SURF_POS]) - float(old[cur_u, 0])
        angle_offset = float(s[kernel.S_SURF_ANG]) - float(old[cur_t, 0])
        length = float(engine.mesh.element_length[0])
        mesh = _mesh_remove(engine.mesh)
        nodes = self._nodes.remove_front()
        engine._nodes = nodes
        u_now = float(nodes[cur_u, 0])
        theta_now = float(nodes[cur_t, 0])
        for k in range(kernel.RING):
            nodes[kernel.R_U + k, 0] = u_now + removed_u[k]
            nodes[kernel.R_T + k, 0] = theta_now + removed_t[k]
        nodes[kernel.R_STUCK, 0] = 0.0
        nodes[kernel.R_STICK_U, 0] = u_now
        nodes[kernel.R_STICK_T, 0] = theta_now
        s[kernel.S_SURF_POS] = u_now + target_offset
        s[kernel.S_SURF_ANG] = theta_now + angle_offset
        for p in (kernel.P_JAR_E, kernel.P_ACC_E):
            if s[p] >= 0:
                s[p] -= 1
        self.offset = self.offset[1:].copy()
        engine.initial_u = engine.initial_u[1:].copy()
        engine.initial_theta = engine.initial_theta[1:].copy()
        self.stub += length
        self.merges += 1
        self._pieces_remove(engine)
        self._slots_remove(engine)
        engine.mesh = mesh
        self._model_rows(engine, (0,))
        self.material_probes = {k: (max(v - 1, 0) if k != "surface" else 0)
                                for k, v in self.material_probes.items()}

    def _adopt(self, engine: Engine) -> None:
        self._nodes.adopt(engine._nodes)
        self._slots.adopt(engine._slots)

    def _pieces_insert(self, engine: Engine) -> None:
        """The new node 0 starts with a copy of the old node 0's contact pieces (refresh_geometry redoes them)."""
        index = engine._index
        n1_old = engine.mesh.n_nodes
        offsets = index[kernel.I_PIECES:kernel.I_PIECES + n1_old + 1].copy()
        count = int(offsets[1] - offsets[0])
        first = engine._pieces[offsets[0]:offsets[1]]
        engine._pieces = np.ascontiguousarray(np.concatenate([first, engine._pieces]))
        new = np.concatenate([[0], offsets + count]).astype(np.int64)
        engine._index = np.concatenate([index[:kernel.I_PIECES], new]).astype(np.int64)
        extra = engine._extra
        if extra.shape[0]:
            mine = extra[extra[:, 0] == 0.0].copy()
            shifted = extra.copy()
            shifted[:, 0] += 1.0
            engine._extra = np.ascontiguousarray(np.concatenate([mine, shifted]))

    def _pieces_remove(self, engine: Engine) -> None:
        index = engine._index
        n1_old = engine.mesh.n_nodes
        offsets = index[kernel.I_PIECES:kernel.I_PIECES + n1_old + 1].copy()
        count = int(offsets[1] - offsets[0])
        engine._pieces = np.ascontiguousarray(engine._pieces[count:])
        engine._index = np.concatenate([index[:kernel.I_PIECES], offsets[1:] - count]).astype(np.int64)
        extra = engine._extra
        if extra.shape[0]:
            kept = extra[extra[:, 0] != 0.0].copy()
            kept[:, 0] -= 1.0
            engine._extra = np.ascontiguousarray(kept.reshape(-1, 7))

    def _slots_insert(self, engine: Engine) -> None:
        engine._slots = self._slots.insert_front()

    def _slots_remove(self, engine: Engine) -> None:
        engine._slots = self._slots.remove_front()

    def _model_rows(self, engine: Engine, columns: tuple[int, ...]) -> None:
        """The model rows of the top columns from the new mesh; the engine's mesh-derived arrays."""
        mesh = engine.mesh
        nodes = engine._nodes
        engine.k_axial = mesh.axial_stiffness.copy()
        engine.k_torsion = mesh.torsional_stiffness.copy()
        engine.axial_bands = stiffness_bands(engine.k_axial)
        engine.torsion_bands = stiffness_bands(engine.k_torsion)
        k_damped = engine.k_axial.copy()
        for special in (mesh.jar_element, mesh.accelerator_element):
            if special is not None:
                k_damped[special] = 0.0
        engine.axial_damping_bands = stiffness_bands(engine.beta * k_damped)
        engine.torsion_damping_bands = stiffness_bands(engine.beta * engine.k_torsion)
        engine.inactive_rotation = (~mesh.rotation_active).astype(float)
        driven = np.concatenate([[True], np.cumprod(engine.k_torsion > 0.0).astype(bool)])
        engine.driven_rotation = driven & mesh.rotation_active
        engine.damping_axial = self.viscous * mesh.node_length
        engine.damping_torsion = self.viscous * mesh.node_length * mesh.node_radius**2
        contact = engine.contact
        n_old = contact.node_length.size
        grow = mesh.n_nodes > n_old

        def per_node(values: FloatArray) -> FloatArray:
            return np.concatenate([values[:1], values]) if grow else values[1:].copy()

        bending = per_node(contact.bending_stiffness)
        clearance = per_node(contact.clearance)
        index = engine._index
        n1 = mesh.n_nodes
        offsets = index[kernel.I_PIECES:kernel.I_PIECES + n1].copy()
        engine.contact = ContactModel(
            piece_node=np.repeat(np.arange(n1), np.diff(np.append(offsets, engine._pieces.shape[0]))),
            piece_offset=offsets,
            piece_weight_normal=engine._pieces[:, :3].copy(),
            piece_delta_tangent=engine._pieces[:, 3:].copy(),
            node_length=mesh.node_length.copy(),
            bending_stiffness=bending,
            clearance=clearance,
            sinusoidal_load=per_node(contact.sinusoidal_load),
            helical_load=per_node(contact.helical_load),
            tool_bending_force=per_node(contact.tool_bending_force),
        )
        engine.mu_dynamic = per_node(np.asarray(engine.mu_dynamic))
        engine.static_ratio = per_node(np.asarray(engine.static_ratio))
        engine.rigid_measure = engine._rigid_measure()

        engine.below_share = node_below_share(mesh)
        for c in columns:
            nodes[kernel.R_MASS, c] = mesh.node_mass[c]
            nodes[kernel.R_INERTIA, c] = mesh.node_inertia[c]
            nodes[kernel.R_GRAVITY, c] = mesh.node_buoyed_weight[c] * self.cos_top
            nodes[kernel.R_DAMP_AX, c] = engine.damping_axial[c]
            nodes[kernel.R_DAMP_TO, c] = engine.damping_torsion[c]
            nodes[kernel.R_RADIUS, c] = mesh.node_radius[c]
            nodes[kernel.R_ACTIVE, c] = float(mesh.rotation_active[c])
            nodes[kernel.R_INACTIVE, c] = engine.inactive_rotation[c]
            nodes[kernel.R_NODE_LEN, c] = mesh.node_length[c]
            ei = bending[c]
            nodes[kernel.R_BQ, c] = clearance[c] * mesh.node_length[c] / ei if ei > 0 else 0.0
        for e in (0,) if len(columns) == 1 else (0, 1):
            nodes[kernel.R_K_AX, e] = engine.k_axial[e]
            nodes[kernel.R_K_TO, e] = engine.k_torsion[e]
            nodes[kernel.R_RIGID, e] = engine.rigid_measure[e]
        bands = (
            (kernel.R_KL_AX, engine.axial_bands),
            (kernel.R_KL_TO, engine.torsion_bands),
            (kernel.R_BL_AX, engine.axial_damping_bands),
            (kernel.R_BL_TO, engine.torsion_damping_bands),
        )
        for row, (lower, diag, upper) in bands:
            for c in columns:
                nodes[row, c], nodes[row + 1, c], nodes[row + 2, c] = lower[c], diag[c], upper[c]
        engine.gravity = nodes[kernel.R_GRAVITY].copy()
        for name, model in (("jar", engine.jar), ("accelerator_model", engine.accelerator_model)):
            if model is not None:
                element = model.element + (1 if grow else -1)
                setattr(engine, name, dataclasses.replace(model, element=element))

    def _changed(self, engine: Engine) -> None:
        """After splits/merges: every cache of the kernel invalid, probes and versions current, geometry."""
        nodes, s = engine._nodes, engine._scalars
        for row in (kernel.R_FAX, kernel.R_FTO):
            nodes[row:row + kernel.FACTOR_ROWS] = math.nan
        s[kernel.S_WKEY:kernel.S_WKEY + 8] = math.nan
        s[kernel.S_DIRTY] = 1.0
        s[kernel.S_NCUR] = 0.0
        self.version += 1
        probes = dict(self.material_probes)
        probes["surface"] = 0
        probes["bottom"] = engine.mesh.n_nodes - 1
        engine.probe_nodes.clear()
        engine.probe_nodes.update(probes)
        self.material_probes = {k: v for k, v in probes.items()}
        self.update_md_probes(engine)
        engine._state_view = None
        refresh = getattr(engine, "refresh_geometry", None)
        if refresh is not None:
            refresh()


def _lump(per_length: FloatArray, length: FloatArray) -> FloatArray:
    """Half of each element's ``per_length·L`` to each of its nodes (mesh.build_mesh's lumping)."""
    half = 0.5 * per_length * length
    out = np.zeros(length.size + 1)
    out[:-1] += half
    out[1:] += half
    return out


def _rebuild(mesh: Mesh, length: FloatArray, section: IntArray, tops: IntArray, shift: int) -> Mesh:
    """A :class:`Mesh` of the same sections with these elements (build_mesh's per-element and lumping rules)."""
    props = mesh.properties

    def per_element(name: str) -> FloatArray:
        return np.array([getattr(p, name) for p in props], dtype=float)[section]

    carries = np.array([p.carries_torque for p in props], dtype=bool)[section]
    radius_el = per_element("outer_radius")
    n = length.size
    radius = np.zeros(n + 1)
    radius[:-1] = radius_el
    radius[1:] = np.maximum(radius[1:], radius_el)
    active = np.zeros(n + 1, dtype=bool)
    active[:-1] |= carries
    active[1:] |= carries
    k_rot = per_element("torsional_stiffness") / length

    def moved(element: int | None) -> int | None:
        return None if element is None else element + shift

    return Mesh(
        sections=mesh.sections,
        properties=props,
        node_md=np.concatenate([[0.0], np.cumsum(length)]),
        element_length=length,
        element_section=section,
        axial_stiffness=per_element("axial_stiffness") / length,
        torsional_stiffness=np.where(carries, k_rot, 0.0),
        node_mass=_lump(per_element("mass_per_length"), length),
        node_inertia=_lump(per_element("rotational_inertia_per_length"), length),
        node_buoyed_weight=_lump(per_element("buoyed_weight_per_length"), length),
        node_radius=radius,
        node_length=_lump(np.ones(n), length),
        rotation_active=active,
        section_top_node=tops,
        jar_element=moved(mesh.jar_element),
        accelerator_element=moved(mesh.accelerator_element),
    )


def _mesh_insert(mesh: Mesh, length: float) -> Mesh:
    """The mesh with one more top-section element of ``length`` at the top."""
    lengths = np.concatenate([[length], mesh.element_length])
    section = np.concatenate([[0], mesh.element_section]).astype(np.int64)
    tops = mesh.section_top_node + 1
    tops[0] = 0
    return _rebuild(mesh, lengths, section, tops, +1)


def _mesh_remove(mesh: Mesh) -> Mesh:
    """The mesh without its top element (a top-section element with another one below it)."""
    tops = mesh.section_top_node - 1
    tops[0] = 0
    return _rebuild(mesh, mesh.element_length[1:].copy(), mesh.element_section[1:].copy(), tops, -1)
