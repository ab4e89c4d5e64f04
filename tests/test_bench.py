"""``workbench bench`` as a tool: what it reports when a figure cannot be measured, what its
baselines are, what it measures for memory, and that it fails loudly. Structure and
behaviour only: speed figures are measured by the bench itself, never asserted here."""

import contextlib
import inspect
import json
import os
import signal
import subprocess
import sys
import time

import pytest

from models import ConfigError
from models.plant import ODE_ATOL, ODE_RTOL
from workbench.apps import bench
from workbench.engine import defaults
from workbench.apps.bench import lqr as lqr_bench
from workbench.apps.cli import main


def _fake(figures):
    def run(*, log=None, quick=False):
        return dict(figures)
    return run


def test_a_figure_that_could_not_be_measured_is_null_and_counted(monkeypatch, capsys):
    monkeypatch.setitem(bench.GROUPS, "fake", _fake(
        {"fake_ok": 2.0, "fake_nan": float("nan"), "fake_inf": float("inf"), "fake_none": None}))
    out = bench.run_bench(only=["fake"])
    assert out["fake_ok"] == 2.0
    for key in ("fake_nan", "fake_inf", "fake_none"):
        assert key in out and out[key] is None, key
    assert out["bench_failures"] == 3 and out["bench_goals_missed"] == 0

    code = main(["bench", "--json", "--only", "fake"])
    printed = json.loads(capsys.readouterr().out)  # strict JSON: null, not NaN
    assert code == 3
    assert printed["fake_nan"] is None and printed["bench_failures"] == 3


def test_a_missed_memory_promise_is_counted_and_fails_the_bench(monkeypatch, capsys):
    assert bench.GOALS["memory_growth_ratio"] == 1.10  # the README's "within 10 %"
    monkeypatch.setitem(bench.GROUPS, "fake", _fake({"memory_growth_ratio": 1.25}))
    code = main(["bench", "--only", "fake"])
    printed = capsys.readouterr().out
    assert code == 3 and "GOAL MISSED: memory_growth_ratio" in printed
    # Absolute goals depend on the CPU: the log says which machine measured them.
    assert printed.splitlines()[0].startswith("machine: ") and " cores" in printed
    monkeypatch.setitem(bench.GROUPS, "fake", _fake({"memory_growth_ratio": 1.04}))
    assert main(["bench", "--only", "fake"]) == 0


def test_quick_reaches_every_group_or_is_refused(monkeypatch):
    for name in bench.GROUPS:
        assert "quick" in inspect.signature(bench.group(name)).parameters, name
    calls = []
    monkeypatch.setitem(bench.GROUPS, "full_only", lambda *, log=None: calls.append(1) or {})
    with pytest.raises(ConfigError) as err:
        bench.run_bench(quick=True, only=["full_only"])
    assert err.value.field == "bench --quick" and "full_only" in err.value.message
    assert not calls  # refused before anything ran
    # An error inside a group is its own, not a retry without --quick.
    def broken(*, log=None, quick=False):
        raise TypeError("a bug in the group")
    monkeypatch.setitem(bench.GROUPS, "broken", broken)
    with pytest.raises(TypeError, match="a bug in the group"):
        bench.run_bench(quick=True, only=["broken"])


def test_a_broken_import_names_its_cause(monkeypatch, capsys):
    monkeypatch.setitem(sys.modules, "workbench.apps.bench.load", None)  # import fails
    with pytest.raises(RuntimeError,
                       match=r"'load' cannot be loaded from workbench\.apps\.bench\.load"):
        bench.run_bench(only=["load"])
    assert main(["bench", "--only", "load"]) == 1
    err = capsys.readouterr().err
    assert "workbench.apps.bench.load" in err and "unknown group" not in err
    for module, args in (("workbench.apps.plan_cli", ["plan", "thesis"]),
                         ("workbench.apps.server", ["serve"])):
        with monkeypatch.context() as m:
            m.setitem(sys.modules, module, None)
            assert main(args) == 1
            err = capsys.readouterr().err
            assert module in err and "invalid choice" not in err, err


def test_lqr_baseline_is_the_same_integrator_and_names_its_weights(monkeypatch):
    seen = []
    real = lqr_bench.solve_ivp

    def spy(*args, **kw):
        seen.append(kw)
        return real(*args, **kw)

    monkeypatch.setattr(lqr_bench, "solve_ivp", spy)
    monkeypatch.setattr(lqr_bench, "LQR_SCENARIOS", {
        "quadrotor_appendage": lqr_bench.LQR_SCENARIOS["quadrotor_appendage"]})
    lines = []
    out = lqr_bench.bench_lqr(quick=True, log=lines.append)
    assert seen and all(kw["method"] == "LSODA" and kw["rtol"] == ODE_RTOL
                        and kw["atol"] == ODE_ATOL for kw in seen)
    q, _ = defaults.GUI_LQR_WEIGHTS["quadrotor_appendage"]
    assert lqr_bench.LQR_SCENARIOS["quadrotor_appendage"]["weights"]["Q"] == q
    assert "Q = diag(1, 1, 1, 1, 1, 1, 0.1, 0.1" in lines[0] and "LSODA" in lines[0]
    assert out["lqr_max_diff_vs_solve_ivp.quadrotor_appendage"] < 1e-5  # one trajectory
    assert out["lqr_speedup_vs_solve_ivp.quadrotor_appendage"] > 0


def test_every_lqr_bench_scenario_flies():
    from workbench import Scenario, run

    for name, extra in lqr_bench.LQR_SCENARIOS.items():
        r = run(Scenario.from_dict({"model": name, "duration": 20.0, **extra}))
        assert r.status == "ok", (name, r.reason)  # a figure of a diverged run is no figure


def test_memory_is_read_for_the_server_and_its_workers():
    from workbench.apps.bench.load import ServerProcess

    # A stand-in "server" whose child holds ~100 MiB: the total must include the child.
    code = ("import subprocess, sys, time; "
            "c = subprocess.Popen([sys.executable, '-c', "
            "'b = bytearray(100 * 2**20); import time; time.sleep(60)']); time.sleep(60)")
    proc = subprocess.Popen([sys.executable, "-c", code])
    try:
        server = ServerProcess.__new__(ServerProcess)
        server.proc = proc
        deadline = time.monotonic() + 20
        while time.monotonic() < deadline and server.children_rss_mib() < 90:
            time.sleep(0.1)
        own, total = server.rss_mib(), server.total_rss_mib()
        assert total - own >= 90, (own, total)
    finally:
        for pid in server.descendants():  # the child this test started, by its pid
            with contextlib.suppress(ProcessLookupError):
                os.kill(pid, signal.SIGTERM)
        proc.kill()
        proc.wait(10)


def test_the_fuzz_group_finds_the_fuzz_tests_of_this_checkout():
    from pathlib import Path

    from workbench.apps.bench import fuzz

    here = Path(__file__).resolve().parents[1]
    assert fuzz.ROOT == here
    for name in fuzz.TESTS:
        assert (fuzz.ROOT / name).is_file(), name
