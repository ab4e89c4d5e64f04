"""The vehicle view's runs (:class:`ResultsPart`): a change of settings re-runs the engine
(and the comparison vehicle) in the owner thread, newest request first; the outcome becomes
the last good result or a failed run beside it, the plots, the metrics, the scene's runs and
the status line.

A run that is "ok" but exceeded a bound of the vehicle's envelope says which
(:func:`workbench.engine.exceeded`).
"""

from __future__ import annotations

import collections
import threading
import time
from dataclasses import dataclass
from typing import Any, Callable

from models import ConfigError

from ....engine import closed_loop as engine
from ....engine.scenario import Scenario
from ..protocol import ResultsView
from ..scene import track_from_result
from ..settings.vehicle import comparison_scenario
from .base import SessionBase, describe_error


@dataclass
class RunOutcome:
    """What one "run" job produced (in the owner thread)."""

    main: engine.Result
    partner: engine.Result | None
    partner_error: str = ""
    changed_at: float = 0.0
    notice: tuple[str, str] = ("", "info")
    """(text, level) from the change that asked for this run (a clipped value, a loaded
    preset): shown with the run's outcome instead of being overwritten by it."""


class ResultsPart(SessionBase):
    """Engine runs and their results (uses the playback to replay each new run)."""

    def __init__(self, **kw: Any) -> None:
        super().__init__(**kw)
        self.runs_done = 0
        self.latencies_ms: collections.deque[float] = collections.deque(maxlen=1000)
        """ms from a change to its run's results being drawn (the bench reads them)."""

    def request_run(self) -> None:
        """Re-run the engine on the current settings (newest request wins)."""
        with self.lock:
            main = self.settings.scenario_copy()
            compare = self.settings.compare
            notice, self._notice = self._notice, ("", "info")
        partner = (lambda: comparison_scenario(main)) if compare else None
        changed_at = time.perf_counter()
        self.worker.submit("run", lambda cancel: self._compute(main, partner, cancel,
                                                               changed_at, notice),
                           self._deliver_run)

    def _compute(self, main: dict, partner: Callable[[], dict] | None,
                 cancel: threading.Event, changed_at: float,
                 notice: tuple[str, str] = ("", "info")) -> RunOutcome:
        run = engine.run if self.engine_pool is None else self.engine_pool.run
        scn = Scenario.from_dict(main)
        share = 0.5 if partner is not None else 1.0
        progress = self.panels.progress_reporter(scale=share)
        result = run(scn, cancel=cancel, progress=progress)
        other, error = None, ""
        if partner is not None and not cancel.is_set():
            try:
                progress = self.panels.progress_reporter(scale=share, offset=share)
                other = run(Scenario.from_dict(partner()), cancel=cancel, progress=progress)
            except (ConfigError, ImportError) as exc:
                error = describe_error(exc)
        return RunOutcome(result, other, error, changed_at, notice)

    def _deliver_run(self, out: RunOutcome) -> None:
        with self.lock:
            self.panels.set_progress(None)
            if out.main.status == "cancelled":
                return
            if out.main.status == "ok":
                self.result, self.failed = out.main, None
                self.partner = out.partner if out.partner and out.partner.status == "ok" else None
            else:
                self.failed = out.main
            text, level, notify = self._run_message(out)
            self.show_message(text, level=level, notify=notify)
            self.runs_done += 1
            self._show_results()
            self.latencies_ms.append((time.perf_counter() - out.changed_at) * 1e3)
            if self.view.set_runs(self.tracks()):  # another vehicle: frame it
                self._frame_vehicles()
            self.playback.time = 0.0
            self._sync_playback()
            self.show_frame()
        if self._on_saved is not None and out.main.status == "ok":
            self._on_saved(self)

    def _frame_vehicles(self) -> None:
        """Aim this browser's camera at the vehicles shown (in the vehicle view)."""
        if self.client is not None and self.view_mode == "vehicle":
            self.view.aim_camera(self.client.camera, "vehicle")

    def _run_message(self, out: RunOutcome) -> tuple[str, str, bool]:
        """(text, level, notify) a delivered run shows: its failure, a comparison
        vehicle's, the change's notice, or "ok"; an ok run that exceeded a bound of the
        vehicle's envelope says which (a warning in the status line, no notification:
        while a slider is dragged through such weights every run would pop one up)."""
        main = out.main
        if main.status != "ok":
            if self._failed_elsewhere():
                kept = (f"; shown for {main.model.title} alone (the last good result, of "
                        f"{self.result.model.title}, is kept for export)")
            else:
                kept = "; the last good result is kept" if self.result else ""
            return f"{main.status}: {main.reason}{kept}", "error", True
        if out.partner is not None and out.partner.status != "ok":
            text, level = (f"comparison vehicle: {out.partner.status}: {out.partner.reason}",
                           "warning")
        elif out.partner_error:
            text, level = f"comparison vehicle: {out.partner_error}", "warning"
        elif out.notice[0]:
            text, level = (f"{out.notice[0]} (run: ok, {main.wall_time * 1e3:.0f} ms)",
                           out.notice[1])
        else:
            text, level = (f"{main.model.title}, {main.scenario.controller}: ok "
                           f"({main.wall_time * 1e3:.0f} ms)"), "info"
        notify = level != "info"
        over = _bounds_exceeded(main, self.partner)
        if over:
            text, level = f"{text}; {over}", "warning" if level == "info" else level
        return text, level, notify

    def _failed_elsewhere(self) -> bool:
        """A failed newer run of another vehicle than the last good result (the model was
        switched): it is shown alone, never in one grid or scene with the other vehicle."""
        return (self.failed is not None and self.result is not None
                and self.failed.model.name != self.result.model.name)

    def results(self) -> tuple[list[engine.Result], list[str]]:
        """What the plots show: the last good run, its comparison, a failed newer run; a
        failed run of another vehicle alone, in that vehicle's layout."""
        if self._failed_elsewhere():
            return [self.failed], [f"{self.failed.status} (not kept)"]
        out, labels = [], []
        if self.result is not None:
            out.append(self.result)
            labels.append(_vehicle_label(self.result))
        if self.partner is not None:
            out.append(self.partner)
            labels.append(_vehicle_label(self.partner))
        if self.failed is not None:
            out.append(self.failed)
            labels.append(f"{self.failed.status} (not kept)")
        return out, labels

    def tracks(self) -> list[tuple[Any, str, bool]]:
        """(track, label, is the comparison vehicle) of every run the scene shows."""
        if self._failed_elsewhere():  # the new vehicle, as far as it flew
            return [(track_from_result(self.failed), _vehicle_label(self.failed), False)]
        out = []
        for r, partner in ((self.result or self.failed, False), (self.partner, True)):
            if r is not None:
                out.append((track_from_result(r), _vehicle_label(r), partner))
        return out

    def _show_results(self) -> None:
        shown, labels = self.results()
        if shown:
            self.panels.show_results(ResultsView(shown, labels, self.settings.signals,
                                                 self.runs_done))

    # -- redraw without re-running (signal selection) ---------------------------------
    def redraw(self) -> None:
        self.worker.submit("plot", lambda cancel: None, lambda _: self._redraw())

    def _redraw(self) -> None:
        with self.lock:
            self._show_results()


def _bounds_exceeded(main: engine.Result, partner: engine.Result | None) -> str:
    """"bounds exceeded: theta2 by 19°, …" for an ok run (and its comparison vehicle)
    beyond the vehicle's envelope, else ""."""
    parts = []
    over = engine.exceeded(main)
    if over:
        parts.append("bounds exceeded: " + ", ".join(over))
    over = engine.exceeded(partner) if partner is not None else []
    if over:
        parts.append("comparison vehicle's bounds exceeded: " + ", ".join(over))
    return "; ".join(parts)


def _vehicle_label(result: engine.Result) -> str:
    app = "w/ appendage" if result.model.spec.appendage_states else "w/o appendage"
    return result.scenario.name or f"{result.model.name} ({app})"
