"""``workbench bench`` group "realism": what turbulence, a noisy sensor and the EKF cost an A-MPC
run, against the same run in still air with perfect state feedback, in the same bench run.

Scenario per appendage vehicle: the A-MPC of the ``mpc`` group (thesis tuning, body pitched by
30°, unit step in x, 10 s), once plain and once in the world of issue 19 — turbulence on the
x force (:data:`TURBULENCE`), measurement noise on every position and angle
(:data:`NOISE`, units of ``[initial]``) and the EKF reading every state. Both are flown by the
engine (``setup`` + ``simulate``, as ``workbench run`` flies them; the plant included), timed
from outside, in :data:`REPEATS` pairs (plain, then realistic) one right after the other; the
overhead is the median over the pairs of each pair's ratio, the EKF's time the median over
every sample. The two runs of a pair share the machine's load of their second, and the
median leaves out the pairs a load spike hit in either run; the ratio of the fastest run of
each kind instead pairs runs from different moments, and swung widely on a busy machine
(thesis-notes R18).

Measurements (``.<model>``):

* ``realism_overhead.ampc`` — wall time of the realistic run over the plain one (goal ≤ 1.5,
  :data:`workbench.apps.bench.GOALS`);
* ``ekf_step_us`` — the EKF's median time per sample (update + predict, µs), beside
  ``realism_ampc_step_ms`` — the A-MPC step it serves in that run (ms);
* ``realism_bound_excess_deg`` / ``realism_bound_excess_m`` — the largest excess beyond the
  vehicle's bounds of the realistic run (``summary.bound_excess_*``: held when 0);
* ``realism_estimate_rms`` / ``realism_measurement_rms`` — the estimate's and the readings'
  position error (m, ``summary.estimate_rms`` and ``summary.measurement_rms``): the filter's
  gain over the raw sensor.
"""

from __future__ import annotations

import math
import statistics
import time
from typing import Any

import numpy as np

from controllers import simulate

from ...engine.closed_loop import _result, setup
from ...engine.scenario import Scenario
from . import Measurements, Log
from .mpc import BENCH_MODELS, SCENARIO

TURBULENCE = {"kind": "turbulence", "axis": "x", "start": 0.0, "duration": 10.0,
              "magnitude": 0.5, "correlation_time": 0.3, "seed": 7}
"""0.5 N RMS on the body along x, correlated over 0.3 s, the whole run."""
NOISE = {"position": 0.01, "angle_deg": 0.5}
"""Measurement noise std: 1 cm on positions, 0.5° on angles (rates exact)."""
DURATION = 10.0
REPEATS = 11
"""(plain, realistic) pairs flown per vehicle: the median of 11 ratios stands while up to 5 pairs
are hit by another process."""


def scenarios(model_name: str) -> tuple[dict[str, Any], dict[str, Any]]:
    """(plain, realistic) scenario data of ``model_name`` (module doc)."""
    pitch = "theta1" if model_name.startswith("birotor") else "theta"
    plain = {"model": model_name, "controller": "ampc", "duration": DURATION,
             "initial": {pitch: SCENARIO["pitch_deg"]}, "reference": {"x": SCENARIO["x_ref"]}}
    import models

    m = models.SPECS[model_name]
    half = len(m.state_names) // 2
    noise: dict[str, Any] = {n: NOISE["angle_deg"] if n in m.angle_states else NOISE["position"]
                             for n in m.state_names[:half]}
    noise["seed"] = 3
    world = {**plain, "disturbances": [dict(TURBULENCE)], "noise": noise,
             "estimator": {"kind": "ekf"}}
    return plain, world


class _Timed:
    """An estimator with its update and predict timed (the bench's view; same numbers)."""

    def __init__(self, inner: Any) -> None:
        self.inner, self.sensor = inner, inner.sensor
        self.sample_time = inner.sample_time
        self.times: list[float] = []
        self._t = 0.0

    def reset(self) -> None:
        self.times.clear()
        self.inner.reset()

    def update(self, y: np.ndarray) -> np.ndarray:
        start = time.perf_counter()
        out = self.inner.update(y)
        self._t = time.perf_counter() - start
        return out

    def predict(self, u: np.ndarray) -> None:
        start = time.perf_counter()
        self.inner.predict(u)
        self.times.append(self._t + time.perf_counter() - start)


def _fly(data: dict[str, Any], timed: bool = False):
    """(wall s, Result, EKF times s or []) of one engine run of ``data``."""
    s = setup(Scenario.from_dict(data))
    est = s.estimator if s.estimator is None or not timed else _Timed(s.estimator)
    start = time.perf_counter()
    sim = simulate(s.plant, s.controller, s.x0, s.scenario.duration,
                   output_dt=s.scenario.output_dt, estimator=est)
    wall = time.perf_counter() - start
    return wall, _result(s, sim, wall), (est.times if isinstance(est, _Timed) else [])


def run(*, quick: bool = False, log: Log = None) -> Measurements:
    """The realism figures of every appendage vehicle (module doc); ``quick``: 1 pair."""
    repeats = 1 if quick else REPEATS
    out: Measurements = {}
    for name in BENCH_MODELS:
        plain, world = scenarios(name)
        walls: dict[str, list[float]] = {"plain": [], "world": []}
        ekf: list[float] = []
        result = None
        for _ in range(repeats):  # in pairs: the two runs of a pair share the machine's load
            w, _, _ = _fly(plain)
            walls["plain"].append(w)
            w, result, times = _fly(world, timed=True)
            walls["world"].append(w)
            ekf.extend(times)
        ok = result is not None and result.status == "ok"
        ratio = statistics.median(b / a for a, b in zip(walls["plain"], walls["world"]))
        s = result.summary
        figures = {
            f"realism_overhead.ampc.{name}": ratio if ok else math.nan,
            f"ekf_step_us.{name}": statistics.median(ekf) * 1e6 if ekf else math.nan,
            f"realism_ampc_step_ms.{name}": result.solver.get("step_ms_median", math.nan),
            f"realism_bound_excess_deg.{name}": s["bound_excess_deg"],
            f"realism_bound_excess_m.{name}": s["bound_excess_m"],
            f"realism_estimate_rms.{name}": s["estimate_rms"],
            f"realism_measurement_rms.{name}": s["measurement_rms"],
        }
        out.update(figures)
        if log:
            log(f"A-MPC 10 s on {name}: plain {statistics.median(walls['plain']):.2f} s, with "
                f"turbulence + noise + EKF {statistics.median(walls['world']):.2f} s (medians of "
                f"{repeats}); {ratio:.2f}× (median of the pairs' ratios; goal ≤ 1.5); EKF "
                f"{figures[f'ekf_step_us.{name}']:.0f} µs a sample beside an A-MPC step of "
                f"{figures[f'realism_ampc_step_ms.{name}']:.2f} ms; bounds exceeded by "
                f"{s['bound_excess_deg']:.2g}° / "
                f"{s['bound_excess_m']:.2g} m; position error: estimate "
                f"{s['estimate_rms'] * 1e3:.1f} mm, readings {s['measurement_rms'] * 1e3:.1f} mm"
                + ("" if ok else f"  NOT MEASURED: run {result.status}: {result.reason}"))
    return out
