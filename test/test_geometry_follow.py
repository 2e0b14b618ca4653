"""Geometry that follows the nodes (issue 10, model.md §8; geometry_update.py, Engine.refresh_geometry).

* The compiled refresh is the set-up's law at the current depths: node_geometry,
  build_contact_model and friction.node_factors at the nodes' current MDs give the same
  rows (an S-shaped, tortuous well with cased/open-hole friction and a rigid tool).
* Analytic case (statics): in a frictionless hole the effective tension at the top of a
  uniform string is its buoyed weight per length times the vertical height it spans,
  ``w·(TVD(md_bottom) − TVD(md_top))``, wherever the string is.  A pipe paid 1,500 ft further
  into a slant well (payout at the surface, top at MD 0) must read ``w·TVD(md_bottom)`` at its
  new depth, wherever its nodes have come from (each node's geometry follows it down the
  build into the tangent, and the new nodes paid in take theirs).  The gravity rows
  are ``W_i·cos I(md_i)`` at the current md to within the refresh rule's lag, exactly after
  a refresh.  Two meshes and steps.
* The refresh rule does not move results: halving REFRESH_FRACTION changes the hook load of a
  trip into an S-shaped well with friction by less than a tenth of the element-length
  discretisation error (50 ft against 100 ft elements), with both schemes; below
  ELEMENT_SCALE_FLOOR (10 ft) the refresh distance stays 0.2 ft, and at 5 ft and 2.5 ft elements
  (where 2% of the element refreshed two and four times as often) it moves the hook load by a
  tenth of the mesh-halving difference at 5 ft, by less than the weight and drag of 0.2 ft of
  string at 2.5 ft (geometry_update.py "The refresh rule").
"""

from __future__ import annotations

import math
from dataclasses import replace

import numpy as np
import pytest

from athena_ros.model import geometry_update, kernel, si
from athena_ros.model.config import (
    DampingSpec,
    FrictionInterval,
    FrictionSpec,
    InitialState,
    Scenario,
    SchemeName,
    Section,
    SectionKind,
    SolverSpec,
    SurfaceSpec,
    Tortuosity,
    WellShape,
    WellSpec,
)
from athena_ros.model.contact import build_contact_model
from athena_ros.model.engine import Engine, SurfaceCommand
from athena_ros.model.friction import node_factors
from athena_ros.model.geometry_update import current_node_md
from athena_ros.model.well import node_geometry

FT = si.FOOT
IN = si.INCH
FT_PER_MIN = si.FOOT / si.MINUTE


def _s_well(**changes: object) -> WellSpec:
    well = WellSpec(shape=WellShape.S_SHAPE, depth=9000.0 * FT, hole_diameter=8.5 * IN, kickoff=1000.0 * FT,
                    build_end=2500.0 * FT, inclination=math.radians(40.0), drop_start=4000.0 * FT,
                    drop_end=5500.0 * FT)
    return replace(well, **changes)  # type: ignore[arg-type]


@pytest.mark.parametrize("element", [50.0 * FT, 2.0 * FT])
def test_refresh_is_the_set_up_law_at_the_current_depths(element: float) -> None:
    scenario = Scenario(
        name="S well, tortuous, cased and open hole, a BHA",
        well=_s_well(tortuosity=Tortuosity(amplitude=math.radians(0.5), period=100.0 * FT)),
        string=(Section(kind=SectionKind.PIPE, length=5000.0 * FT, od=5.0 * IN, id=4.276 * IN),
                Section(kind=SectionKind.TOOL, length=60.0 * FT, od=6.5 * IN, id=2.8 * IN)),
        solver=SolverSpec(element_length=element, dt=1e-3, duration=1.0),
        friction=FrictionSpec(dynamic=0.25, static=0.3,
                              intervals=(FrictionInterval(start=0.0, end=3000.0 * FT, dynamic=0.15, static=0.2),)),
    )
    engine = Engine(scenario)
    u = engine._nodes[kernel.R_U + engine._index[kernel.I_RING_U]]
    u += 1234.5 * FT + np.linspace(0.0, 3.0, u.size)  # slid 1,234 ft in, and stretched
    engine.refresh_geometry()
    md = current_node_md(engine)
    assert md[0] == pytest.approx(1234.5 * FT) and md[-1] == pytest.approx((5060.0 + 1234.5) * FT + 3.0)
    mesh = replace(engine.mesh, node_md=md)
    geometry = node_geometry(engine.path, md)
    contact = build_contact_model(mesh, geometry, hole_diameter=scenario.well.hole_diameter)
    nodes = engine._nodes
    np.testing.assert_allclose(nodes[kernel.R_GRAVITY], mesh.node_buoyed_weight * geometry.cos_inclination,
                               rtol=1e-13, atol=1e-9)
    expected_pieces = np.hstack([contact.piece_weight_normal, contact.piece_delta_tangent])
    assert engine._pieces.shape == expected_pieces.shape
    np.testing.assert_allclose(engine._pieces, expected_pieces, rtol=1e-12, atol=1e-12)
    np.testing.assert_array_equal(engine._index[kernel.I_PIECES:kernel.I_PIECES + md.size], contact.piece_offset)
    np.testing.assert_allclose(nodes[kernel.R_F_S], contact.sinusoidal_load, rtol=1e-12)
    np.testing.assert_allclose(nodes[kernel.R_F_H], contact.helical_load, rtol=1e-12)
    np.testing.assert_allclose(nodes[kernel.R_TOOL], contact.tool_bending_force, rtol=1e-12, atol=1e-9)
    assert contact.tool_bending_force.max() > 0.0  # the BHA is in a bend: the case tests something
    mu_d, mu_s = node_factors(mesh, scenario.friction)
    np.testing.assert_allclose(nodes[kernel.R_MU_D], mu_d, rtol=1e-14)
    np.testing.assert_allclose(nodes[kernel.R_SRATIO] * engine._scalars[kernel.P_MU_S], mu_s, rtol=1e-14)
    # The fast path's pieces are the same pieces.
    first = engine._slots.T
    np.testing.assert_allclose(first, expected_pieces[contact.piece_offset], rtol=1e-12, atol=1e-12)
    assert engine._extra.shape[0] == expected_pieces.shape[0] - md.size
    # The engine's normal force (the snapshot's buckling, the contact model) uses the new geometry too.
    tension = np.full(md.size, 2.0e5)
    np.testing.assert_allclose(engine.contact.normal_force(tension), contact.normal_force(tension), rtol=1e-12)


def test_set_friction_takes_the_current_depths_and_a_refresh_keeps_it() -> None:
    """Engine.set_friction (live calibration) with cased/open-hole intervals: each node's factors are those
    of the hole it is in now, and later refreshes keep the new factors (not the scenario's)."""
    scenario = Scenario(
        name="slant, cased and open hole",
        well=_s_well(),
        string=(Section(kind=SectionKind.PIPE, length=4000.0 * FT, od=5.0 * IN, id=4.276 * IN),),
        solver=SolverSpec(element_length=100.0 * FT, dt=1e-3, duration=1.0),
        friction=FrictionSpec(dynamic=0.25, intervals=(FrictionInterval(start=0.0, end=3000.0 * FT, dynamic=0.15),)),
    )
    engine = Engine(scenario)
    u = engine._nodes[kernel.R_U + engine._index[kernel.I_RING_U]]
    u += 555.0 * FT
    engine.refresh_geometry()
    calibrated = FrictionSpec(dynamic=0.3, intervals=(FrictionInterval(start=0.0, end=3000.0 * FT, dynamic=0.2),))
    engine.set_friction(calibrated)
    md = current_node_md(engine)
    expected, _ = node_factors(replace(engine.mesh, node_md=md), calibrated)
    np.testing.assert_allclose(engine._nodes[kernel.R_MU_D], expected, rtol=1e-14)
    assert expected.min() == pytest.approx(0.2) and expected.max() == pytest.approx(0.3)
    engine.refresh_geometry()
    np.testing.assert_allclose(engine._nodes[kernel.R_MU_D], expected, rtol=1e-14)


def _slant_run_in(element: float, dt: float, scheme: SchemeName) -> Scenario:
    return Scenario(
        name="pipe run into a slant well",
        well=WellSpec(shape=WellShape.SLANT, depth=9000.0 * FT, hole_diameter=8.5 * IN, kickoff=2000.0 * FT,
                      inclination=math.radians(50.0)),
        string=(Section(kind=SectionKind.PIPE, length=4000.0 * FT, od=3.5 * IN, id=2.992 * IN),),
        solver=SolverSpec(element_length=element, dt=dt, duration=1e3, scheme=scheme),
        damping=DampingSpec(viscous=30.0),
    )


@pytest.mark.parametrize(("element", "dt", "scheme"), [(100.0 * FT, 2e-3, SchemeName.SIMPLE),
                                                       (50.0 * FT, 1e-3, SchemeName.FORWARD)])
def test_a_string_run_into_a_slant_well_weighs_its_vertical_height(element: float, dt: float,
                                                                    scheme: SchemeName) -> None:
    scenario = _slant_run_in(element, dt, scheme)
    engine = Engine(scenario)
    w = engine.mesh.properties[0].buoyed_weight_per_length
    tvd = engine.path.tvd
    assert engine.hookload == pytest.approx(w * float(tvd(4000.0 * FT)), rel=1e-3)
    slide, ramp, hold = 1500.0 * FT, 60.0, 20.0
    t = 0.0
    while t < ramp + hold - 1e-9:
        t += dt
        x = min(t / ramp, 1.0)
        engine.step(dt, SurfaceCommand(position=slide * 0.5 * (1.0 - math.cos(math.pi * x))))
    md = current_node_md(engine)
    assert engine.surface_travel == pytest.approx(slide, rel=1e-12)  # what passed the sheave
    assert engine.length_in_hole == pytest.approx(4000.0 * FT + engine.payout, rel=1e-12)  # its rest length
    assert md[0] == pytest.approx(0.0, abs=element) and md[-1] == pytest.approx(5500.0 * FT, rel=2e-3)
    expected = w * float(tvd(md[-1]))  # the whole string hangs from the surface, MD 0 (TVD 0)
    before = w * float(tvd(4000.0 * FT))
    assert abs(before / expected - 1.0) > 0.1  # the test tells the two apart
    assert engine.hookload == pytest.approx(expected, rel=2e-3)

    follower = engine._geometry_follower
    assert follower.refreshes > 100
    weight = engine.mesh.node_buoyed_weight
    lag = np.max(np.abs(engine._nodes[kernel.R_GRAVITY] - weight * engine.path.tangent(md)[:, 2]))
    # Within the rule's lag: a node moved less than the limit since the last refresh, and
    # |d cos I/d md| ≤ the build rate (3°/100 ft).
    assert lag <= float(weight.max()) * follower.limit * math.radians(3.0) / (100.0 * FT) * 1.01
    engine.refresh_geometry()
    np.testing.assert_allclose(engine._nodes[kernel.R_GRAVITY], weight * engine.path.tangent(md)[:, 2],
                               rtol=1e-13, atol=1e-9)


def _s_trip(element: float, scheme: SchemeName) -> Scenario:
    speed = 120.0 * FT_PER_MIN
    return Scenario(
        name="pipe tripped into an S well",
        well=_s_well(),
        string=(Section(kind=SectionKind.PIPE, length=5000.0 * FT, od=5.0 * IN, id=4.276 * IN),),
        solver=SolverSpec(element_length=element, dt=1e-3, duration=150.0, scheme=scheme),
        friction=FrictionSpec(dynamic=0.3),
        initial=InitialState.STEADY,
        surface=SurfaceSpec(velocity=((0.0, speed), (150.0, speed))),
    )


def _hook_history(scenario: Scenario, fraction: float, monkeypatch: pytest.MonkeyPatch) -> np.ndarray:
    monkeypatch.setattr(geometry_update, "REFRESH_FRACTION", fraction)
    engine = Engine(scenario)
    dt = scenario.solver.dt
    command = SurfaceCommand(velocity=float(scenario.surface.velocity[0][1]))  # type: ignore[index]
    hook = []
    for k in range(1, round(scenario.solver.duration / dt) + 1):
        engine.step(dt, command)
        if k % 1000 == 0:
            hook.append(engine.hookload)
    assert engine._geometry_follower.refreshes > 10
    return np.array(hook)


@pytest.mark.parametrize("scheme", [SchemeName.SIMPLE, SchemeName.FORWARD])
def test_halving_the_refresh_tolerance_moves_less_than_the_mesh(scheme: SchemeName,
                                                                monkeypatch: pytest.MonkeyPatch) -> None:
    fine = _s_trip(50.0 * FT, scheme)
    default = _hook_history(fine, geometry_update.REFRESH_FRACTION, monkeypatch)
    halved = _hook_history(fine, geometry_update.REFRESH_FRACTION / 2.0, monkeypatch)
    coarse = _hook_history(_s_trip(100.0 * FT, scheme), geometry_update.REFRESH_FRACTION, monkeypatch)
    refresh_effect = np.max(np.abs(default - halved))
    mesh_effect = np.max(np.abs(default - coarse))
    assert mesh_effect > 1e-4 * np.max(np.abs(default))  # a real discretisation error to compare with
    assert refresh_effect < 0.1 * mesh_effect, (refresh_effect, mesh_effect)


def test_the_element_scale_floor() -> None:
    """The refresh distance is REFRESH_FRACTION of the element length down to ELEMENT_SCALE_FLOOR (10 ft), of the
    floor below it (0.2 ft), and never more than that of the station spacing (~98 ft here)."""
    limits = {}
    for element in (50.0 * FT, 10.0 * FT, 2.5 * FT, 1.0 * FT):
        limits[element] = Engine(_s_trip(element, SchemeName.SIMPLE))._geometry_follower.limit
    fraction, floor = geometry_update.REFRESH_FRACTION, geometry_update.ELEMENT_SCALE_FLOOR
    assert floor == pytest.approx(10.0 * FT)
    assert limits[50.0 * FT] == pytest.approx(fraction * 50.0 * FT, rel=1e-12)
    assert limits[10.0 * FT] == limits[2.5 * FT] == limits[1.0 * FT] == pytest.approx(fraction * floor, rel=1e-12)


def _mean_hook_history(scenario: Scenario, monkeypatch: pytest.MonkeyPatch, *, fraction: float,
                       floor: float) -> tuple[np.ndarray, int]:
    """The hook load averaged over each second of the S-well trip (1,000 steps), and the refresh count.

    Averaged: at fine meshes the instantaneous hook load carries a step-to-step rounding jitter of
    2.6-10.5 N (measured; it grows with the travel) that is itself more than a tenth of the 5 ft
    against 2.5 ft element difference whatever the refresh rule (test_geometry_follow's 50 ft case
    reads instantaneous values: there the mesh difference is ~470 N)."""
    monkeypatch.setattr(geometry_update, "REFRESH_FRACTION", fraction)
    monkeypatch.setattr(geometry_update, "ELEMENT_SCALE_FLOOR", floor)
    engine = Engine(scenario, fast_arithmetic=True)
    dt = scenario.solver.dt
    command = SurfaceCommand(velocity=float(scenario.surface.velocity[0][1]))  # type: ignore[index]
    means, total = [], 0.0
    for k in range(1, round(scenario.solver.duration / dt) + 1):
        engine.step(dt, command)
        total += engine.hookload
        if k % 1000 == 0:
            means.append(total / 1000.0)
            total = 0.0
    return np.array(means), engine._geometry_follower.refreshes


@pytest.mark.parametrize("scheme", [SchemeName.SIMPLE, SchemeName.FORWARD])
def test_the_floor_moves_fine_meshes_less_than_the_mesh(scheme: SchemeName, monkeypatch: pytest.MonkeyPatch) -> None:
    """Below ELEMENT_SCALE_FLOOR (10 ft) the refresh distance stays 0.2 ft where the old rule (2% of the element)
    shrank with the element.  The S-well trip at 120 ft/min (μ 0.3), the hook load's 1 s means:

    * 5 ft elements (the old rule refreshed twice as often): the floor's result is within a tenth of the
      5 ft against 10 ft difference of the old rule's (measured 0.03-0.04);
    * 2.5 ft elements (the old rule refreshed four times as often): halving REFRESH_FRACTION moves the result
      by much less than halving the element (measured 0.11-0.16 of it), the floor against the old rule by
      0.17-0.27 of it, i.e. 3.6-6.1 N (0.8-1.4 lbf, 2e-5 of the hook load): within the weight and drag of the
      lag, (1 + μ)·w·δ with δ = 0.2 ft (the physics bound: the lag shifts the geometry by ≤ δ along the hole).
    """
    floor = geometry_update.ELEMENT_SCALE_FLOOR
    fraction = geometry_update.REFRESH_FRACTION
    trip = {h: _s_trip(h * FT, scheme) for h in (10.0, 5.0, 2.5)}
    coarse, _ = _mean_hook_history(trip[10.0], monkeypatch, fraction=fraction, floor=floor)
    new5, count_new5 = _mean_hook_history(trip[5.0], monkeypatch, fraction=fraction, floor=floor)
    old5, count_old5 = _mean_hook_history(trip[5.0], monkeypatch, fraction=fraction, floor=0.0)
    new25, count_new25 = _mean_hook_history(trip[2.5], monkeypatch, fraction=fraction, floor=floor)
    halved25, _ = _mean_hook_history(trip[2.5], monkeypatch, fraction=fraction / 2.0, floor=floor)
    old25, count_old25 = _mean_hook_history(trip[2.5], monkeypatch, fraction=fraction, floor=0.0)
    assert count_old5 > 1.8 * count_new5 and count_old25 > 3.6 * count_new25  # the old rule refreshed far more
    mesh5 = np.max(np.abs(old5 - coarse))  # 5 ft against 10 ft (~50 N)
    mesh25 = np.max(np.abs(old25 - old5))  # 2.5 ft against 5 ft (~21 N)
    assert mesh25 < 0.7 * mesh5  # first order in the element: a real discretisation error at both meshes
    assert np.max(np.abs(new5 - old5)) < 0.1 * mesh5
    assert np.max(np.abs(new25 - halved25)) < 0.25 * mesh25
    lag = np.max(np.abs(new25 - old25))
    assert lag < 0.35 * mesh25
    engine = Engine(trip[2.5])
    w = engine.mesh.properties[0].buoyed_weight_per_length
    assert lag < (1.0 + 0.3) * w * fraction * floor, (lag, w * fraction * floor)


# --------------------------------------------------------------------------- a trip against the broomstick

TRIP_TOP, TRIP_BOTTOM = 1500.0 * FT, 5800.0 * FT
TRIP_SPEED = 300.0 * FT_PER_MIN
TRIP_MU = 0.25
COLLARS = 300.0 * FT


def _trip_in_and_out(element: float, dt: float, scheme: SchemeName) -> Scenario:
    """5" drill pipe over 300 ft of collars run from 1,500 ft to 5,800 ft through the S (build to 40°,
    tangent, drop to vertical) and pulled back, at 300 ft/min with a 4 s reversal at the bottom."""
    travel = (TRIP_BOTTOM - TRIP_TOP) / TRIP_SPEED
    turn = 4.0
    return Scenario(
        name="drill pipe tripped in and out of an S-shaped well",
        well=_s_well(),
        string=(Section(kind=SectionKind.PIPE, name="drill_pipe", length=TRIP_TOP - COLLARS, od=5.0 * IN,
                        id=4.276 * IN),
                Section(kind=SectionKind.PIPE, name="collars", length=COLLARS, od=6.5 * IN, id=2.8125 * IN)),
        solver=SolverSpec(element_length=element, dt=dt, duration=2.0 * travel + turn, scheme=scheme),
        friction=FrictionSpec(dynamic=TRIP_MU),
        # β·K damps the ringing of the reversal (no drag at uniform motion: the steady state is the same).
        damping=DampingSpec(stiffness_proportional=0.05),
        initial=InitialState.STEADY,
        surface=SurfaceSpec(velocity=((0.0, TRIP_SPEED), (travel - turn / 2.0, TRIP_SPEED),
                                      (travel + turn / 2.0, -TRIP_SPEED), (2.0 * travel + turn, -TRIP_SPEED))),
    )


@pytest.mark.parametrize(("element", "dt", "scheme"), [(100.0 * FT, 5e-3, SchemeName.SIMPLE),
                                                       (50.0 * FT, 2.5e-3, SchemeName.FORWARD)])
def test_slow_trip_in_and_out_of_an_s_well_follows_the_broomstick(element: float, dt: float,
                                                                   scheme: SchemeName) -> None:
    """The dynamic hook load at each bit depth within 1.5% of athena steady's trip-in / trip-out curve
    (steady.broomstick at the same friction and mesh) over the whole trip but 200 ft at either end (the
    start and the reversal, where the string's stretch changes), on a moving mesh (payout and pull-in
    at the surface).  Measured: 0.43% in, 0.42% out (100 ft, simple)."""
    from athena_ros.model.steady import Operation, broomstick
    from athena_ros.model.timeline import profile_value

    scenario = _trip_in_and_out(element, dt, scheme)
    engine = Engine(scenario)
    rows = []
    steps = round(scenario.solver.duration / dt)
    every = round(2.0 / dt)
    for k in range(1, steps + 1):
        velocity = profile_value(scenario.surface.velocity, (k - 0.5) * dt)
        engine.step(dt, SurfaceCommand(velocity=velocity))
        if k % every == 0:
            rows.append((velocity, engine.tool_md, engine.hookload))
    velocity, md, hook = np.array(rows).T
    assert md.max() == pytest.approx(TRIP_BOTTOM, abs=element)  # it got there and back
    assert md[-1] == pytest.approx(TRIP_TOP, abs=element)
    full = replace(scenario, string=(replace(scenario.string[0], length=TRIP_BOTTOM + element - COLLARS),
                                     scenario.string[1]))
    margin = 200.0 * FT
    for operation, moving in ((Operation.TRIP_IN, velocity > 0.0), (Operation.TRIP_OUT, velocity < 0.0)):
        use = moving & (md > TRIP_TOP + margin) & (md < TRIP_BOTTOM - margin)
        assert np.count_nonzero(use) > 100
        chart = broomstick(full, frictions=(TRIP_MU,), bit_depths=md[use], operations=(operation,))
        steady = chart.curve(operation, TRIP_MU)
        error = np.max(np.abs(hook[use] / steady - 1.0))
        assert error < 0.015, (operation.value, error)
    # The two curves are far apart (friction matters), so the comparison can tell them apart.
    chart = broomstick(full, frictions=(TRIP_MU,), bit_depths=[5000.0 * FT],
                       operations=(Operation.TRIP_IN, Operation.TRIP_OUT))
    assert chart.curve(Operation.TRIP_OUT, TRIP_MU)[0] / chart.curve(Operation.TRIP_IN, TRIP_MU)[0] > 1.2
