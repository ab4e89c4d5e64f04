"""Bench group ``batch``: sweep throughput of the batch runner, one study three ways.

``sweep_runs_per_s.1`` and ``sweep_runs_per_s.2``: engine runs per second of the same
study on a local pool of 1 and of 2 processes; ``sweep_runs_per_s.dask2``: on a Dask
``LocalCluster`` of 2 single-thread worker processes on 127.0.0.1, reached through its
scheduler address exactly as ``--scheduler`` does. Each pool is started and warmed (every
worker imported the engine) before its clock starts: the figures are the steady rate of a
sweep, not the start of a pool. Ratios against the 1-process baseline of the same run:
``sweep_speedup.2_vs_1`` (README goal ≥ 1.7) and ``sweep_dask_vs_local.2`` (goal ≥ 0.75).
Each figure is the median of 3 rounds (1 with ``--quick``) over the three ways in turn. A
figure that could not be measured (no ``distributed``, a cluster that did not start, rows
that differ between the ways) is None.
"""

from __future__ import annotations

import statistics
import time
from typing import Any, Callable

from ...batch import jobs as batch
from ...batch.study import Study, run_study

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


def _local_cluster() -> Any:
    from distributed import LocalCluster

    return LocalCluster(n_workers=2, threads_per_worker=1, host="127.0.0.1",
                        # Its HTTP routes on a free loopback port (None: 8787, every
                        # interface, and a warning when another cluster has it).
                        dashboard_address="127.0.0.1:0", processes=True)


def _start(label: str, make: Callable[[], Any], log: Callable[[str], None] | None) -> Any:
    """A warmed pool (every worker has imported the engine), or None when it cannot start."""
    try:
        pool = make()
        pool.warm()
        return pool
    except Exception as exc:  # a figure that could not be measured stays, as None
        if log:
            log(f"{label}: not measured: {type(exc).__name__}: {exc}")
        return None


def run(*, log: Callable[[str], None] | None = None, quick: bool = False
        ) -> dict[str, float | None]:
    study = bench_study(quick)
    repeats = 1 if quick else 3
    cluster = None
    try:
        cluster = _local_cluster()
    except Exception as exc:
        if log:
            log(f"Dask LocalCluster: not measured: {type(exc).__name__}: {exc}")
    ways = {"1": ("local pool, 1 process", lambda: batch.executor(1)),
            "2": ("local pool, 2 processes", lambda: batch.executor(2)),
            "dask2": ("Dask LocalCluster, 2 workers", lambda: batch.executor(
                scheduler=cluster.scheduler_address))}
    if cluster is None:
        del ways["dask2"]
    pools = {k: _start(label, make, log) for k, (label, make) in ways.items()}
    rates: dict[str, list[float]] = {k: [] for k in pools}
    rows: dict[str, list | None] = {}
    try:
        # Rounds over the three ways: the noise of a shared machine spreads over all of them.
        for _ in range(repeats):
            for key, pool in pools.items():
                if pool is None:
                    continue
                start = time.perf_counter()
                result = run_study(study, pool=pool)
                wall = time.perf_counter() - start
                if result.complete:
                    rates[key].append(result.runs / wall)
                    rows[key] = sorted(result.rows, key=lambda r: r["point"])
    finally:
        for pool in pools.values():
            if pool is not None:
                pool.shutdown(wait=True)
        if cluster is not None:
            cluster.close()
    figures: dict[str, float | None] = {}
    for key in ("1", "2", "dask2"):
        values = rates.get(key) or []
        rate = statistics.median(values) if len(values) == repeats else None
        # The same study must give the same rows every way; a way that does not has no rate.
        if rate is not None and key != "1" and rows.get(key) != rows.get("1"):
            if log:
                log(f"{key}: its rows differ from the 1-process pool's: not a rate")
            rate = None
        figures[f"sweep_runs_per_s.{key}"] = rate
        if log and rate is not None:
            log(f"{ways[key][0]}: {rate:.2f} runs/s (median of {repeats} × "
                f"{len(study.points())} runs: {', '.join(f'{v:.2f}' for v in values)})")
    one, two, dask = (figures[f"sweep_runs_per_s.{k}"] for k in ("1", "2", "dask2"))
    figures["sweep_speedup.2_vs_1"] = two / one if one and two else None
    figures["sweep_dask_vs_local.2"] = dask / two if dask and two else None
    if log and figures["sweep_speedup.2_vs_1"] is not None:
        log(f"2 processes / 1: {figures['sweep_speedup.2_vs_1']:.2f}× (goal ≥ {SPEEDUP_GOAL})")
    if log and figures["sweep_dask_vs_local.2"] is not None:
        log(f"Dask / local pool, 2 each: {figures['sweep_dask_vs_local.2']:.2f}× "
            f"(goal ≥ {DASK_GOAL})")
    return figures
