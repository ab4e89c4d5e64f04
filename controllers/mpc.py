"""Linear MPC, adaptive MPC (A-MPC) and nonlinear MPC on OSQP (thesis-notes §12, §13).

One sparse QP (:mod:`controllers.qp`) is set up once per controller. Every step then only
writes numbers into it: the measured state and the last input, and for every mode but
``mpc`` the prediction model its strategy gives (:mod:`controllers.modes`: the hover model
``mpc``, A-MPC's ZOH at (x(k), u(k−1)) ``ampc``, LTV stage models ``ampc_ltv``, NMPC's
sequential QP ``nmpc``), written in place into the constraint matrix's data array and
passed to OSQP with ``update(Ax=...)``.

Each solve is warm-started from the previous solution shifted one stage. A solve that does
not end "solved" is handled in this order: if hard state bounds are present and
``soften_on_infeasible``, solve again with them softened (thesis-notes §14.4); else apply the
previous plan shifted (at most ``Nc`` times in a row); else a saturated LQR input. All of
it is counted in :meth:`MPC.stats` (:mod:`controllers.solver_record`). The tuning tables
of the thesis are :mod:`controllers.tuning`.

The prediction model is ``model.design`` (the thesis' design model, E1/E7), placed so that
its hover is reached at the plant's trim ``u_e``: MPC uses the design model's hover
Jacobians in deviation from (x_e, u_e), exactly as the thesis' LQR does; A-MPC evaluates
the design model at u + (u_e,design − u_e). When the design model is the plant, both are
the plain linearization.
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass
from typing import Any, Iterable, Mapping, Sequence

import numpy as np
import osqp
from scipy.linalg import solve_discrete_are

from models import ConfigError, Model
from models.parameters import TS

from .lqr import care_gain
from .modes import MPC_MODES, PREDICTIONS, DesignAtTrim, StageModel, structural_masks
from .prediction import zoh_affine
from .qp import HorizonQP, Layout
from .reference import Reference
from .solver_record import SolverRecord
from .tuning import mpc_tuning
from .weights import spans

WEIGHTINGS = ("si", "scaled")
"""How the tables' weights enter the cost: ``si`` — as the diagonals of Q, R and the rate
weight on SI variables (the default); ``scaled`` — MATLAB's toolbox convention, each
weight multiplying its variable divided by a scale factor, inside the square."""

HARD_FIRST_MAX_ITER = 500
"""OSQP iterations a cold solve's hard-first attempt may take (it needs 40–110)."""

SQP_MAX_ITER = 10
"""NMPC: at most this many QPs per step."""
SQP_TOL = 3e-3
"""NMPC: converged when a QP changes no planned input by more than this (N, N·m)."""

SLACK_WEIGHT = 1e4
"""Default ρ of the soft bounds: cost per unit of excess (m or rad), per state and stage."""

OSQP_SETTINGS: dict[str, Any] = {
    "eps_abs": 1e-4,
    "eps_rel": 1e-4,
    "max_iter": 4000,
    "polishing": False,
    "warm_starting": True,
    "verbose": False,
    "solver_type": "direct",
    "check_termination": 5,
    "adaptive_rho_interval": 25,
    "scaling": 0,
}
"""OSQP settings (override any with ``solver_settings``).

* tolerances 1e-4 on the equilibrated QP (as the independent reference of
  tests/data/reference_mpc): its closed loops agree with ours within 0.3 N; at 1e-3 the
  appendage A-MPC's thrusts varied 50 % more from 30° (8.1 against 5.4 N in 10 s);
* ``scaling`` 0: :class:`controllers.qp.HorizonQP` equilibrates once itself;
* ``check_termination`` 5: a warm-started solve typically needs 5–15 iterations;
* ``adaptive_rho_interval`` 25 (a multiple of ``check_termination``): OSQP's default, 0,
  adapts ρ after a fraction of the *time* the setup took, so the iterates — and a closed
  loop — depended on how busy the machine was;
* ``max_iter`` 4000 is the deterministic bound on a step. No ``time_limit``: where one
  binds, results depend on the machine's load (a planner Monte Carlo in a thread pool flies
  other trajectories than the same runs in sequence).
"""

COLD_START_SETTINGS: dict[str, Any] = {"eps_abs": 1e-4, "eps_rel": 1e-4, "max_iter": 10000}
"""Used for a solve without a previous plan (the first step, after an LQR fallback): there
is no warm start to lean on and the first move from a disturbed start matters most. The
soft bounds are solved hard first (:meth:`MPC._solve_hard_first`), which takes 40–200
iterations where the soft problem from zero duals took up to 680."""




@dataclass(frozen=True)
class Plan:
    """The solution of the last successful QP.

    Attributes
    ----------
    x : (Np, n) array
        Predicted states x(k+1) … x(k+Np), SI.
    u : (Nc, k) array
        Free moves u(k) … u(k+Nc−1), SI; u(k+i) = u(k+Nc−1) for i ≥ Nc.
    slack : (b,) array
        Bound relaxation used per bounded state, SI (0 when the bounds hold).
    status : str
        OSQP's status of that solve.
    """

    x: np.ndarray
    u: np.ndarray
    slack: np.ndarray
    status: str


class MPC:
    """Receding-horizon controller on a linear (MPC) or re-linearized (A-MPC) model.

    Implements the sampled controller protocol of :mod:`controllers.simulate`
    (``sample_time``, ``step(t, x)``, ``stats()``); ``reset()`` starts a new run. Run-time
    changes, all cheap (vector writes, no refactorization): :meth:`set_reference`,
    :meth:`set_state_bounds`, :meth:`set_input_target`. After a step, ``last_plan`` holds
    the predicted trajectory of the last successful solve.

    Parameters
    ----------
    model : Model
        The vehicle; the prediction model is ``model.design``.
    Np, Nc : int
        Prediction and control horizons in samples, 1 ≤ Nc ≤ Np.
    output_weights : (n,) sequence
        w_y per state (C = I). With ``weighting="si"`` the diagonal of Q on SI variables;
        with ``"scaled"`` it multiplies x/S_x inside the square (Q = (w_y/S_x)²).
    input_weights, input_rate_weights : (k,) sequences
        w_u and w_Δu per input, entering like the outputs; input weights > 0.
    u_min, u_max : (k,) sequences
        Hard input bounds, SI.
    y_min, y_max : (n,) sequences
        State bounds for stages 1 … Np, SI, ±inf where unbounded. Only states with a
        finite bound here get bound rows (and can be changed by :meth:`set_state_bounds`).
    x_ref : (n,) sequence or mapping state name -> value
        Set point, SI; a mapping leaves the other states at hover.
    u_target : (k,) sequence, optional
        Input the input weight pulls towards; default ``u_e``.
    du_min, du_max : (k,) sequences, optional
        Hard bounds on Δu = u(k+i) − u(k+i−1) per sample (e.g. ±τ̇_max·Ts), SI per
        sample; ±inf or None where unbounded.
    soft : "outputs" | "all" | "none" | iterable of state names
        Which state bounds are soft (slack with exact penalty); the others are hard.
        "outputs"/"all": every bounded state (the toolbox default, thesis-notes §9.3).
        Input bounds are always hard (physical).
    slack_weight : float
        ρ of the soft bounds: cost per unit of excess (m, rad) of a bounded state at a
        stage, an exact L1 penalty (one slack per state and stage). Default
        :data:`SLACK_WEIGHT` (1e4): above the multipliers of the tables' bounds, so a
        bound that can be met is met.
    terminal : bool
        Weight the last predicted state with P from the DARE (4.37) of the hover model
        instead of Q (default True, as the thesis' cost (4.33)/(4.37) has it).
    weighting : {"si", "scaled"}
        See :data:`WEIGHTINGS`.
    scale : (D_x (n,), D_u (k,)) or None
        Scale factors of thesis-notes §10 (positive), for ``weighting="scaled"`` only.
    mode : {"mpc", "ampc", "ampc_ltv", "nmpc"}
        The prediction (:data:`controllers.modes.MPC_MODES`, one strategy each).
    Ts : float
        Sample time, s.
    u_e : (k,) sequence, optional
        Trim input, default the plant's hover ``model.hover()[1]``; the first u(k−1).
    soften_on_infeasible : bool
        Retry a failed solve with the hard state bounds softened (counted as ``softened``).
    solver_settings : mapping, optional
        OSQP settings overriding :data:`OSQP_SETTINGS`.
    sqp_max_iter, sqp_tol : int, float
        NMPC only: QPs per step at most, and the input change (SI) below which it stops.
    reference : Reference, optional
        A reference that moves (:class:`controllers.reference.Reference`), tracked from the
        top of every :meth:`step`: with ``preview`` the horizon's stage targets are
        r(t + Ts), …, r(t + Np·Ts) (``Reference.window``), else r(t) held over the horizon
        (``Reference.held``); only the QP's linear cost changes (no refactorization), and the
        LQR fallback's set point is r(t). A reference that does not move (or None) leaves
        ``x_ref`` in charge: those runs are exactly those without the argument.
        :meth:`set_reference` ends the tracking.
    preview : bool
        See ``reference`` (scenario ``[mpc] preview``, default True).
    """

    def __init__(self, model: Model, *, Np: int, Nc: int,
                 output_weights: Sequence[float], input_weights: Sequence[float],
                 input_rate_weights: Sequence[float],
                 u_min: Sequence[float], u_max: Sequence[float],
                 y_min: Sequence[float], y_max: Sequence[float],
                 x_ref: Sequence[float] | Mapping[str, float],
                 u_target: Sequence[float] | None = None,
                 du_min: Sequence[float] | None = None, du_max: Sequence[float] | None = None,
                 soft: str | Iterable[str] = "outputs", slack_weight: float = SLACK_WEIGHT,
                 terminal: bool = True, weighting: str = "si",
                 scale: tuple[Sequence[float], Sequence[float]] | None = None,
                 mode: str = "mpc", Ts: float = TS, u_e: Sequence[float] | None = None,
                 soften_on_infeasible: bool = True,
                 solver_settings: Mapping[str, Any] | None = None,
                 sqp_max_iter: int = SQP_MAX_ITER, sqp_tol: float = SQP_TOL,
                 reference: Reference | None = None, preview: bool = True) -> None:
        self.model = model
        self.design = model.design
        self.n, self.k = model.n_states, model.n_inputs
        self._set_horizons(mode, Np, Nc, Ts, sqp_max_iter, sqp_tol)
        self.terminal = bool(terminal)
        self.soften_on_infeasible = bool(soften_on_infeasible)
        self._set_trim(u_e)
        self._set_weights(output_weights, input_weights, input_rate_weights, weighting, scale,
                          slack_weight)
        y_lo, y_hi = self._set_bounds(u_min, u_max, du_min, du_max, y_min, y_max, soft)
        P_N = self._set_hover_model()
        self._build_qp(P_N, y_lo, y_hi, x_ref, u_target)
        self._set_solver_settings(solver_settings)
        self._set_tracking(reference, preview)
        self.reset()

    # -- construction, step by step ----------------------------------------------------------
    def _set_horizons(self, mode: str, Np: int, Nc: int, Ts: float, sqp_max_iter: int,
                      sqp_tol: float) -> None:
        """Mode, horizons Np ≥ Nc ≥ 1 (samples), sample time (s), NMPC iteration limits."""
        if mode not in MPC_MODES:
            raise ConfigError("mpc.mode", f"unknown mode {mode!r}; allowed: "
                              f"{', '.join(MPC_MODES)}")
        if not (isinstance(Np, (int, np.integer)) and isinstance(Nc, (int, np.integer))
                and 1 <= Nc <= Np <= 2000):
            raise ConfigError("mpc.Nc", f"need integers 1 ≤ Nc ≤ Np ≤ 2000, got Np={Np!r}, "
                              f"Nc={Nc!r}")
        if not (isinstance(Ts, (int, float)) and math.isfinite(Ts) and Ts > 0):
            raise ConfigError("sample_time", f"must be > 0 s, got {Ts!r}")
        if not (isinstance(sqp_max_iter, (int, np.integer)) and not isinstance(sqp_max_iter, bool)
                and 1 <= sqp_max_iter <= 100):
            raise ConfigError("mpc.sqp_max_iter", f"must be a whole number in [1, 100], got "
                              f"{sqp_max_iter!r}")
        if isinstance(sqp_tol, bool) or not (isinstance(sqp_tol, (int, float))
                                             and math.isfinite(sqp_tol) and sqp_tol > 0):
            raise ConfigError("mpc.sqp_tol", f"must be a number > 0, got {sqp_tol!r}")
        self.mode = mode
        self.Np, self.Nc = int(Np), int(Nc)
        self.sample_time = float(Ts)
        self.sqp_max_iter, self.sqp_tol = int(sqp_max_iter), float(sqp_tol)

    def _set_trim(self, u_e: Sequence[float] | None) -> None:
        """Hover (x_e, u_e) of the plant, and how far the design model's trim is from it."""
        x_e, u_e_plant = self.model.hover()
        self.x_e = np.asarray(x_e, float)
        self.u_e = _vector(u_e_plant if u_e is None else u_e, self.model.input_names, "mpc.u_e")
        self._u_e_design = np.asarray(self.design.hover()[1], float)
        # The prediction evaluates the design model this far from the real input, so that
        # its hover coincides with the plant's trim (zero when design model = plant).
        self._trim_offset = self._u_e_design - self.u_e
        self._design_at_trim = DesignAtTrim(self.design, self._trim_offset, self.sample_time)

    def _set_weights(self, output_weights, input_weights, input_rate_weights, weighting: str,
                     scale, slack_weight: float) -> None:
        """The cost's diagonals Qy (n,), Ru (k,), Rdu (k,) on SI variables (thesis-notes R1)
        and the soft bounds' ρ (R3)."""
        states, inputs = self.model.state_names, self.model.input_names
        w_y = _vector(output_weights, states, "mpc.output_weights", nonneg=True)
        w_u = _vector(input_weights, inputs, "mpc.input_weights", nonneg=True)
        w_du = _vector(input_rate_weights, inputs, "mpc.input_rate_weights", nonneg=True)
        if w_u.min() <= 0 and w_du.min() <= 0:
            raise ConfigError("mpc.input_weights", "every input needs an input weight > 0 "
                              "(or at least a rate weight > 0) for a unique solution")
        if weighting not in WEIGHTINGS:
            raise ConfigError("mpc.weighting", f"unknown weighting {weighting!r}; allowed: "
                              f"{', '.join(WEIGHTINGS)}")
        if weighting == "si":
            if scale is not None:
                raise ConfigError("mpc.scale", "scale factors apply only with weighting = "
                                  "'scaled' (with 'si' the weights are the cost's diagonals)")
            S_x, S_u = np.ones(self.n), np.ones(self.k)
            self.Qy, self.Ru, self.Rdu = w_y.copy(), w_u.copy(), w_du.copy()
        else:
            if scale is None:
                raise ConfigError("mpc.scale", "weighting = 'scaled' needs scale factors "
                                  "(D_x, D_u)")
            try:
                S_x, S_u = scale
            except (TypeError, ValueError):
                raise ConfigError("mpc.scale", "must be a pair (D_x, D_u) of vectors") from None
            S_x = _vector(S_x, states, "mpc.scale.x", positive=True)
            S_u = _vector(S_u, inputs, "mpc.scale.u", positive=True)
            # MATLAB's toolbox convention: the weight multiplies the scaled variable
            # inside the square.
            self.Qy = (w_y / S_x) ** 2
            self.Ru = (w_u / S_u) ** 2
            self.Rdu = (w_du / S_u) ** 2
        self.weighting = weighting
        self.scale = (S_x, S_u)
        self.weights = {"output": w_y, "input": w_u, "input_rate": w_du}
        if isinstance(slack_weight, bool) or not (
                isinstance(slack_weight, (int, float)) and math.isfinite(slack_weight)
                and slack_weight > 0):
            raise ConfigError("mpc.slack_weight", f"must be a number > 0, got {slack_weight!r}")
        self.slack_weight = float(slack_weight)

    def _set_bounds(self, u_min, u_max, du_min, du_max, y_min, y_max, soft
                    ) -> tuple[np.ndarray, np.ndarray]:
        """Input and input-rate bounds (hard), the bounded states and which are soft;
        returns the state bounds (n,) (±inf: unbounded)."""
        states, inputs, k = self.model.state_names, self.model.input_names, self.k
        self.u_min = _vector(u_min, inputs, "mpc.u_min", allow_inf=True)
        self.u_max = _vector(u_max, inputs, "mpc.u_max", allow_inf=True)
        if np.any(self.u_min > self.u_max):
            raise ConfigError("mpc.u_min", "must be ≤ u_max for every input")
        self.du_min = (np.full(k, -np.inf) if du_min is None
                       else _vector(du_min, inputs, "mpc.du_min", allow_inf=True))
        self.du_max = (np.full(k, np.inf) if du_max is None
                       else _vector(du_max, inputs, "mpc.du_max", allow_inf=True))
        if np.any(self.du_min > 0) or np.any(self.du_max < 0):
            raise ConfigError("mpc.du_min", "need du_min ≤ 0 ≤ du_max (holding the input "
                              "must be allowed)")
        y_lo = _vector(y_min, states, "mpc.y_min", allow_inf=True)
        y_hi = _vector(y_max, states, "mpc.y_max", allow_inf=True)
        if np.any(y_lo > y_hi):
            raise ConfigError("mpc.y_min", "must be ≤ y_max for every state")
        self.bounded = tuple(int(i) for i in
                             np.nonzero(np.isfinite(y_lo) | np.isfinite(y_hi))[0])
        self._rate_inputs = tuple(int(i) for i in np.nonzero(
            np.isfinite(self.du_min) | np.isfinite(self.du_max))[0])
        self._bounded_names = tuple(states[i] for i in self.bounded)
        self._soft = self._soft_mask(soft)
        return y_lo, y_hi

    def _set_hover_model(self) -> np.ndarray | None:
        """The design vehicle's hover model, ZOH at Ts and placed at the plant trim (module
        doc); the LQR fallback gain; returns the terminal weight P_N (DARE, (4.37)) or None."""
        A_h, B_h = self.design.linearize(self.x_e, self._u_e_design)
        Ad_h, Bd_h, _ = zoh_affine(A_h, B_h, np.zeros(self.n), self.sample_time)
        self._hover = (Ad_h, Bd_h, self.x_e - Ad_h @ self.x_e - Bd_h @ self.u_e)
        try:  # the last-resort fallback: continuous LQR with the MPC's weights (§12.1),
            # without python-control (controllers.lqr module doc)
            self._K = care_gain(A_h, B_h, np.diag(self.Qy), np.diag(self.Ru))
        except ConfigError:
            self._K = None
        if not self.terminal:
            return None
        try:
            return solve_discrete_are(Ad_h, Bd_h, np.diag(self.Qy), np.diag(self.Ru))
        except (ValueError, np.linalg.LinAlgError):
            # SciPy gives up on an ill-conditioned pencil (weights many decades apart).
            raise ConfigError("mpc.output_weights", "the terminal cost's Riccati equation "
                              "(DARE, (4.37)) has no accurate solution for these weights: "
                              "bring the output and input weights closer together, or set "
                              "[mpc] terminal = false") from None

    def _build_qp(self, P_N: np.ndarray | None, y_lo: np.ndarray, y_hi: np.ndarray,
                  x_ref, u_target) -> None:
        """The horizon QP (controllers.qp) with its sparsity fixed for every model the mode
        can write, filled with the hover model, bounds, reference and input target; the
        mode's prediction strategy on it."""
        Ad_h, Bd_h, _ = self._hover
        predict = PREDICTIONS[self.mode]
        if predict.varying:
            Ad_mask, Bd_mask = structural_masks(self.design)
        else:
            Ad_mask, Bd_mask = Ad_h != 0.0, Bd_h != 0.0
        self.layout = Layout(self.n, self.k, self.Np, self.Nc, self.bounded, self._rate_inputs)
        self.qp = qp = HorizonQP(self.layout, Qy=self.Qy, Ru=self.Ru, Rdu=self.Rdu, P_N=P_N,
                                 slack_weight=self.slack_weight, Ad_mask=Ad_mask,
                                 Bd_mask=Bd_mask, Ad=Ad_h, Bd=Bd_h)
        rate, bounded = list(self._rate_inputs), list(self.bounded)
        qp.set_input_bounds(self.u_min, self.u_max)
        qp.set_rate_bounds(self.du_min[rate], self.du_max[rate])
        qp.set_state_bounds(y_lo[bounded], y_hi[bounded])
        self._apply_caps()
        qp.set_input_target(self.u_e if u_target is None
                            else _vector(u_target, self.model.input_names, "mpc.u_target"))
        qp.set_reference(self._reference(x_ref))
        qp.set_dynamics(*self._hover)
        qp.set_initial_state(self.x_e)
        qp.set_previous_input(self.u_e)
        self._prediction = predict(self._design_at_trim, qp, sqp_max_iter=self.sqp_max_iter,
                                   sqp_tol=self.sqp_tol)

    def _set_tracking(self, reference: Reference | None, preview: bool) -> None:
        """The moving reference the steps track, and whether the horizon previews it."""
        if not isinstance(preview, (bool, np.bool_)):
            raise ConfigError("mpc.preview", f"must be true or false, got {preview!r:.40}")
        if reference is not None and not isinstance(reference, Reference):
            raise ConfigError("reference", f"must be a Reference, got {type(reference).__name__}")
        if reference is not None and reference.state_names != self.model.state_names:
            raise ConfigError("reference", f"is for the states {reference.state_names}, not "
                              f"{self.model.name}'s")
        self.preview = bool(preview)
        self.tracking = None
        if reference is not None:
            self.qp.set_reference(reference.value)  # r(0): the set point before a first step
            self.tracking = reference if reference.moving else None

    def _set_solver_settings(self, solver_settings: Mapping[str, Any] | None) -> None:
        """OSQP settings for warm-started and cold solves (the cold ones never looser)."""
        settings = dict(OSQP_SETTINGS)
        settings.update(solver_settings or {})
        self.solver_settings = settings
        cold = dict(COLD_START_SETTINGS)
        for key in ("eps_abs", "eps_rel"):
            cold[key] = min(cold[key], settings[key])
        cold["max_iter"] = max(cold["max_iter"], settings["max_iter"])
        self._cold_settings = cold
        self._warm_settings = {key: settings[key] for key in cold}

    # -- configuration helpers -----------------------------------------------------------
    def _soft_mask(self, soft: str | Iterable[str]) -> np.ndarray:
        nb = len(self.bounded)
        if isinstance(soft, str):
            if soft in ("outputs", "all"):
                return np.ones(nb, bool)
            if soft == "none":
                return np.zeros(nb, bool)
            soft = (soft,)
        names = tuple(soft)
        if names in (("outputs",), ("all",)):
            return np.ones(nb, bool)
        mask = np.zeros(nb, bool)
        for name in names:
            if name in self.model.input_names:
                raise ConfigError("mpc.soft", f"{name} is an input: input bounds are physical "
                                  "and always hard")
            if name not in self.model.state_names:
                raise ConfigError("mpc.soft", f"unknown state {name!r}; states are "
                                  f"{', '.join(self.model.state_names)}")
            if name not in self._bounded_names:
                raise ConfigError("mpc.soft", f"state {name} has no finite bound to soften")
            mask[self._bounded_names.index(name)] = True
        return mask

    def _apply_caps(self) -> None:
        self.qp.set_slack_caps(np.where(self._soft, np.inf, 0.0))

    def _reference(self, x_ref: Sequence[float] | Mapping[str, float]) -> np.ndarray:
        if isinstance(x_ref, Mapping):
            r = self.x_e.copy()
            for name, value in x_ref.items():
                r[self.model.state_index(name)] = float(value)
            return r
        return _vector(x_ref, self.model.state_names, "mpc.x_ref")

    # -- run-time updates ------------------------------------------------------------------
    def set_reference(self, x_ref: Sequence[float] | Mapping[str, float]) -> None:
        """New set point (n,) or {state: value} (others at hover), SI; cheap. Ends the
        tracking of a moving reference (``tracking``)."""
        self.tracking = None
        self.x_ref = self._reference(x_ref)
        self.qp.set_reference(self.x_ref)

    def set_state_bounds(self, lower: Sequence[float] | Mapping[str, float] | None = None,
                         upper: Sequence[float] | Mapping[str, float] | None = None, *,
                         hard: bool | None = True) -> None:
        """Change state bounds at run time (the planner's rectangle), SI; cheap.

        Parameters
        ----------
        lower, upper : (n,) sequence, or mapping state name -> value, or None
            A full vector replaces all bounds (entries of states without bound rows must
            stay ±inf); a mapping changes only the named states; None keeps them.
        hard : bool or None
            Make the changed states' bounds hard (True) or soft (False); None keeps.
        """
        qp = self.qp
        lo, hi = qp.state_lo.copy(), qp.state_hi.copy()
        touched: set[int] = set()
        for new, current, field in ((lower, lo, "lower"), (upper, hi, "upper")):
            if new is None:
                continue
            if isinstance(new, Mapping):
                items = [(self.model.state_index(s), float(v)) for s, v in new.items()]
            else:
                vec = _vector(new, self.model.state_names, f"mpc.bounds.{field}",
                              allow_inf=True)
                items = list(enumerate(vec))
            for i, v in items:
                if i in self.bounded:
                    b = self.bounded.index(i)
                    if current[b] != v or isinstance(new, Mapping):
                        touched.add(b)
                    current[b] = v
                elif math.isfinite(v):
                    raise ConfigError(f"mpc.bounds.{field}",
                                      f"state {self.model.state_names[i]} was unbounded when "
                                      "the controller was built; give it a (wide) finite bound "
                                      "in y_min/y_max to bound it later")
        if np.any(lo > hi):
            raise ConfigError("mpc.bounds.lower", "must be ≤ upper for every state")
        qp.set_state_bounds(lo, hi)
        if hard is not None and touched:
            self._soft[list(touched)] = not hard
        self._apply_caps()

    def set_input_target(self, u_target: Sequence[float]) -> None:
        """New input target u_t (k,), SI; cheap."""
        self.qp.set_input_target(_vector(u_target, self.model.input_names, "mpc.u_target"))

    def reset(self) -> None:
        """Forget the plan, the last input and the statistics (a new run)."""
        self._u_prev = self.u_e.copy()
        self._z: np.ndarray | None = None
        self._y: np.ndarray | None = None
        self._age = 0
        self.last_plan: Plan | None = None
        if self.tracking is not None:  # a rerun starts from r(0) again
            self.qp.set_reference(self.tracking.value)
        self.x_ref = self.qp.x_ref.copy()
        self._record = SolverRecord(self._bounded_names)
        # A fresh OSQP: its adapted ρ and iterates would make a rerun differ.
        qp = self.qp
        qp.set_dynamics(*self._hover)
        qp.set_initial_state(self.x_e)
        qp.set_previous_input(self.u_e)
        self._solver = osqp.OSQP()
        self._solver.setup(qp.P, qp.q, qp.A, qp.l, qp.u, **self.solver_settings)

    # -- prediction models -----------------------------------------------------------------
    def affine_zoh(self, x: np.ndarray, u: np.ndarray) -> StageModel:
        """ZOH model (Ad (n, n), Bd (n, k), dd (n,)) of the design vehicle linearized at
        (x, u) with its affine term, in the real input (see module doc): A-MPC's model."""
        return self._design_at_trim.affine_zoh(x, u)

    # -- the controller protocol -----------------------------------------------------------
    def step(self, t: float, x: np.ndarray) -> np.ndarray:
        """The input (k,) to apply now for the measured state x (n,), SI.

        The mode's prediction gives each QP's model (:mod:`controllers.modes`); the step
        ends at the first unusable solve (a fallback, :meth:`_failed`) or when the
        prediction is done (the last solve is the plan)."""
        t0 = time.perf_counter()
        x = np.asarray(x, float)
        if self.tracking is not None:
            r = self.tracking
            self.qp.set_reference(r.window(t, self.sample_time, self.Np) if self.preview
                                  else r.held(t, self.Np))
            self.x_ref = r.at(t)  # the LQR fallback's set point
        predict = self._prediction
        cold = self._z is None
        t_model = t_update = t_solve = 0.0
        iters = n_qp = 0
        res = None
        model = predict.model(x, self._u_prev, self._z)
        tb = time.perf_counter()
        t_model += tb - t0
        while True:
            if model is not None and not _sane(model):
                # Far outside the model's domain (e.g. an LTV stage past a singularity): OSQP
                # would refuse the update and keep its previous matrix, silently.
                u = self._failed(x, "prediction model not finite")
                break
            warm = None if res is None else (res.x.copy(), res.y.copy())
            res, ok, reason, it, tc = self._solve(x, model, cold and res is None, warm=warm)
            td = time.perf_counter()
            t_update += tc - tb
            t_solve += td - tc
            iters += it
            n_qp += 1
            if not ok:
                u = self._failed(x, reason)
                break
            model = predict.refined(x, res.x)
            tb = time.perf_counter()
            t_model += tb - td
            if model is None:
                u = self._accept(res)
                break
        u = self._clip(u)
        self._u_prev = u
        self._record.step(model=t_model, update=t_update, solve=t_solve,
                          total=time.perf_counter() - t0, iterations=iters,
                          qps=n_qp if predict.iterative else None)
        return u.copy()

    def _solve(self, x: np.ndarray, model: StageModel | None, cold: bool, *,
               warm: tuple[np.ndarray, np.ndarray] | None = None):
        """Write the model (None: keep the hover model), x(0) and u(k−1) into the QP and
        solve it. Returns (result, usable, reason, OSQP iterations, time after the update).

        Without a previous plan the solve is cold (tighter settings, the soft bounds solved
        hard first); a failed solve with hard state bounds is retried softened (thesis-notes §14.4).
        """
        qp, solver = self.qp, self._solver
        if model is not None:
            qp.set_dynamics(*model)
        qp.set_initial_state(x)
        qp.set_previous_input(self._u_prev)
        if model is not None:
            solver.update(q=qp.q, l=qp.l, u=qp.u, Ax=qp.A.data)
        else:
            solver.update(q=qp.q, l=qp.l, u=qp.u)
        if warm is None:
            if cold:
                warm = qp.initial_guess(x, self._u_prev)
            else:
                warm = qp.shift(self._z, self._y)
        if cold:
            solver.update_settings(**self._cold_settings)
        solver.warm_start(x=warm[0], y=warm[1])
        t2 = time.perf_counter()
        if cold and self._soft.any():
            res, iters = self._solve_hard_first(warm)
        else:
            res = solver.solve(raise_error=False)
            iters = res.info.iter
        ok = _usable(res.info.status, res.x)
        reason = (res.info.status if ok or np.isfinite(res.x).all()
                  else "non-finite solution")
        if not ok and self.soften_on_infeasible and self._hard_bounds():
            # thesis-notes §14.4: e.g. a disturbed start outside the hard box. Solve again with the
            # hard state bounds softened (same exact penalty) and count it.
            qp.set_slack_caps(np.full(len(self.bounded), np.inf))
            solver.update(u=qp.u)
            solver.warm_start(x=warm[0], y=warm[1])
            res = solver.solve(raise_error=False)
            iters += res.info.iter
            ok = _usable(res.info.status, res.x)
            self._apply_caps()
            solver.update(u=qp.u)
            self._record.softened += ok
        if cold:
            solver.update_settings(**self._warm_settings)
        if ok:
            self._record.inaccurate += res.info.status == "solved inaccurate"
        return res, ok, reason, iters, t2

    def _solve_hard_first(self, warm: tuple[np.ndarray, np.ndarray]) -> tuple[Any, int]:
        """A cold solve with soft bounds: first with every slack held at 0.

        From zero duals, ADMM needs hundreds of iterations to split an active soft bound's
        multiplier between its bound row and its slack (the quadrotors' z ≥ 0 holds with
        equality at hover: 680 iterations). The hard problem needs a few dozen, and
        its solution is the soft problem's optimum whenever no slack's cap row is pushed
        against (every bound multiplier below ρ: the penalty is exact). Otherwise, or if
        the hard problem is infeasible, the soft problem is solved from there.
        """
        qp, solver, L = self.qp, self._solver, self.layout
        qp.set_slack_caps(np.zeros(len(self.bounded)))
        solver.update(u=qp.u)
        # A shortcut, not a second full solve: where it does not converge quickly (an
        # infeasible hard problem, after an LQR fallback) the soft solve takes over. Left to
        # the cold cap, the two can take 20 000 iterations in one step of a planner flight.
        solver.update_settings(max_iter=min(HARD_FIRST_MAX_ITER, self._cold_settings["max_iter"]))
        res = solver.solve(raise_error=False)
        solver.update_settings(max_iter=self._cold_settings["max_iter"])
        iters = res.info.iter
        self._apply_caps()
        solver.update(u=qp.u)
        if _usable(res.info.status, res.x):
            pushed = res.y[L.r_eps:L.r_eps + L.ne].reshape(L.Np, L.nb)[:, self._soft]
            if not np.any(pushed > 1e-6):
                return res, iters
            warm = (res.x, res.y)
        solver.warm_start(x=warm[0], y=warm[1])
        res = solver.solve(raise_error=False)
        return res, iters + res.info.iter

    def _failed(self, x: np.ndarray, reason: str) -> np.ndarray:
        """Count a failed step; the fallback input (thesis-notes §12.1)."""
        self._record.failed(reason)
        return self._fallback(x)

    def _hard_bounds(self) -> bool:
        """Whether any bounded state is hard with a finite bound (softening can help)."""
        qp = self.qp
        finite = np.isfinite(qp.state_lo) | np.isfinite(qp.state_hi)
        return bool(np.any(~self._soft & finite))

    def _accept(self, res) -> np.ndarray:
        """Keep a usable solve as the plan; its first move."""
        qp = self.qp
        self._z, self._y = res.x.copy(), res.y.copy()  # OSQP reuses its buffers
        self._age = 0
        X, U, eps = qp.unpack(self._z)
        slack = np.maximum(eps.max(axis=0), 0.0) if eps.size else np.zeros(0)
        self._record.relaxed(slack)
        self.last_plan = Plan(X, U, slack, res.info.status)
        return U[0].copy()

    def _fallback(self, x: np.ndarray) -> np.ndarray:
        """The previous plan shifted (at most Nc times in a row), else the LQR input, else
        u(k−1) held (no LQR gain for these weights)."""
        if self._z is not None and self._age < self.Nc:
            self._z, self._y = self.qp.shift(self._z, self._y)
            self._age += 1
            self._record.fallbacks["previous_plan"] += 1
            return self.qp.unpack(self._z)[1][0].copy()
        self._z = self._y = None
        if self._K is None:
            self._record.fallbacks["hold"] += 1
            return self._u_prev.copy()
        self._record.fallbacks["lqr"] += 1
        return self.u_e - self._K @ (x - self.x_ref)

    def _clip(self, u: np.ndarray) -> np.ndarray:
        """Respect the rate and input bounds exactly (the QP meets them to its tolerance)."""
        u = np.minimum(np.maximum(u, self._u_prev + self.du_min), self._u_prev + self.du_max)
        return np.minimum(np.maximum(u, self.u_min), self.u_max)

    def stats(self) -> dict[str, Any]:
        """Solver record of the run so far (times in ms, slack in SI).

        Keys: ``mode``, ``steps``, ``solve_ms_median``, ``solve_ms_p99``, ``solve_ms_max``,
        ``step_ms_median``, ``step_ms_p99``, ``step_ms_max``, ``model_ms_median``
        (re-linearize + discretize), ``update_ms_median`` (write the QP data in place, OSQP
        update incl. refactorization, warm start), ``iterations_median``,
        ``iterations_max`` (OSQP's, per step), ``sqp_iterations_median``,
        ``sqp_iterations_max`` (QPs per step, NMPC; None otherwise), ``failures``,
        ``failure_reasons`` (OSQP status -> count), ``fallbacks`` (``previous_plan`` /
        ``lqr`` / ``hold`` -> count), ``softened`` (hard bounds relaxed to stay feasible),
        ``inaccurate`` ("solved inaccurate", used), ``soft_violation_max`` (largest bound
        relaxation used, SI of its state), ``soft_violation`` (state -> largest relaxation),
        ``n_var``, ``n_con``, ``nnz_A``, ``weighting``, ``output_weights``, ``input_weights``,
        ``input_rate_weights`` (as given, before any scaling), ``scale_x``, ``scale_u``.
        """
        return {
            "mode": self.mode,
            **self._record.stats(),
            "n_var": self.layout.n_var,
            "n_con": self.layout.n_con,
            "nnz_A": int(self.qp.A.nnz),
            "weighting": self.weighting,
            "output_weights": self.weights["output"].tolist(),
            "input_weights": self.weights["input"].tolist(),
            "input_rate_weights": self.weights["input_rate"].tolist(),
            "scale_x": self.scale[0].tolist(),
            "scale_u": self.scale[1].tolist(),
        }


def _sane(model: StageModel) -> bool:
    """Whether a prediction model is finite and of a size OSQP can factor."""
    return all(float(np.abs(a).max()) < 1e12 for a in model)  # False for NaN too


def _usable(status: str, z: np.ndarray) -> bool:
    """OSQP reached its (possibly lower-accuracy) termination with a finite solution."""
    return status in ("solved", "solved inaccurate") and bool(np.isfinite(z).all())


def thesis_mpc(model: Model, **overrides: Any) -> MPC:
    """An :class:`MPC` with the thesis' tuning (Tables 6.4/6.7,
    :data:`controllers.tuning.THESIS_MPC`), and under the model's preset that preset's
    changes (:func:`controllers.tuning.mpc_tuning`).

    Defaults beyond the tables: ``x_ref`` = hover, ``soft="outputs"`` (toolbox default,
    §9.3), the weights on SI variables (``weighting="si"``); with ``weighting="scaled"``
    the scale factors default to :func:`spans`.

    Parameters
    ----------
    model : Model
    **overrides
        Any :class:`MPC` keyword (``mode="ampc"``, ``x_ref={"x": 1.0}``, ``Np=…``), plus
        ``tau_rate_max`` (N·m/s): a hard rate bound ±tau_rate_max·Ts on the appendage
        joint torques (the thesis gives no value, §9.2).
    """
    table = mpc_tuning(model.name, model.preset)
    kw: dict[str, Any] = {key: (list(v) if isinstance(v, tuple) else v)
                          for key, v in table.items()}
    kw["x_ref"] = model.hover()[0]
    kw["soft"] = "outputs"
    rate = overrides.pop("tau_rate_max", None)
    kw.update(overrides)
    if kw.get("weighting") == "scaled" and kw.get("scale") is None:
        kw["scale"] = spans(model)
    if rate is not None:
        if isinstance(rate, bool) or not (isinstance(rate, (int, float)) and rate > 0):
            raise ConfigError("limits.tau_rate_max", f"must be > 0 N·m/s, got {rate!r}")
        Ts = float(kw.get("Ts", TS))
        du = np.full(model.n_inputs, np.inf)
        for name in model.spec.appendage_inputs:
            du[model.input_index(name)] = rate * Ts
        kw["du_max"] = du if kw.get("du_max") is None else np.minimum(kw["du_max"], du)
        kw["du_min"] = -du if kw.get("du_min") is None else np.maximum(kw["du_min"], -du)
    return MPC(model, **kw)


def _vector(value: Any, names: Sequence[str], field: str, *, nonneg: bool = False,
            positive: bool = False, allow_inf: bool = False) -> np.ndarray:
    """A checked float vector with one entry per name."""
    try:
        v = np.array(value, dtype=float).reshape(-1)
    except (TypeError, ValueError):
        raise ConfigError(field, f"must be a list of {len(names)} numbers") from None
    if v.size != len(names):
        raise ConfigError(field, f"needs {len(names)} entries in the order {', '.join(names)}; "
                          f"got {v.size}")
    for name, x in zip(names, v):
        if math.isnan(x) or (not allow_inf and not math.isfinite(x)):
            raise ConfigError(field, f"entry {name} is {x}; must be finite")
        if nonneg and x < 0:
            raise ConfigError(field, f"entry {name} is {x:g}; must be ≥ 0")
        if positive and x <= 0:
            raise ConfigError(field, f"entry {name} is {x:g}; must be > 0")
    return v
