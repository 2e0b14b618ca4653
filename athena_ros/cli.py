"""The ``athena`` command: ``simulate``, ``steady``, ``bench`` and the ROS verbs (``twin``, ``play``, ``replay``, ``demo``).

Every :class:`~athena_ros.errors.AthenaError` becomes one clear line on stderr
and its exit code (2 bad input, 1 a failure of the run itself); no traceback.
Argument errors are one line too (:class:`~athena_ros.cliutil.OneLineParser`).
Every command writes its ``--out`` folder through
:func:`athena_ros.outdir.output_folder`: checked before the run, staged beside
the target, moved into place only when complete, an older output replaced
whole.
"""

from __future__ import annotations

import argparse
import sys
from collections.abc import Sequence
from pathlib import Path
from typing import Any

from athena_ros.cliutil import print_error
from athena_ros.errors import AthenaError


def _simulate(args: argparse.Namespace) -> int:
    from athena_ros.outdir import output_folder, writing
    from athena_ros.output import write_plots, write_summary, write_timeseries
    from athena_ros.scenario import load_scenario
    from athena_ros.simulate import simulate
    from athena_ros.twin.messages import write_simulation_bag
    from athena_ros.units import UnitSystem

    scenario = load_scenario(args.scenario)
    out = Path(args.out)
    system = UnitSystem(args.units)
    with output_folder(out, command="athena simulate") as staging:  # checked now; in place when complete
        progress = _progress_bar(scenario.name, enabled=not args.quiet)
        try:
            result = simulate(scenario, progress=progress)
        finally:
            progress.close()
        with writing(staging / "timeseries.csv"):
            write_timeseries(result, staging / "timeseries.csv", system)
        with writing(staging / "summary.json"):
            write_summary(result, staging / "summary.json", system)
        with writing(staging / "run"):
            write_simulation_bag(result, staging / "run")
        written = [] if args.no_plots else write_plots(result, staging, system)
    print(
        f"{scenario.name}: {result.steps} steps, {result.time[-1]:.3f} s simulated in {result.wall_seconds:.2f} s "
        f"(real-time factor {result.real_time_factor:.1f}); wrote {out / 'timeseries.csv'}, {out / 'summary.json'}, "
        f"{out / 'run'}" + (f" and {len(written)} plots" if written else "")
    )
    for warning in result.warnings:
        print(f"warning: {warning}", file=sys.stderr)
    return 0


class _Progress:
    """A tqdm bar that appears only for runs longer than a couple of seconds."""

    def __init__(self, label: str, enabled: bool) -> None:
        self.bar: Any = None
        self.enabled = enabled and sys.stderr.isatty()
        self.label = label

    def __call__(self, t: float, duration: float) -> None:
        if not self.enabled:
            return
        if self.bar is None:
            from tqdm import tqdm

            self.bar = tqdm(total=duration, desc=self.label, unit="s sim", delay=2.0, leave=False,
                            bar_format="{desc}: {percentage:3.0f}%|{bar}| {n:.2f}/{total:.2f} s sim [{elapsed}<{remaining}]")
        self.bar.n = min(t, duration)
        self.bar.refresh()

    def close(self) -> None:
        if self.bar is not None:
            self.bar.close()


def _progress_bar(label: str, *, enabled: bool) -> _Progress:
    return _Progress(label, enabled)


def build_parser() -> argparse.ArgumentParser:
    from athena_ros.cliutil import OneLineParser

    parser = OneLineParser(prog="athena", description="athena_ros: digital twin of a well-intervention string")
    sub = parser.add_subparsers(dest="command", required=True, metavar="COMMAND")

    sim = sub.add_parser("simulate", help="run a scenario offline and write timeseries.csv, summary.json, run/ and plots")
    sim.add_argument("scenario", help="scenario YAML file")
    sim.add_argument("--out", required=True,
                     help="output folder: created, or replaced whole once the run is complete (athena_ros/outdir.py)")
    sim.add_argument("--units", choices=("si", "oilfield"), default="si", help="units of the CSV, summary and plots")
    sim.add_argument("--no-plots", action="store_true", help="skip the PNG plots")
    sim.add_argument("--quiet", action="store_true", help="no progress bar")
    sim.set_defaults(func=_simulate)

    # Listed for --help; main() hands their arguments to their own parsers.
    sub.add_parser("steady", help="steady-state torque and drag and the broomstick chart (athena steady -h)")
    sub.add_parser("bench", help="per-step cost and real-time factor of the engine (athena bench -h)")
    sub.add_parser("calibrate", help="fit friction/damping to a bag's measured hook load and torque (athena calibrate -h)")
    sub.add_parser("sweep", help="an ensemble of a scenario with numbers varied, as Dask tasks (athena sweep -h)")
    sub.add_parser("forecast", help="run a scenario to T, then project H s ahead under an assumed motion (athena forecast -h)")

    from athena_ros.ros.cli import add_subcommands  # registers twin, play, replay, demo (lazy rclpy imports)

    add_subcommands(sub)
    return parser


#: Verbs with their own argument parser: everything after the verb goes to it unchanged.
_PASS_THROUGH = {"calibrate": "athena_ros.calibrate", "steady": "athena_ros.steady_output", "bench": "athena_ros.bench", "sweep": "athena_ros.sweep",
                 "forecast": "athena_ros.forecast"}


def main(argv: Sequence[str] | None = None) -> int:
    argv = list(sys.argv[1:] if argv is None else argv)
    if argv and argv[0] in _PASS_THROUGH:
        import importlib

        module = importlib.import_module(_PASS_THROUGH[argv[0]])
        try:
            return int(module.main(argv[1:]))
        except AthenaError as error:
            print_error(f"athena {argv[0]}", error)
            return error.exit_code
    parser = build_parser()
    args = parser.parse_args(argv)
    try:
        return int(args.func(args))
    except AthenaError as error:
        print_error(f"athena {args.command}", error)
        return error.exit_code
    except KeyboardInterrupt:
        print(f"athena {args.command}: interrupted", file=sys.stderr)
        return 130


if __name__ == "__main__":
    sys.exit(main())
