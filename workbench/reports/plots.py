"""Plotly figures of responses: states and inputs, several runs overlaid."""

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
    response_figure([result], title=result.scenario.name or result.model.title,
                    disturbances=True).write_html(paths[2], include_plotlyjs=True,
                                                  full_html=True)
    return paths


def response_figure(results: Sequence, *, states: Sequence[str] | None = None,
                    inputs: Sequence[str] | None = None, labels: Sequence[str] | None = None,
                    title: str = "", columns: int = 2, disturbances: bool = False) -> go.Figure:
    """One subplot per signal; every result drawn in each subplot it has the signal for.

    Angles are shown in degrees. ``states``/``inputs`` default to the union over results
    (positions, angles and inputs; velocities only when asked for). With ``disturbances``
    the applied disturbance force or torque (a result's ``disturbance_inputs``, N or N·m)
    has a subplot of its own for every axis on which it acts in some result, after the
    states and inputs (impulses are instantaneous and not drawn).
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
    if disturbances:
        signals += [("disturbance", a) for a in acting_axes(results)]
    rows = max(1, math.ceil(len(signals) / columns))
    titles = []
    for kind, n in signals:
        if kind == "disturbance":
            titles.append(f"disturbance {n} ({'N' if n in FORCE_AXES else 'N·m'})")
            continue
        model = next(r.model for r in results
                     if n in (r.model.state_names if kind == "state" else r.model.input_names))
        titles.append(f"{n} ({signal_unit(model, kind, n)})")
    fig = make_subplots(rows=rows, cols=columns, subplot_titles=titles, shared_xaxes=True,
                        vertical_spacing=min(0.08, 0.5 / rows))
    for j, (r, lab) in enumerate(zip(results, labels)):
        color = PALETTE[j % len(PALETTE)]
        for k, (kind, n) in enumerate(signals):
            if kind == "disturbance":
                y = _disturbance(r, n)
                if y is None:
                    continue
            else:
                names = r.model.state_names if kind == "state" else r.model.input_names
                if n not in names:
                    continue
                y = r.state(n) if kind == "state" else r.input(n)
                if kind == "state" and r.model.is_angle(n):
                    y = np.degrees(y)
            fig.add_trace(go.Scatter(x=r.sim.t, y=y, name=lab, legendgroup=lab,
                                     showlegend=k == 0, line={"color": color, "width": 1.6}),
                          row=k // columns + 1, col=k % columns + 1)
    fig.update_layout(title=title, height=max(320, 230 * rows), margin={"t": 70, "l": 50, "r": 20},
                      legend={"orientation": "h", "y": -0.04})
    fig.update_xaxes(title_text="t (s)", row=rows)
    return fig


def _disturbance(result, axis: str) -> np.ndarray | None:
    """The applied disturbance along ``axis`` over ``result.sim.t`` (N, N·m), or None."""
    w = getattr(result, "disturbance_inputs", None)
    axes = result.model.disturbance_axes
    if w is None or axis not in axes:
        return None
    return w[:, axes.index(axis)]


def acting_axes(results: Sequence) -> list[str]:
    """The disturbance axes on which a force or torque acts in some result (in the models'
    axis order): what :func:`response_figure` draws with ``disturbances``."""
    out: list[str] = []
    for r in results:
        for a in r.model.disturbance_axes:
            y = _disturbance(r, a)
            if a not in out and y is not None and np.any(y != 0.0):
                out.append(a)
    return out


def signal_unit(model, kind: str, name: str) -> str:
    """Display unit: angles in degrees, everything else SI."""
    if kind == "input":
        return "N" if name in ("F1", "F2", "U1") else "N·m"
    if name in model.spec.rate_states:
        return "deg/s"
    if model.is_angle(name):
        return "deg"
    return "m/s" if name.endswith("_dot") or name in ("vx", "vy", "vz") else "m"
