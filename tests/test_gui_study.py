"""The browser's design study (issue 11), driven in-process as tests/test_gui.py drives the
other panels: setting a handle's ``value`` fires its callback in this thread, which plays
the browser's callback thread. Grids are 2 × 2 with the thesis' LQR (tens of ms a run).
"""

from __future__ import annotations

import json
import threading
import time

import pytest


import models  # noqa: E402
from models import ConfigError  # noqa: E402
from workbench import Scenario  # noqa: E402
from workbench.batch import jobs as batch  # noqa: E402
from workbench.apps import cli  # noqa: E402
from workbench.engine import closed_loop as engine  # noqa: E402
from workbench.apps.gui.settings import Settings  # noqa: E402
from workbench.apps.gui.settings.study import check_study, design_study  # noqa: E402
from workbench.apps.gui.settings.study_record import StudyRecord  # noqa: E402

from conftest import make_session  # noqa: E402

MASS, TILT = "appendage mass", "initial tilt"


@pytest.fixture
def session(server):
    s = make_session(server)
    yield s
    s.close()


def _choose_2x2(s, masses: str = "0.25, 1", tilts: str = "5, 30") -> None:
    p = s.panels
    p.study.x_axis.value, p.study.y_axis.value = MASS, TILT
    p.study.values[MASS].value = masses
    p.study.values[TILT].value = tilts
    assert s.wait_idle(30)
    assert s.settings.study["axes"] == [MASS, TILT], s.message


def _run(s) -> StudyRecord:
    s.panels.study.run.value = True  # the Run button
    assert s.wait_idle(60)
    assert s.study is not None, s.message
    return s.study


def _wait(predicate, what: str, timeout_s: float = 30.0) -> None:
    deadline = time.monotonic() + timeout_s
    while not predicate():
        assert time.monotonic() < deadline, f"timed out waiting for {what}"
        time.sleep(0.01)


def _strip_name(scenario: dict) -> dict:
    return {k: v for k, v in scenario.items() if k != "name"}


def test_a_2x2_study_draws_the_benefit_of_engine_runs_off_the_callback_thread(session,
                                                                               monkeypatch):
    threads: list[str] = []
    real = batch.run_scenario

    def recorded(data, **kw):
        threads.append(threading.current_thread().name)
        return real(data, **kw)
    monkeypatch.setattr(batch, "run_scenario", recorded)
    _choose_2x2(session)
    record = _run(session)

    assert record.complete and len(record.rows) == 4 and record.runs == 6  # 2 partners
    assert threads and threading.current_thread().name not in threads
    assert all(name.startswith("study-cell") for name in threads), threads
    data = session.panels.study.plot.data
    assert data["x"] == [0.25, 1.0] and data["y"] == [5.0, 30.0]
    assert all(v is not None for line in data["z"] for v in line)
    trace = session.panels.study.plot.figure.data[0]
    assert trace["type"] == "heatmap" and len(trace["z"]) == 2 and len(trace["z"][0]) == 2
    assert session.panels.study.plot.handle.visible

    # one cell against the engine: our run and the partner's, as `workbench run` flies them
    i, j = 1, 0  # initial tilt 30°, appendage mass 0.25 kg
    ours, partner = record.study.cell(data["points"][i][j])
    assert ours["params"]["m"] == 0.25 and ours["initial"]["theta1"] == 30.0
    assert partner["model"] == "birotor" and "m" not in partner.get("params", {})
    a = engine.run(Scenario.from_dict(ours)).metrics["x"]["settling_time"]
    b = engine.run(Scenario.from_dict(partner)).metrics["x"]["settling_time"]
    assert data["z"][i][j] == pytest.approx(a / b, rel=1e-12)
    assert trace["text"][i][j] == f"{a / b:.2f}"
    assert "4 of 4 cells (complete)" in session.panels.study.md.content
    assert session.message.startswith("design study: 4 cells, 6 runs")

    # another metric redraws from the rows kept: no run
    runs = len(threads)
    session.panels.study.metric.value = "summary.thrust_effort"
    assert session.wait_idle(30) and len(threads) == runs
    redrawn = session.panels.study.plot.data
    assert redrawn["column"] == "benefit.summary.thrust_effort"
    assert redrawn["z"][i][j] == pytest.approx(
        engine.run(Scenario.from_dict(ours)).summary["thrust_effort"]
        / engine.run(Scenario.from_dict(partner)).summary["thrust_effort"], rel=1e-12)


def _blocking_at(tilt: float, seen_cancel: list[bool], entered: threading.Event):
    """A cell job that, for scenarios tilted ``tilt``, waits for the study's cancel (as a
    long run would) before flying; records whether the cancel reached it."""
    real = batch.run_scenario

    def job(data, *, cancel=None, progress=None):
        if data.get("initial", {}).get("theta1") == tilt:
            entered.set()
            seen_cancel.append(bool(cancel is not None and cancel.wait(20)))
        return real(data, cancel=cancel, progress=progress)
    return job


def _hold_at_tilt_30(s, monkeypatch, **choose) -> tuple[list[bool], threading.Event]:
    """Run a 2 × 2 study whose tilt-30 runs wait for the cancel; return once the first cell
    has its row (the list records whether the cancel reached each held run)."""
    seen: list[bool] = []
    entered = threading.Event()
    monkeypatch.setattr(batch, "run_scenario", _blocking_at(30.0, seen, entered))
    _choose_2x2(s, **choose)
    s.panels.study.run.value = True
    assert entered.wait(30)
    _wait(lambda: s._study_partial is not None and len(s._study_partial.rows) == 1,
          "the first cell's row")
    return seen, entered


def test_cancel_keeps_the_finished_cells_and_a_newer_study_wins(session, monkeypatch):
    # Cancel: the run in flight is told, the finished cell is kept and drawn
    seen, entered = _hold_at_tilt_30(session, monkeypatch)
    session.panels.study.cancel.value = True
    assert session.wait_idle(30)
    _wait(lambda: seen, "the run in flight to end")
    assert seen == [True], "the cancel did not reach the run in flight"
    kept = session.study
    assert kept is not None and not kept.complete and len(kept.rows) == 1
    assert session.message == "design study cancelled: 1 of 4 cells kept"
    z = session.panels.study.plot.data["z"]
    assert z[0][0] is not None and [z[0][1], z[1][0], z[1][1]] == [None, None, None]
    assert "cancelled" in session.panels.study.md.content
    assert not session.panels.study.progress.visible

    # Newest wins: a second Run while the first waits cancels it; only the second is kept
    entered.clear()
    session.panels.study.run.value = True
    assert entered.wait(30)
    session.panels.study.values[TILT].value = "5, 10"
    session.panels.study.run.value = True
    assert session.wait_idle(60)
    _wait(lambda: len(seen) == 2, "the first study's run in flight to end")
    assert seen == [True, True]
    record = session.study
    assert record is not kept and record.complete and len(record.rows) == 4
    assert record.values[TILT] == [5.0, 10.0]
    assert session.panels.study.plot.data["y"] == [5.0, 10.0]
    assert session.message.startswith("design study: 4 cells")


def test_the_cells_a_cancel_keeps_are_saved_for_a_reload(server, monkeypatch):
    saved: list[int] = []
    s = make_session(server, on_saved=lambda sess: saved.append(
        len(sess.study.rows) if sess.study is not None else -1))
    try:
        assert s.wait_idle(30)
        _hold_at_tilt_30(s, monkeypatch)
        saved.clear()
        s.panels.study.cancel.value = True
        assert s.wait_idle(30)
        _wait(lambda: saved, "the session store to be told")
        assert saved == [1] and s.study is not None and not s.study.complete
    finally:
        s.close()


def test_a_kept_study_stays_readable_after_a_switch_of_vehicle(session):
    _choose_2x2(session)
    session.panels.study.metric.value = "theta1.settling_time"
    record = _run(session)
    drawn = session.panels.study.plot.data["z"]
    assert any(v is not None for line in drawn for v in line)
    session.panels.vehicle.model.value = models.SPECS["quadrotor_appendage"].title
    assert session.wait_idle(60)
    assert session.settings.study["metric"] == "theta.settling_time"  # Q2's body pitch
    session.redraw_study()
    assert session.study is record
    assert session.panels.study.plot.data["z"] == drawn  # still θ1's ratios, not "—"


def test_loading_a_cell_flies_it_beside_its_partner(session):
    _choose_2x2(session)
    record = _run(session)
    p = session.panels
    assert [h.options for h in p.study.pick] == [("0.25", "1"), ("5", "30")]
    p.study.pick[0].value, p.study.pick[1].value = "1", "5"  # off the diagonal: x → column
    shapes = p.study.plot.figure.to_dict()["layout"]["shapes"]
    assert [(s["x0"], s["y0"]) for s in shapes] == [(0.5, -0.5)]
    assert "appendage mass = 1 kg, initial tilt = 5 deg" in p.study.cell_md.content
    p.study.pick[1].value = "30"
    assert "appendage mass = 1 kg, initial tilt = 30 deg" in p.study.cell_md.content
    shapes = p.study.plot.figure.to_dict()["layout"]["shapes"]
    assert [(s["x0"], s["y0"]) for s in shapes] == [(0.5, 0.5)]  # the picked cell outlined

    session.set_view("planner")
    p.study.load_cell.value = True  # "Load this case"
    assert session.wait_idle(30)
    point = (1.0, 30.0)
    ours, partner = record.study.scenario(point), record.study.partner_scenario(point)
    loaded = session.settings.scenario
    assert _strip_name(Scenario.from_dict(dict(loaded)).to_dict()) == _strip_name(ours)
    assert loaded["params"] == {"m": 1.0} and loaded["initial"]["theta1"] == 30.0
    assert session.settings.compare and p.vehicle.compare.value is True
    assert session.result.scenario.to_dict() == Scenario.from_dict(dict(loaded)).to_dict()
    assert _strip_name(session.partner.scenario.to_dict()) == _strip_name(partner)
    assert session.partner.model.name == "birotor" and "m" not in session.partner.scenario.params
    row = record.row({MASS: 1.0, TILT: 30.0})
    assert row["x.settling_time"] == session.result.metrics["x"]["settling_time"]
    assert row["partner.x.settling_time"] == session.partner.metrics["x"]["settling_time"]
    # the 3-D view shows both, the comparison vehicle beside ours
    assert [is_partner for _, _, is_partner in session.tracks()] == [False, True]
    assert session.view_mode == "vehicle"
    assert p.vehicle.initial["theta1"].value == 30.0 and "params.m = 1.0" in p.files.extras.content

    assert not session.load_study_cell({MASS: 0.5, TILT: 30.0})  # not a value of the study
    assert session.message.startswith("cell.appendage mass: 0.5 is not a value")


@pytest.mark.parametrize("axis, text, said", [
    (MASS, "0.25, 9", "9 is outside the allowed range [0.05, 2] kg"),
    (MASS, "a, b", "must be numbers separated by commas"),
    (TILT, "1, 2, 3, 4, 5, 6, 7", "7 values: give 1 to 6 different numbers in [-60, 60] deg"),
    ("torque limit", "1, 1", "1 is given twice"),
    (MASS, "0.1, 0.1000000000001", "0.1 is given twice"),  # one label: one heatmap column
    ("appendage length", " , ", "0 values"),
    ("appendage length", "nan", "outside the allowed range [0.05, 0.5] m"),
])
def test_bad_study_values_are_refused_naming_the_field_and_settings_kept(session, axis, text,
                                                                          said):
    p = session.panels
    p.study.x_axis.value = axis if axis != TILT else MASS
    p.study.y_axis.value = TILT
    assert session.wait_idle(30)
    before = json.dumps(session.settings.to_dict(), sort_keys=True)
    shown = p.study.values[axis].value
    p.study.values[axis].value = text
    assert session.wait_idle(30)
    assert session.message.startswith(f"study.{axis}: "), session.message
    assert said in session.message, session.message
    assert json.dumps(session.settings.to_dict(), sort_keys=True) == before
    assert p.study.values[axis].value == shown  # the box shows the values kept


def test_axes_stay_distinct_and_names_are_checked(session):
    p = session.panels
    p.study.x_axis.value, p.study.y_axis.value = MASS, TILT
    p.study.x_axis.value = TILT  # the y axis's: they swap
    assert session.wait_idle(30)
    assert session.settings.study["axes"] == [TILT, MASS]
    assert (p.study.x_axis.value, p.study.y_axis.value) == (TILT, MASS)
    assert p.study.values[MASS].visible and not p.study.values["torque limit"].visible
    for handle, value, field in ((p.study.y_axis, "appendage mas", "study.axes"),
                                 (p.study.metric, "x.settling", "study.metric")):
        before = session.settings.to_dict()
        handle.value = value  # a client can send any string
        assert session.wait_idle(30)
        assert session.message.startswith(f"{field}: "), session.message
        assert session.settings.to_dict() == before

    # a vehicle without an appendage has no study to run: said, the last study kept
    _choose_2x2(session)
    record = _run(session)
    p.vehicle.model.value = models.SPECS["birotor"].title
    assert session.wait_idle(30)
    assert p.study.run.disabled and "pick" in p.study.note.content
    session.study_request()
    assert session.wait_idle(30)
    assert session.message.startswith("study: a design study varies the appendage")
    assert session.study is record and "(the last design study is kept)" in session.message


def test_study_settings_and_result_round_trip_through_export_and_import(server, session,
                                                                         tmp_path, capsys):
    _choose_2x2(session, masses="0.25, 0.5")
    session.panels.study.metric.value = "z.settling_time"
    record = _run(session)
    path = tmp_path / "study.json"
    path.write_text(session.export_json())
    exported = json.loads(path.read_text())
    assert exported["study"]["axes"] == [MASS, TILT]
    assert exported["study"]["values"][MASS] == [0.25, 0.5]
    assert len(exported["study_result"]["rows"]) == 4
    assert cli.main(["run", str(path), "--json"]) == 0  # still a file `workbench run` reads
    assert json.loads(capsys.readouterr().out)["status"] == "ok"

    other = make_session(server)
    try:
        assert other.import_text(path.read_text(), filename="study.json"), other.message
        assert other.wait_idle(30)
        assert other.settings.study == session.settings.study
        assert other.study.rows == record.rows and other.study.complete
        assert other.panels.study.values[MASS].value == "0.25, 0.5"
        assert other.panels.study.metric.value == "z.settling_time"
        assert other.panels.study.plot.data["z"] == session.panels.study.plot.data["z"]
        other.panels.study.pick[0].value = "0.5"
        other.panels.study.load_cell.value = True  # an imported study's cells load as well
        assert other.wait_idle(30)
        assert other.settings.scenario["params"] == {"m": 0.5} and other.settings.compare

        # a file with a bad study is refused as a whole, naming the field
        keep = other.settings.to_dict()
        for edit, field in (
                (lambda d: d["study"]["values"].__setitem__(MASS, [0.25, 7.0]),
                 "study.appendage mass"),
                (lambda d: d["study"].__setitem__("axes", [MASS, MASS]), "study.axes"),
                (lambda d: d["study"].__setitem__("metrc", "x"), "study.metrc"),
                (lambda d: d["study_result"]["rows"][0].__setitem__("benefit.x.settling_time",
                                                                    "fast"),
                 "study_result.rows[0].benefit.x.settling_time"),
                (lambda d: d["study_result"]["rows"][1].__setitem__("point", "[9.0,5.0]"),
                 "study_result.rows[1].point"),
                (lambda d: d["study_result"]["values"].__setitem__(TILT, [5.0, 99.0]),
                 "study_result.initial tilt")):
            bad = json.loads(path.read_text())
            edit(bad)
            assert not other.import_text(json.dumps(bad), filename="bad.json")
            assert other.message.startswith(f"import: {field}: "), other.message
            assert other.settings.to_dict() == keep
    finally:
        other.close()


def test_a_running_study_neither_loads_its_cells_nor_outlives_an_import(server, session,
                                                                       tmp_path, monkeypatch):
    _choose_2x2(session, masses="0.25, 0.5")
    imported = _run(session)
    text = session.export_json()

    seen, _ = _hold_at_tilt_30(session, monkeypatch, masses="0.75, 1")  # a second study
    # the picker names the running study's cells: loading one is refused, not misread
    assert not session.load_study_cell({MASS: 0.75, TILT: 5.0})
    assert session.message.startswith("a design study is running"), session.message
    # importing a study stops the running one, and the imported study stays
    assert session.import_text(text, filename="study.json"), session.message
    assert session.wait_idle(60)
    _wait(lambda: seen, "the run in flight to end")
    assert seen == [True], "the import did not cancel the running study"
    assert session.study.rows == imported.rows and session.study.complete
    assert session.study.values[MASS] == [0.25, 0.5]
    assert session.panels.study.plot.data["x"] == [0.25, 0.5]


def test_study_checks_refuse_what_a_file_may_hold():
    s = Settings()
    assert check_study(s.to_dict()["study"], s.study) == s.study
    for data, field in (({"axes": ["initial tilt"]}, "study.axes"),
                        ({"values": {"tilt": [5.0]}}, "study.values.tilt"),
                        ({"values": {MASS: [0.25, True]}}, "study.appendage mass"),
                        ({"values": {MASS: []}}, "study.appendage mass"),
                        ({"metric": "cost_integral"}, "study.metric"),
                        ("mass", "study")):
        with pytest.raises(ConfigError) as err:
            check_study(data, s.study)
        assert err.value.field == field
    # the quadrotor's body pitch is θ: a θ1 metric follows the vehicle
    s.set_study_metric("theta1.overshoot_pct")
    s.set_model("quadrotor_appendage")
    assert s.study["metric"] == "theta.overshoot_pct"
    grid = design_study(s.scenario, s.study).grid
    assert list(grid) == ["params.m", "initial.theta"]


def test_design_study_cells_run_in_the_engine_pool_when_the_server_has_one(server):
    """``workbench serve`` gives sessions an EnginePool: a study's cells go to its worker
    processes one per process (never a pool inside a pool worker), and the rows equal the
    in-process study's."""
    from workbench.engine.runner import EnginePool

    with EnginePool(1) as pool:
        s = make_session(server, engine_pool=pool)
        try:
            _choose_2x2(s)
            remote = pool.remote_runs
            record = _run(s)
            assert record.complete and pool.remote_runs == remote + record.runs == remote + 6
            assert pool.fallbacks == 0
            s.engine_pool = None
            here = _run(s)
            assert here is not record and here.rows == record.rows
        finally:
            s.close()
