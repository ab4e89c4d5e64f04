"""MPC-Graph in 3-D (thesis-notes §14.6): box maps, Algorithm 1 with cubes, Dijkstra with the
volume cost, Algorithm 2 flown by the quadrotors.

Geometry is checked against the raw obstacle boxes with helpers written here, not through the
planner's own predicates; flights are checked from their trajectories.
"""

from __future__ import annotations

import json
import math
import subprocess
import sys
from concurrent.futures import ThreadPoolExecutor
from pathlib import Path

import numpy as np
import pytest

import planner
from models.errors import ConfigError
from planner import ObstacleMap3D, build_cover, grow_node, plan_path
from planner.motion import FlightSettings, _constraint_box
from workbench.engine import planning

ROOT = Path(__file__).resolve().parents[1]
SHIPPED_3D = ("pillar_forest", "wall_window", "warehouse")
TOL = 1e-7


# ---------------------------------------------------------------- independent geometry helpers


def _boxes(m) -> np.ndarray:
    return np.array(m.to_dict()["obstacles"], dtype=float).reshape(-1, 6)


def _widths(a, b) -> list[float]:
    return [min(a[2 * i + 1], b[2 * i + 1]) - max(a[2 * i], b[2 * i]) for i in range(3)]


def _overlap_volume(a, b) -> float:
    w = _widths(a, b)
    return math.prod(w) if all(v > 1e-9 for v in w) else 0.0


def _volume(a) -> float:
    return (a[1] - a[0]) * (a[3] - a[2]) * (a[5] - a[4])


def _inside(box, q, tol=0.0) -> bool:
    return all(box[2 * i] - tol <= q[i] <= box[2 * i + 1] + tol for i in range(3))


def _in_obstacle(box, q) -> bool:
    """Strictly inside (an obstacle's faces are not free, but touching them is no collision
    for a flown path sampled at 50 ms)."""
    return all(box[2 * i] < q[i] < box[2 * i + 1] for i in range(3))


def _box_free(m, box, tol=TOL) -> bool:
    W = m.to_dict()["bounds"]
    if any(box[2 * i] < W[2 * i] - tol or box[2 * i + 1] > W[2 * i + 1] + tol for i in range(3)):
        return False
    return not any(all(w > tol for w in _widths(box, ob)) for ob in _boxes(m))


def _nearest(m, q):
    best, vec = math.inf, None
    for ob in _boxes(m):
        p = np.array([min(max(q[i], ob[2 * i]), ob[2 * i + 1]) for i in range(3)])
        if np.linalg.norm(q - p) < best:
            best, vec = float(np.linalg.norm(q - p)), q - p
    return vec, best


def _stepwise_node(m, q, delta=0.05):
    """Reference ExpandNode in 3-D: literal δ steps of each face, step back on contact; the
    axes in order of increasing |component| of d_min."""
    vec, d = _nearest(m, q)
    W = m.to_dict()["bounds"]
    h = d / math.sqrt(3)
    box = []
    for i in range(3):
        box += [max(q[i] - h, W[2 * i]), min(q[i] + h, W[2 * i + 1])]
    for axis in sorted(range(3), key=lambda i: (abs(vec[i]), i)):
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


def _cost(a, b) -> float:
    lo = [max(a[2 * i], b[2 * i]) for i in range(3)]
    hi = [min(a[2 * i + 1], b[2 * i + 1]) for i in range(3)]
    ca = (np.array(lo) + np.array(hi)) / 2

    def centre(r):
        return np.array([(r[0] + r[1]) / 2, (r[2] + r[3]) / 2, (r[4] + r[5]) / 2])

    return float(np.linalg.norm(centre(a) - ca) + np.linalg.norm(centre(b) - ca)
                 + 1 / math.prod(h - l for l, h in zip(lo, hi)))


@pytest.fixture(scope="module")
def maps():
    return {name: planner.load_map(name) for name in SHIPPED_3D}


@pytest.fixture(scope="module")
def covers(maps):
    return {(name, seed): build_cover(maps[name], seed=seed)
            for name in SHIPPED_3D for seed in (0, 1)}


# ---------------------------------------------------------------- maps


def test_shipped_3d_maps_are_told_apart_by_their_bounds(maps):
    assert set(SHIPPED_3D) <= set(planner.list_maps(3))
    assert not set(SHIPPED_3D) & set(planner.list_maps())  # the planar list stays planar
    assert set(planner.list_maps(None)) == set(planner.list_maps()) | set(planner.list_maps(3))
    for name, m in maps.items():
        assert isinstance(m, ObstacleMap3D) and m.dim == 3 and len(m.bounds) == 6
        assert m.name == name and len(m.obstacles) >= 8
        assert ObstacleMap3D.from_dict(m.to_dict()) == m
        assert planner.map_from_dict(m.to_dict()) == m
        assert m.is_free(m.start) and m.is_free(m.goal)
    assert isinstance(planner.load_map("thesis"), planner.ObstacleMap)


def test_a_browser_picks_3d_maps_by_name_only():
    assert planner.load_shipped_map("warehouse", dimension=3).name == "warehouse"
    with pytest.raises(ConfigError) as info:
        planner.load_shipped_map("warehouse", field="planner.map")  # the planar list
    assert info.value.field == "planner.map" and "is a 3-D map" in info.value.message
    for bad in ("../static/maps/warehouse", "wall_windo", 3):
        with pytest.raises(ConfigError) as info:
            planner.load_shipped_map(bad, dimension=3)
        assert info.value.field == "map" and "not a shipped map" in info.value.message
    assert "did you mean 'wall_window'" in str(
        pytest.raises(ConfigError, planner.load_shipped_map, "wall_windo", dimension=3).value)


def _wall_dict():
    return json.loads((planner.MAPS_DIR / "wall_window.json").read_text())


def _with(**changes):
    d = _wall_dict()
    for k, v in changes.items():
        d[k] = v
    return d


@pytest.mark.parametrize(
    ("data", "fld", "words"),
    [
        (_with(start=[8, 1, 1]), "start", "obstacles[0]"),  # inside the wall
        (_with(goal=[14, 6.5, 7]), "goal", "z in (0, 5)"),
        (_with(goal=[14, 6.5]), "goal", "exactly 3 numbers [x, y, z]"),
        (_with(bounds=[0, 16, 8, 0, 0, 5]), "bounds", "ymin < ymax"),
        (_with(obstacles=[[1, 2, 3, 3, 0, 1]]), "obstacles[0]", "degenerate box: needs ymin"),
        (_with(obstacles=[[1, 2, 3, 4, 1, 0]]), "obstacles[0]", "zmin < zmax"),
        (_with(obstacles=[[1, 2, 3, 4, 0, 6]]), "obstacles[0]", "leaves the bounds"),
        (_with(obstacles=[[1, 2, 3, 4, 0]]), "obstacles[0]", "exactly 6 numbers"),
        (_with(obstacles=[[1, 2, 3, 4, 0, float("nan")]]), "obstacles[0][5]", "finite"),
        (_with(obstacles=[{"polygon": [[1, 1], [2, 1], [1, 2]]}]), "obstacles[0]", "6 numbers"),
        ({**_wall_dict(), "obstacels": []}, "obstacels", "did you mean 'obstacles'"),
    ],
)
def test_3d_map_errors_name_the_field(data, fld, words):
    with pytest.raises(ConfigError) as info:
        planner.map_from_dict(data)
    assert info.value.field == fld, info.value
    assert words in info.value.message, info.value.message
    assert "\n" not in str(info.value)


def test_bounds_of_another_length_are_an_error_naming_bounds():
    with pytest.raises(ConfigError) as info:
        planning.load_map({"bounds": [0, 1, 0, 1, 0], "start": [0.5, 0.5], "goal": [0.6, 0.6]})
    assert info.value.field == "bounds"


def test_free_volume_is_exact():
    m = ObstacleMap3D((0, 4, 0, 4, 0, 4), [[0, 2, 0, 2, 0, 2], [1, 3, 1, 3, 1, 3]],
                      (3.5, 3.5, 3.5), (0.5, 3.5, 0.5))
    assert m.obstacle_volume() == pytest.approx(8 + 8 - 1)  # two cubes sharing a unit cube
    assert m.free_volume() == pytest.approx(64 - 15)
    assert planner.union_measure(np.array([[0, 1, 0, 1, 0, 1], [0, 1, 0, 1, 0, 1]])) == 1.0


# ---------------------------------------------------------------- Algorithm 1 in 3-D


def test_cover_terminates_by_the_bayesian_rule(covers):
    for cover in covers.values():
        assert cover.terminated_by == "failures" and cover.n_failures_last == 44
        assert cover.dim == 3 and cover.bounds.shape[1] == 6


def test_nodes_are_free_boxes_and_hold_their_samples(covers):
    for (name, _), cover in covers.items():
        m = cover.obstacle_map
        for box in cover.bounds:
            assert all(box[2 * i] < box[2 * i + 1] for i in range(3))
            assert _box_free(m, box), (name, box)
        acc = cover.samples[cover.sample_status == planner.SAMPLE_ACCEPTED]
        seeds = np.vstack([[cover.parameters.q_init], acc])
        assert len(seeds) == len(cover.generated)
        for g, (q, box) in enumerate(zip(seeds, cover.generated)):
            assert _inside(box, q)
            assert not any(_inside(prev, q) for prev in cover.generated[:g])


def test_no_redundant_nodes_and_no_singletons(covers):
    for (name, seed), cover in covers.items():
        b = cover.bounds
        q0 = cover.parameters.q_init
        for i in range(len(b)):
            ratios = [_overlap_volume(b[i], b[j]) / _volume(b[i])
                      for j in range(len(b)) if j != i]
            if any(r > 0.9 for r in ratios):
                assert i == cover.init_index and not any(
                    _inside(b[j], q0) for j in range(len(b)) if j != i)
            assert any(r > 0 for r in ratios) or i == cover.init_index, (name, seed, i)


@pytest.mark.slow
def test_expansion_equals_stepwise_in_3d(maps):
    rng = np.random.default_rng(7)
    for m in maps.values():
        W = np.array(m.bounds)
        done = 0
        while done < 6:
            q = rng.uniform(W[0::2], W[1::2])
            if not m.is_free(q) or _nearest(m, q)[1] < 1e-3:
                continue
            node = grow_node(m, q)
            np.testing.assert_allclose(node.as_array(), _stepwise_node(m, q), atol=1e-9,
                                       err_msg=f"{m.name} q={q}")
            done += 1


def test_coverage_fraction_is_reported_and_right(covers):
    rng = np.random.default_rng(3)
    for (name, _), cover in covers.items():
        m = cover.obstacle_map
        W = np.array(m.bounds)
        pts = rng.uniform(W[0::2], W[1::2], size=(20000, 3))

        def hit(boxes, p, strict):
            lo, hi = boxes[None, :, 0::2], boxes[None, :, 1::2]
            inside = ((lo < p[:, None]) & (p[:, None] < hi)) if strict else \
                ((lo <= p[:, None]) & (p[:, None] <= hi))
            return inside.all(axis=2).any(axis=1)

        free = ~hit(_boxes(m), pts, True)
        inb = hit(np.asarray(cover.bounds), pts[free], False)
        assert cover.coverage == pytest.approx(inb.mean(), abs=0.02), name
        assert cover.to_dict()["covered_volume"] == pytest.approx(cover.covered_measure)
        assert 0.8 < cover.coverage <= 1.0 + 1e-9


def test_seeded_and_deterministic(maps):
    m = maps["warehouse"]
    a, b, c = build_cover(m, seed=5), build_cover(m, seed=5), build_cover(m, seed=6)
    np.testing.assert_array_equal(a.bounds, b.bounds)
    np.testing.assert_array_equal(a.samples, b.samples)
    assert not np.array_equal(a.samples[:10], c.samples[:10])


# ---------------------------------------------------------------- graph and Dijkstra


def test_path_joins_start_to_goal_at_the_volume_cost(covers):
    for (name, seed), cover in covers.items():
        plan = plan_path(cover)
        if seed == 0:
            assert plan.found, (name, plan.message)
        if not plan.found:
            continue
        m, b, path = cover.obstacle_map, plan.cover.bounds, plan.node_indices
        assert _inside(b[path[0]], m.start) and _inside(b[path[-1]], m.goal)
        total = 0.0
        for k, (i, j) in enumerate(zip(path[:-1], path[1:])):
            assert all(w > 0 for w in _widths(b[i], b[j]))
            assert plan.overlaps[k].measure == pytest.approx(_overlap_volume(b[i], b[j]))
            np.testing.assert_allclose(plan.references[k], plan.overlaps[k].center)
            total += _cost(b[i], b[j])
        assert plan.cost == pytest.approx(total)
        assert plan.polyline.shape == (len(path) + 1, 3)


def test_path_is_optimal(covers):
    """Bellman–Ford on the same cost over all start/goal node pairs."""
    cover = covers[("pillar_forest", 1)]
    plan = plan_path(cover)
    b = plan.cover.bounds
    n = len(b)
    dist = np.full(n, np.inf)
    m = cover.obstacle_map
    for i in plan.cover.find_nodes(m.start):
        dist[i] = 0.0
    edges = [(i, j, _cost(b[i], b[j])) for i in range(n) for j in range(n)
             if i != j and _overlap_volume(b[i], b[j]) > 0]
    for _ in range(n):
        for i, j, c in edges:
            dist[j] = min(dist[j], dist[i] + c)
    assert plan.cost == pytest.approx(min(dist[j] for j in plan.cover.find_nodes(m.goal)))


def test_a_wall_without_a_window_is_no_path():
    d = _wall_dict()
    d["obstacles"].append([7, 9, 3, 5.5, 1.5, 3.5])  # brick up the window
    cover = build_cover(planner.map_from_dict(d), seed=0)
    plan = plan_path(cover)
    assert plan.status == "unreachable" and not plan.found and plan.node_indices == ()
    r = planning.fly(d, seed=0, time_limit=5)
    assert r.status == "no_path" and r.reason


# ---------------------------------------------------------------- map ↔ model, tightening


def test_state_axes_rotate_the_map_into_the_quadrotor_frame():
    axes = planning.QUADROTOR_AXES
    assert axes.point((1.0, 2.0, 3.0)) == {"x": 1.0, "y": -2.0, "z": -3.0}
    lower, upper = axes.box((0.0, 1.0, 2.0), (4.0, 5.0, 6.0))
    assert lower == {"x": 0.0, "y": -5.0, "z": -6.0} and upper == {"x": 4.0, "y": -1.0, "z": -2.0}
    ipos, _ = axes.indices(("x", "y", "z", "vx", "vy", "vz"))
    np.testing.assert_array_equal(axes.to_map(np.array([1.0, -2.0, -3.0, 0, 0, 0]), ipos),
                                  [1.0, 2.0, 3.0])


def test_tightened_box_holds_the_set_point_and_never_leaves_the_node():
    node = planner.Box(0.0, 4.0, 0.0, 2.0, 0.0, 3.0)
    # overlap with the next node: a 0.1 m sliver at the +y face; its centroid at y = 1.95
    ref = np.array([2.0, 1.95, 1.5])
    q, v = np.array([2.0, 1.0, 1.5]), np.zeros(3)
    lo, hi = _constraint_box(node, q, v, 0.05, ref, FlightSettings(hold=False))
    assert hi[1] == pytest.approx(1.75)  # plain tightening: the sliver is out of reach
    lo, hi = _constraint_box(node, q, v, 0.05, ref, FlightSettings(hold=True))
    assert np.all(lo <= ref) and np.all(ref <= hi) and hi[1] == pytest.approx(1.95)
    assert np.all(lo >= node.lo) and np.all(hi <= node.hi)
    np.testing.assert_allclose([lo[0], hi[0], lo[2], hi[2]], [0.25, 3.75, 0.25, 2.75])
    # entering across the tightened face: the vehicle (and its next sample) stay feasible
    q, v = np.array([0.05, 1.0, 1.5]), np.array([1.0, 0.0, 0.0])
    lo, _ = _constraint_box(node, q, v, 0.05, ref, FlightSettings(hold=True))
    assert lo[0] == pytest.approx(0.05)


# ---------------------------------------------------------------- flights (Algorithm 2)


@pytest.fixture(scope="module", params=SHIPPED_3D)
def flight(request):
    return request.param, planning.fly(request.param, seed=0, time_limit=90).to_dict()


@pytest.mark.slow
def test_flight_reaches_the_goal(flight):
    name, d = flight
    assert d["model"] == "quadrotor_appendage" and d["dimension"] == 3
    assert d["status"] == "reached", (name, d["reason"])
    p = d["positions"]
    end = np.array([p["x"][-1], p["y"][-1], p["z"][-1]])
    assert np.linalg.norm(end - np.array(d["map"]["goal"])) < 0.05


@pytest.mark.slow
def test_flight_never_enters_an_obstacle(flight):
    name, d = flight
    omap = d["map"]
    W = omap["bounds"]
    p = d["positions"]
    for q in zip(p["x"], p["y"], p["z"]):
        assert _inside(W, q), (name, q)
        assert not any(_in_obstacle(ob, q) for ob in omap["obstacles"]), (name, q)


def test_flight_stays_in_its_node_boxes(flight):
    name, d = flight
    nodes, current, path = d["nodes"], d["current_node"], d["path"]
    p = d["positions"]
    for k, q in enumerate(zip(p["x"][1:], p["y"][1:], p["z"][1:])):
        node = current[k]
        nxt = path[path.index(node) + 1] if node in path and node != path[-1] else None
        assert _inside(nodes[node], q, 1e-9) or (nxt is not None and _inside(nodes[nxt], q)), \
            f"{name}: step {k} at {q} outside node {node}"
    assert d["violations"]["count"] == 0


def test_positions_are_the_model_states_with_z_up(flight):
    _, d = flight
    tr, p = d["trajectory"], d["positions"]
    np.testing.assert_array_equal(p["x"], tr["x"])
    np.testing.assert_array_equal(p["y"], [-v for v in tr["y"]])
    np.testing.assert_array_equal(p["z"], [-v for v in tr["z"]])
    assert {"t", "phi", "theta", "psi", "phi_a", "theta_a"} <= set(tr)


@pytest.mark.slow
def test_the_conventional_quadrotor_flies_too():
    d = planning.fly("warehouse", seed=0, model="quadrotor", time_limit=90).to_dict()
    assert d["model"] == "quadrotor" and d["status"] == "reached", d["reason"]
    assert d["violations"]["count"] == 0 and "phi_a" not in d["trajectory"]


@pytest.mark.slow
def test_monte_carlo_in_3d_runs_through_a_replaceable_executor():
    with ThreadPoolExecutor(max_workers=2) as pool:
        s = planning.monte_carlo("warehouse", runs=1, initial_angles_deg=(0.0, 30.0),
                                 executor=pool, time_limit=40.0)
    assert s["complete"] and len(s["runs"]) == 2 and s["angle_key"] == "theta_deg"
    assert set(s["noise"]) == {"U1", "U2", "U3", "U4", "tau_ax", "tau_ay"}
    assert {r["theta_deg"] for r in s["table"]} == {0.0, 30.0}
    for r in s["table"]:
        total = (r["success_rate"] + r["collision_rate"] + r["timeout_rate"]
                 + r["other_failure_rate"])
        assert total == pytest.approx(1.0) and 0.0 <= r["goal_region_rate"] <= 1.0
    for run in s["runs"]:
        assert len(run["x"]) == len(run["y"]) == len(run["z"]) > 1
        assert run["closest_approach_m"] >= 0.0
    assert "θ(0) deg" in planning.monte_carlo_table(s)


def _cli(*args, timeout=300):
    return subprocess.run([sys.executable, "-m", "workbench", "plan", *args], cwd=ROOT,
                          capture_output=True, text=True, timeout=timeout,
                          env={"MPLBACKEND": "Agg", "PATH": "/usr/bin:/bin",
                               "PYTHONPATH": str(ROOT)})


@pytest.mark.slow
def test_plan_cli_3d_json_contract_and_files(tmp_path):
    p = _cli("warehouse", "--model", "quadrotor", "--seed", "0", "--json", "--out",
             str(tmp_path))
    assert p.returncode == 0, p.stderr
    d = json.loads(p.stdout)
    for key in ("nodes", "path", "trajectory", "violations", "status", "reason"):
        assert key in d
    assert all(len(n) == 6 for n in d["nodes"]) and d["model"] == "quadrotor"
    assert "t" in d["trajectory"] and "vz" in d["trajectory"]
    assert (tmp_path / "plan.json").is_file()
    html = (tmp_path / "plan.html").read_text()
    assert "mesh3d" in html and "scatter3d" in html


@pytest.mark.parametrize(("map_name", "model"), [("wall_window", "birotor_appendage"),
                                                  ("thesis", "quadrotor_appendage")])
@pytest.mark.slow
def test_a_model_of_the_other_dimension_is_one_line_naming_model(map_name, model):
    p = _cli(map_name, "--model", model, timeout=120)
    assert p.returncode == 2
    lines = p.stderr.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("error: model:"), p.stderr


def test_box_mesh_is_the_boxes_faces():
    from workbench.reports.planning_plots import box_mesh

    boxes = [[0, 1, 0, 2, 0, 3], [5, 6, 5, 6, 5, 6]]
    mesh = box_mesh(boxes, color="grey", opacity=0.5, name="b")
    verts = np.column_stack([mesh.x, mesh.y, mesh.z])
    tri = np.column_stack([mesh.i, mesh.j, mesh.k])
    assert len(verts) == 16 and len(tri) == 24
    for b, corners in zip(boxes, (verts[:8], verts[8:])):
        expected = {(x, y, z) for x in b[0:2] for y in b[2:4] for z in b[4:6]}
        assert {tuple(v) for v in corners} == expected
    for t in tri:  # each triangle lies on one face of its box: a shared coordinate at a bound
        pts = verts[t]
        assert any(np.ptp(pts[:, axis]) == 0 for axis in range(3))
    faces = {tuple(sorted(t)) for t in tri[:12]}
    assert len(faces) == 12
