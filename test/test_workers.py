"""The live forecast's and calibration's worker processes end with the node (twin/workers.py).

A node killed with SIGKILL runs none of its shutdown code; its worker, started with
``workers.worker_setup``, sees its parent gone and exits within ``PARENT_POLL_S``.  Each case runs a real
parent process with a real spawned :class:`~concurrent.futures.ProcessPoolExecutor` (as the node's), busy
with a long job when the parent is killed.  The same parent without the initializer leaves its worker
running: what the watch is for, and proof that the test can tell the two apart.
"""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

from athena_ros.twin import workers

#: The parent: a pool like the node's, its worker's pid printed, a job left running, then it waits to be killed.
PARENT = """
import multiprocessing, os, sys, time
from concurrent.futures import ProcessPoolExecutor
from athena_ros.twin.workers import PARENT_POLL_S, worker_setup

if __name__ == "__main__":  # spawn imports this file again in the worker
    watch = sys.argv[1] == "watch"
    pool = ProcessPoolExecutor(max_workers=1, mp_context=multiprocessing.get_context("spawn"),
                               initializer=worker_setup if watch else None)
    pid = pool.submit(os.getpid).result(timeout=120)
    pool.submit(time.sleep, 3 * PARENT_POLL_S).result(timeout=120)
    assert pool.submit(os.getpid).result(timeout=120) == pid  # alive and the same while its parent lives
    pool.submit(time.sleep, 600)
    print(pid, flush=True)
    time.sleep(600)
"""
#: Seconds a watched worker may take to be gone after its parent's death (the poll plus a loaded machine).
GONE_WITHIN_S = 10 * workers.PARENT_POLL_S + 5.0


def _running(pid: int) -> bool:
    """Whether ``pid`` is a live process (a zombie, dead and not yet reaped by its new parent, is not)."""
    try:
        status = Path(f"/proc/{pid}/status").read_text(encoding="utf-8")
    except FileNotFoundError:
        return False
    state = next(line for line in status.splitlines() if line.startswith("State:"))
    return "zombie" not in state and "dead" not in state


def _worker_of_a_killed_parent(tmp_path: Path, mode: str) -> int:
    script = tmp_path / "parent.py"
    script.write_text(PARENT, encoding="utf-8")
    log = tmp_path / "parent.err"
    with log.open("w", encoding="utf-8") as err:  # the killed parent's resource tracker writes here too
        parent = subprocess.Popen([sys.executable, str(script), mode], stdout=subprocess.PIPE, stderr=err, text=True)
    try:
        assert parent.stdout is not None
        line = parent.stdout.readline()
        assert line.strip(), f"the parent ended early (exit {parent.wait(30)}): {log.read_text(encoding='utf-8')}"
        worker = int(line)
        assert _running(worker)
    finally:
        parent.send_signal(signal.SIGKILL)
        parent.wait(30)
    return worker


@pytest.mark.skipif(not Path("/proc/self/status").exists(), reason="reads process states from /proc (Linux)")
def test_a_worker_exits_when_its_parent_is_killed(tmp_path: Path) -> None:
    worker = _worker_of_a_killed_parent(tmp_path, "watch")
    deadline = time.monotonic() + GONE_WITHIN_S
    while _running(worker) and time.monotonic() < deadline:
        time.sleep(0.1)
    assert not _running(worker), f"the worker {worker} outlived its killed parent by {GONE_WITHIN_S:g} s"


@pytest.mark.skipif(not Path("/proc/self/status").exists(), reason="reads process states from /proc (Linux)")
def test_without_the_watch_the_worker_of_a_killed_parent_lives_on(tmp_path: Path) -> None:
    worker = _worker_of_a_killed_parent(tmp_path, "plain")
    try:
        time.sleep(4 * workers.PARENT_POLL_S)
        assert _running(worker)
    finally:
        if _running(worker):
            os.kill(worker, signal.SIGKILL)
