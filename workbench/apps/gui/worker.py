"""The owner thread of one browser session: a latest-request-wins queue.

viser runs browser callbacks in a 32-thread pool and a slider drag fires many at once. The
callbacks only queue a job here; this one thread runs the jobs (the engine, the planner)
and delivers their values, so viser's event loop never waits for the engine.

One pending slot per job kind ("run", "graph", "fly", "montecarlo", "plot"): a newer
request replaces the pending one (latest value wins) and sets the cancel event of a
running job of the same kind (the engine stops at its next check and the stale result is
dropped). Debounce is leading-edge: a lone change starts at once, and within a burst jobs
start at most every ``debounce_s`` with the newest value, so a drag never queues its
intermediate values.

Nothing here knows about viser or the engine: a job is ``job(cancel) -> value``.
"""

from __future__ import annotations

import math
import threading
import time
import traceback
from dataclasses import dataclass
from typing import Any, Callable

Job = Callable[[threading.Event], Any]
"""A unit of work: called in the owner thread with its cancel event, returns a value."""
Deliver = Callable[[Any], None]
"""Called in the owner thread with a job's value, unless the job was cancelled."""


@dataclass
class _Request:
    kind: str
    job: Job
    deliver: Deliver
    submitted_at: float


class Worker:
    """The owner thread of one session: one pending slot per kind, the newest wins.

    Parameters
    ----------
    name : str
        Thread name (shows in tracebacks).
    on_error : callable(kind, exception)
        Called in the owner thread when a job raises; the thread keeps running.
    on_finished : callable(kind, cancelled, idle), optional
        Called in the owner thread after every job; ``idle``: nothing else is pending.
    debounce_s : float
        Minimum time between job starts; requests in between coalesce (newest wins).
    """

    def __init__(self, name: str, *, on_error: Callable[[str, BaseException], None],
                 on_finished: Callable[[str, bool, bool], None] | None = None,
                 debounce_s: float = 0.03) -> None:
        self.debounce_s = float(debounce_s)
        self._on_error = on_error
        self._on_finished = on_finished
        self._cond = threading.Condition()
        self._pending: dict[str, _Request] = {}
        self._running: _Request | None = None
        self._cancel = threading.Event()
        self._stopped = False
        self._last_start = -math.inf
        self._thread = threading.Thread(target=self._loop, name=name, daemon=True)
        self._thread.start()

    def submit(self, kind: str, job: Job, deliver: Deliver) -> None:
        """Queue ``job`` (run in the owner thread with a cancel event), then ``deliver`` its
        value unless a newer ``kind`` request cancelled it. Never blocks."""
        now = time.perf_counter()
        with self._cond:
            self._pending.pop(kind, None)  # superseded: latest value wins
            self._pending[kind] = _Request(kind, job, deliver, now)
            if self._running is not None and self._running.kind == kind:
                self._cancel.set()
            self._cond.notify_all()

    def cancel(self, kind: str | None = None) -> None:
        """Drop pending requests of ``kind`` (all if None) and cancel the running one."""
        with self._cond:
            for k in list(self._pending):
                if kind is None or k == kind:
                    del self._pending[k]
            if self._running is not None and (kind is None or self._running.kind == kind):
                self._cancel.set()
            self._cond.notify_all()

    @property
    def running_kind(self) -> str | None:
        """The kind of the job running now, or None."""
        r = self._running
        return r.kind if r else None

    def wait_idle(self, timeout: float = 30.0) -> bool:
        """Block until nothing is pending or running; False on timeout (tests, bench)."""
        deadline = time.monotonic() + timeout
        with self._cond:
            while self._pending or self._running is not None:
                left = deadline - time.monotonic()
                if left <= 0:
                    return False
                self._cond.wait(left)
        return True

    def stop(self) -> None:
        """Drop everything pending, cancel the running job and end the thread."""
        with self._cond:
            self._stopped = True
            self._pending.clear()
            self._cancel.set()
            self._cond.notify_all()

    def _loop(self) -> None:
        while True:
            taken = self._take()
            if taken is None:
                return
            self._execute(*taken)

    def _take(self) -> tuple[_Request, threading.Event] | None:
        """Wait for the next request due to start (None: stopped) and mark it running."""
        with self._cond:
            while True:
                while not self._pending and not self._stopped:
                    self._cond.wait()
                if self._stopped:
                    return None
                kind, req = next(iter(self._pending.items()))
                # Leading-edge debounce: a lone change starts at once; the changes of a
                # burst wait until debounce_s after the last start and only the newest runs.
                delay = self._last_start + self.debounce_s - time.perf_counter()
                if delay > 0:
                    self._cond.wait(delay)
                    continue  # a newer request may have replaced it meanwhile
                del self._pending[kind]
                self._last_start = time.perf_counter()
                self._running = req
                self._cancel = cancel = threading.Event()
                return req, cancel

    def _execute(self, req: _Request, cancel: threading.Event) -> None:
        """Run one job and deliver its value; report a failure; never raise."""
        try:
            value = req.job(cancel)
            if not cancel.is_set():
                req.deliver(value)
        except BaseException as exc:  # the owner thread must survive anything
            if not cancel.is_set():
                try:
                    self._on_error(req.kind, exc)
                except Exception:
                    traceback.print_exc()
        finally:
            with self._cond:
                idle = not self._pending
            if self._on_finished is not None:
                try:
                    self._on_finished(req.kind, cancel.is_set(), idle)
                except Exception:
                    traceback.print_exc()
            with self._cond:
                self._running = None
                self._cond.notify_all()
