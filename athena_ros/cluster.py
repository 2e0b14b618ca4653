"""Dask clusters for ensembles: a local one by default, or an existing scheduler by address.

``athena sweep`` (:mod:`athena_ros.sweep`) runs its members, and ``athena
calibrate --scheduler`` its Jacobian columns, as Dask tasks through
:func:`dask_client`.  Dask (``distributed``) is the optional ``[dask]`` extra
of setup.py; it is imported here only, and only when a cluster is wanted.

Decisions (docs/ensembles.md):

* **Local by default.** Without an address, :func:`dask_client` starts a
  ``LocalCluster(n_workers=N, threads_per_worker=1, processes=True)``: one
  member per process, because a run holds its engine's state in numba code
  that never gives the interpreter's lock to a second thread of the same
  member anyway, and processes keep one member's crash away from the rest.
  The scheduler's HTTP server (health routes; the dashboard where bokeh is
  installed) listens on a free port, never a fixed 8787 that a second sweep
  would collide on.  The cluster's own log lines are kept to critical ones
  (closing it mid-task, on Ctrl-C, makes workers log heartbeat errors that say
  nothing); what a member did wrong comes back as its status, not a log line.
* **Any Dask deployment by address.** ``--scheduler tcp://HOST:8786``
  connects a :class:`distributed.Client` to a running scheduler (``dask
  scheduler`` / ``dask worker ADDRESS``, dask-jobqueue, Kubernetes, ...).
  Its workers need athena_ros installed at the same version: tasks are
  athena_ros functions pickled by reference, results come back as pickled
  arrays through the scheduler (no shared file system).
* **Closed whatever happens.** The client (and a local cluster) is closed on
  the way out, also on Ctrl-C: pending futures are cancelled by the caller,
  the worker processes of a local cluster are stopped.
* A scheduler that cannot be reached within :data:`CONNECT_TIMEOUT_S` is bad
  input: one line naming the address, exit 2.
"""

from __future__ import annotations

import contextlib
import logging
import os
from collections.abc import Callable, Iterable, Iterator
from typing import TYPE_CHECKING, Any

from athena_ros.errors import InputError

if TYPE_CHECKING:
    from distributed import Client

#: Seconds to wait for a scheduler given by address before giving up (bad input, exit 2).
CONNECT_TIMEOUT_S = 20.0

#: A mapper: ``mapper(function, items)`` → ``[function(item) for item in items]``, in order
#: (what ``athena calibrate`` takes for its Jacobian's columns: calibrate.Mapper).
Mapper = Callable[[Callable[[Any], Any], Iterable[Any]], list[Any]]


def default_workers() -> int:
    """Workers of a local cluster when none is asked for: one per CPU core this process may use."""
    try:
        return max(1, len(os.sched_getaffinity(0)))
    except (AttributeError, OSError):  # not every platform has sched_getaffinity
        return max(1, os.cpu_count() or 1)


def _quiet_logs() -> None:
    """distributed logs every connection and shutdown at INFO on stderr; a CLI shows only errors."""
    for name in ("distributed", "tornado", "asyncio"):
        logging.getLogger(name).setLevel(logging.CRITICAL)


@contextlib.contextmanager
def dask_client(*, workers: int | None = None, scheduler: str | None = None,
                timeout_s: float | None = None) -> Iterator[Client]:
    """A connected :class:`distributed.Client`, closed (with its local cluster) at the end.

    ``scheduler``: the address of a running scheduler (``tcp://127.0.0.1:8786``), waited for at
    most ``timeout_s`` (default :data:`CONNECT_TIMEOUT_S`); otherwise a local cluster of ``workers`` processes (:func:`default_workers`
    if None).
    """
    try:
        from distributed import Client, LocalCluster
    except ImportError as error:  # the [dask] extra is not installed
        msg = 'Dask is not installed: pip install "athena_ros[dask]" (or dask[distributed])'
        raise InputError(msg) from error

    _quiet_logs()
    if scheduler is not None:
        try:
            wait = CONNECT_TIMEOUT_S if timeout_s is None else timeout_s
            client = Client(scheduler, timeout=wait, set_as_default=False)
        except (OSError, TimeoutError, ValueError, TypeError) as error:
            reason = " ".join(str(error).split()) or type(error).__name__
            msg = f"--scheduler {scheduler}: cannot connect to a Dask scheduler there ({reason})"
            raise InputError(msg) from error
        try:
            yield client
        finally:
            client.close()
        return
    count = default_workers() if workers is None else workers
    cluster = LocalCluster(
        n_workers=count,
        threads_per_worker=1,
        processes=True,
        dashboard_address=":0",  # the scheduler's HTTP routes on a free port: never a fixed 8787 to collide on
        silence_logs=logging.CRITICAL,  # a worker that loses its closing scheduler logs an ERROR: not news
    )
    try:
        client = Client(cluster, set_as_default=False)
        try:
            yield client
        finally:
            client.close()
    finally:
        cluster.close()


def client_mapper(client: Client) -> Mapper:
    """A mapper that runs ``function(item)`` for every item as a Dask task on ``client``'s cluster.

    The results come back in the order of ``items``.  An exception of a task is raised here, as
    :func:`map` would raise it; pending tasks are cancelled first (also on Ctrl-C).
    """

    def mapper(function: Callable[[Any], Any], items: Iterable[Any]) -> list[Any]:
        futures = client.map(function, list(items), pure=False)
        try:
            return list(client.gather(futures))
        except BaseException:
            client.cancel(futures)
            raise

    return mapper


@contextlib.contextmanager
def dask_mapper(scheduler: str | None = None, *, workers: int | None = None,
                timeout_s: float | None = None) -> Iterator[Mapper]:
    """A Dask-backed mapper for ``scheduler`` (an address; a local cluster if None), closed at the end.

    >>> with dask_mapper("tcp://127.0.0.1:8786") as mapper:   # doctest: +SKIP
    ...     columns = mapper(evaluate_column, parameters)
    """
    with dask_client(workers=workers, scheduler=scheduler, timeout_s=timeout_s) as client:
        yield client_mapper(client)


def address_of(client: Client) -> str:
    """The scheduler address a client is connected to (for messages)."""
    info: dict[str, Any] = client.scheduler_info()
    return str(info.get("address", ""))


def worker_count(client: Client) -> int:
    """Workers connected to the client's scheduler now."""
    return len(client.scheduler_info().get("workers", {}))


def worker_address() -> str:
    """The address of the Dask worker running the calling task ("" outside a worker)."""
    try:
        from distributed import get_worker

        return str(get_worker().address)
    except (ImportError, ValueError):  # not in a worker
        return ""


def wait_for_workers(client: Client, count: int, timeout_s: float) -> None:
    """Block until ``count`` workers have registered (raises ``TimeoutError`` after ``timeout_s``)."""
    client.wait_for_workers(n_workers=count, timeout=timeout_s)


__all__ = [
    "CONNECT_TIMEOUT_S",
    "Mapper",
    "address_of",
    "client_mapper",
    "dask_client",
    "dask_mapper",
    "default_workers",
    "wait_for_workers",
    "worker_address",
    "worker_count",
]
