"""``athena steady``: steady-state torque and drag of a scenario, written as CSV, JSON and plots.

``athena steady SCENARIO --out DIR [--units si|oilfield] [--friction 0.1,0.2,0.3]
[--weight-on-bit "10000 lbf"] [--no-plots]`` writes into DIR:

* ``steady.csv`` — one row per node: ``md_*``, ``tvd_*``, then for every
  operation ``OP.tension_*``, ``OP.torque_*``, ``OP.normal_force_*`` and
  ``OP.buckling`` (0 none, 1 sinusoidal, 2 helical), the columns named like
  the probes of ``timeseries.csv`` (``trip_out.tension_lbf``).  Operations:
  ``static``, ``trip_in``, ``trip_out`` and, for a string that turns from the
  surface, ``rotate_off_bottom`` (and ``rotate_on_bottom`` with a weight on
  bit or the scenario's ``bottom.bit_torque``), all at the scenario's dynamic
  friction factor (0 without ``friction``) and the default speeds of
  :func:`~athena_ros.model.steady.solve_steady` (60 ft/min, 100 RPM).
* ``broomstick.csv`` — hook load and surface torque against bit depth, one
  row per operation, friction factor (``--friction``, default 0 to 0.4) and
  bit depth: ``operation, friction, bit_depth_*, hookload_*, surface_torque_*``.
* ``steady_summary.json`` — per operation the hook load, surface torque,
  extremes and where they are, buckled length, lockup; the broomstick's
  ranges; warnings; with ``friction.intervals``, ``friction_intervals`` (each
  interval's name, md range and factors as given).  With intervals the
  ``friction`` of the summary and of ``broomstick.csv`` is the sweep factor of
  :func:`~athena_ros.model.steady.solve_steady`: the largest factor in the
  hole (usually the open hole's), the others scaled with it.
* ``steady.png`` (tension and torque against depth, depth downwards) and
  ``broomstick.png`` (hook load against bit depth, depth downwards), unless
  ``--no-plots``.

Values are in SI or oilfield units (:mod:`athena_ros.units`).  Where the
string locks up there is no steady answer above the lockup point: those cells
are left empty in the CSVs (never ``nan``), ``steady.csv`` carries an
``OP.locked`` column (1 above the lockup, 0 below) and ``broomstick.csv`` a
``locked`` column (1 where the hook load has no solution), and the JSON
gives ``null`` with the lockup depth beside it.  So no file ever holds a NaN.  The CSVs and the
summary's keys use scenario.md's suffixes (``lbf``, ``ftps``); the summary
also gives the hook load, tensions, torques and speed in the display units
where they differ (``hookload_klbf``, ``axial_speed_ftpmin``; ``hookload_kN``,
``surface_torque_kNm`` in SI), and the plots and printed lines use them
(docs/outputs.md "Units").  Exit status 0, 2 on
bad input (with the message), 1 on another failure.
"""

from __future__ import annotations

import argparse
import csv
import json
import math
import sys
import time
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import NDArray

from athena_ros.cliutil import OneLineParser, print_error
from athena_ros.errors import AthenaError, InputError
from athena_ros.model.config import Scenario
from athena_ros.model.steady import (
    DEFAULT_FRICTIONS,
    BroomstickResult,
    Operation,
    SteadyResult,
    broomstick,
    solve_steady,
    steady_model,
    turning_nodes,
)
from athena_ros.model.well import WellPath
from athena_ros.outdir import output_folder, writing
from athena_ros.plottext import literal_text, plot_text
from athena_ros.units import (
    DISPLAY_UNITS,
    OUTPUT_UNITS,
    Dimension,
    Quantity,
    UnitSystem,
    from_si,
    parse_quantity,
    to_display,
)

FloatArray = NDArray[np.float64]


@dataclass(frozen=True, kw_only=True, eq=False)
class SteadyResultSet:
    """Everything ``athena steady`` writes: the steady results of each operation and the broomstick (SI)."""

    scenario_name: str
    friction: float
    node_tvd: FloatArray
    sinusoidal_load: FloatArray
    results: tuple[SteadyResult, ...]
    broomstick: BroomstickResult
    wall_seconds: float = 0.0
    #: ``friction.intervals`` as given, for the summary (md in m): name, from, to (None: to TD), dynamic, static.
    friction_intervals: tuple[dict[str, Any], ...] = ()

    @property
    def node_md(self) -> FloatArray:
        return self.results[0].node_md


def run_steady(
    scenario: Scenario, *, frictions: Sequence[float] = DEFAULT_FRICTIONS, weight_on_bit: float = 0.0
) -> SteadyResultSet:
    """Solve every operation of ``steady.csv`` and the broomstick over ``frictions`` (module docstring)."""
    start = time.perf_counter()
    model = steady_model(scenario)
    turns = bool(turning_nodes(model.mesh)[0])
    operations = [Operation.STATIC, Operation.TRIP_IN, Operation.TRIP_OUT]
    if turns:
        operations.append(Operation.ROTATE_OFF_BOTTOM)
        if weight_on_bit > 0.0 or scenario.bottom.bit_torque:
            operations.append(Operation.ROTATE_ON_BOTTOM)
    results = tuple(
        solve_steady(
            scenario,
            operation,
            model=model,
            weight_on_bit=weight_on_bit if operation is Operation.ROTATE_ON_BOTTOM else 0.0,
        )
        for operation in operations
    )
    broom_operations: tuple[Operation, ...] = (Operation.TRIP_IN, Operation.TRIP_OUT)
    if turns:
        broom_operations += (Operation.ROTATE_OFF_BOTTOM,)
    broom = broomstick(scenario, frictions=tuple(frictions), operations=broom_operations)
    return SteadyResultSet(
        scenario_name=scenario.name,
        friction=results[0].friction,
        node_tvd=WellPath.from_spec(scenario.well).tvd(model.mesh.node_md),
        sinusoidal_load=model.contact.sinusoidal_load,
        results=results,
        broomstick=broom,
        wall_seconds=time.perf_counter() - start,
        friction_intervals=tuple(
            {"name": i.name, "from_m": i.start, "to_m": None if math.isinf(i.end) else i.end,
             "dynamic": i.dynamic, "static": i.static}
            for i in (scenario.friction.intervals if scenario.friction is not None else ())
        ),
    )


# --- files ----------------------------------------------------------------------------------------


def _suffix(quantity: Quantity, units: UnitSystem) -> str:
    return OUTPUT_UNITS[units][quantity].suffix


def _cell(value: float) -> str:
    """A number as written in the CSVs; empty where there is no answer (above a lockup)."""
    return f"{value:.9g}" if math.isfinite(value) else ""


def steady_columns(result_set: SteadyResultSet, units: UnitSystem) -> list[tuple[str, NDArray[Any]]]:
    """(column name, values in ``units``) of ``steady.csv``."""
    force, length, torque = (_suffix(q, units) for q in (Quantity.FORCE, Quantity.LENGTH, Quantity.TORQUE))
    columns: list[tuple[str, NDArray[Any]]] = [
        (f"md_{length}", from_si(result_set.node_md, Quantity.LENGTH, units)),
        (f"tvd_{length}", from_si(result_set.node_tvd, Quantity.LENGTH, units)),
    ]
    for result in result_set.results:
        op = result.operation.value
        columns += [
            (f"{op}.tension_{force}", from_si(result.tension, Quantity.FORCE, units)),
            (f"{op}.torque_{torque}", from_si(result.torque, Quantity.TORQUE, units)),
            (f"{op}.normal_force_{force}", from_si(result.normal_force, Quantity.FORCE, units)),
            (f"{op}.buckling", result.buckling),
            (f"{op}.locked", (~np.isfinite(result.tension)).astype(np.int64)),
        ]
    return columns


def _write_csv(path: Path, header: list[str], rows: list[list[str]]) -> None:
    with path.open("w", newline="") as handle:
        writer = csv.writer(handle)
        writer.writerow(header)
        writer.writerows(rows)


def _write_steady_csv(result_set: SteadyResultSet, path: Path, units: UnitSystem) -> None:
    columns = steady_columns(result_set, units)
    integer = [values.dtype.kind in "iu" for _, values in columns]
    rows = [
        [str(int(v)) if whole else _cell(float(v)) for whole, v in zip(integer, row, strict=True)]
        for row in zip(*(values for _, values in columns), strict=True)
    ]
    _write_csv(path, [name for name, _ in columns], rows)


def _write_broomstick_csv(broom: BroomstickResult, path: Path, units: UnitSystem) -> None:
    force, length, torque = (_suffix(q, units) for q in (Quantity.FORCE, Quantity.LENGTH, Quantity.TORQUE))
    header = ["operation", "friction", f"bit_depth_{length}", f"hookload_{force}", f"surface_torque_{torque}",
              "locked"]
    depth = from_si(broom.bit_depth, Quantity.LENGTH, units)
    rows = []
    for o, operation in enumerate(broom.operations):
        for f, mu in enumerate(broom.frictions):
            hook = from_si(broom.hookload[o, f], Quantity.FORCE, units)
            surface = from_si(broom.surface_torque[o, f], Quantity.TORQUE, units)
            for d in range(depth.size):
                locked = int(not math.isfinite(hook[d]))
                rows.append([operation.value, f"{mu:g}", _cell(depth[d]), _cell(hook[d]), _cell(surface[d]),
                             str(locked)])
    _write_csv(path, header, rows)


def _finite(value: float) -> float | None:
    return float(value) if math.isfinite(value) else None


def _operation_summary(result: SteadyResult, units: UnitSystem) -> dict[str, Any]:
    force, length, torque = (_suffix(q, units) for q in (Quantity.FORCE, Quantity.LENGTH, Quantity.TORQUE))
    velocity = _suffix(Quantity.VELOCITY, units)

    def at(values: FloatArray, pick: str) -> tuple[float | None, float | None]:
        if not np.any(np.isfinite(values)):
            return None, None
        i = int(np.nanargmax(values) if pick == "max" else np.nanargmin(values))
        return float(values[i]), float(result.node_md[i])

    def force_out(x: float | None) -> float | None:
        return None if x is None else _finite(from_si(x, Quantity.FORCE, units))

    def length_out(x: float | None) -> float | None:
        return None if x is None else _finite(from_si(x, Quantity.LENGTH, units))

    max_tension, max_tension_md = at(result.tension, "max")
    min_tension, min_tension_md = at(result.tension, "min")
    max_torque, max_torque_md = at(np.abs(result.torque), "max")
    md = result.node_md
    middle = 0.5 * (md[:-1] + md[1:])
    share = np.concatenate([middle, md[-1:]]) - np.concatenate([md[:1], middle])  # node shares
    buckled_length = float(np.sum(share[result.buckling > 0]))
    return {
        f"hookload_{force}": _finite(from_si(result.hookload, Quantity.FORCE, units)),
        f"surface_torque_{torque}": _finite(from_si(result.surface_torque, Quantity.TORQUE, units)),
        f"axial_speed_{velocity}": from_si(result.axial_speed, Quantity.VELOCITY, units),
        "rpm": from_si(result.rotary_speed, Quantity.ROTARY_SPEED, units),
        f"max_tension_{force}": force_out(max_tension),
        f"max_tension_md_{length}": length_out(max_tension_md),
        f"min_tension_{force}": force_out(min_tension),
        f"min_tension_md_{length}": length_out(min_tension_md),
        f"max_torque_{torque}": None if max_torque is None else _finite(
            from_si(max_torque, Quantity.TORQUE, units)
        ),
        f"max_torque_md_{length}": length_out(max_torque_md),
        f"buckled_length_{length}": from_si(buckled_length, Quantity.LENGTH, units),
        "helical_nodes": int(np.count_nonzero(result.buckling == 2)),
        f"lockup_md_{length}": length_out(result.lockup_md),
        **_display_keys(result, units, max_tension=max_tension, min_tension=min_tension, max_torque=max_torque),
    }


def _display_keys(result: SteadyResult, units: UnitSystem, *, max_tension: float | None, min_tension: float | None,
                  max_torque: float | None) -> dict[str, float | None]:
    """The hook load, tensions, torques and speed again in the display units where they differ from the CSV's
    (``hookload_klbf``, ``axial_speed_ftpmin``; ``hookload_kN`` ...: docs/outputs.md "Units")."""
    out: dict[str, float | None] = {}
    for quantity, values in (
        (Quantity.FORCE, {"hookload": result.hookload, "max_tension": max_tension, "min_tension": min_tension}),
        (Quantity.TORQUE, {"surface_torque": result.surface_torque, "max_torque": max_torque}),
        (Quantity.VELOCITY, {"axial_speed": result.axial_speed}),
    ):
        shown = DISPLAY_UNITS[units][quantity]
        if shown.suffix == _suffix(quantity, units):
            continue
        for name, value in values.items():
            out[f"{name}_{shown.suffix}"] = None if value is None else _finite(to_display(value, quantity, units))
    return out


def steady_summary(result_set: SteadyResultSet, units: UnitSystem) -> dict[str, Any]:
    """The content of ``steady_summary.json`` (values in ``units``, the unit in each key)."""
    length = _suffix(Quantity.LENGTH, units)
    broom = result_set.broomstick
    warnings = [
        f"{r.operation.value}: the string locks up at md "
        f"{from_si(r.lockup_md, Quantity.LENGTH, units):.6g} {length}"
        for r in result_set.results
        if r.lockup_md is not None
    ]
    for o, operation in enumerate(broom.operations):
        for f, mu in enumerate(broom.frictions):
            locked = np.isnan(broom.hookload[o, f])
            if np.any(locked):
                depth = from_si(float(broom.bit_depth[locked][0]), Quantity.LENGTH, units)
                warnings.append(f"broomstick {operation.value} at friction {mu:g}: locks up from bit depth "
                                f"{depth:.6g} {length}")
    return {
        "scenario": result_set.scenario_name,
        "units": units.value,
        "friction": result_set.friction,
        "nodes": int(result_set.node_md.size),
        "operations": {r.operation.value: _operation_summary(r, units) for r in result_set.results},
        "broomstick": {
            "operations": [o.value for o in broom.operations],
            "frictions": list(broom.frictions),
            f"bit_depth_min_{length}": from_si(float(broom.bit_depth.min()), Quantity.LENGTH, units),
            f"bit_depth_max_{length}": from_si(float(broom.bit_depth.max()), Quantity.LENGTH, units),
            "points": int(broom.bit_depth.size),
        },
        "wall_seconds": result_set.wall_seconds,
        "warnings": warnings,
    } | ({"friction_intervals": [_interval_out(i, units) for i in result_set.friction_intervals]}
         if result_set.friction_intervals else {})


def _interval_out(interval: dict[str, Any], units: UnitSystem) -> dict[str, Any]:
    """A friction interval of the summary with its md range in the output length unit (``from_ft``, ``to_ft``)."""
    length = _suffix(Quantity.LENGTH, units)

    def md(x: float | None) -> float | None:
        return None if x is None else from_si(x, Quantity.LENGTH, units)

    return {"name": interval["name"], f"from_{length}": md(interval["from_m"]), f"to_{length}": md(interval["to_m"]),
            "dynamic": interval["dynamic"], "static": interval["static"]}


def _plot_steady(result_set: SteadyResultSet, path: Path, units: UnitSystem) -> None:
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure

    force, length, torque = (DISPLAY_UNITS[units][q].label for q in (Quantity.FORCE, Quantity.LENGTH, Quantity.TORQUE))
    md = to_display(result_set.node_md, Quantity.LENGTH, units)
    figure = Figure(figsize=(11.0, 7.0), layout="constrained")
    FigureCanvasAgg(figure)
    tension_axes, torque_axes = figure.subplots(1, 2, sharey=True)
    for result in result_set.results:
        label = result.operation.value
        tension_axes.plot(to_display(result.tension, Quantity.FORCE, units), md, label=label)
        torque_axes.plot(to_display(result.torque, Quantity.TORQUE, units), md, label=label)
    critical = np.where(np.isfinite(result_set.sinusoidal_load), -result_set.sinusoidal_load, np.nan)
    if np.any(np.isfinite(critical)):
        tension_axes.plot(to_display(critical, Quantity.FORCE, units), md, color="0.5", linestyle="--",
                          linewidth=1.0, label="−F_s (sinusoidal buckling)")
    tension_axes.axvline(0.0, color="k", linewidth=0.5)
    tension_axes.invert_yaxis()
    tension_axes.set_xlabel(f"effective tension ({force})")
    tension_axes.set_ylabel(f"measured depth ({length})")
    torque_axes.set_xlabel(f"torque ({torque})")
    for axes in (tension_axes, torque_axes):
        axes.grid(True, alpha=0.3)
    tension_axes.legend(fontsize="small")
    figure.suptitle(f"{plot_text(result_set.scenario_name)}: steady torque and drag, μ = {result_set.friction:g}")
    figure.savefig(path, dpi=110)


def _plot_broomstick(result_set: SteadyResultSet, path: Path, units: UnitSystem) -> None:
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure

    force, length = (DISPLAY_UNITS[units][q].label for q in (Quantity.FORCE, Quantity.LENGTH))
    broom = result_set.broomstick
    depth = to_display(broom.bit_depth, Quantity.LENGTH, units)
    figure = Figure(figsize=(8.0, 8.0), layout="constrained")
    FigureCanvasAgg(figure)
    axes = figure.subplots()
    colours = {
        Operation.TRIP_IN: "tab:blue",
        Operation.TRIP_OUT: "tab:red",
        Operation.ROTATE_OFF_BOTTOM: "tab:green",
        Operation.ROTATE_ON_BOTTOM: "tab:purple",
        Operation.STATIC: "k",
    }
    styles = ("-", "--", "-.", ":")
    for o, operation in enumerate(broom.operations):
        for f, mu in enumerate(broom.frictions):
            axes.plot(to_display(broom.hookload[o, f], Quantity.FORCE, units), depth, color=colours[operation],
                      linestyle=styles[f % len(styles)], alpha=1.0 - 0.6 * f / max(1, len(broom.frictions)),
                      label=f"{operation.value} μ={mu:g}")
    axes.invert_yaxis()
    axes.set_xlabel(f"hook load ({force})")
    axes.set_ylabel(f"bit depth ({length})")
    axes.grid(True, alpha=0.3)
    axes.legend(fontsize="x-small", ncol=2)
    axes.set_title(f"{plot_text(result_set.scenario_name)}: broomstick chart")
    figure.savefig(path, dpi=110)


def write_steady(
    result_set: SteadyResultSet, out_dir: Path, units: UnitSystem, *, plots: bool = True
) -> list[Path]:
    """Write ``steady.csv``, ``broomstick.csv``, ``steady_summary.json`` and (``plots``) the two PNGs."""
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    written = [out / "steady.csv", out / "broomstick.csv", out / "steady_summary.json"]
    with writing(written[0]):
        _write_steady_csv(result_set, written[0], units)
    with writing(written[1]):
        _write_broomstick_csv(result_set.broomstick, written[1], units)
    with writing(written[2]):
        written[2].write_text(json.dumps(steady_summary(result_set, units), indent=2) + "\n")
    if plots:
        written += [out / "steady.png", out / "broomstick.png"]
        with literal_text():  # names are text, never matplotlib math
            with writing(written[3]):
                _plot_steady(result_set, written[3], units)
            with writing(written[4]):
                _plot_broomstick(result_set, written[4], units)
    return written


# --- command line ---------------------------------------------------------------------------------


def parse_frictions(text: str) -> tuple[float, ...]:
    """``"0.1,0.2,0.3"`` → (0.1, 0.2, 0.3); each a non-negative number."""
    values: list[float] = []
    for item in text.split(","):
        try:
            value = float(item)
        except ValueError as error:
            message = f"--friction: {item.strip()!r} is not a number; write e.g. 0.1,0.2,0.3"
            raise InputError(message) from error
        if not (math.isfinite(value) and value >= 0.0):
            raise InputError(f"--friction: {item.strip()!r} must be a non-negative friction factor")
        values.append(value)
    return tuple(values)


def _parser() -> argparse.ArgumentParser:
    parser = OneLineParser(prog="athena steady", description="Steady-state torque and drag and the "
                           "broomstick chart of a scenario.")
    parser.add_argument("scenario", help="scenario YAML file")
    parser.add_argument("--out", required=True,
                        help="output folder: created, or replaced whole once complete (athena_ros/outdir.py)")
    parser.add_argument("--units", choices=[u.value for u in UnitSystem], default=UnitSystem.SI.value)
    parser.add_argument("--friction", default=None,
                        help="friction factors of the broomstick, comma-separated (default 0,0.1,...,0.4)")
    parser.add_argument("--weight-on-bit", default=None,
                        help='weight on bit for rotate_on_bottom, e.g. "10000 lbf" (bare number: N)')
    parser.add_argument("--no-plots", action="store_true", help="skip steady.png and broomstick.png")
    return parser


def main(argv: list[str] | None = None) -> int:
    """``athena steady SCENARIO --out DIR ...``: 0 on success, 2 on bad input, 1 on another failure."""
    try:
        args = _parser().parse_args(argv)
    except SystemExit as exit_:
        return int(exit_.code or 0) if not isinstance(exit_.code, str) else 2
    try:
        from athena_ros.scenario import load_scenario

        frictions = DEFAULT_FRICTIONS if args.friction is None else parse_frictions(args.friction)
        weight_on_bit = 0.0
        if args.weight_on_bit is not None:
            weight_on_bit = parse_quantity(args.weight_on_bit, Dimension.FORCE, where="--weight-on-bit")
            if weight_on_bit < 0.0:
                raise InputError(f"--weight-on-bit: {args.weight_on_bit!r} must not be negative")
        scenario = load_scenario(args.scenario)
        units = UnitSystem(args.units)
        out = Path(args.out)
        with output_folder(out, command="athena steady") as staging:  # checked now; in place when complete
            result_set = run_steady(scenario, frictions=frictions, weight_on_bit=weight_on_bit)
            staged = write_steady(result_set, staging, units, plots=not args.no_plots)
        written = [out / path.relative_to(staging) for path in staged]
    except AthenaError as error:
        print_error("athena steady", error)
        return error.exit_code
    force = DISPLAY_UNITS[units][Quantity.FORCE].label
    torque = DISPLAY_UNITS[units][Quantity.TORQUE].label
    for result in result_set.results:
        hookload = to_display(result.hookload, Quantity.FORCE, units)
        surface_torque = to_display(result.surface_torque, Quantity.TORQUE, units)
        print(f"{result.operation.value}: hook load {hookload:.6g} {force}, "
              f"surface torque {surface_torque:.6g} {torque}")
    for warning in steady_summary(result_set, units)["warnings"]:
        print(f"warning: {warning}", file=sys.stderr)
    print(f"wrote {', '.join(str(p) for p in written)}")
    return 0
