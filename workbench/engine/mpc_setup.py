"""Scenario → MPC / A-MPC controller, with the thesis' Table 6.4 / 6.7 tuning as defaults."""

from __future__ import annotations

import numpy as np

from controllers import diagonal
from controllers.mpc import MPC, thesis_mpc
from controllers.reference import Reference
from controllers.tuning import THESIS_MPC
from controllers.weights import spans
from models import ConfigError, Model

from .scenario import Scenario

_MPC_OPTIONS = {"Np": "Np", "Nc": "Nc", "input_rate_weights": "input_rate_weights",
                "soft": "soft", "slack_weight": "slack_weight", "terminal": "terminal",
                "weighting": "weighting"}
# [mpc] weighting = "scaled" reads the weights in MATLAB's toolbox convention, on variables
# divided by scale factors: the spans of thesis-notes §10, or [mpc] scale = { x = 10.0, … }.
# [mpc] max_iter = N caps OSQP's iterations of a warm-started step (default 4000,
# controllers.mpc.OSQP_SETTINGS; a cold start keeps at least its own 10000). A step that
# hits it ends "maximum iterations reached" and falls back (previous plan, then LQR); the
# result's ``solver`` record counts it under failure_reasons / fallbacks.


def build_mpc(model: Model, scn: Scenario, *, reference: Reference, lower: np.ndarray,
              upper: np.ndarray) -> tuple[MPC, np.ndarray, np.ndarray]:
    """The controller and the (Q, R) its cost amounts to on SI variables.

    ``[weights]`` Q / R give the MPC output / input weights — the cost's diagonals on SI
    variables (thesis-notes R1), or with ``[mpc] weighting = "scaled"`` weights on scaled
    variables (toolbox convention, thesis-notes §10); ``[mpc]`` the horizons, rate weights,
    soft bounds, slack weight and ``preview``; ``[limits]`` the input bounds and
    ``tau_rate_max``. ``reference`` is the scenario's r(t): a set point (r(0), as before) or,
    when it moves, tracked by every step over the horizon (``preview``, default) or held.
    """
    table = THESIS_MPC[model.name]
    out_w = diagonal(scn.weights.get("Q", table["output_weights"]), model.state_names,
                     "weights.Q").diagonal()
    in_w = diagonal(scn.weights.get("R", table["input_weights"]), model.input_names,
                    "weights.R").diagonal()
    if in_w.min() <= 0:
        bad = model.input_names[int(np.argmin(in_w))]
        raise ConfigError("weights.R", f"entry {bad} is 0: every input needs a weight > 0")
    kw = {"mode": scn.controller, "Ts": scn.sample_time, "x_ref": reference.value,
          "reference": reference, "preview": scn.mpc.get("preview", True),
          "output_weights": out_w, "input_weights": in_w, "u_min": lower, "u_max": upper}
    for key, target in _MPC_OPTIONS.items():
        if key in scn.mpc:
            kw[target] = scn.mpc[key]
    if "max_iter" in scn.mpc:  # ranges of every [mpc] value: Scenario.validate
        kw["solver_settings"] = {"max_iter": scn.mpc["max_iter"]}
    if "tau_rate_max" in scn.limits:
        if not model.spec.appendage_inputs:
            raise ConfigError("limits.tau_rate_max", f"{model.name} has no appendage torque")
        kw["tau_rate_max"] = scn.limits["tau_rate_max"]
    if kw.get("weighting", "si") == "scaled":
        scale = scn.mpc.get("scale", {})
        kw["scale"] = spans(model, {k: float(v) for k, v in scale.items()})
    elif "scale" in scn.mpc:
        raise ConfigError("mpc.scale", "scale factors apply only with weighting = 'scaled'")
    controller = thesis_mpc(model, **kw)
    return controller, np.diag(controller.Qy), np.diag(controller.Ru)
