"""The hole bottom as a compression-only contact (issue 10, model.md §8; kernel.hole_bottom).

Analytic case (statics of a bar): a uniform pipe of length L hangs in a vertical, dry,
frictionless hole whose bottom (TD) is a gap g below the pipe's bottom.  The surface slacks
off by g + Δ: the pipe descends freely by g, sets down on TD, and the further Δ compresses it
uniformly (bottom fixed, top moved by Δ): the set-down weight is ``F = EA·Δ/L``, the hook load
``W − F`` and the bottom probe's tension (the bottom force) ``−F``.  Picking up again by more
than Δ lifts it off: hook load W, bottom force 0.  The bottom node never goes below TD by more
than the contact's tolerance (kernel.TD_TOLERANCE, 1 µm) plus the hold spring's give.
Run with both schemes, two meshes and steps, and both arithmetics (kernel.step_fast and the
exact kernel.step).
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from athena_ros.model import kernel, si
from athena_ros.model.config import (
    BottomCondition,
    BottomSpec,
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
from athena_ros.model.geometry_update import current_node_md
from athena_ros.model.mesh import build_mesh

FT = si.FOOT
IN = si.INCH
LENGTH = 5000.0 * FT
GAP = 2.0 * FT
SET_DOWN = 1.5 * FT  # Δ: slack-off beyond the tag
RAMP = 20.0  # s, each smooth surface move
HOLD = 10.0  # s, settling after each move (damping ζ ≈ 0.2 on the first mode)


def _scenario(element: float, dt: float, scheme: SchemeName, bottom: BottomSpec | None = None) -> Scenario:
    return Scenario(
        name="tubing set down on TD",
        well=WellSpec(shape=WellShape.VERTICAL, depth=LENGTH + GAP, hole_diameter=6.0 * IN),
        string=(Section(kind=SectionKind.PIPE, length=LENGTH, od=2.875 * IN, id=2.441 * IN),),
        solver=SolverSpec(element_length=element, dt=dt, duration=1e3, scheme=scheme),
        damping=DampingSpec(viscous=20.0),
        bottom=bottom or BottomSpec(),
    )


def _smooth(t: float, start: float, distance: float) -> float:
    """A cosine ramp of ``distance`` over RAMP seconds from ``start`` (no step in velocity)."""
    x = min(max((t - start) / RAMP, 0.0), 1.0)
    return distance * 0.5 * (1.0 - math.cos(math.pi * x))


def _run(engine: Engine, dt: float, moves: list[float]) -> tuple[list[tuple[float, float]], float]:
    """Surface moves (each a ramp then a hold), returning (hook load, bottom force) after each hold and
    the largest depth of the bottom node below TD over the run."""
    td = engine.scenario.well.depth
    position = 0.0
    t = 0.0
    readings = []
    below = -math.inf
    for move in moves:
        start = t
        base = position
        while t < start + RAMP + HOLD - 1e-9:
            t += dt
            position = base + _smooth(t, start, move)
            engine.step(dt, SurfaceCommand(position=position))
            below = max(below, float(current_node_md(engine)[-1]) - td)
        snap = engine.snapshot()
        readings.append((snap.hookload, snap.probe("bottom").tension))
    return readings, below


@pytest.mark.parametrize(("element", "dt", "scheme", "fast"), [
    (50.0 * FT, 1e-3, SchemeName.SIMPLE, True),
    (25.0 * FT, 5e-4, SchemeName.FORWARD, True),
    (50.0 * FT, 1e-3, SchemeName.FORWARD, False),
    (25.0 * FT, 5e-4, SchemeName.SIMPLE, False),
])
def test_set_down_weight_and_lift_off(element: float, dt: float, scheme: SchemeName, fast: bool) -> None:
    scenario = _scenario(element, dt, scheme)
    engine = Engine(scenario, fast_arithmetic=fast)
    weight = engine.hookload
    mesh = build_mesh(scenario.string, element_length=element)
    ea = mesh.properties[0].axial_stiffness
    set_down = ea * SET_DOWN / LENGTH  # F = EA·Δ/L
    assert weight == pytest.approx(mesh.node_buoyed_weight.sum(), rel=1e-9)
    assert set_down / weight == pytest.approx(0.53, rel=0.01)  # half the weight set down

    readings, below = _run(engine, dt, [GAP + SET_DOWN, -(SET_DOWN + 2.0 * GAP)])
    (hook_down, bottom_down), (hook_up, bottom_up) = readings
    assert hook_down == pytest.approx(weight - set_down, abs=2e-3 * weight)
    assert bottom_down == pytest.approx(-set_down, rel=2e-3)
    assert hook_up == pytest.approx(weight, rel=2e-3)
    assert bottom_up == 0.0
    assert below < kernel.TD_TOLERANCE + 1e-7  # never through the hole bottom

    kinds = [(e.kind, e.time) for e in engine.pop_events()]
    assert [k for k, _ in kinds] == ["td_tag", "td_lift_off"]
    tag, lift = kinds[0][1], kinds[1][1]
    # The pipe moves with the surface while it hangs free: it tags when the surface has come down by the
    # gap (a small lag: the wave travel time L/C and the damping's drag stretch), lifts off once the
    # surface is back above where it tagged by the set-down stretch.
    assert _smooth(tag, 0.0, GAP + SET_DOWN) == pytest.approx(GAP, abs=0.02 * GAP)
    back = GAP + SET_DOWN - _smooth(lift, RAMP + HOLD, SET_DOWN + 2.0 * GAP)
    assert back == pytest.approx(GAP, abs=0.02 * GAP)


def test_on_bottom_survives_a_state_round_trip() -> None:
    scenario = _scenario(100.0 * FT, 1e-3, SchemeName.SIMPLE)
    engine = Engine(scenario)
    _run(engine, 1e-3, [GAP + SET_DOWN])
    state = engine.state
    assert state.on_bottom and state.bottom_axial_hold is not None
    hook = engine.hookload
    engine.state = state
    engine.step(1e-3, SurfaceCommand(position=GAP + SET_DOWN))
    assert engine.hookload == pytest.approx(hook, rel=1e-6)
    snap = engine.snapshot()
    assert not snap.probe("bottom").stuck  # standing on TD is not being stuck


def test_a_stuck_bottom_is_not_a_td_contact() -> None:
    """A stuck bottom holds the node where it hangs; the hole bottom never acts on it (no events)."""
    scenario = _scenario(100.0 * FT, 1e-3, SchemeName.SIMPLE, BottomSpec(condition=BottomCondition.STUCK))
    engine = Engine(scenario)
    _run(engine, 1e-3, [GAP + SET_DOWN])
    assert [e.kind for e in engine.pop_events()] == []
    assert not math.isnan(engine._scalars[kernel.S_BOT_AX]) and engine._scalars[kernel.S_TD_DOWN] == 0.0


def test_string_as_long_as_the_hole_starts_at_td_unloaded() -> None:
    """A string exactly as long as the hole has its bottom at TD at t = 0: no contact force yet, and the
    round-off of a hanging string does not tag; slacking off tags at once."""
    scenario = _scenario(100.0 * FT, 1e-3, SchemeName.SIMPLE)
    scenario = Scenario(**{**scenario.__dict__, "well": WellSpec(shape=WellShape.VERTICAL, depth=LENGTH,
                                                                 hole_diameter=6.0 * IN)})
    engine = Engine(scenario)
    weight = engine.hookload
    for _ in range(2000):
        engine.step(1e-3, SurfaceCommand())
    assert engine.pop_events() == []
    assert engine.hookload == pytest.approx(weight, rel=1e-7)
    readings, _ = _run(engine, 1e-3, [SET_DOWN])
    assert [e.kind for e in engine.pop_events()] == ["td_tag"]
    ea = build_mesh(scenario.string, element_length=100.0 * FT).properties[0].axial_stiffness
    assert readings[0][0] == pytest.approx(weight - ea * SET_DOWN / LENGTH, abs=2e-3 * weight)
    assert np.isfinite(readings[0][1])
