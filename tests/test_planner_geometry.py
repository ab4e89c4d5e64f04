"""Geometric half of the MPC-Graph planner: maps, Algorithm 1 (cover), Dijkstra
(thesis-notes §14.1–§14.3).

Checks are made against the obstacle data directly (independent geometry written here), not
through the planner's own predicates.
"""

from __future__ import annotations

import json
import math

import numpy as np
import pytest

import planner
from models.errors import ConfigError
from planner import ObstacleMap, build_cover, grow_node, plan_path, required_failures

SHIPPED = ("thesis", "narrow_passage", "cluttered")
TOL = 1e-7


# ---------------------------------------------------------------- independent geometry helpers


def _raw_obstacles(m: ObstacleMap):
    """(rects, polygons) straight from the map's dict form."""
    rects, polys = [], []
    for o in m.to_dict()["obstacles"]:
        if isinstance(o, dict):
            polys.append(np.array(o["polygon"], dtype=float))
        else:
            rects.append(np.array(o, dtype=float))
    return rects, polys


def _rect_hits_polygon(box, poly, tol=TOL) -> bool:
    """Separating-axis test: do the interiors of an axis-aligned box and a convex polygon meet?"""
    corners = np.array([[box[0], box[2]], [box[1], box[2]], [box[1], box[3]], [box[0], box[3]]])
    edges = np.roll(poly, -1, axis=0) - poly
    axes = [np.array([1.0, 0.0]), np.array([0.0, 1.0])]
    axes += [np.array([e[1], -e[0]]) / np.hypot(*e) for e in edges]
    for ax in axes:
        a, b = corners @ ax, poly @ ax
        if min(a.max(), b.max()) - max(a.min(), b.min()) <= tol:
            return False
    return True


def _box_free(m: ObstacleMap, box, tol=TOL) -> bool:
    W = m.to_dict()["bounds"]
    if box[0] < W[0] - tol or box[1] > W[1] + tol or box[2] < W[2] - tol or box[3] > W[3] + tol:
        return False
    rects, polys = _raw_obstacles(m)
    for r in rects:
        if (min(box[1], r[1]) - max(box[0], r[0]) > tol
                and min(box[3], r[3]) - max(box[2], r[2]) > tol):
            return False
    return not any(_rect_hits_polygon(box, p, tol) for p in polys)


def _inter(a, b):
    ox = min(a[1], b[1]) - max(a[0], b[0])
    oz = min(a[3], b[3]) - max(a[2], b[2])
    return (ox, oz)


def _overlap_area(a, b) -> float:
    ox, oz = _inter(a, b)
    return ox * oz if ox > 1e-9 and oz > 1e-9 else 0.0


def _area(a) -> float:
    return (a[1] - a[0]) * (a[3] - a[2])


def _inside(box, q) -> bool:
    return box[0] <= q[0] <= box[1] and box[2] <= q[1] <= box[3]


def _in_any(b, pts):
    """Points (N, 2) inside any of the rectangles b (k, 4)."""
    x, z = pts[:, :1], pts[:, 1:]
    return ((b[:, 0] <= x) & (x <= b[:, 1]) & (b[:, 2] <= z) & (z <= b[:, 3])).any(1)


def _nearest_obstacle_vector(m: ObstacleMap, q):
    q = np.asarray(q, float)
    best, vec = math.inf, None
    rects, polys = _raw_obstacles(m)
    for r in rects:
        p = np.array([min(max(q[0], r[0]), r[1]), min(max(q[1], r[2]), r[3])])
        if np.hypot(*(q - p)) < best:
            best, vec = np.hypot(*(q - p)), q - p
    for poly in polys:
        for a, b in zip(poly, np.roll(poly, -1, axis=0)):
            t = np.clip(np.dot(q - a, b - a) / np.dot(b - a, b - a), 0, 1)
            p = a + t * (b - a)
            if np.hypot(*(q - p)) < best:
                best, vec = np.hypot(*(q - p)), q - p
    return vec, best


def _stepwise_node(m: ObstacleMap, q, delta=0.05):
    """Reference ExpandNode: literal δ steps, step back on contact."""
    vec, d = _nearest_obstacle_vector(m, q)
    W = m.to_dict()["bounds"]
    h = d / math.sqrt(2)
    box = [max(q[0] - h, W[0]), min(q[0] + h, W[1]), max(q[1] - h, W[2]), min(q[1] + h, W[3])]
    first = 0 if abs(vec[0]) <= abs(vec[1]) else 1
    for axis in (first, 1 - first):
        for side, sense in ((2 * axis + 1, 1), (2 * axis, -1)):
            k = 0
            while True:
                trial = list(box)
                trial[side] = box[side] + sense * (k + 1) * delta
                if not _box_free(m, trial, tol=1e-9):
                    break
                k += 1
            box[side] += sense * k * delta
    return box


@pytest.fixture(scope="module")
def maps():
    return {name: planner.load_map(name) for name in SHIPPED}


@pytest.fixture(scope="module")
def covers(maps):
    return {(name, seed): build_cover(maps[name], seed=seed)
            for name in SHIPPED for seed in (0, 1, 2)}


# ---------------------------------------------------------------- termination (5.5)


def test_termination_count_is_44():
    assert required_failures(0.95, 0.9) == 44
    assert required_failures(0.95, 0.9) == math.ceil(math.log(1 - 0.9) / math.log(0.95) - 1)
    assert required_failures(0.99, 0.95) == math.ceil(math.log(0.05) / math.log(0.99) - 1)


def test_cover_stops_after_m_consecutive_failures(covers):
    for cover in covers.values():
        assert cover.parameters.required_failures == 44
        assert cover.terminated_by == "failures"
        assert cover.n_failures_last == 44
        st = cover.sample_status
        free = st[st != planner.SAMPLE_IN_OBSTACLE]
        # no earlier run of 44 failures in a row
        run = 0
        for s in free[:-1]:
            run = run + 1 if s == planner.SAMPLE_COVERED else 0
            assert run < 44


# ---------------------------------------------------------------- cover properties


def test_nodes_lie_in_free_space(covers):
    for (name, _), cover in covers.items():
        for box in cover.bounds:
            assert box[0] < box[1] and box[2] < box[3]
            assert _box_free(cover.obstacle_map, box), (name, box)


def test_samples_are_free_uncovered_and_inside_their_node(covers):
    for cover in covers.values():
        acc = cover.samples[cover.sample_status == planner.SAMPLE_ACCEPTED]
        seeds = np.vstack([[cover.parameters.q_init], acc])
        assert len(seeds) == len(cover.generated)
        for g, (q, box) in enumerate(zip(seeds, cover.generated)):
            assert _inside(box, q)
            assert not any(_inside(prev, q) for prev in cover.generated[:g])
        covered = cover.samples[cover.sample_status == planner.SAMPLE_COVERED]
        for q in covered[-10:]:
            assert (any(_inside(b, q) for b in cover.bounds)
                    or any(_inside(b, q) for b in cover.generated))


def test_no_redundant_nodes(covers):
    for cover in covers.values():
        b = cover.bounds
        q0 = cover.parameters.q_init
        for i in range(len(b)):
            for j in range(len(b)):
                if i == j:
                    continue
                ratio = _overlap_area(b[i], b[j]) / _area(b[i])
                if ratio > 0.9:
                    # only allowed for the init node, when j does not hold q_init
                    assert i == cover.init_index and not _inside(b[j], q0), (i, j, ratio)


def test_no_singletons(covers):
    for (name, seed), cover in covers.items():
        b = cover.bounds
        for i in range(len(b)):
            has_neighbour = any(_overlap_area(b[i], b[j]) > 0 for j in range(len(b)) if j != i)
            assert has_neighbour or i == cover.init_index, (name, seed, i)


def test_init_node_holds_start(covers):
    for cover in covers.values():
        assert cover.init_index is not None or cover.contains(cover.parameters.q_init)
        assert cover.contains(cover.obstacle_map.start)


def test_deterministic_per_seed(maps):
    for m in maps.values():
        a, b = build_cover(m, seed=7), build_cover(m, seed=7)
        np.testing.assert_array_equal(a.bounds, b.bounds)
        np.testing.assert_array_equal(a.samples, b.samples)
        np.testing.assert_array_equal(a.sample_status, b.sample_status)
        assert a.parameters == b.parameters
        c = build_cover(m, seed=8)
        assert not np.array_equal(a.samples[:10], c.samples[:10])


@pytest.mark.slow
def test_analytic_expansion_equals_stepwise(maps):
    rng = np.random.default_rng(123)
    for m in maps.values():
        W = m.bounds
        done = 0
        while done < 12:
            q = rng.uniform([W[0], W[2]], [W[1], W[3]])
            if not m.is_free(q) or _nearest_obstacle_vector(m, q)[1] < 1e-3:
                continue
            node = grow_node(m, q)
            ref = _stepwise_node(m, q)
            np.testing.assert_allclose(node.as_array(), ref, atol=1e-9, err_msg=f"{m.name} q={q}")
            done += 1


def test_grow_node_and_find_node(maps, covers):
    m = maps["thesis"]
    node = grow_node(m, (2.0, 2.0))
    assert node.contains((2.0, 2.0)) and _box_free(m, node.as_tuple())
    assert grow_node(m, (5.0, 7.0)) is None  # inside obstacle [0, 9] x [6, 9]
    assert grow_node(m, (5.0, 6.0)) is None  # on its edge
    cover = covers[("thesis", 0)]
    q = (2.0, 2.0)
    idx = cover.find_nodes(q)
    best = cover.find_node(q)
    assert best in idx
    def depth(b):
        return min(q[0] - b[0], b[1] - q[0], q[1] - b[2], b[3] - q[1])

    deepest = max(depth(b) for b in cover.bounds[list(idx)])
    assert depth(cover.bounds[best]) == pytest.approx(deepest)
    assert cover.find_node((5.0, 7.0)) is None


@pytest.mark.slow
def test_with_grown_node_extends_cover(covers):
    cover = covers[("cluttered", 0)]
    pt = _uncovered_free_point(cover)
    new, idx = cover.with_grown_node(pt)
    assert idx == len(cover) and len(new) == len(cover) + 1
    assert new.nodes[idx].contains(pt) and new.node_kind[idx] == "grown"
    assert len(cover.bounds) == idx  # original untouched


def test_coverage_fraction(covers):
    assert planner.union_area(np.array([[0, 2, 0, 2], [1, 3, 1, 3]])) == pytest.approx(7.0)
    rng = np.random.default_rng(5)
    for (name, _), cover in covers.items():
        assert 0.5 < cover.coverage <= 1.0 + 1e-9
        m = cover.obstacle_map
        W = m.bounds
        pts = rng.uniform([W[0], W[2]], [W[1], W[3]], size=(20000, 2))
        free = m.free_mask(pts)
        b = cover.bounds
        inb = _in_any(b, pts)
        assert cover.coverage == pytest.approx(inb[free].mean(), abs=0.02), name
        assert cover.coverage_method == "exact"
        area = (W[1] - W[0]) * (W[3] - W[2])
        assert cover.free_area == pytest.approx(free.mean() * area, rel=0.02)


def test_free_area_is_exact(maps):
    for m in maps.values():
        if not m.has_polygons:
            assert m.obstacle_area() == pytest.approx(planner.union_area(m.rectangles))
    # overlapping triangle and square: square [0, 2]^2 plus triangle (1, 1), (3, 1), (1, 3)
    # (area 2, overlap [1, 2]^2) -> 5
    m = ObstacleMap(bounds=(0, 4, 0, 4),
                    obstacles=((0, 2, 0, 2), {"polygon": [[1, 1], [3, 1], [1, 3]]}),
                    start=(3.5, 3.5), goal=(3.8, 0.2))
    assert m.obstacle_area() == pytest.approx(5.0)
    assert m.free_area() == pytest.approx(16 - 5.0)


def test_build_is_fast(covers):
    for cover in covers.values():
        assert cover.build_time_s < 1.0


# ---------------------------------------------------------------- Dijkstra


def _cost(a, b) -> float:
    ov = [max(a[0], b[0]), min(a[1], b[1]), max(a[2], b[2]), min(a[3], b[3])]
    ca = np.array([(ov[0] + ov[1]) / 2, (ov[2] + ov[3]) / 2])
    cn = lambda r: np.array([(r[0] + r[1]) / 2, (r[2] + r[3]) / 2])  # noqa: E731
    return float(np.linalg.norm(cn(a) - ca) + np.linalg.norm(cn(b) - ca) + 1 / _area(ov))


def test_each_shipped_map_has_a_path(covers):
    for (name, seed), cover in covers.items():
        if seed != 0:
            continue
        plan = plan_path(cover)
        assert plan.found, (name, plan.message)


def test_path_is_connected_and_joins_start_to_goal(covers):
    for cover in covers.values():
        plan = plan_path(cover)
        if not plan.found:
            continue
        m = cover.obstacle_map
        nodes = plan.cover.bounds
        path = plan.node_indices
        assert _inside(nodes[path[0]], m.start) and _inside(nodes[path[-1]], m.goal)
        assert len(plan.overlaps) == len(path) - 1 == len(plan.references)
        total = 0.0
        for k, (i, j) in enumerate(zip(path[:-1], path[1:])):
            ox, oz = _inter(nodes[i], nodes[j])
            assert ox > 0 and oz > 0
            a = plan.overlaps[k]
            expected = [max(nodes[i][0], nodes[j][0]), min(nodes[i][1], nodes[j][1]),
                        max(nodes[i][2], nodes[j][2]), min(nodes[i][3], nodes[j][3])]
            np.testing.assert_allclose(a.as_array(), expected)
            np.testing.assert_allclose(plan.references[k], a.center)
            assert plan.next(i) == (j, a)
            total += _cost(nodes[i], nodes[j])
        assert plan.next(path[-1]) is None
        assert plan.locate(m.goal) == path[-1] and plan.locate(m.start) in path
        if len(path) > 1:
            # overlap centroid: the later node wins
            assert plan.locate(plan.references[-1]) == path[-1]
        assert plan.cost == pytest.approx(total)
        line = plan.polyline
        assert np.allclose(line[0], m.start) and np.allclose(line[-1], m.goal)


def test_path_is_optimal(covers):
    """Bellman–Ford on the same cost (5.6) over all start/goal node pairs."""
    cover = covers[("cluttered", 1)]
    plan = plan_path(cover)
    b = plan.cover.bounds
    n = len(b)
    dist = np.full(n, np.inf)
    for i in plan.cover.find_nodes(cover.obstacle_map.start):
        dist[i] = 0.0
    edges = [(i, j, _cost(b[i], b[j])) for i in range(n) for j in range(n)
             if i != j and _overlap_area(b[i], b[j]) > 0]
    for _ in range(n):
        for i, j, c in edges:
            if dist[i] + c < dist[j]:
                dist[j] = dist[i] + c
    best = min(dist[j] for j in plan.cover.find_nodes(cover.obstacle_map.goal))
    assert plan.cost == pytest.approx(best)


def test_walled_off_goal_gives_no_path():
    d = json.loads((planner.MAPS_DIR / "thesis.json").read_text())
    # box in the corner around the goal
    d["obstacles"] = d["obstacles"] + [[15, 16, 15, 20], [16, 20, 15, 16]]
    m = ObstacleMap.from_dict(d)
    for seed in (0, 1):
        cover = build_cover(m, seed=seed)
        # the enclosure [16, 20] x [16, 20] gets one node, which touches nothing outside:
        # a singleton
        assert cover.removed_singletons
        for g in cover.removed_singletons:
            assert cover.generated[g][0] >= 16 - 1e-9 and cover.generated[g][2] >= 16 - 1e-9
        assert not any(b[0] >= 16 - 1e-9 and b[2] >= 16 - 1e-9 for b in cover.bounds)
        plan = plan_path(cover)
        assert plan.grown_nodes  # the goal was given its own node, still cut off
        assert not plan.found and not plan
        assert plan.status == "unreachable"
        assert plan.node_indices == () and math.isinf(plan.cost) and len(plan.polyline) == 0


def _uncovered_free_point(cover):
    m = cover.obstacle_map
    W = m.bounds
    xs, zs = np.meshgrid(np.linspace(W[0], W[1], 401)[1:-1], np.linspace(W[2], W[3], 401)[1:-1])
    pts = np.column_stack([xs.ravel(), zs.ravel()])
    b = cover.bounds
    inb = _in_any(b, pts)
    _, dist = m.distances(pts)
    ok = ~inb & m.free_mask(pts) & (dist > 0.01)
    assert ok.any()
    return tuple(pts[np.flatnonzero(ok)[0]])


@pytest.mark.slow
def test_uncovered_goal(covers):
    cover = covers[("cluttered", 0)]
    pt = _uncovered_free_point(cover)
    plan = plan_path(cover, goal=pt, cover_endpoints=False)
    assert plan.status == "goal_not_covered" and not plan.found
    plan = plan_path(cover, goal=pt)
    assert plan.grown_nodes and plan.cover.nodes[plan.grown_nodes[0]].contains(pt)
    if plan.found:
        assert plan.nodes[-1].contains(pt)
    # inside obstacle [2.5, 4.5] x [2.5, 5.5]
    assert plan_path(cover, goal=(3.0, 4.0)).status == "goal_not_free"


def test_empty_map_is_one_node():
    m = ObstacleMap(bounds=(0, 10, 0, 5), obstacles=(), start=(1, 1), goal=(9, 4))
    cover = build_cover(m, seed=0)
    assert len(cover) == 1 and cover.init_index == 0 and cover.coverage == pytest.approx(1.0)
    np.testing.assert_allclose(cover.bounds[0], [0, 10, 0, 5])
    plan = plan_path(cover)
    assert plan.found and plan.node_indices == (0,)


def test_start_and_goal_in_one_node(covers):
    cover = covers[("thesis", 0)]
    plan = plan_path(cover, start=(2.0, 2.0), goal=(2.2, 2.3))
    assert plan.found and len(plan.node_indices) == 1 and plan.cost == 0.0 and plan.overlaps == ()


# ---------------------------------------------------------------- maps


def test_shipped_maps_round_trip(maps):
    for name, m in maps.items():
        assert m.name == name
        assert ObstacleMap.from_dict(m.to_dict()) == m
        assert m.is_free(m.start) and m.is_free(m.goal)
    assert len(maps["cluttered"].obstacles) >= 10
    assert len(maps["thesis"].obstacles) == 4 and maps["thesis"].bounds == (0, 20, 0, 20)
    assert set(SHIPPED) <= set(planner.list_maps())


def test_distance_queries(maps):
    m = maps["thesis"]
    vec, d = m.distance((2.0, 2.0))  # nearest obstacle point (2, 6)
    np.testing.assert_allclose(vec, [0.0, -4.0])
    assert d == pytest.approx(4.0)
    vec, d = m.distance((10.0, 10.2))  # nearest obstacle point: corner (11, 11)
    np.testing.assert_allclose(vec, [-1.0, -0.8])
    vec, d = m.distance((2.0, 2.0), include_boundary=True)
    assert d == pytest.approx(2.0)
    assert m.distance((5.0, 7.0))[1] == 0.0
    assert not m.is_free((5.0, 7.0)) and not m.is_free((5.0, 6.0)) and m.is_free((5.0, 5.9))
    assert not m.is_free((-1.0, 5.0))
    poly_map = maps["cluttered"]
    vec, d = poly_map.distance((8.5, 9.0))  # below triangle edge (7.5, 10)-(10, 10.5)
    ref_vec, ref_d = _nearest_obstacle_vector(poly_map, (8.5, 9.0))
    assert d == pytest.approx(ref_d) and np.allclose(vec, ref_vec)
    assert m.segment_free((2, 2), (18, 2)) and not m.segment_free((2, 2), (18, 18))
    assert not m.segment_free((2, 2), (2, 18))
    assert m.segment_free((9, 1), (9, 6)) and m.segment_free((9, 6), (9, 9))  # touching is allowed


def _thesis_dict():
    return json.loads((planner.MAPS_DIR / "thesis.json").read_text())


def _with(**changes):
    d = _thesis_dict()
    for k, v in changes.items():
        if v is None:
            d.pop(k)
        else:
            d[k] = v
    return d


@pytest.mark.parametrize(
    ("data", "fld", "words"),
    [
        ({**_thesis_dict(), "obstacle": []}, "obstacle", "did you mean 'obstacles'"),
        (_with(start=[5, 7]), "start", "obstacles[0]"),
        (_with(start=[5, 6]), "start", "free point"),
        (_with(goal=[21, 18]), "goal", "allowed x in"),
        (_with(goal=[18]), "goal", "exactly 2"),
        (_with(bounds=[0, 20, 0]), "bounds", "exactly 4"),
        (_with(bounds=[0, 0, 0, 20]), "bounds", "xmin < xmax"),
        (_with(obstacles=[[4, 4, 3, 9]]), "obstacles[0]", "xmin < xmax"),
        (_with(obstacles=[[4, 8, 9, 3]]), "obstacles[0]", "zmin < zmax"),
        (_with(obstacles=[[4, 8, 3, 9], [15, 25, 3, 9]]), "obstacles[1]", "allowed x in [0, 20]"),
        (_with(obstacles=[[4, 8, float("nan"), 9]]), "obstacles[0][2]", "finite"),
        (_with(obstacles=[[4, 8, 3, "9"]]), "obstacles[0][3]", "finite number"),
        (_with(obstacles=[[4, 8, 3, True]]), "obstacles[0][3]", "finite number"),
        (_with(start=[2, float("inf")]), "start[1]", "finite"),
        (_with(obstacles=[{"polygon": [[5, 5], [8, 5], [6, 6], [8, 8], [5, 8]]}]),
         "obstacles[0].polygon", "convex"),
        (_with(obstacles=[{"polygon": [[5, 5], [8, 5]]}]), "obstacles[0].polygon", "at least 3"),
        (_with(obstacles=[{"polygon": [[5, 5], [8, 5], [6, 7]], "colour": "red"}]),
         "obstacles[0].colour", "unknown key"),
        (_with(obstacles=[{"poly": [[5, 5], [8, 5], [6, 7]]}]), "obstacles[0].poly",
         "did you mean 'polygon'"),
        (_with(start=None), "start", "missing"),
        (_with(name=3), "name", "string"),
        ([1, 2], "map", "JSON object"),
    ],
)
def test_validation_errors_name_the_field(data, fld, words):
    with pytest.raises(ConfigError) as info:
        ObstacleMap.from_dict(data)
    assert info.value.field == fld
    assert words in info.value.message


def test_file_errors(tmp_path):
    bad = tmp_path / "bad.json"
    bad.write_text("{ not json")
    with pytest.raises(ConfigError) as info:
        ObstacleMap.from_json(bad)
    assert info.value.field == "map"
    with pytest.raises(ConfigError) as info:
        planner.load_map("thesys")
    assert info.value.field == "map" and "did you mean 'thesis'" in info.value.message
    good = tmp_path / "mine.json"
    planner.load_map("thesis").to_json(good)
    assert ObstacleMap.from_json(good) == planner.load_map("thesis")


@pytest.mark.parametrize(
    ("kwargs", "fld"),
    [({"alpha": 1.5}, "alpha"), ({"p_c": 0}, "p_c"), ({"delta": -0.1}, "delta"),
     ({"seed": -1}, "seed"),
     ({"q_init": (5.0, 7.0)}, "q_init"), ({"overlap_threshold": 2}, "overlap_threshold")],
)
def test_cover_parameter_errors(maps, kwargs, fld):
    with pytest.raises(ConfigError) as info:
        build_cover(maps["thesis"], **kwargs)
    assert info.value.field == fld


def test_inflated_map_keeps_free_points(maps):
    m = maps["cluttered"].inflated(0.2)
    assert m.is_free(m.start)
    assert not m.is_free((4.6, 4.0))  # 0.1 m from obstacle [2.5, 4.5] x [2.5, 5.5]
    assert maps["cluttered"].is_free((4.6, 4.0))


def test_planner_does_not_import_workbench():
    import pathlib

    for path in pathlib.Path(planner.__file__).parent.glob("*.py"):
        text = path.read_text()
        assert "import workbench" not in text and "from workbench" not in text
