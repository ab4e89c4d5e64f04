"""A session's place in the class (:class:`ClassroomPart`): the presenter tells the
classroom (:class:`~..classroom.Classroom`) when what it shows changes and hands it
snapshots of its state (:class:`ClassState`); a student who ticks **Follow presenter**
draws those snapshots — the presenter's own result objects, never a run of its own — and
follows its playback, its controls read-only; unticking leaves the student a copy of the
presenter's settings to change in their own session. The presenter is never changed by a
student: a follower's commands are refused (:class:`FollowerGuard`), and a snapshot is
the follower's to read only.
"""

from __future__ import annotations

import copy
from dataclasses import dataclass
from typing import Any, Callable

from ....engine import closed_loop as engine
from .. import page
from ..protocol import ClassroomView, Commands, LessonView, PlannerState
from ..scene import track_from_trajectory
from ..settings import Settings
from ..settings.study_record import StudyRecord
from ..shared import IdentityCache
from .base import SessionBase

COMMANDS = frozenset(n for n in vars(Commands) if not n.startswith("_"))
"""What the panels may ask of a session (:class:`~..protocol.Commands`)."""
WHILE_FOLLOWING = frozenset({"follow", "export"})
"""The commands a follower may still give: stop following, and export what it shows."""
_FLIGHTS = IdentityCache(8)
"""A presenter's flight's poses, computed once for all its followers."""


@dataclass(frozen=True)
class ClassState:
    """What a presenter shows, as its followers draw it (one snapshot for all of them; its
    objects are shared, so read-only).

    Attributes
    ----------
    version : int
        The classroom's count of the presenter's changes this snapshot is of.
    settings : Settings
        A copy of the presenter's settings (the same object while they do not change).
    result, partner, failed
        The presenter's last good run, its comparison and a failed newer run.
    runs_done : int
    planner : PlannerState
        A copy of the presenter's (its map, cover, plan, flight and batch shared).
    view_mode : str
        "vehicle" or "planner".
    tabs : tuple of str
        The tabs the presenter's page shows (its report; () before the first).
    lesson : LessonView or None
    study : StudyRecord or None
    status : (str, str)
        The presenter's status line and its level.
    """

    version: int
    settings: Settings
    result: engine.Result | None
    partner: engine.Result | None
    failed: engine.Result | None
    runs_done: int
    planner: PlannerState
    view_mode: str
    tabs: tuple[str, ...]
    lesson: LessonView | None
    study: StudyRecord | None
    status: tuple[str, str]


class FollowerGuard:
    """The session as its panels see it (:class:`~..protocol.Commands`): while the session
    follows the presenter every command but :data:`WHILE_FOLLOWING` is refused, with a
    message, whatever the browser sends (a read-only control is only greyed out in the
    page)."""

    def __init__(self, session: "ClassroomPart") -> None:
        self._session = session

    def __getattr__(self, name: str) -> Callable[..., Any]:
        if name not in COMMANDS:
            raise AttributeError(name)
        command = getattr(self._session, name)
        if name in WHILE_FOLLOWING:
            return command

        def guarded(*args: Any, **kwargs: Any) -> Any:
            if self._session.following:
                self._session.refuse_while_following()
                return False
            return command(*args, **kwargs)
        return guarded


class ClassroomPart(SessionBase):
    """The presenter's side (tell the classroom, snapshot) and a follower's (mirror,
    playback from the presenter, read-only); see the module docstring.

    Parameters (besides :class:`~.base.SessionBase`'s)
    ----------
    classroom : Classroom or None
        The server's classroom (None: a session on its own, as in most tests).
    presenter : bool
        This session opened the presenter's URL.
    """

    def __init__(self, *, classroom: Any = None, presenter: bool = False, **kw: Any) -> None:
        super().__init__(**kw)
        self.classroom = classroom
        self.is_presenter = bool(presenter and classroom is not None)
        self.following = False
        self.shown_tabs: tuple[str, ...] = ()
        """The tabs the page shows: the presenter's report, or what a follower was told."""
        self._tabs_key: str | None = None
        self._followers = 0
        self._last_state: ClassState | None = None
        """The presenter's last snapshot (its settings object is reused while equal)."""
        self._mirrored: tuple = ()
        """((result, partner, failed), signals) a follower drew last (by identity)."""

    # -- the panels' view of it --------------------------------------------------------
    def class_view(self) -> ClassroomView:
        room = self.classroom
        return ClassroomView(available=room is not None, presenter=self.is_presenter,
                             following=self.following,
                             presenter_here=room is not None and room.presenter is not None,
                             followers=self._followers)

    def refuse_while_following(self) -> None:
        """A follower's control was used: say why nothing changes; controls back."""
        with self.lock:
            self.show_message("you follow the presenter: untick Follow presenter to change "
                              "settings in your own session", level="warning", notify=False)
            self.panels.sync(self.settings)
            self.panels.show_lesson(self.lesson)  # a lesson picked is put back too

    # -- the presenter ---------------------------------------------------------------------
    def start_presenting(self) -> None:
        """Report the tabs the page shows (the presenter's, so its followers show them)."""
        if self.is_presenter and self.client is not None:
            self._tabs_key = page.watch_tabs(self.client)

    def _shown(self) -> None:
        """Something this session shows changed: a presenter's followers will show it."""
        if self.is_presenter:
            self.classroom.changed(self)

    def change(self, mutate: Any, **kw: Any) -> bool:
        applied = super().change(mutate, **kw)
        if applied:
            self._shown()
        return applied

    def request_run(self) -> None:
        """Re-run the engine; a follower runs nothing of its own (a run asked for as the
        page connected, say), it shows the presenter's."""
        if not self.following:
            super().request_run()

    def planner_request(self, kind: str, *, show: bool = True) -> None:
        if not self.following:
            super().planner_request(kind, show=show)

    def _job_finished(self, kind: str, cancelled: bool, idle: bool) -> None:
        super()._job_finished(kind, cancelled, idle)
        if not cancelled:
            self._shown()

    def _deliver_study(self, record: StudyRecord | None) -> None:
        super()._deliver_study(record)
        self._shown()

    def poll_tabs(self) -> bool:
        """Read the tabs the presenter's page shows; True when they changed."""
        if self._tabs_key is None or self.client is None:
            return False
        tabs = page.read_tabs(self.client, self._tabs_key)
        if tabs is None or tabs == self.shown_tabs:
            return False
        self.shown_tabs = tabs
        return True

    def show_followers(self, count: int) -> None:
        with self.lock:
            self._followers = count
            self.panels.show_classroom(self.class_view())

    def class_state(self, version: int) -> ClassState:
        """A snapshot of what this presenter shows, for all its followers."""
        with self.lock:
            last = self._last_state
            settings = (last.settings if last is not None and last.settings == self.settings
                        else copy.deepcopy(self.settings))
            state = ClassState(
                version, settings, self.result, self.partner, self.failed, self.runs_done,
                copy.copy(self.planner), self.view_mode, self.shown_tabs,
                self.lesson, self.study,
                (self.message, self.messages[-1][0] if self.messages else "info"))
            self._last_state = state
            return state

    # -- a follower ------------------------------------------------------------------------
    def follow(self, on: bool) -> None:
        """Tick (``on``) or untick **Follow presenter**."""
        on = bool(on)
        with self.lock:
            if self.is_presenter or self.classroom is None or on == self.following:
                self.panels.show_classroom(self.class_view())
                return
            self.following = on
            if on:
                # the student's own jobs give way: what it shows now is the presenter's
                self.worker.cancel()
                self.study_worker.cancel()
                self._mirrored = ()
            else:
                self.settings = copy.deepcopy(self.settings)  # the student's own copy
                self._remember()
            self.panels.set_read_only(on, self.settings)
            self.panels.show_classroom(self.class_view())
            if on:
                here = self.classroom.presenter is not None
                self.show_message("following the presenter" if here else
                                  "following the presenter: waiting for the presenter to "
                                  "connect", notify=False)
            else:
                self.show_message("your own session now, starting from the presenter's "
                                  "settings: change anything, the presenter is not affected")
        self.classroom.follow(self, on)
        if not on and self._on_saved is not None:
            self._on_saved(self)

    def mirror(self, state: ClassState | None) -> None:
        """Show the presenter's snapshot (None: no presenter now; what is shown stays)."""
        with self.lock:
            if not self.following or self._closed:
                return
            if state is None:
                self.panels.show_classroom(self.class_view())
                self.panels.set_status("following the presenter: waiting for the presenter "
                                       "to connect (what you see is kept)")
                return
            self._mirror_settings(state.settings)
            self._mirror_results(state)
            self._mirror_planner(state.planner)
            if state.view_mode != self.view_mode:
                self.view_mode = state.view_mode
                self.view.set_mode(self.view_mode)
                self._aim_camera()
            if state.study is not None and state.study is not self.study:
                self.study = state.study
                self.panels.show_study(self._study_view())
            if state.lesson != self.lesson:
                self.lesson = state.lesson
                self.panels.show_lesson(state.lesson)
            if state.tabs and state.tabs != self.shown_tabs and self.client is not None:
                if page.show_tabs(self.client, state.tabs):
                    self.shown_tabs = state.tabs
            self.panels.show_classroom(self.class_view())
            text, level = state.status
            self.message = f"following the presenter: {text}" if text else \
                "following the presenter"
            self.panels.set_status(self.message, level=level)

    def _mirror_settings(self, settings: Settings) -> None:
        if settings is self.settings:
            return
        new_vehicle = settings.model != self.settings.model
        self.settings = settings  # shared with the other followers: read, never written
        if new_vehicle:
            self.panels.rebuild(settings)
        else:
            self.panels.sync(settings)

    def _mirror_results(self, state: ClassState) -> None:
        runs = (state.result, state.partner, state.failed)
        signals = tuple(state.settings.signals or ())
        before = self._mirrored
        new_runs = not before or any(a is not b for a, b in zip(runs, before[0]))
        if not new_runs and signals == before[1]:
            return
        self._mirrored = (runs, signals)
        self.result, self.partner, self.failed = state.result, state.partner, state.failed
        self.runs_done = state.runs_done
        self._show_results()
        if new_runs:
            if self.view.set_runs(self.tracks()) and self.view_mode == "vehicle":
                self._aim_camera()
            self._follow_playback()

    def _mirror_planner(self, theirs: PlannerState) -> None:
        mine = self.planner
        if theirs.omap is None:
            return
        new_map = self.view.set_map(theirs.omap) if theirs.omap is not mine.omap else False
        if theirs.cover is not mine.cover:
            self.view.set_cover(theirs.cover.bounds)
        if theirs.plan is not mine.plan or new_map:
            self.view.set_plan(theirs.plan)
            self.panels.show_planner_points(theirs.omap.start, theirs.omap.goal)
        if (theirs.flight is not mine.flight or new_map) and theirs.flight is not None:
            flight = theirs.flight
            track = _FLIGHTS.get([flight], "track", lambda: track_from_trajectory(
                flight["trajectory"], flight.get("model"), flight.get("inputs")))
            self.view.set_flight(track, flight)
        if (theirs.montecarlo is not mine.montecarlo or new_map) and \
                theirs.montecarlo is not None:
            self.view.set_montecarlo(theirs.montecarlo.get("runs", []))
        self.planner = copy.copy(theirs)
        self.panels.show_planner(self.planner)
        if new_map and self.view_mode == "planner":
            self._aim_camera()

    def _aim_camera(self) -> None:
        if self.client is not None:
            self.view.aim_camera(self.client.camera, self.view_mode)

    def _follow_playback(self) -> None:
        """Put the scene at the presenter's playback time (with the lock held)."""
        presenter = self.classroom.presenter if self.classroom is not None else None
        if presenter is None or presenter.view_mode != self.view_mode:
            return
        theirs = presenter.playback
        end = self.duration()
        t = min(max(theirs.time, 0.0), end)
        if (t, theirs.playing) == (self.playback.time, self.playback.playing):
            return
        self.playback.time, self.playback.playing = t, theirs.playing
        self.show_frame()
        self._sync_playback(throttle=theirs.playing)

    def tick(self, dt: float) -> None:
        """The animator's frame: a follower shows the presenter's playback time."""
        if not self.following:
            super().tick(dt)
            return
        if not self.lock.acquire(blocking=False):
            return  # busy drawing a snapshot: the next frame catches up
        try:
            self._follow_playback()
        finally:
            self.lock.release()
