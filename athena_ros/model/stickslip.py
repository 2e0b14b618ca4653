"""Breakaway of stuck runs (model.md §4 "Mesh independence"): which stuck nodes slip, and how they slide.

The argument is in :mod:`athena_ros.model.engine`'s docstring; this module is
the O(n) kernel (numba) the step calls in every iteration with stuck nodes.

* A **run** is a maximal set of consecutive stuck nodes (``candidates``)
  joined by elements that hold them together (``joined[e]`` for element e
  between nodes e and e+1).
* A run is cut, from its top, into **pieces** no longer than the transfer
  length of its contacts: a new piece starts where
  ``Σ_e L_e·sqrt(μ_s·n_e·c_e/δ)`` (summed over the run's elements from its top,
  ``rigid[e] = L_e²·c_e/δ``, n_e the mean normal force per length of the
  element's nodes) passes a whole number.
* A piece is loaded by the sums of its hold reactions ``F = Σ F_ax,i``,
  ``T = Σ T_i`` and slips when ``sqrt(F² + (T/r̄)²) > Σ μ_s,i·N_i`` with
  ``r̄ = Σ μ_s,i·N_i·r_i / Σ μ_s,i·N_i``; its nodes then slide in the direction
  ``−(F, T·r_i/r̄²)`` (normalised), the sliding of a rigid body.

**Per-node static factors** (``friction.intervals``, :mod:`athena_ros.model.friction`):
μ_s,i = ``mu_static · static_ratio[i]``, with ``mu_static`` the largest factor
and ``static_ratio`` (n+1,) each node's factor over it.  The kernel sums
``static_ratio[i]·N_i`` (the "held" normal force) where it summed N_i, and
multiplies by ``mu_static`` once, as before: with one factor everywhere the
ratio is exactly 1.0 and every sum and product is the scalar one, bit for bit.
The transfer length uses ``static_ratio·N/L`` at the element's two nodes.
"""

from __future__ import annotations

import math

import numba
import numpy as np
from numpy.typing import NDArray

FloatArray = NDArray[np.float64]
BoolArray = NDArray[np.bool_]


@numba.njit(cache=True, nogil=True)
def _slipping_pieces(
    candidates: BoolArray,
    joined: BoolArray,
    h_ax: FloatArray,
    h_rot: FloatArray,
    normal: FloatArray,
    node_length: FloatArray,
    radius: FloatArray,
    rigid: FloatArray,
    mu_static: float,
    static_ratio: FloatArray,
) -> tuple[BoolArray, FloatArray]:
    n1 = candidates.size
    label = np.full(n1, -1)
    force = np.zeros(n1)
    torque = np.zeros(n1)
    held_normal = np.zeros(n1)
    moment = np.zeros(n1)
    radius_sum = np.zeros(n1)
    count = np.zeros(n1)
    pieces = -1
    along = 0.0
    piece = 0.0
    for i in range(n1):
        if not candidates[i]:
            continue
        if i > 0 and joined[i - 1] and label[i - 1] >= 0:
            held_above = static_ratio[i - 1] * normal[i - 1]
            held = static_ratio[i] * normal[i]
            per_length_above = held_above / node_length[i - 1] if node_length[i - 1] > 0.0 else 0.0
            per_length = held / node_length[i] if node_length[i] > 0.0 else 0.0
            n_element = max(0.5 * (per_length_above + per_length), 0.0)
            along += math.sqrt(mu_static * n_element * rigid[i - 1])
            if math.floor(along) != piece:
                piece = math.floor(along)
                pieces += 1
        else:
            along = 0.0
            piece = 0.0
            pieces += 1
        label[i] = pieces
        force[pieces] += h_ax[i]
        torque[pieces] += h_rot[i]
        held = static_ratio[i] * normal[i]
        held_normal[pieces] += held
        moment[pieces] += held * radius[i]
        radius_sum[pieces] += radius[i]
        count[pieces] += 1.0
    slip = np.zeros(n1, dtype=np.bool_)
    slide = np.zeros((n1, 2))
    for i in range(n1):
        k = label[i]
        if k < 0:
            continue
        r_mean = moment[k] / held_normal[k] if held_normal[k] > 0.0 else radius_sum[k] / count[k]
        tangential = torque[k] / r_mean if r_mean > 0.0 else 0.0
        if math.hypot(force[k], tangential) <= mu_static * held_normal[k]:
            continue
        slip[i] = True
        axial = -force[k]
        tan = -tangential * radius[i] / r_mean if r_mean > 0.0 else 0.0
        norm = math.hypot(axial, tan)
        if norm > 0.0:
            slide[i, 0] = axial / norm
            slide[i, 1] = tan / norm
    return slip, slide


def slipping_pieces(
    candidates: BoolArray,
    joined: BoolArray,
    h_ax: FloatArray,
    h_rot: FloatArray,
    normal: FloatArray,
    *,
    node_length: FloatArray,
    radius: FloatArray,
    rigid: FloatArray,
    mu_static: float,
    static_ratio: FloatArray,
) -> tuple[BoolArray, FloatArray]:
    """(slip, slide): the stuck nodes whose piece slips, and their (axial, tangential) sliding direction.

    ``candidates`` (n+1,) the stuck nodes that may slip; ``joined`` (n,) the
    elements that hold their two nodes together; ``h_ax`` (N) and ``h_rot``
    (N·m) the hold reactions; ``normal`` (N) the normal forces; ``rigid`` (n,)
    ``L_e²·c_e/δ`` per element; ``mu_static`` the largest static factor and ``static_ratio`` (n+1,) each
    node's μ_s,i over it (all 1.0 with one factor; see the module docstring).
    """
    return _slipping_pieces(  # type: ignore[no-any-return]
        candidates, joined, h_ax, h_rot, normal, node_length, radius, rigid, float(mu_static), static_ratio
    )
