"""Friction and stick-slip in the dynamic model (model.md §3–§4, issue 3).

Cases, each against a law it must obey:

* block on an incline: a heavy tool on a light cable in a straight inclined
  hole does not move until the surface load exceeds the static friction
  ``W·(cos I + μ_s·sin I)``, then slides at ``W·(cos I + μ_d·sin I)``;
* Coulomb friction leaves the period of a yo-yo unchanged while it decays;
* rotation reduces axial drag (the sliding direction combines v and ω·r);
* friction does not chatter: no node's velocity flips sign step after step;
* working tension down returns the stuck tool's tension to what the single pickup
  left there (Coulomb hysteresis; docs/physics-notes.md), not the paper's +30 %.
"""

from __future__ import annotations

import math
from dataclasses import replace

import numpy as np
import pytest

from athena_ros.model import si
from athena_ros.model.config import (
    BottomCondition,
    BottomSpec,
    FrictionSpec,
    InitialState,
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
from athena_ros.scenario import load_scenario
from athena_ros.simulate import simulate

FT = si.FOOT
LBF = si.POUND_FORCE
INCLINATION = math.radians(10.0)
CABLE = dict(od=0.464 * si.INCH, weight_per_length=0.321 * LBF / FT, stretch=0.770 / (1000 * 1000 * LBF))


def straight_hole(depth: float, inclination: float, hole: float = 6 * si.INCH) -> WellSpec:
    """A straight hole at constant inclination from the surface (a two-station survey)."""
    return WellSpec(
        shape=WellShape.SURVEY,
        depth=depth,
        hole_diameter=hole,
        stations=((0.0, inclination, 0.0), (depth, inclination, 0.0)),
    )


def block_on_incline(scheme: SchemeName, element: float, dt: float, *, mu_s: float = 0.30) -> Scenario:
    cable_length = 500 * FT
    return Scenario(
        name="block on incline",
        well=straight_hole(1000 * FT, INCLINATION),
        string=(
            Section(kind=SectionKind.CABLE, length=cable_length, **CABLE),
            Section(kind=SectionKind.TOOL, name="block", length=20 * FT, od=3.5 * si.INCH, weight=2000 * LBF),
        ),
        friction=FrictionSpec(dynamic=0.25, static=mu_s, sticking_velocity=0.01 * FT / si.MINUTE),
        surface=SurfaceSpec(velocity=((0.0, -2 * FT / si.MINUTE),)),
        solver=SolverSpec(element_length=element, dt=dt, duration=6.0, scheme=scheme, output_interval=0.01),
    )


@pytest.mark.parametrize("scheme", list(SchemeName))
@pytest.mark.parametrize(("element", "dt"), [(50 * FT, 2e-3), (25 * FT, 1e-3)])
def test_block_on_incline_breaks_out_at_static_friction(scheme: SchemeName, element: float, dt: float) -> None:
    """Block on an incline (Coulomb): held until T > W·cos I + μ_s·N, then slides at μ_d.

    Almost all the weight is the 2000 lbf block, so the load the surface must
    reach to move it is ``W_b·(cos I + μ_s·sin I) + W_c·(cos I + μ·sin I)``
    with the light cable's own share between its μ_d and μ_s values.
    """
    result = simulate(block_on_incline(scheme, element, dt))
    engine = Engine(result.scenario)
    block_weight = engine.mesh.node_buoyed_weight[engine.probe_nodes["block"]:].sum()
    cable_weight = engine.mesh.node_buoyed_weight[: engine.probe_nodes["block"]].sum()
    cos_i, sin_i = math.cos(INCLINATION), math.sin(INCLINATION)
    breakout_low = block_weight * (cos_i + 0.30 * sin_i) + cable_weight * (cos_i + 0.25 * sin_i)
    breakout_high = block_weight * (cos_i + 0.30 * sin_i) + cable_weight * (cos_i + 0.30 * sin_i)
    sliding = block_weight * (cos_i + 0.25 * sin_i) + cable_weight * (cos_i + 0.25 * sin_i)

    moved = np.abs(result["bottom.displacement"]) > 1e-4
    assert moved.any(), "the block never moved"
    first = int(np.argmax(moved))
    hookload = result["hookload"]
    peak_before = hookload[: first + 1].max()
    assert breakout_low * 0.97 < peak_before < breakout_high * 1.03
    # Sliding: once moving steadily the hook load sits at the dynamic value.
    late = result.time > result.time[first] + 1.5
    assert np.median(hookload[late]) == pytest.approx(sliding, rel=0.03)
    # Long before the breakout the block is held (stuck), and it is sliding afterwards.
    assert first > 20
    assert np.all(result["bottom.stuck"][: first // 2] == 1)
    # Afterwards it follows the surface on average (stick-slip at this slow pull is allowed).
    t_late, x_late = result.time[late], result["bottom.displacement"][late]
    speed = (x_late[-1] - x_late[0]) / (t_late[-1] - t_late[0])
    assert speed == pytest.approx(-2 * FT / si.MINUTE, rel=0.1)


def test_block_on_incline_without_static_friction_slides_at_dynamic_load() -> None:
    """Plain Coulomb (no ``static``): the threshold to slip is μ_d·N, no breakout peak."""
    base = block_on_incline(SchemeName.SIMPLE, 50 * FT, 2e-3)
    scenario = replace(base, friction=FrictionSpec(dynamic=0.25, static=None))
    result = simulate(scenario)
    engine = Engine(scenario)
    weight = engine.mesh.node_buoyed_weight.sum()
    dynamic = weight * (math.cos(INCLINATION) + 0.25 * math.sin(INCLINATION))
    assert result["hookload"].max() < dynamic * 1.02


def yoyo(mu: float | None) -> Scenario:
    """A 1000 lbf tool on 3000 ft of cable in a straight 30° hole, released from a 2 ft pull."""
    return Scenario(
        name="yo-yo",
        well=straight_hole(4000 * FT, math.radians(30.0)),
        string=(
            Section(kind=SectionKind.CABLE, length=3000 * FT, **CABLE),
            Section(kind=SectionKind.TOOL, name="tool", length=20 * FT, od=3.5 * si.INCH, weight=1000 * LBF),
        ),
        friction=FrictionSpec(dynamic=mu) if mu else None,
        surface=SurfaceSpec(position=((0.0, 0.0), (0.1, -2 * FT), (8.0, -2 * FT))),
        solver=SolverSpec(element_length=50 * FT, dt=1e-3, duration=8.0, output_interval=1e-3),
    )


def test_coulomb_friction_keeps_the_yoyo_period_while_it_decays() -> None:
    """Spring–mass with Coulomb friction F: the period stays 2π·sqrt(m/k) (as without
    friction) while the amplitude decays *linearly*, by 4F/k per cycle.

    Friction acts on the tool (F_tool = μ·W_tool·sin I) and along the cable,
    which moves less than the tool, so the decay per cycle lies between
    4·F_tool/k and 4·F_total/k (k = EA/L of the cable).  The frictionless run's
    own (numerical) decay is subtracted.
    """
    from scipy.signal import find_peaks

    mu = 0.02
    runs = [simulate(yoyo(None)), simulate(yoyo(mu))]
    periods, minima = [], []
    for result in runs:
        after = result.time > 0.3
        x, t = result["tool.displacement"][after], result.time[after]
        low, _ = find_peaks(-x, prominence=0.2 * np.ptp(x))
        assert low.size >= 4
        periods.append(float(np.mean(np.diff(t[low]))))
        minima.append(x[low][:4])
    assert periods[1] == pytest.approx(periods[0], rel=0.01)

    decay = np.diff(minima[1]) - np.diff(minima[0])  # per cycle, friction's share
    engine = Engine(yoyo(mu))
    k = 1.0 / (CABLE["stretch"] * 3000 * FT)
    tool = engine.probe_nodes["tool"]
    sin_i = math.sin(math.radians(30.0))
    f_tool = mu * sin_i * engine.mesh.node_buoyed_weight[tool:].sum()
    f_total = mu * sin_i * engine.mesh.node_buoyed_weight.sum()
    assert np.all(decay > 4 * f_tool / k)
    assert np.all(decay < 4 * f_total / k)
    assert np.ptp(decay) < 0.2 * np.mean(decay)  # linear, not exponential, decay


def test_rotation_reduces_axial_drag() -> None:
    """Sliding friction splits as v_ax/|v_res| (model.md §3): in a straight 60° hole the drag
    μ·W·sin I of a pipe pulled at 60 ft/min drops to that times v/sqrt(v² + (ω·r)²) at 100 RPM."""
    well = straight_hole(6000 * FT, math.radians(60.0), hole=8.5 * si.INCH)
    pipe = Section(kind=SectionKind.PIPE, length=5000 * FT, od=5 * si.INCH, id=4.276 * si.INCH)
    pull = -60 * FT / si.MINUTE

    def run(rpm: float) -> float:
        scenario = Scenario(
            name="drag",
            well=well,
            string=(pipe,),
            friction=FrictionSpec(dynamic=0.3),
            initial=InitialState.STEADY,
            surface=SurfaceSpec(
                velocity=((0.0, pull),),
                rotary_speed=((0.0, rpm * 2 * math.pi / si.MINUTE),) if rpm else None,
            ),
            solver=SolverSpec(element_length=100 * FT, dt=2e-3, duration=1.0, output_interval=0.01),
        )
        return float(simulate(scenario)["hookload"][-1])

    still, turning = run(0.0), run(100.0)
    engine = Engine(
        Scenario(name="w", well=well, string=(pipe,), solver=SolverSpec(element_length=100 * FT, dt=1e-3, duration=1))
    )
    weight_along = float(engine.gravity.sum())
    # Axial drag share v/|v_res| with ω·r = 100 RPM · 2.5 in ≈ 2.18 ft/s against 1 ft/s axial.
    share = abs(pull) / math.hypot(pull, 100 * 2 * math.pi / si.MINUTE * 2.5 * si.INCH)
    assert turning < still
    assert (turning - weight_along) == pytest.approx((still - weight_along) * share, rel=0.05)


def test_friction_does_not_chatter() -> None:
    """Near zero velocity a node sticks instead of flipping its friction every step.

    A chattering law shows as a velocity that changes sign on consecutive steps
    while moving faster than the sticking velocity (a held node's ~1e-10 m/s of
    hold-spring noise does not count: it is stuck, and friction is not acting).
    """
    scenario = load_scenario("config/scenarios/wireline_yoyo_slant_stick_slip.yaml")
    scenario = replace(scenario, solver=replace(scenario.solver, duration=6.0, output_interval=scenario.solver.dt))
    result = simulate(scenario)
    for probe in ("toolstring", "bottom"):
        v = result[f"{probe}.velocity"]
        moving = np.abs(v) > scenario.friction.sticking_velocity  # type: ignore[union-attr]
        flips = (np.sign(v[1:]) * np.sign(v[:-1]) < 0) & moving[1:] & moving[:-1]
        alternating = flips[1:] & flips[:-1]
        assert int(alternating.sum()) == 0


def test_working_tension_down_returns_to_the_single_pickup_tension() -> None:
    """Working tension down (issue 3, 7): pick up 100 ft, lower 25, pick up, lower 6.25, pick up.

    Quasi-static Coulomb soft string (docs/physics-notes.md): every node that
    moves up carries μ_d·N against the motion, so re-picking up to the same
    surface position rebuilds the first pickup's tension profile; the
    slack-offs reverse the friction only part of the way down, and the stuck
    tool's tension (the cablehead) keeps its first-pickup value.  Static
    friction adds only (μ_s − μ_d)·N over a transfer length at the slip fronts
    (tens of lbf, and not at the tool).  So: within 1 %, and the first pickup
    did reach the tool.  (The paper reports 5,500 → 7,150 lbf, +30 %.)
    """
    scenario = load_scenario("config/scenarios/working_tension_s_well.yaml")
    scenario = replace(scenario, solver=replace(scenario.solver, element_length=400 * FT, dt=0.01))
    result = simulate(scenario)
    t = result.time
    tool = result["cablehead.tension"]
    after_first_pickup = tool[np.argmin(np.abs(t - 129.0))]
    after_working = tool[-1]
    assert after_first_pickup > tool[0] + 5000 * LBF  # the pickup did reach the tool
    assert after_working == pytest.approx(after_first_pickup, rel=0.01)
    assert result["stuck_nodes"][-1] > 0
    assert result.scenario.bottom == BottomSpec(condition=BottomCondition.STUCK)
