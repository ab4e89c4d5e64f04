"""The headless CLI: JSON contract, output files, one-line errors, reproduce, bench."""

import io
import json
import re
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
SCENARIOS = ROOT / "static" / "scenarios"


def workbench(*args, cwd=ROOT, env=None, timeout=300):
    return subprocess.run([sys.executable, "-m", "workbench", *args], cwd=cwd,
                          capture_output=True, text=True, timeout=timeout,
                          env={"MPLBACKEND": "Agg", "PATH": "/usr/bin:/bin",
                               "PYTHONPATH": str(ROOT), **(env or {})})


def test_run_json_has_the_contract_keys():
    from workbench import Scenario, run

    p = workbench("run", str(SCENARIOS / "birotor_appendage_lqr.toml"), "--json")
    assert p.returncode == 0, p.stderr
    r = json.loads(p.stdout)
    for key in ("t", "states", "inputs", "gain", "metrics", "status", "reason"):
        assert key in r
    assert list(r["states"]) == ["x", "z", "theta1", "theta2", "x_dot", "z_dot", "theta1_dot",
                                 "theta2_dot"]
    assert list(r["inputs"]) == ["F1", "F2", "tau"]
    assert len(r["gain"]) == 3 and len(r["gain"][0]) == 8
    assert len(r["t"]) == len(r["states"]["x"]) == len(r["inputs"]["tau"])
    assert r["status"] == "ok"
    same = run(Scenario.from_file(SCENARIOS / "birotor_appendage_lqr.toml"))
    # Two processes may differ in a sum's last bits (BLAS threads; SIMD reductions depend
    # on how an array is aligned), amplified a little by the closed loop, never more.
    assert r["metrics"]["theta1"]["peak_min_deg"] == pytest.approx(
        same.metrics["theta1"]["peak_min_deg"], rel=1e-9, abs=1e-12)
    assert r["violations"] == pytest.approx(same.violations, rel=1e-9, abs=1e-12)


def test_run_out_writes_json_csv_html(tmp_path):
    p = workbench("run", str(SCENARIOS / "birotor_lqr.toml"), "--out", str(tmp_path))
    assert p.returncode == 0, p.stderr
    names = sorted(f.name for f in tmp_path.iterdir())
    assert names == ["birotor_lqr.csv", "birotor_lqr.html", "birotor_lqr.json"]
    header = (tmp_path / "birotor_lqr.csv").read_text().splitlines()[0]
    assert header == "t,x,z,theta1,x_dot,z_dot,theta1_dot,F1,F2"
    assert "plotly" in (tmp_path / "birotor_lqr.html").read_text()[:200000].lower()


def test_exported_result_json_runs_again(tmp_path):
    p = workbench("run", str(SCENARIOS / "birotor_lqr.toml"), "--out", str(tmp_path))
    assert p.returncode == 0, p.stderr
    p2 = workbench("run", str(tmp_path / "birotor_lqr.json"), "--json")
    assert p2.returncode == 0, p2.stderr
    first = json.loads((tmp_path / "birotor_lqr.json").read_text())
    assert json.loads(p2.stdout)["states"]["x"] == first["states"]["x"]


BAD = {
    "unknown model": ('model = "hexacopter"\n', "model"),
    "unknown state": ('model = "birotor"\n[initial]\ntheta2 = 5\n', "initial.theta2"),
    "wrong-length weights": ('model = "birotor"\n[weights]\nQ = [1, 1]\n', "weights.Q"),
    "negative weight": ('model = "birotor"\n[weights]\nR = [1, -1]\n', "weights.R"),
    "non-finite weight": ('model = "birotor"\n[weights]\nQ = [1, 1, nan, 1, 1, 1]\n', "weights.Q"),
    "singular R": ('model = "birotor"\n[weights]\nR = [1, 0]\n', "weights.R"),
    "zero duration": ('model = "birotor"\nduration = 0\n', "duration"),
    "unstabilizable design": ('model = "birotor"\n[weights]\nQ = [0, 0, 0, 0, 0, 0]\n', "weights"),
    "typo key": ('model = "birotor"\nduraton = 3\n', "duraton"),
    "reversed limits": ('model = "birotor"\ncontroller = "clqr"\n[limits]\nF1 = [30, 0]\n',
                        "limits.F1"),
    "bad toml": ('model = "birotor\n', "scenario"),
}


@pytest.mark.parametrize("case", sorted(BAD))
def test_bad_input_is_one_line_naming_the_field(case, tmp_path):
    text, field = BAD[case]
    f = tmp_path / "bad.toml"
    f.write_text(text)
    p = workbench("run", str(f))
    assert p.returncode == 2, (p.stdout, p.stderr)
    lines = p.stderr.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith(f"error: {field}:"), p.stderr
    assert "Traceback" not in p.stderr


def test_reproduce_list_and_one_experiment(tmp_path):
    p = workbench("reproduce", "--list")
    assert p.returncode == 0 and "table_6_3" in p.stdout and "lqr_gains" in p.stdout
    p = workbench("reproduce", "lqr_gains", "--out", str(tmp_path))
    assert p.returncode == 0, p.stderr
    md = (tmp_path / "report.md").read_text()
    assert "(6.5) K_app" in md and "| match |" in md
    assert (tmp_path / "report.html").exists()


def test_reproduce_unknown_experiment():
    p = workbench("reproduce", "table_9_9")
    assert p.returncode == 2 and p.stderr.startswith("error: experiment:")


def test_the_gusty_world_flies_each_appendage_vehicle_beside_its_partner():
    """The experiment beyond the thesis (issue 19): every appendage vehicle's case has its
    conventional partner in the very same world (the engine's partner rule), under both
    presets, and every claim compares two of its cases in a figure the engine computes."""
    import models
    from workbench.batch.study import BENEFIT_SUMMARY, summary_keys
    from workbench.engine.scenario import partner_of
    from workbench.reports.experiments import get_experiment, runs

    exp = get_experiment("gusty_world")
    assert exp.kind == "figure" and exp.presets == ["thesis", "consistent"]
    cases = {r["vehicle"]: r["scenario"] for r in runs(exp)}
    named = {c["key"]: c for c in exp.data["cases"]}
    partners = {c["partner_of"]: c["key"] for c in exp.data["cases"] if "partner_of" in c}
    worlds = set()
    for key, scenario in cases.items():
        if scenario["model"] in models.CONVENTIONAL_OF:
            assert key in partners, key  # every appendage vehicle flies beside its partner
            partner = cases[partners[key]]
            expected = partner_of(scenario)
            expected.pop("preset")
            assert partner == expected
            assert partner["disturbances"] == scenario["disturbances"]
            worlds.add(tuple(e["kind"] for e in scenario["disturbances"])
                       + (scenario.get("estimator", {}).get("kind"),))
    assert {"gust"} <= {w[0] for w in worlds} and ("gust", "turbulence", "ekf") in worlds
    assert {cases[k]["model"] for k in cases} == set(models.NAMES)
    for check in exp.data["checks"]:
        for side in (check["left"], check["right"]):
            model = cases[side["case"]]["model"]
            group, _, key = side["metric"].partition(".")
            assert group == "summary" and key in summary_keys(model) and key in BENEFIT_SUMMARY
        assert named[check["left"]["case"]]  # the left side is a case of the file


def test_a_claim_beyond_the_thesis_is_computed_from_its_runs(tmp_path):
    """A figure experiment's claims are the runs' own figures compared, per preset; a
    ``partner_of`` case flies the partner; naming a case that is not there is an error."""
    from models import ConfigError
    from workbench.engine import run
    from workbench.engine.scenario import Scenario
    from workbench.reports.experiments import Experiment, fmt, runs
    from workbench.reports.reproduce import evaluate

    gust = {"kind": "gust", "axis": "x", "start": 0.5, "duration": 0.5, "magnitude": 4.0}
    data = {"id": "t", "title": "t", "kind": "figure", "presets": ["thesis", "consistent"],
            "base": {"duration": 2.0},
            "cases": [{"key": "app", "label": "app", "scenario": {
                           "model": "birotor_appendage", "controller": "ampc",
                           "disturbances": [gust]}},
                      {"key": "conv", "label": "conv", "partner_of": "app"}],
            "checks": [{"text": "tilts less", "op": "<",
                        "left": {"case": "app", "metric": "summary.disturbance_peak_deg"},
                        "right": {"case": "conv", "metric": "summary.disturbance_peak_deg"}},
                       {"text": "works no harder", "op": "<=",
                        "left": {"case": "app", "metric": "summary.thrust_effort"},
                        "right": {"case": "conv", "metric": "summary.thrust_effort"}}],
            "plots": [{"title": "p", "cases": ["app", "conv"], "states": ["x", "theta1"],
                       "inputs": []}]}
    exp = Experiment("t", "t", "figure", data, tmp_path)
    section = evaluate(exp)
    scenarios = {r["vehicle"]: r["scenario"] for r in runs(exp)}
    assert scenarios["conv"]["model"] == "birotor"
    assert scenarios["conv"]["disturbances"] == scenarios["app"]["disturbances"]
    outcomes = {(text, preset): outcome for text, preset, outcome in section.checks}
    for preset in exp.presets:
        res = {k: run(Scenario.from_dict({**s, "preset": preset})) for k, s in scenarios.items()}
        for chk in data["checks"]:
            key = chk["left"]["metric"].partition(".")[2]
            a, b = res["app"].summary[key], res["conv"].summary[key]
            holds = a < b if chk["op"] == "<" else a <= b
            assert outcomes[(chk["text"], preset)] == (
                f"{fmt(a)} {chk['op']} {fmt(b)}: {'confirmed' if holds else 'not confirmed'}")
    fig = section.figures[0]
    assert "disturbance x (N)" in [a.text for a in fig.layout.annotations]
    data["cases"][1]["partner_of"] = "ap"
    with pytest.raises(ConfigError) as err:
        runs(exp)
    assert err.value.field == "t.cases[1].partner_of" and "'app'" in err.value.message


def test_bench_json_lqr_keys():
    p = workbench("bench", "--json", "--only", "lqr", "--quick")
    assert p.returncode == 0, p.stderr
    figures = json.loads(p.stdout)
    for name in ("birotor", "birotor_appendage", "quadrotor", "quadrotor_appendage"):
        for key in ("lqr_rtf", "lqr_run20s_ms", "lqr_speedup_vs_solve_ivp",
                    "lqr_max_diff_vs_solve_ivp"):
            assert isinstance(figures[f"{key}.{name}"], float), (key, name)  # measured
    assert figures["bench_failures"] == 0 and figures["bench_goals_missed"] == 0
    assert "== lqr" in p.stderr  # the log goes to stderr, stdout is the JSON alone


def _serve_output(*args: str, wait_for: tuple[str, ...]) -> tuple[str, str, int]:
    """Start ``workbench serve`` in a subprocess, read until every ``wait_for`` text has
    shown (on either stream), stop it with SIGTERM as a service manager would; its stdout,
    stderr (both to the end) and exit status."""
    import selectors
    import time

    proc = subprocess.Popen([sys.executable, "-m", "workbench", "serve", *args], cwd=ROOT,
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
                            env={"MPLBACKEND": "Agg", "PATH": "/usr/bin:/bin",
                                 "PYTHONPATH": str(ROOT)})
    out = {"stdout": "", "stderr": ""}
    sel = selectors.DefaultSelector()
    sel.register(proc.stdout, selectors.EVENT_READ, "stdout")
    sel.register(proc.stderr, selectors.EVENT_READ, "stderr")
    deadline = time.monotonic() + 60
    try:
        linger = None  # read 1 s more once everything has shown: what follows counts too
        while time.monotonic() < deadline and (linger is None or time.monotonic() < linger):
            for key, _ in sel.select(timeout=0.2):
                out[key.data] += key.fileobj.readline()
            if linger is None and all(w in out["stdout"] + out["stderr"] for w in wait_for):
                linger = time.monotonic() + 1.0
    finally:
        proc.terminate()
        rest = proc.communicate(timeout=30)
    return out["stdout"] + rest[0], out["stderr"] + rest[1], proc.returncode


def test_serve_says_clearly_when_it_is_reachable_from_other_machines():
    from workbench.apps.server import exposure_warning, is_loopback

    assert is_loopback("127.0.0.1") and is_loopback("::1") and is_loopback("localhost")
    assert not is_loopback("0.0.0.0") and not is_loopback("example.org")
    assert "ssh -L 8080:127.0.0.1:8080" in exposure_warning("0.0.0.0", 8080)
    stdout, stderr, _ = _serve_output("--host", "0.0.0.0", "--port", "0",
                                      wait_for=("Ctrl-C stops", "ssh -L"))
    assert "other machines can connect" in stdout
    assert "WARNING: the workbench is bound to 0.0.0.0" in stderr and "ssh -L" in stderr
    stdout, stderr, status = _serve_output("--port", "0", wait_for=("Ctrl-C stops",))
    assert "bound to 127.0.0.1: only this machine can connect" in stdout
    assert "WARNING" not in stderr
    # SIGTERM stops it as cleanly as Ctrl-C: engine workers shut down, nothing leaked
    assert status == 0 and "leaked" not in stderr and "Traceback" not in stderr, stderr


def test_run_takes_a_shipped_scenario_by_name(tmp_path):
    p = workbench("run", "--list", cwd=tmp_path)
    assert p.returncode == 0 and p.stdout.split() == sorted(
        f.stem for f in SCENARIOS.glob("*.toml"))
    p = workbench("run", "quadrotor_lqr", "--json", cwd=tmp_path)
    assert p.returncode == 0, p.stderr
    assert json.loads(p.stdout)["scenario"]["model"] == "quadrotor"
    p = workbench("run", "quadrotor_lqt", cwd=tmp_path)
    assert p.returncode == 2 and p.stderr.startswith("error: scenario: no such file or shipped")
    assert "did you mean 'quadrotor_lqr'" in p.stderr and "birotor_lqr" in p.stderr


def test_a_single_flight_refuses_a_repeated_theta1():
    p = workbench("plan", "thesis", "--theta1", "0", "--theta1", "15")
    assert p.returncode == 2
    lines = p.stderr.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("error: --theta1:")
    assert "--monte-carlo" in lines[0]
    help_text = " ".join(workbench("plan", "--help").stdout.split())
    assert "repeatable with --monte-carlo only" in help_text


def test_exit_statuses_are_documented():
    top = " ".join(workbench("--help").stdout.split())
    assert "3 the command ran but its outcome is not ok" in top and "2 bad input" in top
    run_help = " ".join(workbench("run", "--help").stdout.split())
    assert "exit status" in run_help and '3 it ended "diverged", "failed"' in run_help
    assert "3 the flight did not reach the goal" in " ".join(
        workbench("plan", "--help").stdout.split())
    assert "bench_failures" in " ".join(workbench("bench", "--help").stdout.split())


@pytest.mark.parametrize("value", ["abc", "-1", "65", "2.5"])
def test_a_bad_engine_processes_variable_is_an_error(value):
    # Refused before the server starts (a server that starts would outlive the timeout).
    p = workbench("serve", "--port", "0", env={"WORKBENCH_ENGINE_PROCESSES": value}, timeout=60)
    assert p.returncode == 2, (p.stdout, p.stderr)
    lines = p.stderr.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith(
        "error: $WORKBENCH_ENGINE_PROCESSES: must be a whole number in [0, 64]"), p.stderr
    assert "WORKBENCH_ENGINE_PROCESSES if set" in " ".join(
        workbench("serve", "--help").stdout.split())


def test_missing_data_is_an_error_not_an_empty_list(tmp_path, monkeypatch, capsys):
    """An installation without its data says so; it never prints an empty list."""
    import planner.maps
    from workbench.reports import experiments
    from workbench.engine import scenario
    from workbench.apps.cli import main

    monkeypatch.setattr(experiments, "EXPERIMENT_DIR", tmp_path)
    monkeypatch.setattr(planner.maps, "MAPS_DIR", tmp_path)
    monkeypatch.setattr(scenario, "SCENARIO_DIR", tmp_path)
    for args, field in ((["reproduce", "--list"], "experiments"), (["plan", "thesis"], "map"),
                        (["run", "--list"], "scenario"), (["run", "quadrotor_lqr"], "scenario")):
        assert main(args) == 2, args
        out, err = capsys.readouterr()
        assert out == "" and err.startswith(f"error: {field}: no "), (args, err)
        assert "lacks its data" in err and str(tmp_path) in err


# -- issue 22: what a new user hits ------------------------------------------------------------
def _tiny_study(folder: Path) -> Path:
    path = folder / "study.toml"
    path.write_text('[base]\nmodel = "birotor"\nduration = 1.0\n'
                    '[grid]\n"initial.theta1" = [5.0, 10.0]\n')
    return path


def _tiny_suite(folder: Path) -> Path:
    suite = folder / "suite"
    suite.mkdir()
    (suite / "tiny.toml").write_text('model = "birotor"\nduration = 1.0\n')
    return suite


def _error(capsys) -> str:
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1, err
    return err[-1]


def test_processes_has_one_rule_and_one_message_in_plan_sweep_and_regress(tmp_path, capsys):
    from workbench.apps.cli import build_parser, main

    study, suite = _tiny_study(tmp_path), _tiny_suite(tmp_path)
    commands = {"plan": ["plan", "thesis", "--monte-carlo", "1", "--theta1", "0",
                         "--time-limit", "0.5"],
                "sweep": ["sweep", str(study), "--out", str(tmp_path / "out")],
                "regress": ["regress", str(suite), "--update"]}
    for value in ("-3", "65"):
        messages = set()
        for name, args in commands.items():
            assert main([*args, "--processes", value]) == 2, name
            messages.add(_error(capsys))
        assert messages == {f"error: --processes: must be a whole number in [0, 64], got "
                            f"{value}"}, messages
    for name, args in commands.items():  # 0: in this process, for all three
        assert main([*args, "--processes", "0"]) == 0, (name, capsys.readouterr())
        capsys.readouterr()
    (sub,) = [a for a in build_parser()._actions if a.dest == "command"]
    helped = {name: " ".join(sub.choices[name].format_help().split()) for name in commands}
    assert all("0 to 64" in h and "in this process" in h for h in helped.values()), helped


@pytest.mark.parametrize(("args", "flag"), [
    (["--monte-carlo", "0"], "--monte-carlo"),
    (["--monte-carlo", "20000"], "--monte-carlo"),
    (["--time-limit", "-1"], "--time-limit"),
    (["--monte-carlo", "1", "--time-limit", "0"], "--time-limit"),
    # refused before a worker sees it (a worker's refusal broke the pool: an internal error)
    (["--monte-carlo", "1", "--processes", "2", "--time-limit", "-1"], "--time-limit"),
    (["--monte-carlo", "1", "--processes", "2", "--preset", "thesys"], "preset"),
])
def test_a_plan_error_names_the_flag_the_user_typed(args, flag, capsys):
    from workbench.apps.cli import main

    assert main(["plan", "thesis", "--theta1", "0", *args]) == 2
    line = _error(capsys)
    assert line.startswith(f"error: {flag}: "), line
    assert "runs:" not in line and "time_limit" not in line


def test_a_refused_sweep_leaves_its_folder_empty(tmp_path, capsys, monkeypatch):
    from workbench.apps.cli import main
    from workbench.batch import jobs

    monkeypatch.setattr(jobs, "CONNECT_TIMEOUT_S", 0.5)
    study = _tiny_study(tmp_path)
    for i, bad in enumerate((["--processes", "-1"], ["--processes", "65"],
                             ["--scheduler", "not-an-address"],
                             ["--scheduler", "tcp://127.0.0.1:1"],  # nothing listens there
                             ["--processes", "2", "--scheduler", "tcp://127.0.0.1:1"])):
        out = tmp_path / f"out{i}"
        assert main(["sweep", str(study), "--out", str(out), *bad]) == 2, bad
        assert _error(capsys).startswith(f"error: {bad[0]}: "), bad
        assert not out.exists(), (bad, sorted(p.name for p in out.iterdir()))
        existing = tmp_path / f"existing{i}"  # a folder the user made: nothing put into it
        existing.mkdir()
        assert main(["sweep", str(study), "--out", str(existing), *bad]) == 2
        capsys.readouterr()
        assert list(existing.iterdir()) == [], bad


class _Terminal(io.StringIO):
    def isatty(self):
        return True


def test_monte_carlo_progress_redraws_only_on_a_terminal(capsys, monkeypatch):
    from workbench.apps.cli import main

    args = ["plan", "thesis", "--monte-carlo", "2", "--theta1", "0", "--time-limit", "0.5",
            "--processes", "0"]
    assert main(args) == 0
    out, err = capsys.readouterr()
    assert "\r" not in err and "\r" not in out, repr(err)
    lines = err.splitlines()
    assert lines and lines[-1].startswith("2/2 runs"), lines  # plain lines, the last one final
    assert "θ1(0) deg" in out.splitlines()[0]
    terminal = _Terminal()
    monkeypatch.setattr(sys, "stderr", terminal)
    assert main(args) == 0
    assert "\r1/2 runs" in terminal.getvalue() and "\r2/2 runs" in terminal.getvalue()
    assert terminal.getvalue().endswith("\n")


def test_the_summary_table_says_the_unit_of_every_row(capsys):
    from workbench.apps.cli import main
    from workbench.engine.closed_loop import display_unit
    from workbench import Scenario, run

    path = SCENARIOS / "quadrotor_appendage_lqr.toml"
    assert main(["run", str(path)]) == 0
    lines = capsys.readouterr().out.splitlines()
    assert lines[1].split() == ["state", "unit", "overshoot", "%", "settling", "s", "ss",
                                "error", "%", "min", "max", "excess"]
    r = run(Scenario.from_file(path))
    rows = {line.split()[0]: line.split() for line in lines[2:2 + len(r.model.state_names)]}
    assert list(rows) == list(r.model.state_names)
    units = {name: row[1] for name, row in rows.items()}
    assert units["x"] == "m" and units["vx"] == "m/s" and units["theta"] == "deg"
    assert units["q"] == "deg/s" and units["theta_a_dot"] == "deg/s"
    assert all(units[n] == display_unit(r.model, n) for n in units)
    for name, row in rows.items():  # min and max are in the row's unit
        key = "peak_min_deg" if units[name].startswith("deg") else "peak_min"
        assert float(row[5]) == pytest.approx(r.metrics[name][key], rel=1e-3, abs=1e-9), name


def test_bounds_exceeded_has_one_rule_for_the_line_and_the_table(capsys):
    """Above EXCEEDED an excess is named in the line and shown in the table by the same
    figure, in fixed notation with its unit; at or below it, neither (0 in the table)."""
    from workbench import Scenario, run
    from workbench.apps import cli
    from workbench.engine import EXCEEDED, exceeded

    r = run(Scenario(model="birotor_appendage", duration=1.0))
    r.violations.update({"theta2": 7.0, "x": 2e-3, "z": 0.5 * EXCEEDED, "tau": 123456.0,
                         "F1": EXCEEDED})
    cli._print_summary(r)
    lines = capsys.readouterr().out.splitlines()
    assert lines[0].endswith("; bounds exceeded: x by 0.00200 m, theta2 by 401°, "
                             "tau by 123456 N·m"), lines[0]
    assert exceeded(r) == ["x by 0.00200 m", "theta2 by 401°", "tau by 123456 N·m"]
    excess = {line.split()[0]: line.split()[-1] for line in lines[2:10]}
    assert excess["x"] == "0.00200" and excess["theta2"] == "401" and excess["z"] == "0"
    assert excess["theta1"] == "0" and excess["x_dot"] == "—"  # no bound
    assert "input excess beyond bounds: F1 0 N, F2 0 N, tau 123456 N·m" in lines
    exponent = re.compile(r"\d[eE][+-]?\d")
    assert not any(exponent.search(line) for line in lines), lines  # fixed notation throughout


def test_the_readmes_first_command_flies_within_its_bounds(capsys, monkeypatch):
    """README's first headless command, run as written: every bound kept. Any shipped
    scenario that leaves one says which in its file."""
    from workbench import Scenario, run
    from workbench.apps.cli import main
    from workbench.engine import exceeded

    block = (ROOT / "README.md").read_text().split("## Headless use", 1)[1]
    first = block.split("```sh", 1)[1].splitlines()[1].split("#")[0].split()
    assert first[:2] == ["workbench", "run"]
    monkeypatch.chdir(ROOT)  # as in a checkout
    assert main(first[1:]) == 0
    line = capsys.readouterr().out.splitlines()[0]
    assert line.endswith(": ok"), line
    for path in sorted(SCENARIOS.glob("*.toml")):
        over = exceeded(run(Scenario.from_file(path)))
        comments = " ".join(x for x in path.read_text().splitlines() if x.startswith("#"))
        for item in over:
            name = item.split()[0]
            assert f"{name} " in comments and "bound" in comments, (path.name, item)


@pytest.mark.parametrize(("text", "suffix"), [("", ".toml"), ("# only a comment\n", ".toml"),
                                              ("{}", ".json"), ("", ".json")])
def test_an_empty_scenario_file_is_an_error_naming_the_file(text, suffix, tmp_path, capsys):
    from workbench.apps.cli import main

    path = tmp_path / f"empty{suffix}"
    path.write_text(text)
    assert main(["run", str(path)]) == 2
    line = _error(capsys)
    assert line.startswith(f"error: scenario: {path}"), line
    assert "empty" in line or "not valid JSON" in line, line


def test_a_folder_is_named_a_folder(tmp_path, capsys):
    from workbench.apps.cli import main

    assert main(["run", str(tmp_path)]) == 2
    line = _error(capsys)
    assert line.startswith(f"error: scenario: {tmp_path} is a folder, not a scenario file")
    assert f"workbench regress {tmp_path}" in line


@pytest.mark.parametrize(("key", "typo", "meant"), [("model", "birotr", "birotor"),
                                                    ("preset", "thesys", "thesis"),
                                                    ("controller", "lqt", "lqr"),
                                                    ("plant", "nonlinar", "nonlinear")])
def test_a_misspelled_value_gets_a_did_you_mean(key, typo, meant, tmp_path, capsys):
    from workbench.apps.cli import main

    path = tmp_path / "typo.toml"
    path.write_text(f'{key} = "{typo}"\n' if key == "model"
                    else f'model = "birotor"\n{key} = "{typo}"\n')
    assert main(["run", str(path)]) == 2
    line = _error(capsys)
    assert line.startswith(f"error: {key}: ") and f"(did you mean '{meant}'?)" in line, line


def test_a_misspelled_model_or_preset_gets_a_did_you_mean_from_the_library_and_plan(capsys):
    import models
    from models import ConfigError
    from workbench.apps.cli import main

    for call, meant in ((lambda: models.get("quadrotr"), "quadrotor"),
                        (lambda: models.get("birotor", "consistant"), "consistent")):
        with pytest.raises(ConfigError, match=f"did you mean '{meant}'"):
            call()
    assert main(["plan", "thesis", "--preset", "consistant"]) == 2
    assert "did you mean 'consistent'" in _error(capsys)


def test_a_figure_without_its_extra_names_the_package_and_the_install_command(
        monkeypatch, capsys):
    """cvxpy and casadi (the bench extra) made unimportable: the MPC group's baselines are
    null, and the log and --json say which package is missing and how to install it."""
    import tomllib

    from workbench.apps import bench
    from workbench.apps.bench import mpc as mpc_bench
    from workbench.apps.cli import main

    monkeypatch.setitem(sys.modules, "cvxpy", None)  # import cvxpy raises ImportError
    monkeypatch.setitem(sys.modules, "casadi", None)
    monkeypatch.setitem(bench.GROUPS, "mpc_short", lambda *, log=None, quick=False: {
        **mpc_bench.bench_mpc("birotor_appendage", steps=4, baseline_steps=1, dpp_steps=1),
        **mpc_bench.bench_nmpc("birotor_appendage", steps=4)})
    assert main(["bench", "--json", "--only", "mpc_short"]) == 3
    captured = capsys.readouterr()
    figures = json.loads(captured.out)
    missing = figures["bench_missing_extras"]
    nulls = {k for k, v in figures.items() if v is None}
    assert set(missing) == nulls and len(nulls) == 6 and figures["bench_failures"] == 6
    # every pattern of NEEDS for these packages names a figure the group really returns
    for pattern, package in bench.NEEDS.items():
        if package in ("cvxpy", "casadi"):
            assert any(__import__("fnmatch").fnmatchcase(k, pattern) for k in missing), pattern
    install = f"{sys.executable} -m pip install -e '{ROOT}[bench]'"  # a checkout
    assert missing["ampc_speedup_vs_cvxpy_dpp.birotor_appendage"] == {
        "package": "cvxpy", "extra": "bench", "install": install}
    assert missing["nmpc_cost_gap_vs_ipopt.birotor_appendage"]["package"] == "casadi"
    for package in ("cvxpy", "casadi"):
        line = next(x for x in captured.err.splitlines() if x.startswith(
            f"MISSING EXTRA: {package} (the 'bench' extra) is not installed"))
        assert line.endswith(f"install it with: {install}"), line
    extras = tomllib.loads((ROOT / "pyproject.toml").read_text())["project"][
        "optional-dependencies"]
    for package, extra in bench.EXTRAS.items():  # the extra named really installs it
        assert any(req.startswith(package) for req in extras[extra]), (package, extra)
