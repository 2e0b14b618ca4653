"""The ROS verbs of ``athena``: ``twin``, ``play``, ``replay``, ``bag repair``, ``demo``.

:func:`add_subcommands` registers them on the ``athena`` parser
(:mod:`athena_ros.cli`); imports are lazy so ``athena simulate`` never loads
rclpy.  Exit codes: 0 ok, 2 bad input (:class:`~athena_ros.errors.InputError`),
1 a failure of the run.
"""

from __future__ import annotations

import argparse
import sys
import warnings
from pathlib import Path
from typing import Any

from athena_ros.cliutil import bounded_float

DEFAULT_PARAMS = Path("config/twin.yaml")
#: Same as athena_ros.replay.DEFAULT_MAX_GAP (kept here so that --help does not import the engine).
DEFAULT_MAX_GAP = 10.0


def _twin(args: argparse.Namespace) -> int:
    from athena_ros.ros.node import main

    return main(["--ros-args", *args.ros_args] if args.ros_args is not None else [])


def _play(args: argparse.Namespace) -> int:
    from athena_ros.ros.player import run

    return run(args)


def _replay_scenario(args: argparse.Namespace, values: dict[str, Any]) -> tuple[Any, Any, str]:
    """The scenario of a replay (docs/outputs.md "Replay's scenario"): ``--scenario``, else the one recorded
    in the bag, else an explicit ``--params-file``'s ``scenario``; else refused.  Returns (scenario, record,
    where it came from); says on stderr which one is used when it is not ``--scenario``."""
    from athena_ros import bag as bags
    from athena_ros.errors import InputError
    from athena_ros.scenario import load_scenario, parse_scenario
    from athena_ros.twin import params

    if args.scenario:
        path = params.resolve_scenario_path(str(args.scenario))
        scenario = load_scenario(path, live=True)
        return scenario, bags.ScenarioRecord.read(path), "--scenario"
    record = bags.recorded_scenario(args.bag)
    if record is not None:
        print(f"athena replay: using the scenario recorded in {args.bag} (recorded from {record.path})",
              file=sys.stderr)
        scenario = parse_scenario(record.text, source=record.path, base_dir=Path(record.path).parent, live=True)
        return scenario, record, "bag"
    if args.params_file and values.get("scenario"):
        path = params.resolve_scenario_path(str(values["scenario"]))
        print(f"athena replay: {args.bag} records no scenario; using {path}, the scenario of {args.params_file}",
              file=sys.stderr)
        return load_scenario(path, live=True), bags.ScenarioRecord.read(path), "--params-file"
    hint = _recorded_scenario_path(Path(args.bag))
    msg = (f"{args.bag} records no scenario (a bag from before athena recorded it, or not from athena)"
           + (f"; it was recorded with {hint}" if hint else "") + ": give --scenario S.yaml")
    raise InputError(msg)


def _recorded_scenario_path(bag: Path) -> str | None:
    """The scenario path older recordings name in metadata.yaml ``custom_data`` (a hint only)."""
    import yaml

    try:
        document = yaml.safe_load((bag / "metadata.yaml").read_text(encoding="utf-8-sig"))
        value = document["rosbag2_bagfile_information"]["custom_data"]["scenario"]
    except Exception:  # no usable metadata: no hint
        return None
    return value if isinstance(value, str) and value else None


def _replay(args: argparse.Namespace) -> int:
    from athena_ros.errors import BagError
    from athena_ros.outdir import output_folder
    from athena_ros.replay import replay_to_folder
    from athena_ros.twin import params
    from athena_ros.units import UnitSystem

    values: dict[str, Any] = {}
    if args.params_file:
        values.update(params.load_params_file(args.params_file))
    elif DEFAULT_PARAMS.is_file():
        values.update(params.load_params_file(DEFAULT_PARAMS))
    for name in ("dt", "publish_rate", "input_timeout", "downhole_probe", "safe_working_load"):
        given = getattr(args, name)
        if given is not None:
            values[name] = given
    from athena_ros import bag as bags

    bags.bag_files(args.bag)  # a missing or unusable bag is refused before anything else
    scenario, record, origin = _replay_scenario(args, values)
    settings = params.settings_from(values, scenario)
    units = UnitSystem(args.units)
    out = Path(args.out)
    with output_folder(out, command="athena replay") as staging:  # checked now; in place when complete
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            result = replay_to_folder(args.bag, scenario, settings, staging, scenario_name=scenario.name,
                                      plot=not args.no_plots, units=units, max_gap=args.max_gap,
                                      scenario_record=record, scenario_from=origin)
        staged = dict(result.files)
    files = {key: out / path.relative_to(staging) for key, path in staged.items()}
    result.files.clear()
    result.files.update(files)
    span = (result.end_ns - result.t0_ns) / 1e9
    shown = ", ".join(str(p) for key, p in files.items() if key != "bag")
    print(f"athena replay: {args.bag}: {span:.3f} s of bag time, {result.steps} steps, {result.sample_count} samples "
          f"in {result.wall_seconds:.2f} s; wrote {files['bag']}, {shown}")
    for c in result.comparisons:
        print(f"  {c.line(units)}")
    if not result.comparisons:
        print("  no surface/hookload or surface/torque in the bag: nothing to compare")
    from athena_ros.twin.residuals import summary_lines

    for line in summary_lines(result.residuals):
        print(f"  {line}")
    for a in result.alarms:
        if a.raised:
            print(f"  t = {(a.stamp_ns - result.t0_ns) / 1e9:8.3f} s  {a.line}")
    if result.problem:
        error = BagError(f"{result.problem} (replayed the readable part up to t = {span:.3f} s)")
        if args.allow_truncated:
            print(f"athena replay: warning: {error}", file=sys.stderr)
        else:
            print(f"athena replay: error: {error}", file=sys.stderr)
            return error.exit_code
    return 1 if result.divergences else 0


def _bag_repair(args: argparse.Namespace) -> int:
    from athena_ros.bag_repair import repair_bag

    report = repair_bag(args.bag, args.out)
    for line in report.lines():
        print(f"athena bag repair: {line}")
    return 0


def _demo(args: argparse.Namespace) -> int:
    from athena_ros.ros.demo import run

    return run(args)


def add_subcommands(subparsers: Any) -> None:
    """Register ``twin``, ``play``, ``replay`` and ``demo`` on ``athena``'s subparsers."""
    twin = subparsers.add_parser("twin", help="run the live twin node (takes --ros-args ...)")
    twin.add_argument("--ros-args", dest="ros_args", nargs=argparse.REMAINDER,
                      help="ROS arguments, e.g. --ros-args --params-file config/twin.yaml -p scenario:=well.yaml")
    twin.set_defaults(func=_twin)

    from athena_ros.ros.player import add_arguments

    play = subparsers.add_parser("play", help="publish a bag's messages on their topics with /clock")
    add_arguments(play)
    play.set_defaults(func=_play)

    replay = subparsers.add_parser(
        "replay", help="feed a bag's inputs to the twin offline (bag time) and compare with its measurements"
    )
    replay.add_argument("bag", help="rosbag2 MCAP directory (or .mcap file)")
    replay.add_argument("--scenario",
                        help="scenario YAML (well, string, friction, solver); default: the one recorded in the bag")
    replay.add_argument("--out", required=True,
                        help="output folder: created, or replaced whole once complete (athena_ros/outdir.py)")
    replay.add_argument("--params-file", help=f"node parameters YAML (default: {DEFAULT_PARAMS} if present)")
    replay.add_argument("--dt", type=float, help="model step, s (0 = the scenario's)")
    replay.add_argument("--publish-rate", dest="publish_rate", type=float, help="output samples per model second")
    replay.add_argument("--input-timeout", dest="input_timeout", type=float, help="stale input age, s")
    replay.add_argument("--downhole-probe", dest="downhole_probe", help="probe of downhole/tension")
    replay.add_argument("--safe-working-load", dest="safe_working_load", type=float, help="N; 0 = off")
    replay.add_argument("--allow-truncated", action="store_true",
                        help="a truncated bag is a warning (exit 0), not an error (exit 2)")
    replay.add_argument("--no-plots", action="store_true", help="skip replay.png")
    replay.add_argument("--units", choices=("si", "oilfield"), default="si",
                        help="units of the CSVs, summary and plot (oilfield: lbf/ftlbf columns, klbf on the plot)")
    replay.add_argument("--max-gap", dest="max_gap", type=bounded_float("max gap", low=0.0, high=1e9, unit=" s"),
                        default=DEFAULT_MAX_GAP,
                        help=f"bag time without messages stepped before the model is held (default {DEFAULT_MAX_GAP:g} s)")
    replay.set_defaults(func=_replay)

    bag = subparsers.add_parser("bag", help="bag tools: athena bag repair BAG [--out NEW]")
    bag_verbs = bag.add_subparsers(dest="bag_command", required=True, metavar="VERB")
    repair = bag_verbs.add_parser(
        "repair", help="rewrite a damaged or unfinished bag as a valid MCAP bag with its summary and metadata.yaml"
    )
    repair.add_argument("bag", help="rosbag2 MCAP directory (or .mcap file)")
    repair.add_argument("--out", help="new bag directory (default: repair in place, keeping the original as BAG.orig)")
    repair.set_defaults(func=_bag_repair)

    demo = subparsers.add_parser("demo", help="the live twin on the bundled well and surface-motion bag (~1 min)")
    demo.add_argument("--out", default="runs/demo", help="where the recorded bag and plot go (default runs/demo)")
    demo.add_argument("--scenario", help="scenario YAML (default: the bundled demo well)")
    demo.add_argument("--bag", help="surface-motion bag to play (default: the bundled one)")
    demo.add_argument("--rate", type=float, default=1.0, help="playback speed (default 1 = real time)")
    demo.add_argument("--domain-id", type=int, default=None,
                      help="ROS domain id (default: ROS_DOMAIN_ID when set, else a free one)")
    demo.set_defaults(func=_demo)
