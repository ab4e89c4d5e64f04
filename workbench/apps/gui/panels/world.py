"""**Disturbances & sensors**: a gust (axis, start, peak, duration), turbulence RMS, a noise
level, the estimator, the plant's mass mismatch and the reference (the step sliders or a
shipped trajectory). Each control hands :meth:`~..settings.Settings.set_world` to the
session; what each writes to the scenario is :mod:`..settings.world`'s (docs/gui.md)."""

from __future__ import annotations

import math
from typing import Any, Callable

import models
from models.spec import FORCE_AXES

from ..settings import Settings
from ..settings.world import (ESTIMATORS, GUST_DEFAULTS, GUST_DURATION, GUST_START,
                              MASS_MISMATCH, NOISE_LEVEL, STEP, check_gust_value, peak_range,
                              reference_choices, rms_range, trajectory_states)
from .base import FeaturePanel, clip, put
from .vehicle import VehiclePanel


class WorldPanel(FeaturePanel):
    """The folder's controls; the step sliders it hands back on "reference = step" are the
    :class:`~.vehicle.VehiclePanel`'s."""

    def __init__(self, *shared: Any, vehicle: VehiclePanel) -> None:
        super().__init__(*shared)
        self.vehicle = vehicle

    def build(self, s: Settings) -> None:
        gui = self.gui
        c = s.world_controls()
        axis = c.axis or GUST_DEFAULTS["axis"]
        with gui.add_folder("Disturbances & sensors", order=55, expand_by_default=False):
            self.gust = gui.add_checkbox("gust", c.gust, hint="a 1 − cos gust on the axis "
                                         "below: one [[disturbances]] entry of kind gust")
            self.axis = gui.add_dropdown("axis", models.SPECS[s.model].disturbance_axes,
                                         initial_value=axis,
                                         hint="the gust's and the turbulence's: a force along "
                                              "a world axis (N; z down on the quadrotors) or "
                                              "a torque about a body axis (N·m)")
            rng = peak_range(axis)
            self.start = gui.add_slider("gust start (s)", GUST_START.low, GUST_START.high, 0.1,
                                        clip(c.start, GUST_START))
            self.magnitude = gui.add_slider(_label("gust peak", axis), rng.low, rng.high,
                                            _step(axis), clip(c.magnitude, rng))
            self.duration = gui.add_slider("gust duration (s)", GUST_DURATION.low,
                                           GUST_DURATION.high, 0.05,
                                           clip(c.duration, GUST_DURATION))
            rng = rms_range(axis)
            self.turbulence = gui.add_slider(_label("turbulence RMS", axis), rng.low, rng.high,
                                             _step(axis) / 2, clip(c.turbulence, rng),
                                             hint="Gauss–Markov over the whole run, 0.3 s "
                                                  "correlation, seed 1; 0: off")
            self.noise = gui.add_slider("noise level (×)", NOISE_LEVEL.low, NOISE_LEVEL.high,
                                        0.1, clip(c.noise, NOISE_LEVEL),
                                        hint="σ on every measured state: level × 1 cm, 1 cm/s, "
                                             "0.5°, 0.5°/s; 0: exact states")
            self.estimator = gui.add_dropdown("estimator", ESTIMATORS,
                                              initial_value=c.estimator,
                                              hint="none: the controller sees the noisy "
                                                   "reading; kalman (at hover) or ekf")
            self.mass = gui.add_slider("mass mismatch (%)", MASS_MISMATCH.low,
                                       MASS_MISMATCH.high, 1.0, clip(c.mass, MASS_MISMATCH),
                                       hint="the plant's body mass M against the design "
                                            "model's (a payload; the appendage stays nominal)")
            self.reference = gui.add_dropdown("reference", reference_choices(),
                                              initial_value=c.reference,
                                              hint="step: the step sliders; or a shipped "
                                                   "trajectory (static/trajectories)")
            self.note = gui.add_markdown("")

    def wire(self) -> None:
        self._on(self.gust, lambda e: self.cmd.change(lambda s: s.set_world(
            gust=bool(e.target.value), axis=self.axis.value, start=self.start.value,
            magnitude=self.magnitude.value, duration=self.duration.value)))
        self._on(self.axis, self._axis_cb)
        for key, handle in (("start", self.start), ("magnitude", self.magnitude),
                            ("duration", self.duration)):
            self._on(handle, self._gust_cb(key))
        self._on(self.turbulence, lambda e: self.cmd.change(lambda s: s.set_world(
            axis=self.axis.value, turbulence=e.target.value)))
        self._on(self.noise, lambda e: self.cmd.change(
            lambda s: s.set_world(noise=e.target.value)))
        self._on(self.estimator, lambda e: self.cmd.change(
            lambda s: s.set_world(estimator=e.target.value)))
        self._on(self.mass, lambda e: self.cmd.change(
            lambda s: s.set_world(mass=e.target.value)))
        self._on(self.reference, lambda e: self.cmd.change(lambda s: s.set_world(
            reference=e.target.value,
            steps={n: h.value for n, h in self.vehicle.reference.items()}), resync=True))

    def sync(self, s: Settings) -> None:
        c = s.world_controls()
        axes = models.SPECS[s.model].disturbance_axes
        if tuple(self.axis.options) != axes:
            self.axis.options = axes
        axis = c.axis or (self.axis.value if self.axis.value in axes else axes[0])
        put(self.axis, axis)
        self._ranges(axis)
        put(self.gust, c.gust)
        for handle, value, rng in ((self.start, c.start, GUST_START),
                                   (self.magnitude, c.magnitude, peak_range(axis)),
                                   (self.duration, c.duration, GUST_DURATION)):
            if not c.gust and math.isfinite(handle.value):  # off: the sliders keep what
                value = handle.value  # the gust will start with (in range)
            put(handle, clip(value, rng))  # (a file's value beyond it: the file keeps it)
        put(self.turbulence, clip(c.turbulence, rms_range(axis)))
        put(self.noise, clip(round(c.noise, 4), NOISE_LEVEL))
        put(self.estimator, c.estimator)
        put(self.mass, clip(c.mass, MASS_MISMATCH))
        put(self.reference, c.reference)

    def refresh(self, s: Settings) -> None:
        c = s.world_controls()
        lines = []
        if c.reference != STEP:
            lines.append(f"*{c.reference}*: {', '.join(trajectory_states(s.model, c.reference))}"
                         f" follow the file (run: {s.scenario.get('duration', 10.0):g} s)")
        if not c.noise_uniform:
            lines.append("*noise*: the file's own σ per state (moving the slider rewrites it)")
        text = "  \n".join(lines)
        if self.note.content != text:
            self.note.content = text

    # -- callbacks ------------------------------------------------------------------------
    def _axis_cb(self, event: Any) -> None:
        axis = event.target.value
        if self.gust.value or self.turbulence.value > 0:
            self.cmd.change(lambda s: s.set_world(axis=axis), resync=True)
        else:  # nothing acts yet: checked, and the sliders take the axis' ranges
            self.cmd.change(lambda s: s.set_world(axis=axis), rerun=False, resync=True)

    def _gust_cb(self, key: str) -> Callable[[Any], None]:
        def cb(event: Any) -> None:
            value = event.target.value
            if self.gust.value:
                self.cmd.change(lambda s: s.set_world(**{key: value}))
            else:  # the slider alone does not switch the gust on; still check the value
                axis = self.axis.value
                self.cmd.change(lambda s: check_gust_value(key, value, axis)[1],
                                rerun=False, resync=True)
        return cb

    def _ranges(self, axis: str) -> None:
        """The peak and RMS sliders in the axis' unit and range (force or torque)."""
        for handle, rng, what, step in (
                (self.magnitude, peak_range(axis), "gust peak", _step(axis)),
                (self.turbulence, rms_range(axis), "turbulence RMS", _step(axis) / 2)):
            label = _label(what, axis)
            if handle.label != label:
                handle.label = label
                handle.min, handle.max, handle.step = rng.low, rng.high, step
                handle.precision = 3 if step < 0.01 else 2
                put(handle, clip(handle.value, rng))


def _label(what: str, axis: str) -> str:
    return f"{what} ({'N' if axis in FORCE_AXES else 'N·m'})"


def _step(axis: str) -> float:
    return 0.1 if axis in FORCE_AXES else 0.01
