"""The live node's real-time machinery: a tick thread with its own sleep, and a recorder thread (no rclpy).

Why a thread, not an rclpy timer.  At 1 kHz model rate with 1,000 elements the twin's own work per
tick is a few hundred µs, but rclpy's executor spent about as much again per wake-up (it rebuilds
its wait set of every subscription, event handler, service, timer and guard condition in Python):
measured with the 250 Hz timer, the node took 0.40 of a core, the tick callbacks 0.16 of it and
the executor's wait-set code most of the rest (60 % of py-spy's samples), and ticks came late
whenever a message callback or a bag commit ran first (docs/ros.md "Bench").  So the node
(:mod:`athena_ros.ros.node`) ticks in a :class:`TickLoop` thread that sleeps until the next tick
itself, and its executor only serves subscriptions, services and the 1 Hz diagnostics.

Thread safety.  One lock (the node's ``RLock``) serialises everything that touches the
:class:`~athena_ros.twin.core.TwinCore`: the tick (advance, samples, alarm lines) and, in the
executor thread, the input callbacks, the diagnostics and parameter changes.  Publishing is
thread-safe in rcl; the bag is written by a :class:`BagRecorder` only.

When a tick runs (``TickLoop``'s ``delay`` callable says how long to sleep):

* wall time (the node's default): the tick wakes when the clock, less ``input_delay``, reaches
  the end of the model step that completes the tick's ``round(1 / (tick_rate·dt))`` steps
  (``TwinNode._tick_delay``): ticks keep ``tick_rate`` but fall on the model's step grid, so right
  after a tick the model trails the clock by the tick's own duration, not by up to a step more;
* sim time (``/clock``): every ``1 / tick_rate`` of wall time, as the timer did (the clock is
  not predictable).

Priority.  ``tick_priority`` > 0 (a node parameter, default 0) runs the tick thread under
``SCHED_FIFO`` at that priority: on a machine shared with other busy processes a woken tick otherwise
waits for a CPU for milliseconds, which the tick lag shows at once.  It needs ``CAP_SYS_NICE`` or an
``rtprio`` limit (``/etc/security/limits.conf``); refused, the thread keeps normal scheduling and the
node warns.  The kernel's real-time throttling (``sched_rt_runtime_us``, 95 %) and :data:`MIN_GAP`
keep a tick that cannot catch up from taking a CPU whole.

Each tick is followed by at least :data:`MIN_GAP` of sleep, so a tick that cannot catch up (a
machine too slow for ``dt``) still leaves the executor thread the lock and the GIL between
ticks; ``advance_to``'s deadline bounds one tick, ``max_lag`` skips what cannot be caught up.
The timing rules of the spec stand as they are: model time locked to the ROS clock in fixed steps
of dt, lag and overruns reported, nothing dropped silently (docs/ros.md "Timing").

Recording.  :class:`BagRecorder` takes the already serialised messages from any thread (a deque
append: no lock, no I/O on the tick) and writes them into the :class:`~athena_ros.bag.BagWriter`
from its own thread every :data:`RECORD_PERIOD`; the bag's chunk commits (zstd, the MCAP end,
``metadata.yaml``), which took 5–30 ms, no longer delay a tick.  The crash-safety rule of
bag.py holds with the recorder's period added: a killed node loses at most the last
``flush_interval`` + :data:`RECORD_PERIOD` of messages.  An error of the writer (a full disk) is
kept and raised in the node's main loop (:meth:`BagRecorder.check`), as before from the tick.
"""

from __future__ import annotations

import os
import threading
from collections import deque
from collections.abc import Callable
from typing import Any

from athena_ros.bag import BagWriter

#: Sleep after every tick at least, s (see the module docstring).
MIN_GAP = 2e-4
#: How often the recorder thread hands the queued messages to the bag writer, s.
RECORD_PERIOD = 0.05


class TickLoop:
    """Run ``tick()`` under ``lock`` in a thread, sleeping ``delay()`` seconds before each (module docstring).

    ``tick`` exceptions stop the loop and are kept in :attr:`error` (the node's main loop raises
    them); :meth:`stop` ends it and waits for the tick in progress.
    """

    def __init__(self, tick: Callable[[], None], delay: Callable[[], float], lock: Any,
                 name: str = "athena_twin tick", *, priority: int = 0,
                 warn: Callable[[str], None] | None = None) -> None:
        self._tick = tick
        self._delay = delay
        self._lock = lock
        self._stop = threading.Event()
        self.error: BaseException | None = None
        #: SCHED_FIFO priority asked for (0: normal scheduling) and the one the thread got (:meth:`_schedule`).
        self.priority = int(priority)
        self.applied_priority = 0
        self._warn = warn
        self._thread = threading.Thread(target=self._run, name=name, daemon=True)

    def start(self) -> None:
        self._thread.start()

    @property
    def running(self) -> bool:
        return self._thread.is_alive()

    def _schedule(self) -> None:
        """Give this thread the real-time priority asked for (Linux: scheduling is per thread); a refusal
        (no CAP_SYS_NICE, no rtprio limit, not Linux) leaves it on normal scheduling, with a warning."""
        if self.priority <= 0:
            return
        try:
            os.sched_setscheduler(0, os.SCHED_FIFO, os.sched_param(self.priority))
        except (AttributeError, OSError) as err:
            if self._warn is not None:
                self._warn(f"tick_priority {self.priority}: the tick thread keeps normal scheduling ({err})")
            return
        self.applied_priority = self.priority

    def _run(self) -> None:
        stop = self._stop
        self._schedule()
        try:
            while not stop.is_set():
                with self._lock:
                    wait = self._delay()
                if stop.wait(max(wait, MIN_GAP)):
                    return
                with self._lock:
                    self._tick()
        except BaseException as err:  # handed to the main loop, which reports it
            self.error = err

    def stop(self, timeout: float = 5.0) -> None:
        """End the loop (idempotent); returns once the tick in progress has finished (or ``timeout``)."""
        self._stop.set()
        if self._thread.is_alive() and threading.current_thread() is not self._thread:
            self._thread.join(timeout)


class BagRecorder:
    """A :class:`~athena_ros.bag.BagWriter` fed from any thread, written from its own (module docstring)."""

    def __init__(self, bag: BagWriter, period: float = RECORD_PERIOD) -> None:
        self.bag = bag
        self._period = period
        self._queue: deque[tuple[str, int, bytes]] = deque()
        self._stop = threading.Event()
        self.error: BaseException | None = None
        self._thread = threading.Thread(target=self._run, name="athena_twin recorder", daemon=True)
        self._thread.start()

    def write_raw(self, topic: str, stamp_ns: int, data: bytes) -> None:
        """Queue one serialised message (thread-safe, no I/O)."""
        self._queue.append((topic, stamp_ns, data))

    def _drain(self) -> None:
        queue, bag = self._queue, self.bag
        while queue:
            topic, stamp, data = queue.popleft()
            bag.write_raw(topic, stamp, data)

    def _run(self) -> None:
        try:
            while not self._stop.wait(self._period):
                self._drain()
        except BaseException as err:  # raised in the main loop by check()
            self.error = err

    def check(self) -> None:
        """Raise the writer's error, if it had one (in the caller's thread)."""
        if self.error is not None:
            raise self.error

    @property
    def message_count(self) -> int:
        return int(self.bag.message_count)

    def close(self) -> None:
        """Stop the thread, write what is queued and close the bag (idempotent)."""
        self._stop.set()
        if self._thread.is_alive():
            self._thread.join()
        if self.bag.is_open:
            try:
                if self.error is None:
                    self._drain()
            finally:
                self.bag.close()
