"""A session's guided lesson (:class:`LessonPart`): a shipped lesson
(``static/lessons/NAME.toml``, read and checked by :mod:`workbench.reports.lessons`), the
step shown, and Back / Next. A step's settings are applied as one change of settings
(:meth:`~..settings.Settings.load_document`: checked as an import is, refused with a
message naming the field) and computed like any other change — the vehicle's run on the
owner thread's newest-wins queue, or the planner job the step names."""

from __future__ import annotations

import copy
from typing import Any

from models import ConfigError

from ..protocol import LessonView
from ..settings import Settings
from .base import SessionBase, describe_error

PLANNER_RUNS = ("graph", "fly", "montecarlo")
"""A step's ``run`` values that are planner jobs."""


class LessonPart(SessionBase):
    """The lesson chosen, its step, and the commands that move through it (uses the
    runs, the planner and the playback)."""

    def __init__(self, **kw: Any) -> None:
        super().__init__(**kw)
        self.lesson: LessonView | None = None
        """The step shown (None: no lesson chosen)."""
        self._lesson: Any = None
        """The chosen :class:`workbench.reports.lessons.Lesson`."""

    def choose_lesson(self, name: str | None) -> bool:
        """Start the shipped lesson ``name`` at its first step; None or "" leaves the
        lesson (the settings stay as they are). Only shipped names are read, never a
        path a browser sends."""
        if not name:
            with self.lock:
                self._lesson, self.lesson = None, None
                self.panels.show_lesson(None)
            self._shown()
            return True
        from ....reports import lessons

        try:
            shipped = lessons.shipped_lessons()
            if name not in shipped:
                raise ConfigError("lesson", f"{str(name)[:60]!r} is not a shipped lesson; "
                                  f"lessons: {', '.join(shipped)}")
            lesson = lessons.load_lesson(name)
        except ConfigError as exc:
            with self.lock:
                self.show_message(describe_error(exc), level="error")
                self.panels.show_lesson(self.lesson)
            return False
        return self._go(lesson, 0)

    def lesson_step(self, delta: int) -> bool:
        """Back (−1) or Next (+1): apply that step; False at either end."""
        with self.lock:
            lesson, shown = self._lesson, self.lesson
            if lesson is None or shown is None:
                self.show_message("choose a lesson first (Lessons tab)", level="warning")
                return False
            index = shown.index + int(delta)
            if not 0 <= index < len(lesson.steps):
                self.show_message(f"lesson {lesson.title}: no step {index + 1} (it has "
                                  f"{len(lesson.steps)})", level="warning")
                return False
        return self._go(lesson, index)

    def _go(self, lesson: Any, index: int) -> bool:
        """Show step ``index`` of ``lesson`` and apply its settings (one change)."""
        step = lesson.steps[index]
        document = step.document()
        with self.lock:
            planner_before = copy.deepcopy(self.settings.planner)
        where = f"lesson {lesson.title}, step {step.number} of {len(lesson.steps)}"

        def mutate(s: Settings) -> None:
            s.load_document(document)
        if not self.change(mutate, rerun=step.run == "vehicle", rebuild=True,
                           notice=f"{where}: {step.heading}"):
            return False
        view = LessonView(lesson.name, lesson.title, index, len(lesson.steps), step.heading,
                          step.text, step.look_at.text, step.run)
        with self.lock:
            self._lesson, self.lesson = lesson, view
            self.panels.show_lesson(view)
            replan = self.settings.planner != planner_before
            if step.run != "vehicle":
                self.show_message(f"{where}: {step.heading}"
                                  + ("; running…" if step.run in PLANNER_RUNS else ""))
        if replan or step.run in PLANNER_RUNS:
            self.cancel_planner()
        if step.run in PLANNER_RUNS:
            self.planner_request(step.run)  # shows the planner's scene when it arrives
        elif replan:
            self.planner_request("graph", show=False)
        if step.run == "vehicle" and self.view_mode != "vehicle":
            self.set_view("vehicle")
        self._shown()
        return True
