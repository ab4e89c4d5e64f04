"""Closing the loop: a controller driving a plant over a time span.

The controller protocols are small so that LQR, MPC and the planner's tracker all fit: a
:class:`SampledController` has ``sample_time`` (s) and ``step(t, x) -> u``, a
:class:`ContinuousController` has ``sample_time = None`` and ``law(x, t) -> u`` (t in s, for a
reference that moves); both have ``stats()``.

Sensing. Without an estimator a sampled controller reads the true state. With one
(:mod:`controllers.estimator`, which owns its :class:`~controllers.sensor.Sensor`) every sample
reads the sensor, the controller gets the estimate — or the noisy reading itself with kind
``none`` — and the estimator is told the input applied after saturation. A continuous law cannot
read a sampled sensor (:data:`controllers.sensor.SENSOR_SAMPLE_TIME` says how the engine samples
it instead).
"""

from __future__ import annotations

import math
import threading
import traceback
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Callable, Protocol, runtime_checkable

import numpy as np

from models import ConfigError, Model
from models.plant import Divergence, IntegratorFailure, Plant, divergence_reason

from .estimator import Estimator, RawMeasurement


@runtime_checkable
class SampledController(Protocol):
    """A controller that decides every ``sample_time`` seconds; its input is held (ZOH)."""

    sample_time: float

    def step(self, t: float, x: np.ndarray) -> np.ndarray:
        """The input (k,) to apply from time t (s) on, for the measured state x (n,), SI."""
        ...

    def stats(self) -> dict[str, Any]:
        """The controller's own record of the run (solver times, fallbacks, …)."""
        ...


@runtime_checkable
class ContinuousController(Protocol):
    """A law that acts continuously (the thesis' Simulink LQR loops); ``sample_time`` None."""

    sample_time: None

    def law(self, x: np.ndarray, t: float) -> np.ndarray:
        """The input (k,) for state x (n,), SI, at time t (s)."""
        ...

    def stats(self) -> dict[str, Any]:
        """The controller's own record of the run."""
        ...


Controller = SampledController | ContinuousController
"""What :func:`simulate` drives: :class:`~controllers.LQR`, :class:`~controllers.MPC`, the
planner's tracker or anything else with these few members."""


RK4_STEP = 0.005
"""Integration step (s) for inputs held between samples; see models.plant."""


class Cancelled(Exception):
    """A newer request superseded this run."""


@dataclass
class SimResult:
    """A closed-loop run.

    Attributes
    ----------
    t : (m,) array, s
    x : (m, n) array, states in model order, SI
    u : (m, k) array, the input applied to the plant at each t (after saturation)
    status : {"ok", "diverged", "cancelled", "failed"}
    reason : str
        Why a run ended early ("" when ok). "failed": the run could not start (initial
        state at a singularity) or a step raised a numerical error (its type, message and
        place are in the reason); the states up to that step are kept.
    stats : dict
        The controller's own record (solver times, fallbacks, …).
    measurement : (m, n) array or None
        With an estimator: the sensor's reading the input at each t was computed from (held
        between samples, like u), SI; NaN in the columns of states not measured.
    estimate : (m, n) array or None
        With a kalman or ekf estimator: the estimate x̂(k|k) the input at each t was computed
        from (held between samples); None without one and with kind ``none`` (the controller
        then saw ``measurement``).
    """

    t: np.ndarray
    x: np.ndarray
    u: np.ndarray
    status: str = "ok"
    reason: str = ""
    stats: dict = field(default_factory=dict)
    measurement: np.ndarray | None = None
    estimate: np.ndarray | None = None


def _checker(plant: Plant, cancel: threading.Event | None,
             progress: Callable[[float], None] | None, duration: float):
    model = plant.model

    def check(t: float, states: np.ndarray) -> None:
        if cancel is not None and cancel.is_set():
            raise Cancelled()
        reason = divergence_reason(model, states, singular=plant.kind == "nonlinear")
        if reason:
            raise Divergence(t, reason)
        if progress is not None:
            progress(min(1.0, t / duration))

    return check


def simulate(plant: Plant, controller: Controller, x0: np.ndarray, duration: float, *,
             output_dt: float = 0.01, cancel: threading.Event | None = None,
             progress: Callable[[float], None] | None = None,
             estimator: Estimator | None = None) -> SimResult:
    """Run ``controller`` on ``plant`` from ``x0`` for ``duration`` seconds.

    Parameters
    ----------
    output_dt : float
        Spacing of the returned samples (s). Sampled controllers need
        ``sample_time / output_dt`` to be a whole number; it is rounded otherwise.
    cancel : threading.Event, optional
        Set it from another thread to stop the run; the result then has status
        ``"cancelled"`` and the part computed so far.
    progress : callable, optional
        Called with the fraction done, at most every chunk/sample.
    estimator : Estimator, optional
        Between the plant and a sampled controller (module doc); reset at the start, so the
        same sensor seed gives the same run. Its sample time must be the controller's.
    """
    n_out = int(round(duration / output_dt))
    t = np.linspace(0.0, n_out * output_dt, n_out + 1)
    check = _checker(plant, cancel, progress, duration)
    x0 = np.asarray(x0, float)
    reason = divergence_reason(plant.model, x0)
    if reason:
        return SimResult(t[:1], x0[None, :], np.zeros((1, plant.model.n_inputs)), "failed",
                         f"initial state: {reason}")
    status, why = "ok", ""
    sensing = None if estimator is None else _Sensing(estimator, controller, plant.model,
                                                           n_out, output_dt)
    if controller.sample_time is None:
        law = controller.law
        try:
            x = plant.run_continuous(x0, law, t, check)
        except (Divergence, Cancelled) as exc:
            x = exc.states
            status, why = _ended(exc)
        batch = getattr(controller, "law_batch", None)
        u = batch(x, t[:len(x)]) if batch else np.array([law(row, s) for row, s in zip(x, t)])
        u = plant.saturate_array(u)
    else:
        x, u, status, why = _run_sampled(plant, controller, x0, t, output_dt, check, sensing)
    stats = controller.stats()
    res = SimResult(t[:len(x)], x, u, status, why, stats)
    if sensing is not None:
        res.measurement, res.estimate = sensing.record(len(x))
    return res


class _Sensing:
    """The estimator (and its sensor) inside a sampled loop, and their record: one row per
    sample, in arrays sized at the start."""

    def __init__(self, estimator: Estimator, controller: Controller, model: Model,
                 n_out: int, output_dt: float) -> None:
        if controller.sample_time is None:
            raise ConfigError("sample_time", "a continuous law cannot read a sampled sensor: "
                              "give the controller a sample time (an LQR with noise or an "
                              "estimator is sampled at models.TS by the engine)")
        Ts = getattr(estimator, "sample_time", None)
        if Ts is not None and not math.isclose(Ts, controller.sample_time):
            raise ConfigError("sample_time", f"the estimator was designed for {Ts} s, the "
                              f"controller samples every {controller.sample_time} s")
        self.per = _outputs_per_sample(controller.sample_time, output_dt)
        self.estimator, self.sensor = estimator, estimator.sensor
        self.raw = isinstance(estimator, RawMeasurement)
        samples = n_out // self.per + 2  # samples a run of n_out + 1 output rows can take
        self.n = model.n_states
        self.y = np.full((samples, len(self.sensor.measured)), np.nan)  # the readings (p,)
        self.xhat = np.full((samples, model.n_states), np.nan)
        self.idx = list(self.sensor.measured)
        self.k = 0
        estimator.reset()

    def observe(self, t: float, x: np.ndarray) -> np.ndarray:
        """What the controller sees at this sample, for the true state x (n,)."""
        y = self.sensor.measure(x)
        xhat = self.estimator.update(y)
        if not np.isfinite(xhat).all():
            raise Divergence(t, "the state estimate is not finite (the estimator diverged)")
        self.y[self.k] = y
        self.xhat[self.k] = xhat
        self.k += 1
        return xhat

    def applied(self, u: list) -> None:
        """Tell the estimator the input applied over the coming sample (saturated)."""
        self.estimator.predict(np.asarray(u, float))

    def record(self, m: int) -> tuple[np.ndarray, np.ndarray | None]:
        """(measurement (m, n), estimate (m, n) or None) at the m output times: the values
        the input at each time was computed from."""
        rows = np.minimum(np.arange(m) // self.per, max(self.k - 1, 0))
        y = np.full((m, self.n), np.nan)
        y[:, self.idx] = self.y[rows]
        return y, None if self.raw else self.xhat[rows]


def _outputs_per_sample(Ts: float, output_dt: float) -> int:
    """Output rows per controller sample (``sample_time / output_dt``, rounded, ≥ 1)."""
    return max(1, int(round(Ts / output_dt)))


def _where(exc: BaseException) -> str:
    """``Type: message (file:line)`` of the innermost frame, for a result's reason."""
    frames = traceback.extract_tb(exc.__traceback__)[-1:]
    place = "".join(f" ({Path(f.filename).name}:{f.lineno})" for f in frames)
    return f"{type(exc).__name__}: {exc}{place}"


def _ended(exc: Exception) -> tuple[str, str]:
    if isinstance(exc, Cancelled):
        return "cancelled", "cancelled by a newer request"
    status = "failed" if isinstance(exc, IntegratorFailure) else "diverged"
    return status, f"t = {exc.t:.2f} s: {exc.reason}"


def _run_sampled(plant: Plant, controller, x0, t, output_dt, check, sensing=None):
    Ts = controller.sample_time
    per = _outputs_per_sample(Ts, output_dt)
    h = Ts / per
    xs = [x0.tolist()]
    us = []
    x = x0.tolist()
    k = 0
    status, why = "ok", ""
    while len(xs) < len(t):
        try:
            seen = np.array(x) if sensing is None else sensing.observe(k * Ts, np.array(x))
            u = plant.saturate(np.asarray(controller.step(k * Ts, seen), float).tolist())
            if not all(math.isfinite(v) for v in u):
                raise Divergence(k * Ts, "the controller returned a non-finite input")
            if sensing is not None:
                sensing.applied(u)
            for j in range(per):
                if len(xs) == len(t):
                    break
                x = plant.hold(x, u, h, substeps=max(1, round(h / RK4_STEP)), t=k * Ts + j * h)
                xs.append(x)
                us.append(u)
            k += 1
            check(k * Ts, np.array(xs[-per:]))
        except (Divergence, Cancelled) as exc:
            status, why = _ended(exc)
            break
        except (ArithmeticError, ValueError, np.linalg.LinAlgError) as exc:
            # A numerical fault inside a step (a math domain error, a singular solve): the
            # run ends with what it has and says where, instead of losing it all.
            status, why = "failed", f"t = {k * Ts:.2f} s: {_where(exc)}"
            break
    us.append(us[-1] if us else plant.saturate([0.0] * plant.model.n_inputs))
    return np.array(xs), np.array(us[:len(xs)]), status, why
