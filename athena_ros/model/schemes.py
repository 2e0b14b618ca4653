"""Implicit finite-difference time schemes (model.md §2), as data.

A scheme writes the velocity and acceleration at the new step j as weighted
sums of the displacements at steps j, j−1, j−2, j−3:

    v_j = Σ_k d_k·u_{j−k}        a_j = Σ_k c_k·u_{j−k}

so that ``M·a + B·v + K·u = R`` becomes one linear solve for u_j:

    (K + c₀·M + d₀·B)·u_j = R − M·Σ_{k≥1} c_k·u_{j−k} − B·Σ_{k≥1} d_k·u_{j−k}

i.e. ``K_dyn = c₀·M + d₀·B`` and ``R_dyn`` the history terms.  Every scheme
is a function from the step history (dt_j, dt_{j−1}, dt_{j−2}) to (d, c);
:data:`SCHEMES` registers them so that tests run over all.

* ``simple``: ``v_j = (u_j − u_{j−1})/dt_j``,
  ``a_j = [(u_j − u_{j−1})/dt_j − (u_{j−1} − u_{j−2})/dt_{j−1}]/dt_j``
  (model.md §2, variable-step form as written there).
* ``forward``: the second-order backward differences
  ``v_j = (3u_j − 4u_{j−1} + u_{j−2})/(2dt)``,
  ``a_j = (2u_j − 5u_{j−1} + 4u_{j−2} − u_{j−3})/dt²`` on a uniform step; on a
  variable step the weights are the exact derivatives at t_j of the
  interpolating polynomial through the last 3 (velocity) or 4 (acceleration)
  points (divided differences, Fornberg's algorithm), which reduce to the
  uniform formulas when the steps are equal.  No fall-back is needed.

**Numerical damping** (docs/schemes.md; checked against the engine by
test_numerical_damping.py).  On an undamped mode ω at step dt (Ω = ω·dt):

* ``simple`` solves ``(1 + Ω²)z² − 2z + 1 = 0`` each step, z = 1/(1 ∓ iΩ): the
  amplitude decays at ``ln(1 + Ω²)/(2dt) ≈ ω²·dt/2`` per second, so it **removes
  energy at ω²·dt per second** (a viscous ζ ≈ ω·dt/2 on every mode; 1 − e^(−π·ω·dt)
  of the amplitude per period).  A tool on 300 ft of cable swinging at 11.6 rad/s
  loses 77% of its energy over 20 periods at 1 ms.
* ``forward`` solves ``(2 + Ω²)z³ − 5z² + 4z − 1 = 0``: ``≈ ω⁴·dt³/2`` per second
  (π·Ω³ per period; 0.02% of the same swing's energy over 20 periods).

So choose ``forward`` where the result is a decay, a ring-down or a period
(the yo-yo examples use it); ``simple`` where mesh-scale ringing should die
and the low modes are what matters.
"""

from __future__ import annotations

from collections.abc import Callable, Mapping
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from athena_ros.model.config import SchemeName

FloatArray = NDArray[np.float64]

#: How many previous steps any scheme needs (u_{j−1} … u_{j−3}).
HISTORY = 3


@dataclass(frozen=True, kw_only=True)
class Weights:
    """``velocity[k]`` = d_k and ``acceleration[k]`` = c_k, k = 0..3 (weights of u_{j−k})."""

    velocity: FloatArray
    acceleration: FloatArray


def _simple(dt: float, dt1: float, dt2: float) -> Weights:
    del dt2
    d = np.array([1.0 / dt, -1.0 / dt, 0.0, 0.0])
    c = np.array([1.0 / dt**2, -1.0 / dt**2 - 1.0 / (dt * dt1), 1.0 / (dt * dt1), 0.0])
    return Weights(velocity=d, acceleration=c)


def fornberg_weights(offsets: FloatArray, order: int) -> FloatArray:
    """Weights w with f^(order)(0) ≈ Σ w_i f(offsets_i) (Fornberg 1988), exact for polynomials of degree < len."""
    n = offsets.size
    weights = np.zeros((order + 1, n))
    weights[0, 0] = 1.0
    c1 = 1.0
    c4 = offsets[0]
    for i in range(1, n):
        mn = min(i, order)
        c2 = 1.0
        c5 = c4
        c4 = offsets[i]
        for j in range(i):
            c3 = offsets[i] - offsets[j]
            c2 *= c3
            if j == i - 1:
                for k in range(mn, 0, -1):
                    weights[k, i] = c1 * (k * weights[k - 1, i - 1] - c5 * weights[k, i - 1]) / c2
                weights[0, i] = -c1 * c5 * weights[0, i - 1] / c2
            for k in range(mn, 0, -1):
                weights[k, j] = (c4 * weights[k, j] - k * weights[k - 1, j]) / c3
            weights[0, j] = c4 * weights[0, j] / c3
        c1 = c2
    return weights[order]


def _forward(dt: float, dt1: float, dt2: float) -> Weights:
    offsets = -np.array([0.0, dt, dt + dt1, dt + dt1 + dt2])
    d = np.zeros(4)
    d[:3] = fornberg_weights(offsets[:3], 1)
    c = fornberg_weights(offsets, 2)
    return Weights(velocity=d, acceleration=c)


Scheme = Callable[[float, float, float], Weights]

#: Every time scheme by name: tests iterate over this.
SCHEMES: Mapping[SchemeName, Scheme] = {
    SchemeName.SIMPLE: _simple,
    SchemeName.FORWARD: _forward,
}


def weights(scheme: SchemeName, dt: float, dt1: float, dt2: float) -> Weights:
    """The weights of ``scheme`` for the step history (dt_j, dt_{j−1}, dt_{j−2})."""
    return SCHEMES[scheme](dt, dt1, dt2)
