"""References that move: piecewise-linear tables, sampled trajectories, derived rates, bad
input; LQR tracking a ramp against the closed-loop steady state; the horizon QP's per-stage
reference and MPC with and without preview."""

import math

import numpy as np
import pytest

import models
from controllers import LQR, Reference, lqr_gain, simulate, thesis_mpc
from models import ConfigError, TS
from models.plant import Plant

TABLE = {"t": [0, 2, 4, 6], "value": [0, 0.5, 0.5, 0]}  # the issue's example, SI


def test_piecewise_linear_values_held_beyond_the_ends():
    m = models.get("birotor")
    r = Reference.build(m, {"z": TABLE, "x": 1.0})
    z, z_dot = m.state_index("z"), m.state_index("z_dot")
    times = [-1.0, 0.0, 1.0, 2.0, 3.0, 5.0, 6.0, 7.0]
    assert [r.at(t)[z] for t in times] == pytest.approx([0, 0, 0.25, 0.5, 0.5, 0.25, 0, 0])
    # the derived rate: the slope of the segment that starts at or before t, 0 outside
    assert [r.at(t)[z_dot] for t in times] == pytest.approx(
        [0, 0.25, 0.25, 0, 0, -0.25, 0, 0])
    assert all(r.at(t)[0] == 1.0 for t in times)  # a constant stays one
    others = [i for i in range(6) if i not in (0, z, z_dot)]
    assert np.all(r.at_many(times)[:, others] == m.hover()[0][others])
    assert np.array_equal(r.at_many(times), np.array([r.at(t) for t in times]))
    assert r.moving and r.at(3.0)[z] == 0.5


def test_window_is_the_reference_over_the_horizon():
    m = models.get("birotor_appendage")
    r = Reference.build(m, {"x": {"t": [0, 10], "value": [0, 2]}})
    W = r.window(1.0, TS, 5)
    assert W.shape == (5, m.n_states)
    assert W[:, 0] == pytest.approx(0.2 * (1.0 + TS * np.arange(1, 6)))
    assert np.all(W[:, m.state_index("x_dot")] == pytest.approx(0.2))
    assert np.array_equal(r.held(1.0, 5), np.tile(r.at(1.0), (5, 1)))
    theta2 = m.state_index("theta2")
    assert np.all(W[:, theta2] == math.pi / 2)  # the base: the hanging appendage


def test_a_given_rate_is_not_derived_and_derivation_can_be_off():
    m = models.get("birotor")
    z_dot = m.state_index("z_dot")
    given = Reference.build(m, {"z": TABLE, "z_dot": 0.1})
    assert given.at(1.0)[z_dot] == 0.1
    off = Reference.build(m, {"z": TABLE}, derive_rates=False)
    assert off.at(1.0)[z_dot] == 0.0 and off.at(1.0)[m.state_index("z")] == 0.25
    # a rate's own table does not derive anything further
    assert Reference.build(m, {"z_dot": TABLE}).at(1.0)[m.state_index("theta1_dot")] == 0.0


def test_a_sampled_trajectory_interpolates_and_its_slope_is_the_rate():
    m = models.get("quadrotor")
    t = np.linspace(0, 2 * math.pi, 401)
    r = Reference.build(m, {"z": 1.0}, trajectory={"t": t, "x": np.sin(t), "y": np.cos(t)})
    probe = np.linspace(0.1, 6.0, 37)
    R = r.at_many(probe)
    assert R[:, 0] == pytest.approx(np.sin(probe), abs=2e-4)  # chord error ≤ h²/8
    assert R[:, m.state_index("vx")] == pytest.approx(np.cos(probe), abs=2e-2)  # ≤ h
    assert R[:, m.state_index("vy")] == pytest.approx(-np.sin(probe), abs=2e-2)
    assert np.all(R[:, m.state_index("z")] == 1.0)
    assert r.at(10.0)[0] == pytest.approx(np.sin(t[-1])) and r.at(10.0)[6] == 0.0


def test_a_constant_reference_is_not_moving_and_lqr_keeps_its_set_point():
    m = models.get("birotor")
    r = Reference.build(m, {"x": 1.0})
    assert not r.moving
    ctrl = LQR(np.ones((2, 6)), r, m.hover()[1])
    assert ctrl.reference is None and ctrl.x_ref[0] == 1.0
    x = np.zeros(6)
    assert np.array_equal(ctrl.law(x), ctrl.law(x, 3.0))


@pytest.mark.parametrize("spec, trajectory, field", [
    ({"w": 1.0}, None, "reference.w"),
    ({"x": math.inf}, None, "reference.x"),
    ({"x": "1"}, None, "reference.x"),
    ({"z": {"t": [0, 2, 2], "value": [0, 1, 1]}}, None, "reference.z.t"),
    ({"z": {"t": [0, 3, 2], "value": [0, 1, 1]}}, None, "reference.z.t"),
    ({"z": {"t": [], "value": []}}, None, "reference.z.t"),
    ({"z": {"t": [0, 1, 2], "value": [0, 1]}}, None, "reference.z.value"),
    ({"z": {"t": [0, 1], "value": [0, math.nan]}}, None, "reference.z.value"),
    ({"z": {"t": [0, 1]}}, None, "reference.z.value"),
    ({"z": {"t": [0, 1], "value": [0, 1], "kind": "linear"}}, None, "reference.z.kind"),
    ({"z": {"t": "0 1", "value": [0, 1]}}, None, "reference.z.t"),
    ({}, {"x": [0, 1]}, "reference.trajectory.t"),
    ({}, {"t": [0, 1], "height": [0, 1]}, "reference.trajectory.height"),
    ({}, {"t": [0, 1], "x": [0, 1, 2]}, "reference.trajectory.x"),
    ({}, {"t": [1, 0], "x": [0, 1]}, "reference.trajectory.t"),
    ({"x": 1.0}, {"t": [0, 1], "x": [0, 1]}, "reference.x"),
])
def test_bad_reference_input_names_the_field(spec, trajectory, field):
    m = models.get("birotor")
    with pytest.raises(ConfigError) as exc:
        Reference.build(m, spec, trajectory=trajectory)
    assert exc.value.field == field
    assert "\n" not in str(exc.value)


# -- LQR tracking ------------------------------------------------------------------------
RAMP = {"x": {"t": [0, 20], "value": [0, 4]}}  # 0.2 m/s for 20 s
SLOPE = 0.2


def _lqr(m, **kw):
    Q, R = np.diag([1, 1, 1, 0.1, 1, 1, 1, 0.1]), np.diag([1, 1, 0.1])
    return lqr_gain(*m.design.linearize(), Q, R, **kw)


@pytest.mark.parametrize("derive", [True, False])
def test_lqr_ramp_lag_is_the_closed_loop_steady_state(derive):
    """Linear plant, continuous law: with e = x − r, ė = (A − BK) e + A (r − x_e) − ṙ, so on a
    ramp of slope v in x the error settles at e = −(A − BK)⁻¹ (A d − v e_x), d the rate
    part of r − x_e: zero with the derived rate (A v e_ẋ = v e_x), (A − BK)⁻¹ v e_x without."""
    m = models.get("birotor_appendage")
    A, B = m.linearize()
    K = _lqr(m)
    r = Reference.build(m, RAMP, derive_rates=derive)
    res = simulate(Plant(m, "linear"), LQR(K, r, m.hover()[1]), m.hover()[0], 16.0)
    assert res.status == "ok"
    n = m.n_states
    e_x = np.eye(n)[0]
    d = SLOPE * np.eye(n)[m.state_index("x_dot")] if derive else np.zeros(n)
    e_ss = -np.linalg.solve(A - B @ K, A @ d - SLOPE * e_x)
    late = res.t >= 12.0  # the slowest closed-loop pole, −0.64 rad/s, has decayed 2000-fold
    error = res.x[late] - r.at_many(res.t[late])
    assert np.abs(error - e_ss).max() < 1e-5
    if derive:
        assert np.abs(e_ss).max() < 1e-12
    else:
        assert -e_ss[0] > 1.0 * SLOPE  # it lags 1.54 s behind the ramp (0.31 m)


@pytest.mark.parametrize("sample_time", [None, TS])
def test_lqr_tracks_a_ramp_with_a_smaller_lag_with_the_derived_rate(sample_time):
    m = models.get("birotor_appendage")
    K = _lqr(m, Ts=sample_time)
    lag = {}
    for derive in (True, False):
        r = Reference.build(m, {"x": {"t": [0, 1, 5], "value": [0, 0, 2]}}, derive_rates=derive)
        res = simulate(Plant(m), LQR(K, r, m.hover()[1], sample_time=sample_time),
                       m.hover()[0], 6.0)
        assert res.status == "ok"
        ramp = (res.t > 3) & (res.t <= 5)
        lag[derive] = float(np.mean(r.at_many(res.t[ramp])[:, 0] - res.x[ramp, 0]))
    # measured 2026: 0.03 m with the derived rate, 0.72–0.75 m without (0.5 m/s ramp)
    assert abs(lag[True]) < 0.05 and lag[False] > 0.5, lag


@pytest.mark.slow
def test_the_joint_stop_path_passes_the_time_to_the_law():
    m = models.get("birotor_appendage", joint_stop=True)
    r = Reference.build(m, RAMP)
    res = simulate(Plant(m), LQR(_lqr(m), r, m.hover()[1]), m.hover()[0], 6.0)
    assert res.status == "ok"
    assert res.x[-1, 0] == pytest.approx(SLOPE * 6.0, abs=0.02)  # no lag: r(t) reached it


def test_a_moving_reference_needs_the_time():
    m = models.get("birotor")
    ctrl = LQR(np.ones((2, 6)), Reference.build(m, RAMP), m.hover()[1])
    with pytest.raises(ValueError, match="needs the time"):
        ctrl.law(np.zeros(6))
    X = np.zeros((3, 6))
    t = np.array([0.0, 1.0, 2.0])
    assert np.array_equal(ctrl.law_batch(X, t), np.array([ctrl.law(x, s) for x, s in zip(X, t)]))
    assert ctrl.step(1.0, np.zeros(6)) == pytest.approx(ctrl.law(np.zeros(6), 1.0))


# -- MPC ----------------------------------------------------------------------------------
def test_the_horizon_qp_weights_each_stage_against_its_own_target():
    mpc = thesis_mpc(models.get("birotor"))
    qp, L = mpc.qp, mpc.layout
    q_set = qp.q.copy()
    x_ref = qp.x_ref.copy()
    qp.set_reference(np.tile(x_ref, (L.Np, 1)))  # a constant window is the set point
    assert np.array_equal(qp.q, q_set)
    rng = np.random.default_rng(0)
    R = rng.normal(size=(L.Np, L.n))
    qp.set_reference(R)
    g = (qp.q / qp._qscale)[L.ix:L.iu].reshape(L.Np, L.n)  # the SI linear cost
    assert g[:-1] == pytest.approx(-2.0 * qp.Qy * R[:-1], rel=1e-12)
    assert g[-1] == pytest.approx(-2.0 * qp.P_N @ R[-1], rel=1e-12)  # terminal: P_N
    assert np.array_equal(qp.x_ref, R[0]) and np.array_equal(qp.stage_reference, R)
    with pytest.raises(ValueError, match="per-stage reference has shape"):
        qp.set_reference(R[:-1])


@pytest.mark.slow
def test_mpc_tracks_a_ramp_better_with_preview_than_held():
    m = models.get("birotor_appendage")
    r = Reference.build(m, {"x": {"t": [0, 1, 5], "value": [0, 0, 2]}})
    rms = {}
    for preview in (True, False):
        mpc = thesis_mpc(m, mode="ampc", reference=r, preview=preview)
        res = simulate(Plant(m, "nonlinear", mpc.u_min, mpc.u_max), mpc, m.hover()[0], 6.0)
        assert res.status == "ok" and mpc.stats()["failures"] == 0
        rms[preview] = float(np.sqrt(np.mean((r.at_many(res.t)[:, 0] - res.x[:, 0]) ** 2)))
    # measured 2026: 0.025 m with preview, 0.49 m held
    assert rms[True] < 0.2 * rms[False], rms


def test_the_mpc_hook_sets_the_horizon_and_the_fallback_from_the_reference():
    m = models.get("birotor")
    r = Reference.build(m, {"x": {"t": [0, 10], "value": [0, 2]}})
    for preview in (True, False):
        mpc = thesis_mpc(m, reference=r, preview=preview)
        assert mpc.tracking is r and np.array_equal(mpc.x_ref, r.at(0.0))
        mpc.step(1.0, m.hover()[0])
        want = r.window(1.0, mpc.sample_time, mpc.Np) if preview else r.held(1.0, mpc.Np)
        assert np.array_equal(mpc.qp.stage_reference, want)
        assert np.array_equal(mpc.x_ref, r.at(1.0))
        mpc.set_reference(r.at(2.0))  # a set point ends the tracking
        assert mpc.tracking is None
        mpc.step(3.0, m.hover()[0])
        assert np.array_equal(mpc.qp.x_ref, r.at(2.0))
    with pytest.raises(ConfigError) as exc:
        thesis_mpc(m, reference=r, preview="yes")
    assert exc.value.field == "mpc.preview"


def test_a_constant_reference_flies_exactly_as_the_set_point():
    m = models.get("birotor_appendage")
    x0 = m.hover()[0].copy()
    x0[m.state_index("theta1")] = math.radians(10.0)
    runs = []
    for kw in ({"x_ref": {"x": 1.0}}, {"reference": Reference.build(m, {"x": 1.0})}):
        mpc = thesis_mpc(m, mode="ampc", **kw)
        assert mpc.tracking is None
        runs.append(simulate(Plant(m, "nonlinear", mpc.u_min, mpc.u_max), mpc, x0, 2.0))
    assert np.array_equal(runs[0].x, runs[1].x) and np.array_equal(runs[0].u, runs[1].u)
