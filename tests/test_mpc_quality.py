"""Closed-loop quality of MPC, A-MPC, LTV A-MPC and NMPC on the nonlinear plants: against an
independent implementation's closed loops, bounds that hold, no chattering, violations
reported, and the NMPC step against an independent solve of the same NLP."""

from __future__ import annotations

import csv
import json
import math
from pathlib import Path

import numpy as np
import pytest
from scipy.optimize import minimize

import models
from controllers.mpc import thesis_mpc
from controllers.prediction import rk4_rollout
from controllers.tuning import PRESET_MPC_CHANGES, THESIS_MPC
from workbench.engine import closed_loop as engine
from workbench.apps.cli import main as cli_main
from workbench.engine.scenario import Scenario

REFERENCE = Path(__file__).parent / "data" / "reference_mpc"
ANGLE = {"birotor_appendage": "theta1", "quadrotor_appendage": "theta"}
TV_LIMIT = 30.0  # N, total variation of a thrust input over 10 s (issue 14)
EXCESS_DEG, EXCESS_M = 0.5, 0.01


def _reference(name: str) -> np.ndarray:
    with open(REFERENCE / name, newline="") as fh:
        rows = list(csv.reader(fh))
    assert rows[0] == ["t", "x", "z", "theta1", "theta2", "x_dot", "z_dot", "theta1_dot",
                       "theta2_dot", "F1", "F2", "tau"]
    return np.array(rows[1:], float)


# -- (1) the same problem as an independent implementation, trajectory by trajectory ---------
@pytest.mark.parametrize("controller", ["mpc", "ampc"])
@pytest.mark.parametrize("tilt", [10, 30, 50])
def test_closed_loop_matches_the_independent_reference(controller, tilt):
    """tests/data/reference_mpc (README there): the thesis' A-MPC semantics on SI weights,
    DARE terminal cost, soft bounds at 1000 per unit. Configured the same way, our controller
    flies the same trajectory; the remaining differences are the plant integrator (RK4 at
    5 ms against RK45 at 1e-9) and OSQP's tolerance on two differently scaled QPs."""
    ref = _reference(f"birotor_appendage_{controller}_theta1_{tilt}.csv")
    summary = json.loads((REFERENCE / "summary.json").read_text())[
        f"birotor_appendage_{controller}_theta1_{tilt}.csv"]
    scn = Scenario(model="birotor_appendage", controller=controller, duration=10.0,
                   output_dt=0.05, initial={"theta1": float(tilt)}, reference={"x": 1.0},
                   mpc={"slack_weight": 1000.0})
    r = engine.run(scn)
    assert r.status == "ok"
    ours = np.column_stack([r.sim.t, r.sim.x, r.sim.u])[:len(ref)]
    err = np.abs(ours - ref).max(axis=0)
    assert err[1:3].max() < 0.02, err  # x, z (m)
    assert err[3:5].max() < math.radians(2), err  # θ1, θ2
    assert err[9:12].max() < 0.3, err  # F1, F2 (N), τ (N·m)
    tv = np.abs(np.diff(ours[:, 9])).sum()
    assert tv == pytest.approx(summary["F1_total_variation_N"], rel=0.15, abs=0.5)
    assert r.metrics["x"]["settling_time"] == pytest.approx(summary["x_settling_2pct_s"],
                                                           abs=0.15)
    assert all(v <= engine.EXCEEDED for v in r.violations.values())


# -- (2) bounds hold and the thrusts stay smooth, every MPC controller -------------------------
CASES = ([("birotor_appendage", p, c, t) for p in ("thesis", "consistent")
          for c in ("mpc", "ampc", "ampc_ltv", "nmpc") for t in (10, 30, 50)]
         + [("quadrotor_appendage", p, c, t) for p in ("thesis", "consistent")
            for c in ("mpc", "ampc", "ampc_ltv", "nmpc") for t in (30, 50)])


@pytest.mark.parametrize("model,preset,controller,tilt", CASES)
def test_bounds_hold_and_thrusts_stay_smooth(model, preset, controller, tilt):
    ref = {"x": 1.0} if model.startswith("birotor") else {"x": 1.0, "y": 1.0}
    scn = Scenario(model=model, preset=preset, controller=controller, duration=10.0,
                   initial={ANGLE[model]: float(tilt)}, reference=ref)
    r = engine.run(scn)
    assert r.status == "ok", r.reason
    m = r.model
    for name, excess in r.violations.items():
        if name in m.state_names:
            limit = math.radians(EXCESS_DEG) if m.is_angle(name) else EXCESS_M
            assert excess <= limit, (name, excess)
        else:
            assert excess <= 1e-9, (name, excess)  # inputs are clipped exactly
    thrusts = [n for n in m.input_names if n in ("F1", "F2", "U1")]
    for name in thrusts:
        tv = float(np.abs(np.diff(r.input(name))).sum())
        assert tv <= TV_LIMIT, (name, tv)
    assert r.summary["thrust_total_variation"] <= TV_LIMIT
    assert abs(r.state("x")[-1] - 1.0) < 0.05  # and it flew the step


def test_the_presets_tunings_are_the_tables_but_for_the_recorded_change():
    """`thesis` flies Table 6.4 as printed; `consistent` departs only where
    PRESET_MPC_CHANGES says (thesis-notes R7), and every result records the weights it used;
    a scenario's own [mpc] input_rate_weights wins under either preset."""
    def rates(preset: str, **mpc) -> list[float]:
        scn = Scenario(model="birotor_appendage", preset=preset, controller="ampc",
                       duration=0.2, mpc=mpc)
        return engine.run(scn).solver["input_rate_weights"]

    assert rates("thesis") == list(THESIS_MPC["birotor_appendage"]["input_rate_weights"])
    assert rates("consistent") == [0.1, 0.1, 0.3]
    assert rates("consistent", input_rate_weights=[0.1, 0.1, 0.1]) == [0.1, 0.1, 0.1]
    for preset, changes in PRESET_MPC_CHANGES.items():
        for model_name, keys in changes.items():
            assert set(keys) == {"input_rate_weights"}, (preset, model_name)
    assert rates("thesis", input_rate_weights=[0.2, 0.2, 0.2]) == [0.2, 0.2, 0.2]


def test_why_consistent_changes_the_torque_rate_weight():
    """thesis-notes R7: with Table 6.4's τ rate weight (0.1) under `consistent`, A-MPC from
    θ1(0) = 50° rides a period-2 torque oscillation into the thrusts (an independent
    implementation of the same A-MPC: 44 N). If this ever flies within the goal, the
    preset's change can go."""
    scn = Scenario(model="birotor_appendage", preset="consistent", controller="ampc",
                   duration=10.0, output_dt=0.05, initial={"theta1": 50.0},
                   reference={"x": 1.0}, mpc={"input_rate_weights": [0.1, 0.1, 0.1]})
    r = engine.run(scn)
    assert r.status == "ok", r.reason
    assert r.summary["thrust_total_variation"] > TV_LIMIT
    step = np.diff(r.input("tau")[:41])  # the first 2 s, one move per sample (Ts = 0.05 s)
    reversals = int(np.sum(np.sign(step[1:]) != np.sign(step[:-1])))
    assert reversals >= 30, reversals  # of 39: τ alternates nearly every sample (0.3: 14)


# -- (3) no silent violations ------------------------------------------------------------------
def test_a_run_beyond_a_bound_says_so_everywhere(capsys, tmp_path):
    # The thesis' first-approach LQR (appendage states unweighted, (6.3)) swings the appendage
    # past its 30° joint bound and asks more torque than the ±5 N·m joint can give.
    scn = Scenario(model="birotor_appendage", controller="lqr", duration=10.0,
                   initial={"theta1": 5.0}, reference={"x": 1.0, "z": 1.0})
    r = engine.run(scn)
    assert r.status == "ok"
    lo = THESIS_MPC["birotor_appendage"]["y_min"][3]
    assert r.violations["theta2"] == pytest.approx(lo - r.state("theta2").min())
    assert r.violations["theta2"] > math.radians(5)
    assert r.violations["tau"] > 1.0 and r.violations["x"] == 0.0
    out = r.to_dict()
    assert out["violations"] == r.violations
    assert any(s.startswith("theta2 by") for s in engine.exceeded(r))
    path = tmp_path / "lqr.json"
    path.write_text(json.dumps(scn.to_dict()))
    assert cli_main(["run", str(path)]) == 0
    first = capsys.readouterr().out.splitlines()[0]
    assert "bounds exceeded: theta2 by" in first and "tau by" in first
    # Within bounds: every entry present and zero, and the summary line says nothing.
    scn = Scenario(model="birotor_appendage", controller="mpc", duration=5.0,
                   initial={"theta1": 5.0}, reference={"x": 1.0})
    r = engine.run(scn)
    assert set(r.violations) == {"x", "z", "theta1", "theta2", "F1", "F2", "tau"}
    assert max(r.violations.values()) <= engine.EXCEEDED and engine.exceeded(r) == []


# -- (4) the NMPC step is the optimum of its NLP ------------------------------------------------
def test_nmpc_step_matches_an_independent_solve_of_the_same_nlp():
    """Short horizon (Np = 8, Nc = 3), far from hover: the SQP, iterated to convergence,
    against SLSQP on the same RK4-discretized NLP (single shooting over the free moves,
    written here from the model's f alone)."""
    m = models.get("birotor_appendage")
    tight = {"eps_abs": 1e-9, "eps_rel": 1e-9, "max_iter": 100000, "polishing": True}
    c = thesis_mpc(m, mode="nmpc", Np=8, Nc=3, x_ref={"x": 1.0, "z": -0.5},
                   solver_settings=tight, sqp_tol=1e-9, sqp_max_iter=50)
    x0 = m.hover()[0].copy()
    x0[2], x0[3], x0[6], x0[7] = math.radians(25), math.radians(120), 1.5, -2.0
    u = c.step(0.0, x0)
    assert c.stats()["failures"] == 0 and c.stats()["sqp_iterations_max"] < 50
    assert c.last_plan.slack.max() < 1e-7  # no bound relaxed: the hard-bounded NLP applies
    k, Np, Nc = c.k, c.Np, c.Nc
    Q = np.diag(c.Qy)
    P = c.qp.P_N
    blocked = np.minimum(np.arange(Np), Nc - 1)

    def split(w):
        return w.reshape(Nc, k)

    def states(w):
        return rk4_rollout(m, x0, split(w)[blocked], c.sample_time)

    def cost(w):
        U = split(w)
        X = states(w) - c.x_ref
        J = sum(X[i] @ Q @ X[i] for i in range(Np - 1)) + X[-1] @ P @ X[-1]
        J += sum((U[j] - c.u_e) @ np.diag(c.Ru) @ (U[j] - c.u_e) for j in blocked)
        dU = np.diff(np.vstack([c.u_e, U]), axis=0)
        return J + float(np.sum(dU * dU * c.Rdu))

    lo, hi = c.qp.state_lo, c.qp.state_hi
    b = list(c.bounded)
    cons = [{"type": "ineq", "fun": lambda w: (states(w)[:, b] - lo)[:, np.isfinite(lo)].ravel()},
            {"type": "ineq", "fun": lambda w: (hi - states(w)[:, b])[:, np.isfinite(hi)].ravel()}]
    bounds = [(a, z) for _ in range(Nc) for a, z in zip(c.u_min, c.u_max)]
    w0 = np.tile(c.u_e, Nc)
    res = minimize(cost, w0, bounds=bounds, constraints=cons, method="SLSQP",
                   options={"ftol": 1e-14, "maxiter": 2000})
    assert res.success or res.status == 8, res.message
    U_ref = split(res.x)
    assert np.allclose(c.last_plan.u, U_ref, atol=2e-3), (c.last_plan.u, U_ref)
    assert np.allclose(u, U_ref[0], atol=2e-3)
    assert cost(c.last_plan.u.ravel()) <= res.fun * (1 + 1e-6)  # and no worse
    # The plan satisfies the discretized dynamics: it is a trajectory of Φ, not of a model.
    assert np.allclose(c.last_plan.x, states(c.last_plan.u.ravel()), atol=1e-6)
