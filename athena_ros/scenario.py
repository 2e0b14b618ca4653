"""The scenario loader: a user's YAML file (scenario.md) → the SI dataclasses of the model config.

The file is read with PyYAML's *composed* node tree (``yaml.compose`` with the
safe loader), so every value keeps its line.  Every problem is a
:class:`~athena_ros.errors.ScenarioError` (a :class:`~athena_ros.errors.UnitError`
for a unit that does not fit) whose message is one line naming the file, the
1-based line and the dotted key path, e.g.::

    scenario.yaml:14: string[2].tool.weight: "770 ft" is a length, expected a force (e.g. ...)

Unknown keys are errors and suggest the closest valid key; so are missing
required keys, values of the wrong kind, duplicate keys and impossible values.
Quantities follow :mod:`athena_ros.units` (``"NUMBER UNIT"`` or a bare SI number).
The loader never raises anything else: an unexpected failure while reading a
value becomes a :class:`ScenarioError` at the line and key read last (a last
resort; every cause found is checked for on its own).

Choices this loader makes where scenario.md leaves room:

* **Angles** (``inclination``, survey stations, ``tortuosity.amplitude``) are
  degrees when given as bare numbers (``5`` = 5°), or strings ``"5 deg"`` /
  ``"0.0873 rad"``; :class:`~athena_ros.model.config.WellSpec` stores radians.
* **Well shapes** and their keys (all measured depths):

  - ``vertical``: nothing more.
  - ``slant``: ``kickoff``, ``inclination`` (0 < inc ≤ 90°) and optionally
    ``build_end``; without it the build runs at 3°/100 ft, so
    ``build_end = kickoff + inclination / (3°/100 ft)`` is stored (it may lie
    below the hole depth: the hole then ends in the build).
  - ``l_shape``: ``kickoff`` < ``build_end`` ≤ ``depth`` (90° at build_end).
  - ``s_shape``: ``kickoff`` < ``build_end`` < ``drop_start`` < ``drop_end``
    ≤ ``depth`` and ``inclination``.
  - ``survey``: exactly one of ``stations: [[md, inclination, azimuth], ...]``
    (md a length, angles in degrees when bare) or ``file: survey.csv``
    (relative to the scenario file's folder).  The survey file is a CSV as
    engineers export it (docs/survey.md): a header row naming the columns
    (``MD (ft), Inc (deg), Azi (deg)``, ``Depth,Incl,Azim``,
    ``md [m], inclination, azimuth``, ...; any order, case-insensitive, other
    columns ignored), separated by commas, semicolons or tabs, optionally with
    a UTF-8 BOM.  Without a unit, ``md`` is in metres and the angles in
    degrees.  Blank lines and lines starting with ``#`` are skipped.  At least
    two stations, md ≥ 0 strictly increasing, 0 ≤ inclination ≤ 180°, no 180°
    turn between two stations.  ``depth`` may be omitted for a survey: it is
    then the last station's md.
* **String items**: ``id`` is required for ``pipe`` and defaults to 0 (solid)
  for ``tool``, ``fish``, ``jar`` and ``accelerator``; these four also accept
  ``weight`` (the whole item's weight in air, a force, or a mass taken at
  standard gravity) and ``material``.  ``cable``: ``diameter`` → ``od``,
  ``weight`` (force per length) → ``weight_per_length``; ``pipe``:
  ``weight`` (force per length) → ``weight_per_length``.  ``material`` is
  ``steel`` (the default) or ``{E: pressure, nu: number, density: density}``.
* **Names** (section and probe names, which become probe names) are unique,
  must not be ``surface`` or ``bottom`` (those probes always exist), and
  contain no ``.``, ``,`` or ``"`` (they head output columns ``NAME.QUANTITY_UNIT``).
* **Profiles** (``surface.motion.velocity|position``, ``surface.rotation.rpm``)
  are lists of ``[time, value]`` pairs with strictly increasing times; RPM
  values are bare numbers, stored as rad/s.
* ``solver.output_interval`` defaults to ``10 · dt``; ``refine`` windows are
  in time order, do not overlap, lie within ``[0, duration]`` and have a dt
  no larger than ``solver.dt``.
* ``bottom.release_force`` / ``stiffness`` may be present whatever the
  condition (scenario.md's example lists them with ``free``); they are only
  required for ``stuck_until`` / ``spring``.
* ``bottom.at_depth`` (a length, only with ``condition: stuck``): the tool runs
  in free and becomes stuck where it lands at that MD; at least the string's
  length (the bottom's MD at t = 0), at most ``well.depth``.
* ``friction.intervals``: cased and open hole with their own factors, by md
  in the hole (fixed there as the string moves), in order of depth and not
  overlapping (an interval may start where the one before ends), within
  [0, well.depth]; ``from`` omitted is the end of the interval before (0 for
  the first), ``to`` omitted is well.depth.  Each takes ``dynamic``
  (required), ``static`` or ``static_factor`` (optional), ``name``.  Without
  its own static factor an interval inherits the default's ratio
  (``static_factor``, or ``static / dynamic``) times its own μ_d; with no
  default static either, it has no stick-slip.  Where no interval applies the
  default ``dynamic``/``static`` do.  A node takes the mean factor over its
  share of hole (:mod:`athena_ros.model.friction`).
* ``name`` defaults to the file's stem (``"scenario"`` for text without a file).
* **Live** (:func:`load_scenario` with ``live=True``, for the ROS node):
  ``solver.duration`` may be omitted and is always ``inf`` (the twin runs
  open-ended), and ``surface.motion`` is checked but dropped (motion comes from
  topics).

**Bounds** (:mod:`athena_ros.limits`, each value documented there).  Absurd
magnitudes are refused, not simulated: surface speeds, accelerations and
rotary speeds beyond any surface equipment (the live twin's input
plausibility uses the same bounds; a profile's acceleration is not bounded, a step is
the usual idealisation), fluids denser than any mud, a string item
not narrower than the hole, friction coefficients above 1.5, items heavier or
lighter than any material of their size could make them, moduli outside
those of real materials, depths beyond any well, springs softer or stiffer
than any, damping beyond any fluid's.  So are runs that would
take absurd memory or time: more than 200,000 nodes, 1e8 steps or 5e7 kept
values, a dt below 1 µs, longer than the duration or than the output
interval, more than 1000 iterations a step, more than 200,000 survey
stations (tortuosity resamples at period / 8), 10,000 profile points, 1,000
refine windows or 1,000 probes.

**The file itself**: a regular file of at most 4 MiB (a survey file 32 MiB),
UTF-8 with or without a BOM.  Devices, FIFOs and folders are refused from
their ``stat`` before they are opened (and the open never blocks).  In the
YAML, tags (``!!int``, ``!!python/...``, ``!custom``) are refused, nesting is
at most 32 levels, and anchors/aliases may repeat at most 1,000,000 values in
all (aliases counted as what they repeat).
"""

from __future__ import annotations

import csv
import itertools
import math
import os
import re
import stat
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass, replace
from pathlib import Path
from typing import NamedTuple

import numpy as np
import yaml

from athena_ros import limits
from athena_ros.errors import AthenaError, ScenarioError, UnitError
from athena_ros.model.config import (
    GRAVITY,
    STEEL,
    BitStick,
    BottomCondition,
    BottomSpec,
    DampingSpec,
    FrictionInterval,
    FrictionSpec,
    InitialState,
    Material,
    Probe,
    Profile,
    RefineWindow,
    Scenario,
    SchemeName,
    Section,
    SectionKind,
    SolverSpec,
    SurfaceSpec,
    Tortuosity,
    WellShape,
    WellSpec,
)
from athena_ros.model.well import DEFAULT_BUILD_RATE, STATION_SPACING, WellPath, dogleg, unit_tangent
from athena_ros.units import Dimension, format_quantity, parse_quantity, rpm_to_rad_per_s
from athena_ros.yaml_source import (
    _Mapping,
    _one_line,
    _shorten,
    _shorten_path,
    _Source,
    _suggestion,
    _Value,
)

__all__ = ["load_scenario", "parse_scenario", "parse_scenario_text"]


#: Output samples per model step when ``solver.output_interval`` is omitted.
DEFAULT_OUTPUT_STEPS = 10

#: Probes that always exist (scenario.md): no section or probe may take these names.
RESERVED_PROBE_NAMES = frozenset({"surface", "bottom"})

_BAD_NAME_CHARS = re.compile(r'[.,"\n\r\t]')


# --- value checks -----------------------------------------------------------------------------------


class _Bound(NamedTuple):
    """A limit of :mod:`athena_ros.limits` and what a value beyond it is (``"deeper than any well"``)."""

    limit: float
    beyond: str


def _shown_limit(limit: float, dimension: Dimension | None) -> str:
    return f"{limit:g}" if dimension is None else format_quantity(limit, dimension)


def _within(
    value: _Value, x: float, dimension: Dimension | None, *, low: _Bound | None = None, high: _Bound | None = None
) -> float:
    """``x`` (read from ``value``) if ``low.limit ≤ |x| ≤ high.limit``; else the error naming the bound."""
    if high is not None and abs(x) > high.limit:
        raise value.error(f"{value.shown} is {high.beyond}: at most {_shown_limit(high.limit, dimension)}")
    if low is not None and abs(x) < low.limit:
        raise value.error(f"{value.shown} is {low.beyond}: at least {_shown_limit(low.limit, dimension)}")
    return x


def _positive(value: _Value, dimension: Dimension, *, low: _Bound | None = None, high: _Bound | None = None) -> float:
    x = value.quantity(dimension)
    if x <= 0.0:
        raise value.error(f"{value.shown} must be greater than zero")
    return _within(value, x, dimension, low=low, high=high)


def _non_negative(value: _Value, dimension: Dimension, *, high: _Bound | None = None) -> float:
    x = value.quantity(dimension)
    if x < 0.0:
        raise value.error(f"{value.shown} must not be negative")
    return _within(value, x, dimension, high=high)


def _optional(mapping: _Mapping, key: str, read: Callable[[_Value], float]) -> float | None:
    value = mapping.get(key)
    return None if value is None else read(value)


def _positive_of(
    dimension: Dimension, *, low: _Bound | None = None, high: _Bound | None = None
) -> Callable[[_Value], float]:
    return lambda value: _positive(value, dimension, low=low, high=high)


def _non_negative_of(dimension: Dimension, *, high: _Bound | None = None) -> Callable[[_Value], float]:
    return lambda value: _non_negative(value, dimension, high=high)


def _after(value: _Value, x: float, earlier: _Value, x_earlier: float) -> None:
    """Require ``x`` (of ``value``) > ``x_earlier`` (of ``earlier``)."""
    if x <= x_earlier:
        message = f"{value.shown} must be deeper than {earlier.path} ({earlier.shown})"
        raise value.error(message)


def _angle_in(value: _Value, low_deg: float, high_deg: float, *, low_open: bool) -> float:
    x = value.quantity(Dimension.ANGLE)
    low = parse_quantity(low_deg, Dimension.ANGLE, where=value.path)
    high = parse_quantity(high_deg, Dimension.ANGLE, where=value.path)
    if x > high or x < low or (low_open and x == low):
        bracket = "(" if low_open else "["
        raise value.error(f"{value.shown} must lie in {bracket}{low_deg:g}°, {high_deg:g}°]")
    return x


def _name(value: _Value) -> str:
    name = value.text()
    if name != name.strip() or _BAD_NAME_CHARS.search(name):
        raise value.error(f'name {name!r} must not start or end with spaces nor contain . , or "')
    return name


#: Bounds used by several keys.
_FORCE = _Bound(limits.MAX_FORCE, "more than any rig can pull or push")
_TORQUE = _Bound(limits.MAX_TORQUE, "more than any top drive can turn")
_STIFFNESS = _Bound(limits.MAX_STIFFNESS, "stiffer than any spring")
_SOFTEST = _Bound(limits.MIN_STIFFNESS, "softer than any spring")
_DEPTH = _Bound(limits.MAX_MEASURED_DEPTH, "deeper than any well")
_SPEED = _Bound(limits.MAX_SURFACE_SPEED, "faster than any surface equipment moves")


# --- well -------------------------------------------------------------------------------------------

_WELL_COMMON_KEYS = ("shape", "depth", "hole_diameter", "fluid_density", "tortuosity")

#: Keys each well shape takes besides the common ones.
_WELL_SHAPE_KEYS: Mapping[WellShape, tuple[str, ...]] = {
    WellShape.VERTICAL: (),
    WellShape.SLANT: ("kickoff", "inclination", "build_end"),
    WellShape.L_SHAPE: ("kickoff", "build_end"),
    WellShape.S_SHAPE: ("kickoff", "build_end", "inclination", "drop_start", "drop_end"),
    WellShape.SURVEY: ("file", "stations"),
}


def _peek_shape(value: _Value) -> WellShape:
    """The well shape a mapping node names (vertical if none or unknown), before its keys are checked."""
    if isinstance(value.node, yaml.MappingNode):
        names = {shape.value for shape in WellShape}
        for key_node, value_node in value.node.value:
            if not (isinstance(key_node, yaml.ScalarNode) and isinstance(value_node, yaml.ScalarNode)):
                continue
            if key_node.value == "shape" and value_node.value in names:
                return WellShape(value_node.value)
    return WellShape.VERTICAL


class _Well(NamedTuple):
    """The well, the line its depth comes from and its ``hole_diameter`` node (for the string's checks)."""

    spec: WellSpec
    depth_line: int
    hole_value: _Value


def _well(value: _Value) -> _Well:
    """The well (shape, bounds) with a check that its path can be built (no 180° turn, station count)."""
    read = _well_spec(value)
    spec, well = read.spec, value.mapping(set(_WELL_COMMON_KEYS).union(*_WELL_SHAPE_KEYS.values()))
    tortuosity_value = well.get("tortuosity")
    if spec.tortuosity is not None and tortuosity_value is not None:
        period_value = tortuosity_value.mapping({"amplitude", "period"}).require("period")
        extent = max([spec.depth, *(station[0] for station in spec.stations)])
        spacing = min(STATION_SPACING, spec.tortuosity.period / 8.0)
        if extent / spacing > limits.MAX_SURVEY_STATIONS:
            shortest = 8.0 * extent / limits.MAX_SURVEY_STATIONS
            message = (
                f"{period_value.shown} resamples the well path every {format_quantity(spacing, Dimension.LENGTH)}: "
                f"{extent / spacing:.3g} stations, more than {limits.MAX_SURVEY_STATIONS:,}; use a period of at "
                f"least {format_quantity(shortest, Dimension.LENGTH)}"
            )
            raise period_value.error(message)
    try:
        WellPath.from_spec(spec)
    except ScenarioError as error:
        raise value.error(f"the well path cannot be built: {error}", at_key=True) from error
    return read


def _well_spec(value: _Value) -> _Well:
    all_keys = set(_WELL_COMMON_KEYS).union(*_WELL_SHAPE_KEYS.values())
    well = value.mapping(all_keys, listed=(*_WELL_COMMON_KEYS, *_WELL_SHAPE_KEYS[_peek_shape(value)]))
    shape_value = well.get("shape")
    shape = WellShape.VERTICAL if shape_value is None else shape_value.choice(WellShape)
    for key, entry in well.entries.items():
        if key not in _WELL_COMMON_KEYS and key not in _WELL_SHAPE_KEYS[shape]:
            users = [s.value for s, keys in _WELL_SHAPE_KEYS.items() if key in keys]
            message = f'not used by shape "{shape.value}" (only by {", ".join(users)})'
            raise entry.error(message, at_key=True)
    stations: tuple[_Station, ...] = ()
    depth_value = well.get("depth")
    if shape is WellShape.SURVEY:
        stations = _survey(well)
        depth = stations[-1][0] if depth_value is None else _positive(depth_value, Dimension.LENGTH, high=_DEPTH)
    else:
        depth_value = well.require("depth")
        depth = _positive(depth_value, Dimension.LENGTH, high=_DEPTH)
    tortuosity_value = well.get("tortuosity")
    hole_value = well.require("hole_diameter")
    hole = _Bound(limits.MAX_HOLE_DIAMETER, "wider than any hole")
    fluid = _Bound(limits.MAX_FLUID_DENSITY, "denser than any well fluid")
    spec = WellSpec(
        shape=shape,
        depth=depth,
        hole_diameter=_positive(hole_value, Dimension.LENGTH, high=hole),
        fluid_density=_optional(well, "fluid_density", _non_negative_of(Dimension.MASS_DENSITY, high=fluid)) or 0.0,
        stations=stations,
        tortuosity=None if tortuosity_value is None else _tortuosity(tortuosity_value),
    )
    depth_line = value.key_line if depth_value is None else depth_value.line
    if shape in (WellShape.VERTICAL, WellShape.SURVEY):
        return _Well(spec, depth_line, hole_value)
    assert depth_value is not None  # required for every shape but survey
    why = f' for shape "{shape.value}"'
    kickoff_value = well.require("kickoff", why=why)
    kickoff = _non_negative(kickoff_value, Dimension.LENGTH)
    if kickoff >= depth:
        message = f"{kickoff_value.shown} must be shallower than well.depth ({depth_value.shown})"
        raise kickoff_value.error(message)
    if shape is WellShape.SLANT:
        inclination = _angle_in(well.require("inclination", why=why), 0.0, 90.0, low_open=True)
        build_end_value = well.get("build_end")
        if build_end_value is None:
            build_end = kickoff + inclination / DEFAULT_BUILD_RATE
        else:
            build_end = _positive(build_end_value, Dimension.LENGTH, high=_DEPTH)
            _after(build_end_value, build_end, kickoff_value, kickoff)
        spec = replace(spec, kickoff=kickoff, build_end=build_end, inclination=inclination)
        return _Well(spec, depth_line, hole_value)
    ordered = ["kickoff", "build_end"] + (["drop_start", "drop_end"] if shape is WellShape.S_SHAPE else [])
    depths = {"kickoff": kickoff}
    for previous, key in itertools.pairwise(ordered):
        entry = well.require(key, why=why)
        depths[key] = _positive(entry, Dimension.LENGTH)
        _after(entry, depths[key], well.entries[previous], depths[previous])
    last = well.entries[ordered[-1]]
    if depths[ordered[-1]] > depth:
        raise last.error(f"{last.shown} must not be deeper than well.depth ({depth_value.shown})")
    spec = replace(spec, kickoff=kickoff, build_end=depths["build_end"])
    if shape is WellShape.L_SHAPE:
        return _Well(spec, depth_line, hole_value)
    inclination = _angle_in(well.require("inclination", why=why), 0.0, 90.0, low_open=True)
    spec = replace(spec, inclination=inclination, drop_start=depths["drop_start"], drop_end=depths["drop_end"])
    return _Well(spec, depth_line, hole_value)


def _tortuosity(value: _Value) -> Tortuosity:
    tortuosity = value.mapping({"amplitude", "period"})
    amplitude_value = tortuosity.require("amplitude")
    amplitude = _non_negative(amplitude_value, Dimension.ANGLE)
    _within(amplitude_value, amplitude, Dimension.ANGLE,
            high=_Bound(limits.MAX_TORTUOSITY_AMPLITUDE, "more tortuous than any hole"))  # fmt: skip
    period = _positive(tortuosity.require("period"), Dimension.LENGTH, high=_DEPTH)
    return Tortuosity(amplitude=amplitude, period=period)


_Station = tuple[float, float, float]


class _SurveyProblem(Exception):
    """A problem of a survey file, with its ``file:line:`` prefix; reported at the scenario's ``well.file``."""


def _survey(well: _Mapping) -> tuple[_Station, ...]:
    file_value, stations_value = well.get("file"), well.get("stations")
    if (file_value is None) == (stations_value is None):
        raise well.error('shape "survey" needs exactly one of "file" or "stations"')
    if stations_value is not None:
        items = stations_value.sequence(min_items=2)
        if len(items) > limits.MAX_SURVEY_STATIONS:
            raise stations_value.error(f"{len(items):,} stations, more than {limits.MAX_SURVEY_STATIONS:,}")
        stations = tuple(_station(item) for item in items)
        problem = _station_problem(stations)
        if problem is not None:
            raise items[problem[0]].error(problem[1])
        return stations
    assert file_value is not None
    path = well.value.source.base_dir / file_value.text()
    try:
        text = _read_text(path, limit=limits.MAX_SURVEY_BYTES)
    except _Unreadable as problem:
        where = f"{path}:{problem.line}" if problem.line else str(path)
        raise file_value.error(f"cannot read survey file {where!r}: {problem}") from problem
    try:
        rows = _survey_rows(text, where=path.name)
    except UnitError as error:
        raise UnitError(well.value.source.locate(file_value.line, file_value.path, str(error))) from error
    except _SurveyProblem as error:
        raise file_value.error(str(error)) from error
    stations = tuple(station for _, station in rows)
    bad = _station_problem(stations)
    if bad is not None:
        raise file_value.error(f"{path.name}:{rows[bad[0]][0]}: {bad[1]}")
    return stations


def _station(item: _Value) -> _Station:
    """``[md, inclination, azimuth]`` → (md m, inclination rad, azimuth rad); bare angles in degrees."""
    parts = item.sequence()
    if len(parts) != 3:
        raise item.error(f"expected [md, inclination, azimuth], got {len(parts)} values")
    md, inclination, azimuth = parts
    return (
        md.quantity(Dimension.LENGTH),
        inclination.quantity(Dimension.ANGLE),
        azimuth.quantity(Dimension.ANGLE),
    )


_MD, _INCLINATION, _AZIMUTH = "md", "inclination", "azimuth"
_SURVEY_DIMENSIONS: Mapping[str, Dimension] = {
    _MD: Dimension.LENGTH,
    _INCLINATION: Dimension.ANGLE,
    _AZIMUTH: Dimension.ANGLE,
}

#: Header names of the survey columns (lower case, words split at spaces, ``_``, ``-`` and ``.``)
#: and their rank: where two columns could be the md, the lower rank wins ("MD" over "Depth").
_SURVEY_NAMES: Mapping[str, tuple[str, int]] = {
    "md": (_MD, 0),
    "measured depth": (_MD, 0),
    "mdepth": (_MD, 1),
    "meas depth": (_MD, 1),
    "depth": (_MD, 2),
    "inclination": (_INCLINATION, 0),
    "inc": (_INCLINATION, 0),
    "incl": (_INCLINATION, 0),
    "inclin": (_INCLINATION, 0),
    "azimuth": (_AZIMUTH, 0),
    "azi": (_AZIMUTH, 0),
    "azim": (_AZIMUTH, 0),
    "az": (_AZIMUTH, 0),
    "azm": (_AZIMUTH, 0),
}

#: Unit words that may follow a column name without brackets ("MD ft", "Inc_deg").
_UNIT_WORDS: Mapping[Dimension, frozenset[str]] = {
    Dimension.LENGTH: frozenset({"ft", "feet", "foot", "usft", "m", "meter", "meters", "metre", "metres"}),
    Dimension.ANGLE: frozenset({"deg", "degree", "degrees", "rad", "radian", "radians", "°"}),
}

#: Bracketed words of an azimuth column that name its reference, not a unit ("Azi (grid)"): ignored.
_AZIMUTH_REFERENCES = frozenset(
    {"true", "grid", "magnetic", "tn", "gn", "mn", "true north", "grid north", "magnetic north", "north"}
)

_BRACKETED = re.compile(r"[\[(]([^\[\]()]*)[\])]")
_WORD_BREAKS = re.compile(r"[\s_\-.]+")
_CSV_NUMBER = re.compile(r"[-+]?(?:\d+\.?\d*|\.\d+)(?:[eE][-+]?\d+)?")
_DECIMAL_COMMA = re.compile(r"[-+]?\d*,\d+")

#: Separators of a survey file, tried in this order on its header row (tab, semicolon, comma).
_SEPARATORS = ("\t", ";", ",")


class _Column(NamedTuple):
    position: int  # 0-based index of the cell in a row
    cell: str
    rank: int
    units: tuple[str, ...]  # the unit texts the header gives (read once the column is chosen)


def _survey_column(cell: str, index: int) -> tuple[str, _Column] | None:
    """The survey quantity a header cell names, or None for another column."""
    units = [text.strip() for text in _BRACKETED.findall(cell)]
    words = [word for word in _WORD_BREAKS.split(_BRACKETED.sub(" ", cell).strip().lower()) if word]
    name = " ".join(words)
    if name not in _SURVEY_NAMES and len(words) >= 2:  # "MD ft", "Inc_deg"
        head, tail = " ".join(words[:-1]), words[-1]
        if head in _SURVEY_NAMES and tail in _UNIT_WORDS[_SURVEY_DIMENSIONS[_SURVEY_NAMES[head][0]]]:
            name, units = head, [*units, tail]
    if name not in _SURVEY_NAMES:
        return None
    quantity, rank = _SURVEY_NAMES[name]
    if quantity == _AZIMUTH:
        units = [unit for unit in units if unit.lower() not in _AZIMUTH_REFERENCES]
    return quantity, _Column(position=index, cell=cell.strip(), rank=rank, units=tuple(units))


def _column_scale(quantity: str, column: _Column, *, where: str) -> float:
    """SI per unit of a chosen column: its unit, else metres for md and degrees for the angles."""
    dimension = _SURVEY_DIMENSIONS[quantity]
    if len(column.units) > 1:
        raise _SurveyProblem(f"{where}: column {column.cell!r} gives more than one unit ({', '.join(column.units)})")
    unit = column.units[0].replace("°", "deg") if column.units and column.units[0] else None
    cell_where = f"{where}: column {column.cell!r}"
    if unit is None:
        return 1.0 if dimension is Dimension.LENGTH else parse_quantity(1.0, dimension, where=cell_where)
    return parse_quantity(f"1 {unit}", dimension, where=cell_where)


def _survey_columns(header: Sequence[str], *, where: str) -> dict[str, tuple[int, float]]:
    """(cell index, SI per unit) of the md, inclination and azimuth columns of a header row, each the
    best-ranked cell naming it (only the chosen cells' units are read: "MD, Depth (TVD)" is fine)."""
    columns: dict[str, _Column] = {}
    for index, cell in enumerate(header):
        found = _survey_column(cell, index)
        if found is None:
            continue
        quantity, column = found
        held = columns.get(quantity)
        if held is not None and held.rank == column.rank:
            raise _SurveyProblem(f"{where}: columns {held.cell!r} and {column.cell!r} both look like the {quantity}")
        if held is None or column.rank < held.rank:
            columns[quantity] = column
    missing = [quantity for quantity in _SURVEY_DIMENSIONS if quantity not in columns]
    if missing:
        found_cells = ", ".join(repr(cell.strip()) for cell in header) or "none"
        raise _SurveyProblem(
            f"{where}: header row lacks column {', '.join(missing)} (found columns {found_cells}); "
            'name them e.g. "MD (ft), Inc (deg), Azi (deg)" or "md [m], inclination, azimuth" (docs/survey.md)'
        )
    return {
        quantity: (columns[quantity].position, _column_scale(quantity, columns[quantity], where=where))
        for quantity in _SURVEY_DIMENSIONS
    }


def _split_row(line: str, separator: str, *, where: str) -> list[str]:
    try:
        return next(csv.reader([line], delimiter=separator))
    except (csv.Error, StopIteration) as error:
        raise _SurveyProblem(f"{where}: cannot split the row: {error}") from error


def _survey_number(cell: str, separator: str) -> float | None:
    """The number in a cell (a decimal comma is read when the separator is not a comma), None if none."""
    text = cell.strip()
    if separator != "," and _DECIMAL_COMMA.fullmatch(text):
        text = text.replace(",", ".")
    if not _CSV_NUMBER.fullmatch(text):
        return None
    return float(text)


def _survey_rows(text: str, *, where: str) -> list[tuple[int, _Station]]:
    """Rows of a survey file (format in docs/survey.md) as (line, (md m, inc rad, azi rad))."""
    lines = [
        (number, line)
        for number, line in enumerate(text.removeprefix("\ufeff").splitlines(), start=1)
        if line.strip() and not line.lstrip().startswith("#")
    ]
    if not lines:
        raise _SurveyProblem(f"{where}: empty survey file")
    header_number, header_line = lines[0]
    separator = next((s for s in _SEPARATORS if s in header_line), ",")
    header = _split_row(header_line, separator, where=f"{where}:{header_number}")
    columns = _survey_columns(header, where=f"{where}:{header_number}")
    if len(lines) == 1:
        message = f"{where}:{header_number}: the header row is followed by no stations; a survey needs at least two"
        raise _SurveyProblem(message)
    if len(lines) - 1 > limits.MAX_SURVEY_STATIONS:
        raise _SurveyProblem(f"{where}: {len(lines) - 1:,} stations, more than {limits.MAX_SURVEY_STATIONS:,}")
    rows = []
    for number, line in lines[1:]:
        cells = _split_row(line, separator, where=f"{where}:{number}")
        values = []
        for quantity, (position, scale) in columns.items():
            cell = cells[position].strip() if position < len(cells) else ""
            x = _survey_number(cell, separator)
            if x is None:
                raise _SurveyProblem(f"{where}:{number}: {quantity} {_shorten(cell)!r} is not a number")
            if not math.isfinite(x * scale):
                raise _SurveyProblem(f"{where}:{number}: {quantity} {_shorten(cell)!r} is not a finite number")
            values.append(x * scale)
        by_name = dict(zip(columns, values, strict=True))
        rows.append((number, (by_name[_MD], by_name[_INCLINATION], by_name[_AZIMUTH])))
    return rows


def _station_problem(stations: tuple[_Station, ...]) -> tuple[int, str] | None:
    """(index, what is wrong) of the first bad survey station (md m, inc rad, azi rad), or None."""
    if len(stations) < 2:
        return max(0, len(stations) - 1), f"a survey needs at least two stations, got {len(stations)}"
    upside_down = parse_quantity(180, Dimension.ANGLE, where="survey")
    full_turn = parse_quantity(360, Dimension.ANGLE, where="survey")
    previous_md = -math.inf
    for index, (md, inclination, azimuth) in enumerate(stations):
        if md < 0.0:
            return index, f"station md {format_quantity(md, Dimension.LENGTH)} is negative"
        if md > limits.MAX_MEASURED_DEPTH:
            shown = format_quantity(limits.MAX_MEASURED_DEPTH, Dimension.LENGTH)
            return index, f"station md {format_quantity(md, Dimension.LENGTH)} is deeper than any well: at most {shown}"
        if md <= previous_md:
            shown = format_quantity(md, Dimension.LENGTH)
            return index, f"station md {shown} is not deeper than the station before it"
        if not 0.0 <= inclination <= upside_down:
            return index, "inclination must lie in [0°, 180°]"
        if not -full_turn <= azimuth <= full_turn:
            return index, "azimuth must lie in [-360°, 360°]"
        previous_md = md
    rows = np.array(stations, dtype=np.float64)
    tangents = unit_tangent(rows[:, 1], rows[:, 2])
    turns = dogleg(tangents[:-1], tangents[1:])
    back = np.flatnonzero(turns > math.pi - 1e-6)
    if back.size:
        return int(back[0]) + 1, "the path turns back on itself from the station before (a 180° dogleg)"
    return None


# --- string -----------------------------------------------------------------------------------------

_TUBE_KEYS = ("name", "length", "od", "id", "weight", "material")

#: Keys of each string item kind.
_SECTION_KEYS: Mapping[SectionKind, tuple[str, ...]] = {
    SectionKind.CABLE: ("name", "length", "diameter", "weight", "stretch"),
    SectionKind.PIPE: (*_TUBE_KEYS, "makeup_torque"),
    SectionKind.TOOL: _TUBE_KEYS,
    SectionKind.FISH: _TUBE_KEYS,
    SectionKind.JAR: (*_TUBE_KEYS, "stroke", "up_release", "down_release"),
    SectionKind.ACCELERATOR: (*_TUBE_KEYS, "stroke", "stiffness"),
}


class _Hole(NamedTuple):
    """The hole diameter (m) and its node, for the check that every item fits."""

    diameter: float
    value: _Value


def _string(value: _Value, hole: _Hole) -> tuple[tuple[Section, _Value | None], ...]:
    """The string's sections, top to bottom, each with its ``name`` node (for messages) if named."""
    sections = []
    kinds = [kind.value for kind in SectionKind]
    for item in value.sequence(min_items=1):
        example = "- pipe: {length: ..., od: ..., id: ...}"
        one_of = f"each item is one of {' | '.join(kinds)} with its keys, e.g. {example}"
        if not isinstance(item.node, yaml.MappingNode) or len(item.node.value) != 1:
            raise item.error(one_of)
        key_node, _ = item.node.value[0]
        if not isinstance(key_node, yaml.ScalarNode):
            raise item.error(one_of)
        kind_name = str(key_node.value)
        if kind_name not in kinds:
            message = f'unknown item "{_shorten(kind_name)}"{_suggestion(kind_name, kinds)}; items: {", ".join(kinds)}'
            raise item.error(message)
        kind = SectionKind(kind_name)
        entry = item.mapping({kind_name}).require(kind_name)
        section = entry.mapping(_SECTION_KEYS[kind])
        sections.append((_section(kind, section, hole), section.get("name")))
    return tuple(sections)


def _area(diameter: float) -> float:
    """π·d²/4."""
    return math.pi / 4.0 * diameter**2


def _check_density(value: _Value, weight_per_length: float, *, solid: float, tube: float, what: str) -> None:
    """The weight per length (N/m) of ``value`` must make ``what`` no denser than osmium over its solid
    cross-section ``solid`` (m²) and no lighter than :data:`~athena_ros.limits.MIN_MATERIAL_DENSITY` over
    its tube cross-section ``tube`` (m²)."""
    density = weight_per_length / GRAVITY
    if density > limits.MAX_MATERIAL_DENSITY * solid:
        shown = format_quantity(density / solid, Dimension.DENSITY)
        limit = format_quantity(limits.MAX_MATERIAL_DENSITY, Dimension.DENSITY)
        raise value.error(f"{value.shown} makes the {what} denser than any material ({shown}; at most {limit})")
    if density < limits.MIN_MATERIAL_DENSITY * tube:
        shown = format_quantity(density / tube, Dimension.DENSITY)
        limit = format_quantity(limits.MIN_MATERIAL_DENSITY, Dimension.DENSITY)
        raise value.error(f"{value.shown} makes the {what} lighter than any material ({shown}; at least {limit})")


def _diameter(value: _Value, hole: _Hole) -> float:
    """A cable diameter or an OD: at least :data:`~athena_ros.limits.MIN_DIAMETER`, smaller than the hole."""
    x = _positive(value, Dimension.LENGTH, low=_Bound(limits.MIN_DIAMETER, "thinner than any string item"))
    if x >= hole.diameter:
        message = (
            f"{value.shown} is not smaller than the hole: {hole.value.path} is {hole.value.shown} "
            f"(line {hole.value.line})"
        )
        raise value.error(message)
    return x


_LENGTH = _Bound(limits.MIN_SECTION_LENGTH, "shorter than any string item")


def _section(kind: SectionKind, item: _Mapping, hole: _Hole) -> Section:
    name_value = item.get("name")
    name = None if name_value is None else _name(name_value)
    length = _positive(item.require("length"), Dimension.LENGTH, low=_LENGTH, high=_DEPTH)
    if kind is SectionKind.CABLE:
        diameter = _diameter(item.require("diameter"), hole)
        weight_value, stretch_value = item.require("weight"), item.require("stretch")
        weight_per_length = _positive(weight_value, Dimension.WEIGHT_PER_LENGTH)
        _check_density(weight_value, weight_per_length, solid=_area(diameter), tube=_area(diameter), what="cable")
        stretch = _positive(stretch_value, Dimension.STRETCH)
        _check_modulus(stretch_value, 1.0 / (stretch * _area(diameter)), what="the cable's equivalent modulus")
        return Section(
            kind=kind,
            name=name,
            length=length,
            od=diameter,
            weight_per_length=weight_per_length,
            stretch=stretch,
        )
    od_value = item.require("od")
    od = _diameter(od_value, hole)
    id_value = item.require("id") if kind is SectionKind.PIPE else item.get("id")
    inner = 0.0 if id_value is None else _non_negative(id_value, Dimension.LENGTH)
    if id_value is not None and inner >= od:
        raise id_value.error(f"{id_value.shown} must be smaller than od ({od_value.shown})")
    if id_value is not None and inner > 0.0 and (od - inner) / 2.0 < limits.MIN_WALL_THICKNESS:
        wall, least = (format_quantity(x, Dimension.LENGTH) for x in ((od - inner) / 2.0, limits.MIN_WALL_THICKNESS))
        raise id_value.error(f"{id_value.shown} leaves a wall of {wall}, thinner than any tube (at least {least})")
    solid, tube = _area(od), _area(od) - _area(inner)
    material_value = item.get("material")
    material = STEEL if material_value is None else _material(material_value)
    if kind is SectionKind.PIPE:
        per_length_value = item.get("weight")
        per_length = None
        if per_length_value is not None:
            per_length = _positive(per_length_value, Dimension.WEIGHT_PER_LENGTH)
            _check_density(per_length_value, per_length, solid=solid, tube=tube, what="pipe")
        return Section(
            kind=kind,
            name=name,
            length=length,
            od=od,
            id=inner,
            material=material,
            weight_per_length=per_length,
            makeup_torque=_optional(item, "makeup_torque", _positive_of(Dimension.TORQUE, high=_TORQUE)),
        )
    item_weight_value = item.get("weight")
    weight = None
    if item_weight_value is not None:
        weight = _positive(item_weight_value, Dimension.FORCE_WEIGHT)
        _check_density(item_weight_value, weight / length, solid=solid, tube=tube, what=kind.value)
    if kind is SectionKind.JAR:
        up_release = _optional(item, "up_release", _positive_of(Dimension.FORCE, high=_FORCE))
        down_release = _optional(item, "down_release", _positive_of(Dimension.FORCE, high=_FORCE))
        if up_release is None and down_release is None:
            raise item.error('a jar needs "up_release", "down_release" or both')
        return Section(
            kind=kind,
            name=name,
            length=length,
            od=od,
            id=inner,
            material=material,
            weight=weight,
            stroke=_positive(item.require("stroke"), Dimension.LENGTH, high=_DEPTH),
            up_release=up_release,
            down_release=down_release,
        )
    if kind is SectionKind.ACCELERATOR:
        return Section(
            kind=kind,
            name=name,
            length=length,
            od=od,
            id=inner,
            material=material,
            weight=weight,
            stroke=_positive(item.require("stroke"), Dimension.LENGTH, high=_DEPTH),
            stiffness=_positive(item.require("stiffness"), Dimension.STIFFNESS, low=_SOFTEST, high=_STIFFNESS),
        )
    return Section(kind=kind, name=name, length=length, od=od, id=inner, material=material, weight=weight)


def _check_modulus(value: _Value, modulus: float, *, what: str) -> float:
    """A Young's modulus (Pa) within those of real materials (:mod:`athena_ros.limits`)."""
    low, high = limits.MIN_YOUNGS_MODULUS, limits.MAX_YOUNGS_MODULUS
    if not low <= modulus <= high:
        shown = format_quantity(modulus, Dimension.PRESSURE)
        bounds = f"{format_quantity(low, Dimension.PRESSURE)} to {format_quantity(high, Dimension.PRESSURE)}"
        raise value.error(f"{value.shown} makes {what} {shown}, outside any material's ({bounds})")
    return modulus


def _material(value: _Value) -> Material:
    if isinstance(value.node, yaml.ScalarNode):
        if value.scalar() == "steel":
            return STEEL
        raise value.error(f'unknown material {value.shown}; write "steel" or a mapping {{E, nu, density}}')
    material = value.mapping({"E", "nu", "density"})
    nu_value = material.require("nu")
    nu = nu_value.number()
    if not 0.0 <= nu < 0.5:
        raise nu_value.error(f"Poisson's ratio {nu_value.shown} must lie in [0, 0.5)")
    modulus_value = material.require("E")
    density_bounds = {
        "low": _Bound(limits.MIN_MATERIAL_DENSITY, "lighter than any string material"),
        "high": _Bound(limits.MAX_MATERIAL_DENSITY, "denser than any material"),
    }
    return Material(
        youngs_modulus=_check_modulus(modulus_value, _positive(modulus_value, Dimension.PRESSURE), what="E"),
        poisson_ratio=nu,
        density=_positive(material.require("density"), Dimension.DENSITY, **density_bounds),
    )


# --- bottom, surface, friction, damping, solver, probes ---------------------------------------------


def _bottom(value: _Value, *, depth: float, string_length: float) -> BottomSpec:
    bottom = value.mapping({"condition", "release_force", "stiffness", "bit_torque", "bit_stick", "at_depth"})
    condition_value = bottom.get("condition")
    condition = BottomCondition.FREE if condition_value is None else condition_value.choice(BottomCondition)
    why = f' for condition "{condition.value}"'
    at_value = bottom.get("at_depth")
    at_depth = None
    if at_value is not None:
        if condition is not BottomCondition.STUCK:
            raise at_value.error(f'a landing depth needs condition "stuck" (the tool becomes stuck where it '
                                 f'lands), not "{condition.value}"')
        at_depth = _positive(at_value, Dimension.LENGTH, high=_DEPTH)
        if at_depth > depth:
            raise at_value.error(f"{at_value.shown} is deeper than well.depth "
                                 f"({format_quantity(depth, Dimension.LENGTH)})")
        if at_depth < string_length * (1.0 - 1e-12):
            raise at_value.error(f"{at_value.shown} is shallower than the bottom of the string at t = 0 "
                                 f"({format_quantity(string_length, Dimension.LENGTH)}): it can only land deeper")
    if condition is BottomCondition.STUCK_UNTIL:
        bottom.require("release_force", why=why)
    if condition is BottomCondition.SPRING:
        bottom.require("stiffness", why=why)
    stick_value = bottom.get("bit_stick")
    bit_stick = None
    if stick_value is not None:
        stick = stick_value.mapping({"at", "release_at"})
        at = _non_negative(stick.require("at"), Dimension.TIME)
        release_value = stick.get("release_at")
        release_at = None
        if release_value is not None and not release_value.is_null():
            release_at = release_value.quantity(Dimension.TIME)
            if release_at <= at:
                raise release_value.error(f"{release_value.shown} must be after bit_stick.at")
        bit_stick = BitStick(at=at, release_at=release_at)
    return BottomSpec(
        condition=condition,
        release_force=_optional(bottom, "release_force", _positive_of(Dimension.FORCE, high=_FORCE)),
        stiffness=_optional(bottom, "stiffness", _positive_of(Dimension.STIFFNESS, low=_SOFTEST, high=_STIFFNESS)),
        bit_torque=_optional(bottom, "bit_torque", _non_negative_of(Dimension.TORQUE, high=_TORQUE)),
        bit_stick=bit_stick,
        at_depth=at_depth,
    )


def _profile(value: _Value, read: Callable[[_Value], float]) -> tuple[Profile, tuple[_Value, ...]]:
    """``[[t, y], ...]`` with strictly increasing t (s) and y read by ``read``, and the y nodes."""
    points: list[tuple[float, float]] = []
    nodes: list[_Value] = []
    items = value.sequence(min_items=1)
    if len(items) > limits.MAX_PROFILE_POINTS:
        raise value.error(f"{len(items):,} points, more than {limits.MAX_PROFILE_POINTS:,}", at_key=True)
    for item in items:
        pair = item.sequence()
        if len(pair) != 2:
            raise item.error(f"expected a [time, value] pair, got {len(pair)} values")
        t = pair[0].quantity(Dimension.TIME)
        if points and t <= points[-1][0]:
            raise pair[0].error(f"{pair[0].shown} must be after the previous time (times strictly increase)")
        points.append((t, read(pair[1])))
        nodes.append(pair[1])
    return tuple(points), tuple(nodes)


def _check_rates(profile: Profile, nodes: tuple[_Value, ...], *, limit: float, what: str, unit: Dimension) -> None:
    """Every slope |Δy/Δt| of ``profile`` at most ``limit`` (the speed of a position profile); the error
    points at the value that ends the steep segment.

    A velocity profile's slope (an acceleration) is not bounded: a step, or a ramp of a few ms, is the
    usual idealisation of a pick-up (``two_pipe_pickup_stuck_bit.yaml``), and a profile that starts
    non-zero at t = 0 is a step from rest anyway.  :data:`~athena_ros.limits.MAX_SURFACE_ACCELERATION`
    is for live readings, where such a jump is a glitch of the depth counter."""
    for (t0, y0), (t1, y1), node in zip(profile[:-1], profile[1:], nodes[1:], strict=True):
        rate = abs(y1 - y0) / (t1 - t0)
        if rate > limit:
            change = format_quantity(abs(y1 - y0), unit)
            message = f"{node.shown} changes by {change} in {t1 - t0:g} s: {what}"
            raise node.error(message)


def _surface_speed(value: _Value) -> float:
    return _within(value, value.quantity(Dimension.VELOCITY), Dimension.VELOCITY, high=_SPEED)


def _surface_position(value: _Value) -> float:
    return _within(value, value.quantity(Dimension.LENGTH), Dimension.LENGTH, high=_DEPTH)


def _surface(value: _Value, *, live: bool) -> SurfaceSpec:
    surface = value.mapping({"motion", "rotation"})
    velocity = position = rotary_speed = torque_limit = None
    motion_value = surface.get("motion")
    if motion_value is not None:
        motion = motion_value.mapping({"velocity", "position"})
        velocity_value, position_value = motion.get("velocity"), motion.get("position")
        if (velocity_value is None) == (position_value is None):
            raise motion.error('needs exactly one of "velocity" or "position"')
        if velocity_value is not None:
            velocity, _ = _profile(velocity_value, _surface_speed)
        if position_value is not None:
            position, nodes = _profile(position_value, _surface_position)
            fastest = format_quantity(limits.MAX_SURFACE_SPEED, Dimension.VELOCITY)
            what = f"a speed beyond any surface equipment (at most {fastest})"
            _check_rates(position, nodes, limit=limits.MAX_SURFACE_SPEED, what=what, unit=Dimension.LENGTH)
        if live:
            velocity = position = None
    rotation_value = surface.get("rotation")
    if rotation_value is not None:
        rotation = rotation_value.mapping({"rpm", "torque_limit"})
        rotary_speed, _ = _profile(rotation.require("rpm"), _rpm)
        torque_limit = _optional(rotation, "torque_limit", _positive_of(Dimension.TORQUE, high=_TORQUE))
    return SurfaceSpec(velocity=velocity, position=position, rotary_speed=rotary_speed, torque_limit=torque_limit)


def _rpm(value: _Value) -> float:
    """A bare RPM number → rad/s (ω = 2π·n/60, via :mod:`athena_ros.units`)."""
    omega = value.number() * rpm_to_rad_per_s
    if abs(omega) > limits.MAX_ROTARY_SPEED:
        fastest = limits.MAX_ROTARY_SPEED / rpm_to_rad_per_s
        raise value.error(f"{value.shown} RPM is faster than any top drive turns: at most {fastest:g} RPM")
    return omega


_FRICTION = _Bound(limits.MAX_FRICTION, "more than any friction coefficient")


def _coefficient(value: _Value) -> float:
    """A friction coefficient: a plain number in [0, 1.5]."""
    mu = _within(value, value.number(), None, high=_FRICTION)
    if mu < 0.0:
        raise value.error(f"{value.shown} must not be negative")
    return mu


def _static(mapping: _Mapping, dynamic: float, dynamic_value: _Value) -> tuple[float | None, float | None]:
    """(μ_s, its factor over μ_d) from ``static`` or ``static_factor`` of ``mapping``; (None, None) without."""
    static_value, factor_value = mapping.get("static"), mapping.get("static_factor")
    if static_value is not None and factor_value is not None:
        raise factor_value.error('give "static" or "static_factor", not both', at_key=True)
    if static_value is not None:
        static = static_value.number()
        if static < dynamic:
            message = (
                f"{static_value.shown} is less than {dynamic_value.path} ({dynamic_value.shown}); "
                "static friction must be at least the dynamic one"
            )
            raise static_value.error(message)
        _within(static_value, static, None, high=_FRICTION)
        return static, (static / dynamic if dynamic > 0.0 else (1.0 if static == 0.0 else None))
    if factor_value is not None:
        factor = factor_value.number()
        if factor < 1.0:
            raise factor_value.error(f"{factor_value.shown} must be at least 1 (static ≥ dynamic friction)")
        static = factor * dynamic
        if static > limits.MAX_FRICTION:
            message = f"{factor_value.shown} makes the static friction {static:g}, {_FRICTION.beyond}: at most 1.5"
            raise factor_value.error(message)
        return static, factor
    return None, None


def _friction(value: _Value, *, depth: float, depth_line: int) -> FrictionSpec:
    friction = value.mapping({"dynamic", "static", "static_factor", "sticking_velocity", "intervals"})
    dynamic_value = friction.require("dynamic")
    dynamic = _coefficient(dynamic_value)
    static, factor = _static(friction, dynamic, dynamic_value)
    intervals_value = friction.get("intervals")
    intervals: tuple[FrictionInterval, ...] = ()
    if intervals_value is not None:
        intervals = _friction_intervals(intervals_value, static=static, factor=factor, depth=depth,
                                        depth_line=depth_line)
    sticking_value = friction.get("sticking_velocity")
    if sticking_value is None:
        return FrictionSpec(dynamic=dynamic, static=static, intervals=intervals)
    sticking_velocity = _positive(sticking_value, Dimension.VELOCITY, high=_SPEED)
    return FrictionSpec(dynamic=dynamic, static=static, sticking_velocity=sticking_velocity, intervals=intervals)


def _friction_intervals(
    value: _Value, *, static: float | None, factor: float | None, depth: float, depth_line: int
) -> tuple[FrictionInterval, ...]:
    """``friction.intervals``: by md in the hole, ascending, not overlapping, within [0, well.depth].

    ``from`` omitted: the end of the interval before (0 for the first); ``to`` omitted: well.depth.
    Without ``static``/``static_factor`` an interval takes the default's factor (``static_factor``, or
    ``static / dynamic``) times its own μ_d, or no stick-slip where the default has none.
    """
    items = value.sequence()
    if len(items) > limits.MAX_FRICTION_INTERVALS:
        message = f"{len(items):,} friction intervals, more than {limits.MAX_FRICTION_INTERVALS:,}"
        raise value.error(message, at_key=True)
    hole = format_quantity(depth, Dimension.LENGTH)
    intervals: list[FrictionInterval] = []
    for item in items:
        interval = item.mapping({"from", "to", "dynamic", "static", "static_factor", "name"})
        start_value, end_value = interval.get("from"), interval.get("to")
        top = intervals[-1].end if intervals else 0.0
        start = top if start_value is None else _non_negative(start_value, Dimension.LENGTH)
        if start_value is not None and start < top:
            raise start_value.error(
                f"{start_value.shown} overlaps the interval before (it ends at {format_quantity(top, Dimension.LENGTH)}; "
                "intervals in order of depth)"
            )
        if start >= depth:
            where = start_value if start_value is not None else item
            shown = start_value.shown if start_value is not None else f"from {format_quantity(start, Dimension.LENGTH)}"
            raise where.error(f"{shown} is not above well.depth ({hole}, line {depth_line}): the interval is not in the hole")
        end = depth if end_value is None else end_value.quantity(Dimension.LENGTH)
        if end_value is not None and end <= start:
            raise end_value.error(f"{end_value.shown} must be deeper than from ({format_quantity(start, Dimension.LENGTH)})")
        if end_value is not None and end > depth * (1.0 + 1e-12):
            raise end_value.error(f"{end_value.shown} is deeper than well.depth ({hole}, line {depth_line})")
        dynamic_value = interval.require("dynamic")
        dynamic = _coefficient(dynamic_value)
        own_static, _ = _static(interval, dynamic, dynamic_value)
        if own_static is None and static is not None:
            if factor is None:
                raise interval.error(
                    'give "static" or "static_factor": the default\'s static/dynamic ratio is undefined '
                    "with friction.dynamic 0"
                )
            own_static = factor * dynamic
            if own_static > limits.MAX_FRICTION:
                raise dynamic_value.error(
                    f"{dynamic_value.shown} makes the static friction {own_static:g} (the default's factor "
                    f"{factor:g}), {_FRICTION.beyond}: at most 1.5; give this interval its own \"static\""
                )
        name_value = interval.get("name")
        # One that reaches well.depth runs on to ∞: a node's share may end a rounding error below TD.
        intervals.append(FrictionInterval(
            start=start, end=math.inf if end >= depth else end, dynamic=dynamic, static=own_static,
            name=None if name_value is None else _name(name_value),
        ))
    return tuple(intervals)


def _damping(value: _Value) -> DampingSpec:
    damping = value.mapping({"viscous", "stiffness_proportional"})
    viscous = _Bound(limits.MAX_VISCOUS_DAMPING, "more than any fluid's drag")
    beta = _Bound(limits.MAX_STIFFNESS_DAMPING, "more than an overdamped string needs")
    return DampingSpec(
        viscous=_optional(damping, "viscous", _non_negative_of(Dimension.DAMPING, high=viscous)) or 0.0,
        stiffness_proportional=_optional(
            damping, "stiffness_proportional", _non_negative_of(Dimension.TIME, high=beta)
        ) or 0.0,
    )


_DT = _Bound(limits.MIN_TIME_STEP, "shorter than the smallest time step")


def _node_count(string: tuple[Section, ...], element_length: float) -> float:
    """Nodes of the mesh of :func:`athena_ros.model.mesh.build_mesh` (as a float: it may be huge)."""
    elements = 0.0
    for section in string:
        if section.kind in (SectionKind.JAR, SectionKind.ACCELERATOR):
            elements += 1.0
        else:
            elements += max(1.0, math.ceil(min(section.length / element_length - 1e-6, 1e18)))
    return elements + 1.0


def _solver(value: _Value, *, live: bool, string: tuple[Section, ...]) -> SolverSpec:
    keys = {
        "element_length",
        "dt",
        "scheme",
        "duration",
        "refine",
        "output_interval",
        "tolerance",
        "max_iterations",
    }
    solver = value.mapping(keys)
    element_value = solver.require("element_length")
    element_length = _positive(element_value, Dimension.LENGTH, low=_LENGTH)
    nodes = _node_count(string, element_length)
    if nodes > limits.MAX_NODES:
        length = sum(section.length for section in string)
        shortest = length / (limits.MAX_NODES - 1 - len(string)) * 1.001
        message = (
            f"{element_value.shown} meshes the string ({format_quantity(length, Dimension.LENGTH)}) into "
            f"{nodes:.3g} nodes, more than {limits.MAX_NODES:,}; use an element length of at least "
            f"{format_quantity(shortest, Dimension.LENGTH)}"
        )
        raise element_value.error(message)
    dt_value = solver.require("dt")
    dt = _positive(dt_value, Dimension.TIME, low=_DT)
    duration_value = solver.get("duration") if live else solver.require("duration")
    duration = math.inf if duration_value is None else _positive(duration_value, Dimension.TIME)
    if duration_value is not None and dt > duration:
        raise dt_value.error(f"{dt_value.shown} is longer than solver.duration ({duration_value.shown})")
    scheme_value = solver.get("scheme")
    scheme = SchemeName.SIMPLE if scheme_value is None else scheme_value.choice(SchemeName)
    refine_value = solver.get("refine")
    refine = () if refine_value is None else _refine(refine_value, duration, dt=dt)
    if not live:
        _check_steps(dt_value, duration / dt, refine, refine_value)
    interval_value = solver.get("output_interval")
    output_interval = DEFAULT_OUTPUT_STEPS * dt
    if interval_value is not None:
        output_interval = _positive(interval_value, Dimension.TIME)
        if output_interval < dt:
            message = f"{interval_value.shown} is shorter than solver.dt ({dt_value.shown}): sample at least every step"
            raise interval_value.error(message)
    if not live:
        samples = duration / output_interval + 2.0
        if samples * nodes > limits.MAX_OUTPUT_VALUES:
            longest = format_quantity(duration * nodes / (limits.MAX_OUTPUT_VALUES - 2 * nodes), Dimension.TIME)
            message = (
                f"{samples:.3g} output samples of {nodes:.0f} nodes would keep {samples * nodes:.3g} values, "
                f"more than {limits.MAX_OUTPUT_VALUES:.3g}; use an output interval of at least {longest}"
            )
            raise (dt_value.error(message) if interval_value is None else interval_value.error(message))
    extra: dict[str, float | int] = {}
    tolerance_value = solver.get("tolerance")
    if tolerance_value is not None:
        extra["tolerance"] = tolerance_value.number()
        if extra["tolerance"] <= 0.0:
            raise tolerance_value.error(f"{tolerance_value.shown} must be greater than zero")
    iterations_value = solver.get("max_iterations")
    if iterations_value is not None:
        extra["max_iterations"] = iterations_value.integer()
        if extra["max_iterations"] < 1:
            raise iterations_value.error(f"{iterations_value.shown} must be at least 1")
        if extra["max_iterations"] > limits.MAX_ITERATIONS:
            raise iterations_value.error(f"{iterations_value.shown} is more than {limits.MAX_ITERATIONS} iterations")
    return SolverSpec(
        element_length=element_length,
        dt=dt,
        duration=math.inf if live else duration,
        scheme=scheme,
        refine=refine,
        output_interval=output_interval,
        tolerance=float(extra.get("tolerance", SolverSpec.tolerance)),
        max_iterations=int(extra.get("max_iterations", SolverSpec.max_iterations)),
    )


def _check_steps(
    dt_value: _Value, base_steps: float, refine: tuple[RefineWindow, ...], refine_value: _Value | None
) -> None:
    """The run's step count (duration/dt plus each refine window's extra steps) within :data:`MAX_STEPS`."""
    steps = base_steps
    culprit = dt_value
    windows = [] if refine_value is None else refine_value.sequence()
    for window, item in zip(refine, windows, strict=True):
        steps += (window.end - window.start) / window.dt
        if steps > limits.MAX_STEPS:
            culprit = item.mapping({"from", "to", "dt"}).require("dt")
            break
    if steps > limits.MAX_STEPS:
        message = f"{culprit.shown} makes the run {steps:.3g} steps, more than {limits.MAX_STEPS:.3g}"
        raise culprit.error(message)


def _refine(value: _Value, duration: float, *, dt: float) -> tuple[RefineWindow, ...]:
    windows: list[RefineWindow] = []
    items = value.sequence()
    if len(items) > limits.MAX_REFINE_WINDOWS:
        raise value.error(f"{len(items):,} refine windows, more than {limits.MAX_REFINE_WINDOWS:,}", at_key=True)
    for item in items:
        window = item.mapping({"from", "to", "dt"})
        start_value, end_value = window.require("from"), window.require("to")
        start = _non_negative(start_value, Dimension.TIME)
        end = end_value.quantity(Dimension.TIME)
        if end <= start:
            raise end_value.error(f"{end_value.shown} must be after from ({start_value.shown})")
        if end > duration:
            raise end_value.error(f"{end_value.shown} is past solver.duration")
        if windows and start < windows[-1].end:
            raise start_value.error(f"{start_value.shown} overlaps the window before (windows in time order)")
        dt_value = window.require("dt")
        window_dt = _positive(dt_value, Dimension.TIME, low=_DT)
        if window_dt > dt:
            raise dt_value.error(f"{dt_value.shown} is larger than solver.dt: a refine window only makes steps smaller")
        windows.append(RefineWindow(start=start, end=end, dt=window_dt))
    return tuple(windows)


def _probes(value: _Value, td: float) -> tuple[tuple[Probe, _Value], ...]:
    """The ``md`` probes: fixed depths in the hole (scenario.md), anywhere down to TD (empty while no
    string is at their depth)."""
    probes = []
    items = value.sequence()
    if len(items) > limits.MAX_PROBES:
        raise value.error(f"{len(items):,} probes, more than {limits.MAX_PROBES:,}", at_key=True)
    for item in items:
        probe = item.mapping({"name", "md"})
        name = _name(probe.require("name"))
        md_value = probe.require("md")
        md = _non_negative(md_value, Dimension.LENGTH)
        if md > td * (1.0 + 1e-12):
            shown = format_quantity(td, Dimension.LENGTH)
            raise md_value.error(f"{md_value.shown} is below TD (well.depth {shown})")
        probes.append((Probe(name=name, md=md), probe.require("name")))
    return tuple(probes)


def _check_names(sections: tuple[tuple[Section, _Value | None], ...], probes: tuple[tuple[Probe, _Value], ...]) -> None:
    """Section and probe names are unique and not a built-in probe (scenario.md: each names a probe)."""
    seen: dict[str, int] = {}
    named = [(s.name, v) for s, v in sections if s.name is not None and v is not None]
    named += [(p.name, v) for p, v in probes]
    for name, value in named:
        if name in RESERVED_PROBE_NAMES:
            raise value.error(f'"{name}" is a built-in probe name; choose another')
        if name in seen:
            raise value.error(f'duplicate name "{name}" (already used at line {seen[name]})')
        seen[name] = value.line


# --- the file and its YAML --------------------------------------------------------------------------

_TOP_KEYS = (
    "name",
    "well",
    "string",
    "bottom",
    "surface",
    "friction",
    "damping",
    "initial",
    "solver",
    "probes",
)


class _Unreadable(Exception):
    """A file that is not a readable, regular, small enough UTF-8 text (``line`` where known)."""

    def __init__(self, message: str, line: int | None = None) -> None:
        super().__init__(message)
        self.line = line


def _file_kind(mode: int) -> str:
    kinds = (
        (stat.S_ISDIR, "a directory"),
        (stat.S_ISFIFO, "a FIFO (named pipe)"),
        (stat.S_ISCHR, "a character device"),
        (stat.S_ISBLK, "a block device"),
        (stat.S_ISSOCK, "a socket"),
    )
    return next((text for test, text in kinds if test(mode)), "not a regular file")


def _read_text(path: Path, *, limit: int) -> str:
    """The text of the regular file ``path`` (UTF-8, a BOM dropped) of at most ``limit`` bytes.

    Devices, FIFOs, sockets and folders are refused from ``stat`` before any open; the open itself
    is non-blocking and checked again with ``fstat`` (the path may change in between), and at most
    ``limit + 1`` bytes are read, so nothing here can hang or fill the memory.
    """
    try:
        info = os.stat(path)
    except FileNotFoundError as error:
        raise _Unreadable("no such file") from error
    except (OSError, ValueError) as error:
        raise _Unreadable(str(getattr(error, "strerror", None) or error)) from error
    if not stat.S_ISREG(info.st_mode):
        raise _Unreadable(f"it is {_file_kind(info.st_mode)}, not a regular file")
    if info.st_size > limit:
        raise _Unreadable(f"it is {info.st_size:,} bytes, more than the {limit:,} allowed")
    flags = os.O_RDONLY | getattr(os, "O_NONBLOCK", 0) | getattr(os, "O_CLOEXEC", 0) | getattr(os, "O_NOCTTY", 0)
    try:
        descriptor = os.open(path, flags)
        with os.fdopen(descriptor, "rb") as handle:
            mode = os.fstat(handle.fileno()).st_mode
            if not stat.S_ISREG(mode):
                raise _Unreadable(f"it is {_file_kind(mode)}, not a regular file")
            data = handle.read(limit + 1)
    except OSError as error:
        raise _Unreadable(str(error.strerror or error)) from error
    if len(data) > limit:
        raise _Unreadable(f"it is more than the {limit:,} bytes allowed")
    try:
        return data.decode("utf-8-sig")
    except UnicodeDecodeError as error:
        line = data[: error.start].count(b"\n") + 1
        raise _Unreadable(f"not UTF-8 text (byte 0x{data[error.start]:02x})", line) from error


_TAG_PREFIX = "tag:yaml.org,2002:"


@dataclass
class _Frame:
    """An open mapping or list while scanning the YAML events (for the key path of a message)."""

    path: str
    is_mapping: bool
    anchor: str | None
    start_count: int
    expect_key: bool = True
    key: str = "?"
    index: int = 0


def _event_path(frames: list[_Frame], event: yaml.NodeEvent) -> str:
    """The dotted key path of the node an event starts (a key is reported at its mapping)."""
    if not frames:
        return ""
    frame = frames[-1]
    if frame.is_mapping:
        if frame.expect_key:
            frame.expect_key = False
            frame.key = _shorten(str(event.value)) if isinstance(event, yaml.ScalarEvent) else "?"
            return frame.path
        frame.expect_key = True
        return f"{frame.path}.{frame.key}" if frame.path else frame.key
    frame.index += 1
    return f"{frame.path}[{frame.index - 1}]"


def _scan(text: str, source: _Source) -> None:
    """Refuse, from the YAML event stream and before composing, what would crash or exhaust PyYAML's
    composer or this loader: explicit tags (``!!int``, ``!!python/...``, ``!x``), nesting deeper than
    :data:`~athena_ros.limits.MAX_YAML_DEPTH` (the composer recurses) and more than
    :data:`~athena_ros.limits.MAX_YAML_NODES` values with aliases counted as what they repeat (an
    alias bomb), and an alias inside its own anchor."""
    frames: list[_Frame] = []
    sizes: dict[str, int] = {}
    count = 0
    for event in yaml.parse(text, Loader=yaml.SafeLoader):
        if isinstance(event, yaml.CollectionEndEvent):
            frame = frames.pop()
            if frame.anchor is not None:
                sizes[frame.anchor] = count - frame.start_count
            continue
        if not isinstance(event, yaml.NodeEvent):
            continue
        line = 1 if event.start_mark is None else int(event.start_mark.line) + 1
        full_path = _event_path(frames, event)  # at most MAX_YAML_DEPTH segments
        path = _shorten_path(full_path)
        tag = getattr(event, "tag", None)
        if tag is not None:
            shown = tag.replace(_TAG_PREFIX, "!!")
            raise source.error(line, path, f"the YAML tag {shown} is not supported; write the value without it")
        if isinstance(event, yaml.AliasEvent):
            if any(frame.anchor == event.anchor for frame in frames):
                raise source.error(line, path, f"the alias *{event.anchor} refers to its own anchor")
            count += sizes.get(str(event.anchor), 1)
        else:
            count += 1
        if count > limits.MAX_YAML_NODES:
            message = f"more than {limits.MAX_YAML_NODES:,} YAML values (aliases counted as what they repeat)"
            raise source.error(line, path, message)
        if isinstance(event, yaml.ScalarEvent) and event.anchor is not None:
            sizes[event.anchor] = 1
        if isinstance(event, yaml.CollectionStartEvent):
            if len(frames) >= limits.MAX_YAML_DEPTH:
                message = f"nested more than {limits.MAX_YAML_DEPTH} levels deep (a scenario needs about six)"
                raise source.error(line, path, message)
            is_mapping = isinstance(event, yaml.MappingStartEvent)
            frames.append(_Frame(path=full_path, is_mapping=is_mapping, anchor=event.anchor, start_count=count - 1))


def _compose(text: str, source: _Source) -> yaml.Node:
    try:
        _scan(text, source)
        root = yaml.compose(text, Loader=yaml.SafeLoader)
    except yaml.MarkedYAMLError as error:
        mark = error.problem_mark or error.context_mark
        last_line = max(1, len(text.splitlines()))
        line = min(int(mark.line) + 1, last_line) if mark is not None else 1
        detail = error.problem or "unreadable"
        if error.context and error.context_mark is not None:
            detail += f" ({error.context} that starts at line {error.context_mark.line + 1})"
        raise source.error(line, "", f"malformed YAML: {detail}") from error
    except yaml.reader.ReaderError as error:
        line = text[: error.position].count("\n") + 1
        raise source.error(line, "", f"malformed YAML: {error.reason} (character #x{error.character:x})") from error
    except yaml.YAMLError as error:
        raise source.error(1, "", f"malformed YAML: {error}") from error
    if root is None:
        raise source.error(1, "", "the scenario is empty")
    return root


def _parse(text: str, source: _Source, *, default_name: str, path: Path | None, live: bool) -> Scenario:
    root = _Value(source, _compose(text, source), "", 1)
    top = root.mapping(_TOP_KEYS)
    name_value = top.get("name")
    name = default_name if name_value is None else name_value.text()
    well_value = top.require("well")
    well, depth_line, hole_value = _well(well_value)
    string_value = top.require("string")
    sections = _string(string_value, _Hole(well.hole_diameter, hole_value))
    string = tuple(section for section, _ in sections)
    string_length = sum(section.length for section in string)
    if string_length > well.depth * (1.0 + 1e-12):
        message = (
            f"the string is {format_quantity(string_length, Dimension.LENGTH)} long, longer than the hole: "
            f"well.depth is {format_quantity(well.depth, Dimension.LENGTH)} (line {depth_line})"
        )
        raise string_value.error(message, at_key=True)
    probes_value = top.get("probes")
    probes = () if probes_value is None else _probes(probes_value, well.depth)
    _check_names(sections, probes)
    bottom_value, surface_value = top.get("bottom"), top.get("surface")
    friction_value, damping_value, initial_value = top.get("friction"), top.get("damping"), top.get("initial")
    return Scenario(
        name=name,
        well=well,
        string=string,
        solver=_solver(top.require("solver"), live=live, string=string),
        bottom=BottomSpec() if bottom_value is None else _bottom(bottom_value, depth=well.depth,
                                                                     string_length=string_length),
        surface=SurfaceSpec() if surface_value is None else _surface(surface_value, live=live),
        friction=None if friction_value is None else _friction(friction_value, depth=well.depth, depth_line=depth_line),
        damping=DampingSpec() if damping_value is None else _damping(damping_value),
        initial=InitialState.REST if initial_value is None else initial_value.choice(InitialState),
        probes=tuple(probe for probe, _ in probes),
        source=path,
    )


def _parse_guarded(text: str, source: _Source, *, default_name: str, path: Path | None, live: bool) -> Scenario:
    """:func:`_parse`, with the guarantee that it raises nothing but a one-line :class:`ScenarioError`.

    Every known cause of a failure is checked for where it arises; this is the last resort for an
    unknown one, reported at the value read last (file, line, key), raised from the cause.
    """
    try:
        return _parse(text, source, default_name=default_name, path=path, live=live)
    except AthenaError as error:
        if "\n" in str(error) or "\r" in str(error):
            raise type(error)(_one_line(str(error))) from error
        if isinstance(error, ScenarioError):
            raise
        raise ScenarioError(source.locate(source.cursor.line, source.cursor.path, str(error))) from error
    except Exception as error:  # the last resort of the docstring: every other failure, as one line
        reason = _one_line(str(error)) or "no detail"
        message = f"cannot read this value ({type(error).__name__}: {_shorten(reason)})"
        raise source.error(source.cursor.line, source.cursor.path, message) from error


def parse_scenario(
    text: str, *, source: str = "<string>", base_dir: Path | None = None, live: bool = False
) -> Scenario:
    """The :class:`Scenario` of YAML ``text``; ``source`` names it in messages, ``base_dir``
    (default: the working directory) is where a survey ``file`` is looked up.
    ``live``: see :func:`load_scenario`."""
    default_name = "scenario" if source == "<string>" else Path(source).stem
    where = _Source(name=source, base_dir=Path.cwd() if base_dir is None else base_dir)
    return _parse_guarded(text.removeprefix("\ufeff"), where, default_name=default_name, path=None, live=live)


#: Same as :func:`parse_scenario` (the name tests use).
parse_scenario_text = parse_scenario


def load_scenario(path: str | os.PathLike[str], *, live: bool = False) -> Scenario:
    """Read and check the scenario file at ``path`` (scenario.md).

    ``live=True`` (the ROS node): ``solver.duration`` is optional and set to
    ``inf``, and ``surface.motion`` is checked but dropped.  Raises
    :class:`ScenarioError` (exit status 2) with file, line and key on any problem.
    """
    file = Path(path)
    try:
        text = _read_text(file, limit=limits.MAX_SCENARIO_BYTES)
    except _Unreadable as problem:
        if str(problem) == "no such file":
            raise ScenarioError(f"{os.fspath(path)}: no such scenario file") from problem
        where = f"{os.fspath(path)}:{problem.line}" if problem.line else os.fspath(path)
        raise ScenarioError(f"{where}: cannot read the scenario file: {problem}") from problem
    source = _Source(name=os.fspath(path), base_dir=file.parent)
    return _parse_guarded(text, source, default_name=file.stem, path=file, live=live)
