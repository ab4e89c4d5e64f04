"""The appendage's benefit: ours / the conventional partner's in one metric, the columns of a
row that hold these ratios, how a ratio is read (helps, tie, hurts) and how a cell shows it.

The partner itself (which vehicle, how a scenario moves onto it) is the engine's rule:
:func:`workbench.engine.scenario.partner_of`.
"""

from __future__ import annotations

import math
from typing import Any, Iterable, Mapping, Sequence

import models

from ...engine.metrics import QUIET_BAND

BENEFIT_STEP = ("settling_time", "overshoot_pct", "steady_state_error_pct")
"""Per-state metrics with a benefit ratio (smaller is better), for the states both vehicles
have."""
BENEFIT_SUMMARY = ("thrust_effort", "thrust_effort_sq", "thrust_total_variation",
                   "body_angle_rms_deg", "disturbance_peak_deg", "disturbance_peak_m",
                   "disturbance_recovery_s", "tracking_rms_m", "estimate_rms")
"""Summary values with a benefit ratio; for every one of them smaller is better (less rotor
work, a steadier body, a smaller excursion under the disturbances, a quicker recovery, a
closer track, a closer estimate). ``cost_integral`` has none: its weights Q, R differ
between the vehicles (the appendage's states and torque are weighted too), so the ratio
would compare different costs. ``measurement_rms`` has none: it is the sensor's noise, the
same for both (thesis-notes R19)."""
BENEFIT_CENSORED = ("settling_time", "disturbance_recovery_s")
"""Times whose None means "never within the run" (never settled, never recovered): a None
loses against a number (:func:`benefit`'s ``censored``)."""
BENEFIT_QUIET = {"body_angle_rms_deg": math.degrees(QUIET_BAND),
                 "disturbance_peak_deg": math.degrees(QUIET_BAND),
                 "disturbance_peak_m": QUIET_BAND, "tracking_rms_m": QUIET_BAND}
"""Below these (their units: degrees, m) a world figure is rounding, not motion (a vertical
gust leaves a bi-rotor's θ1 at 1e-10°, ``metrics.QUIET_BAND``): when both runs stay below,
the ratio of two rounding errors would be noise, so there is none."""
BENEFIT_TIE = 0.01
"""A ratio within 1 % of 1 counts as a tie in the summary (settling times move in steps of
the output sample)."""
RATIO_CLIP = 2.0
"""Heatmap colours of a benefit ratio stop at this (a cell's text is its true ratio)."""


def benefit_verdict(ratio: float | None) -> str | None:
    """A benefit ratio (ours / partner's) read: ``"helps"`` below 1 − :data:`BENEFIT_TIE`,
    ``"hurts"`` above 1 + it, else ``"tie"``; None for no ratio."""
    if ratio is None:
        return None
    return "helps" if ratio < 1 - BENEFIT_TIE else "hurts" if ratio > 1 + BENEFIT_TIE else "tie"


def verdict_share(ratios: Sequence[float], verdict: str, partner: bool) -> float | None:
    """The share of ``ratios`` (benefit ratios) read as ``verdict``; None without a partner
    (the values are then no ratios) or without values."""
    if not ratios or not partner:
        return None
    return sum(benefit_verdict(v) == verdict for v in ratios) / len(ratios)


def shared_states(model_names: Iterable[str]) -> list[str]:
    """The states an appendage vehicle and its conventional partner both have (the states
    with a benefit ratio), over ``model_names`` in order; none for a vehicle without a
    partner."""
    out: list[str] = []
    for name in model_names:
        conventional = models.CONVENTIONAL_OF.get(name)
        if conventional is None:
            continue
        ours = models.SPECS[name].state_names
        out += [s for s in models.SPECS[conventional].state_names
                if s in ours and s not in out]
    return out


def benefit(ours: Any, partner: Any, *, status: tuple[str, str] = ("ok", "ok"),
            censored: bool = False, quiet: float = 0.0) -> float | None:
    """The appendage's benefit in one metric: ours / partner's (smaller is better, so
    < 1 means the appendage helps).

    Parameters
    ----------
    ours, partner : float or None
        The metric of each run (None: the run has no such value).
    status : (str, str)
        The runs' statuses. A run that did not end ``ok`` (diverged, failed, refused) has
        lost: ours not ok and partner ok → inf; partner not ok and ours ok → 0; both not
        ok → None.
    censored : bool
        The metric is a settling time, whose None means "never settled within the run":
        ours None and partner's a number → inf; the reverse → 0; both None → None. For
        other metrics a None on either side gives None (no values to compare).
    quiet : float
        Both |ours| and |partner's| at most this (> 0): None, nothing moved to compare
        (:data:`BENEFIT_QUIET`).

    Returns
    -------
    float or None
        The ratio; 1 when both are 0; inf when only the partner's is 0.
    """
    ok_ours, ok_partner = status[0] == "ok", status[1] == "ok"
    if not (ok_ours and ok_partner):
        if ok_ours:
            return 0.0
        return math.inf if ok_partner else None
    if ours is None or partner is None:
        if not censored or (ours is None and partner is None):
            return None
        return math.inf if ours is None else 0.0
    ours, partner = float(ours), float(partner)
    if not (math.isfinite(ours) and math.isfinite(partner)):
        return None
    if quiet > 0.0 and abs(ours) <= quiet and abs(partner) <= quiet:
        return None
    if partner == 0.0:
        return 1.0 if ours == 0.0 else math.inf
    return ours / partner


def benefits(ours: Mapping[str, Any], partner: Mapping[str, Any], model: str
             ) -> dict[str, float | None]:
    """Every benefit column of a row: ``benefit.<state>.<metric>`` for the states both
    vehicles have and ``benefit.summary.<key>`` (:data:`BENEFIT_STEP`,
    :data:`BENEFIT_SUMMARY`)."""
    status = (ours["status"], partner["status"])
    out: dict[str, float | None] = {}
    ours_metrics, partner_metrics = ours.get("metrics", {}), partner.get("metrics", {})
    for state in shared_states([model]):
        for metric in BENEFIT_STEP:
            out[f"benefit.{state}.{metric}"] = benefit(
                ours_metrics.get(state, {}).get(metric),
                partner_metrics.get(state, {}).get(metric), status=status,
                censored=metric in BENEFIT_CENSORED)
    ours_summary, partner_summary = ours.get("summary", {}), partner.get("summary", {})
    for key in BENEFIT_SUMMARY:
        out[f"benefit.summary.{key}"] = benefit(
            ours_summary.get(key), partner_summary.get(key), status=status,
            censored=key in BENEFIT_CENSORED, quiet=BENEFIT_QUIET.get(key, 0.0))
    return out


def cell_text(v: float | None, ratio: bool, status: str | None = "ok") -> str:
    """A heatmap cell's or table's text: the status of a run that did not end ok, — for
    no value, ∞, or the value (a ratio to 2 decimals)."""
    if status not in ("ok", None):
        return status.replace("diverged", "div.").replace("partner ", "partner<br>")
    if v is None:
        return "—"
    if math.isinf(v):
        return "∞"
    return f"{v:.2f}" if ratio else f"{v:.3g}"
