"""Running a study: every grid point without a row (and its partner, once per distinct
partner) through the batch runner (:mod:`workbench.batch.jobs`), each row made and stored as
its runs finish.
"""

from __future__ import annotations

import json
import threading
import time
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Callable, Mapping

from .. import jobs as batch
from .benefit import benefits
from .report import heatmap_figure, json_safe, metric_column, summary_table
from .spec import Point, Study
from .store import MemoryStore, ResultStore


# -- rows ------------------------------------------------------------------------------------
def flatten(result: Mapping[str, Any], prefix: str = "") -> dict[str, Any]:
    """``<prefix>status``, ``<prefix>reason``, ``<prefix><state>.<metric>`` and
    ``<prefix>summary.<key>`` of a result (the values of its JSON)."""
    return {f"{prefix}status": result["status"], f"{prefix}reason": result["reason"],
            **batch.flat_values(result, prefix=prefix)}


def make_row(study: Study, point: Point, ours: Mapping[str, Any],
             partner: Mapping[str, Any] | None) -> dict[str, Any]:
    """The row of one grid point (column order: point, grid keys, ours, partner, benefit)."""
    row: dict[str, Any] = {"point": study.point_key(point)}
    for key, value in zip(study.grid, point):
        row[key] = json.dumps(value) if isinstance(value, list) else value
    row.update(flatten(ours))
    if partner is not None:
        row.update(flatten(partner, "partner."))
        row.update(benefits(ours, partner, study.scenario(point).get("model",
                                                                      "birotor_appendage")))
    return row


# -- running ---------------------------------------------------------------------------------
@dataclass
class StudyResult:
    """What a study run left: every row (this session's and earlier ones'), and counts."""

    study: Study
    rows: list[dict[str, Any]]
    new_rows: int
    runs: int
    """Engine runs this session (partners shared by several points count once)."""
    wall_time_s: float
    complete: bool
    folder: Path | None = None

    @property
    def statuses(self) -> dict[str, int]:
        out: dict[str, int] = {}
        for r in self.rows:
            out[r["status"]] = out.get(r["status"], 0) + 1
        return out

    def to_dict(self) -> dict[str, Any]:
        """The outcome as JSON-ready data (``sweep --json``): counts, files, and the
        summary tables (an infinite ratio is the string ``"inf"``)."""
        return {
            "study": self.study.name, "source": self.study.source,
            "out": None if self.folder is None else str(self.folder),
            "points": len(self.study.points()), "rows": len(self.rows),
            "new_rows": self.new_rows, "runs": self.runs, "wall_time_s": self.wall_time_s,
            "complete": self.complete, "statuses": self.statuses,
            "partner": self.study.partner,
            "summary": {metric_column(self.study, m): json_safe(
                summary_table(self.study, self.rows, m)) for m in self.study.metrics},
        }

    def figure(self, metric: str | None = None, axes: tuple[str, str] | None = None):
        """The heatmap figure of one metric (:func:`heatmap_figure`)."""
        return heatmap_figure(self.study, self.rows, metric or self.study.metrics[0], axes)


def run_study(study: Study, *, out: str | Path | None = None, resume: bool = False,
              pool: Any = None, processes: int | None = None, scheduler: str | None = None,
              cancel: threading.Event | None = None,
              progress: Callable[[batch.Progress], None] | None = None,
              on_row: Callable[[dict[str, Any]], None] | None = None,
              log: Callable[[str], None] | None = None) -> StudyResult:
    """Run every grid point without a row (and its partner) and store the rows.

    Parameters
    ----------
    out : path, optional
        Folder for ``results.sqlite`` and ``results.csv``; None keeps the rows in memory.
    resume : bool
        Complete the rows already in ``out`` (without it, a folder with rows is refused).
    pool : Executor, optional
        Used as given (the GUI's long-lived workers); otherwise one is made from
        ``processes`` / ``scheduler`` (:func:`batch.executor`) and shut down at the end
        (at once on KeyboardInterrupt: running jobs are ended).
    cancel : threading.Event, optional
        Stop: no new runs, queued ones dropped; the finished rows are kept and returned.
    progress : callable, optional
        Called with a :class:`batch.Progress` of the rows after every row.
    on_row : callable, optional
        Called with every new row as it is stored.
    log : callable, optional
        Told (one line) how many points run, and where.
    """
    store: MemoryStore = ResultStore(out, study, resume=resume) if out is not None \
        else MemoryStore()
    own_pool = pool is None
    try:
        todo = len(study.points()) - len(store.done_points())
        if own_pool:  # nothing to run (a finished sweep resumed): no pool to start
            pool = batch.executor(processes, scheduler) if todo else batch.executor(0)
        if log:
            log(f"{todo} points to run ({len(study.points()) - todo} have their row) on "
                f"{getattr(pool, 'describe', lambda: type(pool).__name__)()}")
        return _run_points(study, store, pool, cancel, progress, on_row,
                    Path(out) if out is not None else None)
    except BaseException:
        if own_pool and pool is not None:
            pool.stop_now()
            pool = None
        raise
    finally:
        if own_pool and pool is not None:
            pool.shutdown(wait=True)
        store.close()


def _run_points(study: Study, store: MemoryStore, pool: Any, cancel: threading.Event | None,
                progress: Callable[[batch.Progress], None] | None,
                on_row: Callable[[dict[str, Any]], None] | None,
                folder: Path | None) -> StudyResult:
    """Fly the points of ``study`` without a row in ``store`` (their partners first, each
    distinct one once) and store each row once both its runs are in."""
    start = time.perf_counter()
    points = study.points()
    done = store.done_points()
    todo = [p for p in points if study.point_key(p) not in done]
    by_key = {study.point_key(p): p for p in todo}
    partners = store.partner_results() if study.partner else {}
    waiting: dict[str, list[str]] = {}  # partner key → points whose own run is done
    ours_results: dict[str, dict[str, Any]] = {}
    submitted: set[str] = set()
    total, finished, new_rows, runs = len(points), len(points) - len(todo), 0, 0

    def jobs():
        for p in todo:
            key = study.point_key(p)
            if study.partner:
                pkey = study.partner_key(p)
                if pkey not in partners and pkey not in submitted:
                    submitted.add(pkey)
                    yield ("partner", pkey), study.partner_scenario(p)
            yield ("ours", key), study.scenario(p)

    def write(key: str, ours: dict[str, Any], partner: dict[str, Any] | None) -> None:
        nonlocal finished, new_rows
        row = make_row(study, by_key[key], ours, partner)
        store.write_row(row)
        finished += 1
        new_rows += 1
        if on_row:
            on_row(row)
        if progress:
            progress(batch.Progress.measure(finished, total, start, new_rows))

    if progress:
        progress(batch.Progress.measure(finished, total, start, 0))
    for outcome in batch.run_jobs(batch.run_scenario, jobs(), pool, cancel=cancel):
        kind, key = outcome.key
        result = outcome.value if outcome.error is None else {
            "status": "error", "reason": outcome.error, "metrics": {}, "summary": {}}
        if (cancel is not None and cancel.is_set()) or result.get("status") == "cancelled":
            break  # a run the cancel stopped is no result: its point stays for --resume
        runs += 1
        if kind == "partner":
            store.save_partner(key, result)
            partners[key] = result
            for pkey in waiting.pop(key, []):
                write(pkey, ours_results.pop(pkey), result)
        elif not study.partner:
            write(key, result, None)
        else:
            pkey = study.partner_key(by_key[key])
            if pkey in partners:
                write(key, result, partners[pkey])
            else:
                ours_results[key] = result
                waiting.setdefault(pkey, []).append(key)
    return StudyResult(study, store.rows(), new_rows, runs, time.perf_counter() - start,
                       finished == total, folder)
