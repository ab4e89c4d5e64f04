"""**Playback**: which scene shows (the vehicles or the planner), Play / Pause, the time
slider and the speed; the session moves the time (:meth:`PlaybackPanel.show`)."""

from __future__ import annotations

import time

from ..protocol import PlaybackView
from ..settings import Settings
from ..settings.view import SPEED
from .base import FeaturePanel, put


class PlaybackPanel(FeaturePanel):
    """scene (Vehicle / Planner), Play / Pause, time (s), speed (×)."""

    def build(self, s: Settings) -> None:
        gui = self.gui
        self._last_slider_sync = 0.0
        with gui.add_folder("Playback", order=80):
            self.scene = gui.add_button_group("scene", ("Vehicle", "Planner"))
            self.play = gui.add_button("Pause")
            self.time = gui.add_slider("time (s)", 0.0, 10.0, 0.01, 0.0)
            self.speed = gui.add_slider("speed (×)", SPEED.low, SPEED.high, 0.1, s.speed)

    def wire(self) -> None:
        self.scene.on_click(lambda e: self.cmd.set_view(e.target.value.lower()))
        self.play.on_click(lambda e: self.cmd.toggle_playing())
        self._on(self.time, lambda e: self.cmd.seek(e.target.value))
        self._on(self.speed, lambda e: self.cmd.change(lambda s: s.set_speed(e.target.value),
                                                       rerun=False))

    def sync(self, s: Settings) -> None:
        put(self.speed, s.speed)

    def show(self, view: PlaybackView, *, throttle: bool = False) -> None:
        """Time slider range/position and the play button's label."""
        now = time.monotonic()
        if throttle and now - self._last_slider_sync < 0.25:
            return  # the slider follows at 4 Hz; the scene moves at the animator's rate
        self._last_slider_sync = now
        with self.quietly():
            end = max(view.end, 0.01)
            if abs(self.time.max - end) > 1e-9:
                self.time.max = end
            put(self.time, round(min(view.time, end), 2))
            label = "Pause" if view.playing else "Play"
            if self.play.label != label:
                self.play.label = label
