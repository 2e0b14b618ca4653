"""athena sweep (issue 12): ensembles as Dask tasks, checked against serial runs.

* A grid over ``friction.dynamic`` of a slant-well pickup (config/sweeps/slant_pickup.yaml, cut
  to 1.5 s) on a 2-worker ``LocalCluster`` equals ``simulate`` of each member's file run alone,
  bit for bit (every channel, the times, the events), and the pickup hook load grows with μ.
* envelopes.csv's P10/P50/P90 equal ``numpy.percentile`` over the members.
* A member the loader refuses (μ above 1.5) and one that diverges (a pipe pushed into an
  L-well with ``initial: steady`` and μ = 0.9: the loader's and the ConvergenceError's own
  messages) are reported in members.csv; the others run.
* Bad ``--vary`` text, keys and units: one line, exit 2, no traceback, before any cluster starts.
* A real ``dask scheduler`` and two ``dask worker`` processes on loopback (free ports), the sweep
  sent to the address, results bit-identical again; the processes stopped by PID.
* Ctrl-C of ``athena sweep``: exit 130, one line, no output folder.
"""

from __future__ import annotations

import csv
import os
import signal
import subprocess
import sys
import time
from collections.abc import Iterator
from pathlib import Path

import numpy as np
import pytest

from athena_ros import cluster, sweep
from athena_ros.errors import InputError, ScenarioError
from athena_ros.output import summary
from athena_ros.scenario import load_scenario
from athena_ros.simulate import SimulationResult, simulate
from athena_ros.units import OUTPUT_UNITS, Quantity, UnitSystem

REPO = Path(__file__).resolve().parents[1]
BUNDLED = REPO / "config" / "sweeps" / "slant_pickup.yaml"
FRICTIONS = (0.15, 0.25, 0.35)
#: Every wait on a process or a cluster is bounded by this (s); none is a fixed sleep.
TIMEOUT_S = 120.0


@pytest.fixture(scope="module")
def pickup(tmp_path_factory: pytest.TempPathFactory) -> Path:
    """The bundled sweep case cut to 1.5 s (coarse already: 100 ft elements, 2 ms steps)."""
    text = BUNDLED.read_text(encoding="utf-8")
    assert 'duration: "4 s"' in text and "dynamic: 0.25" in text
    path = tmp_path_factory.mktemp("case") / "pickup.yaml"
    path.write_text(text.replace('duration: "4 s"', 'duration: "1.5 s"'), encoding="utf-8")
    return path


@pytest.fixture(scope="module")
def client() -> Iterator[object]:
    with cluster.dask_client(workers=2) as dask:
        yield dask


def _alone(path: Path, friction: float, tmp: Path) -> SimulationResult:
    """``athena simulate``'s run of one member: its own file, with friction.dynamic written by hand."""
    text = path.read_text(encoding="utf-8").replace("dynamic: 0.25", f"dynamic: {friction!r}")
    member = tmp / f"{path.stem}_mu_{friction!r}.yaml"
    member.write_text(text, encoding="utf-8")
    return simulate(load_scenario(member))


@pytest.fixture(scope="module")
def serial(pickup: Path, tmp_path_factory: pytest.TempPathFactory) -> dict[float, SimulationResult]:
    tmp = tmp_path_factory.mktemp("serial")
    return {mu: _alone(pickup, mu, tmp) for mu in FRICTIONS}


@pytest.fixture(scope="module")
def grid(pickup: Path, client: object) -> sweep.Sweep:
    prepared = sweep.prepare(pickup, [sweep.parse_vary("friction.dynamic=0.15:0.35:3")])
    return sweep.run(prepared, client)  # type: ignore[arg-type]


def _same_bits(a: SimulationResult, b: SimulationResult) -> None:
    assert a.time.tobytes() == b.time.tobytes()
    assert a.channels.keys() == b.channels.keys()
    for name in a.channels:
        x, y = np.asarray(a[name]), np.asarray(b[name])
        assert x.dtype == y.dtype and x.shape == y.shape, name
        assert x.tobytes() == y.tobytes(), f"{name} differs"
    assert [(e.time, e.kind, e.detail) for e in a.events] == [(e.time, e.kind, e.detail) for e in b.events]
    assert (a.steps, a.nonconverged_steps, a.max_iterations) == (b.steps, b.nonconverged_steps, b.max_iterations)


def test_grid_over_friction_equals_serial_runs_bit_for_bit(grid: sweep.Sweep,
                                                           serial: dict[float, SimulationResult]) -> None:
    assert [m.values for m in grid.members] == [(mu,) for mu in FRICTIONS]
    assert [m.status for m in grid.members] == ["ok"] * 3, [m.error for m in grid.members]
    assert grid.workers == 2
    for member, mu in zip(grid.members, FRICTIONS, strict=True):
        assert member.result is not None
        assert member.result.scenario.friction is not None and member.result.scenario.friction.dynamic == mu
        _same_bits(member.result, serial[mu])
        assert member.worker.startswith("tcp://")
    # the physics the sweep is for: the pickup's peak hook load grows with friction (cable on the low side)
    peaks = [float(serial[mu]["hookload"].max()) for mu in FRICTIONS]
    assert peaks[0] < peaks[1] < peaks[2]
    assert peaks[2] - peaks[0] > 0.1 * peaks[0]


@pytest.mark.parametrize("system", [UnitSystem.SI, UnitSystem.OILFIELD])
def test_envelope_percentiles_equal_numpy(grid: sweep.Sweep, serial: dict[float, SimulationResult],
                                          system: UnitSystem) -> None:
    time_s, columns = sweep.envelopes(grid, system)
    assert time_s.tobytes() == serial[0.25].time.tobytes()
    force = OUTPUT_UNITS[system][Quantity.FORCE]
    for channel, quantity in (("surface.tension", Quantity.FORCE), ("toolstring.tension", Quantity.FORCE),
                              ("hookload", Quantity.FORCE), ("cable.velocity", Quantity.VELOCITY)):
        unit = OUTPUT_UNITS[system][quantity]
        stack = np.vstack([serial[mu][channel] for mu in FRICTIONS]) * unit.factor
        want = np.percentile(stack, [10, 50, 90], axis=0)
        for row, level in zip(want, ("P10", "P50", "P90"), strict=True):
            assert np.array_equal(columns[f"{channel}_{unit.suffix}.{level}"], row), (channel, level)
    # of three members P50 is the middle one, and P10 ≤ P50 ≤ P90 at every time
    tension = f"toolstring.tension_{force.suffix}"
    assert np.array_equal(columns[f"{tension}.P50"], np.median(
        np.vstack([serial[mu]["toolstring.tension"] for mu in FRICTIONS]) * force.factor, axis=0))
    assert np.all(columns[f"{tension}.P10"] <= columns[f"{tension}.P50"])
    assert np.all(columns[f"{tension}.P50"] <= columns[f"{tension}.P90"])


def test_the_command_writes_members_envelopes_and_plots(pickup: Path, tmp_path: Path,
                                                        serial: dict[float, SimulationResult],
                                                        capsys: pytest.CaptureFixture[str]) -> None:
    out = tmp_path / "sweep"
    code = sweep.main([str(pickup), "--vary", "friction.dynamic=0.15:0.35:3",
                       "--vary", "surface.motion.velocity[1][1]=-150 ft/min:-250 ft/min:2",
                       "--workers", "2", "--out", str(out), "--units", "oilfield", "--quiet"])
    captured = capsys.readouterr()
    assert code == 0, captured.err
    assert "6 members (6 ran, 0 failed) on 2 workers" in captured.out
    assert {p.name for p in out.iterdir()} >= {"members.csv", "envelopes.csv", "sensitivity.csv",
                                                "envelopes.png", "tornado.png", ".athena-output.json"}
    with (out / "members.csv").open(newline="") as handle:
        rows = list(csv.DictReader(handle))
    assert [r["index"] for r in rows] == [str(i) for i in range(6)]
    # the varied values under their keys, the velocity in oilfield ft/s; the first key slowest
    assert [float(r["friction.dynamic"]) for r in rows] == [0.15, 0.15, 0.25, 0.25, 0.35, 0.35]
    velocity = [float(r["surface.motion.velocity[1][1]_ftps"]) for r in rows]
    assert velocity[:2] == pytest.approx([-2.5, -250.0 / 60.0], rel=1e-8)  # %.9g in the CSV
    assert {r["status"] for r in rows} == {"ok"}
    # members at -200 ft/min are not in this grid; the -250 ft/min member at μ 0.25 is serial's file
    # with one more edit, so compare the summary's extremes of a member that equals a serial run:
    # μ 0.15 at -150 ft/min vs the same file written by hand
    text = pickup.read_text(encoding="utf-8")
    edited = text.replace("dynamic: 0.25", "dynamic: 0.15").replace(
        '["0.5 s", "-200 ft/min"]', '["0.5 s", "-150.0 ft/min"]')
    assert edited != text
    alone = tmp_path / "alone.yaml"
    alone.write_text(edited, encoding="utf-8")
    info = summary(simulate(load_scenario(alone)), UnitSystem.OILFIELD)["extremes"]
    for name in ("hookload", "max_tension", "toolstring.tension"):
        assert rows[0][f"{name}.max_lbf"] == f"{info[name]['max']:.9g}"
        assert rows[0][f"{name}.max_time_s"] == f"{info[name]['max_time_s']:.9g}"
        assert rows[0][f"{name}.min_lbf"] == f"{info[name]['min']:.9g}"
    with (out / "envelopes.csv").open(newline="") as handle:
        table = list(csv.reader(handle))
    header = table[0]
    assert header[0] == "time_s" and "hookload_lbf.P90" in header and "toolstring.tension_lbf.P10" in header
    assert len(table) - 1 == serial[0.25].time.size
    with (out / "sensitivity.csv").open(newline="") as handle:
        fits = {(r["output"], r["key"]): float(r["swing"]) for r in csv.DictReader(handle)}
    # more friction, more hook load at the peak of the pickup
    assert fits[("hook load, max (lbf)", "friction.dynamic")] > 0.0


def _l_well_push(tmp: Path) -> Path:
    """A pipe pushed into an L-well from a steady start: μ 0.1 runs, μ 0.9 has no initial equilibrium."""
    path = tmp / "push.yaml"
    path.write_text(
        "name: push into an L-well\n"
        'well: {shape: l_shape, depth: "6000 ft", kickoff: "500 ft", build_end: "1500 ft", hole_diameter: "6 in"}\n'
        "string:\n"
        '  - pipe: {length: "5900 ft", od: "2.375 in", id: "1.995 in"}\n'
        "surface:\n"
        "  motion:\n"
        '    velocity: [["0 s", "100 ft/min"], ["1 s", "100 ft/min"]]\n'
        "friction: {dynamic: 0.1}\n"
        "initial: steady\n"
        'solver: {element_length: "100 ft", dt: "2 ms", scheme: simple, duration: "0.2 s"}\n',
        encoding="utf-8",
    )
    return path


def test_failing_members_are_reported_and_the_sweep_goes_on(tmp_path: Path, client: object) -> None:
    path = _l_well_push(tmp_path)
    done = sweep.run(sweep.prepare(path, [sweep.parse_vary("friction.dynamic=0.1:1.7:3")]), client)  # type: ignore[arg-type]
    assert [m.values[0] for m in done.members] == pytest.approx([0.1, 0.9, 1.7], rel=1e-15)
    assert [m.status for m in done.members] == ["ok", "diverged", "bad_input"]
    # the messages are those of running each member's own file alone
    for member in done.members[1:]:
        friction = member.values[0]
        alone = tmp_path / f"alone_{friction}.yaml"
        alone.write_text(path.read_text(encoding="utf-8").replace("dynamic: 0.1", f"dynamic: {friction!r}"))
        if member.status == "bad_input":
            with pytest.raises(ScenarioError) as refused:
                load_scenario(alone)
            assert member.error == str(refused.value).replace(str(alone), str(path))
            assert "friction.dynamic" in member.error and ":8:" in member.error  # file, line and key
        else:
            with pytest.raises(Exception) as diverged:
                simulate(load_scenario(alone))
            assert member.error == " ".join(str(diverged.value).split())
            assert "did not converge" in member.error
    assert done.members[0].result is not None and done.members[0].result["hookload"].size > 0
    header, rows = sweep.member_columns(done, UnitSystem.SI)
    status, error = header.index("status"), header.index("error")
    assert [r[status] for r in rows] == ["ok", "diverged", "bad_input"]
    assert rows[0][error] == "" and rows[1][error] and rows[2][error]
    assert rows[2][header.index("hookload.max_N")] == ""  # no value: empty cell


@pytest.mark.parametrize(
    ("vary", "message"),
    [
        ("friction.dynamc=0.1:0.2:3", 'friction has no key "dynamc" (did you mean "dynamic"?)'),
        ("friction.dynamic=0.1:0.2", "give the number of values (KEY=LO:HI:N) or --samples N"),
        ("friction.dynamic", "expected KEY=LO:HI:N"),
        ("friction..dynamic=0.1:0.2:3", "is not a key path"),
        ("friction.dynamic=0.1:0.2:x", "N must be a whole number"),
        ("friction.dynamic=0.1:0.2:0", "N must be between 1"),
        ("friction.dynamic=0.1 ft/min:0.2:3", "give both LO and HI with a unit, or both as bare numbers"),
        ("friction.dynamic=a:0.2:3", '"a" is not a number'),
        ("surface.motion.velocity[1][1]=-150 ft/mn:-250 ft/min:3", "unknown unit 'ft/mn'"),
        ("surface.motion.velocity[1][1]=-150 ft/min:-250 ft:3", "LO is a velocity, HI a length"),
        ("surface.motion.velocity[1][1]=-150 ft:-250 ft:3", "is a length, expected a velocity"),
        ("surface.motion.velocity[9][1]=-150 ft/min:-250 ft/min:3", "surface.motion.velocity has 3 items, no [9]"),
        ("string[0].cable.length[0]=1:2:2", "is the value"),
        ("well.shape=1:2:2", "well.shape is the value 'slant', not a number or quantity"),
        ("friction=1:2:2", "friction is a mapping, not a number"),
        ("friction.dynamic=2:3:2", "every member is refused"),
    ],
)
def test_bad_vary_is_one_line_and_exit_2(pickup: Path, tmp_path: Path, capsys: pytest.CaptureFixture[str],
                                         vary: str, message: str) -> None:
    out = tmp_path / "never"
    code = sweep.main([str(pickup), "--vary", vary, "--workers", "1", "--out", str(out), "--quiet"])
    err = capsys.readouterr().err
    assert code == 2
    assert err.count("\n") == 1 and err.startswith("athena sweep: error: "), err
    assert message in err, err
    assert "Traceback" not in err
    assert not out.exists()


def test_bad_options_are_one_line_and_exit_2(pickup: Path, tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    base = [str(pickup), "--out", str(tmp_path / "x"), "--vary", "friction.dynamic=0.1:0.2:2"]
    for extra, message in (
        (["--workers", "2", "--scheduler", "tcp://127.0.0.1:1"], "not allowed with argument"),
        (["--workers", "0"], "--workers: must be between 1 and 1024"),
        (["--method", "lhs"], "--method lhs: give the number of members with --samples N"),
        (["--method", "lhs", "--samples", "4"], "a per-key N is for --method grid"),
        (["--vary", "friction.dynamic=0.2:0.3:2"], "the same value as --vary friction.dynamic"),
    ):
        code = sweep.main([*base, *extra, "--quiet"])
        err = capsys.readouterr().err
        assert code == 2 and err.count("\n") == 1 and message in err, (extra, err)


def test_designs_grid_order_and_latin_hypercube_strata() -> None:
    a = sweep.parse_vary("friction.dynamic=0.1:0.3:3")
    b = sweep.parse_vary("surface.motion.velocity[1][1]=-100 ft/min:-300 ft/min:2")
    assert (b.low, b.high, b.unit) == (-100.0, -300.0, "ft/min")
    values = sweep.design([a, b])
    assert values.tolist() == [[0.1, -100.0], [0.1, -300.0], [0.2, -100.0], [0.2, -300.0],
                               [0.3, -100.0], [0.3, -300.0]]
    # HI in another unit is converted into LO's
    c = sweep.parse_vary("surface.motion.velocity[1][1]=-60 ft/min:-1 ft/s:2")
    assert c.high == pytest.approx(-60.0, rel=1e-12)
    lhs_a = sweep.parse_vary("friction.dynamic=0.1:0.3")
    lhs_b = sweep.parse_vary("damping.viscous=0:10")
    for n in (1, 7, 50):
        draw = sweep.design([lhs_a, lhs_b], method="lhs", samples=n, seed=3)
        assert draw.shape == (n, 2)
        for column, r in enumerate((lhs_a, lhs_b)):
            strata = np.floor((draw[:, column] - r.low) / (r.high - r.low) * n).astype(int)
            assert sorted(strata.tolist()) == list(range(n))  # one member in each of the n strata
        assert np.array_equal(draw, sweep.design([lhs_a, lhs_b], method="lhs", samples=n, seed=3))
    assert not np.array_equal(sweep.design([lhs_a], method="lhs", samples=7, seed=1),
                              sweep.design([lhs_a], method="lhs", samples=7, seed=2))


def test_varied_columns_are_in_the_units_system() -> None:
    """members.csv heads a quantity by its key and the --units suffix; the factor is the units module's."""
    weight = sweep.parse_vary("string[0].cable.weight=0.3 lb/ft:0.34 lb/ft:2")
    assert weight.dimension is not None and weight.dimension.value == "weight_per_length"  # lb → lbf: the habit
    name, factor = weight.column(UnitSystem.OILFIELD)
    assert name == "string[0].cable.weight_lbfpft"
    assert weight.si(0.3) * factor == pytest.approx(0.3, rel=1e-12)
    name, factor = weight.column(UnitSystem.SI)
    assert name == "string[0].cable.weight_Npm" and factor == 1.0
    speed = sweep.parse_vary("surface.motion.velocity[1][1]=-150 ft/min:-250 ft/min:2")
    assert speed.column(UnitSystem.SI) == ("surface.motion.velocity[1][1]_mps", 1.0)
    assert speed.si(-150.0) == pytest.approx(-0.762, rel=1e-12)  # 150 ft/min = 0.762 m/s exactly
    assert sweep.parse_vary("well.inclination=30 deg:60 deg:2").column(UnitSystem.SI)[0] == "well.inclination_deg"
    assert sweep.parse_vary("friction.dynamic=0.1:0.2:2").column(UnitSystem.OILFIELD) == ("friction.dynamic", 1.0)


def test_member_text_keeps_the_lines_and_whole_numbers(tmp_path: Path) -> None:
    path = tmp_path / "case.yaml"
    path.write_text(BUNDLED.read_text(encoding="utf-8").replace("inclination: 45", "inclination: 45  # deg"))
    template = sweep.Template(path, [sweep.parse_vary("well.inclination=30:60:3"),
                                     sweep.parse_vary("string[1].tool.weight=700 lb:900 lb:2")])
    text = template.member_text([30.0, 800.0])
    assert "inclination: 30  # deg" in text  # a whole number stays whole
    assert 'weight: "800.0 lb"' in text
    assert len(text.splitlines()) == len(path.read_text().splitlines())
    scenario = template.member([45.0, 770.0])
    assert scenario == load_scenario(path)


def test_client_mapper_keeps_the_order(client: object) -> None:
    mapper = cluster.client_mapper(client)  # type: ignore[arg-type]
    assert mapper(abs, [-3, 1, -2, 5]) == [3, 1, 2, 5]
    with pytest.raises(ZeroDivisionError):
        mapper(lambda x: 1 // x, [1, 0, 2])


def test_an_unreachable_scheduler_is_one_line(tmp_path: Path) -> None:
    with pytest.raises(InputError, match=r"--scheduler tcp://127\.0\.0\.1:9: cannot connect"):
        with cluster.dask_mapper("tcp://127.0.0.1:9", timeout_s=2.0):
            pass


# --- a real scheduler and workers ------------------------------------------------------------------


def _dask(*args: str) -> list[str]:
    return [str(Path(sys.executable).parent / "dask"), *args]


def _wait_for_file(path: Path, process: subprocess.Popen[bytes], deadline: float) -> None:
    while not path.exists():
        if process.poll() is not None:
            raise AssertionError(f"{process.args} exited with {process.returncode}")
        if time.monotonic() > deadline:
            raise AssertionError(f"{path} did not appear")
        time.sleep(0.05)  # polling a condition, bounded by the deadline


def _stop(processes: list[subprocess.Popen[bytes]]) -> None:
    for process in processes:
        if process.poll() is None:
            os.kill(process.pid, signal.SIGTERM)
    for process in processes:
        try:
            process.wait(timeout=30)
        except subprocess.TimeoutExpired:
            os.kill(process.pid, signal.SIGKILL)
            process.wait(timeout=30)


def test_sweep_on_a_separate_scheduler_and_two_workers(pickup: Path, tmp_path: Path,
                                                       serial: dict[float, SimulationResult],
                                                       capsys: pytest.CaptureFixture[str]) -> None:
    from distributed import Client

    scheduler_file = tmp_path / "scheduler.json"
    env = {**os.environ, "PYTHONPATH": str(REPO)}
    processes: list[subprocess.Popen[bytes]] = []
    try:
        processes.append(subprocess.Popen(
            _dask("scheduler", "--host", "127.0.0.1", "--port", "0", "--no-dashboard",
                  "--scheduler-file", str(scheduler_file)),
            env=env, cwd=tmp_path, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL))
        _wait_for_file(scheduler_file, processes[0], time.monotonic() + TIMEOUT_S)
        import json

        address = ""
        deadline = time.monotonic() + TIMEOUT_S
        while not address:  # the file is written whole, but read it only once it parses
            try:
                address = json.loads(scheduler_file.read_text())["address"]
            except (ValueError, KeyError):
                assert time.monotonic() < deadline, "the scheduler file never held an address"
                time.sleep(0.05)
        assert address.startswith("tcp://127.0.0.1:")
        for name in ("w1", "w2"):
            processes.append(subprocess.Popen(
                _dask("worker", address, "--name", name, "--nworkers", "1", "--nthreads", "1",
                      "--no-dashboard", "--host", "127.0.0.1"),
                env=env, cwd=tmp_path, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL))
        with Client(address, timeout=TIMEOUT_S, set_as_default=False) as remote:
            remote.wait_for_workers(2, timeout=TIMEOUT_S)
            workers = set(remote.scheduler_info()["workers"])
            assert len(workers) == 2
            done = sweep.run(sweep.prepare(pickup, [sweep.parse_vary("friction.dynamic=0.15:0.35:3")]), remote)
        assert done.workers == 2 and done.address == address
        for member, mu in zip(done.members, FRICTIONS, strict=True):
            assert member.status == "ok" and member.result is not None, member.error
            assert member.worker in workers
            _same_bits(member.result, serial[mu])
        out = tmp_path / "remote"
        code = sweep.main([str(pickup), "--vary", "friction.dynamic=0.15:0.35:3", "--scheduler", address,
                           "--out", str(out), "--quiet", "--no-plots"])
        captured = capsys.readouterr()
        assert code == 0, captured.err
        assert f"3 members submitted to 2 workers at {address}" in captured.out
        with (out / "members.csv").open(newline="") as handle:
            rows = list(csv.DictReader(handle))
        assert [r["status"] for r in rows] == ["ok"] * 3 and {r["worker"] for r in rows} <= workers
        assert not list(out.glob("*.png"))
    finally:
        _stop(processes[::-1])  # workers first, then the scheduler
    assert all(p.returncode is not None for p in processes)


def test_ctrl_c_cancels_and_leaves_no_output(pickup: Path, tmp_path: Path) -> None:
    out = tmp_path / "interrupted"
    env = {**os.environ, "PYTHONPATH": str(REPO), "MPLBACKEND": "Agg"}
    process = subprocess.Popen(
        [sys.executable, "-m", "athena_ros.cli", "sweep", str(BUNDLED), "--vary", "friction.dynamic=0.1:0.4:40",
         "--workers", "1", "--out", str(out), "--quiet"],
        env=env, cwd=tmp_path, stdout=subprocess.PIPE, stderr=subprocess.PIPE)
    try:
        assert process.stdout is not None
        line = process.stdout.readline().decode()  # blocks until the members are submitted
        assert "40 members submitted" in line, line
        process.send_signal(signal.SIGINT)
        _, err = process.communicate(timeout=TIMEOUT_S)
    finally:
        if process.poll() is None:
            process.kill()
            process.wait()
    text = err.decode()
    assert process.returncode == 130, text
    assert text.strip().splitlines() == [
        f"athena sweep: interrupted: pending members cancelled, cluster closed, nothing written to {out}"], text
    assert not out.exists()
    assert not list(tmp_path.glob(".interrupted.*"))


# --- athena calibrate --scheduler ------------------------------------------------------------------


def test_calibrate_jacobian_on_the_cluster_equals_serial(client: object, tmp_path: Path) -> None:
    """``athena calibrate --scheduler ADDRESS``: the Jacobian's columns run as tasks on the cluster's
    workers, and the fit is the serial one bit for bit (each column is a replay, the same arithmetic)."""
    import json
    from dataclasses import replace

    from distributed import get_task_stream

    from athena_ros.calibrate import main as calibrate_main
    from athena_ros.synthetic import MeasurementModel, synthesize_bag

    trip = REPO / "config" / "bags" / "calibration_trip.yaml"
    truth = load_scenario(trip)  # test_calibrate's trip (μ_d 0.27), its first 20 s: the pickup and a rotation
    truth = replace(truth, solver=replace(truth.solver, duration=20.0))
    bag = synthesize_bag(truth, tmp_path / "trip", measurement=MeasurementModel(
        gain_hookload=1.02, offset_hookload=200.0, noise_hookload=50.0, offset_torque=30.0, noise_torque=10.0,
        seed=11))
    text = trip.read_text(encoding="utf-8")
    assert "dynamic: 0.27" in text
    start = tmp_path / "start.yaml"
    start.write_text(text.replace("dynamic: 0.27", "dynamic: 0.2"), encoding="utf-8")
    args = [str(bag), "--scenario", str(start), "--fit", "friction.dynamic,damping.viscous", "--dt", "0.02",
            "--max-evaluations", "2", "--no-plots"]  # coarse replays: the same either way is the point
    assert calibrate_main([*args, "--out", str(tmp_path / "serial")]) == 0
    address = client.scheduler.address  # type: ignore[attr-defined]
    with get_task_stream(client) as stream:  # type: ignore[arg-type]
        assert calibrate_main([*args, "--scheduler", address, "--out", str(tmp_path / "dask")]) == 0
    ran = [task for task in stream.data if task.get("status") == "OK"]
    assert len(ran) >= 2 and len(ran) % 2 == 0, ran  # two columns per Jacobian
    assert {task["worker"] for task in ran} <= set(client.scheduler_info()["workers"])  # type: ignore[attr-defined]
    serial = json.loads((tmp_path / "serial" / "calibration.json").read_text(encoding="utf-8"))
    dask = json.loads((tmp_path / "dask" / "calibration.json").read_text(encoding="utf-8"))
    assert dask["fitted"] == serial["fitted"]
    assert dask["evaluations"] == serial["evaluations"]
    assert (tmp_path / "dask" / "calibrated.yaml").read_text() == (tmp_path / "serial" / "calibrated.yaml").read_text()


def test_calibrate_unreachable_scheduler_is_one_line(tmp_path: Path, capsys: pytest.CaptureFixture[str],
                                                     monkeypatch: pytest.MonkeyPatch) -> None:
    from athena_ros import calibrate

    monkeypatch.setattr(cluster, "CONNECT_TIMEOUT_S", 2.0)
    code = calibrate.main([str(tmp_path / "bag"), "--scenario", str(BUNDLED), "--fit", "friction.dynamic",
                           "--scheduler", "tcp://127.0.0.1:9", "--out", str(tmp_path / "out")])
    err = capsys.readouterr().err
    assert code == 2 and err.count("\n") == 1 and "--scheduler tcp://127.0.0.1:9: cannot connect" in err, err
