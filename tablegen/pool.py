"""Worker processes with the table build's safeguards: the one process pool of tablegen.

Used by the table build (:mod:`tablegen.build`, through :func:`run_processes` and :func:`run_dask`) and by
the time-accurate manoeuvre noise (:mod:`tablegen.maneuver_noise`, through :func:`process_pool`). The
safeguards (docs/architecture.md §7):

- **spawn, never fork**: a worker never inherits a process that may hold numba's thread pool;
- **one numba thread per worker**: ``numba.set_num_threads(1)`` in every worker (and, where the caller
  allows it, ``NUMBA_NUM_THREADS=1`` and one BLAS/OpenMP thread in the environment the workers start with),
  so that N processes do not oversubscribe the cores;
- **no orphans**: every worker watches its parent and exits when the parent dies (e.g. killed with SIGKILL);
- **no work left behind**: leaving the pool (normally or by an exception, Ctrl-C included) cancels the
  queued jobs and waits for the running ones.

Only the standard library here (numba and dask are used when present): any layer may start workers.
"""

from __future__ import annotations

import contextlib
import os
import sys
import threading
import time
from collections.abc import Callable, Iterable, Iterator

from tablegen.errors import InputRangeError

__all__ = ["dask_client", "limit_threads", "process_pool", "run_dask", "run_inline", "run_processes",
           "single_thread_environment"]  # fmt: skip

#: The environment variables that set a worker's numba, OpenMP and BLAS threads.
THREAD_VARIABLES = ("NUMBA_NUM_THREADS", "OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS")


def limit_threads() -> None:
    """One numba thread for the calling thread: N workers must not oversubscribe the cores.

    (numba.set_num_threads at run time; NUMBA_NUM_THREADS itself cannot change once numba has started its
    threads, so local worker processes get it in their environment when they are started.)
    """
    if "numba" in sys.modules:
        with contextlib.suppress(Exception):
            sys.modules["numba"].set_num_threads(1)


@contextlib.contextmanager
def single_thread_environment():
    """NUMBA_NUM_THREADS=1 (and one BLAS/OpenMP thread) in the environment that worker processes inherit."""
    saved = {k: os.environ.get(k) for k in THREAD_VARIABLES}
    os.environ.update(dict.fromkeys(THREAD_VARIABLES, "1"))
    try:
        yield
    finally:
        for k, v in saved.items():
            if v is None:
                os.environ.pop(k, None)
            else:
                os.environ[k] = v


def _parent_watchdog(parent: int) -> None:
    """Exit a worker process whose parent died (e.g. killed with SIGKILL): no orphaned computations."""

    def watch():
        while True:
            time.sleep(1.0)
            if os.getppid() != parent:
                os._exit(1)

    threading.Thread(target=watch, daemon=True, name="qsam-worker-watchdog").start()


def _init_worker(parent: int, initializer: Callable | None = None, initargs: tuple = ()) -> None:
    limit_threads()
    _parent_watchdog(parent)
    if initializer is not None:
        initializer(*initargs)


@contextlib.contextmanager
def process_pool(workers: int, initializer: Callable | None = None, initargs: tuple = (), *,
                 thread_environment: bool = True):  # fmt: skip
    """A :class:`concurrent.futures.ProcessPoolExecutor` of ``workers`` spawned processes with the safeguards
    of the module docstring; ``initializer(*initargs)`` runs in each worker after them.

    ``thread_environment``: set the one-thread environment variables in this process while the pool lives
    (workers are started on demand and inherit it). A caller that compiles numba kernels in this process
    while the pool runs passes False: numba refuses a NUMBA_NUM_THREADS changed after its threads started.
    Its workers still run one numba thread each (:func:`limit_threads`).
    """
    import multiprocessing as mp
    from concurrent.futures import ProcessPoolExecutor

    env = single_thread_environment() if thread_environment else contextlib.nullcontext()
    with env:  # workers are started on demand while the pool runs: keep the environment until shutdown
        ex = ProcessPoolExecutor(max_workers=int(workers), mp_context=mp.get_context("spawn"),
                                 initializer=_init_worker, initargs=(os.getpid(), initializer, initargs))
        try:
            yield ex
        finally:
            ex.shutdown(wait=True, cancel_futures=True)


def run_inline(fn: Callable, items: Iterable) -> Iterator:
    """``fn(item)`` for each item in this process, in order."""
    for item in items:
        yield fn(item)


def run_processes(fn: Callable, items: list, workers: int) -> Iterator:
    """``fn(item)`` for each item in :func:`process_pool` workers, yielded as they finish."""
    from concurrent.futures import FIRST_COMPLETED, wait

    with process_pool(workers) as ex:
        pending = {ex.submit(fn, item) for item in items}
        while pending:
            done, pending = wait(pending, return_when=FIRST_COMPLETED)
            for f in done:
                yield f.result()


def dask_client(scheduler: str):
    """A connected Dask client (``--scheduler``; checked before any work is started)."""
    try:
        from dask.distributed import Client
    except ImportError:
        raise InputRangeError(f"--scheduler: {scheduler}: dask.distributed is not installed; expected the "
                              "'cluster' extra (pip install 'qsam[cluster]')") from None  # fmt: skip
    try:
        return Client(scheduler, timeout="20s")
    except (OSError, TimeoutError, ValueError) as exc:
        raise InputRangeError(f"--scheduler: cannot connect to {scheduler!r} ({exc}); expected the address of "
                              "a running Dask scheduler, e.g. tcp://HOST:8786") from None  # fmt: skip


def run_dask(fn: Callable, items: list, client) -> Iterator:
    """``fn(item)`` for each item on a Dask cluster, yielded as they finish; the rest cancelled on exit. (The
    items should ask for one numba thread themselves: the cluster's workers are not started here.)"""
    from dask.distributed import as_completed

    futures = client.map(fn, items, pure=False)
    try:
        for f in as_completed(futures):
            yield f.result()
    finally:
        client.cancel(futures)
