"""The **Lessons** tab: choose a shipped lesson (``static/lessons/*.toml``), move through
it with Back / Next, read the step's heading and text and what to look at (Markdown), with
the response plot below them. A step applies its settings as one change (the session's
:meth:`~..protocol.Commands.lesson_step`); the controls then show them like any other."""

from __future__ import annotations

import functools

from models import ConfigError

from ..protocol import LessonView, ResultsView
from ..readouts import ResponsePlot, default_signals
from ..settings import Settings
from .base import FeaturePanel, put

NO_LESSON = "—"
WHAT_TO_DO = ("*Choose a lesson: each step sets up the workbench (vehicle, controller, "
              "weights, planner) and says what to look at; **Next** and **Back** move "
              "through it. Change anything yourself between steps.*")


@functools.lru_cache(maxsize=1)
def shipped_titles() -> tuple[tuple[str, str], ...]:
    """(name, title) of every shipped lesson (read once per server), or () when none load
    (the message is printed to the server's log)."""
    try:
        from ....reports.lessons import list_lessons

        return tuple(list_lessons())
    except (ConfigError, ImportError) as exc:
        import sys

        print(f"[workbench] lessons: {exc}", file=sys.stderr)
        return ()


class LessonsPanel(FeaturePanel):
    """lesson, step (Back / Next), the step's text, what to look at, the plot."""

    tab = "Lessons"

    def build_tab(self, s: Settings) -> None:
        gui = self.gui
        self._by_title = {title: name for name, title in shipped_titles()}
        self._title_of = {name: title for title, name in self._by_title.items()}
        self.choice = gui.add_dropdown("lesson", (NO_LESSON, *self._by_title),
                                       initial_value=NO_LESSON,
                                       hint="a guided lesson: static/lessons/NAME.toml")
        self.back = gui.add_button("Back", hint="the step before")
        self.next = gui.add_button("Next", hint="the next step: its settings are applied "
                                   "and run")
        self.where = gui.add_markdown(WHAT_TO_DO if self._by_title else
                                      "*no lessons are installed (static/lessons)*")
        self.text = gui.add_markdown("")
        self.look = gui.add_markdown("")
        self.plot = ResponsePlot(gui)
        self.plot.handle.visible = False
        self._view: LessonView | None = None

    def wire(self) -> None:
        self._on(self.choice, lambda e: self.cmd.choose_lesson(
            self._by_title.get(e.target.value, e.target.value)
            if e.target.value != NO_LESSON else None))
        self.back.on_click(lambda e: self.cmd.lesson_step(-1))
        self.next.on_click(lambda e: self.cmd.lesson_step(1))

    def show(self, view: LessonView | None) -> None:
        """The step's place, heading and text, what to look at; the plot for a step that
        runs the vehicle."""
        self._view = view
        with self.quietly():
            put(self.choice, NO_LESSON if view is None else
                self._title_of.get(view.name, NO_LESSON))
        if view is None:
            where, text, look = WHAT_TO_DO, "", ""
        else:
            where = f"**{view.title}** — step {view.index + 1} of {view.count}"
            text = f"### {view.heading}\n\n{view.text}"
            look = f"**What to look at:** {view.look_at}" if view.look_at else ""
        for handle, content in ((self.where, where), (self.text, text), (self.look, look)):
            if handle.content != content:
                handle.content = content
        shown = view is not None and view.run == "vehicle"
        if self.plot.handle.visible != shown:
            self.plot.handle.visible = shown

    def show_results(self, view: ResultsView) -> None:
        """The response plot under a vehicle step (the Response tab's figure, made once)."""
        if self._view is None or self._view.run != "vehicle" or not view.results:
            return
        signals = view.signals or default_signals([r.model.name for r in view.results])
        self.plot.update(view.results, view.labels, signals)
