"""Run outputs: ``timeseries.csv``, ``summary.json`` and plots (scenario.md "Running it").

Units are converted here, at the edge, from the SI channels of a
:class:`~athena_ros.simulate.SimulationResult` with the factors of
:data:`athena_ros.units.OUTPUT_UNITS` (the CSV and the summary's values,
scenario.md's suffixes) and :data:`athena_ros.units.DISPLAY_UNITS` (what
engineers read: the plots and each summary extreme's ``display`` block —
klbf, ft·lbf and ft/min in oilfield units, kN, kN·m and m/s in SI;
docs/outputs.md "Units").

Columns, in order: ``time_s``; for every probe ``PROBE.tension_U``,
``PROBE.torque_U``, ``PROBE.displacement_U``, ``PROBE.velocity_U``,
``PROBE.rpm_rpm``, ``PROBE.normal_force_U``, ``PROBE.stuck`` (0/1), ``PROBE.md_U`` (where
the probe is in the hole now); then ``hookload_U``, ``length_in_hole_U``, ``surface_torque_U``, ``jar.state``, ``jar.force_U``,
``jar.position_U``, ``max_torque_U``, ``max_torque_md_U``, ``stuck_nodes``,
``iterations``, and after the contract's columns ``max_tension_U``,
``max_tension_md_U``, ``converged`` (0/1) and ``buckling.SECTION`` per
section (0 none, 1 sinusoidal, 2 helical).

An ``md`` probe's cells are empty while no string is at its depth (athena_ros/depth.py); its
``md`` column is its fixed depth throughout.
"""

from __future__ import annotations

import csv
import json
import math
from pathlib import Path
from typing import Any

import numpy as np

from athena_ros.outdir import writing
from athena_ros.plottext import literal_text, plot_text
from athena_ros.simulate import SimulationResult
from athena_ros.units import DISPLAY_UNITS, OUTPUT_UNITS, Quantity, UnitSystem

#: Unit quantity of each probe channel (None: dimensionless or already in its output unit).
PROBE_COLUMNS: tuple[tuple[str, Quantity | None, str | None], ...] = (
    ("tension", Quantity.FORCE, None),
    ("torque", Quantity.TORQUE, None),
    ("displacement", Quantity.LENGTH, None),
    ("velocity", Quantity.VELOCITY, None),
    ("rpm", None, "rpm"),
    ("normal_force", Quantity.FORCE, None),
    ("stuck", None, None),
    ("md", Quantity.LENGTH, None),
)

_GLOBAL_COLUMNS: tuple[tuple[str, Quantity | None], ...] = (
    ("hookload", Quantity.FORCE),
    ("length_in_hole", Quantity.LENGTH),
    ("surface_torque", Quantity.TORQUE),
    ("jar.state", None),
    ("jar.force", Quantity.FORCE),
    ("jar.position", Quantity.LENGTH),
    ("max_torque", Quantity.TORQUE),
    ("max_torque_md", Quantity.LENGTH),
    ("stuck_nodes", None),
    ("iterations", None),
    ("max_tension", Quantity.FORCE),
    ("max_tension_md", Quantity.LENGTH),
    ("converged", None),
)


def column_name(channel: str, quantity: Quantity | None, system: UnitSystem, suffix: str | None = None) -> str:
    """``channel_SUFFIX`` in ``system`` (``channel`` alone for dimensionless channels)."""
    if quantity is not None:
        suffix = OUTPUT_UNITS[system][quantity].suffix
    return f"{channel}_{suffix}" if suffix else channel


def timeseries_columns(result: SimulationResult, system: UnitSystem) -> list[tuple[str, np.ndarray]]:
    """(column name, values in ``system`` units) for every column of ``timeseries.csv``."""
    columns: list[tuple[str, np.ndarray]] = [("time_s", result.time)]
    for probe in result.probe_names:
        for quantity_name, quantity, suffix in PROBE_COLUMNS:
            channel = f"{probe}.{quantity_name}"
            values = result[channel]
            if quantity is not None:
                values = values * OUTPUT_UNITS[system][quantity].factor
            columns.append((column_name(channel, quantity, system, suffix), values))
    for channel, quantity in _GLOBAL_COLUMNS:
        values = result[channel]
        if quantity is not None:
            values = values * OUTPUT_UNITS[system][quantity].factor
        columns.append((column_name(channel, quantity, system), values))
    columns.extend((name, values) for name, values in result.channels.items() if name.startswith("buckling."))
    return columns


def write_timeseries(result: SimulationResult, path: Path, system: UnitSystem) -> None:
    columns = timeseries_columns(result, system)
    with path.open("w", newline="") as handle:
        writer = csv.writer(handle)
        writer.writerow([name for name, _ in columns])
        for row in zip(*(values for _, values in columns), strict=True):
            writer.writerow([_cell(v) for v in row])


def _cell(value: object) -> str:
    if isinstance(value, (float, np.floating)):
        number = float(value)
        return "" if math.isnan(number) else f"{number:.9g}"  # NaN: an md probe with no string there
    return str(value)


def summary(result: SimulationResult, system: UnitSystem) -> dict[str, Any]:
    """The run's ``summary.json`` content, values in ``system`` units (unit named with each)."""
    force = OUTPUT_UNITS[system][Quantity.FORCE]
    torque = OUTPUT_UNITS[system][Quantity.TORQUE]
    length = OUTPUT_UNITS[system][Quantity.LENGTH]

    velocity = OUTPUT_UNITS[system][Quantity.VELOCITY]

    def extreme(channel: str, unit: Any, *, absolute: bool = False, quantity: Quantity = Quantity.FORCE,
                values: np.ndarray | None = None) -> dict[str, Any]:
        values = result[channel] if values is None else values
        values = np.asarray(values, dtype=float)
        if not np.any(np.isfinite(values)):  # an md probe the string never reached
            return {"max": None, "max_time_s": None, "min": None, "min_time_s": None, "unit": unit.suffix,
                    "display": {"max": None, "min": None, "unit": DISPLAY_UNITS[system][quantity].label}}
        index_max = int(np.nanargmax(np.abs(values) if absolute else values))
        index_min = int(np.nanargmin(values))
        shown = DISPLAY_UNITS[system][quantity]
        return {
            "max": float(values[index_max] * unit.factor),
            "max_time_s": float(result.time[index_max]),
            "min": float(values[index_min] * unit.factor),
            "min_time_s": float(result.time[index_min]),
            "unit": unit.suffix,
            "display": {"max": float(values[index_max] * shown.factor), "min": float(values[index_min] * shown.factor),
                        "unit": shown.label},
        }

    extremes: dict[str, Any] = {
        "hookload": extreme("hookload", force),
        "surface_torque": extreme("surface_torque", torque, quantity=Quantity.TORQUE),
        "max_tension": extreme("max_tension", force),
        "max_torque": extreme("max_torque", torque, absolute=True, quantity=Quantity.TORQUE),
        "surface_speed": extreme("surface_speed", velocity, quantity=Quantity.VELOCITY,
                                 values=np.asarray(result.surface_velocity, dtype=float)),
    }
    i_t = int(np.argmax(result["max_tension"]))
    extremes["max_tension"]["md"] = float(result["max_tension_md"][i_t] * length.factor)
    i_q = int(np.argmax(np.abs(result["max_torque"])))
    extremes["max_torque"]["md"] = float(result["max_torque_md"][i_q] * length.factor)
    extremes["md_unit"] = length.suffix
    if "tool_md" in result.depth:
        extremes["tool_md"] = extreme("tool_md", length, quantity=Quantity.LENGTH)
        extremes["length_in_hole"] = extreme("length_in_hole", length, quantity=Quantity.LENGTH)
    for probe in result.probe_names:
        extremes[f"{probe}.tension"] = extreme(f"{probe}.tension", force)
        extremes[f"{probe}.torque"] = extreme(f"{probe}.torque", torque, absolute=True, quantity=Quantity.TORQUE)
    wall = result.wall_seconds
    simulated = float(result.time[-1])
    return {
        "scenario": result.scenario.name,
        "source": str(result.scenario.source) if result.scenario.source else None,
        "units": system.value,
        "steps": result.steps,
        "simulated_seconds": simulated,
        "wall_seconds": wall,
        "real_time_factor": simulated / wall if wall > 0 else None,
        "per_step_ms": 1e3 * wall / result.steps if result.steps else None,
        "nodes": int(result.node_md.size),
        "extremes": extremes,
        "jar_events": [
            {"time_s": e.time, "event": e.kind.removeprefix("jar_"), "detail": e.detail}
            for e in result.events
            if e.kind.startswith("jar_")
        ],
        "events": [{"time_s": e.time, "event": e.kind, "detail": e.detail} for e in result.events],
        "depth": depth_summary(result, system),
        "convergence": {
            "nonconverged_steps": result.nonconverged_steps,
            "max_iterations": result.max_iterations,
            "iteration_cap": result.scenario.solver.max_iterations,
        },
        "warnings": list(result.warnings),
    }


#: Engine events of the string in the hole (payout / pull-in, the hole bottom, a landing that sticks):
#: listed in ``depth.events``.
DEPTH_EVENTS = ("td_tag", "td_lift_off", "bottom_stuck", "pulled_out")


def depth_summary(result: SimulationResult, system: UnitSystem) -> dict[str, Any]:
    """Where the string went: TD, the tool's MD at start and end and its deepest / shallowest (with
    times), the length in the hole at start and end, and the TD tag / lift-off / pulled-out events."""
    length = OUTPUT_UNITS[system][Quantity.LENGTH]
    out: dict[str, Any] = {"unit": length.suffix, "td": float(result.scenario.well.depth * length.factor)}
    tool = np.asarray(result.depth.get("tool_md", np.zeros(0)), dtype=float)
    in_hole = np.asarray(result.depth.get("length_in_hole", np.zeros(0)), dtype=float)
    if tool.size and np.all(np.isfinite(tool)):
        deepest, shallowest = int(np.argmax(tool)), int(np.argmin(tool))
        out.update({
            "tool_md_start": float(tool[0] * length.factor),
            "tool_md_end": float(tool[-1] * length.factor),
            "tool_md_max": float(tool[deepest] * length.factor),
            "tool_md_max_time_s": float(result.time[deepest]),
            "tool_md_min": float(tool[shallowest] * length.factor),
            "tool_md_min_time_s": float(result.time[shallowest]),
        })
    if in_hole.size and np.all(np.isfinite(in_hole)):
        out["length_in_hole_start"] = float(in_hole[0] * length.factor)
        out["length_in_hole_end"] = float(in_hole[-1] * length.factor)
    out["events"] = [{"time_s": e.time, "event": e.kind, "detail": e.detail}
                     for e in result.events if e.kind in DEPTH_EVENTS]
    out["td_tags"] = sum(1 for e in result.events if e.kind == "td_tag")
    return out


def write_summary(result: SimulationResult, path: Path, system: UnitSystem) -> None:
    path.write_text(json.dumps(summary(result, system), indent=2, allow_nan=False, default=_json_default) + "\n")


def _json_default(value: object) -> object:
    if isinstance(value, (np.floating, np.integer)):
        return value.item()
    raise TypeError(f"not JSON serialisable: {value!r}")


#: Line styles of the probes, cycled: each probe differs from its neighbours in dash, marker and
#: width, so that probes with equal values (e.g. the surface and a section top at the surface)
#: remain visible on top of each other.
_PROBE_STYLES: tuple[tuple[Any, str], ...] = (
    ("-", "o"), ("--", "s"), ("-.", "^"), (":", "D"), ((0, (5, 1, 1, 1)), "v"), ((0, (1, 1)), "P"),
)


def probe_style(index: int, count: int, samples: int) -> dict[str, Any]:
    """Line keywords of probe ``index`` of ``count``: its own dash and marker, the first drawn widest,
    markers staggered along the curve so that coinciding lines still show each probe's marker."""
    dash, marker = _PROBE_STYLES[index % len(_PROBE_STYLES)]
    every = max(1, samples // 8)
    return {
        "linestyle": dash,
        "marker": marker,
        "markersize": 5,
        "markevery": (min(every - 1, (index * every) // max(1, count)), every),
        "linewidth": max(1.0, 2.8 - 0.4 * index),
        "zorder": 2 + index,
    }


def _surface_motion_panel(ax: Any, result: SimulationResult, system: UnitSystem) -> None:
    """The commanded surface motion that drives the run: axial speed (+ into the hole; ft/min or m/s) and RPM."""
    velocity = DISPLAY_UNITS[system][Quantity.VELOCITY]
    rotary = DISPLAY_UNITS[system][Quantity.ROTARY_SPEED]
    axial = np.asarray(result.surface_velocity, dtype=float) * velocity.factor
    ax.plot(result.time, axial, color="k", lw=1.4, label="axial speed")
    ax.axhline(0.0, color="0.6", lw=0.6)
    ax.set_ylabel(f"surface speed\n({velocity.label}, + in)")
    ax.grid(True, alpha=0.3)
    handles, labels = ax.get_legend_handles_labels()
    rpm = np.asarray(result.surface_rotary_speed, dtype=float) * rotary.factor
    if np.any(np.nan_to_num(rpm) != 0.0):
        twin = ax.twinx()
        twin.plot(result.time, rpm, color="tab:purple", lw=1.2, ls="--", label="rotary speed")
        twin.set_ylabel(f"rotary speed ({rotary.label})", color="tab:purple")
        more_handles, more_labels = twin.get_legend_handles_labels()
        handles, labels = handles + more_handles, labels + more_labels
    ax.legend(handles, labels, fontsize="small", loc="best")
    ax.set_title("surface motion driving the run", fontsize="medium")


def write_plots(result: SimulationResult, out: Path, system: UnitSystem) -> list[Path]:
    """``tension.png``, ``torque.png`` at the probes against time, ``depth.png`` (the tool's MD and the
    length in the hole against time, and the hook load against the tool's MD) and ``well_path.png``.

    The tension and torque plots have the commanded surface motion above
    them (axial speed, + into the hole, and RPM where the run rotates), and
    every probe has its own line style and marker (:func:`probe_style`).
    Names are plain text whatever they contain (:func:`literal_text`).
    """
    with literal_text():
        return _write_plots(result, out, system)


def _write_plots(result: SimulationResult, out: Path, system: UnitSystem) -> list[Path]:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from athena_ros.model.well import WellPath

    force = DISPLAY_UNITS[system][Quantity.FORCE]
    torque = DISPLAY_UNITS[system][Quantity.TORQUE]
    length = DISPLAY_UNITS[system][Quantity.LENGTH]
    name = plot_text(result.scenario.name)
    written = []
    probes = list(result.probe_names)
    for quantity_name, unit, title in (("tension", force, "Effective tension"), ("torque", torque, "Torque")):
        fig, (motion_ax, ax) = plt.subplots(
            2, 1, figsize=(9, 7), sharex=True, constrained_layout=True, gridspec_kw={"height_ratios": (1, 3)}
        )
        _surface_motion_panel(motion_ax, result, system)
        for index, probe in enumerate(probes):
            probe_md = result.probe_md[probe] * length.factor
            label = plot_text(f"{probe} ({probe_md:.0f} {length.label})")
            ax.plot(result.time, result[f"{probe}.{quantity_name}"] * unit.factor, label=label,
                    **probe_style(index, len(probes), result.time.size))
        ax.set_xlabel("time (s)")
        ax.set_ylabel(f"{quantity_name} ({unit.label})")
        fig.suptitle(f"{title} at the probes — {name}")
        ax.grid(True, alpha=0.3)
        ax.legend(fontsize="small", loc="best")
        path = out / f"{quantity_name}.png"
        with writing(path):
            fig.savefig(path, dpi=110)
        plt.close(fig)
        written.append(path)

    if "tool_md" in result.depth:
        written.append(_depth_plot(result, out, system, name))

    well = WellPath.from_spec(result.scenario.well)
    md = np.linspace(0.0, result.scenario.well.depth, 600)
    xyz = well.position(md) * length.factor
    horizontal = np.hypot(xyz[:, 0], xyz[:, 1])
    fig, ax = plt.subplots(figsize=(6, 7), constrained_layout=True)
    ax.plot(horizontal, xyz[:, 2], lw=2, label="hole")
    bottom_md = result.node_md[-1]
    tip = well.position(np.array([bottom_md]))[0] * length.factor
    ax.plot([math.hypot(tip[0], tip[1])], [tip[2]], "rv", label=f"string bottom ({bottom_md * length.factor:.0f} {length.label} MD)")
    tool = np.asarray(result.depth.get("tool_md", np.zeros(0)), dtype=float)
    if tool.size and np.all(np.isfinite(tool)) and abs(float(tool.max()) - bottom_md) > 1e-3 * max(bottom_md, 1.0):
        deepest = min(float(tool.max()), result.scenario.well.depth)
        tip = well.position(np.array([deepest]))[0] * length.factor
        ax.plot([math.hypot(tip[0], tip[1])], [tip[2]], "kv", mfc="none",
                label=f"deepest tool position ({deepest * length.factor:.0f} {length.label} MD)")
    ax.invert_yaxis()
    ax.set_xlabel(f"horizontal displacement ({length.label})")
    ax.set_ylabel(f"TVD ({length.label})")
    ax.set_title(f"Well path — {name}")
    ax.grid(True, alpha=0.3)
    ax.legend(fontsize="small")
    ax.set_aspect("equal", adjustable="datalim")
    path = out / "well_path.png"
    with writing(path):
        fig.savefig(path, dpi=110)
    plt.close(fig)
    written.append(path)
    return written


def _depth_plot(result: SimulationResult, out: Path, system: UnitSystem, name: str) -> Path:
    """``depth.png``: the tool's MD and the length of string in the hole against time (depth down, TD
    dashed), and the hook load against the tool's MD (a trip's broomstick as the dynamic model draws it)."""
    import matplotlib.pyplot as plt

    force = DISPLAY_UNITS[system][Quantity.FORCE]
    length = DISPLAY_UNITS[system][Quantity.LENGTH]
    tool = np.asarray(result["tool_md"], dtype=float) * length.factor
    in_hole = np.asarray(result["length_in_hole"], dtype=float) * length.factor
    td = result.scenario.well.depth * length.factor
    fig, (time_ax, load_ax) = plt.subplots(1, 2, figsize=(12, 6), constrained_layout=True)
    time_ax.plot(result.time, tool, color="k", lw=1.6, label="tool MD")
    time_ax.plot(result.time, in_hole, color="tab:blue", lw=1.0, ls="--", label="length in the hole")
    time_ax.axhline(td, color="tab:red", lw=0.8, ls=":", label=f"TD ({td:.0f} {length.label})")
    time_ax.invert_yaxis()
    time_ax.set_xlabel("time (s)")
    time_ax.set_ylabel(f"measured depth ({length.label})")
    time_ax.grid(True, alpha=0.3)
    time_ax.legend(fontsize="small", loc="best")
    time_ax.set_title("where the string is", fontsize="medium")
    speed = np.asarray(result.surface_velocity, dtype=float)
    hook = np.asarray(result["hookload"], dtype=float) * force.factor
    for mask, colour, label in ((speed > 0.0, "tab:green", "running in"), (speed < 0.0, "tab:orange", "pulling out"),
                                (speed == 0.0, "0.5", "stopped")):
        if np.any(mask):
            load_ax.plot(tool[mask], hook[mask], ".", ms=2.5, color=colour, label=label)
    load_ax.set_xlabel(f"tool MD ({length.label})")
    load_ax.set_ylabel(f"hook load ({force.label})")
    load_ax.grid(True, alpha=0.3)
    load_ax.legend(fontsize="small", loc="best", markerscale=4)
    load_ax.set_title("hook load against depth", fontsize="medium")
    fig.suptitle(f"Depth — {name}")
    path = out / "depth.png"
    with writing(path):
        fig.savefig(path, dpi=110)
    plt.close(fig)
    return path
