"""Jar impact on a stuck fish: event times are dt-robust, the impact peak needs a resolved impact mode.

Case: ``config/scenarios/wireline_jarring.yaml`` (the toolstring of config/bags/jarring_stuck_fish.yaml on
2,000 ft of 0.464 in cable, vertical, no fluid): picked up at 60 ft/min, the jar
(6 ft, 2.125 × 0.5 in steel, 12 in stroke) fires at its 1,200 lbf up-release,
the hammer (everything above the jar element) travels the stroke freely and
hits.  docs/physics-notes.md, "Jar impact needs a resolved impact mode".

Analytic estimate (c), two steps, each an exact solution of a reduced model:

1. Free travel: the hammer M (the lumped tool-top and jar-top nodes, half the
   tool each plus half a cable element and half the jar) hangs on a cable that
   is semi-infinite for the 0.24 s of travel (its wave round trip is 0.35 s):
   ``M·v' = F_r + K_c·V·t − Z·v`` with F_r the release force (the jar force
   when it lets go), ``K_c·V`` the tension rise the pickup keeps delivering
   (K_c = EA/L of the cable) and ``Z = sqrt(EA·m')`` the cable's impedance.
   Travel time and arrival velocity v at x = stroke.
2. The blow: the three lumped nodes (tool top m1, jar top m2, jar bottom m3;
   the fish's bottom node held) on the tool, jar and fish elements' EA/L, the
   cable a constant force at m1; m1 and m2 arrive at v with the jar unloaded.
   Modal solution; peak jar force of the first half-cycle (modes ≈ 390, 900,
   3,300 rad/s; the peak at ≈ 2.4 ms after contact).

Neglected: the cable's dashpot during the 2.4 ms blow (≤ Z·v ≈ 3.8 kN, 1% of
the peak) and the tool element's ring excited at firing (the two hammer nodes
differ by up to ~0.04 m/s at contact: ≤ 2%).  So the peak is asserted within
4%, the free-travel time and velocity within 1% and 2%.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, replace
from functools import cache

import numpy as np
import pytest
from conftest import FOOT, SCENARIO_DIR
from scipy.integrate import solve_ivp

from athena_ros.model import si
from athena_ros.model.config import RefineWindow, Scenario, SchemeName, SectionKind
from athena_ros.scenario import load_scenario
from athena_ros.simulate import simulate

EXAMPLE = SCENARIO_DIR / "wireline_jarring.yaml"
#: Simulated time: the impact is at ≈ 2.375 s, its peak ≈ 2.4 ms later.
DURATION = 2.40
COARSE_DT = 1e-3
FINE_DTS = (2.5e-4, 1.25e-4, 6.25e-5, 3.125e-5)


@dataclass(frozen=True)
class Blow:
    fire: float
    impact: float
    peak: float
    hammer_velocity: float  # upward speed of the tool-top node in the step before the impact (m/s)


@cache
def example() -> Scenario:
    return load_scenario(EXAMPLE)


@cache
def blow(scheme: SchemeName, dt: float, fine_dt: float | None = None) -> Blow:
    """Run the example to DURATION at ``dt``; with ``fine_dt`` a refine window from 10 ms before to 25 ms
    after the impact of the ``dt`` run; every step sampled."""
    base = example()
    refine: tuple[RefineWindow, ...] = ()
    if fine_dt is not None:
        t_hit = round(blow(scheme, dt).impact, 3)
        refine = (RefineWindow(start=t_hit - 0.010, end=min(t_hit + 0.025, DURATION), dt=fine_dt),)
    solver = replace(base.solver, scheme=scheme, dt=dt, duration=DURATION, refine=refine, output_interval=fine_dt or dt)
    result = simulate(replace(base, solver=solver))
    events = [(e.time, e.kind) for e in result.events if e.kind.startswith("jar_")]
    assert [kind for _, kind in events[:2]] == ["jar_firing", "jar_open"], events
    fire, impact = events[0][0], events[1][0]
    i_hit = int(np.searchsorted(result.time, impact - 1e-9))
    return Blow(
        fire=fire,
        impact=impact,
        peak=float(np.max(result["jar.force"])),
        hammer_velocity=-float(result["toolstring.velocity"][i_hit - 1]),
    )


@pytest.mark.parametrize("scheme", [SchemeName.SIMPLE, SchemeName.FORWARD])
def test_fire_and_impact_times_do_not_depend_on_dt_or_scheme(scheme: SchemeName) -> None:
    """(a) Firing and impact times within 2 ms between 1 ms and 0.25 ms and between the schemes:
    they are set by the slow pickup and the 0.24 s free travel, which 1 ms resolves."""
    coarse, fine = blow(scheme, COARSE_DT), blow(scheme, 2.5e-4)
    other = blow(SchemeName.FORWARD if scheme is SchemeName.SIMPLE else SchemeName.SIMPLE, COARSE_DT)
    for a, b in ((coarse, fine), (coarse, other)):
        assert a.fire == pytest.approx(b.fire, abs=2e-3)
        assert a.impact == pytest.approx(b.impact, abs=2e-3)
    assert 2.0 < coarse.fire < coarse.impact < DURATION - 0.01


def test_impact_peak_converges_with_a_refine_window() -> None:
    """(b) ``forward``, 1 ms outside a 35 ms window around the impact, the window's dt halved four
    times: the peak's change shrinks at each halving, the finest two agree within 2%, and the
    live twin's 1 ms is far below it (the impact mode is not resolved there)."""
    peaks = [blow(SchemeName.FORWARD, COARSE_DT, fine).peak for fine in FINE_DTS]
    changes = np.abs(np.diff(peaks))
    assert np.all(np.diff(changes) < 0.0), peaks
    assert peaks[-1] == pytest.approx(peaks[-2], rel=0.02), peaks
    assert blow(SchemeName.FORWARD, COARSE_DT).peak < 0.75 * peaks[-1]
    assert blow(SchemeName.SIMPLE, COARSE_DT).peak < 0.6 * peaks[-1]


def _hammer_and_anvil(scenario: Scenario) -> tuple[np.ndarray, np.ndarray, float, float, float, float]:
    """(masses m1..m3 in kg, K 3×3 in N/m, cable EA, cable m' kg/m, cable length, stroke) from the sections."""
    cable, tool, jar, fish = scenario.string
    assert [s.kind for s in scenario.string] == [SectionKind.CABLE, SectionKind.TOOL, SectionKind.JAR, SectionKind.FISH]
    g = si.STANDARD_GRAVITY
    assert cable.stretch is not None and cable.weight_per_length is not None
    assert tool.weight is not None and fish.weight is not None and jar.stroke is not None
    cable_ea = 1.0 / cable.stretch
    cable_mass = cable.weight_per_length / g
    element = scenario.solver.element_length
    area = math.pi / 4.0 * (jar.od**2 - jar.id**2)  # all three tubes are 2.125 × 0.5 in
    ea = jar.material.youngs_modulus * area
    jar_mass = jar.material.density * area * jar.length
    masses = np.array(
        [
            tool.weight / g / 2.0 + cable_mass * element / 2.0,
            tool.weight / g / 2.0 + jar_mass / 2.0,
            jar_mass / 2.0 + fish.weight / g / 2.0,
        ]
    )
    k_t, k_j, k_f = ea / tool.length, ea / jar.length, ea / fish.length
    stiffness = np.array([[k_t, -k_t, 0.0], [-k_t, k_t + k_j, -k_j], [0.0, -k_j, k_j + k_f]])
    return masses, stiffness, cable_ea, cable_mass, cable.length, jar.stroke


def analytic_blow(scenario: Scenario) -> tuple[float, float, float]:
    """(free-travel time s, arrival velocity m/s, peak jar force N) of the module docstring's model."""
    masses, stiffness, cable_ea, cable_mass, cable_length, stroke = _hammer_and_anvil(scenario)
    jar = scenario.string[2]
    assert jar.up_release is not None
    g = si.STANDARD_GRAVITY
    hammer = masses[0] + masses[1]
    impedance = math.sqrt(cable_ea * cable_mass)
    rise = cable_ea / cable_length * 60.0 * FOOT / si.MINUTE  # K_c·V, N/s

    def free(t: float, y: np.ndarray) -> list[float]:
        return [y[1], (jar.up_release + rise * t - impedance * y[1]) / hammer]

    def at_stop(t: float, y: np.ndarray) -> float:
        return float(y[0] - stroke)

    at_stop.terminal = True  # type: ignore[attr-defined]
    travel = solve_ivp(free, (0.0, 2.0), [0.0, 0.0], events=at_stop, rtol=1e-10, atol=1e-12)
    t_travel = float(travel.t_events[0][0])
    v = float(travel.y_events[0][0][1])
    a = free(t_travel, np.array([stroke, v]))[1]

    # The blow, displacements up from the contact position; the cable pulls m1 with M·(g + a).
    m1, m2, m3 = masses
    k_t, k_j = stiffness[0, 0], -stiffness[1, 2]
    k_f = stiffness[2, 2] - k_j
    load = np.array([hammer * (g + a) - m1 * g, -m2 * g, -m3 * g])
    y3 = -m3 * g / k_f  # m3 rests on the fish element, the jar unloaded, the tool element accelerating m2
    start = np.array([y3 + m2 * (g + a) / k_t, y3, y3])
    velocity = np.array([v, v, 0.0])
    equilibrium = np.linalg.solve(stiffness, load)
    root_m = np.sqrt(masses)
    omega2, shapes = np.linalg.eigh(stiffness / np.outer(root_m, root_m))
    omega = np.sqrt(omega2)
    q0 = shapes.T @ (root_m * (start - equilibrium))
    q1 = shapes.T @ (root_m * velocity)
    t = np.linspace(0.0, 2.0 * math.pi / omega[0] / 2.0, 40001)  # the first half-period of the lowest mode
    q = q0[:, None] * np.cos(omega[:, None] * t) + (q1 / omega)[:, None] * np.sin(omega[:, None] * t)
    y = equilibrium[:, None] + (shapes @ q) / root_m[:, None]
    return t_travel, v, float(np.max(k_j * (y[1] - y[2])))


def test_converged_peak_matches_the_lumped_hammer_on_the_jar_steel() -> None:
    """(c) The module docstring's estimate: free travel 0.236 s at ≈ 2.26 m/s, peak ≈ 401 kN."""
    t_travel, v, peak = analytic_blow(example())
    assert 350e3 < peak < 450e3 and 2.0 < v < 2.5  # the derivation's own numbers, for the docs
    coarse = blow(SchemeName.FORWARD, COARSE_DT)
    fine = blow(SchemeName.FORWARD, COARSE_DT, FINE_DTS[-1])
    assert fine.impact - fine.fire == pytest.approx(t_travel, rel=0.01)
    assert coarse.impact - coarse.fire == pytest.approx(t_travel, rel=0.01)
    assert fine.hammer_velocity == pytest.approx(v, rel=0.02)
    assert fine.peak == pytest.approx(peak, rel=0.04)
