"""What each probe reports (README "What each probe reports", issue 7 "Probe placement").

Analytic case: a string hanging in static equilibrium carries, at every point,
the buoyed along-hole weight of what hangs below it, ``T(s) = ∫_s^L w_b·cos I ds``
(model.md §1 buoyancy).  So

* ``surface`` reads the whole buoyed weight (the hook load);
* a section top reads the weight of that section and everything below it (the
  section's own force, not the element of the section above);
* the cablehead of a wireline string reads the buoyed weight of the tool string;
* ``bottom`` reads the bottom's applied load: 0 for a free bottom; for a stuck
  bottom the hold reaction, which a quasi-static pull x of a cable of stiffness
  k = EA/L against it makes k·x; for a spring bottom the spring force; in
  rotation the bit torque (or the stuck bit's reaction).

Each at two element lengths (the section tops do not fall on the same element
boundaries), dry and in mud.
"""

from __future__ import annotations

import math

import numpy as np
import pytest
from conftest import (
    CABLE_STRETCH,
    FOOT,
    FT_LBF,
    INCH,
    LBF,
    PPG,
    RPM,
    cable,
    make_scenario,
    pipe,
    steady_velocity,
    tube,
)

from athena_ros.model.config import (
    GRAVITY,
    STEEL,
    BitStick,
    BottomCondition,
    BottomSpec,
    DampingSpec,
    InitialState,
    Profile,
    SectionKind,
    SurfaceSpec,
    WellShape,
)
from athena_ros.model.engine import Engine
from athena_ros.model.well import WellPath
from athena_ros.simulate import simulate

DP5 = (5.0 * INCH, 4.276 * INCH)
DP35 = (3.5 * INCH, 2.764 * INCH)
COLLAR = (6.5 * INCH, 2.8125 * INCH)


def buoyed_weight_per_length(od: float, id: float, fluid_density: float) -> float:
    """w_b = ρ_s·g·A·(1 − ρ_f/ρ_s) for open-ended steel pipe full of the same fluid."""
    area = math.pi * (od**2 - id**2) / 4.0
    return STEEL.density * GRAVITY * area * (1.0 - fluid_density / STEEL.density)


@pytest.mark.parametrize("fluid_ppg", [0.0, 12.0])
@pytest.mark.parametrize("element_length", [100.0 * FOOT, 30.0 * FOOT])
def test_static_probes_of_a_tapered_vertical_string(element_length: float, fluid_ppg: float) -> None:
    """5 in over 3½ in drill pipe over 6½ in collars, vertical, free bottom: every probe reads the weight below.

    Section lengths (4,990 / 3,010 / 410 ft) are not multiples of either element
    length, so each section top sits after a shorter element.  Relative 1e-9.
    """
    rho_f = fluid_ppg * PPG
    lengths = (4990.0 * FOOT, 3010.0 * FOOT, 410.0 * FOOT)
    sizes = (DP5, DP35, COLLAR)
    names = ("dp5", "dp35", "bha")
    string = tuple(pipe(length, od, id, name=name) for length, (od, id), name in zip(lengths, sizes, names, strict=True))
    scenario = make_scenario(
        string, element_length=element_length, fluid_density=rho_f, probes=(("deep", 6000.0 * FOOT),)
    )
    engine = Engine(scenario)
    snap = engine.snapshot()
    w = [buoyed_weight_per_length(od, id, rho_f) for od, id in sizes]
    below = [sum(wi * li for wi, li in zip(w[k:], lengths[k:], strict=True)) for k in range(3)]
    total = below[0]
    assert snap.probe("surface").tension == pytest.approx(total, rel=1e-9)
    assert snap.probe("dp5").tension == pytest.approx(total, rel=1e-9)  # the top section's top is the surface
    assert snap.probe("dp35").tension == pytest.approx(below[1], rel=1e-9)
    assert snap.probe("bha").tension == pytest.approx(below[2], rel=1e-9)
    assert snap.probe("bottom").tension == 0.0
    # an md probe sits at its nearest node and reads the weight below that node's depth
    md = engine.node_md[engine.probe_nodes["deep"]]
    expected_deep = w[1] * (lengths[0] + lengths[1] - md) + below[2]
    assert snap.probe("deep").tension == pytest.approx(expected_deep, rel=1e-9)
    # the old readings (the element above) were off by up to an element's weight: the case tells them apart
    assert abs(snap.tension[engine.probe_nodes["bha"]] - below[2]) > 1e-3 * below[2]
    assert snap.tension[-1] > 0.0


def test_static_probes_in_a_slant_well_read_the_along_hole_weight_below() -> None:
    """Slant well (kickoff 1,000 ft, 60° at 3,000 ft), 5 in pipe over collars, no friction:
    the collar top reads ∫ w_b·cos I over the collars (a fine quadrature of the path), within 1e-4."""
    rho_f = 10.0 * PPG
    string = (pipe(7000.0 * FOOT, *DP5, name="dp"), pipe(500.0 * FOOT, *COLLAR, name="bha"))
    for element_length in (100.0 * FOOT, 40.0 * FOOT):
        scenario = make_scenario(
            string,
            shape=WellShape.SLANT,
            well={"kickoff": 1000.0 * FOOT, "inclination": math.radians(60.0), "build_end": 3000.0 * FOOT},
            element_length=element_length,
            fluid_density=rho_f,
        )
        snap = Engine(scenario).snapshot()
        path = WellPath.from_spec(scenario.well)
        s = np.linspace(7000.0 * FOOT, 7500.0 * FOOT, 20_001)
        along = buoyed_weight_per_length(*COLLAR, rho_f) * np.cos(path.inclination(s))
        expected = float(np.sum(0.5 * (along[1:] + along[:-1]) * np.diff(s)))
        assert snap.probe("bha").tension == pytest.approx(expected, rel=1e-4)
        assert snap.probe("bottom").tension == 0.0


@pytest.mark.parametrize("element_length", [200.0 * FOOT, 50.0 * FOOT])
def test_cablehead_reads_the_tool_string_weight(element_length: float) -> None:
    """Wireline: 10,000 ft of the reference cable, a 30 ft 770 lb tool in 8.6 ppg: the cablehead
    (and the named tool string's top) read the tool's buoyed weight 770 lbf − ρ_f·g·A·30 ft (1e-9)."""
    rho_f = 8.6 * PPG
    tool_od, tool_id = 3.5 * INCH, 1.5 * INCH
    string = (
        cable(10_000.0 * FOOT),
        tube(SectionKind.TOOL, 30.0 * FOOT, tool_od, tool_id, weight=770.0 * LBF, name="toolstring"),
    )
    snap = Engine(make_scenario(string, element_length=element_length, fluid_density=rho_f)).snapshot()
    tool = 770.0 * LBF - rho_f * GRAVITY * math.pi * (tool_od**2 - tool_id**2) / 4.0 * 30.0 * FOOT
    assert snap.probe("cablehead").tension == pytest.approx(tool, rel=1e-9)
    assert snap.probe("toolstring").tension == pytest.approx(tool, rel=1e-9)
    assert snap.probe("bottom").tension == 0.0


def cosine_ramp(total: float, duration: float, *, points: int = 16) -> Profile:
    """x(t) = total·(1 − cos(πt/duration))/2, then held."""
    ramp = tuple(
        (duration * k / points, total * (1.0 - math.cos(math.pi * k / points)) / 2.0) for k in range(points + 1)
    )
    return (*ramp, (100.0, total))


@pytest.mark.parametrize("condition", [BottomCondition.STUCK, BottomCondition.SPRING])
def test_bottom_reads_the_hold_or_spring_reaction(condition: BottomCondition) -> None:
    """5,000 ft of reference cable (k_c = 1/(s·L)) pulled up x = 2 ft quasi-statically against a stuck
    bottom (reaction k_c·x) or a spring k_s = k_c (reaction k_c·k_s/(k_c + k_s)·x): the bottom probe reads
    0 at t = 0 and the reaction at the end (2 %); a stuck bottom reads stuck."""
    length = 5000.0 * FOOT
    k_cable = 1.0 / (CABLE_STRETCH * length)
    lift = 2.0 * FOOT
    spring = condition is BottomCondition.SPRING
    scenario = make_scenario(
        (cable(length),),
        depth=6000.0 * FOOT,
        duration=6.0,
        bottom=BottomSpec(condition=condition, stiffness=k_cable if spring else None),
        damping=DampingSpec(viscous=2.0),
        surface=SurfaceSpec(position=cosine_ramp(-lift, 3.0)),
    )
    result = simulate(scenario)
    expected = k_cable * lift / 2.0 if spring else k_cable * lift
    assert result["bottom.tension"][0] == 0.0
    late = result.time > 4.0
    assert float(np.mean(result["bottom.tension"][late])) == pytest.approx(expected, rel=0.02)
    assert bool(np.all(result["bottom.stuck"] == (0 if spring else 1)))
    # the hook load rises by the same reaction
    assert float(np.mean(result["hookload"][late])) - result["hookload"][0] == pytest.approx(expected, rel=0.02)


def test_bottom_reads_the_bit_torque_then_the_stuck_bit_reaction() -> None:
    """Vertical 5 in pipe turning at 100 RPM from a steady start with 1,000 ft·lbf on the bit: the bottom
    probe reads the bit torque (1e-6) and the surface probe the top-drive torque; the bit then sticks at
    0.2 s and the bottom reads the stuck bit's reaction, which grows by ρJ·C_s·ω at once (wave theory, 3 %)."""
    length = 6000.0 * FOOT
    scenario = make_scenario(
        (pipe(length, *DP5),),
        duration=0.4,
        bottom=BottomSpec(bit_torque=1000.0 * FT_LBF, bit_stick=BitStick(at=0.2)),
        initial=InitialState.STEADY,
        surface=SurfaceSpec(rotary_speed=steady_velocity(100.0 * RPM, 10.0)),
    )
    result = simulate(scenario)
    t = result.time
    free = t < 0.19
    np.testing.assert_allclose(result["bottom.torque"][free], 1000.0 * FT_LBF, rtol=1e-6)
    np.testing.assert_allclose(result["surface.torque"], result["surface_torque"], rtol=1e-12)
    polar = math.pi * (DP5[0] ** 4 - DP5[1] ** 4) / 32.0
    step = STEEL.density * polar * math.sqrt(STEEL.shear_modulus / STEEL.density) * 100.0 * RPM
    stuck = (t > 0.25) & (t < 0.35)
    assert float(np.mean(result["bottom.torque"][stuck])) == pytest.approx(1000.0 * FT_LBF + step, rel=0.03)


def test_surface_probe_is_the_hook_load() -> None:
    """The surface probe reads what the hook carries (the surface hold's reaction), at every sample."""
    scenario = make_scenario(
        (pipe(5000.0 * FOOT, *DP5),), duration=0.5, surface=SurfaceSpec(velocity=steady_velocity(-1.0, 1.0))
    )
    result = simulate(scenario)
    np.testing.assert_array_equal(result["surface.tension"], result["hookload"])
