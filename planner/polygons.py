"""Convex polygon obstacles of planar maps: validation and the geometry kernels the planar
map needs beyond boxes (thesis-notes §14.1, §14.5).

3-D maps have box obstacles only (thesis-notes §14.6); this module is planar.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass
from typing import Any, NamedTuple

import numpy as np

from models.errors import ConfigError, reject_unknown

from .boxes import EPS, Rect
from .fields import check_inside, fmt, numbers, sequence

__all__ = ["ConvexPolygon", "Halfplanes", "clip_to_slab", "convex_hull", "cross_section",
           "polygon_distances", "polygon_obstacle", "segment_enters", "signed_area"]


@dataclass(frozen=True)
class ConvexPolygon:
    """Closed convex polygon; ``vertices`` are ``(x, z)`` pairs, stored counter-clockwise."""

    vertices: tuple[tuple[float, float], ...]

    def as_array(self) -> np.ndarray:
        """Vertices as an ``(n, 2)`` array (counter-clockwise)."""
        return np.array(self.vertices, dtype=float)

    @property
    def bounding_rect(self) -> Rect:
        """Smallest axis-aligned rectangle holding the polygon."""
        v = self.as_array()
        return Rect(float(v[:, 0].min()), float(v[:, 0].max()),
                    float(v[:, 1].min()), float(v[:, 1].max()))

    @property
    def area(self) -> float:
        """Area (m²)."""
        return abs(signed_area(self.as_array()))

    def to_dict(self) -> dict[str, list[list[float]]]:
        """JSON form ``{"polygon": [[x, z], ...]}``."""
        return {"polygon": [list(v) for v in self.vertices]}


class Halfplanes(NamedTuple):
    """A convex polygon prepared for queries: ``normals · p ≤ offsets`` inside."""

    vertices: np.ndarray  # (n, 2), counter-clockwise
    normals: np.ndarray  # (n, 2), outward
    offsets: np.ndarray  # (n,)

    @classmethod
    def of(cls, poly: ConvexPolygon) -> "Halfplanes":
        v = poly.as_array()
        e = np.roll(v, -1, axis=0) - v
        normals = np.column_stack([e[:, 1], -e[:, 0]])  # outward for counter-clockwise order
        return cls(v, normals, np.einsum("ij,ij->i", normals, v))

    def inside(self, p: np.ndarray) -> np.ndarray:
        """``(N,)`` mask of the points ``(N, 2)`` in the closed polygon."""
        return np.all(p @ self.normals.T - self.offsets <= 0.0, axis=1)


def signed_area(v: np.ndarray) -> float:
    """Shoelace area of the vertex loop ``(n, 2)``; positive counter-clockwise."""
    x, z = v[:, 0], v[:, 1]
    return 0.5 * float(np.dot(x, np.roll(z, -1)) - np.dot(np.roll(x, -1), z))


# --------------------------------------------------------------------------------------------
# Validation
# --------------------------------------------------------------------------------------------


def _vertices(value: Any, fld: str) -> Any:
    """The raw vertex list of ``{"polygon": [...]}`` (or of a :class:`ConvexPolygon`)."""
    if isinstance(value, ConvexPolygon):
        return value.vertices
    if not isinstance(value, Mapping):
        raise ConfigError(fld, "must be [xmin, xmax, zmin, zmax] or {\"polygon\": [[x, z], ...]}")
    reject_unknown(value, ("polygon",), f"{fld}.")
    if "polygon" not in value:
        raise ConfigError(f"{fld}.polygon",
                          "missing; a polygon obstacle is {\"polygon\": [[x, z], ...]}")
    return value["polygon"]


def _check_convex(verts: np.ndarray, pfld: str) -> None:
    """Distinct vertices turning left only, once around (counter-clockwise ``verts``)."""
    n = len(verts)
    for k in range(n):
        a, b, c = verts[k], verts[(k + 1) % n], verts[(k + 2) % n]
        if np.hypot(*(b - a)) <= EPS:
            raise ConfigError(pfld, f"repeated vertex {list(map(fmt, b))}; vertices must be "
                                    "distinct")
        cross = (b[0] - a[0]) * (c[1] - b[1]) - (b[1] - a[1]) * (c[0] - b[0])
        if cross < -EPS:
            raise ConfigError(pfld, "polygon is not convex; only convex polygons are allowed "
                                    "(split a concave obstacle into convex pieces)")
    # convex in turn signs; also reject self-intersecting "stars" (total turning > 2π)
    nxt = np.roll(verts, -1, 0)
    ang = np.arctan2(nxt[:, 1] - verts[:, 1], nxt[:, 0] - verts[:, 0])
    turning = np.mod(np.diff(np.append(ang, ang[0])), 2 * np.pi).sum()
    if turning > 2 * np.pi + 1e-6:
        raise ConfigError(pfld, "polygon is self-intersecting; only simple convex polygons are "
                                "allowed")


def polygon_obstacle(value: Any, fld: str, W: tuple[float, ...]) -> ConvexPolygon:
    """A validated convex polygon obstacle inside the workspace ``W`` (stored
    counter-clockwise)."""
    raw = _vertices(value, fld)
    pfld = f"{fld}.polygon"
    if not sequence(raw):
        raise ConfigError(pfld, f"must be a list of [x, z] vertices, got {raw!r}")
    if len(raw) < 3:
        raise ConfigError(pfld, f"needs at least 3 vertices, got {len(raw)}")
    verts = np.array([numbers(v, f"{pfld}[{k}]", 2, "[x, z]") for k, v in enumerate(raw)])
    area = signed_area(verts)
    if abs(area) <= EPS:
        raise ConfigError(pfld, "degenerate polygon: its area is zero; vertices must span a "
                                "convex region")
    if area < 0:
        verts = verts[::-1]
    _check_convex(verts, pfld)
    poly = ConvexPolygon(tuple((float(x), float(z)) for x, z in verts))
    check_inside(poly.bounding_rect.as_tuple(), fld, W, ("x", "z"))
    return poly


# --------------------------------------------------------------------------------------------
# Geometry kernels
# --------------------------------------------------------------------------------------------


def polygon_distances(poly: Halfplanes, p: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """``(d_min, ‖d_min‖)`` from the closed polygon to each point ``(N, 2)``; 0 inside."""
    v = poly.vertices
    a = v[None, :, :]
    e = (np.roll(v, -1, axis=0) - v)[None, :, :]
    along = np.einsum("nkj,nkj->nk", p[:, None, :] - a,
                      np.broadcast_to(e, (len(p),) + e.shape[1:]))
    t = np.clip(along / np.einsum("kj,kj->k", e[0], e[0]), 0.0, 1.0)
    nearest = a + t[..., None] * e
    diff = p[:, None, :] - nearest
    dd = np.hypot(diff[..., 0], diff[..., 1])
    k = np.argmin(dd, axis=1)
    rows = np.arange(len(p))
    vec, dist = diff[rows, k], dd[rows, k]
    inside = poly.inside(p)
    vec[inside] = 0.0
    dist = np.where(inside, 0.0, dist)
    return vec, dist


def cross_section(v: np.ndarray, x: float) -> tuple[float, float] | None:
    """``[zmin, zmax]`` of a convex polygon on the vertical line through ``x`` (``None`` if
    missed)."""
    if not (v[:, 0].min() < x < v[:, 0].max()):
        return None
    w = np.roll(v, -1, axis=0)
    cross = (v[:, 0] - x) * (w[:, 0] - x) <= 0
    cross &= v[:, 0] != w[:, 0]
    t = (x - v[cross, 0]) / (w[cross, 0] - v[cross, 0])
    z = v[cross, 1] + t * (w[cross, 1] - v[cross, 1])
    return float(z.min()), float(z.max())


def clip_to_slab(v: np.ndarray, axis: int, lo: float, hi: float) -> np.ndarray:
    """Sutherland–Hodgman clip of a convex polygon to ``lo <= coord[axis] <= hi``."""
    if lo > hi:
        return v[:0]
    for bound, keep_ge in ((lo, True), (hi, False)):
        if not len(v):
            return v
        out = []
        n = len(v)
        for k in range(n):
            cur, nxt = v[k], v[(k + 1) % n]
            cin = cur[axis] >= bound if keep_ge else cur[axis] <= bound
            nin = nxt[axis] >= bound if keep_ge else nxt[axis] <= bound
            if cin:
                out.append(cur)
            if cin != nin:
                t = (bound - cur[axis]) / (nxt[axis] - cur[axis])
                out.append(cur + t * (nxt - cur))
        v = np.array(out).reshape(-1, 2)
    return v


def has_area(v: np.ndarray) -> bool:
    """Whether a clipped polygon still has an interior."""
    return len(v) >= 3 and abs(signed_area(v)) > EPS * EPS


def segment_enters(normals: np.ndarray, offsets: np.ndarray, a: np.ndarray,
                   d: np.ndarray) -> bool:
    """Cyrus–Beck: does ``a + t d``, t ∈ [0, 1], meet the open convex set
    ``normals·p < offsets``?"""
    t0, t1 = 0.0, 1.0
    for n, c in zip(normals, offsets):
        num = c - float(n @ a)  # > 0: a strictly inside this half-plane
        den = float(n @ d)
        scale = float(np.hypot(*n))
        if abs(den) <= EPS * scale:
            if num <= EPS * scale:
                return False
            continue
        t = num / den
        if den > 0:
            t1 = min(t1, t)
        else:
            t0 = max(t0, t)
        if t1 - t0 <= EPS:
            return False
    return t1 - t0 > EPS


def convex_hull(points: np.ndarray) -> np.ndarray:
    """Andrew's monotone chain; counter-clockwise, no repeated or collinear points."""
    pts = sorted(set(map(tuple, np.round(points, 12))))
    if len(pts) <= 2:
        return np.array(pts)

    def cross(o, a, b):
        return (a[0] - o[0]) * (b[1] - o[1]) - (a[1] - o[1]) * (b[0] - o[0])

    lower: list = []
    for p in pts:
        while len(lower) >= 2 and cross(lower[-2], lower[-1], p) <= 0:
            lower.pop()
        lower.append(p)
    upper: list = []
    for p in reversed(pts):
        while len(upper) >= 2 and cross(upper[-2], upper[-1], p) <= 0:
            upper.pop()
        upper.append(p)
    return np.array(lower[:-1] + upper[:-1], dtype=float)


def union_area(shapes: list[np.ndarray]) -> float:
    """Exact area of the union of convex polygons (vertex loops ``(n, 2)``).

    Vertical-slab decomposition: between consecutive x-coordinates of vertices and edge
    crossings every polygon's cross-section is an interval with linear ends and their order
    does not change, so the union length is linear in x and the midpoint rule is exact.
    """
    if not shapes:
        return 0.0
    a = np.vstack(shapes)
    b = np.vstack([np.roll(v, -1, axis=0) for v in shapes])
    xs = [a[:, 0]]
    # crossings of every pair of edges (parametric segment intersection)
    d1 = (b - a)[:, None, :]
    d2 = (b - a)[None, :, :]
    den = d1[..., 0] * d2[..., 1] - d1[..., 1] * d2[..., 0]
    w = a[None, :, :] - a[:, None, :]
    with np.errstate(divide="ignore", invalid="ignore"):
        t = (w[..., 0] * d2[..., 1] - w[..., 1] * d2[..., 0]) / den
        u = (w[..., 0] * d1[..., 1] - w[..., 1] * d1[..., 0]) / den
    ok = (np.abs(den) > 1e-15) & (t >= 0) & (t <= 1) & (u >= 0) & (u <= 1)
    n = len(a)
    xs.append(a[:, None, 0].repeat(n, axis=1)[ok] + t[ok] * d1[..., 0].repeat(n, axis=1)[ok])
    grid = np.unique(np.concatenate(xs))
    total = 0.0
    for x0, x1 in zip(grid[:-1], grid[1:]):
        if x1 - x0 <= 0:
            continue
        xm = 0.5 * (x0 + x1)
        spans = sorted(s for s in (cross_section(v, xm) for v in shapes) if s is not None)
        if spans:
            length, lo, hi = 0.0, spans[0][0], spans[0][1]
            for s_lo, s_hi in spans[1:]:
                if s_lo > hi:
                    length += hi - lo
                    lo, hi = s_lo, s_hi
                else:
                    hi = max(hi, s_hi)
            total += (x1 - x0) * (length + hi - lo)
    return float(total)
