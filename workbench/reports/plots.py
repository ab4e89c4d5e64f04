"""Plotly figures of responses: states and inputs, several runs overlaid; with the world of a
run (issue 19) the applied disturbance in subplots of its own, a moving reference dashed and
the sensor's reading and the estimate beside each state (:func:`world_traces`)."""

from __future__ import annotations

import math
from pathlib import Path
from typing import Sequence

import numpy as np
import plotly.graph_objects as go
from plotly.subplots import make_subplots

from models.spec import FORCE_AXES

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
    ``<stem>.html`` plot (:func:`response_figure` with the run's world, plotly included) into
    ``out_dir`` (created if missing): what ``workbench run --out`` writes. Returns the three
    paths."""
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
                    title: str = "", columns: int = 2, disturbances: bool = True) -> go.Figure:
    """One subplot per signal; every result drawn in each subplot it has the signal for.

    Angles are shown in degrees. ``states``/``inputs`` default to the union over results
    (positions, angles and inputs; velocities only when asked for). Beside each state, the
    run's world where it has one (:func:`world_traces`): a reference that moves (dashed),
    the sensor's reading (faint) and the estimate (dotted). With ``disturbances`` (the
    default) the applied disturbance force or torque (a result's ``disturbance_inputs``, N
    or N·m) has a subplot of its own, :func:`disturbance_title`, for every axis on which it
    acts in some result (:func:`disturbance_axes`), after the states and inputs (impulses
    are instantaneous and not drawn). A subplot whose traces together span less than the
    floor of its unit (:data:`FLAT_FLOORS`) is drawn flat at their value
    (:func:`flat_level`), not as floating-point noise blown up; the disturbance's subplots
    too (:func:`drawn_values`). The traces are :func:`figure_traces`, in order; the world's
    carry ``meta`` = {"world": kind, "name": state or axis, "run": index of its result}.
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
    pushed = disturbance_axes(results) if disturbances else []
    subplots = ([("state", n) for n in states] + [("input", n) for n in inputs]
                + [("disturbance", a) for a in pushed])
    rows = max(1, math.ceil(len(subplots) / columns))
    titles = []
    for kind, n in subplots:
        if kind == "disturbance":
            titles.append(disturbance_title(n))
            continue
        model = next(r.model for r in results
                     if n in (r.model.state_names if kind == "state" else r.model.input_names))
        titles.append(f"{n} ({signal_unit(model, kind, n)})")
    fig = make_subplots(rows=rows, cols=columns, subplot_titles=titles, shared_xaxes=True,
                        vertical_spacing=min(0.08, 0.5 / rows))
    traces = figure_traces(results, states, inputs, pushed)
    shown: set[tuple[int, str]] = set()  # a world kind's legend entry once per run
    for (j, kind, n), y in zip(traces, drawn_values(results, traces)):
        r, lab = results[j], labels[j]
        k = subplots.index(_subplot(kind, n))
        line = {"color": PALETTE[j % len(PALETTE)]}
        if kind in ("state", "input"):
            fig.add_trace(go.Scatter(x=r.sim.t, y=y, name=lab, legendgroup=lab,
                                     showlegend=k == 0, line={**line, "width": 1.6}),
                          row=k // columns + 1, col=k % columns + 1)
            continue
        if kind == "disturbance":
            name = f"{lab}: disturbance {n} ({_wrench_unit(n)})"
            showlegend, opacity, style = True, 1.0, {"width": 1.4}
        else:  # beside a state
            name, showlegend = f"{lab}: {kind}", (j, kind) not in shown
            opacity, style = (0.45 if kind == "measurement" else 1.0), _WORLD_LINE[kind]
            shown.add((j, kind))
        fig.add_trace(go.Scatter(x=r.sim.t, y=y, name=name, legendgroup=lab,
                                 showlegend=showlegend, opacity=opacity,
                                 line={**line, **style},
                                 meta={"world": kind, "name": n, "run": j}),
                      row=k // columns + 1, col=k % columns + 1)
    fig.update_layout(title=title, height=max(320, 230 * rows), margin={"t": 70, "l": 50, "r": 20},
                      legend={"orientation": "h", "y": -0.04})
    fig.update_xaxes(title_text="t (s)", row=rows)
    return fig


def figure_traces(results: Sequence, states: Sequence[str], inputs: Sequence[str],
                  pushed: Sequence[str]) -> list[tuple[int, str, str]]:
    """The traces :func:`response_figure` draws, in its order, as (result index, kind,
    name): each result's states and inputs (kinds ``state``, ``input``), then each result's
    world: its :func:`world_traces` beside ``states`` and its ``disturbance`` on each axis
    of ``pushed`` that pushed it. What a figure's data are replaced from by a run of the same
    layout (:func:`drawn_values` of these)."""
    out = [(j, kind, n) for j, r in enumerate(results)
           for kind, names in (("state", states), ("input", inputs)) for n in names
           if n in (r.model.state_names if kind == "state" else r.model.input_names)]
    for j, r in enumerate(results):
        out += [(j, kind, n) for kind, n in world_traces(r, states)]
        out += [(j, "disturbance", a) for a in pushed
                if world_series(r, "disturbance", a) is not None]
    return out


def drawn_values(results: Sequence, traces: Sequence[tuple[int, str, str]]
                 ) -> list[np.ndarray]:
    """The y values of ``traces`` ((result index, kind, name), :func:`figure_traces`) as
    drawn: in display units (:func:`series`), and the traces of a subplot (a state with its
    world beside it, an input, a disturbance axis) that together span less than the floor
    of its unit (:func:`flat_floor`) at their common value (:func:`flat_level`)."""
    ys = [series(results[j], kind, n) for j, kind, n in traces]
    subplots: dict[tuple[str, str], list[int]] = {}
    for i, (_, kind, n) in enumerate(traces):
        subplots.setdefault(_subplot(kind, n), []).append(i)
    for (kind, n), at in subplots.items():
        level = flat_level([ys[i] for i in at],
                           flat_floor(results[traces[at[0]][0]].model, kind, n))
        for i in at if level is not None else ():
            ys[i] = np.full(len(ys[i]), level)  # flat to rounding: drawn flat at its value
    return ys


def _subplot(kind: str, name: str) -> tuple[str, str]:
    """The subplot a trace is drawn in: the world's beside their state."""
    return ("state", name) if kind in WORLD_KINDS else (kind, name)


def series(result, kind: str, name: str) -> np.ndarray:
    """One trace of ``result`` in display units: a state or an input
    (:func:`signal_values`) or one of the world's (:func:`world_series`)."""
    if kind in ("state", "input"):
        return signal_values(result, kind, name)
    y = world_series(result, kind, name)
    if y is None:
        raise ValueError(f"{kind} {name!r}: the result has no such series")
    return np.asarray(y, float)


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
    """Display unit: angles in degrees, everything else SI (a disturbance: N along a
    force axis, N·m about a torque axis)."""
    if kind == "disturbance":
        return _wrench_unit(name)
    if kind == "input":
        return "N" if name in ("F1", "F2", "U1") else "N·m"
    if name in model.spec.rate_states:
        return "deg/s"
    if model.is_angle(name):
        return "deg"
    return "m/s" if name.endswith("_dot") or name in ("vx", "vy", "vz") else "m"


# -- the world of a run (issue 19): disturbance, moving reference, reading, estimate -------------
WORLD_KINDS = ("reference", "measurement", "estimate")
"""The traces drawn beside a state, in drawing order: r(t) where it moves (dashed), the
sensor's reading (faint) and the estimator's estimate (dotted)."""
_WORLD_LINE = {"reference": {"dash": "dash", "width": 1.2},
               "measurement": {"width": 0.8}, "estimate": {"dash": "dot", "width": 1.8}}


def _wrench_unit(axis: str) -> str:
    return "N" if axis in FORCE_AXES else "N·m"


def disturbance_title(axis: str) -> str:
    """The title of the disturbance's subplot on ``axis``: ``disturbance x (N)``,
    ``disturbance pitch (N·m)``."""
    return f"disturbance {axis} ({_wrench_unit(axis)})"


def disturbance_axes(results: Sequence) -> list[str]:
    """The axes on which any of ``results`` was pushed (a nonzero applied wrench,
    ``Result.disturbance_inputs``), in the first pushed result's axis order: the
    disturbance subplots of :func:`response_figure`."""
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
