"""The long jobs of a session as plain functions of plain data: the planner's flight and
Monte Carlo batch of the options a browser set (:attr:`~.settings.Settings.planner`), and
the design study's grid (:attr:`~.settings.Settings.study`).

Module-level, with picklable arguments and values, so that a session can hand them to the
server's :class:`~workbench.engine.runner.EnginePool` (``EnginePool.call``: worker processes, off
the server's GIL) as it does the engine runs, or call them in its owner thread without one.
Never called from a browser callback. ``cancel`` is anything with ``is_set()``;
``progress(fraction)`` takes a fraction of the job in [0, 1].

A design study is many short runs, not one long job: :func:`run_study` runs the study in
the calling thread (the session's study thread) and hands each cell's run to the
``EnginePool`` one at a time per worker process (:class:`CellExecutor`), so the cells
spread over the server's workers and interleave with the other sessions' runs; a pool
worker never starts a process pool of its own.
"""

from __future__ import annotations

import threading
from concurrent.futures import CancelledError, Executor, Future, ThreadPoolExecutor
from typing import Any, Callable, Mapping

from ...engine import planning
from ...batch import study
from .settings.planner import planner_map, planner_model

Progress = Callable[[float], None]
Call = Callable[..., Any]
"""``call(fn, *args, cancel=…, progress=…)``: :meth:`workbench.engine.runner.EnginePool.call`, or
:func:`call_here`."""


def graph_key(p: Mapping[str, Any], omap: Any) -> tuple:
    """What a cover is built from: (map name, seed, start) — Algorithm 1 grows its first node
    at the start, so a moved start is another cover; a moved goal is not."""
    return (p["map"], int(p["seed"]), tuple(float(v) for v in omap.start))


def fly(p: Mapping[str, Any], *, cancel: Any = None,
        progress: Progress | None = None) -> tuple[tuple, dict[str, Any]]:
    """Plan and fly the chosen map with its vehicle (:func:`~.settings.planner.planner_model`).

    Returns
    -------
    graph : tuple
        ``(map, cover, path plan, graph_key)`` the flight flew (drawn with it).
    flight : dict
        :meth:`workbench.engine.planning.FlightResult.to_dict` (``model``, ``positions`` in the
        map's frame, ``trajectory`` in the model's, ``status`` …).
    """
    omap = planner_map(p)
    result = planning.fly(omap, seed=int(p["seed"]), model=planner_model(p, omap.dim),
                          cancel=cancel, progress=progress)
    return (omap, result.cover, result.flight.plan, graph_key(p, omap)), result.to_dict()


def monte_carlo(p: Mapping[str, Any], *, cancel: Any = None,
                progress: Progress | None = None) -> dict[str, Any]:
    """:func:`workbench.engine.planning.monte_carlo` of the chosen map, vehicle, runs per angle,
    initial body pitches (θ1(0) planar, θ(0) 3-D) and seed: its summary, with every run's
    map-frame path (``x``, ``z`` or ``x``, ``y``, ``z``)."""
    omap = planner_map(p)

    def report(done: int, total: int) -> None:
        if progress is not None:
            progress(done / max(total, 1))
    return planning.monte_carlo(omap, runs=int(p["runs"]),
                                initial_angles_deg=list(p["angles_deg"]),
                                model=planner_model(p, omap.dim), seed=int(p["seed"]),
                                cancel=cancel, progress=report)


# -- the design study ----------------------------------------------------------------------
def call_here(fn: Callable[..., Any], *args: Any, cancel: Any = None,
              progress: Progress | None = None) -> Any:
    """``fn(*args, cancel=…, progress=…)`` in this process: :data:`Call` without a pool."""
    return fn(*args, cancel=cancel, progress=progress)


class CellExecutor(Executor):
    """The executor a design study's :func:`workbench.batch.study.run_study` submits its cells
    to: each ``fn(arg)`` (:func:`workbench.batch.run_scenario` of a cell's scenario) runs
    as ``call(fn, arg, cancel=cancel)`` in one of ``workers`` threads.

    With ``EnginePool.call`` the threads only wait for the worker processes (one cell per
    process in flight; the cancel event reaches the engine in the worker and stops its
    run); with :func:`call_here` the runs are in this process (one thread: they share the
    GIL anyway).

    Parameters
    ----------
    call : callable
        :data:`Call`.
    workers : int
        Cells in flight at once (≥ 1).
    cancel : threading.Event
        The study's cancel event, handed to every run.
    """

    def __init__(self, call: Call, workers: int, cancel: threading.Event) -> None:
        self.workers = max(1, int(workers))
        self._call, self._cancel = call, cancel
        self._threads = ThreadPoolExecutor(self.workers, thread_name_prefix="study-cell")

    def submit(self, fn: Callable[..., Any], /, *args: Any, **kwargs: Any) -> Future:
        return self._threads.submit(self._start, fn, args, kwargs)

    def _start(self, fn: Callable[..., Any], args: tuple, kwargs: dict) -> Any:
        if self._cancel.is_set():
            # A queued cell the thread reaches after the cancel (the study's loop notices it
            # up to a poll later): never started, so it costs no run and no worker.
            raise CancelledError
        return self._call(fn, *args, cancel=self._cancel, **kwargs)

    def shutdown(self, wait: bool = True, *, cancel_futures: bool = False) -> None:
        self._threads.shutdown(wait=wait, cancel_futures=cancel_futures)


def run_study(s: study.Study, *, cancel: threading.Event, call: Call = call_here,
              workers: int = 1, progress: Callable[[Any], None] | None = None,
              on_row: Callable[[dict], None] | None = None) -> study.StudyResult:
    """Every cell of the design study ``s`` (and its partners), rows in memory.

    Parameters
    ----------
    cancel : threading.Event
        Set: no new runs, the ones in flight are cancelled, and this returns at once with
        the rows so far (``complete`` False).
    call, workers
        Where the runs go (:class:`CellExecutor`).
    progress, on_row
        As :func:`workbench.batch.study.run_study`: a :class:`workbench.batch.Progress` after
        every row, and every row as it is stored.
    """
    cells = CellExecutor(call, workers, cancel)
    try:
        return study.run_study(s, pool=cells, cancel=cancel, progress=progress, on_row=on_row)
    finally:
        # Runs in flight end on their own (cancelled ones within a step of the engine).
        cells.shutdown(wait=False, cancel_futures=True)
