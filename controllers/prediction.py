"""Prediction models for MPC: discretizing a linearization, and the one-step map of the
nonlinear model with its exact derivatives.

* :func:`zoh_affine` — ZOH of an affine model ẋ = A x + B u + d (the linear MPC and the
  thesis' A-MPC, thesis-notes §8 / §13): exact for the linear model; :func:`expm_phi1` — the
  same two blocks from a d × d computation (the EKF's covariance);
* :func:`rk4_linearize` — the nonlinear model advanced over one sample by one classical
  RK4 step, x(i+1) = Φ(x(i), u(i)), and the exact Jacobians of Φ (the LTV A-MPC and the
  NMPC: their prediction is the discretized nonlinear model itself, so a converged NMPC plan
  satisfies x(i+1) = Φ(x(i), u(i)) exactly).
"""

from __future__ import annotations

import math
from typing import Callable

import numpy as np

from models import Model

_PS = np.array([[1.0 / math.factorial(4 * b + j) for j in range(1, 4)] for b in range(3)])
"""Paterson–Stockmeyer coefficients: block b of the Taylor series holds X^(4b+1 … 4b+3)."""
_PS_DIAG = np.array([1.0 / math.factorial(4 * b) for b in range(3)])
_C12 = 1.0 / math.factorial(12)


def expm_batch(M: np.ndarray) -> np.ndarray:
    """Matrix exponential of one (d, d) or a stack (N, d, d) of small matrices.

    Scaling and squaring with the degree-12 Taylor polynomial, evaluated by
    Paterson–Stockmeyer, on ‖M/2^s‖₁ ≤ 1/2 where its truncation error is below 2e-14
    relative — as accurate as ``scipy.linalg.expm`` on our ZOH blocks. It uses matrix
    products only, no LAPACK call (whose thread pool contends with the other workers on a
    busy machine), and treats a stack at once (the LTV horizon). Products keep structural
    zeros exact, which the in-place QP update relies on (entries outside the constraint
    pattern must be zero): ``scipy.linalg.expm`` is faster on one 12 × 12 block, but its
    Padé solve leaves 1e-16 outside the appendage quadrotor's pattern.
    """
    norm = float(np.abs(M).sum(axis=-2).max()) if M.size else 0.0
    s = max(0, math.ceil(math.log2(norm / 0.5))) if norm > 0.5 else 0
    lead, dim = M.shape[:-2], M.shape[-1]
    powers = np.empty(lead + (3, dim, dim))  # X, X², X³
    X = np.multiply(M, 0.5**s, out=powers[..., 0, :, :])
    X2 = np.matmul(X, X, out=powers[..., 1, :, :])
    np.matmul(X2, X, out=powers[..., 2, :, :])
    X4 = X2 @ X2
    # All three blocks Σ_j c_{4b+j} X^j (j = 1 … 3) in one product over the power axis.
    blocks = (_PS @ powers.reshape(lead + (3, dim * dim))).reshape(lead + (3, dim, dim))
    diag = np.arange(dim)
    blocks[..., :, diag, diag] += _PS_DIAG[:, None]
    E = blocks[..., 2, :, :] + _C12 * X4
    E = blocks[..., 1, :, :] + X4 @ E
    E = blocks[..., 0, :, :] + X4 @ E
    for _ in range(s):
        E = E @ E
    return E


_PHI1 = np.array([[1.0 / math.factorial(4 * b + j + 1) for j in range(4)] for b in range(4)])
"""Taylor coefficients of φ1 in Paterson–Stockmeyer blocks: block b holds Z^(4b … 4b+3)."""


def expm_phi1(X: np.ndarray, eye: np.ndarray | None = None) -> tuple[np.ndarray, np.ndarray]:
    """(e^X, φ1(X)) of one square matrix X (d, d), φ1(X) = Σ_k X^k/(k+1)! = ∫₀¹ e^(X s) ds.

    The exponential of the block [[X, Y], [0, 0]] is [[e^X, φ1(X) Y], [0, I]]: the ZOH of
    ẋ = A x + G w over Ts is F = e^(A Ts), Γ = Ts φ1(A Ts) G, from d × d products instead of
    the (d + columns of G)-square block (the EKF's covariance, every sample).

    Scaling and squaring: Z = X/2^s with ‖Z‖₁ ≤ 1, φ1(Z) by its Taylor series to Z^15 (the
    rest is below 1/17! < 3e-15 relative), evaluated by Paterson–Stockmeyer, e^Z = I + Z φ1(Z),
    then s times φ1(2Z) = φ1(Z) (I + e^Z)/2 and e^(2Z) = (e^Z)² (φ1(Z) and e^Z commute).
    Matrix products only, as :func:`expm_batch`; ``eye`` is the identity (d, d) if the caller
    keeps one.
    """
    d = X.shape[0]
    eye = np.eye(d) if eye is None else eye
    norm = float(np.abs(X).sum(axis=0).max())
    s = max(0, math.ceil(math.log2(norm))) if norm > 1.0 else 0
    powers = np.empty((4, d, d))  # I, Z, Z², Z³
    powers[0] = eye
    Z = np.multiply(X, 0.5**s, out=powers[1])
    Z2 = np.matmul(Z, Z, out=powers[2])
    np.matmul(Z2, Z, out=powers[3])
    Z4 = Z2 @ Z2
    blocks = (_PHI1 @ powers.reshape(4, d * d)).reshape(4, d, d)
    phi = blocks[2] + Z4 @ blocks[3]
    phi = blocks[1] + Z4 @ phi
    phi = blocks[0] + Z4 @ phi
    E = eye + Z @ phi
    for _ in range(s):
        phi = 0.5 * (phi + phi @ E)
        E = E @ E
    return E, phi


def zoh_affine(A: np.ndarray, B: np.ndarray, d: np.ndarray, Ts: float
               ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """ZOH of ẋ = A x + B u + d: (Ad, Bd, dd), for one model or a stack of them.

    Parameters
    ----------
    A : (n, n) or (N, n, n), B : (n, k) or (N, n, k), d : (n,) or (N, n)
    Ts : float
        Sample time, s.

    Same block exponential as :func:`models.zoh` (thesis-notes §8 item 3), via :func:`expm_batch`.
    """
    n, k = B.shape[-2:]
    block = np.zeros(A.shape[:-2] + (n + k + 1, n + k + 1))
    block[..., :n, :n] = A
    block[..., :n, n:n + k] = B
    block[..., :n, n + k] = d
    phi = expm_batch(block * Ts)
    return phi[..., :n, :n], phi[..., :n, n:n + k], phi[..., :n, n + k]


def jacobians(model: Model, X: np.ndarray, U: np.ndarray
              ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """f, ∂f/∂x, ∂f/∂u at each row of X (N, n), U (N, k): arrays (N, n), (N, n, n), (N, n, k)."""
    return model.f_and_jacobians_batch(X, U)


def rk4_linearize(model: Model, X: np.ndarray, U: np.ndarray, Ts: float
                  ) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """One RK4 step Φ of length Ts from each (x_i, u_i), linearized exactly.

    Parameters
    ----------
    model : Model
    X : (N, n) array, U : (N, k) array
        Linearization points, SI.
    Ts : float
        Step, s.

    Returns
    -------
    Ad : (N, n, n), Bd : (N, n, k), dd : (N, n), X_next : (N, n)
        Φ(x, u) ≈ Ad x + Bd u + dd near (x_i, u_i), equal at it; X_next = Φ(x_i, u_i).
        The derivative follows the RK4 stages by the chain rule (four Jacobians per point).
    """
    X = np.asarray(X, float)
    U = np.asarray(U, float)
    n = X.shape[1]
    eye = np.eye(n)
    h = float(Ts)
    k1, A1, B1 = jacobians(model, X, U)
    k2, A2, B2 = jacobians(model, X + 0.5 * h * k1, U)
    k3, A3, B3 = jacobians(model, X + 0.5 * h * k2, U)
    k4, A4, B4 = jacobians(model, X + h * k3, U)
    # d k_j / d(x, u), stage by stage
    J1x, J1u = A1, B1
    J2x, J2u = A2 @ (eye + 0.5 * h * J1x), A2 @ (0.5 * h * J1u) + B2
    J3x, J3u = A3 @ (eye + 0.5 * h * J2x), A3 @ (0.5 * h * J2u) + B3
    J4x, J4u = A4 @ (eye + h * J3x), A4 @ (h * J3u) + B4
    Ad = eye + (h / 6.0) * (J1x + 2.0 * J2x + 2.0 * J3x + J4x)
    Bd = (h / 6.0) * (J1u + 2.0 * J2u + 2.0 * J3u + J4u)
    X_next = X + (h / 6.0) * (k1 + 2.0 * k2 + 2.0 * k3 + k4)
    dd = X_next - np.einsum("nij,nj->ni", Ad, X) - np.einsum("nij,nj->ni", Bd, U)
    return Ad, Bd, dd, X_next


def rk4_rollout(model: Model, x0: np.ndarray, U: np.ndarray, Ts: float) -> np.ndarray:
    """States (N, n) after each of the N inputs U (N, k), from x0, by the RK4 map Φ."""
    x = np.asarray(x0, float)
    out = np.empty((len(U), x.size))
    h = float(Ts)
    for i, u in enumerate(np.asarray(U, float)):
        k1 = model.f(x, u)
        k2 = model.f(x + 0.5 * h * k1, u)
        k3 = model.f(x + 0.5 * h * k2, u)
        k4 = model.f(x + h * k3, u)
        x = x + (h / 6.0) * (k1 + 2.0 * k2 + 2.0 * k3 + k4)
        out[i] = x
    return out


def rk4_step(f: Callable[[list, list], list], x: list, u: list, h: float,
             k1: list | None = None) -> list:
    """One classical RK4 step of ẋ = f(x, u) with u held, on plain float lists: the map of
    :func:`rk4_rollout` (the same operations in the same order), for one step where numpy's
    per-call cost would dominate (16 states). ``k1`` = f(x, u) when the caller has it.

    Parameters
    ----------
    f : callable
        ``f(x, u) -> ẋ`` on lists, e.g. ``Model.f_list``.
    x : list (n,), u : list (k,)
        State and input, SI.
    h : float
        Step, s.
    k1 : list (n,), optional
        f(x, u), if already evaluated (the EKF has it from ``f_and_jacobians``).
    """
    k1 = f(x, u) if k1 is None else k1
    k2 = f([a + 0.5 * h * b for a, b in zip(x, k1)], u)
    k3 = f([a + 0.5 * h * b for a, b in zip(x, k2)], u)
    k4 = f([a + h * b for a, b in zip(x, k3)], u)
    return [a + (h / 6.0) * (b + 2.0 * c + 2.0 * d + e)
            for a, b, c, d, e in zip(x, k1, k2, k3, k4)]
