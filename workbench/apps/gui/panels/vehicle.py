"""The scenario's own controls: **Vehicle** (model, preset, controller, compare vehicles),
**Initial angles & reference steps** (one slider per angle and position of the vehicle),
**MPC horizons** and **Simulation** (duration)."""

from __future__ import annotations

from typing import Any, Callable

import models

from ....engine.defaults import MPC_MODES
from ..settings import Settings
from ..settings.fields import FieldRange
from ..settings.vehicle import (CONTROLLER_LABELS, DURATION, NC, NP, REFERENCE, angle_range,
                                angle_states, position_states)
from .base import LABEL_BY_CONTROLLER, MODEL_BY_TITLE, TITLES, FeaturePanel, clip, put


class VehiclePanel(FeaturePanel):
    """Model, preset, controller and compare; the initial angles and reference steps of
    the vehicle; the MPC horizons (MPC controllers only) and the run's duration."""

    def build(self, s: Settings) -> None:
        gui = self.gui
        with gui.add_folder("Vehicle", order=10):
            self.model = gui.add_dropdown("model", list(TITLES.values()),
                                          initial_value=TITLES[s.model])
            self.preset = gui.add_dropdown("preset", list(models.PRESETS),
                                           initial_value=s.scenario.get("preset", "thesis"),
                                           hint="thesis: as published (quirks E1, E2, E7); "
                                                "consistent: one parameter set")
            self.controller = gui.add_dropdown("controller", list(CONTROLLER_LABELS),
                                               initial_value=LABEL_BY_CONTROLLER[s.controller],
                                               hint="LQR family or MPC family (MPC, A-MPC, "
                                                    "A-MPC along the prediction, NMPC)")
            self.compare = gui.add_checkbox("compare vehicles", s.compare,
                                            hint="also fly the conventional / appendage "
                                                 "vehicle with the same scenario and weights")
        self.ir_folder = gui.add_folder("Initial angles & reference steps", order=50)
        self.initial: dict[str, Any] = {}
        self.reference: dict[str, Any] = {}
        with gui.add_folder("MPC horizons", order=60, expand_by_default=False):
            np_, nc = s.horizons()
            self.np_ = gui.add_slider("Np (steps)", int(NP.low), int(NP.high), 1,
                                      min(max(np_, int(NP.low)), int(NP.high)))
            self.nc = gui.add_slider("Nc (steps)", int(NC.low), int(NC.high), 1,
                                     min(max(nc, int(NC.low)), int(NC.high)))
        with gui.add_folder("Simulation", order=70):
            self.duration = gui.add_slider("duration (s)", DURATION.low, DURATION.high,
                                           0.5, float(s.scenario.get("duration", 10.0)))

    def wire(self) -> None:
        # An unknown title or label (a client can send any string) passes through as
        # itself, so the setter refuses it with the allowed names.
        self._on(self.model, lambda e: self.cmd.change(
            lambda s: s.set_model(MODEL_BY_TITLE.get(e.target.value, e.target.value))))
        self._on(self.preset, lambda e: self.cmd.change(
            lambda s: s.set_choice("preset", e.target.value)))
        self._on(self.controller, lambda e: self.cmd.change(lambda s: s.set_choice(
            "controller", CONTROLLER_LABELS.get(e.target.value, e.target.value))))
        self._on(self.compare, lambda e: self.cmd.change(
            lambda s: setattr(s, "compare", bool(e.target.value))))
        self._on(self.np_, self._value_cb("mpc.Np", NP))
        self._on(self.nc, self._value_cb("mpc.Nc", NC))
        self._on(self.duration, self._value_cb("duration", DURATION))

    def rebuild(self, s: Settings) -> None:
        self._drop_vehicle_controls(s)
        self.initial.clear()
        self.reference.clear()
        with self.ir_folder:
            for name in angle_states(s.model):
                rng = angle_range(name)
                hint = f"initial {name}" + (" — absolute; hangs down at 90°"
                                            if name == "theta2" else "")
                h = self.gui.add_slider(f"{name}(0) (deg)", rng.low, rng.high, 0.5,
                                        clip(s.initial(name), rng), hint=hint)
                self._on(h, self._value_cb(f"initial.{name}", rng))
                self.initial[name] = h
            for name in position_states(s.model):
                rng = REFERENCE
                hint = "set point; z points down for the quadrotors" if name == "z" else "set point"
                h = self.gui.add_slider(f"{name} step (m)", rng.low, rng.high, 0.1,
                                        clip(s.reference(name), rng), hint=hint)
                self._on(h, self._value_cb(f"reference.{name}", rng))
                self.reference[name] = h
        self._vehicle_handles += [*self.initial.values(), *self.reference.values()]

    def sync(self, s: Settings) -> None:
        put(self.model, TITLES[s.model])
        put(self.preset, s.scenario.get("preset", "thesis"))
        put(self.controller, LABEL_BY_CONTROLLER[s.controller])
        put(self.compare, s.compare)
        for name, h in self.initial.items():
            put(h, s.initial(name))
        moving = s.moving_states()  # a trajectory or time table: no step (the slider
        for name, h in self.reference.items():  # keeps its value for "reference = step")
            h.disabled = name in moving
            if name not in moving:
                put(h, s.reference(name))
        np_, nc = s.horizons()
        put(self.np_, np_)
        put(self.nc, nc)
        self.np_.disabled = self.nc.disabled = s.controller not in MPC_MODES
        put(self.duration, float(s.scenario.get("duration", 10.0)))

    def _value_cb(self, key: str, rng: FieldRange) -> Callable[[Any], None]:
        model = self._built_for
        per_vehicle = key.split(".")[0] in ("initial", "reference")

        def cb(event: Any) -> None:
            if per_vehicle and self._built_for != model:
                return
            self.cmd.change(lambda s: s.set_value(key, event.target.value, rng)[1])
        return cb
