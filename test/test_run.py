"""The one driver (athena_ros/run.py): cadence, events, statistics, and one set of published numbers.

Live (TwinCore), replay, the bag export of ``simulate`` and the CSV all take their downhole
values from the engine's node points (``Snapshot.tension_at_node`` / ``torque_at_node``): at a
free pipe bottom the tension is exactly 0 (nothing hangs below it), not the element above it.
"""

from __future__ import annotations

import csv
import math
from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest

from athena_ros.model.config import Scenario
from athena_ros.model.engine import Engine, Event, SurfaceCommand
from athena_ros.output import write_timeseries
from athena_ros.replay import replay_bag
from athena_ros.run import NS, Cadence, Run
from athena_ros.scenario import load_scenario
from athena_ros.simulate import simulate
from athena_ros.twin.core import InputKind, TwinCore, TwinSettings
from athena_ros.twin.messages import sample_messages, simulation_samples, write_simulation_bag
from athena_ros.twin.topics import SAMPLE_OUTPUTS
from athena_ros.units import UnitSystem

SCENARIOS = Path(__file__).parent / "data" / "bags" / "scenarios"
#: 4 in × 3.5 in pipe to 10,460 ft, bottom free axially (stuck in rotation only).
FREE_BOTTOM = SCENARIOS / "topdrive_bit_stick.yaml"
T0 = 1_000 * NS


def _short(path: Path, duration: float) -> Scenario:
    scenario = load_scenario(path)
    return replace(scenario, solver=replace(scenario.solver, duration=duration))


@pytest.mark.parametrize(("interval", "dt", "expected"), [
    (0.01, 1e-3, [10, 20, 30]),  # every 10th step
    (2.5e-3, 1e-3, [3, 5, 8, 10]),  # first step at or after k·2.5 ms
    (1e-3, 4e-3, [1, 2, 3]),  # steps longer than the interval: one output each
])
def test_cadence_outputs_at_the_first_step_at_or_after_each_output_time(interval: float, dt: float,
                                                                         expected: list[int]) -> None:
    cadence = Cadence(interval)
    steps = expected[-1]
    due = [k for k in range(1, steps + 1) if cadence.due(k * dt, dt)]
    assert due == expected


def test_cadence_final_step_is_always_an_output() -> None:
    cadence = Cadence(1.0)
    assert not cadence.due(0.5, 0.5)
    assert cadence.due(0.7, 0.2, final=True)
    assert cadence.next_time == 1.0  # a final off-cadence output does not consume the next one


def test_twin_cadence_equals_every_publish_every_th_step_over_a_long_run() -> None:
    """The twin's rule (every m-th step) from the time rule, at model times up to 10⁵ s (28 h)."""
    dt, m = 1e-3, 20
    cadence = Cadence(m * dt)
    cadence.due(99_999.0, dt)  # jump ahead: 10⁸ steps in
    start = round(99_999.0 / dt)
    due = [k for k in range(start + 1, start + 101) if cadence.due(k * dt, dt)]
    assert due == [k for k in range(start + 1, start + 101) if k % m == 0]


class _EventEveryStep(Engine):
    def step(self, dt: float, command: SurfaceCommand) -> None:
        super().step(dt, command)
        self.events.append(Event(time=self.time, kind="jar_firing", detail="test"))


def test_run_returns_each_steps_events_and_keeps_none() -> None:
    run = Run(_EventEveryStep(_short(FREE_BOTTOM, 0.01)), output_interval=2e-3)
    results = [run.step(1e-3, SurfaceCommand(rotary_speed=1.0)) for _ in range(5)]
    assert [len(r.events) for r in results] == [1, 1, 1, 1, 1]
    assert [r.due for r in results] == [False, True, False, True, False]
    assert run.engine.events == [] and run.statistics.events == 5 and run.steps == 5
    assert run.time == pytest.approx(5e-3, abs=1e-15)
    assert run.statistics.max_iterations >= 1


def test_free_bottom_downhole_tension_is_zero_live_and_in_the_csv(tmp_path: Path) -> None:
    """Free pipe bottom (axially): the bottom carries no load, so downhole/tension is 0 N live (TwinCore),
    in simulate's CSV (bottom.tension) and in its bag export, while the element above the bottom
    node (what the twin published before) is in tension (≈ 220 N at 0.5 s)."""
    scenario = load_scenario(FREE_BOTTOM, live=True)
    core = TwinCore(scenario, TwinSettings(dt=1e-3, publish_interval=0.01))
    assert core.downhole_node == core.node_md.size - 1
    core.start(T0)
    core.receive(InputKind.TOP_DRIVE_SPEED, 100 * 2 * math.pi / 60, T0)
    core.advance_to(T0 + NS // 2)
    samples = core.pop_samples()
    assert len(samples) == 51
    element_above = core.snapshot.tension[-1]
    assert element_above > 100.0  # the old published value (element above the node): not the bottom's load
    assert max(abs(s.downhole_tension) for s in samples) <= 1e-9

    result = simulate(_short(FREE_BOTTOM, 0.5))
    write_timeseries(result, tmp_path / "timeseries.csv", UnitSystem.SI)
    with (tmp_path / "timeseries.csv").open() as handle:
        rows = list(csv.DictReader(handle))
    column = next(name for name in rows[0] if name.startswith("bottom.tension"))
    assert max(abs(float(r[column])) for r in rows) <= 1e-9
    assert np.max(np.abs(result.downhole_tension)) <= 1e-9
    # live = CSV on every published scalar at the same times (same engine, same steps)
    live_torque = np.array([s.downhole_torque for s in samples])
    scale = max(1.0, float(np.max(np.abs(result["bottom.torque"]))))
    assert np.max(np.abs(live_torque - result["bottom.torque"])) <= 1e-6 * scale
    assert np.max(np.abs(np.array([s.hookload for s in samples]) - result["hookload"])) <= 1e-6 * float(
        np.max(result["hookload"]))


def test_bag_export_replay_and_simulate_publish_the_same_downhole_values(tmp_path: Path) -> None:
    result = simulate(_short(FREE_BOTTOM, 0.3))
    bag = write_simulation_bag(result, tmp_path / "run")
    replayed = replay_bag(bag, load_scenario(FREE_BOTTOM, live=True), TwinSettings(dt=1e-3, publish_interval=0.01))
    assert len(replayed.samples) == result.time.size
    exported = simulation_samples(result)
    for name in ("downhole_tension", "downhole_torque", "hookload", "surface_torque"):
        ours = np.array([getattr(s, name) for s in replayed.samples])
        theirs = np.array([getattr(s, name) for s in exported])
        scale = max(1.0, float(np.max(np.abs(theirs))))
        assert np.max(np.abs(ours - theirs)) <= 1e-6 * scale, name
    topics = [spec for spec, _ in sample_messages(exported[0])]
    assert tuple(topics) == SAMPLE_OUTPUTS
