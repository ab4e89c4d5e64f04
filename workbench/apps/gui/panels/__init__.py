"""The controls of one browser (viser GUI, grouped in folders) and the results panel: one
module per feature, each with its widgets (build), callbacks (wire) and settings → widgets
(sync) in one place (:class:`~.base.FeaturePanel`):

* :mod:`.vehicle` — Vehicle, Initial angles & reference steps, MPC horizons, Simulation;
* :mod:`.presets` — Teaching presets (``workbench reproduce``'s cases);
* :mod:`.weights` — Weights (log₁₀); :mod:`.limits` — Appendage limits;
* :mod:`.world` — Disturbances & sensors (gust, turbulence, noise, estimator, mass
  mismatch, reference choice);
* :mod:`.playback` — Playback (scene, play, time, speed);
* :mod:`.results` — the Response tab (plots, metrics, signals plotted);
* :mod:`.planner` — Planner, and the Planner tab;
* :mod:`.study` — the Design study tab;
* :mod:`.lessons` — the Lessons tab (a guided lesson: Back / Next, the step's text);
* :mod:`.files` — Session (export, import, the settings no control shows);
* :mod:`.classroom` — Follow presenter (a student), or who follows (the presenter).

:class:`Panels` puts them on the page, keeps the status line and the progress bar, and is
what the session sees of them (its :class:`~..protocol.View`). The panels turn the user's
changes into the session's :class:`~..protocol.Commands`: a change of settings is a
:class:`~..settings.Settings` method handed to ``change``. They never run the engine, hold
the session's lock or see its worker, and no module here imports the session. Values typed
outside a slider's range are clipped by the settings and the slider is put back, with a
message naming the field and range. While the session follows the presenter, every control
but Follow presenter is read-only (:meth:`Panels.set_read_only`; each feature's
:meth:`~.base.FeaturePanel.controls`).

A new feature is a module with a :class:`~.base.FeaturePanel` and one line in
:meth:`Panels.__init__` (and, if the session shows it something new, a method of
:class:`~..protocol.View` here).
"""

from __future__ import annotations

import threading
import time
from typing import Any, Sequence

import viser

from ..protocol import (ClassroomView, Commands, LessonView, PlannerState, PlaybackView,
                        Progress, ResultsView, StudyView)
from ..settings import Settings
from .base import TITLES, FeaturePanel, Quiet, show_bar
from .classroom import ClassroomPanel
from .files import FilesPanel
from .lessons import LessonsPanel
from .limits import LimitsPanel
from .planner import PlannerPanel
from .playback import PlaybackPanel
from .presets import PresetsPanel
from .results import ResultsPanel
from .study import StudyPanel
from .vehicle import VehiclePanel
from .weights import WeightsPanel
from .world import WorldPanel

__all__ = ["Panels", "TITLES"]


class Panels:
    """All GUI elements of one session: the status line, the progress bar and the features.

    Parameters
    ----------
    gui
        Where the elements go (``client.gui``, or ``server.gui`` without a browser).
    commands
        The session, as far as the panels see it.
    settings
        What the controls start at.
    """

    def __init__(self, gui: Any, commands: Commands, settings: Settings) -> None:
        self.gui = gui
        self._quiet = Quiet()
        self._progress_lock = threading.Lock()
        self.status = gui.add_markdown("Starting…", order=0)
        self.progress = gui.add_progress_bar(0.0, visible=False, animated=False, order=1)
        shared = (gui, commands, self._quiet, self.set_status)
        self._read_only = False
        self._last_results: ResultsView | None = None
        # The left panel's folders carry their own order; the results panel's tabs come
        # in this order (Response, Planner, Design study, Lessons).
        self.classroom = ClassroomPanel(*shared)
        self.vehicle = VehiclePanel(*shared)
        self.presets = PresetsPanel(*shared)
        self.weights = WeightsPanel(*shared)
        self.limits = LimitsPanel(*shared)
        self.world = WorldPanel(*shared, vehicle=self.vehicle)  # hands back its step sliders
        self.playback = PlaybackPanel(*shared)
        self.results = ResultsPanel(*shared)
        self.planner = PlannerPanel(*shared)
        self.study = StudyPanel(*shared)
        self.lessons = LessonsPanel(*shared)
        self.files = FilesPanel(*shared)
        self.features: tuple[FeaturePanel, ...] = (
            self.classroom, self.vehicle, self.presets, self.weights, self.limits,
            self.world, self.playback, self.results, self.planner, self.study, self.lessons,
            self.files)

        for feature in self.features:
            feature.build(settings)
        self.results_panel = gui.add_panel()
        for feature in self.features:
            if feature.tab is not None:
                with self.results_panel.add_tab(feature.tab):
                    feature.build_tab(settings)
        gui.main_panel.dock_left()  # keep the middle of the page for the 3-D scene
        self.results_panel.dock_right()
        self.results_panel.set_width(520)
        for feature in self.features:
            feature.wire()
        self.rebuild(settings)

    # -- settings → controls (the View) -------------------------------------------------
    def rebuild(self, settings: Settings) -> None:
        """Re-create the controls that depend on the vehicle, then sync all values."""
        for feature in self.features:
            feature.rebuild(settings)
        self.sync(settings)

    def sync(self, settings: Settings) -> None:
        """Put every control at the value the settings hold (callbacks ignored)."""
        with self._quiet:
            for feature in self.features:
                feature.sync(settings)
        self.refresh_notes(settings)
        if self._read_only:
            self._disable()

    def set_read_only(self, on: bool, settings: Settings) -> None:
        """Every control but Follow presenter disabled (``on``), or given back: enabled,
        then synced (each feature disables again what the settings rule out)."""
        self._read_only = on
        if on:
            self._disable()
            return
        for feature in self.features:
            for handle in feature.controls():
                if isinstance(handle, viser.GuiButtonGroupHandle):
                    handle.visible = True
                elif handle.disabled:
                    handle.disabled = False
        self.sync(settings)

    def _disable(self) -> None:
        for feature in self.features:
            for handle in feature.controls():
                if isinstance(handle, viser.GuiButtonGroupHandle):
                    handle.visible = False  # viser cannot disable a button group
                elif not handle.disabled:
                    handle.disabled = True

    def refresh_notes(self, settings: Settings) -> None:
        """The weights as numbers and the settings no control shows."""
        for feature in self.features:
            feature.refresh(settings)

    # -- what the session shows ---------------------------------------------------------
    def show_results(self, view: ResultsView) -> None:
        self._last_results = view
        self.results.show(view)
        self.lessons.show_results(view)

    def show_classroom(self, view: ClassroomView) -> None:
        self.classroom.show(view)

    def show_lesson(self, view: LessonView | None) -> None:
        self.lessons.show(view)
        if self._last_results is not None:
            self.lessons.show_results(self._last_results)  # the plot under a vehicle step
        if self._read_only:
            self._disable()

    def show_planner(self, state: PlannerState) -> None:
        self.planner.show(state)

    def show_planner_points(self, start: Sequence[float], goal: Sequence[float]) -> None:
        self.planner.show_points(start, goal)

    def sync_playback(self, view: PlaybackView, *, throttle: bool = False) -> None:
        self.playback.show(view, throttle=throttle)

    def show_study(self, view: StudyView | None) -> None:
        self.study.show(view)

    def show_study_progress(self, fraction: float | None, text: str = "") -> None:
        self.study.show_progress(fraction, text)

    # -- status -----------------------------------------------------------------------
    def set_status(self, text: str, *, level: str = "info") -> None:
        tag = {"info": "", "warning": "**warning:** ", "error": "**error:** "}.get(level, "")
        self.status.content = f"{tag}{text}"

    def set_progress(self, fraction: float | None) -> None:
        """Show a fraction in [0, 1], or hide the bar (None)."""
        with self._progress_lock:
            show_bar(self.progress, fraction)

    def progress_reporter(self, *, scale: float = 1.0, offset: float = 0.0,
                          always: bool = False) -> Progress:
        """A ``progress(fraction)`` for the engine: shows the bar once a job has run for
        0.3 s (or at once with ``always``), at most 10 updates a second."""
        start = time.perf_counter()
        last = [0.0]

        def report(fraction: float) -> None:
            now = time.perf_counter()
            if (always or now - start > 0.3) and now - last[0] > 0.1:
                last[0] = now
                self.set_progress(offset + scale * float(fraction))
        return report
