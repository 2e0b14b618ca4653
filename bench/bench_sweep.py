#!/usr/bin/env python3
"""Bench of ``athena sweep``: members per minute of the bundled sweep on a 2-worker local cluster.

    .venv/bin/python bench/bench_sweep.py [--workers 2] [--members 9] [--scenario config/sweeps/slant_pickup.yaml]
                                          [--json out.json]

The bundled sweep (docs/ensembles.md) is a grid of ``--members`` values of
``friction.dynamic`` from 0.15 to 0.35 over ``config/sweeps/slant_pickup.yaml``
(a 4 s pickup in a 45° slant well, 100 ft elements, 2 ms steps).  Measured:

* the start of the ``LocalCluster`` (worker processes, imports);
* a warm-up round, one member per worker, so that every worker has loaded the
  numba kernels from their cache (a cold worker's first member pays that once);
* the sweep itself, submit to last result (:func:`athena_ros.sweep.run`):
  members per minute, and each member's seconds in its worker;
* the same members run one after the other in this process (``simulate``),
  for the per-member overhead of going through Dask (pickling the scenario,
  scheduling, sending the arrays back).

It prints one bench line and, with ``--json``, writes the numbers.  Not a test:
it measures; test/test_sweep.py checks what the sweep computes.
"""

from __future__ import annotations

import argparse
import json
import statistics
import sys
import time
from pathlib import Path
from typing import Any

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from athena_ros import cluster, sweep  # noqa: E402
from athena_ros.simulate import simulate  # noqa: E402

DEFAULT_SCENARIO = ROOT / "config" / "sweeps" / "slant_pickup.yaml"


def run(scenario: Path, *, workers: int, members: int) -> dict[str, Any]:
    """The bench's numbers (seconds, members per minute)."""
    vary = [sweep.parse_vary(f"friction.dynamic=0.15:0.35:{members}")]
    start = time.perf_counter()
    with cluster.dask_client(workers=workers) as client:
        cluster_start_s = time.perf_counter() - start
        warm = sweep.prepare(scenario, [sweep.parse_vary(f"friction.dynamic=0.2:0.3:{workers}")])
        sweep.run(warm, client)  # every worker loads the kernels once
        done = sweep.run(sweep.prepare(scenario, vary), client)
    failed = [m for m in done.members if m.status != "ok"]
    if failed:
        raise SystemExit(f"bench_sweep: member {failed[0].index} failed: {failed[0].error}")
    in_worker = [m.wall_s for m in done.members]
    prepared = sweep.prepare(scenario, vary)
    serial = []
    for member in prepared.members:
        assert member.scenario is not None
        t0 = time.perf_counter()
        simulate(member.scenario)
        serial.append(time.perf_counter() - t0)
    per_member_s = statistics.fmean(serial)
    return {
        "scenario": str(scenario.relative_to(ROOT) if scenario.is_relative_to(ROOT) else scenario),
        "members": members,
        "workers": done.workers,
        "cluster_start_s": cluster_start_s,
        "sweep_wall_s": done.wall_s,
        "members_per_minute": 60.0 * members / done.wall_s,
        "member_in_worker_s_mean": statistics.fmean(in_worker),
        "member_serial_s_mean": per_member_s,
        "serial_members_per_minute": 60.0 / per_member_s,
        "overhead_per_member_s": done.wall_s * done.workers / members - statistics.fmean(in_worker),
    }


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--workers", type=int, default=2)
    parser.add_argument("--members", type=int, default=9)
    parser.add_argument("--scenario", type=Path, default=DEFAULT_SCENARIO)
    parser.add_argument("--json", type=Path, default=None)
    args = parser.parse_args(argv)
    numbers = run(args.scenario.resolve(), workers=args.workers, members=args.members)
    print(
        f"bench_sweep: {numbers['members']} members of {numbers['scenario']} on {numbers['workers']} workers: "
        f"{numbers['members_per_minute']:.0f} members/min (sweep {numbers['sweep_wall_s']:.2f} s after a "
        f"{numbers['cluster_start_s']:.1f} s cluster start); a member {numbers['member_in_worker_s_mean']:.3f} s "
        f"in its worker, {numbers['member_serial_s_mean']:.3f} s alone in-process "
        f"({numbers['serial_members_per_minute']:.0f}/min serial); Dask overhead "
        f"{numbers['overhead_per_member_s']:.3f} s per member"
    )
    if args.json is not None:
        args.json.write_text(json.dumps(numbers, indent=2) + "\n", encoding="utf-8")
    return 0


if __name__ == "__main__":
    sys.exit(main())
