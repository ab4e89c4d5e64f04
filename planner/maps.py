"""Obstacle maps for the MPC-Graph planner (thesis Chapter 5, thesis-notes §14.1, §14.5, §14.6).

A map is data: an axis-aligned workspace ``W``, static obstacles, a start and a goal. The
planner only uses point-set queries on it — membership, minimum distance (5.3)–(5.4) — plus
the contact distance of a growing axis-aligned box (node expansion, §5.1.1).

Two kinds, told apart by the length of ``bounds``:

* :class:`ObstacleMap` — planar, in the vertical x–z plane (the bi-rotors). JSON::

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

* :class:`~planner.maps3d.ObstacleMap3D` — 3-D (the quadrotors), ``bounds`` ``[xmin, xmax,
  ymin, ymax, zmin, zmax]``, box obstacles ``[xmin, xmax, ymin, ymax, zmin, zmax]``, start and
  goal ``[x, y, z]``; z is up (thesis-notes §14.6).

Obstacles are closed sets: a point on an obstacle face is *not* free (its obstacle distance is
0). Nodes of the cover may touch obstacles (their interiors must not meet). The workspace
boundary is not an obstacle for :meth:`MapBase.distance` unless ``include_boundary=True``
(thesis-notes §14.2 [R]: the circle radius of Algorithm 1 uses obstacle distance only, the
square is then clipped to W); it *is* a wall for :meth:`MapBase.clearance` (node expansion).
"""

from __future__ import annotations

import json
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, ClassVar, Union

import numpy as np

import static
from models.errors import ConfigError, did_you_mean

from . import fields
from .boxes import (EPS, AxisBox, Rect, box_class, contact_distance, interior_meets,
                    nearest_vectors, union_measure)
from .polygons import (ConvexPolygon, Halfplanes, clip_to_slab, convex_hull, has_area,
                       polygon_distances, polygon_obstacle, segment_enters)
from .polygons import union_area as polygons_union_area

__all__ = [
    "EPS",
    "MAPS_DIR",
    "ConvexPolygon",
    "MapBase",
    "ObstacleMap",
    "Rect",
    "check_shipped_map",
    "list_maps",
    "load_map",
    "load_shipped_map",
    "map_from_dict",
    "union_area",
]

MAPS_DIR = static.folder("maps")
"""Folder of the shipped maps (``static/maps/*.json``), found through the installed package."""

Obstacle = Union[Rect, ConvexPolygon]


# --------------------------------------------------------------------------------------------
# What every map does: workspace, box obstacles, start and goal (any dimension)
# --------------------------------------------------------------------------------------------


@dataclass(frozen=True)
class MapBase:
    """Workspace, static obstacles, start and goal of one planning problem (thesis-notes §14.1).

    The dimension-generic part of :class:`ObstacleMap` (planar) and
    :class:`~planner.maps3d.ObstacleMap3D`: validation, box obstacles and every query the
    planner makes. Subclasses set :attr:`dim`, :attr:`axes` and may add obstacle shapes
    (the planar map's polygons) through the ``_extra_*`` hooks.

    Raises
    ------
    ConfigError
        Naming the offending field (``bounds``, ``obstacles[2]``, ``start`` …) and the
        allowed range.
    """

    dim: ClassVar[int]
    axes: ClassVar[tuple[str, ...]]
    box_word: ClassVar[str]

    bounds: tuple[float, ...]
    obstacles: tuple[Any, ...]
    start: tuple[float, ...]
    goal: tuple[float, ...]
    name: str = ""
    description: str = ""
    _boxes: np.ndarray = field(init=False, repr=False, compare=False)

    # ---- construction ----------------------------------------------------------------------

    def __post_init__(self) -> None:
        W = fields.workspace_bounds(self.bounds, self.axes)
        if not fields.sequence(self.obstacles):
            raise ConfigError("obstacles", f"must be a list of obstacles, got {self.obstacles!r}")
        obstacles = tuple(self._obstacle(ob, f"obstacles[{k}]", W)
                          for k, ob in enumerate(self.obstacles))
        object.__setattr__(self, "bounds", W)
        object.__setattr__(self, "obstacles", obstacles)
        object.__setattr__(self, "name", fields.text(self.name, "name"))
        object.__setattr__(self, "description", fields.text(self.description, "description"))
        boxes = [o.as_tuple() for o in obstacles if isinstance(o, AxisBox)]
        object.__setattr__(self, "_boxes", np.array(boxes, dtype=float).reshape(-1, 2 * self.dim))
        self._prepare()
        for key in ("start", "goal"):
            q = fields.free_point(getattr(self, key), key, W, self.axes)
            object.__setattr__(self, key, q)
            self._check_free_point(q, key)

    def _obstacle(self, value: Any, fld: str, W: tuple[float, ...]) -> Any:
        """One validated obstacle (a box; the planar map also takes polygons)."""
        if isinstance(value, AxisBox):
            value = value.as_tuple()
        bounds = fields.box_bounds(value, fld, W, self.axes, self.box_word)
        return box_class(self.dim)(*bounds)

    def _prepare(self) -> None:
        """Precompute the query data of non-box obstacles (planar polygons)."""

    def _check_free_point(self, q: tuple[float, ...], fld: str) -> None:
        for k, ob in enumerate(self.obstacles):
            if self._obstacle_holds(k, ob, q):
                raise fields.in_obstacle_error(q, fld, k, self._describe(ob))

    def _obstacle_holds(self, k: int, ob: Any, q: tuple[float, ...]) -> bool:
        return ob.contains(q)

    def _describe(self, ob: Any) -> str:
        b = ob.as_tuple()
        return " x ".join(f"[{fields.fmt(b[2 * i])}, {fields.fmt(b[2 * i + 1])}]"
                          for i in range(self.dim))

    @classmethod
    def from_dict(cls, d: Mapping[str, Any]) -> "MapBase":
        """Map from its JSON-like dictionary (see the module docstring for the format).

        Raises
        ------
        ConfigError
            On unknown or missing keys, wrong lengths, non-finite numbers, degenerate or
            out-of-bounds obstacles, start/goal outside bounds or inside an obstacle.
        """
        return cls(**fields.map_fields(d))

    @classmethod
    def from_json(cls, path: str | Path) -> "MapBase":
        """Map from a JSON file; an unnamed map is named after the file stem."""
        return cls.from_dict(fields.read_json(path))

    def to_dict(self) -> dict[str, Any]:
        """JSON-ready dictionary; ``type(m).from_dict(m.to_dict()) == m``."""
        return {
            "name": self.name,
            "description": self.description,
            "bounds": list(self.bounds),
            "obstacles": [o.to_list() if isinstance(o, AxisBox) else o.to_dict()
                          for o in self.obstacles],
            "start": list(self.start),
            "goal": list(self.goal),
        }

    def to_json(self, path: str | Path) -> None:
        """Write :meth:`to_dict` as indented JSON."""
        Path(path).write_text(json.dumps(self.to_dict(), indent=2) + "\n", encoding="utf-8")

    def with_points(self, *, start: Sequence[float] | None = None,
                    goal: Sequence[float] | None = None) -> "MapBase":
        """The same map with another start and/or goal (validated)."""
        return type(self)(self.bounds, self.obstacles,
                          tuple(start) if start is not None else self.start,
                          tuple(goal) if goal is not None else self.goal,
                          self.name, self.description)

    def inflated(self, margin: float) -> "MapBase":
        """Obstacles grown by ``margin`` (m) along every axis (Minkowski sum with a cube),
        clipped to W.

        A conservative clearance for a vehicle of half-size ``margin``; the planner itself
        treats the vehicle as a point. Start and goal must still be free.
        """
        margin = fields.number(margin, "margin")
        if margin < 0:
            raise ConfigError("margin", f"must be >= 0, got {fields.fmt(margin)}")
        out = tuple(self._inflate(o, margin) for o in self.obstacles)
        return type(self)(self.bounds, out, self.start, self.goal,
                          self.name + (f" (+{margin:g} m)" if self.name else ""),
                          self.description)

    def _inflate(self, ob: Any, margin: float) -> Any:
        W = np.asarray(self.bounds)
        b = ob.as_array()
        grown = np.empty_like(b)
        grown[0::2] = np.maximum(b[0::2] - margin, W[0::2])
        grown[1::2] = np.minimum(b[1::2] + margin, W[1::2])
        return type(ob)(*map(float, grown))

    # ---- properties ------------------------------------------------------------------------

    @property
    def workspace(self) -> AxisBox:
        """``W`` as a :class:`~planner.boxes.Rect` (planar) or :class:`~planner.boxes.Box`."""
        return box_class(self.dim)(*self.bounds)

    @property
    def boxes(self) -> np.ndarray:
        """Box obstacles as a ``(k, 2·dim)`` array of interleaved bounds (a copy)."""
        return self._boxes.copy()

    # ---- point queries ---------------------------------------------------------------------

    def free_mask(self, points: np.ndarray) -> np.ndarray:
        """Boolean mask of the points ``(N, dim)`` that are free: inside the closed W and
        outside every closed obstacle (a point on an obstacle face is not free)."""
        p = np.asarray(points, dtype=float).reshape(-1, self.dim)
        W = np.asarray(self.bounds)
        free = np.all((W[0::2] <= p) & (p <= W[1::2]), axis=1)
        if len(self._boxes):
            r = self._boxes
            inside = np.all((r[None, :, 0::2] <= p[:, None, :])
                            & (p[:, None, :] <= r[None, :, 1::2]), axis=2)
            free &= ~inside.any(axis=1)
        return free & ~self._extra_inside(p)

    def _extra_inside(self, p: np.ndarray) -> np.ndarray:
        """Points in a non-box obstacle."""
        return np.zeros(len(p), dtype=bool)

    def is_free(self, q: Sequence[float]) -> bool:
        """Whether the point ``q`` is in ``W_free`` (see :meth:`free_mask`)."""
        return bool(self.free_mask(np.asarray(q, dtype=float).reshape(1, self.dim))[0])

    def distances(self, points: np.ndarray, *, include_boundary: bool = False
                  ) -> tuple[np.ndarray, np.ndarray]:
        """Minimum distance from each point to the obstacle set, (5.3)–(5.4).

        Parameters
        ----------
        points
            ``(N, dim)`` points.
        include_boundary
            Also treat the complement of W as an obstacle (a point outside W then has
            distance 0).

        Returns
        -------
        d_min : ndarray, shape (N, dim)
            ``q − q_obs`` with ``q_obs`` the nearest obstacle point; zero for points in an
            obstacle; NaN when there is nothing to be near (no obstacles and
            ``include_boundary=False``).
        dist : ndarray, shape (N,)
            ``‖d_min‖``; 0 in (or on) an obstacle, ``inf`` when there is nothing to be near.
        """
        p = np.asarray(points, dtype=float).reshape(-1, self.dim)
        n = len(p)
        best = np.full(n, np.inf)
        vec = np.full((n, self.dim), np.nan)

        def offer(cand_vec: np.ndarray, cand: np.ndarray) -> None:
            better = cand < best
            best[better] = cand[better]
            vec[better] = cand_vec[better]

        if len(self._boxes):
            offer(*nearest_vectors(p, self._boxes))
        for cand in self._extra_distances(p):
            offer(*cand)
        if include_boundary:
            offer(*self._boundary_vectors(p))
        return vec, best

    def _extra_distances(self, p: np.ndarray) -> list[tuple[np.ndarray, np.ndarray]]:
        """``(d_min, dist)`` candidates of the non-box obstacles."""
        return []

    def _boundary_vectors(self, p: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Distance to the complement of W: to the nearest face, 0 outside."""
        W = np.asarray(self.bounds)
        n = len(p)
        side = np.empty((n, 2 * self.dim))
        side[:, 0::2] = p - W[0::2]
        side[:, 1::2] = W[1::2] - p
        k = np.argmin(side, axis=1)
        dist = side[np.arange(n), k]
        bvec = np.zeros((n, self.dim))
        sign = np.tile([1.0, -1.0], self.dim)[k]
        bvec[np.arange(n), k // 2] = sign * dist
        bvec[dist <= 0] = 0.0
        return bvec, np.maximum(dist, 0.0)

    def distance(self, q: Sequence[float], *, include_boundary: bool = False
                 ) -> tuple[np.ndarray, float]:
        """Minimum distance from ``q`` to the obstacle set, (5.3)–(5.4): ``(d_min, ‖d_min‖)``.

        ``d_min = q − q_obs`` points from the nearest obstacle point to ``q``. By default the
        workspace boundary is *not* an obstacle here (thesis-notes §14.2 [R]); see
        :meth:`distances`.
        """
        vec, dist = self.distances(np.asarray(q, dtype=float).reshape(1, self.dim),
                                   include_boundary=include_boundary)
        return vec[0], float(dist[0])

    # ---- node expansion --------------------------------------------------------------------

    def clearance(self, box: AxisBox | Sequence[float], *, axis: int, sense: int) -> float:
        """How far one face of an axis-aligned box can move outwards before the box's interior
        meets an obstacle interior or the box leaves W (the contact distance of node
        expansion, §5.1.1). Exact; callers snap it to their step grid.

        Parameters
        ----------
        box
            The free box (``Rect``/``Box`` or its interleaved bounds).
        axis
            The axis along which it grows (0 = x, then z planar or y, z in 3-D).
        sense
            +1 moves the max face up, −1 moves the min face down.

        Returns
        -------
        float
            Non-negative distance in metres (0 if already in contact).
        """
        b = np.asarray(box.as_tuple() if isinstance(box, AxisBox) else box, dtype=float)
        if axis not in range(self.dim) or sense not in (1, -1):
            raise ValueError(f"axis must be in 0…{self.dim - 1} and sense +1 or -1")
        gap = contact_distance(b, self._boxes, self.bounds, axis=axis, sense=sense)
        return max(min(gap, self._extra_clearance(b, axis, sense)), 0.0)

    def _extra_clearance(self, b: np.ndarray, axis: int, sense: int) -> float:
        """Contact distance of the non-box obstacles (``inf`` when none is ahead)."""
        return float("inf")

    def box_free(self, box: AxisBox | Sequence[float]) -> bool:
        """Whether the box lies in W (within ``EPS``) and its interior meets no obstacle
        interior."""
        b = np.asarray(box.as_tuple() if isinstance(box, AxisBox) else box, dtype=float)
        W = np.asarray(self.bounds)
        if np.any(b[0::2] < W[0::2] - EPS) or np.any(b[1::2] > W[1::2] + EPS):
            return False
        if interior_meets(b, self._boxes).any():
            return False
        return not self._extra_meets(b)

    def _extra_meets(self, b: np.ndarray) -> bool:
        """Whether the box's interior meets a non-box obstacle."""
        return False

    # ---- measures --------------------------------------------------------------------------

    def obstacle_measure(self) -> float:
        """Exact area (planar, m²) or volume (3-D, m³) of the union of the obstacles;
        overlapping obstacles count once."""
        return union_measure(self._boxes)

    def free_measure(self) -> float:
        """Exact measure of ``W_free``: ``measure(W) − measure(∪ obstacles)`` (the obstacles
        lie inside W)."""
        return self.workspace.measure - self.obstacle_measure()


# --------------------------------------------------------------------------------------------
# Planar maps: rectangles and convex polygons in the x–z plane
# --------------------------------------------------------------------------------------------


@dataclass(frozen=True)
class ObstacleMap(MapBase):
    """A planar map in the vertical x–z plane (thesis-notes §14.1).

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
        Naming the offending field (``bounds``, ``obstacles[2]``, ``start`` …) and the allowed
        range.
    """

    dim: ClassVar[int] = 2
    axes: ClassVar[tuple[str, ...]] = ("x", "z")
    box_word: ClassVar[str] = "rectangle"

    _polys: tuple[Halfplanes, ...] = field(init=False, repr=False, compare=False)

    def _obstacle(self, value: Any, fld: str, W: tuple[float, ...]) -> Any:
        if isinstance(value, Rect) or not isinstance(value, (Mapping, ConvexPolygon)):
            return super()._obstacle(value, fld, W)
        return polygon_obstacle(value, fld, W)

    def _prepare(self) -> None:
        polys = tuple(Halfplanes.of(o) for o in self.obstacles if isinstance(o, ConvexPolygon))
        object.__setattr__(self, "_polys", polys)

    def _obstacle_holds(self, k: int, ob: Any, q: tuple[float, ...]) -> bool:
        if isinstance(ob, Rect):
            return ob.contains(q)
        rank = sum(isinstance(o, ConvexPolygon) for o in self.obstacles[:k])
        return bool(self._polys[rank].inside(np.array([q]))[0])

    def _describe(self, ob: Any) -> str:
        return super()._describe(ob) if isinstance(ob, Rect) else "a polygon"

    def _inflate(self, ob: Any, margin: float) -> Any:
        if isinstance(ob, Rect):
            return super()._inflate(ob, margin)
        W = self.workspace
        corners = margin * np.array([[-1, -1], [1, -1], [1, 1], [-1, 1]])
        pts = (ob.as_array()[:, None, :] + corners).reshape(-1, 2)
        hull = clip_to_slab(clip_to_slab(convex_hull(pts), 0, W.xmin, W.xmax),
                            1, W.zmin, W.zmax)
        return ConvexPolygon(tuple(map(tuple, convex_hull(hull))))

    @property
    def workspace(self) -> Rect:
        """``W`` as a :class:`Rect`."""
        return Rect(*self.bounds)

    @property
    def rectangles(self) -> np.ndarray:
        """Rectangular obstacles as an ``(k, 4)`` array ``[xmin, xmax, zmin, zmax]`` (a copy)."""
        return self._boxes.copy()

    @property
    def has_polygons(self) -> bool:
        """Whether any obstacle is a polygon."""
        return bool(self._polys)

    def _extra_inside(self, p: np.ndarray) -> np.ndarray:
        hit = np.zeros(len(p), dtype=bool)
        for poly in self._polys:
            hit |= poly.inside(p)
        return hit

    def _extra_distances(self, p: np.ndarray) -> list[tuple[np.ndarray, np.ndarray]]:
        return [polygon_distances(poly, p) for poly in self._polys]

    def _extra_clearance(self, b: np.ndarray, axis: int, sense: int) -> float:
        lo, hi = b[2 * axis], b[2 * axis + 1]
        olo, ohi = b[2 * (1 - axis)], b[2 * (1 - axis) + 1]
        gap = float("inf")
        for poly in self._polys:
            q = clip_to_slab(poly.vertices, 1 - axis, olo + EPS, ohi - EPS)
            if not has_area(q):
                continue
            amin, amax = q[:, axis].min(), q[:, axis].max()
            if sense > 0 and amax > hi + EPS:
                gap = min(gap, float(amin - hi))
            elif sense < 0 and amin < lo - EPS:
                gap = min(gap, float(lo - amax))
        return gap

    def _extra_meets(self, b: np.ndarray) -> bool:
        for poly in self._polys:
            q = clip_to_slab(clip_to_slab(poly.vertices, 0, b[0] + EPS, b[1] - EPS),
                             1, b[2] + EPS, b[3] - EPS)
            if has_area(q):
                return True
        return False

    def rect_free(self, rect: Rect | Sequence[float]) -> bool:
        """:meth:`box_free` under its planar name."""
        return self.box_free(rect)

    def segment_free(self, a: Sequence[float], b: Sequence[float]) -> bool:
        """Whether the segment ``a → b`` stays in W and does not enter any obstacle interior
        (sliding along or touching an obstacle edge is allowed)."""
        a = np.asarray(a, dtype=float)
        b = np.asarray(b, dtype=float)
        W = self.workspace
        if not (W.contains(a, tol=EPS) and W.contains(b, tol=EPS)):
            return False
        d = b - a
        normals = np.array([[-1.0, 0.0], [1.0, 0.0], [0.0, -1.0], [0.0, 1.0]])
        for r in self._boxes:
            if segment_enters(normals, np.array([-r[0], r[1], -r[2], r[3]]), a, d):
                return False
        return not any(segment_enters(poly.normals, poly.offsets, a, d) for poly in self._polys)

    def obstacle_measure(self) -> float:
        """Exact area of the union of the obstacles, polygons included (vertical slabs)."""
        shapes = [np.array([[o.xmin, o.zmin], [o.xmax, o.zmin], [o.xmax, o.zmax],
                            [o.xmin, o.zmax]])
                  if isinstance(o, Rect) else o.as_array() for o in self.obstacles]
        return polygons_union_area(shapes)

    def obstacle_area(self) -> float:
        """Exact area of the union of the obstacles (m²); overlapping obstacles count once."""
        return self.obstacle_measure()

    def free_area(self) -> float:
        """Exact area of ``W_free`` (m²): ``area(W) − area(∪ obstacles)``."""
        return self.free_measure()


def union_area(rects: np.ndarray) -> float:
    """Exact area of the union of axis-aligned rectangles ``(k, 4)`` ``[xmin, xmax, zmin,
    zmax]`` (coordinate compression: a cell of the grid of all edges is either in or out)."""
    return union_measure(np.asarray(rects, dtype=float).reshape(-1, 4))


# --------------------------------------------------------------------------------------------
# Shipped maps and loading
# --------------------------------------------------------------------------------------------


def _dimension_of(data: Any) -> int:
    """2 or 3, by the length of ``bounds`` (the map contract); 2 when that cannot tell, so
    that the planar validation names what is wrong."""
    bounds = data.get("bounds") if isinstance(data, Mapping) else None
    return 3 if fields.sequence(bounds) and len(bounds) == 6 else 2


def map_from_dict(data: Any) -> MapBase:
    """A planar or a 3-D map from its JSON-like dictionary, told apart by ``len(bounds)``
    (4 or 6).

    Raises
    ------
    ConfigError
        As :meth:`MapBase.from_dict`.
    """
    if _dimension_of(data) == 3:
        from .maps3d import ObstacleMap3D

        return ObstacleMap3D.from_dict(data)
    return ObstacleMap.from_dict(data)


def map_from_json(path: str | Path) -> MapBase:
    """A planar or a 3-D map from a JSON file (see :func:`map_from_dict`)."""
    return map_from_dict(fields.read_json(path))


def _shipped_dimension(path: Path) -> int:
    try:
        return _dimension_of(json.loads(path.read_text(encoding="utf-8")))
    except (OSError, json.JSONDecodeError):
        return 2  # a broken shipped file is reported when it is loaded


def list_maps(dimension: int | None = 2) -> tuple[str, ...]:
    """Names of the shipped maps in ``static/maps``.

    Parameters
    ----------
    dimension
        2 (default: the planar maps the bi-rotors fly), 3 (the quadrotors' maps), or
        ``None`` for all.

    Raises
    ------
    ConfigError
        ``map`` when there are none: the installation lacks its data.
    """
    paths = sorted(MAPS_DIR.glob("*.json"))
    if not paths:
        raise ConfigError("map", f"no shipped maps in {MAPS_DIR}: this installation lacks "
                          "its data (static/maps); reinstall appendage-workbench")
    return tuple(p.stem for p in paths
                 if dimension is None or _shipped_dimension(p) == dimension)


def check_shipped_map(name: Any, *, dimension: int | None = 2, field: str = "map") -> str:
    """``name`` if it is a shipped map's name (never a path): what a browser may choose.

    Parameters
    ----------
    name
        One of :func:`list_maps` (``dimension``).
    dimension
        As :func:`list_maps`: planar maps by default.
    field
        The field named in the error (``planner.map`` in the browser).

    Raises
    ------
    ConfigError
        ``field`` unless ``name`` is one of :func:`list_maps`, with a suggestion.
    """
    available = list_maps(dimension)
    if isinstance(name, str) and name in available:
        return name
    if isinstance(name, str) and name in list_maps(None):
        kind = {2: "planar", 3: "3-D"}
        raise ConfigError(field, f"{name!r} is a {kind[5 - dimension]} map; a "
                                 f"{kind[dimension]} one is needed: choose one of "
                                 f"{', '.join(available)}")
    raise ConfigError(field, f"{str(name)[:100]!r} is not a shipped map"
                             f"{did_you_mean(name, available)}; choose one of "
                             f"{', '.join(available)}")


def load_shipped_map(name: Any, *, dimension: int | None = 2, field: str = "map") -> MapBase:
    """A shipped map by its name only (never a path), checked by :func:`check_shipped_map`."""
    return map_from_json(MAPS_DIR / f"{check_shipped_map(name, dimension=dimension, field=field)}"
                                    ".json")


def load_map(name_or_path: str | Path) -> MapBase:
    """A shipped map by name (``"thesis"``, ``"wall_window"`` …) or a JSON file path; planar
    or 3-D by the length of its ``bounds``.

    Raises
    ------
    ConfigError
        ``map`` when the name is unknown or the file is unreadable, or the field of the first
        validation failure.
    """
    p = Path(name_or_path)
    if p.suffix == ".json" or p.exists():
        return map_from_json(p)
    candidate = MAPS_DIR / f"{name_or_path}.json"
    if candidate.exists():
        return map_from_json(candidate)
    available = list_maps(None)
    raise ConfigError("map", f"unknown map {str(name_or_path)!r}"
                             f"{did_you_mean(name_or_path, available)}; available: "
                             f"{', '.join(available)}")
