#!/usr/bin/env python3
"""Bench of the twin core's memory over time: RSS over an hour of simulated live operation.

    .venv/bin/python bench/bench_memory.py [--minutes 60] [--dt 0.001] [--elements 100] [--json out.json]

Runs :class:`~athena_ros.twin.core.TwinCore` (no ROS, no recording: the live
path's own state) on the jarring well (``config/bags/jarring_stuck_fish.yaml``, the fish stuck from t = 0)
meshed into ``--elements`` elements, for ``--minutes`` of model time, as fast
as it goes, the way the node drives it:

* the demo's surface motion (pick up / slack off at 60 ft/min, the jar firing
  and re-cocking every cycle: engine events) sent as winch velocity at 50 Hz,
  a measured hook load at 50 Hz, and one implausible reading a minute (the
  rejection path: alarm lines, counters);
* ``advance_to`` every 4 ms of model time (the node's 250 Hz tick), samples
  and alarm lines collected after each, ``diagnostics()`` once a second.

It prints the resident set size (``VmRSS``) every ``--report`` minutes after a
garbage collection, the growth from the first report (after warm-up: numba,
the first allocations) to the last, and the lengths of the core's buffers.
The target is a growth under 5 MB for an hour.  Not a test (it measures); the
test suite runs :func:`run` for a few seconds and checks the buffer lengths.
"""

from __future__ import annotations

import argparse
import gc
import json
import math
import resource
import sys
import time
from dataclasses import replace
from pathlib import Path
from typing import Any

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from athena_ros.model.config import Scenario  # noqa: E402
from athena_ros.scenario import load_scenario  # noqa: E402
from athena_ros.twin.core import NS, InputKind, TwinCore, TwinSettings  # noqa: E402

WELL = ROOT / "config" / "bags" / "jarring_stuck_fish.yaml"
T0 = 1_704_067_200 * NS
TICK_NS = 4_000_000  # the node's 250 Hz tick
INPUT_NS = 20_000_000  # 50 Hz inputs
DIAGNOSTICS_NS = NS


def rss_bytes() -> int:
    """The process's resident set size now (``/proc/self/status`` VmRSS; peak RSS where there is no /proc)."""
    try:
        for line in Path("/proc/self/status").read_text().splitlines():
            if line.startswith("VmRSS:"):
                return int(line.split()[1]) * 1024
    except OSError:
        pass
    return int(resource.getrusage(resource.RUSAGE_SELF).ru_maxrss) * 1024


def well(elements: int) -> tuple[Scenario, np.ndarray, np.ndarray]:
    """The demo well meshed into about ``elements`` elements, and its surface-velocity profile (t s, v m/s)."""
    recorded = load_scenario(WELL)
    velocity = recorded.surface.velocity
    assert velocity is not None
    t = np.array([p[0] for p in velocity])
    v = np.array([p[1] for p in velocity])
    scenario = load_scenario(WELL, live=True)
    length = sum(s.length for s in scenario.string)
    scenario = replace(scenario, solver=replace(scenario.solver, element_length=length / elements))
    return scenario, t, v


def run(minutes: float, *, dt: float = 1e-3, elements: int = 100, report_minutes: float = 5.0,
        glitch_seconds: float = 60.0, echo: bool = True) -> dict[str, Any]:
    """Drive the core for ``minutes`` of model time; RSS reports, buffer lengths (the longest seen before
    each collection) and counters.  One implausible velocity reading every ``glitch_seconds``."""
    scenario, profile_t, profile_v = well(elements)
    core = TwinCore(scenario, TwinSettings(dt=dt, max_pending=4096, max_lag=60.0))
    core.start(T0)
    period = float(profile_t[-1])
    end = T0 + round(minutes * 60 * NS)
    report_ns = max(TICK_NS, round(report_minutes * 60 * NS))
    glitch_ns = round(glitch_seconds * NS)
    next_input, next_tick, next_diag, next_glitch, next_report = T0, T0, T0, T0 + glitch_ns, T0 + report_ns
    reports: list[tuple[float, int]] = []
    samples = alarm_lines = 0
    longest = dict.fromkeys(core.pending_counts, 0)
    wall = time.perf_counter()
    gc.collect()
    reports.append((0.0, rss_bytes()))
    while next_tick <= end:
        while next_input <= next_tick:
            t = ((next_input - T0) / NS) % period
            velocity = float(np.interp(t, profile_t, profile_v))
            core.receive(InputKind.WINCH_VELOCITY, velocity, next_input)
            core.receive(InputKind.HOOKLOAD, core.snapshot.hookload, next_input)  # a "measurement"
            if next_input >= next_glitch:
                core.receive(InputKind.WINCH_VELOCITY, velocity - 25.0, next_input)  # rejected: > 3 g
                next_glitch += glitch_ns
            next_input += INPUT_NS
        core.advance_to(next_tick, skip=False)
        for name, length in core.pending_counts.items():
            longest[name] = max(longest[name], length)
        samples += len(core.pop_samples())
        alarm_lines += len(core.pop_alarms())
        if next_tick >= next_diag:
            core.diagnostics(next_tick, {"window_clock_s": 1.0, "window_skipped_s": 0.0})
            next_diag += DIAGNOSTICS_NS
        if next_tick >= next_report:
            gc.collect()
            reports.append(((next_tick - T0) / NS / 60, rss_bytes()))
            if echo:
                minute, rss = reports[-1]
                print(f"  {minute:6.1f} min  RSS {rss / 2**20:8.2f} MiB  ({time.perf_counter() - wall:6.0f} s wall)",
                      flush=True)
            next_report += report_ns
        next_tick += TICK_NS
    gc.collect()
    reports.append(((next_tick - TICK_NS - T0) / NS / 60, rss_bytes()))
    first = reports[1][1] if len(reports) > 2 else reports[0][1]
    return {
        "minutes": minutes,
        "dt_s": dt,
        "elements": int(core.node_md.size - 1),
        "steps": core.steps,
        "wall_s": time.perf_counter() - wall,
        "rss_mib": [(m, r / 2**20) for m, r in reports],
        "rss_growth_mib": (reports[-1][1] - first) / 2**20,
        "samples": samples,
        "alarm_lines": alarm_lines,
        "engine_events": core.engine_events,
        "rejected": core.input_counts(InputKind.WINCH_VELOCITY)["rejected"],
        "longest_buffers": longest,
        "buffers_at_end": core.pending_counts,
    }


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--minutes", type=float, default=60.0, help="model time to run (default 60)")
    parser.add_argument("--dt", type=float, default=1e-3, help="model step, s (default 0.001)")
    parser.add_argument("--elements", type=int, default=100, help="elements of the mesh (default 100)")
    parser.add_argument("--report", type=float, default=5.0, help="minutes between RSS reports (default 5)")
    parser.add_argument("--json", type=Path, help="also write the results here")
    args = parser.parse_args()
    print(f"twin core, {args.elements} elements, dt {args.dt:g} s, {args.minutes:g} min of model time")
    result = run(args.minutes, dt=args.dt, elements=args.elements, report_minutes=args.report)
    growth = result["rss_growth_mib"]
    print(f"steps {result['steps']}, {result['wall_s']:.0f} s wall; samples {result['samples']}, "
          f"alarm lines {result['alarm_lines']}, engine events {result['engine_events']}, "
          f"rejected inputs {result['rejected']}")
    print("longest buffers: " + ", ".join(f"{k} {v}" for k, v in result["longest_buffers"].items()))
    verdict = "within" if growth < 5.0 else "OVER"
    print(f"RSS growth after warm-up: {growth:+.2f} MiB ({verdict} the 5 MB target)")
    if args.json:
        args.json.write_text(json.dumps(result, indent=2, default=float))
    return 0 if math.isfinite(growth) else 1


if __name__ == "__main__":
    sys.exit(main())
