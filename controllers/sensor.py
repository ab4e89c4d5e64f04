"""A noisy sensor: the measured states with additive Gaussian noise, reproducible by a seed.

A sensor is read once per controller sample. A continuous law cannot read it. The rule: with
a sensor (noise or an estimator) the loop is sampled, and an LQR whose scenario has no sample
time is sampled at :data:`SENSOR_SAMPLE_TIME` (``models.TS``, the MPC's 0.05 s) with its gain
from the discrete Riccati equation at that sample time —
``LQR(lqr_gain(A, B, Q, R, Ts=SENSOR_SAMPLE_TIME), x_ref, u_e, sample_time=SENSOR_SAMPLE_TIME)``.
The continuous gains held over 0.05 s do not fly: with the engine's default weights the
quadrotors and the appendage bi-rotor diverge from a 10° tilt (the appendage-torque loop has a
pole near −239 rad/s), where the discrete gains fly (``consistent`` preset). Under ``thesis`` the
appendage vehicles' first-approach weights do not fly even on the discrete gain, and the engine
then flies the browser's weights (thesis-notes R15). The engine applies the rule;
:func:`controllers.simulate` refuses a continuous law with an estimator.

>>> import models
>>> from controllers.sensor import Sensor
>>> p1 = models.get("birotor")
>>> s = Sensor(p1, {"x": 0.01, "theta1": 0.01}, seed=0, measured=["x", "z", "theta1"])
>>> s.measure(p1.hover()[0]).shape   # x, z, theta1
(3,)
"""

from __future__ import annotations

import math
from typing import Mapping, Sequence

import numpy as np

from models import ConfigError, Model
from models.errors import did_you_mean, whole_number
from models.parameters import TS

SENSOR_SAMPLE_TIME = TS
"""Sample time (s) of an LQR loop that reads a sensor where the scenario gives none."""

MAX_SEED = 2**32 - 1


class Sensor:
    """Measures a subset of the state: y = C x + v, v ~ N(0, diag(std²)), one draw per read.

    Parameters
    ----------
    model : Model
        Gives the state names.
    noise : mapping state name -> standard deviation, optional
        SI (m, rad, m/s, rad/s), ≥ 0; states not named are measured exactly. Errors name
        ``noise.<state>``.
    seed : int
        Seed of the noise (``noise.seed``, 0 … 2³²−1); the same seed gives the same run.
    measured : sequence of state names, optional
        The measured states (``estimator.measured``), default every state; kept in model
        order. A state with noise must be measured.

    Attributes
    ----------
    measured : tuple of int
        Indices of the p measured states, in model order.
    measured_names : tuple of str
    std : (p,) array
        Noise standard deviation of each measured state, SI.
    C : (p, n) array
        The selection y = C x.
    """

    def __init__(self, model: Model, noise: Mapping[str, float] | None = None, *,
                 seed: int = 0, measured: Sequence[str] | None = None) -> None:
        names = model.state_names
        self.state_names = names
        self.seed = whole_number("noise.seed", seed, 0, MAX_SEED)
        if measured is None:
            chosen = set(range(len(names)))
        else:
            if isinstance(measured, str) or not isinstance(measured, Sequence):
                raise ConfigError("estimator.measured", f"must be a list of state names, got "
                                  f"{measured!r:.60}")
            chosen = set()
            for name in measured:
                if name not in names:
                    raise ConfigError("estimator.measured", f"unknown state {name!r}"
                                      f"{did_you_mean(name, names)}; states are "
                                      f"{', '.join(names)}")
                if names.index(name) in chosen:
                    raise ConfigError("estimator.measured", f"{name} is named twice")
                chosen.add(names.index(name))
            if not chosen:
                raise ConfigError("estimator.measured", "must name at least one state")
        self.measured = tuple(sorted(chosen))
        self.measured_names = tuple(names[i] for i in self.measured)
        std = np.zeros(len(names))
        for i, value in stds_by_name(noise, names, "noise.", "a standard deviation ≥ 0 (SI)",
                                     "unknown state").items():
            if i not in chosen:
                raise ConfigError(f"noise.{names[i]}", f"{names[i]} is not measured "
                                  f"(estimator.measured = {', '.join(self.measured_names)}): "
                                  "noise on it means nothing")
            std[i] = value
        self.std = std[list(self.measured)]
        self.C = np.eye(len(names))[list(self.measured)]
        self.reset()

    @property
    def full(self) -> bool:
        """Whether every state is measured."""
        return len(self.measured) == len(self.state_names)

    def reset(self) -> None:
        """Restart the noise sequence from the seed (a new run)."""
        self._rng = np.random.default_rng(self.seed)
        self._idx = np.array(self.measured)

    def measure(self, x: np.ndarray) -> np.ndarray:
        """One reading y (p,) of the true state x (n,), SI."""
        return np.asarray(x, float)[self._idx] + self.std * self._rng.standard_normal(self.std.size)


def stds_by_name(values: Mapping[str, float] | None, names: Sequence[str], prefix: str,
                 what: str, unknown: str) -> dict[int, float]:
    """{index in ``names``: value} from {name: standard deviation}, checked: each name one of
    ``names`` (else ConfigError ``<prefix><name>``: ``unknown`` and the allowed names), each
    value a finite number ≥ 0 (else: must be ``what``)."""
    out = {}
    for name, value in (values or {}).items():
        field = f"{prefix}{name}"
        if name not in names:
            raise ConfigError(field, f"{unknown}{did_you_mean(name, names)}; allowed: "
                              f"{', '.join(names)}")
        if isinstance(value, bool) or not isinstance(value, (int, float)) \
                or not math.isfinite(value) or value < 0:
            raise ConfigError(field, f"must be {what}, got {value!r:.60}")
        out[list(names).index(name)] = float(value)
    return out
