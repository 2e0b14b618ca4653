"""``athena bench``: per-step cost and real-time factor of the engine, for comparing changes on one machine.

Not a test: it measures.  For each case and element count it builds the
scenario, warms the JIT up with a few steps, then times ``steps`` model steps
and prints the wall time per step, the mean iterations per step and the
real-time factor (simulated seconds per wall second) at the case's dt.

Cases:

* ``pickup``: vertical cable pickup against a stuck tool (linear, 1 solve per step);
* ``friction``: drill pipe tripping out of a 45° slant well with wall contact,
  Coulomb friction and stick-slip on (μ_d 0.25, μ_s 0.30), the nonlinear path;
* ``rotating``: the same string rotating at 100 RPM while tripping (axial and
  torsional solves, combined sliding velocity).
* ``trip_out``: ``rotating`` timed over two element lengths of travel, so that the
  string's top element merges (pull-in at the surface, payout.py) in the timed steps;
* ``trip_in``: the same string tripping *in* at 60 ft/min while rotating, 1,000 ft off bottom
  (pipe paid in, the top element splits every element length), timed over two element lengths.

Steps are taken by ``Engine.advance`` (compiled runs of steps, the way forecasts, calibration
and sweeps step: the per-step cost of the engine itself, ``µs/step``), and, alternated with
it in each repeat, by one ``Engine.step`` call per step (``µs/call``: what the live node pays,
one step per 1 ms tick, the numba dispatch and the payout bookkeeping in Python included).

The per-step cost should grow linearly with the element count (O(n) per
iteration); the table's last column shows the cost per element.  Each row is
the best of ``--repeats`` timings (the machine may be shared), for the
default ``exact`` arithmetic and the ``fast`` one (kernel.py "Arithmetic").

After the table: the same lumped-mass pickup integrated by
``scipy.integrate.solve_ivp`` beside the engine (wall time and the error of the
surface tension plateau against the analytic wave step ΔF = m'·V·C), the RSS
growth over an hour of simulated time, the first-call compile time (fresh
process, empty numba cache), the first step with the cache warm, the cold start
of ``athena simulate`` on a small example, and the peak memory.  ``--json``
prints all of it as one object.
"""

from __future__ import annotations

import argparse
import json
import math
import os
import resource
import subprocess
import sys
import tempfile
import time
from collections.abc import Sequence
from pathlib import Path

import numpy as np

from athena_ros.model import kernel, si
from athena_ros.model.commands import command_arrays
from athena_ros.model.config import (
    FrictionSpec,
    InitialState,
    Scenario,
    SchemeName,
    Section,
    SectionKind,
    SolverSpec,
    SurfaceSpec,
    WellShape,
    WellSpec,
)
from athena_ros.model.engine import Engine, SurfaceCommand

_DEPTH = 10_000 * si.FOOT
#: How far above TD the ``trip_in`` case starts.
_OFF_BOTTOM = 1000 * si.FOOT


def _pickup(elements: int) -> tuple[Scenario, SurfaceCommand]:
    scenario = Scenario(
        name="bench pickup",
        well=WellSpec(shape=WellShape.VERTICAL, depth=_DEPTH, hole_diameter=6 * si.INCH),
        string=(
            Section(
                kind=SectionKind.CABLE,
                length=_DEPTH,
                od=0.464 * si.INCH,
                weight_per_length=0.321 * si.POUND_FORCE / si.FOOT,
                stretch=0.770 / (1000 * si.POUND_FORCE * 1000),
            ),
        ),
        solver=SolverSpec(element_length=_DEPTH / elements, dt=1e-3, duration=math.inf),
    )
    return scenario, SurfaceCommand(velocity=-300 * si.FOOT / si.MINUTE)


def _friction(elements: int, *, rpm: float = 0.0, speed: float = -60 * si.FOOT / si.MINUTE,
              hole_depth: float = _DEPTH) -> tuple[Scenario, SurfaceCommand]:
    scenario = Scenario(
        name="bench friction",
        well=WellSpec(
            shape=WellShape.SLANT, depth=hole_depth, hole_diameter=8.5 * si.INCH, kickoff=1000 * si.FOOT,
            inclination=math.radians(45.0), fluid_density=1400.0,
        ),
        string=(Section(kind=SectionKind.PIPE, length=_DEPTH, od=5 * si.INCH, id=4.276 * si.INCH),),
        solver=SolverSpec(element_length=_DEPTH / elements, dt=1e-3, duration=math.inf, scheme=SchemeName.SIMPLE),
        friction=FrictionSpec(dynamic=0.25, static=0.30),
        initial=InitialState.STEADY,
        surface=SurfaceSpec(
            velocity=((0.0, speed),),
            rotary_speed=((0.0, rpm * 2 * math.pi / si.MINUTE),) if rpm else None,
        ),
    )
    command = SurfaceCommand(
        velocity=speed, rotary_speed=rpm * 2 * math.pi / si.MINUTE if rpm else None
    )
    return scenario, command


CASES = {
    "pickup": _pickup,
    "friction": _friction,
    "rotating": lambda n: _friction(n, rpm=100.0),
    # ``rotating`` timed over two element lengths of tripping: the merges at the surface count (payout.py)
    "trip_out": lambda n: _friction(n, rpm=100.0),
    # tripping in while rotating: pipe paid in at the surface, elements split at the top; the bit 1,000 ft
    # off bottom (in a hole as long as the string it would set down on TD at once and push pipe into it)
    "trip_in": lambda n: _friction(n, rpm=100.0, speed=60 * si.FOOT / si.MINUTE, hole_depth=_DEPTH + _OFF_BOTTOM),
}


#: The cable of ``pickup``: mass per length (kg/m) and axial stiffness EA (N), for the analytic wave step.
_CABLE_MASS = 0.321 * si.POUND_FORCE / si.FOOT / si.STANDARD_GRAVITY
_CABLE_EA = 1.0 / (0.770 / (1000 * si.POUND_FORCE * 1000))
_PICKUP_SPEED = 300 * si.FOOT / si.MINUTE


def measure(case: str, elements: int, steps: int, *, repeats: int = 3, fast: bool = False) -> dict[str, float]:
    """Best of ``repeats`` timings of ``steps`` engine steps (after a warm-up), one core.

    Two ways of stepping, alternated within each repeat: ``Engine.advance`` (compiled runs of
    steps: what forecasts, calibration and ensembles pay per step; ``per_step_us``) and one
    ``Engine.step`` call per step (what the live node pays at 1 kHz, one step a tick; ``call_us``).
    """
    scenario, command = CASES[case](elements)
    engine = Engine(scenario, fast_arithmetic=fast)
    single = Engine(scenario, fast_arithmetic=fast)
    dt = scenario.solver.dt
    position, velocity, rotary = command_arrays([command] * steps)
    record = np.empty((steps, kernel.REC_COLUMNS))
    for e in (engine, single):  # JIT warm-up and start transient
        for _ in range(5):
            e.step(dt, command)
    best = best_call = math.inf
    iterations = 0.0
    for _ in range(repeats):
        start = time.perf_counter()
        done = 0
        while done < steps:
            done += engine.advance(dt, position[done:], velocity[done:], rotary[done:], record=record[done:])
        wall = time.perf_counter() - start
        if wall < best:
            best, iterations = wall, float(np.mean(record[:, kernel.REC_ITER]))
        start = time.perf_counter()
        for _ in range(steps):
            single.step(dt, command)
        best_call = min(best_call, time.perf_counter() - start)
    per_step = best / steps
    return {
        "elements": float(engine.mesh.n_elements),
        "per_step_us": 1e6 * per_step,
        "call_us": 1e6 * best_call / steps,
        "iterations": iterations,
        "rtf": dt / per_step,
        "per_element_ns": 1e9 * per_step / engine.mesh.n_elements,
    }


def _plateau_error(time_s: list[float] | object, rise: object, travel: float) -> float:
    """Relative error of the mean surface-tension rise over (0.25, 0.75)·L/C against ΔF = m'·V·C."""
    t = np.asarray(time_s)
    r = np.asarray(rise)
    window = (t > 0.25 * travel) & (t < 0.75 * travel)
    expected = _CABLE_MASS * _PICKUP_SPEED * math.sqrt(_CABLE_EA / _CABLE_MASS)
    return float(abs(np.mean(r[window]) - expected) / expected)


def compare_solve_ivp(elements: int) -> dict[str, float]:
    """The ``pickup`` wave step by the engine and by ``scipy.integrate.solve_ivp`` on the same lumped masses.

    The solve_ivp model is what a user would write otherwise: the lumped-mass
    chain ``m_i·ü_i = k_{i−1}(u_{i−1} − u_i) + k_i(u_{i+1} − u_i)`` about the
    static state, node 0 moved up at V from t = 0, integrated by RK45
    (rtol 1e-6) over 0.8·L/C.  Both report wall seconds per simulated second
    and the error of the surface tension plateau against ΔF = m'·V·C.
    """
    from scipy.integrate import solve_ivp

    scenario, command = _pickup(elements)
    engine = Engine(scenario)
    mesh = engine.mesh
    travel = _DEPTH / math.sqrt(_CABLE_EA / _CABLE_MASS)
    duration = 0.8 * travel
    dt = scenario.solver.dt
    steps = int(round(duration / dt))
    hook0 = engine.hookload
    times, rise = [], []
    start = time.perf_counter()
    for _ in range(steps):
        engine.step(dt, command)
        times.append(engine.time)
        rise.append(engine.hookload)
    engine_wall = time.perf_counter() - start
    engine_error = _plateau_error(times, np.asarray(rise) - hook0, travel)

    k = mesh.axial_stiffness
    m = mesh.node_mass
    n1 = mesh.n_nodes
    velocity = command.velocity or 0.0

    def rhs(t: float, y: object) -> object:
        state = np.asarray(y)
        u = np.empty(n1)
        u[0] = velocity * t
        u[1:] = state[: n1 - 1]
        v = state[n1 - 1:]
        stretch = k * (u[1:] - u[:-1])
        force = np.zeros(n1)
        force[:-1] += stretch
        force[1:] -= stretch
        return np.concatenate([v, force[1:] / m[1:]])

    t_eval = np.linspace(0.0, duration, steps + 1)
    start = time.perf_counter()
    solution = solve_ivp(rhs, (0.0, duration), np.zeros(2 * (n1 - 1)), t_eval=t_eval, rtol=1e-6, atol=1e-9)
    ivp_wall = time.perf_counter() - start
    surface = k[0] * (solution.y[0] - velocity * solution.t)
    ivp_error = _plateau_error(solution.t, surface, travel)
    return {
        "elements": float(mesh.n_elements),
        "engine_wall_per_s": engine_wall / duration,
        "engine_error": engine_error,
        "solve_ivp_wall_per_s": ivp_wall / duration,
        "solve_ivp_error": ivp_error,
        "solve_ivp_evaluations": float(solution.nfev),
    }


def _subprocess_seconds(code: str, env: dict[str, str] | None = None) -> float:
    """Wall time of ``python -c code`` as the code itself reports it (its last output line)."""
    done = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=600, env=env)
    if done.returncode != 0:
        return math.nan
    return float(done.stdout.strip().splitlines()[-1])


_FIRST_STEP = (
    "import time; t = time.perf_counter()\n"
    "from athena_ros.bench import CASES\nfrom athena_ros.model.engine import Engine\n"
    "scenario, command = CASES['rotating'](20); engine = Engine(scenario); engine.step(1e-3, command)\n"
    "print(time.perf_counter() - t)\n"
)


def startup_times() -> dict[str, float]:
    """First-call cost in fresh processes: compile (empty numba cache), load (warm cache), and the
    cold start of ``athena simulate`` on a small example (cache warm), wall seconds."""
    with tempfile.TemporaryDirectory() as cache, tempfile.TemporaryDirectory() as out:
        env = dict(os.environ, NUMBA_CACHE_DIR=cache)
        compile_s = _subprocess_seconds(_FIRST_STEP, env)
        warm_s = _subprocess_seconds(_FIRST_STEP)
        example = Path(__file__).resolve().parents[1] / "test" / "data" / "bags" / "scenarios" / "cable_pickup.yaml"
        start = time.perf_counter()
        done = subprocess.run(
            [sys.executable, "-m", "athena_ros.cli", "simulate", str(example), "--out", out, "--no-plots", "--quiet"],
            capture_output=True, text=True, timeout=600,
        )
        simulate_s = time.perf_counter() - start if done.returncode == 0 else math.nan
    return {"compile_s": compile_s, "first_step_warm_cache_s": warm_s, "simulate_cold_start_s": simulate_s}


def memory_growth(hours: float) -> dict[str, float]:
    """RSS growth (MB) over ``hours`` of simulated time of ``rotating`` at 100 elements, dt 1 ms."""
    scenario, command = CASES["rotating"](100)
    engine = Engine(scenario)
    for _ in range(1000):
        engine.step(1e-3, command)
    before = _rss_mb()
    for _ in range(int(round(hours * 3.6e6))):
        engine.step(1e-3, command)
    return {"hours": hours, "rss_growth_mb": _rss_mb() - before}


def _rss_mb() -> float:
    with open("/proc/self/statm") as statm:
        return int(statm.read().split()[1]) * os.sysconf("SC_PAGE_SIZE") / 2**20


def _peak_rss_mb() -> float:
    return resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024.0


def main(argv: Sequence[str] | None = None) -> int:
    parser = argparse.ArgumentParser(prog="athena bench", description=__doc__.splitlines()[0])
    parser.add_argument("--case", choices=sorted(CASES), action="append", help="case(s) to run (default: all)")
    parser.add_argument("--elements", default="100,1000,10000", help="comma-separated element counts")
    parser.add_argument("--steps", type=int, default=0, help="timed steps per repeat (default: ~1 s of work)")
    parser.add_argument("--repeats", type=int, default=5, help="repeats per row; the best is reported")
    parser.add_argument("--ivp-elements", type=int, default=100, help="mesh of the solve_ivp comparison")
    parser.add_argument("--memory-hours", type=float, default=1.0, help="simulated hours of the RSS check (0: skip)")
    parser.add_argument("--quick", action="store_true", help="skip the fresh-process start-up timings")
    parser.add_argument("--json", action="store_true", help="print one JSON object instead of tables")
    args = parser.parse_args(argv)
    cases = args.case or list(CASES)
    counts = [int(c) for c in args.elements.split(",") if c]
    report: dict[str, object] = {"rows": []}
    rows: list[dict[str, object]] = []
    if not args.json:
        print(f"{'case':<10}{'arith':>6}{'elements':>9}{'steps':>8}{'µs/step':>10}{'iter/step':>10}"
              f"{'RTF@1ms':>10}{'ns/elem':>9}{'µs/call':>9}")
    for case in cases:
        for n in counts:
            steps = args.steps or max(200, 2_000_000 // n)  # ~20–50 ms of work per repeat
            if case.startswith("trip") and not args.steps:  # time two element lengths of payout: the splits count too
                steps = max(steps, math.ceil(2 * _DEPTH / n / (60 * si.FOOT / si.MINUTE) / 1e-3))
            for fast in (False, True):
                row = measure(case, n, steps, repeats=args.repeats, fast=fast)
                rows.append({"case": case, "arithmetic": "fast" if fast else "exact", "steps": steps, **row})
                if not args.json:
                    print(
                        f"{case:<10}{'fast' if fast else 'exact':>6}{int(row['elements']):>9}{steps:>8}"
                        f"{row['per_step_us']:>10.1f}{row['iterations']:>10.2f}{row['rtf']:>10.1f}"
                        f"{row['per_element_ns']:>9.1f}{row['call_us']:>9.1f}",
                        flush=True,
                    )
    report["rows"] = rows
    ivp = compare_solve_ivp(args.ivp_elements)
    report["solve_ivp"] = ivp
    if not args.json:
        print(
            f"\npickup wave step, {int(ivp['elements'])} elements, 0.8·L/C: "
            f"engine {ivp['engine_wall_per_s']:.3g} s wall per simulated s, plateau error {ivp['engine_error']:.2%}; "
            f"solve_ivp RK45 {ivp['solve_ivp_wall_per_s']:.3g} s/s, error {ivp['solve_ivp_error']:.2%} "
            f"({int(ivp['solve_ivp_evaluations'])} evaluations)"
        )
    if args.memory_hours > 0:
        memory = memory_growth(args.memory_hours)
        report["memory"] = memory
        if not args.json:
            print(f"memory: RSS growth {memory['rss_growth_mb']:.2f} MB over {memory['hours']:g} h simulated "
                  "(rotating, 100 elements)")
    if not args.quick:
        startup = startup_times()
        report["startup"] = startup
        if not args.json:
            print(f"first call: compile {startup['compile_s']:.1f} s (empty numba cache), "
                  f"{startup['first_step_warm_cache_s']:.2f} s with the cache warm; "
                  f"athena simulate cold start {startup['simulate_cold_start_s']:.2f} s")
    report["peak_rss_mb"] = _peak_rss_mb()
    if args.json:
        print(json.dumps(report))
    else:
        print(f"peak memory (RSS) {report['peak_rss_mb']:.0f} MB")
    return 0


if __name__ == "__main__":
    sys.exit(main())
