"""The MPC-Graph planner on the engine: maps → cover → Dijkstra → A-MPC flight, and
Monte Carlo batches of flights under input noise (thesis Chapter 5, §6.1.4; thesis-notes §14).

Planar maps are flown by the bi-rotors in the x–z plane, 3-D maps by the quadrotors
(thesis-notes §14.6): the same code, with the map ↔ model tie of :data:`PLANAR` or
:data:`SPATIAL`. ``plan``, ``fly`` and ``monte_carlo`` are what ``workbench plan`` and the GUI
call; a flight's ``to_dict()`` holds everything a scene needs (map, nodes, path, references,
the model states for the vehicle mesh and the map-frame positions).
"""

from __future__ import annotations

import json
import math
import threading
import time
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Callable, Mapping, Sequence

import numpy as np

import models
import planner
from models import ConfigError
from models.errors import did_you_mean, whole_number
from models.plant import Plant, divergence_reason
from planner.motion import DEFAULT_NOISE, FlightSettings, InputNoise, StateAxes, flight_dict
from planner.montecarlo import run_batch, summarize

from . import defaults
from .pool import pool_for

PLANNER_MODELS = ("birotor_appendage", "birotor")
"""The vehicles that fly planar maps (the first is the default)."""
PLANNER_MODELS_3D = ("quadrotor_appendage", "quadrotor")
"""The vehicles that fly 3-D maps (the first is the default)."""
MONTE_CARLO_ANGLES = (0.0, 15.0, 30.0, 45.0, 60.0)
MONTE_CARLO_ANGLES_3D = (0.0, 15.0, 30.0, 45.0)
MAX_MAP_BYTES = 1_000_000
GOAL_REGION = 0.25
"""m: a Monte Carlo run also records when it first came this close to the goal (position
only; the tightening margin). Under input noise a vehicle hovers at the goal jittering by
about 0.2 m and 0.2 m/s, so the flight's own goal test (0.05 m and 0.05 m/s at once) is
rarely met even when it got there (thesis-notes §14.6)."""
HOLD = {2: False, 3: True}
"""FlightSettings.hold per map dimension (thesis-notes §14.6)."""

PLANAR_AXES = StateAxes(("x", "z"), ("x_dot", "z_dot"), (1.0, 1.0))
"""Planar maps are the bi-rotors' x–z plane, z up in both."""
QUADROTOR_AXES = StateAxes(("x", "y", "z"), ("vx", "vy", "vz"), (1.0, -1.0, -1.0))
"""3-D maps are z up, the quadrotors' earth frame z down: ``(x, y, z)_map = (x, −y, −z)``
(a rotation by π about x, thesis-notes §14.6)."""


@dataclass(frozen=True)
class Vehicles:
    """Who flies the maps of one dimension, and how a map point becomes a state.

    Attributes
    ----------
    dimension
        2 or 3.
    models
        Model names, the default first.
    axes
        The map ↔ state tie.
    angle_state
        The initial body angle a Monte Carlo batch varies (the body pitch).
    angles
        Its default values (degrees).
    """

    dimension: int
    models: tuple[str, ...]
    axes: StateAxes
    angle_state: str
    angles: tuple[float, ...]

    @property
    def label(self) -> str:
        return "planar" if self.dimension == 2 else "3-D"


PLANAR = Vehicles(2, PLANNER_MODELS, PLANAR_AXES, "theta1", MONTE_CARLO_ANGLES)
SPATIAL = Vehicles(3, PLANNER_MODELS_3D, QUADROTOR_AXES, "theta", MONTE_CARLO_ANGLES_3D)
VEHICLES = {2: PLANAR, 3: SPATIAL}


def load_map(ref: str | Path | Mapping[str, Any] | planner.MapBase) -> planner.MapBase:
    """A shipped map by name (``thesis``, ``wall_window``), a JSON file path, a dict, or a
    map as is; planar or 3-D by the length of ``bounds``."""
    if isinstance(ref, planner.MapBase):
        return ref
    if isinstance(ref, Mapping):
        return planner.map_from_dict(dict(ref))
    path = Path(ref)
    if path.suffix == ".json" or path.exists():
        if not path.is_file():
            raise ConfigError("map", f"no such map file: {path}")
        if path.stat().st_size > MAX_MAP_BYTES:
            raise ConfigError("map", f"{path} is larger than {MAX_MAP_BYTES} bytes")
        return planner.maps.map_from_json(path)
    return planner.load_map(str(ref))


def vehicles_for(omap: planner.MapBase, model: str | None) -> tuple[Vehicles, str]:
    """The vehicles of the map's dimension and the model to fly (its default when None).

    Raises
    ------
    ConfigError
        ``model`` when it does not fly maps of this dimension (a planar model on a 3-D map or
        the reverse).
    """
    veh = VEHICLES[omap.dim]
    if model is None:
        return veh, veh.models[0]
    if model not in veh.models:
        other = VEHICLES[5 - omap.dim]
        if model in other.models:
            why = f"{model!r} flies {other.label} maps"
        else:
            hint = did_you_mean(model, PLANNER_MODELS + PLANNER_MODELS_3D)
            why = f"unknown model {model!r}{hint}"
        raise ConfigError("model", f"{why}; a {veh.label} map is flown by "
                                   f"{' or '.join(veh.models)}")
    return veh, model


def plan(map_ref: Any, *, seed: int = 0) -> tuple[planner.Cover, planner.PathPlan]:
    """Algorithm 1 and Dijkstra on a map (planar or 3-D)."""
    omap = load_map(map_ref)
    whole_number("seed", seed, 0, 2**32 - 1)
    cover = planner.build_cover(omap, seed=seed)
    return cover, planner.plan_path(cover)


@dataclass
class FlightResult:
    """A flight with the model it flew; ``to_dict()`` has the contract keys."""

    model: models.Model
    cover: planner.Cover
    flight: planner.motion.Flight
    seed: int
    wall_time: float
    settings: FlightSettings

    @property
    def status(self) -> str:
        return self.flight.status

    @property
    def reason(self) -> str:
        return self.flight.reason

    def to_dict(self) -> dict[str, Any]:
        out = flight_dict(self.flight, self.model.state_names, self.model.input_names)
        out.update({
            "map": self.cover.obstacle_map.to_dict(),
            "model": self.model.name,
            "preset": self.model.preset,
            "seed": self.seed,
            "coverage": self.cover.coverage,
            "cover_parameters": self.cover.parameters.to_dict(),
            "wall_time_s": self.wall_time,
            "settings": {"goal_tolerance": self.settings.goal_tolerance,
                         "speed_tolerance": self.settings.speed_tolerance,
                         "time_limit": self.settings.time_limit,
                         "margin": self.settings.margin, "reach": self.settings.reach,
                         "hold": self.settings.hold,
                         "noise": None if self.settings.noise is None
                         else dict(self.settings.noise.sigma),
                         "noise_seed": self.settings.noise_seed},
        })
        return out

    def to_json(self, **kw: Any) -> str:
        return json.dumps(self.to_dict(), **kw)


TRACKER_POSITION_WEIGHT = 10.0
"""Output weight on the positions (Tables 6.4/6.7: 1, on SI variables). The goal test asks
for 0.05 m and 0.05 m/s at once under input noise of 1.1 N per rotor; with 1 the vehicle
jitters about 0.2 m around the goal and 0–10 % of noisy runs on the thesis map pass the
test within 60 s; with 10 all of 8 did (and the nominal flights take 25 s instead of 45)."""
TRACKER_APPENDAGE_WEIGHT = 1.0
"""Output weight on θ2 and θ̇2 (Table 6.4: 0.1). Without a reaction on the body (E2) the
A-MPC otherwise swings the appendage over the top on long flights. (Q2's appendage states
already weigh 1, thesis-notes R4.)"""


def tracker(model: models.Model, *, mode: str = "ampc"):
    """The thesis' A-MPC (Table 6.4; Table 6.7 for the quadrotors) set up for tracking
    (thesis-notes §14.4, §14.6): the current node's bounds are hard position constraints,
    softened with the same exact penalty when noise makes them infeasible (counted). Two [R]
    changes for flights of tens of metres (thesis-notes R14): output weights of
    TRACKER_POSITION_WEIGHT on the positions and TRACKER_APPENDAGE_WEIGHT on the appendage
    states; OSQP stops at 400 iterations so an infeasible QP is detected and softened
    quickly."""
    from controllers.mpc import thesis_mpc
    from controllers.tuning import THESIS_MPC

    weights = list(THESIS_MPC[model.name]["output_weights"])
    for name in model.spec.appendage_states:
        weights[model.state_index(name)] = TRACKER_APPENDAGE_WEIGHT
    for name in ("x", "y", "z"):
        if name in model.state_names:
            weights[model.state_index(name)] = TRACKER_POSITION_WEIGHT
    return thesis_mpc(model, mode=mode, soften_on_infeasible=True, output_weights=weights,
                      solver_settings={"max_iter": 400})


def _initial_state(model: models.Model, omap: planner.MapBase, axes: StateAxes,
                   initial: Mapping[str, float] | None) -> np.ndarray:
    """Hover at the map's start; ``initial`` sets other states (angles in degrees)."""
    x0, _ = model.hover()
    x0 = x0.copy()
    for name, value in axes.point(omap.start).items():
        x0[model.state_index(name)] = value
    for name, value in (initial or {}).items():
        if name in axes.positions:
            raise ConfigError(f"initial.{name}", "the start position comes from the map")
        i = model.state_index(name)
        if not isinstance(value, (int, float)) or not math.isfinite(value):
            raise ConfigError(f"initial.{name}", f"must be a finite number, got {value!r}")
        x0[i] = math.radians(value) if model.is_angle(name) else value
    return x0


def _noise(model: models.Model, noise: InputNoise | Mapping[str, float] | None
           ) -> InputNoise | None:
    if not isinstance(noise, Mapping):
        return noise
    for k, v in noise.items():
        model.input_index(k)
        if not (isinstance(v, (int, float)) and math.isfinite(v) and v >= 0):
            raise ConfigError(f"noise.{k}", f"σ must be a finite number ≥ 0, got {v!r}")
    return InputNoise(dict(noise))


def fly(map_ref: Any, *, seed: int = 0, initial: Mapping[str, float] | None = None,
        noise: InputNoise | Mapping[str, float] | None = None, noise_seed: int = 0,
        model: str | None = None, preset: str = "thesis",
        time_limit: float = 60.0, cancel: threading.Event | None = None,
        progress: Callable[[float], None] | None = None) -> FlightResult:
    """Plan on a map and fly the plan with A-MPC on the nonlinear plant.

    Parameters
    ----------
    map_ref
        As :func:`load_map`; planar maps are flown by the bi-rotors, 3-D maps by the
        quadrotors.
    initial
        Initial states other than position, scenario style (angles in degrees), e.g.
        ``{"theta1": 60}`` (planar) or ``{"theta": 30}`` (3-D).
    noise
        None (noise-free), an :class:`InputNoise`, or {input: σ} in SI.
    model
        One of :data:`PLANNER_MODELS` (planar) or :data:`PLANNER_MODELS_3D`; None: the
        appendage vehicle of the map's dimension.

    Raises
    ------
    ConfigError
        ``model`` for a vehicle of the other dimension, or the field of bad input.
    """
    omap = load_map(map_ref)
    veh, model = vehicles_for(omap, model)
    _check_time_limit(time_limit)
    start = time.perf_counter()
    cover, path = plan(omap, seed=seed)
    m = models.get(model, preset)
    lo, hi = defaults.input_bounds(m.name)
    plant = Plant(m, "nonlinear", lo, hi)
    settings = FlightSettings(time_limit=float(time_limit), noise=_noise(m, noise),
                              noise_seed=noise_seed, hold=HOLD.get(omap.dim, False))
    x0 = _initial_state(m, omap, veh.axes, initial)
    flight = planner.motion.fly(
        cover, path, plant, tracker(m), x0, state_names=m.state_names,
        input_names=m.input_names, axes=veh.axes, settings=settings, cancel=cancel,
        progress=progress, diverged=lambda x: divergence_reason(m, x))
    return FlightResult(m, cover, flight, seed, time.perf_counter() - start, settings)


def _check_time_limit(time_limit: Any) -> None:
    if not (isinstance(time_limit, (int, float)) and 0 < time_limit <= 3600):
        raise ConfigError("time_limit", f"must be in (0, 3600] s, got {time_limit!r}")


def default_noise(model: str) -> dict[str, float]:
    """The Monte Carlo input noise σ (SI) for a planner vehicle (thesis-notes §14.5, §14.6).

    Planar: 1.1 N on each rotor (10 % of the appendage bi-rotor's hover thrust per rotor) and
    0.1 N·m on τ. 3-D: 10 % of the appendage quadrotor's hover thrust per rotor, σ_r, taken
    through the mixer (U1 = ΣT, U2/U3 = (d/√2)(±T…), U4 = (K_d/K_T)(±T…)): 2σ_r on U1,
    2σ_r·d/√2 on U2 and U3, 2σ_r·K_d/K_T on U4, and 0.1 N·m on each joint torque. The same σ
    for both vehicles of a dimension; each keeps the entries of its own inputs.
    """
    if model in PLANNER_MODELS_3D:
        p = models.get("quadrotor_appendage").params
        s_r = 0.1 * (p["M"] + p["m"]) * p["g"] / 4
        sigma = {"U1": 2 * s_r, "U2": 2 * s_r * p["d"] / math.sqrt(2),
                 "U3": 2 * s_r * p["d"] / math.sqrt(2), "U4": 2 * s_r * p["K_d"] / p["K_T"],
                 "tau_ax": 0.1, "tau_ay": 0.1}
    else:
        sigma = dict(DEFAULT_NOISE.sigma)
    names = models.SPECS[model].input_names
    return {k: v for k, v in sigma.items() if k in names}


def _fly_case(case: dict) -> dict:
    """One Monte Carlo flight (top level, so process pools can pickle it)."""
    angle = case["angle_state"]
    r = fly(case["map"], seed=case["seed"], initial={angle: case["angle_deg"]},
            noise=case["noise"], noise_seed=case["noise_seed"], model=case["model"],
            preset=case["preset"], time_limit=case["time_limit"])
    f = r.flight
    first = f.nodes[0] if f.nodes else None
    gap = np.linalg.norm(f.positions - np.asarray(r.cover.obstacle_map.goal), axis=1)
    near = np.flatnonzero(gap < GOAL_REGION)
    out = {
        f"{angle}_deg": case["angle_deg"],
        "run": case["run"],
        "status": f.status,
        "reason": f.reason,
        "violations": len(f.violations),
        "violations_first_node": sum(v.node == first for v in f.violations),
        "max_violation_m": f.max_violation,
        "time_to_goal_s": f.time_to_goal,
        "goal_region_time_s": float(f.t[near[0]]) if near.size else None,
        "closest_approach_m": float(gap.min()),
    }
    # every 4th sample of the map-frame path: enough for a fan of traces
    for i, axis in enumerate(r.cover.obstacle_map.axes):
        out[axis] = [float(v) for v in f.positions[::4, i]]
    return out


def monte_carlo(map_ref: Any, *, runs: int = 100,
                initial_angles_deg: Sequence[float] | None = None, seed: int = 0,
                noise: Mapping[str, float] | None = None, model: str | None = None,
                preset: str = "thesis", time_limit: float = 60.0, processes: int = 1,
                executor: Any = None, cancel: threading.Event | None = None,
                progress: Callable[[int, int], None] | None = None) -> dict[str, Any]:
    """``runs`` noisy flights per initial body angle; the summary table and every run.

    The graph is the same for all runs (map and ``seed``); runs differ in the initial body
    pitch (θ1(0) planar, θ(0) for the quadrotors) and in the noise seed. Default angles:
    :data:`MONTE_CARLO_ANGLES` / :data:`MONTE_CARLO_ANGLES_3D`; default noise:
    :func:`default_noise`. The summary's ``angle_key`` names the angle column
    (``theta1_deg`` or ``theta_deg``).

    The flights run through ``executor`` (used as given, not shut down); without one,
    ``processes`` > 1 flies them in a pool of that many workers for this batch
    (:func:`.pool.pool_for`), 1 in this process.
    """
    omap = load_map(map_ref)
    veh, model = vehicles_for(omap, model)
    whole_number("runs", runs, 1, 10_000)
    whole_number("processes", processes, 0, 64)  # 0 and 1: in this process
    _check_time_limit(time_limit)  # here, not in a worker: every flight would refuse it
    models.get(model, preset)  # the preset too
    angles = veh.angles if initial_angles_deg is None else initial_angles_deg
    names = models.SPECS[model].input_names
    torques = {n for spec in models.SPECS.values() for n in spec.appendage_inputs}
    # a conventional vehicle has no joint: its entries of a given σ are dropped
    sigma = default_noise(model) if noise is None else {
        k: v for k, v in noise.items() if k in names or k not in torques}
    cases = [{"map": omap.to_dict(), "seed": seed, "angle_state": veh.angle_state,
              "angle_deg": float(a), "run": i, "noise": sigma, "noise_seed": 1000 * j + i,
              "model": model, "preset": preset, "time_limit": time_limit}
             for j, a in enumerate(angles) for i in range(runs)]
    start = time.perf_counter()
    if executor is None and processes > 1:
        with pool_for(processes) as pool:
            results = run_batch(_fly_case, cases, executor=pool, cancel=cancel,
                                progress=progress)
    else:
        results = run_batch(_fly_case, cases, executor=executor, cancel=cancel,
                            progress=progress)
    wall = time.perf_counter() - start
    key = f"{veh.angle_state}_deg"
    return {"map": omap.to_dict(), "dimension": omap.dim, "model": model, "preset": preset,
            "seed": seed, "noise": sigma, "runs_per_angle": runs, "processes": processes,
            "angle_key": key, "wall_time_s": wall, "table": summarize(results, key),
            "runs": results, "complete": len(results) == len(cases)}


_ANGLE_LABEL = {"theta1_deg": "θ1(0) deg", "theta_deg": "θ(0) deg"}


def monte_carlo_table(summary: dict[str, Any]) -> str:
    """The summary as a text table."""
    key = summary.get("angle_key", "theta1_deg")
    head = (f"{_ANGLE_LABEL.get(key, key):>10}{'runs':>6}{'success':>9}{'collision':>10}"
            f"{'timeout':>9}{'violating':>10}{'viol. depth m':>14}{'time to goal s':>15}"
            f"{f'within {GOAL_REGION:g} m':>15}{'after s':>9}")
    lines = [head]
    for r in summary["table"]:
        ttg = "—" if r["time_to_goal_mean_s"] is None else f"{r['time_to_goal_mean_s']:.2f}"
        region = r.get("goal_region_rate")
        t_region = r.get("goal_region_time_mean_s")
        lines.append(f"{r[key]:>10.0f}{r['runs']:>6}{r['success_rate']:>9.0%}"
                     f"{r['collision_rate']:>10.0%}{r['timeout_rate']:>9.0%}"
                     f"{r['violation_rate']:>10.0%}{r['violation_depth_max_m']:>14.3f}{ttg:>15}"
                     f"{'—' if region is None else f'{region:.0%}':>15}"
                     f"{'—' if t_region is None else f'{t_region:.2f}':>9}")
    return "\n".join(lines)
