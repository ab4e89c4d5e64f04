"""The engine: a scenario in, a result out. The CLI, the report and the GUI all call this."""

from __future__ import annotations

import csv
import io
import json
import math
import threading
import time
from dataclasses import dataclass, field, replace
from typing import Any, Callable

import numpy as np

import models
from controllers import LQR, MPC_MODES, SimResult, diagonal, lqr_gain, scaled, simulate, spans
from controllers.estimator import Estimator
from controllers.reference import Reference
from controllers.sensor import SENSOR_SAMPLE_TIME
from controllers.weights import bryson
from models import ConfigError, DisturbanceSchedule, Model
from models.plant import MAX_STEPS, Plant

from . import defaults, references, sensing
from .metrics import (MOVING_NULL, disturbance_response, quadratic_cost, step_metrics,
                      thrust_effort, world_summary)
from .scenario import Scenario


@dataclass
class Setup:
    """Everything a run needs, resolved from a scenario (SI units throughout).

    ``model`` is the model the controller (gain, QP, estimator) is designed on; ``plant``
    integrates ``plant.model``, which differs from it by the scenario's ``[plant_params]``
    (mismatch) and carries the ``[[disturbances]]`` schedule. ``reference`` is r(t) (x_ref is
    r(0)); ``estimator`` (with its sensor) sits between plant and controller when the
    scenario has ``[noise]`` or ``[estimator]``, else None.
    """

    scenario: Scenario
    model: Model
    plant: Plant
    controller: Any
    x0: np.ndarray
    x_ref: np.ndarray
    u_e: np.ndarray
    Q: np.ndarray
    R: np.ndarray
    gain: np.ndarray | None = None
    reference: Reference | None = None
    estimator: Estimator | None = None


@dataclass
class Result:
    """A finished run: trajectories, metrics and the scenario that produced it."""

    scenario: Scenario
    model: Model
    sim: SimResult
    x_ref: np.ndarray
    u_e: np.ndarray
    Q: np.ndarray
    R: np.ndarray
    gain: np.ndarray | None
    metrics: dict[str, dict[str, float | None]]
    summary: dict[str, float]
    wall_time: float
    solver: dict = field(default_factory=dict)
    violations: dict[str, float] = field(default_factory=dict)
    reference_trajectory: np.ndarray | None = None
    """r(t) (m, n) at the output times, SI, when the reference moves (else None: x_ref)."""
    disturbance_inputs: np.ndarray | None = None
    """The applied wrench (m, n_w) by ``model.disturbance_axes`` (N, N·m), when the scenario
    has disturbance events; impulses are not in it (see ``disturbances``)."""
    disturbances: list[dict[str, Any]] = field(default_factory=list)
    """One entry per event: its settings, ``peak`` and ``recovery_s`` by tracked state
    (:func:`workbench.engine.metrics.disturbance_response`)."""
    plant_params: dict[str, float] | None = None
    """The plant's parameters where ``[plant_params]`` made it differ from ``model``'s."""

    @property
    def status(self) -> str:
        return self.sim.status

    @property
    def reason(self) -> str:
        return self.sim.reason

    def state(self, name: str) -> np.ndarray:
        """Time series of one state (SI)."""
        return self.sim.x[:, self.model.state_index(name)]

    def input(self, name: str) -> np.ndarray:
        return self.sim.u[:, self.model.input_index(name)]

    def to_dict(self) -> dict[str, Any]:
        """JSON-ready result; keys are contracts (issue 2)."""
        m = self.model
        out = {
            "model": m.name,
            "preset": m.preset,
            "controller": self.scenario.controller,
            "status": self.status,
            "reason": self.reason,
            "t": _floats(self.sim.t),
            "states": {n: _floats(self.sim.x[:, i]) for i, n in enumerate(m.state_names)},
            "inputs": {n: _floats(self.sim.u[:, i]) for i, n in enumerate(m.input_names)},
            "gain": None if self.gain is None else [_floats(row) for row in self.gain],
            "metrics": self.metrics,
            "summary": self.summary,
            "violations": self.violations,
            "reference": {n: float(v) for n, v in zip(m.state_names, self.x_ref)},
            "trim": {n: float(v) for n, v in zip(m.input_names, self.u_e)},
            "weights": {"Q": _floats(np.diag(self.Q)), "R": _floats(np.diag(self.R))},
            "units": "SI: m, rad, m/s, rad/s, N, N·m; *_deg metrics in degrees",
            "params": dict(m.params if self.plant_params is None else self.plant_params),
            "design_params": dict(m.design.params),
            "wall_time_s": self.wall_time,
            "scenario": self.scenario.to_dict(),
        }
        if self.solver:
            out["solver"] = self.solver
        if self.reference_trajectory is not None:
            moving = [i for i, n in enumerate(m.state_names)
                      if np.any(self.reference_trajectory[:, i] != self.x_ref[i])]
            out["reference_trajectory"] = {m.state_names[i]: _floats(
                self.reference_trajectory[:, i]) for i in moving}
        if self.disturbance_inputs is not None:
            out["disturbance_inputs"] = {a: _floats(self.disturbance_inputs[:, j])
                                         for j, a in enumerate(m.disturbance_axes)}
        if self.disturbances:
            out["disturbances"] = self.disturbances
        if self.sim.measurement is not None:
            y = self.sim.measurement
            out["measurement"] = {n: _floats(y[:, i]) for i, n in enumerate(m.state_names)
                                  if not np.all(np.isnan(y[:, i]))}
        if self.sim.estimate is not None:
            out["estimate"] = {n: _floats(self.sim.estimate[:, i])
                               for i, n in enumerate(m.state_names)}
        return out

    def to_json(self, **kw: Any) -> str:
        return json.dumps(self.to_dict(), allow_nan=False, **kw)

    def to_csv(self) -> str:
        buf = io.StringIO()
        w = csv.writer(buf)
        w.writerow(["t", *self.model.state_names, *self.model.input_names])
        for t, x, u in zip(self.sim.t, self.sim.x, self.sim.u):
            w.writerow([f"{t:.6g}", *(f"{v:.10g}" for v in x), *(f"{v:.10g}" for v in u)])
        return buf.getvalue()


def _floats(a: np.ndarray) -> list[float | None]:
    return [float(v) if math.isfinite(v) else None for v in np.asarray(a, float)]


# -- resolving a scenario ------------------------------------------------------------------
def _vector_by_name(model: Model, values: dict[str, float], base: np.ndarray) -> np.ndarray:
    v = base.astype(float).copy()
    for name, value in values.items():
        i = model.state_index(name)
        v[i] = math.radians(value) if model.is_angle(name) else value
    return v


def input_bounds(model: Model, scn: Scenario) -> tuple[np.ndarray, np.ndarray]:
    """Saturation limits from ``[limits]``; constrained LQR and MPC start from the table."""
    k = model.n_inputs
    if scn.controller == "lqr":
        lo, hi = np.full(k, -math.inf), np.full(k, math.inf)
    else:
        lo, hi = (np.array(v, float) for v in defaults.input_bounds(model.name))
    limits = dict(scn.limits)
    if "tau_max" in limits:
        taus = model.spec.appendage_inputs
        if not taus:
            raise ConfigError("limits.tau_max", f"{model.name} has no appendage torque")
        t = _positive("limits.tau_max", limits.pop("tau_max"))
        for name in taus:
            lo[model.input_index(name)], hi[model.input_index(name)] = -t, t
    limits.pop("tau_rate_max", None)  # a rate bound, applied by the controller
    for key, value in limits.items():
        name, _, side = key.rpartition("_")
        if key in model.input_names:
            if not (isinstance(value, list) and len(value) == 2):
                raise ConfigError(f"limits.{key}", "must be [lower, upper]")
            lo_v, hi_v = (_finite_or_inf(f"limits.{key}", v) for v in value)
            lo[model.input_index(key)], hi[model.input_index(key)] = lo_v, hi_v
        elif side in ("min", "max") and name in model.input_names:
            v = _finite_or_inf(f"limits.{key}", value)
            (lo if side == "min" else hi)[model.input_index(name)] = v
        else:
            allowed = ["tau_max", "tau_rate_max"] + [f"{n}, {n}_min, {n}_max"
                                                     for n in model.input_names]
            raise ConfigError(f"limits.{key}", f"unknown limit; allowed: {', '.join(allowed)}")
    for name, a, b in zip(model.input_names, lo, hi):
        if not a < b:
            raise ConfigError(f"limits.{name}", f"lower bound {a:g} must be below upper {b:g}")
    return lo, hi


def _positive(field_name: str, value: Any) -> float:
    v = _finite_or_inf(field_name, value)
    if v <= 0:
        raise ConfigError(field_name, f"must be > 0 (or inf for no limit), got {v:g}")
    return v


def _finite_or_inf(field_name: str, value: Any) -> float:
    if isinstance(value, bool) or not isinstance(value, (int, float)) or math.isnan(value):
        raise ConfigError(field_name, f"must be a number, got {value!r}")
    return float(value)


def weights(model: Model, scn: Scenario, *, sampled_sensor: bool = False
            ) -> tuple[np.ndarray, np.ndarray]:
    """(Q, R) on the unscaled model from ``[weights]`` (defaults: thesis first approach;
    with ``sampled_sensor``, an LQR the engine samples at models.TS to read its sensor, the
    browser's weights where they differ, thesis-notes R15)."""
    w = scn.weights
    q_default, r_default = defaults.weights(model.name, "lqr", browser=sampled_sensor)
    if w.get("bryson"):
        Q, R = bryson(model)
    else:
        Q = diagonal(w.get("Q", q_default), model.state_names, "weights.Q")
        R = diagonal(w.get("R", r_default), model.input_names, "weights.R")
    if w.get("scaling", "none") == "spans":
        Q, R = scaled(Q, R, *spans(model))
    if np.diag(R).min() <= 0:
        bad = model.input_names[int(np.argmin(np.diag(R)))]
        raise ConfigError("weights.R", f"entry {bad} is 0: R must be positive definite "
                          "(every input needs a weight > 0)")
    return Q, R


def setup(scn: Scenario) -> Setup:
    """Resolve a scenario into model, plant, controller, estimator and initial state.

    The controller, its gain or QP and the estimator are designed on the scenario's model
    (``[params]``); the plant is that model with ``[plant_params]`` on top (the mismatch) and
    the ``[[disturbances]]`` acting on it.
    """
    scn.validate()  # one check for every field, also for a Scenario built directly
    params = dict(scn.params)
    if scn.controller == "clqr" and models.SPECS[scn.model].appendage_inputs:
        params.setdefault("joint_stop", True)  # the thesis' appendage "hits its limit" (§11.4)
    model = models.get(scn.model, scn.preset, **params)
    plant_model = (models.get(scn.model, scn.preset, **{**params, **scn.plant_params})
                   if scn.plant_params else model)
    x_e, u_e = model.hover()
    x0 = _vector_by_name(model, scn.initial, x_e)
    reference = references.build_reference(model, scn.reference, base=x_e)
    x_ref = reference.value
    lo, hi = input_bounds(model, scn)
    schedule = (DisturbanceSchedule(scn.disturbances, model.disturbance_axes)
                if scn.disturbances else None)
    plant = Plant(plant_model, scn.plant, lo, hi,
                  max_steps=scn.lqr.get("max_steps", MAX_STEPS), disturbance=schedule)
    is_sensed = sensing.sensed(scn.noise, scn.estimator)
    gain = None
    if scn.controller in MPC_MODES:
        from .mpc_setup import build_mpc

        controller, Q, R = build_mpc(model, scn, reference=reference, lower=lo, upper=hi)
    else:
        # A sensor is read once per sample: an LQR without a sample time is then sampled at
        # models.TS with the discrete gain (controllers/sensor.py, thesis-notes R15).
        resampled = is_sensed and scn.sample_time is None
        sample_time = SENSOR_SAMPLE_TIME if resampled else scn.sample_time
        Q, R = weights(model, scn, sampled_sensor=resampled)
        if "tau_rate_max" in scn.limits:
            raise ConfigError("limits.tau_rate_max", "a torque-rate limit needs an MPC "
                              f"controller ({', '.join(MPC_MODES)})")
        try:
            A, B = model.design.linearize()
        except (ZeroDivisionError, OverflowError, ValueError):
            raise ConfigError("params", "the model is numerically degenerate for these "
                              "parameters (the hover linearization does not exist)") from None
        if not (np.all(np.isfinite(A)) and np.all(np.isfinite(B))):
            raise ConfigError("params", "the hover linearization is not finite for these "
                              "parameters")
        design = scn.lqr.get("design", "discrete" if resampled else "continuous")
        gain = lqr_gain(A, B, Q, R, Ts=sample_time if design == "discrete" else None)
        controller = LQR(gain, reference, u_e, sample_time=sample_time)
    estimator = (sensing.build(model, scn.noise, scn.estimator, controller.sample_time, u_e)
                 if is_sensed else None)
    return Setup(scn, model, plant, controller, x0, x_ref, u_e, Q, R, gain, reference,
                 estimator)


def run(scn: Scenario, *, cancel: threading.Event | None = None,
        progress: Callable[[float], None] | None = None) -> Result:
    """Run one scenario to the end (or until ``cancel`` is set)."""
    s = setup(scn)
    start = time.perf_counter()
    sim = simulate(s.plant, s.controller, s.x0, scn.duration, output_dt=scn.output_dt,
                   cancel=cancel, progress=progress, estimator=s.estimator)
    wall = time.perf_counter() - start
    return _result(s, sim, wall)


def _result(s: Setup, sim: SimResult, wall: float) -> Result:
    m = s.model
    reference = s.reference
    moving = () if reference is None else reference.moving_states
    r_t = reference.at_many(sim.t) if moving else None
    metrics = {}
    for i, name in enumerate(m.state_names):
        entry = step_metrics(sim.t, sim.x[:, i], float(s.x_ref[i]))
        if i in moving:  # no step to time: the step figures are null (metrics module doc)
            entry.update(dict.fromkeys(MOVING_NULL))
        if m.is_angle(name):
            for key in ("peak_min", "peak_max", "abs_max", "final"):
                entry[f"{key}_deg"] = math.degrees(entry[key])
        metrics[name] = entry
    target = s.x_ref if r_t is None else r_t
    cost, cost_mean = quadratic_cost(sim.t, sim.x, sim.u, target, s.u_e, s.Q, s.R)
    rotors = [m.input_index(n) for n in m.spec.rotor_inputs]
    effort, effort_sq = thrust_effort(sim.t, sim.u[:, rotors], s.u_e[rotors])
    summary = {
        "cost_integral": cost,
        "cost_mean": cost_mean,
        "cost_horizon_s": float(sim.t[-1]),
        "thrust_effort": effort,
        "thrust_effort_sq": effort_sq,
        "duration_simulated_s": float(sim.t[-1]),
    }
    for i, name in enumerate(m.input_names):
        summary[f"{name}_abs_max"] = float(np.abs(sim.u[:, i]).max())
        summary[f"{name}_min"] = float(sim.u[:, i].min())
    thrust_tv = [float(np.abs(np.diff(sim.u[:, m.input_index(n)])).sum())
                 for n in THRUST_INPUTS if n in m.input_names]
    summary["thrust_total_variation"] = max(thrust_tv)
    excess = violations(m, sim.x, sim.u, *operating_bounds(m, s.scenario))
    angles = [v for n, v in excess.items() if n in m.state_names and m.is_angle(n)]
    positions = [v for n, v in excess.items() if n in m.state_names and not m.is_angle(n)]
    summary["bound_excess_deg"] = math.degrees(max(angles, default=0.0))
    summary["bound_excess_m"] = max(positions, default=0.0)
    schedule = s.plant.disturbance
    events = disturbance_response(m, sim.t, sim.x - target,
                                  () if schedule is None else schedule.events)
    Ts = getattr(s.controller, "sample_time", None)
    per = max(1, int(round(Ts / s.scenario.output_dt))) if Ts else 1
    summary.update(world_summary(m, sim.t, sim.x, target, events, sim.measurement,
                                 sim.estimate, sample_rows=slice(None, None, per)))
    plant_params = (dict(s.plant.model.params) if s.plant.model is not m else None)
    return Result(s.scenario, m, sim, s.x_ref, s.u_e, s.Q, s.R, s.gain, metrics, summary, wall,
                  solver=sim.stats or {}, violations=excess, reference_trajectory=r_t,
                  disturbance_inputs=(None if not s.scenario.disturbances
                                      else s.plant.applied_disturbance(sim.t)),
                  disturbances=events, plant_params=plant_params)


THRUST_INPUTS = ("F1", "F2", "U1")
"""The thrust inputs (N) whose total variation measures chattering."""

EXCEEDED = 1e-3
"""The one rule for "a bound was exceeded": an excess above this (SI: m, rad, N, N·m; 1e-3
rad = 0.057°) counts, one at or below it does not. Below it lies the solver tolerance of a
bound an MPC holds (OSQP at eps 1e-4 meets an active state bound to ≈ 1e-3 rad), or a
quadrotor's LQR climbing half a millimetre above the z ≥ 0 bound of Table 6.7 (E9).
``result.violations`` keeps every excess as computed; :func:`exceeded` (the summary line of
``workbench run`` and the browser's message) and :func:`excess_figure` (the run's table)
apply this rule, so the line and the table always agree."""


def display_unit(model: Model, name: str) -> str:
    """The unit a state or input of ``model`` is shown in: degrees for angles (``deg``,
    ``deg/s``), else SI (``m``, ``m/s``, ``N`` for thrusts, ``N·m`` for moments and joint
    torques)."""
    if name in model.input_names:
        return "N" if name in THRUST_INPUTS else "N·m"
    if name in model.spec.rate_states:
        return "deg/s"
    if model.is_angle(name):
        return "deg"
    return "m/s" if name.endswith("_dot") or name in ("vx", "vy", "vz") else "m"


def fixed(value: float, digits: int = 3) -> str:
    """``value`` with ``digits`` significant digits in fixed notation, never an exponent:
    ``19.2``, ``400``, ``0.0573``, ``12345``."""
    if value == 0 or not math.isfinite(value):
        return f"{value:g}"
    decimals = max(0, digits - 1 - math.floor(math.log10(abs(value))))
    return f"{value:.{decimals}f}"


def excess_figure(model: Model, name: str, excess: float) -> str:
    """An excess beyond a bound (SI, as in ``result.violations``) in its display unit
    (:func:`display_unit`, without it) by the rule of :data:`EXCEEDED`: ``"0"`` at or
    below it, else the number in fixed notation (3 significant digits)."""
    if excess <= EXCEEDED:
        return "0"
    in_deg = name in model.state_names and model.is_angle(name)
    return fixed(math.degrees(excess) if in_deg else excess)


def operating_bounds(model: Model, scn: Scenario
                     ) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """The vehicle's operating envelope a run is judged against, SI: the state bounds of
    Tables 6.4/6.7 and the input bounds (the tables', or the scenario's ``[limits]``), for
    every controller — an unconstrained LQR that asks more than a rotor gives is reported
    too. Returns (state_lo (n,), state_hi (n,), input_lo (k,), input_hi (k,)), ±inf where
    unbounded."""
    lo, hi = input_bounds(model, replace(scn, controller="mpc"))
    s_lo, s_hi = defaults.state_bounds(model.name)
    return np.array(s_lo, float), np.array(s_hi, float), lo, hi


def violations(model: Model, x: np.ndarray, u: np.ndarray, state_lo: np.ndarray,
               state_hi: np.ndarray, input_lo: np.ndarray, input_hi: np.ndarray
               ) -> dict[str, float]:
    """Largest excess beyond its bound over the run, per bounded state and input (SI, 0 when
    none), from the sampled trajectory x (m, n) and applied inputs u (m, k)."""
    out: dict[str, float] = {}
    for names, values, lo, hi in ((model.state_names, x, state_lo, state_hi),
                                  (model.input_names, u, input_lo, input_hi)):
        for i, name in enumerate(names):
            if not (math.isfinite(lo[i]) or math.isfinite(hi[i])):
                continue
            v = values[:, i]
            out[name] = float(max(0.0, lo[i] - v.min(), v.max() - hi[i])) if v.size else 0.0
    return out


def exceeded(result: "Result") -> list[str]:
    """``"theta2 by 19.2°"``, ``"tau by 8.40 N·m"``: every bound the run exceeded by more
    than :data:`EXCEEDED`, with the figure of :func:`excess_figure` and its unit."""
    m = result.model
    out = []
    for name, v in result.violations.items():
        if v > EXCEEDED:
            unit = display_unit(m, name)
            out.append(f"{name} by {excess_figure(m, name, v)}"
                       + ("°" if unit == "deg" else f" {unit}"))
    return out
