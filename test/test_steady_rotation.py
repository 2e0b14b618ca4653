"""``initial: steady`` is an equilibrium: a rotating steady start holds from t = 0 (issue 7).

Analytic cases (soft string, lumped masses, model.md §1–§3):

* vertical pipe turning at ω with a bit torque T_bit and no friction: nothing
  else loads the string in rotation, so the torque is T_bit all along it and
  the top drive carries exactly T_bit; every node turns at ω.
* a straight inclined hole (constant inclination I from the surface, no
  curvature): each node presses on the low side with N_i = W_i·sin I, so a
  pipe of OD 2r turning at ω and moving axially at v slides at
  ``|v_res| = sqrt(v² + (ω·r)²)`` and carries friction μ_d·N_i split as
  ``v/|v_res|`` axially and ``ω·r/|v_res|`` tangentially (model.md §3).  The
  surface torque is ``T_bit + μ_d·W·sin I·r·(ω·r)/|v_res|`` and the hook load
  ``W·cos I − sign(v)·μ_d·W·sin I·v/|v_res|`` exactly (W the buoyed weight).

Each start must hold its surface torque and bit RPM within 0.1 % for 2 s,
at several element counts; the old static solve (a spring to ground on
every node) started a 400-element vertical string at 925 ft·lbf instead of
1,000 and let its bit slow to 82–91 RPM.
"""

from __future__ import annotations

import math

import numpy as np
import pytest
from conftest import FOOT, FT_LBF, FT_PER_MIN, INCH, RPM, example, make_scenario, pipe, steady_velocity, with_solver

from athena_ros.errors import ConvergenceError
from athena_ros.model.config import (
    BottomSpec,
    DampingSpec,
    FrictionSpec,
    InitialState,
    Scenario,
    SchemeName,
    Section,
    SurfaceSpec,
    WellShape,
)
from athena_ros.model.engine import Engine
from athena_ros.simulate import SimulationResult, simulate

HOLD = 1e-3  # 0.1 %
DURATION = 2.0
LENGTH = 10_000.0 * FOOT
SPEED = 100.0 * RPM
BIT_TORQUE = 1000.0 * FT_LBF
DP5 = (5.0 * INCH, 4.276 * INCH)
DP35 = (3.5 * INCH, 2.764 * INCH)


def rotating(
    string: tuple[Section, ...],
    *,
    elements: int,
    velocity: float = 0.0,
    friction: FrictionSpec | None = None,
    inclination: float | None = None,
    dt: float = 1e-3,
    scheme: SchemeName = SchemeName.SIMPLE,
    damping: DampingSpec | None = None,
) -> Scenario:
    """The string turning at 100 RPM (and moving at ``velocity``) from a steady start, 1,000 ft·lbf on the bit."""
    length = sum(s.length for s in string)
    well: dict[str, object] = {}
    shape = WellShape.VERTICAL
    if inclination is not None:
        shape = WellShape.SURVEY
        well = {"stations": ((0.0, inclination, 0.0), (length, inclination, 0.0))}
    return make_scenario(
        string,
        shape=shape,
        well=well,
        depth=2.0 * length if velocity > 0.0 else None,  # tripping in: hole below the bit (TD is a contact)
        element_length=length / elements,
        dt=dt,
        duration=DURATION,
        scheme=scheme,
        output_interval=10e-3,
        bottom=BottomSpec(bit_torque=BIT_TORQUE),
        friction=friction,
        damping=damping,
        initial=InitialState.STEADY,
        surface=SurfaceSpec(
            velocity=steady_velocity(velocity, 10.0) if velocity else None,
            rotary_speed=steady_velocity(SPEED, 10.0),
        ),
    )


def assert_holds(result: SimulationResult, torque: float, rpm: float = 100.0) -> None:
    """Surface torque and bit RPM stay at their steady values over the whole run (0.1 %)."""
    np.testing.assert_allclose(result["surface_torque"], torque, rtol=HOLD)
    np.testing.assert_allclose(result["bottom.rpm"], rpm, rtol=HOLD)
    np.testing.assert_allclose(result["surface.rpm"], rpm, rtol=HOLD)


@pytest.mark.parametrize(
    ("elements", "scheme"),
    [(100, SchemeName.SIMPLE), (200, SchemeName.SIMPLE), (400, SchemeName.SIMPLE), (400, SchemeName.FORWARD)],
)
def test_vertical_pipe_with_bit_torque_holds_its_steady_start(elements: int, scheme: SchemeName) -> None:
    """Vertical 10,000 ft of 5 in pipe at 100 RPM, 1,000 ft·lbf bit torque: the torque is T_bit everywhere."""
    result = simulate(rotating((pipe(LENGTH, *DP5),), elements=elements, scheme=scheme))
    assert result["surface_torque"][0] == pytest.approx(BIT_TORQUE, rel=1e-6)
    np.testing.assert_allclose(result.torque_profile[0], BIT_TORQUE, rtol=1e-6)
    assert_holds(result, BIT_TORQUE)


@pytest.mark.parametrize("elements", [100, 400])
def test_tapered_string_with_bit_torque_holds_its_steady_start(elements: int) -> None:
    """6,000 ft of 5 in over 4,000 ft of 3½ in at 100 RPM: T_bit in both sizes, at the top and at the bit."""
    string = (pipe(6000.0 * FOOT, *DP5), pipe(4000.0 * FOOT, *DP35))
    result = simulate(rotating(string, elements=elements))
    assert_holds(result, BIT_TORQUE)
    np.testing.assert_allclose(result.torque_profile[-1], BIT_TORQUE, rtol=HOLD)


def inclined_friction_case(velocity: float, elements: int) -> tuple[Scenario, float, float]:
    """(scenario, surface torque, hook load) of the straight 45° hole, μ_d 0.25, buoyed in 10 ppg-like mud."""
    inclination = math.radians(45.0)
    mu = 0.25
    scenario = rotating(
        (pipe(LENGTH, *DP5),),
        elements=elements,
        velocity=velocity,
        friction=FrictionSpec(dynamic=mu, static=0.30),
        inclination=inclination,
        dt=2e-3,
    )
    engine = Engine(scenario)
    weight = float(engine.mesh.node_buoyed_weight.sum())
    r = DP5[0] / 2.0
    v_res = math.hypot(velocity, SPEED * r)
    torque = BIT_TORQUE + mu * weight * math.sin(inclination) * r * (SPEED * r) / v_res
    hookload = weight * math.cos(inclination) - mu * weight * math.sin(inclination) * velocity / v_res
    return scenario, torque, hookload


@pytest.mark.parametrize("elements", [50, 200])
@pytest.mark.parametrize(
    "velocity", [0.0, -60.0 * FT_PER_MIN, 60.0 * FT_PER_MIN], ids=["rotating", "tripping_out", "tripping_in"]
)
def test_friction_torque_in_an_inclined_hole_holds_its_steady_start(velocity: float, elements: int) -> None:
    """Straight 45° hole, μ_d 0.25: torque T_bit + μ_d·W·sin I·r·ωr/|v_res|, hook load W·cos I ∓ axial drag."""
    scenario, torque, hookload = inclined_friction_case(velocity, elements)
    result = simulate(scenario)
    assert torque > 3.0 * BIT_TORQUE  # friction dominates: the case tests the friction torque
    assert result["surface_torque"][0] == pytest.approx(torque, rel=1e-6)
    assert result["hookload"][0] == pytest.approx(hookload, rel=1e-6)
    assert_holds(result, torque)
    np.testing.assert_allclose(result["hookload"], hookload, rtol=HOLD)
    np.testing.assert_allclose(result["bottom.velocity"], velocity, rtol=HOLD, atol=1e-6)
    assert int(result["stuck_nodes"].max()) == 0


def test_viscous_drag_is_part_of_the_steady_start() -> None:
    """With viscous damping c per length the steady motion carries its drag too: the torque at the top
    is T_bit + c·r²·ω·L (a rotating pipe in a viscous fluid), and it holds (both schemes agree)."""
    viscous = 5.0
    for scheme in SchemeName:
        scenario = rotating((pipe(LENGTH, *DP5),), elements=100, scheme=scheme, damping=DampingSpec(viscous=viscous))
        result = simulate(scenario)
        drag = viscous * (DP5[0] / 2.0) ** 2 * SPEED * LENGTH
        assert drag > 0.3 * BIT_TORQUE
        assert_holds(result, BIT_TORQUE + drag)


def test_l_well_stall_example_holds_until_the_bit_sticks() -> None:
    """``topdrive_stall_l_well.yaml`` (100 RPM, friction torque along the horizontal; the bit sticks at 1 s):
    from its steady start the surface torque and the bit RPM hold (0.1 %) until the stick."""
    scenario = with_solver(example("topdrive_stall_l_well"), duration=0.95)
    assert scenario.bottom.bit_stick is not None and scenario.bottom.bit_stick.at >= 1.0
    result = simulate(scenario)
    torque = float(result["surface_torque"][0])
    assert torque > 500.0 * FT_LBF  # friction torque of the horizontal
    assert_holds(result, torque)


def test_a_steady_start_that_has_no_equilibrium_raises() -> None:
    """The initial fixed point T ↔ N must converge or raise (never start silently from a non-equilibrium).

    Lock-up: 10,000 ft of 5 in pipe pushed in (steady trip in) through a 90° build
    at 1,000 ft into a horizontal hole with μ_d 0.5.  The drag of the 9,000 ft
    lateral, μ_d·w·9,000 ft, is 4.5 times the weight of the 1,000 ft vertical
    that could push it, so the surface must push: the string goes into
    compression, buckles helically, and the contact of helical buckling
    (∝ F²) feeds the compression that causes it: no steady state exists.
    The same string pulled out (μ_d 0.95) has one and starts.
    """
    def trip(velocity: float, mu: float) -> Scenario:
        return make_scenario(
            (pipe(LENGTH, *DP5),),
            shape=WellShape.SURVEY,
            well={"stations": ((0.0, 0.0, 0.0), (1000.0 * FOOT, 0.0, 0.0), (1100.0 * FOOT, math.radians(90.0), 0.0),
                               (LENGTH, math.radians(90.0), 0.0))},
            element_length=100.0 * FOOT,
            friction=FrictionSpec(dynamic=mu),
            initial=InitialState.STEADY,
            surface=SurfaceSpec(velocity=steady_velocity(velocity, 10.0)),
        )

    with pytest.raises(ConvergenceError, match="initial equilibrium"):
        Engine(trip(60.0 * FT_PER_MIN, 0.5))
    assert Engine(trip(-60.0 * FT_PER_MIN, 0.95)).state.hookload > 0.0
