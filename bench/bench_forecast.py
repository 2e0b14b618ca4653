#!/usr/bin/env python3
"""Bench of the forecast: a 30 s forecast of the bundled well meshed into ~1,000 elements, at 1 ms.

    .venv/bin/python bench/bench_forecast.py [--elements 1000] [--horizon 30] [--dt 0.001] [--repeats 5] [--json F]

What the live node does once per ``1/forecast_rate`` (athena_ros/twin/forecast.py): fork the twin's
engine (``Engine.fork``) and project it ``--horizon`` s ahead under the current inputs held
(``Forecaster.run``: the engine's own step, the downhole tension, the series and the load limits
watched every step).  The well is the jarring well (config/bags/jarring_stuck_fish.yaml: the live twin's demo well with the fish stuck from t = 0)
meshed like ``bench_twin.py --elements``, picked up at 60 ft/min for 1 s before the fork, so the
forecast sees the jar fire.  Reported (best and median of ``--repeats``): the fork, the forecast's
wall time, the same steps as a bare ``Engine.advance`` (the engine's share), and their
difference per step (the forecaster's own work).  The goal (issue 11): ≤ 0.3 s for 30 s at 1,000
elements.  Not a test: it measures, on whatever machine runs it (a shared machine varies).
"""

from __future__ import annotations

import argparse
import json
import statistics
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from athena_ros.model import si  # noqa: E402
from athena_ros.model.commands import command_arrays  # noqa: E402
from athena_ros.model.engine import Engine, SurfaceCommand  # noqa: E402
from athena_ros.scenario import load_scenario  # noqa: E402
from athena_ros.twin.forecast import Forecaster, LoadLimits, downhole_node_of, fixed_steps  # noqa: E402

SPEED = -60 * si.FOOT / si.MINUTE  # m/s, a pickup


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--elements", type=int, default=1000, help="about this many elements (default 1000)")
    parser.add_argument("--horizon", type=float, default=30.0, help="forecast horizon, s (default 30)")
    parser.add_argument("--dt", type=float, default=0.001, help="model step, s (default 0.001)")
    parser.add_argument("--repeats", type=int, default=5, help="timed forecasts (default 5)")
    parser.add_argument("--json", type=Path, help="also write the results as JSON here")
    args = parser.parse_args(argv)
    sys.path.insert(0, str(ROOT / "bench"))
    from bench_twin import scenario_with_elements

    with tempfile.TemporaryDirectory() as tmp:
        path, elements = scenario_with_elements(args.elements, Path(tmp))
        scenario = load_scenario(path, live=True)
    engine = Engine(scenario)
    command = SurfaceCommand(velocity=SPEED)
    for _ in range(round(1.0 / args.dt)):
        engine.step(args.dt, command)
    forecaster = Forecaster(dt=args.dt, horizon=args.horizon, downhole_node=downhole_node_of(scenario, engine),
                            limits=LoadLimits.of(scenario, engine, safe_working_load=1e5))
    forecaster.run(engine.fork(), start_time=engine.time, command=command)  # JIT warm-up
    forks, walls, bares = [], [], []
    result = None
    for _ in range(max(1, args.repeats)):
        begin = time.perf_counter()
        fork = engine.fork()
        forks.append(time.perf_counter() - begin)
        begin = time.perf_counter()
        result = forecaster.run(fork, start_time=engine.time, command=command)
        walls.append(time.perf_counter() - begin)
        bare = engine.fork()
        position, velocity, rotary = command_arrays([command] * len(fixed_steps(engine.time, args.dt, args.horizon)))
        begin = time.perf_counter()
        done = 0
        while done < position.size:  # the same steps, no watch and no series: the engine's share
            done += bare.advance(args.dt, position[done:], velocity[done:], rotary[done:])
        bares.append(time.perf_counter() - begin)
    assert result is not None
    per_step = (statistics.median(walls) - statistics.median(bares)) / result.steps
    out = {
        "well": "config/bags/jarring_stuck_fish.yaml",
        "elements": elements,
        "horizon_s": args.horizon,
        "dt_s": args.dt,
        "steps": result.steps,
        "fork_ms_best": 1e3 * min(forks),
        "forecast_s_best": min(walls),
        "forecast_s_median": statistics.median(walls),
        "engine_steps_s_median": statistics.median(bares),
        "forecaster_overhead_us_per_step": 1e6 * per_step,
        "jar_fire_in_s": result.jar_fire_in,
        "goal_s": 0.3,
    }
    print(f"forecast {args.horizon:g} s at dt {args.dt:g} s, {elements} elements ({result.steps} steps):")
    print(f"  fork               {out['fork_ms_best']:.2f} ms (best)")
    print(f"  forecast           best {out['forecast_s_best']:.3f} s, median {out['forecast_s_median']:.3f} s "
          f"(goal 0.3 s)")
    print(f"  bare engine steps  median {out['engine_steps_s_median']:.3f} s; the forecaster adds "
          f"{out['forecaster_overhead_us_per_step']:.2f} µs per step")
    print(f"  jar fires in       {result.jar_fire_in:.3f} s")
    if args.json:
        args.json.write_text(json.dumps(out, indent=2) + "\n")
    return 0


if __name__ == "__main__":
    sys.exit(main())
