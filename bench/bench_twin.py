#!/usr/bin/env python3
"""Bench of the live twin: real-time factor, tick lag and CPU share at 1 ms model dt on the bundled well.

    .venv/bin/python bench/bench_twin.py [--seconds 30] [--dt 0.001] [--elements 1000] [--no-record]
                                         [--well jarring|trip] [--forecast] [--calibration]
                                         [--json out.json]

Starts ``athena_twin`` as its own process (wall time, Fast DDS, a private
domain) on ``config/bags/jarring_stuck_fish.yaml`` (``--elements N``: the
same well with ``solver.element_length`` set so that it has about N elements,
the issue-9 target case is ``--elements 1000``), publishes a scripted
winch speed at 50 Hz from this process (pick up / slack off at 60 ft/min,
as a jarring job does), and reads the node's ``/diagnostics`` (1 Hz
windows) for ``--seconds``.  The first two windows (start-up) are left out.

Reported:

* real-time factor — model seconds advanced per second of the ROS clock
  (1.00 = locked to the clock); mean and minimum over the windows;
* tick lag — how far the model trails the clock after each tick (the age of
  the published outputs); median and worst of the windows' 99th percentiles,
  and the worst single tick;
* CPU share — the node's CPU time per wall second (1.0 = one core), from
  its own accounting and from /proc (all its threads: the live calibration's
  refit thread too), and that of its child processes (the forecast's worker);
* step cost — wall time per model step inside the node, µs: the engine's
  step, and the whole of ``TwinCore.advance_to`` per step (engine + the
  core's own work: inputs, commands, plausibility and load alarms, samples);
  their difference is the twin's overhead per step;
* tick cost — wall time of one tick (advance, publishing and recording the
  samples and alarm lines), mean and 99th percentile, µs, and the tick
  thread's CPU time per tick (what a loaded machine does not inflate);
* overruns — ticks that found the model more than ``max_lag`` behind.

``--forecast`` runs the node's background forecast (``forecast_rate`` 1 Hz,
horizon 30 s); ``--calibration`` its live calibration (``calibration_window``
20 s, ``calibration_period`` 10 s, not applied), which needs a well with
friction and measured hook load and torque: ``--well trip``.  ``--well trip``
is the calibration trip (``config/bags/calibration_trip.yaml``: S-shaped well,
pipe, friction; ``--elements N`` meshes it as above) started at μ_d = 0.15
(the bag's is 0.27: every refit has to move, the costly case), fed by the
bundled bag ``config/bags/calibration_trip/`` played on the wall clock (winch
and top-drive speed, measured hook load and torque, each of its 50 ms stamps
once, looped every 60 s).  Compare with and without on the same ``--well``: run
``--well trip``, ``--well trip --forecast`` and ``--well trip --forecast
--calibration`` one after the other.  With ``--calibration`` the estimates
and failed refits of the run and the last estimate are printed too.

Timing on a shared machine varies with its load: compare runs made one after
the other, and read the load average printed with the figures.
"""

from __future__ import annotations

import argparse
import json
import math
import os
import statistics
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from athena_ros.model import si  # noqa: E402
from athena_ros.ros.testing import RosPeer, TwinProcess, diagnostic_values  # noqa: E402
from athena_ros.twin import topics  # noqa: E402
from athena_ros.twin.forecast import DEFAULT_HORIZON, DEFAULT_RATE  # noqa: E402
from athena_ros.twin.params import DEFAULT_TICK_RATE  # noqa: E402

WELL = ROOT / "config" / "bags" / "jarring_stuck_fish.yaml"  # the jarring from t = 0 (the demo runs in first)
TRIP = ROOT / "config" / "bags" / "calibration_trip.yaml"
TRIP_BAG = ROOT / "config" / "bags" / "calibration_trip"
#: ``--well trip``: the twin starts at this μ_d (the bag's truth is 0.27), so that every refit moves.
TRIP_START_MU = 0.15
SPEED = 60 * si.FOOT / si.MINUTE  # m/s
#: ``--calibration``: calibration_window and calibration_period, s (as test_ros_calibration_live.py).
CALIBRATION_WINDOW = 20.0
CALIBRATION_PERIOD = 10.0


def winch_speed(t: float) -> float:
    """A 30 s jarring cycle: hold 2 s, pick up 8 s, hold 3 s, slack off 8.5 s, hold (m/s, + into the hole)."""
    phase = t % 30.0
    if 2.0 <= phase < 10.0:
        return -SPEED
    if 13.0 <= phase < 21.5:
        return SPEED
    return 0.0


def scenario_with_elements(elements: int | None, folder: Path, well: Path = WELL,
                           dynamic: float | None = None) -> tuple[Path, int]:
    """``well`` with ``solver.element_length`` = string length / ``elements`` (None: as it is) and
    ``friction.dynamic`` = ``dynamic`` (None: as it is), a file in ``folder``.

    Returns the file and the element count its mesh really has (each section gets whole elements).
    """
    import yaml

    from athena_ros.model.engine import Engine
    from athena_ros.scenario import load_scenario

    raw = yaml.safe_load(well.read_text(encoding="utf-8"))
    if elements is not None:
        length = sum(section.length for section in load_scenario(well, live=True).string)
        raw["solver"]["element_length"] = f"{length / elements!r} m"
    if dynamic is not None:
        raw["friction"]["dynamic"] = dynamic  # static_factor: μ_s follows
    out = folder / f"{well.stem}_{elements or 'file'}_elements.yaml"
    out.write_text(yaml.safe_dump(raw, sort_keys=False), encoding="utf-8")
    return out, int(Engine(load_scenario(out, live=True)).node_md.size) - 1


class BagFeed:
    """The bundled calibration bag played on the wall clock: each stamp's messages once, looped."""

    def __init__(self, path: Path) -> None:
        from athena_ros import bag as bags

        by_bag_name = {spec.bag_name: spec for spec in topics.INPUTS}
        grouped: dict[int, list[tuple[topics.TopicSpec, float]]] = {}
        for m in bags.read_bag(path):
            grouped.setdefault(m.timestamp_ns, []).append((by_bag_name[m.topic], float(m.value.data)))
        stamps = sorted(grouped)
        self.t0 = stamps[0]
        self.span_ns = stamps[-1] - stamps[0] + (stamps[1] - stamps[0])  # one interval more: the loop's gap
        self.schedule = [(s - self.t0, grouped[s]) for s in stamps]
        self.loop = 0
        self.next = 0

    def due(self, elapsed_s: float) -> list[tuple[topics.TopicSpec, float]]:
        """The messages whose (looped) stamps have passed since the last call; the newest per topic."""
        now = round(elapsed_s * 1e9)
        out: dict[str, tuple[topics.TopicSpec, float]] = {}
        while self.loop * self.span_ns + self.schedule[self.next][0] <= now:
            for spec, value in self.schedule[self.next][1]:
                out[spec.name] = (spec, value)
            self.next += 1
            if self.next == len(self.schedule):
                self.loop, self.next = self.loop + 1, 0
        return list(out.values())


def cpu_seconds(pid: int) -> float:
    """utime + stime of a process from /proc, s."""
    fields = Path(f"/proc/{pid}/stat").read_text().rsplit(")", 1)[1].split()
    return (int(fields[11]) + int(fields[12])) / os.sysconf("SC_CLK_TCK")


def children_cpu_seconds(pid: int) -> float:
    """utime + stime of the live child processes of ``pid`` (the forecast's worker process), s."""
    total = 0.0
    for stat in Path("/proc").glob("[0-9]*/stat"):
        try:
            fields = stat.read_text().rsplit(")", 1)[1].split()
        except OSError:
            continue  # gone meanwhile
        if int(fields[1]) == pid:
            total += (int(fields[11]) + int(fields[12])) / os.sysconf("SC_CLK_TCK")
    return total


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--seconds", type=float, default=30.0, help="measured run length, s (default 30)")
    parser.add_argument("--dt", type=float, default=0.001, help="model step, s (default 0.001)")
    parser.add_argument("--tick-rate", type=float, default=DEFAULT_TICK_RATE,
                        help=f"node tick rate, Hz (default {DEFAULT_TICK_RATE:g}, the node's)")
    parser.add_argument("--tick-priority", type=int, default=0,
                        help="the node's tick_priority (SCHED_FIFO priority of its tick thread; default 0: normal)")
    parser.add_argument("--elements", type=int, default=None,
                        help="mesh the well into about this many elements (default: the file's 50 ft elements)")
    parser.add_argument("--no-record", action="store_true", help="run the node without recording")
    parser.add_argument("--forecast", action="store_true",
                        help="run the node's background forecast (forecast_rate 1 Hz, horizon 30 s); "
                             "default: off (the baseline to compare with)")
    parser.add_argument("--calibration", action="store_true",
                        help=f"run the node's live calibration (calibration_window {CALIBRATION_WINDOW:g} s, "
                             f"calibration_period {CALIBRATION_PERIOD:g} s, not applied); needs --well trip")
    parser.add_argument("--well", choices=("jarring", "trip"), default="jarring",
                        help="jarring: the demo well fed a scripted winch speed (default); trip: the calibration "
                             "trip fed its bundled bag (speeds, measured hook load and torque)")
    parser.add_argument("--domain-id", type=int, default=None)
    parser.add_argument("--json", type=Path, help="also write the results as JSON here")
    args = parser.parse_args(argv)

    from domain_coordinator import domain_id

    with domain_id() as free:
        domain = args.domain_id if args.domain_id is not None else int(free)
    if args.elements is not None and args.elements < 1:
        parser.error(f"--elements must be at least 1, got {args.elements}")
    if args.calibration and args.well != "trip":
        parser.error("--calibration needs --well trip (the jarring well has no friction to fit and no measured "
                     "hook load)")
    source = TRIP if args.well == "trip" else WELL
    with tempfile.TemporaryDirectory() as tmp:
        well = source
        if args.elements is not None or args.well == "trip":
            well, elements = scenario_with_elements(args.elements, Path(tmp), source,
                                                    TRIP_START_MU if args.well == "trip" else None)
        else:
            from athena_ros.model.engine import Engine
            from athena_ros.scenario import load_scenario

            elements = int(Engine(load_scenario(WELL, live=True)).node_md.size) - 1
        params = {"scenario": well, "dt": args.dt, "tick_rate": args.tick_rate, "record": not args.no_record,
                  "record_dir": tmp, "publish_rate": 50.0,
                  "forecast_rate": DEFAULT_RATE if args.forecast else 0.0, "forecast_horizon": DEFAULT_HORIZON}
        if args.calibration:
            params.update({"calibration_window": CALIBRATION_WINDOW, "calibration_period": CALIBRATION_PERIOD,
                           "calibration_apply": False})
        if args.tick_priority:
            params["tick_priority"] = args.tick_priority
        feed = BagFeed(TRIP_BAG) if args.well == "trip" else None
        with TwinProcess(domain, params, log=Path(tmp) / "twin.log") as twin, RosPeer(domain, "bench") as peer:
            diagnostics = peer.subscribe(topics.DIAGNOSTICS)
            fed = ([topics.WINCH_VELOCITY, topics.TOP_DRIVE_SPEED, topics.HOOKLOAD_MEASURED, topics.TORQUE_MEASURED]
                   if feed is not None else [topics.WINCH_VELOCITY])
            peer.wait_for_subscribers(fed, 90.0)
            start = time.monotonic()
            cpu0, wall0 = cpu_seconds(twin.proc.pid), time.monotonic()
            workers0 = children_cpu_seconds(twin.proc.pid)
            windows = math.ceil(args.seconds) + 2

            def publish() -> None:
                elapsed = time.monotonic() - start
                if feed is None:
                    peer.publish_float(topics.WINCH_VELOCITY, winch_speed(elapsed))
                    return
                for spec, value in feed.due(elapsed):
                    peer.publish_float(spec, value)

            peer.wait_until(lambda: len(diagnostics) >= windows, args.seconds + 60.0, "diagnostics", every=publish)
            cpu1, wall1 = cpu_seconds(twin.proc.pid), time.monotonic()
            workers1 = children_cpu_seconds(twin.proc.pid)
            assert twin.running, twin.output()
            # another twin on this domain (a test elsewhere that picked the same id) would mix its windows in
            others = peer.node.count_publishers(topics.DIAGNOSTICS.name) - 1
    if others > 0 or wall1 - wall0 < 0.75 * windows:  # 1 Hz windows: more of them than seconds came
        print(f"athena_twin bench: {others} other /diagnostics publisher(s) on domain {domain}: the windows would "
              "mix; run again (or pick --domain-id)", file=sys.stderr)
        return 1
    timing = [diagnostic_values(m, "athena_twin: timing") for _, m in diagnostics[2:windows]]
    rows = [t for t in timing if t is not None and "real_time_factor" in t]  # windows of a started model
    if not rows:
        print("athena_twin bench: no diagnostics window of a running model came", file=sys.stderr)
        return 1
    model = [float(t["model_time_s"]) for t in rows]  # one node: its model time grows ~1 s a window
    if any(not 0.0 < b - a < 5.0 for a, b in zip(model, model[1:], strict=False)):
        print(f"athena_twin bench: the windows' model times {model[:6]}... are not one node's (another twin on "
              f"domain {domain}?): run again with another --domain-id", file=sys.stderr)
        return 1
    rtf = [float(t["real_time_factor"]) for t in rows]
    p99 = [float(t["lag_p99_s"]) for t in rows]
    worst = [float(t["lag_max_s"]) for t in rows]
    cpu = [float(t["cpu_share"]) for t in rows]

    def mean_of(key: str) -> float:
        found = [float(t[key]) for t in rows if key in t]
        return statistics.fmean(found) if found else math.nan

    engine_us = mean_of("window_step_cost_us")
    advance_us = mean_of("window_advance_cost_us")
    calibration = [diagnostic_values(m, "athena_twin: calibration") for _, m in diagnostics[:windows]]
    calibration_last = next((c for c in reversed(calibration) if c is not None), None)
    result = {
        "well": str(source.relative_to(ROOT)),
        "elements": elements,
        "dt_s": args.dt,
        "tick_rate_hz": args.tick_rate,
        "tick_priority": int(float(rows[-1].get("tick_priority", 0))),
        "record": not args.no_record,
        "forecast": args.forecast,
        "calibration": args.calibration,
        "windows": len(rows),
        "real_time_factor_mean": statistics.fmean(rtf),
        "real_time_factor_min": min(rtf),
        "tick_lag_p99_s_median": statistics.median(p99),
        "tick_lag_p99_s_worst": max(p99),
        "tick_lag_max_s": max(worst),
        "cpu_share_node": statistics.fmean(cpu),
        "cpu_share_proc": (cpu1 - cpu0) / (wall1 - wall0),
        "cpu_share_workers": (workers1 - workers0) / (wall1 - wall0),
        "step_cost_us": float(rows[-1]["step_cost_us"]),
        "engine_step_us": engine_us,
        "advance_per_step_us": advance_us,
        "twin_overhead_per_step_us": advance_us - engine_us,
        "tick_cost_mean_us": mean_of("tick_cost_mean_us"),
        "tick_cpu_mean_us": mean_of("tick_cpu_mean_us"),
        "tick_cost_p99_us": max((float(t["tick_cost_p99_us"]) for t in rows if "tick_cost_p99_us" in t),
                                default=math.nan),
        "overruns": int(rows[-1]["overruns"]),
        "cpus": os.cpu_count(),
        "load_average": os.getloadavg()[0],
    }
    if calibration_last is not None:
        result["calibration_estimates"] = int(calibration_last["estimates"])
        result["calibration_failed_refits"] = int(calibration_last["failed_refits"])
        result["calibration_last_mu"] = float(calibration_last.get("friction.dynamic", "nan"))
        result["calibration_last_refit_wall_s"] = float(calibration_last.get("last_refit_wall_s", "nan"))
        result["calibration_last_evaluations"] = int(calibration_last.get("last_evaluations", "0"))
    print(f"athena_twin bench: {result['well']}, {elements} elements, dt {args.dt * 1e3:g} ms, "
          f"tick {args.tick_rate:g} Hz (priority {result['tick_priority'] or 'normal'}), record "
          f"{'on' if result['record'] else 'off'}, forecast {'on' if args.forecast else 'off'}, calibration "
          f"{'on' if args.calibration else 'off'}, {len(rows)} one-second windows, {os.cpu_count()} CPUs, "
          f"load average {result['load_average']:.2f}")
    print(f"  real-time factor   mean {result['real_time_factor_mean']:.4f}   min {result['real_time_factor_min']:.4f}")
    print(f"  tick lag p99       median {result['tick_lag_p99_s_median'] * 1e3:.2f} ms   "
          f"worst window {result['tick_lag_p99_s_worst'] * 1e3:.2f} ms   worst tick {result['tick_lag_max_s'] * 1e3:.2f} ms")
    print(f"  CPU share          {result['cpu_share_node']:.3f} of a core (node) / "
          f"{result['cpu_share_proc']:.3f} (/proc) + {result['cpu_share_workers']:.3f} (its worker processes)")
    print(f"  step cost          engine {engine_us:.1f} µs + twin {advance_us - engine_us:.1f} µs = "
          f"{advance_us:.1f} µs per model step (whole run: engine {result['step_cost_us']:.1f} µs)")
    print(f"  tick cost          mean {result['tick_cost_mean_us']:.0f} µs wall, "
          f"{result['tick_cpu_mean_us']:.0f} µs CPU   worst window p99 {result['tick_cost_p99_us']:.0f} µs wall   "
          f"overruns {result['overruns']}")
    if calibration_last is not None:
        print(f"  calibration        {result['calibration_estimates']} estimates, "
              f"{result['calibration_failed_refits']} failed refits, last mu_d {result['calibration_last_mu']:.4g} "
              f"(started at {TRIP_START_MU:g}, the bag's 0.27) in {result['calibration_last_refit_wall_s']:.1f} s wall, "
              f"{result['calibration_last_evaluations']} evaluations")
    if args.json:
        args.json.write_text(json.dumps(result, indent=2) + "\n")
    return 0


if __name__ == "__main__":
    sys.exit(main())
