"""The node's parameters (ros.md "Parameters") as data: type, default, range, unit, read-only.

No rclpy here; :mod:`athena_ros.ros.node` turns each :class:`ParamSpec`
into a ``ParameterDescriptor`` with its range, and :func:`settings_from`
turns the values into :class:`~athena_ros.twin.core.TwinSettings`.
``use_sim_time`` is rclpy's own parameter (chosen at start-up only: the node
refuses to switch it at run time).

Values that would disable the twin are refused, not just ranged:

* ``max_lag`` below :data:`MIN_LAG_TICKS` tick periods + 2 ``dt`` would skip every
  step (the lag after a tick is about one tick period), so the model would never move;
* the plausibility limits (``max_surface_speed`` ... ``reanchor_readings``) are
  ranged so that no setting can reject all motion or let absurd jumps through.

An unknown name (``-p`` or in a params file) is an error with a suggestion.
A whole number given for a ``float`` parameter (``publish_rate: 50``) is taken
as that float (:func:`as_declared`), at start and at run time.
"""

from __future__ import annotations

import difflib
import os
from collections.abc import Iterable, Mapping
from dataclasses import MISSING, dataclass, fields
from pathlib import Path

from athena_ros.errors import InputError
from athena_ros.model.config import Scenario
from athena_ros.twin.calibration import CalibrationSettings
from athena_ros.twin.core import InputLimits, TwinSettings
from athena_ros.twin.depth import DepthAlarmSettings
from athena_ros.twin.forecast import DEFAULT_HORIZON as DEFAULT_FORECAST_HORIZON
from athena_ros.twin.forecast import DEFAULT_RATE as DEFAULT_FORECAST_RATE
from athena_ros.twin.residuals import ResidualSettings

ParamValue = str | float | bool | int


@dataclass(frozen=True, kw_only=True)
class ParamSpec:
    """One parameter: ``kind`` is ``str``, ``float``, ``int`` or ``bool``; ``low``/``high`` bound a number."""

    name: str
    kind: type
    default: ParamValue
    description: str
    unit: str = ""
    low: float | None = None
    high: float | None = None
    read_only: bool = True

    def check(self, value: ParamValue) -> str | None:
        """Why ``value`` is not acceptable, or None."""
        if self.kind is float:
            if isinstance(value, bool) or not isinstance(value, (int, float)):
                return f"parameter {self.name} must be a number ({self.unit}), got {value!r}"
            if self.low is not None and self.high is not None and not (self.low <= float(value) <= self.high):
                return f"parameter {self.name} = {value} is outside [{self.low:g}, {self.high:g}] {self.unit}"
        elif self.kind is int:
            if isinstance(value, bool) or not isinstance(value, int):
                return f"parameter {self.name} must be a whole number, got {value!r}"
            if self.low is not None and self.high is not None and not (self.low <= value <= self.high):
                return f"parameter {self.name} = {value} is outside [{self.low:g}, {self.high:g}]"
        elif not isinstance(value, self.kind):
            return f"parameter {self.name} must be a {self.kind.__name__}, got {value!r}"
        return None


_LIMITS = InputLimits()
_RESIDUALS = ResidualSettings()
_CALIBRATION = CalibrationSettings()
_DEPTH = DepthAlarmSettings()
#: The twin's defaults, one place: the fields of :class:`~athena_ros.twin.core.TwinSettings` (and
#: :class:`~athena_ros.twin.core.InputLimits` above); the parameters below read them.
_SETTINGS: Mapping[str, object] = {f.name: f.default for f in fields(TwinSettings) if f.default is not MISSING}


def _default(name: str) -> float:
    """The :class:`~athena_ros.twin.core.TwinSettings` default of ``name`` (a number, SI)."""
    value = _SETTINGS[name]
    assert isinstance(value, (int, float)), name
    return float(value)

#: The tick rate, Hz: ten 1 ms steps a tick.  Each wake-up of the tick thread costs ~0.3 ms of CPU beyond
#: its steps on this class of machine (caches and the core cold after the 4 ms sleep: a tick of four
#: steps at 1,000 elements costs ~0.45 ms in the node against ~0.08 ms in a hot loop), so 250 Hz took
#: 0.24–0.26 of a core and 100 Hz takes 0.17–0.19, with the same p99 tick lag (bench/bench_twin.py,
#: docs/ros.md "Bench").  Samples are published at ``publish_rate`` (50 Hz) either way; a sample is
#: sent at most one tick period (10 ms) after the model reaches it.
DEFAULT_TICK_RATE = 100.0
#: ``max_lag`` must cover this many tick periods (+ 2 dt): after a tick the lag is about one period.
MIN_LAG_TICKS = 5
#: Names the node accepts besides :data:`PARAMS` (rclpy's own).
ROS_PARAMS = ("use_sim_time", "start_type_description_service")

PARAMS: tuple[ParamSpec, ...] = (
    ParamSpec(name="scenario", kind=str, default="",
              description="scenario YAML (well, string, friction, solver); its surface.motion is ignored"),
    ParamSpec(name="dt", kind=float, default=0.0, unit="s", low=0.0, high=0.05,
              description="fixed model step; 0 = the scenario's solver.dt"),
    ParamSpec(name="publish_rate", kind=float, default=1.0 / _default("publish_interval"),
               unit="Hz", low=0.1, high=1000.0, read_only=False,
              description="output samples per second of model time"),
    ParamSpec(name="tick_rate", kind=float, default=DEFAULT_TICK_RATE, unit="Hz", low=1.0, high=2000.0,
              description="how often the node advances the model to the clock"),
    ParamSpec(name="tick_priority", kind=int, default=0, low=0, high=99,
              description="real-time (SCHED_FIFO) priority of the tick thread, 1-99, so that a loaded machine "
                          "does not make ticks late (needs CAP_SYS_NICE or an rtprio limit; refused: a warning, "
                          "normal scheduling); 0 = normal scheduling"),
    ParamSpec(name="downhole_probe", kind=str, default="",
              description="probe of downhole/tension; empty = top of the first tool/jar/fish section"),
    ParamSpec(name="input_timeout", kind=float, default=_default("input_timeout"), unit="s", low=0.01, high=3600.0, read_only=False,
              description="age after which an input is stale (WARN; ERROR after 5x)"),
    ParamSpec(name="max_lag", kind=float, default=_default("max_lag"), unit="s", low=0.01, high=60.0, read_only=False,
              description="lag behind the clock beyond which the model skips ahead (an overrun); "
                          "at least 5 tick periods + 2 dt"),
    ParamSpec(name="safe_working_load", kind=float, default=0.0, unit="N", low=0.0, high=1.0e8, read_only=False,
              description="tension alarm threshold; 0 = off"),
    ParamSpec(name="max_surface_speed", kind=float, default=_LIMITS.velocity, unit="m/s", low=0.1, high=100.0,
              read_only=False,
              description="largest believable winch speed, also for the speed a depth-counter reading implies"),
    ParamSpec(name="max_surface_acceleration", kind=float, default=_LIMITS.acceleration, unit="m/s^2", low=0.1,
              high=1000.0, read_only=False,
              description="largest believable change of the winch velocity (default 3 g)"),
    ParamSpec(name="max_rotary_speed", kind=float, default=_LIMITS.rotary_speed, unit="rad/s", low=0.1,
              high=1000.0, read_only=False, description="largest believable top-drive speed"),
    ParamSpec(name="max_rotary_acceleration", kind=float, default=_LIMITS.rotary_acceleration, unit="rad/s^2",
              low=0.1, high=1.0e5, read_only=False,
              description="largest believable change of the top-drive speed"),
    ParamSpec(name="reanchor_readings", kind=int, default=_LIMITS.reanchor_readings, low=2, high=1000,
              read_only=False,
              description="consecutive consistent rejected readings that re-anchor an input (a counter reset)"),
    ParamSpec(name="breaking_load_factor", kind=float, default=_default("breaking_load_factor"), low=1.1, high=1000.0, read_only=False,
              description="tension beyond this multiple of a section's estimated breaking load (steel area x "
                          "135 ksi) is an implausible model state: alarm, ERROR, re-initialisation"),
    ParamSpec(name="input_delay", kind=float, default=0.05, unit="s", low=0.0, high=1.0,
              description="the model runs this far behind the clock, so that a stamped input (surface/joint_states) "
                          "arriving up to this late still takes effect at its stamp"),
    ParamSpec(name="residual_threshold_hookload", kind=float, default=_RESIDUALS.threshold_hookload, unit="N",
              low=1.0, high=1.0e7, read_only=False,
              description="|measured - predicted| hook load beyond which, held for residual_hold, the DEVIATION "
                          "alarm is raised (default 5 sigma of a rig load cell's noise, twin/residuals.py)"),
    ParamSpec(name="residual_threshold_torque", kind=float, default=_RESIDUALS.threshold_torque, unit="N*m",
              low=0.1, high=1.0e6, read_only=False,
              description="|measured - predicted| surface torque beyond which, held for residual_hold, the "
                          "DEVIATION alarm is raised (default 5 sigma of a top drive's torque noise)"),
    ParamSpec(name="residual_hold", kind=float, default=_RESIDUALS.hold, unit="s", low=0.0, high=3600.0,
              read_only=False,
              description="how long a residual must stay beyond (then within) its threshold to raise (clear) "
                          "the DEVIATION alarm"),
    ParamSpec(name="td_alarm_distance", kind=float, default=_DEPTH.td_distance, unit="m", low=0.0, high=10000.0,
              read_only=False,
              description="APPROACHING TD alarm while running in with the tool (downhole/md) within this "
                          "distance of TD (the well's depth); 0 = off (twin/depth.py)"),
    ParamSpec(name="surface_alarm_distance", kind=float, default=_DEPTH.surface_distance, unit="m", low=0.0,
              high=10000.0, read_only=False,
              description="TOOL NEAR SURFACE alarm while pulling out with the tool's MD within this distance "
                          "of the surface; 0 = off"),
    ParamSpec(name="forecast_rate", kind=float, default=DEFAULT_FORECAST_RATE, unit="Hz", low=0.0, high=10.0,
              description="forecasts per second of model time, each a fork of the model projected forecast_horizon "
                          "ahead under the current inputs held, in a background worker process (forecast/*); 0 = off"),
    ParamSpec(name="forecast_horizon", kind=float, default=DEFAULT_FORECAST_HORIZON, unit="s", low=1.0, high=600.0,
              description="how far ahead each forecast looks (model time)"),
    ParamSpec(name="calibration_window", kind=float, default=_CALIBRATION.window, unit="s", low=0.0, high=3600.0,
              description="live calibration: refit the friction factor over this much of the latest model time "
                          "(friction/estimate); 0 = off (twin/calibration.py)"),
    ParamSpec(name="calibration_period", kind=float, default=_CALIBRATION.period, unit="s", low=0.1, high=3600.0,
              description="live calibration: model time between refits (and between the window's start states)"),
    ParamSpec(name="calibration_apply", kind=bool, default=_CALIBRATION.apply, read_only=False,
              description="apply each live friction estimate to the model (logged, and a CALIBRATION line on alarms)"),
    ParamSpec(name="foxglove_port", kind=int, default=0, low=0, high=65535,
              description="TCP port of the embedded Foxglove WebSocket server (live view); 0 = off"),
    ParamSpec(name="foxglove_host", kind=str, default="127.0.0.1",
              description="address the Foxglove server listens on (0.0.0.0: every interface)"),
    ParamSpec(name="record", kind=bool, default=True, description="record a rosbag2 MCAP bag of the run"),
    ParamSpec(name="record_dir", kind=str, default="runs",
              description="directory in which each run's bag directory is created"),
    ParamSpec(name="record_max_size", kind=int, default=0, unit="bytes", low=0, high=1.0e12,
              description="split the bag into NAME_0.mcap, NAME_1.mcap, ... at this size; 0 = no split, "
                          "else at least 16384"),
    ParamSpec(name="record_max_duration", kind=float, default=0.0, unit="s", low=0.0, high=1.0e7,
              description="split the bag after this much log time per file; 0 = no split, else at least 1"),
)

BY_NAME: Mapping[str, ParamSpec] = {p.name: p for p in PARAMS}


def as_declared(spec: ParamSpec, value: ParamValue) -> ParamValue:
    """``value`` as the parameter's type where that loses nothing: a whole number for a ``float``
    parameter becomes a float (``publish_rate: 50`` in a params file, ``-p publish_rate:=50``,
    ``ros2 param set ... publish_rate 50``); anything else is returned as is (and checked later)."""
    if spec.kind is float and isinstance(value, int) and not isinstance(value, bool):
        return float(value)
    return value


def resolve_scenario_path(value: str) -> Path:
    """An absolute path as is; a relative one from the working directory, else the package share."""
    if not value:
        msg = "parameter scenario is empty: pass -p scenario:=PATH.yaml or a --params-file that sets it"
        raise InputError(msg)
    path = Path(os.path.expanduser(value))
    if path.is_absolute() or path.exists():
        return path
    try:
        from ament_index_python.packages import PackageNotFoundError, get_package_share_directory
    except ImportError:
        return path
    try:
        shared = Path(get_package_share_directory("athena_ros")) / path
    except (PackageNotFoundError, ValueError, LookupError, OSError):  # OSError: no AMENT_PREFIX_PATH
        return path
    return shared if shared.exists() else path


def settings_from(values: Mapping[str, ParamValue], scenario: Scenario) -> TwinSettings:
    """TwinSettings from parameter values: each range-checked, then the rules between them."""
    for name, value in values.items():
        spec = BY_NAME.get(name)
        if spec is not None:
            problem = spec.check(value)
            if problem:
                raise InputError(problem)

    def number(name: str) -> float:
        return float(values.get(name, BY_NAME[name].default))

    dt = number("dt") or scenario.solver.dt
    swl = number("safe_working_load")
    tick_rate = number("tick_rate")
    max_lag = number("max_lag")
    least = MIN_LAG_TICKS / tick_rate + 2 * dt
    if max_lag < least:
        msg = (f"parameter max_lag = {max_lag:g} s is below {MIN_LAG_TICKS} tick periods + 2 dt = {least:g} s "
               f"(tick_rate {tick_rate:g} Hz, dt {dt:g} s): every tick would skip the model instead of stepping it; "
               f"use max_lag >= {least:g}")
        raise InputError(msg)
    limits = InputLimits(
        velocity=number("max_surface_speed"),
        acceleration=number("max_surface_acceleration"),
        rotary_speed=number("max_rotary_speed"),
        rotary_acceleration=number("max_rotary_acceleration"),
        reanchor_readings=int(values.get("reanchor_readings", _LIMITS.reanchor_readings)),
    )
    return TwinSettings(
        dt=dt,
        publish_interval=1.0 / number("publish_rate"),
        input_timeout=number("input_timeout"),
        max_lag=max_lag,
        downhole_probe=str(values.get("downhole_probe", "")),
        safe_working_load=swl if swl > 0 else None,
        breaking_load_factor=number("breaking_load_factor"),
        limits=limits,
        residuals=ResidualSettings(threshold_hookload=number("residual_threshold_hookload"),
                                   threshold_torque=number("residual_threshold_torque"),
                                   hold=number("residual_hold")),
        calibration=CalibrationSettings(window=number("calibration_window"), period=number("calibration_period"),
                                        apply=bool(values.get("calibration_apply", _CALIBRATION.apply))),
        depth_alarms=DepthAlarmSettings(td_distance=number("td_alarm_distance"),
                                        surface_distance=number("surface_alarm_distance")),
    )


def unknown_names(names: Iterable[str]) -> list[str]:
    """Each name that is not a parameter of the node, with a suggestion: ``'publish_rte' (did you mean
    'publish_rate'?)``.  rclpy's own names and ``qos_overrides.*`` are known."""
    known = [p.name for p in PARAMS] + list(ROS_PARAMS)
    out = []
    for name in names:
        if name in known or name.startswith("qos_overrides."):
            continue
        close = difflib.get_close_matches(name, known, n=1)
        out.append(f"{name!r}" + (f" (did you mean {close[0]!r}?)" if close else ""))
    return out


def check_unknown(names: Iterable[str], where: str) -> None:
    """InputError naming every unknown parameter name (one line)."""
    unknown = unknown_names(names)
    if unknown:
        msg = (f"{where}: unknown parameter{'s' if len(unknown) > 1 else ''} " + ", ".join(unknown)
               + "; known: " + ", ".join(p.name for p in PARAMS))
        raise InputError(msg)


def check_params_file(path: str | os.PathLike[str]) -> None:
    """A ``--params-file`` must be a readable YAML mapping (InputError naming the file and line otherwise)."""
    import yaml

    file = Path(path)
    if not file.is_file():
        why = "no such file" if not file.exists() else "not a regular file"
        raise InputError(f"--params-file {file}: {why}")
    try:
        data = yaml.safe_load(file.read_text(encoding="utf-8"))
    except OSError as err:
        raise InputError(f"--params-file {file}: cannot read it: {err.strerror or err}") from err
    except UnicodeDecodeError as err:
        raise InputError(f"--params-file {file}: not UTF-8 text ({err.reason} at byte {err.start})") from err
    except yaml.YAMLError as err:
        mark = getattr(err, "problem_mark", None)
        where = f" line {mark.line + 1}" if mark is not None else ""
        problem = getattr(err, "problem", None) or str(err).splitlines()[0]
        raise InputError(f"--params-file {file}:{where}: not valid YAML: {problem}") from err
    if not isinstance(data, dict):
        raise InputError(f"--params-file {file}: expected 'node_name: ros__parameters: ...' mappings")


def load_params_file(path: str | os.PathLike[str], node_name: str = "athena_twin") -> dict[str, ParamValue]:
    """The ``ros__parameters`` of ``node_name`` (or of ``/**``) in a ROS 2 params YAML file, checked."""
    import yaml

    file = Path(path)
    try:
        data = yaml.safe_load(file.read_text(encoding="utf-8")) or {}
    except (OSError, UnicodeDecodeError, yaml.YAMLError) as err:
        msg = f"{file}: cannot read the parameters file: {err}"
        raise InputError(msg) from err
    values: dict[str, ParamValue] = {}
    for key in ("/**", node_name, "/" + node_name):
        block = data.get(key) if isinstance(data, dict) else None
        if isinstance(block, dict) and isinstance(block.get("ros__parameters"), dict):
            values.update(block["ros__parameters"])
    if not values:
        msg = f"{file}: no '{node_name}: ros__parameters:' block"
        raise InputError(msg)
    check_unknown(values, str(file))
    for name, value in values.items():
        spec = BY_NAME.get(name)
        if spec is not None:
            coerced = as_declared(spec, value)
            problem = spec.check(coerced)
            if problem:
                raise InputError(f"{file}: {problem}")
            values[name] = coerced
    return values
