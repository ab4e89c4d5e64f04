"""The scene's playback (:class:`PlaybackPart`): which scene shows (the vehicles or the
planner), where in the shown run it is, and whether it moves; the app's animator thread
advances it (:meth:`PlaybackPart.tick`)."""

from __future__ import annotations

from typing import Any

from ..protocol import Playback, PlaybackView
from .base import SessionBase


class PlaybackPart(SessionBase):
    """Playback of the vehicle runs or the planner's flight (animator thread or a
    control)."""

    def __init__(self, **kw: Any) -> None:
        super().__init__(**kw)
        self.playback = Playback()
        self.view_mode = "vehicle"
        """The scene shown: "vehicle" or "planner"."""

    def duration(self) -> float:
        """Length (s) of what the scene plays in its current mode."""
        return self.view.duration(self.view_mode)

    def show_frame(self) -> None:
        self.view.show(self.playback.time, self.view_mode)

    def _sync_playback(self, *, throttle: bool = False) -> None:
        pb = self.playback
        self.panels.sync_playback(PlaybackView(pb.time, self.duration(), pb.playing),
                                  throttle=throttle)

    def tick(self, dt: float) -> None:
        """Advance playback by ``dt`` wall seconds (the app's animator calls this)."""
        if not self.playback.playing or not self.lock.acquire(blocking=False):
            return  # busy delivering: skip a frame rather than wait
        try:
            end = self.duration()
            if end <= 0:
                return
            t = self.playback.time + dt * self.settings.speed
            finished = False
            if t > end:
                t, finished = (0.0, False) if self.playback.loop else (end, True)
            self.playback.time = t
            self.playback.playing = not finished
            self.show_frame()
            self._sync_playback(throttle=not finished)
        finally:
            self.lock.release()

    def seek(self, t: float) -> None:
        """Show the run at ``t`` s; scrubbing pauses playback."""
        with self.lock:
            self.playback.time = min(max(float(t), 0.0), self.duration())
            self.playback.playing = False
            self.show_frame()
            self._sync_playback()

    def set_playing(self, playing: bool) -> None:
        """Play (from the start if at the end) or pause."""
        with self.lock:
            if playing and self.playback.time >= self.duration():
                self.playback.time = 0.0  # Play at the end replays
            self.playback.playing = playing
            self._sync_playback()

    def toggle_playing(self) -> None:
        with self.lock:
            self.set_playing(not self.playback.playing)

    def set_view(self, mode: str) -> None:
        """Show the "vehicle" or the "planner" scene, from its start."""
        with self.lock:
            self.view_mode = mode
            self.playback.time = 0.0
            self.view.set_mode(mode)
            self._sync_playback()
            self.show_frame()
            if self.client is not None:
                self.view.aim_camera(self.client.camera, mode)

