"""Geometry that follows the nodes, and the hole bottom (model.md §8, issue 10).

**Where a node is.**  Node i is at its current measured depth
``md_i = md_i(0) + (u_i − u_i(0))``: where it was at t = 0 plus how far it has
moved along the hole since.  At t = 0 the model puts the hanging string at the
mesh's rest depths (``mesh.node_md``, the initial equilibrium's stretch of a few
feet is not a motion through the hole: a string as long as the hole has its
bottom exactly at TD, which is what a scenario that writes the two equal means),
so before any motion the geometry is exactly the set-up's and every result that
does not move a node far enough is unchanged.  An engine that moves string
through the surface (payout/pull-in, ``Engine.topology_version``) gives the
current depths itself (``Engine.node_md``); :func:`current_node_md` takes them
from there.

**What follows.**  Everything the step reads that depends on where a node is
in the hole (kernel.py rows and piece arrays), recomputed from the current
depths by one compiled pass (:func:`_follow`), the same law as
:func:`~athena_ros.model.well.node_geometry`,
:func:`~athena_ros.model.contact.build_contact_model` and
:func:`~athena_ros.model.friction.node_factors` at the set-up (test_geometry_follow.py
holds it to them to rounding):

* ``R_GRAVITY``: ``W_i·cos I(md_i)``, the along-hole share of the buoyed weight;
* the contact pieces (``pieces``/``index`` offsets of the exact path, ``slots``/``extra``
  of the fast one): each node's share of hole cut at the survey stations inside it,
  with the weight vectors ``a_p`` and tangent turns ``Δt̂_p`` (contact.py);
* ``R_F_S``, ``R_F_H``: the buckling loads at the node's current inclination;
* ``R_TOOL``: the bending force of a rigid tool forced through the curvature it is in now;
* ``R_MU_D``, ``R_SRATIO`` and ``P_MU_S``: the friction factors of ``friction.intervals``
  (fixed in the hole) over the hole each node stands for now.

Clearance (one hole diameter), ΔL, EI and the buckling factor ``r_c·ΔL/EI`` do not
depend on the depth and stay.  No matrix depends on any of these (the mass,
stiffness, damping and the holds do not move with the geometry), so a refresh never
sets ``S_DIRTY`` (no re-factorisation); it clears ``S_NCUR`` so that the next step
evaluates the normal force with the new geometry instead of re-using the
prediction made with the old one.  ``Engine.contact`` is replaced (the snapshot's
buckling state reads its loads), ``Engine.geometry`` stays the t = 0 geometry.

**The refresh rule.**  The geometry is recomputed when some node has moved by
more than ``REFRESH_FRACTION`` (2%) of the smallest geometry scale since the last
refresh (never in a straight hole without ``friction.intervals``: there nothing depends
on the depth, only a split or merge refreshes) (:func:`geometry_scale`: the scenario's element length, the median
survey-station spacing, the tortuosity period; a tortuous hole is resampled at an
eighth of its period, so that is covered too).  Between refreshes a node's geometry
is that of a point at most that distance away.  Why that scale: the quantities that
move are continuous in the node depths (piece lengths, the tangent and its turn vary
continuously along a minimum-curvature path), so a lag δ shifts the whole string's
geometry by δ and moves the hook load by about the weight and drag of δ of string,
while the mesh's own error is first order in the element length h: δ ∝ h keeps the
lag a fixed small fraction of the discretisation error at any mesh.  Measured
(test_geometry_follow.py, a 300 ft trip into an S-shaped well at 120 ft/min, μ 0.3):
at 5% the lag moved the hook load by 17% (simple) and 26% (forward) of the 100 ft
against 50 ft element difference when halved, hence 2%, where halving it moves it by
less than a tenth of that difference.

The test is in the kernel (:func:`~athena_ros.model.kernel.geometry_due`: one
vectorised pass ``max_i |u_i − u_ref,i| > limit`` at the end of each step, setting
``S_GEO_DUE``; the engine reads one scalar), so a step that is not due costs ~0.1 µs
at 1,000 elements.  A refresh is one compiled pass over nodes and pieces
(:func:`_follow`) plus the re-allocated piece arrays (their count changes as stations
cross share boundaries) and a new ``ContactModel``.  Measured on the bench's coupled
stick-slip case (``athena bench`` ``rotating``, 1,000 elements of 3 m, tripping at
60 ft/min, 1 ms steps; shared 2-core machine under load, best of 9): a refresh
~110 µs (the compiled pass ~80 µs) against ~20 µs for a step, i.e. ~5.5 steps; the
limit (2% of 3 m = 6 cm) is reached every ~200 steps, so following the geometry costs
~0.55 µs per step amortised (~3% of the step), ~0.3 µs at a 10 µs step.  It scales
as ``refresh·v·dt/(fraction·h)``: coarser meshes and slower trips cost less.

**The hole bottom** (kernel.hole_bottom): the bottom node's displacement at which it
reaches ``well.depth`` (TD) is ``P_TD_U = u_n(0) + (TD − md_n(0))``
(:func:`td_displacement`; at least u_n(0), so that a string that starts at TD or, by
rounding, a hair below it is not pushed at t = 0).
"""

from __future__ import annotations

import math
import time
from typing import TYPE_CHECKING

import numba
import numpy as np
from numpy.typing import NDArray

from athena_ros.model import kernel
from athena_ros.model.config import FrictionSpec, SectionKind
from athena_ros.model.contact import ContactModel
from athena_ros.model.friction import pieces as friction_pieces

if TYPE_CHECKING:
    from athena_ros.model.engine import Engine

FloatArray = NDArray[np.float64]
IntArray = NDArray[np.int64]

#: A refresh when some node has moved by more than this fraction of the smallest geometry scale.
REFRESH_FRACTION = 0.02
_RIGID_TOOLS = (SectionKind.TOOL, SectionKind.JAR, SectionKind.ACCELERATOR, SectionKind.FISH)


# --------------------------------------------------------------------------- compiled passes


@numba.njit(cache=True, nogil=True)
def _sinc(x: float) -> float:
    """sin(x)/x in numpy's ``np.sinc(x/π)`` arithmetic (well.py's)."""
    y = x / math.pi
    if y == 0.0:
        y = 1.0e-20
    z = math.pi * y
    return math.sin(z) / z


@numba.njit(cache=True, nogil=True, inline="always")
def _tangent(md: float, st_md: FloatArray, st_t: FloatArray, st_b: FloatArray, j: int) -> tuple[float, float, float, int]:
    """Unit tangent at ``md`` (WellPath.tangent: slerp on the station interval); ``j`` a start hint
    for the interval (the calls of one pass go down the hole), returned updated."""
    x = max(md, 0.0)
    last = st_md.size - 2
    if j > last:
        j = last
    while j > 0 and st_md[j] > x:
        j -= 1
    while j < last and st_md[j + 1] <= x:
        j += 1
    b = st_b[j]
    if b == 0.0:  # a straight interval (t̂₁ = t̂₂): the station's tangent (to rounding, without the slerp)
        return st_t[j, 0], st_t[j, 1], st_t[j, 2], j
    length = st_md[j + 1] - st_md[j]
    f = min(max((x - st_md[j]) / length, 0.0), 1.0)
    sb = _sinc(b)
    a1 = (1.0 - f) * _sinc((1.0 - f) * b) / sb
    a2 = f * _sinc(f * b) / sb
    tx = a1 * st_t[j, 0] + a2 * st_t[j + 1, 0]
    ty = a1 * st_t[j, 1] + a2 * st_t[j + 1, 1]
    tz = a1 * st_t[j, 2] + a2 * st_t[j + 1, 2]
    norm = math.sqrt(tx * tx + ty * ty + tz * tz)
    return tx / norm, ty / norm, tz / norm, j


@numba.njit(cache=True, nogil=True)
def _follow(md: FloatArray, st_md: FloatArray, st_t: FloatArray, st_b: FloatArray, weight: FloatArray,
            half: FloatArray, buckling: FloatArray, node_length: FloatArray, tools: FloatArray, friction: FloatArray,
            gravity: FloatArray, f_s: FloatArray, f_h: FloatArray, tool_force: FloatArray,
            mu_d: FloatArray, mu_s: FloatArray, sin_inclination: FloatArray, curvature: FloatArray,
            offset: IntArray) -> tuple[FloatArray, FloatArray, FloatArray]:
    """One refresh (module docstring) into the (n+1,) outputs; returns (pieces (P, 6), slots (6, n+1), extra (E, 7)).

    ``tools`` rows (top node, bottom node, length, EI, clearance); ``friction`` rows
    (start, end, μ_d, μ_s) of :func:`~athena_ros.model.friction.pieces` (empty: no intervals,
    the factors are left as they are); ``half`` (n,) the half element lengths.
    """
    n1 = md.size
    n_st = st_md.size
    j = 0
    for i in range(n1):
        tx, ty, tz, j = _tangent(md[i], st_md, st_t, st_b, j)
        gravity[i] = weight[i] * tz
        sin_inclination[i] = math.hypot(tx, ty)  # |t̂| = 1: sin I, I = atan2(√(t_N²+t_E²), t_D)
    # Cuts: the share boundaries (md_0, the mid-points, md_n) and the stations strictly inside.
    cap = n1 + 1 + n_st
    cuts = np.empty(cap)
    owner = np.empty(cap, dtype=np.int64)  # node whose share the piece starting at this cut lies in
    count = 0
    k = 0
    while k < n_st and st_md[k] <= md[0]:
        k += 1
    for i in range(n1):
        lo = md[0] if i == 0 else 0.5 * (md[i - 1] + md[i])
        hi = md[n1 - 1] if i == n1 - 1 else 0.5 * (md[i] + md[i + 1])
        if count == 0 or lo > cuts[count - 1]:
            cuts[count] = lo
            owner[count] = i
            count += 1
        while k < n_st and st_md[k] < hi and st_md[k] < md[n1 - 1]:
            if st_md[k] > cuts[count - 1]:
                cuts[count] = st_md[k]
                owner[count] = i
                count += 1
            k += 1
        if i == n1 - 1:
            cuts[count] = hi
            owner[count] = i
            count += 1
    n_pieces = count - 1
    if n_pieces < 1:  # a single node: one piece of zero length
        cuts[1] = cuts[0]
        owner[1] = 0
        n_pieces = 1
    pieces = np.zeros((n_pieces, 6))
    plen = np.empty(n_pieces)
    share_sum = np.zeros(n1)
    turn = np.zeros(n1)
    j = 0
    t0x, t0y, t0z, j = _tangent(cuts[0], st_md, st_t, st_b, j)
    for p in range(n_pieces):
        node = owner[p]
        start, end = cuts[p], cuts[p + 1]
        mx, my, mz, j = _tangent(0.5 * (start + end), st_md, st_t, st_b, j)
        t1x, t1y, t1z, j = _tangent(end, st_md, st_t, st_b, j)
        dx, dy, dz = t1x - t0x, t1y - t0y, t1z - t0z
        pieces[p, 3], pieces[p, 4], pieces[p, 5] = dx, dy, dz
        pieces[p, 0], pieces[p, 1], pieces[p, 2] = -mz * mx, -mz * my, 1.0 - mz * mz  # ĝ⊥, weighted below
        chord = math.sqrt(dx * dx + dy * dy + dz * dz)
        if chord > 0.0:
            turn[node] += 2.0 * math.asin(min(chord / 2.0, 1.0))
        plen[p] = end - start
        share_sum[node] += plen[p]
        t0x, t0y, t0z = t1x, t1y, t1z
    for i in range(n1):
        offset[i] = 0
    first = np.full(n1, -1, dtype=np.int64)
    for p in range(n_pieces - 1, -1, -1):
        first[owner[p]] = p
    nxt = n_pieces
    for i in range(n1 - 1, -1, -1):  # searchsorted(piece_node, i): the first piece at or after node i
        if first[i] >= 0:
            nxt = first[i]
        offset[i] = nxt
    for p in range(n_pieces):
        node = owner[p]
        fraction = plen[p] / share_sum[node] if share_sum[node] > 0.0 else 1.0
        a = weight[node] * fraction
        for c in range(3):
            pieces[p, c] = a * pieces[p, c]
    for i in range(n1):
        lo = md[0] if i == 0 else 0.5 * (md[i - 1] + md[i])
        hi = md[n1 - 1] if i == n1 - 1 else 0.5 * (md[i] + md[i + 1])
        share = hi - lo
        curvature[i] = turn[i] / share if share > 0.0 else 0.0
    # Buckling loads at the current inclination (contact.critical_buckling_loads; ``buckling`` rows
    # (EI·w/r_c, (EI·w²)^(1/3)), which do not depend on the depth; EI·w/r_c < 0: no buckling).
    for i in range(n1):
        if buckling[i, 0] < 0.0:
            f_s[i] = math.inf
            f_h[i] = math.inf
            continue
        inclined = math.sqrt(buckling[i, 0] * sin_inclination[i])
        vertical = buckling[i, 1]
        f_s[i] = max(2.0 * inclined, 2.55 * vertical)
        f_h[i] = max(2.0 * math.sqrt(2.0) * inclined, 5.55 * vertical)
    # Rigid tools through the curvature they are in now (contact.tool_bending_load).
    for i in range(n1):
        tool_force[i] = 0.0
    for r in range(tools.shape[0]):
        top, bottom = int(tools[r, 0]), int(tools[r, 1])
        kappa = 0.0
        for i in range(top, bottom + 1):
            kappa = max(kappa, curvature[i])
        length, e, c = tools[r, 2], tools[r, 3], tools[r, 4]
        deflection = max(0.0, kappa * length ** 2 / 8.0 - c)
        load = 2.0 * 48.0 * e * deflection / length ** 3
        if load > 0.0:
            total = 0.0
            for i in range(top, bottom + 1):
                total += (0.5 if (i == top or i == bottom) else 1.0) * node_length[i]
            for i in range(top, bottom + 1):
                tool_force[i] += load * ((0.5 if (i == top or i == bottom) else 1.0) * node_length[i]) / total
    # Friction factors over the hole each node stands for (friction.node_factors).
    if friction.shape[0] > 0:
        for i in range(n1):
            top_md = md[i] - (half[i - 1] if i > 0 else 0.0)
            bottom_md = md[i] + (half[i] if i < n1 - 1 else 0.0)
            share = bottom_md - top_md
            dyn = 0.0
            sta = 0.0
            for q in range(friction.shape[0]):
                overlap = min(bottom_md, friction[q, 1]) - max(top_md, friction[q, 0])
                fraction = (overlap if overlap > 0.0 else 0.0) / share
                dyn += friction[q, 2] * fraction
                sta += friction[q, 3] * fraction
            mu_d[i] = dyn
            mu_s[i] = sta
    # The fast path's arrays: each node's first piece as rows, the further ones as (node, a, Δt̂).
    slots = np.zeros((6, n1))
    n_extra = 0
    for i in range(n1):
        end = offset[i + 1] if i + 1 < n1 else n_pieces
        if end > offset[i]:
            for c in range(6):
                slots[c, i] = pieces[offset[i], c]
            n_extra += end - offset[i] - 1
    extra = np.zeros((n_extra, 7))
    row = 0
    for i in range(n1):
        end = offset[i + 1] if i + 1 < n1 else n_pieces
        for p in range(offset[i] + 1, end):
            extra[row, 0] = i
            for c in range(6):
                extra[row, 1 + c] = pieces[p, c]
            row += 1
    return pieces, slots, extra


# --------------------------------------------------------------------------- the engine's side


def current_node_md(engine: Engine) -> FloatArray:
    """Every node's current measured depth, m (module docstring "Where a node is")."""
    if getattr(engine, "topology_version", None) is not None:
        return np.ascontiguousarray(engine.node_md, dtype=np.float64)
    nodes, index = engine._nodes, engine._index
    u = nodes[kernel.R_U + index[kernel.I_RING_U]]
    return np.ascontiguousarray(engine.mesh.node_md + (u - engine.initial_u))


def td_displacement(engine: Engine) -> float:
    """The bottom node's displacement at which it stands on TD (``P_TD_U``, module docstring)."""
    mesh = engine.mesh
    u0 = float(engine.initial_u[-1])
    return u0 + max(float(engine.scenario.well.depth) - float(mesh.node_md[-1]), 0.0)


def geometry_scale(engine: Engine) -> float:
    """The smallest geometry scale, m: the element length, the survey-station spacing, the tortuosity period.

    The scenario's element length (not the shortest element: a section's remainder or a jar can
    be a few feet, and a node's geometry error scales with the share it stands for) and the median
    station spacing (a shape's breakpoint may cut one arc into a short and a long interval with
    the same curvature; a tortuous hole's spacing is P/8).
    """
    scales = [float(engine.scenario.solver.element_length)]
    stations = np.diff(engine.path.survey.md)
    if stations.size:
        scales.append(float(np.median(stations)))
    tortuosity = engine.scenario.well.tortuosity
    if tortuosity is not None:
        scales.append(float(tortuosity.period))
    return min(scales)


class GeometryFollower:
    """The refresh rule and the constants of the compiled refresh for one engine (module docstring)."""

    def __init__(self, engine: Engine, *, fraction: float | None = None) -> None:
        self.fraction = REFRESH_FRACTION if fraction is None else fraction
        self._scale = geometry_scale(engine)
        self.refreshes = 0
        self.seconds = 0.0
        path = engine.path
        self._st_md = np.ascontiguousarray(path.survey.md, dtype=np.float64)
        self._st_t = np.ascontiguousarray(path.station_tangent, dtype=np.float64)
        self._st_b = np.ascontiguousarray(path.station_dogleg, dtype=np.float64)
        #: A straight hole (no dogleg anywhere: vertical or slant, no tortuosity): nothing a node reads depends
        #: on its depth (W·cos I, the pieces' weight vectors and zero turns, the buckling loads, a tool's bending
        #: force are the same everywhere), so only a change of the node count refreshes.
        self.straight = not bool(np.any(self._st_b))
        self.set_friction(engine.scenario.friction)
        self._bind(engine)

    def set_friction(self, friction: FrictionSpec | None) -> None:
        """The friction factors a refresh puts on the nodes from now on (``Engine.set_friction``): with
        ``friction.intervals`` (fixed in the hole) each node's from its current depth, without them the
        engine's rows are left as they are (the same factor everywhere: depth does not matter)."""
        rows = friction_pieces(friction) if friction is not None and friction.intervals else []
        self._friction = np.array(rows, dtype=np.float64).reshape(-1, 4)
        #: How far a node may move before its geometry is recomputed, m (the refresh rule; module docstring).
        self.limit = math.inf if self.straight and not rows else self.fraction * self._scale

    def _bind(self, engine: Engine) -> None:
        """The per-node constants of the engine's mesh now (again after a change of the node count)."""
        mesh = engine.mesh
        contact = engine.contact
        n1 = mesh.n_nodes
        self.n_nodes = n1
        self._weight = np.ascontiguousarray(mesh.node_buoyed_weight, dtype=np.float64)
        self._half = np.ascontiguousarray(0.5 * mesh.element_length, dtype=np.float64)
        ei = np.maximum(contact.bending_stiffness, 0.0)
        w = np.maximum(mesh.node_buoyed_weight / np.maximum(mesh.node_length, 1e-12), 0.0)
        none = (ei <= 0.0) | (w <= 0.0)
        self._buckling = np.ascontiguousarray(np.stack([np.where(none, -1.0, ei * w / contact.clearance),
                                                        np.cbrt(ei * w**2)], axis=1))
        self._node_length = np.ascontiguousarray(mesh.node_length, dtype=np.float64)
        hole = engine.scenario.well.hole_diameter
        tools = []
        for index, section in enumerate(mesh.sections):
            if section.kind not in _RIGID_TOOLS:
                continue
            top = int(mesh.section_top_node[index])
            bottom = top + int(np.count_nonzero(mesh.element_section == index))
            tools.append((top, bottom, section.length, mesh.properties[index].bending_stiffness,
                          max(hole / 2.0 - section.od / 2.0, 0.0)))
        self._tools = np.array(tools, dtype=np.float64).reshape(-1, 5)
        self._mark(engine)

    def _mark(self, engine: Engine) -> None:
        """The current displacements become the reference of the refresh test (kernel.geometry_due)."""
        nodes = engine._nodes
        nodes[kernel.R_GEO_REF] = nodes[kernel.R_U + engine._index[kernel.I_RING_U]]
        engine._scalars[kernel.P_GEO_LIMIT] = self.limit
        engine._scalars[kernel.S_GEO_DUE] = 0.0

    def due(self, engine: Engine) -> bool:
        """Whether a refresh is due: the last step left it due (kernel.geometry_due) or the node count changed."""
        return bool(engine._scalars[kernel.S_GEO_DUE]) or engine._nodes.shape[1] != self.n_nodes

    def refresh(self, engine: Engine) -> None:
        """Recompute the engine's depth-dependent rows from the current node depths (module docstring)."""
        start = time.perf_counter()
        if engine.mesh.n_nodes != self.n_nodes:
            self._bind(engine)
        nodes, s, index = engine._nodes, engine._scalars, engine._index
        n1 = self.n_nodes
        md = current_node_md(engine)
        gravity, f_s, f_h, tool, mu_d, mu_s, sin_inclination, curvature = (np.empty(n1) for _ in range(8))
        offset = np.empty(n1, dtype=np.int64)
        pieces, slots, extra = _follow(md, self._st_md, self._st_t, self._st_b, self._weight, self._half,
                                       self._buckling, self._node_length, self._tools, self._friction,
                                       gravity, f_s, f_h, tool, mu_d, mu_s, sin_inclination, curvature, offset)
        nodes[kernel.R_GRAVITY] = gravity
        nodes[kernel.R_F_S] = f_s
        nodes[kernel.R_F_H] = f_h
        nodes[kernel.R_TOOL] = tool
        if self._friction.shape[0]:
            mu_max = float(mu_s.max()) if mu_s.size else 0.0
            nodes[kernel.R_MU_D] = mu_d
            nodes[kernel.R_SRATIO] = mu_s / mu_max if mu_max > 0.0 else 1.0
            s[kernel.P_MU_S] = mu_max
            engine.mu_dynamic = mu_d
            engine.mu_static = mu_max
            engine.static_ratio = nodes[kernel.R_SRATIO].copy()
        engine._pieces = np.ascontiguousarray(pieces)
        engine._slots = slots
        engine._extra = extra
        index[kernel.I_PIECES:kernel.I_PIECES + n1] = offset
        index[kernel.I_PIECES + n1] = pieces.shape[0]
        engine.gravity = gravity
        old = engine.contact
        engine.contact = ContactModel(
            piece_node=np.repeat(np.arange(n1), np.diff(np.append(offset, pieces.shape[0]))),
            piece_offset=offset.copy(), piece_weight_normal=pieces[:, :3].copy(),
            piece_delta_tangent=pieces[:, 3:].copy(), node_length=old.node_length,
            bending_stiffness=old.bending_stiffness, clearance=old.clearance, sinusoidal_load=f_s,
            helical_load=f_h, tool_bending_force=tool,
        )
        self.md = md
        self.sin_inclination = sin_inclination
        self.curvature = curvature
        # N of the stored tension was the old geometry's: the next step evaluates it anew (no matrix changed).
        s[kernel.S_NCUR] = 0.0
        self._mark(engine)
        self.refreshes += 1
        self.seconds += time.perf_counter() - start

