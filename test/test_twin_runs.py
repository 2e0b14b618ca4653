"""The live core's compiled runs (TwinCore._advance_run, Run.advance, Engine.advance with the load screen,
kernel.screen_step): a tick's steps taken in one compiled run give the model, samples, alarms, residuals
and statistics of step-by-step stepping bit for bit.

Each case drives two cores with the same calls: the core as it runs live, and the same core on an engine
whose ``step`` is overridden (a subclass that only calls ``Engine.step``), which the core steps one by one.
The feed has what ends a run early: inputs stamped between steps, a stale winch velocity, measured hook
loads (the measured-vs-predicted comparison), jar fires (engine events), a safe working load that the
pickups pass (the screen flags those steps and the full checks word the alarm), nodes entering and leaving
at the surface and a pull-out past the top section (refused, the surface held).  Each case also asserts that
most steps were taken in compiled runs, so that the comparison cannot pass by never batching.
"""

from __future__ import annotations

import math
import random
from dataclasses import replace
from pathlib import Path
from typing import Any

import numpy as np
import pytest
from conftest import FOOT, INCH, LBF, cable, make_scenario, tube

from athena_ros.model.config import Scenario, SectionKind
from athena_ros.model.engine import Engine, SurfaceCommand
from athena_ros.scenario import load_scenario
from athena_ros.twin.core import NS, InputKind, TwinCore, TwinSettings
from athena_ros.twin.depth import PULLED_OUT

ROOT = Path(__file__).resolve().parents[1]
JARRING = ROOT / "config" / "bags" / "jarring_stuck_fish.yaml"
T0 = 1_000 * NS
MS = 1_000_000


class _StepByStep(Engine):
    """The same engine, stepped one by one by the core (it batches only an unmodified ``Engine.step``)."""

    def step(self, dt: float, command: SurfaceCommand) -> None:
        super().step(dt, command)


def _pair(scenario: Scenario, settings: TwinSettings) -> tuple[TwinCore, TwinCore]:
    batched = TwinCore(scenario, settings)
    single = TwinCore(scenario, settings, engine_factory=_StepByStep)
    for core in (batched, single):
        core.start(T0)
    return batched, single


def _feed(cores: tuple[TwinCore, TwinCore], script: list[tuple[int, InputKind | None, float]]) -> None:
    """``script``: (clock ns, input or None, value), in clock order: advance both cores to the clock, then
    give both the input stamped at that clock."""
    for clock, kind, value in script:
        for core in cores:
            core.advance_to(clock, skip=False)
            if kind is not None:
                core.receive(kind, value, clock)


def _same_sample(a: Any, b: Any) -> None:
    assert a._fields == b._fields
    for name, x, y in zip(a._fields, a, b, strict=True):
        if isinstance(x, np.ndarray) or isinstance(y, np.ndarray):
            assert np.array_equal(x, y, equal_nan=True), name
        elif isinstance(x, float) and math.isnan(x):
            assert isinstance(y, float) and math.isnan(y), name
        else:
            assert x == y, name


def _assert_same(batched: TwinCore, single: TwinCore) -> None:
    samples_a, samples_b = batched.pop_samples(), single.pop_samples()
    assert len(samples_a) == len(samples_b) > 0
    for a, b in zip(samples_a, samples_b, strict=True):
        _same_sample(a, b)
    assert batched.pop_alarms() == single.pop_alarms()
    assert batched.pop_residuals() == single.pop_residuals()
    for name in ("steps", "nonconverged_steps", "max_iterations", "engine_events", "load_ratio", "model_stamp_ns",
                 "late_inputs", "reinitialisations"):
        assert getattr(batched, name) == getattr(single, name), name
    assert list(batched.recent_events) == list(single.recent_events)
    assert batched.active_alarms == single.active_alarms
    assert np.array_equal(batched.engine.element_tension, single.engine.element_tension)
    assert batched.engine.hookload == single.engine.hookload
    assert single.compiled_steps == 0
    assert batched.compiled_steps > 0.7 * batched.steps, (batched.compiled_steps, batched.steps)


def _jarring_script(*, seed: int) -> list[tuple[int, InputKind | None, float]]:
    """Irregular ticks (1–9 ms), a winch velocity at ~50 Hz off the step grid and a measured hook load at
    10 Hz, 18 s: pick up at 60 ft/min from 0.3 s to 9 s (the jar fires), no velocity from 9 s to 10.6 s
    (it goes stale after input_timeout, 1 s: the surface is held), slack off from 10.6 s."""
    rng = random.Random(seed)
    script: list[tuple[int, InputKind | None, float]] = []
    clock, next_input, next_load = T0, T0 + 300 * MS + 370_000, T0 + 1_130_000
    end = T0 + 18 * NS
    speed = 60.0 * FOOT / 60.0
    while clock < end:
        clock += rng.randint(1, 9) * MS + rng.randint(0, 999) * 1000
        while next_input <= clock:
            t = (next_input - T0) / NS
            if not 9.0 < t < 10.6:  # the outage
                script.append((next_input, InputKind.WINCH_VELOCITY, -speed if t < 9.0 else speed))
            next_input += 20 * MS + rng.randint(-2_000, 2_000) * 1000
        while next_load <= clock:
            script.append((next_load, InputKind.HOOKLOAD, 15_000.0 + rng.uniform(-500.0, 500.0)))
            next_load += 100 * MS
        script.append((clock, None, 0.0))
    script.sort(key=lambda item: item[0])
    return script


@pytest.mark.slow
@pytest.mark.parametrize("swl", [None, 17_500.0])
def test_compiled_runs_reproduce_step_by_step_jarring(swl: float | None) -> None:
    """The bench's jarring well (config/bags/jarring_stuck_fish.yaml), 18 s: the jar fires, the input goes
    stale, residuals; with a safe working load of 17.5 kN (static hook load ~14.9 kN, the jar's up-release
    adds 5.3 kN) the pickup passes it (SAFE WORKING LOAD worded by the full checks on the steps the screen
    flags)."""
    scenario = load_scenario(JARRING, live=True)
    batched, single = _pair(scenario, TwinSettings(dt=1e-3, publish_interval=0.02, max_lag=60.0,
                                                   safe_working_load=swl))
    _feed((batched, single), _jarring_script(seed=7))
    alarms = [e.code for e in batched._alarm_events]
    _assert_same(batched, single)
    assert batched.engine_events > 0  # the jar fired
    assert ("SAFE WORKING LOAD" in alarms) == (swl is not None)
    assert any(code.startswith("STALE INPUT") for code in alarms)


def test_compiled_runs_reproduce_step_by_step_through_payout_and_pull_out() -> None:
    """A 30 m cable and tool (3 m elements): run in at 2 m/s (nodes enter at the surface), then pulled out
    at 5 m/s past the top section (PULLED OUT, the surface held), then run back in."""
    short = (cable(30.0, name="cable"), tube(SectionKind.TOOL, 10.0 * FOOT, 3.5 * INCH, 1.5 * INCH,
                                              weight=300.0 * LBF, name="tool"))
    scenario = make_scenario(short, depth=1000.0, element_length=3.0, duration=1.0)
    batched, single = _pair(scenario, TwinSettings(dt=1e-3, publish_interval=0.01, max_lag=60.0))
    script: list[tuple[int, InputKind | None, float]] = []
    clock = T0
    for seconds, velocity in ((5.0, 2.0), (12.0, -5.0), (4.0, 2.0)):
        for _ in range(round(seconds / 0.1)):
            script.append((clock, InputKind.WINCH_VELOCITY, velocity))
            script.extend((clock + k * 4 * MS, None, 0.0) for k in range(1, 25))
            clock += 100 * MS
    _feed((batched, single), script)
    codes = [e.code for e in batched._alarm_events]
    nodes = {s.node_md.size for s in batched._samples if s.node_md is not None}
    _assert_same(batched, single)
    assert PULLED_OUT in codes
    assert len(nodes) > 3  # nodes entered and left


SCENARIOS = sorted((ROOT / "config" / "scenarios").glob("*.yaml"))


@pytest.mark.parametrize("path", SCENARIOS, ids=[p.stem for p in SCENARIOS])
def test_lean_sample_is_the_snapshot_sample(path: Path) -> None:
    """Run.sample from Engine.sample_values (the twin's path: no Snapshot) against the sample of the
    step's Snapshot (run.sample_of), at every downhole choice (the default node and each probe), over
    steps that run in, pick up and rotate (md probes follow the moving string): equal bit for bit."""
    from athena_ros.run import Run

    scenario = load_scenario(path)
    engine = Engine(scenario)
    runs = [Run(engine, output_interval=1.0, downhole_node=engine.n_nodes // 2)]
    runs += [Run(engine, output_interval=1.0, downhole_probe=name) for name in engine.probe_nodes]
    compared = 0
    for k in range(600):
        velocity = 1.5 if k < 300 else -1.5
        engine.step(1e-3, SurfaceCommand(velocity=velocity, rotary_speed=2.0 if k > 450 else None))
        if k % 60 == 59:
            for run in runs:
                run._snapshot = None
                lean = run.sample(stamp_ns=k, model_time=k * 1e-3)
                assert run._snapshot is None  # no Snapshot was made for it
                _ = run.snapshot
                _same_sample(lean, run.sample(stamp_ns=k, model_time=k * 1e-3))
                compared += 1
    assert compared == 10 * len(runs)


@pytest.mark.parametrize("case", ["pickup", "rotating"])
def test_run_advance_is_run_step_through_a_divergence(case: str) -> None:
    """Run.advance against Run.step on twin engines of the bench's cases: the same steps, model time,
    statistics, due outputs and results, and a NaN put into the state mid-run ends the run at that
    step with its ConvergenceError, counted as Run.step counts it."""
    from athena_ros.bench import CASES
    from athena_ros.model import kernel
    from athena_ros.run import Run

    scenario, command = CASES[case](60)
    dt = scenario.solver.dt
    one, other = Engine(scenario), Engine(scenario)
    by_step, by_run = Run(one, output_interval=7 * dt), Run(other, output_interval=7 * dt)
    m = 20
    position = np.full(m, math.nan)
    velocity = np.full(m, math.nan if command.velocity is None else command.velocity)
    rotary = np.full(m, 0.0 if command.rotary_speed is None else command.rotary_speed)
    record = np.zeros((m, kernel.REC_COLUMNS))
    results = []
    for block in range(6):
        if block == 4:  # a non-finite state: the next step diverges
            for engine in (one, other):
                engine._nodes[kernel.R_U + engine._index[kernel.I_RING_U], 30] = math.nan
        result = by_run.advance(dt, position, velocity, rotary, record)
        assert result is not None
        for _ in range(by_run.advanced):
            expected = by_step.step(dt, command, time=(by_step.steps + 1) * dt)
        assert result.time == expected.time == by_run.time == by_step.time
        assert (result.iterations, result.converged, result.due) == (expected.iterations, expected.converged,
                                                                     expected.due)
        assert (result.error is None) == (expected.error is None)
        assert replace(by_run.statistics, step_wall_time=0.0) == replace(by_step.statistics, step_wall_time=0.0)
        results.append(result)
        if result.error is not None:
            break
    assert [r.due for r in results[:4]] == [True] * 4  # each run ended at its output (every 7th step)
    assert results[-1].error is not None and "diverged" in str(results[-1].error)
    assert by_run.advanced == 1  # the run that diverged ended at the bad step
