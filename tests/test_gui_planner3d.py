"""The MPC-Graph planner on 3-D maps in the browser (issue 12), driven in-process as
test_gui.py does: setting a viser handle's ``value`` fires its callback in this thread, as a
browser's change does.

The scene a session draws goes through :class:`RecordingScene`, which hands every call on to
the real viser scene and remembers the last call per node name, so the tests read what the
browser is sent (the obstacles, the one batched node mesh, the path, the vehicle's poses).
"""

from __future__ import annotations

import json
import time
from typing import Any

import numpy as np
import pytest


import models  # noqa: E402
from models import ConfigError  # noqa: E402
from workbench.engine import planning  # noqa: E402
from workbench.apps.gui import scene as gs  # noqa: E402
from workbench.apps.gui.panels import TITLES  # noqa: E402
from workbench.apps.gui.session import Session  # noqa: E402
from workbench.apps.gui.settings import Settings  # noqa: E402
from workbench.apps.gui.settings.planner import check_planner  # noqa: E402
from workbench.apps.gui.settings.vehicle import default_scenario  # noqa: E402

MAP = "wall_window"  # 16 × 8 × 5 m, a wall with one window; flown in about 0.5 s


class RecordingScene:
    """A viser scene that remembers the last ``add_*`` call per node name (forgotten when
    the node, or a parent, is removed) and passes every call on."""

    def __init__(self, scene: Any) -> None:
        self._scene = scene
        self.nodes: dict[str, tuple[str, tuple, dict]] = {}

    def __getattr__(self, attr: str) -> Any:
        real = getattr(self._scene, attr)
        if attr == "remove_by_name":
            def remove(name: str) -> Any:
                for n in [n for n in self.nodes if n == name or n.startswith(name + "/")]:
                    del self.nodes[n]
                return real(name)
            return remove
        if not attr.startswith("add_"):
            return real

        def add(name: str, *args: Any, **kwargs: Any) -> Any:
            self.nodes[name] = (attr, args, kwargs)
            return real(name, *args, **kwargs)
        return add

    def under(self, root: str, method: str) -> dict[str, tuple[tuple, dict]]:
        """The live nodes below ``root`` drawn with ``method``."""
        return {n: (a, k) for n, (m, a, k) in self.nodes.items()
                if n.startswith(root + "/") and m == method}


_count = iter(range(100_000))


def _session(server, settings: Settings | None = None) -> tuple[Session, RecordingScene]:
    n = next(_count)
    scene = RecordingScene(server.scene)
    s = Session(gui=server.gui, scene=scene, prefix=f"/p3d{n}", name=f"p3d{n}",
                debounce_s=0.005,
                settings=settings or Settings(scenario=default_scenario()))
    s.request_run()
    assert s.wait_idle(60), "the first run did not finish"
    return s, scene


@pytest.fixture
def on_map(server):
    """A session that picked the 3-D map in the map dropdown (its graph delivered)."""
    s, scene = _session(server)
    s.panels.planner.map.value = MAP
    assert s.wait_idle(30)
    yield s, scene
    s.close()


def _wait_running(s: Session, kind: str, timeout_s: float = 30.0) -> None:
    deadline = time.monotonic() + timeout_s
    while s.worker.running_kind != kind:
        assert time.monotonic() < deadline, f"the {kind} job never started"
        time.sleep(0.01)


def test_picking_a_3d_map_draws_obstacles_one_batched_node_mesh_and_the_path(on_map):
    s, scene = on_map
    ps, root = s.planner, s.view.planner_root
    assert ps.omap.name == MAP and ps.omap.dim == 3 and ps.plan.found, s.message
    assert s.view_mode == "planner"
    omap = planning.load_map(MAP)

    # the obstacles: one mesh exactly as large as their union's bounding box (map frame)
    (args, _), = scene.under(root, "add_mesh_trimesh").values()
    boxes = omap.boxes
    np.testing.assert_allclose(args[0].bounds, [boxes[:, 0::2].min(0), boxes[:, 1::2].max(0)])
    assert len(scene.under(root, "add_line_segments")[f"{root}/obstacle_edges"][0][0]) \
        == 12 * len(boxes)

    # every node of the cover: instances of ONE translucent box, centred and sized as the node
    (batched,) = scene.under(root, "add_batched_meshes_trimesh").items()
    name, (args, kwargs) = batched
    assert name == f"{root}/nodes"
    bounds = np.asarray(ps.cover.bounds)
    assert bounds.shape[1] == 6 and len(args[2]) == len(bounds) > 10
    np.testing.assert_allclose(args[2], (bounds[:, 0::2] + bounds[:, 1::2]) / 2)
    np.testing.assert_allclose(kwargs["batched_scales"], bounds[:, 1::2] - bounds[:, 0::2])
    assert args[0].visual.material.alphaMode == "BLEND"

    # the Dijkstra path: start → the overlaps' centroids → goal, in map coordinates (z up)
    path = scene.under(root, "add_line_segments")[f"{root}/path"][0][0]
    line = np.vstack([path[:, 0], path[-1:, 1]])
    np.testing.assert_allclose(line, np.vstack([omap.start, ps.plan.references, omap.goal]))
    for marker, q in (("start", omap.start), ("goal", omap.goal)):
        assert scene.nodes[f"{root}/{marker}"][2]["position"] == pytest.approx(q)

    # the controls follow the map: [x, y, z] points, the quadrotors, θ(0) for Monte Carlo
    p = s.panels
    assert p.planner.start_3d.visible and not p.planner.start.visible
    assert p.planner.start_3d.value == pytest.approx(omap.start)
    assert p.planner.vehicle.options == (TITLES["quadrotor_appendage"], TITLES["quadrotor"])
    assert p.planner.vehicle.value == TITLES["quadrotor_appendage"]
    assert p.planner.mc_angles.label.startswith("initial θ ")
    assert "3-D map" in p.planner.map_note.content and "(Q2)" in p.planner.map_note.content
    assert "**graph** (3-D)" in p.planner.md.content


def test_a_3d_flight_plays_back_with_the_appendage_quadrotor_in_the_map_frame(on_map):
    s, scene = on_map
    s.panels.planner.fly.value = True  # the "Run plan" button
    assert s.wait_idle(60)
    f = s.planner.flight
    assert f is not None and f["status"] == "reached" and f["model"] == "quadrotor_appendage", \
        s.message
    root = s.view.planner_root
    meshes = scene.under(f"{root}/vehicle", "add_mesh_trimesh")
    body_mesh = gs.body_mesh("quadrotor_appendage", partner=False)  # as VehicleNodes asks
    assert meshes[f"{root}/vehicle/body/mesh"][0][0] is body_mesh
    assert meshes[f"{root}/vehicle/joint/mesh"][0][0] is gs.appendage_mesh("quadrotor_appendage")
    flown = scene.under(root, "add_line_segments")[f"{root}/flown"][0][0]
    np.testing.assert_allclose(flown[0, 0], [f["positions"][a][0] for a in "xyz"])

    # playback: the vehicle is where the flight's map-frame positions say (z up), while the
    # model flew with z down
    assert s.duration() == pytest.approx(f["trajectory"]["t"][-1])
    body, joint = s.view._flight[0].body, s.view._flight[0].joint
    t = f["trajectory"]["t"]
    for k in (0, len(t) // 3, len(t) - 1):
        s.seek(t[k])
        q = [f["positions"][a][k] for a in "xyz"]
        assert np.asarray(body.position) == pytest.approx(q, abs=1e-9)
        assert np.asarray(joint.position) == pytest.approx(q, abs=1e-9)
        assert q[2] == pytest.approx(-f["trajectory"]["z"][k]) and q[2] > 0.5
    s.set_playing(True)
    s.seek(0.0)
    s.set_playing(True)
    s.tick(1.0)
    assert s.playback.time == pytest.approx(1.0)
    assert np.asarray(body.position) != pytest.approx([f["positions"][a][0] for a in "xyz"])


def test_3d_start_and_goal_are_edited_checked_and_replanned(on_map):
    s, scene = on_map
    p, ps = s.panels, s.planner
    omap = ps.omap
    # inside the wall (obstacles[0]): refused, naming the field; settings and plan kept
    before, plan = json.dumps(s.settings.planner), ps.plan
    p.planner.start_3d.value = (8.0, 4.0, 0.5)
    assert s.wait_idle(30)
    assert s.message.startswith("planner.start: ") and "obstacles[0]" in s.message
    assert json.dumps(s.settings.planner) == before and s.planner.plan is plan
    assert p.planner.start_3d.value == pytest.approx(omap.start)  # the control is put back
    p.planner.goal_3d.value = (14.0, 6.5, 9.0)  # above the ceiling
    assert s.wait_idle(30)
    assert s.message.startswith("planner.goal: ") and "z in (0, 5)" in s.message
    assert json.dumps(s.settings.planner) == before

    # a free start: kept, and the graph is re-grown from it and re-planned
    p.planner.start_3d.value = (2.0, 2.0, 2.0)
    assert s.wait_idle(30)
    assert s.settings.planner["start"] == [2.0, 2.0, 2.0]
    assert s.planner.plan is not plan and s.planner.plan.found, s.message
    assert s.planner.key == (MAP, 0, (2.0, 2.0, 2.0))
    assert s.planner.plan.polyline[0] == pytest.approx([2.0, 2.0, 2.0])
    root = s.view.planner_root
    assert scene.nodes[f"{root}/start"][2]["position"] == pytest.approx((2.0, 2.0, 2.0))
    p.planner.goal_3d.value = (14.0, 7.0, 2.0)
    assert s.wait_idle(30)
    assert s.planner.plan.polyline[-1] == pytest.approx([14.0, 7.0, 2.0])
    assert s.settings.planner["goal"] == [14.0, 7.0, 2.0]


def test_the_vehicle_follows_the_map_dimension(on_map):
    s, _ = on_map
    p = s.panels
    before = json.dumps(s.settings.planner)
    # a planar vehicle forced onto the 3-D map (a client can send any string): refused
    p.planner.vehicle.value = TITLES["birotor_appendage"]
    assert s.wait_idle(30)
    assert s.message.startswith("planner.model: 'birotor_appendage' flies planar maps")
    assert "quadrotor_appendage or quadrotor" in s.message
    assert json.dumps(s.settings.planner) == before
    assert p.planner.vehicle.value == TITLES["quadrotor_appendage"]

    p.planner.vehicle.value = TITLES["quadrotor"]  # Q1 is selectable on 3-D maps
    assert s.wait_idle(30)
    assert s.settings.planner["model"] == "quadrotor"
    s.planner_request("fly")
    assert s.wait_idle(60)
    assert s.planner.flight["model"] == "quadrotor"
    assert s.view._flight[1].model_name == "quadrotor" and s.view._flight[0].joint is None

    # a planar map: Q1 does not fly it; the choice falls back to P2, saying so
    p.planner.map.value = "thesis"
    assert s.wait_idle(30)
    said = " | ".join(text for _, text in s.messages)
    assert "planner.model: quadrotor does not fly planar maps" in said
    assert s.settings.planner["model"] is None and s.planner.omap.dim == 2
    assert s.planner.flight is None  # the other map's flight is not shown on this one
    assert p.planner.vehicle.options == (TITLES["birotor_appendage"],)
    assert p.planner.vehicle.disabled and p.planner.start.visible and not p.planner.start_3d.visible
    assert p.planner.mc_angles.label.startswith("initial θ1 ")
    p.planner.vehicle.value = TITLES["quadrotor_appendage"]
    assert s.wait_idle(30)
    assert s.message.startswith("planner.model: 'quadrotor_appendage' flies 3-D maps")
    assert s.settings.planner["model"] is None


def test_monte_carlo_on_a_3d_map_draws_traces_newest_wins_and_cancels(on_map):
    s, scene = on_map
    p = s.panels
    p.planner.mc_angles.value = "0"
    p.planner.mc_runs.value = 50
    assert s.wait_idle(30)
    s.planner_request("montecarlo")
    _wait_running(s, "montecarlo")
    p.planner.mc_runs.value = 2  # a newer request cancels the running batch and runs instead
    p.planner.montecarlo.value = True
    assert s.wait_idle(120)
    mc = s.planner.montecarlo
    assert mc is not None and mc["runs_per_angle"] == 2 and len(mc["runs"]) == 2, s.message
    assert mc["dimension"] == 3 and mc["angle_key"] == "theta_deg"

    root = s.view.planner_root
    segs, kwargs = scene.under(root, "add_line_segments")[f"{root}/montecarlo"]
    segs = segs[0]
    assert len(segs) == sum(len(r["x"]) - 1 for r in mc["runs"])
    np.testing.assert_allclose(segs[0, 0], [mc["runs"][0][a][0] for a in "xyz"])
    assert segs[:, :, 2].min() > 0  # z up: above the floor
    assert "| θ(0) deg |" in p.planner.md.content and "| 0 | 2 |" in p.planner.md.content

    # Cancel: the running batch stops, the last one (and its traces) stays
    p.planner.mc_runs.value = 50
    assert s.wait_idle(30)
    p.planner.montecarlo.value = True
    _wait_running(s, "montecarlo")
    p.planner.cancel.value = True
    assert s.wait_idle(60)
    assert s.message == "Monte Carlo cancelled"
    assert s.planner.montecarlo is mc and f"{root}/montecarlo" in scene.nodes


def test_export_and_import_round_trip_3d_start_goal_and_vehicle(server, on_map):
    s, _ = on_map
    s.panels.planner.vehicle.value = TITLES["quadrotor"]
    s.panels.planner.start_3d.value = (2.0, 2.0, 2.0)
    s.panels.planner.goal_3d.value = (14.0, 7.0, 2.0)
    assert s.wait_idle(30)
    text = s.export_json()
    exported = json.loads(text)
    assert exported["planner"]["map"] == MAP and exported["planner"]["model"] == "quadrotor"
    assert exported["planner"]["start"] == [2.0, 2.0, 2.0]

    other, _ = _session(server)
    try:
        assert other.import_text(text, filename="session.json"), other.message
        assert other.wait_idle(30)
        assert other.settings.to_dict() == s.settings.to_dict()
        assert other.panels.planner.start_3d.visible
        assert other.panels.planner.start_3d.value == pytest.approx((2.0, 2.0, 2.0))
        assert other.panels.planner.goal_3d.value == pytest.approx((14.0, 7.0, 2.0))
        assert other.panels.planner.vehicle.value == TITLES["quadrotor"]
        assert other.planner.omap.name == MAP  # the imported map's graph, not the last one's
        assert other.planner.plan.polyline[0] == pytest.approx([2.0, 2.0, 2.0])

        # a file whose start does not fit the map is refused as a whole, naming the field
        keep = other.settings.to_dict()
        for key, value, why in (("start", [2.0, 2.0], "must be [x, y, z]"),
                                ("goal", [8.0, 4.0, 0.5], "obstacles[0]"),
                                ("model", "birotor", "flies planar maps")):
            bad = json.loads(text)
            bad["planner"][key] = value
            assert not other.import_text(json.dumps(bad), filename="bad.json")
            assert other.message.startswith(f"import: planner.{key}: ") and why in other.message
            assert other.settings.to_dict() == keep
    finally:
        other.close()


@pytest.mark.parametrize("planner, field", [
    ({"map": "thesis", "start": [1.0, 2.0, 3.0]}, "planner.start"),
    ({"map": MAP, "goal": [1.0, 2.0]}, "planner.goal"),
    ({"map": MAP, "goal": [1.0, "2", 3.0]}, "planner.goal"),
    ({"map": MAP, "start": [-1.0, 2.0, 1.0]}, "planner.start"),
    ({"map": MAP, "model": "birotor_appendage"}, "planner.model"),
    ({"map": "thesis", "model": "quadrotor"}, "planner.model"),
    ({"map": MAP, "model": "quadrotr"}, "planner.model"),
    ({"start": [2.0, 2.0, 2.0]}, "planner.start"),  # no map: the default, planar, one
])
def test_planner_settings_take_points_of_the_maps_dimension(planner, field):
    with pytest.raises(ConfigError) as err:
        check_planner(planner, Settings().planner)
    assert err.value.field == field
    ok = check_planner({"map": MAP, "start": [2, 2, 2], "goal": [14, 7, 2], "model": "quadrotor"})
    assert ok == {"map": MAP, "start": [2.0, 2.0, 2.0], "goal": [14.0, 7.0, 2.0],
                  "model": "quadrotor"}
    assert check_planner({"map": "thesis", "start": [2, 2]})["start"] == [2.0, 2.0]
    # the default vehicle is stored as "the map's default"
    assert check_planner({"map": MAP, "model": "quadrotor_appendage"})["model"] is None


def test_the_display_frame_is_the_3d_maps_frame():
    q = models.get("quadrotor_appendage")
    x = np.zeros((1, len(q.state_names)))
    x[0, q.state_index("x")], x[0, q.state_index("y")], x[0, q.state_index("z")] = 1, 2, -3
    tr = gs.track_from_states(q, np.zeros(1), x)
    ipos, _ = planning.QUADROTOR_AXES.indices(q.state_names)
    np.testing.assert_allclose(tr.body_position[0], planning.QUADROTOR_AXES.to_map(x, ipos)[0])
    np.testing.assert_allclose(tr.body_position[0], [1, -2, 3])  # y left, z up
    # a pitch nose-up in the model (θ > 0 about its y, which points right) lifts the nose in
    # the display too
    x[0, q.state_index("theta")] = 0.3
    rot = gs.Rotation.from_quat(gs.track_from_states(q, np.zeros(1), x).body_wxyz[0],
                                scalar_first=True)
    assert rot.apply([1, 0, 0])[2] > 0.25
    # a 3-D map's camera sees the whole room from outside it, looking at its centre
    position, look_at = gs.map_camera(planning.load_map(MAP).bounds)
    assert look_at == pytest.approx((8.0, 4.0, 2.5)) and position[1] < 0 and position[2] > 5


def test_planner_jobs_run_in_the_engine_pool_when_the_server_has_one(server):
    """``workbench serve`` gives sessions an EnginePool: a flight and a Monte Carlo batch go
    to its worker processes (off the server's GIL) and come back as the in-process ones."""
    from workbench.apps.gui import jobs
    from workbench.engine.runner import EnginePool

    with EnginePool(1) as pool:
        s, _ = _session(server)
        s.engine_pool = pool  # (the app hands its pool to every session it makes)
        try:
            s.panels.planner.map.value = MAP
            assert s.wait_idle(30)
            remote = pool.remote_runs
            s.planner_request("fly")
            assert s.wait_idle(60)
            assert pool.remote_runs == remote + 1 and pool.fallbacks == 0
            here = jobs.fly(dict(s.settings.planner))[1]
            assert s.planner.flight["status"] == "reached"
            np.testing.assert_array_equal(s.planner.flight["positions"]["z"],
                                          here["positions"]["z"])
            assert s.view.duration("planner") == pytest.approx(here["trajectory"]["t"][-1])

            s.panels.planner.mc_angles.value = "0"
            s.panels.planner.mc_runs.value = 50
            assert s.wait_idle(30)
            s.planner_request("montecarlo")  # cancel crosses the process boundary
            _wait_running(s, "montecarlo")
            s.cancel_planner()
            assert s.wait_idle(60) and s.message == "Monte Carlo cancelled"
            assert s.planner.montecarlo is None

            # an error in the worker is raised here with its field
            p = {**s.settings.planner, "model": "birotor_appendage"}
            with pytest.raises(ConfigError) as err:
                pool.call(jobs.fly, p)
            assert err.value.field == "model" and "flies planar maps" in err.value.message
        finally:
            s.close()
