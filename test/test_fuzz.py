"""Fuzz test of the scenario loader and of ``athena simulate`` / ``athena steady`` (issue 8).

Cases are generated with a fixed seed (:data:`SEED`) by mutating the example scenarios of
``config/scenarios``: a value of the wrong kind (list, mapping, text, bool, null), a huge,
tiny, negative, NaN or infinite number, a quantity scaled by 1e±30 or 1e±300, a wrong unit,
a missing or unknown key, a YAML tag, nesting thousands of levels deep, an alias bomb, a
truncated or corrupted text, a BOM; and survey files as engineers export them, bad ones, and
files that are not files (a FIFO, ``/dev/zero``, a folder, a 40 MiB file).

Every case is loaded (parse only, in-process), and a sample of short runs goes through the
command line (:func:`athena_ros.cli.main` in-process, three through the real ``athena``
executable).  The assertions are those of issue 8:

* no traceback: the loader raises nothing but :class:`~athena_ros.errors.ScenarioError`,
  the CLI returns 0 or 2 (1 only with a one-line run failure) and never lets an exception out;
* no hang: every case finishes under the test's timeout (subprocesses have their own);
* every refusal is one line ``FILE:LINE: KEY: message`` whose line lies in the file and whose
  key path exists in the mutated document (or one of the few keyless forms: malformed YAML,
  an empty file, a missing top-level key, a tag or nesting found before any key is read);
* no NaN or infinity in ``timeseries.csv``/``summary.json``; ``athena steady`` writes NaN only
  where it reports a lockup (its documented behaviour, steady_output.py).
"""

from __future__ import annotations

import contextlib
import copy
import csv
import io
import json
import math
import os
import random
import re
import subprocess
import sys
from collections.abc import Callable, Iterator
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import pytest
import yaml
from conftest import SCENARIO_DIR

from athena_ros.cli import main as athena_main
from athena_ros.errors import ScenarioError
from athena_ros.model.config import Scenario
from athena_ros.scenario import load_scenario

SEED = 20_240_608
EXAMPLES = sorted(SCENARIO_DIR.glob("*.yaml"))
ATHENA = Path(sys.executable).with_name("athena")

#: Tree and text mutations per example scenario (parse only).
MUTATIONS_PER_EXAMPLE = 36
#: Short runs of mutated examples through the CLI, per example (simulate and steady alternate).
RUNS_PER_EXAMPLE = 2
#: Plausible mutations scale a number by up to 10^±PLAUSIBLE.
PLAUSIBLE = 2.0
#: A loaded case runs through the CLI only if it is this small (model steps × nodes).
RUN_WORK = 20_000

#: A refusal: ``FILE:LINE: [KEY: ]message``.
LOCATED = re.compile(r"^(?P<file>.+?):(?P<line>\d+): (?P<rest>.+)$")
KEY_PATH = re.compile(r"^(?P<path>[A-Za-z_]\w*(?:\[\d+\]|\.[A-Za-z_]\w*)*…?): ")
#: Refusals that name no key path (the problem is not inside a value), by how they start.
KEYLESS = (
    "malformed YAML",
    "the scenario is empty",
    "expected a mapping",
    "missing required key",
    "the YAML tag",
    "nested more than",
    "more than 1,000,000 YAML values",
    "a key must be a name",
    "cannot read the scenario file",
)


@dataclass(frozen=True)
class Case:
    """One generated scenario: its file text (bytes), what was done, and the document when it has one."""

    name: str
    description: str
    data: bytes
    tree: Any = None  # the mutated document, where the mutation is a tree edit


# --- generating cases ---------------------------------------------------------------------------


def paths_of(tree: Any, prefix: tuple[Any, ...] = ()) -> Iterator[tuple[Any, ...]]:
    """Every key path of a document (dict keys and list indices), parents before children."""
    if isinstance(tree, dict):
        for key, value in tree.items():
            yield (*prefix, key)
            yield from paths_of(value, (*prefix, key))
    elif isinstance(tree, list):
        for index, value in enumerate(tree):
            yield (*prefix, index)
            yield from paths_of(value, (*prefix, index))


def get(tree: Any, path: tuple[Any, ...]) -> Any:
    for part in path:
        tree = tree[part]
    return tree


def dotted(path: tuple[Any, ...]) -> str:
    text = ""
    for part in path:
        text += f"[{part}]" if isinstance(part, int) else (f".{part}" if text else str(part))
    return text


QUANTITY = re.compile(r"^\s*([-+]?(?:\d+\.?\d*|\.\d+)(?:[eE][-+]?\d+)?)\s*(.*)$")

#: Values of every wrong kind, and numbers of every absurd size.
BAD_VALUES: tuple[Any, ...] = (
    None, True, "", "abc", [], {}, ["vertical"], {"a": 1}, [[1, 2], [3]], 0, -1, 10**400, 10**30, -(10**30),
    1e300, -1e300, 1e-300, float("nan"), float("inf"), float("-inf"), "nan", "1e30 ft", "-5 ft", "5 lbf",
    "5 ft/min", "1e-300 s", "1e-300 ft", "0.001 ft", "1e30 in", "1e6 ppg", "1e300 lbf", "3e8 ft/min", "5 deg",
    "1e999 m", "12 furlong", "1 ft^99", "11,414 ft", "x" * 5000,
)  # fmt: skip
WRONG_UNITS = ("lbf", "ft", "s", "ppg", "deg", "ft/min", "lbf/in", "psi", "kg", "ft*lbf", "bananas")


def scaled_quantity(value: str, rng: random.Random) -> str | None:
    """``"N UNIT"`` with N scaled by a power of ten (plausible or absurd), negated or zeroed, or a wrong unit."""
    match = QUANTITY.match(value)
    if match is None:
        return None
    number, unit = float(match.group(1)), match.group(2)
    choice = rng.randrange(5)
    if choice == 4:
        return f"{number * 10.0 ** rng.uniform(-2.0, 2.0):.4g} {unit}".strip()
    if choice == 0:
        return f"{number * 10.0 ** rng.choice((-300, -30, -9, 9, 30, 300)):g} {unit}".strip()
    if choice == 1:
        return f"{-number if number else -1.0:g} {unit}".strip()
    if choice == 2:
        return f"0 {unit}".strip()
    return f"{number:g} {rng.choice(WRONG_UNITS)}"


def tree_mutation(tree: Any, rng: random.Random, *, plausible: bool = False) -> tuple[Any, str]:
    """A copy of ``tree`` with one random edit, and its description.  ``plausible``: only a number
    scaled by 10^±2 (most such cases load, and run)."""
    tree = copy.deepcopy(tree)
    if plausible:
        numbers = [path for path in paths_of(tree) if isinstance(get(tree, path), (int, float, str))
                   and not isinstance(get(tree, path), bool) and QUANTITY.match(str(get(tree, path)))]  # fmt: skip
        path = rng.choice(numbers)
        parent, last = get(tree, path[:-1]), path[-1]
        value = parent[last]
        match = QUANTITY.match(str(value))
        assert match is not None
        scaled_number = float(match.group(1)) * 10.0 ** rng.uniform(-PLAUSIBLE, PLAUSIBLE)
        parent[last] = f"{scaled_number:.4g} {match.group(2)}".strip() if isinstance(value, str) else scaled_number
        return tree, f"{dotted(path)} = {parent[last]!r}"
    path = rng.choice(list(paths_of(tree)))
    parent, last = get(tree, path[:-1]), path[-1]
    value = parent[last]
    kind = rng.randrange(6)
    if kind == 0 and isinstance(value, str) and (scaled := scaled_quantity(value, rng)) is not None:
        parent[last] = scaled
        return tree, f"{dotted(path)} = {scaled!r}"
    if kind == 1 and isinstance(parent, dict):
        del parent[last]
        return tree, f"del {dotted(path)}"
    if kind == 2 and isinstance(parent, dict):
        typo = str(last)[:-1] + rng.choice("sx_") if len(str(last)) > 1 else "zz"
        parent[typo] = value
        return tree, f"{dotted(path[:-1])} gets unknown key {typo!r}"
    if kind == 3:
        parent[last] = [value] if rng.random() < 0.5 else {"value": value}
        return tree, f"{dotted(path)} wrapped"
    bad = rng.choice(BAD_VALUES)
    parent[last] = copy.deepcopy(bad)
    shown = repr(bad) if len(repr(bad)) < 40 else repr(bad)[:37] + "..."
    return tree, f"{dotted(path)} = {shown}"


TAGS = ("!!int", "!!float", "!!str", "!!binary", "!!timestamp", "!!python/object:os.system", "!custom", "!!set")


def text_mutation(text: str, rng: random.Random) -> tuple[bytes, str]:
    """The example's text with one textual edit (tag, deep nesting, alias bomb, truncation, noise, BOM)."""
    lines = text.splitlines(keepends=True)
    values = [i for i, line in enumerate(lines) if re.search(r":\s+\S", line) and not line.lstrip().startswith("#")]
    kind = rng.randrange(7)
    if kind == 0:
        i = rng.choice(values)
        tag = rng.choice(TAGS)
        lines[i] = re.sub(r":(\s+)(?=\S)", rf": {tag}\1", lines[i], count=1)
        return "".join(lines).encode(), f"tag {tag} on line {i + 1}"
    if kind == 1:
        i = rng.choice(values)
        depth = rng.choice((40, 1000, 20000))
        nest = "[" * depth + "]" * depth if rng.random() < 0.5 else "{a: " * depth + "1" + "}" * depth
        lines[i] = re.sub(r":\s+.*", ": " + nest, lines[i], count=1)
        return "".join(lines).encode(), f"nesting {depth} deep on line {i + 1}"
    if kind == 2:
        bomb = "x0: &a0 [[0, 1], [1, 1]]\n" + "".join(
            f"x{k}: &a{k} [{', '.join([f'*a{k - 1}'] * 10)}]\n" for k in range(1, 8)
        )
        return (bomb + text).encode(), "alias bomb"
    if kind == 3:
        cut = rng.randrange(len(text))
        return text[:cut].encode(), f"truncated at {cut}"
    if kind == 4:
        data = bytearray(text.encode())
        for _ in range(rng.randrange(1, 4)):
            data[rng.randrange(len(data))] = rng.choice(b"\x00\t{}[]&*!|>%@`:#'\"-\xff\xc3")
        return bytes(data), "noise"
    if kind == 5:
        return b"\xef\xbb\xbf" + text.replace("\n", "\r\n").encode(), "BOM and CRLF"
    return text.replace("  ", "\t", 1).encode(), "tab indentation"


def dump(tree: Any) -> bytes:
    return yaml.safe_dump(tree, sort_keys=False, allow_unicode=True, width=1000).encode()


def example_cases(rng: random.Random) -> list[Case]:
    cases = []
    for example in EXAMPLES:
        text = example.read_text()
        tree = yaml.safe_load(text)
        for index in range(MUTATIONS_PER_EXAMPLE):
            name = f"{example.stem}_{index:02d}.yaml"
            if rng.random() < 0.7:
                mutated, description = tree_mutation(tree, rng)
                cases.append(Case(name, description, dump(mutated), mutated))
            else:
                data, description = text_mutation(text, rng)
                cases.append(Case(name, description, data))
    return cases


SURVEY_JOB = """\
name: survey job
well:
  shape: survey
  hole_diameter: "8.5 in"
  file: {file}
string:
  - pipe: {{length: "2000 ft", od: "3.5 in", id: "2.764 in"}}
friction: {{dynamic: 0.2}}
solver: {{element_length: "100 ft", dt: "2 ms", duration: "0.02 s"}}
"""

#: Survey files: (file text, whether it must load).
SURVEY_FILES: tuple[tuple[str | bytes, bool], ...] = (
    ("MD (ft),Inc (deg),Azi (deg)\n0,0,0\n1000,5,45\n3000,30,50\n", True),
    ("Depth,Incl,Azim\n0,0,0\n400,5,45\n1000,30,50\n", True),
    ("\ufeffMD [m]\tInc\tAzi (grid)\n0\t0\t0\n400\t5\t45\n1000\t30\t50\n", True),
    ("MD ft;Inc_deg;Azi deg;TVD\n0;0;0;0\n1000,5;5,25;45;999\n3000;30;50;2900\n", True),
    ("# export\nMeasured Depth (usft), Inclination (°), Azimuth (True)\n0,0,0\n1000,5,45\n3000,30,50\n", True),
    ("md [ft], inclination, azimuth\n0,0,0\n", False),
    ("MD (ft),Inc (deg),Azi (deg)\n", False),
    ("", False),
    ("Station,Dist,Angle\n1,2,3\n4,5,6\n", False),
    ("MD,Inc,Azi\n0,0,0\n3000,nan,0\n", False),
    ("MD,Inc,Azi\n0,0,0\n1e400,5,0\n", False),
    ("MD,Inc,Azi\n0,0,0\n300,180,0\n", False),
    ("MD,Inc,Azi\n0,0,0\n3000,5,0\n2000,5,0\n", False),
    ("MD (lbf),Inc,Azi\n0,0,0\n3000,5,0\n", False),
    (b"MD,Inc,Azi\n0,0,0\n\xff\xfe3000,5,0\n", False),
    ("MD,Inc,Azi\n0,0\x00,0\n3000,5,0\n", False),
)


def survey_cases(folder: Path) -> list[tuple[Case, bool]]:
    """Survey jobs with each file of :data:`SURVEY_FILES`, and with files that are not files."""
    cases = []
    for index, (content, loads) in enumerate(SURVEY_FILES):
        file = f"survey_{index:02d}.csv"
        data = content if isinstance(content, bytes) else content.encode()
        (folder / file).write_bytes(data)
        job = SURVEY_JOB.format(file=file).encode()
        cases.append((Case(f"survey_job_{index:02d}.yaml", f"survey file {content!r:.60}", job), loads))
    os.mkfifo(folder / "fifo.csv")
    (folder / "folder.csv").mkdir()
    with (folder / "huge.csv").open("wb") as handle:  # sparse: 40 MiB without writing them
        handle.write(b"MD,Inc,Azi\n0,0,0\n")
        handle.seek(40 * 1024 * 1024)
        handle.write(b"\n")
    for special in ("fifo.csv", "/dev/zero", "folder.csv", "huge.csv", "missing.csv"):
        job = SURVEY_JOB.format(file=special).encode()
        cases.append((Case(f"survey_special_{len(cases):02d}.yaml", f"survey file {special}", job), False))
    return cases


# --- checking a refusal --------------------------------------------------------------------------


def node_paths(node: yaml.Node, prefix: str = "", seen: set[int] | None = None) -> Iterator[str]:
    """Dotted key paths of a composed YAML node; a node repeated by an alias is entered once."""
    seen = set() if seen is None else seen
    if id(node) in seen:
        return
    seen.add(id(node))
    pairs: list[tuple[str, yaml.Node]] = []
    if isinstance(node, yaml.MappingNode):
        pairs = [(f"{prefix}.{k.value}" if prefix else str(k.value), v) for k, v in node.value]
    elif isinstance(node, yaml.SequenceNode):
        pairs = [(f"{prefix}[{i}]", v) for i, v in enumerate(node.value)]
    for path, child in pairs:
        yield path
        yield from node_paths(child, path, seen)


def key_paths(case: Case) -> set[str] | None:
    """Every dotted key path of the case's document (None where it is no YAML PyYAML can compose)."""
    if case.tree is not None:
        return {dotted(path) for path in paths_of(case.tree)}
    try:
        root = yaml.compose(case.data.decode("utf-8-sig"), Loader=yaml.SafeLoader)
        return set(node_paths(root)) if root is not None else set()
    except Exception:  # deep nesting, noise: no document to name keys of
        return None


def names_a_key(rest: str, paths: set[str]) -> bool:
    """Whether a message (after ``FILE:LINE: ``) starts with a key path of the document, maybe shortened."""
    for path in paths:
        if rest.startswith(f"{path}: "):
            return True
    head, cut, _ = rest.partition("…: ")
    return bool(cut) and any(path.startswith(head) for path in paths)


def refusal_problem(case: Case, message: str) -> str | None:
    """What is wrong with a refusal message (None if it is one line naming file, line and key)."""
    if "\n" in message or "\r" in message:
        return "more than one line"
    located = LOCATED.match(message)
    if located is None:
        return "no FILE:LINE: prefix"
    if located["file"] != case.name:
        return f"names file {located['file']!r}, not {case.name!r}"
    lines = max(1, case.data.count(b"\n") + (not case.data.endswith(b"\n")))
    if not 1 <= int(located["line"]) <= lines:
        return f"line {located['line']} is not in the file's {lines} lines"
    rest = located["rest"]
    if rest.startswith(KEYLESS):
        return None
    paths = key_paths(case)
    if paths is None:
        return None if KEY_PATH.match(rest) else f"names no key: {message}"
    return None if names_a_key(rest, paths) else f"names no key of the document: {message}"


def load_problem(case: Case, folder: Path) -> tuple[Scenario | None, str | None]:
    """Load a case from its file: (scenario or None, what is wrong or None)."""
    path = folder / case.name
    path.write_bytes(case.data)
    try:
        scenario = load_scenario(path)
    except ScenarioError as error:
        message = str(error).replace(str(folder) + os.sep, "")
        return None, refusal_problem(case, message)
    except Exception as error:  # the failure the test exists to catch: report it with the case
        return None, f"raised {type(error).__name__}: {error}"
    return scenario, None


# --- running the command line --------------------------------------------------------------------


def work(scenario: Scenario) -> float:
    """Model steps × nodes of a run (an upper estimate)."""
    solver = scenario.solver
    steps = solver.duration / solver.dt + sum((w.end - w.start) / w.dt for w in solver.refine)
    nodes = scenario.string_length / solver.element_length + len(scenario.string) + 1
    return steps * nodes


def shortened(tree: Any) -> Any:
    """An example made short: 40 ms of 2 ms steps on 250 ft elements, no refine windows."""
    tree = copy.deepcopy(tree)
    solver = tree["solver"]
    solver.pop("refine", None)
    solver.update({"element_length": "250 ft", "dt": "2 ms", "duration": "0.04 s", "output_interval": "10 ms"})
    return tree


def run_cli(args: list[str]) -> tuple[int, str]:
    """``athena ARGS`` in-process: (exit status, stderr).  An exception escaping it fails the test."""
    stderr = io.StringIO()
    with contextlib.redirect_stdout(io.StringIO()), contextlib.redirect_stderr(stderr):
        status = athena_main(args)
    return status, stderr.getvalue()


def numbers_of(path: Path) -> Iterator[tuple[str, str]]:
    """(column, cell) of every cell of a CSV but text columns."""
    with path.open(newline="") as handle:
        rows = csv.reader(handle)
        header = next(rows)
        for row in rows:
            for name, cell in zip(header, row, strict=True):
                if name not in ("jar.state", "operation"):
                    yield name, cell


def strict_json(path: Path) -> Any:
    def refuse(constant: str) -> Any:
        raise AssertionError(f"{path.name} holds {constant}")

    return json.loads(path.read_text(), parse_constant=refuse)


def simulate_output_problem(out: Path) -> str | None:
    for name, cell in numbers_of(out / "timeseries.csv"):
        if not math.isfinite(float(cell)):
            return f"timeseries.csv: {name} = {cell}"
    strict_json(out / "summary.json")
    return None


def steady_output_problem(out: Path) -> str | None:
    """steady_output.py's contract: no NaN or inf anywhere; a cell is empty only where its row is locked up."""
    summary = strict_json(out / "steady_summary.json")
    for name in ("steady.csv", "broomstick.csv"):
        with (out / name).open(newline="") as handle:
            for row in csv.DictReader(handle):
                for key, cell in row.items():
                    if key in ("operation", "friction") or key.endswith("locked"):
                        continue
                    if cell == "":
                        lock_key = f"{key.split('.')[0]}.locked" if name == "steady.csv" else "locked"
                        if row.get(lock_key) != "1":
                            return f"{name}: {key} empty in a row not marked {lock_key}"
                    elif not math.isfinite(float(cell)):
                        return f"{name}: {key} = {cell}"
    del summary
    return None


@dataclass
class Tally:
    refused: int = 0
    loaded: int = 0
    simulated: int = 0
    steadied: int = 0
    run_failures: int = 0


def check_cli_run(case: Case, folder: Path, verb: str, tally: Tally) -> str | None:
    """Run ``athena VERB`` on a case: what is wrong, or None."""
    path, out = folder / case.name, folder / f"{case.name}.{verb}.out"
    path.write_bytes(case.data)
    status, stderr = run_cli([verb, str(path), "--out", str(out), "--no-plots", *(["--quiet"] * (verb == "simulate"))])
    line = stderr.strip()
    if status == 2:
        prefix = f"athena {verb}: "
        if not line.startswith(prefix):
            return f"exit 2 without the one-line message: {stderr!r}"
        tally.refused += 1
        message = line.removeprefix(prefix).removeprefix("error: ")
        return refusal_problem(case, message.replace(str(folder) + os.sep, ""))
    if status == 1:
        tally.run_failures += 1
        return None if line and "\n" not in line and "Traceback" not in stderr else f"exit 1 with {stderr!r}"
    if status != 0:
        return f"exit {status}: {stderr!r}"
    if verb == "simulate":
        tally.simulated += 1
        return simulate_output_problem(out)
    tally.steadied += 1
    return steady_output_problem(out)


# --- the tests ------------------------------------------------------------------------------------


def describe(problems: list[str]) -> str:
    return f"{len(problems)} problems:\n" + "\n".join(problems[:20])


@pytest.mark.timeout(120)
def test_generated_scenarios_load_or_are_refused_in_one_line(tmp_path: Path) -> None:
    """A few hundred mutations of the examples, and survey files: each loads or is refused in one line
    naming the file, a line of it and a key of the document; nothing else is ever raised."""
    rng = random.Random(SEED)
    problems: list[str] = []
    tally = Tally()
    cases = [(case, None) for case in example_cases(rng)] + survey_cases(tmp_path)
    for case, must_load in cases:
        scenario, problem = load_problem(case, tmp_path)
        if problem is not None:
            problems.append(f"{case.name} ({case.description}): {problem}")
        if must_load is not None and (scenario is not None) != must_load:
            problems.append(f"{case.name} ({case.description}): {'not ' if must_load else ''}loaded")
        tally.loaded += scenario is not None
        tally.refused += scenario is None
    assert not problems, describe(problems)
    assert len(cases) >= 300
    # Not vacuous: both outcomes are common (valid mutations: BOM, CRLF, small scalings, deletions
    # of optional keys).
    assert tally.loaded >= 20 and tally.refused >= 200, tally


@pytest.mark.timeout(180)
def test_short_runs_of_mutated_examples_through_the_cli(tmp_path: Path) -> None:
    """Each example, shortened, through ``athena simulate`` and ``athena steady``, then mutations of it:
    exit 0 with finite outputs (steady: NaN only at a reported lockup), or exit 2 with one line naming
    file, line and key; never an escaping exception."""
    rng = random.Random(SEED + 1)
    problems: list[str] = []
    tally = Tally()
    verbs = ("simulate", "steady")
    for example in EXAMPLES:
        base = shortened(yaml.safe_load(example.read_text()))
        cases = [Case(f"{example.stem}_short.yaml", "shortened", dump(base), base)]
        for index in range(RUNS_PER_EXAMPLE):
            mutated, description = tree_mutation(base, rng, plausible=index % 2 == 0)
            cases.append(Case(f"{example.stem}_run_{index}.yaml", description, dump(mutated), mutated))
        for number, case in enumerate(cases):
            scenario, problem = load_problem(case, tmp_path)
            if problem is None and (scenario is None or work(scenario) <= RUN_WORK):
                verb_list: tuple[str, ...] = verbs if number == 0 else (verbs[number % 2],)
                for verb in verb_list:
                    problem = problem or check_cli_run(case, tmp_path, verb, tally)
            if problem is not None:
                problems.append(f"{case.name} ({case.description}): {problem}")
    assert not problems, describe(problems)
    assert tally.simulated >= len(EXAMPLES) and tally.steadied >= len(EXAMPLES), tally
    assert tally.run_failures == 0, tally


def tiny_dt(tree: Any) -> str:
    tree["solver"]["dt"] = "1e-300 s"
    return dump(tree).decode()


def deep_nesting(tree: Any) -> str:
    return "name: " + "[" * 5000 + "]" * 5000 + "\n" + dump(tree).decode()


SUBPROCESS_CASES: tuple[tuple[str, Callable[[Any], str], int], ...] = (
    ("simulate", lambda tree: dump(tree).decode(), 0),
    ("simulate", tiny_dt, 2),
    ("steady", deep_nesting, 2),
)


@pytest.mark.parametrize(("verb", "edit", "status"), SUBPROCESS_CASES, ids=["valid", "tiny_dt", "deep_nesting"])
def test_the_real_executable_exits_cleanly(tmp_path: Path, verb: str, edit: Callable[[Any], str], status: int) -> None:
    """Through the installed ``athena``: exit 0, or exit 2 with exactly one line on stderr, no traceback."""
    tree = shortened(yaml.safe_load((SCENARIO_DIR / "cable_pickup_stuck_tool.yaml").read_text()))
    path = tmp_path / "case.yaml"
    path.write_text(edit(tree))
    args = [str(ATHENA), verb, str(path), "--out", str(tmp_path / "out"), "--no-plots"]
    done = subprocess.run(args, capture_output=True, text=True, timeout=120)
    assert done.returncode == status, done.stderr
    assert "Traceback" not in done.stderr
    if status == 2:
        assert done.stderr.count("\n") == 1 and f"{path}:" in done.stderr, done.stderr
        assert not (tmp_path / "out").exists()
    else:
        assert simulate_output_problem(tmp_path / "out") is None
