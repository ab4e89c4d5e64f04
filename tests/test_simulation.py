"""Plant integration, closed loop, divergence, joint stops, cancellation."""

import math
import threading

import numpy as np
import pytest
from scipy.integrate import solve_ivp
from scipy.linalg import expm

import models
from controllers import LQR, lqr_gain, simulate
from models.plant import Plant
from workbench import Scenario, run, setup


def test_held_input_rk4_matches_a_tight_reference():
    m = models.get("birotor_appendage")
    x_e, u_e = m.hover()
    x0 = x_e.copy()
    x0[2], x0[3], x0[7] = 0.4, 1.2, 2.0
    u = u_e + np.array([1.0, -0.5, 0.3])
    ours = np.array(Plant(m).hold(x0, u, 0.05))
    ref = solve_ivp(lambda t, x: m.f(x, u), (0, 0.05), x0, method="DOP853", rtol=1e-12,
                    atol=1e-12).y[:, -1]
    assert np.abs(ours - ref).max() < 1e-6


@pytest.mark.slow
@pytest.mark.parametrize("name", ["birotor_appendage", "quadrotor_appendage"])
def test_continuous_lqr_loop_matches_a_tight_reference(name):
    scn = Scenario.from_dict({"model": name, "duration": 5.0,
                              "initial": {"theta1" if "birotor" in name else "theta": 10.0},
                              "reference": {"x": 1.0},
                              "weights": {} if "birotor" in name else
                              {"Q": [1, 1, 1, 1, 1, 1, .1, .1, 1, 1, 1, 1, 1, 1, .1, .1]}})
    s = setup(scn)
    res = simulate(s.plant, s.controller, s.x0, 5.0)
    law, f = s.controller.law, s.model.f
    ref = solve_ivp(lambda t, x: f(x, law(x)), (0, 5.0), s.x0, method="Radau", rtol=1e-10,
                    atol=1e-12, t_eval=res.t, jac=lambda t, x: _closed_jac(s, x))
    assert res.status == "ok"
    assert np.abs(res.x - ref.y.T).max() < 1e-5


def _closed_jac(s, x):
    A, B = s.model.linearize(x, s.controller.law(x))
    return A - B @ s.controller.K


def test_linear_plant_equals_the_closed_loop_matrix_exponential():
    m = models.get("birotor")
    A, B = m.linearize()
    K = lqr_gain(*m.design.linearize(), np.eye(6), np.eye(2))
    x_e, u_e = m.hover()
    x0 = x_e + np.array([0, 0, math.radians(15), 0, 0, 0])
    res = simulate(Plant(m, "linear"), LQR(K, x_e, u_e), x0, 3.0)
    for k in (50, 150, 300):
        expect = expm((A - B @ K) * res.t[k]) @ (x0 - x_e) + x_e
        assert res.x[k] == pytest.approx(expect, abs=1e-7)


def test_saturation_is_applied_and_recorded():
    r = run(Scenario.from_dict({"model": "birotor_appendage", "duration": 3.0,
                                "initial": {"theta1": 30.0}, "limits": {"tau_max": 0.5}}))
    tau = r.input("tau")
    assert np.abs(tau).max() == pytest.approx(0.5)
    assert r.status == "ok"


def test_divergence_ends_the_run_with_a_reason():
    r = run(Scenario.from_dict({
        "model": "birotor_appendage", "duration": 20.0, "initial": {"theta1": 5.0},
        "reference": {"x": 1.0, "z": 1.0},
        "weights": {"Q": [10, 1, 10, 0, 1, 1, 1, 0], "R": [1, 1, 0.01]}}))
    assert r.status == "diverged"
    assert "theta2" in r.reason
    assert r.sim.t[-1] < 20.0
    assert np.all(np.isfinite(r.sim.x))


@pytest.mark.slow
@pytest.mark.parametrize("kinematic", [False, True])
def test_joint_stop_keeps_the_appendage_in_range(kinematic):
    r = run(Scenario.from_dict({
        "model": "birotor_appendage", "duration": 5.0, "initial": {"theta1": 30.0},
        "params": {"joint_stop": True, "joint_stop_kinematic": kinematic}}))
    th2 = np.degrees(r.state("theta2"))
    assert th2.min() >= 30.0 - 1e-9 and th2.max() <= 150.0 + 1e-9
    assert th2.min() == pytest.approx(30.0, abs=1e-6)  # it does reach the stop here


def test_sampled_loop_holds_the_input_between_samples():
    r = run(Scenario.from_dict({"model": "birotor", "duration": 1.0, "sample_time": 0.05,
                                "initial": {"theta1": 10.0}}))
    F1 = r.input("F1")
    assert np.all(F1[0:5] == F1[0]) and F1[5] != F1[0]


def test_cancellation_stops_a_run():
    cancel = threading.Event()
    cancel.set()
    s = setup(Scenario.from_dict({"model": "quadrotor", "duration": 10.0,
                                  "initial": {"theta": 10.0}}))
    res = simulate(s.plant, s.controller, s.x0, 10.0, cancel=cancel)
    assert res.status == "cancelled"
    assert res.t[-1] < 10.0


def test_initial_state_at_a_singularity_is_reported():
    r = run(Scenario.from_dict({"model": "quadrotor", "initial": {"theta": 90.0}}))
    assert r.status == "failed" and "theta" in r.reason


def test_numerical_error_inside_a_step_ends_the_run_with_where_it_happened():
    s = setup(Scenario.from_dict({"model": "birotor", "controller": "mpc", "duration": 2.0}))
    step = s.controller.step
    calls = []

    def faulty(t, x):
        calls.append(t)
        if len(calls) == 4:
            math.sqrt(-1.0)
        return step(t, x)

    s.controller.step = faulty
    res = simulate(s.plant, s.controller, s.x0, 2.0)
    assert res.status == "failed"
    assert "t = 0.15 s" in res.reason and "ValueError: math domain error" in res.reason
    assert "test_simulation.py" in res.reason
    assert res.t[-1] == pytest.approx(0.15)  # the states before the fault are kept


def test_integrator_giving_up_is_a_failure_not_a_divergence():
    # A step budget the scenario sets, not a loop that happens to be too stiff on this CPU:
    # LSODA's first step at rtol 1e-8 is below 1e-6 s, so a budget of one step per output
    # interval cannot cover the first 0.01 s on any machine.
    r = run(Scenario.from_dict({"model": "quadrotor", "initial": {"theta": 5.0},
                                "duration": 4.0, "lqr": {"max_steps": 1}}))
    assert r.status == "failed"
    assert "integrator (LSODA) gave up" in r.reason and "Excess work done" in r.reason
    assert "lqr.max_steps = 1" in r.reason
    assert "Dfun" not in r.reason
    assert r.sim.t[-1] == 0.0 and np.all(np.isfinite(r.sim.x))  # x(0) is kept
    # The same run with the default budget flies: the budget, not the loop, stopped it.
    assert run(Scenario.from_dict({"model": "quadrotor", "initial": {"theta": 5.0},
                                   "duration": 4.0})).status == "ok"


def test_step_budget_is_checked_and_needs_a_continuous_law():
    from models import ConfigError

    for bad in (0, -1, 2.5, True, "10", 10**7):
        with pytest.raises(ConfigError) as err:
            Scenario.from_dict({"model": "birotor", "lqr": {"max_steps": bad}})
        assert err.value.field == "lqr.max_steps" and "[1, 1000000]" in err.value.message
    with pytest.raises(ConfigError) as err:
        Scenario.from_dict({"model": "birotor", "sample_time": 0.05, "lqr": {"max_steps": 10}})
    assert err.value.field == "lqr.max_steps" and "continuous" in err.value.message


def test_non_finite_right_hand_side_is_a_failure_saying_where(monkeypatch):
    # A plant whose right-hand side turns NaN once x passes 0.5 m (on the way to x = 1):
    # a numerical fault of the plant, reported as such, not as the vehicle diverging.
    s = setup(Scenario.from_dict({"model": "birotor", "reference": {"x": 1.0},
                                  "duration": 6.0}))
    f = s.model.f_list
    monkeypatch.setattr(s.model, "f_list",
                        lambda x, u: [math.nan] * len(x) if x[0] > 0.5 else f(x, u))
    res = simulate(Plant(s.model, "nonlinear"), s.controller, s.x0, 6.0)
    assert res.status == "failed", res.reason
    assert "right-hand side is not finite" in res.reason and "x, z, theta1" in res.reason
    assert res.reason.startswith("t = ")
    t_fault = float(res.reason.split("t = ")[1].split(" s")[0])
    assert 0.0 < t_fault < 6.0
    assert res.t[-1] <= t_fault and np.all(np.isfinite(res.x))  # the states before it kept
