"""**Appendage limits**: the joint's torque limit and (MPC controllers) its rate limit, each
switched on by its checkbox; the folder shows for a vehicle with an appendage only."""

from __future__ import annotations

from typing import Any, Callable

from ....engine.defaults import MPC_MODES
from ..settings import Settings
from ..settings.fields import FieldRange, check_number
from ..settings.vehicle import TAU_MAX, TAU_RATE_MAX, has_appendage
from .base import FeaturePanel, put


class LimitsPanel(FeaturePanel):
    """limit torque / τ_max, limit torque rate / τ rate max."""

    def build(self, s: Settings) -> None:
        gui = self.gui
        self.folder = gui.add_folder("Appendage limits", order=40)
        with self.folder:
            self.tau_on = gui.add_checkbox("limit torque", False, hint="saturate |τ| ≤ τ_max")
            self.tau_max = gui.add_slider("τ_max (N·m)", TAU_MAX.low, TAU_MAX.high, 0.05, 5.0)
            self.rate_on = gui.add_checkbox("limit torque rate", False,
                                            hint="|Δτ| ≤ rate·Ts (MPC controllers only)")
            self.rate_max = gui.add_slider("τ rate max (N·m/s)", TAU_RATE_MAX.low,
                                           TAU_RATE_MAX.high, 0.1, 50.0)

    def wire(self) -> None:
        for key, toggle, slider, rng in (
                ("limits.tau_max", self.tau_on, self.tau_max, TAU_MAX),
                ("limits.tau_rate_max", self.rate_on, self.rate_max, TAU_RATE_MAX)):
            self._on(toggle, lambda e, k=key, h=slider, r=rng: self.cmd.change(
                lambda s: s.set_limit(k, e.target.value, h.value, r)))
            self._on(slider, self._limit_cb(key, toggle, rng))

    def sync(self, s: Settings) -> None:
        limits = s.scenario.get("limits", {})
        self.folder.visible = has_appendage(s.model)
        for key, toggle, slider in (("tau_max", self.tau_on, self.tau_max),
                                    ("tau_rate_max", self.rate_on, self.rate_max)):
            put(toggle, key in limits)
            if key in limits:
                put(slider, float(limits[key]))
        self.rate_on.disabled = self.rate_max.disabled = s.controller not in MPC_MODES

    def _limit_cb(self, key: str, toggle: Any, rng: FieldRange) -> Callable[[Any], None]:
        def cb(event: Any) -> None:
            if toggle.value:
                self.cmd.change(lambda s: s.set_value(key, event.target.value, rng)[1])
            else:  # the slider alone does not switch the limit on; still check the value
                self.cmd.change(lambda s: check_number(key, event.target.value, rng)[1],
                                rerun=False, resync=True)
        return cb
