"""Payout and pull-in at the surface (model.md §8, issue 10; athena_ros/model/payout.py).

Analytic cases:

* **Vertical dry hole, cable + tool**: the hook load of a string paid in slowly is
  the weight hanging below the sheave, ``w·L_cable(t) + W_tool`` (issue 10's case:
  5,000 ft of 0.321 lb/ft cable and a 770 lb tool, 2,375 lbf, paid in 2,000 ft:
  3,017 lbf), within 0.5% all through the payout, at two meshes and steps; the
  rest length in the hole is the initial length plus the payout to 1e-9.
* **Pull-in back to the start** restores the hook load and the mesh.
* **Split/merge state transfer**: the mesh's momentum grows by exactly the stub
  material's (``m'·h·v``, surface velocity) at a split and the free nodes' is unchanged
  at a merge; every element keeps its tension and the hook load its value.
* **Waves after payout** (model.md §7 reference 1 on a string that has grown): a
  tool stuck after 2,000 ft more cable is in the hole, picked up at 300 ft/min,
  sees the tension step arrive after ``L(t)/C`` (C = sqrt(EA/m')), not ``L(0)/C``,
  at two meshes, steps and both schemes.
* **Pull-out** past the top section: the engine's ``pulled_out`` event and error; ``athena simulate``
  ends there with its outputs and a one-line warning.
"""

from __future__ import annotations

import json
import math
from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest

from athena_ros.cli import main as cli_main
from athena_ros.errors import PulledOutError
from athena_ros.model import kernel, si
from athena_ros.model.config import (
    DampingSpec,
    Scenario,
    SchemeName,
    Section,
    SectionKind,
    SolverSpec,
    WellShape,
    WellSpec,
)
from athena_ros.model.engine import Engine, SurfaceCommand

CABLE_WEIGHT = 0.321 * si.POUND_FORCE / si.FOOT  # N/m
CABLE_STRETCH = 0.770 / (1000 * si.POUND_FORCE * 1000)  # 1/N: EA = 1/stretch
CABLE_MASS = CABLE_WEIGHT / si.STANDARD_GRAVITY
WAVE_SPEED = math.sqrt(1.0 / CABLE_STRETCH / CABLE_MASS)  # ≈ 11,409 ft/s (model.md §1)


def _wireline(cable: float, tool_weight: float, *, h: float, dt: float, scheme: SchemeName = SchemeName.FORWARD,
              beta: float = 0.0, tool_length: float = 30 * si.FOOT) -> Scenario:
    return Scenario(
        name="payout",
        well=WellSpec(shape=WellShape.VERTICAL, depth=30_000 * si.FOOT, hole_diameter=6 * si.INCH),
        string=(
            Section(kind=SectionKind.CABLE, name="cable", length=cable, od=0.464 * si.INCH,
                    weight_per_length=CABLE_WEIGHT, stretch=CABLE_STRETCH),
            Section(kind=SectionKind.TOOL, name="toolstring", length=tool_length, od=3.5 * si.INCH,
                    id=1.5 * si.INCH, weight=tool_weight),
        ),
        solver=SolverSpec(element_length=h, dt=dt, duration=math.inf, scheme=scheme),
        damping=DampingSpec(stiffness_proportional=beta),
    )


def _smooth(t: float, speed: float, ramp: float, duration: float) -> float:
    """A velocity profile: raised-cosine ramps of ``ramp`` s at both ends, ``speed`` between; ∫ = speed·(duration − ramp)."""
    if t <= 0.0 or t >= duration:
        return 0.0
    if t < ramp:
        return speed * 0.5 * (1.0 - math.cos(math.pi * t / ramp))
    if t > duration - ramp:
        return speed * 0.5 * (1.0 + math.cos(math.pi * (t - (duration - ramp)) / ramp))
    return speed


def _pay(engine: Engine, dt: float, length: float, speed: float, ramp: float,
         check: list[tuple[float, float]] | None = None, tool_weight: float = 0.0) -> None:
    """Pay ``length`` in (speed > 0) or out with a smooth profile; record (hook, expected) after the first ramp."""
    duration = abs(length / speed) + ramp
    steps = round(duration / dt)
    for k in range(1, steps + 1):
        t = k * dt
        engine.step(dt, SurfaceCommand(velocity=_smooth(t, speed, ramp, duration)))
        if check is not None and 3 * ramp < t < duration - ramp and k % 200 == 0:
            cable = engine.scenario.string[0].length + engine.payout
            check.append((engine.hookload, CABLE_WEIGHT * cable + tool_weight))


@pytest.mark.parametrize(("h_ft", "dt"), [(100.0, 1e-3), (50.0, 2e-3)])
def test_vertical_dry_hole_hook_load_is_the_weight_paid_in(h_ft: float, dt: float) -> None:
    """Issue 10's case: 5,000 ft of cable + 770 lb tool (2,375 lbf) paid in 2,000 ft at 200 ft/min: 3,017 lbf."""
    tool = 770 * si.POUND_FORCE
    engine = Engine(_wireline(5000 * si.FOOT, tool, h=h_ft * si.FOOT, dt=dt, beta=0.05))
    assert engine.hookload / si.POUND_FORCE == pytest.approx(2375.0, rel=1e-9)
    nodes0 = engine.n_nodes
    check: list[tuple[float, float]] = []
    _pay(engine, dt, 2000 * si.FOOT, 200 * si.FOOT / si.MINUTE, 10.0, check, tool)
    hook, expected = np.array(check).T
    assert len(check) > 100
    assert np.max(np.abs(hook / expected - 1.0)) < 0.005
    assert engine.payout / si.FOOT == pytest.approx(2000.0, rel=1e-9)
    initial = engine.scenario.string_length
    assert abs(engine.length_in_hole - (initial + engine.payout)) <= 1e-9 * engine.length_in_hole
    assert abs(float(np.sum(engine.mesh.element_length)) + engine._spool.stub - engine.length_in_hole) \
        <= 1e-9 * engine.length_in_hole
    for _ in range(round(20.0 / dt)):  # settle (β damps the ramps' ringing)
        engine.step(dt, SurfaceCommand(velocity=0.0))
    assert engine.hookload / si.POUND_FORCE == pytest.approx(3017.0, rel=0.005)
    # one element of h per h paid in (the last may wait for a rounding's worth more payout)
    assert engine.n_nodes - nodes0 == engine.topology_version
    assert 20 * round(100.0 / h_ft) - 1 <= engine.topology_version <= 20 * round(100.0 / h_ft)
    md = engine.node_md
    assert md.shape == (engine.n_nodes,) and np.all(np.diff(md) > 0)
    assert 0.0 <= md[0] < 1.01 * h_ft * si.FOOT  # node 0: the stub (< h) below the surface, stretched
    # the tool went down by the payout plus the stretch of the cable paid in (< 1% of it here)
    assert engine.tool_md == pytest.approx(5030 * si.FOOT + 2000 * si.FOOT, rel=2e-3)
    assert engine.tool_md == md[-1]


@pytest.mark.parametrize(("h", "dt", "scheme"), [(10.0, 1e-3, SchemeName.SIMPLE), (5.0, 5e-4, SchemeName.FORWARD)])
def test_clean_si_case_hook_load_and_length(h: float, dt: float, scheme: SchemeName) -> None:
    """1,000 m of the same cable, a 2 kN tool, 300 m paid in at 2 m/s: hook = w·L(t) + 2 kN within 0.5%."""
    engine = Engine(_wireline(1000.0, 2000.0, h=h, dt=dt, scheme=scheme, beta=0.02, tool_length=5.0))
    check: list[tuple[float, float]] = []
    _pay(engine, dt, 300.0, 2.0, 5.0, check, 2000.0)
    hook, expected = np.array(check).T
    assert np.max(np.abs(hook / expected - 1.0)) < 0.005
    assert abs(engine.length_in_hole - 1305.0) <= 1e-9 * 1305.0
    assert round(300.0 / h) - 1 <= engine.topology_version <= round(300.0 / h)


@pytest.mark.parametrize("fast", [True, False])
def test_pull_in_back_to_the_start_restores_the_hook_load(fast: bool) -> None:
    dt = 1e-3
    engine = Engine(_wireline(3000 * si.FOOT, 500 * si.POUND_FORCE, h=50 * si.FOOT, dt=dt, beta=0.05),
                    fast_arithmetic=fast)
    hook0, nodes0, length0 = engine.hookload, engine.n_nodes, engine.length_in_hole
    _pay(engine, dt, 1000 * si.FOOT, 1000 * si.FOOT / si.MINUTE, 5.0)
    for _ in range(round(10.0 / dt)):
        engine.step(dt, SurfaceCommand(velocity=0.0))
    assert engine.hookload == pytest.approx(hook0 + CABLE_WEIGHT * 1000 * si.FOOT, rel=0.002)
    _pay(engine, dt, -1000 * si.FOOT, -1000 * si.FOOT / si.MINUTE, 5.0)
    assert engine._spool.merges > 0
    assert abs(engine.length_in_hole - length0) <= 1e-9 * length0
    assert abs(engine.n_nodes - nodes0) <= 1
    for _ in range(round(10.0 / dt)):
        engine.step(dt, SurfaceCommand(velocity=0.0))
    assert engine.hookload == pytest.approx(hook0, rel=0.002)


def _velocities(engine: Engine, dt: float) -> np.ndarray:
    nodes, index = engine._nodes, engine._index
    u = nodes[kernel.R_U + index[kernel.I_RING_U]]
    u1 = nodes[kernel.R_U + index[kernel.I_RING_U + 1]]
    return np.asarray((u - u1) / dt)


@pytest.mark.parametrize(("h_ft", "fast"), [(50.0, True), (25.0, False)])
def test_split_and_merge_conserve_momentum_and_tension(h_ft: float, fast: bool,
                                                       monkeypatch: pytest.MonkeyPatch) -> None:
    """At a split the mesh gains exactly the stub's momentum m'·h·v; tensions and the hook load carry over."""
    dt = 1e-3
    h = h_ft * si.FOOT
    engine = Engine(_wireline(2000 * si.FOOT, 400 * si.POUND_FORCE, h=h, dt=dt), fast_arithmetic=fast)
    spool = engine._spool
    seen: list[dict[str, object]] = []
    for name in ("_split", "_merge"):
        original = getattr(spool, name)

        def wrapped(e: Engine, original=original, name=name) -> None:  # type: ignore[no-untyped-def]
            before = {
                "kind": name,
                "momentum": float(np.sum(e._nodes[kernel.R_MASS] * _velocities(e, dt))),
                "v": _velocities(e, dt).copy(),
                "mass": e._nodes[kernel.R_MASS].copy(),
                "tension": e._nodes[kernel.R_TENSION, :-1].copy(),
                "hook": e.hookload,
                "length": float(np.sum(e.mesh.element_length)) + spool.stub,
            }
            original(e)
            before["after_momentum"] = float(np.sum(e._nodes[kernel.R_MASS] * _velocities(e, dt)))
            before["after_v"] = _velocities(e, dt).copy()
            before["after_tension"] = e._nodes[kernel.R_TENSION, :-1].copy()
            before["after_hook"] = e.hookload
            before["after_length"] = float(np.sum(e.mesh.element_length)) + spool.stub
            seen.append(before)

        monkeypatch.setattr(spool, name, wrapped)
    speed = 500 * si.FOOT / si.MINUTE
    for k in range(round(1.5 * h / speed / dt)):  # in: at least one split
        engine.step(dt, SurfaceCommand(velocity=min(1.0, k * dt) * speed))
    for _ in range(round(4 * h / speed / dt)):  # out: merges
        engine.step(dt, SurfaceCommand(velocity=-speed))
    kinds = [str(r["kind"]) for r in seen]
    assert "_split" in kinds and "_merge" in kinds
    mass_per_length = CABLE_MASS
    for record in seen:
        scale = float(np.sum(np.abs(np.asarray(record["mass"]) * np.asarray(record["v"])))) + 1e-300
        assert record["after_hook"] == record["hook"]
        assert abs(float(record["after_length"]) - float(record["length"])) <= 1e-12 * float(record["length"])
        tension, after = np.asarray(record["tension"]), np.asarray(record["after_tension"])
        if record["kind"] == "_split":
            v0 = float(np.asarray(record["v"])[0])
            stub_momentum = mass_per_length * h * v0
            assert abs(float(record["after_momentum"]) - float(record["momentum"]) - stub_momentum) <= 1e-12 * scale
            np.testing.assert_array_equal(after[1:], tension)  # every old element keeps its tension
            weight = float(engine.mesh.properties[0].buoyed_weight_per_length)
            assert after[0] == pytest.approx(tension[0] + weight * (h + float(engine.mesh.element_length[1])) / 2,
                                             rel=1e-12)  # the new element holds the freed node in balance
            np.testing.assert_array_equal(np.asarray(record["after_v"])[1:], np.asarray(record["v"]))
        else:
            # node 1 becomes the surface node; the free nodes below it keep mass and velocity exactly
            v_after = np.asarray(record["after_v"])
            np.testing.assert_array_equal(v_after[1:], np.asarray(record["v"])[2:])
            np.testing.assert_array_equal(after, tension[1:])  # every remaining element keeps its tension


@pytest.mark.parametrize(("h_ft", "dt", "scheme"), [(50.0, 1e-3, SchemeName.SIMPLE), (25.0, 5e-4, SchemeName.FORWARD)])
def test_waves_after_payout_arrive_after_the_current_length(h_ft: float, dt: float, scheme: SchemeName) -> None:
    """3,000 ft of cable paid in 2,000 ft, the tool then stuck and picked up at 300 ft/min (model.md §7 ref. 1):
    the surface steps by m'·V·C at once and the tool sees the step after L(t)/C = 0.438 s, not L(0)/C = 0.263 s."""
    tool_length = 10 * si.FOOT
    engine = Engine(_wireline(3000 * si.FOOT, 300 * si.POUND_FORCE, h=h_ft * si.FOOT, dt=dt, scheme=scheme,
                              tool_length=tool_length))
    _pay(engine, dt, 2000 * si.FOOT, 1000 * si.FOOT / si.MINUTE, 10.0)
    for _ in range(round(3.0 / dt)):
        engine.step(dt, SurfaceCommand(velocity=0.0))
    state = engine.state
    engine.state = replace(state, bottom_axial_hold=float(state.u[0][-1]))  # the tool sticks where it is
    for _ in range(20):
        engine.step(dt, SurfaceCommand(velocity=0.0))
    hook_before, bottom_before = engine.hookload, engine.bottom_force
    length = engine.length_in_hole - tool_length
    pickup = 300 * si.FOOT / si.MINUTE
    step = CABLE_MASS * pickup * WAVE_SPEED  # ΔF = m'·V·C ≈ 569 lbf
    times, bottom, hook = [], [], []
    for k in range(1, round(0.8 / dt) + 1):
        engine.step(dt, SurfaceCommand(velocity=-pickup))
        times.append(k * dt)
        bottom.append(engine.bottom_force)
        hook.append(engine.hookload)
    times_a, bottom_a, hook_a = np.array(times), np.array(bottom), np.array(hook)
    assert (hook_a[round(0.1 / dt)] - hook_before) == pytest.approx(step, rel=0.1)
    arrival = float(times_a[np.argmax(bottom_a - bottom_before > step)])  # half of the doubled step 2·ΔF
    expected = length / WAVE_SPEED
    assert expected == pytest.approx(0.438, abs=1e-3)
    assert arrival == pytest.approx(expected, rel=0.03)
    assert arrival > 1.5 * (3000 * si.FOOT) / WAVE_SPEED
    assert float(bottom_a[-1] - bottom_before) == pytest.approx(2 * step, rel=0.15)


def test_pulled_out_event_and_error() -> None:
    dt = 1e-3
    engine = Engine(_wireline(60 * si.FOOT, 100 * si.POUND_FORCE, h=20 * si.FOOT, dt=dt))
    with pytest.raises(PulledOutError, match="pulled out of the hole"):
        for _ in range(round(10.0 / dt)):
            engine.step(dt, SurfaceCommand(velocity=-10 * si.FOOT))
    kinds = [e.kind for e in engine.pop_events()]
    assert kinds[-1] == "pulled_out"
    assert engine.payout == pytest.approx(-60 * si.FOOT, abs=10 * si.FOOT * dt + 1e-9)
    assert engine.length_in_hole >= 30 * si.FOOT - 1e-9  # the tool is still in; the run stopped before


def test_pulled_out_ends_the_simulation_with_its_event(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    """``athena simulate`` of a pull past the top section: the run ends at the last state in the hole.

    110 ft of string pulled at 600 ft/min (10 ft/s): the 100 ft cable is out after 10 s.  The outputs
    are complete up to there (exit 0), ``summary.json`` carries the ``pulled_out`` event and the
    warning, and stderr has the warning on one line.
    """
    scenario = tmp_path / "pull_out.yaml"
    scenario.write_text(
        "name: pulled out\n"
        "well: {shape: vertical, depth: '2000 ft', hole_diameter: '6 in'}\n"
        "string:\n"
        "  - cable: {length: '100 ft', diameter: '0.464 in', weight: '0.321 lb/ft', stretch: '0.770 ft/kft/klb'}\n"
        "  - tool: {length: '10 ft', od: '3.5 in', id: '1.5 in', weight: '200 lb'}\n"
        "surface:\n"
        "  motion:\n"
        "    velocity: [['0 s', '-600 ft/min'], ['30 s', '-600 ft/min']]\n"
        "solver: {element_length: '25 ft', dt: '2 ms', duration: '30 s', output_interval: '100 ms'}\n",
        encoding="utf-8",
    )
    out = tmp_path / "out"
    code = cli_main(["simulate", str(scenario), "--out", str(out), "--no-plots"])
    err = capsys.readouterr().err.strip()
    assert code == 0
    assert len(err.splitlines()) == 1
    assert "pulled out" in err and "t = 10" in err
    summary = json.loads((out / "summary.json").read_text(encoding="utf-8"))
    assert any("pulled out" in w for w in summary["warnings"])
    times = np.loadtxt(out / "timeseries.csv", delimiter=",", skiprows=1, usecols=0)
    assert 9.9 < times[-1] <= 10.0 + 1e-9  # the last state in the hole, not the 30 s asked for


def test_section_probes_follow_their_node_and_md_probes_the_hole() -> None:
    dt = 1e-3
    base = _wireline(2000 * si.FOOT, 300 * si.POUND_FORCE, h=50 * si.FOOT, dt=dt)
    from athena_ros.model.config import Probe

    engine = Engine(replace(base, probes=(Probe(name="p1000", md=1000 * si.FOOT),)))
    top0 = engine.probe_nodes["toolstring"]
    _pay(engine, dt, 500 * si.FOOT, 1000 * si.FOOT / si.MINUTE, 2.0)
    md = engine.node_md
    assert engine.topology_version == 10
    assert engine.probe_nodes["toolstring"] == top0 + 10
    assert engine.probe_nodes["bottom"] == engine.n_nodes - 1
    assert md[engine.probe_nodes["toolstring"]] == pytest.approx(2500 * si.FOOT, rel=2e-3)
    engine.snapshot()
    assert abs(md[engine.probe_nodes["p1000"]] - 1000 * si.FOOT) <= 25 * si.FOOT + 1e-6
    sections = engine.section_nodes()
    assert sections["cable"].stop - 1 == engine.probe_nodes["toolstring"]
    assert engine.mesh.element_section.size == engine.n_nodes - 1
