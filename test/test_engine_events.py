"""Engine events can be drained (issue 7): nothing in the engine grows without bound in a long run."""

from __future__ import annotations

from dataclasses import replace

import pytest
from conftest import example, with_solver

from athena_ros.model.config import BitStick
from athena_ros.model.engine import Engine
from athena_ros.simulate import simulate, surface_command


def test_pop_events_returns_each_event_once_and_empties_the_list() -> None:
    """Top-drive stall (``topdrive_stall_vertical.yaml``), bit stuck at 0.5 s and released at 4.5 s:
    draining every 100 steps yields exactly the events an undrained run records, in order, and the
    engine holds none after each drain."""
    base = example("topdrive_stall_vertical")
    scenario = with_solver(replace(base, bottom=replace(base.bottom, bit_stick=BitStick(at=0.5, release_at=4.5))),
                           duration=5.5)
    reference = [(e.time, e.kind) for e in simulate(scenario).events]
    assert {"bit_stick", "torque_limit", "bit_release"} <= {kind for _, kind in reference}

    engine = Engine(scenario)
    drained = []
    dt = scenario.solver.dt
    steps = round(scenario.solver.duration / dt)
    for k in range(1, steps + 1):
        engine.step(dt, surface_command(scenario, k * dt))
        if k % 100 == 0:
            drained += [(e.time, e.kind) for e in engine.pop_events()]
            assert engine.events == []
    drained += [(e.time, e.kind) for e in engine.pop_events()]
    assert [kind for _, kind in drained] == [kind for _, kind in reference]
    assert [t for t, _ in drained] == pytest.approx([t for t, _ in reference], abs=1e-6)
    assert engine.pop_events() == []
