"""Engine runs in worker processes: :class:`EnginePool`.

The GUI server runs every session in threads of one process, which share the GIL; an
``EnginePool`` moves ``engine.run`` (integration, LQR/MPC design, metrics) into a few
worker processes so the server's other cores do the engine work while its own process
keeps the websockets, plots and playback.

``EnginePool.run`` blocks the calling thread (a session's owner thread) until the result
is back, with the signature of :func:`workbench.engine.run`; ``EnginePool.call`` does the
same for any module-level ``fn(*args, cancel=…, progress=…)`` with picklable arguments and
value (the GUI's planner flights and Monte Carlo batches, ``workbench/apps/gui/jobs.py``):

cancel / progress across the process boundary
    One slot per job in flight in two shared arrays (a cancel flag and a progress float),
    given out and recycled by the pool. The worker gets its slot index with the job and
    hands ``engine.run`` an object whose ``is_set()`` reads the flag and a ``progress``
    that writes the float; the calling thread waits on the future ~20 ms at a time,
    forwards ``cancel.set()`` into the slot and the slot's progress to ``progress``.
results
    ``engine.Result`` holds a :class:`models.Model` (a generated module and functions of
    its spec: not picklable); the worker returns every other field plus the model's name,
    preset and parameters, and the caller rebuilds the model (microseconds).
errors
    Raised in the worker, re-raised in the caller with the same type and message
    (``ConfigError(field, message)`` rebuilt with its field); the worker's traceback is
    the ``__cause__``.
failures of the pool
    A dead worker (``BrokenProcessPool``), a pool that was closed meanwhile, or no free
    slot: that call runs in the calling process, and the next call starts a fresh pool.

The workers come from :func:`.pool.process_pool` (forkserver, one BLAS thread, an exit
with the owner, Ctrl-C ignored); each imports the engine and builds the generated dynamics
modules before its first run.
"""

from __future__ import annotations

import os
import pickle
import threading
import traceback
from concurrent.futures import CancelledError, Future, ProcessPoolExecutor
from concurrent.futures.process import BrokenProcessPool
from typing import TYPE_CHECKING, Any, Callable, Mapping

from .pool import context, process_pool, worker_pids

if TYPE_CHECKING:
    from .closed_loop import Result
    from .scenario import Scenario

POLL_S = 0.02
"""How often a waiting caller forwards cancel and progress."""


# -- the worker side -----------------------------------------------------------------------
_cancel_flags: Any = None
_progress: Any = None


def _init_worker(cancel_flags: Any, progress: Any) -> None:
    """Worker initializer (after :mod:`.pool`'s common set-up): the shared slots, the engine
    imported and the generated dynamics modules built."""
    global _cancel_flags, _progress
    _cancel_flags, _progress = cancel_flags, progress
    import controllers  # noqa: F401
    import models

    from . import closed_loop as engine, mpc_setup  # noqa: F401

    for name in models.SPECS:  # the generated dynamics modules
        models.get(name)


class _SlotCancel:
    """``engine.run``'s ``cancel``: set when the caller set its event."""

    __slots__ = ("slot",)

    def __init__(self, slot: int) -> None:
        self.slot = slot

    def is_set(self) -> bool:
        return bool(_cancel_flags[self.slot])


def _ping() -> int:
    return os.getpid()


def _work(slot: int, scn: "Scenario") -> tuple[str, Any]:
    """One engine run in a worker: ``("ok", fields)`` or ``("error", exception info)``."""
    from . import closed_loop as engine

    def progress(fraction: float) -> None:
        _progress[slot] = float(fraction)

    try:
        result = engine.run(scn, cancel=_SlotCancel(slot), progress=progress)
    except Exception as exc:
        return "error", _pack_error(exc)
    return "ok", _pack_result(result)


def _call(slot: int, fn: Callable[..., Any], args: tuple) -> tuple[str, Any]:
    """``fn(*args, cancel=…, progress=…)`` in a worker (:meth:`EnginePool.call`):
    ``("ok", value)`` or ``("error", exception info)``."""
    def progress(fraction: float) -> None:
        _progress[slot] = float(fraction)

    try:
        return "ok", fn(*args, cancel=_SlotCancel(slot), progress=progress)
    except Exception as exc:
        return "error", _pack_error(exc)


def _pack_result(result: "Result") -> dict[str, Any]:
    fields = dict(vars(result))
    m = fields.pop("model")
    fields["_model"] = (m.name, m.preset, dict(m.params),
                        None if m.design is m else dict(m.design.params))
    return fields


def _unpack_result(fields: dict[str, Any]) -> "Result":
    import models
    from models.model import Model

    from .closed_loop import Result

    name, preset, params, design_params = fields.pop("_model")
    model = Model(models.SPECS[name], preset, params, design_params)
    return Result(model=model, **fields)


def _pack_error(exc: BaseException) -> dict[str, Any]:
    from models import ConfigError

    info: dict[str, Any] = {"type": type(exc), "text": str(exc),
                            "traceback": "".join(traceback.format_exception(exc))}
    if isinstance(exc, ConfigError):
        info["config"] = (exc.field, exc.message)
    elif all(isinstance(a, (str, int, float, bool, type(None))) for a in exc.args):
        info["args"] = tuple(exc.args)
    try:  # the class crosses by name: a local or unimportable one becomes RuntimeError
        pickle.dumps(info["type"])
    except Exception:
        info["type"] = RuntimeError
    return info


class RemoteTraceback(Exception):
    """The worker's traceback, as the ``__cause__`` of an error re-raised by the caller."""

    def __init__(self, text: str) -> None:
        super().__init__(text)
        self.text = text

    def __str__(self) -> str:
        return f"\n\"\"\"\n{self.text}\"\"\""


def _unpack_error(info: Mapping[str, Any]) -> BaseException:
    cls = info["type"]
    if "config" in info:
        exc: BaseException = cls(*info["config"])
    else:  # rebuilt from its message (an exception object may not survive unpickling)
        try:
            exc = cls(*info.get("args", (info["text"],)))
        except Exception:
            exc = RuntimeError(f"{getattr(cls, '__name__', cls)}: {info['text']}")
    exc.__cause__ = RemoteTraceback(info["traceback"])
    return exc


# -- the caller side -----------------------------------------------------------------------
class EnginePool:
    """``engine.run`` in ``processes`` worker processes (forkserver: clean workers, safe
    from a multi-threaded server).

    Parameters
    ----------
    processes : int
        Worker processes (≥ 1).
    slots : int
        Jobs in flight at most (one cancel flag and progress value each); a call beyond
        that runs in the calling process.
    """

    def __init__(self, processes: int = 2, *, slots: int = 64) -> None:
        if processes < 1:
            raise ValueError(f"processes must be >= 1, got {processes}")
        self._ctx = context()
        self.processes = int(processes)
        self._cancel_flags = self._ctx.RawArray("b", slots)
        self._progress = self._ctx.RawArray("d", slots)
        self._free = list(range(slots - 1, -1, -1))
        self._lock = threading.Lock()
        self._executor: ProcessPoolExecutor | None = None
        self._closed = False
        self.remote_runs = 0
        """Calls answered by a worker."""
        self.fallbacks = 0
        """Calls run in the calling process (pool broken, closed or out of slots)."""
        self.restarts = 0

    # -- pool life cycle ---------------------------------------------------------------
    def _pool(self) -> ProcessPoolExecutor | None:
        with self._lock:
            if self._closed:
                return None
            if self._executor is None:
                self._executor = process_pool(
                    self.processes, initializer=_init_worker,
                    initargs=(self._cancel_flags, self._progress))
            return self._executor

    def warm(self) -> None:
        """Start all worker processes now (the first run then does not wait for them)."""
        pool = self._pool()
        if pool is not None:
            try:
                for _ in range(self.processes):
                    pool.submit(_ping)
            except (BrokenProcessPool, RuntimeError):
                self._discard(pool)

    def worker_pids(self) -> list[int]:
        """The pids of the live worker processes (tests, bench)."""
        return worker_pids(self._executor)

    def _discard(self, pool: ProcessPoolExecutor) -> None:
        """Forget a broken pool; the next call starts a new one."""
        with self._lock:
            if self._executor is not pool:
                return
            self._executor = None
            self.restarts += 1
        pool.shutdown(wait=False, cancel_futures=True)

    def close(self) -> None:
        """Cancel jobs in flight and stop the workers; later calls run in-process."""
        with self._lock:
            self._closed = True
            pool, self._executor = self._executor, None
            for i in range(len(self._cancel_flags)):
                self._cancel_flags[i] = 1
        if pool is not None:
            pool.shutdown(wait=True, cancel_futures=True)

    def __enter__(self) -> "EnginePool":
        return self

    def __exit__(self, *exc: Any) -> None:
        self.close()

    # -- slots -------------------------------------------------------------------------
    def _take_slot(self) -> int | None:
        with self._lock:
            if not self._free:
                return None
            slot = self._free.pop()
            self._cancel_flags[slot] = 0
            self._progress[slot] = 0.0
            return slot

    def _give_slot(self, slot: int) -> None:
        with self._lock:
            self._free.append(slot)

    # -- runs --------------------------------------------------------------------------
    def run(self, scenario: "Scenario | Mapping[str, Any]", *,
            cancel: threading.Event | None = None,
            progress: Callable[[float], None] | None = None) -> "Result":
        """:func:`workbench.engine.run` in a worker process; blocks until it is done."""
        from .scenario import Scenario

        scn = scenario if isinstance(scenario, Scenario) else Scenario.from_dict(
            dict(scenario))
        return self._dispatch(_work, (scn,), lambda: self._fallback(scn, cancel, progress),
                              cancel, progress, unpack=_unpack_result)

    def call(self, fn: Callable[..., Any], *args: Any,
             cancel: threading.Event | None = None,
             progress: Callable[[float], None] | None = None) -> Any:
        """``fn(*args, cancel=…, progress=…)`` in a worker process, the way :meth:`run`
        runs the engine (the GUI's planner flights and Monte Carlo batches): ``fn`` a
        module-level function, ``args`` and its value picklable; ``cancel`` reaches it as
        an object with ``is_set()``, its ``progress(fraction)`` calls reach ``progress``.
        Blocks until it is done; its exception is re-raised here."""
        def local() -> Any:
            with self._lock:
                self.fallbacks += 1
            return fn(*args, cancel=cancel, progress=progress)
        return self._dispatch(_call, (fn, args), local, cancel, progress)

    def _dispatch(self, work: Callable[..., tuple[str, Any]], args: tuple,
                  fallback: Callable[[], Any], cancel: threading.Event | None,
                  progress: Callable[[float], None] | None, *,
                  unpack: Callable[[Any], Any] = lambda value: value) -> Any:
        """``unpack`` of ``work(slot, *args)``'s value in a worker, or ``fallback()`` here
        when the pool cannot take it (closed, broken, out of slots, the value did not
        cross)."""
        pool = self._pool()
        slot = self._take_slot() if pool is not None else None
        if pool is None or slot is None:
            return fallback()
        try:
            try:
                future = pool.submit(work, slot, *args)
            except (BrokenProcessPool, RuntimeError):  # broken, or shut down meanwhile
                self._discard(pool)
                return fallback()
            try:
                kind, payload = self._wait(future, slot, cancel, progress)
            except (BrokenProcessPool, CancelledError):  # a worker died, or close()
                self._discard(pool)
                return fallback()
            except Exception:  # the result did not cross (pickling): run it here
                traceback.print_exc()
                return fallback()
        finally:
            self._give_slot(slot)
        with self._lock:
            self.remote_runs += 1
        if kind == "error":
            raise _unpack_error(payload)
        return unpack(payload)

    def _wait(self, future: Future, slot: int, cancel: threading.Event | None,
              progress: Callable[[float], None] | None) -> tuple[str, Any]:
        last = 0.0
        while True:
            if cancel is not None and cancel.is_set():
                self._cancel_flags[slot] = 1
            if progress is not None:
                p = self._progress[slot]
                if p != last:
                    last = p
                    progress(p)
            try:
                return future.result(timeout=POLL_S)
            except TimeoutError:
                pass

    def _fallback(self, scn: "Scenario", cancel: threading.Event | None,
                  progress: Callable[[float], None] | None) -> "Result":
        from . import closed_loop as engine

        with self._lock:
            self.fallbacks += 1
        return engine.run(scn, cancel=cancel, progress=progress)


# -- a default pool ------------------------------------------------------------------------
_default: EnginePool | None = None
_default_lock = threading.Lock()


def default_pool(processes: int | None = None) -> EnginePool:
    """The process-wide pool, created on first use (``processes``: 2 unless given then)."""
    global _default
    with _default_lock:
        if _default is None:
            _default = EnginePool(processes or 2)
        return _default


def run_pooled(scenario: "Scenario | Mapping[str, Any]", *,
               cancel: threading.Event | None = None,
               progress: Callable[[float], None] | None = None) -> "Result":
    """:meth:`EnginePool.run` on :func:`default_pool`."""
    return default_pool().run(scenario, cancel=cancel, progress=progress)


def close_default() -> None:
    """Stop the default pool (a later :func:`run_pooled` starts a new one)."""
    global _default
    with _default_lock:
        pool, _default = _default, None
    if pool is not None:
        pool.close()
