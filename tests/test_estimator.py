"""Noisy sensors and state estimators in the loop: the steady-state Kalman filter against
python-control's dlqe and the Riccati equation, the EKF's re-linearization, what filtering buys
(estimate error and thrust chatter, over long runs), observability and bad input."""

import math

import control as ct
import numpy as np
import pytest
from scipy.linalg import expm, solve_discrete_are

import models
from controllers import (LQR, ExtendedKalman, KalmanFilter, Sensor, lqr_gain, make_estimator,
                         simulate)
from controllers.estimator import ACCELERATION_STD, MEASUREMENT_FLOOR, balancing
from controllers.prediction import expm_phi1, rk4_rollout
from models import ConfigError, TS
from models.plant import Plant

WEIGHTS = {  # (Q, R) diagonals that fly from a tilt with a DARE gain at TS (θ2 weighted: GUI's)
    "birotor": ([1] * 6, [1, 1]),
    "birotor_appendage": ([1, 1, 1, 0.1, 1, 1, 1, 0.1], [1, 1, 0.1]),
    "quadrotor": ([1] * 12, [1] * 4),
    "quadrotor_appendage": ([1] * 6 + [0.1] * 2 + [1] * 6 + [0.1] * 2, [1] * 4 + [0.01] * 2),
}


def _noise(model, position=0.02, angle_deg=1.0, rates=True):
    """Std per state: 2 cm, 1°, and (rates) 0.1 m/s, 5°/s."""
    half = model.n_states // 2
    std = {s: math.radians(angle_deg) if model.is_angle(s) else position
           for s in model.state_names[:half]}
    if rates:
        std.update({s: math.radians(5.0) if model.is_angle(s) else 0.1
                    for s in model.state_names[half:]})
    return std


def _loop(name, *, tilt_deg=10.0):
    """(model, sampled LQR at TS with a DARE gain tracking x = 1 m, tilted start)."""
    m = models.get(name)
    x_e, u_e = m.hover()
    Q, R = (np.diag(v) for v in WEIGHTS[name])
    K = lqr_gain(*m.design.linearize(), Q, R, Ts=TS)
    x0 = x_e.copy()
    x0[m.state_index("theta1" if m.spec.planar else "theta")] = math.radians(tilt_deg)
    ref = x_e.copy()
    ref[0] = 1.0
    return m, LQR(K, ref, u_e, sample_time=TS), x0


def _rotor_tv(m, u):
    rotors = [m.input_index(n) for n in m.spec.rotor_inputs]
    return float(np.abs(np.diff(u[:, rotors], axis=0)).sum())


# -- the steady-state filter ---------------------------------------------------------------
@pytest.mark.parametrize("name, measured", [
    ("birotor", None), ("birotor_appendage", ["x", "z", "theta1", "theta2"]),
    ("quadrotor", ["x", "y", "z", "phi", "theta", "psi"]), ("quadrotor_appendage", None)])
def test_steady_state_gain_is_dlqe_and_solves_the_riccati_equation(name, measured):
    m = models.get(name)  # thesis preset: the conventional vehicles' design model differs
    sensor = Sensor(m, _noise(m, rates=measured is None), seed=0, measured=measured)
    kf = KalmanFilter(m, sensor, TS)
    # The discretization, rebuilt here: ZOH of the design model's hover Jacobians, and of a
    # held acceleration on every rate state.
    n, k, half = m.n_states, m.n_inputs, m.n_states // 2
    A, B = m.design.linearize(m.hover()[0], m.design.hover()[1])
    block = np.zeros((n + k + half, n + k + half))
    block[:n, :n], block[:n, n:n + k] = A, B
    block[half:n, n + k:] = np.eye(half)
    phi = expm(block * TS)
    Ad, Gd = phi[:n, :n], phi[:n, n + k:]
    assert np.allclose(kf.Ad, Ad, atol=1e-12) and np.allclose(kf.Gd, Gd, atol=1e-12)
    sigma = [ACCELERATION_STD["angular" if m.is_angle(s) else "translational"]
             for s in m.state_names[half:]]
    Qw = np.diag(np.square(sigma))
    C = np.eye(n)[[m.state_index(s) for s in (measured or m.state_names)]]
    Rv = np.diag(np.maximum([sensor.std[i] for i in range(len(sensor.std))],
                            MEASUREMENT_FLOOR) ** 2)
    L, P, _ = ct.dlqe(Ad, Gd, C, Qw, Rv)
    assert np.allclose(kf.predictor_gain, L, rtol=1e-9, atol=1e-12)
    assert np.allclose(Ad @ kf.gain, L, rtol=1e-7, atol=1e-10)  # the filter's update gain
    # …and from the Riccati equation itself (scipy), not python-control:
    P_are = solve_discrete_are(Ad.T, C.T, Gd @ Qw @ Gd.T, Rv)
    M = P_are @ C.T @ np.linalg.inv(C @ P_are @ C.T + Rv)
    assert np.allclose(kf.gain, M, rtol=1e-6, atol=1e-9)
    assert np.abs(np.linalg.eigvals(Ad - L @ C)).max() < 1.0


def test_ekf_relinearizes_at_the_estimate_and_predicts_with_rk4():
    m = models.get("birotor_appendage")
    ekf = ExtendedKalman(m, Sensor(m, _noise(m), seed=0), TS)
    x = m.hover()[0] + np.array([0.1, -0.2, 0.5, 0.4, 0.3, -0.1, 1.0, -2.0])  # far from hover
    u = m.hover()[1] + np.array([2.0, -1.0, 0.5])
    ekf.update(x[list(ekf.sensor.measured)])  # the first reading initializes at it
    assert np.array_equal(ekf.estimate, x)
    P0 = ekf.covariance.copy()
    ekf.predict(u)
    _, A, _ = m.f_and_jacobians(x.tolist(), u.tolist())
    n, half = m.n_states, m.n_states // 2
    block = np.zeros((n + half, n + half))
    block[:n, :n] = A
    block[half:n, n:] = np.eye(half)
    phi = expm(block * TS)
    F, G = phi[:n, :n], phi[:n, n:]
    sigma = [ACCELERATION_STD["angular" if m.is_angle(s) else "translational"]
             for s in m.state_names[half:]]
    expect = F @ P0 @ F.T + G @ np.diag(np.square(sigma)) @ G.T
    assert np.allclose(ekf.covariance, expect, rtol=1e-9, atol=1e-14)
    assert np.allclose(ekf.estimate, rk4_rollout(m, x, u[None], TS)[0], atol=1e-14)
    # the hover model would propagate another covariance: the EKF did re-linearize
    kf = KalmanFilter(m, Sensor(m, _noise(m), seed=0), TS)
    assert not np.allclose(kf.Ad @ P0 @ kf.Ad.T, F @ P0 @ F.T, rtol=1e-3)



def test_the_exponential_and_phi1_are_the_blocks_of_the_block_exponential():
    """expm_phi1(X) = (e^X, φ1(X)) with exp([[X, I], [0, 0]]) = [[e^X, φ1(X)], [0, I]]:
    against scipy's block exponential from small norms to ones that need squaring, and from
    first principles: φ1(x) = (e^x − 1)/x on a diagonal, the finite series of a nilpotent X."""
    rng = np.random.default_rng(2)
    for scale in (1e-3, 0.3, 1.0, 3.0, 40.0):
        for d in (3, 8, 16):
            X = rng.normal(size=(d, d)) * scale / math.sqrt(d)
            E, phi = expm_phi1(X)
            block = np.zeros((2 * d, 2 * d))
            block[:d, :d], block[:d, d:] = X, np.eye(d)
            ref = expm(block)
            assert np.allclose(E, ref[:d, :d], rtol=1e-12, atol=1e-13 * np.abs(ref).max())
            assert np.allclose(phi, ref[:d, d:], rtol=1e-12, atol=1e-13 * np.abs(ref).max())
    a = np.array([-30.0, -1.0, 1e-9, 0.5, 2.0])
    E, phi = expm_phi1(np.diag(a))
    assert np.allclose(np.diag(E), np.exp(a), rtol=1e-14)
    assert np.allclose(np.diag(phi), np.expm1(a) / a, rtol=1e-13)
    N = np.triu(rng.normal(size=(4, 4)), 1)  # N⁴ = 0
    E, phi = expm_phi1(N)
    N2, N3 = N @ N, N @ N @ N
    assert np.allclose(phi, np.eye(4) + N / 2 + N2 / 6 + N3 / 24, rtol=1e-14, atol=1e-15)
    assert np.allclose(E, np.eye(4) + N + N2 / 2 + N3 / 6, rtol=1e-14, atol=1e-15)


@pytest.mark.parametrize("name", models.NAMES)
def test_the_ekf_balancing_is_exact_and_shrinks_the_norm(name):
    """R ⊙ (A Ts) = D⁻¹ (A Ts) D with D diagonal in powers of two (exact in floating point):
    the balanced block's exponential, scaled back, is the block's own."""
    m = models.get(name)
    A = m.design.linearize()[0]
    R = balancing(A, TS)
    d = R[0]  # row 0 is a position's: d_j / 1
    assert np.all(np.log2(d) == np.round(np.log2(d)))
    assert np.array_equal(R, d[None, :] / d[:, None])
    X = A * TS
    assert np.array_equal(X * R, np.diag(1 / d) @ X @ np.diag(d))
    if name.endswith("appendage"):  # the stiff appendage: balancing pays
        assert np.abs(X * R).sum(axis=0).max() < 0.3 * np.abs(X).sum(axis=0).max()
    E, _ = expm_phi1(X * R)
    assert np.allclose(E * R.T, expm(X), rtol=1e-13, atol=1e-15)


# -- what filtering buys -------------------------------------------------------------------
RUN_S = 20.0
"""Long enough for the statistics: 400 samples, of which the first 20 (1 s) are left out."""


@pytest.mark.slow
@pytest.mark.parametrize("name", ["birotor_appendage", "quadrotor"])
@pytest.mark.parametrize("kind", ["kalman", "ekf"])
def test_filters_reduce_the_estimate_error_well_below_the_measurement_noise(name, kind):
    m, ctrl, x0 = _loop(name)
    est = make_estimator(kind, m, Sensor(m, _noise(m), seed=1), TS)
    res = simulate(Plant(m), ctrl, x0, RUN_S, output_dt=TS, estimator=est)
    assert res.status == "ok"
    assert res.estimate.shape == res.x.shape == res.measurement.shape
    after = res.t >= 1.0
    err = np.sqrt(np.mean((res.estimate - res.x)[after] ** 2, axis=0))
    raw = np.sqrt(np.mean((res.measurement - res.x)[after] ** 2, axis=0))
    std = np.array([_noise(m)[s] for s in m.state_names])
    assert raw == pytest.approx(std, rel=0.15)  # the sensor delivers its noise
    half = m.n_states // 2
    # Measured 2026 (both filters alike): positions and angles 0.35–0.51 of the raw noise,
    # rates 0.29–0.72; the mean ratio 0.44–0.47.
    assert np.all(err[:half] < 0.6 * raw[:half]), dict(zip(m.state_names, err / raw))
    assert np.all(err[half:] < 0.85 * raw[half:]), dict(zip(m.state_names, err / raw))
    assert np.mean(err / raw) < 0.55


@pytest.mark.parametrize("kind", ["kalman", "ekf"])
def test_unmeasured_rates_are_estimated_better_than_by_differencing(kind):
    """Measured positions and angles only: the rates are the filter's. A finite difference
    of two readings of std σ, Ts apart, has std √2·σ/Ts (0.57 m/s for 2 cm)."""
    m, ctrl, x0 = _loop("birotor_appendage")
    measured = list(m.state_names[:4])
    est = make_estimator(kind, m, Sensor(m, _noise(m, rates=False), seed=2,
                                         measured=measured), TS)
    res = simulate(Plant(m), ctrl, x0, RUN_S, output_dt=TS, estimator=est)
    assert res.status == "ok"
    assert np.isnan(res.measurement[:, 4:]).all() and np.isfinite(res.measurement[:, :4]).all()
    after = res.t >= 1.0
    err = np.sqrt(np.mean((res.estimate - res.x)[after] ** 2, axis=0))
    differencing = np.sqrt(2) * np.array([_noise(m)[s] for s in measured]) / TS
    # measured 2026: ẋ, ż 0.05–0.06, θ̇1 0.14, θ̇2 0.26 of the differencing noise
    assert np.all(err[4:] < 0.4 * differencing), err[4:] / differencing


@pytest.mark.slow
def test_lqr_on_the_estimate_chatters_less_than_on_the_raw_measurement():
    m, ctrl, x0 = _loop("birotor_appendage")
    tv = {}
    for kind in ("none", "kalman", "ekf"):
        est = make_estimator(kind, m, Sensor(m, _noise(m), seed=1), TS)
        res = simulate(Plant(m), ctrl, x0, RUN_S, output_dt=TS, estimator=est)
        assert res.status == "ok"
        tv[kind] = _rotor_tv(m, res.u)
    exact = _rotor_tv(m, simulate(Plant(m), ctrl, x0, RUN_S, output_dt=TS).u)
    assert tv["none"] > 10 * exact  # the noise is what makes the rotors chatter (179 N vs 3.2)
    # measured 2026: kalman and ekf 0.34 of the raw measurement's total variation (62 N)
    assert tv["kalman"] < 0.5 * tv["none"] and tv["ekf"] < 0.5 * tv["none"], tv


# -- the loop ------------------------------------------------------------------------------
def test_an_exact_sensor_without_estimator_changes_nothing():
    m, ctrl, x0 = _loop("quadrotor_appendage")
    plain = simulate(Plant(m), ctrl, x0, 3.0)
    sensed = simulate(Plant(m), ctrl, x0, 3.0, estimator=make_estimator("none", m, Sensor(m),
                                                                           TS))
    assert np.array_equal(plain.x, sensed.x) and np.array_equal(plain.u, sensed.u)
    assert plain.estimate is None and sensed.estimate is None
    assert np.array_equal(sensed.measurement[:-1:5], sensed.x[:-1:5])  # read at the samples


def test_same_seed_same_run_another_seed_another():
    m, ctrl, x0 = _loop("birotor_appendage")

    def run(seed, est=None):
        est = est or make_estimator("ekf", m, Sensor(m, _noise(m), seed=seed), TS)
        return simulate(Plant(m), ctrl, x0, 2.0, estimator=est), est

    a, est = run(7)
    b, _ = run(7)
    again, _ = run(None, est)  # the same estimator object: reset at the start of a run
    c, _ = run(8)
    for other in (b, again):
        assert np.array_equal(a.x, other.x) and np.array_equal(a.estimate, other.estimate)
        assert np.array_equal(a.measurement, other.measurement)
    assert not np.allclose(a.measurement, c.measurement)
    assert np.abs(a.x - c.x).max() > 1e-4


class _Spy:
    """An estimator that records what the loop tells it."""

    def __init__(self, inner):
        self.inner, self.sensor, self.sample_time = inner, inner.sensor, inner.sample_time
        self.told = []

    def reset(self):
        self.inner.reset()
        self.told = []

    def update(self, y):
        return self.inner.update(y)

    def predict(self, u):
        self.told.append(np.array(u))
        self.inner.predict(u)


def test_the_estimator_is_told_the_input_after_saturation():
    m, ctrl, x0 = _loop("birotor", tilt_deg=30.0)
    asked = ctrl.step(0.0, x0)
    lo = np.zeros(2)
    hi = np.full(2, float(m.hover()[1][0]) + 1.0)  # the tilt asks more than this at once
    assert asked.max() > hi[0]
    spy = _Spy(make_estimator("kalman", m, Sensor(m, _noise(m), seed=0), TS))
    res = simulate(Plant(m, "nonlinear", lo, hi), ctrl, x0, 2.0, estimator=spy)
    told = np.array(spy.told)
    assert np.array_equal(told, res.u[:-1:5][:len(told)])
    assert told.max() <= hi[0] and np.any(told == hi[0])


def test_a_continuous_law_cannot_read_a_sampled_sensor():
    m, ctrl, x0 = _loop("birotor")
    est = make_estimator("kalman", m, Sensor(m, _noise(m), seed=0), TS)
    continuous = LQR(ctrl.K, ctrl.x_ref, ctrl.u_e)
    with pytest.raises(ConfigError) as exc:
        simulate(Plant(m), continuous, x0, 1.0, estimator=est)
    assert exc.value.field == "sample_time" and "continuous law" in exc.value.message
    other = make_estimator("kalman", m, Sensor(m, _noise(m), seed=0), 2 * TS)
    with pytest.raises(ConfigError, match="designed for 0.1 s"):
        simulate(Plant(m), ctrl, x0, 1.0, estimator=other)


# -- bad input -----------------------------------------------------------------------------
@pytest.mark.parametrize("measured, lost", [
    (["theta1"], "x, z, x_dot, z_dot"), (["z", "theta1"], "x, x_dot")])
@pytest.mark.parametrize("kind", ["kalman", "ekf"])
def test_an_unobservable_measured_set_names_estimator_measured(kind, measured, lost):
    m = models.get("birotor")
    with pytest.raises(ConfigError) as exc:
        make_estimator(kind, m, Sensor(m, seed=0, measured=measured), TS)
    assert exc.value.field == "estimator.measured"
    assert exc.value.message.startswith(f"{lost} cannot be reconstructed")


def test_yaw_is_not_observable_from_the_positions_of_a_quadrotor():
    m = models.get("quadrotor_appendage")
    with pytest.raises(ConfigError, match=r"^estimator.measured: psi, r cannot be"):
        make_estimator("kalman", m, Sensor(m, seed=0, measured=["x", "y", "z"]), TS)
    make_estimator("kalman", m, Sensor(m, seed=0, measured=["x", "y", "z", "psi"]), TS)


@pytest.mark.parametrize("build, field", [
    (lambda m: Sensor(m, {"w": 0.1}), "noise.w"),
    (lambda m: Sensor(m, {"x": -0.1}), "noise.x"),
    (lambda m: Sensor(m, {"x": math.nan}), "noise.x"),
    (lambda m: Sensor(m, {"x": "0.1"}), "noise.x"),
    (lambda m: Sensor(m, {"x": 0.1}, measured=["z", "theta1", "theta2"]), "noise.x"),
    (lambda m: Sensor(m, seed=-1), "noise.seed"),
    (lambda m: Sensor(m, seed=1.5), "noise.seed"),
    (lambda m: Sensor(m, measured=["x", "height"]), "estimator.measured"),
    (lambda m: Sensor(m, measured=["x", "x"]), "estimator.measured"),
    (lambda m: Sensor(m, measured=[]), "estimator.measured"),
    (lambda m: Sensor(m, measured="x"), "estimator.measured"),
    (lambda m: make_estimator("kalmann", m, Sensor(m), TS), "estimator.kind"),
    (lambda m: make_estimator("none", m, Sensor(m, measured=["x", "z", "theta1", "theta2"]),
                              TS), "estimator.measured"),
    (lambda m: make_estimator("ekf", m, Sensor(m), TS, process_noise={"x": 1.0}),
     "estimator.process_noise.x"),
    (lambda m: make_estimator("ekf", m, Sensor(m), TS, process_noise={"x_dot": -1.0}),
     "estimator.process_noise.x_dot"),
    (lambda m: make_estimator("none", m, Sensor(m), TS, process_noise={"x_dot": 1.0}),
     "estimator.process_noise"),
    (lambda m: make_estimator("kalman", m, Sensor(m), 0.0), "sample_time"),
])
def test_bad_input_names_the_field(build, field):
    m = models.get("birotor_appendage")
    with pytest.raises(ConfigError) as exc:
        build(m)
    assert exc.value.field == field
    assert "\n" not in str(exc.value) and len(exc.value.message) > 10


def test_process_noise_is_the_callers_where_given():
    m = models.get("birotor_appendage")
    quiet = KalmanFilter(m, Sensor(m, _noise(m), seed=0), TS,
                         process_noise={s: 0.05 for s in m.state_names[4:]})
    loud = KalmanFilter(m, Sensor(m, _noise(m), seed=0), TS)
    # less process noise: the filter trusts its model more, and weighs the readings less
    assert np.all(np.diag(quiet.gain[list(quiet.sensor.measured)]) <
                  np.diag(loud.gain[list(loud.sensor.measured)]))
