"""The time schemes (model.md §2): their weights, their order of accuracy, and variable steps in the engine.

A scheme writes ``v_j = Σ d_k·u_{j−k}`` and ``a_j = Σ c_k·u_{j−k}`` (k = 0..3)
on the step history (dt_j, dt_{j−1}, dt_{j−2}).  ``simple`` is the two-point
difference of model.md; ``forward`` the second-order backward differences,
whose variable-step weights are derivatives of the interpolating polynomial.
"""

from __future__ import annotations

import math
from dataclasses import replace

import numpy as np
import pytest
from conftest import FOOT, cable, make_scenario, reference_case_1, with_solver
from numpy.typing import NDArray
from scipy.linalg import eigh
from test_reference_cases import CASE1_FORCE_STEP, CASE1_TRAVEL, crossing_time, value_at

from athena_ros.model.config import RefineWindow, SchemeName
from athena_ros.model.engine import Engine, SurfaceCommand
from athena_ros.model.schemes import SCHEMES, weights
from athena_ros.model.tridiag import stiffness_bands
from athena_ros.simulate import simulate

FloatArray = NDArray[np.float64]

#: Step histories (dt_j, dt_{j−1}, dt_{j−2}), s: uniform, refining, coarsening, irregular.
HISTORIES = [
    (1e-3, 1e-3, 1e-3),
    (1e-4, 1e-3, 1e-3),
    (1e-3, 1e-4, 1e-4),
    (0.7e-3, 2.3e-3, 0.4e-3),
    (2.0, 0.5, 1.25),
]


def history_times(dt: float, dt1: float, dt2: float) -> FloatArray:
    """t_{j−k} − t_j for k = 0..3."""
    return -np.array([0.0, dt, dt + dt1, dt + dt1 + dt2])


@pytest.mark.parametrize("history", HISTORIES)
@pytest.mark.parametrize("degree", [0, 1, 2, 3])
def test_forward_weights_are_exact_for_polynomials(history: tuple[float, float, float], degree: int) -> None:
    """``forward`` on any step history: v exact for polynomials of degree ≤ 2 (3 points), a for degree ≤ 3 (4 points).

    p(t) = Σ a_i·t^i with random coefficients; Σ d_k·p(t_{j−k}) = p'(t_j) and
    Σ c_k·p(t_{j−k}) = p''(t_j) to round-off (1e-9 relative to the weights' scale).
    """
    rng = np.random.default_rng(degree)
    coefficients = rng.normal(size=degree + 1)
    poly = np.polynomial.Polynomial(coefficients)
    times = history_times(*history)
    w = weights(SchemeName.FORWARD, *history)
    values = poly(times)
    scale_v = float(np.sum(np.abs(w.velocity * values)))
    scale_a = float(np.sum(np.abs(w.acceleration * values)))
    if degree <= 2:
        assert float(w.velocity @ values) == pytest.approx(poly.deriv(1)(0.0), abs=1e-9 * scale_v + 1e-12)
    assert float(w.acceleration @ values) == pytest.approx(poly.deriv(2)(0.0), abs=1e-9 * scale_a + 1e-12)
    assert w.velocity[3] == 0.0


def test_forward_is_not_exact_one_degree_higher() -> None:
    """The exactness test above can fail: ``forward`` a is not exact for t⁴, v not for t³ (uniform dt)."""
    dt = 1e-2
    times = history_times(dt, dt, dt)
    w = weights(SchemeName.FORWARD, dt, dt, dt)
    # d/dt t³ = 0 and d²/dt² t⁴ = 0 at t = 0; the weights give the truncation error instead.
    assert abs(float(w.velocity @ times**3)) > 1e-5
    assert abs(float(w.acceleration @ times**4)) > 1e-5


@pytest.mark.parametrize("history", HISTORIES)
def test_simple_weights_are_the_model_md_formulas(history: tuple[float, float, float]) -> None:
    """``simple`` (model.md §2): v_j = (u_j − u_{j−1})/dt_j and
    a_j = [(u_j − u_{j−1})/dt_j − (u_{j−1} − u_{j−2})/dt_{j−1}]/dt_j, i.e.
    K_dyn = M/dt_j² + B/dt_j and R_dyn = M/dt_j·[u_{j−1}/dt_j + (u_{j−1} − u_{j−2})/dt_{j−1}] + B/dt_j·u_{j−1}.
    Checked on random u history, M and B (relative 1e-12)."""
    dt, dt1, dt2 = history
    w = weights(SchemeName.SIMPLE, dt, dt1, dt2)
    rng = np.random.default_rng(7)
    u = rng.normal(size=4)  # u_j, u_{j−1}, u_{j−2}, u_{j−3}
    mass, damping = 3.7, 0.9
    assert float(w.velocity @ u) == pytest.approx((u[0] - u[1]) / dt, rel=1e-12)
    expected_a = ((u[0] - u[1]) / dt - (u[1] - u[2]) / dt1) / dt
    assert float(w.acceleration @ u) == pytest.approx(expected_a, rel=1e-12, abs=1e-12 * abs(u[0]) / dt**2)
    k_dyn = mass * w.acceleration[0] + damping * w.velocity[0]
    assert k_dyn == pytest.approx(mass / dt**2 + damping / dt, rel=1e-12)
    r_dyn = -mass * float(w.acceleration[1:] @ u[1:]) - damping * float(w.velocity[1:] @ u[1:])
    expected_r = mass / dt * (u[1] / dt + (u[1] - u[2]) / dt1) + damping / dt * u[1]
    assert r_dyn == pytest.approx(expected_r, rel=1e-12)
    assert w.velocity[2] == 0.0 and w.velocity[3] == 0.0 and w.acceleration[3] == 0.0


@pytest.mark.parametrize("dt", [1e-3, 0.37])
def test_uniform_step_weights_are_the_model_md_coefficients(dt: float) -> None:
    """Uniform dt (model.md §2): simple v = (1, −1)/dt, a = (1, −2, 1)/dt²;
    forward v = (3, −4, 1)/(2dt), a = (2, −5, 4, −1)/dt²."""
    simple = weights(SchemeName.SIMPLE, dt, dt, dt)
    np.testing.assert_allclose(simple.velocity, np.array([1.0, -1.0, 0.0, 0.0]) / dt, rtol=1e-12)
    np.testing.assert_allclose(simple.acceleration, np.array([1.0, -2.0, 1.0, 0.0]) / dt**2, rtol=1e-12)
    forward = weights(SchemeName.FORWARD, dt, dt, dt)
    np.testing.assert_allclose(forward.velocity, np.array([3.0, -4.0, 1.0, 0.0]) / (2.0 * dt), rtol=1e-12)
    np.testing.assert_allclose(forward.acceleration, np.array([2.0, -5.0, 4.0, -1.0]) / dt**2, rtol=1e-12)


@pytest.mark.parametrize("scheme", list(SCHEMES))
@pytest.mark.parametrize("history", HISTORIES)
def test_weights_annihilate_constants_and_differentiate_lines(
    scheme: SchemeName, history: tuple[float, float, float]
) -> None:
    """Every scheme, any steps: Σd_k = Σc_k = 0 (a resting string stays at rest), v of a line is its slope, a is 0."""
    w = SCHEMES[scheme](*history)
    scale = 1.0 / min(history) ** 2
    times = history_times(*history)
    assert abs(float(np.sum(w.velocity))) <= 1e-12 / min(history)
    assert abs(float(np.sum(w.acceleration))) <= 1e-12 * scale
    assert float(w.velocity @ (2.5 * times + 1.0)) == pytest.approx(2.5, rel=1e-10)
    assert abs(float(w.acceleration @ (2.5 * times + 1.0))) <= 1e-10 * scale * max(history)


# --------------------------------------------------------------------------- order of accuracy


def oscillator_error(scheme: SchemeName, steps_per_period: int, *, alternate: bool = False) -> float:
    """Max error over two periods of m·a + k·u = 0 (ω = 1, u = cos t) stepped with ``scheme``'s weights.

    Each step solves (k + m·c₀)·u_j = −m·Σ_{k≥1} c_k·u_{j−k}, exactly as the engine does;
    the history starts on the exact solution.  ``alternate``: steps h, h/2, h, h/2, …
    """
    h = 2.0 * math.pi / steps_per_period
    pattern = (h, 0.5 * h) if alternate else (h,)
    # The three steps before t = 0 continue the pattern backwards.
    past = [pattern[-(k + 1) % len(pattern)] for k in range(3)]  # dt_{0}, dt_{−1}, dt_{−2}, most recent first
    times = [0.0, -past[0], -past[0] - past[1], -past[0] - past[1] - past[2]][::-1]
    u = [math.cos(t) for t in times]
    dts = [times[i + 1] - times[i] for i in range(3)]
    error = 0.0
    t = 0.0
    j = 0
    while t < 4.0 * math.pi:
        dt = pattern[j % len(pattern)]
        w = SCHEMES[scheme](dt, dts[-1], dts[-2])
        history = np.array([u[-1], u[-2], u[-3]])
        u_new = -float(w.acceleration[1:] @ history) / (1.0 + w.acceleration[0])
        t += dt
        u.append(u_new)
        dts.append(dt)
        error = max(error, abs(u_new - math.cos(t)))
        j += 1
    return error


def fitted_order(steps: tuple[int, ...], errors: list[float]) -> float:
    """Slope p of log(error) = p·log(dt) + const."""
    return float(np.polyfit(np.log(1.0 / np.array(steps, dtype=float)), np.log(errors), 1)[0])


EXPECTED_ORDER = {SchemeName.SIMPLE: 1.0, SchemeName.FORWARD: 2.0}


@pytest.mark.parametrize("scheme", list(SCHEMES))
@pytest.mark.parametrize("alternate", [False, True], ids=["uniform", "alternating_steps"])
def test_order_of_accuracy_on_a_spring_mass(scheme: SchemeName, alternate: bool) -> None:
    """Spring–mass m·a + k·u = 0, u(0) = 1, v(0) = 0: exact u = cos ωt.

    The error over two periods falls as dt^p with p ≈ 1 for ``simple`` and
    p ≈ 2 for ``forward`` (fit of log error vs log dt over 200…1600 steps per
    period; |p − expected| ≤ 0.15), on uniform steps and on steps alternating
    h, h/2 (the variable-step weights keep the order).
    """
    steps = (200, 400, 800, 1600)
    errors = [oscillator_error(scheme, n, alternate=alternate) for n in steps]
    assert errors[-1] < errors[0]
    assert fitted_order(steps, errors) == pytest.approx(EXPECTED_ORDER[scheme], abs=0.15)


def engine_mode_error(scheme: SchemeName, steps_per_period: int) -> float:
    """Max bottom error over two periods of the engine's free first-mode vibration, relative to its amplitude.

    5000 ft of reference cable in 10 elements, surface held.  The first mode
    φ, ω of the semi-discrete system (K + hold spring at node 0)·φ = ω²·M·φ is
    exact for the FE equations: u(t) = u_rest + A·φ·cos ωt.  The engine's
    history is set on it and stepped with the surface held.
    """
    # a hole deeper than the string: the free vibration must not touch bottom (TD is a contact)
    scenario = make_scenario((cable(5000.0 * FOOT),), depth=6000.0 * FOOT, element_length=500.0 * FOOT, scheme=scheme)
    probe = Engine(scenario)
    lower, diag, upper = stiffness_bands(probe.mesh.axial_stiffness)
    stiffness = np.diag(diag) + np.diag(upper[:-1], 1) + np.diag(lower[1:], -1)
    stiffness[0, 0] += probe.hold_axial
    omega2, modes = eigh(stiffness, np.diag(probe.mesh.node_mass))
    omega = math.sqrt(float(omega2[0]))
    shape = modes[:, 0] / modes[-1, 0]
    dt = 2.0 * math.pi / omega / steps_per_period
    engine = Engine(with_solver(scenario, dt=dt))
    amplitude = 0.1
    rest = engine.state.u[0].copy()
    history = np.stack([rest + amplitude * shape * math.cos(-k * omega * dt) for k in range(3)])
    engine.state = replace(engine.state, u=history)
    error = 0.0
    for j in range(1, 2 * steps_per_period + 1):
        engine.step(dt, SurfaceCommand())
        exact = rest[-1] + amplitude * math.cos(omega * j * dt)
        error = max(error, abs(float(engine.state.u[0][-1]) - exact))
    return error / amplitude


@pytest.mark.parametrize("scheme", list(SCHEMES))
def test_engine_order_of_accuracy_on_the_first_mode(scheme: SchemeName) -> None:
    """The engine's own step on a free first-mode vibration (see :func:`engine_mode_error`):
    error ∝ dt^p with p ≈ 1 (simple) and ≈ 2 (forward), |p − expected| ≤ 0.15, 100…800 steps per period."""
    steps = (100, 200, 400, 800)
    errors = [engine_mode_error(scheme, n) for n in steps]
    assert fitted_order(steps, errors) == pytest.approx(EXPECTED_ORDER[scheme], abs=0.15)


# --------------------------------------------------------------------------- variable steps in the engine


@pytest.mark.parametrize("scheme", list(SCHEMES))
def test_refine_windows_reproduce_reference_case_1(scheme: SchemeName) -> None:
    """Variable dt (model.md §2): model.md §7 case 1 (ΔF = (w/g)·V·C) with 1 ms base steps and
    0.1 ms windows over the bottom step (0.8–1.3 s) and the surface step (1.9–2.2 s).

    The plateaus and step times of the uniform-step reference still hold within 3 %:
    surface +ΔF then +2ΔF at 2L/C, bottom +2ΔF at L/C, sampled outside the
    windows and averaged inside them; the step count is that of the windows.
    """
    scenario = reference_case_1(
        scheme=scheme,
        element_length=50.0 * FOOT,
        dt=1e-3,
        duration=2.4,
        refine=(RefineWindow(start=0.8, end=1.3, dt=1e-4), RefineWindow(start=1.9, end=2.2, dt=1e-4)),
    )
    result = simulate(scenario)
    t = result.time
    # 1.6 s at 1 ms outside the windows, 0.8 s at 0.1 ms inside.
    assert result.steps == pytest.approx(1600 + 8000, abs=2)
    surface = result["surface.tension"] - result["surface.tension"][0]
    bottom = result["bottom.tension"] - result["bottom.tension"][0]
    df = CASE1_FORCE_STEP
    for probe, t_sample, expected in (
        (surface, 0.5, df),
        (surface, 1.5, df),
        (surface, 2.3, 3.0 * df),
        (bottom, 0.5, 0.0),
        (bottom, 1.5, 2.0 * df),
        (bottom, 2.3, 2.0 * df),
    ):
        assert value_at(t, probe, t_sample * CASE1_TRAVEL) == pytest.approx(expected, abs=0.03 * max(expected, df))
    # Inside the fine windows, averaged over the mesh's ringing behind the front (~14 ms period).
    in_first = (t > 1.05 * CASE1_TRAVEL) & (t < 1.3 * CASE1_TRAVEL)
    in_second = (t > 2.05 * CASE1_TRAVEL) & (t < 2.2 * CASE1_TRAVEL)
    assert float(np.mean(bottom[in_first])) == pytest.approx(2.0 * df, rel=0.03)
    assert float(np.mean(surface[in_second])) == pytest.approx(3.0 * df, rel=0.03)
    assert crossing_time(t, bottom, df) == pytest.approx(CASE1_TRAVEL, abs=0.03 * CASE1_TRAVEL)
    assert crossing_time(t, surface, 2.0 * df) == pytest.approx(2.0 * CASE1_TRAVEL, abs=0.03 * CASE1_TRAVEL)
