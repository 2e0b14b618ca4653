"""The dynamic engine against first principles (model.md §1–§5, §7; textbook bar and vibration theory).

Each test names its analytic case and states the formula it checks.  Wave
results: a uniform bar carries waves at ``C = sqrt(E/ρ)`` (axial) and
``C_s = sqrt(G/ρ)`` (torsion); a velocity step V sends ``ΔF = Z·V`` with the
impedance ``Z = m'·C = sqrt(EA·m')``; at a change of impedance Z1 → Z2 the
transmitted force is ``2·Z2/(Z1 + Z2)`` of the incident one.
"""

from __future__ import annotations

import math
from dataclasses import replace

import numpy as np
import pytest
from conftest import (
    CABLE_STRETCH,
    CABLE_WEIGHT,
    FOOT,
    FT_PER_MIN,
    INCH,
    LBF,
    PPG,
    RPM,
    cable,
    example,
    make_scenario,
    pipe,
    steady_velocity,
    tube,
    with_solver,
)
from numpy.typing import NDArray
from scipy.optimize import brentq

from athena_ros.model.config import (
    GRAVITY,
    STEEL,
    BitStick,
    BottomCondition,
    BottomSpec,
    DampingSpec,
    Profile,
    SchemeName,
    Section,
    SectionKind,
    SurfaceSpec,
    WellShape,
)
from athena_ros.model.engine import Engine, SurfaceCommand
from athena_ros.model.schemes import SCHEMES
from athena_ros.model.well import WellPath
from athena_ros.simulate import SimulationResult, simulate

FloatArray = NDArray[np.float64]

AXIAL_WAVE_SPEED = math.sqrt(STEEL.youngs_modulus / STEEL.density)
SHEAR_WAVE_SPEED = math.sqrt(STEEL.shear_modulus / STEEL.density)
CABLE_MASS_PER_LENGTH = CABLE_WEIGHT / GRAVITY
CABLE_WAVE_SPEED = math.sqrt(1.0 / (CABLE_STRETCH * CABLE_MASS_PER_LENGTH))

DP5_OD, DP5_ID = 5.0 * INCH, 4.276 * INCH
DP35_OD, DP35_ID = 3.5 * INCH, 2.764 * INCH
TOOL_OD, TOOL_ID = 3.5 * INCH, 1.5 * INCH


def area(od: float, id: float) -> float:
    """Steel cross-section A = π(OD² − ID²)/4."""
    return math.pi * (od**2 - id**2) / 4.0


def polar_moment(od: float, id: float) -> float:
    """J = π(OD⁴ − ID⁴)/32."""
    return math.pi * (od**4 - id**4) / 32.0


def crossing_time(time: FloatArray, signal: FloatArray, level: float, *, after: float = 0.0) -> float:
    """The first time after ``after`` that ``signal`` rises through ``level`` (linear interpolation)."""
    candidates = np.flatnonzero((signal >= level) & (time > after))
    assert candidates.size > 0, f"the signal never rises through {level:g}"
    i = int(candidates[0])
    t0, t1, y0, y1 = time[i - 1], time[i], signal[i - 1], signal[i]
    return float(t0 + (level - y0) * (t1 - t0) / (y1 - y0))


def zero_crossings(time: FloatArray, signal: FloatArray) -> FloatArray:
    """Times where ``signal`` changes sign (linear interpolation)."""
    i = np.flatnonzero(np.sign(signal[1:]) * np.sign(signal[:-1]) < 0)
    return time[i] - signal[i] * (time[i + 1] - time[i]) / (signal[i + 1] - signal[i])


def window_mean(result: SimulationResult, channel: str, centre: float, half_width: float) -> float:
    """Mean of ``channel`` over [centre − half_width, centre + half_width] (a plateau value)."""
    t = result.time
    inside = (t >= centre - half_width) & (t <= centre + half_width)
    return float(np.mean(result[channel][inside]))


def cosine_ramp(total: float, duration: float, *, points: int = 16, hold: float = 100.0) -> Profile:
    """A smooth position profile 0 → ``total`` over ``duration``: x(t) = total·(1 − cos(πt/duration))/2."""
    ramp = tuple(
        (duration * k / points, total * (1.0 - math.cos(math.pi * k / points)) / 2.0) for k in range(points + 1)
    )
    return (*ramp, (hold, total))


# --------------------------------------------------------------------------- statics


def element_midpoint_of_nodes(node_md: FloatArray) -> FloatArray:
    """MD of the element whose tension each node reports (the element above; node 0: element 0)."""
    mid = 0.5 * (node_md[:-1] + node_md[1:])
    return np.concatenate([mid[:1], mid])


@pytest.mark.parametrize("fluid_ppg", [0.0, 12.0])
def test_static_vertical_string_carries_the_buoyed_weight_below(fluid_ppg: float) -> None:
    """Static hanging string, vertical (model.md §1 buoyancy): T(md) = w·(1 − ρ_f/ρ_s)·(L − md).

    5 in × 4.276 in steel pipe, 5000 ft, dry and in 12 ppg mud.  With lumped
    masses an element carries exactly the nodes' weight below it, which is the
    continuous formula at the element's midpoint (relative error ≤ 1e-9); the
    hook load is the whole buoyed weight w_b·L (1e-6).  Held
    at surface for 20 steps of 1 ms nothing moves (≤ 1 µm, tension change ≤ 1e-6).
    """
    rho_f = fluid_ppg * PPG
    scenario = make_scenario((pipe(5000.0 * FOOT, DP5_OD, DP5_ID),), fluid_density=rho_f)
    engine = Engine(scenario)
    snap = engine.snapshot()
    w_buoyed = STEEL.density * GRAVITY * area(DP5_OD, DP5_ID) * (1.0 - rho_f / STEEL.density)
    md = engine.node_md
    expected = w_buoyed * (md[-1] - element_midpoint_of_nodes(md))
    np.testing.assert_allclose(snap.tension, expected, rtol=1e-9, atol=1e-9 * expected.max())
    # The hook (the surface hold's reaction) carries the whole buoyed weight.
    assert snap.hookload == pytest.approx(w_buoyed * md[-1], rel=1e-6)

    for _ in range(20):
        engine.step(1e-3, SurfaceCommand())
    later = engine.snapshot()
    assert np.max(np.abs(later.displacement)) < 1e-6
    assert np.max(np.abs(later.tension - snap.tension)) < 1e-6 * snap.hookload


def test_static_slant_string_carries_the_along_hole_weight_below() -> None:
    """Static hanging string in a slant well, no friction: T(md) = ∫_md^L w_b·cos I(s) ds.

    8000 ft of 5 in pipe, kickoff 1000 ft, build to 60° at 3000 ft.  The
    integral is taken on a fine grid of the well path's inclination; the model's
    lumped tension must match within 1e-3 of the hookload, at t = 0 and after
    20 held steps (nothing moves, ≤ 1 µm).
    """
    scenario = make_scenario(
        (pipe(8000.0 * FOOT, DP5_OD, DP5_ID),),
        shape=WellShape.SLANT,
        well={"kickoff": 1000.0 * FOOT, "inclination": math.radians(60.0), "build_end": 3000.0 * FOOT},
    )
    engine = Engine(scenario)
    snap = engine.snapshot()
    w = STEEL.density * GRAVITY * area(DP5_OD, DP5_ID)
    path = WellPath.from_spec(scenario.well)
    length = float(engine.node_md[-1])
    s = np.linspace(0.0, length, 400_001)
    integrand = w * np.cos(path.inclination(s))
    from_top = np.concatenate([[0.0], np.cumsum(0.5 * (integrand[1:] + integrand[:-1]) * np.diff(s))])
    expected = from_top[-1] - np.interp(element_midpoint_of_nodes(engine.node_md), s, from_top)
    scale = float(from_top[-1])
    np.testing.assert_allclose(snap.tension, expected, atol=1e-3 * scale)
    # The vertical weight is larger than the along-hole one: the test can tell them apart.
    assert w * length - scale > 0.1 * scale

    for _ in range(20):
        engine.step(1e-3, SurfaceCommand())
    later = engine.snapshot()
    assert np.max(np.abs(later.displacement)) < 1e-6
    np.testing.assert_allclose(later.tension, expected, atol=1e-3 * scale)


# --------------------------------------------------------------------------- waves


@pytest.mark.parametrize("scheme", list(SCHEMES))
@pytest.mark.parametrize("element_length", [50.0 * FOOT, 25.0 * FOOT])
def test_wave_speeds_of_a_free_steel_bar(scheme: SchemeName, element_length: float) -> None:
    """Free bar, axial and torsional wave speeds: a step reaches depth D at t = D/C.

    8000 ft of 5 in pipe hanging free, picked up at 60 ft/min and turned at 60 RPM
    from rest at t = 0.  A probe at D = 6000 ft sees the tension step (half of
    its plateau) at D/C with C = sqrt(E/ρ) ≈ 16,850 ft/s, and the torque step at
    D/C_s with C_s = sqrt(G/ρ) ≈ 10,450 ft/s, each within 2 %.  The plateaus are
    Z·V and ρJ·C_s·ω within 3 %.
    """
    assert AXIAL_WAVE_SPEED / FOOT == pytest.approx(16850.0, rel=2e-3)
    assert SHEAR_WAVE_SPEED / FOOT == pytest.approx(10450.0, rel=2e-3)
    speed, omega = 60.0 * FT_PER_MIN, 60.0 * RPM
    scenario = make_scenario(
        (pipe(8000.0 * FOOT, DP5_OD, DP5_ID),),
        element_length=element_length,
        scheme=scheme,
        duration=0.85,
        output_interval=1e-3,
        surface=SurfaceSpec(velocity=steady_velocity(-speed, 1.0), rotary_speed=steady_velocity(omega, 1.0)),
        probes=(("probe", 6000.0 * FOOT),),
    )
    result = simulate(scenario)
    depth = result.probe_md["probe"]
    t = result.time
    tension = result["probe.tension"] - result["probe.tension"][0]
    torque = result["probe.torque"]

    force_step = area(DP5_OD, DP5_ID) * math.sqrt(STEEL.youngs_modulus * STEEL.density) * speed
    torque_step = STEEL.density * polar_moment(DP5_OD, DP5_ID) * SHEAR_WAVE_SPEED * omega
    # Axial plateau between arrival (0.36 s) and the free-end reflection's return (0.59 s).
    assert window_mean(result, "probe.tension", 0.45, 0.02) - result["probe.tension"][0] == pytest.approx(
        force_step, rel=0.03
    )
    # Torsional plateau between arrival (0.57 s) and the reflection's return (0.96 s).
    assert window_mean(result, "probe.torque", 0.8, 0.02) == pytest.approx(torque_step, rel=0.03)
    assert crossing_time(t, tension, 0.5 * force_step) == pytest.approx(depth / AXIAL_WAVE_SPEED, rel=0.02)
    assert crossing_time(t, torque, 0.5 * torque_step) == pytest.approx(depth / SHEAR_WAVE_SPEED, rel=0.02)


@pytest.mark.parametrize("scheme", list(SCHEMES))
@pytest.mark.parametrize(("element_length", "dt"), [(50.0 * FOOT, 1e-3), (25.0 * FOOT, 0.5e-3)])
def test_reflection_at_a_change_of_pipe_size(scheme: SchemeName, element_length: float, dt: float) -> None:
    """Reflection at a section change: transmitted force factor 2·Z2/(Z1 + Z2), reflected (Z2 − Z1)/(Z1 + Z2).

    6000 ft of 5 in × 4.276 in over 4000 ft of 3.5 in × 2.764 in (as
    ``two_pipe_pickup_stuck_bit.yaml``), stuck bottom, picked up at 60 ft/min
    from rest.  Z = A·sqrt(E·ρ), so Z2/Z1 = A2/A1 ≈ 0.69 and 2·Z2/(Z1+Z2) ≈ 0.81.
    Incident ΔF1 = Z1·V seen at 3000 ft (0.18–0.53 s); after the reflection
    from the change passes it (0.53–0.89 s) it reads ΔF1·2Z2/(Z1+Z2); at 7000 ft,
    below the change, the transmitted step (0.42–0.77 s) is ΔF1·2Z2/(Z1+Z2).
    Plateau means over ±30 ms within 3 % (the reflected part within 3 % of itself).
    """
    speed = 60.0 * FT_PER_MIN
    z1 = area(DP5_OD, DP5_ID) * math.sqrt(STEEL.youngs_modulus * STEEL.density)
    z2 = area(DP35_OD, DP35_ID) * math.sqrt(STEEL.youngs_modulus * STEEL.density)
    incident = z1 * speed
    transmitted = 2.0 * z2 / (z1 + z2)
    reflected = (z2 - z1) / (z1 + z2)
    scenario = make_scenario(
        (pipe(6000.0 * FOOT, DP5_OD, DP5_ID), pipe(4000.0 * FOOT, DP35_OD, DP35_ID)),
        element_length=element_length,
        dt=dt,
        scheme=scheme,
        duration=0.7,
        bottom=BottomSpec(condition=BottomCondition.STUCK),
        surface=SurfaceSpec(velocity=steady_velocity(-speed, 1.0)),
        probes=(("above", 3000.0 * FOOT), ("below", 7000.0 * FOOT)),
    )
    result = simulate(scenario)
    above0 = result["above.tension"][0]
    below0 = result["below.tension"][0]
    first = window_mean(result, "above.tension", 0.36, 0.03) - above0
    after = window_mean(result, "above.tension", 0.62, 0.03) - above0
    below = window_mean(result, "below.tension", 0.65, 0.03) - below0
    assert first == pytest.approx(incident, rel=0.03)
    assert after == pytest.approx(transmitted * incident, rel=0.03)
    assert after - first == pytest.approx(reflected * incident, rel=0.03)
    assert below == pytest.approx(transmitted * incident, rel=0.03)


# --------------------------------------------------------------------------- vibration


def tip_mass_frequency_root(mass_ratio: float) -> float:
    """β of the first mode of a fixed-free bar with a tip mass: β·tan β = m_bar/M (β = ωL/C)."""
    return float(brentq(lambda b: b * math.tan(b) - mass_ratio, 1e-9, math.pi / 2.0 - 1e-12))


@pytest.mark.parametrize("scheme", list(SCHEMES))
@pytest.mark.parametrize("element_length", [50.0 * FOOT, 25.0 * FOOT])
@pytest.mark.parametrize("tool", [False, True], ids=["bare", "tip_mass"])
def test_first_mode_period_of_a_hanging_cable(scheme: SchemeName, element_length: float, tool: bool) -> None:
    """First-mode period of a fixed-free cable, with and without a bottom mass (textbook bar vibration).

    5000 ft of the reference cable, surface held (fixed), bottom free.  Bare:
    T1 = 4L/C (≈ 1.75 s).  With a 770 lb, 30 ft tool (rigid next to the cable)
    as tip mass M: ω = β·C/L with β·tan β = m'L/M (≈ 2.08, β ≈ 1.089), so
    T1 = 2πL/(βC) (≈ 2.53 s).  The surface is moved 0.5 ft up along a smooth
    cosine ramp over T1/4 and then held; the bottom then oscillates freely about
    its new rest position.  The period from its zero crossings over three
    cycles matches within 2 %.
    """
    length = 5000.0 * FOOT
    string: tuple[Section, ...] = (cable(length),)
    if tool:
        string = (*string, tube(SectionKind.TOOL, 30.0 * FOOT, TOOL_OD, TOOL_ID, weight=770.0 * LBF))
        beta = tip_mass_frequency_root(CABLE_MASS_PER_LENGTH * length / (770.0 * LBF / GRAVITY))
        assert beta == pytest.approx(1.089, abs=2e-3)
        period = 2.0 * math.pi * length / (beta * CABLE_WAVE_SPEED)
    else:
        period = 4.0 * length / CABLE_WAVE_SPEED
    lift = -0.5 * FOOT
    ramp = period / 4.0
    scenario = make_scenario(
        string,
        depth=length + 100.0 * FOOT,
        element_length=element_length,
        scheme=scheme,
        duration=ramp + 3.2 * period,
        output_interval=1e-3,
        surface=SurfaceSpec(position=cosine_ramp(lift, ramp)),
    )
    result = simulate(scenario)
    free = result.time > ramp
    crossings = zero_crossings(result.time[free], result["bottom.displacement"][free] - lift)
    assert crossings.size >= 6
    measured = 2.0 * (crossings[-1] - crossings[0]) / (crossings.size - 1)
    assert measured == pytest.approx(period, rel=0.02)


# --------------------------------------------------------------------------- top drive


@pytest.mark.parametrize("scheme", list(SCHEMES))
def test_top_drive_stalls_at_its_torque_limit_and_recovers(scheme: SchemeName) -> None:
    """Top-drive torque limit (model.md §5), ``topdrive_stall_vertical.yaml`` with the bit released at 5 s.

    5 in drill pipe, 10,000 ft, 100 RPM, 7000 ft·lbf limit; the bit sticks at
    0.5 s.  Wave theory: ΔT = ρJ·C_s·ω ≈ 0.327 of the limit; the bit sees ΔT,
    the surface 2ΔT, the bit 3ΔT, then the surface would need 4ΔT > limit.  So:
    |surface torque| (what the top drive applies; the top element's torque
    differs from it by node 0's inertia J₀·α₀) never exceeds the limit (1e-6),
    reaches it, and the top
    drive stalls: with the string behind the wave at rest under 3ΔT, the
    surface turns at ω·(T_lim − 3ΔT)/ΔT (≈ 5.5 RPM) — within 2 RPM, well below
    the command.  After the bit releases, the top drive returns to speed control
    and 100 RPM.
    """
    base = example("topdrive_stall_vertical")
    release = 5.0
    scenario = replace(base, bottom=replace(base.bottom, bit_stick=BitStick(at=0.5, release_at=release)))
    scenario = with_solver(scenario, duration=7.0, output_interval=1e-3, scheme=scheme)
    limit = scenario.surface.torque_limit
    assert limit is not None
    result = simulate(scenario)
    t = result.time
    torque = result["surface_torque"]
    rpm = result["surface.rpm"]

    assert np.max(np.abs(torque)) <= limit * (1.0 + 1e-6)
    assert np.max(np.abs(torque)) >= limit * (1.0 - 1e-3)

    events = [(e.time, e.kind) for e in result.events]
    limited = [time for time, kind in events if kind == "torque_limit"]
    back = [time for time, kind in events if kind == "speed_control" and time > release]
    assert limited and back, f"expected a torque-limit stall and a return to speed control: {events}"
    t_limit = limited[0]
    # Four wave transits of 10,000 ft at C_s after the stick at 0.5 s.
    transit = base.string[0].length / SHEAR_WAVE_SPEED
    assert t_limit == pytest.approx(0.5 + 3.0 * transit, abs=0.05)
    # Speed control: the command, to the compliance of the hold spring (K_hold = 1e6·k).
    assert np.all(np.abs(rpm[(t > 0.0) & (t < t_limit)] - 100.0) < 1e-3)

    omega = 100.0 * RPM
    drill_pipe = base.string[0]
    step = STEEL.density * polar_moment(drill_pipe.od, drill_pipe.id) * SHEAR_WAVE_SPEED * omega
    assert 3.0 * step < limit < 4.0 * step  # the wave sequence above: the limit falls in the fourth step
    stall_rpm = 100.0 * (limit - 3.0 * step) / step
    stall = (t > t_limit + 0.3) & (t < t_limit + 1.5)
    assert np.all(rpm[stall] < 50.0)
    assert float(np.mean(rpm[stall])) == pytest.approx(stall_rpm, abs=2.0)
    assert np.all(np.abs(torque[stall]) >= limit * (1.0 - 1e-3))

    # Back in speed control for good (the release may swing it through the limit once more).
    assert max(limited) < back[-1]
    after = t > back[-1] + 0.005
    assert np.all(np.abs(rpm[after] - 100.0) < 1e-3)
    assert np.all(np.abs(torque[after]) <= limit * (1.0 + 1e-6))


# --------------------------------------------------------------------------- bottom conditions


def test_stuck_bottom_holds_while_the_reaction_builds() -> None:
    """Stuck bottom (model.md §5): the bottom node stays put (≤ 1 µm) while its reaction builds to 2ΔF.

    5000 ft of reference cable picked up at 300 ft/min against a stuck bottom:
    the reaction (bottom tension change) is 0 before L/C and 2·(w/g)·V·C after (3 %).
    """
    length = 5000.0 * FOOT
    speed = 300.0 * FT_PER_MIN
    scenario = make_scenario(
        (cable(length),),
        duration=1.5,
        bottom=BottomSpec(condition=BottomCondition.STUCK),
        surface=SurfaceSpec(velocity=steady_velocity(-speed, 2.0)),
    )
    result = simulate(scenario)
    travel = length / CABLE_WAVE_SPEED
    reaction = result["bottom.tension"] - result["bottom.tension"][0]
    step = CABLE_MASS_PER_LENGTH * speed * CABLE_WAVE_SPEED
    assert np.max(np.abs(result["bottom.displacement"])) < 1e-6
    assert np.max(np.abs(reaction[result.time < 0.9 * travel])) < 0.03 * step
    assert window_mean(result, "bottom.tension", 2.0 * travel, 0.1) - result["bottom.tension"][0] == pytest.approx(
        2.0 * step, rel=0.03
    )


@pytest.mark.parametrize("scheme", list(SCHEMES))
def test_stuck_until_bottom_releases_at_its_force(scheme: SchemeName) -> None:
    """``stuck_until`` bottom (model.md §5): held until its reaction exceeds release_force, then free.

    5000 ft of reference cable, release force 800 lbf; the surface velocity
    ramps linearly 0 → 300 ft/min over 2 s (v(t) = a·t).  Wave theory for a
    bar driven at the top and fixed at the bottom: the bottom reaction is
    F_b(t) = 2·Z·Σ_k v(t − (2k+1)·L/C) (Z = (w/g)·C), so release happens at the
    root t* of F_b(t*) = F_release (≈ 1.58 s) — within 1 %.  Before it the bottom
    does not move (≤ 1 µm); the bottom tension never exceeds the release force by
    more than one step's rise; afterwards the bottom moves up.
    """
    length = 5000.0 * FOOT
    release = 800.0 * LBF
    v_max, ramp = 300.0 * FT_PER_MIN, 2.0
    scenario = make_scenario(
        (cable(length),),
        depth=6000.0 * FOOT,
        scheme=scheme,
        duration=2.5,
        output_interval=1e-3,
        bottom=BottomSpec(condition=BottomCondition.STUCK_UNTIL, release_force=release),
        surface=SurfaceSpec(velocity=((0.0, 0.0), (ramp, -v_max), (10.0, -v_max))),
    )
    result = simulate(scenario)
    travel = length / CABLE_WAVE_SPEED
    impedance = CABLE_MASS_PER_LENGTH * CABLE_WAVE_SPEED

    def bottom_reaction(t: float) -> float:
        delays = t - (2 * np.arange(10) + 1) * travel
        v = np.clip(delays, 0.0, ramp) * v_max / ramp
        return float(2.0 * impedance * np.sum(v))

    expected = brentq(lambda t: bottom_reaction(t) - release, travel, ramp)
    events = [e.time for e in result.events if e.kind == "bottom_release"]
    assert len(events) == 1
    t_release = events[0]
    assert t_release == pytest.approx(expected, rel=0.01)

    t = result.time
    reaction = result["bottom.tension"] - result["bottom.tension"][0]
    held = t < t_release - 1e-9
    assert np.max(np.abs(result["bottom.displacement"][held])) < 1e-6
    rise_per_step = float(np.max(np.diff(reaction[held])))
    assert np.max(reaction) <= release + rise_per_step
    assert reaction[held][-1] >= release - rise_per_step
    assert result["bottom.displacement"][-1] < -0.1


@pytest.mark.parametrize("scheme", list(SCHEMES))
@pytest.mark.parametrize("stiffness_ratio", [0.5, 2.0])
def test_spring_bottom_static_stiffness_in_series(scheme: SchemeName, stiffness_ratio: float) -> None:
    """``spring`` bottom (model.md §5): cable and formation spring in series, F = k_s·k_c/(k_s + k_c)·x.

    5000 ft of reference cable (k_c = EA/L = 1/(s·L)) on a bottom spring
    k_s = 0.5 or 2 × k_c.  The surface is pulled up x = 2 ft along a smooth
    3 s ramp and held; light viscous damping (2 N·s/m² per length) lets the
    string come to rest.  The bottom force (tension change) averaged over
    the last 2 s equals k_series·x and the bottom moves x·k_c/(k_s + k_c), both
    within 2 %.
    """
    length = 5000.0 * FOOT
    k_cable = 1.0 / (CABLE_STRETCH * length)
    k_spring = stiffness_ratio * k_cable
    k_series = k_spring * k_cable / (k_spring + k_cable)
    lift = -2.0 * FOOT
    scenario = make_scenario(
        (cable(length),),
        depth=6000.0 * FOOT,
        scheme=scheme,
        duration=6.0,
        bottom=BottomSpec(condition=BottomCondition.SPRING, stiffness=k_spring),
        damping=DampingSpec(viscous=2.0),
        surface=SurfaceSpec(position=cosine_ramp(lift, 3.0)),
    )
    result = simulate(scenario)
    force = window_mean(result, "bottom.tension", 5.0, 1.0) - result["bottom.tension"][0]
    assert force == pytest.approx(k_series * abs(lift), rel=0.02)
    moved = window_mean(result, "bottom.displacement", 5.0, 1.0)
    assert moved == pytest.approx(lift * k_cable / (k_spring + k_cable), rel=0.02)


# --------------------------------------------------------------------------- jar


@pytest.mark.parametrize("scheme", list(SCHEMES))
def test_jar_fires_strikes_and_recocks(scheme: SchemeName) -> None:
    """Jar (model.md §5) on 1000 ft of cable: 770 lb tool, jar (6 in stroke, up-release 1500 lbf), stuck fish.

    Picked up at 60 ft/min until after the jar fires, then slacked off at
    30 ft/min (light viscous damping, 5 N·s/m², so the tool's ringing after the
    blow decays).  Expected: the jar fires in the step where its tension first
    exceeds up_release; while firing the mandrel travels freely (jar force 0)
    from 0 to the full stroke; at the stroke the hammer hits (state ``open``)
    and the jar force spikes far above the release force (> 5×); slacking
    off closes the jar and re-cocks it (``latched``), as it is at the end.
    """
    up_release = 1500.0 * LBF
    stroke = 6.0 * INCH
    speed = 60.0 * FT_PER_MIN
    string = (
        cable(1000.0 * FOOT, name="cable"),
        tube(SectionKind.TOOL, 30.0 * FOOT, TOOL_OD, TOOL_ID, weight=770.0 * LBF, name="toolstring"),
        tube(SectionKind.JAR, 6.0 * FOOT, TOOL_OD, TOOL_ID, stroke=stroke, up_release=up_release, name="jar"),
        tube(SectionKind.FISH, 10.0 * FOOT, TOOL_OD, TOOL_ID, weight=220.0 * LBF, name="fish"),
    )
    scenario = make_scenario(
        string,
        depth=2000.0 * FOOT,
        scheme=scheme,
        duration=6.0,
        output_interval=1e-3,
        bottom=BottomSpec(condition=BottomCondition.STUCK),
        damping=DampingSpec(viscous=5.0),
        surface=SurfaceSpec(velocity=((0.0, -speed), (1.6, -speed), (1.8, 0.5 * speed), (10.0, 0.5 * speed))),
    )
    result = simulate(scenario)
    t = result.time
    state = result["jar.state"]
    force = result["jar.force"]
    position = result["jar.position"]

    jar_events = [(e.time, e.kind) for e in result.events if e.kind.startswith("jar_")]
    kinds = [kind for _, kind in jar_events]
    assert kinds[:3] == ["jar_firing", "jar_open", "jar_latched"], jar_events
    t_fire, t_open, t_latch = (time for time, _ in jar_events[:3])
    assert state[0] == "latched" and state[-1] == "latched"

    # Fires in the step where the jar tension first exceeds up_release.
    first_above = int(np.flatnonzero(force > up_release)[0])
    assert t[first_above] == pytest.approx(t_fire, abs=1e-9)
    assert np.all(state[t < t_fire - 1e-9] == "latched")

    # Free travel: force 0 (after the firing step itself), position 0 → stroke, monotonic.
    travel = (t > t_fire + 1e-9) & (t < t_open - 1e-9)
    assert travel.sum() > 10
    assert np.all(state[travel] == "firing")
    assert np.max(np.abs(force[travel])) <= 1e-6 * up_release
    assert np.all(np.diff(position[travel]) >= -1e-12)
    assert position[travel][0] < 0.1 * stroke
    assert float(np.max(position)) == pytest.approx(stroke, rel=1e-9)
    i_open = int(np.flatnonzero(t >= t_open - 1e-9)[0])
    assert state[i_open] == "open"
    assert position[i_open] == pytest.approx(stroke, rel=1e-9)

    # The blow: a tension spike at the jar within 20 ms of the impact.
    blow = (t >= t_open - 1e-9) & (t < t_open + 0.02)
    assert float(np.max(force[blow])) > 5.0 * up_release

    # Re-cocked by the slack-off, at latch position 0.
    assert t_latch > 1.8
    after = int(np.flatnonzero(t >= t_latch - 1e-9)[0])
    assert state[after] == "latched"
    assert position[after] == 0.0


# --------------------------------------------------------------------------- determinism


def test_identical_runs_give_bit_identical_channels() -> None:
    """Determinism (model.md §4): the same inputs give bit-identical outputs, stick-slip included.

    ``wireline_yoyo_slant_stick_slip.yaml`` (friction, stick-slip) for 2 s, run twice.
    """
    scenario = with_solver(example("wireline_yoyo_slant_stick_slip"), duration=2.0)
    first = simulate(scenario)
    second = simulate(scenario)
    assert first.channels.keys() == second.channels.keys()
    assert np.array_equal(first.time, second.time)
    for name, values in first.channels.items():
        assert np.array_equal(values, second.channels[name]), name
    assert np.max(first["stuck_nodes"]) > 0


@pytest.mark.parametrize("beta", [0.0, 0.002])
def test_jar_free_travel_is_not_held_by_stiffness_proportional_damping(beta: float) -> None:
    """B = β·K must not include the jar's steel stiffness: in free travel the jar is a slider
    (model.md §5), so with β > 0 it still strokes open within a fraction of a second of firing
    (a dashpot of β·k_jar would hold it shut: the bug this guards against)."""
    from athena_ros.scenario import load_scenario

    base = load_scenario("config/bags/jarring_stuck_fish.yaml")  # the fish stuck from t = 0: the jar fires at ~8.7 s
    scenario = replace(
        base, damping=DampingSpec(stiffness_proportional=beta), solver=replace(base.solver, duration=10.0)
    )
    result = simulate(scenario)
    state = result["jar.state"]
    fired = np.flatnonzero(state == "firing")
    opened = np.flatnonzero(state == "open")
    assert fired.size and opened.size
    assert result.time[opened[0]] - result.time[fired[0]] < 0.5
