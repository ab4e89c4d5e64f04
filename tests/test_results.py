"""Results in files (workbench.engine.results): a run's JSON reads back into the same result,
checked for what its readers use; the session document the browser exports is what
``workbench run`` and the browser's Import read."""

from __future__ import annotations

import json

import numpy as np
import pytest

from models import ConfigError
from workbench import Scenario, run
from workbench.apps import cli
from workbench.engine import closed_loop as engine, results


@pytest.fixture(scope="module")
def result() -> engine.Result:
    return run(Scenario.from_dict({"model": "birotor_appendage", "duration": 1.0,
                                   "initial": {"theta1": 5.0}, "reference": {"x": 1.0}}))


@pytest.fixture(scope="module")
def exceeding() -> engine.Result:
    """The thesis' first-approach weights from 5°: ok, but beyond θ2's and τ's bounds."""
    return run(Scenario.from_dict({"model": "birotor_appendage", "duration": 2.0,
                                   "initial": {"theta1": 5.0}, "reference": {"x": 1.0},
                                   "weights": {"Q": [1, 1, 1, 0, 1, 1, 1, 0],
                                               "R": [1, 1, 0.01]}}))


def test_a_result_reads_back_as_it_was_written(result, tmp_path):
    back = results.result_from_dict(json.loads(result.to_json()))
    np.testing.assert_array_equal(back.sim.t, result.sim.t)
    np.testing.assert_array_equal(back.sim.x, result.sim.x)
    np.testing.assert_array_equal(back.sim.u, result.sim.u)
    np.testing.assert_array_equal(back.Q, result.Q)
    assert back.metrics == result.metrics and back.summary == result.summary
    assert back.violations == result.violations and back.status == "ok"
    assert back.scenario == result.scenario

    path = results.save_result(result, tmp_path / "r.json")
    again = results.load_result(path)
    np.testing.assert_array_equal(again.sim.x, result.sim.x)


def test_a_nan_sample_is_written_as_null_and_read_as_nan(result, tmp_path):
    data = json.loads(result.to_json())
    data["states"]["x"][3] = None
    back = results.result_from_dict(data)
    assert np.isnan(back.state("x")[3]) and np.isfinite(back.state("x")[4])
    text = results.dumps(results.json_ready(back))
    assert "NaN" not in text and json.loads(text)["states"]["x"][3] is None


def test_bound_excesses_survive_and_are_recomputed_for_older_files(exceeding):
    assert exceeding.status == "ok" and engine.exceeded(exceeding), exceeding.reason
    data = json.loads(exceeding.to_json())
    assert results.result_from_dict(data).violations == exceeding.violations
    del data["violations"]  # written before results carried them
    back = results.result_from_dict(data)
    assert back.violations.keys() == exceeding.violations.keys()
    for name, v in exceeding.violations.items():
        assert back.violations[name] == pytest.approx(v, abs=1e-12), name
    assert engine.exceeded(back) == engine.exceeded(exceeding)


@pytest.mark.parametrize("breakage, field", [
    (lambda r: r.update(t=r["t"][:5]), "result"),
    (lambda r: r.update(states={k: v[:3] for k, v in r["states"].items()}), "result"),
    (lambda r: r.update(metrics={"x": 1}), "result.metrics."),
    (lambda r: r["metrics"]["theta2"].pop("settling_time"), "result.metrics.theta2"),
    (lambda r: r.update(summary={}), "result.summary.cost_integral"),
    (lambda r: r["violations"].update(thetaa=1.0), "result.violations.thetaa"),
    (lambda r: r["violations"].update(theta2=-1.0), "result.violations.theta2"),
    (lambda r: r["violations"].update(tau="far"), "result.violations.tau"),
    (lambda r: r.pop("trim"), "result"),
    (lambda r: r["scenario"].update(duraton=3), "duraton"),
])
def test_a_malformed_result_is_refused_naming_the_field(result, breakage, field):
    data = json.loads(result.to_json())
    breakage(data)
    with pytest.raises(ConfigError) as err:
        results.result_from_dict(data)
    assert err.value.field.startswith(field), err.value


def test_load_result_says_what_is_wrong_with_the_file(tmp_path):
    with pytest.raises(ConfigError, match="no such file"):
        results.load_result(tmp_path / "missing.json")
    (tmp_path / "bad.json").write_text("{not json")
    with pytest.raises(ConfigError, match="not JSON"):
        results.load_result(tmp_path / "bad.json")
    (tmp_path / "list.json").write_text("[1, 2]")
    with pytest.raises(ConfigError, match="not a workbench result"):
        results.load_result(tmp_path / "list.json")


def test_the_session_document_runs_headless_and_reads_back(result, tmp_path, capsys):
    settings = {"scenario": result.scenario.to_dict(), "view": {"compare": False},
                "planner": {"map": "thesis"}}
    doc = results.export_document(settings, result)
    assert doc["format"] == results.EXPORT_FORMAT
    path = tmp_path / "session.json"
    path.write_text(results.dumps(doc))
    assert cli.main(["run", str(path), "--json"]) == 0  # its scenario key is the scenario
    assert json.loads(capsys.readouterr().out)["weights"] == result.to_dict()["weights"]

    data = results.parse(path.read_text(), filename="session.json")
    results.check_header(data)
    main, partner = results.results_of(data)
    assert partner is None and np.array_equal(main.sim.x, result.sim.x)
    assert results.results_of(json.loads(result.to_json()))[0] is not None  # a bare result
    assert results.results_of({"scenario": {}}) == (None, None)
    assert results.load_result(path).scenario == result.scenario  # the document's result


def test_a_document_header_names_its_fault():
    with pytest.raises(ConfigError) as err:
        results.check_header({"scenario": {}, "reslt": {}})
    assert err.value.field == "reslt" and "did you mean 'result'" in err.value.message
    with pytest.raises(ConfigError) as err:
        results.check_header({"format": "something-else/1", "scenario": {}})
    assert err.value.field == "format"
    results.check_header({"format": "appendage-workbench/session-9", "scenario": {}})


def test_toml_text_is_read_as_its_scenario():
    assert results.parse('model = "birotor"\nduration = 2.0\n', filename="a.toml") == \
        Scenario.from_dict({"model": "birotor", "duration": 2.0}).to_dict()
    with pytest.raises(ConfigError) as err:
        results.parse('duraton = 3\n', filename="a.toml")
    assert err.value.field == "duraton"
    with pytest.raises(ConfigError) as err:
        results.parse("{", filename="a.json")
    assert err.value.field == "file"
