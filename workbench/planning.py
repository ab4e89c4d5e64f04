"""The MPC-Graph planner on the engine: maps → cover → Dijkstra → A-MPC flight, and
Monte Carlo batches of flights under input noise (thesis Chapter 5, §6.1.4; thesis-notes §14).

``plan``, ``fly`` and ``monte_carlo`` are what ``workbench plan`` and the GUI call.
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
from models.plant import Plant, divergence_reason
from planner.motion import DEFAULT_NOISE, FlightSettings, InputNoise, flight_dict
from planner.montecarlo import run_batch, summarize

from . import defaults

PLANNER_MODELS = ("birotor_appendage", "birotor")
MONTE_CARLO_ANGLES = (0.0, 15.0, 30.0, 45.0, 60.0)
MAX_MAP_BYTES = 1_000_000


def load_map(ref: str | Path | Mapping[str, Any] | planner.ObstacleMap) -> planner.ObstacleMap:
    """A shipped map by name (``thesis``), a JSON file path, a dict, or a map as is."""
    if isinstance(ref, planner.ObstacleMap):
        return ref
    if isinstance(ref, Mapping):
        return planner.ObstacleMap.from_dict(dict(ref))
    path = Path(ref)
    if path.suffix == ".json" or path.exists():
        if not path.is_file():
            raise ConfigError("map", f"no such map file: {path}")
        if path.stat().st_size > MAX_MAP_BYTES:
            raise ConfigError("map", f"{path} is larger than {MAX_MAP_BYTES} bytes")
        return planner.ObstacleMap.from_json(path)
    return planner.load_map(str(ref))


def plan(map_ref: Any, *, seed: int = 0) -> tuple[planner.Cover, planner.PathPlan]:
    """Algorithm 1 and Dijkstra on a map."""
    omap = load_map(map_ref)
    if isinstance(seed, bool) or not isinstance(seed, int) or seed < 0:
        raise ConfigError("seed", f"must be a whole number ≥ 0, got {seed!r}")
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
                         "noise": None if self.settings.noise is None
                         else dict(self.settings.noise.sigma),
                         "noise_seed": self.settings.noise_seed},
        })
        return out

    def to_json(self, **kw: Any) -> str:
        return json.dumps(self.to_dict(), **kw)


TRACKER_APPENDAGE_WEIGHT = 1.0
"""Output weight on θ2 and θ̇2 (Table 6.4: 0.1). Without a reaction on the body (E2) the
A-MPC otherwise swings the appendage over the top on long flights."""


def tracker(model: models.Model, *, mode: str = "ampc"):
    """The thesis' A-MPC (Table 6.4) set up for tracking (thesis-notes §14.4): the current node's
    bounds are hard x/z constraints, softened with the same exact penalty when noise makes
    them infeasible (counted). One [R] change for flights of tens of metres, recorded in
    the result: appendage output weights of TRACKER_APPENDAGE_WEIGHT; OSQP stops at 400
    iterations so an infeasible QP is detected and softened quickly."""
    from controllers.mpc import THESIS_MPC, thesis_mpc

    weights = list(THESIS_MPC[model.name]["output_weights"])
    for name in model.spec.appendage_states:
        weights[model.state_index(name)] = TRACKER_APPENDAGE_WEIGHT
    return thesis_mpc(model, mode=mode, soften_on_infeasible=True, output_weights=weights,
                      solver_settings={"max_iter": 400})


def _initial_state(model: models.Model, omap: planner.ObstacleMap,
                   initial: Mapping[str, float] | None) -> np.ndarray:
    x0, _ = model.hover()
    x0 = x0.copy()
    x0[model.state_index("x")], x0[model.state_index("z")] = omap.start
    for name, value in (initial or {}).items():
        if name in ("x", "z"):
            raise ConfigError(f"initial.{name}", "the start position comes from the map")
        i = model.state_index(name)
        if not isinstance(value, (int, float)) or not math.isfinite(value):
            raise ConfigError(f"initial.{name}", f"must be a finite number, got {value!r}")
        x0[i] = math.radians(value) if model.is_angle(name) else value
    return x0


def fly(map_ref: Any, *, seed: int = 0, initial: Mapping[str, float] | None = None,
        noise: InputNoise | Mapping[str, float] | None = None, noise_seed: int = 0,
        model: str = "birotor_appendage", preset: str = "thesis",
        time_limit: float = 60.0, cancel: threading.Event | None = None,
        progress: Callable[[float], None] | None = None) -> FlightResult:
    """Plan on a map and fly the plan with A-MPC on the nonlinear plant.

    Parameters
    ----------
    initial
        Initial states other than position, scenario style (angles in degrees), e.g.
        ``{"theta1": 60}``.
    noise
        None (noise-free), an :class:`InputNoise`, or {input: σ} in SI.
    """
    if model not in PLANNER_MODELS:
        raise ConfigError("model", f"the planner flies {', '.join(PLANNER_MODELS)}")
    if not (isinstance(time_limit, (int, float)) and 0 < time_limit <= 3600):
        raise ConfigError("time_limit", f"must be in (0, 3600] s, got {time_limit!r}")
    start = time.perf_counter()
    cover, path = plan(map_ref, seed=seed)
    m = models.get(model, preset)
    lo, hi = defaults.input_bounds(m.name)
    plant = Plant(m, "nonlinear", lo, hi)
    if isinstance(noise, Mapping):
        for k, v in noise.items():
            m.input_index(k)
            if not (isinstance(v, (int, float)) and math.isfinite(v) and v >= 0):
                raise ConfigError(f"noise.{k}", f"σ must be a finite number ≥ 0, got {v!r}")
        noise = InputNoise(dict(noise))
    settings = FlightSettings(time_limit=float(time_limit), noise=noise, noise_seed=noise_seed)
    x0 = _initial_state(m, cover.obstacle_map, initial)
    flight = planner.motion.fly(
        cover, path, plant, tracker(m), x0, state_names=m.state_names,
        input_names=m.input_names, settings=settings, cancel=cancel, progress=progress,
        diverged=lambda x: divergence_reason(m, x))
    return FlightResult(m, cover, flight, seed, time.perf_counter() - start, settings)


def _fly_case(case: dict) -> dict:
    """One Monte Carlo flight (top level, so process pools can pickle it)."""
    r = fly(case["map"], seed=case["seed"], initial={"theta1": case["theta1_deg"]},
            noise=case["noise"], noise_seed=case["noise_seed"], model=case["model"],
            preset=case["preset"], time_limit=case["time_limit"])
    f = r.flight
    first = f.nodes[0] if f.nodes else None
    return {
        "theta1_deg": case["theta1_deg"],
        "run": case["run"],
        "status": f.status,
        "reason": f.reason,
        "violations": len(f.violations),
        "violations_first_node": sum(v.node == first for v in f.violations),
        "max_violation_m": f.max_violation,
        "time_to_goal_s": f.time_to_goal,
        "x": [float(v) for v in f.x[::4, r.model.state_index("x")]],
        "z": [float(v) for v in f.x[::4, r.model.state_index("z")]],
    }


def monte_carlo(map_ref: Any, *, runs: int = 100,
                initial_angles_deg: Sequence[float] = MONTE_CARLO_ANGLES, seed: int = 0,
                noise: Mapping[str, float] | None = None, model: str = "birotor_appendage",
                preset: str = "thesis", time_limit: float = 60.0, processes: int = 1,
                executor: Any = None, cancel: threading.Event | None = None,
                progress: Callable[[int, int], None] | None = None) -> dict[str, Any]:
    """``runs`` noisy flights per initial body angle; the summary table and every run.

    The graph is the same for all runs (map and ``seed``); runs differ in θ1(0) and in the
    noise seed. Default noise: thesis-notes §14.5 (σ = 1.1 N per rotor, 0.1 N·m on τ).
    """
    omap = load_map(map_ref)
    if isinstance(runs, bool) or not isinstance(runs, int) or not 1 <= runs <= 10_000:
        raise ConfigError("runs", f"must be a whole number in [1, 10000], got {runs!r}")
    if isinstance(processes, bool) or not isinstance(processes, int) or not 1 <= processes <= 64:
        raise ConfigError("processes", f"must be a whole number in [1, 64], got {processes!r}")
    sigma = dict(DEFAULT_NOISE.sigma if noise is None else noise)
    if model == "birotor":
        sigma.pop("tau", None)
    cases = [{"map": omap.to_dict(), "seed": seed, "theta1_deg": float(a), "run": i,
              "noise": sigma, "noise_seed": 1000 * j + i, "model": model, "preset": preset,
              "time_limit": time_limit}
             for j, a in enumerate(initial_angles_deg) for i in range(runs)]
    start = time.perf_counter()
    results = run_batch(_fly_case, cases, executor=executor, processes=processes,
                        cancel=cancel, progress=progress)
    wall = time.perf_counter() - start
    return {"map": omap.to_dict(), "model": model, "preset": preset, "seed": seed,
            "noise": sigma, "runs_per_angle": runs, "processes": processes,
            "wall_time_s": wall, "table": summarize(results, "theta1_deg"), "runs": results,
            "complete": len(results) == len(cases)}


def monte_carlo_table(summary: dict[str, Any]) -> str:
    """The summary as a text table."""
    head = (f"{'θ1(0) deg':>10}{'runs':>6}{'success':>9}{'collision':>10}{'timeout':>9}"
            f"{'violating':>10}{'viol. depth m':>14}{'time to goal s':>15}")
    lines = [head]
    for r in summary["table"]:
        ttg = "—" if r["time_to_goal_mean_s"] is None else f"{r['time_to_goal_mean_s']:.2f}"
        lines.append(f"{r['theta1_deg']:>10.0f}{r['runs']:>6}{r['success_rate']:>9.0%}"
                     f"{r['collision_rate']:>10.0%}{r['timeout_rate']:>9.0%}"
                     f"{r['violation_rate']:>10.0%}{r['violation_depth_max_m']:>14.3f}{ttg:>15}")
    return "\n".join(lines)
