"""**Weights (log₁₀)**: one slider per entry of Q and R of the vehicle (log₁₀ of the weight;
Q's left end is 0), the weights as numbers and where they come from, and Reset weights."""

from __future__ import annotations

from typing import Any, Callable

import models

from ..settings import Settings
from ..settings.weights import LOG_MAX, LOG_MIN, LOG_STEP, to_log
from .base import FeaturePanel, put

WEIGHT_MARKS = ((-2, "0.01"), (0, "1"), (2, "100"))
"""Slider marks of a log₁₀ weight (the left end is 0 for Q, 1e-4 for R)."""


class WeightsPanel(FeaturePanel):
    """The Q and R sliders of the vehicle, the note of the weights, Reset weights."""

    def build(self, s: Settings) -> None:
        gui = self.gui
        self.folder = gui.add_folder("Weights (log₁₀)", order=30)
        with self.folder:
            self.note = gui.add_markdown("", order=0)
            self.reset = gui.add_button("Reset weights", order=1000)
        self.q: dict[str, Any] = {}
        self.r: dict[str, Any] = {}

    def wire(self) -> None:
        self.reset.on_click(self._change(lambda s: s.reset_weights(), resync=True))

    def rebuild(self, s: Settings) -> None:
        self._drop_vehicle_controls(s)
        self.q.clear()
        self.r.clear()
        spec = models.SPECS[s.model]
        q, r = s.weights()
        with self.folder:
            for kind, names, values, order, low, what, into in (
                    ("Q", spec.state_names, q, 10, "0", "{name}; leftmost = 0", self.q),
                    ("R", spec.input_names, r, 100, "1e-4", "input {name}", self.r)):
                for i, (name, value) in enumerate(zip(names, values)):
                    h = self.gui.add_slider(f"{kind}·{name}", LOG_MIN, LOG_MAX, LOG_STEP,
                                            round(to_log(value), 2), order=order + i,
                                            marks=((int(LOG_MIN), low), *WEIGHT_MARKS),
                                            hint="log₁₀ of the weight on "
                                                 + what.format(name=name))
                    self._on(h, self._weight_cb(kind, name))
                    into[name] = h
        self._vehicle_handles += [*self.q.values(), *self.r.values()]

    def sync(self, s: Settings) -> None:
        q, r = s.weights()
        spec = models.SPECS[s.model]
        for handles, names, values in ((self.q, spec.state_names, q),
                                       (self.r, spec.input_names, r)):
            for name, value in zip(names, values):
                if name in handles:
                    put(handles[name], round(to_log(value), 2))

    def refresh(self, s: Settings) -> None:
        q, r = s.weights()
        note = (f"Q = diag({', '.join(f'{v:g}' for v in q)})  \n"
                f"R = diag({', '.join(f'{v:g}' for v in r)})  \n"
                f"*{s.weights_source()}*")
        if self.note.content != note:
            self.note.content = note

    def _weight_cb(self, matrix: str, name: str) -> Callable[[Any], None]:
        model = self._built_for

        def cb(event: Any) -> None:
            if self._built_for != model:
                return  # a late event from a slider of the previous vehicle
            self.cmd.change(lambda s: s.set_weight(matrix, name, event.target.value)[1])
        return cb
