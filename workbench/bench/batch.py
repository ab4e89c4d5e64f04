"""Bench group ``batch``: sweep throughput of the batch runner, one study three ways.

``sweep_runs_per_s.1`` and ``sweep_runs_per_s.2``: engine runs per second of the same
study on a local pool of 1 and of 2 processes; ``sweep_runs_per_s.dask2``: on a Dask
``LocalCluster`` of 2 single-thread worker processes on 127.0.0.1, reached through its
scheduler address exactly as ``--scheduler`` does. Each pool is started and warmed (every
worker imported the engine) before its clock starts: the figures are the steady rate of a
sweep, not the start of a pool. Ratios against the 1-process baseline of the same run:
``sweep_speedup.2_vs_1`` (README goal ≥ 1.7) and ``sweep_dask_vs_local.2`` (goal ≥ 0.75).
A figure that could not be measured (no ``distributed``, a cluster that did not start, rows
that differ between the ways) is None.
"""

from __future__ import annotations

import time
from typing import Any, Callable

from .. import batch
from ..study import Study, run_study

SPEEDUP_GOAL = 1.7
DASK_GOAL = 0.75


def bench_study(quick: bool = False) -> Study:
    """A-MPC on the appendage bi-rotor (runs of about 0.1–0.4 s each) over tilt × mass ×
    preset: 24 points (12 with ``quick``), no partner."""
    tilts = [5.0, 15.0, 30.0] if quick else [5.0, 15.0, 30.0, 45.0]
    masses = [0.5, 0.75] if quick else [0.5, 0.75, 1.0]
    return Study.from_dict({
        "base": {"model": "birotor_appendage", "controller": "ampc", "duration": 10.0,
                 "reference": {"x": 1.0}},
        "grid": {"initial.theta1": tilts, "params.m": masses,
                 "preset": ["thesis", "consistent"]},
        "study": {"name": "bench"}}, source="bench")


def _rate(study: Study, make: Callable[[], Any], log: Callable[[str], None] | None,
          label: str) -> tuple[float | None, list[dict] | None]:
    """Runs per second of the study on a warmed pool, and its rows (None: not measured)."""
    pool = None
    try:
        pool = make()
        pool.warm()
        start = time.perf_counter()
        result = run_study(study, pool=pool)
        wall = time.perf_counter() - start
    except Exception as exc:  # a figure that could not be measured stays, as None
        if log:
            log(f"{label}: not measured: {type(exc).__name__}: {exc}")
        return None, None
    finally:
        if pool is not None:
            pool.shutdown(wait=True)
    if not result.complete:
        return None, None
    rate = result.runs / wall
    if log:
        log(f"{label}: {result.runs} runs in {wall:.2f} s = {rate:.2f} runs/s "
            f"({pool.describe()})")
    return rate, sorted(result.rows, key=lambda r: r["point"])


def _local_cluster() -> Any:
    from distributed import LocalCluster

    return LocalCluster(n_workers=2, threads_per_worker=1, host="127.0.0.1",
                        dashboard_address=None, processes=True)


def run(*, log: Callable[[str], None] | None = None, quick: bool = False
        ) -> dict[str, float | None]:
    study = bench_study(quick)
    one, rows1 = _rate(study, lambda: batch.executor(1), log, "local pool, 1 process")
    two, rows2 = _rate(study, lambda: batch.executor(2), log, "local pool, 2 processes")
    dask = rows_dask = None
    cluster = None
    try:
        cluster = _local_cluster()
    except Exception as exc:
        if log:
            log(f"Dask LocalCluster: not measured: {type(exc).__name__}: {exc}")
    if cluster is not None:
        try:
            dask, rows_dask = _rate(study, lambda: batch.executor(
                scheduler=cluster.scheduler_address), log, "Dask LocalCluster, 2 workers")
        finally:
            cluster.close()
    # The same study must give the same rows every way; a way that does not is not a rate.
    if rows2 is not None and rows2 != rows1:
        two = None
    if rows_dask is not None and rows_dask != rows1:
        dask = None
    if log and (rows1 is None or rows2 != rows1 or rows_dask != rows1):
        log("rows differ between the ways (or were not measured): those rates are null")
    speedup = two / one if one and two else None
    versus = dask / two if dask and two else None
    if log and speedup is not None:
        log(f"2 processes / 1: {speedup:.2f}× (goal ≥ {SPEEDUP_GOAL})")
    if log and versus is not None:
        log(f"Dask / local pool, 2 each: {versus:.2f}× (goal ≥ {DASK_GOAL})")
    return {"sweep_runs_per_s.1": one, "sweep_runs_per_s.2": two,
            "sweep_runs_per_s.dask2": dask, "sweep_speedup.2_vs_1": speedup,
            "sweep_dask_vs_local.2": versus}
