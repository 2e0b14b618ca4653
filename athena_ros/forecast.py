"""``athena forecast``: run a scenario to time T, then project H seconds ahead under an assumed surface motion.

    athena forecast SCENARIO --at T --horizon H [--assume hold|stop|scenario|profile FILE]
                    --out DIR [--units si|oilfield] [--safe-working-load FORCE] [--no-plots]

The run to T is ``athena simulate``'s (:class:`athena_ros.run.Run`, the scenario's own steps and
surface profiles); at T the engine is forked (:meth:`Engine.fork
<athena_ros.model.engine.Engine.fork>`) and the fork is stepped on to T + H by
:func:`athena_ros.twin.forecast.project` (the live twin's forecaster) under the *planned* surface
motion: the scenario's profiles up to T, then the assumption (:func:`planned_surface`):

* ``hold`` (default): the axial speed and the rotary speed at T are kept (a velocity profile's
  value at T; a position profile's speed over the last step);
* ``stop``: both ramp to zero at ``--deceleration`` (m/s², default
  :data:`~athena_ros.twin.forecast.STOP_DECELERATION` = 0.5) and ``--rotary-deceleration`` (rad/s²,
  default :data:`~athena_ros.twin.forecast.STOP_ROTARY_DECELERATION` = 2);
* ``scenario``: the scenario's own motion after T (a check: the forecast is then the run itself,
  sample for sample);
* ``profile FILE``: a planned speed (and RPM) against time from T.  ``FILE`` is YAML, the
  ``surface`` block of a scenario with times counted from T::

      motion:
        velocity: [["0 s", "-60 ft/min"], ["10 s", "-120 ft/min"], ["20 s", "0 ft/min"]]
        # or position: [["0 s", "0 ft"], ["20 s", "-30 ft"]]   (depth change from T)
      rotation:                       # optional; omitted: the rotary speed at T is held
        rpm: [["0 s", 100], ["20 s", 60]]

  or CSV (``.csv``) with a header ``time_s,velocity_mps`` or ``time_s,velocity_ftps`` and an
  optional ``rpm`` column (scenario.md's column suffixes).  Times start at 0 and increase; after
  the last point the last value is held.  A plan whose first speed differs from the speed at T
  ramps to it over one step (a position profile's speed need not: it starts where the surface is).

It writes DIR in ``athena simulate``'s layout (docs/outputs.md), over [T', T' + H] with T' the
end of the last step at or before T: ``timeseries.csv`` (the same columns, first row the state at
T'), ``summary.json`` (simulate's keys; ``simulated_seconds`` is the horizon; extremes and their
times over the horizon; ``events`` those of the horizon) with a ``forecast`` block (T', H, the
assumption, ``jar_fire_s``/``jar_fire_in_s``, ``stall_s`` (the top drive reaching its torque
limit), ``td_tag_s``, ``bottom_release_s``, the largest downhole tension and when, and
``limits_passed``: the first time each load limit is passed, the twin's alarm codes: ``SAFE
WORKING LOAD`` with ``--safe-working-load``, ``MAKE-UP TORQUE <section>`` from the scenario's
``makeup_torque``, ``CABLE COMPRESSION`` at the cablehead), ``run/`` (the bag), and the plots
``tension.png``, ``torque.png``, ``well_path.png`` and ``forecast.png`` (the run to T and the
forecast after it: hook load, downhole tension, limits and events).  Exit status 0; 2 on bad input
(one line); 1 when the run to T fails.
"""

from __future__ import annotations

import argparse
import csv
import dataclasses
import json
import math
import sys
from collections.abc import Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from athena_ros.cliutil import OneLineParser, bounded_float, print_error
from athena_ros.errors import AthenaError, InputError
from athena_ros.model.config import Profile, Scenario, SurfaceSpec
from athena_ros.model.engine import Engine
from athena_ros.model.timeline import profile_integral, profile_value, step_times
from athena_ros.run import NS, Run
from athena_ros.simulate import RAD_PER_S_TO_RPM, SimulationResult, simulate, surface_command
from athena_ros.twin.forecast import (
    STOP_DECELERATION,
    STOP_ROTARY_DECELERATION,
    ForecastResult,
    LoadLimits,
    downhole_node_of,
    limit_summary,
    project,
)
from athena_ros.units import DISPLAY_UNITS, OUTPUT_UNITS, Dimension, Quantity, UnitSystem, parse_quantity

#: The assumptions ``--assume`` takes.
ASSUMPTIONS = ("hold", "stop", "scenario", "profile")
#: Longest horizon, s (a forecast is minutes ahead, not a job).
MAX_HORIZON = 86_400.0
#: Latest T, s.
MAX_AT = 1.0e7
#: A step ending within this fraction of its dt after T still counts as "at T".
_AT_SLACK = 1e-9
#: A plan's first value this close (relative) to the value at T continues it (no ramp): unit rounding.
_SAME_SPEED = 1e-9
#: Largest plan file, bytes.
MAX_PLAN_BYTES = 4_000_000


@dataclass(frozen=True, kw_only=True)
class Plan:
    """The surface after T, times from T (s): a velocity (m/s) or position (m, change from T) profile
    and a rotary-speed profile (rad/s); None: hold the value at T.  ``scenario``: the scenario's own."""

    name: str
    velocity: Profile | None = None
    position: Profile | None = None
    rotary_speed: Profile | None = None
    deceleration: float = STOP_DECELERATION
    rotary_deceleration: float = STOP_ROTARY_DECELERATION

    @property
    def own(self) -> bool:
        return self.name == "scenario"


def hold_plan() -> Plan:
    return Plan(name="hold")


def stop_plan(deceleration: float = STOP_DECELERATION, rotary_deceleration: float = STOP_ROTARY_DECELERATION) -> Plan:
    return Plan(name="stop", deceleration=deceleration, rotary_deceleration=rotary_deceleration)


def scenario_plan() -> Plan:
    return Plan(name="scenario")


# --------------------------------------------------------------------------- the planned surface


def speeds_at(scenario: Scenario, t: float, dt: float) -> tuple[float, float | None]:
    """(axial speed m/s, rotary speed rad/s or None) of the scenario's surface at ``t``.

    A velocity profile's value at t; a position profile's speed over the step ending at t (``dt``);
    no motion: 0.  No rotation: None.
    """
    surface = scenario.surface
    if surface.velocity is not None:
        velocity = profile_value(surface.velocity, t)
    elif surface.position is not None and t > 0:
        h = min(dt, t)
        velocity = (profile_value(surface.position, t) - profile_value(surface.position, t - h)) / h
    else:
        velocity = 0.0
    rotary = profile_value(surface.rotary_speed, t) if surface.rotary_speed is not None else None
    return velocity, rotary


def _ramp(speed: float, rate: float) -> Profile:
    """From ``speed`` to 0 at a constant ``rate`` (times from 0)."""
    if speed == 0.0:
        return ((0.0, 0.0),)
    return ((0.0, speed), (abs(speed) / rate, 0.0))


def _relative(plan: Plan, velocity: float, rotary: float | None) -> tuple[Profile | None, Profile | None, Profile | None]:
    """(velocity, position, rotary) profiles of ``plan`` relative to T (position: change from T)."""
    if plan.name == "stop":
        return _ramp(velocity, plan.deceleration), None, None if rotary is None else _ramp(rotary, plan.rotary_deceleration)
    v_plan, p_plan = plan.velocity, plan.position
    if v_plan is None and p_plan is None:
        v_plan = ((0.0, velocity),)
    r_plan = plan.rotary_speed if plan.rotary_speed is not None else (None if rotary is None else ((0.0, rotary),))
    return v_plan, p_plan, r_plan


def _splice(before: Profile | None, at: float, value_at: float, after: Profile, step: float) -> Profile:
    """``before``'s points before ``at``, (at, value_at), then ``after`` shifted by ``at``; a first value
    of ``after`` that differs from ``value_at`` (beyond rounding) is reached over ``step`` (the profile
    is linear; a jump at ``at`` itself would change the integral of the segment before it)."""
    points = [p for p in (before or ((0.0, value_at),)) if p[0] < at]
    points.append((at, value_at))
    shifted = [(at + s, v) for s, v in after]
    if shifted and abs(shifted[0][1] - value_at) > _SAME_SPEED * max(abs(value_at), 1.0):
        shifted[0] = (at + max(after[0][0], step), after[0][1])
    points.extend(p for p in shifted if p[0] > at)
    return tuple(points)


def planned_surface(scenario: Scenario, plan: Plan, at: float, horizon: float, dt: float) -> SurfaceSpec:
    """The scenario's surface up to ``at``, then ``plan`` (module docstring), to ``at + horizon``."""
    surface = scenario.surface
    if plan.own:
        return surface
    velocity, rotary = speeds_at(scenario, at, dt)
    v_plan, p_plan, r_plan = _relative(plan, velocity, rotary)
    rotary_speed = None
    if r_plan is not None:
        now = rotary if rotary is not None else 0.0
        rotary_speed = _splice(surface.rotary_speed, at, now, r_plan, dt)
    if surface.position is not None or p_plan is not None:
        # a position profile: the depth change since t = 0, continued by the plan's displacement
        before: Profile | None
        if surface.position is not None:
            origin = profile_value(surface.position, 0.0)
            before = tuple((t, p - origin) for t, p in surface.position)
            here = profile_value(surface.position, at) - origin
        else:
            before = None if surface.velocity is None else tuple(
                (t, profile_integral(surface.velocity, t)) for t, _ in surface.velocity if 0.0 <= t < at)
            here = profile_integral(surface.velocity, at) if surface.velocity is not None else 0.0
        beyond = 2.0 * horizon  # a last knot past the end: the plan's speed holds to the horizon and at it
        if p_plan is not None:
            start = profile_value(p_plan, 0.0)
            knots = [(s, p - start) for s, p in p_plan] + [(beyond, profile_value(p_plan, beyond) - start)]
        else:
            assert v_plan is not None
            knots = [(s, profile_integral(v_plan, s)) for s, _ in v_plan] + [(beyond, profile_integral(v_plan, beyond))]
        after = tuple(sorted({s: here + d for s, d in knots if 0.0 <= s <= beyond}.items()))
        points = [p for p in (before or ((0.0, 0.0),)) if p[0] < at] + [(at, here)]
        points.extend((at + s, p) for s, p in after if s > 0.0)
        return dataclasses.replace(surface, velocity=None, position=tuple(points), rotary_speed=rotary_speed)
    assert v_plan is not None
    return dataclasses.replace(surface, velocity=_splice(surface.velocity, at, velocity, v_plan, dt), position=None,
                               rotary_speed=rotary_speed)


# --------------------------------------------------------------------------- the run


@dataclass(eq=False)
class ForecastRun:
    """``athena forecast``'s result: the horizon as a :class:`SimulationResult` (simulate's channels, the
    writers of output.py), the live forecaster's :class:`ForecastResult`, and the run up to T."""

    result: SimulationResult
    forecast: ForecastResult
    plan: Plan
    planned: Scenario
    at: float  # T': the end of the last step at or before the T asked for, s
    horizon: float
    history_time: np.ndarray = field(default_factory=lambda: np.zeros(0))
    history_hookload: np.ndarray = field(default_factory=lambda: np.zeros(0))
    history_downhole: np.ndarray = field(default_factory=lambda: np.zeros(0))
    history_velocity: np.ndarray = field(default_factory=lambda: np.zeros(0))
    safe_working_load: float | None = None


def _commanded(scenario: Scenario, t: float) -> tuple[float, float]:
    """Commanded (axial, rotary) speed at t, as simulate reports them (a position profile: central difference)."""
    surface = scenario.surface
    h = 1e-6
    if surface.velocity is not None:
        velocity = profile_value(surface.velocity, t)
    elif surface.position is not None:
        lo = max(t - h, 0.0)
        velocity = (profile_value(surface.position, t + h) - profile_value(surface.position, lo)) / (t + h - lo)
    else:
        velocity = 0.0
    rotary = profile_value(surface.rotary_speed, t) if surface.rotary_speed is not None else 0.0
    return velocity, rotary


def run_forecast(scenario: Scenario, *, at: float, horizon: float, plan: Plan,
                 safe_working_load: float | None = None) -> ForecastRun:
    """Run ``scenario`` to ``at``, fork, project ``horizon`` s under ``plan`` (module docstring)."""
    if not (math.isfinite(at) and at >= 0.0):
        raise InputError(f"--at {at!r}: must be a time ≥ 0 s")
    if not (math.isfinite(horizon) and horizon > 0.0):
        raise InputError(f"--horizon {horizon!r}: must be a positive time in s")
    solver = scenario.solver
    end = at + horizon
    schedule = [(t, dt) for t, dt in step_times(dataclasses.replace(solver, duration=end))
                if t <= end + _AT_SLACK * dt]
    engine = Engine(scenario)
    downhole = downhole_node_of(scenario, engine)
    interval = solver.output_interval or solver.dt
    run = Run(engine, output_interval=interval, downhole_node=downhole)
    history: list[tuple[float, float, float, float]] = []

    def keep(t: float) -> None:
        sample = run.sample(stamp_ns=round(t * NS), model_time=t)
        history.append((t, sample.hookload, sample.downhole_tension, _commanded(scenario, t)[0]))

    keep(0.0)
    start, index = 0.0, 0
    for t, dt in schedule:
        if t > at + _AT_SLACK * dt:
            break
        step = run.step(dt, surface_command(scenario, t), time=t)
        if step.error is not None:
            raise step.error
        start, index = t, index + 1
        if step.due:
            keep(t)
    ahead = schedule[index:]
    if not ahead:
        dt_now = schedule[index - 1][1] if index else solver.dt
        raise InputError(f"--horizon {horizon:g} s is shorter than one step (dt {dt_now:g} s)")
    if not history or history[-1][0] != start:
        keep(start)
    last_dt = schedule[index - 1][1] if index else solver.dt
    planned = dataclasses.replace(scenario, surface=planned_surface(scenario, plan, start, horizon, last_dt),
                                  solver=dataclasses.replace(solver, duration=end))

    # The horizon twice from the same state: simulate's channels (the CSV, plots, bag) on one fork,
    # the live forecaster's per-step watch (limits, largest downhole tension, events) on another.
    result = simulate(planned, engine=engine.fork(), start_time=start)
    fork = engine.fork()
    limits = LoadLimits.of(scenario, fork, safe_working_load=safe_working_load)
    forecast = project(fork, start_time=start, steps=ahead, command=lambda t: surface_command(planned, t),
                       downhole_node=downhole, limits=limits, horizon=horizon)
    if forecast.error is not None:
        result.warnings.append(f"the forecast stops at t = {forecast.end_time:.6g} s: {forecast.error}")
    h = np.array(history)
    return ForecastRun(result=result, forecast=forecast, plan=plan, planned=planned, at=start, horizon=horizon,
                       history_time=h[:, 0], history_hookload=h[:, 1], history_downhole=h[:, 2],
                       history_velocity=h[:, 3], safe_working_load=safe_working_load)


# --------------------------------------------------------------------------- plan files


def read_plan(path: str | Path) -> Plan:
    """A ``--assume profile FILE`` (module docstring): YAML (a scenario's ``surface`` block) or CSV."""
    file = Path(path)
    if not file.is_file():
        raise InputError(f"--assume profile {file}: {'no such file' if not file.exists() else 'not a regular file'}")
    try:
        if file.stat().st_size > MAX_PLAN_BYTES:
            raise InputError(f"--assume profile {file}: larger than {MAX_PLAN_BYTES:,} bytes")
        text = file.read_text(encoding="utf-8").removeprefix("\ufeff")
    except OSError as err:
        raise InputError(f"--assume profile {file}: cannot read it ({err.strerror or err})") from err
    except UnicodeDecodeError as err:
        raise InputError(f"--assume profile {file}: not UTF-8 text ({err.reason} at byte {err.start})") from err
    plan = _read_csv_plan(file, text) if file.suffix.lower() == ".csv" else _read_yaml_plan(file, text)
    for name, profile in (("velocity", plan.velocity), ("position", plan.position), ("rpm", plan.rotary_speed)):
        if profile is not None and profile[0][0] != 0.0:
            raise InputError(f"--assume profile {file}: the {name} profile must start at 0 s (times count from T)")
    return plan


def _read_yaml_plan(file: Path, text: str) -> Plan:
    # The scenario loader's own reader: FILE:LINE: key: what is wrong, units as in a scenario.
    from athena_ros.scenario import _compose, _surface
    from athena_ros.yaml_source import _Source, _Value

    source = _Source(name=str(file), base_dir=file.parent)
    try:
        root = _Value(source, _compose(text, source), "", 1)
        surface = _surface(root, live=False)
    except AthenaError as err:
        raise InputError(f"--assume profile {' '.join(str(err).split())}") from err
    if surface.velocity is None and surface.position is None and surface.rotary_speed is None:
        raise InputError(f"--assume profile {file}: needs motion.velocity, motion.position or rotation.rpm")
    return Plan(name="profile", velocity=surface.velocity, position=surface.position,
                rotary_speed=surface.rotary_speed)


def _read_csv_plan(file: Path, text: str) -> Plan:
    rows = [row for row in csv.reader(text.splitlines()) if row and any(cell.strip() for cell in row)]
    if not rows:
        raise InputError(f"--assume profile {file}: empty")
    header = [cell.strip() for cell in rows[0]]
    speed_columns = {f"velocity_{OUTPUT_UNITS[s][Quantity.VELOCITY].suffix}": OUTPUT_UNITS[s][Quantity.VELOCITY].factor
                     for s in UnitSystem}
    found = [name for name in header if name in speed_columns]
    if "time_s" not in header or len(found) != 1:
        raise InputError(f"--assume profile {file}: line 1: the header needs time_s and one of "
                         f"{', '.join(speed_columns)} (and optionally rpm), got {','.join(header)!r}")
    unknown = [name for name in header if name not in ("time_s", "rpm", found[0])]
    if unknown:
        raise InputError(f"--assume profile {file}: line 1: unknown column {unknown[0]!r}")
    i_t, i_v = header.index("time_s"), header.index(found[0])
    i_r = header.index("rpm") if "rpm" in header else None
    factor = speed_columns[found[0]]
    velocity: list[tuple[float, float]] = []
    rotary: list[tuple[float, float]] = []
    for line, row in enumerate(rows[1:], start=2):
        if len(row) != len(header):
            raise InputError(f"--assume profile {file}: line {line}: {len(row)} cells, the header has {len(header)}")
        try:
            values = [float(cell) for cell in row]
        except ValueError:
            raise InputError(f"--assume profile {file}: line {line}: not a number in {','.join(row)!r}") from None
        if not all(math.isfinite(v) for v in values):
            raise InputError(f"--assume profile {file}: line {line}: not a finite number")
        t = values[i_t]
        if velocity and t <= velocity[-1][0]:
            raise InputError(f"--assume profile {file}: line {line}: time {t:g} s must be after the previous one")
        velocity.append((t, values[i_v] / factor))
        if i_r is not None:
            rotary.append((t, values[i_r] / RAD_PER_S_TO_RPM))
    if not velocity:
        raise InputError(f"--assume profile {file}: no rows below the header")
    return Plan(name="profile", velocity=tuple(velocity), rotary_speed=tuple(rotary) if rotary else None)


# --------------------------------------------------------------------------- outputs


def forecast_block(run: ForecastRun, system: UnitSystem) -> dict[str, Any]:
    """The ``forecast`` block of ``summary.json`` (module docstring), forces in ``system``'s unit."""
    f = run.forecast
    force = OUTPUT_UNITS[system][Quantity.FORCE]

    def event(kind: str) -> float | None:
        return f.event_time(kind)

    fire = f.jar_fire_time
    plan: dict[str, Any] = {"name": run.plan.name}
    if run.plan.name == "stop":
        plan.update(deceleration_mps2=run.plan.deceleration, rotary_deceleration_radps2=run.plan.rotary_deceleration)
    return {
        "at_s": run.at,
        "horizon_s": run.horizon,
        "end_s": f.end_time,
        "assume": plan,
        "jar_fire_s": fire,
        "jar_fire_in_s": None if fire is None else fire - run.at,
        "stall_s": event("torque_limit"),
        "td_tag_s": event("td_tag"),
        "bottom_release_s": event("bottom_release"),
        "max_downhole_tension": {"value": f.max_downhole_tension * force.factor, "time_s": f.max_downhole_tension_time,
                                 "unit": force.suffix},
        "safe_working_load": None if run.safe_working_load is None else run.safe_working_load * force.factor,
        "limits_passed": limit_summary(f),
        "alarms": f.alarm_text(),
        "forecast_wall_seconds": f.wall_seconds,
        "error": f.error,
    }


def write_forecast(run: ForecastRun, staging: Path, system: UnitSystem, *, plots: bool = True) -> list[Path]:
    """timeseries.csv, summary.json, run/ and (``plots``) the PNGs into ``staging``."""
    from athena_ros.outdir import writing
    from athena_ros.output import summary, write_plots, write_timeseries
    from athena_ros.twin.messages import write_simulation_bag

    result = run.result
    written = [staging / "timeseries.csv", staging / "summary.json", staging / "run"]
    with writing(written[0]):
        write_timeseries(result, written[0], system)
    content = summary(result, system)
    wall = result.wall_seconds
    content["simulated_seconds"] = float(result.time[-1] - result.time[0])
    content["real_time_factor"] = content["simulated_seconds"] / wall if wall > 0 else None
    content["forecast"] = forecast_block(run, system)
    with writing(written[1]):
        written[1].write_text(json.dumps(content, indent=2, allow_nan=False, default=_json_default) + "\n")
    with writing(written[2]):
        write_simulation_bag(result, written[2])
    if plots:
        written += write_plots(result, staging, system)
        written.append(write_forecast_plot(run, staging / "forecast.png", system))
    return written


def _json_default(value: object) -> object:
    if isinstance(value, (np.floating, np.integer)):
        return value.item()
    raise TypeError(f"not JSON serialisable: {value!r}")


def write_forecast_plot(run: ForecastRun, path: Path, system: UnitSystem) -> Path:
    """``forecast.png``: surface speed, hook load and downhole tension, the run to T solid and the forecast
    dashed, the safe working load, the jar firing and the limits passed marked."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from athena_ros.outdir import writing
    from athena_ros.plottext import literal_text, plot_text

    force = DISPLAY_UNITS[system][Quantity.FORCE]
    speed = DISPLAY_UNITS[system][Quantity.VELOCITY]
    result, f = run.result, run.forecast
    with literal_text():
        fig, (motion_ax, ax) = plt.subplots(2, 1, figsize=(9, 7), sharex=True, constrained_layout=True,
                                            gridspec_kw={"height_ratios": (1, 3)})
        motion_ax.plot(run.history_time, run.history_velocity * speed.factor, color="k", lw=1.4, label="run to T")
        motion_ax.plot(result.time, result.surface_velocity * speed.factor, color="k", lw=1.4, ls="--",
                       label=f"assumed: {run.plan.name}")
        motion_ax.set_ylabel(f"surface speed\n({speed.label}, + in)")
        motion_ax.legend(fontsize="small", loc="best")
        motion_ax.grid(True, alpha=0.3)
        for values, future, colour, label in (
            (run.history_hookload, result["hookload"], "tab:blue", "hook load"),
            (run.history_downhole, result.downhole_tension, "tab:red", "downhole tension"),
        ):
            ax.plot(run.history_time, values * force.factor, color=colour, lw=1.4, label=f"{label} (run to T)")
            ax.plot(result.time, np.asarray(future) * force.factor, color=colour, lw=1.4, ls="--",
                    label=f"{label} (forecast)")
        for a in (motion_ax, ax):
            a.axvline(run.at, color="0.4", lw=1.0, ls=":")
        ax.annotate("now (T)", (run.at, 0.02), xycoords=("data", "axes fraction"), fontsize="small", color="0.3")
        if run.safe_working_load is not None:
            ax.axhline(run.safe_working_load * force.factor, color="tab:orange", lw=1.0, ls="-.",
                       label="safe working load")
        fire = f.jar_fire_time
        if fire is not None:
            ax.axvline(fire, color="tab:green", lw=1.2, label=f"jar fires in {fire - run.at:.1f} s")
        for p in f.limits:
            ax.axvline(p.time, color="tab:orange", lw=0.8, ls="--")
            ax.annotate(plot_text(p.code), (p.time, 0.95), xycoords=("data", "axes fraction"), rotation=90,
                        fontsize="x-small", va="top", color="tab:orange")
        ax.set_xlabel("time (s)")
        ax.set_ylabel(f"tension ({force.label})")
        ax.grid(True, alpha=0.3)
        ax.legend(fontsize="small", loc="best")
        fig.suptitle(plot_text(f"Forecast at T = {run.at:.3g} s, {run.horizon:g} s ahead ({run.plan.name}) — "
                               f"{run.result.scenario.name}"))
        with writing(path):
            fig.savefig(path, dpi=110)
        plt.close(fig)
    return path


# --------------------------------------------------------------------------- the verb


def _parser() -> argparse.ArgumentParser:
    parser = OneLineParser(prog="athena forecast",
                           description="run a scenario to T, then project H seconds ahead under an assumed "
                                       "surface motion; writes athena simulate's layout over [T, T+H]")
    parser.add_argument("scenario", help="scenario YAML file")
    parser.add_argument("--at", required=True, type=bounded_float("--at", low=0.0, high=MAX_AT, unit=" s"),
                        help="T, model time of the forecast, s")
    parser.add_argument("--horizon", required=True,
                        type=bounded_float("--horizon", low=0.0, high=MAX_HORIZON, low_open=True, unit=" s"),
                        help="H, how far ahead, s")
    parser.add_argument("--assume", nargs="+", default=["hold"], metavar="ASSUMPTION",
                        help="hold (default), stop, scenario, or profile FILE (YAML or CSV; athena_ros/forecast.py)")
    parser.add_argument("--deceleration", type=bounded_float("--deceleration", low=0.0, high=100.0, low_open=True,
                                                             unit=" m/s²"),
                        default=STOP_DECELERATION, help="stop: axial deceleration, m/s² (default %(default)s)")
    parser.add_argument("--rotary-deceleration", type=bounded_float("--rotary-deceleration", low=0.0, high=1e4,
                                                                    low_open=True, unit=" rad/s²"),
                        default=STOP_ROTARY_DECELERATION, help="stop: rotary deceleration, rad/s² (default %(default)s)")
    parser.add_argument("--safe-working-load", default=None,
                        help='tension limit, e.g. "8000 lbf" (a bare number: N); default: none')
    parser.add_argument("--out", required=True, help="output folder (replaced whole when complete)")
    parser.add_argument("--units", choices=("si", "oilfield"), default="si", help="units of the CSV, summary and plots")
    parser.add_argument("--no-plots", action="store_true", help="skip the PNG plots")
    return parser


def plan_of(words: Sequence[str], *, deceleration: float = STOP_DECELERATION,
            rotary_deceleration: float = STOP_ROTARY_DECELERATION) -> Plan:
    """The :class:`Plan` of ``--assume WORDS`` (InputError naming the problem)."""
    name, rest = words[0], list(words[1:])
    if name not in ASSUMPTIONS:
        raise InputError(f"--assume {name!r}: choose one of {', '.join(ASSUMPTIONS)}")
    if name == "profile":
        if len(rest) != 1:
            raise InputError("--assume profile needs one FILE (YAML or CSV of speed and rpm against time from T)")
        return read_plan(rest[0])
    if rest:
        raise InputError(f"--assume {name} takes no file (got {' '.join(rest)!r})")
    if name == "stop":
        return stop_plan(deceleration, rotary_deceleration)
    return scenario_plan() if name == "scenario" else hold_plan()


def main(argv: Sequence[str] | None = None) -> int:
    """``athena forecast ...``: 0 on success, 2 on bad input, 1 when the run fails."""
    try:
        args = _parser().parse_args(list(sys.argv[1:] if argv is None else argv))
    except SystemExit as exit_:
        return int(exit_.code or 0) if not isinstance(exit_.code, str) else 2
    try:
        from athena_ros.outdir import output_folder
        from athena_ros.scenario import load_scenario

        plan = plan_of(args.assume, deceleration=args.deceleration, rotary_deceleration=args.rotary_deceleration)
        swl = None
        if args.safe_working_load is not None:
            swl = parse_quantity(args.safe_working_load, Dimension.FORCE, where="--safe-working-load")
            if not swl > 0.0:
                raise InputError(f"--safe-working-load {args.safe_working_load!r}: must be positive")
        scenario = load_scenario(args.scenario)
        system = UnitSystem(args.units)
        out = Path(args.out)
        with output_folder(out, command="athena forecast") as staging:
            run = run_forecast(scenario, at=args.at, horizon=args.horizon, plan=plan, safe_working_load=swl)
            write_forecast(run, staging, system, plots=not args.no_plots)
    except AthenaError as error:
        print_error("athena forecast", error)
        return error.exit_code
    f = run.forecast
    fire = "jar does not fire" if f.jar_fire_time is None else f"jar fires in {f.jar_fire_in:.3f} s"
    print(f"{scenario.name}: forecast at {run.at:.6g} s, {run.horizon:g} s ahead ({plan.name}): {fire}; "
          f"alarms: {f.alarm_text()}; {f.steps} steps in {f.wall_seconds:.2f} s; wrote {out}")
    for warning in run.result.warnings:
        print(f"warning: {warning}", file=sys.stderr)
    return 0


if __name__ == "__main__":
    sys.exit(main())
