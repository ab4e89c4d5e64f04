"""The scenario's own controls — vehicle, controller, initial angles, reference steps, MPC
horizons, duration, the appendage's limits — their ranges, a new browser's scenario, and the
comparison vehicle's ("compare vehicles")."""

from __future__ import annotations

from typing import Any, Mapping

import models

from ....batch import study
from ....engine import defaults
from ....engine.scenario import CONTROLLERS, partner_model, transfer
from .fields import FieldRange
from .weights import gui_weights

CONTROLLER_LABELS: dict[str, str] = {
    "LQR": "lqr", "constrained LQR": "clqr", "MPC": "mpc", "A-MPC": "ampc",
    "A-MPC (LTV)": "ampc_ltv", "NMPC": "nmpc",
}
"""Dropdown label → scenario ``controller`` (every controller the engine has)."""
assert set(CONTROLLER_LABELS.values()) == set(CONTROLLERS)

BODY_ANGLE = {"birotor": "theta1", "birotor_appendage": "theta1", "quadrotor": "theta",
              "quadrotor_appendage": "theta"}
"""The body angle a new session starts tilted in (the thesis' test cases)."""
HOVER_ANGLE = {"theta2": 90.0}
"""Hover values (deg) of angles that are not 0 at hover: the rod hangs down at 90°."""

DURATION = FieldRange(1.0, 60.0, "s")
TAU_MAX = FieldRange(0.05, 50.0, "N·m")
TAU_RATE_MAX = FieldRange(0.1, 500.0, "N·m/s")
NP = FieldRange(2, 150, "steps", integer=True)
NC = FieldRange(1, 50, "steps", integer=True)
REFERENCE = FieldRange(-5.0, 5.0, "m")


def angle_range(state: str) -> FieldRange:
    """Initial-angle range (degrees) within which every model still means something."""
    if state == "theta2":
        return FieldRange(30.0, 150.0, "deg")  # absolute rod angle; hangs down at 90°
    if state in ("phi_a", "theta_a"):
        return FieldRange(-55.0, 55.0, "deg")
    if state == "psi":
        return FieldRange(-90.0, 90.0, "deg")
    return FieldRange(-60.0, 60.0, "deg")


def angle_states(model_name: str) -> tuple[str, ...]:
    """Angles (not rates) of a model: the initial-angle controls."""
    spec = models.SPECS[model_name]
    return tuple(n for n in spec.angle_states)


def position_states(model_name: str) -> tuple[str, ...]:
    """Positions of a model: the reference-step controls."""
    return tuple(n for n in models.SPECS[model_name].state_names if n in ("x", "y", "z"))


def has_appendage(model_name: str) -> bool:
    return bool(models.SPECS[model_name].appendage_states)


def default_horizons(model_name: str) -> tuple[int, int]:
    """(Np, Nc) of the thesis' MPC tuning (Tables 6.4/6.7), steps."""
    return defaults.horizons(model_name)


def default_scenario(model_name: str = "birotor_appendage") -> dict[str, Any]:
    """A new browser's scenario: Table 6.1's test case — tilted 5°, unit step in x, LQR
    with the thesis' weights (Q2: :func:`~.weights.gui_weights`, written out so that the
    file runs as the browser shows it)."""
    out: dict[str, Any] = {"model": model_name, "preset": "thesis", "controller": "lqr",
                           "duration": 10.0, "initial": {BODY_ANGLE[model_name]: 5.0},
                           "reference": {"x": 1.0}}
    own = gui_weights(model_name, "lqr")
    if own is not None:
        out["weights"] = {"Q": own[0], "R": own[1]}
    return out


def comparison_scenario(scenario: Mapping[str, Any]) -> dict[str, Any]:
    """The comparison vehicle's scenario ("compare vehicles"): an appendage vehicle's
    conventional partner exactly as a design study flies it (:func:`workbench.batch.study.
    partner_of`: :func:`transfer` without the appendage's own parameters, so a loaded
    study cell's appendage mass does not become the bi-rotor's design mass, quirk E1);
    a conventional vehicle's appendage counterpart by :func:`transfer`."""
    model = scenario.get("model", "birotor_appendage")
    if model in models.CONVENTIONAL_OF:
        return study.partner_of(scenario)
    return transfer(scenario, partner_model(model))
