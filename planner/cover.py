"""Algorithm 1 of the thesis — the sampling-based rectangular neighbourhood graph (thesis-notes §14.2).

The free space is covered by axis-aligned rectangular *nodes*. Each node is grown around a
random free sample ``q_rand`` that lies outside the current cover ``B``:

1. ``d_min = q_rand − q_obs`` — minimum distance to the obstacles (5.3)–(5.4); the workspace
   boundary is not an obstacle for the radius (thesis-notes §14.2 [R]).
2. *GenerateCircle / GenerateNode*: the largest square inscribed in the circle of radius
   ``‖d_min‖`` — side ``√2·‖d_min‖``, centred at ``q_rand``, axis-aligned — clipped to W.
3. *ExpandNode*: grow first along the axis perpendicular to ``d_min`` (the axis of the smaller
   ``|component|`` of ``d_min``; ties → x first), then along ``d_min``; each side in both senses
   in steps of ``δ`` until contact with an obstacle or the boundary, stepping back one step on
   contact. The contact distance is computed exactly (:meth:`ObstacleMap.clearance`) and snapped
   down to the δ grid, which equals the stepwise result: ``k = ⌊(gap + EPS)/δ⌋`` steps.

Sampling stops after ``m`` consecutive failures (a free sample already in ``B``), the Bayesian
termination (5.5): ``m = ⌈ln(1 − P_c)/ln α − 1⌉`` (α = 0.95, P_c = 0.9 → 44). Samples that fall
in an obstacle are discarded and neither reset nor advance the count. The first node is grown
around ``q_init`` by the same procedure (``G.init``).

Then ``RemoveRedundantNodes``: a node is removed when another kept node overlaps it by more
than 90 % (``area(node ∩ other)/area(node) > 0.9``; a subset has ratio 1), checking the newest
node first so the older of two near-duplicates survives. The init node is only removed when
the overlapping node also holds ``q_init``. ``RemoveSingletons``: nodes whose interior meets no
other node are removed — except the init node, kept so that ``q_init ∈ B`` as Algorithm 2
requires (a singleton init node simply leads to "no path").
"""

from __future__ import annotations

import math
import time
from collections.abc import Sequence
from dataclasses import dataclass, field, replace
from typing import Any

import numpy as np

from models.errors import ConfigError

from .maps import EPS, ObstacleMap, Rect, union_area

__all__ = [
    "MIN_CLEARANCE",
    "SAMPLE_ACCEPTED",
    "SAMPLE_COVERED",
    "SAMPLE_IN_OBSTACLE",
    "Cover",
    "CoverParameters",
    "build_cover",
    "grow_node",
    "required_failures",
]

MIN_CLEARANCE = 1e-6
"""A point closer than this (m) to an obstacle or to the workspace edge cannot seed a node
(the thesis' ``d > 0``, with a margin against degenerate slivers)."""

SAMPLE_ACCEPTED, SAMPLE_IN_OBSTACLE, SAMPLE_COVERED = 0, 1, 2
"""Status codes of :attr:`Cover.sample_status`: new node / rejected (not free) / failure (in B)."""

_BATCH = 256


def required_failures(alpha: float, p_c: float) -> int:
    """Bayesian termination count (5.5): the least integer ``m ≥ ln(1 − P_c)/ln α − 1``.

    Parameters
    ----------
    alpha
        Fraction of ``C_free`` to be covered, in (0, 1).
    p_c
        Probability with which that coverage is guaranteed, in (0, 1).

    Examples
    --------
    >>> required_failures(0.95, 0.9)
    44
    """
    alpha = _unit_interval(alpha, "alpha")
    p_c = _unit_interval(p_c, "p_c")
    bound = math.log(1.0 - p_c) / math.log(alpha) - 1.0
    return max(int(math.ceil(bound - 1e-12)), 1)


def _unit_interval(v: Any, fld: str) -> float:
    if isinstance(v, bool) or not isinstance(v, (int, float, np.floating, np.integer)) or not (0.0 < float(v) < 1.0):
        raise ConfigError(fld, f"must be a number in the open interval (0, 1), got {v!r}")
    return float(v)


@dataclass(frozen=True)
class CoverParameters:
    """Everything that determines a cover, recorded with it.

    Attributes
    ----------
    seed
        Seed of the ``numpy.random.default_rng`` that draws ``q_rand`` uniformly in W.
    alpha, p_c
        Coverage fraction and confidence of the Bayesian termination (5.5).
    required_failures
        ``m`` derived from ``alpha`` and ``p_c``.
    delta
        Expansion step δ (m).
    overlap_threshold
        A node overlapped by more than this fraction of its own area is redundant.
    max_samples
        Safety cap on the number of random samples drawn.
    q_init
        Point of the first node (``G.init``).
    """

    seed: int
    alpha: float
    p_c: float
    required_failures: int
    delta: float
    overlap_threshold: float
    max_samples: int
    q_init: tuple[float, float]

    def to_dict(self) -> dict[str, Any]:
        """JSON-ready form."""
        return {
            "seed": self.seed, "alpha": self.alpha, "p_c": self.p_c,
            "required_failures": self.required_failures, "delta": self.delta,
            "overlap_threshold": self.overlap_threshold, "max_samples": self.max_samples,
            "q_init": list(self.q_init),
        }


# --------------------------------------------------------------------------------------------
# One node
# --------------------------------------------------------------------------------------------


def _initial_square(obstacle_map: ObstacleMap, q: np.ndarray) -> tuple[np.ndarray, np.ndarray] | None:
    W = obstacle_map.bounds
    if not (W[0] + MIN_CLEARANCE < q[0] < W[1] - MIN_CLEARANCE and W[2] + MIN_CLEARANCE < q[1] < W[3] - MIN_CLEARANCE):
        return None
    d_vec, d = obstacle_map.distance(q)
    if not d > MIN_CLEARANCE:
        return None
    if math.isinf(d):  # no obstacles: the circle is unbounded, the square is W itself
        return np.array(W, dtype=float), np.zeros(2)
    h = d / math.sqrt(2.0)  # half side of the inscribed square (side √2·d)
    box = np.array([max(q[0] - h, W[0]), min(q[0] + h, W[1]), max(q[1] - h, W[2]), min(q[1] + h, W[3])])
    return box, d_vec


def _expand(obstacle_map: ObstacleMap, box: np.ndarray, d_vec: np.ndarray, delta: float) -> np.ndarray:
    first = 0 if abs(d_vec[0]) <= abs(d_vec[1]) else 1  # axis ⟂ d_min: the smaller |component|
    for axis in (first, 1 - first):
        # both senses of one axis see the same strip, so their order does not matter
        up = obstacle_map.clearance(box, axis=axis, sense=+1)
        down = obstacle_map.clearance(box, axis=axis, sense=-1)
        box[2 * axis + 1] += delta * math.floor((up + EPS) / delta)
        box[2 * axis] -= delta * math.floor((down + EPS) / delta)
    return box


def _grow(obstacle_map: ObstacleMap, q: np.ndarray, delta: float) -> np.ndarray | None:
    init = _initial_square(obstacle_map, q)
    if init is None:
        return None
    box, d_vec = init
    return _expand(obstacle_map, box, d_vec, delta)


def grow_node(obstacle_map: ObstacleMap, q: Sequence[float], *, delta: float = 0.05) -> Rect | None:
    """Build one node around ``q``: circle, inscribed square, expansion (Algorithm 1 body).

    Also what Algorithm 2 does when the vehicle leaves the cover (``q_curr ∉ B``).

    Parameters
    ----------
    obstacle_map
        The map.
    q
        Point ``(x, z)``.
    delta
        Expansion step δ (m).

    Returns
    -------
    Rect or None
        The node (it contains ``q``), or ``None`` when ``q`` is not free or is within
        :data:`MIN_CLEARANCE` of an obstacle or of the workspace edge (e.g. a collision).
    """
    delta = _positive(delta, "delta")
    box = _grow(obstacle_map, np.asarray(q, dtype=float).reshape(2), delta)
    return None if box is None else Rect(*map(float, box))


def _positive(v: Any, fld: str) -> float:
    if isinstance(v, bool) or not isinstance(v, (int, float, np.floating, np.integer)) or not (
            math.isfinite(float(v)) and float(v) > 0):
        raise ConfigError(fld, f"must be a finite number > 0, got {v!r}")
    return float(v)


# --------------------------------------------------------------------------------------------
# The cover
# --------------------------------------------------------------------------------------------


def _readonly(a: np.ndarray) -> np.ndarray:
    a = np.array(a)
    a.setflags(write=False)
    return a


@dataclass(frozen=True, eq=False)
class Cover:
    """The node set ``B = ∪ Node_i`` produced by :func:`build_cover` (immutable).

    Attributes
    ----------
    obstacle_map
        The map it covers.
    bounds
        ``(n, 4)`` node rectangles ``[xmin, xmax, zmin, zmax]`` (read-only).
    node_samples
        ``(n, 2)`` the point each node was grown around (``q_init``, a ``q_rand`` or a point
        added later with :meth:`with_grown_node`).
    node_kind
        Per node ``"init"``, ``"sample"`` or ``"grown"``.
    init_index
        Index of the init node, or ``None`` if it was removed (only when another node holds
        ``q_init``).
    parameters
        The :class:`CoverParameters` used.
    samples
        ``(N, 2)`` every random sample drawn, in order (the init point is not among them).
    sample_status
        ``(N,)`` :data:`SAMPLE_ACCEPTED` / :data:`SAMPLE_IN_OBSTACLE` / :data:`SAMPLE_COVERED`.
    generated
        ``(g, 4)`` all nodes before removal, in generation order (init first).
    removed_redundant, removed_singletons
        Generation indices (rows of ``generated``) of removed nodes.
    terminated_by
        ``"failures"`` (Bayesian rule met) or ``"max_samples"`` (safety cap hit).
    build_time_s
        Wall time of the graph generation (sampling, expansion, removals), seconds.
    covered_area, free_area, coverage
        Exact union area of the nodes, area of ``W_free`` and their ratio.
    coverage_method
        ``"exact"``: the node union is computed exactly by coordinate compression and the free
        area exactly by a vertical-slab decomposition of the obstacle union (no grid estimate).
    """

    obstacle_map: ObstacleMap
    bounds: np.ndarray
    node_samples: np.ndarray
    node_kind: tuple[str, ...]
    init_index: int | None
    parameters: CoverParameters
    samples: np.ndarray
    sample_status: np.ndarray
    generated: np.ndarray
    removed_redundant: tuple[int, ...]
    removed_singletons: tuple[int, ...]
    terminated_by: str
    build_time_s: float
    covered_area: float
    free_area: float
    coverage: float
    coverage_method: str
    _nodes: tuple[Rect, ...] = field(init=False, repr=False)

    def __post_init__(self) -> None:
        for name in ("bounds", "node_samples", "samples", "sample_status", "generated"):
            object.__setattr__(self, name, _readonly(getattr(self, name)))
        object.__setattr__(self, "_nodes", tuple(Rect(*map(float, b)) for b in self.bounds))

    def __repr__(self) -> str:
        return (f"Cover(map={self.obstacle_map.name!r}, nodes={len(self)}, seed={self.parameters.seed}, "
                f"coverage={self.coverage:.3f}, build_time_s={self.build_time_s:.3f})")

    def __len__(self) -> int:
        return len(self._nodes)

    @property
    def nodes(self) -> tuple[Rect, ...]:
        """The nodes as :class:`Rect` objects."""
        return self._nodes

    @property
    def n_failures_last(self) -> int:
        """Consecutive failures at the end of sampling (= ``m`` when terminated by the rule)."""
        st = self.sample_status
        free = st[st != SAMPLE_IN_OBSTACLE]
        n = 0
        for s in free[::-1]:
            if s != SAMPLE_COVERED:
                break
            n += 1
        return n

    def find_nodes(self, q: Sequence[float]) -> tuple[int, ...]:
        """Indices of all nodes holding the point ``q`` (closed rectangles)."""
        x, z = float(q[0]), float(q[1])
        b = self.bounds
        hit = (b[:, 0] <= x) & (x <= b[:, 1]) & (b[:, 2] <= z) & (z <= b[:, 3])
        return tuple(int(i) for i in np.flatnonzero(hit))

    def find_node(self, q: Sequence[float]) -> int | None:
        """Index of the node holding ``q`` (FindCurrentNode), or ``None`` if ``q ∉ B``.

        When several nodes hold ``q`` the one in which ``q`` is deepest (largest distance to the
        node's edges, so the box constraint is least tight) is returned; ties → lowest index.
        """
        idx = self.find_nodes(q)
        if not idx:
            return None
        b = self.bounds[list(idx)]
        x, z = float(q[0]), float(q[1])
        depth = np.min(np.column_stack([x - b[:, 0], b[:, 1] - x, z - b[:, 2], b[:, 3] - z]), axis=1)
        return idx[int(np.argmax(depth))]

    def contains(self, q: Sequence[float]) -> bool:
        """``q ∈ B``."""
        return bool(self.find_nodes(q))

    def grow_node(self, q: Sequence[float]) -> Rect | None:
        """:func:`grow_node` on this cover's map with its δ."""
        return grow_node(self.obstacle_map, q, delta=self.parameters.delta)

    def with_grown_node(self, q: Sequence[float]) -> tuple["Cover", int | None]:
        """A new cover with a node grown around ``q`` appended (``G.AddNode`` of Algorithm 2).

        Returns
        -------
        (Cover, int or None)
            The extended cover and the new node's index; ``(self, None)`` if no node can be grown
            at ``q`` (not free). No redundancy or singleton removal is applied.
        """
        node = self.grow_node(q)
        if node is None:
            return self, None
        bounds = np.vstack([self.bounds, node.as_array()])
        covered = union_area(bounds)
        new = replace(
            self,
            bounds=bounds,
            node_samples=np.vstack([self.node_samples, np.asarray(q, dtype=float).reshape(1, 2)]),
            node_kind=self.node_kind + ("grown",),
            covered_area=covered,
            coverage=covered / self.free_area if self.free_area > 0 else 0.0,
        )
        return new, len(bounds) - 1

    def to_dict(self) -> dict[str, Any]:
        """JSON-ready record of the cover (map, parameters, nodes, samples, statistics)."""
        return {
            "map": self.obstacle_map.to_dict(),
            "parameters": self.parameters.to_dict(),
            "nodes": self.bounds.tolist(),
            "node_samples": self.node_samples.tolist(),
            "node_kind": list(self.node_kind),
            "init_index": self.init_index,
            "samples": self.samples.tolist(),
            "sample_status": self.sample_status.tolist(),
            "generated": self.generated.tolist(),
            "removed_redundant": list(self.removed_redundant),
            "removed_singletons": list(self.removed_singletons),
            "terminated_by": self.terminated_by,
            "build_time_s": self.build_time_s,
            "covered_area": self.covered_area,
            "free_area": self.free_area,
            "coverage": self.coverage,
            "coverage_method": self.coverage_method,
        }


def _overlap_widths(a: np.ndarray, b: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    ox = np.minimum(a[:, None, 1], b[None, :, 1]) - np.maximum(a[:, None, 0], b[None, :, 0])
    oz = np.minimum(a[:, None, 3], b[None, :, 3]) - np.maximum(a[:, None, 2], b[None, :, 2])
    return ox, oz


def _remove_redundant(nodes: np.ndarray, init: int, q_init: np.ndarray, threshold: float) -> np.ndarray:
    n = len(nodes)
    ox, oz = _overlap_widths(nodes, nodes)
    inter = np.where((ox > EPS) & (oz > EPS), ox * oz, 0.0)
    area = (nodes[:, 1] - nodes[:, 0]) * (nodes[:, 3] - nodes[:, 2])
    ratio = inter / area[:, None]
    np.fill_diagonal(ratio, 0.0)
    holds_init = ((nodes[:, 0] <= q_init[0]) & (q_init[0] <= nodes[:, 1])
                  & (nodes[:, 2] <= q_init[1]) & (q_init[1] <= nodes[:, 3]))
    kept = np.ones(n, dtype=bool)
    for a in range(n - 1, -1, -1):  # newest first: of two near-duplicates the older survives
        cand = kept & (ratio[a] > threshold)
        if a == init:
            cand &= holds_init
        if cand.any():
            kept[a] = False
    return kept


def _singletons(nodes: np.ndarray) -> np.ndarray:
    ox, oz = _overlap_widths(nodes, nodes)
    touch = (ox > EPS) & (oz > EPS)
    np.fill_diagonal(touch, False)
    return ~touch.any(axis=1)


def build_cover(
    obstacle_map: ObstacleMap,
    *,
    seed: int = 0,
    alpha: float = 0.95,
    p_c: float = 0.9,
    delta: float = 0.05,
    q_init: Sequence[float] | None = None,
    overlap_threshold: float = 0.9,
    max_samples: int = 200_000,
) -> Cover:
    """Algorithm 1 (Generate Graph): cover ``W_free`` with rectangular nodes.

    Parameters
    ----------
    obstacle_map
        The map.
    seed
        Seed of ``numpy.random.default_rng``; the cover is a deterministic function of the
        arguments.
    alpha, p_c
        Bayesian termination (5.5); defaults are the thesis' (§6.1.4), giving ``m = 44``.
    delta
        Expansion step δ (m); 0.05 m [R].
    q_init
        Point of the first node; defaults to the map's start.
    overlap_threshold
        Redundancy threshold on ``area(node ∩ other)/area(node)``; 0.9 in the thesis.
    max_samples
        Cap on random samples; reaching it ends sampling with ``terminated_by="max_samples"``.

    Returns
    -------
    Cover

    Raises
    ------
    ConfigError
        For parameters out of range or a ``q_init`` that cannot seed a node.
    """
    if isinstance(seed, bool) or not isinstance(seed, (int, np.integer)) or seed < 0:
        raise ConfigError("seed", f"must be a non-negative integer, got {seed!r}")
    m = required_failures(alpha, p_c)
    delta = _positive(delta, "delta")
    threshold = _unit_interval(overlap_threshold, "overlap_threshold")
    if isinstance(max_samples, bool) or not isinstance(max_samples, (int, np.integer)) or max_samples < 1:
        raise ConfigError("max_samples", f"must be a positive integer, got {max_samples!r}")
    q0 = np.asarray(obstacle_map.start if q_init is None else q_init, dtype=float)
    if q0.shape != (2,) or not np.all(np.isfinite(q0)):
        raise ConfigError("q_init", f"must be a finite point [x, z], got {q_init!r}")
    params = CoverParameters(int(seed), float(alpha), float(p_c), m, delta, threshold, int(max_samples),
                             (float(q0[0]), float(q0[1])))

    t0 = time.perf_counter()
    first = _grow(obstacle_map, q0, delta)
    if first is None:
        raise ConfigError("q_init", f"({q0[0]:g}, {q0[1]:g}) cannot seed a node: it must be free and more than "
                                    f"{MIN_CLEARANCE:g} m from every obstacle and from the workspace edge")
    cap = 64
    nodes = np.empty((cap, 4))
    nodes[0] = first
    seeds = [q0.copy()]
    n = 1
    rng = np.random.default_rng(int(seed))
    W = obstacle_map.bounds
    lo, hi = np.array([W[0], W[2]]), np.array([W[1], W[3]])
    drawn: list[np.ndarray] = []
    status: list[np.ndarray] = []
    failures = 0
    n_drawn = 0
    terminated_by = "failures"
    while failures < m:
        if n_drawn >= max_samples:
            terminated_by = "max_samples"
            break
        batch = rng.uniform(lo, hi, size=(min(_BATCH, max_samples - n_drawn), 2))
        free = obstacle_map.free_mask(batch)
        st = np.full(len(batch), -1, dtype=np.int8)
        used = 0
        for k in range(len(batch)):
            used += 1
            if not free[k]:
                st[k] = SAMPLE_IN_OBSTACLE
                continue
            x, z = batch[k]
            N = nodes[:n]
            if np.any((N[:, 0] <= x) & (x <= N[:, 1]) & (N[:, 2] <= z) & (z <= N[:, 3])):
                st[k] = SAMPLE_COVERED
                failures += 1
                if failures >= m:
                    break
                continue
            box = _grow(obstacle_map, batch[k], delta)
            if box is None:  # within MIN_CLEARANCE of an obstacle: d > 0 not met
                st[k] = SAMPLE_IN_OBSTACLE
                continue
            st[k] = SAMPLE_ACCEPTED
            if n == cap:
                cap *= 2
                nodes = np.vstack([nodes, np.empty((cap - n, 4))])
            nodes[n] = box
            seeds.append(batch[k].copy())
            n += 1
            failures = 0
        n_drawn += used
        drawn.append(batch[:used])
        status.append(st[:used])

    generated = nodes[:n].copy()
    kept = _remove_redundant(generated, 0, q0, threshold)
    removed_redundant = tuple(int(i) for i in np.flatnonzero(~kept))
    idx = np.flatnonzero(kept)
    lonely = _singletons(generated[idx])
    lonely &= idx != 0  # the init node stays so that q_init ∈ B
    removed_singletons = tuple(int(i) for i in idx[lonely])
    idx = idx[~lonely]
    build_time = time.perf_counter() - t0

    final = generated[idx]
    covered = union_area(final)
    free_area = obstacle_map.free_area()
    return Cover(
        obstacle_map=obstacle_map,
        bounds=final,
        node_samples=np.array(seeds)[idx],
        node_kind=tuple("init" if i == 0 else "sample" for i in idx),
        init_index=int(np.flatnonzero(idx == 0)[0]) if idx.size and idx[0] == 0 else None,
        parameters=params,
        samples=np.vstack(drawn) if drawn else np.empty((0, 2)),
        sample_status=np.concatenate(status) if status else np.empty(0, dtype=np.int8),
        generated=generated,
        removed_redundant=removed_redundant,
        removed_singletons=removed_singletons,
        terminated_by=terminated_by,
        build_time_s=build_time,
        covered_area=covered,
        free_area=free_area,
        coverage=covered / free_area if free_area > 0 else 0.0,
        coverage_method="exact",
    )
