"""The forecast (issue 11): engine fork/restore, ``athena forecast`` and the live twin's Forecaster, no ROS.

* ``Engine.fork``: a fork stepped N steps is bit for bit the original stepped N steps, and stepping
  it leaves the original untouched (a jarring case, a stick-slip case with friction, a rotating one);
  ``checkpoint``/``restore`` go back exactly.
* Under the true future motion (``--assume scenario``) the forecast from the state at T *is* the
  simulation from T: every channel of every sample over [T, T+H] to 1e-9 of its range (measured: 0),
  at two meshes; the event times are the run's.
* Under ``hold`` it is the simulation of a scenario whose speeds are held from T on, built
  explicitly; the jar then fires later, at the held scenario's time.
* ``stop``: the surface stops after v²/(2a) (the analytic stopping distance of a constant deceleration).
* Limits: the first step where the tension passes the safe working load, a section's make-up torque
  is passed, the top drive stalls (torque limit): those of the full run, to one step.
* The live Forecaster (twin core, ``hold`` of the current inputs) equals the twin stepped on with
  the same inputs, sample for sample.
* The CLI writes simulate's layout (same columns); bad input is one line, exit 2.
"""

from __future__ import annotations

import csv
import dataclasses
import json
import os
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
from conftest import FOOT, REPO, SCENARIO_DIR

from athena_ros import forecast as offline
from athena_ros.model import si
from athena_ros.model.engine import Engine, SurfaceCommand
from athena_ros.model.timeline import profile_integral, profile_value
from athena_ros.run import NS
from athena_ros.scenario import load_scenario, parse_scenario
from athena_ros.simulate import simulate, surface_command
from athena_ros.twin.core import InputKind, TwinCore, TwinSettings
from athena_ros.twin.forecast import (
    Forecaster,
    LiveForecast,
    LoadLimits,
    downhole_node_of,
    hold_command,
    parse_series_label,
    series_layout_label,
)

JARRING = SCENARIO_DIR / "wireline_jarring.yaml"
STALL = SCENARIO_DIR / "topdrive_stall_vertical.yaml"
STICK_SLIP = SCENARIO_DIR / "wireline_yoyo_slant_stick_slip.yaml"
MINUTE = 60.0


def _arrays(engine: Engine) -> dict[str, np.ndarray]:
    return {k: v.copy() for k, v in vars(engine).items() if isinstance(v, np.ndarray)}


def _same(a: dict[str, np.ndarray], b: dict[str, np.ndarray]) -> bool:
    return a.keys() == b.keys() and all(np.array_equal(a[k], b[k], equal_nan=True) for k in a)


def _with(path: Path, **solver: object) -> object:
    scenario = load_scenario(path)
    return dataclasses.replace(scenario, solver=dataclasses.replace(scenario.solver, **solver))


# --------------------------------------------------------------------------- fork / restore


@pytest.mark.parametrize(("path", "split", "steps"), [(JARRING, 2000, 600), (STICK_SLIP, 1500, 1500), (STALL, 400, 800)])
def test_a_fork_steps_bit_for_bit_like_its_original_and_leaves_it_alone(path: Path, split: int, steps: int) -> None:
    scenario = load_scenario(path)
    engine = Engine(scenario)
    dt = scenario.solver.dt
    for k in range(1, split + 1):
        engine.step(dt, surface_command(scenario, k * dt))
    fork = engine.fork()
    before = _arrays(engine)
    assert fork.scenario is engine.scenario and fork._nodes is not engine._nodes
    for k in range(split + 1, split + steps + 1):
        fork.step(dt, surface_command(scenario, k * dt))
    assert _same(_arrays(engine), before), "stepping the fork changed the original"
    assert not _same(_arrays(fork), before), "the fork did not move"
    fork_events = [(e.time, e.kind) for e in fork.pop_events()]
    for k in range(split + 1, split + steps + 1):
        engine.step(dt, surface_command(scenario, k * dt))
    assert _same(_arrays(engine), _arrays(fork))
    assert [(e.time, e.kind) for e in engine.pop_events()] == fork_events
    assert engine.snapshot().hookload == fork.snapshot().hookload


def test_restore_returns_to_the_checkpoint_exactly_and_keeps_it_reusable() -> None:
    scenario = load_scenario(JARRING)
    engine = Engine(scenario)
    dt = scenario.solver.dt
    for k in range(1, 1001):
        engine.step(dt, surface_command(scenario, k * dt))
    saved = engine.checkpoint()
    at_save = _arrays(engine)
    view = engine._nodes
    for _ in range(2):
        for k in range(1001, 2501):
            engine.step(dt, surface_command(scenario, k * dt))
        assert engine.pop_events(), "the jar fired after the checkpoint"
        engine.restore(saved)
        assert _same(_arrays(engine), at_save)
        assert engine._nodes is view, "restore writes arrays of the same shape in place"
        assert engine.time == pytest.approx(1.0, abs=1e-12)
    other = Engine(load_scenario(STALL))
    with pytest.raises(ValueError, match="same scenario"):
        engine.restore(other)


# --------------------------------------------------------------------------- offline forecast vs the run


def _compare(full: object, run: offline.ForecastRun, *, tolerance: float) -> None:
    """Every channel of every sample of the horizon against the whole run's, to ``tolerance`` of its range."""
    time = full.time  # type: ignore[attr-defined]
    result = run.result
    inside = (time >= run.at - 1e-12) & (time <= result.time[-1] + 1e-12)  # T' may be T less rounding
    np.testing.assert_array_equal(time[inside], result.time)
    for name, values in result.channels.items():
        expected = np.asarray(full[name])[inside]  # type: ignore[index]
        if values.dtype.kind in "US":
            assert list(values) == list(expected), name
            continue
        scale = max(float(np.nanmax(np.abs(expected))) if expected.size else 0.0, 1.0)
        assert np.nanmax(np.abs(values - expected)) <= tolerance * scale, name


@pytest.mark.parametrize("element_ft", [50.0, 25.0])
def test_forecast_under_the_true_motion_is_the_run_from_t(element_ft: float) -> None:
    scenario = _with(JARRING, element_length=element_ft * FOOT)
    full = simulate(scenario)
    run = offline.run_forecast(scenario, at=1.5, horizon=1.5, plan=offline.scenario_plan())
    _compare(full, run, tolerance=1e-9)
    fire = [e.time for e in full.events if e.kind == "jar_firing"]
    assert run.forecast.jar_fire_time == fire[0]
    assert [(e.time, e.kind) for e in run.forecast.events] == [(e.time, e.kind) for e in full.events if e.time > 1.5]
    assert run.forecast.jar_fire_in == pytest.approx(fire[0] - 1.5, abs=1e-12)
    # the forecaster's largest downhole tension over the horizon is at least every sample's
    assert run.forecast.max_downhole_tension >= float(np.max(full.downhole_tension[full.time >= 1.5])) - 1e-9


def test_forecast_under_the_true_motion_matches_a_stall_and_a_stick_slip_run() -> None:
    for path, at, horizon in ((STALL, 3.0, 1.0), (STICK_SLIP, 1.0, 1.5)):
        scenario = load_scenario(path)
        scenario = dataclasses.replace(scenario, solver=dataclasses.replace(scenario.solver, duration=at + horizon))
        full = simulate(scenario)
        run = offline.run_forecast(scenario, at=at, horizon=horizon, plan=offline.scenario_plan())
        _compare(full, run, tolerance=1e-9)
        stalls = [e.time for e in full.events if e.kind == "torque_limit" and e.time > at]
        if path == STALL:
            assert stalls, "the top drive stalls within the horizon"
            assert run.forecast.event_time("torque_limit") == stalls[0]
            assert "TOP-DRIVE STALL in" in run.forecast.alarm_text()


def _held(scenario: object, at: float, horizon: float) -> object:
    """The scenario with its speed held from ``at`` on, built by hand: (0, 0), (at, v(at)), (at+H, v(at))."""
    from athena_ros.model.timeline import profile_value

    surface = scenario.surface  # type: ignore[attr-defined]
    v = profile_value(surface.velocity, at)
    points = tuple(p for p in surface.velocity if p[0] < at) + ((at, v), (at + horizon, v))
    return dataclasses.replace(scenario, surface=dataclasses.replace(surface, velocity=points),  # type: ignore[arg-type]
                               solver=dataclasses.replace(scenario.solver, duration=at + horizon))  # type: ignore[attr-defined]


@pytest.mark.parametrize(("at", "horizon"), [(1.0, 3.0), (0.5, 5.0)])
def test_hold_is_the_simulation_with_the_speeds_held(at: float, horizon: float) -> None:
    """The pickup ramps to 60 ft/min over 1 s; held at 0.5 s it stays at 30 ft/min and the jar fires later.

    dt = 2⁻¹⁰ s makes every step time an exact binary fraction, so the hand-built held profile gives
    the steps before T the very commands the scenario's own profile gives (the hook load is the
    reaction of a 2.4e14 N/m hold spring: a 1e-16 m difference of the commanded surface position
    would show as 0.02 N), and the comparison is exact.
    """
    text = JARRING.read_text().replace('velocity: [["0 s", "0 ft/min"], ["1 s", "-60 ft/min"], ["3 s", "-60 ft/min"]]',
                                       'velocity: [["0 s", "0 ft/min"], ["1 s", "-60 ft/min"], ["2 s", "-120 ft/min"]]')
    text = text.replace('duration: "3 s"', 'duration: "6 s"').replace("refine: [", "# refine: [")
    text = text.replace('dt: "1 ms"', 'dt: "0.9765625 ms"').replace('output_interval: "1 ms"', 'output_interval: "0.9765625 ms"')
    scenario = parse_scenario(text)
    held = _held(scenario, at, horizon)
    full_held = simulate(held)
    run = offline.run_forecast(scenario, at=at, horizon=horizon, plan=offline.hold_plan())
    _compare(full_held, run, tolerance=1e-9)
    speed = -30 * FOOT / MINUTE if at == 0.5 else -60 * FOOT / MINUTE
    np.testing.assert_allclose(run.result.surface_velocity, speed, rtol=1e-12)
    fire_held = next(e.time for e in full_held.events if e.kind == "jar_firing")
    assert abs(run.forecast.jar_fire_time - fire_held) <= scenario.solver.dt
    fire_true = next(e.time for e in simulate(scenario).events if e.kind == "jar_firing")
    assert run.forecast.jar_fire_time > fire_true + 0.05, "held speed is slower: the jar fires later"


def test_stop_decelerates_to_rest_over_the_stopping_distance() -> None:
    scenario = load_scenario(SCENARIO_DIR / "cable_pickup_stuck_tool.yaml")
    for deceleration in (0.5, 2.0):
        run = offline.run_forecast(scenario, at=1.0, horizon=4.0, plan=offline.stop_plan(deceleration))
        v0 = -300 * FOOT / MINUTE
        t = run.result.time - run.at
        expected = np.where(t < abs(v0) / deceleration, v0 + deceleration * t, 0.0)
        np.testing.assert_allclose(run.result.surface_velocity, expected, atol=1e-9)
        planned = run.planned.surface.velocity
        commanded = profile_integral(planned, run.at + run.horizon) - profile_integral(planned, run.at)
        assert commanded == pytest.approx(-v0**2 / (2 * deceleration), rel=1e-9)
        # the string's top node comes to rest with the winch, after about the stopping distance (it is the
        # top node, not the winch: it also moves with its element's stretch, 0.3 % here on a moving string)
        assert abs(run.result["surface.velocity"][-1]) < 1e-6
        travelled = run.result["surface.displacement"][-1] - run.result["surface.displacement"][0]
        assert travelled == pytest.approx(-v0**2 / (2 * deceleration), rel=1e-2)


def test_a_profile_file_yaml_and_csv_give_the_same_forecast(tmp_path: Path) -> None:
    scenario = load_scenario(JARRING)
    yaml_plan = tmp_path / "plan.yaml"
    yaml_plan.write_text('motion:\n  velocity: [["0 s", "-60 ft/min"], ["0.5 s", "-120 ft/min"]]\n')
    csv_plan = tmp_path / "plan.csv"
    ftps = -60.0 / MINUTE
    csv_plan.write_text(f"time_s,velocity_ftps\n0,{ftps!r}\n0.5,{2 * ftps!r}\n")
    a = offline.run_forecast(scenario, at=1.5, horizon=1.0, plan=offline.read_plan(yaml_plan))
    b = offline.run_forecast(scenario, at=1.5, horizon=1.0, plan=offline.read_plan(csv_plan))
    np.testing.assert_allclose(a.result.surface_velocity, b.result.surface_velocity, rtol=1e-12)
    # ft/s → m/s rounds the CSV's speeds at 1e-16: the hold spring's reaction shows it at ~0.03 N (3e-6)
    np.testing.assert_allclose(a.result["hookload"], b.result["hookload"], rtol=1e-5)
    assert a.result.surface_velocity[-1] == pytest.approx(-120 * FOOT / MINUTE, rel=1e-12)
    # faster than holding 60 ft/min: the jar fires sooner
    held = offline.run_forecast(scenario, at=1.5, horizon=1.0, plan=offline.hold_plan())
    assert a.forecast.jar_fire_time < held.forecast.jar_fire_time


def test_the_limits_pass_when_the_run_passes_them() -> None:
    scenario = load_scenario(SCENARIO_DIR / "cable_pickup_stuck_tool.yaml")
    full = simulate(scenario)
    swl = 0.5 * (float(full["max_tension"][0]) + float(full["max_tension"].max()))
    crossing = full.time[np.argmax(full["max_tension"] > swl)]
    run = offline.run_forecast(scenario, at=0.5, horizon=4.0, plan=offline.scenario_plan(), safe_working_load=swl)
    (passed,) = [p for p in run.forecast.limits if p.code == "SAFE WORKING LOAD"]
    interval = scenario.solver.output_interval or scenario.solver.dt
    assert crossing - interval - scenario.solver.dt <= passed.time <= crossing + 1e-12
    assert f"SAFE WORKING LOAD in {passed.time - 0.5:.2f} s" in run.forecast.alarm_text()
    # make-up torque: a pipe whose connections are rated below the stall torque (7000 ft·lbf)
    text = STALL.read_text().replace('od: "5 in", id: "4.276 in"}', 'od: "5 in", id: "4.276 in", makeup_torque: "5000 ft*lbf"}')
    stall = parse_scenario(text)
    stall = dataclasses.replace(stall, solver=dataclasses.replace(stall.solver, duration=4.0, output_interval=1e-3))
    full = simulate(stall)
    over = np.abs(full["max_torque"]) > 5000 * si.FOOT * si.POUND_FORCE
    run = offline.run_forecast(stall, at=0.3, horizon=3.7, plan=offline.scenario_plan())
    (passed,) = [p for p in run.forecast.limits if p.code.startswith("MAKE-UP TORQUE")]
    assert passed.code == "MAKE-UP TORQUE drill_pipe"
    assert abs(passed.time - full.time[np.argmax(over)]) <= stall.solver.dt + 1e-12


def test_a_moving_string_fork_and_forecast_tag_td_when_the_run_does() -> None:
    """drill_pipe_trip_tag_td: pipe paid in at the surface (nodes enter, arrays grow), TD tagged at
    ~121 s.  A fork taken during the run-in steps bit for bit like the original through new nodes and
    the tag; the forecast from 100 s under the true motion is the run (td_tag at the run's time), and
    under hold (20 ft/min, the same motion here until 124 s) it tags TD at the same step."""
    scenario = load_scenario(SCENARIO_DIR / "drill_pipe_trip_tag_td.yaml")
    scenario = dataclasses.replace(scenario, solver=dataclasses.replace(scenario.solver, duration=130.0))
    full = simulate(scenario)
    tags = [e.time for e in full.events if e.kind == "td_tag"]
    assert tags and 100.0 < tags[0] < 130.0
    run = offline.run_forecast(scenario, at=100.0, horizon=30.0, plan=offline.scenario_plan())
    _compare(full, run, tolerance=1e-9)
    assert run.forecast.event_time("td_tag") == tags[0]
    held = offline.run_forecast(scenario, at=100.0, horizon=30.0, plan=offline.hold_plan())
    assert abs(held.forecast.event_time("td_tag") - tags[0]) <= scenario.solver.dt + 1e-9
    block = offline.forecast_block(run, offline.UnitSystem.SI)
    assert block["td_tag_s"] == tags[0]

    engine = Engine(scenario)
    dt = scenario.solver.dt
    for k in range(1, round(118.0 / dt) + 1):
        engine.step(dt, surface_command(scenario, k * dt))
    fork = engine.fork()
    before, nodes_before = _arrays(engine), engine._nodes.shape
    for k in range(round(118.0 / dt) + 1, round(125.0 / dt) + 1):
        fork.step(dt, surface_command(scenario, k * dt))
    assert _same(_arrays(engine), before)
    assert any(e.kind == "td_tag" for e in fork.pop_events())
    for k in range(round(118.0 / dt) + 1, round(125.0 / dt) + 1):
        engine.step(dt, surface_command(scenario, k * dt))
    engine.pop_events()
    assert _same(_arrays(engine), _arrays(fork))
    assert engine._nodes.shape == fork._nodes.shape and nodes_before[1] <= engine._nodes.shape[1]


# --------------------------------------------------------------------------- the live forecaster


def test_the_live_forecaster_under_hold_is_the_twin_stepped_on_with_the_same_inputs() -> None:
    scenario = load_scenario(JARRING, live=True)
    settings = TwinSettings(dt=1e-3, publish_interval=0.1)
    core = TwinCore(scenario, settings)
    core.start(0)
    speed = -60 * FOOT / MINUTE

    def feed(until: float) -> None:  # the winch speed every 0.1 s (fresh: never stale), the model up to ``until``
        while core.model_time < until - 1e-9:
            stamp = core.model_stamp_ns
            core.receive(InputKind.WINCH_VELOCITY, speed, stamp)
            core.advance_to(stamp + round(0.1 * NS), skip=False)

    feed(1.0)
    core.pop_samples()
    start = core.model_time
    forecaster = Forecaster(dt=settings.dt, horizon=2.0, downhole_node=core.downhole_node,
                            limits=LoadLimits.of(scenario, core.engine))
    command = hold_command(core)
    assert command == SurfaceCommand(velocity=speed, rotary_speed=None)
    result = forecaster.run(core.engine.fork(), start_time=start, command=command)
    assert result.time.size == 21 and result.series_step == pytest.approx(0.1)
    feed(start + 2.0)
    samples = {round(s.model_time * 1e6): s for s in core.pop_samples()}
    for t, hook, down in zip(result.time[1:], result.hookload[1:], result.downhole_tension[1:], strict=True):
        sample = samples[round(t * 1e6)]
        assert hook == sample.hookload and down == sample.downhole_tension
    fired = [e.time for e in core.recent_events if e.kind == "jar_firing"]
    assert fired and result.jar_fire_time == pytest.approx(fired[0], abs=1e-9)
    assert 0 < result.jar_fire_in < 2.0


@pytest.mark.parametrize("worker", ["process", "thread"])
def test_the_live_forecast_forks_at_a_tick_and_hands_back_the_result_of_its_worker(worker: str) -> None:
    """LiveForecast: due by model time, the fork taken at the tick (the twin steps on meanwhile), the
    result stamped with the tick's model time and equal to a Forecaster run on a fork made there; the
    safe working load is the core's parameter at the tick."""
    scenario = load_scenario(JARRING, live=True)
    settings = TwinSettings(dt=1e-3, publish_interval=0.1, safe_working_load=2500.0)
    core = TwinCore(scenario, settings)
    core.start(0)
    core.receive(InputKind.WINCH_VELOCITY, -60 * FOOT / MINUTE, 0)
    core.advance_to(round(0.5 * NS), skip=False)
    live = LiveForecast(scenario, dt=1e-3, rate=2.0, horizon=2.0, worker=worker)
    try:
        stamp = core.model_stamp_ns
        reference = Forecaster(dt=1e-3, horizon=2.0, downhole_node=core.downhole_node,
                               limits=LoadLimits.of(scenario, core.engine, safe_working_load=2500.0)).run(
            core.engine.fork(), start_time=core.model_time, command=hold_command(core))
        assert live.tick(core) and not live.tick(core), "due once per period of model time"
        core.advance_to(round(0.9 * NS), skip=False)  # the live model goes on while the worker forecasts
        assert live.wait(60.0), "the forecast ends"
        taken = live.take()
        assert taken is not None and live.take() is None
        assert taken[0] == stamp and live.completed == 1 and live.failures == 0, live.last_error
        result = taken[1]
        np.testing.assert_array_equal(result.hookload, reference.hookload)
        assert result.jar_fire_time == reference.jar_fire_time is not None
        assert result.alarm_text() == reference.alarm_text() and "SAFE WORKING LOAD in" in result.alarm_text()
        assert not live.tick(core), "at 0.9 s the next (1.0 s) is not due yet"
        core.advance_to(round(1.0 * NS), skip=False)
        assert live.tick(core), "one period (0.5 s) later it is"
        assert live.wait(60.0)
    finally:
        live.close()
    core.advance_to(round(1.5 * NS), skip=False)
    with pytest.raises(RuntimeError, match="shutdown"):
        live.tick(core)  # closed: no worker takes it


def test_series_label_round_trip_and_downhole_node() -> None:
    assert series_layout_label(0.1) == "dt=0.1"
    assert parse_series_label(series_layout_label(0.025)) == 0.025
    with pytest.raises(ValueError, match="not a forecast series label"):
        parse_series_label("md")
    engine = Engine(load_scenario(JARRING))
    assert downhole_node_of(engine.scenario, engine) == engine.probe_nodes["toolstring"]


# --------------------------------------------------------------------------- the CLI


def _athena(*args: object) -> subprocess.CompletedProcess[str]:
    """``athena ARGS`` from this checkout (``python -m athena_ros.cli`` with it first on the path)."""
    env = {**os.environ, "PYTHONPATH": os.pathsep.join([str(REPO), os.environ.get("PYTHONPATH", "")])}
    return subprocess.run([sys.executable, "-m", "athena_ros.cli", *map(str, args)], capture_output=True, text=True,
                          timeout=600, check=False, env=env, cwd=REPO)


def test_cli_writes_simulates_layout_with_a_forecast_block(tmp_path: Path) -> None:
    sim, out = tmp_path / "sim", tmp_path / "forecast"
    assert _athena("simulate", JARRING, "--out", sim, "--no-plots", "--quiet", "--units", "oilfield").returncode == 0
    done = _athena("forecast", JARRING, "--at", "1.5", "--horizon", "1.5", "--out", out,
                   "--safe-working-load", "3000 lbf", "--units", "oilfield")
    assert done.returncode == 0, done.stderr
    simulated = json.loads((sim / "summary.json").read_text())
    fire = next(e["time_s"] for e in simulated["jar_events"] if e["event"] == "firing")
    assert f"jar fires in {fire - 1.5:.3f} s" in done.stdout
    for name in ("timeseries.csv", "summary.json", "run", "tension.png", "torque.png", "forecast.png"):
        assert (out / name).exists(), name
    with (sim / "timeseries.csv").open() as handle:
        sim_header = next(csv.reader(handle))
    with (out / "timeseries.csv").open() as handle:
        rows = list(csv.reader(handle))
    assert rows[0] == sim_header
    assert float(rows[1][0]) == pytest.approx(1.5) and float(rows[-1][0]) == pytest.approx(3.0)
    summary = json.loads((out / "summary.json").read_text())
    block = summary["forecast"]
    assert block["jar_fire_s"] == fire and block["horizon_s"] == 1.5
    assert summary["simulated_seconds"] == pytest.approx(1.5)
    assert [e["event"] for e in summary["events"]] == ["jar_firing", "jar_open"]
    assert block["limits_passed"][0]["code"] == "SAFE WORKING LOAD"
    assert block["safe_working_load"] == pytest.approx(3000.0)


def test_cli_same_columns_as_simulate(tmp_path: Path) -> None:
    sim, out = tmp_path / "sim", tmp_path / "forecast"
    assert _athena("simulate", STALL, "--out", sim, "--no-plots", "--quiet").returncode == 0
    done = _athena("forecast", STALL, "--at", "2", "--horizon", "1", "--assume", "stop", "--out", out, "--no-plots")
    assert done.returncode == 0, done.stderr
    with (sim / "timeseries.csv").open() as a, (out / "timeseries.csv").open() as b:
        assert next(csv.reader(a)) == next(csv.reader(b))
    assert not (out / "forecast.png").exists()


@pytest.mark.parametrize(
    ("args", "message"),
    [
        (("--assume", "bogus"), "--assume 'bogus': choose one of hold, stop, scenario, profile"),
        (("--assume", "profile"), "--assume profile needs one FILE"),
        (("--assume", "hold", "x.yaml"), "--assume hold takes no file"),
        (("--assume", "profile", "/nonexistent/plan.yaml"), "no such file"),
        (("--horizon", "0"), "--horizon must be a finite number in (0"),
        (("--horizon", "nan"), "--horizon must be a finite number"),
        (("--at", "-1"), "--at must be a finite number in [0"),
        (("--safe-working-load", "5 m"), "--safe-working-load"),
    ],
)
def test_cli_bad_input_is_one_line_and_exit_2(tmp_path: Path, args: tuple[str, ...], message: str) -> None:
    base = {"--at": "1", "--horizon": "1"}
    argv: list[str] = []
    given = dict(zip(args[::2], args[1::2], strict=False)) if args[0] != "--assume" else {}
    for key, value in base.items():
        argv += [key, given.get(key, value)]
    if args[0] == "--assume":
        argv += list(args)
    elif args[0] == "--safe-working-load":
        argv += list(args)
    done = _athena("forecast", JARRING, *argv, "--out", tmp_path / "out")
    assert done.returncode == 2, done.stderr
    lines = done.stderr.strip().splitlines()
    assert len(lines) == 1 and "Traceback" not in done.stderr
    assert message in lines[0], lines[0]
    assert not (tmp_path / "out").exists()


@pytest.mark.parametrize(
    ("name", "text", "message"),
    [
        ("plan.csv", "time_s,speed\n0,1\n", "the header needs time_s and one of"),
        ("plan.csv", "time_s,velocity_mps\n0,1\n0,2\n", "line 3: time 0 s must be after the previous one"),
        ("plan.csv", "time_s,velocity_mps\n1,1\n", "must start at 0 s"),
        ("plan.yaml", "motion:\n  velocity: [[\"0 s\", \"5 lbf\"]]\n", "plan.yaml:2"),
        ("plan.yaml", "motion:\n  speed: 3\n", "speed"),
    ],
)
def test_cli_bad_profile_files(tmp_path: Path, name: str, text: str, message: str) -> None:
    plan = tmp_path / name
    plan.write_text(text)
    done = _athena("forecast", JARRING, "--at", "1", "--horizon", "1", "--assume", "profile", plan,
                   "--out", tmp_path / "out")
    assert done.returncode == 2, done.stderr
    lines = done.stderr.strip().splitlines()
    assert len(lines) == 1 and message in lines[0], lines


def test_hold_of_a_position_profile_keeps_its_speed_over_the_last_step() -> None:
    """A depth-counter profile (position) held at T moves on at its speed over the last step before T:
    the commanded depth change grows linearly at that speed from where it was at T (continuous), and
    the string's top node follows (within 1 %: on a moving string it also moves with its element's stretch)."""
    text = JARRING.read_text().replace(
        'velocity: [["0 s", "0 ft/min"], ["1 s", "-60 ft/min"], ["3 s", "-60 ft/min"]]',
        'position: [["0 s", "0 ft"], ["1 s", "-0.5 ft"], ["3 s", "-2.5 ft"]]')
    scenario = parse_scenario(text)
    run = offline.run_forecast(scenario, at=0.5, horizon=1.5, plan=offline.hold_plan())
    speed = -0.5 * FOOT / 1.0
    np.testing.assert_allclose(run.result.surface_velocity, speed, rtol=1e-6)
    t = run.result.time - run.at
    planned = run.planned.surface.position
    commanded = np.array([profile_value(planned, x) for x in run.result.time])
    np.testing.assert_allclose(commanded - profile_value(planned, run.at), speed * t, rtol=1e-9, atol=1e-12)
    assert profile_value(planned, run.at) == pytest.approx(profile_value(scenario.surface.position, 0.5), abs=1e-15)
    surface = run.result["surface.displacement"]
    np.testing.assert_allclose(surface - surface[0], speed * t, rtol=1e-2, atol=1e-5)
