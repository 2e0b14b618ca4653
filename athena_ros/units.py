"""Unit conversion at the edges: user quantities in, SI floats out; SI floats in, output units out.

Everything here is built on one module-level pint :data:`ureg`; no conversion
factor is written by hand.  The physics core never imports this module.

**Input** (scenario.md "Quantities and units"): :func:`parse_quantity` takes a
string ``"NUMBER UNIT"`` (``"10000 ft"``, ``"0.321 lb/ft"``, ``"12 ppg"``,
``"7000 ft*lbf"``, ``"0.770 ft/kft/klb"``) or a bare number meaning SI, and the
:class:`Dimension` of the slot it fills, and returns the SI value as a float.

* Oilfield habit: in a slot that expects a force or a quantity made from one
  (force per length, stiffness, stretch, torque, pressure, damping) ``lb``
  means pound-force and ``klb`` kilo-pound-force.  The string is tried as
  written first; only if it does not fit and writing ``lbf`` for the token
  ``lb`` (``klbf`` for ``klb``) makes it fit is the rewrite taken.  In a
  mass-density slot ``lb`` stays pound-mass; ``ppg`` is pounds (mass) per US
  gallon.  ``kft`` is 1000 ft, ``kip`` 1000 lbf; ``ft-lbf`` is read as
  ``ft*lbf``.  ``usft`` is the US survey foot (1200/3937 m), as survey exports write it.
* Angles are the one exception to "bare number = SI": a bare angle is in
  **degrees** (scenario.md writes survey stations that way); ``"0.1 rad"``
  and ``"5 deg"`` work too.  :data:`Dimension.FORCE_WEIGHT` (a tool's
  weight in air) also accepts a mass, taken at standard gravity
  (``"350 kg"`` → 350 kg · g₀).

A value that does not fit raises :class:`~athena_ros.errors.UnitError` naming
the slot, what the value is and what was expected, e.g.
``well.depth: "10000 lbf" is a force, expected a length (e.g. "10000 ft" or "3048 m")``.

**Output**: :data:`OUTPUT_UNITS` maps each :class:`UnitSystem` and output
:class:`Quantity` to an :class:`OutputUnit` (column suffix of scenario.md and
the factor from SI); :func:`from_si` applies it.
"""

from __future__ import annotations

import enum
import functools
import math
import os
import re
import sys
from collections.abc import Mapping
from types import MappingProxyType
from typing import Any, Final, NamedTuple, TypeVar

import numpy as np
import numpy.typing as npt

#: pint is imported without its dask support: ``pint.compat`` imports ``dask.base`` whenever dask is
#: installed (it is, for the ensembles), to let quantities wrap dask arrays, which athena_ros never
#: does; that import was ~0.1 s of every start of ``athena`` and of the node (issue 9's cold start).
#: A ``None`` in ``sys.modules`` makes pint see no dask; it is taken out again at once, so dask itself
#: imports as usual afterwards (test_units checks both).  Not done when either is imported already.
_PINT_WITHOUT_DASK = "pint" not in sys.modules and "dask" not in sys.modules
if _PINT_WITHOUT_DASK:
    sys.modules["dask"] = None  # type: ignore[assignment]
try:
    import pint
finally:
    if _PINT_WITHOUT_DASK:
        del sys.modules["dask"]

from athena_ros.errors import UnitError  # noqa: E402  (after pint's import above)

#: Where pint keeps its parsed unit definitions between runs (platformdirs' user cache, e.g.
#: ~/.cache/pint): parsing them is ~0.4 s of every start of ``athena`` (issue 9's cold-start target),
#: loading the cache ~0.1 s.  ``ATHENA_PINT_CACHE=off`` parses them every time.
PINT_CACHE = ":auto:"


def _registry() -> pint.UnitRegistry[Any]:
    """pint's registry of the default definitions, from its cache where it can (:data:`PINT_CACHE`).

    A cache that cannot be read or written (a read-only home, a file another process is writing) is
    not an error: the definitions are parsed as without one (same registry, same units).
    """
    if os.environ.get("ATHENA_PINT_CACHE", "").lower() != "off":
        try:
            return pint.UnitRegistry(cache_folder=PINT_CACHE)
        except Exception:
            pass
    return pint.UnitRegistry()


#: The one unit registry of athena_ros.
ureg: Final[pint.UnitRegistry[Any]] = _registry()
ureg.define("pound_per_gallon = pound / gallon = ppg")
ureg.define("pound_mass = pound = lbm")
# Survey exports write the US survey foot "usft"; pint alone reads it as a micro-"sft".
ureg.define("@alias survey_foot = usft")


class Dimension(enum.Enum):
    """The kinds of slot a scenario value can fill (each with its SI unit, see :data:`SLOTS`)."""

    LENGTH = "length"
    TIME = "time"
    FORCE = "force"
    FORCE_WEIGHT = "force_weight"
    TORQUE = "torque"
    VELOCITY = "velocity"
    MASS_DENSITY = "mass_density"
    WEIGHT_PER_LENGTH = "weight_per_length"
    STRETCH = "stretch"
    STIFFNESS = "stiffness"
    PRESSURE = "pressure"
    DENSITY = "density"
    ANGLE = "angle"
    DAMPING = "damping"


class Slot(NamedTuple):
    """How a :class:`Dimension` is read.

    ``si`` and ``oilfield`` are pint unit expressions (``si`` is what the
    float returned is in); ``example`` is a typical magnitude in the oilfield
    unit, used in messages; ``lb_is_force`` turns on the ``lb`` → ``lbf``
    habit; ``bare_unit`` is the unit of a bare number (SI unless set).
    """

    label: str
    si: str
    oilfield: str
    example: float
    lb_is_force: bool = False
    bare_unit: str | None = None


#: Registry of slots: ``Dimension`` → how to read it.
SLOTS: Final[Mapping[Dimension, Slot]] = MappingProxyType(
    {
        Dimension.LENGTH: Slot("a length", "m", "ft", 10000.0),
        Dimension.TIME: Slot("a time", "s", "ms", 1.0),
        Dimension.FORCE: Slot("a force", "N", "lbf", 1000.0, lb_is_force=True),
        Dimension.FORCE_WEIGHT: Slot("a force", "N", "lbf", 770.0, lb_is_force=True),
        Dimension.TORQUE: Slot("a torque", "N*m", "ft*lbf", 7000.0, lb_is_force=True),
        Dimension.VELOCITY: Slot("a velocity", "m/s", "ft/min", 300.0),
        Dimension.MASS_DENSITY: Slot("a mass density", "kg/m^3", "ppg", 12.0),
        Dimension.WEIGHT_PER_LENGTH: Slot("a weight per length", "N/m", "lbf/ft", 0.321, lb_is_force=True),
        Dimension.STRETCH: Slot(
            "a stretch (length per length per force)", "1/N", "ft/kft/klbf", 0.770, lb_is_force=True
        ),
        Dimension.STIFFNESS: Slot("a stiffness (force per length)", "N/m", "lbf/in", 500.0, lb_is_force=True),
        Dimension.PRESSURE: Slot("a pressure", "Pa", "psi", 30e6, lb_is_force=True),
        Dimension.DENSITY: Slot("a density", "kg/m^3", "lb/in^3", 0.2833),
        Dimension.ANGLE: Slot("an angle", "rad", "deg", 5.0, bare_unit="deg"),
        Dimension.DAMPING: Slot(
            "a damping (force times time per length²)", "N*s/m^2", "lbf*s/ft^2", 1.0, lb_is_force=True
        ),
    }
)

#: What a parsed value "is", by its dimensionality, for messages (first match wins).
_WHAT_IT_IS: Final[tuple[tuple[str, str], ...]] = (
    ("m", "a length"),
    ("s", "a time"),
    ("N", "a force"),
    ("kg", "a mass"),
    ("N*m", "a torque (force times length)"),
    ("m/s", "a velocity"),
    ("m/s^2", "an acceleration"),
    ("kg/m^3", "a density"),
    ("kg/m", "a mass per length"),
    ("N/m", "a force per length"),
    ("1/N", "a length per length per force"),
    ("Pa", "a pressure"),
    ("N*s/m^2", "a force times time per length²"),
    ("m^2", "an area"),
    ("m^3", "a volume"),
    ("1/s", "a frequency"),
    ("1/m", "a curvature (per length)"),
    ("", "a plain number (or an angle)"),
)

_NUMBER = re.compile(r"\s*([-+]?(?:\d+\.?\d*|\.\d+)(?:[eE][-+]?\d+)?)\s*(.*?)\s*", re.DOTALL)
_LB_TOKEN = re.compile(r"\b(k?)lbs?\b")
_HYPHEN_PRODUCT = re.compile(r"(?<=[A-Za-z])-(?=[A-Za-z])")
#: A unit expression: names, ``*``, ``/``, ``^``/``**`` powers, parentheses, spaces (no stray numbers:
#: pint would multiply them in, so ``"11,414 ft"`` would read as 11·414 ft).
_UNIT_CHARS = re.compile(r"[A-Za-z_0-9\s*/^()\-]*")
_POWER = re.compile(r"(?:\^|\*\*)\s*\(?\s*[-+]?\d+(?:\.\d+)?\s*\)?")
_LEADING_ONE = re.compile(r"^\s*1\s*/")
_NAME_DIGITS = re.compile(r"[A-Za-z_]\w*")
#: A longer unit text is no unit (and pint's parser is not asked about it).
_MAX_UNIT_CHARS = 64
#: Values longer than this are shortened in messages.
_SHOWN_CHARS = 48


@functools.cache
def _dimensionality(unit: str) -> object:
    return ureg.get_dimensionality(unit) if unit else ureg.dimensionless.dimensionality


def _what_it_is(quantity: pint.Quantity[Any]) -> str:
    for unit, text in _WHAT_IT_IS:
        if quantity.dimensionality == _dimensionality(unit):
            return text
    return f"of dimension {quantity.dimensionality}"


def _fits(quantity: pint.Quantity[Any], dimension: Dimension) -> bool:
    if quantity.dimensionality == _dimensionality(SLOTS[dimension].si):
        return True
    return dimension is Dimension.FORCE_WEIGHT and quantity.dimensionality == _dimensionality("kg")


def _example(dimension: Dimension, magnitude: float | None = None) -> str:
    """``(e.g. "10000 ft" or "3048 m")``: the same value in the oilfield and the SI unit."""
    slot = SLOTS[dimension]
    number = slot.example if magnitude is None else magnitude
    in_si = ureg.Quantity(number, slot.oilfield).to(slot.si).magnitude
    return f'(e.g. "{number:g} {slot.oilfield}" or "{in_si:.6g} {slot.si}")'


def _parse_unit_expression(text: str, *, shown: str, where: str, dimension: Dimension) -> pint.Quantity[Any]:
    """The pint quantity of a unit expression (``"ft/kft/klb"``), 1 for an empty one."""
    if not text:
        return ureg.Quantity(1.0, SLOTS[dimension].bare_unit or SLOTS[dimension].si)
    unit_shown = repr(text) if len(text) <= _SHOWN_CHARS else repr(text[: _SHOWN_CHARS - 1] + "…")
    bare = _NAME_DIGITS.sub("", _LEADING_ONE.sub("", _POWER.sub("", text)))
    too_long = len(text) > _MAX_UNIT_CHARS
    if too_long or not _UNIT_CHARS.fullmatch(text) or any(character.isdigit() for character in bare):
        message = f"{where}: {shown} has an unknown unit {unit_shown} {_example(dimension)}"
        raise UnitError(message)
    try:
        parsed = ureg.parse_expression(_HYPHEN_PRODUCT.sub("*", text))
    # pint's expression parser raises a zoo of types (PintError, TokenError,
    # AssertionError, ZeroDivisionError, ...) for garbage; all mean "not a unit".
    except Exception as error:
        message = f"{where}: {shown} has an unknown unit {unit_shown} {_example(dimension)}"
        raise UnitError(message) from error
    if not isinstance(parsed, pint.Quantity):  # a plain number
        parsed = ureg.Quantity(float(parsed), "")
    return parsed


def _to_quantity(text: str, dimension: Dimension, *, where: str) -> tuple[float, pint.Quantity[Any]]:
    """Split ``"NUMBER UNIT"`` and read the unit, with the ``lb`` → ``lbf`` habit where it applies."""
    shown = f'"{text}"' if len(text) <= _SHOWN_CHARS else f'"{text[: _SHOWN_CHARS - 1]}…"'
    match = _NUMBER.fullmatch(text)
    if match is None:
        message = f'{where}: {shown} is not a quantity; write "NUMBER UNIT" {_example(dimension)}'
        raise UnitError(message)
    number = float(match.group(1))  # "1e999" is inf: refused by parse_quantity's finite check
    unit_text = match.group(2)
    unit = _parse_unit_expression(unit_text, shown=shown, where=where, dimension=dimension)
    if not _fits(unit, dimension) and SLOTS[dimension].lb_is_force and _LB_TOKEN.search(unit_text):
        as_force = _parse_unit_expression(
            _LB_TOKEN.sub(r"\1lbf", unit_text), shown=shown, where=where, dimension=dimension
        )
        if _fits(as_force, dimension):
            unit = as_force
    if not _fits(unit, dimension):
        expected = SLOTS[dimension].label
        message = f"{where}: {shown} is {_what_it_is(unit)}, expected {expected} {_example(dimension, number)}"
        raise UnitError(message)
    return number, unit


def parse_quantity(value: object, dimension: Dimension, *, where: str) -> float:
    """The SI value (in ``SLOTS[dimension].si``) of a scenario value.

    ``value`` is ``"NUMBER UNIT"`` or a bare int/float (SI; degrees for an
    angle).  ``where`` (the dotted key path) starts every error message.
    """
    if isinstance(value, bool) or not isinstance(value, (int, float, str)):
        message = f'{where}: {value!r} is not a quantity; write "NUMBER UNIT" {_example(dimension)}'
        raise UnitError(message)
    slot = SLOTS[dimension]
    if isinstance(value, str):
        number, unit = _to_quantity(value, dimension, where=where)
        shown = f'"{value}"'
    else:
        shown = repr(value) if len(repr(value)) <= 40 else f"{repr(value)[:39]}…"
        try:
            number = float(value)
        except OverflowError:  # an int beyond float range (10**400)
            raise UnitError(f"{where}: {shown} is too large a number") from None
        unit = ureg.Quantity(1.0, slot.bare_unit or slot.si)
    if dimension is Dimension.FORCE_WEIGHT and unit.dimensionality == _dimensionality("kg"):
        unit = unit * ureg.Quantity(1.0, "g_0")
    si_value = number * float(unit.to(slot.si).magnitude)
    if not math.isfinite(si_value):
        raise UnitError(f"{where}: {shown} is not a finite number")
    return si_value


def format_quantity(si_value: float, dimension: Dimension) -> str:
    """``si_value`` written in the oilfield and the SI unit, e.g. ``"17466 ft (5323.6 m)"``."""
    slot = SLOTS[dimension]
    oilfield = ureg.Quantity(si_value, slot.si).to(slot.oilfield).magnitude
    return f"{oilfield:.6g} {slot.oilfield} ({si_value:.6g} {slot.si})"


# --- output units ----------------------------------------------------------------------------------


class UnitSystem(enum.Enum):
    """The ``--units`` choice of the CLI."""

    SI = "si"
    OILFIELD = "oilfield"


class Quantity(enum.Enum):
    """The output quantities that carry a unit (column suffixes of scenario.md)."""

    FORCE = "force"
    TENSION = "force"  # noqa: PIE796 (an intended alias): tension, hook load, normal force, jar force
    TORQUE = "torque"
    LENGTH = "length"
    DISPLACEMENT = "length"  # noqa: PIE796 (an intended alias): displacement, position, measured depth
    VELOCITY = "velocity"
    ROTARY_SPEED = "rotary_speed"


class OutputUnit(NamedTuple):
    """A column suffix and ``factor`` = output units per SI unit (value_out = factor · value_si)."""

    suffix: str
    factor: float


#: The SI unit each output quantity is computed in (rotary speed in rad/s).
_SI_OF_QUANTITY: Final[Mapping[Quantity, str]] = MappingProxyType(
    {
        Quantity.FORCE: "N",
        Quantity.TORQUE: "N*m",
        Quantity.LENGTH: "m",
        Quantity.VELOCITY: "m/s",
        Quantity.ROTARY_SPEED: "rad/s",
    }
)

#: (suffix, pint unit) of each output quantity per unit system (scenario.md "Running it").
_OUTPUT_UNIT_NAMES: Final[Mapping[UnitSystem, Mapping[Quantity, tuple[str, str]]]] = MappingProxyType(
    {
        UnitSystem.SI: {
            Quantity.FORCE: ("N", "N"),
            Quantity.TORQUE: ("Nm", "N*m"),
            Quantity.LENGTH: ("m", "m"),
            Quantity.VELOCITY: ("mps", "m/s"),
            Quantity.ROTARY_SPEED: ("rpm", "rpm"),
        },
        UnitSystem.OILFIELD: {
            Quantity.FORCE: ("lbf", "lbf"),
            Quantity.TORQUE: ("ftlbf", "ft*lbf"),
            Quantity.LENGTH: ("ft", "ft"),
            Quantity.VELOCITY: ("ftps", "ft/s"),
            Quantity.ROTARY_SPEED: ("rpm", "rpm"),
        },
    }
)


def _output_unit(quantity: Quantity, suffix: str, unit: str) -> OutputUnit:
    factor = float(ureg.Quantity(1.0, _SI_OF_QUANTITY[quantity]).to(unit).magnitude)
    return OutputUnit(suffix=suffix, factor=factor)


#: ``OUTPUT_UNITS[system][quantity]``: suffix and factor from SI, computed by pint.
OUTPUT_UNITS: Final[Mapping[UnitSystem, Mapping[Quantity, OutputUnit]]] = MappingProxyType(
    {
        system: MappingProxyType(
            {quantity: _output_unit(quantity, suffix, unit) for quantity, (suffix, unit) in names.items()}
        )
        for system, names in _OUTPUT_UNIT_NAMES.items()
    }
)

#: ω [rad/s] = rpm_to_rad_per_s · n [RPM]  (2π/60, from pint).
rpm_to_rad_per_s: Final[float] = float(ureg.Quantity(1.0, "rpm").to("rad/s").magnitude)

_Value = TypeVar("_Value", float, npt.NDArray[np.float64])


def from_si(x: _Value, quantity: Quantity, system: UnitSystem) -> _Value:
    """``x`` (SI; rad/s for a rotary speed) in the output unit of ``system``: factor · x."""
    return x * OUTPUT_UNITS[system][quantity].factor


# --- display units (plots, summaries, terminal lines) -----------------------------------------------


class DisplayUnit(NamedTuple):
    """A unit engineers read: ``label`` for axes and printed lines, ``suffix`` for JSON keys,
    ``factor`` = display units per SI unit (docs/outputs.md "Units")."""

    label: str
    suffix: str
    factor: float


#: (label, key suffix, pint unit): hook load and tension in klbf and speeds in ft/min in oilfield units;
#: kN, kN·m and m/s in SI.  CSV columns keep :data:`OUTPUT_UNITS` (scenario.md's suffixes).
_DISPLAY_UNIT_NAMES: Final[Mapping[UnitSystem, Mapping[Quantity, tuple[str, str, str]]]] = MappingProxyType(
    {
        UnitSystem.SI: {
            Quantity.FORCE: ("kN", "kN", "kN"),
            Quantity.TORQUE: ("kN·m", "kNm", "kN*m"),
            Quantity.LENGTH: ("m", "m", "m"),
            Quantity.VELOCITY: ("m/s", "mps", "m/s"),
            Quantity.ROTARY_SPEED: ("RPM", "rpm", "rpm"),
        },
        UnitSystem.OILFIELD: {
            Quantity.FORCE: ("klbf", "klbf", "klbf"),
            Quantity.TORQUE: ("ft·lbf", "ftlbf", "ft*lbf"),
            Quantity.LENGTH: ("ft", "ft", "ft"),
            Quantity.VELOCITY: ("ft/min", "ftpmin", "ft/min"),
            Quantity.ROTARY_SPEED: ("RPM", "rpm", "rpm"),
        },
    }
)

#: ``DISPLAY_UNITS[system][quantity]``: label, key suffix and factor from SI, computed by pint.
DISPLAY_UNITS: Final[Mapping[UnitSystem, Mapping[Quantity, DisplayUnit]]] = MappingProxyType(
    {
        system: MappingProxyType(
            {
                quantity: DisplayUnit(label, suffix, _output_unit(quantity, suffix, unit).factor)
                for quantity, (label, suffix, unit) in names.items()
            }
        )
        for system, names in _DISPLAY_UNIT_NAMES.items()
    }
)


def to_display(x: _Value, quantity: Quantity, system: UnitSystem) -> _Value:
    """``x`` (SI; rad/s for a rotary speed) in the display unit of ``system``: factor · x."""
    return x * DISPLAY_UNITS[system][quantity].factor
