"""A vehicle model with its parameters bound: dynamics, trim, linearization, discretization."""

from __future__ import annotations

import importlib
import math
from types import MappingProxyType
from typing import Mapping

import numpy as np

from .discretize import DiscreteModel, zoh
from .errors import ConfigError, did_you_mean
from .parameters import PRESETS, TS
from .spec import ModelSpec


class Model:
    """One vehicle under one parameter set.

    Attributes
    ----------
    name, title, preset : str
    state_names, input_names : tuple of str
        Contract orders; every vector in this package uses them.
    params : mapping str -> float
        Plant parameters (SI).
    design : Model
        The model controllers are designed on. Under the ``thesis`` preset the
        conventional vehicles' design model has other masses than the plant (E1, E7);
        otherwise ``design is self``.
    """

    def __init__(self, spec: ModelSpec, preset: str, params: Mapping[str, float],
                 design_params: Mapping[str, float] | None = None) -> None:
        self.spec = spec
        self.name = spec.name
        self.title = spec.title
        self.preset = preset
        self.state_names = spec.state_names
        self.input_names = spec.input_names
        self.params = MappingProxyType(dict(params))
        self._gen = importlib.import_module(f"models._generated.{spec.name}")
        self._p = tuple(float(self.params[k]) for k in spec.eom_params)
        if design_params is None or dict(design_params) == dict(params):
            self.design = self
        else:
            self.design = Model(spec, preset, design_params)

    # -- names -------------------------------------------------------------------------
    @property
    def n_states(self) -> int:
        return len(self.state_names)

    @property
    def n_inputs(self) -> int:
        return len(self.input_names)

    def state_index(self, name: str) -> int:
        try:
            return self.state_names.index(name)
        except ValueError:
            raise ConfigError("state", f"unknown state {name!r} for model {self.name}; "
                              f"states are {', '.join(self.state_names)}") from None

    def input_index(self, name: str) -> int:
        try:
            return self.input_names.index(name)
        except ValueError:
            raise ConfigError("input", f"unknown input {name!r} for model {self.name}; "
                              f"inputs are {', '.join(self.input_names)}") from None

    def is_angle(self, state: str) -> bool:
        """True for angles (rad) and angular rates (rad/s): degrees in scenario files."""
        return state in self.spec.angle_states or state in self.spec.rate_states

    # -- dynamics ----------------------------------------------------------------------
    def f(self, x: np.ndarray, u: np.ndarray) -> np.ndarray:
        """Continuous nonlinear dynamics ẋ = f(x, u); x (n,), u (k,) in SI units."""
        return np.array(self._gen.f(np.asarray(x, float).tolist(),
                                    np.asarray(u, float).tolist(), self._p))

    def f_list(self, x: list, u: list) -> list:
        """Fast path for integrators: plain float lists in and out."""
        return self._gen.f(x, u, self._p)

    def f_and_jacobians(self, x: list, u: list) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """(f (n,), ∂f/∂x (n, n), ∂f/∂u (n, k)) at (x, u), exact; x, u as float lists."""
        return self._gen.f_and_jacobians(x, u, self._p)

    def f_and_jacobians_batch(self, X: np.ndarray, U: np.ndarray
                              ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """:meth:`f_and_jacobians` at N points: X (N, n), U (N, k) → (N, n), (N, n, n),
        (N, n, k). Vectorized over the points (a horizon's stages in one call)."""
        return self._gen.f_and_jacobians_batch(np.asarray(X, float), np.asarray(U, float),
                                               self._p)

    # -- disturbances (thesis-notes §16) --------------------------------------------------
    @property
    def disturbance_axes(self) -> tuple[str, ...]:
        """Axes of the disturbance wrench w, the order of every w vector (forces on the body's
        centre of gravity along world axes, torques on the body about its axes)."""
        return self.spec.disturbance_axes

    def f_w(self, x: np.ndarray, u: np.ndarray, w: np.ndarray) -> np.ndarray:
        """ẋ = f(x, u, w) (n,) under the disturbance wrench w (n_w,), N and N·m; affine in w."""
        return np.array(self._gen.f_w(np.asarray(x, float).tolist(),
                                      np.asarray(u, float).tolist(),
                                      np.asarray(w, float).tolist(), self._p))

    def f_w_list(self, x: list, u: list, w: list) -> list:
        """:meth:`f_w` for integrators: plain float lists in and out."""
        return self._gen.f_w(x, u, w, self._p)

    def disturbance_matrix(self, x: np.ndarray | None = None,
                           u: np.ndarray | None = None) -> np.ndarray:
        """E = ∂f/∂w (n, n_w) at (x, u), default hover: ẋ = f(x, u) + E(x) w exactly, since
        the equations are affine in w (accelerations = M(q)⁻¹(… + generalized w))."""
        x_e, u_e = self.hover()
        x = (x_e if x is None else np.asarray(x, float)).tolist()
        u = (u_e if u is None else np.asarray(u, float)).tolist()
        n_w = len(self.disturbance_axes)
        f0 = np.array(self._gen.f_w(x, u, [0.0] * n_w, self._p))
        return np.column_stack([np.array(self._gen.f_w(x, u, list(e), self._p)) - f0
                                for e in np.eye(n_w)])

    def hover(self) -> tuple[np.ndarray, np.ndarray]:
        """Hover trim (x_e, u_e) with f(x_e, u_e) = 0, at the origin."""
        return self.spec.hover(self.params)

    def linearize(self, x: np.ndarray | None = None,
                  u: np.ndarray | None = None) -> tuple[np.ndarray, np.ndarray]:
        """Exact Jacobians A = ∂f/∂x (n, n), B = ∂f/∂u (n, k) at (x, u); default hover."""
        A, B, _ = self.affine(x, u)
        return A, B

    def affine(self, x: np.ndarray | None = None, u: np.ndarray | None = None
               ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """(A, B, d) with ẋ ≈ A x + B u + d near (x, u); d = f(x, u) − A x − B u."""
        x_e, u_e = self.hover()
        x = x_e if x is None else np.asarray(x, float)
        u = u_e if u is None else np.asarray(u, float)
        f0, A, B = self._gen.f_and_jacobians(x.tolist(), u.tolist(), self._p)
        return A, B, f0 - A @ x - B @ u

    def discretize(self, x: np.ndarray | None = None, u: np.ndarray | None = None,
                   Ts: float = TS) -> DiscreteModel:
        """ZOH model x(k+1) = Ad x + Bd u + dd linearized at (x, u) (default hover)."""
        A, B, d = self.affine(x, u)
        return zoh(A, B, Ts, d)

    # -- plant checks ------------------------------------------------------------------
    def singularity(self, states: np.ndarray) -> str | None:
        """Why a state (n,) or any row of states (m, n) is beyond the model's meaningful
        range, or None."""
        states = np.atleast_2d(states)
        for name, lo, hi, why in self.spec.valid_ranges:
            v = states[:, self.state_index(name)]
            bad = np.nonzero((v <= lo) | (v >= hi))[0]
            if bad.size:
                value = math.degrees(v[bad[0]])
                return (f"{name} = {value:.1f}° left ({math.degrees(lo):.0f}°, "
                        f"{math.degrees(hi):.0f}°): {why}")
        return None

    def joint_stops(self) -> tuple[tuple[int, int, float, float, int], ...]:
        """(angle index, rate index, lower, upper, torque-input index) of active joint stops."""
        if not self.params.get("joint_stop", 0.0):
            return ()
        stops = []
        for (angle, rate, lo, hi), tau in zip(self.spec.joint_stops(self.params),
                                              self.spec.appendage_inputs):
            stops.append((self.state_index(angle), self.state_index(rate), lo, hi,
                          self.input_index(tau)))
        return tuple(stops)

    def __repr__(self) -> str:
        return f"Model({self.name!r}, preset={self.preset!r})"


BOOLEAN_PARAMS = ("joint_reaction", "joint_stop", "joint_stop_kinematic")
MAX_PARAM = 1e4
"""Largest value any physical parameter may take (kg, m, kg·m², N·s², rad/s, m/s²)."""


def build(spec: ModelSpec, preset: str = "thesis", **overrides: float) -> Model:
    """Bind parameters to a model; see :func:`models.get`."""
    if preset not in PRESETS:
        raise ConfigError("preset", f"unknown preset {preset!r}{did_you_mean(preset, PRESETS)}; "
                          f"allowed: {', '.join(PRESETS)}")
    params = spec.default_params(preset)
    allowed = set(params) | set(spec.extra_params)
    for key, value in overrides.items():
        if key not in allowed:
            raise ConfigError(f"params.{key}", f"unknown parameter for {spec.name}; "
                              f"allowed: {', '.join(sorted(allowed))}")
        if isinstance(value, bool):
            value = float(value)
        if not isinstance(value, (int, float)) or not math.isfinite(value):
            raise ConfigError(f"params.{key}", f"must be a finite number, got {value!r}")
        if key in BOOLEAN_PARAMS and value not in (0, 1):
            raise ConfigError(f"params.{key}", "must be true or false (1 or 0)")
        if key not in BOOLEAN_PARAMS + ("theta2_min", "theta2_max") and not 0 < value <= MAX_PARAM:
            # Beyond this the mass matrix and trims lose all precision to cancellation
            # (found by the fuzz test: m = 3.6e16 divided by zero).
            raise ConfigError(f"params.{key}", f"{value!r} is outside the allowed range "
                              f"(0, {MAX_PARAM:g}] (SI)")
        if key in ("theta2_min", "theta2_max") and not -math.pi <= value <= 2 * math.pi:
            raise ConfigError(f"params.{key}", f"{value!r} rad is outside [-π, 2π]")
    plant_overrides = {k: float(v) for k, v in overrides.items() if not k.startswith("design_")}
    params.update(plant_overrides)
    if "theta2_min" in params and not params["theta2_min"] < params["theta2_max"]:
        raise ConfigError("params.theta2_min", "must be below theta2_max")
    if "m" in overrides and "I_px" in params:
        # The joint inertias follow the point mass unless given explicitly (E5).
        params["I_px"] = overrides.get("I_px", params["m"] * params["l"] ** 2)
        params["I_py"] = overrides.get("I_py", params["m"] * params["l"] ** 2)
    design = spec.design_params(params, preset, overrides)
    return Model(spec, preset, params, design)
