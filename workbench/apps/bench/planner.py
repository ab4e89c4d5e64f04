"""``workbench bench`` group "planner": graph builds, flights, Monte Carlo throughput.

Planar keys: ``planner_graph_ms.<map>`` (Algorithm 1, median over seeds), ``planner_nodes``,
``planner_flight_s/rtf.thesis``, ``montecarlo_*``. 3-D keys (thesis-notes §14.6), per shipped
3-D map: ``planner3d_graph_ms.<map>`` (Algorithm 1 + overlap graph + Dijkstra, median over
seeds; goal ≤ 500 ms), ``planner3d_nodes.<map>``, ``planner3d_flight_rtf.<map>`` (simulated
over wall time of the whole ``planning.fly`` with the default quadrotor_appendage, planning
included; goal ≥ 5).
"""

from __future__ import annotations

import statistics
import time
from typing import Callable

import planner

from ...engine import planning
from ...engine.pool import process_pool

GRAPH_3D_MS_GOAL = 500.0
FLIGHT_3D_RTF_GOAL = 5.0


def _warm(_: int) -> None:
    """Import the engine in a worker and fly once, so timing starts warm."""
    planning.fly("thesis", seed=0, time_limit=0.5)


def _graphs(out: dict[str, float], log, quick: bool) -> None:
    """Algorithm 1 on every planar map, median over seeds."""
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


def _graphs_3d(out: dict[str, float], log, quick: bool) -> None:
    """Cover + graph + Dijkstra on every 3-D map, median over seeds."""
    for name in planner.list_maps(3):
        omap = planner.load_map(name)
        times, nodes, found = [], [], 0
        for seed in range(3 if quick else 10):
            start = time.perf_counter()
            cover = planner.build_cover(omap, seed=seed)
            plan = planner.plan_path(cover)
            times.append(time.perf_counter() - start)
            nodes.append(len(cover.nodes))
            found += plan.found
        ms = out[f"planner3d_graph_ms.{name}"] = statistics.median(times) * 1e3
        out[f"planner3d_nodes.{name}"] = statistics.median(nodes)
        if log:
            log(f"3-D graph {name:<14} {ms:7.1f} ms median (goal ≤ {GRAPH_3D_MS_GOAL:g}: "
                f"{'met' if ms <= GRAPH_3D_MS_GOAL else 'MISSED'}), "
                f"{out[f'planner3d_nodes.{name}']:.0f} nodes, a path for {found} of "
                f"{len(times)} seeds")


def _flights_3d(out: dict[str, float], log) -> None:
    """One flight per 3-D map with the default quadrotor_appendage, planning included."""
    for name in planner.list_maps(3):
        start = time.perf_counter()
        result = planning.fly(name, seed=0)
        wall = time.perf_counter() - start
        f = result.flight
        rtf = out[f"planner3d_flight_rtf.{name}"] = float(f.t[-1]) / wall
        if log:
            log(f"3-D flight {name:<13} {result.model.name}: {f.status}, {f.t[-1]:.1f} s "
                f"flown in {wall:.2f} s wall ({rtf:.1f}× real time, goal ≥ "
                f"{FLIGHT_3D_RTF_GOAL:g}: {'met' if rtf >= FLIGHT_3D_RTF_GOAL else 'MISSED'}), "
                f"{len(f.violations)} violations, step {f.stats['step_ms_median']:.2f} ms "
                f"median / {f.stats['step_ms_max']:.1f} ms max")


def _monte_carlo(out: dict[str, float], log, quick: bool) -> None:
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


def run(*, log: Callable[[str], None] | None = None, quick: bool = False) -> dict[str, float]:
    out: dict[str, float] = {}
    _graphs(out, log, quick)
    start = time.perf_counter()
    flight = planning.fly("thesis", seed=0)
    wall = time.perf_counter() - start
    out["planner_flight_s.thesis"] = wall
    out["planner_flight_rtf.thesis"] = float(flight.flight.t[-1]) / wall
    if log:
        log(f"flight on thesis map: {flight.status}, {flight.flight.t[-1]:.1f} s flown in "
            f"{wall:.2f} s wall ({out['planner_flight_rtf.thesis']:.1f}× real time)")
    _graphs_3d(out, log, quick)
    _flights_3d(out, log)
    _monte_carlo(out, log, quick)
    return out
