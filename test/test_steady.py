"""Steady-state soft-string torque and drag (athena_ros.model.steady) against closed-form cases.

Pipe 3½" × 2.992" steel (model.md §7) in a 6" hole unless a test says otherwise.
"""

from __future__ import annotations

import csv
import json
import math
from dataclasses import replace
from pathlib import Path
from typing import Any

import numpy as np
import pytest

from athena_ros import outdir
from athena_ros.errors import InputError
from athena_ros.model import si
from athena_ros.model.config import (
    GRAVITY,
    STEEL,
    BottomSpec,
    FrictionSpec,
    Scenario,
    Section,
    SectionKind,
    SolverSpec,
    WellShape,
    WellSpec,
)
from athena_ros.model.contact import BucklingState
from athena_ros.model.mesh import build_mesh
from athena_ros.model.steady import (
    DEFAULT_ROTARY_SPEED,
    DEFAULT_TRIP_SPEED,
    Operation,
    bottom_of_string,
    broomstick,
    solve_steady,
    steady_for_motion,
    steady_model,
)
from athena_ros.steady_output import main, run_steady, steady_columns, write_steady
from athena_ros.units import OUTPUT_UNITS, Quantity, UnitSystem

OD, ID, HOLE = 3.5 * si.INCH, 2.992 * si.INCH, 6.0 * si.INCH
AREA = math.pi * (OD**2 - ID**2) / 4.0
EI = STEEL.youngs_modulus * math.pi * (OD**4 - ID**4) / 64.0
CLEARANCE = (HOLE - OD) / 2.0


def weight_per_length(fluid_density: float = 0.0) -> float:
    """Buoyed weight per length of the pipe, w = (ρ_steel − ρ_f)·g·A (N/m)."""
    return (STEEL.density - fluid_density) * GRAVITY * AREA


def pipe(length: float) -> Section:
    return Section(kind=SectionKind.PIPE, length=length, od=OD, id=ID)


def straight_hole(inclination: float, depth: float, *, fluid_density: float = 0.0) -> WellSpec:
    """A straight hole at ``inclination`` (rad) from the surface down."""
    return WellSpec(shape=WellShape.SURVEY, depth=depth, hole_diameter=HOLE, fluid_density=fluid_density,
                    stations=((0.0, inclination, 0.0), (depth, inclination, 0.0)))


def scenario(well: WellSpec, string: tuple[Section, ...], element_length: float,
             friction: float | None = None) -> Scenario:
    return Scenario(
        name="steady test",
        well=well,
        string=string,
        solver=SolverSpec(element_length=element_length, dt=1e-3, duration=1.0),
        friction=None if friction is None else FrictionSpec(dynamic=friction),
    )


@pytest.mark.parametrize("element_length", [10.0, 30.0])
@pytest.mark.parametrize(("operation", "sign"), [(Operation.TRIP_OUT, 1.0), (Operation.TRIP_IN, -1.0)])
def test_straight_inclined_hole(element_length: float, operation: Operation, sign: float) -> None:
    """Straight hole at θ = 60°, μ = 0.3, 12 ppg-ish fluid, a pull F0 at the bottom:
    F(s) = F0 + w·(L − s)·(cos θ ± μ·sin θ), hook load F0 + w·L·(cos θ ± μ sin θ) (+ out, − in).

    The normal force w·sin θ does not depend on the tension, so the soft-string sum is
    exact at any mesh: the element tensions are F(s) at their midpoints.
    """
    theta, length, f0, mu, fluid = math.radians(60.0), 3000.0, 20e3, 0.3, 1400.0
    case = scenario(straight_hole(theta, length, fluid_density=fluid), (pipe(length),), element_length, mu)
    result = solve_steady(case, operation)
    w = weight_per_length(fluid)
    gradient = w * (math.cos(theta) + sign * mu * math.sin(theta))
    assert result.hookload == pytest.approx(length * gradient, rel=1e-9)
    pulled = solve_steady(case, operation, bottom_tension=f0)
    assert pulled.hookload == pytest.approx(f0 + length * gradient, rel=1e-9)
    mid = 0.5 * (pulled.node_md[:-1] + pulled.node_md[1:])
    np.testing.assert_allclose(pulled.element_tension, f0 + (length - mid) * gradient, rtol=1e-9)
    np.testing.assert_allclose(pulled.normal_force[1:-1], w * math.sin(theta) * element_length, rtol=1e-9)
    assert pulled.tension[0] == pulled.element_tension[0] and pulled.tension[1] == pulled.element_tension[0]


@pytest.mark.parametrize("element_length", [10.0, 25.0])
def test_horizontal_drag_and_rotating_torque(element_length: float) -> None:
    """Horizontal hole, length L: tripping drag ±μ·w·L; rotating off bottom (no axial motion)
    gives no drag and a surface torque μ·w·r·L (r = OD/2)."""
    length, mu = 2000.0, 0.25
    case = scenario(straight_hole(math.pi / 2.0, length), (pipe(length),), element_length, mu)
    w, drag = weight_per_length(), mu * weight_per_length() * length
    assert solve_steady(case, Operation.TRIP_OUT).hookload == pytest.approx(drag, rel=1e-9)
    pushed = solve_steady(case, Operation.TRIP_IN, bottom_tension=2.0 * drag)  # stays in tension
    assert pushed.hookload == pytest.approx(drag, rel=1e-9)
    rotating = solve_steady(case, Operation.ROTATE_OFF_BOTTOM, bottom_tension=5e3)
    assert rotating.hookload == pytest.approx(5e3, rel=1e-9)
    assert rotating.surface_torque == pytest.approx(mu * w * (OD / 2.0) * length, rel=1e-9)
    assert rotating.rotary_speed == DEFAULT_ROTARY_SPEED and rotating.axial_speed == 0.0
    mid = 0.5 * (rotating.node_md[:-1] + rotating.node_md[1:])
    np.testing.assert_allclose(rotating.element_torque, mu * w * (OD / 2.0) * (length - mid), rtol=1e-9)


def _arc_case(element_length: float) -> tuple[Scenario, float]:
    """A weightless pipe (fluid as dense as steel) exactly filling a 90° build of radius 318 m."""
    build_end = 500.0
    well = WellSpec(shape=WellShape.L_SHAPE, depth=700.0, hole_diameter=HOLE, kickoff=0.0,
                    build_end=build_end, fluid_density=STEEL.density)
    return scenario(well, (pipe(build_end),), element_length, 0.3), math.pi / 2.0


def test_capstan_around_an_arc() -> None:
    """Weightless string around a 90° arc pulled with F1 at its bottom end: F2 = F1·e^(±μ·Δφ)
    (+ pulling out, − running in).  The node tension is the element above the node, so the
    discrete product Π 1/(1 ∓ μ|Δt̂_i|) converges at first order: within 0.5% at 10 m elements,
    and halving the element halves the error."""
    f1 = 50e3
    errors = []
    for element_length in (10.0, 5.0):
        case, turn = _arc_case(element_length)
        out = solve_steady(case, Operation.TRIP_OUT, bottom_tension=f1)
        into = solve_steady(case, Operation.TRIP_IN, bottom_tension=f1)
        exact_out, exact_in = f1 * math.exp(0.3 * turn), f1 * math.exp(-0.3 * turn)
        assert out.hookload == pytest.approx(exact_out, rel=5e-3)
        assert into.hookload == pytest.approx(exact_in, rel=5e-3)
        errors.append(abs(out.hookload / exact_out - 1.0))
    assert 1.7 < errors[0] / errors[1] < 2.3


def test_vertical_hookload_is_the_buoyed_weight_whatever_the_friction() -> None:
    """Vertical well, pipe and a 770 lb tool in 10 ppg mud: no normal force, so the hook load is
    the buoyed weight w_air·(1 − ρ_f/ρ_steel)·L + tool for every operation and friction."""
    fluid = 10.0 * si.POUND_MASS / (231.0 * si.INCH**3)
    tool_weight = 770.0 * si.POUND_FORCE
    tool = Section(kind=SectionKind.TOOL, length=9.0, od=OD, id=ID, weight=tool_weight)
    well = WellSpec(shape=WellShape.VERTICAL, depth=3000.0, hole_diameter=HOLE, fluid_density=fluid)
    tool_buoyed = tool_weight - fluid * GRAVITY * AREA * 9.0
    expected = weight_per_length(0.0) * (1.0 - fluid / STEEL.density) * 2991.0 + tool_buoyed
    for element_length in (10.0, 50.0):
        case = scenario(well, (pipe(2991.0), tool), element_length)
        operations = (Operation.TRIP_IN, Operation.TRIP_OUT, Operation.ROTATE_OFF_BOTTOM)
        loads = [solve_steady(case, op, friction=mu).hookload for op in operations for mu in (0.0, 0.4)]
        np.testing.assert_allclose(loads, loads[0], rtol=1e-9)
        assert loads[0] == pytest.approx(expected, rel=1e-12)


@pytest.mark.parametrize("element_length", [10.0, 25.0])
def test_buckling_onset_at_the_dawson_paslay_load(element_length: float) -> None:
    """Pipe pushed into a horizontal hole (μ = 0.3, 20 kN on bit): the compression grows as
    F(s) = WOB + μ·w·(L − s) up to the sinusoidal (Dawson–Paslay) load F_s = 2·sqrt(EI·w·sin I/r_c)
    with I = 90°; the deepest sinusoidally buckled node is within one element of
    s* = L − (F_s − WOB)/(μ·w), and every node is buckled exactly where its compression exceeds
    F_s (helical beyond F_h = 2√2·sqrt(EI·w/r_c))."""
    length, mu, wob = 3000.0, 0.3, 20e3
    w = weight_per_length()
    f_s = 2.0 * math.sqrt(EI * w / CLEARANCE)
    assert f_s > 2.55 * (EI * w**2) ** (1.0 / 3.0)  # the inclined form governs
    case = scenario(straight_hole(math.pi / 2.0, length), (pipe(length),), element_length, mu)
    result = solve_steady(case, Operation.TRIP_IN, weight_on_bit=wob)
    valid = np.isfinite(result.tension)
    compression = -result.tension[valid]
    np.testing.assert_array_equal(result.buckling[valid] >= BucklingState.SINUSOIDAL, compression > f_s)
    np.testing.assert_array_equal(result.buckling[valid] == BucklingState.HELICAL,
                                  compression > math.sqrt(2.0) * f_s)
    onset = result.node_md[np.flatnonzero(result.buckling >= BucklingState.SINUSOIDAL).max()]
    assert abs(onset - (length - (f_s - wob) / (mu * w))) <= element_length
    below = result.node_md > onset
    np.testing.assert_array_equal(result.buckling[below], BucklingState.NONE)


def test_helical_lockup_where_the_riccati_solution_blows_up() -> None:
    """Same push as the onset test: above F_s the compression obeys dF/ds = μ(w + k·r_c·F²/(4EI)),
    k = ½ (sinusoidal) then 1 (helical), whose tan-solutions give the lockup distance from the bit
    s_lock = (F_s − WOB)/(μw) + [atan(F_h/A₂) − atan(F_s/A₂)]/(μα₂) + [π/2 − atan(F_h/A₃)]/(μα₃),
    α₂ = sqrt(w·q/2), A₂ = sqrt(2w/q), α₃ = sqrt(w·q), A₃ = sqrt(w/q), q = r_c/(4EI).
    The discrete lockup converges to it at first order: within 1.5% at 5 m, error halving."""
    length, mu, wob = 3000.0, 0.3, 20e3
    w, q = weight_per_length(), CLEARANCE / (4.0 * EI)
    f_s = 2.0 * math.sqrt(EI * w / CLEARANCE)
    f_h = math.sqrt(2.0) * f_s
    a2, big_a2, a3, big_a3 = math.sqrt(w * q / 2), math.sqrt(2 * w / q), math.sqrt(w * q), math.sqrt(w / q)
    s_lock = ((f_s - wob) / (mu * w) + (math.atan(f_h / big_a2) - math.atan(f_s / big_a2)) / (mu * a2)
              + (math.pi / 2 - math.atan(f_h / big_a3)) / (mu * a3))
    errors = []
    for element_length in (5.0, 2.5):
        case = scenario(straight_hole(math.pi / 2.0, length), (pipe(length),), element_length, mu)
        result = solve_steady(case, Operation.TRIP_IN, weight_on_bit=wob)
        assert result.lockup_md is not None and math.isnan(result.hookload)
        assert np.all(np.isnan(result.tension[result.node_md <= result.lockup_md]))
        assert np.all(np.isfinite(result.tension[result.node_md > result.lockup_md]))
        distance = length - result.lockup_md
        assert distance == pytest.approx(s_lock, rel=1.5e-2)
        errors.append(abs(distance - s_lock))
    assert 1.4 < errors[0] / errors[1] < 2.6
    free = solve_steady(case, Operation.TRIP_IN, friction=0.1, weight_on_bit=wob)
    assert free.lockup_md is None and math.isfinite(free.hookload)


def test_rotation_reduces_axial_drag() -> None:
    """Straight 60° hole, tripping out at 60 ft/min while turning at 100 RPM: the sliding velocity
    is (v_ax, ω·r), so the drag is μ·N·v_ax/|v| and the torque μ·N·r·(ω·r)/|v| with N = w·L·sin θ."""
    theta, length, mu = math.radians(60.0), 2500.0, 0.3
    case = scenario(straight_hole(theta, length), (pipe(length),), 20.0, mu)
    still = solve_steady(case, Operation.TRIP_OUT)
    turning = solve_steady(case, Operation.TRIP_OUT, rotary_speed=DEFAULT_ROTARY_SPEED)
    static = solve_steady(case, Operation.STATIC)
    w = weight_per_length()
    v, vt = DEFAULT_TRIP_SPEED, DEFAULT_ROTARY_SPEED * OD / 2.0
    share = v / math.hypot(v, vt)
    assert 0.1 < share < 0.9
    normal = w * length * math.sin(theta)
    assert static.hookload == pytest.approx(w * length * math.cos(theta), rel=1e-12)
    assert still.hookload == pytest.approx(static.hookload + mu * normal, rel=1e-9)
    assert turning.hookload == pytest.approx(static.hookload + mu * normal * share, rel=1e-9)
    drag_ratio = (turning.hookload - static.hookload) / (still.hookload - static.hookload)
    assert drag_ratio == pytest.approx(share, rel=1e-9)
    torque = mu * normal * (OD / 2.0) * vt / math.hypot(v, vt)
    assert turning.surface_torque == pytest.approx(torque, rel=1e-9)
    backwards = solve_steady(case, Operation.TRIP_OUT, rotary_speed=-DEFAULT_ROTARY_SPEED)
    assert backwards.surface_torque == pytest.approx(-turning.surface_torque, rel=1e-12)


def _curved_case(element_length: float = 10.0) -> Scenario:
    """An L-shaped well in mud with a 50 ft tool in the build: capstan, buckling and tool bending all act."""
    well = WellSpec(shape=WellShape.L_SHAPE, depth=2500.0, hole_diameter=HOLE, kickoff=300.0,
                    build_end=1300.0, fluid_density=1200.0)
    tool = Section(kind=SectionKind.TOOL, length=15.24, od=4.75 * si.INCH, id=2.0 * si.INCH)
    return scenario(well, (pipe(1000.0), tool, pipe(1184.76)), element_length, 0.25)


def test_compiled_normal_force_is_the_documented_law() -> None:
    """The compiled contact kernel (shared by the steady recursion and the dynamic model) equals a
    plain numpy transcription of contact.py's law, ``Σ_p |W_i·(Δs_p/ΔL_i)·ĝ⊥_p + T·Δt̂_p|`` over
    each node's pieces plus buckling (r_c·F²/(4EI), half when sinusoidal) and tool bending, to
    1e-12 for random tensions spanning tension, sinusoidal and helical compression."""
    model = steady_model(_curved_case())
    contact, geometry, mesh = model.contact, model.geometry, model.mesh
    assert contact.tool_bending_force.max() > 0.0
    assert np.any(np.diff(geometry.piece_offset) > 1)  # some shares hold a survey station
    rng = np.random.default_rng(7)
    finite_fh = np.where(np.isfinite(contact.helical_load), contact.helical_load, 1e5)
    tension = rng.uniform(-3.0, 1.0, mesh.n_nodes) * finite_fh
    states = contact.buckling_state(tension)
    assert np.count_nonzero(states == BucklingState.SINUSOIDAL) > 5
    assert np.count_nonzero(states == BucklingState.HELICAL) > 5

    node = geometry.piece_node
    share = np.bincount(node, weights=geometry.piece_length)
    weight = (mesh.node_buoyed_weight[node] * geometry.piece_length / share[node])[:, None]
    vector = weight * geometry.piece_gravity_normal + tension[node, None] * geometry.piece_delta_tangent
    expected = np.bincount(node, weights=np.linalg.norm(vector, axis=1))
    compression = np.maximum(-tension, 0.0)
    factor = np.where(states == BucklingState.HELICAL, 0.25, np.where(states == BucklingState.SINUSOIDAL, 0.125, 0.0))
    bending = np.where(contact.bending_stiffness > 0, contact.bending_stiffness, 1.0)
    expected += factor * contact.clearance * compression**2 / bending * mesh.node_length
    expected += contact.tool_bending_force
    np.testing.assert_allclose(contact.normal_force(tension), expected, rtol=1e-12)


@pytest.mark.parametrize(
    ("operation", "kwargs"),
    [
        (Operation.TRIP_IN, {"weight_on_bit": 30e3}),
        (Operation.TRIP_OUT, {}),
        (Operation.ROTATE_ON_BOTTOM, {"weight_on_bit": 40e3, "bit_torque": 2e3, "axial_speed": 0.01}),
    ],
)
def test_every_node_is_in_sliding_equilibrium(operation: Operation, kwargs: dict[str, Any]) -> None:
    """Curved well, buckled string: each node balances T_above − T_below − W·cos I = −μ·N·v_ax/|v| and
    M_above − M_below = μ·N·r·(ω·r)/|v|, with N = ContactModel.normal_force(node tension), to 1e-9."""
    case = _curved_case()
    model = steady_model(case)
    result = solve_steady(case, operation, model=model, **kwargs)
    assert result.lockup_md is None
    if operation is Operation.TRIP_IN:
        assert np.any(result.buckling > 0)
    mesh, mu = model.mesh, result.friction
    normal = model.contact.normal_force(result.tension)
    np.testing.assert_allclose(result.normal_force, normal, rtol=1e-14)
    slide = np.hypot(result.axial_speed, result.rotary_speed * mesh.node_radius)
    axial = -mu * normal * result.axial_speed / slide
    torque = mu * normal * mesh.node_radius * result.rotary_speed * mesh.node_radius / slide
    below = np.concatenate([result.element_tension, [-kwargs.get("weight_on_bit", 0.0)]])
    above = np.concatenate([[result.hookload], result.element_tension])
    weight = mesh.node_buoyed_weight * model.geometry.cos_inclination
    scale = np.max(np.abs(result.element_tension))
    np.testing.assert_allclose((above - below - weight - axial) / scale, 0.0, atol=1e-9)
    bit = kwargs.get("bit_torque", 0.0)
    torque_below = np.concatenate([result.element_torque, [bit]])
    torque_above = np.concatenate([[result.surface_torque], result.element_torque])
    np.testing.assert_allclose(torque_above - torque_below - torque, 0.0,
                               atol=1e-9 * max(1.0, abs(result.surface_torque)))


@pytest.mark.parametrize("element_length", [10.0, 3.0])
def test_pulling_a_compressed_string_through_the_buckling_jumps(element_length: float) -> None:
    """Horizontal hole, tripping out against a push 1.3·F_h at the bottom: the compression falls going
    up through helical, sinusoidal and none.  Every node balances T_above − T_below = μ·N exactly,
    except where the root falls on the jump of the buckling contact: there the tension sits at −F_h
    or −F_s and the friction lies between μ·N on the two sides of the jump."""
    length, mu = 3000.0, 0.3
    w = weight_per_length()
    f_s = 2.0 * math.sqrt(EI * w / CLEARANCE)
    f_h = math.sqrt(2.0) * f_s
    case = scenario(straight_hole(math.pi / 2.0, length), (pipe(length),), element_length, mu)
    model = steady_model(case)
    result = solve_steady(case, Operation.TRIP_OUT, bottom_tension=-1.3 * f_h, model=model)
    assert result.lockup_md is None and result.hookload > 0.0
    assert np.all(np.diff(result.element_tension) < 0.0)
    assert set(result.buckling.tolist()) == {0, 1, 2}
    above = np.concatenate([[result.hookload], result.element_tension])
    below = np.concatenate([result.element_tension, [-1.3 * f_h]])
    friction = above - below
    lighter = mu * model.contact.normal_force(result.tension)
    heavier = mu * model.contact.normal_force(result.tension * (1.0 + 1e-12))
    on_jump = np.abs(friction - lighter) > 1e-6 * f_s
    np.testing.assert_allclose(friction[~on_jump], lighter[~on_jump], rtol=1e-10)
    assert 1 <= np.count_nonzero(on_jump) <= 2
    jump_tension = result.tension[on_jump]
    assert np.all(np.isclose(jump_tension, -f_h, rtol=1e-9) | np.isclose(jump_tension, -f_s, rtol=1e-9))
    assert np.all(friction[on_jump] > lighter[on_jump]) and np.all(friction[on_jump] < heavier[on_jump])


def test_steady_on_a_given_mesh_keeps_its_nodes() -> None:
    """solve_steady on the dynamic model's mesh returns arrays on exactly those nodes."""
    case = _curved_case(30.0)
    mesh = build_mesh(case.string, element_length=7.0, fluid_density=case.well.fluid_density)
    result = solve_steady(case, Operation.TRIP_OUT, mesh=mesh)
    np.testing.assert_array_equal(result.node_md, mesh.node_md)
    assert result.tension.shape == result.torque.shape == result.buckling.shape == (mesh.n_nodes,)


def test_steady_start_picks_the_operation_of_the_motion() -> None:
    """steady_for_motion (the dynamic model's `initial: steady`): v < 0 is tripping out at |v|, v > 0
    tripping in, ω ≠ 0 rotating (on bottom with the scenario's bit torque, carried to the surface)."""
    case = replace(_curved_case(20.0), bottom=BottomSpec(bit_torque=1500.0))
    model = steady_model(case)
    out = steady_for_motion(case, axial_speed=-0.2, rotary_speed=0.0, model=model)
    reference = solve_steady(case, Operation.TRIP_OUT, axial_speed=0.2, model=model)
    np.testing.assert_array_equal(out.tension, reference.tension)
    assert out.operation is Operation.TRIP_OUT and out.axial_speed == -0.2
    into = steady_for_motion(case, axial_speed=0.2, rotary_speed=0.0, model=model)
    assert into.operation is Operation.TRIP_IN and into.hookload < reference.hookload
    turning = steady_for_motion(case, axial_speed=0.0, rotary_speed=-5.0, model=model)
    off = solve_steady(case, Operation.ROTATE_OFF_BOTTOM, rotary_speed=-5.0, model=model)
    assert turning.operation is Operation.ROTATE_ON_BOTTOM
    assert turning.torque[-1] - off.torque[-1] == pytest.approx(-1500.0, rel=1e-12)
    assert turning.surface_torque == pytest.approx(off.surface_torque - 1500.0, rel=1e-12)
    still = steady_for_motion(case, axial_speed=0.0, rotary_speed=0.0, model=model)
    assert still.operation is Operation.STATIC


def test_broomstick_in_a_straight_hole() -> None:
    """Straight 45° hole: at bit depth d the hook load is w·d·(cos θ ± μ sin θ) for every μ (trip
    out +, in −) and w·d·cos θ rotating; the deepest point is the full-string solve."""
    theta, length = math.radians(45.0), 2000.0
    case = scenario(straight_hole(theta, length), (pipe(length),), 20.0, 0.2)
    depths = np.array([150.0, 777.0, 2000.0])
    chart = broomstick(case, frictions=(0.0, 0.2, 0.4), bit_depths=depths)
    w = weight_per_length()
    for mu in chart.frictions:
        for operation, sign in ((Operation.TRIP_OUT, 1.0), (Operation.TRIP_IN, -1.0)):
            expected = w * depths * (math.cos(theta) + sign * mu * math.sin(theta))
            np.testing.assert_allclose(chart.curve(operation, mu), expected, rtol=1e-9)
        np.testing.assert_allclose(chart.curve(Operation.ROTATE_OFF_BOTTOM, mu), w * depths * math.cos(theta),
                                   rtol=1e-9)
    full = solve_steady(case, Operation.TRIP_IN, friction=0.4)
    assert chart.curve(Operation.TRIP_IN, 0.4)[-1] == pytest.approx(full.hookload, rel=1e-12)
    torque = chart.torque_curve(Operation.ROTATE_OFF_BOTTOM, 0.4)
    np.testing.assert_allclose(torque, 0.4 * w * depths * math.sin(theta) * OD / 2.0, rtol=1e-9)


def test_broomstick_string_keeps_its_bottom() -> None:
    """The string at bit depth d is its lowest d metres: a cut tool keeps its weight per length."""
    tool = Section(kind=SectionKind.TOOL, length=20.0, od=OD, id=ID, weight=4000.0)
    string = (pipe(1000.0), tool)
    assert bottom_of_string(string, 1020.0) == string
    cut = bottom_of_string(string, 500.0)
    assert [s.length for s in cut] == [480.0, 20.0] and cut[1] is tool
    short = bottom_of_string(string, 5.0)
    assert len(short) == 1 and short[0].length == 5.0 and short[0].weight == pytest.approx(1000.0)
    with pytest.raises(InputError):
        broomstick(scenario(straight_hole(0.0, 1020.0), string, 10.0), bit_depths=[2000.0])


def test_l_well_broomstick_opens_with_friction() -> None:
    """L-shaped well: tripping out reads heavier and tripping in lighter the higher μ (the broom opens);
    at μ = 0 all three operations read the same hook load."""
    case = _curved_case(25.0)
    chart = broomstick(case, frictions=(0.0, 0.15, 0.3), bit_depths=[800.0, 1600.0, 2200.0])
    out = np.array([chart.curve(Operation.TRIP_OUT, mu) for mu in chart.frictions])
    into = np.array([chart.curve(Operation.TRIP_IN, mu) for mu in chart.frictions])
    assert np.all(np.diff(out, axis=0) > 0.0) and np.all(np.diff(into, axis=0) < 0.0)
    np.testing.assert_allclose(chart.hookload[:, 0, :], out[0][None, :].repeat(3, axis=0), rtol=1e-12)


def test_input_errors() -> None:
    """Weight on bit off bottom, speed while static, negative friction: InputError (exit 2)."""
    case = scenario(straight_hole(0.3, 1000.0), (pipe(1000.0),), 50.0)
    with pytest.raises(InputError, match="off bottom"):
        solve_steady(case, Operation.TRIP_OUT, weight_on_bit=1e3)
    with pytest.raises(InputError, match="does not move"):
        solve_steady(case, Operation.STATIC, axial_speed=0.1)
    with pytest.raises(InputError, match="non-negative"):
        solve_steady(case, Operation.TRIP_IN, friction=-0.1)
    with pytest.raises(InputError, match="rotate_on_bottom"):
        solve_steady(case, Operation.ROTATE_OFF_BOTTOM, bit_torque=100.0)
    assert InputError("x").exit_code == 2


# --- output and CLI -------------------------------------------------------------------------------


def _read_csv(path: Path) -> tuple[list[str], list[list[str]]]:
    with path.open(newline="") as handle:
        rows = list(csv.reader(handle))
    return rows[0], rows[1:]


def test_steady_files_round_trip_in_oilfield_units(tmp_path: Path) -> None:
    """steady.csv / broomstick.csv / steady_summary.json in oilfield units read back (÷ factor) to the SI
    results; plots are written."""
    case = replace(_curved_case(50.0), friction=FrictionSpec(dynamic=0.2))
    result_set = run_steady(case, frictions=(0.1, 0.3))
    units = UnitSystem.OILFIELD
    written = write_steady(result_set, tmp_path, units)
    assert sorted(p.name for p in written) == sorted(
        ["steady.csv", "broomstick.csv", "steady_summary.json", "steady.png", "broomstick.png"])
    assert all(p.stat().st_size > 1000 for p in written)
    header, rows = _read_csv(tmp_path / "steady.csv")
    assert header[:2] == ["md_ft", "tvd_ft"] and "trip_out.tension_lbf" in header
    assert header == [name for name, _ in steady_columns(result_set, units)]
    lbf = OUTPUT_UNITS[units][Quantity.FORCE].factor
    trip_out = next(r for r in result_set.results if r.operation is Operation.TRIP_OUT)
    column = header.index("trip_out.tension_lbf")
    np.testing.assert_allclose([float(r[column]) / lbf for r in rows], trip_out.tension, rtol=1e-8)
    buckling = header.index("trip_in.buckling")
    trip_in = next(r for r in result_set.results if r.operation is Operation.TRIP_IN)
    assert [int(r[buckling]) for r in rows] == trip_in.buckling.tolist()
    header, rows = _read_csv(tmp_path / "broomstick.csv")
    assert header == ["operation", "friction", "bit_depth_ft", "hookload_lbf", "surface_torque_ftlbf", "locked"]
    assert {r[5] for r in rows} == {"0"}
    assert len(rows) == 3 * 2 * result_set.broomstick.bit_depth.size
    picked = [float(r[3]) / lbf for r in rows if r[0] == "trip_out" and r[1] == "0.3"]
    np.testing.assert_allclose(picked, result_set.broomstick.curve(Operation.TRIP_OUT, 0.3), rtol=1e-8)
    summary = json.loads((tmp_path / "steady_summary.json").read_text())
    assert summary["friction"] == 0.2 and summary["broomstick"]["frictions"] == [0.1, 0.3]
    hookload = summary["operations"]["trip_out"]["hookload_lbf"]
    assert hookload == pytest.approx(trip_out.hookload * lbf, rel=1e-12)
    assert summary["operations"]["rotate_off_bottom"]["rpm"] == pytest.approx(100.0, rel=1e-12)


_YAML = """
name: steady cli
well: {shape: l_shape, depth: "6000 ft", kickoff: "1500 ft", build_end: "3000 ft", hole_diameter: "6 in",
       fluid_density: "9 ppg"}
string:
  - pipe: {length: "5950 ft", od: "3.5 in", id: "2.992 in"}
  - tool: {length: "50 ft", od: "4.75 in", id: "2 in", weight: "3000 lb"}
bottom: {bit_torque: "1500 ft*lbf"}
friction: {dynamic: 0.25}
solver: {element_length: "50 ft", dt: "1 ms", duration: "1 s"}
"""


def test_cli_writes_the_steady_files(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    """`athena steady SCENARIO --out DIR --units oilfield --friction 0.1,0.3 --no-plots`: exit 0 and
    the files; rotate_on_bottom (bit torque) carries the bit torque to the surface."""
    path = tmp_path / "case.yaml"
    path.write_text(_YAML)
    out = tmp_path / "out"
    rc = main([str(path), "--out", str(out), "--units", "oilfield", "--friction", "0.1,0.3", "--no-plots",
               "--weight-on-bit", "10000 lbf"])
    assert rc == 0
    written = sorted(p.name for p in out.iterdir() if p.name != outdir.MARKER)  # the marker: athena_ros/outdir.py
    assert written == ["broomstick.csv", "steady.csv", "steady_summary.json"]
    summary = json.loads((out / "steady_summary.json").read_text())
    on_bottom = summary["operations"]["rotate_on_bottom"]
    off_bottom = summary["operations"]["rotate_off_bottom"]
    assert on_bottom["surface_torque_ftlbf"] > off_bottom["surface_torque_ftlbf"] + 1500.0 - 1e-6
    assert "trip_out: hook load" in capsys.readouterr().out


def test_cli_lockup_writes_no_nan(tmp_path: Path) -> None:
    """Helical lockup (the Riccati case above): pushing pipe into a long horizontal section at μ = 0.5 has no
    steady answer above the lockup point.  `athena steady` writes empty cells marked ``locked`` there, finite
    numbers below, and no NaN in any file."""
    path = tmp_path / "lock.yaml"
    path.write_text(_YAML.replace("friction: {dynamic: 0.25}", "friction: {dynamic: 0.9}"))
    out = tmp_path / "out"
    assert main([str(path), "--out", str(out), "--no-plots", "--friction", "0.9"]) == 0
    text = "".join((out / name).read_text() for name in ("steady.csv", "broomstick.csv", "steady_summary.json"))
    assert "nan" not in text.lower() and "inf" not in text.lower()
    with (out / "steady.csv").open(newline="") as handle:
        rows = list(csv.DictReader(handle))
    locked = [row["trip_in.locked"] == "1" for row in rows]
    assert any(locked) and not all(locked)
    for row, lock in zip(rows, locked, strict=True):
        assert (row["trip_in.tension_N"] == "") == lock
    with (out / "broomstick.csv").open(newline="") as handle:
        broom = [row for row in csv.DictReader(handle) if row["operation"] == "trip_in"]
    assert any(row["locked"] == "1" and row["hookload_N"] == "" for row in broom)
    assert all(row["hookload_N"] != "" for row in broom if row["locked"] == "0")


def test_cli_bad_input_exits_2(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    """A bad --friction list, an unknown scenario key and a missing file exit 2 with the message."""
    path = tmp_path / "case.yaml"
    path.write_text(_YAML)
    assert main([str(path), "--out", str(tmp_path / "o"), "--friction", "0.1,abc"]) == 2
    assert "--friction: 'abc' is not a number" in capsys.readouterr().err
    bad = tmp_path / "bad.yaml"
    bad.write_text(_YAML.replace("friction: {dynamic: 0.25}", "friction: {dynamik: 0.25}"))
    assert main([str(bad), "--out", str(tmp_path / "o")]) == 2
    assert "dynamik" in capsys.readouterr().err
    assert main([str(tmp_path / "missing.yaml"), "--out", str(tmp_path / "o")]) == 2
    assert "no such scenario file" in capsys.readouterr().err
    assert main(["--units", "imperial"]) == 2
