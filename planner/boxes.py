"""Axis-aligned boxes in any dimension: the nodes, overlaps and box obstacles of the planner.

A box in ``d`` dimensions is written as its interleaved bounds ``[lo_0, hi_0, lo_1, hi_1, …]``
— the planar ``[xmin, xmax, zmin, zmax]`` (d = 2) and the 3-D ``[xmin, xmax, ymin, ymax, zmin,
zmax]`` (d = 3) of the map files. Everything Algorithm 1, Dijkstra and Algorithm 2 ask of a
box is written here once, for both dimensions (thesis-notes §14.1, §14.6): membership, overlap,
measure (area or volume), union measure, nearest-point distance and the exact contact
distance of a moving face.

Two layers:

* :class:`Rect` (d = 2) and :class:`Box` (d = 3): small immutable objects with named bounds,
  for nodes and overlaps handed to callers; both get their operations from :class:`AxisBox`.
* array kernels on ``(k, 2d)`` arrays of many boxes, for the vectorized inner loops.
"""

from __future__ import annotations

import functools
import math
from collections.abc import Sequence
from dataclasses import dataclass
from typing import ClassVar

import numpy as np

__all__ = [
    "EPS",
    "AxisBox",
    "Box",
    "Rect",
    "box_class",
    "contact_distance",
    "holding",
    "interior_meets",
    "nearest_vectors",
    "overlap_bounds",
    "union_measure",
]

EPS = 1e-9
"""Geometric tolerance (m): overlaps thinner than this count as touching, not intersecting."""


class AxisBox:
    """Operations shared by :class:`Rect` and :class:`Box`: a closed axis-aligned box.

    Subclasses are frozen dataclasses whose fields are the interleaved bounds; they set
    :attr:`dim` and :attr:`axes` and implement :meth:`as_tuple`.
    """

    __slots__ = ()
    dim: ClassVar[int]
    axes: ClassVar[tuple[str, ...]]

    def as_tuple(self) -> tuple[float, ...]:
        """Interleaved bounds ``(lo_0, hi_0, lo_1, hi_1, …)``."""
        raise NotImplementedError

    @classmethod
    def from_bounds(cls, bounds: Sequence[float]) -> "AxisBox":
        """Box from its interleaved bounds (``2·dim`` numbers)."""
        values = tuple(float(v) for v in bounds)
        if len(values) != 2 * cls.dim:
            raise ValueError(f"{cls.__name__} needs {2 * cls.dim} bounds, got {len(values)}")
        return cls(*values)

    def as_array(self) -> np.ndarray:
        """Interleaved bounds as an array, shape ``(2·dim,)``."""
        return np.array(self.as_tuple())

    def to_list(self) -> list[float]:
        """JSON form: the interleaved bounds."""
        return list(self.as_tuple())

    @property
    def lo(self) -> np.ndarray:
        """Lower corner, shape ``(dim,)`` (m)."""
        return self.as_array()[0::2]

    @property
    def hi(self) -> np.ndarray:
        """Upper corner, shape ``(dim,)`` (m)."""
        return self.as_array()[1::2]

    @property
    def center(self) -> np.ndarray:
        """Centroid, shape ``(dim,)`` (m)."""
        b = self.as_tuple()
        return np.array([0.5 * (b[2 * i] + b[2 * i + 1]) for i in range(self.dim)])

    @property
    def measure(self) -> float:
        """Area (m², d = 2) or volume (m³, d = 3)."""
        b = self.as_tuple()
        out = 1.0
        for i in range(self.dim):
            out *= b[2 * i + 1] - b[2 * i]
        return out

    def contains(self, q: Sequence[float], *, tol: float = 0.0) -> bool:
        """Whether the point ``q`` (``dim`` coordinates) lies in the closed box grown by ``tol``."""
        b = self.as_tuple()
        return all(b[2 * i] - tol <= float(q[i]) <= b[2 * i + 1] + tol for i in range(self.dim))

    def intersection(self, other: "AxisBox") -> "AxisBox | None":
        """The overlap box, or ``None`` if the interiors do not meet (touching ≠ overlap)."""
        a, b = self.as_tuple(), other.as_tuple()
        out: list[float] = []
        for i in range(self.dim):
            lo, hi = max(a[2 * i], b[2 * i]), min(a[2 * i + 1], b[2 * i + 1])
            if hi - lo <= EPS:
                return None
            out += [lo, hi]
        return type(self)(*out)

    def overlap_measure(self, other: "AxisBox") -> float:
        """Measure of the intersection (0 when only touching or disjoint)."""
        inter = self.intersection(other)
        return 0.0 if inter is None else inter.measure

    def distance_outside(self, q: Sequence[float]) -> float:
        """Euclidean distance (m) from ``q`` to the box; 0 inside or on it."""
        b = self.as_tuple()
        gaps = [max(b[2 * i] - float(q[i]), 0.0, float(q[i]) - b[2 * i + 1])
                for i in range(self.dim)]
        return float(functools.reduce(math.hypot, gaps))

    def shrunk(self, margin: float) -> tuple[np.ndarray, np.ndarray]:
        """``(lo, hi)`` of the box shrunk by ``margin`` on every side — to its centre along an
        axis where it is thinner than ``2·margin`` (constraint tightening, thesis-notes R14)."""
        c = self.center
        return np.minimum(self.lo + margin, c), np.maximum(self.hi - margin, c)


@dataclass(frozen=True)
class Rect(AxisBox):
    """Closed axis-aligned rectangle ``[xmin, xmax] × [zmin, zmax]`` (metres) in the x–z plane.

    Used for rectangular obstacles, for the nodes of the planar cover and for the overlap
    areas between nodes. No validation here; obstacles are validated by the map.
    """

    dim: ClassVar[int] = 2
    axes: ClassVar[tuple[str, ...]] = ("x", "z")

    xmin: float
    xmax: float
    zmin: float
    zmax: float

    def as_tuple(self) -> tuple[float, float, float, float]:
        """``(xmin, xmax, zmin, zmax)``."""
        return (self.xmin, self.xmax, self.zmin, self.zmax)

    @property
    def width(self) -> float:
        """Extent along x (m)."""
        return self.xmax - self.xmin

    @property
    def height(self) -> float:
        """Extent along z (m)."""
        return self.zmax - self.zmin

    @property
    def area(self) -> float:
        """Area (m²)."""
        return self.width * self.height

    def overlap_area(self, other: "Rect") -> float:
        """Area of the intersection (0 when only touching or disjoint)."""
        return self.overlap_measure(other)


@dataclass(frozen=True)
class Box(AxisBox):
    """Closed axis-aligned box ``[xmin, xmax] × [ymin, ymax] × [zmin, zmax]`` (metres).

    The 3-D counterpart of :class:`Rect`: obstacles, nodes and overlaps of 3-D maps, in the
    map frame (z up, thesis-notes §14.6).
    """

    dim: ClassVar[int] = 3
    axes: ClassVar[tuple[str, ...]] = ("x", "y", "z")

    xmin: float
    xmax: float
    ymin: float
    ymax: float
    zmin: float
    zmax: float

    def as_tuple(self) -> tuple[float, float, float, float, float, float]:
        """``(xmin, xmax, ymin, ymax, zmin, zmax)``."""
        return (self.xmin, self.xmax, self.ymin, self.ymax, self.zmin, self.zmax)

    @property
    def volume(self) -> float:
        """Volume (m³)."""
        return self.measure


def box_class(dim: int) -> type[AxisBox]:
    """:class:`Rect` for ``dim`` 2, :class:`Box` for 3."""
    try:
        return {2: Rect, 3: Box}[dim]
    except KeyError:
        raise ValueError(f"boxes are planar (2) or 3-D (3), not {dim}-D") from None


# --------------------------------------------------------------------------------------------
# Kernels on many boxes: arrays of shape (k, 2d), interleaved bounds
# --------------------------------------------------------------------------------------------


def holding(boxes: np.ndarray, q: Sequence[float]) -> np.ndarray:
    """``(k,)`` mask of the closed boxes that hold the point ``q``."""
    b = np.asarray(boxes, dtype=float)
    q = np.asarray(q, dtype=float)
    return np.all((b[:, 0::2] <= q) & (q <= b[:, 1::2]), axis=1)


def overlap_bounds(a: np.ndarray, b: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Pairwise intersection corners of two box sets: ``lo, hi`` of shape ``(ka, kb, d)``.

    The interiors of ``a[i]`` and ``b[j]`` meet when ``hi − lo > EPS`` along every axis.
    """
    lo = np.maximum(a[:, None, 0::2], b[None, :, 0::2])
    hi = np.minimum(a[:, None, 1::2], b[None, :, 1::2])
    return lo, hi


def interior_meets(box: Sequence[float], boxes: np.ndarray) -> np.ndarray:
    """``(k,)`` mask of the boxes whose interior meets the interior of ``box``."""
    if not len(boxes):
        return np.zeros(0, dtype=bool)
    lo, hi = overlap_bounds(np.asarray(box, dtype=float)[None, :], boxes)
    return np.all(hi[0] - lo[0] > EPS, axis=1)


def nearest_vectors(points: np.ndarray, boxes: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Vector from the nearest point of the nearest closed box to each point (5.3)–(5.4).

    Parameters
    ----------
    points
        ``(N, d)`` points.
    boxes
        ``(k, 2d)`` boxes, ``k ≥ 1``.

    Returns
    -------
    d_min : ndarray, shape (N, d)
        ``q − q_obs``; zero for a point in (or on) a box.
    dist : ndarray, shape (N,)
        ``‖d_min‖``.
    """
    p = np.asarray(points, dtype=float)
    near = np.clip(p[:, None, :], boxes[None, :, 0::2], boxes[None, :, 1::2])
    diff = p[:, None, :] - near
    dist = functools.reduce(np.hypot, np.moveaxis(diff, -1, 0))  # hypot: no overflow, exact 2-D
    k = np.argmin(dist, axis=1)
    rows = np.arange(len(p))
    return diff[rows, k], dist[rows, k]


def contact_distance(box: Sequence[float], obstacles: np.ndarray, workspace: Sequence[float],
                     *, axis: int, sense: int) -> float:
    """How far one face of a free box can move outwards before the box's interior meets an
    obstacle's interior or the box leaves the workspace (node expansion, thesis §5.1.1).

    Exact; callers snap it to their step grid.

    Parameters
    ----------
    box
        The free box, interleaved bounds ``(2d,)``.
    obstacles
        ``(k, 2d)`` box obstacles (``k`` may be 0).
    workspace
        The workspace ``W`` as interleaved bounds.
    axis
        The axis whose face moves (0 … d−1).
    sense
        +1 moves the upper face up, −1 the lower face down.

    Returns
    -------
    float
        Non-negative distance in metres (0 if already in contact).
    """
    b = np.asarray(box, dtype=float)
    W = np.asarray(workspace, dtype=float)
    lo, hi = b[2 * axis], b[2 * axis + 1]
    gap = (W[2 * axis + 1] - hi) if sense > 0 else (lo - W[2 * axis])
    if len(obstacles):
        r = obstacles
        others = [i for i in range(len(b) // 2) if i != axis]
        # the obstacles the moving face can meet: those overlapping the box across the
        # other axes (a slab through the box along the moving axis)
        in_slab = np.ones(len(r), dtype=bool)
        for i in others:
            in_slab &= (r[:, 2 * i] < b[2 * i + 1] - EPS) & (r[:, 2 * i + 1] > b[2 * i] + EPS)
        if sense > 0:
            ahead = in_slab & (r[:, 2 * axis + 1] > hi + EPS)
            if ahead.any():
                gap = min(gap, float((r[ahead, 2 * axis] - hi).min()))
        else:
            ahead = in_slab & (r[:, 2 * axis] < lo - EPS)
            if ahead.any():
                gap = min(gap, float((lo - r[ahead, 2 * axis + 1]).min()))
    return max(float(gap), 0.0)


def union_measure(boxes: np.ndarray) -> float:
    """Exact measure (area or volume) of the union of boxes ``(k, 2d)``, d = 1, 2 or 3.

    Planar: coordinate compression — a cell of the grid of all edges is either in or out.
    3-D: a sweep along x; between consecutive x-faces the cross-section is a fixed set of
    rectangles, whose union area (planar rule) times the slab width is exact.
    """
    b = np.asarray(boxes, dtype=float)
    if not len(b):
        return 0.0
    d = b.shape[1] // 2
    if d == 1:
        order = np.argsort(b[:, 0], kind="stable")
        total, lo, hi = 0.0, b[order[0], 0], b[order[0], 1]
        for a, c in b[order[1:]]:
            if a > hi:
                total += hi - lo
                lo, hi = a, c
            else:
                hi = max(hi, c)
        return float(total + hi - lo)
    if d == 2:
        xs = np.unique(b[:, :2])
        zs = np.unique(b[:, 2:])
        covered = np.zeros((len(xs) - 1, len(zs) - 1), dtype=bool)
        ix0, ix1 = np.searchsorted(xs, b[:, 0]), np.searchsorted(xs, b[:, 1])
        iz0, iz1 = np.searchsorted(zs, b[:, 2]), np.searchsorted(zs, b[:, 3])
        for a, c, e, f in zip(ix0, ix1, iz0, iz1):
            covered[a:c, e:f] = True
        cell = np.outer(np.diff(xs), np.diff(zs))
        return float(cell[covered].sum())
    xs = np.unique(b[:, :2])
    total = 0.0
    for x0, x1 in zip(xs[:-1], xs[1:]):
        xm = 0.5 * (x0 + x1)
        active = (b[:, 0] < xm) & (xm < b[:, 1])
        if active.any():
            total += (x1 - x0) * union_measure(b[active, 2:])
    return float(total)
