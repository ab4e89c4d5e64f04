"""MPC-Graph motion planner, geometric half (thesis Chapter 5, thesis-notes §14.1–§14.3, §14.6).

Obstacle maps as data, Algorithm 1 (sampling-based neighbourhood graph of axis-aligned boxes
with Bayesian termination) and Dijkstra over the overlap graph with the cost (5.6). The same
code covers planar maps (rectangles in the x–z plane, the bi-rotors) and 3-D maps (boxes, z
up, the quadrotors). The A-MPC tracking loop (Algorithm 2, :mod:`planner.motion`) builds on
:meth:`Cover.find_node`, :meth:`Cover.with_grown_node`, :meth:`PathPlan.next`,
:meth:`PathPlan.locate` and the overlap centroids :attr:`PathPlan.references`.

Modules: ``boxes`` (boxes in any dimension and their kernels), ``fields`` (map validation),
``polygons`` (planar polygon obstacles), ``maps`` (planar maps, loading), ``maps3d`` (3-D
maps), ``cover`` (Algorithm 1), ``graph`` (Dijkstra), ``motion`` (Algorithm 2),
``montecarlo`` (batches through an executor).

Layering: knows ``models.errors`` only; never imports ``workbench``.

>>> import planner
>>> m = planner.load_map("thesis")
>>> cover = planner.build_cover(m, seed=1)
>>> plan = planner.plan_path(cover)
>>> plan.found, plan.nodes[0].contains(m.start), plan.nodes[-1].contains(m.goal)
(True, True, True)
"""

from __future__ import annotations

from .boxes import AxisBox, Box, union_measure
from .cover import (MIN_CLEARANCE, SAMPLE_ACCEPTED, SAMPLE_COVERED, SAMPLE_IN_OBSTACLE, Cover,
                    CoverParameters, build_cover, grow_node, required_failures)
from .graph import NodeGraph, PathPlan, build_graph, edge_cost, plan_path
from .maps import (EPS, MAPS_DIR, ConvexPolygon, MapBase, ObstacleMap, Rect, list_maps,
                   load_map, load_shipped_map, map_from_dict, union_area)
from .maps3d import ObstacleMap3D

__all__ = [
    "EPS", "MAPS_DIR", "MIN_CLEARANCE", "SAMPLE_ACCEPTED", "SAMPLE_COVERED", "SAMPLE_IN_OBSTACLE",
    "AxisBox", "Box", "ConvexPolygon", "Cover", "CoverParameters", "MapBase", "NodeGraph",
    "ObstacleMap", "ObstacleMap3D", "PathPlan", "Rect", "build_cover", "build_graph",
    "edge_cost", "grow_node", "list_maps", "load_map", "load_shipped_map", "map_from_dict",
    "plan_path", "required_failures", "union_area", "union_measure",
]
