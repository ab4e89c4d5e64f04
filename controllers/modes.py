"""The four MPC modes, one prediction strategy each: the model every QP of a step predicts
with (thesis-notes §12, §13).

A strategy gives the model of a step's first QP (:meth:`Prediction.model`) and, after each
usable QP solution, the model of the next QP or None when the step is done
(:meth:`Prediction.refined`). A model is (Ad, Bd, dd) — one (n, n), (n, k), (n,) triple for
every stage, or stacks (Np, …) of one per stage — or None: keep the model in the QP.

* ``mpc`` (:class:`HoverModel`): the hover model is fixed; a step updates only q, l, u
  (the measured state, the last input) — no refactorization;
* ``ampc`` (:class:`AdaptiveZOH`): the design model re-linearized at (x(k), u(k−1)) with its
  affine term, ZOH-discretized and used over the whole horizon (MATLAB adaptive-MPC
  semantics, thesis-notes §13); its Ad/Bd values are written in place into the constraint
  matrix's data array (:meth:`controllers.qp.HorizonQP.set_dynamics`);
* ``ampc_ltv`` (:class:`StageModels`): every stage i has its own model, the one-sample RK4
  map of the nonlinear model linearized at the previous plan's (x̂(k+i), û(k+i)) (not in
  the thesis);
* ``nmpc`` (:class:`SequentialQP`): the same stage models, re-linearized along each new plan
  until the plan stops moving — a sequential QP on the RK4-discretized nonlinear model (not
  in the thesis). ``ampc_ltv`` is its first iteration.
"""

from __future__ import annotations

import numpy as np

from models import Model

from .prediction import rk4_linearize, rk4_rollout, zoh_affine
from .qp import HorizonQP, reachability

StageModel = tuple[np.ndarray, np.ndarray, np.ndarray]
"""(Ad, Bd, dd) of one model for every stage, or stacks (Np, …) of one per stage (SI)."""


class DesignAtTrim:
    """The design model as the MPC predicts with it: evaluated at u + (u_e,design − u_e), so
    that its hover is reached at the plant's trim u_e (:mod:`controllers.mpc` module doc).

    Parameters
    ----------
    design : Model
        The prediction model, ``model.design``.
    offset : (k,) array
        u_e,design − u_e, SI (zero when the design model is the plant).
    Ts : float
        Sample time, s.
    """

    def __init__(self, design: Model, offset: np.ndarray, Ts: float) -> None:
        self.design = design
        self.offset = offset
        self.shifted = bool(np.any(offset != 0.0))
        self.Ts = Ts

    def inputs(self, U: np.ndarray) -> np.ndarray:
        """The design model's inputs (…, k) for the real inputs U (…, k), SI."""
        return U + self.offset if self.shifted else U

    def affine_zoh(self, x: np.ndarray, u: np.ndarray) -> StageModel:
        """ZOH model (Ad (n, n), Bd (n, k), dd (n,)) linearized at (x, u) with its affine
        term, in the real input."""
        A, B, d = self.design.affine(x, self.inputs(u))
        if self.shifted:
            d = d + B @ self.offset
        return zoh_affine(A, B, d, self.Ts)

    def stage_models(self, X: np.ndarray, U: np.ndarray) -> StageModel:
        """Per-stage models (Np, …) of the RK4 map Φ linearized at (X[i], U[i]), in the real
        input."""
        Ad, Bd, dd, _ = rk4_linearize(self.design, X, self.inputs(U), self.Ts)
        if self.shifted:
            dd = dd + Bd @ self.offset
        return Ad, Bd, dd

    def rollout(self, x: np.ndarray, U: np.ndarray) -> np.ndarray:
        """States (len(U), n) reached from x (n,) under the real inputs U, one RK4 step each."""
        return rk4_rollout(self.design, x, self.inputs(U), self.Ts)


def structural_masks(design: Model) -> tuple[np.ndarray, np.ndarray]:
    """Entries of Ad (n, n), Bd (n, k) that can be nonzero anywhere: the union of the Jacobian
    patterns at hover and at random operating points, closed under e^{A Ts}."""
    rng = np.random.default_rng(0)
    n, k = design.n_states, design.n_inputs
    x_e, u_e = design.hover()
    A_pat = np.zeros((n, n), bool)
    B_pat = np.zeros((n, k), bool)
    for trial in range(6):
        x = x_e + (0 if trial == 0 else rng.uniform(-0.5, 0.5, n))
        u = u_e + (0 if trial == 0 else rng.uniform(-1.0, 1.0, k))
        A, B, _ = design.affine(x, u)
        A_pat |= A != 0.0
        B_pat |= B != 0.0
    R = reachability(A_pat)
    return R, (R.astype(int) @ B_pat.astype(int)) > 0


class Prediction:
    """One mode's prediction: the model of each QP of a step.

    Parameters
    ----------
    design : DesignAtTrim
    qp : HorizonQP
        The controller's QP (its layout and the unpacking of a solution).
    sqp_max_iter, sqp_tol : int, float
        :class:`SequentialQP` only: QPs per step at most, and the largest change of a
        planned input (SI) at which the plan counts as converged.
    """

    varying = True
    """Writes models into the QP: its sparsity must admit every model the design model can
    produce (:func:`structural_masks`), not only the hover model's."""
    iterative = False
    """Solves several QPs per step (counted in ``sqp_iterations_*`` of ``MPC.stats``)."""

    def __init__(self, design: DesignAtTrim, qp: HorizonQP, *, sqp_max_iter: int,
                 sqp_tol: float) -> None:
        self.design = design
        self.qp = qp
        self.sqp_max_iter = sqp_max_iter
        self.sqp_tol = sqp_tol

    def model(self, x: np.ndarray, u_prev: np.ndarray, plan: np.ndarray | None
              ) -> StageModel | None:
        """The model of the step's first QP at the measured state x (n,), with the last
        input u_prev (k,) and the previous plan's QP solution ``plan`` (None: no plan)."""
        raise NotImplementedError

    def refined(self, x: np.ndarray, z: np.ndarray) -> StageModel | None:
        """After the usable QP solution z: the model of the step's next QP, or None when the
        step is done (z is the plan)."""
        return None


class HoverModel(Prediction):
    """``mpc``: the hover model written when the QP was built, kept."""

    varying = False

    def model(self, x, u_prev, plan):
        return None


class AdaptiveZOH(Prediction):
    """``ampc``: the ZOH model at (x(k), u(k−1)) with its affine term, over the horizon."""

    def model(self, x, u_prev, plan):
        return self.design.affine_zoh(x, u_prev)


class StageModels(Prediction):
    """``ampc_ltv``: stage i's RK4 map linearized at the previous plan's (x̂(k+i), û(k+i))."""

    def model(self, x, u_prev, plan):
        return self.design.stage_models(*self.linearization_points(x, u_prev, plan))

    def linearization_points(self, x: np.ndarray, u_prev: np.ndarray, plan: np.ndarray | None
                             ) -> tuple[np.ndarray, np.ndarray]:
        """(X (Np, n) = x̂(k) … x̂(k+Np−1), U (Np, k)): the previous plan shifted one sample
        (its first state replaced by the measurement), or, without a plan, u(k−1) held and
        the states rolled out."""
        L = self.qp.layout
        if plan is None:
            U = np.repeat(u_prev[None], L.Np, axis=0)
            X = np.empty((L.Np, L.n))
            X[0] = x
            X[1:] = self.design.rollout(x, U[:-1])
            return X, U
        Xp, Up, _ = self.qp.unpack(plan)
        X = np.vstack([x[None], Xp[1:]])  # Xp[i] = x̂(k+i) of the previous plan
        U = Up[np.minimum(np.arange(1, L.Np + 1), L.Nc - 1)]  # û(k+i) = U_prev[i+1]
        return X, U


class SequentialQP(StageModels):
    """``nmpc``: sequential QP on the RK4-discretized model (Gauss–Newton: the cost is
    quadratic, so its Hessian is exact; the constraints are re-linearized along the current
    guess). Starts from the previous plan shifted; stops when a QP moves no input by more
    than ``sqp_tol`` (SI) or after ``sqp_max_iter`` QPs."""

    iterative = True

    def model(self, x, u_prev, plan):
        X, self._U = self.linearization_points(x, u_prev, plan)
        self._qps = 0
        return self.design.stage_models(X, self._U)

    def refined(self, x, z):
        L = self.qp.layout
        self._qps += 1
        Xn, Un, _ = self.qp.unpack(z)
        U = Un[np.minimum(np.arange(L.Np), L.Nc - 1)]
        moved = float(np.abs(U - self._U).max())
        if moved <= self.sqp_tol or self._qps >= self.sqp_max_iter:
            return None
        self._U = U
        return self.design.stage_models(np.vstack([x[None], Xn[:-1]]), U)


PREDICTIONS: dict[str, type[Prediction]] = {
    "mpc": HoverModel, "ampc": AdaptiveZOH, "ampc_ltv": StageModels, "nmpc": SequentialQP,
}
"""Mode → its prediction strategy."""

MPC_MODES = tuple(PREDICTIONS)
"""The MPC modes (``MPC(mode=…)``, the scenario's MPC-family ``controller`` values)."""
