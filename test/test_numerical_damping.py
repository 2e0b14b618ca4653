"""Numerical damping of the time schemes (docs/schemes.md), predicted and measured on the engine.

For an undamped mode of frequency ω stepped at a uniform dt (Ω = ω·dt), the scheme's recurrence
``Σ_k c_k·u_{j−k} + ω²·u_j = 0`` has solutions u_j = z^j with z a root of
``Σ_k c_k·dt²·z^{3−k} + Ω²·z³ = 0``; the oscillating pair decays at ``σ = −ln|z|/dt`` per second
(amplitude) and rings with period ``2π·dt/arg z``.  Closed forms (docs/schemes.md):

* simple: ``(1 + Ω²)z² − 2z + 1 = 0``, z = 1/(1 − iΩ): ``σ = ln(1 + Ω²)/(2dt) ≈ ω²dt/2``, so the
  energy (∝ amplitude²) goes at ≈ ω²·dt per second;
* forward: ``(2 + Ω²)z³ − 5z² + 4z − 1 = 0``: ``σ ≈ Ω⁴/(2dt) = ω⁴dt³/2``.

The engine case is a spring–mass: a 1000 lbf tool on 300 ft of 0.464 in cable in a vertical hole,
released by lifting the surface 1 ft in 0.2 s and holding it; no friction, no damping.  Its first
mode (ω₁ ≈ 11.6 rad/s, the generalised eigenvalue of the engine's own K and M) carries the tool's
swing; the higher modes start small and (with ``simple``) die within the first second.
"""

from __future__ import annotations

import math
import re
from pathlib import Path

import numpy as np
import pytest
from scipy.linalg import eigh
from scipy.signal import find_peaks

from athena_ros.model import si
from athena_ros.model.config import (
    Scenario,
    SchemeName,
    Section,
    SectionKind,
    SolverSpec,
    SurfaceSpec,
    WellShape,
    WellSpec,
)
from athena_ros.model.engine import Engine
from athena_ros.model.schemes import SCHEMES, weights
from athena_ros.simulate import simulate

FT, LBF = si.FOOT, si.POUND_FORCE
CABLE_LENGTH = 300 * FT
LIFT = 1 * FT
DURATION = 11.0  # ≈ 20 periods of the first mode
DOCS = Path(__file__).parents[1] / "docs" / "schemes.md"


def spring_mass(scheme: SchemeName, dt: float) -> Scenario:
    return Scenario(
        name="spring-mass",
        well=WellSpec(shape=WellShape.VERTICAL, depth=2 * CABLE_LENGTH, hole_diameter=6 * si.INCH),
        string=(
            Section(kind=SectionKind.CABLE, length=CABLE_LENGTH, od=0.464 * si.INCH,
                    weight_per_length=0.321 * LBF / FT, stretch=0.770 / (1000 * 1000 * LBF)),
            Section(kind=SectionKind.TOOL, name="tool", length=10 * FT, od=3.5 * si.INCH, weight=1000 * LBF),
        ),
        surface=SurfaceSpec(position=((0.0, 0.0), (0.2, -LIFT), (DURATION, -LIFT))),
        solver=SolverSpec(element_length=25 * FT, dt=dt, duration=DURATION, output_interval=dt, scheme=scheme),
    )


def first_mode(scenario: Scenario) -> float:
    """ω₁ of the engine's mesh with the surface held: eig(K, M) over nodes 1..n."""
    mesh = Engine(scenario).mesh
    n = mesh.n_nodes
    stiffness = np.zeros((n, n))
    for e, k in enumerate(mesh.axial_stiffness):
        stiffness[e:e + 2, e:e + 2] += k * np.array([[1.0, -1.0], [-1.0, 1.0]])
    omega2 = eigh(stiffness[1:, 1:], np.diag(mesh.node_mass[1:]), eigvals_only=True)
    return math.sqrt(float(omega2[0]))


def principal_root(scheme: SchemeName, omega: float, dt: float) -> complex:
    """The oscillating root z (Im z > 0, largest |z|) of the scheme's recurrence (module docstring)."""
    c = weights(scheme, dt, dt, dt).acceleration * dt**2
    roots = np.roots([c[0] + (omega * dt) ** 2, c[1], c[2], c[3]])
    return complex(max((z for z in roots if z.imag > 0.0), key=abs))


def predicted_decay(scheme: SchemeName, omega: float, dt: float) -> float:
    """σ = −ln|z|/dt, 1/s (amplitude)."""
    return -math.log(abs(principal_root(scheme, omega, dt))) / dt


def swing(result_time: np.ndarray, displacement: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """(times, amplitudes) of the swing's extremes about the lifted equilibrium, after t = 1 s."""
    after = result_time > 1.0
    t, x = result_time[after], displacement[after] + LIFT
    peaks, _ = find_peaks(np.abs(x), prominence=0.1 * np.max(np.abs(x)))
    return t[peaks], np.abs(x[peaks])


@pytest.mark.parametrize("omega_dt", [1e-3, 0.0116, 0.1, 0.5])
def test_closed_forms_are_the_roots_of_the_scheme_weights(omega_dt: float) -> None:
    """The docs' closed forms agree with the roots built from the registered weights: simple
    |z| = (1 + Ω²)^(−1/2), arg z = atan Ω exactly; forward −ln|z| = Ω⁴/2 to O(Ω⁶) (≈ −2Ω⁶)."""
    dt = 1e-3
    omega = omega_dt / dt
    z = principal_root(SchemeName.SIMPLE, omega, dt)
    assert abs(z) == pytest.approx((1 + omega_dt**2) ** -0.5, rel=1e-12)
    assert math.atan2(z.imag, z.real) == pytest.approx(math.atan(omega_dt), rel=1e-12)
    if omega_dt <= 0.1:
        loss = -math.log(abs(principal_root(SchemeName.FORWARD, omega, dt)))
        assert loss == pytest.approx(omega_dt**4 / 2, rel=5 * omega_dt**2 + 1e-3)  # next term ≈ −2Ω⁶


@pytest.mark.parametrize("dt", [1e-3, 2e-3])
@pytest.mark.parametrize("scheme", list(SCHEMES))
def test_spring_mass_rings_down_at_the_predicted_rate(scheme: SchemeName, dt: float) -> None:
    """The tool's swing, fitted as log(amplitude) against time over ~20 periods: ``simple`` decays at
    the predicted σ = ln(1 + Ω²)/(2dt) within 3%, at 1 ms and 2 ms (so σ doubles with dt);
    ``forward`` within 2% of simple's σ of its prediction (≈ 0: Ω⁴/(2dt) ≈ 1e-5/s).  The swing's
    period is the first mode's 2π/ω₁ within 0.1% with both."""
    scenario = spring_mass(scheme, dt)
    omega = first_mode(scenario)
    assert omega == pytest.approx(11.6, abs=0.1)
    result = simulate(scenario)
    t, amplitude = swing(result.time, result["tool.displacement"])
    assert t.size > 35  # ~20 periods of extremes, maxima and minima
    measured = -float(np.polyfit(t, np.log(amplitude), 1)[0])
    predicted = predicted_decay(scheme, omega, dt)
    simple = predicted_decay(SchemeName.SIMPLE, omega, dt)
    if scheme is SchemeName.SIMPLE:
        assert predicted == pytest.approx(omega**2 * dt / 2, rel=0.01)
        assert measured == pytest.approx(predicted, rel=0.03)
    else:
        assert predicted < 1e-3 * simple
        assert abs(measured - predicted) < 0.02 * simple
    period = 2 * float(np.mean(np.diff(t)))
    assert period == pytest.approx(2 * math.pi / omega, rel=1e-3)


def test_simple_removes_77_percent_of_an_11_6_rad_s_oscillation_over_20_periods() -> None:
    """Issue 7's figure: at 1 ms, simple keeps exp(−ln(1 + Ω²)·20T/dt) ≈ exp(−ω²·dt·20T) = 23% of the
    energy of the 11.6 rad/s swing over 20 periods T = 2π/ω (77% removed); measured from the
    swing's amplitude² within 2% of the energy kept."""
    dt = 1e-3
    scenario = spring_mass(SchemeName.SIMPLE, dt)
    omega = first_mode(scenario)
    periods = 20 * 2 * math.pi / omega
    kept = math.exp(-2 * predicted_decay(SchemeName.SIMPLE, omega, dt) * periods)
    assert 1 - kept == pytest.approx(0.77, abs=0.01)
    result = simulate(scenario)
    t, amplitude = swing(result.time, result["tool.displacement"])
    fit = np.polyfit(t, np.log(amplitude), 1)
    measured = math.exp(2 * fit[0] * periods)
    assert measured == pytest.approx(kept, rel=0.02)


def test_the_docs_table_is_the_formula() -> None:
    """Every row of docs/schemes.md's decay table (ω, dt, simple %, forward % amplitude lost per
    period 2π/ω) is 1 − exp(−σ·2π/ω) of the roots above, to the table's three figures."""
    rows = re.findall(r"^\|\s*([\d.]+)\s*\|\s*([\d.]+) ms\s*\|\s*([\d.e+-]+)%\s*\|\s*([\d.e+-]+)%\s*\|",
                      DOCS.read_text(encoding="utf-8"), flags=re.MULTILINE)
    assert len(rows) >= 9
    for omega_text, dt_text, simple_text, forward_text in rows:
        omega, dt = float(omega_text), float(dt_text) * 1e-3
        for scheme, text in ((SchemeName.SIMPLE, simple_text), (SchemeName.FORWARD, forward_text)):
            lost = 100 * (1 - math.exp(-predicted_decay(scheme, omega, dt) * 2 * math.pi / omega))
            assert float(text) == pytest.approx(lost, rel=6e-3), (omega_text, dt_text, scheme)
