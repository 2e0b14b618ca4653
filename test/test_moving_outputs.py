"""Outputs of a string that moves through the hole (issue 10; scenario.md "The string in the hole").

* ``timeseries.csv``: ``PROBE.md_*`` after ``PROBE.stuck`` for every probe, ``length_in_hole_*``
  after ``hookload_*`` (scenario.md's column order), in both unit systems (athena_ros/units.py);
* an ``md`` probe stays at its depth in the hole and reads the string's values there, linear
  between the two nodes around it (athena_ros/depth.py): against a hand computation on three
  nodes, and against the analytic hanging cable (tension = weight below that depth) at two element
  lengths, where the nearest node would be off by up to half an element's weight;
* empty cells (NaN in the arrays) while no string is at an md probe's depth, filled once the tool
  has run in past it; summary.json stays valid JSON (no NaN) and lists where the tool went.
"""

from __future__ import annotations

import csv
import json
from pathlib import Path

import numpy as np
import pytest
from conftest import CABLE_WEIGHT, FOOT, INCH, LBF, cable, make_scenario, tube

from athena_ros import depth
from athena_ros.cli import main as athena
from athena_ros.model.config import SectionKind, SurfaceSpec
from athena_ros.model.engine import Engine
from athena_ros.simulate import simulate
from athena_ros.units import OUTPUT_UNITS, Quantity, UnitSystem

TOOL_WEIGHT = 770.0 * LBF
CABLE_LENGTH = 1000.0  # m
TOOL_LENGTH = 10.0 * FOOT

SCENARIO_YAML = """\
name: Moving outputs
well: {{shape: vertical, depth: "2000 m", hole_diameter: "6 in"}}
string:
  - cable: {{name: cable, length: "1000 m", diameter: "0.464 in", weight: "0.321 lb/ft",
            stretch: "0.770 ft/kft/klb"}}
  - tool: {{name: tool, length: "10 ft", od: "3.5 in", id: "1.5 in", weight: "770 lb"}}
surface:
  motion:
    velocity: [["0 s", "1 m/s"], ["2 s", "1 m/s"]]
solver: {{element_length: "50 ft", dt: "1 ms", duration: "2 s", output_interval: "20 ms"}}
probes:
  - {{name: middle, md: "500 m"}}
  - {{name: below, md: "{below} m"}}
"""


def _table(path: Path) -> tuple[list[str], list[list[str]]]:
    with path.open(newline="") as handle:
        rows = list(csv.reader(handle))
    return rows[0], rows[1:]


def _hanging_string(element_length: float, *, probes: tuple[tuple[str, float], ...] = (),
                    velocity: float | None = None, duration: float = 1.0):  # type: ignore[no-untyped-def]
    string = (cable(CABLE_LENGTH, name="cable"),
              tube(SectionKind.TOOL, TOOL_LENGTH, 3.5 * INCH, 1.5 * INCH, weight=TOOL_WEIGHT, name="tool"))
    surface = SurfaceSpec(velocity=((0.0, velocity), (duration, velocity))) if velocity is not None else None
    return make_scenario(string, depth=2000.0, element_length=element_length, probes=probes, surface=surface,
                         duration=duration, output_interval=0.02)


def _initial_tool_md() -> float:
    engine = Engine(_hanging_string(50.0 * FOOT))
    return depth.tool_md(engine, depth.current_node_md(engine))


def test_bracket_interpolates_linearly_between_the_two_nodes_around_the_depth() -> None:
    """Hand computation on nodes at 0, 10, 20 m with values 0, 100, 300: at 15 m (half-way between the
    second and third) (100 + 300)/2 = 200; at 2.5 m 25; at a node its own value; outside: no string."""
    md = np.array([0.0, 10.0, 20.0])
    values = np.array([0.0, 100.0, 300.0])
    for at, expected in ((15.0, 200.0), (2.5, 25.0), (10.0, 100.0), (0.0, 0.0), (20.0, 300.0)):
        where = depth.bracket(md, at)
        assert where is not None
        assert (1 - where.weight) * values[where.node] + where.weight * values[min(where.node + 1, 2)] == \
            pytest.approx(expected, abs=1e-12)
    assert depth.bracket(md, 20.0 + 1e-9) is None
    assert depth.bracket(md + 1.0, 0.5) is None  # the top node below the depth: no string there yet


@pytest.mark.parametrize("element_length", [50.0 * FOOT, 30.0 * FOOT])
def test_md_probe_reads_the_hanging_cable_at_its_depth_in_the_hole(element_length: float) -> None:
    """Cable (w) with a tool W at rest in a dry vertical hole (t = 0: each material point at its rest
    MD, athena_ros/depth.py): an md probe at D, 0.4 of the way between two nodes, reads the weight below
    it, T(D) = w(L − D) + W, within 1e-9 (T is linear along the cable, so the interpolation is exact);
    the nearest node's own reading is 0.4 of an element's weight (≈ 29 N at 50 ft) off."""
    w, weight = CABLE_WEIGHT, TOOL_WEIGHT
    engine = Engine(_hanging_string(element_length, duration=0.01))
    md0 = depth.current_node_md(engine)
    i = int(np.searchsorted(md0, 500.0))
    probe_depth = float(0.6 * md0[i] + 0.4 * md0[i + 1])
    result = simulate(_hanging_string(element_length, probes=(("deep", probe_depth),), duration=0.01))
    expected = w * (CABLE_LENGTH - probe_depth) + weight
    assert result["deep.tension"][0] == pytest.approx(expected, rel=1e-9)
    assert result["deep.md"][0] == probe_depth
    snapshot = engine.snapshot()
    assert snapshot.tension_at_node is not None
    nearest = int(np.argmin(np.abs(md0 - probe_depth)))
    assert abs(float(snapshot.tension_at_node[nearest]) - expected) > 0.3 * w * (md0[i + 1] - md0[i])


def test_section_probes_report_their_node_md_and_the_length_in_the_hole() -> None:
    """Section probes sit at their node: ``cable.md`` is the surface node's MD, ``tool.md`` the tool
    top's, ``bottom.md`` = ``tool_md``; the length in the hole at rest is the string's rest length."""
    result = simulate(_hanging_string(50.0 * FOOT, duration=0.01))
    md0 = result.node_md_profile[0, : result.node_count[0]]
    assert result["bottom.md"][0] == pytest.approx(md0[-1], abs=1e-12) == pytest.approx(result["tool_md"][0])
    assert result["cable.md"][0] == pytest.approx(md0[0], abs=1e-12)
    assert result["tool.md"][0] == pytest.approx(CABLE_LENGTH, abs=1e-9)  # t = 0: the rest MD
    assert result["length_in_hole"][0] == pytest.approx(CABLE_LENGTH + TOOL_LENGTH, rel=1e-9)


def test_md_probe_is_empty_until_the_tool_runs_in_past_it() -> None:
    """A probe 0.5 m below the hanging tool: NaN while no string is there; after running in at 1 m/s
    (the wave reaches the tool in 0.3 s) the tool passes it and it reads a finite tension."""
    below = _initial_tool_md() + 0.5
    result = simulate(_hanging_string(50.0 * FOOT, probes=(("below", below),), velocity=1.0, duration=2.0))
    tension = result["below.tension"]
    there = result["tool_md"] >= below
    assert np.isnan(tension[0]) and np.isnan(result["below.stuck"][0])
    assert there[-1] and not there[0]
    assert np.all(np.isnan(tension[~there])) and np.all(np.isfinite(tension[there]))
    assert np.all(result["below.md"] == below)  # an md probe stays where it is
    assert result["tool_md"][-1] > result["tool_md"][0] + 1.0


def test_cli_writes_md_and_length_in_hole_columns_in_both_unit_systems(tmp_path: Path) -> None:
    """``athena simulate``: scenario.md's column order (``PROBE.md_U`` after ``PROBE.stuck``,
    ``length_in_hole_U`` after ``hookload_U``), ft = m × the units.py factor, empty cells for the
    probe below the tool, summary.json valid with the depth block."""
    scenario = tmp_path / "moving.yaml"
    scenario.write_text(SCENARIO_YAML.format(below=round(_initial_tool_md() + 0.5, 3)))
    tables = {}
    for system in ("si", "oilfield"):
        out = tmp_path / system
        assert athena(["simulate", str(scenario), "--out", str(out), "--units", system, "--no-plots"]) == 0
        tables[system] = _table(out / "timeseries.csv")
        text = (out / "summary.json").read_text()
        assert "NaN" not in text
        summary = json.loads(text)
        unit = OUTPUT_UNITS[UnitSystem(system)][Quantity.LENGTH]
        assert summary["depth"]["unit"] == unit.suffix
        assert summary["depth"]["td"] == pytest.approx(2000.0 * unit.factor, rel=1e-12)
        assert summary["depth"]["tool_md_max"] > summary["depth"]["tool_md_start"]
        assert summary["extremes"]["tool_md"]["unit"] == unit.suffix
    header_si, rows_si = tables["si"]
    header_oil, rows_oil = tables["oilfield"]
    for header, length in ((header_si, "m"), (header_oil, "ft")):
        for probe in ("surface", "bottom", "cable", "tool", "middle", "below"):
            stuck = header.index(f"{probe}.stuck")
            assert header[stuck + 1] == f"{probe}.md_{length}"
        hook = next(i for i, name in enumerate(header) if name.startswith("hookload_"))
        assert header[hook + 1] == f"length_in_hole_{length}"
        assert header[hook + 2].startswith("surface_torque_")
    foot = OUTPUT_UNITS[UnitSystem.OILFIELD][Quantity.LENGTH].factor
    for column in ("bottom.md", "middle.md", "length_in_hole"):
        si_values = np.array([float(r[header_si.index(f"{column}_m")]) for r in rows_si])
        oil_values = np.array([float(r[header_oil.index(f"{column}_ft")]) for r in rows_oil])
        np.testing.assert_allclose(oil_values, si_values * foot, rtol=1e-8)
    tension = header_si.index("below.tension_N")
    cells = [r[tension] for r in rows_si]
    assert cells[0] == "" and cells[-1] != ""
    assert all(r[header_si.index("below.md_m")] != "" for r in rows_si)
