"""The worker processes of the live forecast and the live calibration: how they start and how they stop.

Both run their compiled work in a :class:`concurrent.futures.ProcessPoolExecutor` of one process
(twin/forecast.py, twin/calibration.py), started with :func:`worker_setup` as its initializer:

* a lower CPU priority (:data:`WORKER_NICE`): the node's tick comes first on a busy machine;
* Ctrl-C (sent to the whole process group) is left to the node, which stops the worker itself;
* the worker exits when the node is gone (:func:`exit_with_parent`).  A node that is killed
  (SIGKILL, the OOM killer, a crash) runs none of its shutdown code, and a worker in the middle of
  a refit would otherwise go on alone, holding a CPU and its memory, and wait for jobs for ever
  (seen with ``kill -9`` of a node with a forecast running).  The worker watches its parent: once
  its parent process id changes (it was re-parented), it exits, within :data:`PARENT_POLL_S`.  A poll, not Linux's
  ``PR_SET_PDEATHSIG``: that signal follows the *thread* that started the worker (the pool starts
  it from whichever thread submits first), and the poll works on every POSIX system.

Closing must not wait for the job at hand (a refit takes about a minute at 1,000 elements; a
worker's warm-up compile tens of seconds on a loaded machine, which kept the node from exiting
after SIGINT), and ProcessPoolExecutor has no terminate before Python 3.14: :func:`stop_pool`
shuts the pool down without waiting and stops its processes by hand.
"""

from __future__ import annotations

import contextlib
import os
import signal
import threading
import time
from concurrent.futures import Executor

#: The workers' niceness (os.nice): below the node's threads.
WORKER_NICE = 10
#: How often a worker looks whether its parent (the node) is still there, s.
PARENT_POLL_S = 0.5

#: Seconds a worker process is given to act on SIGTERM before it is killed (a niced process on a loaded
#: machine can take a moment), and again to be reaped after SIGKILL.
WORKER_STOP_S = 5.0


def stop_pool(pool: Executor) -> None:
    """Cancel what waits, abandon what runs, and end the pool's processes (a process pool's: SIGTERM, then
    SIGKILL after :data:`WORKER_STOP_S`; a thread pool's thread is left to finish its job)."""
    processes = list((getattr(pool, "_processes", None) or {}).values())
    pool.shutdown(wait=False, cancel_futures=True)
    for process in processes:
        process.terminate()
    for process in processes:
        process.join(WORKER_STOP_S)
        if process.is_alive():  # SIGTERM not acted on in time
            process.kill()
            process.join(WORKER_STOP_S)


def worker_setup() -> None:
    """A pool's initializer in the worker process (module docstring): niceness, SIGINT left to the node,
    exit with the node."""
    signal.signal(signal.SIGINT, signal.SIG_IGN)
    with contextlib.suppress(OSError):
        os.nice(WORKER_NICE)
    exit_with_parent()


def exit_with_parent(period: float = PARENT_POLL_S) -> threading.Thread:
    """Start a daemon thread that ends this process (``os._exit``, status 1) once its parent is gone.

    The parent is this process's parent at the call; a process whose parent dies is re-parented (to
    init or a subreaper), so its parent id changes within ``period`` of the death.  ``os._exit``: the
    job at hand is abandoned and no pool machinery (whose pipes lead to the dead node) is waited for.
    """
    parent = os.getppid()

    def watch() -> None:
        while os.getppid() == parent:
            time.sleep(period)
        os._exit(1)

    thread = threading.Thread(target=watch, name="athena worker: parent watch", daemon=True)
    thread.start()
    return thread
