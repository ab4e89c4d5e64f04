"""Obstacle maps for the MPC-Graph planner (thesis Chapter 5, thesis-notes §14.1, §14.5).

A map is data: a rectangular workspace ``W = [xmin, xmax] × [zmin, zmax]`` in the vertical
x–z plane, static obstacles (axis-aligned rectangles or convex polygons), a start and a goal.
The planner only uses point-set queries on it — membership, minimum distance (5.3)–(5.4) — plus
the contact distance of a growing axis-aligned rectangle (node expansion, §5.1.1).

JSON format (one object; unknown keys are errors)::

    {
      "name": "thesis",                       # optional, string
      "description": "...",                   # optional, string
      "bounds": [xmin, xmax, zmin, zmax],     # metres, xmin < xmax, zmin < zmax
      "obstacles": [                          # may be empty
        [xmin, xmax, zmin, zmax],             # axis-aligned rectangle, inside bounds
        {"polygon": [[x, z], [x, z], ...]}    # convex polygon, >= 3 vertices, inside bounds
      ],
      "start": [x, z],                        # free point inside bounds
      "goal": [x, z]                          # free point inside bounds
    }

Obstacles are closed sets: a point on an obstacle edge is *not* free (its obstacle distance is
0). Nodes of the cover may touch obstacles (their interiors must not meet). The workspace
boundary is not an obstacle for :meth:`ObstacleMap.distance` unless ``include_boundary=True``
(thesis-notes §14.2 [R]: the circle radius of Algorithm 1 uses obstacle distance only, the square is
then clipped to W); it *is* a wall for :meth:`ObstacleMap.clearance` (node expansion).
"""

from __future__ import annotations

import difflib
import json
import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Union

import numpy as np

import static
from models.errors import ConfigError

__all__ = [
    "EPS",
    "MAPS_DIR",
    "ConvexPolygon",
    "ObstacleMap",
    "Rect",
    "list_maps",
    "load_map",
    "load_shipped_map",
]

EPS = 1e-9
"""Geometric tolerance (m): overlaps thinner than this count as touching, not intersecting."""

MAPS_DIR = static.folder("maps")
"""Folder of the shipped maps (``static/maps/*.json``), found through the installed package."""

_MAP_KEYS = ("name", "description", "bounds", "obstacles", "start", "goal")
_REQUIRED_KEYS = ("bounds", "start", "goal")


# --------------------------------------------------------------------------------------------
# Shapes
# --------------------------------------------------------------------------------------------


@dataclass(frozen=True)
class Rect:
    """Closed axis-aligned rectangle ``[xmin, xmax] × [zmin, zmax]`` (metres).

    Used for rectangular obstacles, for the nodes of the cover and for the overlap areas
    between nodes. No validation here; obstacles are validated by :class:`ObstacleMap`.
    """

    xmin: float
    xmax: float
    zmin: float
    zmax: float

    @classmethod
    def from_bounds(cls, bounds: Sequence[float]) -> "Rect":
        """Rectangle from ``[xmin, xmax, zmin, zmax]``."""
        xmin, xmax, zmin, zmax = (float(v) for v in bounds)
        return cls(xmin, xmax, zmin, zmax)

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

    @property
    def center(self) -> np.ndarray:
        """Centroid ``[x, z]``."""
        return np.array([0.5 * (self.xmin + self.xmax), 0.5 * (self.zmin + self.zmax)])

    def as_tuple(self) -> tuple[float, float, float, float]:
        """``(xmin, xmax, zmin, zmax)``."""
        return (self.xmin, self.xmax, self.zmin, self.zmax)

    def as_array(self) -> np.ndarray:
        """``np.array([xmin, xmax, zmin, zmax])``."""
        return np.array(self.as_tuple())

    def contains(self, q: Sequence[float], *, tol: float = 0.0) -> bool:
        """Whether the point ``q = (x, z)`` lies in the closed rectangle (grown by ``tol``)."""
        x, z = float(q[0]), float(q[1])
        return (self.xmin - tol <= x <= self.xmax + tol) and (self.zmin - tol <= z <= self.zmax + tol)

    def intersection(self, other: "Rect") -> "Rect | None":
        """The overlap rectangle, or ``None`` if the interiors do not meet (touching ≠ overlap)."""
        xmin, xmax = max(self.xmin, other.xmin), min(self.xmax, other.xmax)
        zmin, zmax = max(self.zmin, other.zmin), min(self.zmax, other.zmax)
        if xmax - xmin > EPS and zmax - zmin > EPS:
            return Rect(xmin, xmax, zmin, zmax)
        return None

    def overlap_area(self, other: "Rect") -> float:
        """Area of the intersection (0 when only touching or disjoint)."""
        inter = self.intersection(other)
        return 0.0 if inter is None else inter.area

    def to_list(self) -> list[float]:
        """JSON form ``[xmin, xmax, zmin, zmax]``."""
        return list(self.as_tuple())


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
        return Rect(float(v[:, 0].min()), float(v[:, 0].max()), float(v[:, 1].min()), float(v[:, 1].max()))

    @property
    def area(self) -> float:
        """Area (m²)."""
        return abs(_signed_area(self.as_array()))

    def to_dict(self) -> dict[str, list[list[float]]]:
        """JSON form ``{"polygon": [[x, z], ...]}``."""
        return {"polygon": [list(v) for v in self.vertices]}


Obstacle = Union[Rect, ConvexPolygon]


def _signed_area(v: np.ndarray) -> float:
    x, z = v[:, 0], v[:, 1]
    return 0.5 * float(np.dot(x, np.roll(z, -1)) - np.dot(np.roll(x, -1), z))


# --------------------------------------------------------------------------------------------
# Validation helpers (every error names its field and the allowed range)
# --------------------------------------------------------------------------------------------


def _fmt(v: float) -> str:
    return f"{v:g}"


def _number(value: Any, fld: str) -> float:
    if isinstance(value, bool) or not isinstance(value, (int, float, np.integer, np.floating)):
        raise ConfigError(fld, f"must be a finite number (metres), got {value!r}")
    out = float(value)
    if not math.isfinite(out):
        raise ConfigError(fld, f"must be a finite number (metres), got {value!r}")
    return out


def _numbers(value: Any, fld: str, n: int, what: str) -> tuple[float, ...]:
    if isinstance(value, (str, bytes, Mapping)) or not isinstance(value, (Sequence, np.ndarray)):
        raise ConfigError(fld, f"must be a list of {n} numbers {what}, got {value!r}")
    if len(value) != n:
        raise ConfigError(fld, f"must have exactly {n} numbers {what}, got {len(value)}")
    return tuple(_number(v, f"{fld}[{k}]") for k, v in enumerate(value))


def _text(value: Any, fld: str) -> str:
    if not isinstance(value, str):
        raise ConfigError(fld, f"must be a string, got {value!r}")
    return value


def _unknown_key(key: str, allowed: Sequence[str], where: str = "") -> ConfigError:
    hint = difflib.get_close_matches(str(key), allowed, n=1)
    extra = f"; did you mean {hint[0]!r}?" if hint else ""
    return ConfigError(f"{where}{key}", f"unknown key; allowed keys are {', '.join(allowed)}{extra}")


def _rect_obstacle(value: Any, fld: str, W: Rect) -> Rect:
    if isinstance(value, Rect):
        value = value.as_tuple()
    xmin, xmax, zmin, zmax = _numbers(value, fld, 4, "[xmin, xmax, zmin, zmax]")
    if not xmin < xmax:
        raise ConfigError(fld, f"degenerate rectangle: needs xmin < xmax, got xmin={_fmt(xmin)}, xmax={_fmt(xmax)}")
    if not zmin < zmax:
        raise ConfigError(fld, f"degenerate rectangle: needs zmin < zmax, got zmin={_fmt(zmin)}, zmax={_fmt(zmax)}")
    r = Rect(xmin, xmax, zmin, zmax)
    _check_inside(r, fld, W)
    return r


def _check_inside(r: Rect, fld: str, W: Rect) -> None:
    if r.xmin < W.xmin or r.xmax > W.xmax or r.zmin < W.zmin or r.zmax > W.zmax:
        raise ConfigError(
            fld,
            f"obstacle [{_fmt(r.xmin)}, {_fmt(r.xmax)}] x [{_fmt(r.zmin)}, {_fmt(r.zmax)}] leaves the bounds; "
            f"allowed x in [{_fmt(W.xmin)}, {_fmt(W.xmax)}], z in [{_fmt(W.zmin)}, {_fmt(W.zmax)}]",
        )


def _polygon_obstacle(value: Any, fld: str, W: Rect) -> ConvexPolygon:
    if isinstance(value, ConvexPolygon):
        raw: Any = value.vertices
    else:
        if not isinstance(value, Mapping):
            raise ConfigError(fld, "must be [xmin, xmax, zmin, zmax] or {\"polygon\": [[x, z], ...]}")
        for key in value:
            if key != "polygon":
                raise _unknown_key(key, ("polygon",), f"{fld}.")
        if "polygon" not in value:
            raise ConfigError(f"{fld}.polygon", "missing; a polygon obstacle is {\"polygon\": [[x, z], ...]}")
        raw = value["polygon"]
    pfld = f"{fld}.polygon"
    if isinstance(raw, (str, bytes, Mapping)) or not isinstance(raw, (Sequence, np.ndarray)):
        raise ConfigError(pfld, f"must be a list of [x, z] vertices, got {raw!r}")
    if len(raw) < 3:
        raise ConfigError(pfld, f"needs at least 3 vertices, got {len(raw)}")
    verts = np.array([_numbers(v, f"{pfld}[{k}]", 2, "[x, z]") for k, v in enumerate(raw)])
    area = _signed_area(verts)
    if abs(area) <= EPS:
        raise ConfigError(pfld, "degenerate polygon: its area is zero; vertices must span a convex region")
    if area < 0:
        verts = verts[::-1]
    n = len(verts)
    for k in range(n):
        a, b, c = verts[k], verts[(k + 1) % n], verts[(k + 2) % n]
        if np.hypot(*(b - a)) <= EPS:
            raise ConfigError(pfld, f"repeated vertex {list(map(_fmt, b))}; vertices must be distinct")
        cross = (b[0] - a[0]) * (c[1] - b[1]) - (b[1] - a[1]) * (c[0] - b[0])
        if cross < -EPS:
            raise ConfigError(pfld, "polygon is not convex; only convex polygons are allowed "
                                    "(split a concave obstacle into convex pieces)")
    # convex in turn signs; also reject self-intersecting "stars" (total turning > 2π)
    ang = np.arctan2(np.roll(verts, -1, 0)[:, 1] - verts[:, 1], np.roll(verts, -1, 0)[:, 0] - verts[:, 0])
    turning = np.mod(np.diff(np.append(ang, ang[0])), 2 * np.pi).sum()
    if turning > 2 * np.pi + 1e-6:
        raise ConfigError(pfld, "polygon is self-intersecting; only simple convex polygons are allowed")
    poly = ConvexPolygon(tuple((float(x), float(z)) for x, z in verts))
    _check_inside(poly.bounding_rect, fld, W)
    return poly


# --------------------------------------------------------------------------------------------
# The map
# --------------------------------------------------------------------------------------------


@dataclass(frozen=True)
class ObstacleMap:
    """Workspace, static obstacles, start and goal of one planning problem (thesis-notes §14.1).

    Parameters
    ----------
    bounds
        Workspace ``W`` as ``(xmin, xmax, zmin, zmax)`` in metres.
    obstacles
        :class:`Rect` / :class:`ConvexPolygon` obstacles (raw ``[xmin, xmax, zmin, zmax]`` lists
        and ``{"polygon": [...]}`` mappings are accepted and converted). Each must lie inside
        ``bounds``; they may overlap one another.
    start, goal
        Free points ``(x, z)`` inside ``bounds`` (not on or in any obstacle).
    name, description
        Free text.

    Raises
    ------
    ConfigError
        Naming the offending field (``bounds``, ``obstacles[2]``, ``start`` …) and the allowed range.
    """

    bounds: tuple[float, float, float, float]
    obstacles: tuple[Obstacle, ...]
    start: tuple[float, float]
    goal: tuple[float, float]
    name: str = ""
    description: str = ""
    _rects: np.ndarray = field(init=False, repr=False, compare=False)
    _polys: tuple[tuple[np.ndarray, np.ndarray, np.ndarray], ...] = field(init=False, repr=False, compare=False)

    # ---- construction ----------------------------------------------------------------------

    def __post_init__(self) -> None:
        xmin, xmax, zmin, zmax = _numbers(self.bounds, "bounds", 4, "[xmin, xmax, zmin, zmax]")
        if not xmin < xmax:
            raise ConfigError("bounds", f"needs xmin < xmax, got xmin={_fmt(xmin)}, xmax={_fmt(xmax)}")
        if not zmin < zmax:
            raise ConfigError("bounds", f"needs zmin < zmax, got zmin={_fmt(zmin)}, zmax={_fmt(zmax)}")
        W = Rect(xmin, xmax, zmin, zmax)
        raw_obs = self.obstacles
        if isinstance(raw_obs, (str, bytes, Mapping)) or not isinstance(raw_obs, (Sequence, np.ndarray)):
            raise ConfigError("obstacles", f"must be a list of obstacles, got {raw_obs!r}")
        obstacles: list[Obstacle] = []
        for k, ob in enumerate(raw_obs):
            fld = f"obstacles[{k}]"
            if isinstance(ob, (Rect,)) or (not isinstance(ob, (Mapping, ConvexPolygon))):
                obstacles.append(_rect_obstacle(ob, fld, W))
            else:
                obstacles.append(_polygon_obstacle(ob, fld, W))
        object.__setattr__(self, "bounds", W.as_tuple())
        object.__setattr__(self, "obstacles", tuple(obstacles))
        object.__setattr__(self, "name", _text(self.name, "name"))
        object.__setattr__(self, "description", _text(self.description, "description"))
        rects = [o.as_tuple() for o in obstacles if isinstance(o, Rect)]
        object.__setattr__(self, "_rects", np.array(rects, dtype=float).reshape(-1, 4))
        polys = []
        for o in obstacles:
            if isinstance(o, ConvexPolygon):
                v = o.as_array()
                e = np.roll(v, -1, axis=0) - v
                normals = np.column_stack([e[:, 1], -e[:, 0]])  # outward for counter-clockwise order
                offsets = np.einsum("ij,ij->i", normals, v)
                polys.append((v, normals, offsets))
        object.__setattr__(self, "_polys", tuple(polys))
        for key in ("start", "goal"):
            q = _numbers(getattr(self, key), key, 2, "[x, z]")
            object.__setattr__(self, key, q)
            self._check_free_point(q, key)

    def _check_free_point(self, q: tuple[float, ...], fld: str) -> None:
        W = self.workspace
        if not (W.xmin < q[0] < W.xmax and W.zmin < q[1] < W.zmax):
            raise ConfigError(
                fld,
                f"({_fmt(q[0])}, {_fmt(q[1])}) is outside the bounds; allowed x in "
                f"({_fmt(W.xmin)}, {_fmt(W.xmax)}), z in ({_fmt(W.zmin)}, {_fmt(W.zmax)}), strictly inside",
            )
        for k, ob in enumerate(self.obstacles):
            hit = ob.contains(q) if isinstance(ob, Rect) else _in_polygon(self._polys_of(ob), np.array([q]))[0]
            if hit:
                where = (f"[{_fmt(ob.xmin)}, {_fmt(ob.xmax)}] x [{_fmt(ob.zmin)}, {_fmt(ob.zmax)}]"
                         if isinstance(ob, Rect) else "a polygon")
                raise ConfigError(
                    fld,
                    f"({_fmt(q[0])}, {_fmt(q[1])}) lies in obstacles[{k}] ({where}); it must be a free point "
                    "(outside every obstacle, not on its edge)",
                )

    def _polys_of(self, poly: ConvexPolygon) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        idx = [o for o in self.obstacles if isinstance(o, ConvexPolygon)].index(poly)
        return self._polys[idx]

    @classmethod
    def from_dict(cls, d: Mapping[str, Any]) -> "ObstacleMap":
        """Map from its JSON-like dictionary (see the module docstring for the format).

        Raises
        ------
        ConfigError
            On unknown or missing keys, wrong lengths, non-finite numbers, degenerate or
            out-of-bounds obstacles, start/goal outside bounds or inside an obstacle.
        """
        if not isinstance(d, Mapping):
            raise ConfigError("map", f"must be a JSON object with keys {', '.join(_MAP_KEYS)}, got {type(d).__name__}")
        for key in d:
            if key not in _MAP_KEYS:
                raise _unknown_key(key, _MAP_KEYS)
        for key in _REQUIRED_KEYS:
            if key not in d:
                raise ConfigError(key, f"missing; required keys are {', '.join(_REQUIRED_KEYS)}")
        return cls(
            bounds=d["bounds"],
            obstacles=d.get("obstacles", ()),
            start=d["start"],
            goal=d["goal"],
            name=d.get("name", ""),
            description=d.get("description", ""),
        )

    @classmethod
    def from_json(cls, path: str | Path) -> "ObstacleMap":
        """Map from a JSON file; an unnamed map is named after the file stem."""
        path = Path(path)
        try:
            text = path.read_text(encoding="utf-8")
        except OSError as exc:
            raise ConfigError("map", f"cannot read map file {path}: {exc.strerror or exc}") from exc
        try:
            data = json.loads(text)
        except json.JSONDecodeError as exc:
            raise ConfigError("map", f"{path} is not valid JSON: {exc}") from exc
        if isinstance(data, dict) and "name" not in data:
            data = {"name": path.stem, **data}
        return cls.from_dict(data)

    def to_dict(self) -> dict[str, Any]:
        """JSON-ready dictionary; ``ObstacleMap.from_dict(m.to_dict()) == m``."""
        return {
            "name": self.name,
            "description": self.description,
            "bounds": list(self.bounds),
            "obstacles": [o.to_list() if isinstance(o, Rect) else o.to_dict() for o in self.obstacles],
            "start": list(self.start),
            "goal": list(self.goal),
        }

    def to_json(self, path: str | Path) -> None:
        """Write :meth:`to_dict` as indented JSON."""
        Path(path).write_text(json.dumps(self.to_dict(), indent=2) + "\n", encoding="utf-8")

    def with_points(self, *, start: Sequence[float] | None = None, goal: Sequence[float] | None = None) -> "ObstacleMap":
        """The same map with another start and/or goal (validated)."""
        return ObstacleMap(self.bounds, self.obstacles, tuple(start) if start is not None else self.start,
                           tuple(goal) if goal is not None else self.goal, self.name, self.description)

    def inflated(self, margin: float) -> "ObstacleMap":
        """Obstacles grown by ``margin`` (m) in x and z (Minkowski sum with a square), clipped to W.

        A conservative clearance for a vehicle of half-size ``margin``; the planner itself treats
        the vehicle as a point. Start and goal must still be free.
        """
        margin = _number(margin, "margin")
        if margin < 0:
            raise ConfigError("margin", f"must be >= 0, got {_fmt(margin)}")
        W = self.workspace
        out: list[Obstacle] = []
        for o in self.obstacles:
            if isinstance(o, Rect):
                out.append(Rect(max(o.xmin - margin, W.xmin), min(o.xmax + margin, W.xmax),
                                max(o.zmin - margin, W.zmin), min(o.zmax + margin, W.zmax)))
            else:
                pts = (o.as_array()[:, None, :] + margin * np.array([[-1, -1], [1, -1], [1, 1], [-1, 1]])).reshape(-1, 2)
                hull = _clip_to_slab(_clip_to_slab(_convex_hull(pts), 0, W.xmin, W.xmax), 1, W.zmin, W.zmax)
                out.append(ConvexPolygon(tuple(map(tuple, _convex_hull(hull)))))
        return ObstacleMap(self.bounds, tuple(out), self.start, self.goal,
                           self.name + (f" (+{margin:g} m)" if self.name else ""), self.description)

    # ---- properties ------------------------------------------------------------------------

    @property
    def workspace(self) -> Rect:
        """``W`` as a :class:`Rect`."""
        return Rect(*self.bounds)

    @property
    def rectangles(self) -> np.ndarray:
        """Rectangular obstacles as an ``(k, 4)`` array ``[xmin, xmax, zmin, zmax]`` (read-only copy)."""
        return self._rects.copy()

    @property
    def has_polygons(self) -> bool:
        """Whether any obstacle is a polygon."""
        return bool(self._polys)

    # ---- point queries ---------------------------------------------------------------------

    def free_mask(self, points: np.ndarray) -> np.ndarray:
        """Boolean mask of the points ``(N, 2)`` that are free: inside the closed W and outside every
        closed obstacle (a point on an obstacle edge is not free)."""
        p = np.asarray(points, dtype=float).reshape(-1, 2)
        x, z = p[:, 0], p[:, 1]
        W = self.workspace
        free = (W.xmin <= x) & (x <= W.xmax) & (W.zmin <= z) & (z <= W.zmax)
        if len(self._rects):
            r = self._rects
            inside = ((r[:, 0] <= x[:, None]) & (x[:, None] <= r[:, 1])
                      & (r[:, 2] <= z[:, None]) & (z[:, None] <= r[:, 3]))
            free &= ~inside.any(axis=1)
        for poly in self._polys:
            free &= ~_in_polygon(poly, p)
        return free

    def is_free(self, q: Sequence[float]) -> bool:
        """Whether the point ``q = (x, z)`` is in ``W_free`` (see :meth:`free_mask`)."""
        return bool(self.free_mask(np.asarray(q, dtype=float).reshape(1, 2))[0])

    def distances(self, points: np.ndarray, *, include_boundary: bool = False) -> tuple[np.ndarray, np.ndarray]:
        """Minimum distance from each point to the obstacle set, (5.3)–(5.4).

        Parameters
        ----------
        points
            ``(N, 2)`` points ``(x, z)``.
        include_boundary
            Also treat the complement of W as an obstacle (a point outside W then has distance 0).

        Returns
        -------
        d_min : ndarray, shape (N, 2)
            ``q − q_obs`` with ``q_obs`` the nearest obstacle point; zero for points in an obstacle;
            NaN when there is nothing to be near (no obstacles and ``include_boundary=False``).
        dist : ndarray, shape (N,)
            ``‖d_min‖``; 0 in (or on) an obstacle, ``inf`` when there is nothing to be near.
        """
        p = np.asarray(points, dtype=float).reshape(-1, 2)
        n = len(p)
        best = np.full(n, np.inf)
        vec = np.full((n, 2), np.nan)

        def offer(cand_vec: np.ndarray, cand: np.ndarray) -> None:
            better = cand < best
            best[better] = cand[better]
            vec[better] = cand_vec[better]

        if len(self._rects):
            r = self._rects
            nx = np.clip(p[:, 0:1], r[:, 0], r[:, 1])
            nz = np.clip(p[:, 1:2], r[:, 2], r[:, 3])
            dx, dz = p[:, 0:1] - nx, p[:, 1:2] - nz
            dd = np.hypot(dx, dz)
            k = np.argmin(dd, axis=1)
            rows = np.arange(n)
            offer(np.column_stack([dx[rows, k], dz[rows, k]]), dd[rows, k])
        for poly in self._polys:
            offer(*_polygon_distance(poly, p))
        if include_boundary:
            W = self.workspace
            x, z = p[:, 0], p[:, 1]
            side = np.column_stack([x - W.xmin, W.xmax - x, z - W.zmin, W.zmax - z])
            k = np.argmin(side, axis=1)
            dist = side[np.arange(n), k]
            bvec = np.zeros((n, 2))
            sign = np.array([1.0, -1.0, 1.0, -1.0])[k]
            axis = np.array([0, 0, 1, 1])[k]
            bvec[np.arange(n), axis] = sign * dist
            outside = dist <= 0
            bvec[outside] = 0.0
            offer(bvec, np.maximum(dist, 0.0))
        return vec, best

    def distance(self, q: Sequence[float], *, include_boundary: bool = False) -> tuple[np.ndarray, float]:
        """Minimum distance from ``q`` to the obstacle set, (5.3)–(5.4): ``(d_min, ‖d_min‖)``.

        ``d_min = q − q_obs`` points from the nearest obstacle point to ``q``. By default the
        workspace boundary is *not* an obstacle here (thesis-notes §14.2 [R]); see :meth:`distances`.
        """
        vec, dist = self.distances(np.asarray(q, dtype=float).reshape(1, 2), include_boundary=include_boundary)
        return vec[0], float(dist[0])

    def segment_free(self, a: Sequence[float], b: Sequence[float]) -> bool:
        """Whether the segment ``a → b`` stays in W and does not enter any obstacle interior
        (sliding along or touching an obstacle edge is allowed)."""
        a = np.asarray(a, dtype=float)
        b = np.asarray(b, dtype=float)
        W = self.workspace
        for q in (a, b):
            if not W.contains(q, tol=EPS):
                return False
        d = b - a
        for r in self._rects:
            normals = np.array([[-1.0, 0.0], [1.0, 0.0], [0.0, -1.0], [0.0, 1.0]])
            offsets = np.array([-r[0], r[1], -r[2], r[3]])
            if _segment_enters(normals, offsets, a, d):
                return False
        for _, normals, offsets in self._polys:
            if _segment_enters(normals, offsets, a, d):
                return False
        return True

    # ---- node expansion --------------------------------------------------------------------

    def clearance(self, rect: Rect | Sequence[float], *, axis: int, sense: int) -> float:
        """How far one side of an axis-aligned rectangle can move outwards before the rectangle's
        interior meets an obstacle interior or the rectangle leaves W (the contact distance of
        node expansion, §5.1.1). Exact; callers snap it to their step grid.

        Parameters
        ----------
        rect
            The free rectangle (``Rect`` or ``[xmin, xmax, zmin, zmax]``).
        axis
            0 to move an x-side (grow along x), 1 for a z-side.
        sense
            +1 moves the max side up, −1 moves the min side down.

        Returns
        -------
        float
            Non-negative distance in metres (0 if already in contact).
        """
        b = np.asarray(rect.as_tuple() if isinstance(rect, Rect) else rect, dtype=float)
        if axis not in (0, 1) or sense not in (1, -1):
            raise ValueError("axis must be 0 or 1 and sense +1 or -1")
        lo, hi = b[2 * axis], b[2 * axis + 1]
        olo, ohi = b[2 * (1 - axis)], b[2 * (1 - axis) + 1]
        W = np.array(self.bounds)
        gap = (W[2 * axis + 1] - hi) if sense > 0 else (lo - W[2 * axis])
        if len(self._rects):
            r = self._rects
            in_strip = (r[:, 2 * (1 - axis)] < ohi - EPS) & (r[:, 2 * (1 - axis) + 1] > olo + EPS)
            if sense > 0:
                ahead = in_strip & (r[:, 2 * axis + 1] > hi + EPS)
                if ahead.any():
                    gap = min(gap, float((r[ahead, 2 * axis] - hi).min()))
            else:
                ahead = in_strip & (r[:, 2 * axis] < lo - EPS)
                if ahead.any():
                    gap = min(gap, float((lo - r[ahead, 2 * axis + 1]).min()))
        for v, _, _ in self._polys:
            q = _clip_to_slab(v, 1 - axis, olo + EPS, ohi - EPS)
            if len(q) < 3 or abs(_signed_area(q)) <= EPS * EPS:
                continue
            amin, amax = q[:, axis].min(), q[:, axis].max()
            if sense > 0 and amax > hi + EPS:
                gap = min(gap, float(amin - hi))
            elif sense < 0 and amin < lo - EPS:
                gap = min(gap, float(lo - amax))
        return max(float(gap), 0.0)

    def rect_free(self, rect: Rect | Sequence[float]) -> bool:
        """Whether the rectangle lies in W (within ``EPS``) and its interior meets no obstacle interior."""
        b = np.asarray(rect.as_tuple() if isinstance(rect, Rect) else rect, dtype=float)
        W = self.bounds
        if b[0] < W[0] - EPS or b[1] > W[1] + EPS or b[2] < W[2] - EPS or b[3] > W[3] + EPS:
            return False
        if len(self._rects):
            r = self._rects
            ox = np.minimum(r[:, 1], b[1]) - np.maximum(r[:, 0], b[0])
            oz = np.minimum(r[:, 3], b[3]) - np.maximum(r[:, 2], b[2])
            if np.any((ox > EPS) & (oz > EPS)):
                return False
        for v, _, _ in self._polys:
            q = _clip_to_slab(_clip_to_slab(v, 0, b[0] + EPS, b[1] - EPS), 1, b[2] + EPS, b[3] - EPS)
            if len(q) >= 3 and abs(_signed_area(q)) > EPS * EPS:
                return False
        return True

    # ---- areas -----------------------------------------------------------------------------

    def obstacle_area(self) -> float:
        """Exact area of the union of the obstacles (m²); overlapping obstacles count once.

        Vertical-slab decomposition: between consecutive x-coordinates of vertices and edge
        crossings every obstacle's cross-section is an interval with linear ends and their order
        does not change, so the union length is linear in x and the midpoint rule is exact.
        """
        shapes = [np.array([[o.xmin, o.zmin], [o.xmax, o.zmin], [o.xmax, o.zmax], [o.xmin, o.zmax]])
                  if isinstance(o, Rect) else o.as_array() for o in self.obstacles]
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
        xs.append(a[:, None, 0].repeat(len(a), axis=1)[ok] + t[ok] * d1[..., 0].repeat(len(a), axis=1)[ok])
        grid = np.unique(np.concatenate(xs))
        total = 0.0
        for x0, x1 in zip(grid[:-1], grid[1:]):
            if x1 - x0 <= 0:
                continue
            xm = 0.5 * (x0 + x1)
            spans = [s for s in (_cross_section(v, xm) for v in shapes) if s is not None]
            if spans:
                spans.sort()
                length, lo, hi = 0.0, spans[0][0], spans[0][1]
                for s_lo, s_hi in spans[1:]:
                    if s_lo > hi:
                        length += hi - lo
                        lo, hi = s_lo, s_hi
                    else:
                        hi = max(hi, s_hi)
                total += (x1 - x0) * (length + hi - lo)
        return float(total)

    def free_area(self) -> float:
        """Exact area of ``W_free`` (m²): ``area(W) − area(∪ obstacles)`` (obstacles lie inside W)."""
        return self.workspace.area - self.obstacle_area()


def _cross_section(v: np.ndarray, x: float) -> tuple[float, float] | None:
    """``[zmin, zmax]`` of a convex polygon on the vertical line through ``x`` (``None`` if missed)."""
    if not (v[:, 0].min() < x < v[:, 0].max()):
        return None
    w = np.roll(v, -1, axis=0)
    cross = (v[:, 0] - x) * (w[:, 0] - x) <= 0
    cross &= v[:, 0] != w[:, 0]
    t = (x - v[cross, 0]) / (w[cross, 0] - v[cross, 0])
    z = v[cross, 1] + t * (w[cross, 1] - v[cross, 1])
    return float(z.min()), float(z.max())


# --------------------------------------------------------------------------------------------
# Geometry kernels
# --------------------------------------------------------------------------------------------


def union_area(rects: np.ndarray) -> float:
    """Exact area of the union of axis-aligned rectangles ``(k, 4)`` ``[xmin, xmax, zmin, zmax]``
    (coordinate compression: a cell of the grid of all edges is either in or out)."""
    r = np.asarray(rects, dtype=float).reshape(-1, 4)
    if not len(r):
        return 0.0
    xs = np.unique(r[:, :2])
    zs = np.unique(r[:, 2:])
    covered = np.zeros((len(xs) - 1, len(zs) - 1), dtype=bool)
    ix0, ix1 = np.searchsorted(xs, r[:, 0]), np.searchsorted(xs, r[:, 1])
    iz0, iz1 = np.searchsorted(zs, r[:, 2]), np.searchsorted(zs, r[:, 3])
    for a, b, c, d in zip(ix0, ix1, iz0, iz1):
        covered[a:b, c:d] = True
    cell = np.outer(np.diff(xs), np.diff(zs))
    return float(cell[covered].sum())


def _in_polygon(poly: tuple[np.ndarray, np.ndarray, np.ndarray], p: np.ndarray) -> np.ndarray:
    """Points in the closed convex polygon."""
    _, normals, offsets = poly
    return np.all(p @ normals.T - offsets <= 0.0, axis=1)


def _polygon_distance(poly: tuple[np.ndarray, np.ndarray, np.ndarray], p: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    v = poly[0]
    a = v[None, :, :]
    e = (np.roll(v, -1, axis=0) - v)[None, :, :]
    t = np.clip(np.einsum("nkj,nkj->nk", p[:, None, :] - a, np.broadcast_to(e, (len(p),) + e.shape[1:]))
                / np.einsum("kj,kj->k", e[0], e[0]), 0.0, 1.0)
    nearest = a + t[..., None] * e
    diff = p[:, None, :] - nearest
    dd = np.hypot(diff[..., 0], diff[..., 1])
    k = np.argmin(dd, axis=1)
    rows = np.arange(len(p))
    vec, dist = diff[rows, k], dd[rows, k]
    inside = _in_polygon(poly, p)
    vec[inside] = 0.0
    dist = np.where(inside, 0.0, dist)
    return vec, dist


def _clip_to_slab(v: np.ndarray, axis: int, lo: float, hi: float) -> np.ndarray:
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


def _segment_enters(normals: np.ndarray, offsets: np.ndarray, a: np.ndarray, d: np.ndarray) -> bool:
    """Cyrus–Beck: does ``a + t d``, t ∈ [0, 1], meet the open convex set ``normals·p < offsets``?"""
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


def _convex_hull(points: np.ndarray) -> np.ndarray:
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


# --------------------------------------------------------------------------------------------
# Shipped maps
# --------------------------------------------------------------------------------------------


def list_maps() -> tuple[str, ...]:
    """Names of the shipped maps in ``static/maps``.

    Raises
    ------
    ConfigError
        ``map`` when there are none: the installation lacks its data.
    """
    names = tuple(sorted(p.stem for p in MAPS_DIR.glob("*.json")))
    if not names:
        raise ConfigError("map", f"no shipped maps in {MAPS_DIR}: this installation lacks "
                          "its data (static/maps); reinstall appendage-workbench")
    return names


def load_shipped_map(name: Any) -> ObstacleMap:
    """A shipped map by its name only (never a path): what a browser may choose.

    Raises
    ------
    ConfigError
        ``map`` unless ``name`` is one of :func:`list_maps`.
    """
    available = list_maps()
    if not isinstance(name, str) or name not in available:
        hint = difflib.get_close_matches(str(name)[:100], available, n=1)
        extra = f"; did you mean {hint[0]!r}?" if hint else ""
        raise ConfigError("map", f"{str(name)[:100]!r} is not a shipped map; choose one of "
                          f"{', '.join(available)}{extra}")
    return ObstacleMap.from_json(MAPS_DIR / f"{name}.json")


def load_map(name_or_path: str | Path) -> ObstacleMap:
    """A shipped map by name (``"thesis"``, ``"narrow_passage"``, ``"cluttered"``) or a JSON file path.

    Raises
    ------
    ConfigError
        ``map`` when the name is unknown or the file is unreadable, or the field of the first
        validation failure.
    """
    p = Path(name_or_path)
    if p.suffix == ".json" or p.exists():
        return ObstacleMap.from_json(p)
    candidate = MAPS_DIR / f"{name_or_path}.json"
    if candidate.exists():
        return ObstacleMap.from_json(candidate)
    available = list_maps()
    hint = difflib.get_close_matches(str(name_or_path), available, n=1)
    extra = f"; did you mean {hint[0]!r}?" if hint else ""
    raise ConfigError("map", f"unknown map {str(name_or_path)!r}; available: {', '.join(available)}{extra}")
