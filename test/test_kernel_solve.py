"""The fast path's tri-diagonal solves (kernel.py): the twisted substitution and the split (SPIKE) one.

Both are checked against a dense ``numpy.linalg.solve`` of the same strictly
diagonally dominant matrix (what the engine's matrices are: K + c₀·M + d₀·B
with holds), at even and odd sizes, and after a local change of the matrix
(a stuck node's hold added to one diagonal entry), which re-factors only part of it.
"""

from __future__ import annotations

import numpy as np
import pytest

from athena_ros.model import kernel


def _system(n: int, seed: int) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:  # type: ignore[type-arg]
    """A stiff string's matrix: springs k_e ~ 1e8 N/m between nodes, a mass term ~0.5 k on the diagonal."""
    rng = np.random.default_rng(seed)
    k = 1e8 * (1.0 + rng.random(n - 1))
    lo = np.zeros(n)
    up = np.zeros(n)
    lo[1:] = -k
    up[:-1] = -k
    di = 0.5e8 * (1.0 + rng.random(n))
    di[:-1] += k
    di[1:] += k
    return lo, di, up, rng.standard_normal(n) * 1e4


def _dense(lo: np.ndarray, di: np.ndarray, up: np.ndarray) -> np.ndarray:  # type: ignore[type-arg]
    return np.diag(di) + np.diag(lo[1:], -1) + np.diag(up[:-1], 1)


def _fresh_factors(n: int) -> np.ndarray:  # type: ignore[type-arg]
    return np.full((kernel.FACTOR_ROWS, n), np.nan)


@pytest.mark.parametrize("n", [kernel.SPLIT_MIN, kernel.SPLIT_MIN + 1, 1001])
def test_split_solve_matches_a_dense_solve_and_survives_a_local_change(n: int) -> None:
    lo, di, up, rhs = _system(n, seed=n)
    f = _fresh_factors(n)
    spike = np.zeros(n)
    scratch = np.zeros(n)
    s = np.zeros(kernel.SCALARS)
    p = n // 2
    for change in (None, 3, n - 4, p - 1, p):
        if change is not None:
            di[change] += 1e14  # a hold spring K_hold at one node
        kernel.factorize_split(f, lo, di, up, p, spike, scratch, s)
        x = np.zeros(n)
        kernel.substitute_split(f, rhs * f[kernel.F_IB], x, p, spike, s[kernel.S_SPLIT_Q])
        expected = np.linalg.solve(_dense(lo, di, up), rhs)
        assert np.max(np.abs(x - expected)) <= 1e-11 * np.max(np.abs(expected)), change


@pytest.mark.parametrize("n", [1, 2, 3, 10, 101])
def test_twisted_solve_matches_a_dense_solve(n: int) -> None:
    lo, di, up, rhs = _system(n, seed=7 * n) if n > 1 else (np.zeros(1), np.array([3.0]), np.zeros(1),
                                                              np.array([6.0]))
    f = _fresh_factors(n)
    kernel.factorize(f, lo, di, up)
    x = np.zeros(n)
    kernel.substitute(f, rhs * f[kernel.F_IB], x, f, rhs, x, False)
    expected = np.linalg.solve(_dense(lo, di, up), rhs)
    assert np.max(np.abs(x - expected)) <= 1e-11 * np.max(np.abs(expected))
