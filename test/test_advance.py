"""``Engine.advance``: compiled runs of steps are :meth:`Engine.step` calls, bit for bit (issue 9).

``advance`` exists for speed only (forecasts, calibration and sweeps step thousands of times
between two looks at the state); it must not be a second model.  Each case steps one engine
with ``step`` and a twin with ``advance`` under the same commands and compares the whole flat
state (every row, scalar and the payout state), the events and the per-step record:

* a linear cable pickup (one solve a step), both arithmetics;
* the bench's coupled stick-slip string tripping out (merges at the surface) and in (splits),
  both arithmetics, through geometry refreshes;
* a varying command (a position ramp) and a change of dt part-way (the first steps of a new dt
  are single steps: the scheme's weights depend on the last two);
* a pull-out: the same ``pulled_out`` event and error, with ``advanced`` = the steps done;
* the load watch of the forecast (kernel.watch_loads) against the engine's own readings.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from athena_ros.bench import CASES
from athena_ros.errors import PulledOutError
from athena_ros.model import kernel, si
from athena_ros.model.commands import command_arrays
from athena_ros.model.config import Scenario, Section, SectionKind, SolverSpec, WellShape, WellSpec
from athena_ros.model.engine import Engine, SurfaceCommand


def _same_state(a: Engine, b: Engine) -> None:
    assert a._nodes.shape == b._nodes.shape
    assert np.array_equal(a._nodes, b._nodes, equal_nan=True)
    assert np.array_equal(a._scalars, b._scalars, equal_nan=True)
    assert np.array_equal(a._index, b._index)
    assert np.array_equal(a._spool.state, b._spool.state, equal_nan=True)
    assert a.topology_version == b.topology_version
    assert [(e.time, e.kind, e.detail) for e in a.events] == [(e.time, e.kind, e.detail) for e in b.events]


def _advance_all(engine: Engine, dt: float, position: np.ndarray, velocity: np.ndarray, rotary: np.ndarray,
                 record: np.ndarray) -> None:
    done = 0
    while done < position.size:
        done += engine.advance(dt, position[done:], velocity[done:], rotary[done:], record=record[done:])


@pytest.mark.parametrize("fast", [True, False], ids=["fast", "exact"])
@pytest.mark.parametrize(("case", "elements", "steps"), [
    ("pickup", 200, 3000),
    ("trip_out", 2000, 6000),  # 5 ft elements at 60 ft/min: the first merge after 2.5 s; geometry refreshes
    ("trip_in", 2000, 6000),  # a split after 5 s
])
def test_advance_is_step_bit_for_bit(case: str, elements: int, steps: int, fast: bool) -> None:
    scenario, command = CASES[case](elements)
    stepped, advanced = Engine(scenario, fast_arithmetic=fast), Engine(scenario, fast_arithmetic=fast)
    dt = scenario.solver.dt
    hook, iterations = [], []
    for _ in range(steps):
        stepped.step(dt, command)
        hook.append(stepped.hookload)
        iterations.append(stepped.iterations)
    record = np.full((steps, kernel.REC_COLUMNS), np.nan)
    _advance_all(advanced, dt, *command_arrays([command] * steps), record)
    _same_state(stepped, advanced)
    assert np.array_equal(record[:, kernel.REC_HOOK], hook)
    assert np.array_equal(record[:, kernel.REC_ITER], iterations)
    if case != "pickup":
        assert advanced.topology_version > 0  # the string moved through the surface: splits or merges ran
        assert advanced._geometry_follower is not None


def test_varying_commands_and_a_change_of_dt() -> None:
    """A position ramp with rotation, dt 1 ms then 0.5 ms: each command is the one of its step."""
    scenario, _ = CASES["rotating"](100)
    stepped, advanced = Engine(scenario), Engine(scenario)
    for dt, steps in ((1e-3, 700), (5e-4, 900)):
        k = np.arange(1, steps + 1)
        position = -0.3 * dt * k * (1.0 + k / steps)  # m: the travel at the sheave, accelerating out
        velocity = np.full(steps, np.nan)
        rotary = 10.0 * (1.0 + 0.1 * np.sin(k / 50.0))
        start = stepped.surface_travel
        for j in range(steps):
            stepped.step(dt, SurfaceCommand(position=start + position[j], rotary_speed=rotary[j]))
        record = np.empty((steps, kernel.REC_COLUMNS))
        _advance_all(advanced, dt, start + position, velocity, rotary, record)
        _same_state(stepped, advanced)


def _short_cable(h: float) -> Scenario:
    return Scenario(
        name="pull-out",
        well=WellSpec(shape=WellShape.VERTICAL, depth=3000 * si.FOOT, hole_diameter=6 * si.INCH),
        string=(Section(kind=SectionKind.CABLE, name="cable", length=60 * si.FOOT, od=0.464 * si.INCH,
                        weight_per_length=0.321 * si.POUND_FORCE / si.FOOT, stretch=0.770 / (1000 * si.POUND_FORCE * 1000)),
                Section(kind=SectionKind.TOOL, name="tool", length=30 * si.FOOT, od=3.5 * si.INCH, id=1.5 * si.INCH,
                        weight=100 * si.POUND_FORCE)),
        solver=SolverSpec(element_length=h, dt=1e-3, duration=math.inf),
    )


def test_pull_out_raises_at_the_same_step_with_the_steps_done() -> None:
    scenario = _short_cable(20 * si.FOOT)
    dt = 1e-3
    command = SurfaceCommand(velocity=-10 * si.FOOT)
    stepped, advanced = Engine(scenario), Engine(scenario)
    done = 0
    with pytest.raises(PulledOutError, match="pulled out of the hole") as by_step:
        while True:
            stepped.step(dt, command)
            done += 1
    steps = 10_000
    total = 0
    with pytest.raises(PulledOutError, match="pulled out of the hole") as by_advance:
        while total < steps:
            position, velocity, rotary = command_arrays([command] * (steps - total))
            total += advanced.advance(dt, position, velocity, rotary)
    total += advanced.advanced
    assert 0 < done < steps
    assert total == done
    assert str(by_advance.value) == str(by_step.value)
    _same_state(stepped, advanced)
    assert advanced.events[-1].kind == "pulled_out"


def test_the_watch_is_the_forecasts_check() -> None:
    """kernel.watch_loads gives the downhole tension at the node's point (Engine.point_values) and the
    largest element tension and its element, every step."""
    scenario, command = CASES["rotating"](100)
    engine = Engine(scenario)
    node = 60
    share = float(np.asarray(engine.below_share)[node])
    watch_i = np.array([node, -1, 0], dtype=np.int64)
    watch_f = np.array([share, 1.0])  # a 1 N safe working load: always passed
    steps = 400
    record = np.empty((steps, kernel.REC_COLUMNS))
    done = 0
    while done < steps:
        position, velocity, rotary = command_arrays([command] * (steps - done))
        done += engine.advance(scenario.solver.dt, position, velocity, rotary, record=record[done:],
                               watch=(watch_i, watch_f))
    tension = np.asarray(engine.element_tension)
    last = record[-1]
    assert last[kernel.REC_DOWN] == pytest.approx(engine.snapshot().tension_at_node[node], rel=1e-12)
    assert last[kernel.REC_MAX_T] == tension.max()
    assert int(last[kernel.REC_MAX_T_E]) == int(np.argmax(tension))
    assert np.all(record[:, kernel.REC_FLAGS] == 1)
