"""athena_ros.scenario: scenario.md YAML → the SI dataclasses, and clear errors for bad input.

Expected SI values are computed by hand from the exact unit definitions (1 ft = 0.3048 m,
1 in = 0.0254 m, 1 lbf = 0.45359237 kg · 9.80665 m/s², 1 RPM = 2π/60 rad/s).
"""

from __future__ import annotations

import dataclasses
import math
import os
import re
import textwrap
from pathlib import Path

import numpy as np
import pytest

from athena_ros.errors import ScenarioError, UnitError
from athena_ros.model import si
from athena_ros.model.config import (
    STEEL,
    BottomCondition,
    InitialState,
    Scenario,
    SchemeName,
    SectionKind,
    SolverSpec,
    WellShape,
)
from athena_ros.scenario import load_scenario, parse_scenario, parse_scenario_text

FT, IN, LBF = si.FOOT, si.INCH, si.POUND_FORCE
DEG = math.pi / 180.0
RPM = 2.0 * math.pi / 60.0
DATA = Path(__file__).parent / "data" / "scenarios_bad"

#: A small valid scenario in oilfield units; tests derive variants from it by replacing text.
BASE = textwrap.dedent(
    """\
    name: base
    well:
      shape: vertical
      depth: "10000 ft"
      hole_diameter: "6 in"
    string:
      - cable: {name: cable, length: "9000 ft", diameter: "0.464 in", weight: "0.321 lb/ft",
                stretch: "0.770 ft/kft/klb"}
      - tool: {name: toolstring, length: "30 ft", od: "3.5 in", id: "1.5 in", weight: "770 lb"}
    bottom: {condition: stuck}
    surface:
      motion:
        velocity: [["0 s", "-300 ft/min"], ["30 s", "-300 ft/min"]]
    friction: {dynamic: 0.25, static: 0.3}
    solver:
      element_length: "50 ft"
      dt: "1 ms"
      duration: "5 s"
    probes:
      - {name: midpoint, md: "4500 ft"}
    """
)


def variant(old: str, new: str, text: str = BASE) -> str:
    """``text`` with the one occurrence of ``old`` replaced by ``new``."""
    assert text.count(old) == 1, f"{old!r} occurs {text.count(old)} times"
    return text.replace(old, new)


def line_of(text: str, fragment: str) -> int:
    """1-based line of the first line of ``text`` that contains ``fragment``."""
    for number, line in enumerate(text.splitlines(), start=1):
        if fragment in line:
            return number
    raise AssertionError(f"{fragment!r} not in text")


def error_of(text: str, source: str = "scenario.yaml") -> ScenarioError:
    with pytest.raises(ScenarioError) as caught:
        parse_scenario(text, source=source)
    assert caught.value.exit_code == 2
    return caught.value


def assert_close(a: object, b: object, path: str = "scenario") -> None:
    """Equal dataclasses, floats within 1e-12 relative."""
    if dataclasses.is_dataclass(a) and not isinstance(a, type):
        assert type(a) is type(b), path
        for field in dataclasses.fields(a):
            assert_close(getattr(a, field.name), getattr(b, field.name), f"{path}.{field.name}")
    elif isinstance(a, tuple):
        assert isinstance(b, tuple) and len(a) == len(b), path
        for index, (x, y) in enumerate(zip(a, b, strict=True)):
            assert_close(x, y, f"{path}[{index}]")
    elif isinstance(a, float) and isinstance(b, float):
        assert a == pytest.approx(b, rel=1e-12, abs=0.0), path
    else:
        assert a == b, path


# --- the scenario.md example ---------------------------------------------------------------------


def test_spec_example_parses_to_hand_computed_si() -> None:
    scenario = load_scenario(DATA / "spec_example_deep_hole.yaml")
    assert scenario.name == "Cable pickup against a stuck tool"
    assert scenario.source == DATA / "spec_example_deep_hole.yaml"
    well = scenario.well
    assert well.shape is WellShape.VERTICAL
    assert well.depth == pytest.approx(20000 * FT, rel=1e-14)
    assert well.hole_diameter == pytest.approx(6 * IN, rel=1e-14)
    assert well.fluid_density == 0.0
    assert well.tortuosity is not None
    assert well.tortuosity.amplitude == pytest.approx(DEG, rel=1e-14)
    assert well.tortuosity.period == pytest.approx(100 * FT, rel=1e-14)

    cable, pipe, tool, jar, accelerator, fish = scenario.string
    assert [s.kind for s in scenario.string] == [
        SectionKind.CABLE, SectionKind.PIPE, SectionKind.TOOL,
        SectionKind.JAR, SectionKind.ACCELERATOR, SectionKind.FISH,
    ]  # fmt: skip
    assert cable.name == "cable" and cable.length == pytest.approx(11414 * FT, rel=1e-14)
    assert cable.od == pytest.approx(0.464 * IN, rel=1e-14) and cable.id == 0.0
    assert cable.weight_per_length == pytest.approx(0.321 * LBF / FT, rel=1e-14)
    assert cable.stretch == pytest.approx(0.770 / (1000 * LBF * 1000), rel=1e-12)
    assert pipe.name is None and pipe.material == STEEL
    assert (pipe.length, pipe.od, pipe.id) == pytest.approx((6000 * FT, 5.5 * IN, 4.778 * IN), rel=1e-14)
    assert tool.name == "toolstring" and tool.weight == pytest.approx(770 * LBF, rel=1e-14)
    assert (tool.length, tool.od, tool.id) == pytest.approx((30 * FT, 3.5 * IN, 1.5 * IN), rel=1e-14)
    assert jar.stroke == pytest.approx(3.5 * IN, rel=1e-14)
    assert (jar.up_release, jar.down_release) == pytest.approx((4000 * LBF, 2000 * LBF), rel=1e-14)
    assert accelerator.stroke == pytest.approx(8 * IN, rel=1e-14)
    assert accelerator.stiffness == pytest.approx(500 * LBF / IN, rel=1e-14)
    assert fish.weight == pytest.approx(220 * LBF, rel=1e-14) and fish.length == pytest.approx(10 * FT)

    bottom = scenario.bottom
    assert bottom.condition is BottomCondition.FREE
    assert bottom.release_force == pytest.approx(1000 * LBF, rel=1e-14)
    assert bottom.stiffness == pytest.approx(200000 * LBF / IN, rel=1e-14)
    assert bottom.bit_torque == pytest.approx(1000 * FT * LBF, rel=1e-14)
    assert bottom.bit_stick is not None and (bottom.bit_stick.at, bottom.bit_stick.release_at) == (0.0, None)

    surface = scenario.surface
    assert np.array(surface.velocity) == pytest.approx(np.array([[0.0, -1.524], [30.0, -1.524]]), rel=1e-14)
    assert surface.position is None
    assert np.array(surface.rotary_speed) == pytest.approx(np.array([[0, 100 * RPM], [30, 100 * RPM]]), rel=1e-14)
    assert surface.torque_limit == pytest.approx(7000 * FT * LBF, rel=1e-14)

    assert scenario.friction is not None
    assert (scenario.friction.dynamic, scenario.friction.static) == (0.25, 0.30)
    assert scenario.friction.sticking_velocity == pytest.approx(0.01 * FT / 60, rel=1e-14)
    assert (scenario.damping.viscous, scenario.damping.stiffness_proportional) == (0.0, 0.0)
    assert scenario.initial is InitialState.REST

    solver = scenario.solver
    assert solver.element_length == pytest.approx(50 * FT, rel=1e-14)
    assert (solver.dt, solver.duration, solver.scheme) == (1e-3, 5.0, SchemeName.SIMPLE)
    assert len(solver.refine) == 1
    window = solver.refine[0]
    assert (window.start, window.end, window.dt) == pytest.approx((3.2, 4.2, 1e-4), rel=1e-14)
    assert solver.output_interval == pytest.approx(0.01, rel=1e-14)
    assert (solver.tolerance, solver.max_iterations) == (SolverSpec.tolerance, SolverSpec.max_iterations)
    assert [p.name for p in scenario.probes] == ["midpoint"]
    assert scenario.probes[0].md == pytest.approx(5707 * FT, rel=1e-14)


def test_verbatim_spec_example_is_rejected_because_its_string_is_longer_than_its_hole() -> None:
    path = DATA / "spec_example.yaml"
    with pytest.raises(ScenarioError) as caught:
        load_scenario(path)
    text = path.read_text()
    message = str(caught.value)
    assert message.startswith(f"{path}:{line_of(text, 'string:')}: string: the string is 17466 ft")
    assert f"well.depth is 11414 ft (3478.99 m) (line {line_of(text, 'depth:')})" in message


# --- units: SI, oilfield and mixed give the same scenario ------------------------------------------

SI_TEXT = textwrap.dedent(
    """\
    name: base
    well:
      shape: vertical
      depth: 3048
      hole_diameter: "0.1524 m"
    string:
      - cable: {name: cable, length: "2743.2 m", diameter: "11.7856 mm", weight: "4.684642842843244 N/m",
                stretch: "1.7310288618677711e-7 1/N"}
      - tool: {name: toolstring, length: 9.144, od: "0.0889 m", id: "38.1 mm", weight: "3425.1306437505855 N"}
    bottom: {condition: stuck}
    surface:
      motion:
        velocity: [[0, -1.524], ["30 s", "-1.524 m/s"]]
    friction: {dynamic: 0.25, static: 0.3}
    solver:
      element_length: "15.24 m"
      dt: 0.001
      duration: 5
    probes:
      - {name: midpoint, md: "1371.6 m"}
    """
)


def test_si_and_oilfield_files_give_equal_scenarios() -> None:
    assert_close(parse_scenario(SI_TEXT), parse_scenario(BASE))


def test_mixed_units_give_the_same_scenario() -> None:
    mixed = variant('length: "9000 ft"', 'length: "2.7432 km"')
    mixed = variant('diameter: "0.464 in"', 'diameter: "0.0117856 m"', mixed)
    mixed = variant('dt: "1 ms"', 'dt: "1e-3"', mixed)  # YAML 1.1 reads 1e-3 as text: still SI seconds
    mixed = variant('["30 s", "-300 ft/min"]', '["0.5 min", "-1.524 m/s"]', mixed)
    assert_close(parse_scenario(mixed), parse_scenario(BASE))


def test_defaults_of_omitted_parts() -> None:
    text = variant("friction: {dynamic: 0.25, static: 0.3}\n", "")
    text = variant("bottom: {condition: stuck}\n", "", text)
    scenario = parse_scenario(variant("name: base\n", "", text))
    assert scenario.name == "scenario" and scenario.friction is None and scenario.source is None
    assert scenario.bottom.condition is BottomCondition.FREE
    assert scenario.initial is InitialState.REST and scenario.solver.scheme is SchemeName.SIMPLE
    assert scenario.solver.output_interval == pytest.approx(10 * 1e-3, rel=1e-14)  # 10·dt
    assert scenario.string_length == pytest.approx(9030 * FT, rel=1e-14)


def test_name_defaults_to_the_file_stem(tmp_path: Path) -> None:
    path = tmp_path / "pickup_job.yaml"
    path.write_text(variant("name: base\n", ""))
    scenario = load_scenario(path)
    assert scenario.name == "pickup_job" and scenario.source == path


def test_friction_static_factor_damping_initial_and_solver_options() -> None:
    text = variant(
        "friction: {dynamic: 0.25, static: 0.3}",
        'friction: {dynamic: 0.25, static_factor: 1.2, sticking_velocity: "0.1 ft/s"}\n'
        'damping: {viscous: "2 lbf*s/ft^2", stiffness_proportional: "0.5 ms"}\n'
        "initial: steady",
    )
    text = variant(
        'duration: "5 s"',
        'duration: "5 s"\n  scheme: forward\n  output_interval: "5 ms"\n  tolerance: 1.0e-9\n  max_iterations: 50',
        text,
    )
    scenario = parse_scenario(text)
    assert scenario.friction is not None
    assert scenario.friction.static == pytest.approx(1.2 * 0.25, rel=1e-15)
    assert scenario.friction.sticking_velocity == pytest.approx(0.1 * FT, rel=1e-14)
    assert scenario.damping.viscous == pytest.approx(2 * LBF / FT**2, rel=1e-14)
    assert scenario.damping.stiffness_proportional == pytest.approx(5e-4, rel=1e-14)
    assert scenario.initial is InitialState.STEADY
    solver = scenario.solver
    assert (solver.scheme, solver.tolerance, solver.max_iterations) == (SchemeName.FORWARD, 1e-9, 50)
    assert solver.output_interval == pytest.approx(5e-3, rel=1e-14)


def test_pipe_material_weight_and_makeup_torque() -> None:
    text = variant(
        '  - tool: {name: toolstring, length: "30 ft", od: "3.5 in", id: "1.5 in", weight: "770 lb"}',
        '  - pipe: {length: "30 ft", od: "2.875 in", id: "2.441 in", weight: "6.5 lb/ft",\n'
        '           makeup_torque: "2000 ft*lbf",\n'
        '           material: {E: "16e6 psi", nu: 0.33, density: "0.163 lb/in^3"}}',
    )
    pipe = parse_scenario(text).string[1]
    assert pipe.kind is SectionKind.PIPE and pipe.id == pytest.approx(2.441 * IN, rel=1e-14)
    assert pipe.weight_per_length == pytest.approx(6.5 * LBF / FT, rel=1e-14)
    assert pipe.makeup_torque == pytest.approx(2000 * FT * LBF, rel=1e-14)
    assert pipe.material.youngs_modulus == pytest.approx(16e6 * LBF / IN**2, rel=1e-14)
    assert pipe.material.poisson_ratio == 0.33
    assert pipe.material.density == pytest.approx(0.163 * si.POUND_MASS / IN**3, rel=1e-14)


def test_position_profile_and_rotation() -> None:
    text = variant(
        'velocity: [["0 s", "-300 ft/min"], ["30 s", "-300 ft/min"]]',
        'position: [["0 s", "0 ft"], ["5 s", "-20 ft"]]\n'
        '  rotation: {rpm: [[0, 0], ["2 s", 60]], torque_limit: "5 kN*m"}',
    )
    surface = parse_scenario(text).surface
    assert surface.velocity is None
    assert np.array(surface.position) == pytest.approx(np.array([[0.0, 0.0], [5.0, -20 * FT]]), rel=1e-14)
    assert np.array(surface.rotary_speed) == pytest.approx(np.array([[0.0, 0.0], [2.0, 60 * RPM]]), rel=1e-14)
    assert surface.torque_limit == pytest.approx(5000.0, rel=1e-14)


def test_bottom_conditions() -> None:
    spring = parse_scenario(variant("{condition: stuck}", '{condition: spring, stiffness: "200000 lbf/in"}'))
    assert spring.bottom.condition is BottomCondition.SPRING
    assert spring.bottom.stiffness == pytest.approx(200000 * LBF / IN, rel=1e-14)
    until = parse_scenario(
        variant("{condition: stuck}", '{condition: stuck_until, release_force: "1000 lbf",'
                ' bit_stick: {at: "1 s", release_at: "2 s"}}')
    )  # fmt: skip
    assert until.bottom.release_force == pytest.approx(1000 * LBF, rel=1e-14)
    assert until.bottom.bit_stick is not None
    assert (until.bottom.bit_stick.at, until.bottom.bit_stick.release_at) == (1.0, 2.0)


def test_live_mode_makes_duration_optional_and_drops_motion(tmp_path: Path) -> None:
    path = tmp_path / "live.yaml"
    path.write_text(variant('  duration: "5 s"\n', ""))
    live = load_scenario(path, live=True)
    assert live.solver.duration == math.inf
    assert live.surface.velocity is None and live.surface.position is None
    with pytest.raises(ScenarioError) as caught:
        load_scenario(path)
    assert (
        str(caught.value) == f'{path}:{line_of(path.read_text(), "solver:")}: solver: missing required key "duration"'
    )


# --- well shapes ---------------------------------------------------------------------------------

WELL = 'well:\n  shape: vertical\n  depth: "10000 ft"\n  hole_diameter: "6 in"\n'


def with_well(lines: str) -> str:
    return variant(WELL, "well:\n" + textwrap.indent(textwrap.dedent(lines), "  "))


def test_slant_default_build_rate_is_3_deg_per_100_ft() -> None:
    """30° at 3°/100 ft takes 1000 ft: build_end = kickoff + 1000 ft."""
    well = parse_scenario(
        with_well('shape: slant\ndepth: "10000 ft"\nhole_diameter: "6 in"\nkickoff: "1000 ft"\ninclination: 30\n')
    ).well
    assert well.shape is WellShape.SLANT
    assert well.kickoff == pytest.approx(1000 * FT, rel=1e-14)
    assert well.inclination == pytest.approx(30 * DEG, rel=1e-14)
    assert well.build_end == pytest.approx(2000 * FT, rel=1e-12)
    given = parse_scenario(
        with_well('shape: slant\ndepth: 3048\nhole_diameter: 0.15\nkickoff: 300\ninclination: "0.5 rad"\n'
                  "build_end: 600\n")
    ).well  # fmt: skip
    assert (given.build_end, given.inclination) == (600.0, 0.5)


def test_l_and_s_shapes() -> None:
    l_shape = parse_scenario(
        with_well(
            'shape: l_shape\ndepth: "10000 ft"\nhole_diameter: "6 in"\nkickoff: "3000 ft"\nbuild_end: "4000 ft"\n'
        )
    ).well
    assert (l_shape.kickoff, l_shape.build_end) == pytest.approx((3000 * FT, 4000 * FT), rel=1e-14)
    s_shape = parse_scenario(
        with_well(
            'shape: s_shape\ndepth: "10000 ft"\nhole_diameter: "6 in"\n'
            'kickoff: "1000 ft"\nbuild_end: "2000 ft"\n'
            'inclination: "30 deg"\ndrop_start: "5000 ft"\ndrop_end: "6000 ft"\n'
        )
    ).well
    assert (s_shape.drop_start, s_shape.drop_end) == pytest.approx((5000 * FT, 6000 * FT), rel=1e-14)
    assert s_shape.inclination == pytest.approx(30 * DEG, rel=1e-14)


def test_s_shape_out_of_order_names_both_keys() -> None:
    text = with_well(
        'shape: s_shape\ndepth: "10000 ft"\nhole_diameter: "6 in"\n'
        'kickoff: "1000 ft"\nbuild_end: "2000 ft"\n'
        'inclination: 30\ndrop_start: "1500 ft"\ndrop_end: "6000 ft"\n'
    )
    message = str(error_of(text))
    assert message == (
        f"scenario.yaml:{line_of(text, 'drop_start')}: well.drop_start: "
        '"1500 ft" must be deeper than '
        'well.build_end ("2000 ft")'
    )


def test_shape_parameters_are_required_and_foreign_ones_rejected() -> None:
    text = with_well('shape: slant\ndepth: "10000 ft"\nhole_diameter: "6 in"\nkickoff: "1000 ft"\n')
    assert str(error_of(text)) == (
        f'scenario.yaml:{line_of(text, "well:")}: well: missing required key "inclination" for shape "slant"'
    )
    text = with_well('depth: "10000 ft"\nhole_diameter: "6 in"\nkickoff: "1000 ft"\n')
    assert str(error_of(text)) == (
        f'scenario.yaml:{line_of(text, "kickoff")}: well.kickoff: not used by shape "vertical" '
        "(only by slant, l_shape, s_shape)"
    )


def test_survey_stations_in_degrees_and_depth_from_the_last_station() -> None:
    text = with_well(
        'shape: survey\nhole_diameter: "6 in"\n'
        'stations: [["0 ft", 0, 0], ["3000 ft", 5, 45], ["10000 ft", "30 deg", "0.5 rad"]]\n'
    )
    well = parse_scenario(text).well
    assert well.shape is WellShape.SURVEY
    assert np.array(well.stations) == pytest.approx(
        np.array([(0.0, 0.0, 0.0), (3000 * FT, 5 * DEG, 45 * DEG), (10000 * FT, 30 * DEG, 0.5)]), rel=1e-14
    )
    assert well.depth == pytest.approx(10000 * FT, rel=1e-14)


def test_survey_station_out_of_order_points_at_its_line() -> None:
    text = with_well(
        'shape: survey\nhole_diameter: "6 in"\nstations:\n  - ["0 ft", 0, 0]\n  - ["3000 ft", 5, 45]\n'
        '  - ["2000 ft", 5, 45]\n'
    )
    message = str(error_of(text))
    assert message == (
        f"scenario.yaml:{line_of(text, '2000 ft')}: well.stations[2]: station md 2000 ft (609.6 m) is not "
        "deeper than the station before it"
    )


def test_survey_csv_file_with_units_in_the_header(tmp_path: Path) -> None:
    (tmp_path / "surveys").mkdir()
    (tmp_path / "surveys" / "well.csv").write_text(
        "# exported survey\nMD [ft], Inclination (deg), Azimuth, TVD [ft]\n"
        "0, 0, 0, 0\n\n5000, 10.5, 90, 4990\n"
        "10000, 20, 180, 9900\n"
    )
    path = tmp_path / "job.yaml"
    path.write_text(with_well('shape: survey\ndepth: "10000 ft"\nhole_diameter: "6 in"\nfile: surveys/well.csv\n'))
    well = load_scenario(path).well
    assert np.array(well.stations) == pytest.approx(
        np.array([(0.0, 0.0, 0.0), (5000 * FT, 10.5 * DEG, 90 * DEG), (10000 * FT, 20 * DEG, 180 * DEG)]),
        rel=1e-14,
    )
    (tmp_path / "surveys" / "well.csv").write_text("md,inclination,azimuth\n0,0,0\n1000,3,10\n")
    well = load_scenario(path).well  # md without a unit is metres
    assert np.array(well.stations) == pytest.approx(np.array([[0, 0, 0], [1000, 3 * DEG, 10 * DEG]]), rel=1e-14)


@pytest.mark.parametrize(
    ("csv_text", "problem"),
    [
        (
            "md [ft],inclination,azimuth\n0,0,0\n900,3,0\n800,3,0\n",
            "well.csv:4: station md 800 ft (243.84 m) is not deeper",
        ),
        ("md [ft],inclination\n0,0\n900,3\n", "well.csv:1: header row lacks column azimuth"),
        ("md [ft],inclination,azimuth\n0,0,0\n900,x,0\n", "well.csv:3: inclination 'x' is not a number"),
        (
            "md [lbf],inclination,azimuth\n0,0,0\n900,3,0\n",
            "well.csv:1: column 'md [lbf]': \"1 lbf\" is a force",
        ),
        ("md,inclination,azimuth\n0,0,0\n", "a survey needs at least two stations, got 1"),
    ],
)
def test_survey_csv_errors_name_the_csv_line(tmp_path: Path, csv_text: str, problem: str) -> None:
    (tmp_path / "well.csv").write_text(csv_text)
    path = tmp_path / "job.yaml"
    text = with_well('shape: survey\ndepth: "10000 ft"\nhole_diameter: "6 in"\nfile: well.csv\n')
    path.write_text(text)
    with pytest.raises(ScenarioError) as caught:
        load_scenario(path)
    message = str(caught.value)
    assert message.startswith(f"{path}:{line_of(text, 'file:')}: well.file: ")
    assert problem in message


def test_missing_survey_file_names_its_path(tmp_path: Path) -> None:
    path = tmp_path / "job.yaml"
    path.write_text(with_well('shape: survey\nhole_diameter: "6 in"\nfile: nowhere.csv\n'))
    with pytest.raises(ScenarioError, match=r"well\.file: cannot read survey file '.*nowhere\.csv'"):
        load_scenario(path)


# --- bad input: each a ScenarioError (exit 2) naming file, line and key ----------------------------


def test_unknown_key_names_file_line_key_and_suggests_the_right_one() -> None:
    path = DATA / "unknown_key.yaml"
    with pytest.raises(ScenarioError) as caught:
        load_scenario(path)
    assert caught.value.exit_code == 2
    assert str(caught.value) == (
        f'{path}:6: well.hole_diamter: unknown key (did you mean "hole_diameter"?); '
        "valid keys: depth, fluid_density, hole_diameter, shape, tortuosity"
    )


def test_unknown_key_in_a_string_item_and_at_top_level() -> None:
    text = variant('weight: "770 lb"}', 'wieght: "770 lb"}')
    message = str(error_of(text))
    assert message.startswith(
        f'scenario.yaml:{line_of(text, "wieght")}: string[1].tool.wieght: unknown key (did you mean "weight"?)'
    )
    text = variant("friction:", "fricton:")
    assert str(error_of(text)).startswith(
        f'scenario.yaml:{line_of(text, "fricton")}: fricton: unknown key (did you mean "friction"?)'
    )


def test_wrong_unit_dimension_is_a_unit_error_with_file_line_and_path() -> None:
    path = DATA / "wrong_unit.yaml"
    with pytest.raises(UnitError) as caught:
        load_scenario(path)
    assert str(caught.value) == (
        f'{path}:8: string[2].tool.weight: "770 ft" is a length, expected a force (e.g. "770 lbf" or "3425.13 N")'
    )
    assert caught.value.exit_code == 2


def test_negative_length() -> None:
    text = variant('length: "30 ft"', 'length: "-30 ft"')
    assert str(error_of(text)) == (
        f'scenario.yaml:{line_of(text, "-30 ft")}: string[1].tool.length: "-30 ft" must be greater than zero'
    )


def test_string_longer_than_the_hole_names_both_lengths() -> None:
    text = variant('length: "9000 ft"', 'length: "9980 ft"')
    assert str(error_of(text)) == (
        f"scenario.yaml:{line_of(text, 'string:')}: string: the string is 10010 ft (3051.05 m) long, "
        f"longer than the hole: well.depth is 10000 ft (3048 m) (line {line_of(text, 'depth:')})"
    )


def test_missing_file(tmp_path: Path) -> None:
    path = tmp_path / "nope.yaml"
    with pytest.raises(ScenarioError) as caught:
        load_scenario(path)
    assert str(caught.value) == f"{path}: no such scenario file"
    assert caught.value.exit_code == 2


def test_malformed_yaml_reports_the_yaml_line() -> None:
    path = DATA / "malformed.yaml"
    with pytest.raises(ScenarioError) as caught:
        load_scenario(path)
    assert str(caught.value) == (
        f"{path}:8: malformed YAML: expected ',' or ']', but got '<stream end>' "
        "(while parsing a flow sequence that starts at line 7)"
    )
    text = variant("  shape: vertical\n", "  shape: vertical\n   depth: 3\n")
    assert str(error_of(text)).startswith(f"scenario.yaml:{line_of(text, 'depth: 3')}: malformed YAML: ")


def test_duplicate_names() -> None:
    text = variant('{name: midpoint, md: "4500 ft"}', '{name: midpoint, md: "4500 ft"}\n  - {name: midpoint, md: 10}')
    first = line_of(text, "4500 ft")
    assert str(error_of(text)) == (
        f'scenario.yaml:{line_of(text, "md: 10")}: probes[1].name: duplicate name "midpoint" '
        f"(already used at line {first})"
    )
    text = variant("{name: midpoint,", "{name: toolstring,")
    assert f'probes[0].name: duplicate name "toolstring" (already used at line {line_of(text, "tool:")})' in str(
        error_of(text)
    )
    text = variant("{name: midpoint,", "{name: surface,")
    assert 'probes[0].name: "surface" is a built-in probe name; choose another' in str(error_of(text))


def test_missing_required_key() -> None:
    text = variant('  hole_diameter: "6 in"\n', "")
    assert str(error_of(text)) == 'scenario.yaml:2: well: missing required key "hole_diameter"'
    text = variant('  element_length: "50 ft"\n', "")
    assert str(error_of(text)) == (
        f'scenario.yaml:{line_of(text, "solver:")}: solver: missing required key "element_length"'
    )
    assert str(error_of("name: x\n")) == 'scenario.yaml:1: missing required key "well"'


def test_static_friction_below_dynamic() -> None:
    text = variant("static: 0.3", "static: 0.2")
    assert str(error_of(text)) == (
        f"scenario.yaml:{line_of(text, 'static: 0.2')}: friction.static: 0.2 is less than "
        "friction.dynamic (0.25); static friction must be at least the dynamic one"
    )


@pytest.mark.parametrize(
    ("old", "new", "at", "message"),
    [
        (
            "static: 0.3",
            "static: 0.3, static_factor: 1.2",
            "static_factor",
            'give "static" or "static_factor", not both',
        ),
        ("static: 0.3", "static_factor: 0.9", "static_factor", "0.9 must be at least 1"),
        ("dynamic: 0.25", "dynamic: -0.25", "dynamic", "-0.25 must not be negative"),
        (
            "{condition: stuck}",
            "{condition: stuck_until}",
            "bottom:",
            'missing required key "release_force" for condition',
        ),
        (
            "{condition: stuck}",
            "{condition: spring}",
            "bottom:",
            'missing required key "stiffness" for condition',
        ),
        (
            "{condition: stuck}",
            "{condition: stuk}",
            "bottom:",
            '"stuk" is not one of free | stuck | stuck_until | spring',
        ),
        (
            'id: "1.5 in"',
            'id: "3.5 in"',
            "tool:",
            'string[1].tool.id: "3.5 in" must be smaller than od ("3.5 in")',
        ),
        (
            'md: "4500 ft"',
            'md: "10100 ft"',
            "10100",
            'probes[0].md: "10100 ft" is below TD (well.depth 10000 ft (3048 m))',
        ),
        ('["30 s", "-300 ft/min"]', '["0 s", "-300 ft/min"]', "velocity", "must be after the previous time"),
        (
            "velocity: [",
            "position: [[0, 0]]\n    velocity: [",
            "motion:",
            'surface.motion: needs exactly one of "velocity" or "position"',
        ),
        ('dt: "1 ms"', 'dt: "0 ms"', "dt:", 'solver.dt: "0 ms" must be greater than zero'),
        (
            'duration: "5 s"',
            'duration: "5 s"\n  scheme: simpel',
            "simpel",
            '"simpel" is not one of simple | forward (did you mean "simple"?)',
        ),
        (
            'duration: "5 s"',
            'duration: "5 s"\n  refine: [{from: "4 s", to: "6 s", dt: "0.1 ms"}]',
            "refine",
            'solver.refine[0].to: "6 s" is past solver.duration',
        ),
        (
            'duration: "5 s"',
            'duration: "5 s"\n  max_iterations: 2.5',
            "max_iterations",
            "expected a whole number, got 2.5",
        ),
        ("  - tool:", "  - tol:", "tol:", 'string[1]: unknown item "tol" (did you mean "tool"?)'),
        ("  - tool:", "  - jar:", "jar:", 'a jar needs "up_release", "down_release" or both'),
        ("name: base", "name: [a, b]", "name:", "name: expected a single value, got a list"),
        (
            "  shape: vertical",
            "  shape: vertical\n  shape: slant",
            "slant",
            "well.shape: duplicate key (first given at line 3)",
        ),
        (
            '  hole_diameter: "6 in"',
            '  hole_diameter: "6 in"\n  tortuosity: [1 deg, 100 ft]',
            "tortuosity",
            "expected a mapping (key: value), got a list",
        ),
        ("static: 0.3", 'static: "0.3 ft"', "static", 'expected a plain number, got "0.3 ft"'),
    ],
)
def test_bad_values(old: str, new: str, at: str, message: str) -> None:
    text = variant(old, new)
    error = str(error_of(text))
    assert error.startswith(f"scenario.yaml:{line_of(text, at)}: ")
    assert message in error


def test_whole_file_of_the_wrong_kind() -> None:
    assert str(error_of("")) == "scenario.yaml:1: the scenario is empty"
    assert str(error_of("- a\n- b\n")) == "scenario.yaml:1: expected a mapping (key: value), got a list"


def test_parse_scenario_text_is_parse_scenario() -> None:
    assert parse_scenario_text is parse_scenario
    assert isinstance(parse_scenario_text(BASE), Scenario)


# --- robustness (issue 8): never a traceback, never a hang, absurd magnitudes refused --------------

DEEP_LIST = "[" * 5000 + "]" * 5000
DEEP_MAP = "{a: " * 5000 + "1" + "}" * 5000
ALIAS_BOMB = "".join(f"x{k}: &a{k} [{', '.join([f'*a{k - 1}'] * 10)}]\n" for k in range(1, 8))


@pytest.mark.parametrize(
    ("old", "new", "at", "path", "message"),
    [
        pytest.param('depth: "10000 ft"', "depth: " + "9" * 5000, "depth", "well.depth",
                     "a number of 5000 digits: too large", id="int_beyond_str_digits"),
        pytest.param('dt: "1 ms"', "dt: " + "9" * 400, "dt:", "solver.dt", "a number of 400 digits",
                     id="int_beyond_float"),
        pytest.param("shape: vertical", "shape: [vertical]", "shape", "well.shape",
                     "expected a single value, got a list", id="shape_list"),
        pytest.param("shape: vertical", "shape: {vertical: 1}", "shape", "well.shape",
                     "expected a single value, got a mapping", id="shape_mapping"),
        pytest.param('depth: "10000 ft"', 'depth: !!int "10000 ft"', "depth", "well.depth",
                     "the YAML tag !!int is not supported", id="tag_int"),
        pytest.param('depth: "10000 ft"', 'depth: !!python/object/apply:os.system ["true"]', "depth", "well.depth",
                     "the YAML tag !!python/object/apply:os.system is not supported", id="tag_python"),
        pytest.param("name: base", "name: !custom base", "name", "name", "the YAML tag !custom", id="tag_custom"),
        pytest.param("name: base", f"name: {DEEP_LIST}", "name", "name[0][0][0]", "nested more than 32 levels deep",
                     id="nested_lists"),
        pytest.param("name: base", f"name: {DEEP_MAP}", "name", "name.a.a.a", "nested more than 32 levels deep",
                     id="nested_mappings"),
        pytest.param("name: base", f"name: base\n{ALIAS_BOMB}", "x6:", "x6[7]", "more than 1,000,000 YAML values",
                     id="alias_bomb"),
        pytest.param('depth: "10000 ft"', 'depth: "1e30 ft"', "depth", "well.depth",
                     "deeper than any well: at most 164042 ft (50000 m)", id="depth_1e30_ft"),
        pytest.param('hole_diameter: "6 in"', 'hole_diameter: "6 in"\n  tortuosity: {amplitude: 1, period: "0.001 ft"}',
                     "tortuosity", "well.tortuosity.period", "more than 200,000; use a period of at least",
                     id="tortuosity_period_0.001_ft"),
        pytest.param('element_length: "50 ft"', 'element_length: "1e-300 ft"', "element_length",
                     "solver.element_length", "shorter than any string item: at least", id="element_length_1e-300_ft"),
        pytest.param('element_length: "50 ft"', 'element_length: "0.04 ft"', "element_length",
                     "solver.element_length", "into 2.26e+05 nodes, more than 200,000; use an element length of at least 0.0451958 ft",
                     id="node_cap"),
        pytest.param('dt: "1 ms"', 'dt: "1e-300 s"', "dt:", "solver.dt", "shorter than the smallest time step",
                     id="dt_underflows"),
        pytest.param('dt: "1 ms"', 'dt: "10 s"', "dt:", "solver.dt", 'longer than solver.duration ("5 s")',
                     id="dt_beyond_duration"),
        pytest.param('dt: "1 ms"', 'dt: "1 ms"\n  output_interval: "0.1 ms"', "output_interval",
                     "solver.output_interval", 'shorter than solver.dt ("1 ms")', id="dt_beyond_output_interval"),
        pytest.param('duration: "5 s"', 'duration: "1e6 s"', "dt:", "solver.dt", "1e+09 steps, more than 1e+08",
                     id="step_cap"),
        pytest.param('duration: "5 s"', 'duration: "2e4 s"\n  output_interval: "1 ms"', "output_interval",
                     "solver.output_interval", "more than 5e+07; use an output interval of at least",
                     id="output_value_cap"),
        pytest.param('duration: "5 s"', 'duration: "5 s"\n  refine: [{from: "1 s", to: "2 s", dt: "2 ms"}]',
                     "refine", "solver.refine[0].dt", "larger than solver.dt", id="refine_dt_beyond_dt"),
        pytest.param('duration: "5 s"', 'duration: "5 s"\n  max_iterations: 100000000', "max_iterations",
                     "solver.max_iterations", "more than 1000 iterations", id="iteration_cap"),
        pytest.param('od: "3.5 in"', 'od: "1e30 in"', "tool:", "string[1].tool.od",
                     'not smaller than the hole: well.hole_diameter is "6 in" (line 5)', id="tool_od_1e30_in"),
        pytest.param('od: "3.5 in"', 'od: "6 in"', "tool:", "string[1].tool.od", "not smaller than the hole",
                     id="od_equals_hole"),
        pytest.param('diameter: "0.464 in"', 'diameter: "1e-9 in"', "cable:", "string[0].cable.diameter",
                     "thinner than any string item", id="cable_hair"),
        pytest.param('["30 s", "-300 ft/min"]', '["30 s", "-300 ft/s"]', "velocity",
                     "surface.motion.velocity[1][1]", "faster than any surface equipment moves: at most 5905.51 ft/min",
                     id="surface_speed"),
        pytest.param('velocity: [["0 s", "-300 ft/min"], ["30 s", "-300 ft/min"]]',
                     'position: [["0 s", "0 ft"], ["1 s", "-100 ft"]]', "position",
                     "surface.motion.position[1][1]", "a speed beyond any surface equipment", id="position_speed"),
        pytest.param("motion:", 'rotation: {rpm: [[0, 5000]]}\n  motion:', "rotation", "surface.rotation.rpm[0][1]",
                     "faster than any top drive turns: at most 600 RPM", id="rotary_speed"),
        pytest.param('hole_diameter: "6 in"', 'hole_diameter: "6 in"\n  fluid_density: "12 kg/cm^3"', "fluid_density",
                     "well.fluid_density", "denser than any well fluid: at most 25.0362 ppg (3000 kg/m^3)",
                     id="fluid_density"),
        pytest.param("dynamic: 0.25, static: 0.3", "dynamic: 2", "friction", "friction.dynamic",
                     "more than any friction coefficient: at most 1.5", id="friction"),
        pytest.param("static: 0.3", "static_factor: 7", "friction", "friction.static_factor",
                     "makes the static friction 1.75", id="static_factor"),
        pytest.param('weight: "770 lb"', 'weight: "1e7 lb"', "tool:", "string[1].tool.weight",
                     "makes the tool denser than any material", id="tool_weight"),
        pytest.param('weight: "770 lb"', 'weight: "1 lb"', "tool:", "string[1].tool.weight",
                     "makes the tool lighter than any material", id="tool_weightless"),
        pytest.param('stretch: "0.770 ft/kft/klb"', 'stretch: "1e-12 ft/kft/klb"', "stretch",
                     "string[0].cable.stretch", "makes the cable's equivalent modulus", id="cable_modulus"),
        pytest.param('id: "1.5 in"', 'id: "3.49999 in"', "tool:", "string[1].tool.id",
                     "thinner than any tube", id="wall"),
        pytest.param("{condition: stuck}", '{condition: spring, stiffness: "1e30 lbf/in"}', "bottom",
                     "bottom.stiffness", "stiffer than any spring", id="spring"),
        pytest.param("{condition: stuck}", '{condition: spring, stiffness: "1e-6 lbf/in"}', "bottom",
                     "bottom.stiffness", "softer than any spring: at least 0.571015 lbf/in (100 N/m)", id="soft_spring"),
        pytest.param("{condition: stuck}", '{condition: stuck}\ndamping: {viscous: "1e30 lbf*s/ft^2"}', "damping",
                     "damping.viscous", "more than any fluid's drag", id="viscous_damping"),
        pytest.param("{condition: stuck}", '{condition: stuck}\ndamping: {stiffness_proportional: "1e300 s"}',
                     "damping", "damping.stiffness_proportional", "more than an overdamped string needs",
                     id="stiffness_damping"),
        pytest.param('velocity: [["0 s", "-300 ft/min"], ["30 s", "-300 ft/min"]]',
                     "velocity: [" + ", ".join(f"[{t}, -1]" for t in range(10001)) + "]", "velocity",
                     "surface.motion.velocity", "10,001 points, more than 10,000", id="profile_points"),
        pytest.param('duration: "5 s"', 'duration: "5 s"\n  refine: [' + ", ".join(
                     f'{{from: {t / 1000}, to: {(t + 0.5) / 1000}, dt: 1e-4}}' for t in range(1001)) + "]",
                     "refine", "solver.refine", "1,001 refine windows, more than 1,000", id="refine_windows"),
        pytest.param('  - {name: midpoint, md: "4500 ft"}', "\n".join(
                     f"  - {{name: p{k}, md: {k}}}" for k in range(1001)), "probes:", "probes",
                     "1,001 probes, more than 1,000", id="probes"),
    ],
)  # fmt: skip
def test_absurd_and_pathological_values_are_one_line_errors_naming_file_line_and_key(
    old: str, new: str, at: str, path: str, message: str
) -> None:
    text = variant(old, new)
    error = str(error_of(text))
    assert "\n" not in error
    assert error.startswith(f"scenario.yaml:{line_of(text, at)}: {path}"), error
    assert message in error, error


@pytest.mark.parametrize(
    ("old", "new"),
    [
        pytest.param('hole_diameter: "6 in"', 'hole_diameter: "6 in"\n  fluid_density: "2999 kg/m^3"', id="mud"),
        pytest.param("dynamic: 0.25, static: 0.3", "dynamic: 1.5", id="friction"),
        pytest.param('["30 s", "-300 ft/min"]', '["30 s", "-30 m/s"]', id="speed"),
        pytest.param('element_length: "50 ft"', 'element_length: "0.046 ft"\n  output_interval: "1 s"', id="nodes"),
        pytest.param('od: "3.5 in"', 'od: "5.99 in"', id="clearance"),
    ],
)
def test_values_just_inside_the_bounds_load(old: str, new: str) -> None:
    """The bounds of athena_ros/limits.py are where they say (each neighbour above is refused)."""
    assert isinstance(parse_scenario(variant(old, new)), Scenario)


def test_a_profile_step_is_not_an_acceleration_error() -> None:
    """A 10 ms ramp to pick-up speed (two_pipe_pickup_stuck_bit.yaml: 3 g) is the usual idealised step."""
    text = variant('velocity: [["0 s", "-300 ft/min"], ["30 s", "-300 ft/min"]]',
                   'velocity: [["0 s", "0 ft/min"], ["0.001 s", "-300 ft/min"]]')  # fmt: skip
    assert np.array(parse_scenario(text).surface.velocity) == pytest.approx(np.array([[0, 0], [1e-3, -1.524]]))


def test_recursive_alias_and_yaml_reader_errors_are_one_line() -> None:
    text = variant("name: base", "name: base\nx: &a [1, *a]")
    assert str(error_of(text)) == f"scenario.yaml:{line_of(text, '*a')}: x[1]: the alias *a refers to its own anchor"
    text = variant("name: base", "name: ba\x07se")
    assert str(error_of(text)) == (
        "scenario.yaml:1: malformed YAML: special characters are not allowed (character #x7)"
    )


def test_an_unexpected_failure_inside_loading_is_a_scenario_error_at_the_value_read_last(
    monkeypatch: pytest.MonkeyPatch,
) -> None:
    """The last resort of the loader boundary: any exception becomes a one-line ScenarioError."""
    import athena_ros.scenario as loader

    def broken(*args: object, **kwargs: object) -> None:
        raise ZeroDivisionError("division by zero\nsecond line")

    monkeypatch.setattr(loader, "_check_density", broken)
    error = error_of(BASE)
    assert str(error) == (
        f"scenario.yaml:{line_of(BASE, '0.321 lb/ft')}: string[0].cable.weight: cannot read this value "
        "(ZeroDivisionError: division by zero second line)"
    )
    assert isinstance(error.__cause__, ZeroDivisionError)


def test_a_utf8_bom_and_crlf_lines_are_accepted(tmp_path: Path) -> None:
    path = tmp_path / "bom.yaml"
    path.write_bytes(b"\xef\xbb\xbf" + BASE.replace("\n", "\r\n").encode())
    assert_close(dataclasses.replace(load_scenario(path), source=None, name="base"), parse_scenario(BASE))
    assert_close(parse_scenario("\ufeff" + BASE), parse_scenario(BASE))


def special_files(folder: Path) -> dict[str, Path]:
    """A FIFO, a character device, a folder and a sparse 40 MiB file."""
    os.mkfifo(folder / "fifo")
    (folder / "folder").mkdir()
    huge = folder / "huge"
    with huge.open("wb") as handle:
        handle.seek(40 * 1024 * 1024)
        handle.write(b"\n")
    return {
        "a FIFO (named pipe), not a regular file": folder / "fifo",
        "a character device, not a regular file": Path("/dev/zero"),
        "a directory, not a regular file": folder / "folder",
        "41,943,041 bytes, more than the": huge,
    }


@pytest.mark.timeout(60)
def test_a_scenario_that_is_not_a_regular_file_is_refused_without_reading_it(tmp_path: Path) -> None:
    for what, path in special_files(tmp_path).items():
        with pytest.raises(ScenarioError) as caught:
            load_scenario(path)
        assert str(caught.value).startswith(f"{path}: cannot read the scenario file: it is {what}")
    bad = tmp_path / "latin1.yaml"
    bad.write_bytes(b"name: base\nwell: {shape: vertical, depth: 3000, hole_diameter: 0.2}\n# caf\xe9\n")
    with pytest.raises(ScenarioError, match=rf"^{re.escape(str(bad))}:3: cannot read the scenario file: not UTF-8"):
        load_scenario(bad)


@pytest.mark.timeout(60)
def test_a_survey_file_that_is_not_a_regular_file_is_refused_without_reading_it(tmp_path: Path) -> None:
    text = with_well('shape: survey\nhole_diameter: "6 in"\nfile: FILE\n')
    for what, special in special_files(tmp_path).items():
        path = tmp_path / "job.yaml"
        path.write_text(text.replace("FILE", str(special)))
        with pytest.raises(ScenarioError) as caught:
            load_scenario(path)
        prefix = f"{path}:{line_of(text, 'file:')}: well.file: cannot read survey file '{special}': it is {what}"
        assert str(caught.value).startswith(prefix)


# --- survey files as engineers export them (issue 13) -------------------------------------------------

#: The stations every header variant below encodes: md 0, 1000, 3000 ft at (0°, 0°), (5°, 45°), (30°, 50°).
EXPORTED = np.array([(0.0, 0.0, 0.0), (1000 * FT, 5 * DEG, 45 * DEG), (3000 * FT, 30 * DEG, 50 * DEG)])


@pytest.mark.parametrize(
    "content",
    [
        pytest.param("MD (ft),Inc (deg),Azi (deg)\n0,0,0\n1000,5,45\n3000,30,50\n", id="MD (ft),Inc (deg),Azi (deg)"),
        pytest.param("Depth (ft),Incl,Azim\n0,0,0\n1000,5,45\n3000,30,50\n", id="Depth,Incl,Azim"),
        pytest.param("\ufeffMD [ft]\tInc\tAzi (grid)\tTVD [ft]\n0\t0\t0\t0\n1000\t5\t45\t999\n3000\t30\t50\t2900\n",
                     id="bom_tabs_grid_reference"),
        pytest.param("MD ft;Inc_deg;Azi deg\n0;0;0\n1000,0;5,0;45\n3000;30;50\n", id="semicolons_decimal_comma"),
        pytest.param("# exported 2024-06-01\nMeasured Depth (ft), Inclination (°), Azimuth (True)\n\n"
                     "0, 0, 0\n1000, 5, 45\n# tie-in\n3000, 30, 50\n", id="comments_and_degree_sign"),
        pytest.param("md_m,inc_rad,azi_rad\n0,0,0\n304.8,0.08726646259971647,0.7853981633974483\n"
                     "914.4,0.5235987755982988,0.8726646259971648\n", id="si_units_as_last_word"),
        pytest.param("MD,Depth (TVD),Inc,Azi\n0,0,0,0\n304.8,300,5,45\n914.4,900,30,50\n", id="md_wins_over_depth"),
    ],
)  # fmt: skip
def test_survey_header_variants(tmp_path: Path, content: str) -> None:
    (tmp_path / "well.csv").write_bytes(content.encode())
    path = tmp_path / "job.yaml"
    path.write_text(with_well('shape: survey\ndepth: "10000 ft"\nhole_diameter: "6 in"\nfile: well.csv\n'))
    np.testing.assert_allclose(np.array(load_scenario(path).well.stations), EXPORTED, rtol=1e-12, atol=1e-15)


def test_survey_in_us_survey_feet(tmp_path: Path) -> None:
    """usft is the US survey foot, 1200/3937 m (not pint's micro-"sft")."""
    (tmp_path / "well.csv").write_text("MD (usft),Inc,Azi\n0,0,0\n3937,5,45\n")
    path = tmp_path / "job.yaml"
    path.write_text(with_well('shape: survey\ndepth: "10000 ft"\nhole_diameter: "6 in"\nfile: well.csv\n'))
    assert load_scenario(path).well.stations[1][0] == pytest.approx(1200.0, rel=1e-14)


@pytest.mark.parametrize(
    ("content", "problem"),
    [
        ("MD (ft),Inc (deg),Azi (deg)\n", "well.csv:1: the header row is followed by no stations"),
        ("# only a comment\n\n", "well.csv: empty survey file"),
        ("Station,Dist,Angle\n1,2,3\n", "well.csv:1: header row lacks column md, inclination, azimuth "
         "(found columns 'Station', 'Dist', 'Angle'); name them e.g. \"MD (ft), Inc (deg), Azi (deg)\""),
        ("MD (ft),Inc (deg),TVD\n0,0,0\n", "header row lacks column azimuth (found columns 'MD (ft)', 'Inc (deg)', "
         "'TVD')"),
        ("MD,MD,Inc,Azi\n0,0,0,0\n", "well.csv:1: columns 'MD' and 'MD' both look like the md"),
        ("MD (ft),Inc (furlong),Azi\n0,0,0\n", "well.csv:1: column 'Inc (furlong)': \"1 furlong\" is a length"),
        ("MD,Inc,Azi\n0,0,0\n300,nan,0\n", "well.csv:3: inclination 'nan' is not a number"),
        ("MD,Inc,Azi\n0,0,0\n1e400,5,0\n", "well.csv:3: md '1e400' is not a finite number"),
        ("MD,Inc,Azi\n0,0,0\n300,180,0\n", "well.csv:3: the path turns back on itself"),
        ("MD,Inc,Azi\n0,0,0\n300,5,400\n", "well.csv:3: azimuth must lie in [-360°, 360°]"),
        ("MD (ft),Inc,Azi\n0,0,0\n1e6,5,0\n", "well.csv:3: station md 1e+06 ft (304800 m) is deeper than any well"),
    ],
)  # fmt: skip
def test_survey_file_problems_name_the_columns_found_and_the_line(tmp_path: Path, content: str, problem: str) -> None:
    (tmp_path / "well.csv").write_text(content)
    path = tmp_path / "job.yaml"
    text = with_well('shape: survey\ndepth: "10000 ft"\nhole_diameter: "6 in"\nfile: well.csv\n')
    path.write_text(text)
    with pytest.raises(ScenarioError) as caught:
        load_scenario(path)
    message = str(caught.value)
    assert "\n" not in message
    assert message.startswith(f"{path}:{line_of(text, 'file:')}: well.file: "), message
    assert problem in message, message
