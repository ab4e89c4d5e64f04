"""The thesis' MPC tuning as data: Tables 6.4 and 6.7 (horizons, bounds, weights) and
where a parameter preset departs from them (thesis-notes R7).

Read by the solver (:func:`controllers.mpc.thesis_mpc`) and by the engine (scenario
defaults, the planner's tracker); knows nothing of the solver.
"""

from __future__ import annotations

import math
from typing import Any

from models.errors import ConfigError

_PI = math.pi
_INF = math.inf

THESIS_MPC: dict[str, dict[str, Any]] = {
    # Table 6.4 (planar) and Table 6.7 (3-D) [T]; outputs are the full state in model order.
    # The quadrotors' output weights are not printed: thesis-notes §12.3 [R] defaults (φ, θ 10).
    "birotor": {
        "Np": 45, "Nc": 6,
        "u_min": (0.0, 0.0), "u_max": (30.0, 30.0),
        "y_min": (-30.0, -30.0, -_PI / 3, -_INF, -_INF, -_INF),
        "y_max": (30.0, 30.0, _PI / 3, _INF, _INF, _INF),
        "input_weights": (1.0, 1.0),
        "input_rate_weights": (0.1, 0.1),
        "output_weights": (1.0, 1.0, 10.0, 1.0, 1.0, 1.0),
    },
    "birotor_appendage": {
        "Np": 45, "Nc": 10,
        "u_min": (0.0, 0.0, -5.0), "u_max": (30.0, 30.0, 5.0),
        "y_min": (-30.0, -30.0, -_PI / 3, _PI / 6, -_INF, -_INF, -_INF, -_INF),
        "y_max": (30.0, 30.0, _PI / 3, 5 * _PI / 6, _INF, _INF, _INF, _INF),
        "input_weights": (1.0, 1.0, 0.1),
        "input_rate_weights": (0.1, 0.1, 0.1),
        "output_weights": (1.0, 1.0, 10.0, 0.1, 1.0, 1.0, 1.0, 0.1),
    },
    "quadrotor": {
        "Np": 35, "Nc": 5,
        "u_min": (0.0, -5.0, -5.0, -0.55), "u_max": (100.0, 5.0, 5.0, 0.55),
        "y_min": (-30.0, -30.0, 0.0, -_PI / 3, -_PI / 3, -_PI / 3) + (-_INF,) * 6,
        "y_max": (30.0, 30.0, 30.0, _PI / 3, _PI / 3, _PI / 3) + (_INF,) * 6,
        "input_weights": (1.0, 1.0, 1.0, 1.0),
        "input_rate_weights": (0.1, 0.1, 0.1, 0.1),
        "output_weights": (1.0, 1.0, 1.0, 10.0, 10.0, 1.0) + (1.0,) * 6,
    },
    "quadrotor_appendage": {
        "Np": 30, "Nc": 4,
        "u_min": (0.0, -5.0, -5.0, -0.55, -5.0, -5.0),
        "u_max": (100.0, 5.0, 5.0, 0.55, 5.0, 5.0),
        "y_min": (-30.0, -30.0, 0.0) + (-_PI / 3,) * 5 + (-_INF,) * 8,
        "y_max": (30.0, 30.0, 30.0) + (_PI / 3,) * 5 + (_INF,) * 8,
        "input_weights": (1.0, 1.0, 1.0, 1.0, 0.01, 0.01),
        "input_rate_weights": (0.1, 0.1, 0.1, 0.1, 0.01, 0.01),
        # Not printed. φ, θ 10 and every other state 1: the text says only that φ and θ were
        # weighted more, so Q2 extends Q1's weights. Not the suggested 0.1 on the appendage
        # (thesis-notes R4, mirroring Table 6.4): on SI weights both fly, but with 0.1 the
        # torque-rich appendage (±5 N·m on 0.017 kg·m²) swings 2–3 times as far under A-MPC
        # (13° against 5.5° from φ(0) = θ(0) = 10°) and OSQP needs up to 545 iterations from
        # θ(0) = 50° (experiment mpc_scaling; docs/thesis-notes.md).
        "output_weights": (1.0, 1.0, 1.0, 10.0, 10.0) + (1.0,) * 11,
    },
}
"""Tables 6.4 and 6.7 as data: horizons (steps), bounds (SI, ±inf: unbounded), weights."""


PRESET_MPC_CHANGES: dict[str, dict[str, dict[str, Any]]] = {
    # thesis-notes R7. Under `consistent` the joint torque's reaction acts on the body (E2):
    # with Table 6.4's rate weight 0.1 on τ, A-MPC from θ1(0) = 50° rides a period-2
    # oscillation of the torque into the thrusts (F1 varies by 41 N in 10 s; an independent
    # implementation of the same A-MPC: 44 N). A dearer torque move (0.3) flies every case
    # of both presets' matrix within its bounds at ≤ 23 N. `thesis` keeps the tables as printed.
    "consistent": {"birotor_appendage": {"input_rate_weights": (0.1, 0.1, 0.3)}},
}
"""Where a preset's MPC tuning departs from :data:`THESIS_MPC` (preset → model → keys)."""


def mpc_tuning(model_name: str, preset: str = "thesis") -> dict[str, Any]:
    """The MPC tuning of ``model_name`` under ``preset``: Tables 6.4/6.7
    (:data:`THESIS_MPC`) with the preset's changes (:data:`PRESET_MPC_CHANGES`)."""
    try:
        table = THESIS_MPC[model_name]
    except KeyError:
        raise ConfigError("model", f"no thesis MPC tuning for {model_name!r}") from None
    return {**table, **PRESET_MPC_CHANGES.get(preset, {}).get(model_name, {})}
