"""``athena sweep``: an ensemble of one scenario with some of its numbers varied, run as Dask tasks.

``athena sweep SCENARIO --vary KEY=LO:HI:N [--vary ...] [--samples N --method grid|lhs]
[--seed S] [--workers N | --scheduler ADDRESS] --out DIR [--units si|oilfield] [--no-plots]
[--quiet]`` (docs/ensembles.md).

**Keys.** ``KEY`` is the dotted path of a number in the scenario file, as the
loader names it in its messages: ``friction.dynamic``,
``surface.motion.velocity[1][1]``, ``string[0].cable.weight``.  The key must
be present in the file (a sweep varies what the file says; it does not add
keys).  ``LO`` and ``HI`` are written as in scenario files: both bare
(``0.15:0.35``: read by the slot as its bare numbers are, SI or degrees or RPM)
or both with a unit (``"250 ft/min:350 ft/min"``; HI may use another unit of
the same kind, it is converted into LO's).  A value shared through a YAML
anchor is varied everywhere the alias repeats it.

**Members.** ``--method grid`` (default): every combination of each key's
``N`` values, ``numpy.linspace(LO, HI, N)`` (``N`` from ``--samples`` where a
key gives none), the first key varying slowest.  ``--method lhs``: a Latin
hypercube of ``--samples`` members over the ranges (``--seed``, default 0:
the same members every time; keys give no ``N``).  Each member is the
scenario file's text with the varied numbers replaced in place (same lines),
read by the loader (:func:`athena_ros.scenario.parse_scenario`) exactly as
``athena simulate`` reads a file: the same checks and the same one-line
messages, file and line included.  A value written as a whole number in the
file stays one where the member's value is whole.  A member the loader
refuses is reported (status ``bad_input``) and not run; if it refuses every
member, that is bad input (exit 2, its message).

**Running.** Each loadable member is one Dask task, ``simulate(scenario)`` in
the worker (:func:`run_member`), on a ``LocalCluster`` of ``--workers``
processes (default: one per core) or on the scheduler at ``--scheduler``
(:mod:`athena_ros.cluster`).  The scenario goes to the worker pickled; the
results come back through Dask as arrays (every channel of the run; the
per-node tension and torque profiles stay behind), never through a shared
file system.  So each member's results are bit-identical to ``athena simulate``
of that member's file on the same machine.  A member that diverges
(``ConvergenceError``: status ``diverged``), fails otherwise (``failed``), or
whose worker dies (``error``) is reported in the table and the sweep goes on.
Ctrl-C cancels the pending tasks, closes the cluster and leaves no output
(exit 130).

**Outputs** (through :func:`athena_ros.outdir.output_folder`: in place only
when complete), values in the ``--units`` system (:mod:`athena_ros.units`):

* ``members.csv`` — one row per member: ``index``; the varied values under
  their keys (``KEY`` for bare numbers, as given; ``KEY_SUFFIX`` for
  quantities: scenario.md's suffixes for forces, torques, lengths and
  velocities, the slot's SI or oilfield unit otherwise, times in s, angles
  in deg); the extremes of ``summary.json`` with their times
  (``NAME.max_U``, ``NAME.max_time_s``, ``NAME.min_U``, ``NAME.min_time_s``,
  ``NAME.md_U`` where the summary has it: hook load, surface torque, maximum
  tension and torque along the string, surface speed, tension and torque at
  every probe); events (``jar_fire_times_s``: the jar's firing times,
  space-separated; ``events``: every event as ``KIND@TIME``); convergence
  (``steps``, ``nonconverged_steps``, ``max_iterations``); the member's wall
  seconds in its worker (``wall_s``) and that worker's address (``worker``); ``status`` (``ok``, ``bad_input``,
  ``diverged``, ``failed``, ``error``) and ``error`` (its one-line message).
  Cells with no value are empty.
* ``envelopes.csv`` — ``time_s``, then ``CHANNEL_U.P10``, ``CHANNEL_U.P50``,
  ``CHANNEL_U.P90`` for every probe signal (tension, torque, displacement,
  velocity, rpm, normal force at every probe) and the hook load and surface
  torque: ``numpy.percentile`` (linear) across the members that ran, at each
  output time (``nanpercentile`` where a probe has no string at some
  member's sample).  Members whose output times differ (a varied duration or
  output interval) are interpolated linearly onto the first member's times up
  to the shortest member's end.
* ``sensitivity.csv`` and the plots ``envelopes.png`` (P10–P90 band and P50 of
  the hook load and the tension at the first five probes that read any) and ``tornado.png``: for the
  hook load's maximum and minimum, the maximum tension along the string and,
  when the string turns, the maximum surface torque, the change across each
  key's range of a least-squares linear fit of that extreme on all varied
  values (each scaled to 0 at LO, 1 at HI; the others held at mid-range):
  ``output, key, at_low, at_high, swing``.  A linear fit is the usual
  tornado for a grid or a Latin hypercube; it shows the direction and size of
  each key's effect, not curvature (the table has every member for that).

Exit status 0 when at least one member ran, 1 when none did (members.csv is
still written), 2 on bad input, 130 on Ctrl-C.
"""

from __future__ import annotations

import argparse
import csv
import itertools
import math
import re
import signal
import sys
import threading
import time as wallclock
import warnings
from collections.abc import Iterable, Sequence
from dataclasses import dataclass, replace
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np
import yaml
from numpy.typing import NDArray

from athena_ros import limits
from athena_ros.cliutil import OneLineParser, print_error
from athena_ros.errors import AthenaError, ConvergenceError, InputError, UnitError
from athena_ros.model.config import Scenario
from athena_ros.outdir import output_folder, writing
from athena_ros.output import PROBE_COLUMNS
from athena_ros.plottext import literal_text, plot_text
from athena_ros.units import (
    DISPLAY_UNITS,
    OUTPUT_UNITS,
    SLOTS,
    Dimension,
    Quantity,
    UnitSystem,
    parse_quantity,
    ureg,
)
from athena_ros.yaml_source import _kind_of, _suggestion

if TYPE_CHECKING:
    from distributed import Client

    from athena_ros.simulate import SimulationResult

FloatArray = NDArray[np.float64]

#: The most members one sweep may have (a larger one is almost surely a typo in N).
MAX_MEMBERS = 100_000
#: The quantities of every probe that envelopes.csv carries (with their output quantity): the CSV's
#: probe columns but the 0/1 ``stuck`` flag and the probe's depth.
ENVELOPE_QUANTITIES: tuple[tuple[str, Quantity | None, str | None], ...] = tuple(
    column for column in PROBE_COLUMNS if column[0] not in ("stuck", "md"))
#: Global channels of envelopes.csv.
ENVELOPE_GLOBALS: tuple[tuple[str, Quantity], ...] = (("hookload", Quantity.FORCE), ("surface_torque", Quantity.TORQUE))
PERCENTILES = (10.0, 50.0, 90.0)

_NAME = r"[A-Za-z_][A-Za-z0-9_]*"
_KEY = re.compile(rf"{_NAME}(?:\.{_NAME}|\[\d+\])*")
_SEGMENT = re.compile(rf"\[(\d+)\]|\.?({_NAME})")
_QUANTITY = re.compile(r"\s*([-+]?(?:\d+\.?\d*|\.\d+)(?:[eE][-+]?\d+)?)\s*(.*?)\s*", re.DOTALL)

#: The output quantity of a slot dimension, where timeseries.csv has one (its suffix and factor).
_OUTPUT_QUANTITY: dict[Dimension, Quantity] = {
    Dimension.LENGTH: Quantity.LENGTH,
    Dimension.FORCE: Quantity.FORCE,
    Dimension.FORCE_WEIGHT: Quantity.FORCE,
    Dimension.TORQUE: Quantity.TORQUE,
    Dimension.VELOCITY: Quantity.VELOCITY,
}
#: Slots shown in the same unit in both systems (their pint unit).
_FIXED_UNIT: dict[Dimension, str] = {Dimension.TIME: "s", Dimension.ANGLE: "deg"}


# --- the ranges ------------------------------------------------------------------------------------


@dataclass(frozen=True)
class Range:
    """One ``--vary KEY=LO:HI[:N]``: the key path and the ends, as numbers in ``unit`` (None: bare)."""

    key: str
    text: str
    low: float
    high: float
    unit: str | None = None
    dimension: Dimension | None = None
    count: int | None = None

    def literal(self, value: float, *, whole: bool) -> str:
        """The YAML text of ``value`` for the member's file (a whole number stays whole when ``whole``)."""
        if whole and float(value).is_integer():
            number = str(int(value))
        else:
            number = repr(float(value))
            if "e" in number and "." not in number:  # YAML 1.1 reads a float only with a dot: 1e-05 → 1.0e-05
                mantissa, _, exponent = number.partition("e")
                number = f"{mantissa}.0e{exponent if exponent[0] in '+-' else '+' + exponent}"
        return number if self.unit is None else f'"{number} {self.unit}"'

    def si(self, value: float) -> float:
        """``value`` (in ``unit``) in SI; a bare value as it is."""
        if self.unit is None or self.dimension is None:
            return float(value)
        return parse_quantity(f"{value!r} {self.unit}", self.dimension, where=self.key)

    def column(self, system: UnitSystem) -> tuple[str, float]:
        """(members.csv column name, factor): value_out = factor · SI value (a bare value: as given)."""
        if self.unit is None or self.dimension is None:
            return self.key, 1.0
        quantity = _OUTPUT_QUANTITY.get(self.dimension)
        if quantity is not None:
            unit = OUTPUT_UNITS[system][quantity]
            return f"{self.key}_{unit.suffix}", unit.factor
        slot = SLOTS[self.dimension]
        target = _FIXED_UNIT.get(self.dimension) or (slot.si if system is UnitSystem.SI else slot.oilfield)
        factor = float(ureg.Quantity(1.0, slot.si).to(target).magnitude)
        return f"{self.key}_{_suffix(target)}", factor


def _suffix(unit: str) -> str:
    """A column suffix from a pint unit text, in the style of scenario.md (``ft/s`` → ``ftps``)."""
    return unit.replace("*", "").replace("/", "p").replace("^", "").replace(" ", "")


def _split_number(text: str, *, where: str) -> tuple[float, str | None]:
    match = _QUANTITY.fullmatch(text)
    if match is None:
        raise InputError(f'{where}: "{text.strip()}" is not a number or "NUMBER UNIT"')
    number = float(match.group(1))
    if not math.isfinite(number):
        raise InputError(f'{where}: "{text.strip()}" is not a finite number')
    return number, (match.group(2) or None)


def _dimension_of(text: str, *, where: str) -> Dimension:
    """The slot kind of ``"NUMBER UNIT"``: the first :class:`Dimension` whose slot reads it."""
    first: UnitError | None = None
    for dimension in Dimension:
        try:
            parse_quantity(text.strip(), dimension, where=where)
        except UnitError as error:
            first = first or error
            continue
        return dimension
    if first is not None and "unknown unit" in str(first):
        raise InputError(str(first).split(" (e.g.")[0]) from first
    raise InputError(f'{where}: "{text.strip()}" is no quantity a scenario value can hold') from first


def parse_vary(text: str) -> Range:
    """``KEY=LO:HI[:N]`` → :class:`Range`; bad text is an :class:`InputError` naming it (exit 2)."""
    where = f"--vary {text}"
    if "=" not in text:
        raise InputError(f"{where}: expected KEY=LO:HI:N (e.g. friction.dynamic=0.15:0.35:5)")
    key, _, spec = text.partition("=")
    key = key.strip()
    if not _KEY.fullmatch(key):
        raise InputError(f"{where}: {key!r} is not a key path (names joined by '.', list items as [INDEX], "
                         "e.g. string[0].cable.weight)")
    parts = spec.split(":")
    if len(parts) not in (2, 3):
        raise InputError(f"{where}: expected LO:HI or LO:HI:N after '=', got {spec!r}")
    low, low_unit = _split_number(parts[0], where=f"{where}: LO")
    high, high_unit = _split_number(parts[1], where=f"{where}: HI")
    count: int | None = None
    if len(parts) == 3:
        try:
            count = int(parts[2].strip())
        except ValueError:
            raise InputError(f"{where}: N must be a whole number of values, got {parts[2].strip()!r}") from None
        if not 1 <= count <= MAX_MEMBERS:
            raise InputError(f"{where}: N must be between 1 and {MAX_MEMBERS:,}, got {count}")
    if (low_unit is None) != (high_unit is None):
        raise InputError(f"{where}: give both LO and HI with a unit, or both as bare numbers")
    if low_unit is None or high_unit is None:
        return Range(key=key, text=text, low=low, high=high, count=count)
    dimension = _dimension_of(parts[0], where=f"{where}: LO")
    high_dimension = _dimension_of(parts[1], where=f"{where}: HI")
    if SLOTS[dimension].si != SLOTS[high_dimension].si:
        raise InputError(f"{where}: LO is {SLOTS[dimension].label}, HI {SLOTS[high_dimension].label}")
    if high_unit != low_unit:  # HI in LO's unit
        high = parse_quantity(parts[1].strip(), dimension, where=where) / parse_quantity(
            f"1 {low_unit}", dimension, where=where)
    return Range(key=key, text=text, low=low, high=high, unit=low_unit, dimension=dimension, count=count)


def design(ranges: Sequence[Range], *, method: str = "grid", samples: int | None = None,
           seed: int = 0) -> FloatArray:
    """The members' values (members × keys, each in its range's unit)."""
    if not ranges:
        raise InputError("--vary: give at least one KEY=LO:HI:N")
    if method == "grid":
        axes = []
        for r in ranges:
            count = r.count if r.count is not None else samples
            if count is None:
                raise InputError(f"--vary {r.text}: give the number of values (KEY=LO:HI:N) or --samples N")
            axes.append(np.linspace(r.low, r.high, count))
        total = math.prod(len(axis) for axis in axes)
        if total > MAX_MEMBERS:
            raise InputError(f"--vary: the grid has {total:,} members, more than the {MAX_MEMBERS:,} allowed")
        return np.array(list(itertools.product(*axes)), dtype=float).reshape(total, len(ranges))
    if method == "lhs":
        if samples is None:
            raise InputError("--method lhs: give the number of members with --samples N")
        given = [r.text for r in ranges if r.count is not None]
        if given:
            raise InputError(f"--vary {given[0]}: a per-key N is for --method grid; lhs takes --samples only")
        rng = np.random.default_rng(seed)
        values = np.empty((samples, len(ranges)))
        for column, r in enumerate(ranges):
            strata = (rng.permutation(samples) + rng.random(samples)) / samples
            values[:, column] = r.low + (r.high - r.low) * strata
        return values
    raise InputError(f"--method: {method!r} is not one of grid | lhs")


# --- members from the scenario's text ---------------------------------------------------------------


@dataclass(frozen=True)
class _Target:
    """Where a key's value sits in the file's text."""

    start: int
    end: int
    whole: bool
    line: int


class Template:
    """The scenario file's text with the spans of the varied values, to write each member's text."""

    def __init__(self, path: Path, ranges: Sequence[Range]) -> None:
        from athena_ros.scenario import _read_text, load_scenario

        self.path = path
        self.base = load_scenario(path)  # bad base input: the loader's own message, exit 2
        self.text = _read_text(path, limit=limits.MAX_SCENARIO_BYTES)
        root = yaml.compose(self.text, Loader=yaml.SafeLoader)  # safe: the loader has scanned it just now
        if root is None:  # the loader refuses an empty file; this is for the type checker
            raise InputError(f"{path}: the scenario is empty")
        self.ranges = tuple(ranges)
        self.targets = tuple(self._resolve(root, r) for r in self.ranges)
        seen: dict[int, str] = {}
        for r, target in zip(self.ranges, self.targets, strict=True):
            if target.start in seen:
                raise InputError(f"--vary {r.key}: the same value as --vary {seen[target.start]} (line {target.line})")
            seen[target.start] = r.key

    def _resolve(self, root: yaml.Node, r: Range) -> _Target:
        where = f"--vary {r.key}: {self.path}"
        node, path = root, ""
        for index, name in _SEGMENT.findall(r.key):
            shown = path or "the top level"
            if name:
                if not isinstance(node, yaml.MappingNode):
                    raise InputError(f"{where}: {shown} is {_kind_of(node)}, not a mapping with key {name!r}")
                keys = {str(k.value): v for k, v in node.value if isinstance(k, yaml.ScalarNode)}
                if name not in keys:
                    listed = ", ".join(keys) or "none"
                    raise InputError(f'{where}: {shown} has no key "{name}"{_suggestion(name, keys)} '
                                     f"(keys there: {listed}; a sweep varies values the file gives)")
                node, path = keys[name], f"{path}.{name}" if path else name
            else:
                item = int(index)
                if not isinstance(node, yaml.SequenceNode):
                    raise InputError(f"{where}: {shown} is {_kind_of(node)}, not a list with an item [{item}]")
                if item >= len(node.value):
                    raise InputError(f"{where}: {shown} has {len(node.value)} items, no [{item}]")
                node, path = node.value[item], f"{path}[{item}]"
        line = int(node.start_mark.line) + 1
        if not isinstance(node, yaml.ScalarNode):
            raise InputError(f"{where}:{line}: {path} is {_kind_of(node)}, not a number")
        value = yaml.constructor.SafeConstructor().construct_object(node)
        numeric = isinstance(value, (int, float)) and not isinstance(value, bool)
        if not numeric and not (isinstance(value, str) and _QUANTITY.fullmatch(value)):
            raise InputError(f"{where}:{line}: {path} is {_kind_of(node)}, not a number or quantity")
        whole = node.tag == "tag:yaml.org,2002:int"
        return _Target(start=int(node.start_mark.index), end=int(node.end_mark.index), whole=whole, line=line)

    def member_text(self, values: Sequence[float]) -> str:
        """The file's text with every varied value replaced (lines unchanged)."""
        text = self.text
        edits = sorted(zip(self.targets, self.ranges, values, strict=True), key=lambda e: -e[0].start)
        for target, r, value in edits:
            text = text[: target.start] + r.literal(value, whole=target.whole) + text[target.end:]
        return text

    def member(self, values: Sequence[float]) -> Scenario:
        """The member's scenario, read by the loader as ``athena simulate`` reads a file (raises its errors)."""
        from athena_ros.scenario import parse_scenario

        scenario = parse_scenario(self.member_text(values), source=str(self.path), base_dir=self.path.parent)
        return replace(scenario, source=self.path)


# --- running ---------------------------------------------------------------------------------------


@dataclass
class MemberRun:
    """What a worker sends back for one member: its status, message and result arrays."""

    status: str
    error: str = ""
    result: SimulationResult | None = None
    wall_s: float = math.nan
    worker: str = ""


def _one_line(text: str) -> str:
    return " ".join(str(text).split())


def run_member(scenario: Scenario) -> MemberRun:
    """One member in a worker: ``simulate(scenario)``, the result without its per-node profiles.

    Never raises for the run's own failures: they come back as the member's status.
    """
    from athena_ros.cluster import worker_address
    from athena_ros.simulate import simulate

    start = wallclock.perf_counter()
    where = worker_address()
    try:
        result = simulate(scenario)
    except ConvergenceError as error:
        return MemberRun("diverged", _one_line(str(error)), wall_s=wallclock.perf_counter() - start, worker=where)
    except AthenaError as error:
        return MemberRun("failed", _one_line(str(error)), wall_s=wallclock.perf_counter() - start, worker=where)
    except Exception as error:  # a bug must not end the other members; the table names it
        message = _one_line(f"{type(error).__name__}: {error}")
        return MemberRun("error", message, wall_s=wallclock.perf_counter() - start, worker=where)
    nodes = result.node_md.size
    compact = replace(result, tension_profile=np.empty((0, nodes)), torque_profile=np.empty((0, nodes)))
    return MemberRun("ok", result=compact, wall_s=wallclock.perf_counter() - start, worker=where)


@dataclass
class Member:
    """One member of a sweep: its index, values (in the ranges' units) and what became of it."""

    index: int
    values: tuple[float, ...]
    status: str = "pending"
    error: str = ""
    result: SimulationResult | None = None
    wall_s: float = math.nan
    worker: str = ""
    scenario: Scenario | None = None


@dataclass
class Sweep:
    """A whole sweep: the ranges, the members in index order, where and how long it ran."""

    name: str
    ranges: tuple[Range, ...]
    members: list[Member]
    workers: int = 0
    address: str = ""
    wall_s: float = 0.0
    submitted: int = 0

    @property
    def ok(self) -> list[Member]:
        return [m for m in self.members if m.status == "ok"]


def prepare(path: str | Path, ranges: Sequence[Range], *, method: str = "grid", samples: int | None = None,
            seed: int = 0) -> Sweep:
    """Read the scenario, build every member's scenario (bad ones marked ``bad_input``).

    Raises :class:`InputError` when the loader refuses every member (its first message).
    """
    template = Template(Path(path), ranges)
    values = design(template.ranges, method=method, samples=samples, seed=seed)
    members = []
    for index, row in enumerate(values):
        member = Member(index=index, values=tuple(float(v) for v in row))
        try:
            member.scenario = template.member(row)
        except AthenaError as error:
            member.status, member.error = "bad_input", _one_line(str(error))
        members.append(member)
    if all(m.scenario is None for m in members):
        shown = ", ".join(f"{r.key}={m.values[i]:g}" for i, r in enumerate(template.ranges) for m in members[:1])
        raise InputError(f"every member is refused; the first ({shown}): {members[0].error}")
    return Sweep(name=template.base.name, ranges=template.ranges, members=members)


class _Bar:
    """tqdm over members (only on a terminal, as athena simulate's bar)."""

    def __init__(self, total: int, label: str, enabled: bool) -> None:
        self.bar: Any = None
        if enabled and sys.stderr.isatty() and total:
            from tqdm import tqdm

            self.bar = tqdm(total=total, desc=label, unit="member", leave=False)

    def update(self, note: str = "") -> None:
        if self.bar is not None:
            self.bar.update(1)
            if note:
                self.bar.set_postfix_str(note, refresh=False)

    def close(self) -> None:
        if self.bar is not None:
            self.bar.close()


class Interrupt:
    """Ctrl-C as a flag, not an exception raised wherever the interpreter happens to be.

    Python raises KeyboardInterrupt in whatever code the main thread runs when
    SIGINT arrives; inside Dask that may be a garbage-collector callback or an
    event-loop hook, where it is printed as "Exception ignored" and lost (the
    sweep then finished and wrote its outputs).  While this context is open,
    SIGINT only sets :attr:`requested`; :func:`run` polls it between results and
    :meth:`check` raises KeyboardInterrupt at the points the caller chooses
    (before the outputs are put in place), so Ctrl-C always cancels the futures,
    writes nothing and exits 130.  Outside the main thread (a sweep called from
    a worker thread) signals cannot be caught and the context does nothing.
    """

    def __init__(self) -> None:
        self.requested = False
        self._previous: Any = None

    def __enter__(self) -> Interrupt:
        if threading.current_thread() is threading.main_thread():
            self._previous = signal.signal(signal.SIGINT, self._handle)
        return self

    def __exit__(self, *exc: object) -> None:
        if self._previous is not None:
            signal.signal(signal.SIGINT, self._previous)
            self._previous = None

    def _handle(self, signum: int, frame: object) -> None:
        self.requested = True

    def check(self) -> None:
        """Raise KeyboardInterrupt here when Ctrl-C came."""
        if self.requested:
            raise KeyboardInterrupt


#: Seconds between looks at the futures and at Ctrl-C while members run.
POLL_S = 0.05


def run(sweep: Sweep, client: Client, *, progress: bool = False, on_submitted: Any = None,
        interrupt: Interrupt | None = None) -> Sweep:
    """Run every prepared member of ``sweep`` as a Dask task on ``client``; fills in the members.

    Ctrl-C (KeyboardInterrupt, or ``interrupt.requested``) cancels the pending tasks and raises
    KeyboardInterrupt.
    """
    from distributed import as_completed

    from athena_ros.cluster import address_of, worker_count

    interrupt = interrupt or Interrupt()
    interrupt.check()
    todo = [m for m in sweep.members if m.scenario is not None]
    sweep.address = address_of(client)
    sweep.workers = worker_count(client)
    start = wallclock.perf_counter()
    futures = {client.submit(run_member, m.scenario, pure=False, key=f"athena-sweep-member-{m.index}-{id(sweep)}"): m
               for m in todo}
    sweep.submitted = len(futures)
    bar = _Bar(len(futures), sweep.name, progress)
    failed = 0
    try:
        if on_submitted is not None:
            on_submitted(sweep)
        pending = as_completed(futures, loop=client.loop)
        while not pending.is_empty():
            interrupt.check()
            ready = pending.next_batch(block=False)
            if not ready:
                wallclock.sleep(POLL_S)
                continue
            for future in ready:
                member = futures[future]
                try:
                    outcome: MemberRun = future.result()
                except Exception as error:  # the task itself was lost (worker died, KilledWorker, cancelled)
                    outcome = MemberRun("error", _one_line(f"{type(error).__name__}: {error}"))
                future.release()
                member.status, member.error, member.result, member.wall_s, member.worker = (
                    outcome.status, outcome.error, outcome.result, outcome.wall_s, outcome.worker)
                member.scenario = None  # the worker's copy ran; keep the client's memory to the results
                failed += outcome.status != "ok"
                bar.update(f"{failed} failed" if failed else "")
        interrupt.check()
    except BaseException:
        client.cancel(list(futures))
        raise
    finally:
        bar.close()
    sweep.wall_s = wallclock.perf_counter() - start
    return sweep


# --- outputs ---------------------------------------------------------------------------------------


def _cell(value: object) -> str:
    if value is None:
        return ""
    if isinstance(value, (float, np.floating)):
        return f"{float(value):.9g}" if math.isfinite(value) else ""
    return str(value)


_EXTREME_FIELDS = ("max", "max_time_s", "min", "min_time_s", "md")


def member_columns(sweep: Sweep, system: UnitSystem) -> tuple[list[str], list[list[str]]]:
    """members.csv: the header and one row of cells per member."""
    from athena_ros.output import summary

    summaries = {m.index: summary(m.result, system) for m in sweep.members if m.result is not None}
    extremes: list[tuple[str, str, str]] = []  # (extreme, field, column)
    if summaries:
        first = next(iter(summaries.values()))["extremes"]
        md_unit = first.get("md_unit", "")
        for name, block in first.items():
            if not isinstance(block, dict):
                continue
            for key in _EXTREME_FIELDS:
                if key not in block:
                    continue
                suffix = {"max": f"_{block['unit']}", "min": f"_{block['unit']}", "md": f"_{md_unit}"}.get(key, "")
                extremes.append((name, key, f"{name}.{key}{suffix}"))
    columns = [r.column(system) for r in sweep.ranges]
    header = ["index", *(name for name, _ in columns), *(column for _, _, column in extremes),
              "jar_fire_times_s", "events", "steps", "nonconverged_steps", "max_iterations", "wall_s",
              "worker", "status", "error"]
    rows = []
    for member in sweep.members:
        cells = [str(member.index)]
        for r, (_, factor), value in zip(sweep.ranges, columns, member.values, strict=True):
            cells.append(_cell(r.si(value) * factor if r.unit is not None else value))
        info = summaries.get(member.index)
        if info is None:
            cells += [""] * (len(extremes) + 5)
        else:
            for name, key, _ in extremes:
                cells.append(_cell(info["extremes"].get(name, {}).get(key)))
            fires = [f"{e['time_s']:.9g}" for e in info["jar_events"] if e["event"] == "firing"]
            cells.append(" ".join(fires))
            cells.append(" ".join(f"{e['event']}@{e['time_s']:.9g}" for e in info["events"]))
            convergence = info["convergence"]
            cells += [str(info["steps"]), str(convergence["nonconverged_steps"]), str(convergence["max_iterations"])]
        cells += [_cell(member.wall_s), member.worker, member.status, member.error]
        rows.append(cells)
    return header, rows


def write_members(sweep: Sweep, path: Path, system: UnitSystem) -> None:
    header, rows = member_columns(sweep, system)
    with path.open("w", newline="") as handle:
        writer = csv.writer(handle)
        writer.writerow(header)
        writer.writerows(rows)


def envelope_signals(result: SimulationResult, system: UnitSystem) -> list[tuple[str, str, float]]:
    """(channel, column name, factor from SI) of every signal in envelopes.csv."""
    from athena_ros.output import column_name

    signals = []
    for probe in result.probe_names:
        for quantity_name, quantity, suffix in ENVELOPE_QUANTITIES:
            channel = f"{probe}.{quantity_name}"
            factor = OUTPUT_UNITS[system][quantity].factor if quantity is not None else 1.0
            signals.append((channel, column_name(channel, quantity, system, suffix), factor))
    for channel, quantity in ENVELOPE_GLOBALS:
        signals.append((channel, column_name(channel, quantity, system), OUTPUT_UNITS[system][quantity].factor))
    return signals


def common_time(results: Sequence[SimulationResult]) -> FloatArray:
    """The output times shared by ``results``: theirs if all agree, else the first's up to the shortest end."""
    first = results[0].time
    if all(r.time.shape == first.shape and np.array_equal(r.time, first) for r in results):
        return first
    end = min(float(r.time[-1]) for r in results)
    return first[first <= end]


def _on(result: SimulationResult, channel: str, time: FloatArray) -> FloatArray:
    values = np.asarray(result[channel], dtype=float)
    if result.time.shape == time.shape and np.array_equal(result.time, time):
        return values
    return np.interp(time, result.time, values)


def envelopes(sweep: Sweep, system: UnitSystem) -> tuple[FloatArray, dict[str, FloatArray]]:
    """The common times and, per column ``CHANNEL_U.P10|P50|P90``, the percentile across members."""
    results = [m.result for m in sweep.ok if m.result is not None]
    time = common_time(results)
    out: dict[str, FloatArray] = {}
    for channel, column, factor in envelope_signals(results[0], system):
        stack = np.vstack([_on(r, channel, time) for r in results]) * factor
        if np.isnan(stack).any():
            with warnings.catch_warnings():
                warnings.simplefilter("ignore", RuntimeWarning)  # all-NaN times: no string at that md
                levels = np.nanpercentile(stack, PERCENTILES, axis=0)
        else:
            levels = np.percentile(stack, PERCENTILES, axis=0)
        for p, row in zip(PERCENTILES, levels, strict=True):
            out[f"{column}.P{p:.0f}"] = row
    return time, out


def write_envelopes(sweep: Sweep, path: Path, system: UnitSystem) -> None:
    time, columns = envelopes(sweep, system)
    with path.open("w", newline="") as handle:
        writer = csv.writer(handle)
        writer.writerow(["time_s", *columns])
        for i, t in enumerate(time):
            writer.writerow([_cell(t), *(_cell(values[i]) for values in columns.values())])


def _tornado_outputs(sweep: Sweep) -> list[tuple[str, str, str]]:
    """(label, extreme, field) of the extremes the tornado shows."""
    outputs = [("hook load, max", "hookload", "max"), ("hook load, min", "hookload", "min"),
               ("max tension along the string", "max_tension", "max")]
    if any(m.result is not None and np.any(m.result["surface_torque"] != 0.0) for m in sweep.ok):
        outputs.append(("surface torque, max", "surface_torque", "max"))
    return outputs


def sensitivity(sweep: Sweep, system: UnitSystem) -> list[tuple[str, str, float, float]]:
    """(output, key, at_low, at_high) of the linear fit (module docstring), in ``system`` units."""
    from athena_ros.output import summary

    ok = [m for m in sweep.ok if m.result is not None]
    if len(ok) < 2:
        return []
    x = np.array([[(v - r.low) / (r.high - r.low) if r.high != r.low else 0.5
                   for r, v in zip(sweep.ranges, m.values, strict=True)] for m in ok])
    design_matrix = np.column_stack([np.ones(len(ok)), x])
    infos = [summary(m.result, system)["extremes"] for m in ok]  # type: ignore[arg-type]
    rows = []
    for label, name, key in _tornado_outputs(sweep):
        y = np.array([info[name][key] for info in infos], dtype=float)
        coefficients, *_ = np.linalg.lstsq(design_matrix, y, rcond=None)
        middle = coefficients[0] + 0.5 * coefficients[1:].sum()
        unit = infos[0][name]["unit"]
        for r, b in zip(sweep.ranges, coefficients[1:], strict=True):
            rows.append((f"{label} ({unit})", r.key, float(middle - 0.5 * b), float(middle + 0.5 * b)))
    return rows


def write_sensitivity(rows: Iterable[tuple[str, str, float, float]], path: Path) -> None:
    with path.open("w", newline="") as handle:
        writer = csv.writer(handle)
        writer.writerow(["output", "key", "at_low", "at_high", "swing"])
        for output, key, low, high in rows:
            writer.writerow([output, key, _cell(low), _cell(high), _cell(high - low)])


def write_plots(sweep: Sweep, out: Path, system: UnitSystem,
                rows: Sequence[tuple[str, str, float, float]]) -> list[Path]:
    """``envelopes.png`` and ``tornado.png`` (the latter where a fit exists)."""
    with literal_text():
        return _write_plots(sweep, out, system, rows)


def _write_plots(sweep: Sweep, out: Path, system: UnitSystem,
                 rows: Sequence[tuple[str, str, float, float]]) -> list[Path]:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    written = []
    force = DISPLAY_UNITS[system][Quantity.FORCE]
    results = [m.result for m in sweep.ok if m.result is not None]
    time = common_time(results)
    probes = [p for p in results[0].probe_names if any(np.any(r[f"{p}.tension"] != 0.0) for r in results)]
    channels = ["hookload", *(f"{p}.tension" for p in probes[:5])]  # a free bottom's 0 N says nothing
    fig, axes = plt.subplots(len(channels), 1, figsize=(9, 2.2 * len(channels) + 1), sharex=True,
                             constrained_layout=True, squeeze=False)
    for ax, channel in zip(axes[:, 0], channels, strict=True):
        stack = np.vstack([_on(r, channel, time) for r in results]) * force.factor
        with warnings.catch_warnings():
            warnings.simplefilter("ignore", RuntimeWarning)
            p10, p50, p90 = np.nanpercentile(stack, PERCENTILES, axis=0)
        ax.fill_between(time, p10, p90, color="tab:blue", alpha=0.25, lw=0, label="P10–P90")
        ax.plot(time, p50, color="tab:blue", lw=1.5, label="P50")
        ax.set_ylabel(plot_text(f"{channel}\n({force.label})", limit=60))
        ax.grid(True, alpha=0.3)
        ax.legend(fontsize="small", loc="best")
    axes[-1, 0].set_xlabel("time (s)")
    fig.suptitle(plot_text(f"Envelopes of {len(results)} members — {sweep.name}"))
    path = out / "envelopes.png"
    with writing(path):
        fig.savefig(path, dpi=110)
    plt.close(fig)
    written.append(path)

    if rows:
        outputs = list(dict.fromkeys(output for output, _, _, _ in rows))
        fig, axes = plt.subplots(len(outputs), 1, figsize=(8, 1.2 + (0.5 * len(sweep.ranges) + 1.0) * len(outputs)),
                                 constrained_layout=True, squeeze=False)
        for ax, output in zip(axes[:, 0], outputs, strict=True):
            mine = sorted((r for r in rows if r[0] == output), key=lambda r: abs(r[3] - r[2]))
            middle = 0.5 * (mine[0][2] + mine[0][3])
            for position, (_, _key, low, high) in enumerate(mine):
                ax.barh(position, low - middle, left=middle, color="tab:blue", label="at LO" if position == 0 else None)
                ax.barh(position, high - middle, left=middle, color="tab:orange",
                        label="at HI" if position == 0 else None)
            ax.set_yticks(range(len(mine)), [plot_text(key, limit=40) for _, key, _, _ in mine])
            ax.axvline(middle, color="k", lw=0.8)
            ax.set_xlabel(plot_text(output))
            ax.grid(True, axis="x", alpha=0.3)
            ax.legend(fontsize="small", loc="best")
        fig.suptitle(plot_text(f"Sensitivity (linear fit over the ranges) — {sweep.name}"))
        path = out / "tornado.png"
        with writing(path):
            fig.savefig(path, dpi=110)
        plt.close(fig)
        written.append(path)
    return written


def write_outputs(sweep: Sweep, staging: Path, system: UnitSystem, *, plots: bool) -> list[Path]:
    """Everything into ``staging``: members.csv always, the rest when at least one member ran."""
    written = [staging / "members.csv"]
    with writing(written[0]):
        write_members(sweep, written[0], system)
    if not sweep.ok:
        return written
    with writing(staging / "envelopes.csv"):
        write_envelopes(sweep, staging / "envelopes.csv", system)
    written.append(staging / "envelopes.csv")
    rows = sensitivity(sweep, system)
    with writing(staging / "sensitivity.csv"):
        write_sensitivity(rows, staging / "sensitivity.csv")
    written.append(staging / "sensitivity.csv")
    if plots:
        written += write_plots(sweep, staging, system, rows)
    return written


# --- the command -----------------------------------------------------------------------------------


def _parser() -> argparse.ArgumentParser:
    parser = OneLineParser(prog="athena sweep", description="run an ensemble of a scenario as Dask tasks "
                           "(docs/ensembles.md)")
    parser.add_argument("scenario", help="scenario YAML file")
    parser.add_argument("--vary", action="append", required=True, metavar="KEY=LO:HI:N",
                        help='a number of the file by its key path and its range, units as in scenario files '
                             '(friction.dynamic=0.15:0.35:5, "surface.motion.velocity[1][1]=-250 ft/min:-350 ft/min:3"); '
                             "repeat for more keys")
    parser.add_argument("--samples", type=int, default=None,
                        help="lhs: the number of members; grid: N of keys that give none")
    parser.add_argument("--method", choices=("grid", "lhs"), default="grid",
                        help="grid: every combination (default); lhs: a Latin hypercube of --samples members")
    parser.add_argument("--seed", type=int, default=0, help="seed of the Latin hypercube (default 0)")
    where = parser.add_mutually_exclusive_group()
    where.add_argument("--workers", type=int, default=None,
                       help="worker processes of the local Dask cluster (default: one per core)")
    where.add_argument("--scheduler", default=None, metavar="ADDRESS",
                       help="run on an existing Dask scheduler (tcp://HOST:8786) instead of a local cluster")
    parser.add_argument("--out", required=True, help="output folder (replaced whole once the sweep is complete)")
    parser.add_argument("--units", choices=("si", "oilfield"), default="si", help="units of the tables and plots")
    parser.add_argument("--no-plots", action="store_true", help="skip envelopes.png and tornado.png")
    parser.add_argument("--quiet", action="store_true", help="no progress bar")
    return parser


def _announce(sweep: Sweep) -> None:
    print(f"athena sweep: {sweep.submitted} members submitted to {sweep.workers} workers at {sweep.address}",
          flush=True)


def main(argv: Sequence[str] | None = None) -> int:
    """``athena sweep ...``: 0 when members ran, 1 when none did, 2 on bad input, 130 on Ctrl-C."""
    try:
        args = _parser().parse_args(argv)
    except SystemExit as exit_:
        return int(exit_.code or 0) if not isinstance(exit_.code, str) else 2
    prog = "athena sweep"
    try:
        if args.samples is not None and not 1 <= args.samples <= MAX_MEMBERS:
            raise InputError(f"--samples: must be between 1 and {MAX_MEMBERS:,}, got {args.samples}")
        if args.workers is not None and not 1 <= args.workers <= 1024:
            raise InputError(f"--workers: must be between 1 and 1024, got {args.workers}")
        ranges = [parse_vary(text) for text in args.vary]
        sweep = prepare(args.scenario, ranges, method=args.method, samples=args.samples, seed=args.seed)
        system = UnitSystem(args.units)
        out = Path(args.out)
        from athena_ros.cluster import dask_client

        with Interrupt() as interrupt, output_folder(out, command=prog) as staging:  # in place only when complete
            with dask_client(workers=args.workers, scheduler=args.scheduler) as client:
                run(sweep, client, progress=not args.quiet, on_submitted=_announce, interrupt=interrupt)
            interrupt.check()
            written = write_outputs(sweep, staging, system, plots=not args.no_plots)
            interrupt.check()  # Ctrl-C while writing: the staged outputs are thrown away
    except AthenaError as error:
        print_error(prog, error)
        return error.exit_code
    except KeyboardInterrupt:
        print(f"{prog}: interrupted: pending members cancelled, cluster closed, nothing written to {args.out}",
              file=sys.stderr)
        return 130
    ok = len(sweep.ok)
    total = len(sweep.members)
    rate = 60.0 * sweep.submitted / sweep.wall_s if sweep.wall_s > 0 else math.inf
    names = ", ".join(str(out / p.relative_to(staging)) for p in written)
    print(f"{sweep.name}: {total} members ({ok} ran, {total - ok} failed) on {sweep.workers} workers in "
          f"{sweep.wall_s:.1f} s ({rate:.1f} members/min); wrote {names}")
    if ok < total:
        print(f"warning: {total - ok} of {total} members failed (status and error columns of {out / 'members.csv'})",
              file=sys.stderr)
    if not ok:
        first = next(m for m in sweep.members if m.error)
        print_error(prog, f"no member ran; member {first.index}: {first.error}")
        return 1
    return 0


__all__ = ["Interrupt", "Member", "MemberRun", "Range", "Sweep", "Template", "design", "envelopes", "main", "parse_vary",
           "prepare", "run", "run_member", "sensitivity"]
