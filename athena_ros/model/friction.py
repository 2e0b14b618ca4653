"""Friction factors by measured depth (scenario.md ``friction.intervals``): the per-node μ_d[i], μ_s[i].

The hole is cut by measured depth into stretches with their own Coulomb
factors (cased hole, open hole); where no interval applies, the default
``friction.dynamic``/``static``.  The intervals are fixed in the hole, not on
the string.

**Which factor a node takes.**  Node i stands for the stretch of hole
``[md_i − L_above/2, md_i + L_below/2]`` (half of each adjacent element, its
``node_length``).  Its factor is the mean of the piecewise-constant μ(md)
over that stretch, ``μ_i = Σ_k μ_k·(overlap_k / ℓ_i)``: a node wholly inside
one interval takes that interval's factor exactly (the fraction is 1.0 to the
bit), a node whose share straddles a boundary the length-weighted mean.  So
the drag of a uniform string in a straight hole, where the normal force per
length n is uniform, is ``Σ_k μ_k·n·L_k`` wherever the boundary falls
between the nodes: exact at any element length, and the friction a node adds
is that of the hole it stands for (its own md alone would move up to half an
element of hole from one factor to the other).  Static factors likewise.

The factors are taken at the node's rest md once, at set-up, like its
geometry (:func:`~athena_ros.model.well.node_geometry`): the mesh does not
travel through the hole in this model.  Without intervals every node has
exactly the scalar factors (arrays filled with them), so every expression
that multiplies by them gives the same floating-point result as the scalar.
"""

from __future__ import annotations

import math

import numpy as np
from numpy.typing import NDArray

from athena_ros.model.config import FrictionSpec
from athena_ros.model.mesh import Mesh

FloatArray = NDArray[np.float64]

#: (start md, end md, μ_d, μ_s) of one stretch of hole, m.
Piece = tuple[float, float, float, float]


def pieces(friction: FrictionSpec) -> list[Piece]:
    """The stretches of hole from −∞ to ∞ with their (μ_d, μ_s): the intervals and the default between them.

    μ_s of a stretch without a static factor is its μ_d (no stick-slip jump there).
    """
    default_static = friction.dynamic if friction.static is None else friction.static
    out: list[Piece] = []
    top = -math.inf
    for interval in friction.intervals:
        if interval.start > top:
            out.append((top, interval.start, friction.dynamic, default_static))
        static = interval.dynamic if interval.static is None else interval.static
        out.append((interval.start, interval.end, interval.dynamic, static))
        top = interval.end
    out.append((top, math.inf, friction.dynamic, default_static))
    return out


def node_factors(mesh: Mesh, friction: FrictionSpec | None) -> tuple[FloatArray, FloatArray]:
    """(μ_d, μ_s), each (n+1,): every node's dynamic and static factor (module docstring).

    No friction: zeros.  No intervals: the scalar factors in every node (μ_s = μ_d without ``static``).
    """
    n1 = mesh.n_nodes
    if friction is None:
        return np.zeros(n1), np.zeros(n1)
    if not friction.intervals:
        static = friction.dynamic if friction.static is None else friction.static
        return np.full(n1, friction.dynamic), np.full(n1, static)
    half = 0.5 * mesh.element_length
    top = mesh.node_md - np.concatenate([[0.0], half])
    bottom = mesh.node_md + np.concatenate([half, [0.0]])
    share = bottom - top
    mu_dynamic = np.zeros(n1)
    mu_static = np.zeros(n1)
    for start, end, dynamic, static in pieces(friction):
        overlap = np.minimum(bottom, end) - np.maximum(top, start)
        fraction = np.where(overlap > 0.0, overlap, 0.0) / share
        mu_dynamic += dynamic * fraction
        mu_static += static * fraction
    return mu_dynamic, mu_static


def reference_factor(friction: FrictionSpec | None, depth: float) -> float:
    """The largest μ_d that applies somewhere in the hole [0, ``depth``] (m): the factor a friction sweep
    (the broomstick) sets, scaling every other one with it (:func:`athena_ros.model.steady.solve_steady`).

    Without intervals it is ``friction.dynamic``; in a cased and open hole well usually the open hole's.
    """
    if friction is None:
        return 0.0
    if not friction.intervals:
        return friction.dynamic
    return max(d for start, end, d, _ in pieces(friction) if min(end, depth) > max(start, 0.0))
