"""Stopping a worker process pool now: the live forecast's and the live calibration's.

Both run their compiled work in a :class:`concurrent.futures.ProcessPoolExecutor` of one process
(twin/forecast.py, twin/calibration.py).  Closing must not wait for the job at hand (a refit takes
about a minute at 1,000 elements; a worker's warm-up compile tens of seconds on a loaded machine,
which kept the node from exiting after SIGINT), and ProcessPoolExecutor has no terminate before
Python 3.14: :func:`stop_pool` shuts the pool down without waiting and stops its processes by hand.
"""

from __future__ import annotations

from concurrent.futures import Executor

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
