"""One browser's workbench: its settings, its last good results, its planner outputs and
playback, and the worker threads that compute them (:class:`Session`).

A session is assembled from one part per feature, each its own module with its state and
its commands: :mod:`.base` (settings, lock, status line, owner thread, ``change``),
:mod:`.results` (engine runs and their results), :mod:`.playback`, :mod:`.files` (presets,
export, import), :mod:`.planner`, :mod:`.study`, :mod:`.lessons` (a guided lesson's steps)
and :mod:`.classroom` (the presenter and the students who follow it). A new feature is a
part (a subclass of :class:`~.base.SessionBase`) and its name in :class:`Session`'s bases.

Threads
-------
viser runs browser callbacks in a 32-thread pool; a slider drag fires many at once. The
callbacks (the panels) only send :class:`~..protocol.Commands`: a change of settings is
applied under the session lock (microseconds) and the run is queued on the session's
:class:`~..worker.Worker`, whose one thread runs the engine and then updates this browser's
plots, tables and scene, so viser's event loop never waits for the engine. A design study
(many runs: seconds to a minute) has a worker of its own, so the vehicle view stays live
while it runs; its cells go to the server's engine processes when there are some
(:func:`..jobs.run_study`).

Failures
--------
A bad value, a failed solve, a diverging run or a planner without a path becomes a message
in this browser; the last good result stays (and stays exported) and nothing else is
touched. A run that is "ok" but exceeded a bound of the vehicle's envelope says which
(:func:`workbench.engine.exceeded`).
"""

from __future__ import annotations

import copy
import time
from typing import Any, Callable

from ....engine import closed_loop as engine
from ..panels import Panels
from ..scene import SceneView
from ..settings import Settings
from ..settings.study_record import StudyRecord
from .base import SETTINGS_KEY
from .classroom import ClassroomPart, FollowerGuard
from .files import FilesPart
from .lessons import LessonPart
from .planner import PlannerPart
from .playback import PlaybackPart
from .results import ResultsPart
from .study import StudyPart

__all__ = ["SETTINGS_KEY", "Session"]


class Session(ClassroomPart, LessonPart, ResultsPart, PlaybackPart, FilesPart, PlannerPart,
              StudyPart):
    """One browser's settings, last good results, owner thread, controls and scene.

    Parameters
    ----------
    gui, scene
        Where this session's elements go: ``client.gui``/``client.scene`` for a browser;
        ``server.gui``/``server.scene`` in tests and the bench (no browser needed).
    client
        The viser client (notifications, downloads, camera, localStorage), or None.
    settings
        Start from these (restored or imported), else the defaults.
    prefix
        Scene-node name prefix, unique per session on a shared scene.
    on_saved
        Called with the session after each good result (the app's session store).
    engine_pool
        A :class:`~workbench.engine.runner.EnginePool` (or anything with its ``run``): the
        engine part of re-runs goes to its worker processes, off this process's GIL.
        None: ``engine.run`` in the owner thread.
    classroom
        The server's :class:`~..classroom.Classroom` (None: this session is on its own).
    presenter
        This browser opened the presenter's URL (``/?presenter=TOKEN``).
    """

    def __init__(self, *, gui: Any, scene: Any, client: Any = None,
                 settings: Settings | None = None, prefix: str = "/wb",
                 on_saved: Callable[["Session"], None] | None = None,
                 debounce_s: float = 0.025, name: str = "session",
                 engine_pool: Any = None, classroom: Any = None,
                 presenter: bool = False) -> None:
        super().__init__(gui=gui, scene=scene, client=client, settings=settings,
                         on_saved=on_saved, debounce_s=debounce_s, name=name,
                         engine_pool=engine_pool, classroom=classroom, presenter=presenter)
        with self.lock:
            self.view = SceneView(scene, prefix=prefix)
            # the panels' commands are refused while this session follows the presenter
            self.panels = Panels(gui, FollowerGuard(self), self.settings)
            self.panels.show_classroom(self.class_view())
        self.start_presenting()

    def saved_state(self) -> tuple[Settings, engine.Result | None, engine.Result | None,
                                   StudyRecord | None]:
        """(a copy of the settings, the last good result, its comparison, the last design
        study): what outlives the browser's connection."""
        with self.lock:
            return copy.deepcopy(self.settings), self.result, self.partner, self.study

    # -- life cycle --------------------------------------------------------------------
    def wait_idle(self, timeout: float = 30.0) -> bool:
        """Block until both workers have nothing pending or running (tests, bench)."""
        deadline = time.monotonic() + timeout
        return (self.worker.wait_idle(timeout)
                and self.study_worker.wait_idle(max(deadline - time.monotonic(), 0.0))
                and self.worker.wait_idle(max(deadline - time.monotonic(), 0.0)))

    def close(self) -> None:
        """Stop the owner threads (the browser left); settings/results stay in the store."""
        self._closed = True
        if self.classroom is not None:
            self.classroom.leave(self)
        self.worker.stop()
        self.study_worker.stop()
