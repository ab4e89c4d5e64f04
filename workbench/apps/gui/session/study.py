"""The design study's side of a session (:class:`StudyPart`): a study of the settings over
the current scenario runs in a worker of its own (so the vehicle view stays live), its cells
in the server's engine processes when there are some (:func:`..jobs.run_study`); the heatmap
is redrawn as rows arrive, a cancel keeps the cells done, and one cell loads into the vehicle
view beside its partner."""

from __future__ import annotations

import copy
import threading
import time
from typing import Any, Mapping

from models import ConfigError

from ....batch import jobs as batch
from ....batch.study import benefit_verdict
from .. import jobs
from ..protocol import StudyView
from ..settings import Settings
from ..settings.study import axis_label, design_study, map_metric, study_metrics
from ..settings.study_record import StudyRecord, slim_row
from ..worker import Worker
from .base import SessionBase, describe_error

STUDY_DRAW_S = 0.5
"""A running design study's heatmap is redrawn at most this often (each draw sends the
whole figure)."""


class StudyPart(SessionBase):
    """The design study: run, cancel, redraw, load a cell (uses the playback's scene
    switch to show a loaded cell)."""

    def __init__(self, **kw: Any) -> None:
        super().__init__(**kw)
        self.study: StudyRecord | None = None
        """The last design study: complete, or cancelled with the cells it finished."""
        self._study_partial: StudyRecord | None = None
        """The running study's record (kept by a user's cancel)."""
        self.study_worker = Worker(f"workbench-{self.name}-study", on_error=self._study_failed,
                                   on_finished=self._study_finished,
                                   debounce_s=self.debounce_s)

    def study_request(self) -> None:
        """Run the design study of the settings over the current scenario in the study
        worker (newest request wins: a running study is cancelled, its cells in flight
        too)."""
        with self.lock:
            options = copy.deepcopy(self.settings.study)
            base = self.settings.scenario_copy()
        self.study_worker.submit("study", lambda cancel: self._study_job(base, options, cancel),
                                 self._deliver_study)

    def cancel_study(self) -> None:
        """Cancel a pending or running design study; the cells it finished are kept."""
        self.study_worker.cancel("study")

    def _study_view(self, record: StudyRecord | None = None, *,
                    running: bool = False) -> StudyView | None:
        record = record if record is not None else self.study
        if record is None:
            return None
        snapshot = copy.copy(record)
        snapshot.rows = list(record.rows)  # drawn while the study thread appends rows
        # the settings' metric is the current vehicle's; a kept study of another one is
        # drawn in its own vehicle's counterpart (θ ↔ θ1), not as a grid of "—"
        metric = map_metric(self.settings.study["metric"], self.settings.model, record.model)
        return StudyView(snapshot, metric, running)

    def redraw_study(self) -> None:
        """Draw the kept study in the metric the settings now choose (milliseconds: no
        re-run, so here in the caller's thread)."""
        with self.lock:
            if self.study is not None and self._study_partial is None:
                self.panels.show_study(self._study_view())

    def _study_job(self, base: dict, options: dict, cancel: threading.Event
                   ) -> StudyRecord | None:
        """Build the study (every cell's scenario checked: a value the engine refuses is a
        message naming ``study.<axis>``), draw its empty grid, run it (:func:`.jobs.
        run_study`), redrawing as rows arrive."""
        self._study_partial = None
        s = design_study(base, options)
        axes = tuple(options["axes"])
        record = StudyRecord(axes, {a: list(options["values"][a]) for a in axes}, base, [], s,
                             complete=False)
        metrics = study_metrics(record.model)
        drawn = [0.0]

        def on_row(row: dict) -> None:
            record.rows.append(slim_row(row, metrics))

        def progress(p: batch.Progress) -> None:
            if cancel.is_set():
                return  # a newer study or a cancel: this one's picture is stale
            with self.lock:
                self.panels.show_study_progress(p.done / max(p.total, 1),
                                                f"{p.line('cells')}")
                now = time.perf_counter()
                if p.done and now - drawn[0] >= STUDY_DRAW_S:
                    drawn[0] = now
                    self.panels.show_study(self._study_view(record, running=True))

        with self.lock:
            if cancel.is_set():
                return None
            self._study_partial = record
            self.panels.show_study(self._study_view(record, running=True))
            self.panels.show_study_progress(0.0, f"0/{record.cells} cells, starting…")
        pool = self.engine_pool
        out = jobs.run_study(s, cancel=cancel, progress=progress, on_row=on_row,
                             call=jobs.call_here if pool is None else pool.call,
                             workers=1 if pool is None else pool.processes)
        record.complete, record.runs, record.wall_time_s = out.complete, out.runs, \
            out.wall_time_s
        return record

    def _deliver_study(self, record: StudyRecord | None) -> None:
        if record is None:
            return
        with self.lock:
            self.study, self._study_partial = record, None
            self.panels.show_study_progress(None)
            self.panels.show_study(self._study_view())
            metric = self.settings.study["metric"]
            ratios = [r.get(f"benefit.{metric}") for r in record.rows]
            helps = [benefit_verdict(v) for v in ratios].count("helps")
            self.show_message(f"design study: {len(record.rows)} cells, {record.runs} runs in "
                              f"{record.wall_time_s:.1f} s; the appendage helps in {helps} "
                              f"({metric})")
        if self._on_saved is not None:
            self._on_saved(self)

    def _study_finished(self, kind: str, cancelled: bool, idle: bool) -> None:
        """After a study job: a cancel by the user (nothing newer pending) keeps the cells
        the study finished, and the study says so; a newer study draws itself."""
        if not cancelled or not idle or self._closed:
            return
        with self.lock:
            partial, self._study_partial = self._study_partial, None
            self.panels.show_study_progress(None)
            if partial is not None and partial.rows:
                partial.complete = False
                self.study = partial
                self.show_message(f"design study cancelled: {len(partial.rows)} of "
                                  f"{partial.cells} cells kept")
            else:
                kept = " (the last study is kept)" if self.study is not None else ""
                self.show_message(f"design study cancelled{kept}")
            self.panels.show_study(self._study_view())
        if partial is not None and partial.rows and self._on_saved is not None:
            self._on_saved(self)  # the kept cells are what a reload brings back

    def _study_failed(self, kind: str, exc: BaseException) -> None:
        self._log_failure("design study", exc)
        with self.lock:
            self._study_partial = None
            self.panels.show_study_progress(None)
            kept = " (the last design study is kept)" if self.study is not None else ""
            self.show_message(describe_error(exc) + kept, level="error")
            self.panels.show_study(self._study_view())

    def load_study_cell(self, values: Mapping[str, Any]) -> bool:
        """Load one cell of the kept study, {axis: value} of both axes, into the vehicle
        view: the session's scenario becomes the cell's (the study's base with its values)
        and compare is switched on, so the run flies it beside the very partner its ratio
        was computed against (:func:`~..settings.vehicle.comparison_scenario`)."""
        with self.lock:
            record = self.study
            if self._study_partial is not None:
                # the picker shows the running study's cells, not those of self.study
                self.show_message("a design study is running: load a cell when it has "
                                  "finished (or Cancel design study)", level="warning")
                return False
            if record is None:
                self.show_message("no design study yet: press Run design study",
                                  level="error")
                return False
            try:
                scenario = record.cell_scenario(values)
            except ConfigError as exc:
                self.show_message(describe_error(exc), level="error")
                return False
        where = ", ".join(axis_label(a, float(values[a])) for a in record.axes)

        def mutate(s: Settings) -> None:
            s.load_scenario(scenario)
            s.compare = True
        if not self.change(mutate, resync=True, notice=f"loaded design-study cell {where}"
                           " with its conventional partner"):
            return False
        with self.lock:
            self.show_message(f"loaded design-study cell {where}; running it and its "
                              "partner…")
            if self.view_mode != "vehicle":
                self.set_view("vehicle")
        return True


    def adopt_study(self, record: StudyRecord) -> None:
        """Keep ``record`` (an imported study) and draw it, with the lock held; a study
        still running is not the one imported: stop it, keep no part of it."""
        self._study_partial = None
        self.study_worker.cancel("study")
        self.study = record
        self.panels.show_study(self._study_view())
