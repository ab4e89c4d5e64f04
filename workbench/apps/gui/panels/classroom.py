"""The class, at the top of the controls: a student's **Follow presenter** checkbox (while
ticked, this browser mirrors the presenter and its other controls are read-only), or the
presenter's own line (how many follow)."""

from __future__ import annotations

from typing import Any

from ..protocol import ClassroomView
from ..settings import Settings
from .base import FeaturePanel


class ClassroomPanel(FeaturePanel):
    """Follow presenter (a student), or who follows (the presenter)."""

    def build(self, s: Settings) -> None:
        gui = self.gui
        self.follow = gui.add_checkbox(
            "Follow presenter", False, order=2,
            hint="show what the presenter shows (vehicle, settings, results, playback, tab), "
                 "controls read-only; untick to go on from the presenter's settings in "
                 "your own session (the presenter is not affected)")
        self.note = gui.add_markdown("", order=3, visible=False)

    def wire(self) -> None:
        self._on(self.follow, lambda e: self.cmd.follow(bool(e.target.value)))

    def controls(self) -> list[Any]:
        return []  # the checkbox stays usable while following: it is the way out

    def show(self, view: ClassroomView) -> None:
        """The checkbox (a student's) or the presenter's line. The checkbox's value is
        only ever the user's: a browser's tick may arrive while this runs, and putting the
        session's state back into it would undo that tick before its callback reads it."""
        student = view.available and not view.presenter
        if self.follow.visible != student:
            self.follow.visible = student
        if view.presenter:
            who = {0: "nobody follows yet", 1: "1 student follows"}.get(
                view.followers, f"{view.followers} students follow")
            note = f"**Presenter**: {who} (they tick *Follow presenter*)"
        elif view.following and not view.presenter_here:
            note = "*waiting for the presenter to connect*"
        elif view.following:
            note = "*following the presenter: controls are read-only*"
        else:
            note = ""
        if self.note.content != note:
            self.note.content = note
        if self.note.visible != bool(note):
            self.note.visible = bool(note)
