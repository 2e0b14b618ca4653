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
on the depth, only a split or merge refreshes) (:func:`geometry_scale`: the scenario's
element length but at least ``ELEMENT_SCALE_FLOOR`` (10 ft), the median survey-station
spacing, the tortuosity period; a tortuous hole is resampled at an eighth of its
period, so that is covered too).  Between refreshes a node's geometry is that of a
point at most that distance δ away.  What that lag does: the quantities that move are
continuous in the node depths (piece lengths, the tangent and its turn vary
continuously along a minimum-curvature path), so it shifts the whole string's geometry
by between 0 and δ along the hole and moves the hook load by about the weight and drag
of δ/2 of string, whatever the element length (measured on a 300 ft trip into an
S-shaped well at 120 ft/min, μ 0.3, hook load ~306 kN, 1 s means: 0.2 ft of lag moves it
by 2-6 N at 10, 5 and 2.5 ft elements), while the mesh's own error is first order in
the element length h (the 5 ft against 10 ft difference ~50 N, 2.5 against 5 ft ~21 N,
50 against 100 ft ~470 N).  δ = 2% of h keeps the lag a fixed small fraction of the
discretisation error (at 5% the lag moved the hook load by 17% (simple) and 26%
(forward) of the 100 ft against 50 ft difference when halved, hence 2%, where halving it
moves it by less than a tenth of that difference); but below ~10 ft that error is
already far below anything a user sees (~20 lbf in 69,000 lbf at 10 ft, load cells
resolve ~0.1-1%), and a refresh is O(n): with δ ∝ h the refreshes per step grow ∝ n
and following the geometry costs ∝ n² (the bench's 10,000 elements of 1 ft, tripping at
60 ft/min: a refresh every ~20 steps, ~100 µs per step, as much as the step).  Hence the
floor: below 10 ft of element the lag stays δ = 0.2 ft (a depth offset of at most
0.2 ft, 0.1 ft on average: the depth counter's resolution), whose hook-load effect
(measured ≤ 6 N, 1.4 lbf, 2e-5 of the load) is within the weight and drag (1 + μ)·w·δ of
δ of string (~19 N here) and of the order of the hook load's own step-to-step rounding
jitter at fine meshes (2.6-10.5 N).  Measured against the old rule (2% of h) at 5 ft
elements (twice the refreshes): 0.03-0.04 of the 5 against 10 ft difference; at 2.5 ft
(four times): 0.17-0.27 of the 2.5 against 5 ft difference, halving the fraction there
0.11-0.16 of it (test_geometry_follow.py).  Every scenario with elements of 10 ft or more
(all the examples and golden cases) refreshes exactly as before.  A refresh always
recomputes every node's pieces from scratch at the current depths, so stations that
crossed share boundaries since the last one are cut where they are now; between
refreshes the pieces are those of the hole δ back, a consistent partition of it.

The test is in the kernel (:func:`~athena_ros.model.kernel.geometry_due`: one
vectorised pass ``max_i |u_i − u_ref,i| > limit`` at the end of each step, setting
``S_GEO_DUE``; the engine reads one scalar), so a step that is not due costs ~0.1 µs
at 1,000 elements.  A refresh is two compiled passes: :func:`_follow` (the node
tangents and buckling loads; the cuts; the pieces; their weights with the fast path's
rows and ContactModel's contiguous piece arrays, each array allocated once, no Python
temporaries) and :func:`_install` (the node rows, piece offsets and the new reference
of the test into the engine's state), then a new ``ContactModel`` from those arrays (no
copies).  Measured on the bench's coupled stick-slip case (``athena bench`` ``rotating``,
tripping at 60 ft/min, 1 ms steps, fast path; shared 2-core machine under load, best of the
runs alternated with the old code, docs/moving-string.md "Geometry follower"): at 1,000
elements of 10 ft (limit 6 cm, the rule unchanged, ~5 refreshes per 1,000 steps) a refresh
~0.11-0.15 ms instead of ~0.27-0.39 ms, ~0.55-0.8 µs per step amortised instead of ~1.4-1.9;
at 10,000 elements of 1 ft (limit 6 cm with the floor instead of 6 mm: 5 refreshes per
1,000 steps instead of 47-51) a refresh ~0.9-1.0 ms inside the stepping loop (~0.4 ms with
warm caches) instead of ~1.4-2.0 ms, ~4.3-5 µs per step amortised instead of ~67-100.
The cost scales as ``refresh·v·dt/(fraction·max(h, floor))``:
coarser meshes and slower trips cost less.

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

from athena_ros.model import kernel, si
from athena_ros.model.config import FrictionSpec, SectionKind
from athena_ros.model.contact import ContactModel
from athena_ros.model.friction import pieces as friction_pieces

if TYPE_CHECKING:
    from athena_ros.model.engine import Engine

FloatArray = NDArray[np.float64]
IntArray = NDArray[np.int64]

#: A refresh when some node has moved by more than this fraction of the smallest geometry scale.
REFRESH_FRACTION = 0.02
#: The element length counts in the geometry scale as at least this (module docstring "The refresh rule"):
#: below it the lag (≤ 2% of it, 0.2 ft) stays put instead of shrinking with the elements.
ELEMENT_SCALE_FLOOR = 10.0 * si.FOOT
_RIGID_TOOLS = (SectionKind.TOOL, SectionKind.JAR, SectionKind.ACCELERATOR, SectionKind.FISH)


# --------------------------------------------------------------------------- compiled passes


# The compiled passes use error_model="numpy": IEEE rules for a division, no exception checks in the
# loops (they made a straight interval's tangent ~6× slower); the results are bit for bit the same.


@numba.njit(cache=True, nogil=True, error_model="numpy", inline="always")
def _sinc(x: float) -> float:
    """sin(x)/x in numpy's ``np.sinc(x/π)`` arithmetic (well.py's)."""
    y = x / math.pi
    if y == 0.0:
        y = 1.0e-20
    z = math.pi * y
    return math.sin(z) / z


@numba.njit(cache=True, nogil=True, error_model="numpy")
def _station_sinc(st_b: FloatArray) -> FloatArray:
    """``sinc(β_j)`` of every station interval (the slerp's denominator, the same arithmetic as in the pass)."""
    out = np.empty(st_b.size)
    for j in range(st_b.size):
        out[j] = _sinc(st_b[j])
    return out


@numba.njit(cache=True, nogil=True, error_model="numpy", inline="always")
def _tangent(md: float, st_md: FloatArray, st_t: FloatArray, st_b: FloatArray, st_sb: FloatArray,
             j: int) -> tuple[float, float, float, int]:
    """Unit tangent at ``md`` (WellPath.tangent: slerp on the station interval); ``j`` a start hint
    for the interval (the calls of one pass go down the hole), returned updated; ``st_sb`` the
    intervals' sinc(β) (:func:`_station_sinc`)."""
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
    sb = st_sb[j]
    a1 = (1.0 - f) * _sinc((1.0 - f) * b) / sb
    a2 = f * _sinc(f * b) / sb
    tx = a1 * st_t[j, 0] + a2 * st_t[j + 1, 0]
    ty = a1 * st_t[j, 1] + a2 * st_t[j + 1, 1]
    tz = a1 * st_t[j, 2] + a2 * st_t[j + 1, 2]
    norm = math.sqrt(tx * tx + ty * ty + tz * tz)
    return tx / norm, ty / norm, tz / norm, j


@numba.njit(cache=True, nogil=True, error_model="numpy")
def _follow(md: FloatArray, st_md: FloatArray, st_t: FloatArray, st_b: FloatArray, st_sb: FloatArray,
            weight: FloatArray, half: FloatArray, buckling: FloatArray, node_length: FloatArray, tools: FloatArray,
            friction: FloatArray, gravity: FloatArray, f_s: FloatArray, f_h: FloatArray, tool_force: FloatArray,
            mu_d: FloatArray, mu_s: FloatArray, sin_inclination: FloatArray, curvature: FloatArray,
            offset: IntArray) -> tuple[FloatArray, FloatArray, FloatArray, IntArray, FloatArray, FloatArray]:
    """One refresh (module docstring) into the (n+1,) outputs; returns (pieces (P, 6), slots (6, n+1),
    extra (E, 7), piece_node (P,), a_p (P, 3), Δt̂_p (P, 3)) (the last two ContactModel's, contiguous).

    ``tools`` rows (top node, bottom node, length, EI, clearance); ``friction`` rows
    (start, end, μ_d, μ_s) of :func:`~athena_ros.model.friction.pieces` (empty: no intervals,
    the factors are left as they are); ``half`` (n,) the half element lengths.  Four passes over the
    nodes and pieces, each allocation once (the node's geometry; the cuts; the pieces; the weights
    with the fast path's rows), the same arithmetic as the set-up (test_geometry_follow.py).
    """
    n1 = md.size
    n_st = st_md.size
    # The node's tangent: the along-hole weight and the buckling loads at the current inclination
    # (contact.critical_buckling_loads; ``buckling`` rows (EI·w/r_c, (EI·w²)^(1/3)), which do not
    # depend on the depth; EI·w/r_c < 0: no buckling).
    j = 0
    for i in range(n1):
        tx, ty, tz, j = _tangent(md[i], st_md, st_t, st_b, st_sb, j)
        gravity[i] = weight[i] * tz
        s = math.hypot(tx, ty)  # |t̂| = 1: sin I, I = atan2(√(t_N²+t_E²), t_D)
        sin_inclination[i] = s
        if buckling[i, 0] < 0.0:
            f_s[i] = math.inf
            f_h[i] = math.inf
        else:
            inclined = math.sqrt(buckling[i, 0] * s)
            vertical = buckling[i, 1]
            f_s[i] = max(2.0 * inclined, 2.55 * vertical)
            f_h[i] = max(2.0 * math.sqrt(2.0) * inclined, 5.55 * vertical)
    # Cuts: the share boundaries (md_0, the mid-points, md_n) and the stations strictly inside.
    cap = n1 + 1 + n_st
    cuts = np.empty(cap)
    owner = np.empty(cap, dtype=np.int64)  # node whose share the piece starting at this cut lies in
    count = 0
    k = 0
    while k < n_st and st_md[k] <= md[0]:
        k += 1
    bottom = md[n1 - 1]
    for i in range(n1):
        lo = md[0] if i == 0 else 0.5 * (md[i - 1] + md[i])
        hi = bottom if i == n1 - 1 else 0.5 * (md[i] + md[i + 1])
        if count == 0 or lo > cuts[count - 1]:
            cuts[count] = lo
            owner[count] = i
            count += 1
        while k < n_st and st_md[k] < hi and st_md[k] < bottom:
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
    # Each node's share (the sum of its pieces' lengths, in the pieces' order) and ``offset`` =
    # searchsorted(piece_node, i): the first piece at or after node i; the nodes that own pieces.
    share_sum = np.zeros(n1)
    node = 0
    owners = 0
    for p in range(n_pieces):
        o = owner[p]
        if node <= o:
            owners += 1
            while node <= o:
                offset[node] = p
                node += 1
        share_sum[o] += cuts[p + 1] - cuts[p]
    while node < n1:
        offset[node] = n_pieces
        node += 1
    # The pieces: a_p = W_i·(Δs_p/ΔL_i)·ĝ⊥ (ĝ⊥ at the mid-point) and the tangent turn Δt̂; each node's
    # turn; the same rows for the fast path: each node's first piece as rows (``slots``), the further
    # ones as (node, a, Δt̂) rows (``extra``); ContactModel's a_p and Δt̂_p as contiguous arrays.
    pieces = np.empty((n_pieces, 6))
    slots = np.zeros((6, n1))
    extra = np.empty((n_pieces - owners, 7))
    weight_normal = np.empty((n_pieces, 3))
    delta_tangent = np.empty((n_pieces, 3))
    turn = np.zeros(n1)
    row = 0
    j = 0
    t0x, t0y, t0z, j = _tangent(cuts[0], st_md, st_t, st_b, st_sb, j)
    for p in range(n_pieces):
        o = owner[p]
        start, end = cuts[p], cuts[p + 1]
        mx, my, mz, j = _tangent(0.5 * (start + end), st_md, st_t, st_b, st_sb, j)
        t1x, t1y, t1z, j = _tangent(end, st_md, st_t, st_b, st_sb, j)
        dx, dy, dz = t1x - t0x, t1y - t0y, t1z - t0z
        chord = math.sqrt(dx * dx + dy * dy + dz * dz)
        if chord > 0.0:
            turn[o] += 2.0 * math.asin(min(chord / 2.0, 1.0))
        total = share_sum[o]
        fraction = (end - start) / total if total > 0.0 else 1.0
        a = weight[o] * fraction
        gx, gy, gz = a * (-mz * mx), a * (-mz * my), a * (1.0 - mz * mz)
        pieces[p, 0], pieces[p, 1], pieces[p, 2] = gx, gy, gz
        pieces[p, 3], pieces[p, 4], pieces[p, 5] = dx, dy, dz
        weight_normal[p, 0], weight_normal[p, 1], weight_normal[p, 2] = gx, gy, gz
        delta_tangent[p, 0], delta_tangent[p, 1], delta_tangent[p, 2] = dx, dy, dz
        if p == offset[o]:
            slots[0, o], slots[1, o], slots[2, o] = gx, gy, gz
            slots[3, o], slots[4, o], slots[5, o] = dx, dy, dz
        else:
            extra[row, 0] = o
            extra[row, 1], extra[row, 2], extra[row, 3] = gx, gy, gz
            extra[row, 4], extra[row, 5], extra[row, 6] = dx, dy, dz
            row += 1
        t0x, t0y, t0z = t1x, t1y, t1z
    for i in range(n1):
        lo = md[0] if i == 0 else 0.5 * (md[i - 1] + md[i])
        hi = bottom if i == n1 - 1 else 0.5 * (md[i] + md[i + 1])
        share = hi - lo
        curvature[i] = turn[i] / share if share > 0.0 else 0.0
        tool_force[i] = 0.0
    # Rigid tools through the curvature they are in now (contact.tool_bending_load).
    for r in range(tools.shape[0]):
        top, low = int(tools[r, 0]), int(tools[r, 1])
        kappa = 0.0
        for i in range(top, low + 1):
            kappa = max(kappa, curvature[i])
        length, e, c = tools[r, 2], tools[r, 3], tools[r, 4]
        deflection = max(0.0, kappa * length ** 2 / 8.0 - c)
        load = 2.0 * 48.0 * e * deflection / length ** 3
        if load > 0.0:
            total = 0.0
            for i in range(top, low + 1):
                total += (0.5 if (i == top or i == low) else 1.0) * node_length[i]
            for i in range(top, low + 1):
                tool_force[i] += load * ((0.5 if (i == top or i == low) else 1.0) * node_length[i]) / total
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
    return pieces, slots, extra, owner[:n_pieces], weight_normal, delta_tangent


@numba.njit(cache=True, nogil=True, error_model="numpy")
def _install(nodes: FloatArray, index: IntArray, u_row: int, gravity: FloatArray, f_s: FloatArray, f_h: FloatArray,
             tool_force: FloatArray, offset: IntArray, n_pieces: int) -> None:
    """A refresh's node rows and piece offsets into the engine's state, and the current displacements
    as the reference of the refresh test (``R_GEO_REF``, kernel.geometry_due): one compiled pass."""
    n1 = nodes.shape[1]
    for i in range(n1):
        nodes[kernel.R_GRAVITY, i] = gravity[i]
        nodes[kernel.R_F_S, i] = f_s[i]
        nodes[kernel.R_F_H, i] = f_h[i]
        nodes[kernel.R_TOOL, i] = tool_force[i]
        nodes[kernel.R_GEO_REF, i] = nodes[u_row, i]
        index[kernel.I_PIECES + i] = offset[i]
    index[kernel.I_PIECES + n1] = n_pieces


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
    """The smallest geometry scale, m: the element length (at least ``ELEMENT_SCALE_FLOOR``), the survey-station
    spacing, the tortuosity period.

    The scenario's element length (not the shortest element: a section's remainder or a jar can
    be a few feet, and a node's geometry error scales with the share it stands for; no less than
    ``ELEMENT_SCALE_FLOOR``: module docstring "The refresh rule") and the median
    station spacing (a shape's breakpoint may cut one arc into a short and a long interval with
    the same curvature; a tortuous hole's spacing is P/8).
    """
    scales = [max(float(engine.scenario.solver.element_length), ELEMENT_SCALE_FLOOR)]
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
        self._st_sb = _station_sinc(self._st_b)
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
        pieces, slots, extra, piece_node, weight_normal, delta_tangent = _follow(
            md, self._st_md, self._st_t, self._st_b, self._st_sb, self._weight, self._half, self._buckling,
            self._node_length, self._tools, self._friction, gravity, f_s, f_h, tool, mu_d, mu_s, sin_inclination,
            curvature, offset)
        _install(nodes, index, kernel.R_U + int(index[kernel.I_RING_U]), gravity, f_s, f_h, tool, offset,
                 pieces.shape[0])
        if self._friction.shape[0]:
            mu_max = float(mu_s.max()) if mu_s.size else 0.0
            nodes[kernel.R_MU_D] = mu_d
            nodes[kernel.R_SRATIO] = mu_s / mu_max if mu_max > 0.0 else 1.0
            s[kernel.P_MU_S] = mu_max
            engine.mu_dynamic = mu_d
            engine.mu_static = mu_max
            engine.static_ratio = nodes[kernel.R_SRATIO].copy()
        engine._pieces = pieces
        engine._slots = slots
        engine._extra = extra
        engine.gravity = gravity
        old = engine.contact
        engine.contact = ContactModel(
            piece_node=piece_node, piece_offset=offset, piece_weight_normal=weight_normal,
            piece_delta_tangent=delta_tangent, node_length=old.node_length,
            bending_stiffness=old.bending_stiffness, clearance=old.clearance, sinusoidal_load=f_s,
            helical_load=f_h, tool_bending_force=tool,
        )
        self.md = md
        self.sin_inclination = sin_inclination
        self.curvature = curvature
        # N of the stored tension was the old geometry's: the next step evaluates it anew (no matrix changed).
        s[kernel.S_NCUR] = 0.0
        s[kernel.P_GEO_LIMIT] = self.limit
        s[kernel.S_GEO_DUE] = 0.0
        self.refreshes += 1
        self.seconds += time.perf_counter() - start

