"""A tool that becomes stuck where it lands: ``bottom: {condition: stuck, at_depth: D}`` (docs/scenario.md).

Analytic case (vertical dry hole, 3,000 ft of 0.464 in cable and a 300 lb, 10 ft tool, no friction):

* **Run in, free**: 1,000 ft of cable paid in at 1,000 ft/min (smooth ramps), the string comes to
  rest; the bottom carries nothing (``bottom_force`` exactly 0 at every step) until the tool lands.
* **Landing**: the surface then creeps in at 3 ft/min; the tool lands at D (half a foot below where
  it rested) on the step it gets there, the ``bottom_stuck`` event has that step's time and the
  depth; from then on it is held at D.  The landing's reaction (the bottom pushes up) is the
  arrival only: at most the tool's two bottom nodes stopped within the step,
  ``(m_n + m_{n−1})·v/dt``, plus the cable's impedance ``m'·C·v``, v the tool's speed then.
* **Set-down**: the surface goes on creeping δX after the landing; at rest the bottom takes the
  set-down weight ``k·δX`` off the hook, ``k = EA/L`` of the cable in the hole now (L(t), not L(0)).
* **Pickup against the stuck tool** (model.md §7 reference 1 on a string run in): at 300 ft/min
  the surface steps by ``ΔF = m'·V·C`` at once (C = sqrt(EA/m'), before the reflection from the
  tool at 2L/C); picked up smoothly by ΔX and held, the bottom's pull is ``k·ΔX`` more (the static
  overpull of the stretch).

Both at two meshes and steps, the second with the other scheme and the exact arithmetic.  The
landing is in the engine's flat state: a fork taken before it lands the same, bit for bit, and a
checkpoint taken after it restores a stuck bottom.
"""

from __future__ import annotations

import math
import textwrap
from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest

from athena_ros.cli import main as athena
from athena_ros.errors import ScenarioError
from athena_ros.model import kernel, si
from athena_ros.model.config import (
    BottomCondition,
    BottomSpec,
    Scenario,
    SchemeName,
    Section,
    SectionKind,
    SolverSpec,
    WellShape,
    WellSpec,
)
from athena_ros.model.engine import Engine, SurfaceCommand
from athena_ros.scenario import parse_scenario

CABLE_WEIGHT = 0.321 * si.POUND_FORCE / si.FOOT  # N/m
CABLE_STRETCH = 0.770 / (1000 * si.POUND_FORCE * 1000)  # 1/N per m: EA = 1/stretch
CABLE_EA = 1.0 / CABLE_STRETCH
CABLE_MASS = CABLE_WEIGHT / si.STANDARD_GRAVITY
WAVE_SPEED = math.sqrt(CABLE_EA / CABLE_MASS)  # ≈ 11,409 ft/s
TOOL_WEIGHT = 300 * si.POUND_FORCE
TOOL_LENGTH = 10 * si.FOOT
CREEP = 3 * si.FOOT / si.MINUTE


def _scenario(*, h: float, dt: float, scheme: SchemeName, at_depth: float | None) -> Scenario:
    bottom = BottomSpec() if at_depth is None else BottomSpec(condition=BottomCondition.STUCK, at_depth=at_depth)
    return Scenario(
        name="landing",
        well=WellSpec(shape=WellShape.VERTICAL, depth=10_000 * si.FOOT, hole_diameter=6 * si.INCH),
        string=(
            Section(kind=SectionKind.CABLE, name="cable", length=3000 * si.FOOT, od=0.464 * si.INCH,
                    weight_per_length=CABLE_WEIGHT, stretch=CABLE_STRETCH),
            Section(kind=SectionKind.TOOL, name="toolstring", length=TOOL_LENGTH, od=3.5 * si.INCH,
                    id=1.5 * si.INCH, weight=TOOL_WEIGHT),
        ),
        bottom=bottom,
        solver=SolverSpec(element_length=h, dt=dt, duration=math.inf, scheme=scheme),
    )


def _smooth(t: float, speed: float, ramp: float, duration: float) -> float:
    """Raised-cosine ramps of ``ramp`` s at both ends, ``speed`` between; ∫ = speed·(duration − ramp) (2·ramp ≤ duration)."""
    if t <= 0.0 or t >= duration:
        return 0.0
    if t < ramp:
        return speed * 0.5 * (1.0 - math.cos(math.pi * t / ramp))
    if t > duration - ramp:
        return speed * 0.5 * (1.0 + math.cos(math.pi * (t - (duration - ramp)) / ramp))
    return speed


def _move(engine: Engine, dt: float, travel: float, speed: float, ramp: float,
          record: list[tuple[float, float, float, float]] | None = None) -> None:
    """Move the surface by ``travel`` (sign of ``speed``) with a smooth profile; record (t, bottom force, tool md,
    surface travel) after each step."""
    duration = abs(travel / speed) + ramp
    for k in range(1, round(duration / dt) + 1):
        engine.step(dt, SurfaceCommand(velocity=_smooth(k * dt, speed, ramp, duration)))
        if record is not None:
            record.append((engine.time, engine.bottom_force, engine.tool_md, engine.surface_travel))


def _hold(engine: Engine, dt: float, seconds: float) -> None:
    for _ in range(round(seconds / dt)):
        engine.step(dt, SurfaceCommand(velocity=0.0))


def _run_in(engine: Engine, dt: float) -> None:
    """1,000 ft paid in at 1,000 ft/min, then 3 s at rest."""
    _move(engine, dt, 1000 * si.FOOT, 1000 * si.FOOT / si.MINUTE, 10.0)
    _hold(engine, dt, 3.0)


CASES = [(50.0, 1e-3, SchemeName.SIMPLE, True), (25.0, 5e-4, SchemeName.FORWARD, False)]


@pytest.mark.parametrize(("h_ft", "dt", "scheme", "fast"), CASES)
def test_run_in_land_stuck_and_pick_up(h_ft: float, dt: float, scheme: SchemeName, fast: bool) -> None:
    h = h_ft * si.FOOT
    pilot = Engine(_scenario(h=h, dt=dt, scheme=scheme, at_depth=None), fast_arithmetic=fast)
    _run_in(pilot, dt)
    depth = pilot.tool_md + 0.5 * si.FOOT  # where the tool will land: half a foot of creep below its rest

    engine = Engine(_scenario(h=h, dt=dt, scheme=scheme, at_depth=depth), fast_arithmetic=fast)
    _run_in(engine, dt)
    assert engine.tool_md == pilot.tool_md  # free until it lands: the same run bit for bit
    assert not engine.events
    before = engine.fork()
    record: list[tuple[float, float, float, float]] = []
    _move(engine, dt, 1.0 * si.FOOT, CREEP, 2.0, record)  # lands half-way through the creep
    times, bottom, md, travel = (np.array(column) for column in zip(*record, strict=True))
    landed = int(np.flatnonzero(bottom != 0.0)[0])
    assert np.all(bottom[:landed] == 0.0)  # free before: exactly nothing on the bottom
    assert np.all(md[:landed] < depth)
    assert depth - md[landed - 1] <= 2 * (md[landed - 1] - md[landed - 2])  # it lands on the step it gets there
    events = [e for e in engine.events if e.kind == "bottom_stuck"]
    assert len(events) == 1 and events[0].time == pytest.approx(times[landed], abs=1e-12)
    assert f"md {md[landed]:.3f} m" in events[0].detail
    assert not [e for e in engine.events if e.kind.startswith("td_")]  # a landing, not a TD tag
    np.testing.assert_allclose(md[landed:], depth, atol=1e-6)  # held where it landed
    # the landing's reaction: the arrival only, at most the tool's two bottom nodes stopped within the step
    # and the cable's impedance, at the speed the tool had (the creep and the string's ringing)
    speed = (md[landed - 1] - md[landed - 2]) / dt
    masses = engine.mesh.node_mass
    arrival = (masses[-1] + masses[-2]) * speed / dt + CABLE_MASS * WAVE_SPEED * speed
    assert 0.0 < -bottom[landed] <= arrival

    # set-down: where the free string's tool would be after the same creep (the pilot's, averaged over
    # the ringing), less where it is held, times k = EA/L(t): the bottom takes that off the hook
    _move(pilot, dt, 1.0 * si.FOOT, CREEP, 2.0)
    _hold(pilot, dt, 1.0)
    _hold(engine, dt, 1.0)
    free_md, pushed = [], []
    for _ in range(round(4.0 / dt)):
        pilot.step(dt, SurfaceCommand(velocity=0.0))
        engine.step(dt, SurfaceCommand(velocity=0.0))
        free_md.append(pilot.tool_md)
        pushed.append(-engine.bottom_force)
    cable = engine.length_in_hole - TOOL_LENGTH
    k = CABLE_EA / cable
    # the top stub (< one element, moving with the surface) has no compliance (docs/moving-string.md):
    # the string's stiffness is EA/L to within h/L, either way at a split or merge
    mesh_tolerance = 2 * h / cable
    set_down = k * (float(np.mean(free_md)) - depth)
    assert set_down > 0.3 * k * 0.5 * si.FOOT
    assert float(np.mean(pushed)) == pytest.approx(set_down, rel=mesh_tolerance)

    # pickup at 300 ft/min against the stuck tool: the surface steps by m'·V·C at once
    pickup = 300 * si.FOOT / si.MINUTE
    shock = engine.fork()
    hook_before = shock.hookload
    steps = round(0.1 / dt)
    for _ in range(steps):
        shock.step(dt, SurfaceCommand(velocity=-pickup))
    assert 0.1 < 2 * cable / WAVE_SPEED  # before the tool's reflection
    assert shock.hookload - hook_before == pytest.approx(CABLE_MASS * pickup * WAVE_SPEED, rel=0.1)

    # picked up smoothly by ΔX and held: the static overpull k·ΔX on the stuck tool
    pull_before, travel_before = -float(np.mean(pushed)), engine.surface_travel
    _move(engine, dt, 3.0 * si.FOOT, -20 * si.FOOT / si.MINUTE, 4.0)
    _hold(engine, dt, 1.0)
    lift = travel_before - engine.surface_travel
    assert lift == pytest.approx(3.0 * si.FOOT, rel=1e-3)
    assert _mean_bottom(engine, dt, 4.0) - pull_before == pytest.approx(k * lift, rel=mesh_tolerance)

    # the landing is in the flat state: a fork from before lands on the same step, bit for bit
    replay: list[tuple[float, float, float, float]] = []
    _move(before, dt, 1.0 * si.FOOT, CREEP, 2.0, replay)
    assert replay == record
    assert [(e.time, e.kind, e.detail) for e in before.events][-1] == (events[0].time, events[0].kind, events[0].detail)


def _mean_bottom(engine: Engine, dt: float, seconds: float) -> float:
    """Mean bottom force over ``seconds`` with the surface held (the residual ringing averages out)."""
    values = []
    for _ in range(round(seconds / dt)):
        engine.step(dt, SurfaceCommand(velocity=0.0))
        values.append(engine.bottom_force)
    return float(np.mean(values))


def test_checkpoint_after_landing_restores_a_stuck_bottom() -> None:
    dt = 1e-3
    scenario = _scenario(h=100 * si.FOOT, dt=dt, scheme=SchemeName.SIMPLE, at_depth=3010.5 * si.FOOT)
    engine = Engine(scenario)
    saved = engine.checkpoint()  # before: free
    _move(engine, dt, 2.0 * si.FOOT, 60 * si.FOOT / si.MINUTE, 1.0)
    assert [e.kind for e in engine.events] == ["bottom_stuck"]
    landed = engine.checkpoint()
    engine.restore(saved)
    assert not engine.snapshot().bottom_held and engine.bottom_force == 0.0
    engine.restore(landed)
    _move(engine, dt, 4.0 * si.FOOT, -60 * si.FOOT / si.MINUTE, 0.5)  # pick up past the set-down: held, pulling
    assert engine.snapshot().bottom_held and engine.bottom_force > 0.0
    assert engine.tool_md == pytest.approx(3010.5 * si.FOOT, abs=1e-6)
    assert [e.kind for e in engine.events] == ["bottom_stuck"]  # it lands once


def test_a_landing_depth_below_the_rest_is_not_a_stuck_bottom_at_t0() -> None:
    """At t = 0 a landing bottom is free (a ``stuck`` bottom without ``at_depth`` is held from t = 0)."""
    dt = 1e-3
    free_first = Engine(_scenario(h=100 * si.FOOT, dt=dt, scheme=SchemeName.SIMPLE, at_depth=3100 * si.FOOT))
    stuck = Engine(replace(free_first.scenario, bottom=BottomSpec(condition=BottomCondition.STUCK)))
    assert not free_first.snapshot().bottom_held and stuck.snapshot().bottom_held
    for engine in (free_first, stuck):
        _move(engine, dt, 1.0 * si.FOOT, -60 * si.FOOT / si.MINUTE, 0.5)
    assert free_first.bottom_force == 0.0 and stuck.bottom_force > 0.0


# --- the scenario key: bottom.at_depth (docs/scenario.md) -------------------------------------------

SCENARIO = textwrap.dedent(
    """\
    well: {shape: vertical, depth: "8400 ft", hole_diameter: "6 in"}
    string:
      - cable: {length: "8000 ft", diameter: "0.464 in", weight: "0.321 lb/ft", stretch: "0.770 ft/kft/klb"}
      - tool: {length: "30 ft", od: "2.125 in", id: "0.5 in", weight: "770 lb"}
    bottom: {condition: stuck, at_depth: "8200 ft"}
    solver: {element_length: "50 ft", dt: "1 ms", duration: "1 s"}
    """
)


def test_at_depth_is_read_in_si() -> None:
    bottom = parse_scenario(SCENARIO).bottom
    assert bottom.condition is BottomCondition.STUCK
    assert bottom.at_depth == pytest.approx(8200 * si.FOOT, rel=1e-14)
    assert parse_scenario(SCENARIO.replace('"8200 ft"', '"8030 ft"')).bottom.at_depth == pytest.approx(
        8030 * si.FOOT, rel=1e-14)  # the string's bottom at t = 0: lands on the first slack-off
    assert parse_scenario(SCENARIO.replace("bottom: {condition: stuck, at_depth: \"8200 ft\"}",
                                           "bottom: {condition: stuck}")).bottom.at_depth is None


@pytest.mark.parametrize(
    ("bottom", "message"),
    [
        ('{condition: free, at_depth: "8200 ft"}',
         'bottom.at_depth: a landing depth needs condition "stuck" (the tool becomes stuck where it lands), not "free"'),
        ('{condition: stuck_until, release_force: "1000 lbf", at_depth: "8200 ft"}',
         'bottom.at_depth: a landing depth needs condition "stuck"'),
        ('{at_depth: "8200 ft"}', 'bottom.at_depth: a landing depth needs condition "stuck"'),
        ('{condition: stuck, at_depth: "8500 ft"}',
         'bottom.at_depth: "8500 ft" is deeper than well.depth (8400 ft (2560.32 m))'),
        ('{condition: stuck, at_depth: "8000 ft"}',
         'bottom.at_depth: "8000 ft" is shallower than the bottom of the string at t = 0 (8030 ft (2447.54 m)): '
         "it can only land deeper"),
        ('{condition: stuck, at_depth: "0 ft"}', 'bottom.at_depth: "0 ft" must be greater than zero'),
        ('{condition: stuck, at_depth: "3 s"}', 'bottom.at_depth: "3 s" is a time, expected a length'),
        ('{condition: stuck, at_depht: "8200 ft"}', 'bottom.at_depht: unknown key (did you mean "at_depth"?)'),
    ],
)
def test_bad_at_depth_is_one_line_naming_file_line_and_key(bottom: str, message: str) -> None:
    text = SCENARIO.replace('{condition: stuck, at_depth: "8200 ft"}', bottom)
    with pytest.raises(ScenarioError) as caught:
        parse_scenario(text, source="landing.yaml")
    assert caught.value.exit_code == 2
    error = str(caught.value)
    assert error.startswith("landing.yaml:5: ") and "\n" not in error
    assert message in error


def test_cli_refuses_a_bad_at_depth_with_exit_2(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    path = tmp_path / "landing.yaml"
    path.write_text(SCENARIO.replace('"8200 ft"', '"8500 ft"'))
    assert athena(["simulate", str(path), "--out", str(tmp_path / "out"), "--no-plots"]) == 2
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1 and f"{path}:5: bottom.at_depth:" in err and "Traceback" not in err


def test_compiled_runs_of_steps_land_on_the_same_step() -> None:
    """``Engine.advance`` (compiled runs of steps; a run ends at a step with an event) lands as ``Engine.step``
    does, bit for bit: the landing is handled where both collect the kernel's events."""
    dt = 1e-3
    scenario = _scenario(h=100 * si.FOOT, dt=dt, scheme=SchemeName.SIMPLE, at_depth=3010.5 * si.FOOT)
    stepped, advanced = Engine(scenario), Engine(scenario)
    speeds = [_smooth(k * dt, 60 * si.FOOT / si.MINUTE, 1.0, 3.0) for k in range(1, 3001)]
    speeds += [_smooth(k * dt, -60 * si.FOOT / si.MINUTE, 1.0, 6.0) for k in range(1, 6001)]
    hook = []
    for v in speeds:
        stepped.step(dt, SurfaceCommand(velocity=v))
        hook.append(stepped.hookload)
    velocity = np.array(speeds)
    record = np.empty((velocity.size, kernel.REC_COLUMNS))
    done = 0
    while done < velocity.size:
        done += advanced.advance(dt, np.full(velocity.size - done, np.nan), velocity[done:],
                                 np.zeros(velocity.size - done), record=record[done:])
    assert [(e.time, e.kind, e.detail) for e in advanced.events] == [(e.time, e.kind, e.detail) for e in stepped.events]
    assert [e.kind for e in stepped.events] == ["bottom_stuck"]
    assert advanced.tool_md == stepped.tool_md and advanced.bottom_force == stepped.bottom_force > 0.0
    np.testing.assert_array_equal(record[:, kernel.REC_HOOK], hook)
