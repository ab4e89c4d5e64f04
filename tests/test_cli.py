"""The headless CLI: JSON contract, output files, one-line errors, reproduce, bench."""

import json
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
    assert abs(r["metrics"]["theta1"]["peak_min_deg"] + 6.03) < 0.1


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
