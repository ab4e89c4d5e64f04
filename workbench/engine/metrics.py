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

With a reference that moves (``[reference]`` tables or a trajectory) the step figures of the
states whose reference moves (a moving position or angle and its derived rate) are null
(:data:`MOVING_NULL`): there is no step to time, and a settling time against the final value
would time the trajectory, not the controller. Their peaks and final values stay; how well
they follow is ``summary.tracking_rms_m``, and the cost integrates e = x − r(t).

The world's figures (:func:`world_summary`, :func:`disturbance_response`), all RMS over the
output samples of the run (uniform in time):

* ``body_angle_rms_deg`` — the body's attitude: θ1 (planar), √(φ² + θ²) (3-D), degrees;
* ``tracking_rms_m`` — the distance of the position (x, z or x, y, z) from r(t), m;
* per disturbance event (``disturbances`` of the result): ``peak`` by tracked state (the
  positions and angles, the first half of the state) — the largest |e(t) − e(t_s)| over the
  event's window, e = x − r(t) the tracking error (the state itself for a constant reference)
  and t_s the last sample at or before the event's start (an impulse at a sample acts just
  after it); the window runs from the start to the start of the next event that begins after
  this one ends, or the run's end. ``recovery_s`` by state: the time from the event's end
  until |e − e(t_s)| stays within the band max(:data:`RECOVERY_FRACTION` × peak,
  :data:`RECOVERY_FLOOR`) to the window's end; 0 when it is within it at the end already;
  null when it is outside the band at the window's end, or the event does not end before
  the run does (an endless step, turbulence to the end). ``band`` records the band used;
* ``disturbance_peak_m`` / ``disturbance_peak_deg`` — the largest position / body-angle
  (θ1; φ, θ) peak over the events; ``disturbance_recovery_s`` — the longest recovery over
  the events of the positions and body angles, null if one never recovers (the worst case);
  all null without events (an event that starts after the run counts as none);
* ``estimate_rms`` — the distance of the estimated position from the true one, m (null
  unless a kalman or ekf estimator ran); ``estimate_rms_deg`` — of every estimated angle
  (body and appendage, √Σ over the angles), degrees; ``measurement_rms`` and
  ``measurement_rms_deg`` — the same for the sensor's readings of the measured states (null
  without a sensor, or when no position / angle is measured). These four are taken at the
  controller's sample instants only, where the reading and the estimate are fresh: the
  result's ``measurement`` and ``estimate`` are held between samples (as the input is), and
  a held value against the moving state would count the motion over a sample as error.
"""

from __future__ import annotations

import math
from typing import Any, Sequence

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


# -- the world: references that move, disturbances, sensors -------------------------------
MOVING_NULL = ("overshoot_pct", "settling_time", "steady_state_error_pct",
               "zero_crossing_first", "zero_crossing_last")
"""Step figures that are null for a state whose reference moves (module doc)."""
RECOVERY_FRACTION = 0.1
"""Recovery band: this fraction of the event's peak, …"""
RECOVERY_FLOOR = {"position": 0.01, "angle": math.radians(0.5)}
"""… but at least 1 cm for a position and 0.5° for an angle: a band below what the vehicles
resolve (or below the sensor noise the loop sees) would count ripple as never recovering."""
BODY_ATTITUDE = {True: ("theta1",), False: ("phi", "theta")}
"""The body's attitude angles by ``spec.planar``."""
WORLD_SUMMARY = ("body_angle_rms_deg", "tracking_rms_m", "disturbance_peak_m",
                 "disturbance_peak_deg", "disturbance_recovery_s", "estimate_rms",
                 "estimate_rms_deg", "measurement_rms", "measurement_rms_deg")
"""The keys :func:`world_summary` adds to every result's summary, in order."""


def _tracked(model: Any) -> tuple[list[int], list[int]]:
    """(positions, angles): indices of the first half of the state (the coordinates)."""
    half = model.n_states // 2
    pos = [i for i in range(half) if not model.is_angle(model.state_names[i])]
    ang = [i for i in range(half) if model.is_angle(model.state_names[i])]
    return pos, ang


def _rms_norm(d: np.ndarray) -> float | None:
    """RMS over the rows of the Euclidean norm of the rows of d (m, j); None if j = 0 or
    nothing finite."""
    if d.size == 0 or d.shape[1] == 0:
        return None
    sq = np.sum(d * d, axis=1)
    sq = sq[np.isfinite(sq)]
    return float(np.sqrt(sq.mean())) if sq.size else None


def disturbance_response(model: Any, t: np.ndarray, error: np.ndarray,
                         events: Sequence[Any]) -> list[dict[str, Any]]:
    """Peak and recovery of every disturbance event (module doc).

    Parameters
    ----------
    model : Model
        Names and units of the states.
    t : (m,) array
        Output times, s.
    error : (m, n) array
        Tracking error x − r(t), SI.
    events : sequence of :class:`models.Disturbance`
        The scenario's events, in its order.

    Returns
    -------
    list of dict
        Per event: its settings (``kind``, ``axis``, ``start``, …), ``end`` (s; null for an
        endless step), and ``peak``, ``band``, ``recovery_s`` by tracked state, SI (peaks
        null for an event that starts after the run).
    """
    pos, ang = _tracked(model)
    tracked = sorted(pos + ang)
    names = [model.state_names[i] for i in tracked]
    floor = np.array([RECOVERY_FLOOR["angle" if i in ang else "position"] for i in tracked])
    starts = sorted(e.start for e in events)
    out = []
    for e in events:
        entry: dict[str, Any] = dict(e.as_dict())
        entry["end"] = e.end if math.isfinite(e.end) else None
        later = [s for s in starts if s > e.end]
        window_end = min(later[0] if later else t[-1], t[-1])
        if e.start > t[-1]:
            entry.update(peak=dict.fromkeys(names), band=dict.fromkeys(names),
                         recovery_s=dict.fromkeys(names))
            out.append(entry)
            continue
        i_s = max(int(np.searchsorted(t, e.start, side="right")) - 1, 0)
        i_w = max(int(np.searchsorted(t, window_end, side="right")) - 1, i_s)
        dev = np.abs(error[i_s:i_w + 1][:, tracked] - error[i_s, tracked])
        peak = np.nan_to_num(dev.max(axis=0), nan=np.inf)
        band = np.maximum(RECOVERY_FRACTION * peak, floor)
        recovery: list[float | None] = []
        i_e = int(np.searchsorted(t, e.end, side="left"))
        for j in range(len(tracked)):
            if not e.end < t[-1] or i_e > i_w:  # no time left to recover in (or endless)
                recovery.append(None)
                continue
            outside = np.nonzero(~(dev[i_e - i_s:, j] <= band[j]))[0]
            if outside.size == 0:
                recovery.append(0.0)
            elif i_e + outside[-1] >= i_w:
                recovery.append(None)  # still outside the band where the window ends
            else:
                recovery.append(float(t[i_e + outside[-1] + 1] - e.end))
        entry["peak"] = {n: float(v) for n, v in zip(names, peak)}
        entry["band"] = {n: float(v) for n, v in zip(names, band)}
        entry["recovery_s"] = dict(zip(names, recovery))
        out.append(entry)
    return out


def world_summary(model: Any, t: np.ndarray, x: np.ndarray, target: np.ndarray,
                  events: list[dict[str, Any]], measurement: np.ndarray | None,
                  estimate: np.ndarray | None, sample_rows: slice = slice(None)
                  ) -> dict[str, float | None]:
    """The summary figures of :data:`WORLD_SUMMARY` (module doc) of one run.

    Parameters
    ----------
    x : (m, n) array
        States at the output times ``t`` (m,), SI.
    target : (n,) or (m, n) array
        The reference: a set point or r(t) at the output times.
    events : list of dict
        :func:`disturbance_response` of the run.
    measurement, estimate : (m, n) arrays or None
        The sensor's readings (NaN where a state is not measured) and the estimate.
    sample_rows : slice
        The rows at the controller's sample instants (the estimate's figures use only these).
    """
    names = model.state_names
    pos, ang = _tracked(model)
    body = [names.index(n) for n in BODY_ATTITUDE[model.spec.planar]]
    body_names = {names[i] for i in body}
    out: dict[str, float | None] = dict.fromkeys(WORLD_SUMMARY)
    rms = _rms_norm(x[:, body])
    out["body_angle_rms_deg"] = None if rms is None else math.degrees(rms)
    out["tracking_rms_m"] = _rms_norm((x - target)[:, pos])
    started = [e for e in events if None not in e["peak"].values()]  # not after the run
    if started:
        pos_names = {names[i] for i in pos}
        peaks_m = [v for e in started for n, v in e["peak"].items() if n in pos_names]
        peaks_a = [v for e in started for n, v in e["peak"].items() if n in body_names]
        rec = [v for e in started for n, v in e["recovery_s"].items()
               if n in pos_names | body_names]
        out["disturbance_peak_m"] = max(peaks_m, default=None)
        out["disturbance_peak_deg"] = math.degrees(max(peaks_a)) if peaks_a else None
        if rec and None not in rec:
            out["disturbance_recovery_s"] = max(rec)
    for key, values in (("estimate", estimate), ("measurement", measurement)):
        if values is None:
            continue
        err = (values - x)[sample_rows]
        seen = [i for i in range(model.n_states) if not np.all(np.isnan(err[:, i]))]
        rms = _rms_norm(err[:, [i for i in pos if i in seen]])
        out[f"{key}_rms"] = rms
        rms = _rms_norm(err[:, [i for i in ang if i in seen]])
        out[f"{key}_rms_deg"] = None if rms is None else math.degrees(rms)
    return out
