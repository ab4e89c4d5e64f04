"""The scenario's ``[noise]`` and ``[estimator]``: the sensor and the state estimator between the
plant and the controller, checked and built (controllers/sensor.py, controllers/estimator.py).

::

    [noise]                  # measurement noise std by state name, units of [initial]:
    x = 0.01                 # m, degrees, m/s, deg/s; states not named are measured exactly
    theta1 = 0.5
    seed = 0                 # the same seed gives the same run

    [estimator]
    kind = "kalman"          # none (the controller sees the noisy reading; default) | kalman
                             # (steady-state, at hover) | ekf (re-linearized every sample)
    measured = ["x", "z", "theta1", "theta2"]   # default: every state
    process_noise = { theta1_dot = 120.0 }      # unmodelled acceleration std per rate state:
                                                # m/s², deg/s² (default 0.5 m/s², 115 deg/s²)

Either table makes the loop *sensed*: the controller reads the sensor once per sample. An LQR
whose scenario has no ``sample_time`` is then sampled at ``models.TS`` with its gain from the
discrete Riccati equation (:data:`controllers.sensor.SENSOR_SAMPLE_TIME`; thesis-notes R15),
and the MPC family reads it at its own sample time. The sensor and the filters are built on the
model the controller is designed on (never on ``[plant_params]``).
"""

from __future__ import annotations

import math
from typing import Any, Mapping

import numpy as np

from controllers.estimator import KINDS, Estimator, check_observable, make_estimator
from controllers.sensor import MAX_SEED, SENSOR_SAMPLE_TIME, Sensor
from models import ConfigError, Model, zoh
from models.errors import did_you_mean, reject_unknown, whole_number

ESTIMATOR_KEYS = ("kind", "measured", "process_noise")


def sensed(noise: Mapping[str, Any], estimator: Mapping[str, Any]) -> bool:
    """Whether a scenario with these ``[noise]`` and ``[estimator]`` tables reads a sensor."""
    return bool(noise) or bool(estimator)


def noise_si(model: Model, noise: Mapping[str, Any]) -> dict[str, Any]:
    """``[noise]`` std by state name in SI (degrees → rad), without ``seed``; the values
    unchecked (the Sensor names a bad one)."""
    out = {}
    for name, value in noise.items():
        if name == "seed":
            continue
        ok = isinstance(value, (int, float)) and not isinstance(value, bool)
        out[name] = math.radians(value) if ok and model.is_angle(name) else value
    return out


def process_noise_si(model: Model, table: Any) -> dict[str, Any] | None:
    """``estimator.process_noise`` in SI (deg/s² → rad/s² on angular rates)."""
    if table is None:
        return None
    if not isinstance(table, Mapping):
        raise ConfigError("estimator.process_noise", "must be a table of acceleration stds by "
                          f"rate state, got {table!r:.60}")
    return noise_si(model, table)


def sensor(model: Model, noise: Mapping[str, Any], estimator: Mapping[str, Any]) -> Sensor:
    """The checked :class:`~controllers.sensor.Sensor` of the two tables (errors name
    ``noise.<state>``, ``noise.seed``, ``estimator.measured``)."""
    allowed = model.state_names + ("seed",)
    for name in noise:
        if name not in allowed:
            raise ConfigError(f"noise.{name}", f"unknown state for {model.name}"
                              f"{did_you_mean(name, allowed)}; allowed: {', '.join(allowed)}")
    seed = noise.get("seed", 0)
    whole_number("noise.seed", seed, 0, MAX_SEED)
    return Sensor(model, noise_si(model, noise), seed=seed, measured=estimator.get("measured"))


def check(model: Model, noise: Mapping[str, Any], estimator: Mapping[str, Any],
          sample_time: float | None) -> None:
    """Every field of ``[noise]`` and ``[estimator]`` (kind, measured, process noise, and that
    the hover model is observable from the measured states), without designing a filter."""
    reject_unknown(estimator, ESTIMATOR_KEYS, "estimator.")
    if "measured" in estimator and not isinstance(estimator["measured"], list):
        raise ConfigError("estimator.measured", "must be a list of state names, got "
                          f"{estimator['measured']!r:.60}")
    kind = estimator.get("kind", "none")
    if kind not in KINDS:
        raise ConfigError("estimator.kind", f"unknown estimator {kind!r:.40}"
                          f"{did_you_mean(kind, KINDS)}; allowed: {', '.join(KINDS)}")
    s = sensor(model, noise, estimator)
    if kind == "none":
        make_estimator("none", model, s, 1.0, process_noise=process_noise_si(
            model, estimator.get("process_noise")))  # measured and process noise checks
        return
    from controllers.estimator import process_std

    process_std(model, process_noise_si(model, estimator.get("process_noise")))
    design = model.design
    Ts = sample_time or SENSOR_SAMPLE_TIME
    try:
        A, B = design.linearize(model.hover()[0], design.hover()[1])
    except (ZeroDivisionError, OverflowError, ValueError):
        return  # a degenerate model is the controller's error (params), named in setup
    if not (np.all(np.isfinite(A)) and np.all(np.isfinite(B))):
        return
    check_observable(model, zoh(A, B, Ts).Ad, s)


def build(model: Model, noise: Mapping[str, Any], estimator: Mapping[str, Any], Ts: float,
          u_e: np.ndarray) -> Estimator | None:
    """The estimator (with its sensor) of a sensed scenario at sample time ``Ts`` (s), on
    ``model`` (the controller's) at the trim ``u_e``; None when the scenario reads no
    sensor."""
    if not sensed(noise, estimator):
        return None
    s = sensor(model, noise, estimator)
    return make_estimator(estimator.get("kind", "none"), model, s, Ts,
                          process_noise=process_noise_si(model, estimator.get("process_noise")),
                          u_e=u_e)
