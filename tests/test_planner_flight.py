"""Algorithm 2 on the shipped maps, checked from the trajectory itself; Monte Carlo."""

import json
import subprocess
import sys
from concurrent.futures import ThreadPoolExecutor
from pathlib import Path

import numpy as np
import pytest

from workbench.engine import planning

ROOT = Path(__file__).resolve().parents[1]


def inside(rect, x, z, tol=1e-9):
    return rect[0] - tol <= x <= rect[1] + tol and rect[2] - tol <= z <= rect[3] + tol


def in_obstacle(ob, x, z):
    if isinstance(ob, dict):  # convex polygon, counter-clockwise or not
        pts = np.array(ob["polygon"], float)
        signs = []
        for a, b in zip(pts, np.roll(pts, -1, axis=0)):
            signs.append((b[0] - a[0]) * (z - a[1]) - (b[1] - a[1]) * (x - a[0]))
        return all(s > 0 for s in signs) or all(s < 0 for s in signs)
    return ob[0] < x < ob[1] and ob[2] < z < ob[3]


@pytest.fixture(scope="module", params=["thesis", "narrow_passage", "cluttered"])
def nominal(request):
    return request.param, planning.fly(request.param, seed=0, time_limit=120).to_dict()


def test_nominal_flight_reaches_the_goal(nominal):
    name, d = nominal
    assert d["status"] == "reached", d["reason"]
    tr = d["trajectory"]
    goal = d["map"]["goal"]
    assert np.hypot(tr["x"][-1] - goal[0], tr["z"][-1] - goal[1]) < 0.05


def test_nominal_flight_never_touches_an_obstacle(nominal):
    name, d = nominal
    omap = d["map"]
    xmin, xmax, zmin, zmax = omap["bounds"]
    for x, z in zip(d["trajectory"]["x"], d["trajectory"]["z"]):
        assert xmin <= x <= xmax and zmin <= z <= zmax
        assert not any(in_obstacle(ob, x, z) for ob in omap["obstacles"]), (x, z)


def test_nominal_flight_stays_in_its_current_node(nominal):
    name, d = nominal
    nodes, current = d["nodes"], d["current_node"]
    xs, zs = d["trajectory"]["x"][1:], d["trajectory"]["z"][1:]
    path = d["path"]
    for k, (x, z) in enumerate(zip(xs, zs)):
        node = current[k]
        nxt = path[path.index(node) + 1] if node in path and node != path[-1] else None
        ok = inside(nodes[node], x, z) or (nxt is not None and inside(nodes[nxt], x, z))
        assert ok, f"{name}: step {k} at ({x:.3f}, {z:.3f}) outside node {node}"
    assert d["violations"]["count"] == 0


def test_no_path_is_a_result_not_an_exception():
    m = json.loads((ROOT / "static" / "maps" / "thesis.json").read_text())
    m["obstacles"].append([15.0, 20.0, 15.0, 15.5])
    m["obstacles"].append([15.0, 15.5, 15.5, 20.0])
    r = planning.fly(m, seed=0)
    assert r.status == "no_path"
    assert r.reason


def test_monte_carlo_runs_through_a_replaceable_executor():
    with ThreadPoolExecutor(max_workers=2) as pool:
        s = planning.monte_carlo("thesis", runs=2, initial_angles_deg=(0.0, 60.0),
                                 executor=pool, time_limit=90.0)
    assert s["complete"] and len(s["runs"]) == 4
    rows = {r["theta1_deg"]: r for r in s["table"]}
    assert set(rows) == {0.0, 60.0}
    for r in rows.values():
        total = (r["success_rate"] + r["collision_rate"] + r["timeout_rate"]
                 + r["other_failure_rate"])
        assert total == pytest.approx(1.0)
    # same seeds, same answers
    s2 = planning.monte_carlo("thesis", runs=2, initial_angles_deg=(0.0, 60.0), time_limit=90.0)
    assert [r["status"] for r in s2["runs"]] == [r["status"] for r in s["runs"]]
    assert s2["runs"][0]["x"] == s["runs"][0]["x"]


def test_plan_cli_json_contract(tmp_path):
    p = subprocess.run([sys.executable, "-m", "workbench", "plan", "narrow_passage", "--json"],
                       cwd=ROOT, capture_output=True, text=True, timeout=300,
                       env={"MPLBACKEND": "Agg", "PATH": "/usr/bin:/bin", "PYTHONPATH": str(ROOT)})
    assert p.returncode == 0, p.stderr
    d = json.loads(p.stdout)
    for key in ("nodes", "path", "trajectory", "violations", "status", "reason"):
        assert key in d
    assert all(len(n) == 4 for n in d["nodes"])
    assert "t" in d["trajectory"] and "theta2" in d["trajectory"]


def test_plan_cli_bad_map_is_one_line(tmp_path):
    bad = tmp_path / "bad.json"
    bad.write_text(json.dumps({"bounds": [0, 10, 0, 10], "obstacles": [[2, 1, 0, 3]],
                               "start": [5, 5], "goal": [8, 8]}))
    p = subprocess.run([sys.executable, "-m", "workbench", "plan", str(bad)], cwd=ROOT,
                       capture_output=True, text=True, timeout=120,
                       env={"MPLBACKEND": "Agg", "PATH": "/usr/bin:/bin", "PYTHONPATH": str(ROOT)})
    assert p.returncode == 2
    assert p.stderr.startswith("error: obstacles[0]") and len(p.stderr.strip().splitlines()) == 1
