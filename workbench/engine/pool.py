"""Local process pools: the one place the workbench starts worker processes.

The engine's worker pool (:class:`~.runner.EnginePool`, the GUI server's), the batch
runner's local executor (:mod:`workbench.batch.jobs`: ``sweep``, ``regress``, ``plan
--monte-carlo``) and the planner's Monte Carlo batches (:func:`.planning.monte_carlo`) all
get their ``ProcessPoolExecutor`` from :func:`process_pool`:

start method
    ``forkserver`` where the platform has it (workers start clean, safe from a
    multi-threaded caller such as the GUI server), ``spawn`` elsewhere.
one BLAS thread
    The engine's matrices are small: one engine run per core, no oversubscription. The
    thread counts must be in the environment before numpy loads, so the forkserver is
    started with them set (its workers fork from it; this process's own environment is
    restored at once), and each worker sets them again for what it starts itself. A
    forkserver someone else started first keeps its environment and its preload.
owner watch
    A worker exits when the process that made the pool is gone (killed without shutting
    it down): it holds its own end of the job queue and would otherwise wait forever, and
    keep the forkserver alive.
Ctrl-C
    Workers ignore SIGINT (a terminal sends it to the whole process group): the owner
    decides, by :meth:`~concurrent.futures.Executor.shutdown` (let the running jobs
    finish) or :func:`stop_now` (end them).
"""

from __future__ import annotations

import importlib
import multiprocessing
import os
import threading
from concurrent.futures import ProcessPoolExecutor
from contextlib import contextmanager
from typing import Any, Callable, Iterator, Sequence

THREAD_VARS = ("OPENBLAS_NUM_THREADS", "OMP_NUM_THREADS", "MKL_NUM_THREADS",
               "NUMEXPR_NUM_THREADS", "VECLIB_MAXIMUM_THREADS")
"""The BLAS/OpenMP thread counts a worker sets to 1."""
OWNER_POLL_S = 1.0
"""How often a worker looks for its owner."""
STOP_JOIN_S = 5.0
"""How long :func:`stop_now` waits for each terminated worker."""


def context() -> Any:
    """The multiprocessing context of every pool: forkserver, or spawn where there is none."""
    methods = multiprocessing.get_all_start_methods()
    return multiprocessing.get_context("forkserver" if "forkserver" in methods else "spawn")


# -- the worker side -----------------------------------------------------------------------
def _watch_owner(owner: int, period_s: float = OWNER_POLL_S) -> None:
    """Exit when the process ``owner`` is gone."""
    import time

    while True:
        time.sleep(period_s)
        try:
            os.kill(owner, 0)
        except ProcessLookupError:
            os._exit(0)
        except PermissionError:  # the pid was reused by another user's process
            os._exit(0)


def _init_worker(owner: int, preload: Sequence[str],
                 initializer: Callable[..., None] | None, initargs: tuple) -> None:
    """Every worker's initializer: ignore Ctrl-C, one BLAS thread, a watch on the owner,
    ``preload`` imported, then the pool's own ``initializer(*initargs)``."""
    import signal

    signal.signal(signal.SIGINT, signal.SIG_IGN)
    for var in THREAD_VARS:
        os.environ[var] = "1"
    threading.Thread(target=_watch_owner, args=(owner,), name="pool-owner-watch",
                     daemon=True).start()
    for name in preload:
        importlib.import_module(name)
    if initializer is not None:
        initializer(*initargs)


# -- the owner side ------------------------------------------------------------------------
_env_lock = threading.Lock()


def ensure_forkserver(preload: Sequence[str] = ()) -> None:
    """Start multiprocessing's forkserver (if it is not running) with one BLAS thread in its
    environment and ``preload`` imported in it (workers fork from it: a pool, or one that
    replaces a pool a dead worker broke, then starts in milliseconds instead of an import
    of numpy, scipy, control and the models per worker). No-op without a forkserver."""
    if "forkserver" not in multiprocessing.get_all_start_methods():
        return
    from multiprocessing import forkserver

    with _env_lock:
        if preload:  # effective only for a forkserver not started yet
            forkserver.set_forkserver_preload(list(preload))
        saved = {var: os.environ.get(var) for var in THREAD_VARS}
        os.environ.update({var: "1" for var in THREAD_VARS})
        try:
            forkserver.ensure_running()
        finally:
            for var, value in saved.items():
                if value is None:
                    os.environ.pop(var, None)
                else:
                    os.environ[var] = value


def process_pool(processes: int, *, preload: Sequence[str] = (),
                 initializer: Callable[..., None] | None = None,
                 initargs: tuple = ()) -> ProcessPoolExecutor:
    """A ``ProcessPoolExecutor`` of ``processes`` workers, set up as the module says.

    Parameters
    ----------
    processes : int
        Worker processes (≥ 1).
    preload : sequence of str
        Modules imported in the forkserver (when this call starts it) and in every worker
        before its first job.
    initializer, initargs
        A module-level function the workers run after the common set-up (pickled by name).

    Returns
    -------
    ProcessPoolExecutor
        Shut it down as any executor, or end its running jobs with :func:`stop_now`.
    """
    if processes < 1:
        raise ValueError(f"processes must be >= 1, got {processes}")
    ctx = context()
    if ctx.get_start_method() == "forkserver":
        ensure_forkserver(preload)
    return ProcessPoolExecutor(max_workers=int(processes), mp_context=ctx,
                               initializer=_init_worker,
                               initargs=(os.getpid(), tuple(preload), initializer,
                                         tuple(initargs)))


def _workers(pool: ProcessPoolExecutor) -> list[Any]:
    """The pool's worker processes: ``concurrent.futures`` offers no public view of them, so
    this reads its ``_processes`` (here only)."""
    return list((getattr(pool, "_processes", None) or {}).values())


def worker_pids(pool: ProcessPoolExecutor | None) -> list[int]:
    """The pids of the pool's live workers (tests, benchmarks)."""
    return [] if pool is None else [p.pid for p in _workers(pool) if p.is_alive()]


def stop_now(pool: ProcessPoolExecutor) -> None:
    """Stop the pool now: queued jobs are dropped, running ones end with their workers
    (terminated: a 60 s NMPC run would otherwise hold the caller's exit), and the
    workers are joined (up to :data:`STOP_JOIN_S` each). Their futures fail with
    ``BrokenProcessPool`` or are cancelled."""
    workers = _workers(pool)
    pool.shutdown(wait=False, cancel_futures=True)
    for proc in workers:
        if proc.is_alive():
            proc.terminate()
    for proc in workers:
        proc.join(timeout=STOP_JOIN_S)


@contextmanager
def pool_for(processes: int, **kw: Any) -> Iterator[ProcessPoolExecutor]:
    """:func:`process_pool` for one block: shut down (waiting for its jobs) when the block
    ends, stopped at once (:func:`stop_now`) when it ends by an exception, Ctrl-C
    included."""
    pool = process_pool(processes, **kw)
    try:
        yield pool
    except BaseException:
        stop_now(pool)
        raise
    pool.shutdown(wait=True, cancel_futures=True)
