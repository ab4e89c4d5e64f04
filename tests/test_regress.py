"""``workbench regress``: goldens written and held, drifts named (exit 3: it ran, the outcome
is not ok; 1 stays an internal error), bad input named (exit 2), tolerances from the command
line and regress.toml, JUnit XML."""

from __future__ import annotations

import json
import shutil
import xml.etree.ElementTree as ET
from pathlib import Path

import pytest

from workbench.apps.cli import main
from workbench.apps.gui.settings import Settings
from workbench.engine.results import EXPORT_FORMAT
from workbench.batch.regress import GOLDEN_FORMAT, load_cases

ROOT = Path(__file__).resolve().parents[1]
SCENARIOS = ROOT / "static" / "scenarios"


@pytest.fixture()
def suite(tmp_path):
    """Three cases: a TOML scenario, a JSON scenario and a GUI export, goldens written."""
    folder = tmp_path / "suite"
    folder.mkdir()
    shutil.copy(SCENARIOS / "birotor_lqr.toml", folder / "birotor_lqr.toml")
    (folder / "appendage.json").write_text(json.dumps(
        {"model": "birotor_appendage", "controller": "lqr", "duration": 4.0,
         "initial": {"theta1": 10.0}}))
    settings = Settings(scenario={"model": "birotor", "controller": "mpc", "duration": 3.0,
                                  "initial": {"theta1": 15.0}, "reference": {"x": 0.5}})
    (folder / "gui_export.json").write_text(json.dumps({"format": EXPORT_FORMAT,
                                                        **settings.to_dict()}))
    assert main(["regress", str(folder), "--update", "--processes", "2"]) == 0
    return folder


def _golden(folder: Path, name: str) -> dict:
    return json.loads((folder / f"{name}.golden.json").read_text())


def _put(folder: Path, name: str, data: dict) -> None:
    (folder / f"{name}.golden.json").write_text(json.dumps(data))


def test_update_writes_goldens_and_a_run_holds_them_with_junit(suite, capsys, tmp_path):
    assert sorted(p.name for p in suite.glob("*.golden.json")) == [
        "appendage.golden.json", "birotor_lqr.golden.json", "gui_export.golden.json"]
    g = _golden(suite, "birotor_lqr")
    assert g["format"] == GOLDEN_FORMAT and g["status"] == "ok"
    assert g["metrics"]["x"]["settling_time"] is not None and "cost_integral" in g["summary"]
    capsys.readouterr()
    junit = tmp_path / "regress.xml"
    assert main(["regress", str(suite), "--junit", str(junit)]) == 0
    out = capsys.readouterr().out
    assert "3 cases: 3 held, 0 drifted" in out
    assert all(f"{n}" in out for n in ("birotor_lqr", "appendage", "gui_export"))
    root = ET.parse(junit).getroot()
    cases = root.findall("./testsuite/testcase")
    assert sorted(c.get("name") for c in cases) == ["appendage", "birotor_lqr", "gui_export"]
    assert root.get("failures") == "0" and not root.findall(".//failure")


def test_a_drift_is_named_with_its_first_quantity_and_exits_3(suite, capsys, tmp_path):
    g = _golden(suite, "appendage")
    g["metrics"]["x"]["peak_max"] += 0.01
    g["summary"]["thrust_effort"] *= 1.5
    _put(suite, "appendage", g)
    capsys.readouterr()
    junit = tmp_path / "regress.xml"
    assert main(["regress", str(suite), "--junit", str(junit)]) == 3
    out = capsys.readouterr().out
    line = next(x for x in out.splitlines() if x.startswith("appendage"))
    assert "DRIFT" in line and "x.peak_max" in line and "(+1 more)" in line
    assert "1 drifted (appendage)" in out
    failures = ET.parse(junit).getroot().findall(".//testcase[@name='appendage']/failure")
    assert len(failures) == 1 and "summary.thrust_effort" in failures[0].text


def test_tolerances_come_from_the_command_line_and_regress_toml(suite, capsys):
    g = _golden(suite, "birotor_lqr")
    g["metrics"]["x"]["settling_time"] *= 1 + 1e-4  # inside rtol 1e-3
    _put(suite, "birotor_lqr", g)
    assert main(["regress", str(suite)]) == 0
    assert main(["regress", str(suite), "--rtol", "0", "--atol", "0"]) == 3
    assert "x.settling_time" in capsys.readouterr().out
    g["metrics"]["x"]["settling_time"] += 0.05
    _put(suite, "birotor_lqr", g)
    assert main(["regress", str(suite)]) == 3
    (suite / "regress.toml").write_text('[quantities]\n"*.settling_time" = { atol = 0.1 }\n')
    assert main(["regress", str(suite)]) == 0
    (suite / "regress.toml").write_text("rtol = 0.5\n")
    assert main(["regress", str(suite)]) == 0
    assert main(["regress", str(suite), "--rtol", "1e-3"]) == 3  # the command line wins


def test_a_changed_status_or_scenario_is_a_drift(suite, capsys):
    g = _golden(suite, "gui_export")
    g["status"] = "diverged"
    _put(suite, "gui_export", g)
    assert main(["regress", str(suite)]) == 3
    assert "status: 'diverged' → 'ok'" in capsys.readouterr().out
    main(["regress", str(suite), "--update"])
    path = suite / "birotor_lqr.toml"
    path.write_text(path.read_text().replace("duration = ", "duration = 1"))
    assert main(["regress", str(suite)]) == 3
    assert "scenario: the case file changed" in capsys.readouterr().out


@pytest.mark.parametrize("damage", ["missing", "not json", "not a golden", "no metrics"])
def test_a_missing_or_malformed_golden_names_the_file_and_exits_2(suite, capsys, damage):
    path = suite / "appendage.golden.json"
    if damage == "missing":
        path.unlink()
    elif damage == "not json":
        path.write_text("{ nope")
    elif damage == "not a golden":
        path.write_text(json.dumps({"status": "ok"}))
    else:
        g = _golden(suite, "appendage")
        del g["metrics"]
        _put(suite, "appendage", g)
    capsys.readouterr()
    assert main(["regress", str(suite)]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and err[0].startswith(f"error: {path}: "), err


def test_bad_suites_and_options_are_one_line_exit_2(tmp_path, capsys):
    empty = tmp_path / "empty"
    empty.mkdir()
    for args, field in ((["regress", str(tmp_path / "nope")], "SUITE_DIR"),
                        (["regress", str(empty)], "SUITE_DIR"),
                        (["regress", str(empty), "--processes", "2", "--scheduler",
                          "tcp://127.0.0.1:1"], "--processes")):
        assert main(args) == 2
        err = capsys.readouterr().err.strip().splitlines()
        assert len(err) == 1 and err[0].startswith(f"error: {field}: "), err
    shutil.copy(SCENARIOS / "birotor_lqr.toml", empty / "a.toml")
    (empty / "a.json").write_text('{"model": "birotor"}')
    with pytest.raises(Exception, match="two cases named 'a'"):
        load_cases(empty)
    (empty / "a.json").unlink()
    (empty / "regress.toml").write_text("rtol = -1\n")
    assert main(["regress", str(empty), "--update"]) == 2
    assert "rtol" in capsys.readouterr().err
