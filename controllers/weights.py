"""Weight matrices: checks, diagonal construction, Bryson's rule and scaling (thesis-notes §10)."""

from __future__ import annotations

import math
from typing import Sequence

import numpy as np

from models import ConfigError, Model

DEFAULT_SPANS = {
    # Scale factors D of thesis-notes §10: the span of each variable's range (MATLAB MPC
    # convention, thesis-notes [R]) — except positions. Their span (60 m for ±30 m) leaves the
    # Table 6.4 MPC unable to finish a unit step in 15 s; 1 m is the largest reference
    # change of every thesis MPC experiment (Skogestad's D_r), and settles the step in
    # 3–7 s (measured in the report, experiment mpc_scaling).
    "x": 1.0, "y": 1.0, "z": 1.0,
    "theta1": 2 * math.pi / 3, "phi": 2 * math.pi / 3, "theta": 2 * math.pi / 3,
    "psi": 2 * math.pi / 3, "theta2": 2 * math.pi / 3, "phi_a": 2 * math.pi / 3,
    "theta_a": 2 * math.pi / 3,
    "F1": 30.0, "F2": 30.0, "tau": 10.0, "U1": 100.0, "U2": 10.0, "U3": 10.0, "U4": 1.1,
    "tau_ax": 10.0, "tau_ay": 10.0,
}
DEFAULT_RATE_SPAN = 10.0
"""Unbounded velocities and rates: 10 m/s and 10 rad/s."""


def diagonal(values: Sequence[float], names: Sequence[str], field: str) -> np.ndarray:
    """A diagonal weight matrix from a list given in ``names`` order, checked."""
    try:
        v = np.asarray(values, dtype=float)
    except (TypeError, ValueError):
        raise ConfigError(field, f"must be a list of {len(names)} numbers") from None
    if v.ndim != 1 or len(v) != len(names):
        raise ConfigError(field, f"needs {len(names)} entries in the order "
                          f"{', '.join(names)}; got {v.size}")
    for name, value in zip(names, v):
        if not math.isfinite(value):
            raise ConfigError(field, f"entry {name} is {value}; weights must be finite")
        if value < 0:
            raise ConfigError(field, f"entry {name} is {value:g}; weights must be ≥ 0")
    return np.diag(v)


def check_weights(Q: np.ndarray, R: np.ndarray) -> None:
    """Q symmetric ⪰ 0, R symmetric ≻ 0, all finite; raises ConfigError naming which."""
    for name, W in (("weights.Q", Q), ("weights.R", R)):
        if not np.all(np.isfinite(W)):
            raise ConfigError(name, "entries must be finite")
        if not np.allclose(W, W.T):
            raise ConfigError(name, "must be symmetric")
    if np.linalg.eigvalsh(Q).min() < -1e-12:
        raise ConfigError("weights.Q", "must be positive semidefinite (all entries ≥ 0)")
    if np.linalg.eigvalsh(R).min() <= 1e-12 * max(1.0, float(np.abs(R).max())):
        raise ConfigError("weights.R", "must be positive definite: every input needs a "
                          "weight > 0 (R is singular)")


def spans(model: Model, overrides: dict[str, float] | None = None) -> tuple[np.ndarray, np.ndarray]:
    """Scale factors (D_x, D_u) as vectors, in state and input order (thesis-notes §10)."""
    o = overrides or {}
    dx = np.array([o.get(s, DEFAULT_SPANS.get(s, DEFAULT_RATE_SPAN)) for s in model.state_names])
    du = np.array([o.get(s, DEFAULT_SPANS[s]) for s in model.input_names])
    return dx, du


def bryson(model: Model, overrides: dict[str, float] | None = None
           ) -> tuple[np.ndarray, np.ndarray]:
    """Bryson's rule (4.29): Q_ii = 1/max x_i², R_jj = 1/max u_j², max = half the span."""
    dx, du = spans(model, overrides)
    return np.diag((2.0 / dx) ** 2), np.diag((2.0 / du) ** 2)


def scaled(Q: np.ndarray, R: np.ndarray, dx: np.ndarray, du: np.ndarray
           ) -> tuple[np.ndarray, np.ndarray]:
    """Weights on the scaled variables x̃ = D_x⁻¹x, ũ = D_u⁻¹u expressed on x and u.

    Designing with (Q, R) on the scaled model equals designing with the returned weights on
    the unscaled one, so a single LQR/MPC routine serves both.
    """
    return Q / np.outer(dx, dx), R / np.outer(du, du)
