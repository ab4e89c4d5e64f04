"""Zero-order-hold discretization with the affine term kept (thesis-notes §8, items 3–4)."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy.linalg import expm


@dataclass(frozen=True)
class DiscreteModel:
    """x(k+1) = Ad x(k) + Bd u(k) + dd, sampled every ``Ts`` seconds.

    Shapes: Ad (n, n), Bd (n, k), dd (n,). The model is in absolute coordinates, so at an
    equilibrium (x_e, u_e) it satisfies x_e = Ad x_e + Bd u_e + dd.
    """

    Ad: np.ndarray
    Bd: np.ndarray
    dd: np.ndarray
    Ts: float


def zoh(A: np.ndarray, B: np.ndarray, Ts: float, d: np.ndarray | None = None) -> DiscreteModel:
    """Discretize ẋ = A x + B u + d with the input held over each sample.

    Uses one block-matrix exponential ``expm([[A, B, d], [0, 0, 0]] · Ts)``, which gives
    Ad = e^{A Ts}, Bd = ∫₀^Ts e^{A s} ds B and dd = ∫₀^Ts e^{A s} ds d exactly, also for
    singular A.

    Parameters
    ----------
    A : (n, n) array
    B : (n, k) array
    Ts : float
        Sample time in seconds, > 0.
    d : (n,) array, optional
        Affine term (f(x0, u0) − A x0 − B u0 for a linearization off equilibrium).
    """
    n, k = B.shape
    block = np.zeros((n + k + 1, n + k + 1))
    block[:n, :n] = A
    block[:n, n:n + k] = B
    if d is not None:
        block[:n, n + k] = d
    phi = expm(block * Ts)
    return DiscreteModel(phi[:n, :n], phi[:n, n:n + k], phi[:n, n + k].copy(), Ts)
