"""Plotly figures of responses: states and inputs, several runs overlaid."""

from __future__ import annotations

import math
from pathlib import Path
from typing import Sequence

import numpy as np
import plotly.graph_objects as go
from plotly.subplots import make_subplots

FLAT_FLOORS = {"m": 1e-9, "m/s": 1e-9, "deg": 1e-6, "deg/s": 1e-6, "N": 1e-9, "N·m": 1e-9}
"""Per display unit, the span below which a signal is flat to rounding: a nanometre (and
nm/s), a micro-degree (and µdeg/s), a nanonewton (and nN·m). A quadrotor flying a step in
x keeps y, ψ, U2 and U4 at their hover values but for ±1e-16 of floating-point noise, which
plotly's autoscale would blow up into full-height wiggles; spans that small mean nothing
physical (a sensor's resolution is orders of magnitude coarser)."""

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
    (positions, angles and inputs; velocities only when asked for). A subplot whose traces
    together span less than the floor of its unit (:data:`FLAT_FLOORS`) is drawn flat at
    their value (:func:`flat_level`), not as floating-point noise blown up.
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
    rows = max(1, math.ceil(len(signals) / columns))
    titles, levels = [], []
    for kind, n in signals:
        having = [r for r in results
                  if n in (r.model.state_names if kind == "state" else r.model.input_names)]
        model = having[0].model
        titles.append(f"{n} ({signal_unit(model, kind, n)})")
        levels.append(flat_level([signal_values(r, kind, n) for r in having],
                                 flat_floor(model, kind, n)))
    fig = make_subplots(rows=rows, cols=columns, subplot_titles=titles, shared_xaxes=True,
                        vertical_spacing=min(0.08, 0.5 / rows))
    for j, (r, lab) in enumerate(zip(results, labels)):
        color = PALETTE[j % len(PALETTE)]
        for k, (kind, n) in enumerate(signals):
            names = r.model.state_names if kind == "state" else r.model.input_names
            if n not in names:
                continue
            y = signal_values(r, kind, n)
            if levels[k] is not None:
                y = np.full(len(y), levels[k])  # flat to rounding: drawn flat at its value
            fig.add_trace(go.Scatter(x=r.sim.t, y=y, name=lab, legendgroup=lab,
                                     showlegend=k == 0, line={"color": color, "width": 1.6}),
                          row=k // columns + 1, col=k % columns + 1)
    fig.update_layout(title=title, height=max(320, 230 * rows), margin={"t": 70, "l": 50, "r": 20},
                      legend={"orientation": "h", "y": -0.04})
    fig.update_xaxes(title_text="t (s)", row=rows)
    return fig


def signal_values(result, kind: str, name: str) -> np.ndarray:
    """A state (angles in degrees) or an input of ``result`` as the plots show it."""
    y = result.state(name) if kind == "state" else result.input(name)
    if kind == "state" and result.model.is_angle(name):
        y = np.degrees(y)
    return np.asarray(y, float)


def flat_floor(model, kind: str, name: str) -> float:
    """The span below which the signal is flat to rounding (:data:`FLAT_FLOORS`, by its
    display unit)."""
    return FLAT_FLOORS[signal_unit(model, kind, name)]


def flat_level(arrays: Sequence[np.ndarray], floor: float) -> float | None:
    """The value to draw a subplot's traces at when all of them together span less than
    ``floor`` (their mean, rounded to ``floor``, so ±6e-17 is drawn at 0); None when they
    span more (drawn as they are) or hold no finite number."""
    finite = [a[np.isfinite(a)] for a in map(np.asarray, arrays)]
    values = np.concatenate(finite) if finite else np.zeros(0)
    if not len(values) or len(values) < sum(len(a) for a in arrays):
        return None  # empty, or a NaN/inf: a diverged run is drawn as it is
    if float(values.max() - values.min()) >= floor:
        return None
    return float(np.round(values.mean() / floor) * floor) + 0.0  # + 0.0: no "-0"


def signal_unit(model, kind: str, name: str) -> str:
    """Display unit: angles in degrees, everything else SI."""
    if kind == "input":
        return "N" if name in ("F1", "F2", "U1") else "N·m"
    if name in model.spec.rate_states:
        return "deg/s"
    if model.is_angle(name):
        return "deg"
    return "m/s" if name.endswith("_dot") or name in ("vx", "vy", "vz") else "m"
