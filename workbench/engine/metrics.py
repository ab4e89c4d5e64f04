"""Response metrics, defined explicitly because the thesis does not define them all (E10).

* ``overshoot_pct`` — peak beyond the set point in the direction of the step, in percent
  of the step size |r − y(0)| (python-control's ``step_info`` on the normalized response).
* ``settling_time`` — first time after which the response stays within 2 % of the step
  size around the set point (MATLAB ``stepinfo`` default, which the thesis used; again
  ``step_info``'s); for a signal that starts at its set point (no step), within 2 % of its
  largest deviation.

Both step figures are written out here as ``step_info`` computes them (tests/test_metrics.py
holds them equal): importing python-control loads matplotlib, which judging a run — in every
engine worker — does not need.
* A signal that never leaves the band ±QUIET_BAND (SI units) around its start and its set
  point has no step figures at all: settling time, overshoot, steady-state error and zero
  crossings are None (``—`` in tables, null in JSON). Rounding noise (y, φ, ψ of a
  quadrotor flying an x step stay below 1e-12) is not a response to be timed.
* ``steady_state_error_pct`` — |y(T) − r| at the end of the run, in percent of the step.
* ``zero_crossing_first`` / ``zero_crossing_last`` — first and last sign change of
  y − r (linearly interpolated), counting only changes between excursions beyond 2 % of
  max |y − r|. The thesis says "first" but its numbers are the last (E10).
* ``peak_min`` / ``peak_max`` / ``abs_max`` — extreme values (SI; ``_deg`` variants for
  angles).
* ``cost_integral`` — ∫₀ᵀ (eᵀQe + ūᵀRū) dt with e = x − x_ref, ū = u − u_e (trapezoid);
  ``cost_mean`` = cost_integral / T. Not the thesis' J, which cannot be reproduced (E10).
* ``thrust_effort`` — ∫ Σ |F_i − F_e| dt over the rotor inputs (N·s), and
  ``thrust_effort_sq`` — ∫ Σ (F_i − F_e)² dt (N²·s).
"""

from __future__ import annotations

import numpy as np

SETTLING_BAND = 0.02
QUIET_BAND = 1e-6
"""m, rad, m/s, rad/s: far below anything these vehicles resolve, far above rounding and
the integrator's atol (1e-9). A signal within it of both y(0) and r has not moved."""


def crossings(t: np.ndarray, e: np.ndarray, band: float = 0.0) -> list[float]:
    """Times where e changes sign, linearly interpolated between samples.

    With ``band`` > 0 only sign changes between excursions beyond ±band count, so that
    numerical ripple around zero at the end of a run is not taken for a crossing.
    """
    t = np.asarray(t, float)
    e = np.asarray(e, float)
    a = np.nonzero((e[:-1] == 0.0) | (e[:-1] * e[1:] < 0.0))[0]
    a = a[e[a] != e[a + 1]]
    raw = t[a] - e[a] * (t[a + 1] - t[a]) / (e[a + 1] - e[a])
    if band <= 0.0:
        return raw.tolist()
    big = np.nonzero(np.abs(e) > band)[0]
    flips = np.nonzero(np.sign(e[big[:-1]]) != np.sign(e[big[1:]]))[0]
    out = []
    for i in flips:
        lo, hi = t[big[i]], t[big[i + 1]]
        k = np.searchsorted(raw, lo, side="left")
        if k < len(raw) and raw[k] <= hi:
            out.append(float(raw[k]))
    return out


def step_metrics(t: np.ndarray, y: np.ndarray, r: float) -> dict[str, float | None]:
    """Step-response figures of one signal y(t) towards the set point r."""
    y0 = float(y[0])
    step = r - y0
    e = y - r
    out: dict[str, float | None] = {
        "peak_min": float(y.min()),
        "peak_max": float(y.max()),
        "abs_max": float(np.abs(y).max()),
        "final": float(y[-1]),
        "zero_crossing_first": None,
        "zero_crossing_last": None,
        "overshoot_pct": None,
        "settling_time": None,
        "steady_state_error_pct": None,
    }
    if np.abs(e).max() <= QUIET_BAND and np.abs(y - y0).max() <= QUIET_BAND:
        return out  # never moved: no step, no response to time
    cross = crossings(t, e, band=SETTLING_BAND * float(np.abs(e).max()))
    if cross:
        out["zero_crossing_first"], out["zero_crossing_last"] = cross[0], cross[-1]
    if abs(step) < 1e-9:
        # Regulation with no step: settle to 2 % of the largest deviation instead.
        dev = np.abs(e)
        if dev.max() > 0:
            outside = np.nonzero(dev > SETTLING_BAND * dev.max())[0]
            if outside[-1] + 1 < len(t):
                out["settling_time"] = float(t[outside[-1] + 1])
        return out
    normalized = (y - y0) / step
    out["steady_state_error_pct"] = float(100.0 * abs(y[-1] - r) / abs(step))
    if normalized.max() < 0.9:  # never rose: no 10–90 % rise, no step figures (step_info)
        out["overshoot_pct"] = 0.0
        return out
    beyond = float(normalized.max()) - 1.0
    out["overshoot_pct"] = 100.0 * beyond if beyond > 0 else 0.0
    outside = np.nonzero(np.abs(normalized - 1.0) >= SETTLING_BAND)[0]
    settled = 0 if outside.size == 0 else int(outside[-1]) + 1
    # None: the last sample is still outside the band, the run never settled.
    out["settling_time"] = float(t[settled]) if settled < len(t) else None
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
