"""Timing of MPC and A-MPC per control step, and the same A-MPC done with cvxpy.

Scenario (spec §15.3/§15.7, thesis tuning of Tables 6.4/6.7 via :func:`thesis_mpc`):
nonlinear plant, initial body pitch 30° (θ1 for the bi-rotors, θ for the quadrotors), unit
step in x, one control step every Ts = 0.05 s. A step is timed from outside
``controller.step`` — re-linearization, discretization, QP update and solve, fallbacks.

The cvxpy baselines solve the identical A-MPC QP (same re-linearized model, cost, bounds,
slack penalty, OSQP tolerances) at the states our A-MPC visited, replayed in order:

* ``rebuild``: a new ``cvxpy.Problem`` every step (the straightforward way);
* ``dpp``: one problem with ``cvxpy.Parameter`` for Ad, Bd, dd, x(k), u(k−1), built once
  and re-solved each step (cvxpy's fast path, DPP, warm-started).

Both include the re-linearization in their step time. Run ``python -m controllers.mpc_bench``.
"""

from __future__ import annotations

import contextlib
import math
import time
from typing import Any, Callable, Iterator

import numpy as np

import models
from models.plant import Plant

from .mpc import MPC, thesis_mpc
from .simulate import simulate

SCENARIO = {"pitch_deg": 30.0, "x_ref": 1.0}
BENCH_MODELS = ("birotor_appendage", "quadrotor_appendage")


@contextlib.contextmanager
def single_thread_blas() -> Iterator[bool]:
    """Limit BLAS/OpenMP pools to one thread if threadpoolctl is installed (yields whether
    it was); our step uses no LAPACK call, but cvxpy and the plant may."""
    try:
        from threadpoolctl import threadpool_limits
    except ImportError:
        yield False
        return
    with threadpool_limits(limits=1):
        yield True


def initial_state(model: models.Model) -> np.ndarray:
    """Hover with the body pitched by :data:`SCENARIO` ``pitch_deg``."""
    x0 = model.hover()[0].copy()
    pitch = "theta1" if model.spec.planar else "theta"
    x0[model.state_index(pitch)] = math.radians(SCENARIO["pitch_deg"])
    return x0


def closed_loop(ctrl: MPC, plant: Plant, x0: np.ndarray, steps: int
                ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Run ``steps`` control steps; (step times (steps,) s, states (steps, n) at which each
    step was taken, inputs (steps, k) applied)."""
    times = np.empty(steps)
    xs = np.empty((steps, len(x0)))
    us = np.empty((steps, ctrl.k))
    x = np.asarray(x0, float)
    Ts = ctrl.sample_time
    for k in range(steps):
        xs[k] = x
        t0 = time.perf_counter()
        u = ctrl.step(k * Ts, x)
        times[k] = time.perf_counter() - t0
        us[k] = u
        x = np.array(plant.hold(x.tolist(), u.tolist(), Ts))
        if not np.all(np.isfinite(x)):
            return times[:k + 1], xs[:k + 1], us[:k + 1]
    return times, xs, us


# -- cvxpy baselines -------------------------------------------------------------------------
def _cvxpy_problem(ctrl: MPC, cp: Any, Ad, Bd, dd, b0, u_prev):
    """The A-MPC QP of :mod:`controllers.qp` in cvxpy (vectorized over the horizon, SI).

    Ad, Bd, dd, b0 = Ad x(k) + dd (the first stage: a product of two Parameters would not
    be DPP) and u_prev are constants or Parameters. Returns (problem, moves (Nc, k))."""
    L, qp = ctrl.layout, ctrl.qp
    n, k, Np, Nc = L.n, L.k, L.Np, L.Nc
    X = cp.Variable((Np, n))
    U = cp.Variable((Nc, k))
    block = np.zeros((Np, Nc))  # u(i) = u(min(i, Nc − 1))
    block[np.arange(Np), np.minimum(np.arange(Np), Nc - 1)] = 1.0
    U_all = block @ U
    first = cp.reshape(b0 + Bd @ U[0], (1, n), order="C")
    drift = np.ones((Np - 1, 1)) @ cp.reshape(dd, (1, n), order="C")
    rest = X[:-1] @ Ad.T + U_all[1:] @ Bd.T + drift
    cons = [X == cp.vstack([first, rest]), U >= np.tile(ctrl.u_min, (Nc, 1)),
            U <= np.tile(ctrl.u_max, (Nc, 1))]
    cost = cp.sum(cp.multiply(np.tile(qp.Qy, (Np, 1)), cp.square(X - qp.x_ref)))
    cost += cp.sum(cp.multiply(np.tile(qp.Ru, (Np, 1)), cp.square(U_all - qp.u_target)))
    dU = cp.vstack([cp.reshape(U[0] - u_prev, (1, k), order="C"), U[1:] - U[:-1]])
    cost += cp.sum(cp.multiply(np.tile(qp.Rdu, (Nc, 1)), cp.square(dU)))
    if qp.P_N is not None:
        cost += cp.quad_form(X[Np - 1] - qp.x_ref, qp.P_N)
    ri = list(L.rate_inputs)
    if ri:
        cons += [dU[:, ri] >= np.tile(ctrl.du_min[ri], (Nc, 1)),
                 dU[:, ri] <= np.tile(ctrl.du_max[ri], (Nc, 1))]
    if L.nb:
        b = list(L.bounded)
        eps = cp.Variable(L.nb)
        relax = np.ones((Np, 1)) @ cp.reshape(cp.multiply(qp.slack_scale, eps), (1, L.nb),
                                              order="C")
        lo, hi = qp.state_lo, qp.state_hi
        for idx, side in ((np.nonzero(np.isfinite(lo))[0], 1.0),
                          (np.nonzero(np.isfinite(hi))[0], -1.0)):
            if idx.size:
                xb = X[:, [b[j] for j in idx]]
                bound = np.tile((lo if side > 0 else hi)[idx], (Np, 1))
                cons.append(side * (xb + side * relax[:, idx.tolist()]) >= side * bound)
        cons.append(eps >= 0)
        hard = np.nonzero(~ctrl._soft)[0]
        if hard.size:
            cons.append(eps[hard] <= 0)
        cost += qp.slack_quadratic * cp.sum_squares(eps) + qp.slack_linear * cp.sum(eps)
    return cp.Problem(cp.Minimize(cost), cons), U


def _osqp_kwargs(ctrl: MPC) -> dict[str, Any]:
    s = ctrl.solver_settings
    return {"eps_abs": s["eps_abs"], "eps_rel": s["eps_rel"], "max_iter": s["max_iter"],
            "polish": False, "verbose": False}


def cvxpy_rebuild(ctrl: MPC, xs: np.ndarray, us: np.ndarray, steps: int
                  ) -> tuple[np.ndarray, np.ndarray]:
    """Step times (s) and first moves of the rebuild-every-step baseline on the replayed
    states xs (m, n) with previous inputs from us."""
    import cvxpy as cp

    times, first = [], []
    kw = _osqp_kwargs(ctrl)
    for k in range(min(steps, len(xs))):
        u_prev = ctrl.u_e if k == 0 else us[k - 1]
        t0 = time.perf_counter()
        Ad, Bd, dd = ctrl.affine_zoh(xs[k], u_prev)
        prob, U = _cvxpy_problem(ctrl, cp, Ad, Bd, dd, Ad @ xs[k] + dd, u_prev)
        prob.solve(solver=cp.OSQP, **kw)
        times.append(time.perf_counter() - t0)
        first.append(U.value[0] if U.value is not None else np.full(ctrl.k, np.nan))
    return np.array(times), np.array(first)


def cvxpy_dpp(ctrl: MPC, xs: np.ndarray, us: np.ndarray, steps: int
              ) -> tuple[np.ndarray, np.ndarray, float]:
    """As :func:`cvxpy_rebuild` with Parameters (DPP): (step times, first moves, build s)."""
    import cvxpy as cp

    n, k = ctrl.n, ctrl.k
    Ad, Bd = cp.Parameter((n, n)), cp.Parameter((n, k))
    dd, b0, u_prev = cp.Parameter(n), cp.Parameter(n), cp.Parameter(k)
    t0 = time.perf_counter()
    prob, U = _cvxpy_problem(ctrl, cp, Ad, Bd, dd, b0, u_prev)
    kw = _osqp_kwargs(ctrl)
    build = time.perf_counter() - t0
    times, first = [], []
    for j in range(min(steps, len(xs))):
        up = ctrl.u_e if j == 0 else us[j - 1]
        t0 = time.perf_counter()
        A_, B_, d_ = ctrl.affine_zoh(xs[j], up)
        Ad.value, Bd.value, dd.value, b0.value, u_prev.value = A_, B_, d_, A_ @ xs[j] + d_, up
        prob.solve(solver=cp.OSQP, warm_start=True, **kw)
        times.append(time.perf_counter() - t0)
        first.append(U.value[0] if U.value is not None else np.full(k, np.nan))
    return np.array(times), np.array(first), build


# -- the benchmark ----------------------------------------------------------------------------
def bench_mpc(model_name: str, *, steps: int = 200, baseline_steps: int = 20,
              dpp_steps: int = 100, preset: str = "thesis", ltv: bool = False
              ) -> dict[str, float]:
    """Per-step times of MPC and A-MPC on ``model_name`` and the comparisons.

    Parameters
    ----------
    model_name : str
        Any model with thesis MPC tuning; the reference cases are ``birotor_appendage``
        (Np = 45, Nc = 10) and ``quadrotor_appendage`` (Np = 30, Nc = 4).
    steps : int
        Closed-loop control steps for MPC and A-MPC (200 = 10 s).
    baseline_steps, dpp_steps : int
        Replayed steps for the cvxpy rebuild and DPP baselines (rebuilding is slow).
    ltv : bool
        Also time ``mode="ampc_ltv"`` (adds ``ampc_ltv_step_ms_median/p99.<model>``).

    Returns
    -------
    dict str -> float
        ``mpc_step_ms_median.<model>``, ``mpc_step_ms_p99.<model>``,
        ``ampc_step_ms_median.<model>``, ``ampc_step_ms_p99.<model>``,
        ``ampc_speedup_vs_baseline.<model>`` (cvxpy rebuild median / ours),
        ``ampc_speedup_vs_cvxpy_dpp.<model>`` (cvxpy DPP median / ours) — NaN without
        cvxpy — and ``ampc_run10s_s.<model>`` (wall time of a 10 s A-MPC run through
        :func:`controllers.simulate.simulate`, plant integration included).
    """
    model = models.get(model_name, preset)
    x0 = initial_state(model)
    ref = {"x": SCENARIO["x_ref"]}
    out: dict[str, float] = {}
    with single_thread_blas():
        ctrl = None
        for mode in ("mpc", "ampc_ltv", "ampc") if ltv else ("mpc", "ampc"):
            ctrl = thesis_mpc(model, mode=mode, x_ref=ref)
            plant = Plant(model, "nonlinear", ctrl.u_min, ctrl.u_max)
            times, xs, us = closed_loop(ctrl, plant, x0, steps)
            out[f"{mode}_step_ms_median.{model_name}"] = float(np.median(times) * 1e3)
            out[f"{mode}_step_ms_p99.{model_name}"] = float(np.percentile(times, 99) * 1e3)
        ours = out[f"ampc_step_ms_median.{model_name}"]
        try:
            import cvxpy  # noqa: F401
        except ImportError:
            rebuild = dpp = math.nan
        else:
            rebuild = float(np.median(cvxpy_rebuild(ctrl, xs, us, baseline_steps)[0]) * 1e3)
            dpp = float(np.median(cvxpy_dpp(ctrl, xs, us, dpp_steps)[0]) * 1e3)
        out[f"ampc_speedup_vs_baseline.{model_name}"] = rebuild / ours
        out[f"ampc_speedup_vs_cvxpy_dpp.{model_name}"] = dpp / ours
        ctrl = thesis_mpc(model, mode="ampc", x_ref=ref)
        plant = Plant(model, "nonlinear", ctrl.u_min, ctrl.u_max)
        t0 = time.perf_counter()
        simulate(plant, ctrl, x0, 10.0)
        out[f"ampc_run10s_s.{model_name}"] = time.perf_counter() - t0
    return out


def bench_all(*, quick: bool = False, log: Callable[[str], None] | None = None,
              ltv: bool = False) -> dict[str, float]:
    """:func:`bench_mpc` on :data:`BENCH_MODELS` (the ``mpc`` group of ``workbench bench``).

    ``quick`` runs 60 closed-loop steps and fewer cvxpy replays; ``log`` gets one line per
    figure.
    """
    kw = ({"steps": 60, "baseline_steps": 3, "dpp_steps": 20} if quick else {})
    out: dict[str, float] = {}
    for name in BENCH_MODELS:
        figures = bench_mpc(name, ltv=ltv, **kw)
        out.update(figures)
        if log:
            for key, value in figures.items():
                log(f"{key:48s} {value:10.3f}")
    return out


def main() -> None:
    bench_all(log=print, ltv=True)


if __name__ == "__main__":
    main()
