"""Graph search over the cover — edges, cost (5.6) and Dijkstra (thesis-notes §14.3).

Two nodes are joined when their interiors overlap; ``A`` is the overlap rectangle with centroid
``C_A``. The edge cost is (5.6)::

    J = ‖C_Ni − C_A‖ + ‖C_Nj − C_A‖ + 1 / area(A)

(metres plus 1/m², as in the thesis: large overlaps are cheap). The shortest node sequence is
found with :func:`scipy.sparse.csgraph.dijkstra`.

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

from .cover import Cover
from .maps import EPS, Rect

__all__ = ["NodeGraph", "PathPlan", "build_graph", "edge_cost", "plan_path"]

STATUSES = ("found", "start_not_free", "goal_not_free", "start_not_covered", "goal_not_covered", "unreachable")


def edge_cost(node_i: Rect, node_j: Rect) -> float | None:
    """Cost (5.6) of moving between two nodes, or ``None`` if their interiors do not overlap."""
    a = node_i.intersection(node_j)
    if a is None:
        return None
    c = a.center
    return float(np.linalg.norm(node_i.center - c) + np.linalg.norm(node_j.center - c) + 1.0 / a.area)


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
        ``(E, 4)`` overlap rectangles ``[xmin, xmax, zmin, zmax]`` of those pairs.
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

    def overlap(self, i: int, j: int) -> Rect | None:
        """Overlap rectangle of nodes ``i`` and ``j``, or ``None``."""
        return self.cover.nodes[i].intersection(self.cover.nodes[j])


def build_graph(cover: Cover) -> NodeGraph:
    """Edges between overlapping nodes with the cost (5.6)."""
    b = cover.bounds
    n = len(b)
    xmin = np.maximum(b[:, None, 0], b[None, :, 0])
    xmax = np.minimum(b[:, None, 1], b[None, :, 1])
    zmin = np.maximum(b[:, None, 2], b[None, :, 2])
    zmax = np.minimum(b[:, None, 3], b[None, :, 3])
    mask = np.triu((xmax - xmin > EPS) & (zmax - zmin > EPS), k=1)
    i, j = np.nonzero(mask)
    ov = np.column_stack([xmin[i, j], xmax[i, j], zmin[i, j], zmax[i, j]])
    ca = np.column_stack([(ov[:, 0] + ov[:, 1]) / 2, (ov[:, 2] + ov[:, 3]) / 2])
    cn = np.column_stack([(b[:, 0] + b[:, 1]) / 2, (b[:, 2] + b[:, 3]) / 2])
    area = (ov[:, 1] - ov[:, 0]) * (ov[:, 3] - ov[:, 2])
    cost = np.linalg.norm(cn[i] - ca, axis=1) + np.linalg.norm(cn[j] - ca, axis=1) + 1.0 / area
    mat = csr_matrix((np.concatenate([cost, cost]), (np.concatenate([i, j]), np.concatenate([j, i]))), shape=(n, n))
    return NodeGraph(cover, np.column_stack([i, j]).astype(int).reshape(-1, 2), ov.reshape(-1, 4), cost, mat)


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
        The endpoints ``(x, z)``.
    node_indices
        Node sequence from the start node to the goal node (indices into ``cover.nodes``);
        empty when not found.
    overlaps
        Per consecutive pair the overlap rectangle ``A_{i,i+1}`` (``len(node_indices) − 1``).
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
    start: tuple[float, float]
    goal: tuple[float, float]
    node_indices: tuple[int, ...]
    overlaps: tuple[Rect, ...]
    cost: float
    cover: Cover
    graph: NodeGraph
    grown_nodes: tuple[int, ...] = ()

    def __repr__(self) -> str:
        return f"PathPlan(status={self.status!r}, nodes={list(self.node_indices)}, cost={self.cost:.3f})"

    @property
    def found(self) -> bool:
        """Whether a path exists."""
        return self.status == "found"

    def __bool__(self) -> bool:
        return self.found

    @property
    def nodes(self) -> tuple[Rect, ...]:
        """The path's node rectangles."""
        return tuple(self.cover.nodes[i] for i in self.node_indices)

    @property
    def references(self) -> np.ndarray:
        """``(k − 1, 2)`` centroids ``C_A`` of the overlaps — the tracker's references."""
        return np.array([a.center for a in self.overlaps]).reshape(-1, 2)

    @property
    def polyline(self) -> np.ndarray:
        """start → overlap centroids → goal, ``(k + 1, 2)`` (the planned path of Fig. 6.9); empty if
        not found."""
        if not self.found:
            return np.empty((0, 2))
        return np.vstack([np.asarray(self.start), self.references, np.asarray(self.goal)])

    @property
    def goal_node(self) -> int | None:
        """Index of the last node (the one holding the goal)."""
        return self.node_indices[-1] if self.node_indices else None

    def next(self, node_index: int) -> tuple[int, Rect] | None:
        """``Path.Next`` of Algorithm 2: the node after ``node_index`` on the path and the overlap
        rectangle leading to it; ``None`` for the goal node or a node not on the path."""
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
        x, z = float(q[0]), float(q[1])
        for i in reversed(self.node_indices):
            if self.cover.nodes[i].contains((x, z)):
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


def plan_path(
    cover: Cover,
    *,
    start: Sequence[float] | None = None,
    goal: Sequence[float] | None = None,
    cover_endpoints: bool = True,
) -> PathPlan:
    """Dijkstra over the overlap graph from the node(s) holding ``start`` to the node holding ``goal``.

    Parameters
    ----------
    cover
        From :func:`planner.build_cover`.
    start, goal
        Endpoints ``(x, z)``; default to the map's.
    cover_endpoints
        Grow a node (Algorithm-1 procedure) around an endpoint that lies in free space but
        outside every node; otherwise report it as not covered.

    Returns
    -------
    PathPlan
        ``found`` with the node sequence and overlaps, or a "no path" status; never raises for an
        unreachable or uncovered goal.
    """
    m = cover.obstacle_map
    s = tuple(float(v) for v in (m.start if start is None else start))
    g = tuple(float(v) for v in (m.goal if goal is None else goal))
    grown: list[int] = []

    def fail(status: str, message: str, cov: Cover) -> PathPlan:
        return PathPlan(status, message, s, g, (), (), float("inf"), cov, build_graph(cov), tuple(grown))

    for name, q in (("start", s), ("goal", g)):
        if not m.is_free(q):
            return fail(f"{name}_not_free", f"{name} ({q[0]:g}, {q[1]:g}) is not in free space", cover)
    for name, q in (("start", s), ("goal", g)):
        if not cover.find_nodes(q):
            if not cover_endpoints:
                return fail(f"{name}_not_covered", f"{name} ({q[0]:g}, {q[1]:g}) lies in no node of the cover", cover)
            new, idx = cover.with_grown_node(q)
            if idx is None:
                return fail(f"{name}_not_covered",
                            f"{name} ({q[0]:g}, {q[1]:g}) lies in no node and is too close to an obstacle "
                            "or the workspace edge to grow one", cover)
            cover = new
            grown.append(idx)

    graph = build_graph(cover)
    sources = list(cover.find_nodes(s))
    targets = np.array(cover.find_nodes(g))
    dist, pred, src = dijkstra(graph.matrix, directed=True, indices=sources, return_predecessors=True,
                               min_only=True)
    best = targets[np.argmin(dist[targets])]
    if not np.isfinite(dist[best]):
        return PathPlan("unreachable",
                        f"no chain of overlapping nodes joins the start ({s[0]:g}, {s[1]:g}) to the goal "
                        f"({g[0]:g}, {g[1]:g})", s, g, (), (), float("inf"), cover, graph, tuple(grown))
    path = [int(best)]
    while pred[path[-1]] >= 0:
        path.append(int(pred[path[-1]]))
    path.reverse()
    overlaps = tuple(cover.nodes[a].intersection(cover.nodes[b]) for a, b in zip(path[:-1], path[1:]))
    return PathPlan("found", f"{len(path)} nodes, cost {dist[best]:.4g}", s, g, tuple(path), overlaps,
                    float(dist[best]), cover, graph, tuple(grown))
