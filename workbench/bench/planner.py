"""``workbench bench`` group "planner": graph builds, a flight, Monte Carlo throughput."""

from __future__ import annotations

import statistics
import time
from typing import Callable

import planner
from planner.montecarlo import process_pool

from .. import planning


def _warm(_: int) -> None:
    """Import the engine in a worker and fly once, so timing starts warm."""
    planning.fly("thesis", seed=0, time_limit=0.5)


def run(*, log: Callable[[str], None] | None = None, quick: bool = False) -> dict[str, float]:
    out: dict[str, float] = {}
    for name in planner.list_maps():
        omap = planner.load_map(name)
        times, nodes = [], []
        for seed in range(3 if quick else 10):
            start = time.perf_counter()
            cover = planner.build_cover(omap, seed=seed)
            times.append(time.perf_counter() - start)
            nodes.append(len(cover.nodes))
        out[f"planner_graph_ms.{name}"] = statistics.median(times) * 1e3
        out[f"planner_nodes.{name}"] = statistics.median(nodes)
        if log:
            log(f"graph {name:<16} {out[f'planner_graph_ms.{name}']:7.1f} ms median, "
                f"{out[f'planner_nodes.{name}']:.0f} nodes (seeds 0–{len(times) - 1})")
    start = time.perf_counter()
    flight = planning.fly("thesis", seed=0)
    wall = time.perf_counter() - start
    out["planner_flight_s.thesis"] = wall
    out["planner_flight_rtf.thesis"] = float(flight.flight.t[-1]) / wall
    if log:
        log(f"flight on thesis map: {flight.status}, {flight.flight.t[-1]:.1f} s flown in "
            f"{wall:.2f} s wall ({out['planner_flight_rtf.thesis']:.1f}× real time)")
    runs = 2 if quick else 8
    angles = (0.0, 15.0, 30.0)
    # Throughput, not start-up: the pool's workers are started and warmed (imports, one
    # short flight) before the clock runs; the start-up is reported on its own.
    start = time.perf_counter()
    pool = process_pool(2)
    list(pool.map(_warm, range(2)))
    out["montecarlo_pool_startup_s"] = time.perf_counter() - start
    try:
        for processes in (1, 2):
            start = time.perf_counter()
            summary = planning.monte_carlo("thesis", runs=runs, initial_angles_deg=angles,
                                           executor=pool if processes == 2 else None,
                                           time_limit=30.0)
            wall = time.perf_counter() - start
            out[f"montecarlo_runs_per_s.{processes}"] = len(summary["runs"]) / wall
            if log:
                log(f"Monte Carlo, {processes} process(es): {len(summary['runs'])} runs in "
                    f"{wall:.1f} s = {out[f'montecarlo_runs_per_s.{processes}']:.2f} runs/s")
    finally:
        pool.shutdown()
    if log:
        log(f"process pool start-up (2 workers, not counted above): "
            f"{out['montecarlo_pool_startup_s']:.1f} s")
    out["montecarlo_speedup_2_vs_1"] = (out["montecarlo_runs_per_s.2"]
                                        / out["montecarlo_runs_per_s.1"])
    if log:
        log(f"Monte Carlo speed-up with 2 processes: {out['montecarlo_speedup_2_vs_1']:.2f}×")
    return out
