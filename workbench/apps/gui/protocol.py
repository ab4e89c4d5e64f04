"""What a session and its panels say to each other: the one interface between them.

The session (:mod:`.session`) owns one browser's state — its settings, its results, the
planner's outputs, the design study, playback — and the worker threads that compute them.
The panels (:mod:`.panels`) draw snapshots of that state and turn the user's changes into
commands. Both are one module per feature (the session's parts, the panels' features).
Neither reaches into the other: the panels know the session only as :class:`Commands`,
the session knows the panels only as :class:`View`, and no module of :mod:`.panels`
imports one of :mod:`.session` (``tests/test_gui_structure.py`` checks both).

Threads: the session calls its view with its own lock held (from the owner thread, the
design study's thread, or the viser callback thread that made a change); commands may come
from any thread.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any, Callable, Mapping, Protocol, Sequence

from .settings import Settings
from .settings.study_record import StudyRecord

Mutation = Callable[[Settings], "str | None"]
"""A change of settings: applied by the session, returns a warning to show (or None);
raising ConfigError refuses the change (the settings are restored)."""
Progress = Callable[[float], None]
"""``progress(fraction)`` with a fraction of a job in [0, 1]."""


@dataclass(frozen=True)
class ResultsView:
    """The results to draw: what the plots, the metrics and the weights note show.

    Attributes
    ----------
    results : sequence of workbench.engine.Result
        The last good run, its comparison and a failed newer run (or that failed run alone).
    labels : sequence of str
        One legend label per result.
    signals : sequence of str or None
        The user's choice of plotted states/inputs (None: positions, angles and inputs).
    run : int
        How many runs the session has delivered (the weights note carries it).
    """

    results: Sequence[Any]
    labels: Sequence[str]
    signals: Sequence[str] | None
    run: int


@dataclass
class PlannerState:
    """The planner side of a session: map, cover, plan, last flight and batch.

    A planar map (x–z) or a 3-D one (z up, thesis-notes §14.6), told apart by ``omap.dim``;
    everything here is in the map's frame. ``flight`` and ``montecarlo`` are of this map
    (another map's are dropped when it is shown).
    """

    omap: Any = None
    cover: Any = None
    plan: Any = None
    flight: dict | None = None
    """``workbench.engine.planning.FlightResult.to_dict()``: ``model`` flew it."""
    montecarlo: dict | None = None
    """``workbench.engine.planning.monte_carlo``'s summary: ``angle_key`` names its angle."""
    key: tuple = ()
    """(map, seed, start) the cover was built for (a new one rebuilds it)."""


@dataclass
class Playback:
    """Where the scene's playback is (s into the shown run) and whether it moves."""

    time: float = 0.0
    playing: bool = True
    loop: bool = False
    """Each new run plays once (Play replays it): an idle scene costs the browser nothing."""


@dataclass(frozen=True)
class PlaybackView:
    """What the playback controls show: time and end (s) and whether it plays."""

    time: float
    end: float
    playing: bool


@dataclass(frozen=True)
class ClassroomView:
    """Where a session stands in the class: the presenter (the browser that opened
    ``/?presenter=TOKEN``), or a student who follows the presenter or not.

    Attributes
    ----------
    available : bool
        The session belongs to a server's class (a session on its own shows nothing).
    presenter : bool
        This session is the presenter (it shows who follows instead of the checkbox).
    following : bool
        A student's **Follow presenter** is ticked: its controls are read-only.
    presenter_here : bool
        A presenter is connected.
    followers : int
        How many students follow the presenter.
    """

    available: bool = False
    presenter: bool = False
    following: bool = False
    presenter_here: bool = False
    followers: int = 0


@dataclass(frozen=True)
class LessonView:
    """The lesson step a session shows (``workbench.reports.lessons``): its place, its text
    and what to look at (Markdown).

    Attributes
    ----------
    name, title : str
        The lesson's file name (``lqr_weights``) and title.
    index, count : int
        The step (0-based) and how many the lesson has.
    heading, text, look_at : str
        The step's heading, its text and what to look at (Markdown).
    run : str
        What the step computes: "vehicle", "graph", "fly", "montecarlo" or "none".
    """

    name: str
    title: str
    index: int
    count: int
    heading: str
    text: str
    look_at: str
    run: str = "vehicle"


@dataclass(frozen=True)
class StudyView:
    """A design study to draw: its record (axes, values, base, rows so far) and the metric
    the settings choose now (rows hold every metric: a new choice needs no re-run).

    Attributes
    ----------
    record : StudyRecord
        A snapshot (its ``rows`` list is not appended to while drawn).
    metric : str
        ``<state>.<metric>`` or ``summary.<key>`` (:func:`~.settings.study.study_metrics`).
    running : bool
        The study is still running: cells without a row are pending, not empty.
    """

    record: StudyRecord
    metric: str
    running: bool = False


class Commands(Protocol):
    """What the panels may ask of their session (from any thread)."""

    def change(self, mutate: Mutation, *, rerun: bool = True, rebuild: bool = False,
               resync: bool = False, notice: str = "") -> bool:
        """Apply ``mutate`` to the settings (refused with a message on ConfigError); then
        re-run (``rerun``), and redraw the controls: all of them re-created (``rebuild``),
        all values re-set (``resync``, or when needed), else the notes. True if applied."""

    def resync(self) -> None:
        """Put every control at the settings' values again (no re-run)."""

    def redraw(self) -> None:
        """Draw the results again (the plotted signals changed), without a re-run."""

    def load_preset(self, scenario: dict, *, presets: Sequence[str], label: str) -> None:
        """Load and run one case of a ``workbench reproduce`` experiment (in the session's
        preset if the experiment has it, else in ``presets[0]``)."""

    def planner_request(self, kind: str) -> None:
        """Start a planner job: "graph", "fly" or "montecarlo"."""

    def cancel_planner(self) -> None:
        """Cancel a running or pending flight or Monte Carlo batch."""

    def set_view(self, mode: str) -> None:
        """Show the "vehicle" or the "planner" scene."""

    def toggle_playing(self) -> None:
        """Play (from the start, at the end) or pause."""

    def seek(self, t: float) -> None:
        """Show the run at ``t`` s (pauses)."""

    def study_request(self) -> None:
        """Run the design study of the settings over the current scenario (newest request
        wins: a running study is cancelled)."""

    def cancel_study(self) -> None:
        """Cancel a running or pending design study (the cells done so far are kept)."""

    def redraw_study(self) -> None:
        """Draw the kept design study again (the metric changed), without a re-run."""

    def load_study_cell(self, values: Mapping[str, Any]) -> bool:
        """Load one cell of the kept design study, {axis: value} of both axes, into the
        vehicle view with its partner (compare on) and run it; False, with a message, if
        refused."""

    def export(self, kind: str) -> None:
        """Send the browser a file: "json" (settings + results), "toml" (scenario) or "c"
        (the scenario's controller as C: ``workbench export``'s folder, zipped)."""

    def import_file(self, name: Any, content: Any) -> bool:
        """Load an uploaded file (checked first); False, with a message, if refused."""

    def follow(self, on: bool) -> None:
        """Follow the presenter (``on``: this session mirrors it, its controls read-only) or
        stop (the student keeps a copy of the presenter's settings, in their own session)."""

    def choose_lesson(self, name: str | None) -> bool:
        """Start the shipped lesson ``name`` at its first step (None: no lesson); False,
        with a message, if it does not load."""

    def lesson_step(self, delta: int) -> bool:
        """Go ``delta`` steps on in the lesson (Next: +1, Back: −1) and apply that step's
        settings as one change, re-run like any other; False if there is no such step or
        its settings are refused."""


class View(Protocol):
    """What the session asks of its panels (always with the session's lock held)."""

    def rebuild(self, settings: Settings) -> None:
        """Re-create the vehicle-dependent controls, then :meth:`sync`."""

    def sync(self, settings: Settings) -> None:
        """Put every control at the value ``settings`` hold."""

    def refresh_notes(self, settings: Settings) -> None:
        """The weights as numbers and the settings no control shows."""

    def show_results(self, view: ResultsView) -> None:
        """Plots, metrics and the weights the results were computed with."""

    def show_planner(self, state: PlannerState) -> None:
        """The planner's graph, path, flight and batch as text."""

    def show_planner_points(self, start: Sequence[float], goal: Sequence[float]) -> None:
        """The start and goal the plan used, m in the map's frame: (x, z) on a planar map,
        (x, y, z) with z up on a 3-D one (the length tells)."""

    def sync_playback(self, view: PlaybackView, *, throttle: bool = False) -> None:
        """The time slider and the Play/Pause label."""

    def show_study(self, view: StudyView | None) -> None:
        """The design study's heatmap, its summary and the cell picker (None: no study)."""

    def show_study_progress(self, fraction: float | None, text: str = "") -> None:
        """The design study's progress bar (a fraction in [0, 1]; None hides it) and its
        line (``3/16 cells, 2.1/s, ETA 0:06``)."""

    def set_status(self, text: str, *, level: str = "info") -> None:
        """The status line ("info", "warning" or "error")."""

    def set_read_only(self, on: bool, settings: Settings) -> None:
        """Disable every control but **Follow presenter** (``on``), or give them back as
        ``settings`` have them."""

    def show_classroom(self, view: ClassroomView) -> None:
        """The **Follow presenter** checkbox, or the presenter's line (who follows)."""

    def show_lesson(self, view: LessonView | None) -> None:
        """The Lessons tab: the step's place, heading, text and what to look at (None: no
        lesson chosen)."""

    def set_progress(self, fraction: float | None) -> None:
        """A fraction in [0, 1] on the progress bar, or hide it (None)."""

    def progress_reporter(self, *, scale: float = 1.0, offset: float = 0.0,
                          always: bool = False) -> Progress:
        """A ``progress(fraction)`` for a job, mapped to ``offset + scale·fraction``."""
