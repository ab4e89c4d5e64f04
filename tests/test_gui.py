"""The browser workbench driven in-process: setting a viser handle's ``value`` fires its
callback (in this thread, ``event.client is None``), exactly what a browser's change does,
so these tests check that the GUI re-runs the same engine the CLI uses.

No browser here (see test_browser.py): sessions put their elements on ``server.gui`` /
``server.scene`` of a real viser server bound to 127.0.0.1 on a free port.
"""

from __future__ import annotations

import json
import math
import threading
import time
from dataclasses import replace
from types import SimpleNamespace

import numpy as np
import pytest


from workbench.apps import cli  # noqa: E402
from workbench.engine import closed_loop as engine  # noqa: E402
from workbench.apps.gui import scene as gs  # noqa: E402
from workbench.apps.gui.app import WorkbenchApp  # noqa: E402
from workbench.apps.gui.worker import Worker  # noqa: E402
from workbench.apps.gui.settings import Settings  # noqa: E402
from workbench.apps.gui.settings.weights import LOG_MIN  # noqa: E402
from workbench.engine.scenario import transfer  # noqa: E402

import models  # noqa: E402


from conftest import make_session  # noqa: E402


@pytest.fixture
def session(server):
    s = make_session(server)
    yield s
    s.close()


def test_weight_slider_reruns_engine_with_new_weight(session):
    first = session.result
    assert first is not None and first.status == "ok"
    runs, plots = session.runs_done, session.panels.results.plot.updates
    metrics_before = session.panels.results.metrics.content
    y_before = np.array(session.panels.results.plot.figure.data[0]["y"])

    session.panels.weights.q["x"].value = -0.5  # log₁₀: Q[x] = 0.316
    assert session.wait_idle(30)

    r = session.result
    assert r is not first and session.runs_done == runs + 1, session.message
    assert r.Q[0, 0] == pytest.approx(10 ** -0.5, rel=1e-3)
    assert session.settings.scenario["weights"]["Q"][0] == pytest.approx(0.3162)
    assert session.panels.weights.note.content.startswith("Q = diag(0.3162, 1, 1, 0.1,")
    # the same engine the CLI runs, with the new weights
    assert session.panels.results.plot.updates == plots + 1
    assert not np.allclose(np.array(session.panels.results.plot.figure.data[0]["y"]), y_before)
    assert session.panels.results.metrics.content != metrics_before
    assert session.latencies_ms[-1] > 0


def test_value_outside_slider_range_is_clipped_with_message(session):
    session.panels.weights.q["theta2"].value = 12.0  # typed into the number box beside the slider
    assert session.wait_idle(30)
    assert "weights.Q[theta2]" in session.message and "[-4, 3]" in session.message
    assert session.panels.weights.q["theta2"].value == pytest.approx(3.0)  # put back in range
    assert session.result.Q[3, 3] == pytest.approx(1000.0)

    session.panels.vehicle.duration.value = 1e9
    assert session.wait_idle(30)
    assert "duration" in session.message and "[1, 60] s" in session.message
    assert session.result.scenario.duration == 60.0


def test_not_a_number_is_refused_and_settings_kept(session):
    before = json.dumps(session.settings.to_dict(), sort_keys=True)
    runs = session.runs_done
    session.panels.weights.r["tau"].value = math.nan
    assert session.wait_idle(10)
    assert "weights.R[tau]" in session.message and "finite" in session.message
    assert json.dumps(session.settings.to_dict(), sort_keys=True) == before
    assert session.runs_done == runs


def test_diverging_run_is_a_message_and_the_last_good_result_stays(session):
    # The thesis' first-approach weights (θ2, θ̇2 unweighted, τ at 0.01) fly from 5°...
    for handle, value in ((session.panels.weights.q["theta2"], LOG_MIN),
                          (session.panels.weights.q["theta2_dot"], LOG_MIN),
                          (session.panels.weights.r["tau"], -2.0)):
        handle.value = value
        assert session.wait_idle(30)
    good = session.result
    assert good.status == "ok" and good.Q[3, 3] == 0.0
    session.panels.vehicle.initial["theta1"].value = 40.0  # ... and tip the appendage over from 40°
    assert session.wait_idle(30)
    assert session.result is good
    assert session.failed is not None and session.failed.status == "diverged"
    assert "diverged" in session.message and "kept" in session.message
    labels = [t["name"] for t in session.panels.results.plot.figure.data]
    assert any("not kept" in name for name in labels)
    exported = json.loads(session.export_json())
    assert exported["result"]["status"] == "ok"  # export holds the good run


def test_bounds_exceeded_are_said_and_tabled_while_the_run_stays_ok(session):
    # The thesis' first-approach weights (θ2, θ̇2 unweighted, τ at 0.01) fly from 5°, but
    # swing the appendage past its joint range and ask more than its ±5 N·m (issue 14).
    for handle, value in ((session.panels.weights.q["theta2"], LOG_MIN),
                          (session.panels.weights.q["theta2_dot"], LOG_MIN),
                          (session.panels.weights.r["tau"], -2.0)):
        handle.value = value
        assert session.wait_idle(30)
    r = session.result
    assert r.status == "ok" and r.Q[3, 3] == 0.0 and r.R[2, 2] == pytest.approx(0.01)
    over = engine.exceeded(r)
    assert [o.split()[0] for o in over] == ["theta2", "tau"], over
    assert session.message.startswith(f"{r.model.title}, lqr: ok (")
    assert session.message.endswith(f"; bounds exceeded: {', '.join(over)}")
    assert session.messages[-1][0] == "warning"
    assert session.panels.status.content.startswith("**warning:** ")
    # the metrics: the excess beyond its bound per bounded state, and per bounded input
    md = session.panels.results.metrics.content
    assert "| beyond bound |" in md.splitlines()[2]
    row = {line.split("|")[1].strip(): line for line in md.splitlines() if line.startswith("| ")}
    assert row["theta2"].endswith(f"| **{math.degrees(r.violations['theta2']):.3g}°** |")
    assert row["theta1"].endswith("| 0 |")  # bounded, within its bound
    session.panels.results.signal_boxes["x_dot"].value = True  # plot a rate: it has no bound
    assert session.wait_idle(30)
    metrics = session.panels.results.metrics.content
    assert "| x_dot |" in metrics
    assert metrics.split("| x_dot |")[1].split("\n")[0].endswith("| — |")
    assert f"inputs beyond bounds (N, N·m): F1 0, F2 0, tau **{r.violations['tau']:.3g}**" in md
    assert "thrust total variation" in md

    session.panels.weights.reset.value = True  # the browser's defaults fly within the bounds
    assert session.wait_idle(30)
    assert session.result is not r and not engine.exceeded(session.result)
    assert "bounds exceeded" not in session.message and session.messages[-1][0] == "info"
    md = session.panels.results.metrics.content
    assert "inputs beyond bounds (N, N·m): F1 0, F2 0, tau 0" in md
    rows = [line for line in md.splitlines() if line.startswith("| ") and "state" not in line]
    assert rows and all(line.endswith(("| 0 |", "| — |")) for line in rows), rows


def test_a_failed_run_after_a_model_switch_shows_the_new_vehicle_alone(server, monkeypatch):
    from workbench.apps.gui.panels import TITLES

    # The browser's defaults fly both vehicles from 40°; the failure is staged: the appendage
    # vehicle's runs use the thesis' first-approach weights (θ2 unweighted, τ at 0.01), which
    # tip it over from there. What is tested is what the browser shows afterwards.
    real_run = engine.run

    def run(scn, **kw):
        if scn.model == "birotor_appendage":
            scn = replace(scn, weights={"Q": [1, 1, 1, 0, 1, 1, 1, 0], "R": [1, 1, 0.01]})
        return real_run(scn, **kw)

    monkeypatch.setattr(engine, "run", run)
    s = make_session(server, "birotor")
    try:
        s.panels.vehicle.initial["theta1"].value = 40.0  # flies on the conventional bi-rotor
        assert s.wait_idle(30) and s.result.status == "ok", s.message
        good = s.result
        # θ1(0) = 40° goes along: diverges
        s.panels.vehicle.model.value = TITLES["birotor_appendage"]
        assert s.wait_idle(30)
        assert s.result is good and s.failed.model.name == "birotor_appendage"
        assert s.failed.status == "diverged"
        assert "diverged" in s.message and "kept" in s.message
        assert f"shown for {TITLES['birotor_appendage']} alone" in s.message
        fig = s.panels.results.plot.figure
        assert {t["name"] for t in fig.data} == {"diverged (not kept)"}  # one vehicle only
        titles = [a["text"] for a in fig.spec["layout"]["annotations"]]
        assert "theta2 (deg)" in titles and "tau (N·m)" in titles
        assert "birotor (w/o appendage)" not in s.panels.results.metrics.content
        assert [track.model_name for track, _, _ in s.tracks()] == ["birotor_appendage"]
        assert [m for m, _, _ in s.view._layout] == ["birotor_appendage"]  # the 3-D view
        assert json.loads(s.export_json())["result"]["model"] == "birotor"  # still kept
    finally:
        s.close()


def test_two_sessions_do_not_see_each_other(server):
    a, b = make_session(server), make_session(server)
    try:
        b_settings = json.dumps(b.settings.to_dict(), sort_keys=True)
        b_result, b_runs = b.result, b.runs_done
        a.panels.weights.q["z"].value = 1.5
        a.panels.vehicle.reference["x"].value = 0.5
        assert a.wait_idle(30) and b.wait_idle(5)
        assert a.result.Q[1, 1] == pytest.approx(10 ** 1.5, rel=1e-3), a.message
        assert a.result.scenario.reference == {"x": 0.5}
        assert b.result is b_result and b.runs_done == b_runs
        assert json.dumps(b.settings.to_dict(), sort_keys=True) == b_settings
        assert b.panels.weights.q["z"].value == pytest.approx(0.0)
    finally:
        a.close(), b.close()


def test_newest_request_wins_and_cancels_the_running_one():
    delivered: list[str] = []
    cancelled = threading.Event()
    started = threading.Event()
    errors: list[BaseException] = []
    w = Worker("test-worker", on_error=lambda kind, exc: errors.append(exc), debounce_s=0.5)

    def slow(cancel: threading.Event) -> str:
        started.set()
        if cancel.wait(5.0):
            cancelled.set()
        return "slow"

    try:
        w.submit("run", slow, delivered.append)
        assert started.wait(5)
        burst = [threading.Thread(target=w.submit, args=("run", lambda c, i=i: f"v{i}",
                                                         delivered.append))
                 for i in range(20)]  # a drag: many values at once, from many threads
        for t in burst:
            t.start()
        for t in burst:
            t.join()
        w.submit("run", lambda c: "last", delivered.append)
        assert w.wait_idle(10)
        assert cancelled.is_set(), "the running job was not cancelled"
        assert "slow" not in delivered
        assert delivered == ["last"]  # within the debounce window: only the newest runs
        # another kind waits its turn, it does not cancel
        w.submit("graph", lambda c: "g", delivered.append)
        w.submit("run", lambda c: "r", delivered.append)
        assert w.wait_idle(10) and {"g", "r"} <= set(delivered)
        w.submit("run", lambda c: 1 / 0, delivered.append)
        assert w.wait_idle(10) and isinstance(errors[-1], ZeroDivisionError)
        w.submit("run", lambda c: "alive", delivered.append)  # the owner thread survived
        assert w.wait_idle(10) and delivered[-1] == "alive"
    finally:
        w.stop()


def test_export_c_controller_downloads_the_folder_workbench_export_writes(session, tmp_path,
                                                                        monkeypatch, capsys):
    import io
    import zipfile

    session.panels.vehicle.controller.value = "MPC"
    assert session.wait_idle(60) and session.result.scenario.controller == "mpc"
    sent = []
    monkeypatch.setattr(session, "download", lambda name, content: sent.append((name, content)))
    session.panels.files.export_c.value = True  # the button, as a browser's click
    ((name, content),) = sent
    assert name == "workbench-birotor_appendage-mpc-c.zip" and "exported the C" in session.message
    zipped = zipfile.ZipFile(io.BytesIO(content))
    stem = "birotor_appendage-mpc-c/"
    files = {n[len(stem):]: zipped.read(n) for n in zipped.namelist()}
    assert all(n.startswith(stem) for n in zipped.namelist())
    # The same folder as `workbench export` of the session's own JSON export writes.
    doc = tmp_path / "session.json"
    doc.write_text(session.export_json())
    assert cli.main(["export", str(doc), "--out", str(tmp_path / "cli"), "--json"]) == 0
    info = json.loads(capsys.readouterr().out)
    assert sorted(files) == info["files"]
    for same in ("controller.c", "controller.h", "controller_data.c", "scenario.toml",
                 "Makefile", "README.md", "closed_loop.c"):
        assert files[same] == (tmp_path / "cli" / same).read_bytes(), same

    before = json.dumps(session.settings.to_dict(), sort_keys=True)
    session.panels.vehicle.controller.value = "NMPC"  # not exportable: said, settings kept
    assert session.wait_idle(60)
    sent.clear()
    kept = json.dumps(session.settings.to_dict(), sort_keys=True)
    session.panels.files.export_c.value = True
    assert not sent and session.message.startswith("controller: 'nmpc' cannot be exported")
    assert json.dumps(session.settings.to_dict(), sort_keys=True) == kept != before


def test_export_runs_unchanged_with_workbench_run_and_imports_back(server, session, tmp_path,
                                                                    capsys):
    session.panels.weights.q["theta1"].value = 0.5
    session.panels.limits.tau_on.value = True
    session.panels.limits.tau_max.value = 4.0
    world = session.panels.world  # and a world: a gust, noisy sensors, a Kalman filter, a
    world.gust.value = True       # heavier plant (tests/test_gui_world.py: each control)
    world.noise.value = 0.5
    world.estimator.value = "kalman"
    world.mass.value = 10.0
    assert session.wait_idle(60)
    assert session.result.scenario.limits == {"tau_max": 4.0}
    assert [e["kind"] for e in session.result.scenario.disturbances] == ["gust"]
    assert session.result.scenario.estimator == {"kind": "kalman"}
    path = tmp_path / "tuned.json"
    path.write_text(session.export_json())

    assert cli.main(["run", str(path), "--json"]) == 0
    headless = json.loads(capsys.readouterr().out)
    assert headless["weights"] == session.result.to_dict()["weights"]
    assert headless["metrics"]["x"]["settling_time"] == pytest.approx(
        session.result.metrics["x"]["settling_time"], rel=1e-9)
    ours = session.result.to_dict()
    for key in ("disturbance_inputs", "estimate", "measurement", "params", "disturbances"):
        assert headless[key] == ours[key], key

    toml = tmp_path / "tuned.toml"
    toml.write_text(session.export_toml())
    assert cli.main(["run", str(toml), "--json"]) == 0
    assert json.loads(capsys.readouterr().out)["weights"] == headless["weights"]

    other = make_session(server)
    try:
        assert other.import_text(path.read_text(), filename="tuned.json"), other.message
        assert other.wait_idle(30)
        assert other.settings.to_dict() == session.settings.to_dict()
        np.testing.assert_array_equal(other.result.sim.x, session.result.sim.x)
        assert other.panels.weights.q["theta1"].value == pytest.approx(0.5)
        assert other.panels.limits.tau_on.value is True
        ow = other.panels.world
        assert (ow.gust.value, ow.noise.value, ow.estimator.value, ow.mass.value) == \
            (True, 0.5, "kalman", 10.0)
        assert not other.import_text("{not json", filename="broken.json")
        assert "import" in other.message and other.settings.to_dict() == session.settings.to_dict()
    finally:
        other.close()


def test_teaching_preset_loads_a_table_row(session):
    panels = session.panels
    exp_label = next(k for k in panels.presets.experiment.options if k.startswith("table_6_1"))
    panels.presets.experiment.value = exp_label
    row = next(k for k in panels.presets.exp_run.options if k.startswith("3 — w/ appendage"))
    panels.presets.exp_run.value = row
    assert session.wait_idle(30)
    scn = session.result.scenario
    assert scn.model == "birotor_appendage" and scn.initial == {"theta1": 5.0}
    assert session.result.Q[2, 2] == pytest.approx(10.0)  # row 3 weighs θ1 by 10
    assert panels.weights.q["theta1"].value == pytest.approx(1.0)
    assert "loaded preset" in session.message


def test_compare_overlays_the_conventional_vehicle(session):
    session.panels.vehicle.compare.value = True
    assert session.wait_idle(30)
    assert session.partner is not None and session.partner.model.name == "birotor"
    assert session.partner.scenario.initial == session.result.scenario.initial
    names = {t["name"] for t in session.panels.results.plot.figure.data}
    assert len(names) == 2
    assert "w/o appendage" in session.panels.results.metrics.content


def test_model_switch_rebuilds_sliders_by_state_name(session):
    title = models.SPECS["quadrotor"].title
    session.panels.vehicle.model.value = title
    assert session.wait_idle(30)
    assert list(session.panels.weights.q) == list(models.SPECS["quadrotor"].state_names)
    assert list(session.panels.weights.r) == ["U1", "U2", "U3", "U4"]
    assert session.result.model.name == "quadrotor"
    assert not session.panels.limits.folder.visible  # no appendage


def test_ampc_runs_with_its_horizon_and_torque_rate_limit(session):
    session.panels.vehicle.duration.value = 3.0
    session.panels.vehicle.controller.value = "A-MPC"
    assert session.wait_idle(60)
    assert session.result.scenario.controller == "ampc", session.message
    assert session.result.status == "ok"
    assert not session.panels.vehicle.np_.disabled
    session.panels.vehicle.np_.value = 20
    session.panels.limits.rate_on.value = True
    assert session.wait_idle(60)
    assert session.result.scenario.mpc["Np"] == 20
    assert "tau_rate_max" in session.result.scenario.limits
    assert not session.panels.progress.visible


def test_planner_graph_start_goal_and_flight(session):
    session.planner_request("graph")
    assert session.wait_idle(30)
    ps = session.planner
    assert ps.plan is not None and ps.plan.found, session.message
    assert session.view_mode == "planner"
    n = len(ps.cover.bounds)
    wxyzs, positions, scales = gs.node_instances(ps.cover.bounds)
    assert positions.shape == (n, 3) and scales.shape == (n, 3)

    obstacle = session.planner.omap.obstacles[0]
    inside = ((obstacle.xmin + obstacle.xmax) / 2, (obstacle.zmin + obstacle.zmax) / 2)
    before = json.dumps(session.settings.planner)
    session.panels.planner.start.value = inside
    assert session.wait_idle(30)
    assert "start" in session.message  # not in free space: a message, nothing lost
    assert session.planner.plan is ps.plan or not session.planner.plan.found
    assert json.dumps(session.settings.planner) == before  # the bad point was not kept
    session.panels.planner.start.value = (2.5, 2.0)
    assert session.wait_idle(30) and session.planner.plan.found

    session.planner_request("fly")
    time.sleep(0.3)
    session.panels.planner.cancel.value = True  # the Cancel button
    assert session.wait_idle(30)
    assert session.worker.running_kind is None and not session.panels.progress.visible


def test_playback_moves_the_vehicle(session):
    session.set_playing(True)
    session.tick(0.5)
    session.tick(0.5)
    assert session.playback.time == pytest.approx(1.0)
    session.tick(1e3)  # past the end: stops there, Play replays from the start
    assert session.playback.time == pytest.approx(session.duration())
    assert not session.playback.playing and session.panels.playback.play.label == "Play"
    session.panels.playback.play.value = True
    assert session.playback.playing and session.playback.time == 0.0
    session.panels.playback.play.value = True  # click: pause
    assert not session.playback.playing and session.panels.playback.play.label == "Play"
    session.panels.playback.play.value = True  # click: play
    assert session.playback.playing
    session.seek(1e6)  # scrubbing clamps to the run and pauses
    assert session.playback.time == pytest.approx(session.duration())
    assert not session.playback.playing


def test_meshes_are_built_once_and_poses_follow_the_states():
    assert gs.body_mesh("quadrotor_appendage") is gs.body_mesh("quadrotor_appendage")
    assert gs.appendage_mesh("birotor") is None
    m = models.get("birotor_appendage")
    x = np.zeros((2, 8))
    x[:, 3] = math.pi / 2
    x[1, 2] = math.pi / 2  # body pitched 90° counter-clockwise
    tr = gs.track_from_states(m, np.array([0.0, 1.0]), x)
    half_h = m.params["h"] / 2
    np.testing.assert_allclose(tr.joint_position[0], [0, 0, -half_h], atol=1e-12)
    np.testing.assert_allclose(tr.joint_position[1], [half_h, 0, 0], atol=1e-12)
    rot = gs.Rotation.from_quat(tr.body_wxyz[1], scalar_first=True)
    np.testing.assert_allclose(rot.apply([1, 0, 0]), [0, 0, 1], atol=1e-12)  # +x side up
    q = models.get("quadrotor")
    xq = np.zeros((1, 12))
    xq[0, 2] = 1.0  # 1 m down (z points down)
    assert gs.track_from_states(q, np.zeros(1), xq).body_position[0, 2] == pytest.approx(-1.0)
    hover = np.tile(q.hover()[1], (1, 1))
    np.testing.assert_allclose(gs.rotor_thrusts(q, hover), np.ones((1, 4)))


def test_partner_scenario_keeps_weights_by_name():
    scn = {"model": "birotor_appendage", "initial": {"theta1": 5.0, "theta2": 80.0},
           "weights": {"Q": [2, 1, 3, 0.5, 1, 1, 1, 0], "R": [4, 4, 0.01]},
           "limits": {"tau_max": 2.0}, "params": {"joint_stop": True}}
    out = transfer(scn, "birotor")
    assert out["weights"] == {"Q": [2, 1, 3, 1, 1, 1], "R": [4, 4]}
    assert out["initial"] == {"theta1": 5.0}
    assert "limits" not in out and "params" not in out


def test_partner_rate_weights_take_the_missing_inputs_from_the_presets_tuning():
    """A conventional scenario's own rate weights move over by input name; the appendage's
    torque gets its preset's default (Table 6.4's 0.1; 0.3 under consistent, thesis-notes R7)."""
    for preset, tau in (("thesis", 0.1), ("consistent", 0.3)):
        scn = {"model": "birotor", "preset": preset, "controller": "ampc",
               "mpc": {"input_rate_weights": [0.2, 0.4]}}
        out = transfer(scn, "birotor_appendage")
        assert out["mpc"]["input_rate_weights"] == [0.2, 0.4, tau], preset


class _FakeClient:
    """What the app uses of a viser client, on the server's shared GUI and scene."""

    def __init__(self, server, client_id: int, storage: dict) -> None:
        self.client_id, self.gui, self.scene = client_id, server.gui, server.scene
        self.storage = storage
        self.local_storage = SimpleNamespace(get_item=lambda k, timeout=None: storage.get(k),
                                             set_item=storage.__setitem__)
        self.camera = SimpleNamespace(position=None, look_at=None)
        self.downloads: list[tuple[str, bytes]] = []

    def add_notification(self, *a, **kw):
        return None

    def send_file_download(self, name, content, **kw):
        self.downloads.append((name, content))

    def atomic(self):
        import contextlib
        return contextlib.nullcontext()


def test_reconnect_resumes_settings_and_result(server):
    app = WorkbenchApp(server, restore_timeout_s=0.1)
    storage: dict = {}
    try:
        c1 = _FakeClient(server, 9001, storage)
        app._connect(c1)
        s1 = app.session_of(9001)
        assert s1.wait_idle(30)
        s1.panels.weights.q["z"].value = 0.7
        assert s1.wait_idle(30)
        s1.panels.files.export_json.value = True  # the Export button: a download to the browser
        assert c1.downloads and json.loads(c1.downloads[-1][1])["scenario"]["weights"]
        kept = s1.result
        app._disconnect(c1)  # the connection drops
        assert app.session_of(9001) is None

        c2 = _FakeClient(server, 9002, storage)  # the same browser reconnects
        app._connect(c2)
        s2 = app.session_of(9002)
        assert s2.wait_idle(30)
        assert s2.result is kept and s2.settings.to_dict() == s1.settings.to_dict()
        assert s2.panels.weights.q["z"].value == pytest.approx(0.7)
        assert "resumed" in s2.message or s2.result is kept

        other = _FakeClient(server, 9003, {})  # another browser: its own fresh session
        app._connect(other)
        s3 = app.session_of(9003)
        assert s3.wait_idle(30)
        fresh = Settings().scenario.get("weights")
        assert s3.settings.scenario.get("weights") == fresh and s3.token != s2.token
    finally:
        app.stop()


def test_serve_binds_localhost_and_reports_busy_port(capsys):
    from workbench.apps.server import start

    a_srv, a_app = start(port=0)
    try:
        port = a_srv.get_port()
        assert a_srv.get_host() == "127.0.0.1"
        b_srv, b_app = start(port=port)  # busy: viser moves to the next free port
        try:
            assert b_srv.get_port() != port
        finally:
            b_app.stop(), b_srv.stop()
    finally:
        a_app.stop(), a_srv.stop()
    args = cli.build_parser().parse_args(["serve"])
    assert (args.host, args.port) == ("127.0.0.1", 8080)
    with pytest.raises(models.ConfigError, match="--port"):
        start(port=70000)


class _LockThatTells:
    """The session's lock, telling when a thread other than its holder waits for it."""

    def __init__(self, lock):
        self.lock, self.waiting = lock, threading.Event()

    def __enter__(self):
        if not self.lock.acquire(blocking=False):
            self.waiting.set()
            self.lock.acquire()

    def __exit__(self, *exc):
        self.lock.release()


def test_a_value_that_arrives_while_another_change_syncs_is_kept(session):
    # A person moves Np just as the controller change before it puts every control at
    # the settings: the new value must not be read back from a control that sync re-set.
    assert session.change(lambda s: s.set_choice("controller", "mpc"))
    session.wait_idle(30)
    np_ = session.panels.vehicle.np_
    before = session.settings.horizons()[0]
    wanted = before + 7
    tells = session.lock = _LockThatTells(session.lock)
    with tells:  # the change under way
        np_._impl.value = wanted  # what the incoming update writes, then its callback runs
        event = type("Event", (), {"client": None, "target": np_, "client_id": None})()
        callbacks = [threading.Thread(target=cb, args=(event,)) for cb in np_._impl.update_cb]
        for t in callbacks:
            t.start()
        assert tells.waiting.wait(10), "the callback never asked for the session"
        session.panels.sync(session.settings)  # the change's sync puts Np back
        assert np_.value == before
    for t in callbacks:
        t.join(10)
    session.wait_idle(30)
    assert session.settings.horizons()[0] == wanted
    assert np_.value == wanted  # the control shows what the settings hold


@pytest.mark.parametrize("control, field", [("model", "model"), ("controller", "controller")])
def test_unknown_dropdown_value_is_refused_by_name(session, control, field):
    # A browser can send any string for a dropdown; viser does not check it.
    before = session.settings.to_dict()
    handle = getattr(session.panels.vehicle, control)
    handle._impl.value = "hexacopter"  # what an incoming update writes, options unchecked
    for cb in handle._impl.update_cb:
        cb(type("Event", (), {"client": None, "target": handle, "client_id": None})())
    session.wait_idle(30)
    assert session.message.startswith(f"{field}:") and "not one of" in session.message
    assert session.settings.to_dict() == before
