"""Shortcuts of the fast step's passes (kernel.py, docs/performance.md "Session 4") give what the full passes give.

* ``rhs_fast`` leaves the hold rows out at inner nodes while ``S_HC_INNER`` is 0: the
  right-hand sides must be bit-for-bit those of the full loops, and a stuck inner node must
  switch the full loops back on (``prepare_matrices`` counts it).
* ``forces_fast`` without friction has no node loop: its finiteness check, in the element
  loops, must still see a NaN or an infinity at any node, the last and the first included
  (main's ``Σ(u − u)`` was cancelled to 0 by LLVM's re-association, so a diverged fast step
  went unreported); a NaN in the state makes ``Engine.step`` raise ConvergenceError.
* ``geometry_due`` counts the nodes beyond the refresh distance instead of taking the max (docs/performance.md
  "Session 5"): due exactly when ``max|u − u_ref| > limit``, never for a NaN or infinite limit.
* ``directions_fast`` runs its loop on rows passed in (``_directions_rows``): every row it writes is the
  formula's, at stuck, still, slow and sliding nodes.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from athena_ros.bench import CASES
from athena_ros.errors import ConvergenceError
from athena_ros.model import kernel
from athena_ros.model.engine import Engine


def _engine(case: str, elements: int, steps: int = 5) -> Engine:
    scenario, command = CASES[case](elements)
    engine = Engine(scenario, fast_arithmetic=True)
    for _ in range(steps):
        engine.step(scenario.solver.dt, command)
    return engine


def _rhs(engine: Engine, inner: float) -> tuple[np.ndarray, np.ndarray]:  # type: ignore[type-arg]
    s = engine._scalars
    saved = s[kernel.S_HC_INNER]
    s[kernel.S_HC_INNER] = inner
    kernel.rhs_fast(engine._nodes, engine._index, s, True)
    s[kernel.S_HC_INNER] = saved
    return engine._nodes[kernel.R_RHS].copy(), engine._nodes[kernel.R_RHS_R].copy()


@pytest.mark.parametrize(("case", "elements"), [("rotating", 40), ("rotating", 301), ("pickup", 100)])
def test_rhs_without_inner_holds_is_the_full_rhs_bit_for_bit(case: str, elements: int) -> None:
    engine = _engine(case, elements)
    assert engine._scalars[kernel.S_HC_INNER] == 0.0  # nothing stuck: only the end rows hold
    lean_a, lean_t = _rhs(engine, 0.0)
    full_a, full_t = _rhs(engine, 1.0)
    assert np.array_equal(lean_a, full_a)
    assert np.array_equal(lean_t, full_t)
    assert np.all(np.isfinite(lean_a)) and np.any(lean_a != 0.0)


def test_a_stuck_inner_node_turns_the_hold_rows_back_on() -> None:
    engine = _engine("rotating", 40)
    nodes, s = engine._nodes, engine._scalars
    node = 17
    nodes[kernel.R_STUCK, node] = 1.0
    nodes[kernel.R_STICK_U, node] = nodes[kernel.R_U + engine._index[kernel.I_RING_U], node] + 1e-3
    s[kernel.S_DIRTY] = 1.0
    w = engine._weights(1e-3, float(s[kernel.S_DT1]), float(s[kernel.S_DT2]))
    kernel.prepare_matrices(nodes, s, w, 0.0)
    assert s[kernel.S_HC_INNER] == 1.0
    assert nodes[kernel.R_HC_A, node] != 0.0
    # with the row read, the stuck node's hold K_hold·u_stick is in its right-hand side
    with_holds, _ = _rhs(engine, s[kernel.S_HC_INNER])
    without, _ = _rhs(engine, 0.0)
    assert with_holds[node] != without[node]
    assert np.array_equal(np.delete(with_holds, node), np.delete(without, node))


@pytest.mark.parametrize("where", [0, 1, 50, 99, 100])
@pytest.mark.parametrize("bad", [math.nan, math.inf])
def test_finiteness_check_without_friction_sees_every_node(where: int, bad: float) -> None:
    engine = _engine("pickup", 100)
    nodes, s = engine._nodes, engine._scalars
    u = nodes[kernel.R_U + engine._index[kernel.I_RING_U]].copy()
    theta = nodes[kernel.R_T + engine._index[kernel.I_RING_T]].copy()
    check, moved, _, _ = kernel.forces_fast(nodes, s, u, theta, u, theta, u, theta, 1e-9, -1.0, False)
    assert check == 0.0 and moved == 0.0
    u[where] = bad
    check, _, _, _ = kernel.forces_fast(nodes, s, u, theta, u, theta, u, theta, 1e-9, -1.0, False)
    assert not math.isfinite(check)
    # and θ where the string rotates
    u[where] = 0.0
    theta[where] = bad
    check, _, _, _ = kernel.forces_fast(nodes, s, u, theta, u, theta, u, theta, 1e-9, -1.0, True)
    assert not math.isfinite(check)


@pytest.mark.parametrize("case", ["pickup", "rotating"])
def test_a_non_finite_state_raises_convergence_error(case: str) -> None:
    scenario, command = CASES[case](60)
    engine = _engine(case, 60)
    engine._nodes[kernel.R_U + engine._index[kernel.I_RING_U], 30] = math.nan
    with pytest.raises(ConvergenceError, match="diverged"):
        engine.step(scenario.solver.dt, command)


@pytest.mark.parametrize("node", [0, 17, 40])
def test_geometry_due_is_the_max_test(node: int) -> None:
    engine = _engine("rotating", 40)
    nodes, s = engine._nodes, engine._scalars
    u = nodes[kernel.R_U + engine._index[kernel.I_RING_U]].copy()
    nodes[kernel.R_GEO_REF] = u - 1e-3
    u[node] += 0.25  # the node that moved furthest: |Δ| = 0.251
    moved = float(np.max(np.abs(u - nodes[kernel.R_GEO_REF])))
    for limit, due in [(moved, 0.0), (np.nextafter(moved, 0.0), 1.0), (0.0, 1.0), (2e-3, 1.0), (1.0, 0.0),
                       (math.inf, 0.0), (math.nan, 0.0)]:
        s[kernel.P_GEO_LIMIT] = limit
        s[kernel.S_GEO_DUE] = -1.0
        kernel.geometry_due(nodes, s, u)
        assert s[kernel.S_GEO_DUE] == due, limit


def test_directions_pass_writes_the_formulas_rows() -> None:
    engine = _engine("rotating", 40)
    nodes, s = engine._nodes, engine._scalars
    u1 = nodes[kernel.R_U + engine._index[kernel.I_RING_U]].copy()
    th1 = nodes[kernel.R_T + engine._index[kernel.I_RING_T]].copy()
    rng = np.random.default_rng(5)
    u = u1 + rng.normal(0.0, 1e-3, u1.size)
    theta = th1 + rng.normal(0.0, 1e-2, u1.size)
    dt = 1e-3
    stuck = np.zeros(u1.size)
    stuck[[5, 22]] = 1.0  # stuck: directions kept, no friction rows
    u[9], theta[9] = u1[9], th1[9]  # still: the direction is kept
    limit = s[kernel.P_VSTICK] * dt
    u[30], theta[30] = u1[30] + 0.25 * limit, th1[30]  # slower than the sticking velocity
    nodes[kernel.R_STUCK] = stuck
    before_ax, before_tan = nodes[kernel.R_DIR_AX].copy(), nodes[kernel.R_DIR_TAN].copy()
    ra = nodes[kernel.R_RA]
    da, dtn = u - u1, (theta - th1) * ra
    size = np.sqrt(da * da + dtn * dtn)
    new = (stuck == 0.0) & (size > 0.0)
    expected_ax = np.where(new, da / np.where(new, size, 1.0), before_ax)
    expected_tan = np.where(new, dtn / np.where(new, size, 1.0), before_tan)
    normal = nodes[kernel.R_NORMAL]
    slow = (stuck == 0.0) & (size < limit) & (normal > s[kernel.P_CONTACT_FLOOR]) & (np.arange(u.size) > 0)
    sticking, held = kernel.directions_fast(nodes, s, u, theta, u1, th1, dt)
    assert (sticking, held) == (float(np.count_nonzero(slow)), 2.0)
    assert np.count_nonzero(slow) >= 1 and slow[30]
    np.testing.assert_allclose(nodes[kernel.R_NSCR], size, rtol=1e-15, atol=0.0)
    np.testing.assert_allclose(nodes[kernel.R_DIR_AX], expected_ax, rtol=1e-14, atol=1e-300)
    np.testing.assert_allclose(nodes[kernel.R_DIR_TAN], expected_tan, rtol=1e-14, atol=1e-300)
    assert nodes[kernel.R_DIR_AX, 9] == before_ax[9] and nodes[kernel.R_DIR_AX, 5] == before_ax[5]
    np.testing.assert_allclose(nodes[kernel.R_FC_A], (1.0 - stuck) * expected_ax, rtol=1e-14, atol=1e-300)
    np.testing.assert_allclose(nodes[kernel.R_FC_T], (1.0 - stuck) * ra * expected_tan, rtol=1e-14, atol=1e-300)
    assert nodes[kernel.R_FC_A, 22] == 0.0 and nodes[kernel.R_FC_T, 22] == 0.0
