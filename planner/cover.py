"""Algorithm 1 of the thesis — the sampling-based neighbourhood graph of boxes (thesis-notes
§14.2; in 3-D §14.6).

The free space is covered by axis-aligned *nodes* — rectangles on a planar map, boxes on a
3-D one; the code is the same for both. Each node is grown around a random free sample
``q_rand`` that lies outside the current cover ``B``:

1. ``d_min = q_rand − q_obs`` — minimum distance to the obstacles (5.3)–(5.4); the workspace
   boundary is not an obstacle for the radius (thesis-notes §14.2 [R]).
2. *GenerateCircle / GenerateNode*: the largest square (cube) inscribed in the circle
   (sphere) of radius ``‖d_min‖`` — side ``2‖d_min‖/√d``, centred at ``q_rand``,
   axis-aligned — clipped to W.
3. *ExpandNode*: grow along each axis in turn, the axes most perpendicular to ``d_min`` first
   (increasing ``|component|`` of ``d_min``; ties → the lower axis, x first), so the axis of
   ``d_min`` comes last; each face in both senses in steps of ``δ`` until contact with an
   obstacle or the boundary, stepping back one step on contact. The contact distance is
   computed exactly (:meth:`MapBase.clearance`) and snapped down to the δ grid, which equals
   the stepwise result: ``k = ⌊(gap + EPS)/δ⌋`` steps.

Sampling stops after ``m`` consecutive failures (a free sample already in ``B``), the Bayesian
termination (5.5): ``m = ⌈ln(1 − P_c)/ln α − 1⌉`` (α = 0.95, P_c = 0.9 → 44). Samples that fall
in an obstacle are discarded and neither reset nor advance the count. The first node is grown
around ``q_init`` by the same procedure (``G.init``).

Then ``RemoveRedundantNodes``: a node is removed when another kept node overlaps it by more
than 90 % (``measure(node ∩ other)/measure(node) > 0.9``; a subset has ratio 1), checking the
newest node first so the older of two near-duplicates survives. The init node is only removed
when the overlapping node also holds ``q_init``. ``RemoveSingletons``: nodes whose interior
meets no other node are removed — except the init node, kept so that ``q_init ∈ B`` as
Algorithm 2 requires (a singleton init node simply leads to "no path").
"""

from __future__ import annotations

import math
import time
from collections.abc import Sequence
from dataclasses import dataclass, field, replace
from typing import Any

import numpy as np

from models.errors import ConfigError

from .boxes import EPS, AxisBox, box_class, holding, overlap_bounds, union_measure
from .maps import MapBase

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
_MEASURE_WORD = {2: "area", 3: "volume"}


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
    if (isinstance(v, bool) or not isinstance(v, (int, float, np.floating, np.integer))
            or not 0.0 < float(v) < 1.0):
        raise ConfigError(fld, f"must be a number in the open interval (0, 1), got {v!r}")
    return float(v)


def _positive(v: Any, fld: str) -> float:
    if isinstance(v, bool) or not isinstance(v, (int, float, np.floating, np.integer)) or not (
            math.isfinite(float(v)) and float(v) > 0):
        raise ConfigError(fld, f"must be a finite number > 0, got {v!r}")
    return float(v)


def _count(v: Any, fld: str, low: int) -> int:
    """A whole number ≥ ``low`` (0 or 1)."""
    if isinstance(v, bool) or not isinstance(v, (int, np.integer)) or v < low:
        what = "non-negative" if low == 0 else "positive"
        raise ConfigError(fld, f"must be a {what} integer, got {v!r}")
    return int(v)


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
        A node overlapped by more than this fraction of its own measure is redundant.
    max_samples
        Safety cap on the number of random samples drawn.
    q_init
        Point of the first node (``G.init``), map coordinates.
    """

    seed: int
    alpha: float
    p_c: float
    required_failures: int
    delta: float
    overlap_threshold: float
    max_samples: int
    q_init: tuple[float, ...]

    def to_dict(self) -> dict[str, Any]:
        """JSON-ready form."""
        return {
            "seed": self.seed, "alpha": self.alpha, "p_c": self.p_c,
            "required_failures": self.required_failures, "delta": self.delta,
            "overlap_threshold": self.overlap_threshold, "max_samples": self.max_samples,
            "q_init": list(self.q_init),
        }


# --------------------------------------------------------------------------------------------
# One node: GenerateCircle, GenerateNode, ExpandNode
# --------------------------------------------------------------------------------------------


def _initial_box(obstacle_map: MapBase, q: np.ndarray
                 ) -> tuple[np.ndarray, np.ndarray] | None:
    """GenerateCircle + GenerateNode: the cube inscribed in the obstacle-distance sphere
    about ``q`` (the square in the circle, planar), clipped to W, with ``d_min``; ``None``
    when ``q`` is not at least :data:`MIN_CLEARANCE` from every obstacle and from W's edge."""
    W = np.asarray(obstacle_map.bounds, dtype=float)
    lo, hi = W[0::2], W[1::2]
    if not np.all((lo + MIN_CLEARANCE < q) & (q < hi - MIN_CLEARANCE)):
        return None
    d_vec, d = obstacle_map.distance(q)
    if not d > MIN_CLEARANCE:
        return None
    if math.isinf(d):  # no obstacles: the sphere is unbounded, the cube is W itself
        return W.copy(), np.zeros(len(q))
    h = d / math.sqrt(len(q))  # half side of the inscribed cube (side 2d/√dim)
    box = np.empty(2 * len(q))
    box[0::2] = np.maximum(q - h, lo)
    box[1::2] = np.minimum(q + h, hi)
    return box, d_vec


def _expand(obstacle_map: MapBase, box: np.ndarray, d_vec: np.ndarray,
            delta: float) -> np.ndarray:
    """ExpandNode: each axis in turn, most perpendicular to ``d_min`` first, both faces
    moved to the last δ step before contact."""
    for axis in np.argsort(np.abs(d_vec), kind="stable"):  # the axis of d_min comes last
        # both senses of one axis see the same slab, so their order does not matter
        up = obstacle_map.clearance(box, axis=int(axis), sense=+1)
        down = obstacle_map.clearance(box, axis=int(axis), sense=-1)
        box[2 * axis + 1] += delta * math.floor((up + EPS) / delta)
        box[2 * axis] -= delta * math.floor((down + EPS) / delta)
    return box


def _grow(obstacle_map: MapBase, q: np.ndarray, delta: float) -> np.ndarray | None:
    init = _initial_box(obstacle_map, q)
    if init is None:
        return None
    box, d_vec = init
    return _expand(obstacle_map, box, d_vec, delta)


def grow_node(obstacle_map: MapBase, q: Sequence[float], *, delta: float = 0.05
              ) -> AxisBox | None:
    """Build one node around ``q``: sphere, inscribed cube, expansion (Algorithm 1 body).

    Also what Algorithm 2 does when the vehicle leaves the cover (``q_curr ∉ B``).

    Parameters
    ----------
    obstacle_map
        The map (planar or 3-D).
    q
        Point ``(x, z)`` or ``(x, y, z)``, map coordinates.
    delta
        Expansion step δ (m).

    Returns
    -------
    Rect, Box or None
        The node (it contains ``q``), or ``None`` when ``q`` is not free or is within
        :data:`MIN_CLEARANCE` of an obstacle or of the workspace edge (e.g. a collision).
    """
    delta = _positive(delta, "delta")
    box = _grow(obstacle_map, np.asarray(q, dtype=float).reshape(obstacle_map.dim), delta)
    return None if box is None else box_class(obstacle_map.dim)(*map(float, box))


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
        The map it covers (planar or 3-D; ``d`` = its dimension).
    bounds
        ``(n, 2d)`` node boxes as interleaved bounds, ``[xmin, xmax, zmin, zmax]`` planar,
        ``[xmin, xmax, ymin, ymax, zmin, zmax]`` in 3-D (read-only).
    node_samples
        ``(n, d)`` the point each node was grown around (``q_init``, a ``q_rand`` or a point
        added later with :meth:`with_grown_node`).
    node_kind
        Per node ``"init"``, ``"sample"`` or ``"grown"``.
    init_index
        Index of the init node, or ``None`` if it was removed (only when another node holds
        ``q_init``).
    parameters
        The :class:`CoverParameters` used.
    samples
        ``(N, d)`` every random sample drawn, in order (the init point is not among them).
    sample_status
        ``(N,)`` :data:`SAMPLE_ACCEPTED` / :data:`SAMPLE_IN_OBSTACLE` / :data:`SAMPLE_COVERED`.
    generated
        ``(g, 2d)`` all nodes before removal, in generation order (init first).
    removed_redundant, removed_singletons
        Generation indices (rows of ``generated``) of removed nodes.
    terminated_by
        ``"failures"`` (Bayesian rule met) or ``"max_samples"`` (safety cap hit).
    build_time_s
        Wall time of the graph generation (sampling, expansion, removals), seconds.
    covered_measure, free_measure, coverage
        Exact union measure of the nodes (m² planar, m³ in 3-D), measure of ``W_free`` and
        their ratio (the coverage fraction).
    coverage_method
        ``"exact"``: the node union is computed exactly (coordinate compression, an x-sweep
        in 3-D) and the free measure exactly (no grid estimate).
    """

    obstacle_map: MapBase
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
    covered_measure: float
    free_measure: float
    coverage: float
    coverage_method: str
    _nodes: tuple[AxisBox, ...] = field(init=False, repr=False)

    def __post_init__(self) -> None:
        for name in ("bounds", "node_samples", "samples", "sample_status", "generated"):
            object.__setattr__(self, name, _readonly(getattr(self, name)))
        kind = box_class(self.dim)
        object.__setattr__(self, "_nodes", tuple(kind(*map(float, b)) for b in self.bounds))

    def __repr__(self) -> str:
        return (f"Cover(map={self.obstacle_map.name!r}, nodes={len(self)}, "
                f"seed={self.parameters.seed}, coverage={self.coverage:.3f}, "
                f"build_time_s={self.build_time_s:.3f})")

    def __len__(self) -> int:
        return len(self._nodes)

    @property
    def dim(self) -> int:
        """2 (planar) or 3."""
        return self.obstacle_map.dim

    @property
    def nodes(self) -> tuple[AxisBox, ...]:
        """The nodes as :class:`~planner.boxes.Rect` / :class:`~planner.boxes.Box` objects."""
        return self._nodes

    @property
    def covered_area(self) -> float:
        """:attr:`covered_measure` (m² on a planar map)."""
        return self.covered_measure

    @property
    def free_area(self) -> float:
        """:attr:`free_measure` (m² on a planar map)."""
        return self.free_measure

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
        """Indices of all nodes holding the point ``q`` (closed boxes)."""
        q = np.asarray(q, dtype=float)[: self.dim]
        return tuple(int(i) for i in np.flatnonzero(holding(self.bounds, q)))

    def find_node(self, q: Sequence[float]) -> int | None:
        """Index of the node holding ``q`` (FindCurrentNode), or ``None`` if ``q ∉ B``.

        When several nodes hold ``q`` the one in which ``q`` is deepest (largest distance to the
        node's faces, so the box constraint is least tight) is returned; ties → lowest index.
        """
        idx = self.find_nodes(q)
        if not idx:
            return None
        b = self.bounds[list(idx)]
        p = np.asarray(q, dtype=float)[: self.dim]
        depth = np.minimum(p - b[:, 0::2], b[:, 1::2] - p).min(axis=1)
        return idx[int(np.argmax(depth))]

    def contains(self, q: Sequence[float]) -> bool:
        """``q ∈ B``."""
        return bool(self.find_nodes(q))

    def grow_node(self, q: Sequence[float]) -> AxisBox | None:
        """:func:`grow_node` on this cover's map with its δ."""
        return grow_node(self.obstacle_map, q, delta=self.parameters.delta)

    def with_grown_node(self, q: Sequence[float]) -> tuple["Cover", int | None]:
        """A new cover with a node grown around ``q`` appended (``G.AddNode`` of Algorithm 2).

        Returns
        -------
        (Cover, int or None)
            The extended cover and the new node's index; ``(self, None)`` if no node can be
            grown at ``q`` (not free). No redundancy or singleton removal is applied.
        """
        node = self.grow_node(q)
        if node is None:
            return self, None
        bounds = np.vstack([self.bounds, node.as_array()])
        covered = union_measure(bounds)
        new = replace(
            self,
            bounds=bounds,
            node_samples=np.vstack([self.node_samples,
                                    np.asarray(q, dtype=float).reshape(1, self.dim)]),
            node_kind=self.node_kind + ("grown",),
            covered_measure=covered,
            coverage=covered / self.free_measure if self.free_measure > 0 else 0.0,
        )
        return new, len(bounds) - 1

    def to_dict(self) -> dict[str, Any]:
        """JSON-ready record of the cover (map, parameters, nodes, samples, statistics);
        the measures are ``covered_area``/``free_area`` on a planar map,
        ``covered_volume``/``free_volume`` on a 3-D one."""
        word = _MEASURE_WORD[self.dim]
        return {
            "map": self.obstacle_map.to_dict(),
            "dimension": self.dim,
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
            f"covered_{word}": self.covered_measure,
            f"free_{word}": self.free_measure,
            "coverage": self.coverage,
            "coverage_method": self.coverage_method,
        }


# --------------------------------------------------------------------------------------------
# Algorithm 1, step by step
# --------------------------------------------------------------------------------------------


class _Sampling:
    """Algorithm 1's loop state: the nodes so far (``G``), every sample drawn with its
    status, and the count of consecutive failures for TerminationSatisfied."""

    def __init__(self, first: np.ndarray, q0: np.ndarray) -> None:
        self.nodes = np.empty((64, len(first)))
        self.nodes[0] = first
        self.n = 1
        self.seeds = [q0.copy()]
        self.drawn: list[np.ndarray] = []
        self.status: list[np.ndarray] = []
        self.n_drawn = 0
        self.failures = 0
        self.terminated_by = "failures"

    def in_cover(self, q: np.ndarray) -> bool:
        """``q ∈ B``: a failure when free."""
        return bool(holding(self.nodes[: self.n], q).any())

    def add_node(self, box: np.ndarray, q: np.ndarray) -> None:
        """G.AddNode; a success resets the failure count."""
        if self.n == len(self.nodes):
            self.nodes = np.vstack([self.nodes, np.empty_like(self.nodes)])
        self.nodes[self.n] = box
        self.seeds.append(q.copy())
        self.n += 1
        self.failures = 0

    @property
    def generated(self) -> np.ndarray:
        return self.nodes[: self.n].copy()


def _try_sample(obstacle_map: MapBase, state: _Sampling, q: np.ndarray, free: bool,
                delta: float) -> int:
    """One ``q_rand``: rejected (not free), a failure (already in B) or a new node."""
    if not free:
        return SAMPLE_IN_OBSTACLE
    if state.in_cover(q):
        state.failures += 1
        return SAMPLE_COVERED
    box = _grow(obstacle_map, q, delta)
    if box is None:  # within MIN_CLEARANCE of an obstacle: d > 0 not met
        return SAMPLE_IN_OBSTACLE
    state.add_node(box, q)
    return SAMPLE_ACCEPTED


def _sample_nodes(obstacle_map: MapBase, state: _Sampling, params: CoverParameters) -> None:
    """The ``while not TerminationSatisfied`` loop: draw ``q_rand`` uniformly in W (in
    batches, for speed; the draws are the same as one at a time) until ``m`` consecutive
    failures or the sample cap."""
    rng = np.random.default_rng(params.seed)
    W = np.asarray(obstacle_map.bounds, dtype=float)
    lo, hi = W[0::2], W[1::2]
    m = params.required_failures
    while state.failures < m:
        if state.n_drawn >= params.max_samples:
            state.terminated_by = "max_samples"
            break
        size = min(_BATCH, params.max_samples - state.n_drawn)
        batch = rng.uniform(lo, hi, size=(size, obstacle_map.dim))
        free = obstacle_map.free_mask(batch)
        status = np.full(len(batch), -1, dtype=np.int8)
        used = 0
        for k in range(len(batch)):
            used += 1
            status[k] = _try_sample(obstacle_map, state, batch[k], bool(free[k]), params.delta)
            if state.failures >= m:
                break
        state.n_drawn += used
        state.drawn.append(batch[:used])
        state.status.append(status[:used])


def _overlap_measures(nodes: np.ndarray) -> np.ndarray:
    """``(n, n)`` measures of the pairwise node intersections (0 when only touching)."""
    lo, hi = overlap_bounds(nodes, nodes)
    width = hi - lo
    return np.where(np.all(width > EPS, axis=2), np.prod(width, axis=2), 0.0)


def _remove_redundant(nodes: np.ndarray, init: int, q_init: np.ndarray,
                      threshold: float) -> np.ndarray:
    """RemoveRedundantNodes: the mask of nodes kept (newest checked first)."""
    n = len(nodes)
    measure = np.prod(nodes[:, 1::2] - nodes[:, 0::2], axis=1)
    ratio = _overlap_measures(nodes) / measure[:, None]
    np.fill_diagonal(ratio, 0.0)
    holds_init = holding(nodes, q_init)
    kept = np.ones(n, dtype=bool)
    for a in range(n - 1, -1, -1):  # newest first: of two near-duplicates the older survives
        cand = kept & (ratio[a] > threshold)
        if a == init:
            cand &= holds_init
        if cand.any():
            kept[a] = False
    return kept


def _singletons(nodes: np.ndarray) -> np.ndarray:
    """The mask of nodes whose interior meets no other node's."""
    touch = _overlap_measures(nodes) > 0.0
    np.fill_diagonal(touch, False)
    return ~touch.any(axis=1)


def _parameters(obstacle_map: MapBase, seed: Any, alpha: Any, p_c: Any, delta: Any,
                q_init: Any, overlap_threshold: Any, max_samples: Any) -> CoverParameters:
    """Checked parameters of :func:`build_cover` (each error names its argument)."""
    seed = _count(seed, "seed", 0)
    m = required_failures(alpha, p_c)
    delta = _positive(delta, "delta")
    threshold = _unit_interval(overlap_threshold, "overlap_threshold")
    max_samples = _count(max_samples, "max_samples", 1)
    q0 = np.asarray(obstacle_map.start if q_init is None else q_init, dtype=float)
    if q0.shape != (obstacle_map.dim,) or not np.all(np.isfinite(q0)):
        raise ConfigError("q_init", f"must be a finite point [{', '.join(obstacle_map.axes)}],"
                                    f" got {q_init!r}")
    return CoverParameters(seed, float(alpha), float(p_c), m, delta, threshold, max_samples,
                           tuple(float(v) for v in q0))


def build_cover(
    obstacle_map: MapBase,
    *,
    seed: int = 0,
    alpha: float = 0.95,
    p_c: float = 0.9,
    delta: float = 0.05,
    q_init: Sequence[float] | None = None,
    overlap_threshold: float = 0.9,
    max_samples: int = 200_000,
) -> Cover:
    """Algorithm 1 (Generate Graph): cover ``W_free`` with axis-aligned nodes.

    Parameters
    ----------
    obstacle_map
        The map: planar (rectangular nodes) or 3-D (box nodes).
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
        Redundancy threshold on ``measure(node ∩ other)/measure(node)``; 0.9 in the thesis.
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
    params = _parameters(obstacle_map, seed, alpha, p_c, delta, q_init, overlap_threshold,
                         max_samples)
    q0 = np.array(params.q_init)
    t0 = time.perf_counter()
    first = _grow(obstacle_map, q0, params.delta)  # G.init(q_init)
    if first is None:
        raise ConfigError("q_init", f"({', '.join(f'{v:g}' for v in q0)}) cannot seed a node: "
                                    f"it must be free and more than {MIN_CLEARANCE:g} m from "
                                    "every obstacle and from the workspace edge")
    state = _Sampling(first, q0)
    _sample_nodes(obstacle_map, state, params)
    generated = state.generated
    kept = _remove_redundant(generated, 0, q0, params.overlap_threshold)
    idx = np.flatnonzero(kept)
    lonely = _singletons(generated[idx]) & (idx != 0)  # the init node stays: q_init ∈ B
    build_time = time.perf_counter() - t0

    final = generated[idx[~lonely]]
    covered = union_measure(final)
    free = obstacle_map.free_measure()
    kept_idx = idx[~lonely]
    dim = obstacle_map.dim
    return Cover(
        obstacle_map=obstacle_map,
        bounds=final,
        node_samples=np.array(state.seeds)[kept_idx],
        node_kind=tuple("init" if i == 0 else "sample" for i in kept_idx),
        init_index=0 if kept_idx.size and kept_idx[0] == 0 else None,
        parameters=params,
        samples=np.vstack(state.drawn) if state.drawn else np.empty((0, dim)),
        sample_status=(np.concatenate(state.status) if state.status
                       else np.empty(0, dtype=np.int8)),
        generated=generated,
        removed_redundant=tuple(int(i) for i in np.flatnonzero(~kept)),
        removed_singletons=tuple(int(i) for i in idx[lonely]),
        terminated_by=state.terminated_by,
        build_time_s=build_time,
        covered_measure=covered,
        free_measure=free,
        coverage=covered / free if free > 0 else 0.0,
        coverage_method="exact",
    )
