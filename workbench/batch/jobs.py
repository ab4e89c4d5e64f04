"""The batch runner: many independent jobs through one ``concurrent.futures`` executor, on a
local process pool or on a running Dask distributed cluster.

``workbench sweep``, ``workbench regress`` and ``workbench plan --monte-carlo`` all run
through it, and so can the browser's design-study panel.

:func:`executor`
    The factory: a :class:`BatchExecutor` over a local process pool (``processes`` ≥ 1,
    :func:`workbench.engine.pool.process_pool`: forkserver workers with one BLAS thread
    each), this process (``processes`` 0: one thread, for debugging) or a Dask scheduler
    (``scheduler="tcp://HOST:PORT"``: the user's ``dask scheduler`` / ``dask worker``; the
    scheduling is Dask's own). It is a
    plain ``concurrent.futures.Executor``, so anything that takes one (``planning.
    monte_carlo(executor=...)``) takes it.
:func:`run_jobs`
    Runs ``fn(arg)`` for keyed jobs through such an executor and yields each
    :class:`Outcome` as it finishes, with a bounded number in flight (cancelling is quick
    and memory stays flat for large batches), a ``cancel`` event, and isolation of a job
    that kills its worker process (it becomes an error outcome, the batch goes on).
:func:`run_scenario`
    The job of a sweep or regression case: one :func:`workbench.engine.run` of plain
    scenario data, returning the result JSON's ``status``, ``reason``, ``metrics``,
    ``summary`` and ``violations`` (not the trajectories: they stay on the worker).
"""

from __future__ import annotations

import atexit
import os
import re
import threading
import time
from collections import deque
from concurrent.futures import (FIRST_COMPLETED, CancelledError, Executor, Future,
                                ProcessPoolExecutor, ThreadPoolExecutor, wait)
from concurrent.futures.process import BrokenProcessPool
from dataclasses import dataclass
from typing import Any, Callable, Hashable, Iterable, Iterator, Mapping

from models import ConfigError
from models.errors import whole_number

MAX_PROCESSES = 64
"""Largest local pool (``--processes``)."""
SCHEDULER_PATTERN = re.compile(r"^(tcp|tls)://[A-Za-z0-9_.\-\[\]:]+:\d{1,5}$")
"""What ``--scheduler`` accepts: a Dask scheduler address such as ``tcp://127.0.0.1:8786``."""
CONNECT_TIMEOUT_S = 10.0
"""How long to wait for the scheduler to answer and for a first worker to join."""
CLUSTER_HINT = ("needs the optional 'cluster' extra (Dask distributed): "
                "pip install 'appendage-workbench[cluster]'")
PRELOAD = ("workbench.engine.closed_loop", "workbench.engine.mpc_setup")
"""Modules the forkserver imports before it forks the local workers (with the engine imported
there once, a new pool, or one replacing a pool a dead worker broke, starts in milliseconds;
effective only for a forkserver not started yet: whoever starts it decides), and each worker
before its first job."""
POLL_S = 0.1
"""How often a waiting batch looks at its cancel event."""


def default_processes() -> int:
    """The cores this process may use (the local pool's default size)."""
    try:
        return max(1, len(os.sched_getaffinity(0)))
    except AttributeError:  # not on Linux
        return max(1, os.cpu_count() or 1)


# -- worker side -----------------------------------------------------------------------------
def _probe() -> dict[str, Any]:
    """What a worker runs before the batch: proof that it imports the project."""
    import workbench

    from ..engine import closed_loop as engine  # noqa: F401

    return {"pid": os.getpid(), "workbench": os.path.dirname(workbench.__file__)}


def run_scenario(data: dict[str, Any], *, cancel: Any = None,
                 progress: Callable[[float], None] | None = None) -> dict[str, Any]:
    """One engine run of plain scenario data (``Scenario.from_dict`` form), in a worker.

    ``cancel`` (anything with ``is_set()``) and ``progress(fraction)`` go to
    :func:`workbench.engine.run`: the browser's design study hands its cells to the
    server's ``EnginePool.call``, which passes both, so a cancelled study stops the runs in
    flight too.

    Returns
    -------
    dict
        ``status`` (the engine's ``ok``, ``diverged``, ``failed``, ``cancelled``, or
        ``error`` when the scenario was refused or the engine raised), ``reason``,
        ``metrics`` {state: {metric: value}}, ``summary`` {key: value}, ``violations``
        {name: excess, SI} — the values of the result JSON (:meth:`Result.to_dict`), so a
        sweep row equals ``workbench run`` of the same scenario — and ``wall_time_s``.
    """
    from ..engine.closed_loop import run
    from ..engine.scenario import Scenario

    start = time.perf_counter()
    try:
        result = run(Scenario.from_dict(data), cancel=cancel, progress=progress)
    except ConfigError as exc:
        return _error_result(str(exc), start)
    except Exception as exc:  # a bug or numerical breakdown: a row that says so, not a crash
        return _error_result(f"internal: {type(exc).__name__}: {exc}", start)
    d = result.to_dict()
    return {"status": d["status"], "reason": d["reason"], "metrics": d["metrics"],
            "summary": d["summary"], "violations": d["violations"],
            "wall_time_s": time.perf_counter() - start}


def _error_result(reason: str, start: float) -> dict[str, Any]:
    return {"status": "error", "reason": reason, "metrics": {}, "summary": {},
            "violations": {}, "wall_time_s": time.perf_counter() - start}


def flat_values(result: Mapping[str, Any], *, prefix: str = "",
                groups: tuple[str, ...] = ("summary",)) -> dict[str, Any]:
    """A :func:`run_scenario` result's numbers by their flat names (the contract of sweep
    columns and regression quantities): ``<prefix><state>.<metric>``, then
    ``<prefix><group>.<key>`` for each of ``groups``."""
    out: dict[str, Any] = {}
    for state, entry in result.get("metrics", {}).items():
        for metric, value in entry.items():
            out[f"{prefix}{state}.{metric}"] = value
    for group in groups:
        for key, value in result.get(group, {}).items():
            out[f"{prefix}{group}.{key}"] = value
    return out


# -- executors -------------------------------------------------------------------------------
class BatchExecutor(Executor):
    """A ``concurrent.futures.Executor`` over a local pool, this process or a Dask cluster.

    Attributes
    ----------
    kind : str
        ``"local"`` (process pool), ``"inline"`` (a thread of this process) or ``"dask"``.
    workers : int
        Jobs it runs at once (pool processes; Dask: the cluster's worker threads when
        connected).
    address : str or None
        The Dask scheduler's address.
    """

    def __init__(self, kind: str, workers: int, *, address: str | None = None,
                 client: Any = None) -> None:
        self.kind = kind
        self.workers = int(workers)
        self.address = address
        self._client = client
        self._lock = threading.Lock()
        self._shutdown = False
        self.restarts = 0
        """Local pools started again after a worker died."""
        self._inner: Executor = self._start()

    def _start(self) -> Executor:
        if self.kind == "dask":
            # pure=False: every submission is its own task (no key reuse across batches).
            return self._client.get_executor(pure=False)
        if self.kind == "inline":
            return ThreadPoolExecutor(max_workers=1, thread_name_prefix="batch-inline")
        from ..engine.pool import process_pool

        return process_pool(self.workers, preload=PRELOAD)

    def describe(self) -> str:
        """One line for the terminal: where the jobs run."""
        if self.kind == "dask":
            return f"Dask scheduler {self.address}, {self.workers} worker threads"
        if self.kind == "inline":
            return "this process (--processes 0)"
        return f"local pool, {self.workers} process{'es' if self.workers != 1 else ''}"

    def submit(self, fn: Callable[..., Any], /, *args: Any, **kwargs: Any) -> Future:
        """Submit ``fn(*args, **kwargs)``; a local pool broken by a dead worker is replaced
        first (its lost jobs fail with ``BrokenProcessPool``; :func:`run_jobs` retries them)."""
        with self._lock:
            if self._shutdown:
                raise RuntimeError("cannot submit to a batch executor after shutdown")
            try:
                return self._inner.submit(fn, *args, **kwargs)
            except BrokenProcessPool:
                self._inner.shutdown(wait=False, cancel_futures=True)
                self._inner = self._start()
                self.restarts += 1
                return self._inner.submit(fn, *args, **kwargs)

    def warm(self) -> None:
        """Start the workers and import the project in each now (benchmarks time the jobs,
        not the start); raises ConfigError when a Dask worker cannot import the project."""
        futures = [self.submit(_probe) for _ in range(max(1, self.workers))]
        for f in futures:
            try:
                f.result(timeout=120)
            except Exception as exc:
                raise ConfigError("--scheduler" if self.kind == "dask" else "--processes",
                                  f"a worker cannot run the workbench's jobs: "
                                  f"{type(exc).__name__}: {exc} (install appendage-workbench "
                                  "where the workers run)") from None

    def stop_now(self) -> None:
        """Ctrl-C: drop every queued job, stop the running ones (local workers are ended;
        Dask's are cancelled) and release the pool."""
        with self._lock:
            if self._shutdown:
                return
            self._shutdown = True
            inner = self._inner
        if isinstance(inner, ProcessPoolExecutor):
            from ..engine.pool import stop_now

            stop_now(inner)  # a 60 s NMPC run would otherwise hold the exit
        else:
            inner.shutdown(wait=False)
        self._close_client()

    def shutdown(self, wait: bool = True, *, cancel_futures: bool = False) -> None:
        with self._lock:
            if self._shutdown:
                return
            self._shutdown = True
            inner = self._inner
        if self.kind == "dask":
            inner.shutdown(wait=wait and not cancel_futures)
        else:
            inner.shutdown(wait=wait, cancel_futures=cancel_futures)
        self._close_client()

    def _close_client(self) -> None:
        if self._client is not None:
            client, self._client = self._client, None
            try:
                client.close(timeout=5)
            except Exception:  # the scheduler may already be gone; nothing to keep
                pass


def executor(processes: int | None = None, scheduler: str | None = None, *,
             at_exit: bool = False) -> BatchExecutor:
    """The batch runner's executor: a local process pool, or a running Dask cluster.

    Parameters
    ----------
    processes : int, optional
        Local pool size (1 … MAX_PROCESSES; 0 runs the jobs in a thread of this process;
        default: the cores this process may use). Ignored with ``scheduler``.
    scheduler : str, optional
        A Dask scheduler address ``tcp://HOST:PORT`` (``dask scheduler`` with workers
        started by ``dask worker``; the workers must have appendage-workbench installed).
    at_exit : bool
        Shut it down when the interpreter exits (for a caller that keeps no handle, such
        as ``workbench plan --monte-carlo``).

    Raises
    ------
    ConfigError
        ``--processes`` out of range; ``--scheduler`` malformed, unreachable, without
        workers, or without the ``cluster`` extra installed (the message says what to
        install).
    """
    if scheduler is not None:
        ex = _dask(scheduler)
    else:
        n = default_processes() if processes is None else check_processes(processes)
        ex = BatchExecutor("inline", 1) if n == 0 else BatchExecutor("local", n)
    if at_exit:
        atexit.register(ex.shutdown, wait=False, cancel_futures=True)
    return ex


def check_processes(processes: Any) -> int:
    """``--processes`` of ``sweep``, ``regress`` and ``plan``, one rule for all three: a whole
    number in [0, MAX_PROCESSES], 0 running the jobs in this process.

    Raises
    ------
    ConfigError
        ``--processes`` otherwise.
    """
    return whole_number("--processes", processes, 0, MAX_PROCESSES)


def monte_carlo_executor(processes: int = 1, scheduler: str | None = None) -> BatchExecutor:
    """The executor ``workbench plan --monte-carlo`` hands ``planning.monte_carlo``: the same
    runner as ``sweep`` and ``regress`` — the Dask cluster at ``scheduler``, else a local pool
    of ``processes`` (``plan``'s ``--processes 1``, its default, keeps the flights in this
    process as before: no pool to start) — shut down when the command exits.

    Raises
    ------
    ConfigError
        As :func:`executor` (``--processes``, ``--scheduler``).
    """
    if scheduler is None and processes == 1:
        processes = 0
    return executor(processes, scheduler, at_exit=True)


def add_scheduler_option(parser: Any) -> None:
    """``--scheduler tcp://HOST:PORT`` on an argparse (sub)parser: the one help text of the
    Dask option of ``sweep``, ``regress`` and ``plan``."""
    parser.add_argument("--scheduler", metavar="tcp://HOST:PORT",
                        help="run on this Dask scheduler's workers instead of local processes "
                        "(needs the 'cluster' extra; start them with `dask scheduler` and "
                        "`dask worker`)")


def _dask(address: str) -> BatchExecutor:
    if not isinstance(address, str) or not SCHEDULER_PATTERN.match(address):
        raise ConfigError("--scheduler", f"expected a Dask scheduler address such as "
                          f"tcp://127.0.0.1:8786, got {address!r}")
    try:
        import distributed
    except ImportError:
        raise ConfigError("--scheduler", CLUSTER_HINT) from None
    try:
        client = distributed.Client(address, timeout=CONNECT_TIMEOUT_S, set_as_default=False)
    except (OSError, TimeoutError) as exc:
        raise ConfigError("--scheduler", f"cannot reach a Dask scheduler at {address} "
                          f"({type(exc).__name__}: {exc}); start one with `dask scheduler`"
                          ) from None
    try:
        client.wait_for_workers(1, timeout=CONNECT_TIMEOUT_S)
    except (OSError, TimeoutError):
        client.close()
        raise ConfigError("--scheduler", f"the scheduler at {address} has no workers after "
                          f"{CONNECT_TIMEOUT_S:g} s; start some with `dask worker {address}`"
                          ) from None
    threads = sum(client.nthreads().values()) or 1
    ex = BatchExecutor("dask", threads, address=address, client=client)
    try:
        ex.warm()
    except ConfigError:
        ex.shutdown(wait=False)
        raise
    return ex


# -- running a batch -------------------------------------------------------------------------
class BatchLost(RuntimeError):
    """The executor dropped jobs it had accepted (its cluster is gone): the batch stops."""


@dataclass
class Outcome:
    """One finished job: its key, and the value ``fn`` returned or the error that ended it."""

    key: Hashable
    value: Any = None
    error: str | None = None
    """One line when the job raised, its worker died, or the cluster gave up on it."""


def run_jobs(fn: Callable[[Any], Any], jobs: Iterable[tuple[Hashable, Any]],
             pool: Executor, *, cancel: threading.Event | None = None,
             window: int | None = None) -> Iterator[Outcome]:
    """``fn(arg)`` for every ``(key, arg)`` of ``jobs`` through ``pool``, yielding each
    :class:`Outcome` as it finishes (not in job order).

    Parameters
    ----------
    fn : callable
        A top-level (picklable) function of one argument.
    jobs : iterable of (key, arg)
        Read lazily: only ``window`` jobs are submitted ahead, so a job generator may
        depend on outcomes already yielded.
    pool : Executor
        Used as given, not shut down (a :class:`BatchExecutor`, or any other).
    cancel : threading.Event, optional
        Once set, no job is submitted any more, queued ones are cancelled and the
        generator ends without waiting for the running ones.
    window : int, optional
        Jobs in flight at most (default: twice the pool's workers, at least 4).

    Raises
    ------
    BatchLost
        When the executor cancels a job it was not asked to cancel (a Dask scheduler that
        went away): outcomes yielded before stay valid.

    Notes
    -----
    A job whose worker process dies (``BrokenProcessPool``: a crash, the OOM killer) is
    retried alone on a fresh pool together with the other jobs lost with it; a job that
    kills its worker on its own is yielded with an error and the batch goes on. On
    ``KeyboardInterrupt`` (or when the caller closes the generator) queued jobs are
    cancelled; ending running ones is the caller's decision (:meth:`BatchExecutor.stop_now`).
    """
    workers = getattr(pool, "workers", None) or getattr(pool, "_max_workers", None) or 2
    window = max(4, 2 * int(workers)) if window is None else max(1, int(window))
    source = iter(jobs)
    exhausted = False
    pending: dict[Future, tuple[Hashable, Any, bool]] = {}
    suspects: deque[tuple[Hashable, Any]] = deque()
    try:
        while True:
            if cancel is not None and cancel.is_set():
                return
            if suspects:  # isolation: one suspect alone in the pool
                if not pending:
                    key, arg = suspects.popleft()
                    pending[pool.submit(fn, arg)] = (key, arg, True)
            else:
                while not exhausted and len(pending) < window:
                    try:
                        key, arg = next(source)
                    except StopIteration:
                        exhausted = True
                        break
                    pending[pool.submit(fn, arg)] = (key, arg, False)
            if not pending:
                return
            done, _ = wait(list(pending), timeout=POLL_S, return_when=FIRST_COMPLETED)
            for fut in done:
                if cancel is not None and cancel.is_set():
                    return  # what finished after the cancel may have been stopped by it
                key, arg, suspect = pending.pop(fut)
                try:
                    value = fut.result()
                except BrokenProcessPool:
                    if suspect:
                        yield Outcome(key, error="its worker process died while running it "
                                      "(a crash or out of memory)")
                    else:
                        suspects.append((key, arg))
                    continue
                except CancelledError:
                    if cancel is not None and cancel.is_set():
                        return
                    # Not ours: the executor itself went away (a Dask scheduler that stopped
                    # or lost this client). The job did not fail; the batch cannot go on.
                    raise BatchLost(f"the executor cancelled job {key!r} (is the Dask "
                                    "scheduler still running?); the finished jobs are "
                                    "kept") from None
                except Exception as exc:  # raised in fn, or Dask's KilledWorker
                    yield Outcome(key, error=f"{type(exc).__name__}: {exc}")
                    continue
                yield Outcome(key, value)
    finally:
        for fut in pending:
            fut.cancel()


@dataclass
class Progress:
    """Where a batch stands: ``done`` of ``total`` items, and the pace this session."""

    done: int
    total: int
    elapsed_s: float
    rate_per_s: float | None
    """Items finished per second since the start of this session (None before the first)."""
    eta_s: float | None
    """Seconds to the end at that rate (None before the first item)."""

    @classmethod
    def measure(cls, done: int, total: int, start: float, new: int) -> "Progress":
        """``new`` items finished since ``start`` (``time.perf_counter()``)."""
        elapsed = time.perf_counter() - start
        rate = new / elapsed if new and elapsed > 0 else None
        eta = (total - done) / rate if rate else None
        return cls(done, total, elapsed, rate, eta)

    def line(self, unit: str = "points") -> str:
        """``37/108 points, 2.31/s, ETA 0:35``."""
        rate = "—" if self.rate_per_s is None else f"{self.rate_per_s:.2f}/s"
        eta = "—" if self.eta_s is None else _clock(self.eta_s)
        return f"{self.done}/{self.total} {unit}, {rate}, ETA {eta}"


def _clock(seconds: float) -> str:
    s = int(round(seconds))
    h, rest = divmod(s, 3600)
    return f"{h}:{rest // 60:02d}:{rest % 60:02d}" if h else f"{rest // 60}:{rest % 60:02d}"


class TerminalProgress:
    """A progress line on a stream: rewritten in place on a terminal, one line per
    ``every_s`` seconds otherwise (a CI log)."""

    def __init__(self, stream: Any, unit: str = "points", every_s: float = 10.0) -> None:
        self.stream = stream
        self.unit = unit
        self.every_s = every_s
        self.tty = bool(getattr(stream, "isatty", lambda: False)())
        self._last = 0.0
        self._shown = False

    def __call__(self, p: Progress) -> None:
        now = time.monotonic()
        final = p.done >= p.total
        if self.tty:
            print(f"\r{p.line(self.unit)}   ", end="", file=self.stream, flush=True)
            self._shown = True
        elif final or now - self._last >= self.every_s:
            print(p.line(self.unit), file=self.stream, flush=True)
            self._last = now

    def close(self) -> None:
        if self.tty and self._shown:
            print(file=self.stream, flush=True)
            self._shown = False
