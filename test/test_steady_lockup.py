"""Helical lock-up depth of the steady model (steady.lockup_depth, issue 10) against the closed form.

Analytic case: coiled tubing pushed along a straight horizontal hole from the surface, no
weight pushing it (cos I = 0), Coulomb friction μ.  The soft-string compression F obeys
``dF/ds = μ·(w + c·F²)`` from the bit up: c = 0 below the sinusoidal load F_s,
r_c/(8EI) between F_s and the helical load F_h, r_c/(4EI) above it (contact.py's buckling
contact).  Integrating piece by piece, F is unbounded at

    L = F_s/(μw) + [atan(F_h/a₁) − atan(F_s/a₁)]/(μ·sqrt(w·c₁)) + [π/2 − atan(F_h/a₂)]/(μ·sqrt(w·c₂))

(a = sqrt(w/c)): no string longer than L can be pushed in, however hard the surface pushes.
For 2 in × 0.156 in CT in a 6 in hole, μ = 0.3: L ≈ 4,910 ft.  The steady recursion converges
to it at first order in the element length.

The dynamic model, running the same CT into an L-shaped well (payout at the surface at
100 ft/min), stops where steady.lockup_depth says, within a few percent, with both schemes and
two meshes and steps: the tool stops while the injector still pushes and the surface weight
has gone through zero into snubbing.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from athena_ros.errors import InputError
from athena_ros.model import si
from athena_ros.model.config import (
    DampingSpec,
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
from athena_ros.model.contact import critical_buckling_loads
from athena_ros.model.engine import Engine, SurfaceCommand
from athena_ros.model.mesh import build_mesh
from athena_ros.model.steady import lockup_depth

FT = si.FOOT
IN = si.INCH
MU = 0.3


def _horizontal_ct(element_length: float, *, length: float = 8000.0 * FT) -> Scenario:
    well = WellSpec(shape=WellShape.SURVEY, depth=length, hole_diameter=6.0 * IN,
                    stations=((0.0, math.pi / 2.0, 0.0), (length, math.pi / 2.0, 0.0)))
    return Scenario(
        name="CT pushed along a horizontal hole",
        well=well,
        string=(Section(kind=SectionKind.PIPE, length=length, od=2.0 * IN, id=1.688 * IN),),
        solver=SolverSpec(element_length=element_length, dt=1e-3, duration=1.0),
        friction=FrictionSpec(dynamic=MU),
    )


def _closed_form(scenario: Scenario) -> float:
    mesh = build_mesh(scenario.string, element_length=scenario.solver.element_length)
    props = mesh.properties[0]
    ei, w = props.bending_stiffness, props.buoyed_weight_per_length
    clearance = scenario.well.hole_diameter / 2.0 - scenario.string[0].od / 2.0
    f_s, f_h = (float(x[0]) for x in critical_buckling_loads(np.array([ei]), np.array([w]),
                                                              np.array([math.pi / 2.0]), np.array([clearance])))
    c1, c2 = clearance / (8.0 * ei), clearance / (4.0 * ei)
    a1, a2 = math.sqrt(w / c1), math.sqrt(w / c2)
    return (f_s / (MU * w) + (math.atan(f_h / a1) - math.atan(f_s / a1)) / (MU * math.sqrt(w * c1))
            + (math.pi / 2.0 - math.atan(f_h / a2)) / (MU * math.sqrt(w * c2)))


def test_closed_form_of_the_case() -> None:
    assert _closed_form(_horizontal_ct(50.0 * FT)) / FT == pytest.approx(4910.0, rel=0.01)


def test_lockup_depth_converges_to_the_helical_closed_form() -> None:
    errors = []
    for element in (50.0 * FT, 25.0 * FT):
        scenario = _horizontal_ct(element)
        expected = _closed_form(scenario)
        found = lockup_depth(scenario)
        assert found is not None
        errors.append(found / expected - 1.0)
    # Measured: −5.4% at 50 ft, −3.1% at 25 ft (the node-by-node recursion finds no root a little
    # before F is unbounded): first order, so the error about halves with the element and the
    # Richardson extrapolation 2·L(h/2) − L(h) is within 1% of the closed form.
    assert abs(errors[0]) < 0.07 and abs(errors[1]) < 0.04, errors
    assert 0.35 < errors[1] / errors[0] < 0.65, errors
    assert abs(2.0 * errors[1] - errors[0]) < 0.01, errors


def test_lockup_depth_scales_with_one_over_friction() -> None:
    """Every term of L is ∝ 1/μ: half the friction, twice the reach (here beyond the string: None)."""
    scenario = _horizontal_ct(50.0 * FT)
    at_mu = lockup_depth(scenario)
    at_two_mu = lockup_depth(scenario, friction=2.0 * MU)
    assert at_mu is not None and at_two_mu is not None
    # 0.483 measured: the first-order error is a fixed number of elements, twice the share of the shorter L.
    assert at_two_mu / at_mu == pytest.approx(0.5, rel=0.05)
    assert lockup_depth(scenario, friction=MU / 2.0) is None  # 9,800 ft > 8,000 ft: it runs to the end


def test_lockup_depth_rejects_a_bad_resolution() -> None:
    with pytest.raises(InputError, match="resolution"):
        lockup_depth(_horizontal_ct(50.0 * FT), resolution=0.0)


def _ct_into_l_well(element: float, dt: float, scheme: SchemeName) -> Scenario:
    """The CT of ``config/scenarios/ct_lockup_horizontal.yaml``: 5,500 ft in, run in at 100 ft/min."""
    speed = 100.0 * si.FOOT / si.MINUTE
    return Scenario(
        name="CT run into an L-shaped well",
        well=WellSpec(shape=WellShape.L_SHAPE, depth=15000.0 * FT, hole_diameter=6.0 * IN, kickoff=2000.0 * FT,
                      build_end=3500.0 * FT, fluid_density=1030.0),
        string=(Section(kind=SectionKind.PIPE, length=5480.0 * FT, od=2.0 * IN, id=1.688 * IN),
                Section(kind=SectionKind.TOOL, length=20.0 * FT, od=2.875 * IN, id=1.0 * IN,
                        weight=200.0 * si.POUND_FORCE)),
        solver=SolverSpec(element_length=element, dt=dt, duration=600.0, scheme=scheme),
        # Coulomb friction, the steady model's.  A stretch that stops in the helically buckled top locks
        # for good (its capacity μ·N grows with the compression as F²): undamped, forward's ringing
        # (the tool's speed swinging ±15%) stops nodes and locked the string at 6,011 ft (−3.9%);
        # β·K damps the ringing and adds no drag at uniform motion.
        friction=FrictionSpec(dynamic=MU),
        damping=DampingSpec(stiffness_proportional=0.05),
        initial=InitialState.STEADY,
        surface=SurfaceSpec(velocity=((0.0, speed), (600.0, speed))),
    )


@pytest.mark.parametrize(("element", "dt", "scheme"), [(100.0 * FT, 5e-3, SchemeName.SIMPLE),
                                                       (50.0 * FT, 2.5e-3, SchemeName.FORWARD)])
def test_ct_run_in_stops_at_the_steady_lockup_depth(element: float, dt: float, scheme: SchemeName) -> None:
    scenario = _ct_into_l_well(element, dt, scheme)
    expected = lockup_depth(scenario)
    assert expected is not None and 6000.0 * FT < expected < 6500.0 * FT  # ~2,700 ft into the lateral
    engine = Engine(scenario)
    command = SurfaceCommand(velocity=100.0 * si.FOOT / si.MINUTE)
    window = round(5.0 / dt)  # the tool's speed over 5 s
    history = [engine.tool_md]
    lowest_hook = engine.hookload
    stopped = None
    for k in range(1, round(scenario.solver.duration / dt) + 1):
        engine.step(dt, command)
        lowest_hook = min(lowest_hook, engine.hookload)
        if k % window == 0:
            history.append(engine.tool_md)
            if (history[-1] - history[-2]) / 5.0 < 0.01 * command.velocity:  # type: ignore[operator]
                stopped = history[-1]
                break
    assert stopped is not None, "the tool did not stop"
    assert engine.length_in_hole > stopped + 10.0 * FT  # the injector paid in more than the tool moved
    assert lowest_hook < 0.0  # the surface weight went through zero: snubbing
    # Measured: 6,172 ft against 6,211 ft (100 ft, simple), 6,244 against 6,255 ft (50 ft, forward).
    assert stopped / expected == pytest.approx(1.0, abs=0.03), (stopped / FT, expected / FT)
