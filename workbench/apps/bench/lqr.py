"""``workbench bench`` group "lqr": a 20 s LQR run per vehicle against scipy's LSODA on the
same closed loop."""

from __future__ import annotations

import math

import numpy as np
from scipy.integrate import solve_ivp

import models
from models.plant import ODE_ATOL, ODE_RTOL

from ...engine import defaults
from ...engine.closed_loop import setup
from ...engine.scenario import Scenario
from . import Measurements, Log, median_time

LQR_SCENARIOS = {
    # The browser's default scenario flown for 20 s on the nonlinear plant: 5° body tilt,
    # unit step in x, the engine's default weights, for Q2 the browser's (GUI_LQR_WEIGHTS:
    # 0.1 on the appendage; with the thesis' zero weights it leaves its model's range, E15).
    # Not 15°: there the bi-rotor's unweighted appendage swings over the top at t ≈ 2 s,
    # and the figure would time a divergence.
    name: {"initial": {"theta1" if name.startswith("birotor") else "theta": 5.0},
           "reference": {"x": 1.0},
           **({"weights": {"Q": defaults.GUI_LQR_WEIGHTS[name][0],
                           "R": defaults.GUI_LQR_WEIGHTS[name][1]}}
              if name in defaults.GUI_LQR_WEIGHTS else {})}
    for name in models.NAMES
}

def _weights_note(extra: dict) -> str:
    w = extra.get("weights")
    if not w:
        return "default weights"
    return "Q = diag(" + ", ".join(f"{v:g}" for v in w["Q"]) + ")"


def bench_lqr(*, quick: bool = False, log: Log = None) -> Measurements:
    """Real-time factor of a 20 s LQR run per model, and the same closed loop integrated
    the straightforward way: ``scipy.integrate.solve_ivp`` with the same integrator
    (LSODA) and tolerances (rtol 1e-8, atol 1e-9), sampled at the same times.

    ``lqr_speedup_vs_solve_ivp.<model>`` is therefore the cost of the wrapper (odeint's
    compiled driver, list-based right-hand side, chunked divergence checks) against
    solve_ivp's Python stepping loop, not of a different method;
    ``lqr_max_diff_vs_solve_ivp.<model>`` (largest state difference, SI) shows both
    computed the same trajectory.
    """
    from controllers import simulate

    repeats = 2 if quick else 5
    out: Measurements = {}
    duration = 20.0
    for name, extra in LQR_SCENARIOS.items():
        scn = Scenario.from_dict({"model": name, "duration": duration, **extra})
        s = setup(scn)
        ours = median_time(lambda: simulate(s.plant, s.controller, s.x0, duration), repeats)
        res = simulate(s.plant, s.controller, s.x0, duration)
        f, law, sat = s.model.f, s.controller.law, s.plant.saturate_array

        def baseline():
            return solve_ivp(lambda t, x: f(x, sat(law(x))), (0.0, duration), s.x0,
                             method="LSODA", rtol=ODE_RTOL, atol=ODE_ATOL, t_eval=res.t)

        naive = median_time(baseline, max(1, repeats // 2))
        ref = baseline()
        ok = res.status == "ok" and ref.success and ref.y.shape[1] == len(res.t)
        diff = float(np.abs(ref.y.T - res.x).max()) if ok else math.nan
        out[f"lqr_rtf.{name}"] = duration / ours if res.status == "ok" else math.nan
        out[f"lqr_run20s_ms.{name}"] = ours * 1e3 if res.status == "ok" else math.nan
        out[f"lqr_speedup_vs_solve_ivp.{name}"] = naive / ours if ok else math.nan
        out[f"lqr_max_diff_vs_solve_ivp.{name}"] = diff
        if log:
            log(f"LQR 20 s on {name:<20} {ours * 1e3:7.1f} ms  real-time factor "
                f"{duration / ours:7.0f}×  (solve_ivp LSODA, same tolerances: "
                f"{naive * 1e3:7.1f} ms, {naive / ours:4.1f}× slower; max difference "
                f"{diff:.1e})  [{_weights_note(extra)}]"
                + ("" if res.status == "ok" else f"  NOT MEASURED: run {res.status}: "
                   f"{res.reason}"))
    return out


