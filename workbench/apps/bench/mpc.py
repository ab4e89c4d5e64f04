"""Timing of MPC and A-MPC per control step, and the same A-MPC done with cvxpy.

Scenario (thesis-notes §15.3/§15.7, thesis tuning of Tables 6.4/6.7 via :func:`thesis_mpc`):
nonlinear plant, initial body pitch 30° (θ1 for the bi-rotors, θ for the quadrotors), unit
step in x, one control step every Ts = 0.05 s. A step is timed from outside
``controller.step`` — re-linearization, discretization, QP update and solve, fallbacks.

The cvxpy baselines solve the identical A-MPC QP (same re-linearized model, cost, bounds,
slack penalty, OSQP tolerances) at the states our A-MPC visited, replayed in order:

* ``rebuild``: a new ``cvxpy.Problem`` every step (the straightforward way);
* ``dpp``: one problem with ``cvxpy.Parameter`` for Ad, Bd, dd, x(k), u(k−1), built once
  and re-solved each step (cvxpy's fast path, DPP, warm-started).

Both include the re-linearization in their step time. Run ``python -m workbench.apps.bench.mpc``.
"""

from __future__ import annotations

import contextlib
import math
import time
import types
from typing import Any, Callable, Iterator

import numpy as np

import models
from models.plant import Plant

from controllers.mpc import MPC, thesis_mpc
from controllers.simulate import simulate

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
    stages = Np - 1 if qp.P_N is not None else Np  # the terminal weight replaces the last
    cost = cp.sum(cp.multiply(np.tile(qp.Qy, (stages, 1)), cp.square(X[:stages] - qp.x_ref)))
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
        eps = cp.Variable((Np, L.nb))  # one slack per bounded state and stage, SI
        lo, hi = qp.state_lo, qp.state_hi
        for idx, side in ((np.nonzero(np.isfinite(lo))[0], 1.0),
                          (np.nonzero(np.isfinite(hi))[0], -1.0)):
            if idx.size:
                xb = X[:, [b[j] for j in idx]]
                bound = np.tile((lo if side > 0 else hi)[idx], (Np, 1))
                cons.append(side * (xb + side * eps[:, idx.tolist()]) >= side * bound)
        cons.append(eps >= 0)
        hard = np.nonzero(~ctrl._soft)[0]
        if hard.size:
            cons.append(eps[:, hard.tolist()] <= 0)
        cost += qp.slack_weight * cp.sum(eps)
    return cp.Problem(cp.Minimize(cost), cons), U


def _osqp_kwargs(ctrl: MPC) -> dict[str, Any]:
    s = ctrl.solver_settings
    # SCIPY: the expressions here have no CPP canonicalization (cvxpy would warn and fall back).
    return {"eps_abs": s["eps_abs"], "eps_rel": s["eps_rel"], "max_iter": s["max_iter"],
            "polish": False, "verbose": False, "canon_backend": "SCIPY"}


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


# -- closed-loop quality ----------------------------------------------------------------------
def quality(model: models.Model, ctrl: MPC, x: np.ndarray, u: np.ndarray) -> dict[str, float]:
    """Bound excess and smoothness of a closed loop: states x (m, n) and inputs u (m, k) at
    the output samples. ``excess_deg`` / ``excess_m``: the largest excess beyond the
    controller's state bounds over angle / position states; ``thrust_tv_n``: the largest
    total variation of a thrust input (F1, F2 or U1) over the run."""
    lo, hi = ctrl.qp.state_lo, ctrl.qp.state_hi
    excess_deg = excess_m = 0.0
    for j, i in enumerate(ctrl.bounded):
        e = float(max(0.0, lo[j] - x[:, i].min(), x[:, i].max() - hi[j]))
        if model.is_angle(model.state_names[i]):
            excess_deg = max(excess_deg, math.degrees(e))
        else:
            excess_m = max(excess_m, e)
    thrusts = [model.input_index(n) for n in model.input_names if n in ("F1", "F2", "U1")]
    tv = max(float(np.abs(np.diff(u[:, i])).sum()) for i in thrusts)
    return {"excess_deg": excess_deg, "excess_m": excess_m, "thrust_tv_n": tv}


def stage_cost(ctrl: MPC, x: np.ndarray, u: np.ndarray) -> float:
    """The controller's own stage cost summed over a closed loop sampled at Ts: states x
    (m, n), inputs u (m, k) — the yardstick two NMPC solvers are compared by."""
    ex = x - ctrl.x_ref
    eu = u - ctrl.qp.u_target
    du = np.diff(np.vstack([ctrl.u_e, u]), axis=0)
    return float(np.sum(ex * ex * ctrl.Qy) + np.sum(eu * eu * ctrl.Ru)
                 + np.sum(du * du * ctrl.Rdu))


# -- the benchmark ----------------------------------------------------------------------------
def bench_mpc(model_name: str, *, steps: int = 200, baseline_steps: int = 20,
              dpp_steps: int = 100, preset: str = "thesis", ltv: bool = False
              ) -> dict[str, float]:
    """Per-step times and closed-loop quality of MPC and A-MPC on ``model_name``, and the
    cvxpy comparisons.

    Parameters
    ----------
    model_name : str
        Any model with thesis MPC tuning; the reference cases are ``birotor_appendage``
        (Np = 45, Nc = 10) and ``quadrotor_appendage`` (Np = 30, Nc = 4).
    steps : int
        Closed-loop control steps (200 = 10 s).
    baseline_steps, dpp_steps : int
        Replayed steps for the cvxpy rebuild and DPP baselines (rebuilding is slow).
    ltv : bool
        Also run ``mode="ampc_ltv"``.

    Returns
    -------
    dict str -> float
        Per mode (``mpc``, ``ampc``[, ``ampc_ltv``]): ``<mode>_step_ms_median``, ``_p99``,
        ``_max``, ``<mode>_step_p99_over_median`` (the tail against the median of the same
        run, a ratio that holds on any CPU), ``<mode>_bound_excess_deg``,
        ``<mode>_thrust_tv_n``, ``<mode>_failures``;
        for A-MPC also ``ampc_speedup_vs_cvxpy_dpp`` (the headline: cvxpy with Parameters,
        built once), ``ampc_speedup_vs_baseline`` (cvxpy rebuilt every step),
        ``ampc_first_move_gap_vs_cvxpy_n`` (largest |first move − cvxpy's| over the replayed
        steps, N or N·m; both solve the same QP with OSQP at eps 1e-4 on
        differently scaled data: up to ≈0.1 is the two solvers' tolerance),
        ``ampc_run10s_s`` (wall time of the 10 s run, plant included). Keys end in
        ``.<model>``; NaN where cvxpy is missing.
    """
    model = models.get(model_name, preset)
    x0 = initial_state(model)
    ref = {"x": SCENARIO["x_ref"]}
    out: dict[str, float] = {}
    Ts = 0.05
    per = 5  # output samples per control step
    with single_thread_blas():
        for mode in ("mpc", "ampc_ltv", "ampc") if ltv else ("mpc", "ampc"):
            ctrl = thesis_mpc(model, mode=mode, x_ref=ref)
            plant = Plant(model, "nonlinear", ctrl.u_min, ctrl.u_max)
            t0 = time.perf_counter()
            run = simulate(plant, ctrl, x0, steps * Ts, output_dt=Ts / per)
            wall = time.perf_counter() - t0
            st = ctrl.stats()
            q = quality(model, ctrl, run.x, run.u)
            for key, value in (("step_ms_median", st["step_ms_median"]),
                               ("step_ms_p99", st["step_ms_p99"]),
                               ("step_ms_max", st["step_ms_max"]),
                               ("bound_excess_deg", q["excess_deg"]),
                               ("thrust_tv_n", q["thrust_tv_n"]),
                               ("failures", st["failures"])):
                out[f"{mode}_{key}.{model_name}"] = math.nan if value is None else float(value)
            median, p99 = st["step_ms_median"], st["step_ms_p99"]
            out[f"{mode}_step_p99_over_median.{model_name}"] = (
                math.nan if not median or p99 is None else p99 / median)
            if run.status != "ok":
                out[f"{mode}_step_ms_median.{model_name}"] = math.nan  # not a valid figure
            if mode == "ampc":
                out[f"ampc_run10s_s.{model_name}"] = wall
                xs, us = run.x[:-1:per], run.u[:-1:per]  # at the sampling instants
                a_ctrl = ctrl
        ours = out[f"ampc_step_ms_median.{model_name}"]
        try:
            import cvxpy  # noqa: F401
        except ImportError:
            rebuild = dpp = gap = math.nan
        else:
            ours_first = us[:max(baseline_steps, dpp_steps)]
            t_rb, first_rb = cvxpy_rebuild(a_ctrl, xs, us, baseline_steps)
            t_dpp, first_dpp, _ = cvxpy_dpp(a_ctrl, xs, us, dpp_steps)
            rebuild = float(np.median(t_rb) * 1e3)
            dpp = float(np.median(t_dpp) * 1e3)
            gap = float(max(np.abs(first_rb - ours_first[:len(first_rb)]).max(),
                            np.abs(first_dpp - ours_first[:len(first_dpp)]).max()))
        out[f"ampc_speedup_vs_cvxpy_dpp.{model_name}"] = dpp / ours
        out[f"ampc_speedup_vs_baseline.{model_name}"] = rebuild / ours
        out[f"ampc_first_move_gap_vs_cvxpy_n.{model_name}"] = gap
    return out


def bench_all(*, quick: bool = False, log: Callable[[str], None] | None = None,
              ltv: bool = False) -> dict[str, float]:
    """:func:`bench_mpc` on :data:`BENCH_MODELS` and :func:`bench_nmpc` (the ``mpc`` group of
    ``workbench bench``).

    ``quick`` runs 60 closed-loop steps and fewer replays; ``log`` gets one line per figure.
    """
    kw = ({"steps": 60, "baseline_steps": 3, "dpp_steps": 20} if quick else {})
    out: dict[str, float] = {}
    for name in BENCH_MODELS:
        figures = bench_mpc(name, ltv=ltv, **kw)
        out.update(figures)
        if log:
            for key, value in figures.items():
                log(f"{key:48s} {value:10.3f}")
    figures = bench_nmpc("birotor_appendage", steps=60 if quick else 200)
    out.update(figures)
    if log:
        for key, value in figures.items():
            log(f"{key:48s} {value:10.3f}")
    return out


# -- NMPC against IPOPT ------------------------------------------------------------------------
def _ipopt_solver(ctrl: MPC) -> tuple[Any, dict[str, np.ndarray]]:
    """The NLP the NMPC solves — RK4-discretized design model, the controller's cost,
    bounds and L1 slacks — built once in CasADi with x(k) and u(k−1) as parameters, for
    IPOPT. Returns (solver, bounds and sizes)."""
    import casadi as ca

    design = ctrl.design
    gen = design._gen
    env = dict(vars(gen), sin=ca.sin, cos=ca.cos, sqrt=ca.sqrt, tan=ca.tan)
    f_sym = types.FunctionType(gen.f.__code__, env)  # our generated equations, on SX
    n, k, Np, Nc, L = ctrl.n, ctrl.k, ctrl.Np, ctrl.Nc, ctrl.layout
    xs, us = ca.SX.sym("x", n), ca.SX.sym("u", k)
    off = ctrl._trim_offset
    fx = ca.vertcat(*f_sym([xs[i] for i in range(n)],
                           [us[j] + float(off[j]) for j in range(k)], design._p))
    F = ca.Function("f", [xs, us], [fx])
    h = ctrl.sample_time
    k1 = F(xs, us)
    k2 = F(xs + 0.5 * h * k1, us)
    k3 = F(xs + 0.5 * h * k2, us)
    k4 = F(xs + h * k3, us)
    Phi = ca.Function("Phi", [xs, us], [xs + (h / 6.0) * (k1 + 2 * k2 + 2 * k3 + k4)])

    X = ca.SX.sym("X", n, Np)
    U = ca.SX.sym("U", k, Nc)
    E = ca.SX.sym("E", L.nb, Np)
    x0, u_prev = ca.SX.sym("x0", n), ca.SX.sym("up", k)
    qp = ctrl.qp
    Q, R, S = (ca.DM(np.diag(v)) for v in (ctrl.Qy, ctrl.Ru, ctrl.Rdu))
    PN = ca.DM(qp.P_N) if qp.P_N is not None else Q
    r, ut = ca.DM(ctrl.x_ref), ca.DM(qp.u_target)
    J, g, g_lo, g_hi = 0, [], [], []
    prev = x0
    for i in range(Np):
        ui = U[:, min(i, Nc - 1)]
        g.append(X[:, i] - Phi(prev, ui))
        g_lo += [0.0] * n
        g_hi += [0.0] * n
        e = X[:, i] - r
        J += ca.mtimes([e.T, PN if i == Np - 1 else Q, e])
        J += ca.mtimes([(ui - ut).T, R, ui - ut])
        for j, s in enumerate(ctrl.bounded):
            if math.isfinite(qp.state_lo[j]):
                g.append(X[s, i] + E[j, i])
                g_lo.append(float(qp.state_lo[j]))
                g_hi.append(math.inf)
            if math.isfinite(qp.state_hi[j]):
                g.append(X[s, i] - E[j, i])
                g_lo.append(-math.inf)
                g_hi.append(float(qp.state_hi[j]))
        prev = X[:, i]
    for j in range(Nc):
        du = U[:, j] - (u_prev if j == 0 else U[:, j - 1])
        J += ca.mtimes([du.T, S, du])
    J += qp.slack_weight * ca.sum1(ca.sum2(E))
    w = ca.vertcat(ca.vec(X), ca.vec(U), ca.vec(E))
    nlp = {"x": w, "p": ca.vertcat(x0, u_prev), "f": J, "g": ca.vertcat(*g)}
    solver = ca.nlpsol("nmpc", "ipopt", nlp, {"ipopt.print_level": 0, "print_time": 0,
                                              "ipopt.sb": "yes", "ipopt.tol": 1e-8,
                                              "ipopt.max_iter": 1000})
    caps = np.where(ctrl._soft, np.inf, 0.0)
    lbx = np.concatenate([np.full(Np * n, -np.inf), np.tile(ctrl.u_min, Nc),
                          np.zeros(Np * L.nb)])
    ubx = np.concatenate([np.full(Np * n, np.inf), np.tile(ctrl.u_max, Nc),
                          np.tile(caps, Np)])
    return solver, {"lbx": lbx, "ubx": ubx, "lbg": np.array(g_lo), "ubg": np.array(g_hi)}


def ipopt_closed_loop(ctrl: MPC, plant: Plant, x0: np.ndarray, steps: int
                      ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """The NLP solved to optimality by IPOPT every step, on the same plant: (step times s,
    states (steps, n) at the sampling instants, inputs (steps, k))."""
    solver, b = _ipopt_solver(ctrl)
    n, k, Np, Nc = ctrl.n, ctrl.k, ctrl.Np, ctrl.Nc
    x = np.asarray(x0, float)
    u_prev = ctrl.u_e.copy()
    guess = np.concatenate([np.tile(x, Np), np.tile(u_prev, Nc), np.zeros(b["lbx"].size
                                                                        - Np * n - Nc * k)])
    times, xs, us = np.empty(steps), np.empty((steps, n)), np.empty((steps, k))
    for j in range(steps):
        t0 = time.perf_counter()
        sol = solver(x0=guess, p=np.concatenate([x, u_prev]), **b)
        times[j] = time.perf_counter() - t0
        w = np.asarray(sol["x"]).ravel()
        U = w[Np * n:Np * n + Nc * k].reshape(Nc, k)
        u = np.clip(U[0], ctrl.u_min, ctrl.u_max)
        xs[j], us[j] = x, u
        X = w[:Np * n].reshape(Np, n)
        guess = np.concatenate([np.vstack([X[1:], X[-1:]]).ravel(),
                                np.vstack([U[1:], U[-1:]]).ravel(), w[Np * n + Nc * k:]])
        x = np.array(plant.hold(x.tolist(), u.tolist(), ctrl.sample_time))
        u_prev = u
    return times, xs, us


def bench_nmpc(model_name: str = "birotor_appendage", *, steps: int = 200) -> dict[str, float]:
    """NMPC (sequential QP on OSQP) against the same NLP solved to optimality by IPOPT.

    Same scenario as :func:`bench_mpc`. Keys (``.<model>``): ``nmpc_step_ms_median``,
    ``nmpc_step_ms_p99``, ``nmpc_sqp_iterations_median``, ``nmpc_bound_excess_deg``,
    ``nmpc_thrust_tv_n``, ``nmpc_cost_gap_vs_ipopt`` (|J − J_ipopt| / J_ipopt, J the
    controller's stage cost summed over the closed loop at the sampling instants),
    ``nmpc_speedup_vs_ipopt`` (IPOPT's median step over ours), ``ipopt_step_ms_median``;
    NaN without casadi.
    """
    model = models.get(model_name)
    x0 = initial_state(model)
    ctrl = thesis_mpc(model, mode="nmpc", x_ref={"x": SCENARIO["x_ref"]})
    plant = Plant(model, "nonlinear", ctrl.u_min, ctrl.u_max)
    Ts, per = ctrl.sample_time, 5
    with single_thread_blas():
        run = simulate(plant, ctrl, x0, steps * Ts, output_dt=Ts / per)
    st = ctrl.stats()
    q = quality(model, ctrl, run.x, run.u)
    ours = st["step_ms_median"] if run.status == "ok" else math.nan
    out = {f"nmpc_step_ms_median.{model_name}": ours,
           f"nmpc_step_ms_p99.{model_name}": st["step_ms_p99"],
           f"nmpc_sqp_iterations_median.{model_name}": st["sqp_iterations_median"],
           f"nmpc_bound_excess_deg.{model_name}": q["excess_deg"],
           f"nmpc_thrust_tv_n.{model_name}": q["thrust_tv_n"]}
    try:
        import casadi  # noqa: F401
    except ImportError:
        gap = speedup = ipopt_ms = math.nan
    else:
        ref = thesis_mpc(model, mode="nmpc", x_ref={"x": SCENARIO["x_ref"]})
        t_ip, xs_ip, us_ip = ipopt_closed_loop(ref, plant, x0, steps)
        j_ip = stage_cost(ref, xs_ip, us_ip)
        j_ours = stage_cost(ctrl, run.x[:-1:per][:steps], run.u[:-1:per][:steps])
        gap = abs(j_ours - j_ip) / j_ip
        ipopt_ms = float(np.median(t_ip) * 1e3)
        speedup = ipopt_ms / ours
    out[f"nmpc_cost_gap_vs_ipopt.{model_name}"] = gap
    out[f"nmpc_speedup_vs_ipopt.{model_name}"] = speedup
    out[f"ipopt_step_ms_median.{model_name}"] = ipopt_ms
    return {key: (math.nan if v is None else float(v)) for key, v in out.items()}


def main() -> None:
    bench_all(log=print, ltv=True)


if __name__ == "__main__":
    main()
