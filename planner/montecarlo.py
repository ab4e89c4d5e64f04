"""Monte Carlo batches: many independent flights through a replaceable executor.

Any ``concurrent.futures.Executor`` works — the workbench's process pool
(``workbench.engine.pool``), a thread pool, or for a cluster e.g.
``distributed.Client(...).get_executor()`` — because each case is a plain dict handed to
a top-level (picklable) function. The caller makes the executor and shuts it down; the
planner starts no processes of its own.
"""

from __future__ import annotations

import threading
from concurrent.futures import Executor, as_completed
from typing import Any, Callable, Iterable, Sequence


def run_batch(task: Callable[[dict], dict], cases: Sequence[dict], *,
              executor: Executor | None = None,
              cancel: threading.Event | None = None,
              progress: Callable[[int, int], None] | None = None) -> list[dict]:
    """``task(case)`` for every case, in case order.

    Parameters
    ----------
    executor
        Used as given (and not shut down); without one the cases run in this process, one
        after the other.
    cancel
        Set it to stop submitting and drop pending cases; the finished ones are returned.
    progress
        Called with (done, total) after every finished case.
    """
    total = len(cases)
    results: list[dict | None] = [None] * total
    if executor is None:
        for i, case in enumerate(cases):
            if cancel is not None and cancel.is_set():
                break
            results[i] = task(case)
            if progress:
                progress(i + 1, total)
        return [r for r in results if r is not None]
    futures = {executor.submit(task, case): i for i, case in enumerate(cases)}
    done = 0
    try:
        for fut in as_completed(futures):
            results[futures[fut]] = fut.result()
            done += 1
            if progress:
                progress(done, total)
            if cancel is not None and cancel.is_set():
                break
    finally:  # cancelled, or a case raised: what has not started does not start
        for f in futures:
            f.cancel()
    return [r for r in results if r is not None]


def summarize(results: Iterable[dict], key: str) -> list[dict[str, Any]]:
    """Per value of ``key`` (e.g. the initial body angle): rates and means.

    Each result needs ``status`` and may have ``violations`` (count), ``max_violation_m``,
    ``time_to_goal_s`` and ``goal_region_time_s`` (when it first came near the goal, None if
    never; the rows then have ``goal_region_rate`` and ``goal_region_time_mean_s``).
    """
    groups: dict[Any, list[dict]] = {}
    for r in results:
        groups.setdefault(r[key], []).append(r)
    rows = []
    for value in sorted(groups):
        rs = groups[value]
        n = len(rs)
        times = [r["time_to_goal_s"] for r in rs if r.get("time_to_goal_s") is not None]
        rows.append({
            key: value,
            "runs": n,
            "success_rate": sum(r["status"] == "reached" for r in rs) / n,
            "collision_rate": sum(r["status"] == "collision" for r in rs) / n,
            "timeout_rate": sum(r["status"] == "timeout" for r in rs) / n,
            "other_failure_rate": sum(r["status"] not in ("reached", "collision", "timeout")
                                      for r in rs) / n,
            "violation_rate": sum(r.get("violations", 0) > 0 for r in rs) / n,
            "violations_mean": sum(r.get("violations", 0) for r in rs) / n,
            "violation_depth_max_m": max((r.get("max_violation_m", 0.0) for r in rs), default=0.0),
            "violations_in_first_node_share": _first_node_share(rs),
            "time_to_goal_mean_s": sum(times) / len(times) if times else None,
        })
        if any("goal_region_time_s" in r for r in rs):
            near = [r["goal_region_time_s"] for r in rs if r.get("goal_region_time_s") is not None]
            rows[-1]["goal_region_rate"] = len(near) / n
            rows[-1]["goal_region_time_mean_s"] = sum(near) / len(near) if near else None
    return rows


def _first_node_share(rs: list[dict]) -> float | None:
    total = sum(r.get("violations", 0) for r in rs)
    if not total:
        return None
    return sum(r.get("violations_first_node", 0) for r in rs) / total
