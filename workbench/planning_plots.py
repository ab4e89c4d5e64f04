"""Plotly figures of the planner: map, nodes, path, flown trajectory, Monte Carlo fan."""

from __future__ import annotations

from typing import Any

import plotly.graph_objects as go


def _rect_path(r) -> str:
    x0, x1, z0, z1 = r
    return f"M {x0},{z0} L {x1},{z0} L {x1},{z1} L {x0},{z1} Z"


def map_figure(omap: dict[str, Any], *, nodes=(), path=(), title: str = "") -> go.Figure:
    """Obstacles (grey), nodes (translucent), path nodes (orange), start (red), goal (green)."""
    fig = go.Figure()
    shapes = []
    for i, n in enumerate(nodes):
        on_path = i in set(path)
        shapes.append({"type": "path", "path": _rect_path(n),
                       "line": {"width": 1, "color": "#e67e22" if on_path else "#5dade2"},
                       "fillcolor": ("rgba(230,126,34,0.18)" if on_path
                                     else "rgba(93,173,226,0.08)")})
    for ob in omap["obstacles"]:
        if isinstance(ob, dict):
            pts = ob["polygon"]
            shapes.append({"type": "path", "fillcolor": "#555", "line": {"color": "#333"},
                           "path": "M " + " L ".join(f"{x},{z}" for x, z in pts) + " Z"})
        else:
            shapes.append({"type": "path", "path": _rect_path(ob), "fillcolor": "#555",
                           "line": {"color": "#333"}})
    fig.update_layout(shapes=shapes, title=title, height=620,
                      xaxis={"range": omap["bounds"][:2], "title": "x (m)"},
                      yaxis={"range": omap["bounds"][2:], "title": "z (m)", "scaleanchor": "x"})
    fig.add_trace(go.Scatter(x=[omap["start"][0]], y=[omap["start"][1]], mode="markers",
                             marker={"color": "red", "size": 11}, name="start"))
    fig.add_trace(go.Scatter(x=[omap["goal"][0]], y=[omap["goal"][1]], mode="markers",
                             marker={"color": "green", "size": 11}, name="goal"))
    return fig


def flight_figure(result) -> go.Figure:
    """Fig. 6.9: graph, Dijkstra path, overlap centroids and the flown path."""
    d = result.to_dict()
    fig = map_figure(d["map"], nodes=d["nodes"], path=d["path"],
                     title=f"{d['map'].get('name', '')}: {d['status']} "
                           f"({len(d['nodes'])} nodes, {d['violations']['count']} violations)")
    refs = d["references"]
    if refs:
        fig.add_trace(go.Scatter(x=[r[0] for r in refs], y=[r[1] for r in refs], mode="markers",
                                 marker={"color": "blue", "size": 8}, name="overlap centres"))
    tr = d["trajectory"]
    fig.add_trace(go.Scatter(x=tr["x"], y=tr["z"], mode="lines", line={"color": "#1f4e99"},
                             name="flown path"))
    return fig


def monte_carlo_figure(summary: dict[str, Any]) -> go.Figure:
    """Fig. 6.10: every run's path, blue when it reached the goal, red on a collision."""
    fig = map_figure(summary["map"], title="Monte Carlo with input noise")
    colors = {"reached": "rgba(31,119,180,0.35)", "collision": "rgba(214,39,40,0.7)"}
    for r in summary["runs"]:
        fig.add_trace(go.Scatter(x=r["x"], y=r["z"], mode="lines", showlegend=False,
                                 line={"width": 1, "color": colors.get(r["status"],
                                                                      "rgba(127,127,127,0.5)")},
                                 hovertext=f"θ1(0) = {r['theta1_deg']:g}°: {r['status']}"))
    return fig
