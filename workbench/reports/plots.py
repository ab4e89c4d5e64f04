"""Plotly figures of responses: states and inputs, several runs overlaid; with the world of a
run (issue 19) its disturbance in a subplot of its own, a moving reference dashed and the
sensor's reading and the estimate beside each state (:func:`world_traces`)."""

from __future__ import annotations

import math
from pathlib import Path
from typing import Sequence

import numpy as np
import plotly.graph_objects as go
from plotly.subplots import make_subplots

from models.spec import FORCE_AXES

PALETTE = ("#1f77b4", "#d62728", "#2ca02c", "#ff7f0e", "#9467bd", "#8c564b", "#e377c2",
           "#7f7f7f", "#bcbd22", "#17becf")


def _label(result) -> str:
    return result.scenario.name or f"{result.model.name} ({result.model.preset})"


def write_result(result, out_dir: str | Path, stem: str = "result") -> list[Path]:
    """Write an engine :class:`~workbench.engine.closed_loop.Result` as ``<stem>.json``
    (:meth:`~workbench.engine.closed_loop.Result.to_json`), ``<stem>.csv`` and a standalone
    ``<stem>.html`` plot (:func:`response_figure`, plotly included) into ``out_dir``
    (created if missing): what ``workbench run --out`` writes. Returns the three paths."""
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    paths = [out / f"{stem}.json", out / f"{stem}.csv", out / f"{stem}.html"]
    paths[0].write_text(result.to_json(indent=1))
    paths[1].write_text(result.to_csv())
    response_figure([result], title=result.scenario.name or result.model.title).write_html(
        paths[2], include_plotlyjs=True, full_html=True)
    return paths


def response_figure(results: Sequence, *, states: Sequence[str] | None = None,
                    inputs: Sequence[str] | None = None, labels: Sequence[str] | None = None,
                    title: str = "", columns: int = 2) -> go.Figure:
    """One subplot per signal; every result drawn in each subplot it has the signal for.

    Angles are shown in degrees. ``states``/``inputs`` default to the union over results
    (positions, angles and inputs; velocities only when asked for).
    """
    labels = list(labels) if labels else [_label(r) for r in results]
    if states is None:
        states = []
        for r in results:
            for n in r.model.state_names:
                rate = n.endswith("_dot") or n in ("vx", "vy", "vz", "p", "q", "r")
                if n not in states and not rate:
                    states.append(n)
    if inputs is None:
        inputs = []
        for r in results:
            inputs += [n for n in r.model.input_names if n not in inputs]
    signals = [("state", n) for n in states] + [("input", n) for n in inputs]
    pushed = disturbance_axes(results)  # the world's subplot, after the signals
    rows = max(1, math.ceil((len(signals) + bool(pushed)) / columns))
    titles = []
    for kind, n in signals:
        model = next(r.model for r in results
                     if n in (r.model.state_names if kind == "state" else r.model.input_names))
        titles.append(f"{n} ({signal_unit(model, kind, n)})")
    if pushed:
        titles.append(DISTURBANCE_TITLE)
    fig = make_subplots(rows=rows, cols=columns, subplot_titles=titles, shared_xaxes=True,
                        vertical_spacing=min(0.08, 0.5 / rows))
    for j, (r, lab) in enumerate(zip(results, labels)):
        color = PALETTE[j % len(PALETTE)]
        for k, (kind, n) in enumerate(signals):
            names = r.model.state_names if kind == "state" else r.model.input_names
            if n not in names:
                continue
            y = r.state(n) if kind == "state" else r.input(n)
            if kind == "state" and r.model.is_angle(n):
                y = np.degrees(y)
            fig.add_trace(go.Scatter(x=r.sim.t, y=y, name=lab, legendgroup=lab,
                                     showlegend=k == 0, line={"color": color, "width": 1.6}),
                          row=k // columns + 1, col=k % columns + 1)
    _add_world(fig, results, labels, states, len(signals), pushed, columns)
    fig.update_layout(title=title, height=max(320, 230 * rows), margin={"t": 70, "l": 50, "r": 20},
                      legend={"orientation": "h", "y": -0.04})
    fig.update_xaxes(title_text="t (s)", row=rows)
    return fig


def signal_unit(model, kind: str, name: str) -> str:
    """Display unit: angles in degrees, everything else SI."""
    if kind == "input":
        return "N" if name in ("F1", "F2", "U1") else "N·m"
    if name in model.spec.rate_states:
        return "deg/s"
    if model.is_angle(name):
        return "deg"
    return "m/s" if name.endswith("_dot") or name in ("vx", "vy", "vz") else "m"


# -- the world of a run (issue 19): disturbance, moving reference, reading, estimate -------------
DISTURBANCE_TITLE = "disturbance (N, N·m)"
WORLD_KINDS = ("reference", "measurement", "estimate")
"""The traces drawn beside a state, in drawing order: r(t) where it moves (dashed), the
sensor's reading (faint) and the estimator's estimate (dotted)."""
_WORLD_LINE = {"reference": {"dash": "dash", "width": 1.2},
               "measurement": {"width": 0.8}, "estimate": {"dash": "dot", "width": 1.8}}
_AXIS_DASH = ("solid", "dash", "dot", "dashdot", "longdash", "longdashdot")


def disturbance_axes(results: Sequence) -> list[str]:
    """The axes on which any of ``results`` was pushed (a nonzero applied wrench,
    ``Result.disturbance_inputs``), in the first pushed result's axis order."""
    out: list[str] = []
    for r in results:
        w = getattr(r, "disturbance_inputs", None)
        if w is None:
            continue
        out += [a for j, a in enumerate(r.model.disturbance_axes)
                if a not in out and np.any(np.asarray(w)[:, j] != 0)]
    return out


def world_traces(result, states: Sequence[str]) -> list[tuple[str, str]]:
    """(kind, state) of the world's traces of one result beside ``states``: kinds of
    :data:`WORLD_KINDS` where the result has them (a reference only where it moves, a
    reading only of a measured state)."""
    return [(kind, n) for n in states if n in result.model.state_names for kind in WORLD_KINDS
            if world_series(result, kind, n) is not None]


def world_series(result, kind: str, name: str) -> np.ndarray | None:
    """One world series of ``result`` in display units (angles in degrees): ``reference``,
    ``measurement`` or ``estimate`` of state ``name``, or ``disturbance`` on axis ``name``
    (N, N·m); None where the result has none (a reference that does not move, a state not
    measured, an axis not pushed)."""
    m = result.model
    if kind == "disturbance":
        w = getattr(result, "disturbance_inputs", None)
        if w is None or name not in m.disturbance_axes:
            return None
        y = np.asarray(w, float)[:, m.disturbance_axes.index(name)]
        return y if np.any(y != 0) else None
    i = m.state_index(name)
    if kind == "reference":
        table = getattr(result, "reference_trajectory", None)
        y = None if table is None else np.asarray(table, float)[:, i]
        if y is None or not np.any(y != result.x_ref[i]):
            return None
    else:
        table = getattr(result.sim, kind, None)
        y = None if table is None else np.asarray(table, float)[:, i]
        if y is None or np.all(np.isnan(y)):
            return None
    return np.degrees(y) if m.is_angle(name) else y


def _add_world(fig: go.Figure, results: Sequence, labels: Sequence[str],
               states: Sequence[str], slot: int, pushed: Sequence[str], columns: int) -> None:
    """The world's traces of every result: beside each state of ``states`` (its subplot's
    row and column as :func:`response_figure` placed it), and the applied disturbance per
    pushed axis in subplot number ``slot``. Each carries ``meta`` = {"world": kind, "name":
    state or axis, "run": index of its result}, so that a figure's data can be replaced
    from another run of the same layout."""
    for j, (r, lab) in enumerate(zip(results, labels)):
        color = PALETTE[j % len(PALETTE)]
        shown: set[str] = set()
        for kind, n in world_traces(r, states):
            k = list(states).index(n)
            fig.add_trace(go.Scatter(
                x=r.sim.t, y=world_series(r, kind, n), name=f"{lab}: {kind}",
                legendgroup=lab, showlegend=kind not in shown, opacity=0.45
                if kind == "measurement" else 1.0, line={"color": color, **_WORLD_LINE[kind]},
                meta={"world": kind, "name": n, "run": j}),
                row=k // columns + 1, col=k % columns + 1)
            shown.add(kind)
        for a in pushed:
            y = world_series(r, "disturbance", a)
            if y is None:
                continue
            axis_dash = _AXIS_DASH[r.model.disturbance_axes.index(a) % len(_AXIS_DASH)]
            unit = "N" if a in FORCE_AXES else "N·m"
            fig.add_trace(go.Scatter(
                x=r.sim.t, y=y, name=f"{lab}: disturbance {a} ({unit})", legendgroup=lab,
                line={"color": color, "width": 1.4, "dash": axis_dash},
                meta={"world": "disturbance", "name": a, "run": j}),
                row=slot // columns + 1, col=slot % columns + 1)
