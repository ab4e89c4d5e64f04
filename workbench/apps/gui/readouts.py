"""What the results panel shows: the response plot (plotly, sent through viser), the
metrics table with each bound's excess, the weights each run used, the planner's summary
and the design study's heatmap. Pure rendering of results; no controls, no session.
"""

from __future__ import annotations

import math
import statistics
from types import SimpleNamespace
from typing import Any, Sequence

import numpy as np
import plotly.colors as pcolors
import plotly.io as pio

import models

from ...batch import study
from ...engine.closed_loop import EXCEEDED
from ...reports.experiments import fmt
from ...engine.planning import GOAL_REGION
from ...reports.plots import disturbance_axes, drawn_values, figure_traces, response_figure
from .settings.study import study_unit, value_text
from .shared import IdentityCache

PLOT_POINTS = 400
"""Samples per trace sent to the browser: enough for the eye, a fifth of a 10 s run."""
VELOCITIES = ("vx", "vy", "vz", "p", "q", "r")


def default_signals(model_names: Sequence[str]) -> list[str]:
    """Positions, angles and inputs (the plots' default), over all plotted vehicles."""
    out: list[str] = []
    for name in model_names:
        spec = models.SPECS[name]
        for n in (*spec.state_names, *spec.input_names):
            if n not in out and not n.endswith("_dot") and n not in VELOCITIES:
                out.append(n)
    return out


class _Thinned:
    """A result seen through every k-th sample (what ``response_figure`` reads)."""

    def __init__(self, result: Any, max_points: int) -> None:
        n = len(result.sim.t)
        idx = np.arange(0, n, max(1, math.ceil(n / max_points)))
        if n and idx[-1] != n - 1:
            idx = np.append(idx, n - 1)
        self._r, self._idx = result, idx
        self.model, self.scenario = result.model, result.scenario
        self.sim = SimpleNamespace(t=result.sim.t[idx])
        # The world's series (plots.world_series reads them), thinned alike.
        self.x_ref = result.x_ref
        self.reference_trajectory = self._rows(getattr(result, "reference_trajectory", None))
        self.disturbance_inputs = self._rows(getattr(result, "disturbance_inputs", None))
        self.sim.measurement = self._rows(getattr(result.sim, "measurement", None))
        self.sim.estimate = self._rows(getattr(result.sim, "estimate", None))

    def _rows(self, table: Any) -> np.ndarray | None:
        return None if table is None else np.asarray(table)[self._idx]

    def state(self, name: str) -> np.ndarray:
        return self._r.state(name)[self._idx]

    def input(self, name: str) -> np.ndarray:
        return self._r.input(name)[self._idx]


class PreparedFigure:
    """A figure as plotly data: ``{"data": [...], "layout": {...}}`` with numpy arrays.

    viser serialises whatever it is given with ``to_json()``; skipping plotly's object
    validation on every run keeps an update at about 3 ms instead of 30 ms.
    """

    def __init__(self, spec: dict) -> None:
        self.spec = spec

    def to_json(self) -> str:
        return pio.to_json(self.spec, validate=False)

    def to_dict(self) -> dict:
        return self.spec

    @property
    def data(self) -> list[dict]:
        return self.spec["data"]


class SharedFigure(PreparedFigure):
    """A figure serialised once, drawn by any number of plots: the presenter's and its
    followers' (viser asks each plot handle it is given for ``to_json()``). Its traces
    are copies, so the plot that made it may go on replacing its own trace data."""

    def __init__(self, spec: dict) -> None:
        super().__init__({"data": [dict(t) for t in spec["data"]], "layout": spec["layout"]})
        self._json = pio.to_json(self.spec, validate=False)

    def to_json(self) -> str:
        return self._json


_FIGURES = IdentityCache(16)
"""Response figures by the results they show (compared by identity) and their layout key."""


class _NothingYet:
    """A figure viser draws as nothing: an empty JSON string makes the page render a bare
    ``div``. A plot created with a real (even empty) figure calls plotly.js at once, and
    when viser then re-docks the results panel during page load it purges that node while
    plotly.js's draw is still pending, which throws in the page."""

    def to_json(self) -> str:
        return ""


class ResponsePlot:
    """One plotly element; the figure is laid out by :func:`workbench.reports.plots.response_figure`
    when the set of vehicles, signals or the world's traces changes, otherwise only trace
    data are replaced (the world's too: disturbance, moving reference, reading, estimate)."""

    def __init__(self, gui: Any) -> None:
        self.handle = gui.add_plotly(_NothingYet(), aspect=1.0)
        self._key: tuple = ()
        self._spec: dict | None = None
        self._traces: list[tuple[int, str, str]] = []
        self.updates = 0

    @property
    def figure(self) -> PreparedFigure | None:
        """The figure last sent, or None before the first run."""
        return None if self._spec is None else PreparedFigure(self._spec)

    def update(self, results: Sequence[Any], labels: Sequence[str], signals: Sequence[str]
               ) -> None:
        """Draw ``results``; a figure of these very result objects already made (by a
        presenter whose followers draw it too) is sent as it is."""
        states = [n for n in signals if any(n in r.model.state_names for r in results)]
        inputs = [n for n in signals if any(n in r.model.input_names for r in results)
                  and n not in states]
        # The world's traces follow from the results themselves (cached by identity).
        key = (tuple(labels), tuple(r.model.name for r in results), tuple(states),
               tuple(inputs))
        made: list[bool] = []

        def render() -> tuple[SharedFigure, float]:
            made.append(True)
            return self._render(results, labels, states, inputs, key)
        figure, aspect = _FIGURES.get(results, key, render)
        if not made:  # another plot's figure: lay out afresh before changing it in place
            self._spec, self._key = figure.spec, ()
        if self.handle.aspect != aspect:
            self.handle.aspect = aspect
        self.handle.figure = figure  # viser sends its JSON
        self.updates += 1

    def _render(self, results: Sequence[Any], labels: Sequence[str], states: list[str],
                inputs: list[str], key: tuple) -> tuple[SharedFigure, float]:
        """This plot's figure of ``results`` (laid out anew when the vehicles, signals or
        the world's traces change, else only its trace data replaced) and the plot's
        aspect."""
        views = [_Thinned(r, PLOT_POINTS) for r in results]
        pushed = disturbance_axes(views)
        traces = figure_traces(views, states, inputs, pushed)
        layout = (key, tuple(traces))
        aspect = self.handle.aspect
        if layout != self._key or self._spec is None:
            fig = response_figure(views, states=states, inputs=inputs, labels=labels)
            rows = max(1, math.ceil((len(states) + len(inputs) + len(pushed)) / 2))
            fig.update_layout(height=None, margin={"t": 40, "l": 45, "r": 10, "b": 60},
                              uirevision="keep", font={"size": 10}, title=None,
                              legend={"orientation": "h", "y": -0.12 / rows ** 0.5})
            fig.update_annotations(font_size=11)
            aspect = 0.12 + 0.27 * rows  # viser: height = width × aspect
            self._spec, self._key, self._traces = fig.to_plotly_json(), layout, traces
        # in response_figure's order, flat-to-rounding subplots drawn flat at their value
        # (workbench.reports.plots.drawn_values), as the handouts and the CLI draw them
        for trace, (j, _, _), y in zip(self._spec["data"], self._traces,
                                       drawn_values(views, self._traces)):
            trace["x"], trace["y"] = np.asarray(views[j].sim.t, float), y
        return SharedFigure(self._spec), aspect


def metrics_markdown(results: Sequence[Any], labels: Sequence[str], states: Sequence[str]
                     ) -> str:
    """Per vehicle: overshoot, settling time, steady-state error, peak and the excess
    beyond its bound per state (``—``: unbounded), the excess of each bounded input, cost,
    thrust effort and the thrusts' total variation (chattering)."""
    if not results:
        return "*no result yet*"
    return "\n\n".join(_metrics_block(r, label, states) for r, label in zip(results, labels))


def _metrics_block(r: Any, label: str, states: Sequence[str]) -> str:
    m = r.model
    lines = [f"**{label}** — {r.scenario.controller}, {r.status}",
             "", "| state | overshoot % | settling s | ss error % | peak | beyond bound |",
             "|---|---:|---:|---:|---:|---:|"]
    for n in (n for n in states if n in m.state_names):
        d = r.metrics[n]
        deg = "°" if m.is_angle(n) else ""
        peak = d.get("abs_max_deg" if deg else "abs_max")
        lines.append(f"| {n} | {fmt(d['overshoot_pct'], 3)} | {fmt(d['settling_time'], 3)} "
                     f"| {fmt(d['steady_state_error_pct'], 3)} | {fmt(peak, 3)}{deg} "
                     f"| {excess_text(r, n)} |")
    inputs = [f"{n} {excess_text(r, n)}" for n in m.input_names if n in r.violations]
    s = r.summary
    lines += ["", f"cost ∫(eᵀQe + ūᵀRū)dt = **{fmt(s['cost_integral'])}**, "
                  f"thrust effort {fmt(s['thrust_effort'])} N·s, "
                  f"thrust total variation {fmt(s.get('thrust_total_variation'), 3)} N, "
                  f"run {r.wall_time * 1e3:.0f} ms"]
    if inputs:
        lines += ["", f"inputs beyond bounds (N, N·m): {', '.join(inputs)}"]
    world = world_markdown(r)
    if world:
        lines += ["", world]
    return "\n".join(lines)


WORLD_KEYS = ("disturbances", "noise", "estimator", "plant_params")
"""Scenario keys of the world (issue 19): with any of them (or a moving reference) the
metrics add the world's summary line."""


def world_markdown(r: Any) -> str:
    """The world's summary of result ``r`` (thesis-notes R16) — body angle RMS, tracking RMS,
    the disturbance's peak and recovery, the estimate's and the raw reading's RMS error —
    or "" for a run in still air with exact states and a step (the figures then say
    nothing the table does not)."""
    scn = r.scenario
    if not (any(getattr(scn, k, None) for k in WORLD_KEYS)
            or getattr(r, "reference_trajectory", None) is not None):
        return ""
    s = r.summary
    parts = [f"body angle RMS {fmt(s.get('body_angle_rms_deg'), 3)}°",
             f"tracking RMS {fmt(s.get('tracking_rms_m'), 3)} m"]
    if r.disturbances:
        recovery = s.get("disturbance_recovery_s")
        parts.append(f"disturbance peak {fmt(s.get('disturbance_peak_m'), 3)} m, "
                     f"{fmt(s.get('disturbance_peak_deg'), 3)}°, recovery "
                     + ("not within the run" if recovery is None
                        else f"{fmt(recovery, 3)} s"))
    if s.get("estimate_rms") is not None:
        parts.append(f"estimate error RMS {fmt(s['estimate_rms'], 3)} m, "
                     f"{fmt(s.get('estimate_rms_deg'), 3)}°")
    if s.get("measurement_rms") is not None:
        parts.append(f"raw reading error RMS {fmt(s['measurement_rms'], 3)} m, "
                     f"{fmt(s.get('measurement_rms_deg'), 3)}°")
    return "world: " + "; ".join(parts)


def excess_text(r: Any, name: str) -> str:
    """How far a state or input of result ``r`` went beyond its bound (angles in degrees,
    else SI), ``0`` within it, ``—`` when it has none; in bold above
    :data:`workbench.engine.EXCEEDED` (then the GUI message names it too)."""
    v = r.violations.get(name)
    if v is None:
        return "—"
    if v <= EXCEEDED:
        return "0"
    if name in r.model.state_names and r.model.is_angle(name):
        return f"**{fmt(math.degrees(v), 3)}°**"
    return f"**{fmt(v, 3)}**"


def run_weights_markdown(results: Sequence[Any], labels: Sequence[str], run: int) -> str:
    """The weights each shown result was computed with (the sliders' note follows the
    sliders at once; this follows the results), tagged with the session's run count."""
    lines = [f"*run {run}*"]
    for r, label in zip(results, labels):
        q = ", ".join(f"{v:g}" for v in np.diag(r.Q))
        rr = ", ".join(f"{v:g}" for v in np.diag(r.R))
        lines.append(f"{label}: Q = diag({q}), R = diag({rr})")
    return "  \n".join(lines)


_ANGLE_HEADER = {"theta1_deg": "θ1(0) deg", "theta_deg": "θ(0) deg"}


def planner_markdown(ps: Any) -> str:
    """The graph, the path, the last flight and the Monte Carlo table of a
    :class:`~.protocol.PlannerState` (planar or 3-D)."""
    lines = []
    if ps.plan is not None:
        kind = "3-D" if ps.omap is not None and ps.omap.dim == 3 else "planar"
        lines += [f"**graph** ({kind}): {len(ps.cover.bounds)} nodes, coverage "
                  f"{ps.cover.coverage:.0%}; **path**: {ps.plan.status} — {ps.plan.message}"]
    if ps.flight is not None:
        f = ps.flight
        v = f.get("violations", {})
        lines += ["", f"**flight** ({f.get('model', '')}): {f['status']} "
                      f"{f.get('reason') or ''}  ",
                  f"time to goal: {fmt(f.get('time_to_goal_s'))} s, violations: "
                  f"{v.get('count', 0) if isinstance(v, dict) else v}, "
                  f"replans: {f.get('replans', 0)}"]
    if ps.montecarlo is not None:
        mc = ps.montecarlo
        key = mc.get("angle_key", "theta1_deg")
        lines += ["", f"**Monte Carlo** ({mc.get('model', '')})", "",
                  f"| {_ANGLE_HEADER.get(key, key)} | runs | success | collision | timeout "
                  f"| violating | within {GOAL_REGION:g} m |",
                  "|---:|---:|---:|---:|---:|---:|---:|"]
        for r in mc.get("table", []):
            region = r.get("goal_region_rate")
            lines.append(f"| {r.get(key, 0):g} | {r['runs']} | "
                         f"{r['success_rate']:.0%} | {r['collision_rate']:.0%} | "
                         f"{r['timeout_rate']:.0%} | {r['violation_rate']:.0%} | "
                         f"{'—' if region is None else f'{region:.0%}'} |")
    return "\n".join(lines) or "*regenerate the graph to plan*"


# -- the design study ----------------------------------------------------------------------
RATIO_CLIP = study.RATIO_CLIP
"""Colours of the benefit heatmap span at most [0, 2] (white at 1); a cell's text is its
true ratio."""
RATIO_SPAN_MIN = 0.05
"""The colours span at least 1 ± this: a study whose ratios all lie within 3 % of 1 is
pale, not painted as if the appendage changed everything."""
BENEFIT_COLORS = [[i / 10, c] for i, c in enumerate(reversed(pcolors.diverging.RdBu))]
"""Blue (< 1: the appendage helps) – white (1) – red (> 1), written out: the browser's
plotly.js knows no "RdBu_r" (plotly.py resolves that name only for validated figures)."""


class StudyPlot:
    """The design study's heatmap: one plotly element, hidden until a study is drawn; the
    figure is plain plotly data (:class:`PreparedFigure`) of
    :func:`workbench.batch.study.heatmap_data`."""

    def __init__(self, gui: Any) -> None:
        self.handle = gui.add_plotly(_NothingYet(), aspect=0.95,
                                     visible=False)
        self.data: dict | None = None
        """:func:`workbench.batch.study.heatmap_data` of the figure last sent (None: none)."""
        self._spec: dict | None = None
        self.updates = 0

    @property
    def figure(self) -> PreparedFigure | None:
        return None if self._spec is None else PreparedFigure(self._spec)

    def update(self, view: Any, picked: tuple[int, int] | None = None) -> None:
        """Draw ``view`` (a :class:`~.protocol.StudyView`); ``picked`` = (row i, column
        j) of the cell the picker names, outlined."""
        rec = view.record
        self.data = study.heatmap_data(rec.study, rec.rows, view.metric)
        self._spec = study_figure(view, self.data, picked)
        self.handle.figure = PreparedFigure(self._spec)
        if not self.handle.visible:
            self.handle.visible = True
        self.updates += 1

    def clear(self) -> None:
        self.data = self._spec = None
        if self.handle.visible:
            self.handle.visible = False


def _ratio_text(v: float | None, status: str | None, running: bool) -> str:
    if status is None:
        return "…" if running else "—"  # no row yet: pending while the study runs
    return study.cell_text(v, True, status)  # as the sweep's report.html writes it


def study_figure(view: Any, data: dict, picked: tuple[int, int] | None = None) -> dict:
    """The heatmap of ``data`` (:func:`workbench.batch.study.heatmap_data` of ``view``) as plotly
    data: x and y are the study's axes (categories: the values as given), z the benefit
    ratio ours / partner's clipped to [0, :data:`RATIO_CLIP`] and coloured on a span
    symmetric about 1 (blue < 1: the appendage helps; white: a tie), each cell's text its
    ratio or status."""
    rec = view.record
    xa, ya = rec.axes
    ux, uy = study_unit(xa), study_unit(ya)
    z = [[None if v is None else min(v, RATIO_CLIP) for v in line] for line in data["z"]]
    # Symmetric about 1, as wide as the farthest ratio: white stays "a tie", and ratios
    # of 0.97 are still told from 1.0 by colour (the colour bar shows the span).
    span = max([abs(v - 1.0) for line in z for v in line if v is not None]
               + [RATIO_SPAN_MIN])
    text = [[_ratio_text(v, st, view.running) for v, st in zip(line, sts)]
            for line, sts in zip(data["z"], data["status"])]
    trace = {"type": "heatmap", "x": [value_text(v) for v in data["x"]],
             "y": [value_text(v) for v in data["y"]], "z": z, "text": text,
             "texttemplate": "%{text}", "zmin": 1.0 - span, "zmax": 1.0 + span,
             "colorscale": BENEFIT_COLORS, "xgap": 2, "ygap": 2,
             "hovertemplate": f"{xa} = %{{x}} {ux}<br>{ya} = %{{y}} {uy}<br>ours / partner's "
                              "= %{text}<extra></extra>",
             "colorbar": {"title": {"text": "ours / partner's"}, "thickness": 12}}
    shapes = []
    if picked is not None:
        i, j = picked
        shapes.append({"type": "rect", "xref": "x", "yref": "y", "x0": j - 0.5,
                       "x1": j + 0.5, "y0": i - 0.5, "y1": i + 0.5,
                       "line": {"color": "black", "width": 3}})
    layout = {"title": {"text": f"benefit in {view.metric}: ours / partner's (blue < 1: the "
                                f"appendage helps)", "font": {"size": 12}},
              "xaxis": {"title": {"text": f"{xa} ({ux})"}, "type": "category"},
              "yaxis": {"title": {"text": f"{ya} ({uy})"}, "type": "category"},
              "margin": {"t": 50, "l": 60, "r": 10, "b": 50}, "font": {"size": 10},
              "shapes": shapes}
    return {"data": [trace], "layout": layout}


def study_markdown(view: Any) -> str:
    """What a design study is and what it found: vehicle and controller it varied, its
    axes, cells done, runs and time, and how often the appendage helps or hurts in the
    metric shown (ties within :data:`workbench.batch.study.BENEFIT_TIE`)."""
    rec = view.record
    base = rec.base
    done = len(rec.rows)
    state = ("running" if view.running else "complete" if rec.complete
             else "cancelled: the cells done are kept")
    ratios = [r.get(f"benefit.{view.metric}") for r in rec.rows]
    numbers = [float(v) for v in ratios if v is not None]
    tie = study.BENEFIT_TIE
    verdicts = [study.benefit_verdict(v) for v in numbers]
    helps, hurts = verdicts.count("helps"), verdicts.count("hurts")
    median = statistics.median(numbers) if numbers else None
    lines = [f"**Design study** of {models.SPECS[rec.model].title}, "
             f"{base.get('controller', 'lqr')}, {fmt(base.get('duration', 10.0))} s: "
             f"{rec.axes[0]} × {rec.axes[1]}, {done} of {rec.cells} cells ({state})"
             + (f", {rec.runs} runs in {rec.wall_time_s:.1f} s" if rec.runs else ""),
             "", f"benefit in **{view.metric}** (ours / conventional partner's; < 1: the "
                 f"appendage helps): helps in {helps}, hurts in {hurts}, tie (±{tie:.0%}) in "
                 f"{len(numbers) - helps - hurts}"
             + (f", no figure in {done - len(numbers)}" if done > len(numbers) else "")
             + (f"; median {'∞' if math.isinf(median) else f'{median:.3g}'}"
                if median is not None else "")]
    return "\n".join(lines)


def cell_markdown(view: Any, values: dict | None) -> str:
    """One cell's figures: ours, the partner's and the ratio of the metric shown, and both
    runs' statuses (``values``: {axis: value}; None: no cell picked)."""
    if values is None:
        return ""
    rec, m = view.record, view.metric
    where = ", ".join(f"{a} = {value_text(values[a])} {study_unit(a)}" for a in rec.axes)
    row = rec.row(values)
    if row is None:
        return f"*{where}: {'running…' if view.running else 'not run'}*"
    ratio = row.get(f"benefit.{m}")
    verdict = {None: "", "helps": " (the appendage helps)", "hurts": " (the appendage hurts)",
               "tie": " (a tie)"}[study.benefit_verdict(ratio)]
    shown = "—" if ratio is None else "∞" if math.isinf(ratio) else f"{ratio:.3g}"
    return (f"{where}: {m} ours {fmt(row.get(m), 3)}, partner {fmt(row.get(f'partner.{m}'), 3)}"
            f" → **{shown}**{verdict}; runs: {row.get('status')} / "
            f"{row.get('partner.status')}")
