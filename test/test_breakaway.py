"""Breakaway and stick-slip of a stiff BHA do not depend on the mesh (model.md §4 "Mesh independence", issue 7).

The case: 3,000 ft of 3½ in × 2.764 in pipe to 300 ft of 8 in × 2.8125 in drill
collars (the BHA), in 8.6 ppg mud; the hole is vertical to 2,000 ft, builds to
90° at 2,800 ft and is horizontal beyond, so the whole BHA lies on the low side
with ``N_i = W_i`` (its buoyed weight, no tension to add capstan).  The pipe is
given the weight of the mud it displaces (``weight_per_length = ρ_f·g·A``): its
buoyed weight is zero, it presses on nothing, and it is the massless (here,
light) torsional spring of the textbook pendulum.  μ_d = 0.25, μ_s = 0.35.

Static friction (first principles).  The BHA is one stiff body: it stays at rest
while the load on it can be balanced by static friction anywhere along it, so it
breaks away when the torque reaching it exceeds ``T_s = μ_s·Σ N_i·r = μ_s·W·r``
and slides against ``T_d = μ_d·W·r`` (r = 4 in, its contact radius), whatever the
node spacing.  A node-by-node slip test lets the top node go at its own
μ_s·N_i·r and the BHA peel off at little more than T_d (4 % of T_s at 25 ft
elements for the top node here): the bug this guards against.

Torsional pendulum (first principles).  Spring ``k = G·J_p/L`` (the pipe),
inertia ``I = ρ_s·J_b·L_b + ρ_f·J_p·L/3`` (the BHA, plus a third of the light
pipe's, Rayleigh), surface turning at ω₀.  In slip, with the spring's lag
φ = θ − (ω₀t − T_d/k): ``I·φ'' = −k·φ``, Ω = sqrt(k/I); it starts from rest with
the spring at T_s, so φ(0) = −Δ/k (Δ = T_s − T_d), φ'(0) = −ω₀ and
``φ = −A·cos(Ωt − α)`` with ``A·cos α = Δ/k``, ``A·Ω·sin α = ω₀``.  The BHA turns at
``θ' = ω₀ + A·Ω·sin(Ωt − α)``, at most ``ω₀ + sqrt((Δ·Ω/k)² + ω₀²)`` (the peak
RPM), and stops again at ``Ω·t = π + 2α`` with the spring at ``2·T_d − T_s``.  It
then sticks until the spring has wound back up to T_s:
``t_stick = 2Δ/(k·ω₀)``.  The stick-slip period is stick time plus slip time,
``P = 2Δ/(k·ω₀) + (π + 2α)/Ω`` (≈ 4.36 s here, 1.75 s stuck and 2.61 s
slipping; peak ≈ 164 RPM at 60 RPM surface speed).
"""

from __future__ import annotations

import math

import numpy as np
import pytest
from conftest import FOOT, FT_PER_MIN, INCH, PPG, RPM, make_scenario, pipe

from athena_ros.model.config import (
    GRAVITY,
    STEEL,
    FrictionSpec,
    Scenario,
    Section,
    SectionKind,
    SurfaceSpec,
    WellShape,
)
from athena_ros.model.engine import Engine
from athena_ros.simulate import SimulationResult, simulate

PIPE_LENGTH = 3000.0 * FOOT
BHA_LENGTH = 300.0 * FOOT
PIPE = (3.5 * INCH, 2.764 * INCH)
COLLAR = (8.0 * INCH, 2.8125 * INCH)
MUD = 8.6 * PPG
MU_D, MU_S = 0.25, 0.35
SURFACE_RPM = 60.0
ELEMENT_LENGTHS = (100.0 * FOOT, 50.0 * FOOT, 25.0 * FOOT)


def area(od: float, id: float) -> float:
    return math.pi * (od**2 - id**2) / 4.0


def polar(od: float, id: float) -> float:
    return math.pi * (od**4 - id**4) / 32.0


BHA_WEIGHT = (STEEL.density - MUD) * GRAVITY * area(*COLLAR) * BHA_LENGTH  # buoyed, N
RADIUS = COLLAR[0] / 2.0
STATIC_TORQUE = MU_S * BHA_WEIGHT * RADIUS  # T_s
DYNAMIC_TORQUE = MU_D * BHA_WEIGHT * RADIUS  # T_d


def bha_case(element_length: float, *, duration: float, surface: SurfaceSpec) -> Scenario:
    light_pipe = Section(
        kind=SectionKind.PIPE, name="pipe", length=PIPE_LENGTH, od=PIPE[0], id=PIPE[1],
        weight_per_length=MUD * GRAVITY * area(*PIPE),
    )
    stations = (
        (0.0, 0.0, 0.0),
        (2000.0 * FOOT, 0.0, 0.0),
        (2800.0 * FOOT, math.radians(90.0), 0.0),
        (PIPE_LENGTH + BHA_LENGTH + 100.0 * FOOT, math.radians(90.0), 0.0),
    )
    return make_scenario(
        (light_pipe, pipe(BHA_LENGTH, *COLLAR, name="bha")),
        shape=WellShape.SURVEY,
        well={"stations": stations},
        depth=PIPE_LENGTH + BHA_LENGTH + 100.0 * FOOT,
        fluid_density=MUD,
        element_length=element_length,
        dt=2e-3,
        duration=duration,
        output_interval=2e-3,
        friction=FrictionSpec(dynamic=MU_D, static=MU_S),
        surface=surface,
    )


def rotating(element_length: float) -> Scenario:
    """Surface speed ramped 0 → 60 RPM over 2 s from rest (so the wind-up is quasi-static), then held."""
    speed = SURFACE_RPM * RPM
    return bha_case(
        element_length, duration=13.5, surface=SurfaceSpec(rotary_speed=((0.0, 0.0), (2.0, speed), (100.0, speed)))
    )


def pendulum() -> tuple[float, float, float]:
    """(breakaway torque, stick-slip period, peak BHA speed in RPM) of the torsional pendulum (module docstring)."""
    k = STEEL.shear_modulus * polar(*PIPE) / PIPE_LENGTH
    inertia = STEEL.density * polar(*COLLAR) * BHA_LENGTH + MUD * polar(*PIPE) * PIPE_LENGTH / 3.0
    omega0 = SURFACE_RPM * RPM
    excess = STATIC_TORQUE - DYNAMIC_TORQUE
    natural = math.sqrt(k / inertia)
    alpha = math.atan(k * omega0 / (natural * excess))
    period = 2.0 * excess / (k * omega0) + (math.pi + 2.0 * alpha) / natural
    peak = omega0 + math.hypot(excess * natural / k, omega0)
    return STATIC_TORQUE, period, peak / RPM


def slips(result: SimulationResult) -> tuple[list[int], list[int]]:
    """Sample indices where the BHA starts and stops turning (bottom above / below 0.5 RPM)."""
    moving = (result["bottom.rpm"] > 0.5).astype(int)
    edges = np.flatnonzero(np.diff(moving))
    return [int(i) for i in edges[::2]], [int(i) for i in edges[1::2]]


@pytest.fixture(scope="module")
def stick_slip_runs() -> dict[float, tuple[Engine, SimulationResult]]:
    runs = {}
    for h in ELEMENT_LENGTHS:
        scenario = rotating(h)
        runs[h] = (Engine(scenario), simulate(scenario))
    return runs


def test_the_bha_alone_presses_on_the_wall_with_its_weight(
    stick_slip_runs: dict[float, tuple[Engine, SimulationResult]],
) -> None:
    """The case is what the docstring says: only the BHA's nodes touch the wall, with ΣN = W (1e-9)."""
    for engine, _ in stick_slip_runs.values():
        normal = engine.state.normal_force
        touching = np.flatnonzero(normal > engine.contact_floor)
        assert touching[0] == engine.probe_nodes["bha"] and touching[-1] == engine.mesh.n_nodes - 1
        assert float(normal.sum()) == pytest.approx(BHA_WEIGHT, rel=1e-9)


def test_breakaway_torque_is_the_static_capacity_of_the_whole_bha(
    stick_slip_runs: dict[float, tuple[Engine, SimulationResult]],
) -> None:
    """Breakaway torque (the pipe's torque on the BHA the sample before it first turns) = μ_s·W·r within 5 %
    at 100, 50 and 25 ft elements, and within 3 % between them; above μ_d·W·r + 80 % of the excess."""
    breakaway = []
    for engine, result in stick_slip_runs.values():
        top = engine.probe_nodes["bha"]
        stuck = result["bha.stuck"]
        first = int(np.flatnonzero(stuck == 0)[0])
        breakaway.append(float(result.torque_profile[first - 1, top]))
    for torque in breakaway:
        assert torque == pytest.approx(STATIC_TORQUE, rel=0.05)
        assert torque > DYNAMIC_TORQUE + 0.8 * (STATIC_TORQUE - DYNAMIC_TORQUE)
    assert max(breakaway) / min(breakaway) < 1.03


def test_stick_slip_period_and_peak_speed_are_the_pendulum_s(
    stick_slip_runs: dict[float, tuple[Engine, SimulationResult]],
) -> None:
    """Stick-slip period (between slip starts) and the BHA's peak speed in each slip within 3 % of the
    torsional pendulum (module docstring; issue 7 asks 10 %), at 100, 50 and 25 ft elements, which agree
    with each other within 1 %."""
    _, period, peak = pendulum()
    periods = []
    for _, result in stick_slip_runs.values():
        starts, stops = slips(result)
        assert len(starts) >= 3 and len(stops) >= 2
        measured = np.diff(result.time[starts])
        assert np.all(np.abs(measured / period - 1.0) < 0.03)
        rpm = result["bottom.rpm"]
        for start, stop in zip(starts, stops, strict=False):
            assert float(rpm[start:stop].max()) == pytest.approx(peak, rel=0.03)
        periods.append(float(np.mean(measured)))
    assert max(periods) / min(periods) < 1.01


def test_axial_breakaway_is_the_static_capacity_of_the_whole_bha() -> None:
    """Pulling the same BHA along the horizontal (surface at 20 ft/min, no rotation): it breaks away when the
    pipe's pull on it exceeds μ_s·W (5 %, and within 3 % between 100, 50 and 25 ft elements), not at μ_d·W.
    (The pipe, in tension now, presses into the build and drags there too: the hook load is higher, the
    pull that reaches the BHA is what is tested.)"""
    pulls = []
    for h in ELEMENT_LENGTHS:
        scenario = bha_case(h, duration=2.5, surface=SurfaceSpec(velocity=((0.0, -20.0 * FT_PER_MIN),)))
        engine = Engine(scenario)
        result = simulate(scenario)
        top = engine.probe_nodes["bha"]
        moved = np.flatnonzero(np.abs(result["bottom.displacement"]) > 1e-4)
        assert moved.size > 0, "the BHA never broke away"
        pull = float(result.tension_profile[moved[0] - 1, top])
        assert pull == pytest.approx(MU_S * BHA_WEIGHT, rel=0.05)
        assert pull > MU_D * BHA_WEIGHT + 0.8 * (MU_S - MU_D) * BHA_WEIGHT
        pulls.append(pull)
    assert max(pulls) / min(pulls) < 1.03


@pytest.mark.parametrize("element_length", [50.0 * FOOT, 25.0 * FOOT])
def test_a_long_stuck_cable_first_slips_over_its_transfer_length(element_length: float) -> None:
    """A long flexible stretch does not break away as one body (engine docstring, bar on an elastic foundation).

    6,000 ft of the reference cable at rest in a straight, dry 60° hole (stuck everywhere, n = w·sin I per
    length), pulled slowly from the surface.  Contacts of presliding displacement δ spread the pull over
    ``ℓ = sqrt(δ/(μ_s·n·c))`` (c = the stretch coefficient, 1/EA), so the top of the stuck cable first slips
    when the pull has grown by ``μ_s·n·ℓ`` (≈ 270 N here), within one element's capacity μ_s·n·h of it,
    not at the whole stretch's μ_s·n·L (≈ 2,230 N).
    """
    from conftest import CABLE_STRETCH, CABLE_WEIGHT, cable

    from athena_ros.model.engine import PRESLIDING_DISPLACEMENT, SurfaceCommand

    inclination = math.radians(60.0)
    length = 6000.0 * FOOT
    scenario = make_scenario(
        (cable(length),),
        shape=WellShape.SURVEY,
        well={"stations": ((0.0, inclination, 0.0), (length + 100.0 * FOOT, inclination, 0.0))},
        depth=length + 100.0 * FOOT,
        element_length=element_length,
        friction=FrictionSpec(dynamic=0.25, static=0.30),
    )
    engine = Engine(scenario)
    n = CABLE_WEIGHT * math.sin(inclination)
    transfer = math.sqrt(PRESLIDING_DISPLACEMENT / (0.30 * n * CABLE_STRETCH))
    expected = 0.30 * n * transfer
    assert engine.state.stuck[1:].all()
    pull0 = float(engine.state.tension[0])
    dt = 1e-3
    held = 0.0  # the largest pull the stuck cable held, N
    for k in range(1, 2001):
        engine.step(dt, SurfaceCommand(position=-2.0 * FT_PER_MIN * k * dt))
        if not engine.state.stuck[1]:
            break
        held = float(engine.state.tension[0]) - pull0
    else:
        pytest.fail("the top of the stuck cable never slipped")
    slipped_at = held
    assert slipped_at == pytest.approx(expected, abs=0.30 * n * element_length + 0.02 * expected)
    assert slipped_at < 0.2 * 0.30 * n * length
