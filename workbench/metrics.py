"""Response metrics, defined explicitly because the thesis does not define them all (E10).

* ``overshoot_pct`` — peak beyond the set point in the direction of the step, in percent
  of the step size |r − y(0)| (python-control's ``step_info`` on the normalized response).
* ``settling_time`` — first time after which the response stays within 2 % of the step
  size around the set point (MATLAB ``stepinfo`` default, which the thesis used).
* ``steady_state_error_pct`` — |y(T) − r| at the end of the run, in percent of the step.
* ``zero_crossing_first`` / ``zero_crossing_last`` — first and last sign change of
  y − r (linearly interpolated). The thesis says "first" but its numbers are the last (E10).
* ``peak_min`` / ``peak_max`` — extreme values (SI; ``_deg`` variants for angles).
* ``cost_integral`` — ∫₀ᵀ (eᵀQe + ūᵀRū) dt with e = x − x_ref, ū = u − u_e (trapezoid);
  ``cost_mean`` = cost_integral / T. Not the thesis' J, which cannot be reproduced (E10).
* ``thrust_effort`` — ∫ Σ |F_i − F_e| dt over the rotor inputs (N·s), and
  ``thrust_effort_sq`` — ∫ Σ (F_i − F_e)² dt (N²·s).
"""

from __future__ import annotations

import math

import control as ct
import numpy as np

SETTLING_BAND = 0.02


def crossings(t: np.ndarray, e: np.ndarray) -> list[float]:
    """Times where e changes sign (linear interpolation between samples)."""
    s = np.sign(e)
    nz = np.nonzero(s)[0]
    out = []
    for a, b in zip(nz[:-1], nz[1:]):
        if s[a] != s[b]:
            if b == a + 1:
                out.append(float(t[a] - e[a] * (t[b] - t[a]) / (e[b] - e[a])))
            else:  # touched zero exactly in between
                out.append(float(t[(a + b) // 2]))
    return out


def step_metrics(t: np.ndarray, y: np.ndarray, r: float) -> dict[str, float | None]:
    """Step-response figures of one signal y(t) towards the set point r."""
    y0 = float(y[0])
    step = r - y0
    cross = crossings(t, y - r)
    out: dict[str, float | None] = {
        "peak_min": float(y.min()),
        "peak_max": float(y.max()),
        "final": float(y[-1]),
        "zero_crossing_first": cross[0] if cross else None,
        "zero_crossing_last": cross[-1] if cross else None,
        "overshoot_pct": None,
        "settling_time": None,
        "steady_state_error_pct": None,
    }
    if abs(step) < 1e-9:
        return out
    normalized = (y - y0) / step
    info = ct.step_info(normalized, t, final_output=1.0, SettlingTimeThreshold=SETTLING_BAND)
    out["overshoot_pct"] = float(info["Overshoot"])
    settled = info["SettlingTime"]
    out["settling_time"] = None if settled is None or not math.isfinite(settled) else float(settled)
    if out["settling_time"] is not None and np.abs(normalized - 1.0)[-1] >= SETTLING_BAND:
        out["settling_time"] = None  # never settled within the run
    out["steady_state_error_pct"] = float(100.0 * abs(y[-1] - r) / abs(step))
    return out


def quadratic_cost(t: np.ndarray, x: np.ndarray, u: np.ndarray, x_ref: np.ndarray,
                   u_e: np.ndarray, Q: np.ndarray, R: np.ndarray) -> tuple[float, float]:
    """(∫ eᵀQe + ūᵀRū dt, its time mean) over the run."""
    e = x - x_ref
    du = u - u_e
    stage = np.einsum("ij,jk,ik->i", e, Q, e) + np.einsum("ij,jk,ik->i", du, R, du)
    total = float(np.trapezoid(stage, t)) if len(t) > 1 else 0.0
    span = float(t[-1] - t[0]) if len(t) > 1 else 0.0
    return total, (total / span if span > 0 else 0.0)


def thrust_effort(t: np.ndarray, u_rotor: np.ndarray, u_e_rotor: np.ndarray) -> tuple[float, float]:
    """(∫ Σ|F − F_e| dt, ∫ Σ(F − F_e)² dt) over the rotor inputs."""
    d = u_rotor - u_e_rotor
    if len(t) < 2:
        return 0.0, 0.0
    return (float(np.trapezoid(np.abs(d).sum(axis=1), t)),
            float(np.trapezoid((d * d).sum(axis=1), t)))
