"""Plotly figures of the planner: map, nodes, path, flown trajectory, Monte Carlo fan.

Planar maps are drawn in the x–z plane with shapes; 3-D maps (``len(bounds) == 6``) as a 3-D
scene, z up (the map frame, thesis-notes §14.6): obstacles and nodes as batched box meshes —
one trace for all obstacles, one for the nodes off the path, one for the path's nodes.
"""

from __future__ import annotations

from typing import Any, Sequence

import numpy as np
import plotly.graph_objects as go


def _rect_path(r) -> str:
    x0, x1, z0, z1 = r
    return f"M {x0},{z0} L {x1},{z0} L {x1},{z1} L {x0},{z1} Z"


def _is_3d(omap: dict[str, Any]) -> bool:
    return len(omap["bounds"]) == 6


def map_figure(omap: dict[str, Any], *, nodes=(), path=(), title: str = "") -> go.Figure:
    """Obstacles (grey), nodes (translucent), path nodes (orange), start (red), goal (green)."""
    if _is_3d(omap):
        return _map_figure_3d(omap, nodes=nodes, path=path, title=title)
    fig = go.Figure()
    shapes = []
    on_path = set(path)
    for i, n in enumerate(nodes):
        shapes.append({"type": "path", "path": _rect_path(n),
                       "line": {"width": 1, "color": "#e67e22" if i in on_path else "#5dade2"},
                       "fillcolor": ("rgba(230,126,34,0.18)" if i in on_path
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


# The unit cube's corners and its 12 triangles (two per face), for batched box meshes.
_CORNERS = np.array([[0, 0, 0], [1, 0, 0], [1, 1, 0], [0, 1, 0],
                     [0, 0, 1], [1, 0, 1], [1, 1, 1], [0, 1, 1]], dtype=float)
_TRIANGLES = np.array([[0, 1, 2], [0, 2, 3], [4, 6, 5], [4, 7, 6], [0, 4, 5], [0, 5, 1],
                       [1, 5, 6], [1, 6, 2], [2, 6, 7], [2, 7, 3], [3, 7, 4], [3, 4, 0]])


def box_mesh(boxes: Sequence[Sequence[float]], *, color: str, opacity: float,
             name: str) -> go.Mesh3d:
    """All ``boxes`` ``[xmin, xmax, ymin, ymax, zmin, zmax]`` as one Mesh3d trace."""
    b = np.asarray(boxes, dtype=float).reshape(-1, 6)
    lo, size = b[:, 0::2], b[:, 1::2] - b[:, 0::2]
    verts = (lo[:, None, :] + _CORNERS[None, :, :] * size[:, None, :]).reshape(-1, 3)
    tri = (_TRIANGLES[None, :, :] + 8 * np.arange(len(b))[:, None, None]).reshape(-1, 3)
    return go.Mesh3d(x=verts[:, 0], y=verts[:, 1], z=verts[:, 2], i=tri[:, 0], j=tri[:, 1],
                     k=tri[:, 2], color=color, opacity=opacity, name=name, showlegend=True,
                     flatshading=True, hoverinfo="name")


def _map_figure_3d(omap: dict[str, Any], *, nodes=(), path=(), title: str = "") -> go.Figure:
    fig = go.Figure()
    if omap["obstacles"]:
        fig.add_trace(box_mesh(omap["obstacles"], color="#666", opacity=0.9, name="obstacles"))
    on_path = set(path)
    others = [n for i, n in enumerate(nodes) if i not in on_path]
    if others:
        fig.add_trace(box_mesh(others, color="#5dade2", opacity=0.06, name="nodes"))
    if on_path:
        fig.add_trace(box_mesh([nodes[i] for i in path], color="#e67e22", opacity=0.15,
                               name="path nodes"))
    for key, color in (("start", "red"), ("goal", "green")):
        q = omap[key]
        fig.add_trace(go.Scatter3d(x=[q[0]], y=[q[1]], z=[q[2]], mode="markers", name=key,
                                   marker={"color": color, "size": 6}))
    b = omap["bounds"]
    fig.update_layout(title=title, height=700, scene={
        "xaxis": {"range": b[0:2], "title": "x (m)"},
        "yaxis": {"range": b[2:4], "title": "y (m)"},
        "zaxis": {"range": b[4:6], "title": "z up (m)"},
        "aspectmode": "data"})
    return fig


def flight_figure(result) -> go.Figure:
    """Fig. 6.9: graph, Dijkstra path, overlap centroids and the flown path (map frame)."""
    d = result.to_dict()
    fig = map_figure(d["map"], nodes=d["nodes"], path=d["path"],
                     title=f"{d['map'].get('name', '')} ({d['model']}): {d['status']} "
                           f"({len(d['nodes'])} nodes, {d['violations']['count']} violations)")
    refs, pos = d["references"], d["positions"]
    if _is_3d(d["map"]):
        if refs:
            fig.add_trace(go.Scatter3d(x=[r[0] for r in refs], y=[r[1] for r in refs],
                                       z=[r[2] for r in refs], mode="markers",
                                       marker={"color": "blue", "size": 4},
                                       name="overlap centres"))
        fig.add_trace(go.Scatter3d(x=pos["x"], y=pos["y"], z=pos["z"], mode="lines",
                                   line={"color": "#1f4e99", "width": 5}, name="flown path"))
        return fig
    if refs:
        fig.add_trace(go.Scatter(x=[r[0] for r in refs], y=[r[1] for r in refs], mode="markers",
                                 marker={"color": "blue", "size": 8}, name="overlap centres"))
    fig.add_trace(go.Scatter(x=pos["x"], y=pos["z"], mode="lines", line={"color": "#1f4e99"},
                             name="flown path"))
    return fig


_ANGLE = {"theta1_deg": "θ1", "theta_deg": "θ"}


def monte_carlo_figure(summary: dict[str, Any]) -> go.Figure:
    """Fig. 6.10: every run's path, blue when it reached the goal, red on a collision."""
    fig = map_figure(summary["map"], title=f"Monte Carlo with input noise ({summary['model']})")
    colors = {"reached": "rgba(31,119,180,0.35)", "collision": "rgba(214,39,40,0.7)"}
    key = summary.get("angle_key", "theta1_deg")
    spatial = _is_3d(summary["map"])
    for r in summary["runs"]:
        line = {"width": 2 if spatial else 1,
                "color": colors.get(r["status"], "rgba(127,127,127,0.5)")}
        hover = f"{_ANGLE.get(key, key)}(0) = {r[key]:g}°: {r['status']}"
        if spatial:
            fig.add_trace(go.Scatter3d(x=r["x"], y=r["y"], z=r["z"], mode="lines",
                                       showlegend=False, line=line, hovertext=hover))
        else:
            fig.add_trace(go.Scatter(x=r["x"], y=r["z"], mode="lines", showlegend=False,
                                     line=line, hovertext=hover))
    return fig


class _Flown:
    """A flight as :func:`~workbench.reports.plots.response_figure` reads a run: the model,
    ``sim.t`` and the states and inputs by name."""

    def __init__(self, result) -> None:
        self.model, self.sim = result.model, result.flight

    def state(self, name: str) -> np.ndarray:
        return self.sim.x[:, self.model.state_index(name)]

    def input(self, name: str) -> np.ndarray:
        return self.sim.u[:, self.model.input_index(name)]


def flight_signals_figure(result, signals: Sequence[str], *, title: str = "") -> go.Figure:
    """The states and inputs ``signals`` (names) of a flight over its time, one subplot each
    (angles in degrees), as :func:`~workbench.reports.plots.response_figure` draws a run."""
    from .plots import response_figure

    m = result.model
    return response_figure([_Flown(result)], labels=[f"{m.name} ({m.preset})"],
                           states=[n for n in signals if n in m.state_names],
                           inputs=[n for n in signals if n in m.input_names], title=title)
