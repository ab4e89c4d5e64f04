"""MPC-Graph motion planner, geometric half (thesis Chapter 5, thesis-notes §14.1–§14.3).

Obstacle maps as data, Algorithm 1 (rectangular sampling-based neighbourhood graph with
Bayesian termination) and Dijkstra over the overlap graph with the cost (5.6). The A-MPC
tracking loop (Algorithm 2) builds on :meth:`Cover.find_node`, :meth:`Cover.with_grown_node`,
:meth:`PathPlan.next`, :meth:`PathPlan.locate` and the overlap centroids :attr:`PathPlan.references`.

Layering: knows ``models.errors`` only; never imports ``workbench``.

>>> import planner
>>> m = planner.load_map("thesis")
>>> cover = planner.build_cover(m, seed=1)
>>> plan = planner.plan_path(cover)
>>> plan.found, plan.nodes[0].contains(m.start), plan.nodes[-1].contains(m.goal)
(True, True, True)
"""

from __future__ import annotations

from .cover import (MIN_CLEARANCE, SAMPLE_ACCEPTED, SAMPLE_COVERED, SAMPLE_IN_OBSTACLE, Cover,
                    CoverParameters, build_cover, grow_node, required_failures)
from .graph import NodeGraph, PathPlan, build_graph, edge_cost, plan_path
from .maps import EPS, MAPS_DIR, ConvexPolygon, ObstacleMap, Rect, list_maps, load_map, union_area

__all__ = [
    "EPS", "MAPS_DIR", "MIN_CLEARANCE", "SAMPLE_ACCEPTED", "SAMPLE_COVERED", "SAMPLE_IN_OBSTACLE",
    "ConvexPolygon", "Cover", "CoverParameters", "NodeGraph", "ObstacleMap", "PathPlan", "Rect",
    "build_cover", "build_graph", "edge_cost", "grow_node", "list_maps", "load_map", "plan_path",
    "required_failures", "union_area",
]
