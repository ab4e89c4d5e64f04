"""State estimators between a noisy :class:`~controllers.sensor.Sensor` and a sampled controller.

Kinds (scenario ``estimator.kind``):

* ``"none"`` — :class:`RawMeasurement`: the controller sees the noisy measurement of every
  state (the sensor must measure them all);
* ``"kalman"`` — :class:`KalmanFilter`: the steady-state Kalman filter of the design model's
  hover linearization, ZOH-discretized at the controller's sample time, its gain from
  python-control's ``dlqe``;
* ``"ekf"`` — :class:`ExtendedKalman`: the extended Kalman filter, predicting with the
  nonlinear design model over one sample (one RK4 step, as :mod:`controllers.prediction`) and
  propagating its covariance with the ZOH of the exact Jacobians (``f_and_jacobians``) at the
  current estimate and input, re-linearized every sample.

Every sample k the loop calls :meth:`~Estimator.update` with the reading y(k) (the first
call after :meth:`~Estimator.reset` initializes), the controller acts on the returned
estimate x̂(k|k), and :meth:`~Estimator.predict` is told the input actually applied over the
coming sample (after saturation).

Model. Like the MPC (controllers/mpc.py), the filters use ``model.design`` placed so that its
hover is reached at the plant's trim u_e: the Kalman filter works in deviation from
(x_e, u_e) with the design model's hover Jacobians, the EKF evaluates the design model at
u + (u_e,design − u_e).

Process noise: an unmodelled acceleration on every rate state (the second half of the state),
white from sample to sample and held over each — a disturbance force or torque per unit of
inertia, which also stands for the design model's errors. Its standard deviation is
:data:`ACCELERATION_STD` (m/s² on translational rates, rad/s² on angular ones) unless the
caller names others; the process noise covariance is Γ diag(σ²) Γᵀ with Γ the ZOH of the
rate-selection matrix (``models.zoh``), exact for an acceleration held over the sample.
Measurement noise: the sensor's std, floored at :data:`MEASUREMENT_FLOOR` for states
measured exactly (the Riccati equation needs R ≻ 0).

Shapes: n states, p measured, k inputs; estimates (n,), covariances (n, n), gains (n, p).
Nothing grows during a run.
"""

from __future__ import annotations

import math
from typing import Mapping, Protocol

import numpy as np
from scipy.linalg.lapack import dposv

from models import ConfigError, Model, zoh
from models.errors import did_you_mean

from .prediction import expm_phi1, rk4_step
from .sensor import Sensor, stds_by_name

KINDS = ("none", "kalman", "ekf")

ACCELERATION_STD = {"translational": 0.5, "angular": 2.0}
"""Default process noise: std of the unmodelled acceleration on each rate state, m/s² and
rad/s². 0.5 m/s² is a gust of 0.5 N on a 1 kg vehicle; 5 rad/s² a torque of 0.05 N·m on a
body of 0.01 kg·m² (the bi-rotor's I_M): small beside what the rotors command from a tilted
start (tens of rad/s²), large enough to cover the design model's linearization error there."""

MEASUREMENT_FLOOR = 1e-4
"""Std (SI) the filters assume for a state measured exactly: R ≻ 0 for the Riccati equation,
and 0.1 mm or 0.006° is below anything the loops resolve."""

INITIAL_STD = 1.0
"""EKF: prior std (SI: m, rad, m/s, rad/s) of a state not measured; the filter starts at hover
there and at the first reading where measured (with that reading's noise)."""

OBSERVABILITY_RTOL = 1e-9
"""Singular values of the observability matrix below this fraction of the largest count as
zero."""


class Estimator(Protocol):
    """What :func:`controllers.simulate` drives between the sensor and a sampled controller."""

    sensor: Sensor

    def reset(self) -> None:
        """Forget the run (and restart the sensor's noise from its seed)."""
        ...

    def update(self, y: np.ndarray) -> np.ndarray:
        """The estimate x̂(k|k) (n,) after reading y (p,), SI."""
        ...

    def predict(self, u: np.ndarray) -> None:
        """Advance over one sample with the input u (k,) applied (after saturation)."""
        ...


class RawMeasurement:
    """``kind = "none"``: the estimate is the reading itself (every state measured)."""

    def __init__(self, model: Model, sensor: Sensor) -> None:
        if not sensor.full:
            missing = [n for n in model.state_names if n not in sensor.measured_names]
            raise ConfigError("estimator.measured", f"without an estimator (kind none) the "
                              f"controller reads every state, but {', '.join(missing)} "
                              "is not measured: measure every state or choose kind kalman "
                              "or ekf")
        self.sensor = sensor

    def reset(self) -> None:
        self.sensor.reset()

    def update(self, y: np.ndarray) -> np.ndarray:
        return np.asarray(y, float).copy()

    def predict(self, u: np.ndarray) -> None:
        pass


class _Filter:
    """What the two Kalman filters share: the design model at the plant trim, the noise
    covariances, the first estimate."""

    def __init__(self, model: Model, sensor: Sensor, Ts: float,
                 process_noise: Mapping[str, float] | None, u_e: np.ndarray | None) -> None:
        if not (isinstance(Ts, (int, float)) and math.isfinite(Ts) and Ts > 0):
            raise ConfigError("sample_time", f"an estimator needs a sample time > 0 s, got {Ts!r}")
        self.model, self.design, self.sensor = model, model.design, sensor
        self.sample_time = float(Ts)
        n = model.n_states
        self.n, self.half = n, n // 2
        self.x_e = np.asarray(model.hover()[0], float)
        self.u_e = np.asarray(model.hover()[1] if u_e is None else u_e, float)
        self._u_e_design = np.asarray(self.design.hover()[1], float)
        self._trim_offset = self._u_e_design - self.u_e
        self.idx = np.array(sensor.measured)
        self.acceleration_std = process_std(model, process_noise)
        self.G = np.eye(n)[:, self.half:]  # rates ← acceleration
        self.R = np.diag(np.maximum(sensor.std, MEASUREMENT_FLOOR) ** 2)
        A, B = self.design.linearize(self.x_e, self._u_e_design)
        d = zoh(A, np.hstack([B, self.G]), self.sample_time)
        k = model.n_inputs
        self.Ad, self.Bd, self.Gd = d.Ad, d.Bd[:, :k], d.Bd[:, k:]
        self.Qw = np.diag(self.acceleration_std ** 2)
        check_observable(model, self.Ad, sensor)
        self.estimate = self.x_e.copy()

    def _first(self, y: np.ndarray) -> np.ndarray:
        """The first estimate: the reading where measured, hover elsewhere."""
        x = self.x_e.copy()
        x[self.idx] = y
        return x


class KalmanFilter(_Filter):
    """``kind = "kalman"``: the steady-state Kalman filter at hover.

    x̂(k|k) = x̂(k|k−1) + M (y(k) − C x̂(k|k−1)),
    x̂(k+1|k) = x_e + Ad (x̂(k|k) − x_e) + Bd (u(k) − u_e),

    with M = P Cᵀ (C P Cᵀ + R)⁻¹ and P the a-priori covariance from ``dlqe`` (whose gain is
    the predictor's, L = Ad M).

    Parameters
    ----------
    model : Model
        The vehicle (the filter uses ``model.design``, module doc).
    sensor : Sensor
    Ts : float
        The controller's sample time, s.
    process_noise : mapping rate-state name -> std, optional
        Unmodelled acceleration std per rate state (m/s², rad/s²); others
        :data:`ACCELERATION_STD`. Errors name ``estimator.process_noise.<state>``.
    u_e : (k,) array, optional
        The plant's trim, default ``model.hover()[1]``.

    Attributes
    ----------
    gain : (n, p) array
        M, the measurement-update gain.
    predictor_gain : (n, p) array
        L from ``control.dlqe`` (x̂(k+1|k) = Ad x̂(k|k−1) + Bd u + L(y − C x̂(k|k−1))).
    P : (n, n) array
        Steady-state a-priori error covariance.
    Ad, Bd, Gd : (n, n), (n, k), (n, n/2) arrays
        ZOH of the design model at hover, of its inputs and of the process noise.
    """

    def __init__(self, model: Model, sensor: Sensor, Ts: float, *,
                 process_noise: Mapping[str, float] | None = None,
                 u_e: np.ndarray | None = None) -> None:
        super().__init__(model, sensor, Ts, process_noise, u_e)
        import control as ct  # lazy: the heavy import only where a filter is designed

        C = sensor.C
        L, P, _ = ct.dlqe(self.Ad, self.Gd, C, self.Qw, self.R)
        self.predictor_gain, self.P = np.asarray(L), np.asarray(P)
        S = C @ self.P @ C.T + self.R
        self.gain = np.linalg.solve(S, C @ self.P).T
        self.reset()

    def reset(self) -> None:
        self.sensor.reset()
        self._prior: np.ndarray | None = None

    def update(self, y: np.ndarray) -> np.ndarray:
        y = np.asarray(y, float)
        if self._prior is None:
            self.estimate = self._first(y)
        else:
            self.estimate = self._prior + self.gain @ (y - self._prior[self.idx])
        return self.estimate.copy()

    def predict(self, u: np.ndarray) -> None:
        du = np.asarray(u, float) - self.u_e
        self._prior = self.x_e + self.Ad @ (self.estimate - self.x_e) + self.Bd @ du


class ExtendedKalman(_Filter):
    """``kind = "ekf"``: the extended Kalman filter on the nonlinear design model.

    Predict: x̂(k+1|k) = Φ(x̂(k|k), u(k)), one RK4 step of the design model over Ts;
    P(k+1|k) = F P Fᵀ + Γ Q Γᵀ with F, Γ the ZOH of ∂f/∂x and of the rate selection at
    (x̂(k|k), u(k)) — the blocks of exp([[A Ts, G Ts], [0, 0]]), F = e^(A Ts) and
    Γ = Ts φ1(A Ts) G from one n × n computation (:func:`controllers.prediction.expm_phi1`,
    matrix products only) on A Ts balanced by a power of two (:func:`balancing`, exact) —,
    the RK4 on plain lists reusing f(x̂, u) from the Jacobian call (thesis-notes R18).
    Update (linear sensor): K = P Cᵀ (C P Cᵀ + R)⁻¹, x̂ += K (y − C x̂),
    P = (I − K C) P (I − K C)ᵀ + K R Kᵀ (Joseph form: stays symmetric positive definite),
    K from one Cholesky solve of the innovation covariance.

    The first reading initializes: x̂ = the reading where measured, hover elsewhere;
    P = diag(R where measured, :data:`INITIAL_STD`² elsewhere).

    Parameters are those of :class:`KalmanFilter`; the hover pair (Ad, C) is checked for
    observability the same way.

    Attributes
    ----------
    estimate : (n,) array
    covariance : (n, n) array
        After :meth:`update`, P(k|k); after :meth:`predict`, P(k+1|k).
    """

    def __init__(self, model: Model, sensor: Sensor, Ts: float, *,
                 process_noise: Mapping[str, float] | None = None,
                 u_e: np.ndarray | None = None) -> None:
        super().__init__(model, sensor, Ts, process_noise, u_e)
        p0 = np.full(self.n, INITIAL_STD ** 2)
        p0[self.idx] = np.diag(self.R)
        self._P0 = np.diag(p0)
        self._eye = np.eye(self.n)
        self._R_diag = np.diag(self.R)
        self._full = sensor.full
        # D⁻¹ A Ts D = A ⊙ (Ts R) and back: F = Rᵀ ⊙ e^(…), Γ √Q = (Ts Rᵀ ⊙ φ1(…)) G √Q.
        R = balancing(self.design.linearize(self.x_e, self._u_e_design)[0], self.sample_time)
        self._A_scale = R * self.sample_time
        self._F_unscale = R.T.copy()
        self._G_unscale = R.T[:, self.half:] * self.sample_time * self.acceleration_std
        self.reset()

    def reset(self) -> None:
        self.sensor.reset()
        self._started = False
        self.estimate = self.x_e.copy()
        self.covariance = self._P0.copy()

    def update(self, y: np.ndarray) -> np.ndarray:
        y = np.asarray(y, float)
        if not self._started:
            self._started = True
            self.estimate = self._first(y)
            self.covariance = self._P0.copy()
            return self.estimate.copy()
        P = self.covariance
        if self._full:  # C = I: no selection (fancy indexing costs more than the algebra)
            PCt, S, innovation = P, P + self.R, y - self.estimate
        else:
            idx = self.idx
            PCt = P[:, idx]  # P Cᵀ, C a row selection
            S = PCt[idx] + self.R
            innovation = y - self.estimate[idx]
        # S ≻ 0: one Cholesky solve (LAPACK dposv; numpy's and scipy's wrappers cost more
        # than the solve at this size). S K̃ = C P gives K = K̃ᵀ (S and P symmetric).
        _, Kt, info = dposv(S, PCt.T)
        if info != 0:
            raise np.linalg.LinAlgError("EKF: the innovation covariance is not positive "
                                        "definite (the covariance lost its definiteness)")
        K = Kt.T
        self.estimate = self.estimate + K @ innovation
        if self._full:
            IKC = self._eye - K
        else:
            IKC = self._eye.copy()
            IKC[:, idx] -= K
        P = IKC @ P @ IKC.T + (K * self._R_diag) @ K.T
        self.covariance = 0.5 * (P + P.T)
        return self.estimate.copy()

    def predict(self, u: np.ndarray) -> None:
        u_d = (np.asarray(u, float) + self._trim_offset).tolist()
        x = self.estimate.tolist()
        f0, A, _ = self.design.f_and_jacobians(x, u_d)
        # ZOH of A and of the held acceleration (see the class doc), balanced back.
        E, phi = expm_phi1(np.multiply(A, self._A_scale), self._eye)
        F = np.multiply(E, self._F_unscale, out=E)
        G = phi[:, self.half:] * self._G_unscale  # Γ √Q: the rates' columns of φ1
        self.estimate = np.array(rk4_step(self.design.f_list, x, u_d, self.sample_time,
                                          f0.tolist()))
        # Symmetric up to rounding; the update symmetrizes what it returns.
        self.covariance = F @ self.covariance @ F.T + G @ G.T


def balancing(A: np.ndarray, Ts: float) -> np.ndarray:
    """Elementwise scaling R (n, n) with A Ts ⊙ R = D⁻¹ (A Ts) D, D = diag(1 on the positions,
    β on the rates): e^(A Ts) = D e^(D⁻¹ A Ts D) D⁻¹ = Rᵀ ⊙ e^(A Ts ⊙ R), and so for φ1.

    The positions' rows of A Ts hold only Ts (q̇ = v) while the rates' rows hold the
    stiffness K Ts (rad/s² per rad over a sample: up to 6 on the appendage vehicles), so
    ‖A Ts‖₁ is near 8 where the spectral radius is 0.6, and scaling and squaring squares by
    the norm. β ≈ √(‖K Ts‖₁ / Ts) evens both blocks out (‖·‖₁ below 1); a power of two, so that
    the scaling and the scaling back are exact in floating point and the result is as
    accurate as the exponential of the smaller-norm matrix. Chosen once from ``A`` (the hover
    Jacobian): the exponential is exact whatever β is, only its cost depends on it.

    Parameters
    ----------
    A : (n, n) array
        ∂f/∂x, positions first, rates second.
    Ts : float
        Sample time, s.
    """
    half = A.shape[0] // 2
    stiffness = float(np.abs(A[half:, :half]).sum(axis=0).max()) * Ts
    beta = 2.0 ** round(0.5 * math.log2(stiffness / Ts)) if stiffness > 0 else 1.0
    d = np.concatenate([np.ones(half), np.full(A.shape[0] - half, beta)])
    return d[None, :] / d[:, None]


def make_estimator(kind: str, model: Model, sensor: Sensor, Ts: float, *,
                   process_noise: Mapping[str, float] | None = None,
                   u_e: np.ndarray | None = None) -> Estimator:
    """The estimator of ``kind`` (``estimator.kind``: one of :data:`KINDS`) for ``sensor``.

    ``Ts`` is the controller's sample time (s); ``process_noise`` and ``u_e`` as in
    :class:`KalmanFilter` (not for ``"none"``).
    """
    if kind == "none":
        if process_noise:
            raise ConfigError("estimator.process_noise", "only a kalman or ekf estimator "
                              "models process noise")
        return RawMeasurement(model, sensor)
    if kind == "kalman":
        return KalmanFilter(model, sensor, Ts, process_noise=process_noise, u_e=u_e)
    if kind == "ekf":
        return ExtendedKalman(model, sensor, Ts, process_noise=process_noise, u_e=u_e)
    raise ConfigError("estimator.kind", f"unknown estimator {kind!r:.40}{did_you_mean(kind, KINDS)}"
                      f"; allowed: {', '.join(KINDS)}")


def process_std(model: Model, process_noise: Mapping[str, float] | None = None) -> np.ndarray:
    """Acceleration std per rate state (n/2,), SI: :data:`ACCELERATION_STD` by the rate's kind
    (angular for the rates of angles), overridden by name (``estimator.process_noise.<rate>``,
    ≥ 0)."""
    names = model.state_names
    rates = names[len(names) // 2:]
    std = np.array([ACCELERATION_STD["angular" if model.is_angle(r) else "translational"]
                    for r in rates])
    for i, value in stds_by_name(process_noise, rates, "estimator.process_noise.",
                                 "an acceleration std ≥ 0 (m/s² or rad/s²)",
                                 "process noise acts on the rates").items():
        std[i] = value
    return std


def unobservable_states(Ad: np.ndarray, C: np.ndarray) -> np.ndarray:
    """Indices of the states the pair (Ad, C) cannot reconstruct: those with a component in
    the unobservable subspace (the null space of the observability matrix, python-control's
    ``obsv``; rank by SVD with :data:`OBSERVABILITY_RTOL`)."""
    import control as ct  # lazy, as in KalmanFilter

    O = np.asarray(ct.obsv(Ad, C))
    _, s, Vt = np.linalg.svd(O)
    rank = int(np.sum(s > OBSERVABILITY_RTOL * s[0])) if s.size else 0
    null = Vt[rank:]
    return np.nonzero(np.abs(null).max(axis=0) > 1e-6)[0] if null.size else np.zeros(0, int)


def check_observable(model: Model, Ad: np.ndarray, sensor: Sensor) -> None:
    """ConfigError naming ``estimator.measured`` if (Ad, C) at hover is not observable."""
    bad = unobservable_states(Ad, sensor.C)
    if bad.size:
        names = ", ".join(model.state_names[i] for i in bad)
        raise ConfigError("estimator.measured", f"{names} cannot be reconstructed from "
                          f"{', '.join(sensor.measured_names)} (the hover model is not "
                          f"observable from them): measure more states, e.g. "
                          f"{model.state_names[bad[0] % (model.n_states // 2)]}")
