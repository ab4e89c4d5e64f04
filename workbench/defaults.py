"""Per-model defaults the thesis uses when a scenario leaves a setting out, and where the
browser departs from them (and why)."""

from __future__ import annotations

import math

INF = math.inf

LQR_WEIGHTS: dict[str, tuple[list[float], list[float]]] = {
    # First-approach weights (6.3) and (6.6); appendage states unweighted, torque 0.01 (§11.2).
    "birotor": ([1] * 6, [1, 1]),
    "birotor_appendage": ([1, 1, 1, 0, 1, 1, 1, 0], [1, 1, 0.01]),
    "quadrotor": ([1] * 12, [1] * 4),
    "quadrotor_appendage": ([1, 1, 1, 1, 1, 1, 0, 0, 1, 1, 1, 1, 1, 1, 0, 0],
                            [1, 1, 1, 1, 0.01, 0.01]),
}

INPUT_BOUNDS: dict[str, tuple[list[float], list[float]]] = {
    # Tables 6.4 and 6.7: the physical input ranges constrained LQR and MPC respect.
    "birotor": ([0, 0], [30, 30]),
    "birotor_appendage": ([0, 0, -5], [30, 30, 5]),
    "quadrotor": ([0, -5, -5, -0.55], [100, 5, 5, 0.55]),
    "quadrotor_appendage": ([0, -5, -5, -0.55, -5, -5], [100, 5, 5, 0.55, 5, 5]),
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
