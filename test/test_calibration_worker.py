"""Where the live refit runs does not change it (twin/calibration.py: inline, a thread, a worker process).

The refit of one window is a deterministic computation on a copy of the window's start state and its
recorded inputs, so the estimate of the first full window (20 s into the bundled calibration trip,
config/bags/calibration_trip/, started at μ_d = 0.15) is the same number, bit for bit, whether it runs
inline (athena replay), in a thread or in the worker process (the live node's default), and in the
background ones it lands at the window's end stamp all the same.  ``close`` stops the worker process.
"""

from __future__ import annotations

import multiprocessing
import time
from collections.abc import Callable
from pathlib import Path

import pytest

from athena_ros import bag as bags
from athena_ros.run import NS
from athena_ros.scenario import load_scenario
from athena_ros.twin.calibration import CalibrationSettings, Estimate
from athena_ros.twin.core import InputKind, TwinCore, TwinSettings

ROOT = Path(__file__).resolve().parents[1]
TRIP = ROOT / "config" / "bags" / "calibration_trip.yaml"
BAG = ROOT / "config" / "bags" / "calibration_trip"
#: Seconds the closed worker process may take to be seen ended (twin.workers.WORKER_STOP_S is 5).
STOP_WITHIN_S = 15.0
KINDS = {"/surface/winch/velocity": InputKind.WINCH_VELOCITY, "/surface/top_drive/speed": InputKind.TOP_DRIVE_SPEED,
         "/surface/hookload": InputKind.HOOKLOAD, "/surface/torque": InputKind.TORQUE}


@pytest.fixture(scope="module")
def start(tmp_path_factory: pytest.TempPathFactory) -> Path:
    path = tmp_path_factory.mktemp("worker") / "start.yaml"
    path.write_text(TRIP.read_text(encoding="utf-8").replace("dynamic: 0.27", "dynamic: 0.15"), encoding="utf-8")
    return path


def _calibrating_core(start: Path) -> TwinCore:
    """A twin core on the start scenario refitting a 20 s window every 10 s."""
    scenario = load_scenario(start)
    return TwinCore(scenario, TwinSettings(dt=scenario.solver.dt, calibration=CalibrationSettings(window=20.0,
                                                                                                 period=10.0)))


def _feed(core: TwinCore, until_s: float, each: Callable[[int], None] | None = None) -> tuple[int, list[Estimate]]:
    """Start ``core`` at the bag's first stamp t0 and feed it the bag up to t0 + ``until_s``, calling
    ``each(stamp)`` after each message; returns t0 and the estimates taken meanwhile."""
    messages = bags.read_bag(BAG)
    t0 = messages[0].timestamp_ns
    core.start(t0)
    found: list[Estimate] = []
    for m in messages:
        if m.timestamp_ns > t0 + until_s * NS:
            break
        core.advance_to(m.timestamp_ns, skip=False)
        core.receive(KINDS[m.topic], float(m.value.data), m.timestamp_ns)
        found += core.pop_estimates()
        if each is not None:
            each(m.timestamp_ns - t0)
    return t0, found


def _first_estimate(start: Path, where: str) -> tuple[Estimate, TwinCore]:
    """Feed 25 s of the bag; the estimate of the window ending at 20 s, refitted ``where``."""
    core = _calibrating_core(start)
    calibrator = core.calibrator
    assert calibrator is not None and calibrator.background and calibrator.worker == "process"  # the defaults
    if where == "inline":
        calibrator.background = False
    elif where == "thread":
        calibrator.worker = "thread"
    t0, found = _feed(core, 25.0)
    calibrator.wait(timeout=600.0)
    core.advance_to(t0 + 25 * NS + 5 * 10**6, skip=False)
    found += core.pop_estimates()
    assert len(found) == 1, (where, found, calibrator.last_problem)
    assert found[0].stamp_ns == t0 + 20 * NS
    assert calibrator.failures == 0, calibrator.last_problem
    return found[0], core


def test_inline_thread_and_process_refits_agree_bit_for_bit(start: Path) -> None:
    inline, _ = _first_estimate(start, "inline")
    thread, _ = _first_estimate(start, "thread")
    before = {p.pid for p in multiprocessing.active_children()}
    process, core = _first_estimate(start, "process")
    assert 0.15 < inline.values[0] < 0.4 and inline.evaluations > 1 and inline.wall_s > 0
    for other in (thread, process):
        assert other.values == inline.values and other.sigmas == inline.sigmas
        assert other.readings == inline.readings and other.evaluations == inline.evaluations
    calibrator = core.calibrator
    assert calibrator is not None
    workers = [p for p in multiprocessing.active_children() if p.pid not in before and p.is_alive()]
    assert workers, "the worker process runs until closed"
    calibrator.close()
    calibrator.close()  # idempotent
    # The executor's own thread reaps the worker too: is_alive() may read True for a moment after the
    # process ended (its waitpid raced ours), so wait for it to read False, within a bound.
    deadline = time.monotonic() + STOP_WITHIN_S
    while any(p.is_alive() for p in workers) and time.monotonic() < deadline:
        time.sleep(0.05)
    assert not any(p.is_alive() for p in workers)
    status = {e.name: e for e in core.diagnostics(core.model_stamp_ns)}["athena_twin: calibration"]
    assert status.values["running"] == "false" and status.values["last_evaluations"] == str(process.evaluations)


def test_a_worker_that_dies_fails_its_refit_and_the_next_one_runs(start: Path) -> None:
    """The worker process killed during the first refit (SIGKILL, as the out-of-memory killer would):
    that refit is a failed one (named in the diagnostics), and the next window's refit runs in a new
    worker and lands; calibration does not stay "running" for ever."""
    import os
    import signal

    core = _calibrating_core(start)
    calibrator = core.calibrator
    assert calibrator is not None
    killed = False

    def kill_during_the_first_refit(since_ns: int) -> None:
        nonlocal killed
        if not killed and since_ns > 21 * NS:  # the first refit (window ending at 20 s) is out
            assert calibrator.busy
            pool = calibrator._pool
            assert pool is not None
            for process in list(pool._processes.values()):  # type: ignore[attr-defined]
                assert process.pid is not None
                os.kill(process.pid, signal.SIGKILL)
            killed = True
            calibrator.wait(timeout=60.0)
            core.advance_to(core.model_stamp_ns + 10**6, skip=False)  # the death is taken as the refit's failure
            assert calibrator.failures == 1 and "worker process died" in calibrator.last_problem
            assert not calibrator.busy
        if since_ns > 31 * NS and calibrator.busy:
            calibrator.wait(timeout=600.0)  # the second refit (window ending at 30 s), in a new worker

    t0, found = _feed(core, 35.0, kill_during_the_first_refit)
    core.advance_to(t0 + 35 * NS + 5 * 10**6, skip=False)
    found += core.pop_estimates()
    assert killed
    assert [e.stamp_ns for e in found] == [t0 + 30 * NS], (found, calibrator.last_problem)
    assert calibrator.failures == 1
    assert 0.25 < found[0].values[0] < 0.3
    calibrator.close()
    status = {e.name: e for e in core.diagnostics(core.model_stamp_ns)}["athena_twin: calibration"]
    assert status.values["running"] == "false" and status.values["failed_refits"] == "1"
