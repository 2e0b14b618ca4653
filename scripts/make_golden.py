#!/usr/bin/env python3
"""Golden outputs of the engine: ``python scripts/make_golden.py [--check] [--only NAME ...]``.

Runs every example scenario (``config/scenarios/*.yaml``, the demo jarring
well ``config/bags/demo_wireline_jarring.yaml`` and the bag scenarios of
``test/data/bags/scenarios``), the model.md §7 reference cases (both schemes,
the corners of ``test/test_reference_cases.py``'s grid of meshes and steps)
and a few extra cases that drive every discrete mode of the step (jar and
accelerator, refine windows, stiffness-proportional damping, ``stuck_until``
and ``spring`` bottoms, bit torque and a bit stick that releases, tortuosity,
coupled stick-slip at the bench's sizes), and stores for each one
``test/data/golden/<name>.npz``:

* ``time`` and every channel of :class:`~athena_ros.simulate.SimulationResult`
  (``ch:<name>``), all samples;
* the tension and torque profiles along the string, decimated to at most
  :data:`PROFILE_ROWS` samples;
* the events (time, kind) and the run's step statistics.

Two sets are kept.  ``test/data/golden/``: the *reference*, what the
pure-Python engine of main computed (version 1's arithmetic; ``--exact``
regenerates it with the kernel's exact path, which reproduces it, or run the
script in a worktree of main).  ``test/data/golden/fast/``: what the default
engine (the fast arithmetic, kernel.py "Arithmetic") computes (``--fast``).

``test/test_golden.py`` re-runs each case and compares (1e-9 of each signal's
range): the exact path against the reference, the default engine against
the fast set, and the two paths against each other to a physics tolerance.  The golden files are what the engine computed when they were made:
a change that is meant to change results regenerates them in a commit that
says why (``--check`` reports the largest deviations without writing).
"""

from __future__ import annotations

import argparse
import math
import sys
from collections.abc import Callable
from dataclasses import replace
from pathlib import Path
from typing import Any

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
if str(ROOT) not in sys.path:
    sys.path.insert(0, str(ROOT))

from athena_ros.model import si  # noqa: E402
from athena_ros.model.config import (  # noqa: E402
    BitStick,
    BottomCondition,
    BottomSpec,
    DampingSpec,
    FrictionSpec,
    InitialState,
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
from athena_ros.scenario import load_scenario  # noqa: E402
from athena_ros.simulate import SimulationResult, simulate  # noqa: E402

GOLDEN_DIR = ROOT / "test" / "data" / "golden"
#: The default (fast-arithmetic) engine's outputs.
GOLDEN_FAST_DIR = GOLDEN_DIR / "fast"
#: Profiles (samples × nodes) are kept at this many samples at most, evenly spaced.
PROFILE_ROWS = 20
#: Test tolerance: a channel matches when |new − golden| ≤ RELATIVE·(its range over the run).
RELATIVE = 1e-9

FOOT = si.FOOT
INCH = si.INCH
LBF = si.POUND_FORCE
FT_PER_MIN = si.FOOT / si.MINUTE
RPM = 2.0 * math.pi / si.MINUTE


def _with_solver(scenario: Scenario, **changes: Any) -> Scenario:
    return replace(scenario, solver=replace(scenario.solver, **changes))


def _cable(length: float, name: str | None = None) -> Section:
    return Section(
        kind=SectionKind.CABLE, name=name, length=length, od=0.464 * INCH,
        weight_per_length=0.321 * LBF / FOOT, stretch=0.770 / (1000.0 * LBF * 1000.0),
    )


def _tube(kind: SectionKind, length: float, **fields: Any) -> Section:
    return Section(kind=kind, length=length, od=2.125 * INCH, id=0.5 * INCH, **fields)


def _jar_and_accelerator(scheme: SchemeName) -> Scenario:
    """Cable, accelerator, tool, jar, stuck fish: pick up until the jar fires and strikes, slack off to re-cock.

    A refine window (0.2 ms) around the firing and light stiffness-proportional damping.
    """
    string = (
        _cable(1000.0 * FOOT, name="cable"),
        _tube(SectionKind.ACCELERATOR, 8.0 * FOOT, stroke=8.0 * INCH, stiffness=2.0e5, name="accelerator"),
        _tube(SectionKind.TOOL, 30.0 * FOOT, weight=770.0 * LBF, name="toolstring"),
        _tube(SectionKind.JAR, 6.0 * FOOT, stroke=6.0 * INCH, up_release=1500.0 * LBF,
              down_release=3000.0 * LBF, name="jar"),
        _tube(SectionKind.FISH, 10.0 * FOOT, weight=220.0 * LBF, name="fish"),
    )
    speed = 60.0 * FT_PER_MIN
    return Scenario(
        name=f"jar and accelerator ({scheme.value})",
        well=WellSpec(shape=WellShape.VERTICAL, depth=2000.0 * FOOT, hole_diameter=6.0 * INCH),
        string=string,
        solver=SolverSpec(
            element_length=50.0 * FOOT, dt=1e-3, duration=6.0, scheme=scheme, output_interval=5e-3,
            refine=(RefineWindow(start=1.0, end=2.0, dt=2e-4),),
        ),
        bottom=BottomSpec(condition=BottomCondition.STUCK),
        damping=DampingSpec(viscous=5.0, stiffness_proportional=2e-4),
        surface=SurfaceSpec(velocity=((0.0, -speed), (2.2, -speed), (2.5, 2.0 * speed), (10.0, 2.0 * speed))),
    )


def _cable_bottom(condition: BottomCondition, scheme: SchemeName) -> Scenario:
    """5000 ft of cable on a ``stuck_until`` (800 lbf) or ``spring`` bottom, picked up on a ramp."""
    length = 5000.0 * FOOT
    bottom = (
        BottomSpec(condition=condition, release_force=800.0 * LBF)
        if condition is BottomCondition.STUCK_UNTIL
        else BottomSpec(condition=condition, stiffness=0.5 / (0.770 / (1000.0 * LBF * 1000.0) * length))
    )
    return Scenario(
        name=f"cable on a {condition.value} bottom ({scheme.value})",
        well=WellSpec(shape=WellShape.VERTICAL, depth=6000.0 * FOOT, hole_diameter=6.0 * INCH),
        string=(_cable(length),),
        solver=SolverSpec(element_length=50.0 * FOOT, dt=1e-3, duration=3.0, scheme=scheme, output_interval=2e-3),
        bottom=bottom,
        damping=DampingSpec(viscous=2.0),
        surface=SurfaceSpec(velocity=((0.0, 0.0), (2.0, -300.0 * FT_PER_MIN), (10.0, -300.0 * FT_PER_MIN))),
    )


def _rotating_pipe(scheme: SchemeName, *, elements: int, duration: float, tortuous: bool) -> Scenario:
    """Drill pipe in a 45° slant well tripping out at 60 ft/min and rotating at 100 RPM with stick-slip
    (the bench's ``rotating`` case), optionally with tortuosity, a bit torque and a bit stick that releases."""
    depth = 10_000.0 * FOOT
    well = WellSpec(
        shape=WellShape.SLANT, depth=depth, hole_diameter=8.5 * INCH, kickoff=1000.0 * FOOT,
        inclination=math.radians(45.0), fluid_density=1400.0,
        tortuosity=Tortuosity(amplitude=math.radians(1.0), period=300.0 * FOOT) if tortuous else None,
    )
    bottom = (
        BottomSpec(bit_torque=2000.0, bit_stick=BitStick(at=1.0, release_at=2.0)) if tortuous else BottomSpec()
    )
    return Scenario(
        name=f"rotating pipe {elements} elements ({scheme.value}{', tortuous' if tortuous else ''})",
        well=well,
        string=(Section(kind=SectionKind.PIPE, length=depth, od=5 * INCH, id=4.276 * INCH),),
        solver=SolverSpec(element_length=depth / elements, dt=1e-3, duration=duration, scheme=scheme,
                          output_interval=5e-3),
        friction=FrictionSpec(dynamic=0.25, static=0.30),
        initial=InitialState.STEADY,
        bottom=bottom,
        surface=SurfaceSpec(
            velocity=((0.0, -60 * FT_PER_MIN),),
            rotary_speed=((0.0, 100.0 * RPM), (1.5, 100.0 * RPM), (1.6, 60.0 * RPM)),
            torque_limit=17_500.0 if tortuous else None,
        ),
    )


def golden_cases() -> dict[str, Callable[[], Scenario]]:
    """Every golden case by name (file stem), as a builder (scenarios load lazily)."""
    cases: dict[str, Callable[[], Scenario]] = {}
    files = sorted((ROOT / "config" / "scenarios").glob("*.yaml"))
    files += [ROOT / "config" / "bags" / "demo_wireline_jarring.yaml"]
    files += sorted((ROOT / "test" / "data" / "bags" / "scenarios").glob("*.yaml"))
    for path in files:
        prefix = "bag_" if "bags" in path.parts and "test" in path.parts else ""
        cases[f"{prefix}{path.stem}"] = lambda path=path: load_scenario(path)
    # The reference grid's corners (test_reference_cases runs the whole grid against the analytic steps).
    corners = ((SchemeName.SIMPLE, 50.0 * FOOT, 1e-3), (SchemeName.FORWARD, 25.0 * FOOT, 0.5e-3))
    for scheme, element_length, dt in corners:
        tag = f"{scheme.value}_{element_length / FOOT:.0f}ft_{dt * 1e3:g}ms"
        cases[f"reference_1_{tag}"] = lambda s=scheme, h=element_length, d=dt: _with_solver(
            load_scenario(ROOT / "config" / "scenarios" / "cable_pickup_stuck_tool.yaml"),
            scheme=s, element_length=h, dt=d, duration=2.4, output_interval=5e-3,
        )
        cases[f"reference_2_{tag}"] = lambda s=scheme, h=element_length, d=dt: _with_solver(
            load_scenario(ROOT / "config" / "scenarios" / "bit_stick.yaml"),
            scheme=s, element_length=h, dt=d, duration=2.0, output_interval=5e-3,
        )
    for scheme in (SchemeName.SIMPLE, SchemeName.FORWARD):
        cases[f"jar_accelerator_{scheme.value}"] = lambda s=scheme: _jar_and_accelerator(s)
        cases[f"stuck_until_{scheme.value}"] = lambda s=scheme: _cable_bottom(BottomCondition.STUCK_UNTIL, s)
        cases[f"spring_bottom_{scheme.value}"] = lambda s=scheme: _cable_bottom(BottomCondition.SPRING, s)
        cases[f"rotating_tortuous_{scheme.value}"] = lambda s=scheme: _rotating_pipe(
            s, elements=100, duration=3.0, tortuous=True
        )
    cases["rotating_100"] = lambda: _rotating_pipe(SchemeName.SIMPLE, elements=100, duration=3.0, tortuous=False)
    cases["rotating_1000"] = lambda: _rotating_pipe(SchemeName.SIMPLE, elements=1000, duration=0.5, tortuous=False)
    return cases


def record(result: SimulationResult) -> dict[str, np.ndarray]:  # type: ignore[type-arg]
    """The arrays stored for one run (see the module docstring)."""
    rows = result.time.size
    keep = np.unique(np.linspace(0, rows - 1, min(rows, PROFILE_ROWS)).round().astype(np.int64))
    out: dict[str, np.ndarray] = {  # type: ignore[type-arg]
        "time": result.time,
        "profile_rows": keep,
        "tension_profile": result.tension_profile[keep],
        "torque_profile": result.torque_profile[keep],
        "event_time": np.array([e.time for e in result.events], dtype=float),
        "event_kind": np.array([e.kind for e in result.events], dtype=str),
        "stats": np.array([result.steps, result.nonconverged_steps, result.max_iterations], dtype=np.int64),
    }
    for name, values in result.channels.items():
        out[f"ch:{name}"] = np.asarray(values)
    return out


def compare(golden: dict[str, np.ndarray], new: dict[str, np.ndarray]) -> list[str]:  # type: ignore[type-arg]
    """Mismatches of ``new`` against ``golden``: one line each, empty when they agree.

    Numbers match when ``|new − golden| ≤ RELATIVE·range`` with range the
    signal's peak-to-peak over the run (a constant signal: its magnitude, at
    least 1 in its SI unit); strings, integers' shapes and events exactly.
    """
    problems = []
    if set(golden) != set(new):
        problems.append(f"channels differ: only golden {sorted(set(golden) - set(new))}, "
                        f"only new {sorted(set(new) - set(golden))}")
    for key in sorted(set(golden) & set(new)):
        g, n = golden[key], new[key]
        if g.shape != n.shape:
            problems.append(f"{key}: shape {n.shape} != golden {g.shape}")
            continue
        if g.dtype.kind in "US" or key in ("event_kind",):
            if not np.array_equal(g, n):
                problems.append(f"{key}: differs")
            continue
        if g.size == 0:
            continue
        g64, n64 = g.astype(float), n.astype(float)
        gaps = np.isnan(g64)  # profiles of a string whose node count changes (payout): NaN where no node is
        if gaps.any():
            if not np.array_equal(gaps, np.isnan(n64)):
                problems.append(f"{key}: the NaN entries (no node there) differ")
                continue
            g64, n64 = g64[~gaps], n64[~gaps]
            if g64.size == 0:
                continue
        span = float(np.ptp(g64)) if key not in ("event_time", "time") else 0.0
        scale = span if span > 0 else max(float(np.max(np.abs(g64))), 1.0)
        error = float(np.max(np.abs(n64 - g64)))
        if not error <= RELATIVE * scale:
            problems.append(f"{key}: max |Δ| {error:.3g} > {RELATIVE:g} × {scale:.3g}")
    return problems


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--check", action="store_true", help="compare with the stored files, write nothing")
    parser.add_argument("--only", nargs="*", help="case names (default: all)")
    which = parser.add_mutually_exclusive_group()
    which.add_argument("--exact", action="store_true",
                       help="the reference set with Engine(fast_arithmetic=False) (default: the default engine)")
    which.add_argument("--fast", action="store_true", help="the default engine's set, test/data/golden/fast")
    args = parser.parse_args(argv)
    cases = golden_cases()
    names = args.only or list(cases)
    folder = GOLDEN_FAST_DIR if args.fast else GOLDEN_DIR
    folder.mkdir(parents=True, exist_ok=True)
    failed = 0
    for name in names:
        scenario = cases[name]()
        if args.exact:
            from athena_ros.model.engine import Engine

            data = record(simulate(scenario, engine=Engine(scenario, fast_arithmetic=False)))
        else:
            data = record(simulate(scenario))
        path = folder / f"{name}.npz"
        if args.check:
            with np.load(path) as stored:
                problems = compare(dict(stored), data)
            failed += bool(problems)
            print(f"{name}: {'ok' if not problems else '; '.join(problems[:5])}", flush=True)
        else:
            np.savez_compressed(path, **data)
            print(f"{name}: {path.stat().st_size / 1024:.0f} KiB", flush=True)
    return 1 if failed else 0


if __name__ == "__main__":
    sys.exit(main())
