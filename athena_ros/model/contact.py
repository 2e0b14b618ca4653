"""Wall contact force (WCF) at every node (model.md §3).

The normal force on node i is the soft-string contact of its share of hole
(the pieces p of :class:`~athena_ros.model.well.NodeGeometry`), plus the scalar
contact of buckling and of a rigid tool forced through curvature:

    N_i = Σ_p |W_i·(Δs_p/ΔL_i)·ĝ⊥_p + T_i·Δt̂_p| + ΔL_i·n_b(F_i) + N_tool,i

* the sum is the quadrature of the continuous soft-string contact
  ``∫ |T·κ⃗(s) + w·ĝ⊥(s)| ds`` over the node's share (κ⃗ = dt̂/ds), with the
  tension held at the node's value T_i (the dynamic model's node tension);
* ``ĝ⊥ = ẑ − (ẑ·t̂)t̂``: the share of a unit downward weight normal to the hole,
  at each piece's mid-depth; the node's buoyed weight W_i is spread over its
  share ΔL_i in proportion to the piece lengths Δs_p;
* ``Δt̂_p``: the change of the unit tangent across piece p (|Δt̂_p| = 2 sin(β_p/2)
  ≈ κ·Δs_p), so tension pulls the string into the inside of each bend (capstan);
* buckling, with F = max(0, −T) the effective compression, r_c the radial
  clearance, w the buoyed weight per length, I the inclination:
  sinusoidal onset ``F_s = max(2·sqrt(EI·w·sin I/r_c), 2.55·(EI·w²)^(1/3))``
  (Dawson–Paslay; the vertical form governs near vertical), helical
  ``F_h = max(2√2·sqrt(EI·w·sin I/r_c), 5.55·(EI·w²)^(1/3))``; extra contact per
  length ``n_b = r_c·F²/(4·EI)`` when helical and half of it when sinusoidal
  (a documented choice, model.md §3);
* tool bending: a rigid tool section of length L_t, bending stiffness EI and
  radial clearance c in curvature κ (the largest mean curvature magnitude over
  its nodes) must deflect ``δ = max(0, κ·L_t²/8 − c)``; as a three-point bend the
  centre load is ``P = 48·EI·δ/L_t³`` and the extra normal force ``2P`` is spread
  over the tool's nodes in proportion to their length.

**Smooth curvature and tortuosity together.**  The contact per length of a
soft string is the magnitude of a vector sum at each point, ``|T·κ⃗ + w·ĝ⊥|``,
and the curvature κ⃗ of a tortuous hole is the sum of the survey's smooth
curvature (its bend direction coherent over a node's share) and the tortuosity's
(a helix: its bend direction turns a full circle every period, inside one
element).  Three ways to put them into one node were weighed:

1. *The net turn of the share*, ``|W·ĝ⊥ + T·Δt̂_i|`` (the earlier law): right for
   the coherent part, but the turning bend cancels in Δt̂_i, so the tortuous
   capstan is lost as elements reach the period: an 8,000 ft pipe pulled out of
   a vertical hole with a 0.5°/100 ft helix (μ 0.25) kept 94% of the continuous
   drag at 12.5 ft elements, 84% at 25 ft, 54% at 50 ft and 0.5% at 100 ft.
2. *Coherent plus tortuous magnitudes*, ``|W·ĝ⊥ + T·Δt̂_coherent| + |T|·∫|κ_tort| ds``:
   the triangle inequality makes it an upper bound, exact only when one part
   dwarfs the other.  A load a (weight, smooth bend) against a tortuous bend b
   turning uniformly through whole periods has the exact mean
   ``(2/π)(|a|+|b|)·E(4|a||b|/(|a|+|b|)²)`` (E the complete elliptic integral,
   parameter m); at |a| = |b| that is ``4|a|/π`` where the split gives 2|a|, 57%
   too much.  It also needs the untortuous path, which a measured survey does
   not have.
3. *The pointwise vector sum, integrated* (chosen): cut each share at the survey
   stations, where the minimum-curvature path changes arc, and add the magnitudes
   of the pieces' vector sums.  On one arc κ⃗ has a fixed magnitude and (to O(β_p))
   direction, so each term is the continuous integrand times Δs_p, and the sum is
   the quadrature of ``∫|T·κ⃗ + w·ĝ⊥| ds`` with T = T_i.  Where a share lies on one
   arc it is the earlier law exactly; coherent arcs add as their net turn would
   (and where the contact changes side inside a share, e.g. at a build's end,
   both sides count, as in the continuum); a helix resampled at P/8 stations
   keeps all of its curvature at any element length, and a share of whole
   periods reproduces the elliptic mean above.  What remains is the
   node-tension error of the soft-string recursion, first order in the element
   length: the same case is 0.31%, 0.62%, 1.2% and 2.5% above the continuous
   drag at 12.5, 25, 50 and 100 ft, so results converge to the continuous
   solution as elements shrink and do not fall towards the untortuous one as
   they grow (test_tortuosity.py holds the steady and dynamic drag to a
   solve_ivp solution of the continuous equations).  In a smooth hole the earlier law
   was a little closer at coarse meshes (its netting across a change of
   contact side offsets the node-tension bias: 0.14% below against 0.77% above
   at 100 ft in the 30° slant of the test), by luck rather than by
   construction; both converge at first order to the same limit.

**Cost.**  Everything but the tension is fixed at set-up: per piece the weight
vector ``a_p`` and the turn ``Δt̂_p``.  A normal-force evaluation is one compiled
pass over the P pieces (P ≈ nodes + survey stations along the string), with
no sub-sampling during the run; the steady recursion calls the same per-node
kernel (:func:`node_normal_force`), so the two models share one law.

The geometry is the hole at the nodes' rest measured depths: the string's
motion during a run (tens of metres against kilometres of hole) does not move
a node into a different part of the survey.  Cables have no bending stiffness,
so they neither buckle nor add tool-bending contact (a cable in compression
is slack; see the cable-compression alarm of the live twin).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import NamedTuple

import numba
import numpy as np
from numpy.typing import NDArray

from athena_ros.model.config import SectionKind
from athena_ros.model.mesh import Mesh
from athena_ros.model.well import NodeGeometry

FloatArray = NDArray[np.float64]
IntArray = NDArray[np.int64]

_RIGID_TOOLS = (SectionKind.TOOL, SectionKind.JAR, SectionKind.ACCELERATOR, SectionKind.FISH)


class BucklingState:
    """Buckling state codes per node (ints in arrays and outputs)."""

    NONE = 0
    SINUSOIDAL = 1
    HELICAL = 2


class ContactArrays(NamedTuple):
    """The per-node and per-piece arrays the compiled normal-force kernels read (contiguous)."""

    piece_offset: IntArray  # (n+1,)
    piece_weight_normal: FloatArray  # (P, 3)
    piece_delta_tangent: FloatArray  # (P, 3)
    node_length: FloatArray  # (n+1,)
    bending_stiffness: FloatArray
    clearance: FloatArray
    sinusoidal_load: FloatArray
    helical_load: FloatArray
    tool_bending_force: FloatArray


@numba.njit(cache=True, nogil=True)
def node_normal_force(i: int, tension: float, c: ContactArrays) -> tuple[float, float]:
    """(N_i, dN_i/dT) of node i at node tension T: the law of the module docstring.

    ``N = Σ_p |a_p + T·Δt̂_p| + ΔL·share·r_c·F²/EI + N_tool`` over the node's pieces p, with
    F = max(0, −T) and share 0.125 (F > F_s) or 0.25 (F > F_h); the slope is taken on the
    current buckling branch.  Each ``|a_p + T·Δt̂_p|`` is convex in T, so N is on each branch
    (the steady recursion's Newton iteration relies on it).
    """
    a, d, offset = c.piece_weight_normal, c.piece_delta_tangent, c.piece_offset
    last = offset[i + 1] if i + 1 < offset.size else a.shape[0]
    normal = 0.0
    slope = 0.0
    for p in range(offset[i], last):
        vx = a[p, 0] + tension * d[p, 0]
        vy = a[p, 1] + tension * d[p, 1]
        vz = a[p, 2] + tension * d[p, 2]
        magnitude = math.sqrt(vx * vx + vy * vy + vz * vz)
        normal += magnitude
        if magnitude > 0.0:
            slope += (vx * d[p, 0] + vy * d[p, 1] + vz * d[p, 2]) / magnitude
    compression = max(-tension, 0.0)
    if compression > c.sinusoidal_load[i]:
        share = 0.25 if compression > c.helical_load[i] else 0.125
        per_length = share * c.clearance[i] / c.bending_stiffness[i]
        normal += per_length * compression * compression * c.node_length[i]
        slope -= 2.0 * per_length * compression * c.node_length[i]
    return normal + c.tool_bending_force[i], slope


@numba.njit(cache=True, nogil=True)
def _normal_forces(tension: FloatArray, c: ContactArrays) -> FloatArray:
    out = np.empty(tension.size)
    for i in range(tension.size):
        out[i], _ = node_normal_force(i, tension[i], c)
    return out


@dataclass(frozen=True, kw_only=True, eq=False)
class ContactModel:
    """Everything the normal force needs that does not change during a run, per node and per piece."""

    piece_node: IntArray  # (P,) node owning each piece of hole
    piece_offset: IntArray  # (n+1,) first piece of each node
    piece_weight_normal: FloatArray  # (P, 3) a_p = W_i·(Δs_p/ΔL_i)·ĝ⊥_p, N
    piece_delta_tangent: FloatArray  # (P, 3) Δt̂_p
    node_length: FloatArray  # (n+1,) ΔL_i, m
    bending_stiffness: FloatArray  # (n+1,) EI, N·m² (0 for cable)
    clearance: FloatArray  # (n+1,) r_c, m (≥ a small floor)
    sinusoidal_load: FloatArray  # (n+1,) F_s, N (inf where EI = 0)
    helical_load: FloatArray  # (n+1,) F_h, N
    tool_bending_force: FloatArray  # (n+1,) N_tool, N
    arrays: ContactArrays = field(init=False, repr=False)

    def __post_init__(self) -> None:
        def floats(values: FloatArray) -> FloatArray:
            return np.ascontiguousarray(values, dtype=np.float64)

        arrays = ContactArrays(
            piece_offset=np.ascontiguousarray(self.piece_offset, dtype=np.int64),
            piece_weight_normal=floats(self.piece_weight_normal),
            piece_delta_tangent=floats(self.piece_delta_tangent),
            node_length=floats(self.node_length),
            bending_stiffness=floats(self.bending_stiffness),
            clearance=floats(self.clearance),
            sinusoidal_load=floats(self.sinusoidal_load),
            helical_load=floats(self.helical_load),
            tool_bending_force=floats(self.tool_bending_force),
        )
        object.__setattr__(self, "arrays", arrays)

    def normal_force(self, tension: FloatArray) -> FloatArray:
        """N_i for node tensions ``tension`` (N, + = tension), see the module docstring."""
        return np.asarray(_normal_forces(np.ascontiguousarray(tension, dtype=np.float64), self.arrays))

    def buckling_state(self, tension: FloatArray) -> IntArray:
        """0 none, 1 sinusoidal, 2 helical at each node."""
        compression = np.maximum(-tension, 0.0)
        state = np.where(compression > self.sinusoidal_load, BucklingState.SINUSOIDAL, BucklingState.NONE)
        return np.where(compression > self.helical_load, BucklingState.HELICAL, state).astype(np.int64)


def critical_buckling_loads(
    bending_stiffness: FloatArray, weight_per_length: FloatArray, inclination: FloatArray, clearance: FloatArray
) -> tuple[FloatArray, FloatArray]:
    """(F_s, F_h): sinusoidal (Dawson–Paslay) and helical critical loads, N; inf where EI or w ≤ 0."""
    ei = np.maximum(bending_stiffness, 0.0)
    w = np.maximum(weight_per_length, 0.0)
    inclined = np.sqrt(ei * w * np.abs(np.sin(inclination)) / clearance)
    vertical = np.cbrt(ei * w**2)
    sinusoidal = np.maximum(2.0 * inclined, 2.55 * vertical)
    helical = np.maximum(2.0 * math.sqrt(2.0) * inclined, 5.55 * vertical)
    none = (ei <= 0.0) | (w <= 0.0)
    return np.where(none, np.inf, sinusoidal), np.where(none, np.inf, helical)


def tool_bending_load(*, curvature: float, length: float, bending_stiffness: float, clearance: float) -> float:
    """Extra normal force 2P of a rigid tool forced through curvature κ (three-point bend), N."""
    deflection = max(0.0, curvature * length**2 / 8.0 - clearance)
    return 2.0 * 48.0 * bending_stiffness * deflection / length**3


def build_contact_model(mesh: Mesh, geometry: NodeGeometry, *, hole_diameter: float) -> ContactModel:
    """Precompute the per-node contact terms of ``mesh`` in a hole of ``hole_diameter`` (m)."""
    n_nodes = mesh.n_nodes
    length = mesh.node_length
    ei_el = mesh.element_property("bending_stiffness")
    ei = np.zeros(n_nodes)
    ei[:-1] = ei_el
    ei[1:] = np.maximum(ei[1:], ei_el)
    floor = 1e-4 * hole_diameter
    clearance = np.maximum(hole_diameter / 2.0 - mesh.node_radius, floor)
    weight_per_length = mesh.node_buoyed_weight / np.maximum(length, 1e-12)
    f_s, f_h = critical_buckling_loads(ei, weight_per_length, geometry.inclination, clearance)

    tool_force = np.zeros(n_nodes)
    for index, section in enumerate(mesh.sections):
        if section.kind not in _RIGID_TOOLS:
            continue
        props = mesh.properties[index]
        top = int(mesh.section_top_node[index])
        bottom = top + int(np.count_nonzero(mesh.element_section == index))
        nodes = slice(top, bottom + 1)
        load = tool_bending_load(
            curvature=float(np.max(geometry.curvature[nodes])),
            length=section.length,
            bending_stiffness=props.bending_stiffness,
            clearance=max(hole_diameter / 2.0 - section.od / 2.0, 0.0),
        )
        if load > 0.0:
            share = np.zeros(n_nodes)
            share[nodes] = 1.0
            share[top] = 0.5
            share[bottom] = 0.5
            share *= length
            tool_force += load * share / share.sum()

    piece_share = np.bincount(geometry.piece_node, weights=geometry.piece_length, minlength=n_nodes)
    piece_share = piece_share[geometry.piece_node]
    fraction = np.divide(geometry.piece_length, piece_share, out=np.ones_like(piece_share), where=piece_share > 0.0)
    piece_weight = mesh.node_buoyed_weight[geometry.piece_node] * fraction
    return ContactModel(
        piece_node=np.ascontiguousarray(geometry.piece_node, dtype=np.int64),
        piece_offset=np.ascontiguousarray(geometry.piece_offset, dtype=np.int64),
        piece_weight_normal=np.ascontiguousarray(piece_weight[:, None] * geometry.piece_gravity_normal),
        piece_delta_tangent=np.ascontiguousarray(geometry.piece_delta_tangent),
        node_length=length,
        bending_stiffness=ei,
        clearance=clearance,
        sinusoidal_load=f_s,
        helical_load=f_h,
        tool_bending_force=tool_force,
    )
