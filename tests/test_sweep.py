"""``workbench sweep`` and workbench.batch.study: rows equal single runs, the partner, benefit
ratios, bad study files, failing points, durability under SIGKILL and Ctrl-C, resume, the
report and the engine API of the browser's design-study panel."""

from __future__ import annotations

import csv
import json
import math
import os
import signal
import sqlite3
import subprocess
import sys
import threading
import time
from pathlib import Path

import pytest

import models
from models import ConfigError
from workbench.batch import study as st
from workbench.apps.cli import main
from workbench.engine import run
from workbench.engine.scenario import Scenario

ROOT = Path(__file__).resolve().parents[1]

STUDY = """
[base]
model = "birotor_appendage"
preset = "thesis"
controller = "lqr"
duration = 5.0
[base.initial]
theta1 = 5.0
[base.reference]
x = 1.0

[grid]
"params.m" = [0.5, 0.75]
"params.l" = [0.15, 0.3]
"preset" = ["thesis", "consistent"]

[study]
partner = true
"""


def _workbench(*args, timeout=300, **kw):
    return subprocess.run([sys.executable, "-m", "workbench", *args], cwd=ROOT,
                          capture_output=True, text=True, timeout=timeout,
                          env={**os.environ, "MPLBACKEND": "Agg", "PYTHONPATH": str(ROOT)}, **kw)


def _csv_rows(path: Path) -> list[dict[str, str]]:
    with open(path, newline="") as f:
        return list(csv.DictReader(f))


@pytest.fixture(scope="module")
def small(tmp_path_factory):
    """The small study swept once on a local pool of 2 (rows in a folder)."""
    out = tmp_path_factory.mktemp("sweep")
    (out / "study.toml").write_text(STUDY)
    study = st.Study.from_file(out / "study.toml")
    result = st.run_study(study, out=out / "results", processes=2)
    st.write_report(result, out / "results")
    return study, result, out / "results"


# -- rows ----------------------------------------------------------------------------------
def test_rows_equal_single_runs_of_the_same_scenario_in_csv_and_sqlite(small):
    study, result, out = small
    assert result.complete and len(result.rows) == 8
    csv_rows = {r["point"]: r for r in _csv_rows(out / "results.csv")}
    db = sqlite3.connect(out / "results.sqlite")
    db.row_factory = sqlite3.Row
    db_rows = {r["point"]: dict(r) for r in db.execute("SELECT * FROM runs")}
    assert set(csv_rows) == set(db_rows) == {study.point_key(p) for p in study.points()}
    for point in (study.points()[0], study.points()[5]):
        key = study.point_key(point)
        ours = run(Scenario.from_dict(study.scenario(point))).to_dict()
        partner = run(Scenario.from_dict(study.partner_scenario(point))).to_dict()
        row, text = db_rows[key], csv_rows[key]
        for grid_key, value in zip(study.grid, point):
            assert row[grid_key] == value and text[grid_key] == str(value)
        for prefix, res in (("", ours), ("partner.", partner)):
            assert row[f"{prefix}status"] == res["status"]
            assert row[f"{prefix}reason"] == res["reason"]
            for state, metrics in res["metrics"].items():
                for name, value in metrics.items():
                    col = f"{prefix}{state}.{name}"
                    assert row[col] == value, col
                    assert (float(text[col]) if text[col] else None) == value, col
            for name, value in res["summary"].items():
                assert row[f"{prefix}summary.{name}"] == value
        expected = st.benefit(ours["metrics"]["x"]["settling_time"],
                              partner["metrics"]["x"]["settling_time"],
                              status=(ours["status"], partner["status"]), censored=True)
        assert row["benefit.x.settling_time"] == expected


def test_a_cell_written_as_a_scenario_file_runs_the_same_with_workbench_run(small, tmp_path):
    study, result, _ = small
    point = study.points()[2]
    path = tmp_path / "cell.toml"
    path.write_text(Scenario.from_dict(study.scenario(point)).to_toml())
    p = _workbench("run", str(path), "--json")
    assert p.returncode in (0, 3), p.stderr
    single = json.loads(p.stdout)
    row = next(r for r in result.rows if r["point"] == study.point_key(point))
    assert row["status"] == single["status"]
    assert row["x.settling_time"] == single["metrics"]["x"]["settling_time"]
    assert row["summary.cost_integral"] == single["summary"]["cost_integral"]


def test_the_partner_is_the_conventional_vehicle_without_the_appendage_and_flies_once(small):
    study, result, _ = small
    partners = {study.partner_key(p) for p in study.points()}
    assert len(partners) == 2  # one per preset: mass and length are the appendage's
    for p in study.points():
        partner = study.partner_scenario(p)
        assert partner["model"] == models.CONVENTIONAL_OF["birotor_appendage"]
        assert "m" not in partner.get("params", {}) and "l" not in partner.get("params", {})
        assert partner["preset"] == study.scenario(p)["preset"]
        assert partner["initial"] == {"theta1": 5.0} and partner["reference"] == {"x": 1.0}
    assert result.runs == 8 + 2


def test_benefit_is_ours_over_the_partners_with_the_rules_for_missing_figures():
    assert st.benefit(2.0, 4.0) == 0.5
    assert st.benefit(0.0, 0.0) == 1.0 and st.benefit(1.0, 0.0) == math.inf
    assert st.benefit(None, 4.0, censored=True) == math.inf  # ours never settled
    assert st.benefit(4.0, None, censored=True) == 0.0
    assert st.benefit(None, None, censored=True) is None
    assert st.benefit(None, 4.0) is None  # not a settling time: no figure, no ratio
    assert st.benefit(5.0, 4.0, status=("diverged", "ok")) == math.inf
    assert st.benefit(5.0, 4.0, status=("ok", "failed")) == 0.0
    assert st.benefit(5.0, 4.0, status=("diverged", "diverged")) is None


def test_the_world_figures_have_ratios_with_their_rules():
    """Every world figure is smaller-is-better; a recovery that never comes loses like a
    settling time; two runs that both stay within rounding of level have no ratio."""
    for key in ("body_angle_rms_deg", "disturbance_peak_deg", "disturbance_peak_m",
                "disturbance_recovery_s", "tracking_rms_m", "estimate_rms"):
        assert key in st.BENEFIT_SUMMARY and key in st.summary_keys("birotor_appendage")
    assert st.benefit_verdict(st.benefit(1.0, 2.0)) == "helps"
    quiet = st.BENEFIT_QUIET["body_angle_rms_deg"]
    assert st.benefit(5e-10, 2e-12, quiet=quiet) is None  # a vertical gust: θ1 never moved
    assert st.benefit(5e-10, 2.0, quiet=quiet) == 2.5e-10  # ours level, the partner's not
    ours = {"status": "ok", "metrics": {}, "summary": {"disturbance_recovery_s": None,
                                                       "body_angle_rms_deg": 1.0}}
    partner = {"status": "ok", "metrics": {}, "summary": {"disturbance_recovery_s": 3.0,
                                                          "body_angle_rms_deg": 2.0}}
    b = st.benefits(ours, partner, "birotor_appendage")
    assert b["benefit.summary.disturbance_recovery_s"] == math.inf  # ours never recovered
    assert b["benefit.summary.body_angle_rms_deg"] == 0.5
    assert b["benefit.summary.estimate_rms"] is None  # no estimator ran


def test_a_grid_addresses_one_event_and_the_partner_meets_it(tmp_path):
    """``disturbances[0].magnitude`` sets the first event of the base's list, the others
    untouched; the partner flies the same events; a stronger gust pushes both further."""
    base = {"model": "birotor_appendage", "controller": "ampc", "duration": 3.0,
            "disturbances": [{"kind": "gust", "axis": "x", "start": 0.5, "duration": 0.5,
                              "magnitude": 2.0},
                             {"kind": "step", "axis": "pitch", "start": 2.5, "duration": 0.1,
                              "magnitude": 0.05}]}
    study = st.Study.from_dict({"base": base, "grid": {"disturbances[0].magnitude": [1.0, 3.0]},
                                "study": {"partner": True,
                                          "metrics": ["summary.disturbance_peak_m"]}})
    for point, magnitude in zip(study.points(), (1.0, 3.0)):
        ours, partner = study.scenario(point), study.partner_scenario(point)
        assert ours["disturbances"][0]["magnitude"] == magnitude
        assert ours["disturbances"][1] == base["disturbances"][1]
        assert partner["model"] == "birotor" and partner["disturbances"] == ours["disturbances"]
    assert study.base["disturbances"][0]["magnitude"] == 2.0  # the base is not changed
    result = st.run_study(study, out=tmp_path / "out", processes=0)
    rows = {r["disturbances[0].magnitude"]: r for r in result.rows}
    for prefix in ("", "partner."):
        assert rows[3.0][f"{prefix}summary.disturbance_peak_m"] > \
            rows[1.0][f"{prefix}summary.disturbance_peak_m"] > 0
    for row in rows.values():
        assert row["benefit.summary.disturbance_peak_m"] == pytest.approx(
            row["summary.disturbance_peak_m"] / row["partner.summary.disturbance_peak_m"])
    lines = st.summary_text(study, result.rows).splitlines()
    head = next(line for line in lines if line.startswith("grid key"))
    line = next(line for line in lines if line.startswith("disturbances[0].magnitude"))
    end = head.index("value") + len("value")
    assert line[:end].endswith(" 1")  # a long key keeps its value under the value column
    assert _csv_rows(tmp_path / "out" / "results.csv")[0]["disturbances[0].magnitude"] == "1.0"


def test_the_summary_keys_a_study_offers_are_the_engines():
    for name in models.NAMES:
        r = run(Scenario(model=name, duration=0.2))
        assert tuple(r.summary) == st.summary_keys(name), name
        for state, metrics in r.metrics.items():
            extra = st.DEGREE_METRICS if r.model.is_angle(state) else ()
            assert tuple(metrics) == st.STEP_METRICS + extra, (name, state)


# -- bad input -----------------------------------------------------------------------------
BAD_STUDIES = {
    "unknown top key": ("[base]\n[grid]\n\"params.m\" = [0.5]\n[studdy]\n", "studdy"),
    "unknown option": ("[base]\n[grid]\n\"params.m\" = [0.5]\n[study]\npartnr = true\n",
                       "study.partnr"),
    "empty grid": ("[base]\n[grid]\n", "grid"),
    "empty list": ("[base]\n[grid]\n\"params.m\" = []\n", 'grid."params.m"'),
    "unknown grid key": ("[base]\n[grid]\n\"parms.m\" = [0.5]\n", 'grid."parms.m"'),
    "a refused value": ("[base]\n[grid]\n\"params.m\" = [0.5, -1.0]\n", 'grid."params.m"'),
    "a refused state": ("[base]\n[grid]\n\"initial.theta9\" = [5.0]\n",
                        'grid."initial.theta9"'),
    "a bad base": ("[base]\nduration = -1\n[grid]\n\"params.m\" = [0.5]\n", "base.duration"),
    "axes not in the grid": ("[base]\n[grid]\n\"params.m\" = [0.5]\n\"params.l\" = [0.1]\n"
                             "[study]\naxes = [\"params.m\", \"params.h\"]\n", "study.axes"),
    "no partner for it": ("[base]\nmodel = \"birotor\"\n[grid]\n\"params.M\" = [1.5]\n"
                          "[study]\npartner = true\n", "study.partner"),
    "a metric without a ratio": ("[base]\n[grid]\n\"params.m\" = [0.5]\n[study]\n"
                                 "partner = true\nmetrics = [\"theta2.settling_time\"]\n",
                                 "study.metrics"),
    "not TOML": ("[base\n", "study"),
}
GUST = ('[[base.disturbances]]\nkind = "gust"\naxis = "x"\nstart = 1.0\nduration = 0.5\n'
        'magnitude = 2.0\n')


def _grid_key(key: str, values: str = "[1.0]", base: str = GUST) -> tuple[str, str]:
    """A bad study with one grid key over ``base``, and the field its error names."""
    return f'[base]\n{base}[grid]\n"{key}" = {values}\n', f'grid."{key}"'


BAD_STUDIES.update({  # grid keys into a list: one event of [[base.disturbances]]
    "an index past the list's end": _grid_key("disturbances[1].magnitude"),
    "an index into a base without events": _grid_key("disturbances[0].magnitude", base=""),
    "a list without an index": _grid_key("disturbances.magnitude"),
    "an index that is no number": _grid_key("disturbances[a].magnitude"),
    "an index on a table": _grid_key("params[0]", base=""),
    "an index on a number": _grid_key("initial.theta1[0]", base="initial = { theta1 = 5.0 }\n"),
    "an unknown field of the event": _grid_key("disturbances[0].magnitdue"),
    "a refused event value": _grid_key("disturbances[0].axis", '["x", "roll"]'),
})


@pytest.mark.parametrize("name", sorted(BAD_STUDIES))
def test_a_bad_study_file_is_one_line_naming_the_field_before_anything_runs(
        name, tmp_path, capsys):
    text, field = BAD_STUDIES[name]
    path = tmp_path / "bad.toml"
    path.write_text(text)
    out = tmp_path / "out"
    assert main(["sweep", str(path), "--out", str(out)]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and err[0].startswith(f"error: {field}: "), err
    assert not out.exists()  # refused before anything ran


def test_a_failing_grid_point_is_a_row_with_its_status_and_reason(tmp_path):
    study = st.Study.from_dict({
        "base": {"model": "birotor_appendage", "duration": 3.0, "limits": {"tau_rate_max": 20.0}},
        "grid": {"controller": ["lqr", "mpc"]}})
    result = st.run_study(study, out=tmp_path, processes=1)
    assert result.complete
    rows = {r["controller"]: r for r in result.rows}
    assert rows["lqr"]["status"] == "error"
    assert rows["lqr"]["reason"].startswith("limits.tau_rate_max: ")  # the engine's refusal
    assert rows["mpc"]["status"] == "ok" and rows["mpc"]["x.peak_max"] is not None
    assert len(_csv_rows(tmp_path / "results.csv")) == 2


def test_a_folder_with_rows_needs_resume_and_resume_needs_the_same_study(small, tmp_path):
    study, _, out = small
    with pytest.raises(ConfigError) as err:
        st.run_study(study, out=out)
    assert err.value.field == "--out" and "--resume" in err.value.message
    again = st.run_study(study, out=out, resume=True)
    assert again.new_rows == 0 and again.runs == 0 and len(again.rows) == 8
    other = st.Study.from_text(STUDY.replace("duration = 5.0", "duration = 6.0"))
    with pytest.raises(ConfigError) as err:
        st.run_study(other, out=out, resume=True)
    assert err.value.field == "--resume"


# -- durability ----------------------------------------------------------------------------
DURABLE = """
[base]
model = "birotor_appendage"
controller = "ampc"
duration = 6.0
[base.reference]
x = 1.0
[grid]
"initial.theta1" = [5.0, 10.0, 15.0, 20.0, 25.0, 30.0]
"preset" = ["thesis", "consistent"]
[study]
partner = true
"""


def _wait_rows(csv_path: Path, n: int, proc: subprocess.Popen, timeout: float = 120) -> int:
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        if csv_path.exists():
            rows = len(csv_path.read_text().splitlines()) - 1
            if rows >= n:
                return rows
        assert proc.poll() is None, proc.communicate()
        time.sleep(0.02)
    raise AssertionError(f"no {n} rows after {timeout} s")


def _sweep_process(study: Path, out: Path, *extra: str) -> subprocess.Popen:
    return subprocess.Popen([sys.executable, "-m", "workbench", "sweep", str(study), "--out",
                             str(out), "--processes", "1", *extra], cwd=ROOT,
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
                            start_new_session=True,
                            env={**os.environ, "MPLBACKEND": "Agg", "PYTHONPATH": str(ROOT)})


def _group_gone(pgid: int, timeout: float = 15) -> bool:
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        try:
            os.killpg(pgid, 0)
        except ProcessLookupError:
            return True
        time.sleep(0.1)
    return False


def test_sigkill_keeps_every_finished_row_and_resume_runs_only_the_rest(tmp_path):
    study_file = tmp_path / "durable.toml"
    study_file.write_text(DURABLE)
    out = tmp_path / "out"
    proc = _sweep_process(study_file, out)
    try:
        _wait_rows(out / "results.csv", 3, proc)
        os.kill(proc.pid, signal.SIGKILL)
        proc.wait(30)
        assert _group_gone(proc.pid)  # its workers leave with it
    finally:
        if proc.poll() is None:
            os.killpg(proc.pid, signal.SIGKILL)
    kept = st.ResultStore.read_rows(out)
    assert 3 <= len(kept) < 12
    for row in kept:  # every stored row whole
        assert row["status"] == "ok" and row["x.peak_max"] is not None
        assert row["partner.status"] == "ok" and row["partner.x.peak_max"] is not None
        assert row["benefit.summary.thrust_effort"] is not None
    text_rows = _csv_rows(out / "results.csv")
    assert len(text_rows) in (len(kept), len(kept) - 1)  # a kill may beat the CSV append
    assert all(None not in r.values() for r in text_rows)  # no torn line
    p = _workbench("sweep", str(study_file), "--out", str(out), "--processes", "1", "--resume",
                   "--json")
    assert p.returncode == 0, p.stderr
    outcome = json.loads(p.stdout)
    assert outcome["new_rows"] == 12 - len(kept) and outcome["rows"] == 12
    final = st.ResultStore.read_rows(out)
    assert sorted(r["point"] for r in final) == sorted({r["point"] for r in final})
    before = {r["point"]: r for r in kept}
    assert all(r == before[r["point"]] for r in final if r["point"] in before)
    assert len(_csv_rows(out / "results.csv")) == 12


def test_ctrl_c_stops_a_sweep_cleanly_and_keeps_its_rows(tmp_path):
    study_file = tmp_path / "durable.toml"
    study_file.write_text(DURABLE)
    out = tmp_path / "out"
    proc = _sweep_process(study_file, out)
    try:
        _wait_rows(out / "results.csv", 2, proc)
        os.killpg(proc.pid, signal.SIGINT)  # Ctrl-C reaches the whole process group
        _, err = proc.communicate(timeout=60)
        assert proc.returncode == 130, err
        assert _group_gone(proc.pid)
    finally:
        if proc.poll() is None:
            os.killpg(proc.pid, signal.SIGKILL)
    assert "Traceback" not in err
    kept = st.ResultStore.read_rows(out)
    assert f"interrupted: {len(kept)} of 12 rows kept" in err and "--resume" in err
    assert len(_csv_rows(out / "results.csv")) == len(kept) >= 2
    assert (out / "report.html").is_file()


# -- report and the engine API of a design-study panel -------------------------------------
def test_the_report_has_heatmaps_per_panel_and_the_summary(small):
    study, result, out = small
    html = (out / "report.html").read_text()
    assert "plotly" in html.lower() and "benefit.x.settling_time" in html
    assert "Summary" in html and "By panel" in html
    fig = result.figure("x.settling_time")
    assert len(fig.data) == 2  # one panel per preset; mass × length on the axes
    d = st.heatmap_data(study, result.rows, "x.settling_time", where={"preset": "consistent"})
    assert d["axes"] == ["params.m", "params.l"] and d["x"] == [0.5, 0.75]
    assert len(d["z"]) == 2 and len(d["z"][0]) == 2 and d["where"] == {"preset": "consistent"}
    by_point = {r["point"]: r for r in result.rows}
    for zi, pi in zip(d["z"], d["points"]):
        for z, p in zip(zi, pi):
            assert z == by_point[p]["benefit.x.settling_time"]
    table = st.summary_table(study, result.rows, "x.settling_time")
    assert table[0]["key"] == "all" and table[0]["points"] == 8


def test_a_design_study_runs_with_progress_and_cancel_and_gives_cells(tmp_path):
    scenario = {"model": "birotor_appendage", "controller": "lqr", "duration": 3.0,
                "initial": {"theta1": 5.0}, "reference": {"x": 1.0}}
    study = st.design_study(scenario, {"appendage mass": [0.5, 0.75],
                                       "initial tilt": [5, 10, 15]})
    assert list(study.grid) == ["params.m", "initial.theta1"] and study.partner
    seen, cancel = [], threading.Event()

    def progress(p):
        seen.append((p.done, p.total))
        if p.done >= 2:
            cancel.set()

    result = st.run_study(study, processes=0, progress=progress, cancel=cancel)
    assert seen[0] == (0, 6) and not result.complete and 2 <= len(result.rows) < 6
    whole = st.run_study(study, processes=0)
    assert whole.complete and len(whole.rows) == 6
    ours, partner = study.cell({"params.m": 0.75, "initial.theta1": 10.0})
    assert ours["params"]["m"] == 0.75 and ours["initial"]["theta1"] == 10.0
    assert partner["model"] == "birotor" and partner["initial"]["theta1"] == 10.0
    Scenario.from_dict(ours), Scenario.from_dict(partner)  # both load as they are
    d = st.heatmap_data(study, whole.rows, "x.settling_time")
    assert study.cell(d["points"][1][1]) == (ours, partner)  # a clicked cell, by its key
    with pytest.raises(ConfigError) as err:
        study.cell({"params.m": 0.6, "initial.theta1": 10.0})
    assert err.value.field == "cell.params.m"


def test_a_run_the_cancel_stopped_is_no_row_and_resume_runs_it(tmp_path, monkeypatch):
    """The cancel reaches the last cell's own run in flight (the engine then returns
    ``cancelled``): that point gets no row (no fake benefit of ∞), the study is incomplete,
    and ``--resume`` flies it."""
    from concurrent.futures import ThreadPoolExecutor

    from workbench.batch import jobs as batch

    scenario = {"model": "birotor_appendage", "controller": "lqr", "duration": 2.0,
                "initial": {"theta1": 5.0}, "reference": {"x": 1.0}}
    study = st.design_study(scenario, {"appendage mass": [0.5, 0.75],
                                       "initial tilt": [5, 10]})
    cancel, real = threading.Event(), batch.run_scenario

    def job(data, *, cancel_=None, **kw):
        if data["model"] == "birotor_appendage" and data.get("params", {}).get("m") == 0.75 \
                and data["initial"]["theta1"] == 10.0:
            time.sleep(0.3)  # the runner waits on this run alone by now
            cancel.set()  # the user cancels while this run flies; the engine stops it
            return {"status": "cancelled", "reason": "cancelled", "metrics": {},
                    "summary": {}}
        return real(data)

    monkeypatch.setattr(batch, "run_scenario", job)
    out = tmp_path / "study"
    with ThreadPoolExecutor(1) as pool:
        result = st.run_study(study, out=out, pool=pool, cancel=cancel)
    # rows: what finished before the cancel (a run that ended after it is dropped too)
    assert not result.complete and 1 <= len(result.rows) < 4
    assert "[0.75,10.0]" not in {r["point"] for r in result.rows}
    assert {r["status"] for r in result.rows} <= {"ok", "diverged"}  # never "cancelled"
    monkeypatch.setattr(batch, "run_scenario", real)
    whole = st.run_study(study, out=out, resume=True, processes=0)
    assert whole.complete and len(whole.rows) == 4
    assert whole.new_rows == 4 - len(result.rows)
    assert {r["status"] for r in whole.rows} <= {"ok", "diverged"}


def _runs(study: st.Study) -> int:
    return len(study.points()) + len({study.partner_key(p) for p in study.points()})


def test_the_shipped_study_is_valid_and_affordable():
    study = st.Study.from_file(st.study_path("appendage_benefit"))
    assert set(study.grid) == {"params.m", "params.l", "initial.theta1", "controller",
                               "preset"}
    assert set(study.grid["controller"]) == {"lqr", "ampc"} and study.partner
    assert _runs(study) <= 300


def test_the_shipped_gust_studies_are_valid_and_affordable():
    """gust_benefit (issue 19): gust magnitude × appendage mass × LQR/A-MPC × both presets,
    partner on, every report metric a world figure; turbulence_benefit: turbulence through
    noisy sensors. In both the partner meets the very same events, and the same noise on
    the states it has."""
    gust = st.Study.from_file(st.study_path("gust_benefit"))
    assert set(gust.grid) == {"disturbances[0].magnitude", "params.m", "controller", "preset"}
    assert set(gust.grid["controller"]) == {"lqr", "ampc"} and gust.partner
    assert set(gust.grid["preset"]) == {"thesis", "consistent"}
    assert gust.base["disturbances"][0]["kind"] == "gust"
    turbulence = st.Study.from_file(st.study_path("turbulence_benefit"))
    assert turbulence.base["disturbances"][0]["kind"] == "turbulence"
    assert turbulence.base["noise"] and turbulence.partner
    for study, most in ((gust, 100), (turbulence, 200)):
        assert {m.split(".")[0] for m in study.metrics} == {"summary"}
        assert all(m.removeprefix("summary.") in st.BENEFIT_SUMMARY for m in study.metrics)
        assert _runs(study) <= most
        for point in study.points()[:: max(1, len(study.points()) // 7)]:
            ours, partner = study.scenario(point), study.partner_scenario(point)
            assert partner["disturbances"] == ours["disturbances"]
            assert partner.get("noise", {}) == {k: v for k, v in ours.get("noise", {}).items()
                                            if k != "theta2"}
