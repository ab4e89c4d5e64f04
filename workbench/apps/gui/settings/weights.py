"""The weights the sliders show: the engine's defaults (:mod:`workbench.engine.defaults`),
where the browser departs from them, Bryson's rule, and the log₁₀ slider scale."""

from __future__ import annotations

import math

import models

from ....engine import closed_loop as engine, defaults
from ....engine.scenario import Scenario
from .fields import FieldRange

LOG_MIN, LOG_MAX, LOG_STEP = -4.0, 3.0, 0.1
"""Weight sliders move log₁₀ of the weight; a Q (or MPC output) weight at LOG_MIN is 0."""
WEIGHT_LOG = FieldRange(LOG_MIN, LOG_MAX, "log₁₀")


def default_weights(model_name: str, controller: str) -> tuple[list[float], list[float]]:
    """The weights the engine uses when a scenario gives none: the thesis' LQR weights, or
    the MPC output/input weights of Tables 6.4/6.7 for the MPC controllers."""
    return defaults.weights(model_name, controller)


def gui_weights(model_name: str, controller: str) -> tuple[list[float], list[float]] | None:
    """The browser's own (Q, R) where it departs from the engine's defaults (LQR family,
    :data:`workbench.engine.defaults.GUI_LQR_WEIGHTS`: why there), else None."""
    own = defaults.weights(model_name, controller, browser=True)
    return None if own == defaults.weights(model_name, controller) else own


def bryson_weights(model_name: str, preset: str) -> tuple[list[float], list[float]]:
    """(Q, R) diagonals of Bryson's rule for this vehicle, as the engine computes them for
    a scenario with ``weights.bryson = true``."""
    scn = Scenario(model=model_name, preset=preset, weights={"bryson": True})
    Q, R = engine.weights(models.get(model_name, preset), scn)
    return [float(v) for v in Q.diagonal()], [float(v) for v in R.diagonal()]


def to_log(weight: float) -> float:
    """Slider position of a weight (0 → LOG_MIN)."""
    if weight <= 0:
        return LOG_MIN
    return min(max(math.log10(weight), LOG_MIN), LOG_MAX)


def from_log(position: float, *, zero_at_min: bool) -> float:
    """Weight at a slider position; rounded so that files show 0.01, not 0.010000000000000002."""
    if zero_at_min and position <= LOG_MIN + 1e-9:
        return 0.0
    return float(f"{10.0 ** position:.4g}")
