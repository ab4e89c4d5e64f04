"""Per-model defaults the thesis uses when a scenario leaves a setting out, and where the
browser departs from them (and why): the one place the engine, the CLI and the GUI ask
"what are the defaults for this model and controller".

The MPC tuning itself (Tables 6.4/6.7: horizons, weights, state and input bounds) lives in
:data:`controllers.tuning.THESIS_MPC`; the functions here read it from there.
"""

from __future__ import annotations

from controllers.modes import MPC_MODES
from controllers.tuning import THESIS_MPC, mpc_tuning

LQR_WEIGHTS: dict[str, tuple[list[float], list[float]]] = {
    # First-approach weights (6.3) and (6.6); appendage states unweighted, torque 0.01 (§11.2).
    "birotor": ([1] * 6, [1, 1]),
    "birotor_appendage": ([1, 1, 1, 0, 1, 1, 1, 0], [1, 1, 0.01]),
    "quadrotor": ([1] * 12, [1] * 4),
    "quadrotor_appendage": ([1, 1, 1, 1, 1, 1, 0, 0, 1, 1, 1, 1, 1, 1, 0, 0],
                            [1, 1, 1, 1, 0.01, 0.01]),
}

GUI_LQR_WEIGHTS: dict[str, tuple[list[float], list[float]]] = {
    # Where the first-approach weights do not fly within the vehicle's bounds from the GUI's
    # default scenario (5° tilt, unit step in x). The engine's default (a scenario file
    # without [weights]) stays the thesis' first approach.
    # P2: with θ2 unweighted and τ at 0.01 the appendage swings to 10° (its joint range is
    # 30°–150°) and asks 13.4 N·m of a ±5 N·m joint. The Table 6.4 weights' appendage entries
    # (0.1 on θ2, θ̇2 and on τ) keep it within 76°–102° and τ within 4.6 N·m (both presets).
    "birotor_appendage": ([1, 1, 1, 0.1, 1, 1, 1, 0.1], [1, 1, 0.1]),
    # Q2: with the appendage states unweighted, the nonlinear plant drifts to the appendage's
    # singularity (E15; θa passes −180° at t ≈ 2 s). 0.1 on the appendage angles and rates,
    # as Table 6.5's rows 6–8 and Fig. 6.11's third case use, flies.
    "quadrotor_appendage": ([1, 1, 1, 1, 1, 1, 0.1, 0.1, 1, 1, 1, 1, 1, 1, 0.1, 0.1],
                            [1, 1, 1, 1, 0.01, 0.01]),
}
"""The browser's LQR / constrained-LQR weights per model (others: :data:`LQR_WEIGHTS`)."""


def weights(model_name: str, controller: str, *, browser: bool = False
            ) -> tuple[list[float], list[float]]:
    """(Q, R) diagonals a run of ``controller`` uses when its scenario gives none: the
    thesis' first-approach LQR weights (6.3)/(6.6) for the LQR family, the Tables 6.4/6.7
    output and input weights for the MPC family. ``browser``: the browser's own LQR-family
    weights where it departs from the thesis' (:data:`GUI_LQR_WEIGHTS`)."""
    if controller in MPC_MODES:
        table = THESIS_MPC[model_name]
        return list(table["output_weights"]), list(table["input_weights"])
    q, r = (GUI_LQR_WEIGHTS if browser and model_name in GUI_LQR_WEIGHTS
            else LQR_WEIGHTS)[model_name]
    return list(q), list(r)


def horizons(model_name: str) -> tuple[int, int]:
    """(Np, Nc) of the thesis' MPC tuning (Tables 6.4/6.7), steps."""
    table = THESIS_MPC[model_name]
    return int(table["Np"]), int(table["Nc"])


def input_bounds(model_name: str) -> tuple[list[float], list[float]]:
    """Input bounds (lower, upper) of Tables 6.4/6.7, SI: what constrained LQR and MPC
    respect and what a run is judged against."""
    table = THESIS_MPC[model_name]
    return list(table["u_min"]), list(table["u_max"])


def state_bounds(model_name: str) -> tuple[list[float], list[float]]:
    """State bounds (lower, upper) of Tables 6.4/6.7, SI (±inf: unbounded)."""
    table = THESIS_MPC[model_name]
    return list(table["y_min"]), list(table["y_max"])


def mpc_departures(model_name: str, preset: str) -> dict[str, list[float]]:
    """Where ``preset``'s MPC tuning (:func:`controllers.tuning.mpc_tuning`) departs from
    Tables 6.4/6.7 for ``model_name`` (key → value; empty for ``thesis``; thesis-notes R7)."""
    table = THESIS_MPC[model_name]
    return {key: list(value) for key, value in mpc_tuning(model_name, preset).items()
            if value != table[key]}
