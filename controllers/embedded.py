"""A controller's step as numbers: everything a code generator needs to replay
:meth:`controllers.mpc.MPC.step` or an :class:`controllers.lqr.LQR` law elsewhere (the C
export, ``workbench export``), read from a built controller, never recomputed.

The MPC's QP is taken as it stands after :meth:`~controllers.mpc.MPC.reset` (the hover
model written, x(0) = x_e, u(k−1) = u_e): the state OSQP was set up in. Every array is a
copy; values are those the Python step writes (equilibrated where OSQP sees them), so that
an exported step that applies the same formulas in the same order writes the same numbers.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from .lqr import LQR
from .mpc import HARD_FIRST_MAX_ITER, MPC
from .prediction import _C12, _PS, _PS_DIAG
from .reference import Reference


def lqr_data(ctrl: LQR) -> dict[str, Any]:
    """The law u = u_e − K (x − r) of an LQR: ``K`` (k, n), ``u_e`` (k,), ``x_ref`` (n,) and
    ``sample_time`` (s, None for a continuous law)."""
    return {"K": ctrl.K.copy(), "u_e": ctrl.u_e.copy(), "x_ref": ctrl.x_ref.copy(),
            "sample_time": ctrl.sample_time}


def mpc_data(ctrl: MPC) -> dict[str, Any]:
    """What one MPC step reads and writes, as arrays (SI unless said "scaled").

    Keys
    ----
    mode, Ts, Np, Nc, n, k, nb, nr, n_var, n_con, nnz_A : the sizes
    tracking, preview : whether each step is handed a moving reference, and whether over
        the horizon (r(k+1) … r(k+Np)) or held (r(k) at every stage)
    offsets : dict of the layout's variable and row offsets (``ix``, ``iu``, ``ie``,
        ``r_dyn``, ``r_u``, ``r_du``, ``r_lo``, ``r_hi``, ``r_eps``)
    bounded, rate_inputs : state / input indices with bound / rate rows
    x_e, u_e : the plant's hover; ``x_ref`` the set point the QP holds
    u_min, u_max, du_min, du_max : (k,) input and per-sample rate bounds (±inf: none)
    soft : (nb,) bool, which bounded states are soft; ``state_lo``, ``state_hi`` (nb,)
    K : (k, n) LQR fallback gain or None
    q, l, u, A_data : the QP's vectors and A's CSC values as OSQP was set up with (scaled)
    D, qscale, yscale, E : (n_var,), (n_var,), (n_con,), (n_con,) equilibration
    Qy, Rdu : (n,), (k,) cost diagonals; ``P_N`` (n, n) terminal weight or None
    q_u0_base : (k,) the first move's linear cost without its rate term (SI)
    du_lo, du_hi : (nr,) rate bounds of the rate rows
    Ad_h, Bd_h, dd_h : the hover model (ZOH at Ts, at the plant trim)
    Ad_mask, Bd_mask : bool (n, n), (n, k) — slots of A-MPC models in A
    pos_Ad, fac_Ad : (Np−1, nnz(Ad_mask)) CSC positions and SI → scaled factors of the Ad
        slots of stages 1 … Np−1; ``pos_Bd``, ``fac_Bd`` (Np, nnz(Bd_mask)) the Bd slots
    shift_z, shift_y : gather indices of the one-stage shift of a solution
    trim_offset : (k,) u_e,design − u_e; ``design_params`` the design model's p (EOM order)
    settings : the OSQP settings of a warm-started solve; ``cold_settings`` those of a cold
        one (``eps_abs``, ``eps_rel``, ``max_iter``); ``hard_first_max_iter``
    soften_on_infeasible : bool
    expm : the coefficients of :func:`controllers.prediction.expm_batch`: ``ps`` (3, 3)
        Paterson–Stockmeyer blocks, ``ps_diag`` (3,), ``c12`` = 1/12!
    """
    qp, L = ctrl.qp, ctrl.layout
    if ctrl._z is not None:
        raise ValueError("export a controller before its first step (after reset())")
    Ad_h, Bd_h, dd_h = ctrl._hover
    copy = np.array
    return {
        "mode": ctrl.mode, "Ts": ctrl.sample_time,
        "tracking": ctrl.tracking is not None,
        "preview": ctrl.tracking is not None and ctrl.preview,
        "Np": L.Np, "Nc": L.Nc, "n": L.n, "k": L.k,
        "nb": L.nb, "nr": L.nr, "n_var": L.n_var, "n_con": L.n_con, "nnz_A": int(qp.A.nnz),
        "offsets": {name: getattr(L, name) for name in
                    ("ix", "iu", "ie", "r_dyn", "r_u", "r_du", "r_lo", "r_hi", "r_eps")},
        "bounded": tuple(L.bounded), "rate_inputs": tuple(L.rate_inputs),
        "x_e": copy(ctrl.x_e), "u_e": copy(ctrl.u_e), "x_ref": copy(qp.x_ref),
        "u_min": copy(ctrl.u_min), "u_max": copy(ctrl.u_max),
        "du_min": copy(ctrl.du_min), "du_max": copy(ctrl.du_max),
        "soft": copy(ctrl._soft), "state_lo": copy(qp.state_lo), "state_hi": copy(qp.state_hi),
        "K": None if ctrl._K is None else copy(ctrl._K),
        "q": copy(qp.q), "l": copy(qp.l), "u": copy(qp.u), "A_data": copy(qp.A.data),
        "D": copy(qp.D), "qscale": copy(qp._qscale), "yscale": copy(qp._yscale),
        "E": copy(qp.E), "Qy": copy(qp.Qy), "Rdu": copy(qp.Rdu),
        "P_N": None if qp.P_N is None else copy(qp.P_N),
        "q_u0_base": copy(qp._q_u0_base), "du_lo": copy(qp._du_lo), "du_hi": copy(qp._du_hi),
        "Ad_h": copy(Ad_h), "Bd_h": copy(Bd_h), "dd_h": copy(dd_h),
        "Ad_mask": copy(qp.Ad_mask), "Bd_mask": copy(qp.Bd_mask),
        "pos_Ad": copy(qp._pos_Ad), "fac_Ad": copy(qp._fac_Ad),
        "pos_Bd": copy(qp._pos_Bd), "fac_Bd": copy(qp._fac_Bd),
        "shift_z": copy(qp._shift_z), "shift_y": copy(qp._shift_y),
        "trim_offset": copy(ctrl._trim_offset),
        "design_params": tuple(float(ctrl.design.params[key])
                               for key in ctrl.design.spec.eom_params),
        "settings": dict(ctrl.solver_settings),
        "cold_settings": dict(ctrl._cold_settings),
        "warm_settings": dict(ctrl._warm_settings),
        "hard_first_max_iter": min(HARD_FIRST_MAX_ITER, ctrl._cold_settings["max_iter"]),
        "soften_on_infeasible": ctrl.soften_on_infeasible,
        "expm": {"ps": _PS.copy(), "ps_diag": _PS_DIAG.copy(), "c12": _C12},
    }




def reference_data(ref: Reference) -> dict[str, Any]:
    """r(t) of :meth:`controllers.reference.Reference.at` as arrays: ``base`` (n,), ``tables``
    [(state index, t (m,), value (m,))] interpolated linearly and held beyond the ends,
    ``slopes`` [(state index, t (m,), slope (m − 1,))] piecewise constant from each
    breakpoint, 0 beyond the ends (the derived rates); ``moving``."""
    return {"base": ref.base.copy(), "moving": ref.moving,
            "tables": [(i, t.copy(), v.copy()) for i, t, v in ref._tables],
            "slopes": [(i, t.copy(), v.copy()) for i, t, v in ref._slopes]}


def write_solver(ctrl: MPC, folder: str, parameters: str) -> None:
    """OSQP's generated C of the controller's QP into ``folder`` (its sources, ``inc/``,
    ``src/``, and ``ctrl_workspace.c/.h``: the problem data and solver state as set up),
    with ``parameters`` "vectors" (q, l, u updatable) or "matrices" (P and A values too).
    Offline: OSQP's Python wrapper is not generated and nothing is compiled."""
    if ctrl._z is not None:
        raise ValueError("export a controller before its first step (after reset())")
    ctrl._solver.codegen(folder, parameters=parameters, extension_name=None, prefix="ctrl_",
                         force_rewrite=True, compile=False)


__all__ = ["lqr_data", "mpc_data", "reference_data", "write_solver"]
