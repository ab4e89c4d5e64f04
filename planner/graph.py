"""Graph search over the cover — edges, cost (5.6) and Dijkstra (thesis-notes §14.3, §14.6).

Two nodes are joined when their interiors overlap; ``A`` is the overlap box (a rectangle on a
planar map) with centroid ``C_A``. The edge cost is (5.6)::

    J = ‖C_Ni − C_A‖ + ‖C_Nj − C_A‖ + 1 / measure(A)

(metres plus 1/m² planar, as in the thesis — large overlaps are cheap; in 3-D the measure is
the overlap's volume, 1/m³). The shortest node sequence is found with
:func:`scipy.sparse.csgraph.dijkstra`. Everything here is the same code for both dimensions.

Choices where the thesis is silent:

* When several nodes hold the start, all of them are Dijkstra sources (``min_only=True``, i.e.
  a virtual source joined to each at zero cost); when several hold the goal, the one reached at
  least cost is the target (a virtual sink). Ties → lowest node index. The cost does not depend
  on where in the first/last node the start/goal lie, exactly as in (5.6).
* An endpoint outside the cover is, by default, given its own node grown by the Algorithm-1
  procedure (as Algorithm 2 does for ``q_curr ∉ B``), appended to the returned plan's cover;
  with ``cover_endpoints=False`` the plan reports ``"start_not_covered"`` / ``"goal_not_covered"``.
* "No path" is a result (``PathPlan.found is False`` with a ``status`` and ``message``), never an
  exception.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np
from scipy.sparse import csr_matrix
from scipy.sparse.csgraph import dijkstra

from .boxes import EPS, AxisBox, overlap_bounds
from .cover import Cover
from .fields import point_text

__all__ = ["NodeGraph", "PathPlan", "build_graph", "edge_cost", "plan_path"]

STATUSES = ("found", "start_not_free", "goal_not_free", "start_not_covered",
            "goal_not_covered", "unreachable")


def edge_cost(node_i: AxisBox, node_j: AxisBox) -> float | None:
    """Cost (5.6) of moving between two nodes, or ``None`` if their interiors do not overlap."""
    a = node_i.intersection(node_j)
    if a is None:
        return None
    c = a.center
    return float(np.linalg.norm(node_i.center - c) + np.linalg.norm(node_j.center - c)
                 + 1.0 / a.measure)


@dataclass(frozen=True, eq=False)
class NodeGraph:
    """Overlap graph of a cover.

    Attributes
    ----------
    cover
        The cover whose nodes are the vertices.
    edges
        ``(E, 2)`` node index pairs ``i < j`` with overlapping interiors.
    overlaps
        ``(E, 2d)`` overlap boxes (interleaved bounds) of those pairs.
    costs
        ``(E,)`` edge costs (5.6).
    matrix
        Symmetric ``n × n`` CSR matrix of the costs (the Dijkstra input).
    """

    cover: Cover
    edges: np.ndarray
    overlaps: np.ndarray
    costs: np.ndarray
    matrix: csr_matrix

    def __repr__(self) -> str:
        return f"NodeGraph(nodes={len(self.cover)}, edges={len(self.edges)})"

    def neighbours(self, i: int) -> tuple[int, ...]:
        """Nodes overlapping node ``i``."""
        row = self.matrix.getrow(i)
        return tuple(int(j) for j in sorted(row.indices))

    def overlap(self, i: int, j: int) -> AxisBox | None:
        """Overlap box of nodes ``i`` and ``j``, or ``None``."""
        return self.cover.nodes[i].intersection(self.cover.nodes[j])


def build_graph(cover: Cover) -> NodeGraph:
    """Edges between overlapping nodes with the cost (5.6)."""
    b = cover.bounds
    n, d = len(b), cover.dim
    lo, hi = overlap_bounds(b, b)
    mask = np.triu(np.all(hi - lo > EPS, axis=2), k=1)
    i, j = np.nonzero(mask)
    ov = np.empty((len(i), 2 * d))
    ov[:, 0::2], ov[:, 1::2] = lo[i, j], hi[i, j]
    ca = (lo[i, j] + hi[i, j]) / 2
    cn = (b[:, 0::2] + b[:, 1::2]) / 2
    measure = np.prod(hi[i, j] - lo[i, j], axis=1)
    cost = (np.linalg.norm(cn[i] - ca, axis=1) + np.linalg.norm(cn[j] - ca, axis=1)
            + 1.0 / measure)
    mat = csr_matrix((np.concatenate([cost, cost]), (np.concatenate([i, j]),
                                                     np.concatenate([j, i]))), shape=(n, n))
    return NodeGraph(cover, np.column_stack([i, j]).astype(int).reshape(-1, 2), ov, cost, mat)


@dataclass(frozen=True, eq=False)
class PathPlan:
    """Result of :func:`plan_path` — a node sequence or a reason why there is none.

    Attributes
    ----------
    status
        ``"found"`` or one of ``"start_not_free"``, ``"goal_not_free"``, ``"start_not_covered"``,
        ``"goal_not_covered"``, ``"unreachable"``.
    message
        Human-readable explanation.
    start, goal
        The endpoints, map coordinates (``(x, z)`` or ``(x, y, z)``).
    node_indices
        Node sequence from the start node to the goal node (indices into ``cover.nodes``);
        empty when not found.
    overlaps
        Per consecutive pair the overlap box ``A_{i,i+1}`` (``len(node_indices) − 1``).
    cost
        Sum of edge costs (5.6); ``inf`` when not found, 0 for a one-node path.
    cover
        The cover searched — the input one, extended by any endpoint nodes grown.
    graph
        The :class:`NodeGraph` searched.
    grown_nodes
        Indices of nodes grown for uncovered endpoints.
    """

    status: str
    message: str
    start: tuple[float, ...]
    goal: tuple[float, ...]
    node_indices: tuple[int, ...]
    overlaps: tuple[AxisBox, ...]
    cost: float
    cover: Cover
    graph: NodeGraph
    grown_nodes: tuple[int, ...] = ()

    def __repr__(self) -> str:
        return (f"PathPlan(status={self.status!r}, nodes={list(self.node_indices)}, "
                f"cost={self.cost:.3f})")

    @property
    def found(self) -> bool:
        """Whether a path exists."""
        return self.status == "found"

    def __bool__(self) -> bool:
        return self.found

    @property
    def nodes(self) -> tuple[AxisBox, ...]:
        """The path's node boxes."""
        return tuple(self.cover.nodes[i] for i in self.node_indices)

    @property
    def references(self) -> np.ndarray:
        """``(k − 1, d)`` centroids ``C_A`` of the overlaps — the tracker's references."""
        return np.array([a.center for a in self.overlaps]).reshape(-1, self.cover.dim)

    @property
    def polyline(self) -> np.ndarray:
        """start → overlap centroids → goal, ``(k + 1, d)`` (the planned path of Fig. 6.9);
        empty if not found."""
        if not self.found:
            return np.empty((0, self.cover.dim))
        return np.vstack([np.asarray(self.start), self.references, np.asarray(self.goal)])

    @property
    def goal_node(self) -> int | None:
        """Index of the last node (the one holding the goal)."""
        return self.node_indices[-1] if self.node_indices else None

    def next(self, node_index: int) -> tuple[int, AxisBox] | None:
        """``Path.Next`` of Algorithm 2: the node after ``node_index`` on the path and the
        overlap box leading to it; ``None`` for the goal node or a node not on the path."""
        try:
            k = self.node_indices.index(node_index)
        except ValueError:
            return None
        if k + 1 >= len(self.node_indices):
            return None
        return self.node_indices[k + 1], self.overlaps[k]

    def locate(self, q: Sequence[float]) -> int | None:
        """The node of the path that holds ``q`` and is furthest along it, or ``None``.

        Use this rather than :meth:`Cover.find_node` to pick ``currentNode`` for ``Path.Next``:
        the start point usually lies in several nodes and Dijkstra's first node need not be the
        deepest one.
        """
        for i in reversed(self.node_indices):
            if self.cover.nodes[i].contains(q):
                return i
        return None

    def to_dict(self) -> dict[str, Any]:
        """JSON-ready summary (without the cover)."""
        return {
            "status": self.status, "message": self.message,
            "start": list(self.start), "goal": list(self.goal),
            "node_indices": list(self.node_indices),
            "nodes": [r.to_list() for r in self.nodes],
            "overlaps": [a.to_list() for a in self.overlaps],
            "references": self.references.tolist(),
            "cost": self.cost if np.isfinite(self.cost) else None,
            "grown_nodes": list(self.grown_nodes),
        }


def _no_path(status: str, message: str, start: tuple[float, ...], goal: tuple[float, ...],
             cover: Cover, grown: list[int], graph: NodeGraph | None = None) -> PathPlan:
    return PathPlan(status, message, start, goal, (), (), float("inf"), cover,
                    graph if graph is not None else build_graph(cover), tuple(grown))


def _cover_endpoint(cover: Cover, name: str, q: tuple[float, ...], cover_endpoints: bool
                    ) -> tuple[Cover, int | None, str | None]:
    """An endpoint outside every node gets its own node (Algorithm-1 procedure), or a
    reason why not: ``(cover, grown index or None, failure message or None)``."""
    if cover.find_nodes(q):
        return cover, None, None
    if not cover_endpoints:
        return cover, None, f"{name} {point_text(q)} lies in no node of the cover"
    new, idx = cover.with_grown_node(q)
    if idx is None:
        return cover, None, (f"{name} {point_text(q)} lies in no node and is too close to an "
                             "obstacle or the workspace edge to grow one")
    return new, idx, None


def plan_path(
    cover: Cover,
    *,
    start: Sequence[float] | None = None,
    goal: Sequence[float] | None = None,
    cover_endpoints: bool = True,
) -> PathPlan:
    """Dijkstra over the overlap graph from the node(s) holding ``start`` to the node holding
    ``goal``.

    Parameters
    ----------
    cover
        From :func:`planner.build_cover`.
    start, goal
        Endpoints, map coordinates; default to the map's.
    cover_endpoints
        Grow a node (Algorithm-1 procedure) around an endpoint that lies in free space but
        outside every node; otherwise report it as not covered.

    Returns
    -------
    PathPlan
        ``found`` with the node sequence and overlaps, or a "no path" status; never raises for
        an unreachable or uncovered goal.
    """
    m = cover.obstacle_map
    s = tuple(float(v) for v in (m.start if start is None else start))
    g = tuple(float(v) for v in (m.goal if goal is None else goal))
    grown: list[int] = []
    for name, q in (("start", s), ("goal", g)):
        if not m.is_free(q):
            return _no_path(f"{name}_not_free", f"{name} {point_text(q)} is not in free space",
                            s, g, cover, grown)
    for name, q in (("start", s), ("goal", g)):
        cover, idx, why = _cover_endpoint(cover, name, q, cover_endpoints)
        if why:
            return _no_path(f"{name}_not_covered", why, s, g, cover, grown)
        if idx is not None:
            grown.append(idx)

    graph = build_graph(cover)
    sources = list(cover.find_nodes(s))
    targets = np.array(cover.find_nodes(g))
    dist, pred, _ = dijkstra(graph.matrix, directed=True, indices=sources,
                             return_predecessors=True, min_only=True)
    best = targets[np.argmin(dist[targets])]
    if not np.isfinite(dist[best]):
        return _no_path("unreachable", f"no chain of overlapping nodes joins the start "
                                       f"{point_text(s)} to the goal {point_text(g)}",
                        s, g, cover, grown, graph)
    path = [int(best)]
    while pred[path[-1]] >= 0:
        path.append(int(pred[path[-1]]))
    path.reverse()
    overlaps = tuple(cover.nodes[a].intersection(cover.nodes[b])
                     for a, b in zip(path[:-1], path[1:]))
    return PathPlan("found", f"{len(path)} nodes, cost {dist[best]:.4g}", s, g, tuple(path),
                    overlaps, float(dist[best]), cover, graph, tuple(grown))
