"""athena_ros.units: scenario quantities → SI, and SI → output units.

Expected SI values are computed by hand from the exact definitions (NIST SP 811):
1 ft = 0.3048 m, 1 in = 0.0254 m, 1 lb = 0.45359237 kg, g₀ = 9.80665 m/s²,
1 lbf = 1 lb·g₀, 1 US gal = 231 in³, 1 min = 60 s.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from athena_ros.errors import ScenarioError, UnitError
from athena_ros.model import si
from athena_ros.units import (
    OUTPUT_UNITS,
    SLOTS,
    Dimension,
    Quantity,
    UnitSystem,
    format_quantity,
    from_si,
    parse_quantity,
    rpm_to_rad_per_s,
)

FT, IN, LB, LBF, MIN = si.FOOT, si.INCH, si.POUND_MASS, si.POUND_FORCE, si.MINUTE
US_GALLON = 231.0 * IN**3  # m³, exact by definition
DEG = math.pi / 180.0

# (value as written, slot, SI value by hand) — every unit example of scenario.md, and more.
EXAMPLES = [
    ("10000 ft", Dimension.LENGTH, 3048.0),
    ("3048 m", Dimension.LENGTH, 3048.0),
    ("0.464 in", Dimension.LENGTH, 0.464 * IN),
    ("11414 ft", Dimension.LENGTH, 11414 * FT),
    ("0.321 lb/ft", Dimension.WEIGHT_PER_LENGTH, 0.321 * LBF / FT),
    ("0.321 lbf/ft", Dimension.WEIGHT_PER_LENGTH, 0.321 * LBF / FT),
    ("4.685 N/m", Dimension.WEIGHT_PER_LENGTH, 4.685),
    ("12 ppg", Dimension.MASS_DENSITY, 12 * LB / US_GALLON),
    ("12 lb/gal", Dimension.MASS_DENSITY, 12 * LB / US_GALLON),
    ("0 ppg", Dimension.MASS_DENSITY, 0.0),
    ("7000 ft*lbf", Dimension.TORQUE, 7000 * FT * LBF),
    ("7000 ft*lb", Dimension.TORQUE, 7000 * FT * LBF),
    ("7000 ft-lbf", Dimension.TORQUE, 7000 * FT * LBF),
    ("1000 N*m", Dimension.TORQUE, 1000.0),
    ("300 ft/min", Dimension.VELOCITY, 300 * FT / MIN),
    ("-300 ft/min", Dimension.VELOCITY, -300 * FT / MIN),
    ("0.01 ft/min", Dimension.VELOCITY, 0.01 * FT / MIN),
    ("1 ms", Dimension.TIME, 1e-3),
    ("0.1 ms", Dimension.TIME, 1e-4),
    ("30 s", Dimension.TIME, 30.0),
    ("0.770 ft/kft/klb", Dimension.STRETCH, 0.770 * FT / (1000 * FT * 1000 * LBF)),
    ("0.770 ft/kft/kip", Dimension.STRETCH, 0.770 * FT / (1000 * FT * 1000 * LBF)),
    ("1.7e-7 1/N", Dimension.STRETCH, 1.7e-7),
    ("200000 lbf/in", Dimension.STIFFNESS, 200000 * LBF / IN),
    ("500 lb/in", Dimension.STIFFNESS, 500 * LBF / IN),
    ("1 deg", Dimension.ANGLE, DEG),
    ("0.5 rad", Dimension.ANGLE, 0.5),
    ("0 lbf*s/ft^2", Dimension.DAMPING, 0.0),
    ("2 lbf*s/ft^2", Dimension.DAMPING, 2 * LBF / FT**2),
    ("2 N*s/m^2", Dimension.DAMPING, 2.0),
    ("770 lb", Dimension.FORCE_WEIGHT, 770 * LBF),
    ("770 lbf", Dimension.FORCE_WEIGHT, 770 * LBF),
    ("350 kg", Dimension.FORCE_WEIGHT, 350 * si.STANDARD_GRAVITY),
    ("4000 lbf", Dimension.FORCE, 4000 * LBF),
    ("4 klb", Dimension.FORCE, 4000 * LBF),
    ("1000 lb", Dimension.FORCE, 1000 * LBF),
    ("30e6 psi", Dimension.PRESSURE, 30e6 * LBF / IN**2),
    ("30e6 lb/in^2", Dimension.PRESSURE, 30e6 * LBF / IN**2),
    ("207 GPa", Dimension.PRESSURE, 207e9),
    ("0.2833 lb/in^3", Dimension.DENSITY, 0.2833 * LB / IN**3),
    ("7850 kg/m^3", Dimension.DENSITY, 7850.0),
    ("10000ft", Dimension.LENGTH, 3048.0),
    ("  1.5e3 ft ", Dimension.LENGTH, 1500 * FT),
]


@pytest.mark.parametrize(("text", "dimension", "expected"), EXAMPLES)
def test_scenario_md_examples_convert_to_hand_computed_si(text: str, dimension: Dimension, expected: float) -> None:
    assert parse_quantity(text, dimension, where="x") == pytest.approx(expected, rel=1e-12, abs=1e-300)


@pytest.mark.parametrize(
    ("text", "dimension", "expected"),
    [
        ("0.770 ft/kft/klb", Dimension.STRETCH, 1.7310e-7),  # 1/N
        ("12 ppg", Dimension.MASS_DENSITY, 1437.92),  # kg/m³
        ("7000 ft*lbf", Dimension.TORQUE, 9490.73),  # N·m
        ("300 ft/min", Dimension.VELOCITY, 1.524),  # m/s
        ("0.321 lb/ft", Dimension.WEIGHT_PER_LENGTH, 4.6846),  # N/m
        ("770 lb", Dimension.FORCE_WEIGHT, 3425.13),  # N
    ],
)
def test_rounded_textbook_values(text: str, dimension: Dimension, expected: float) -> None:
    assert parse_quantity(text, dimension, where="x") == pytest.approx(expected, rel=5e-5)


def test_bare_numbers_are_si_except_angles_in_degrees() -> None:
    assert parse_quantity(3048, Dimension.LENGTH, where="x") == 3048.0
    assert parse_quantity(0.001, Dimension.TIME, where="x") == 0.001
    assert parse_quantity("1e-3", Dimension.TIME, where="x") == 0.001  # YAML 1.1 reads 1e-3 as text
    assert parse_quantity(1000, Dimension.FORCE, where="x") == 1000.0
    assert parse_quantity(5, Dimension.ANGLE, where="x") == pytest.approx(5 * DEG, rel=1e-15)
    assert parse_quantity("5", Dimension.ANGLE, where="x") == pytest.approx(5 * DEG, rel=1e-15)


def test_lb_stays_pound_mass_in_a_mass_density_slot() -> None:
    # 0.2833 lb/in³ is steel's mass density; read as lbf/in³ it would not be a density at all.
    assert parse_quantity("0.2833 lb/in^3", Dimension.DENSITY, where="x") == pytest.approx(7841.7, rel=1e-4)
    with pytest.raises(UnitError, match=r'"12 lbf/gal" is .*, expected a mass density'):
        parse_quantity("12 lbf/gal", Dimension.MASS_DENSITY, where="x")


def test_wrong_dimension_message_names_slot_value_kind_and_example() -> None:
    with pytest.raises(UnitError) as caught:
        parse_quantity("10000 lbf", Dimension.LENGTH, where="well.depth")
    assert str(caught.value) == 'well.depth: "10000 lbf" is a force, expected a length (e.g. "10000 ft" or "3048 m")'
    assert isinstance(caught.value, ScenarioError)
    assert caught.value.exit_code == 2


@pytest.mark.parametrize(
    ("text", "dimension", "what"),
    [
        ("770 ft", Dimension.FORCE_WEIGHT, "is a length, expected a force"),
        ("0.478 kg/m", Dimension.WEIGHT_PER_LENGTH, "is a mass per length, expected a weight per length"),
        ("12 lb/ft", Dimension.MASS_DENSITY, "is a mass per length, expected a mass density"),
        ("5 ft", Dimension.ANGLE, "is a length, expected an angle"),
        ("1 s", Dimension.VELOCITY, "is a time, expected a velocity"),
        ("300 ft/min", Dimension.TIME, "is a velocity, expected a time"),
        ("7000 lbf", Dimension.TORQUE, "is a force, expected a torque"),
        ("5 degC", Dimension.LENGTH, "is of dimension [temperature], expected a length"),
        ("3", Dimension.STRETCH, None),  # bare: SI, fits by definition
    ],
)
def test_each_mismatch_says_what_the_value_is(text: str, dimension: Dimension, what: str | None) -> None:
    if what is None:
        assert parse_quantity(text, dimension, where="k") == 3.0
        return
    with pytest.raises(UnitError) as caught:
        parse_quantity(text, dimension, where="a.b")
    assert str(caught.value).startswith(f'a.b: "{text}" {what} (e.g. ')


@pytest.mark.parametrize(
    ("value", "shown"),
    [
        ("abc", '"abc" is not a quantity'),
        ("", '"" is not a quantity'),
        ("ft", '"ft" is not a quantity'),
        ("5 furlongz", "\"5 furlongz\" has an unknown unit 'furlongz'"),
        ("5 ft)", "\"5 ft)\" has an unknown unit 'ft)'"),
        ("11,414 ft", "\"11,414 ft\" has an unknown unit ',414 ft'"),  # pint alone reads 11·414 ft
        ("5 2 ft", "\"5 2 ft\" has an unknown unit '2 ft'"),  # pint alone reads 10 ft
        ("nan ft", '"nan ft" is not a quantity'),
        ("1e400 ft", '"1e400 ft" is not a finite number'),
        (math.nan, "nan is not a finite number"),
        (math.inf, "inf is not a finite number"),
        (None, "None is not a quantity"),
        (True, "True is not a quantity"),
        ([1, 2], "[1, 2] is not a quantity"),
        pytest.param(10**400, "1" + "0" * 38 + "… is too large a number", id="int_beyond_float"),
        pytest.param("1 " + "m*" * 40 + "m", '"1 ' + "m*" * 22 + "m…\" has an unknown unit 'm*m*", id="long_unit"),
    ],
)
def test_garbage_raises_unit_error_naming_the_value(value: object, shown: str) -> None:
    with pytest.raises(UnitError) as caught:
        parse_quantity(value, Dimension.LENGTH, where="well.depth")
    assert str(caught.value).startswith(f"well.depth: {shown}")


@pytest.mark.parametrize("dimension", list(Dimension))
def test_every_slot_reads_its_oilfield_and_si_units_alike(dimension: Dimension) -> None:
    """Round trip over the registry: the example in the oilfield unit equals its SI rewrite."""
    slot = SLOTS[dimension]
    in_oilfield = parse_quantity(f"{slot.example} {slot.oilfield}", dimension, where="x")
    in_si = parse_quantity(f"{in_oilfield!r} {slot.si}", dimension, where="x")
    assert in_si == pytest.approx(in_oilfield, rel=1e-12)
    assert in_oilfield != slot.example or dimension is Dimension.STRETCH  # a real conversion happened
    assert set(SLOTS) == set(Dimension)


def test_us_survey_foot() -> None:
    """usft, as survey exports write it, is the US survey foot 1200/3937 m (pint alone: a micro-sft)."""
    assert parse_quantity("3937 usft", Dimension.LENGTH, where="md") == pytest.approx(1200.0, rel=1e-15)
    assert parse_quantity("1 ft", Dimension.LENGTH, where="md") == pytest.approx(0.3048, rel=1e-15)


def test_format_quantity_gives_oilfield_and_si() -> None:
    assert format_quantity(3048.0, Dimension.LENGTH) == "10000 ft (3048 m)"
    assert format_quantity(LBF * 770, Dimension.FORCE) == "770 lbf (3425.13 N)"


# --- output units --------------------------------------------------------------------------------

SUFFIXES = {
    UnitSystem.SI: {"FORCE": "N", "TORQUE": "Nm", "LENGTH": "m", "VELOCITY": "mps", "ROTARY_SPEED": "rpm"},
    UnitSystem.OILFIELD: {
        "FORCE": "lbf",
        "TORQUE": "ftlbf",
        "LENGTH": "ft",
        "VELOCITY": "ftps",
        "ROTARY_SPEED": "rpm",
    },
}

#: One output unit in SI, by hand (rotary speed: 1 rpm = 2π/60 rad/s).
ONE_OUTPUT_UNIT_IN_SI = {
    UnitSystem.SI: {
        "FORCE": 1.0,
        "TORQUE": 1.0,
        "LENGTH": 1.0,
        "VELOCITY": 1.0,
        "ROTARY_SPEED": 2 * math.pi / 60,
    },
    UnitSystem.OILFIELD: {
        "FORCE": LBF,
        "TORQUE": FT * LBF,
        "LENGTH": FT,
        "VELOCITY": FT,
        "ROTARY_SPEED": 2 * math.pi / 60,
    },
}


@pytest.mark.parametrize("system", list(UnitSystem))
@pytest.mark.parametrize("quantity", list(Quantity))
def test_output_units_suffix_and_factor(system: UnitSystem, quantity: Quantity) -> None:
    unit = OUTPUT_UNITS[system][quantity]
    assert unit.suffix == SUFFIXES[system][quantity.name]
    assert unit.factor * ONE_OUTPUT_UNIT_IN_SI[system][quantity.name] == pytest.approx(1.0, rel=1e-14)
    assert from_si(ONE_OUTPUT_UNIT_IN_SI[system][quantity.name] * 2.5, quantity, system) == pytest.approx(
        2.5, rel=1e-14
    )


def test_quantity_aliases_and_array_conversion() -> None:
    assert Quantity["TENSION"] is Quantity.FORCE  # an alias: the same member
    assert Quantity["DISPLACEMENT"] is Quantity.LENGTH
    assert len(list(Quantity)) == 5
    hookload = np.array([0.0, LBF, 1000 * LBF])
    assert from_si(hookload, Quantity.TENSION, UnitSystem.OILFIELD) == pytest.approx([0.0, 1.0, 1000.0], rel=1e-14)
    assert from_si(3048.0, Quantity.DISPLACEMENT, UnitSystem.OILFIELD) == pytest.approx(10000.0, rel=1e-14)


def test_rpm_to_rad_per_s_is_two_pi_over_sixty() -> None:
    assert rpm_to_rad_per_s == pytest.approx(2 * math.pi / 60, rel=1e-15)
    assert 100 * rpm_to_rad_per_s == pytest.approx(10.471975511965976, rel=1e-15)


@pytest.mark.parametrize("cache", ["file", "off"])
def test_a_pint_cache_that_cannot_be_used_gives_the_same_registry(tmp_path, monkeypatch, cache: str) -> None:  # type: ignore[no-untyped-def]
    """units._registry with its definitions cache unusable (the cache folder is a plain file) or switched off
    (ATHENA_PINT_CACHE=off) is a registry like any other: 1 ft = 0.3048 m, 1 lbf = 4.4482216152605 N."""
    import athena_ros.units as units

    blocker = tmp_path / "not-a-folder"
    blocker.write_text("x")
    monkeypatch.setattr(units, "PINT_CACHE", str(blocker))
    if cache == "off":
        monkeypatch.setenv("ATHENA_PINT_CACHE", "off")
    registry = units._registry()
    assert registry.Quantity(1.0, "ft").to("m").magnitude == pytest.approx(0.3048, rel=1e-15)
    assert registry.Quantity(1.0, "lbf").to("N").magnitude == pytest.approx(4.4482216152605, rel=1e-12)


def test_pint_comes_without_dask_and_dask_still_imports() -> None:
    """units imports pint without its dask support (units._PINT_WITHOUT_DASK: 0.1 s of every start); dask itself,
    which the ensembles use, imports as usual afterwards.  In a fresh interpreter: the suite's has both loaded."""
    import subprocess
    import sys

    code = ("import sys, athena_ros.units as u, pint.compat\n"
            "assert u._PINT_WITHOUT_DASK and not pint.compat.HAS_DASK and 'dask' not in sys.modules\n"
            "assert abs(u.parse_quantity('10000 ft', u.Dimension.LENGTH, where='x') - 3048.0) < 1e-9\n"
            "import dask.base\n"
            "print(dask.base.__name__)\n")
    done = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=120)
    assert done.returncode == 0, done.stderr
    assert done.stdout.strip() == "dask.base"
