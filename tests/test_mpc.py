"""MPC / A-MPC on OSQP (controllers/mpc.py, controllers/qp.py): the QP against independent
solves, constraint handling in closed loop, fallbacks, and the in-place A-MPC update."""

from __future__ import annotations

import math

import numpy as np
import osqp
import pytest
import scipy.sparse as sp
from scipy.optimize import minimize

import models
from controllers.mpc import MPC, thesis_mpc
from controllers.prediction import expm_batch, zoh_affine
from controllers.simulate import simulate
from controllers.tuning import THESIS_MPC
from controllers.weights import spans
from models import ConfigError
from models.plant import Plant

P2 = "birotor_appendage"
TIGHT = {"eps_abs": 1e-10, "eps_rel": 1e-10, "max_iter": 200000, "time_limit": 30.0,
         "polishing": True}


@pytest.fixture(scope="module")
def p2() -> models.Model:
    return models.get(P2)


def bounds_with(model: models.Model, **limits: tuple[float, float]) -> tuple[list, list]:
    """Table 6.4/6.7 state bounds with some replaced (state name -> (lo, hi))."""
    lo = list(THESIS_MPC[model.name]["y_min"])
    hi = list(THESIS_MPC[model.name]["y_max"])
    for name, (a, b) in limits.items():
        lo[model.state_index(name)], hi[model.state_index(name)] = a, b
    return lo, hi


# -- building blocks -------------------------------------------------------------------------
@pytest.mark.parametrize("name", models.NAMES)
def test_zoh_matches_models_zoh_and_masks_cover_jacobians(name):
    m = models.get(name)
    x_e, u_e = m.hover()
    rng = np.random.default_rng(3)
    ctrl = thesis_mpc(m, mode="ampc")
    for _ in range(10):
        x = x_e + rng.uniform(-0.6, 0.6, m.n_states)
        u = u_e + rng.uniform(-2.0, 2.0, m.n_inputs)
        A, B, d = m.affine(x, u)
        Ad, Bd, dd = zoh_affine(A, B, d, 0.05)
        ref = models.zoh(A, B, 0.05, d)
        assert np.allclose(Ad, ref.Ad, rtol=1e-11, atol=1e-12)
        assert np.allclose(Bd, ref.Bd, rtol=1e-11, atol=1e-12)
        assert np.allclose(dd, ref.dd, rtol=1e-11, atol=1e-12)
        # The constraint matrix has slots for every entry that can be nonzero.
        assert not np.any(Ad[~ctrl.qp.Ad_mask]) and not np.any(Bd[~ctrl.qp.Bd_mask])
    stack = rng.normal(size=(5, 7, 7))
    from scipy.linalg import expm
    assert np.allclose(expm_batch(stack), expm(stack), rtol=1e-11, atol=1e-12)


def test_thesis_tables_and_weights(p2):
    for name in models.NAMES:
        m = models.get(name)
        t = THESIS_MPC[name]
        for key in ("y_min", "y_max", "output_weights"):
            assert len(t[key]) == m.n_states, (name, key)
        for key in ("u_min", "u_max", "input_weights", "input_rate_weights"):
            assert len(t[key]) == m.n_inputs, (name, key)
    t = THESIS_MPC[P2]
    # Default: the tables' weights are the cost's diagonals on SI variables.
    c = thesis_mpc(p2)
    assert (c.Np, c.Nc) == (45, 10) and c.weighting == "si" and c.terminal
    assert np.allclose(c.Qy, t["output_weights"])
    assert np.allclose(c.Ru, t["input_weights"])
    assert np.allclose(c.Rdu, t["input_rate_weights"])
    assert c.bounded == (0, 1, 2, 3)  # x, z, θ1, θ2: the finite rows of Table 6.4
    assert np.allclose(c.u_e, p2.hover()[1])
    # The toolbox convention: each weight multiplies its variable over its scale factor.
    c = thesis_mpc(p2, weighting="scaled")
    S_x, S_u = spans(p2)
    assert np.allclose(c.Qy, (np.array(t["output_weights"]) / S_x) ** 2)
    assert np.allclose(c.Ru, (np.array(t["input_weights"]) / S_u) ** 2)
    assert np.allclose(c.Rdu, (np.array(t["input_rate_weights"]) / S_u) ** 2)


def test_configuration_errors(p2):
    with pytest.raises(ConfigError, match="mode"):
        thesis_mpc(p2, mode="gpc")
    with pytest.raises(ConfigError, match="Nc"):
        thesis_mpc(p2, Nc=50)
    with pytest.raises(ConfigError, match="input"):
        thesis_mpc(p2, soft=("tau",))
    with pytest.raises(ConfigError, match="output_weights"):
        thesis_mpc(p2, output_weights=[1, 2])
    with pytest.raises(ConfigError, match="mpc.weighting"):
        thesis_mpc(p2, weighting="toolbox")
    with pytest.raises(ConfigError, match="mpc.scale"):
        thesis_mpc(p2, scale=spans(p2))  # scale factors mean nothing to SI weights
    with pytest.raises(ConfigError, match="mpc.sqp_max_iter"):
        thesis_mpc(p2, mode="nmpc", sqp_max_iter=0)
    c = thesis_mpc(p2)
    with pytest.raises(ConfigError, match="unbounded"):
        c.set_state_bounds({"x_dot": -1.0})


# -- (1) one QP against an independent condensed solve ---------------------------------------
def condensed_solve(c: MPC, x0: np.ndarray, u_prev: np.ndarray) -> np.ndarray:
    """The MPC problem of thesis-notes §12.1 written densely over the Nc free moves, solved
    by SLSQP.

    Independent of controllers/qp.py: prediction matrices by recursion, cost and
    constraints from the controller's SI weights and bounds. The state bounds are hard
    here: the soft bounds' L1 penalty is exact, so where they can be met with multipliers
    below ρ (the caller checks that the plan's slack is zero) both problems have the same
    optimum."""
    n, k, Np, Nc = c.n, c.k, c.Np, c.Nc
    Ad, Bd, dd = c._hover
    blocked = np.zeros((Np * k, Nc * k))  # u(i) = u(min(i, Nc − 1))
    for i in range(Np):
        j = min(i, Nc - 1)
        blocked[i * k:(i + 1) * k, j * k:(j + 1) * k] = np.eye(k)
    Phi = np.zeros((Np * n, n))
    Gam = np.zeros((Np * n, Np * k))
    const = np.zeros(Np * n)
    Ai = np.eye(n)
    for i in range(Np):
        Ai = Ad @ Ai
        Phi[i * n:(i + 1) * n] = Ai
        for j in range(i + 1):
            Gam[i * n:(i + 1) * n, j * k:(j + 1) * k] = np.linalg.matrix_power(Ad, i - j) @ Bd
        const[i * n:(i + 1) * n] = sum(np.linalg.matrix_power(Ad, j) @ dd for j in range(i + 1))
    G = Gam @ blocked
    free = Phi @ x0 + const
    b = list(c.bounded)
    nb = len(b)
    Q = np.kron(np.eye(Np), np.diag(c.Qy))
    if c.qp.P_N is not None:
        Q[-n:, -n:] = c.qp.P_N  # the terminal weight replaces the last stage's
    R = np.kron(np.eye(Np), np.diag(c.Ru))
    D = np.eye(Nc * k) - np.eye(Nc * k, k=-k)  # Δu = D U − [u_prev; 0]
    Rd = np.kron(np.eye(Nc), np.diag(c.Rdu))
    r = np.tile(c.x_ref, Np)
    ut = np.tile(c.qp.u_target, Np)
    e0 = np.zeros(Nc * k)
    e0[:k] = u_prev

    def cost(U):
        ex = free + G @ U - r
        eu = blocked @ U - ut
        ed = D @ U - e0
        return ex @ Q @ ex + eu @ R @ eu + ed @ Rd @ ed

    def grad(U):
        ex = free + G @ U - r
        eu = blocked @ U - ut
        ed = D @ U - e0
        return 2 * G.T @ Q @ ex + 2 * blocked.T @ R @ eu + 2 * D.T @ Rd @ ed

    lo, hi = np.tile(c.qp.state_lo, Np), np.tile(c.qp.state_hi, Np)
    sel = np.zeros((Np * nb, Np * n))
    for i in range(Np):
        for j, s in enumerate(b):
            sel[i * nb + j, i * n + s] = 1.0
    Gb, fb = sel @ G, sel @ free
    fin_lo, fin_hi = np.isfinite(lo), np.isfinite(hi)
    cons = [
        {"type": "ineq", "fun": lambda U: (fb + Gb @ U - lo)[fin_lo],
         "jac": lambda U: Gb[fin_lo]},
        {"type": "ineq", "fun": lambda U: (hi - fb - Gb @ U)[fin_hi],
         "jac": lambda U: -Gb[fin_hi]},
    ]
    ri = list(c.layout.rate_inputs)
    if ri:
        rows = [j * k + i for j in range(Nc) for i in ri]
        Dr = D[rows]
        lo_d = np.tile(c.du_min[ri], Nc) + e0[rows]
        hi_d = np.tile(c.du_max[ri], Nc) + e0[rows]
        cons += [{"type": "ineq", "fun": lambda U: Dr @ U - lo_d, "jac": lambda U: Dr},
                 {"type": "ineq", "fun": lambda U: hi_d - Dr @ U, "jac": lambda U: -Dr}]
    bounds = [(lo_, hi_) for _ in range(Nc) for lo_, hi_ in zip(c.u_min, c.u_max)]
    w0 = np.tile(np.clip(u_prev, c.u_min, c.u_max), Nc)
    res = minimize(cost, w0, jac=grad, bounds=bounds, constraints=cons, method="SLSQP",
                   options={"ftol": 1e-12, "maxiter": 2000})
    # status 8 ("positive directional derivative") is SLSQP stopping at the optimum when
    # the line search can no longer improve; check feasibility instead of trusting it.
    assert res.status in (0, 8), res.message
    for con in cons:
        assert con["fun"](res.x).min() >= -1e-7
    w = _polish_on_active_set(res.x, grad, cons, bounds)
    for con in cons:
        assert con["fun"](w).min() >= -1e-7
    return w


def _polish_on_active_set(w, grad, cons, bounds, tol=1e-6):
    """Solve the equality-constrained QP on SLSQP's active set exactly (KKT system).

    The cost is quadratic and the constraints linear, so H, f, A, b follow from the
    gradient and constraint functions themselves; SLSQP only has to find the active set,
    its last digits (which depend on BLAS summation order) do not matter."""
    m = len(w)
    f0 = grad(np.zeros(m))
    H = np.column_stack([grad(e) - f0 for e in np.eye(m)])
    rows, rhs = [], []
    for con in cons:
        g = con["fun"](w)
        J = np.atleast_2d(con["jac"](w))
        g0 = con["fun"](np.zeros(m))
        for i in np.nonzero(np.abs(g) < tol)[0]:
            rows.append(J[i])
            rhs.append(-g0[i])
    for i, (lo, hi) in enumerate(bounds):
        for bound in (lo, hi):
            if bound is not None and abs(w[i] - bound) < tol:
                e = np.zeros(m)
                e[i] = 1.0
                rows.append(e)
                rhs.append(bound)
                break
    if not rows:
        return np.linalg.solve(H, -f0)
    A = np.array(rows)
    # drop linearly dependent active rows (e.g. a bound and a constraint on the same move)
    _, r_, piv = __import__("scipy.linalg", fromlist=["qr"]).qr(A.T, pivoting=True, mode="economic")
    rank = int(np.sum(np.abs(np.diag(r_)) > 1e-9 * max(1.0, np.abs(r_).max())))
    keep = np.sort(piv[:rank])
    A, b = A[keep], np.array(rhs)[keep]
    K = np.block([[H, A.T], [A, np.zeros((len(A), len(A)))]])
    sol = np.linalg.solve(K, np.concatenate([-f0, b]))
    return sol[:m]


@pytest.mark.parametrize("terminal", [False, True])
def test_one_step_matches_independent_condensed_solve(p2, terminal):
    du = np.array([1.0, 1.0, 0.3])  # per sample
    lo, hi = bounds_with(p2, theta1=(-math.radians(8), math.radians(8)))
    c = thesis_mpc(p2, Np=8, Nc=3, terminal=terminal,
                   du_min=-du, du_max=du, y_min=lo, y_max=hi, x_ref={"x": 1.0, "z": -0.5},
                   solver_settings=TIGHT)
    x0 = p2.hover()[0].copy()
    x0[2], x0[3], x0[6] = math.radians(6), math.radians(100), 1.0
    u_prev = c.u_e + np.array([0.5, -0.5, 0.1])
    c._u_prev = u_prev.copy()
    u = c.step(0.0, x0)
    plan = c.last_plan
    assert plan is not None and plan.status == "solved"
    assert plan.slack.max() < 1e-6  # the soft bound holds: the hard-bounded solve applies
    w = condensed_solve(c, x0, u_prev)
    U_ref = w[:c.Nc * c.k].reshape(c.Nc, c.k)
    assert np.allclose(plan.u, U_ref, atol=1e-4), (plan.u, U_ref)
    assert np.allclose(u, U_ref[0], atol=1e-4)
    # the case is not trivial: some input or rate bound is active in the solution
    dU = np.diff(np.vstack([u_prev, plan.u]), axis=0)
    active = (np.isclose(plan.u, c.u_min, atol=1e-6) | np.isclose(plan.u, c.u_max, atol=1e-6)
              | np.isclose(np.abs(dU), du, atol=1e-6))
    assert active.any()


# -- (2) hard input and rate bounds in closed loop --------------------------------------------
def test_input_and_rate_bounds_hold_in_closed_loop(p2):
    du = np.array([0.4, 0.4, 0.05])
    c = thesis_mpc(p2, du_min=-du, du_max=du, x_ref={"x": 1.0})
    plant = Plant(p2, "linear")  # no saturation in the plant: the controller must respect them
    x = p2.hover()[0].copy()
    x[2] = math.radians(20)
    u_prev = c.u_e
    raw, applied = [], []
    for k in range(80):
        u = c.step(k * c.sample_time, x)
        raw.append(c.last_plan.u[0] if c._age == 0 else u)  # the QP's own first move
        applied.append(u)
        assert np.all(u >= c.u_min) and np.all(u <= c.u_max)
        assert np.all(np.abs(u - u_prev) <= du + 1e-12)
        u_prev = u
        x = np.array(plant.hold(x.tolist(), u.tolist(), c.sample_time))
    raw, applied = np.array(raw), np.array(applied)
    span = c.u_max - c.u_min
    # the QP met the bounds itself, to solver tolerance (the clip only tidies rounding)
    assert np.abs(raw - applied).max() <= 2e-3 * span.max()
    assert c.stats()["failures"] == 0
    rates = np.abs(np.diff(np.vstack([c.u_e, applied]), axis=0))
    assert np.isclose(rates, du, atol=1e-9).any()  # the rate bound was active


# -- (3) soft output bounds --------------------------------------------------------------------
@pytest.mark.slow
def test_soft_bounds_violated_only_when_unavoidable(p2):
    bound = math.radians(3)
    lo, hi = bounds_with(p2, theta1=(-bound, bound))
    def make() -> MPC:
        return thesis_mpc(p2, mode="mpc", y_min=lo, y_max=hi, x_ref={"x": 1.0})

    # Avoidable: from hover the step is flown within ±3° (the bound binds: unbounded, the
    # thesis weights tilt the body ≈ 5°).
    c = make()
    x0 = p2.hover()[0]
    r = simulate(Plant(p2, "linear"), c, x0, 4.0)
    theta = r.x[::5, 2]  # at the sampling instants, where the bound applies
    assert r.status == "ok" and r.stats["failures"] == 0
    assert np.abs(theta).max() <= bound + 2e-3  # OSQP at eps 1e-4: ≈ 1e-3 rad
    assert np.abs(theta).max() >= bound - 1e-3  # it was active
    assert r.stats["soft_violation"]["theta1"] < 2e-3
    # Unavoidable: pitching up at 8 rad/s, the first sample is beyond 3° whatever the
    # inputs; the QP stays feasible, uses the least slack and reports it.
    c = make()
    x0 = p2.hover()[0].copy()
    x0[2], x0[6] = math.radians(2), 8.0
    r = simulate(Plant(p2, "linear"), c, x0, 4.0)
    v = np.abs(r.x[::5, 2]) - bound
    s = r.stats
    assert r.status == "ok" and s["failures"] == 0
    assert v[1] > 0.05
    assert s["soft_violation"]["theta1"] == pytest.approx(v[1], rel=0.02)
    assert s["soft_violation_max"] >= s["soft_violation"]["theta1"]
    assert v[2:].max() <= 3e-3  # back inside once it can be (ρ = 1e4: within 0.2°)


# -- (4) A-MPC from a tilted start on the nonlinear plant ---------------------------------------
@pytest.mark.slow
def test_ampc_reaches_target_from_30_degrees(p2):
    c = thesis_mpc(p2, mode="ampc", x_ref={"x": 1.0})
    x0 = p2.hover()[0].copy()
    x0[2] = math.radians(30)
    r = simulate(Plant(p2, "nonlinear", c.u_min, c.u_max), c, x0, 10.0)
    assert r.status == "ok", r.reason
    last = r.x[-200:]  # the last 2 s
    assert np.abs(last[:, 0] - 1.0).max() < 0.03
    assert np.abs(last[:, 1]).max() < 0.03
    assert np.abs(last[:, 2]).max() < math.radians(1)
    assert np.abs(last[:, 3] - math.pi / 2).max() < math.radians(5)
    s = r.stats
    assert s["steps"] == 200 and s["step_ms_median"] is not None
    for key in ("solve_ms_median", "solve_ms_p99", "solve_ms_max", "step_ms_median",
                "step_ms_p99", "iterations_median", "failures", "failure_reasons",
                "soft_violation_max"):
        assert key in s


@pytest.mark.slow
def test_ampc_ltv_runs(p2):
    c = thesis_mpc(p2, mode="ampc_ltv", x_ref={"x": 1.0}, Np=15, Nc=4)
    x0 = p2.hover()[0].copy()
    x0[2] = math.radians(10)
    r = simulate(Plant(p2, "nonlinear", c.u_min, c.u_max), c, x0, 2.0)
    assert r.status == "ok" and r.stats["failures"] == 0


# -- (5) infeasible hard constraints: fallbacks -------------------------------------------------
@pytest.mark.slow
def test_infeasible_hard_bounds_fall_back_and_are_counted(p2):
    x0 = p2.hover()[0].copy()
    x0[2] = math.radians(30)
    lo, hi = bounds_with(p2, theta1=(-math.radians(1), math.radians(1)))
    # No plan yet: saturated LQR.
    c = thesis_mpc(p2, soft="none", soften_on_infeasible=False, y_min=lo, y_max=hi)
    u = c.step(0.0, x0)
    s = c.stats()
    assert s["failures"] == 1 and s["fallbacks"]["lqr"] == 1
    assert sum(s["failure_reasons"].values()) == 1
    assert np.all(u >= c.u_min) and np.all(u <= c.u_max)
    expected = np.clip(c.u_e - c._K @ (x0 - c.x_ref), c.u_min, c.u_max)
    assert np.allclose(u, expected)
    # With a plan: the previous plan, shifted.
    c = thesis_mpc(p2, soft="none", soften_on_infeasible=False)
    c.step(0.0, x0)
    planned = c.last_plan.u[1].copy()
    c.set_state_bounds({"theta1": -math.radians(1)}, {"theta1": math.radians(1)}, hard=True)
    u = c.step(0.05, x0)
    s = c.stats()
    assert s["failures"] == 1 and s["fallbacks"]["previous_plan"] == 1
    assert np.allclose(u, np.clip(planned, c.u_min, c.u_max))
    # Softening instead (thesis-notes §14.4): solved, counted, the relaxation reported.
    c = thesis_mpc(p2, soft="none", soften_on_infeasible=True, y_min=lo, y_max=hi)
    c.step(0.0, x0)
    s = c.stats()
    assert s["failures"] == 0 and s["softened"] == 1
    assert s["soft_violation"]["theta1"] > math.radians(5)
    # Inputs alone can be infeasible too (rate bound from a trim outside the new bounds):
    # nothing to soften, so it falls back.
    c = thesis_mpc(p2, u_max=[5.0, 5.0, 5.0], du_min=[-0.1] * 3, du_max=[0.1] * 3)
    u = c.step(0.0, p2.hover()[0])
    s = c.stats()
    assert s["failures"] == 1 and s["fallbacks"]["lqr"] == 1
    assert np.all(u <= 5.0)


def test_non_finite_prediction_model_falls_back_instead_of_reusing_the_old_matrix(p2):
    c = thesis_mpc(p2, mode="ampc")
    x0 = p2.hover()[0]
    c.step(0.0, x0)
    before = c.qp.A.data.copy()
    real = c._prediction.model  # A-MPC's ZOH model, made non-finite
    c._prediction.model = lambda *args: tuple(np.full_like(a, np.nan) for a in real(*args))
    u = c.step(0.05, x0)
    s = c.stats()
    assert s["failures"] == 1 and s["failure_reasons"] == {"prediction model not finite": 1}
    assert s["fallbacks"]["previous_plan"] == 1 and np.all(np.isfinite(u))
    assert np.array_equal(c.qp.A.data, before)  # nothing non-finite was written


# -- (6) in-place A-MPC update == fresh setup ---------------------------------------------------
def test_ampc_in_place_update_matches_fresh_setup(p2):
    c = thesis_mpc(p2, mode="ampc", x_ref={"x": 1.0}, solver_settings=TIGHT)
    plant = Plant(p2, "nonlinear", c.u_min, c.u_max)
    x = p2.hover()[0].copy()
    x[2] = math.radians(15)
    for k in range(3):
        u_prev = c._u_prev.copy()
        c.step(k * c.sample_time, x)
        x_k = x.copy()
        x = np.array(plant.hold(x.tolist(), c._u_prev.tolist(), c.sample_time))
    qp, L = c.qp, c.layout
    # (a) the values written in place sit where an independent dense assembly puts them
    Ad, Bd, dd = c.affine_zoh(x_k, u_prev)
    n, k = L.n, L.k
    dense = np.zeros((L.n_con, L.n_var))
    for i in range(L.Np):
        r0 = L.r_dyn + i * n
        dense[r0:r0 + n, L.ix + i * n:L.ix + (i + 1) * n] = np.eye(n)
        if i:
            dense[r0:r0 + n, L.ix + (i - 1) * n:L.ix + i * n] = -Ad
        j = min(i, L.Nc - 1)
        dense[r0:r0 + n, L.iu + j * k:L.iu + (j + 1) * k] = -Bd
    unscaled = (sp.diags(1 / qp.E) @ qp.A @ sp.diags(1 / qp.D)).toarray()
    rows = slice(L.r_dyn, L.r_dyn + L.Np * n)
    assert np.allclose(unscaled[rows], dense[rows], rtol=1e-12, atol=1e-14)
    b = np.tile(dd, L.Np)
    b[:n] += Ad @ x_k
    assert np.allclose(qp.l[rows] / qp.E[rows], b) and np.allclose(qp.u[rows] / qp.E[rows], b)
    # (b) OSQP updated in place solves like a freshly set-up problem with those matrices
    fresh = osqp.OSQP()
    fresh.setup(*qp.matrices(), **c.solver_settings)
    res = fresh.solve(raise_error=False)
    assert res.info.status == "solved"
    X, U, eps = qp.unpack(res.x)
    assert np.allclose(U, c.last_plan.u, atol=1e-6)
    assert np.allclose(X, c.last_plan.x, atol=1e-6)


def test_reset_and_stats_shape(p2):
    c = thesis_mpc(p2, mode="ampc", x_ref={"x": 1.0})
    x0 = p2.hover()[0]
    u1 = c.step(0.0, x0)
    c.step(0.05, x0)
    assert c.stats()["steps"] == 2
    c.reset()
    assert c.stats()["steps"] == 0 and c.last_plan is None
    assert np.allclose(c.step(0.0, x0), u1, atol=1e-6)


def test_the_mpc_modes_are_one_tuple_under_one_name():
    """MPC(mode=…), the scenario's MPC-family controllers and the engine share MPC_MODES
    (``controllers.MODES`` stays as the earlier public name), each mode with its strategy."""
    import controllers
    from controllers.modes import PREDICTIONS
    from workbench.engine.scenario import CONTROLLERS

    assert controllers.MPC_MODES == ("mpc", "ampc", "ampc_ltv", "nmpc")
    assert controllers.MODES is controllers.MPC_MODES
    assert CONTROLLERS == ("lqr", "clqr") + controllers.MPC_MODES
    assert [PREDICTIONS[m].varying for m in controllers.MPC_MODES] == [False, True, True, True]
    assert [PREDICTIONS[m].iterative for m in controllers.MPC_MODES] == [False, False, False,
                                                                          True]
