"""Linear-quadratic regulators: continuous (the thesis' gains, E8), discrete, scaled.

The law is regulation about a set point, u = u_e − K (x − x_ref), with u_e the plant's
hover trim (thesis-notes §11.1); with a reference that moves (controllers/reference.py) the
set point is r(t), its rates included.

The gains are python-control's, imported when a design runs: python-control loads matplotlib,
which a command that designs nothing (``workbench --help``) or a run that flies only MPC
does not need. For the same reason the MPC's fallback gain is :func:`care_gain` — the same
continuous Riccati solution from SciPy, which python-control itself calls.
"""

from __future__ import annotations

import numpy as np
from scipy.linalg import solve_continuous_are

from models import ConfigError, zoh

from .reference import Reference
from .weights import check_weights


def lqr_gain(A: np.ndarray, B: np.ndarray, Q: np.ndarray, R: np.ndarray,
             *, Ts: float | None = None) -> np.ndarray:
    """Infinite-horizon LQR gain K (k, n) for ẋ = A x + B u (Ts None) or its ZOH sample.

    Parameters
    ----------
    A : (n, n), B : (n, k)
        Continuous model, e.g. the hover linearization of the design model.
    Q : (n, n), R : (k, k)
        Weights; Q ⪰ 0, R ≻ 0 (checked by :func:`check_weights`).
    Ts : float, optional
        If given, design a discrete LQR (DARE) on the ZOH model with this sample time (s).
    """
    check_weights(Q, R)
    import control as ct  # a design-time library: see the module doc

    try:
        if Ts:
            d = zoh(A, B, Ts)
            K, _, _ = ct.dlqr(d.Ad, d.Bd, Q, R)
        else:
            K, _, _ = ct.lqr(A, B, Q, R)
    except Exception as exc:  # python-control raises several types for a failed Riccati solve
        raise _no_gain(exc) from None
    return _stabilizing(np.asarray(K), A, B, Ts)


def care_gain(A: np.ndarray, B: np.ndarray, Q: np.ndarray, R: np.ndarray) -> np.ndarray:
    """The continuous gain of :func:`lqr_gain` (``Ts`` None) without python-control.

    K = R⁻¹ Bᵀ X with X from SciPy's continuous Riccati solver: what python-control's
    ``lqr`` computes (with SciPy, its solver when slycot is not installed), checked the same
    way. For a controller built in every run, the MPC's last-resort fallback (thesis-notes
    §12.1), which must not load python-control and with it matplotlib.

    Parameters
    ----------
    A : (n, n), B : (n, k)
        Continuous model.
    Q : (n, n), R : (k, k)
        Weights; Q ⪰ 0, R ≻ 0.
    """
    check_weights(Q, R)
    A, B, Q, R = (np.array(M, ndmin=2, dtype=float) for M in (A, B, Q, R))
    try:
        X = solve_continuous_are(A, B, Q, R)
        K = np.linalg.solve(R, B.T @ X)
    except (np.linalg.LinAlgError, ValueError) as exc:
        raise _no_gain(exc) from None
    return _stabilizing(K, A, B, None)


def _no_gain(exc: Exception) -> ConfigError:
    return ConfigError("weights", "no stabilizing LQR gain exists for these weights (the "
                       f"design is not stabilizable/detectable: {exc})")


def _stabilizing(K: np.ndarray, A: np.ndarray, B: np.ndarray, Ts: float | None) -> np.ndarray:
    """K (k, n) if it is finite and stabilizes the closed loop, else ConfigError."""
    if not np.all(np.isfinite(K)):
        raise ConfigError("weights", "the Riccati solution is not finite for these weights")
    # A Riccati solver can return a gain that leaves modes on the stability boundary when
    # Q hides them (e.g. Q = 0 on a double integrator): check the closed loop itself.
    if Ts:
        d = zoh(A, B, Ts)
        worst = np.abs(np.linalg.eigvals(d.Ad - d.Bd @ K)).max()
        unstable = worst >= 1 - 1e-9
    else:
        worst = np.linalg.eigvals(A - B @ K).real.max()
        unstable = worst >= -1e-9
    if unstable:
        raise ConfigError("weights", "these weights give no stabilizing LQR gain (a closed-loop "
                          f"pole stays at {worst:.3g}{'' if not Ts else ' in magnitude'}: weight "
                          "the states whose motion Q does not see)")
    return K


class LQR:
    """State feedback u = u_e − K (x − r(t)), saturated by the plant.

    Parameters
    ----------
    K : (k, n) array
    x_ref : (n,) array or Reference
        Set point (SI; a step is a set point away from the initial state), or a reference
        that moves (:class:`controllers.reference.Reference`), tracked as r(t).
    u_e : (k,) array
        Feed-forward trim, the plant's hover input.
    sample_time : float or None
        None: the law acts continuously (the thesis' Simulink loops). A number: the
        input is computed every ``sample_time`` seconds and held (ZOH).

    Attributes
    ----------
    x_ref : (n,) array
        The set point, or r(0) of a moving reference.
    reference : Reference or None
        The moving reference (None for a set point).
    """

    def __init__(self, K: np.ndarray, x_ref: np.ndarray | Reference, u_e: np.ndarray,
                 sample_time: float | None = None) -> None:
        self.K = np.asarray(K, float)
        self.reference = x_ref if isinstance(x_ref, Reference) and x_ref.moving else None
        self.x_ref = np.asarray(x_ref.value if isinstance(x_ref, Reference) else x_ref, float)
        self.u_e = np.asarray(u_e, float)
        self.sample_time = sample_time

    def _target(self, t: float | None) -> np.ndarray:
        if self.reference is None:
            return self.x_ref
        if t is None:
            raise ValueError("the reference moves: the law needs the time t")
        return self.reference.at(t)

    def law(self, x: np.ndarray, t: float | None = None) -> np.ndarray:
        """The continuous law, x (n,) at time t (s; only a moving reference needs it) → u (k,)."""
        return self.u_e - self.K @ (x - self._target(t))

    def law_batch(self, X: np.ndarray, t: np.ndarray | None = None) -> np.ndarray:
        """The law on a stack of states (m, n) at times t (m,) → inputs (m, k)."""
        if self.reference is None:
            R = self.x_ref
        elif t is None:
            raise ValueError("the reference moves: the law needs the times t")
        else:
            R = self.reference.at_many(t)
        return self.u_e - (X - R) @ self.K.T

    def step(self, t: float, x: np.ndarray) -> np.ndarray:
        return self.u_e - self.K @ (np.asarray(x) - self._target(t))

    def stats(self) -> dict:
        return {}
