"""``athena simulate`` end to end (scenario.md "Running it"): every example scenario, output contract, bad input.

The command runs as a subprocess with the virtual environment's ``athena``.
The example runs are started together on two workers when the first of them
is needed (longest first), so the module's wall time is about the longest run.
"""

from __future__ import annotations

import csv
import json
import math
import subprocess
import sys
from collections.abc import Iterator
from concurrent.futures import Future, ThreadPoolExecutor
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import pytest
from conftest import CABLE_STRETCH, FOOT, LBF, SCENARIO_DIR

from athena_ros.model.config import Scenario, SectionKind
from athena_ros.scenario import load_scenario, parse_scenario

ATHENA = Path(sys.executable).with_name("athena")
EXAMPLES = sorted(SCENARIO_DIR.glob("*.yaml"))
#: Runs with more than this many (steps × nodes) are marked slow (they still run by default).
SLOW_WORK = 1e7
WORKERS = 2

#: scenario.md probe quantities in column order, with their SI and oilfield unit suffixes.
PROBE_COLUMNS = (
    ("tension", "N", "lbf"),
    ("torque", "Nm", "ftlbf"),
    ("displacement", "m", "ft"),
    ("velocity", "mps", "ftps"),
    ("rpm", "rpm", "rpm"),
    ("normal_force", "N", "lbf"),
    ("stuck", None, None),
    ("md", "m", "ft"),
)
#: scenario.md global columns after the probes, then the three extra columns athena_ros/output.py documents.
GLOBAL_COLUMNS = (
    ("hookload", "N", "lbf"),
    ("length_in_hole", "m", "ft"),
    ("surface_torque", "Nm", "ftlbf"),
    ("jar.state", None, None),
    ("jar.force", "N", "lbf"),
    ("jar.position", "m", "ft"),
    ("max_torque", "Nm", "ftlbf"),
    ("max_torque_md", "m", "ft"),
    ("stuck_nodes", None, None),
    ("iterations", None, None),
    ("max_tension", "N", "lbf"),
    ("max_tension_md", "m", "ft"),
    ("converged", None, None),
)
CONTRACT_GLOBALS = 10  # hookload … iterations are scenario.md's; the rest follow them
SUMMARY_KEYS = (
    "scenario",
    "steps",
    "simulated_seconds",
    "wall_seconds",
    "real_time_factor",
    "extremes",
    "jar_events",
    "convergence",
    "warnings",
)


def work(path: Path) -> float:
    """Steps × nodes of a scenario: a measure of its run time."""
    scenario = load_scenario(path)
    return expected_steps(scenario) * scenario.string_length / scenario.solver.element_length


def expected_steps(scenario: Scenario) -> int:
    """Steps of the run: each stretch between refine-window edges in steps of its dt (the last one shorter)."""
    solver = scenario.solver
    edges = sorted({0.0, solver.duration} | {w.start for w in solver.refine} | {w.end for w in solver.refine})
    steps = 0
    for start, end in zip(edges[:-1], edges[1:], strict=True):
        dt = min([solver.dt] + [w.dt for w in solver.refine if w.start <= start < w.end])
        steps += math.ceil((end - start) / dt - 1e-6)
    return steps


def expected_probes(scenario: Scenario) -> set[str]:
    """scenario.md: surface, bottom, every named section, every probe, and the cablehead below a cable."""
    names = {"surface", "bottom"} | {s.name for s in scenario.string if s.name} | {p.name for p in scenario.probes}
    kinds = [s.kind for s in scenario.string]
    if any(a is SectionKind.CABLE and b is not SectionKind.CABLE for a, b in zip(kinds[:-1], kinds[1:], strict=True)):
        names.add("cablehead")
    return names


def numeric_columns(header: list[str], rows: list[list[str]]) -> dict[str, np.ndarray]:
    """The CSV's numeric columns by name (every column but the text ``jar.state``)."""
    return {name: np.array([float(row[i]) for row in rows]) for i, name in enumerate(header) if name != "jar.state"}


def column(name: str, unit: str | None) -> str:
    return f"{name}_{unit}" if unit else name


def split_header(header: list[str], system: str) -> tuple[list[str], list[str], list[str]]:
    """(probe names, contract global columns, extra columns) of a timeseries.csv header.

    The probe block runs from column 1 to the first global column (``hookload_*``) in
    blocks of 8 (``PROBE.QUANTITY_UNIT``)."""
    first_global = header.index(column("hookload", GLOBAL_COLUMNS[0][1 if system == "si" else 2]))
    probe_block = header[1:first_global]
    assert len(probe_block) % len(PROBE_COLUMNS) == 0, probe_block
    probes = [name.split(".", 1)[0] for name in probe_block[:: len(PROBE_COLUMNS)]]
    rest = header[first_global:]
    return probes, rest[:CONTRACT_GLOBALS], rest[CONTRACT_GLOBALS:]


def assert_header_is_the_contract(header: list[str], system: str) -> list[str]:
    """scenario.md's columns in ``system`` units, then only output.py's documented extras
    (``max_tension``, ``max_tension_md``, ``converged``, ``buckling.SECTION``); returns the probe names."""
    pick = 1 if system == "si" else 2
    probes, contract, extras = split_header(header, system)
    expected = ["time_s"]
    for probe in probes:
        expected += [column(f"{probe}.{spec[0]}", spec[pick]) for spec in PROBE_COLUMNS]
    expected += [column(spec[0], spec[pick]) for spec in GLOBAL_COLUMNS[:CONTRACT_GLOBALS]]
    assert header[: len(expected)] == expected
    documented = [column(spec[0], spec[pick]) for spec in GLOBAL_COLUMNS[CONTRACT_GLOBALS:]]
    assert extras[: len(documented)] == documented
    assert all(name.startswith("buckling.") for name in extras[len(documented) :]), extras
    assert len(set(header)) == len(header), "duplicate column names"
    assert contract[-1] == "iterations"
    return probes


@dataclass(frozen=True)
class Run:
    """One finished ``athena simulate`` and its output directory."""

    returncode: int
    stdout: str
    stderr: str
    out: Path

    def table(self) -> tuple[list[str], list[list[str]]]:
        with (self.out / "timeseries.csv").open(newline="") as handle:
            rows = list(csv.reader(handle))
        return rows[0], rows[1:]

    def summary(self) -> dict[str, object]:
        data = json.loads((self.out / "summary.json").read_text())
        assert isinstance(data, dict)
        return data


def athena(*args: str | Path, timeout: float = 600.0) -> subprocess.CompletedProcess[str]:
    return subprocess.run([str(ATHENA), *map(str, args)], capture_output=True, text=True, timeout=timeout, check=False)


def simulate_cli(scenario: Path, out: Path, *options: str) -> Run:
    done = athena("simulate", scenario, "--out", out, "--quiet", *options)
    return Run(done.returncode, done.stdout, done.stderr, out)


class Runs:
    """Example runs on a small thread pool, started longest first."""

    def __init__(self, root: Path) -> None:
        self.root = root
        self.pool = ThreadPoolExecutor(max_workers=WORKERS)
        self.futures: dict[tuple[str, ...], Future[Run]] = {}

    def submit(self, scenario: Path, *options: str) -> None:
        key = (scenario.name, *options)
        if key not in self.futures:
            out = self.root / "-".join((scenario.stem, *(o.strip("-") for o in options)))
            self.futures[key] = self.pool.submit(simulate_cli, scenario, out, *options)

    def get(self, scenario: Path, *options: str) -> Run:
        self.submit(scenario, *options)
        return self.futures[(scenario.name, *options)].result()

    def close(self) -> None:
        self.pool.shutdown(wait=True, cancel_futures=True)


OILFIELD_WITH_PLOTS = ("--units", "oilfield")
NO_PLOTS = ("--no-plots",)
REFERENCE = SCENARIO_DIR / "cable_pickup_stuck_tool.yaml"


@pytest.fixture(scope="module")
def runs(request: pytest.FixtureRequest, tmp_path_factory: pytest.TempPathFactory) -> Iterator[Runs]:
    """Starts the runs the selected tests of this module need, longest first, on ``WORKERS`` workers."""
    pool = Runs(tmp_path_factory.mktemp("athena_simulate"))
    wanted: list[Path] = []
    for item in request.session.items:
        callspec = getattr(item, "callspec", None)
        if (
            getattr(item, "module", None) is sys.modules[__name__]
            and callspec is not None
            and "example" in callspec.params
        ):
            wanted.append(callspec.params["example"])
    for path in sorted(set(wanted), key=work, reverse=True):
        pool.submit(path, *NO_PLOTS)
    if any(getattr(item, "name", "").startswith("test_oilfield") for item in request.session.items):
        pool.submit(REFERENCE, *OILFIELD_WITH_PLOTS)
    yield pool
    pool.close()


def example_params() -> list[object]:
    params: list[object] = []
    for path in sorted(EXAMPLES, key=work, reverse=True):
        marks = [pytest.mark.slow] if work(path) > SLOW_WORK else []
        params.append(pytest.param(path, id=path.stem, marks=marks))
    return params


def test_every_example_scenario_is_tested() -> None:
    """config/scenarios holds the examples the CLI test runs (at least the model.md §7 reference cases)."""
    stems = {p.stem for p in EXAMPLES}
    assert {"cable_pickup_stuck_tool", "bit_stick", "topdrive_stall_vertical"} <= stems
    assert ATHENA.is_file(), f"no athena executable next to {sys.executable}"


@pytest.mark.parametrize("example", example_params())
def test_simulate_example_writes_the_contract_outputs(example: Path, runs: Runs) -> None:
    """``athena simulate EXAMPLE --out DIR --no-plots`` (scenario.md "Running it"): exit 0, and

    * timeseries.csv: columns ``time_s``, then per probe ``PROBE.tension_N, .torque_Nm,
      .displacement_m, .velocity_mps, .rpm_rpm, .normal_force_N, .stuck, .md_m``, then ``hookload_N,
      length_in_hole_m, surface_torque_Nm, jar.state, jar.force_N, jar.position_m, max_torque_Nm, max_torque_md_m,
      stuck_nodes, iterations`` (then output.py's documented extras); probes: surface, bottom,
      the named sections, the probes, the cablehead; one row per output sample from t = 0
      (displacements 0 there), times strictly increasing at the output interval (within a step),
      to the duration; numbers finite.
    * summary.json: the scenario's name, its step count (duration / dt with the refine windows),
      simulated seconds, wall seconds, real-time factor, extremes with their times, jar events,
      convergence counts, warnings; extremes agree with the CSV.
    * run/: a rosbag2 directory with metadata.yaml and an .mcap file.
    """
    scenario = load_scenario(example)
    run = runs.get(example, *NO_PLOTS)
    assert run.returncode == 0, run.stderr
    assert "Traceback" not in run.stderr

    header, rows = run.table()
    probe_names = assert_header_is_the_contract(header, "si")
    assert set(probe_names) == expected_probes(scenario)
    assert probe_names[:2] == ["surface", "bottom"]

    table = numeric_columns(header, rows)
    time = table["time_s"]
    assert time[0] == 0.0
    assert np.all(np.diff(time) > 0.0), "output times must increase strictly (no duplicate or sliver samples)"
    assert time[-1] == pytest.approx(scenario.solver.duration, abs=1e-9)
    interval = scenario.solver.output_interval or 10.0 * scenario.solver.dt
    # One sample per output interval: the first step on or after each multiple of it.
    spacing = np.diff(time)
    assert np.all(np.abs(spacing - interval) <= scenario.solver.dt * (1.0 + 1e-6)), (
        f"samples {np.count_nonzero(np.abs(spacing - interval) > scenario.solver.dt)} times off the "
        f"{interval:g} s cadence, e.g. at t = {time[1:][np.argmax(np.abs(spacing - interval))]:.6g} s"
    )
    assert len(rows) == pytest.approx(scenario.solver.duration / interval + 1, abs=1)
    assert all(np.all(np.isfinite(values)) for values in table.values())
    assert all(values[0] == 0.0 for name, values in table.items() if name.endswith(".displacement_m"))

    summary = run.summary()
    assert set(SUMMARY_KEYS) <= summary.keys()
    assert summary["scenario"] == scenario.name
    assert summary["steps"] == expected_steps(scenario)
    assert summary["simulated_seconds"] == pytest.approx(scenario.solver.duration, abs=1e-9)
    wall = summary["wall_seconds"]
    assert isinstance(wall, float) and wall > 0.0
    assert summary["real_time_factor"] == pytest.approx(scenario.solver.duration / wall, rel=1e-9)
    extremes = summary["extremes"]
    assert isinstance(extremes, dict)
    hookload = table["hookload_N"]
    assert extremes["hookload"]["max"] == pytest.approx(hookload.max(), rel=1e-8, abs=1e-6)
    assert extremes["hookload"]["min"] == pytest.approx(hookload.min(), rel=1e-8, abs=1e-6)
    at_max = int(np.argmin(np.abs(time - extremes["hookload"]["max_time_s"])))
    assert hookload[at_max] == pytest.approx(hookload.max(), rel=1e-8, abs=1e-6)
    assert isinstance(summary["jar_events"], list)
    convergence = summary["convergence"]
    assert isinstance(convergence, dict) and convergence["nonconverged_steps"] >= 0
    assert isinstance(summary["warnings"], list)

    bag = run.out / "run"
    assert (bag / "metadata.yaml").is_file(), run.stderr
    assert any(p.suffix == ".mcap" and p.stat().st_size > 0 for p in bag.iterdir())
    assert not list(run.out.glob("*.png")), "--no-plots wrote plots"


def test_oilfield_units_and_plots(runs: Runs) -> None:
    """``--units oilfield`` (with plots): the oilfield suffixes (lbf, ftlbf, ft, ftps, rpm) and the same
    numbers as the SI run converted (lbf = 4.4482216152605 N, ft = 0.3048 m; to the CSV's 9 digits);
    tension.png, torque.png and well_path.png written."""
    oilfield = runs.get(REFERENCE, *OILFIELD_WITH_PLOTS)
    si_run = runs.get(REFERENCE, *NO_PLOTS)
    assert oilfield.returncode == 0, oilfield.stderr
    assert si_run.returncode == 0, si_run.stderr
    header_o, rows_o = oilfield.table()
    header_s, rows_s = si_run.table()
    assert assert_header_is_the_contract(header_o, "oilfield") == assert_header_is_the_contract(header_s, "si")
    assert [n for n in header_o if n.startswith("buckling.")] == [n for n in header_s if n.startswith("buckling.")]
    assert len(rows_o) == len(rows_s)

    def values(header: list[str], rows: list[list[str]], name: str) -> np.ndarray:
        i = header.index(name)
        return np.array([float(r[i]) for r in rows])

    np.testing.assert_allclose(
        values(header_o, rows_o, "hookload_lbf") * LBF, values(header_s, rows_s, "hookload_N"), rtol=1e-8
    )
    np.testing.assert_allclose(
        values(header_o, rows_o, "surface.displacement_ft") * FOOT,
        values(header_s, rows_s, "surface.displacement_m"),
        rtol=1e-8,
        atol=1e-12,
    )
    # 300 ft/min pickup: the winch reels in 5 ft/s of rest length; the surface node moves with the cable
    # stretched at the hook load H there (payout.py: material leaves at the hook tension), −5·(1 + s·H) ft/s.
    hook_end = values(header_o, rows_o, "hookload_lbf")[-1] * LBF
    assert values(header_o, rows_o, "surface.velocity_ftps")[-1] == pytest.approx(
        -5.0 * (1.0 + CABLE_STRETCH * hook_end), rel=1e-4)
    for plot in ("tension.png", "torque.png", "well_path.png"):
        data = (oilfield.out / plot).read_bytes()
        assert data[:8] == b"\x89PNG\r\n\x1a\n" and len(data) > 10_000, plot


# --------------------------------------------------------------------------- bad input

VALID = """\
name: CLI bad-input base
well:
  shape: vertical
  depth: "2000 ft"
  hole_diameter: "6 in"
string:
  - cable: {name: cable, length: "1000 ft", diameter: "0.464 in",
            weight: "0.321 lb/ft", stretch: "0.770 ft/kft/klb"}
bottom:
  condition: free
solver:
  element_length: "50 ft"
  dt: "1 ms"
  duration: "0.01 s"
"""

#: (text replaced, replacement, what the message must name, text of the line it must point at)
BAD_INPUTS = [
    pytest.param(
        '  dt: "1 ms"', '  dt: "1 ms"\n  element_lenght: "50 ft"', "element_lenght", "element_lenght", id="unknown_key"
    ),
    pytest.param('  dt: "1 ms"', '  dt: "1 ft"', "dt", 'dt: "1 ft"', id="wrong_unit_dimension"),
    pytest.param('length: "1000 ft"', 'length: "-1000 ft"', "length", "- cable:", id="negative_length"),
    pytest.param(
        'depth: "2000 ft"', 'depth: "500 ft"', "longer than the hole", "string:", id="string_longer_than_hole"
    ),
]


def test_the_bad_input_base_is_valid() -> None:
    """The base of the bad-input cases loads (so each case fails for its own change only)."""
    scenario = parse_scenario(VALID, source="base.yaml")
    assert scenario.string[0].length == pytest.approx(1000.0 * FOOT)


def assert_one_line_error(done: subprocess.CompletedProcess[str], *fragments: str) -> str:
    """Exit 2, one line on stderr containing every fragment, no traceback; returns the line."""
    assert done.returncode == 2, (done.returncode, done.stderr)
    message = done.stderr.strip()
    assert "\n" not in message, message
    assert "Traceback" not in done.stderr
    for fragment in fragments:
        assert fragment in message, (fragment, message)
    return message


@pytest.mark.parametrize(("old", "new", "named", "line_text"), BAD_INPUTS)
def test_bad_scenario_exits_2_with_one_line_naming_file_line_and_key(
    old: str, new: str, named: str, line_text: str, tmp_path: Path
) -> None:
    """Bad input (scenario.md): exit status 2 and one line on stderr naming the file, the line of the bad
    value (``file:LINE:``) and the key (or the problem), no traceback; nothing written."""
    assert VALID.count(old) == 1
    text = VALID.replace(old, new)
    line = next(i for i, row in enumerate(text.splitlines(), start=1) if line_text in row)
    path = tmp_path / "bad.yaml"
    path.write_text(text)
    out = tmp_path / "out"
    message = assert_one_line_error(athena("simulate", path, "--out", out, "--no-plots"), named, f"{path}:{line}:")
    assert not (out / "timeseries.csv").exists(), message


def test_missing_scenario_file_exits_2_naming_it(tmp_path: Path) -> None:
    """A scenario file that does not exist: exit 2, one line naming the file."""
    missing = tmp_path / "no_such_scenario.yaml"
    assert_one_line_error(athena("simulate", missing, "--out", tmp_path / "out"), str(missing))
