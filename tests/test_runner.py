"""The engine in worker processes (workbench.engine.runner.EnginePool): same results as in
process, cancel and progress across the process boundary, errors re-raised with their
type and field, a dead worker costs one call its speed but not its result."""

from __future__ import annotations

import os
import signal
import threading
import time

import numpy as np
import pytest

from models import ConfigError
from workbench.engine import closed_loop as engine
from workbench.engine.runner import EnginePool
from workbench.engine.scenario import Scenario

LQR = {"model": "birotor_appendage", "controller": "lqr", "duration": 5.0,
       "initial": {"theta1": 5.0}, "reference": {"x": 1.0}}
MPC = {"model": "birotor_appendage", "controller": "mpc", "duration": 2.0,
       "initial": {"theta1": 10.0}, "reference": {"x": 1.0}, "mpc": {"Np": 20, "Nc": 4}}


@pytest.fixture(scope="module")
def pool():
    p = EnginePool(2)
    p.warm()
    yield p
    p.close()


def _same(a: engine.Result, b: engine.Result) -> None:
    assert a.status == b.status and a.reason == b.reason
    np.testing.assert_allclose(a.sim.t, b.sim.t, rtol=0, atol=1e-12)
    np.testing.assert_allclose(a.sim.x, b.sim.x, rtol=0, atol=1e-12)
    np.testing.assert_allclose(a.sim.u, b.sim.u, rtol=0, atol=1e-12)
    # Two processes may differ in a sum's last bits (BLAS threads; SIMD reductions depend
    # on how an array is aligned), amplified a little by the closed loop, never more.
    _close(a.metrics, b.metrics)
    _close(a.summary, b.summary)
    assert a.scenario.to_dict() == b.scenario.to_dict()
    assert (a.gain is None) == (b.gain is None)
    if a.gain is not None:
        np.testing.assert_allclose(a.gain, b.gain, rtol=0, atol=1e-12)
    assert a.model.name == b.model.name and dict(a.model.params) == dict(b.model.params)
    assert dict(a.model.design.params) == dict(b.model.design.params)


def _close(a, b, path: str = "") -> None:
    """Equal keys, equal non-numbers, numbers within 1e-9 relative (nested dicts)."""
    if isinstance(a, dict):
        assert isinstance(b, dict) and a.keys() == b.keys(), path
        for k in a:
            _close(a[k], b[k], f"{path}.{k}")
    elif isinstance(a, float) and isinstance(b, float):
        assert a == pytest.approx(b, rel=1e-9, abs=1e-12, nan_ok=True), path
    else:
        assert a == b, path


@pytest.mark.parametrize("scenario", [LQR, MPC], ids=["lqr", "mpc"])
def test_a_pool_run_equals_the_run_in_this_process(pool, scenario):
    before = pool.remote_runs
    remote = pool.run(dict(scenario))
    here = engine.run(Scenario.from_dict(dict(scenario)))
    assert pool.remote_runs == before + 1, "the run did not go to a worker"
    _same(remote, here)
    ours, theirs = remote.to_dict()["states"], here.to_dict()["states"]
    assert list(ours) == list(theirs)
    for name in ours:
        np.testing.assert_allclose(ours[name], theirs[name], rtol=1e-9, atol=1e-12)
    rows, rows_here = remote.to_csv().splitlines(), here.to_csv().splitlines()
    assert rows[0] == rows_here[0] and len(rows) == len(rows_here)
    np.testing.assert_allclose(np.loadtxt(rows[1:], delimiter=","),
                               np.loadtxt(rows_here[1:], delimiter=","), rtol=1e-8, atol=1e-10)
    if scenario is MPC:
        assert set(remote.solver) == set(here.solver)


def test_workers_are_other_processes_with_one_blas_thread(pool):
    pids = pool.worker_pids()
    assert pids and os.getpid() not in pids
    env = pool._pool().submit(os.getenv, "OPENBLAS_NUM_THREADS").result(30)
    assert env == "1"


def test_cancel_and_progress_cross_the_process_boundary(pool):
    scn = {"model": "quadrotor_appendage", "controller": "ampc_ltv", "duration": 60.0}
    cancel = threading.Event()
    seen: list[float] = []

    def progress(fraction: float) -> None:
        seen.append(fraction)
        if fraction > 0 and not cancel.is_set():
            threading.Timer(0.3, cancel.set).start()

    start = time.perf_counter()
    r = pool.run(scn, cancel=cancel, progress=progress)
    elapsed = time.perf_counter() - start
    assert r.status == "cancelled"
    assert seen and 0 < max(seen) < 1
    assert r.sim.t[-1] < 59.0
    assert pool.fallbacks == 0
    assert elapsed < 30, elapsed  # the first sample of A-MPC (LTV) builds its solver
    # once running, a cancel stops the worker within ~2 s
    cancel2 = threading.Event()
    started = threading.Event()
    out: list[engine.Result] = []
    t = threading.Thread(target=lambda: out.append(pool.run(
        scn, cancel=cancel2, progress=lambda f: f > 0 and started.set())))
    t.start()
    assert started.wait(30)
    t0 = time.perf_counter()
    cancel2.set()
    t.join(10)
    assert not t.is_alive() and out[0].status == "cancelled"
    assert time.perf_counter() - t0 < 2.0


def test_a_config_error_in_the_worker_is_raised_here_with_its_field(pool):
    scn = dict(LQR, limits={"tau_rate_max": 1.0})  # accepted by Scenario, refused by setup
    Scenario.from_dict(dict(scn))
    before = pool.remote_runs
    with pytest.raises(ConfigError) as err:
        pool.run(scn)
    assert pool.remote_runs == before + 1
    assert err.value.field == "limits.tau_rate_max"
    assert "MPC" in err.value.message
    with pytest.raises(ConfigError) as here:
        engine.run(Scenario.from_dict(dict(scn)))
    assert str(err.value) == str(here.value)
    assert "Traceback" in str(err.value.__cause__)  # the worker's traceback


def test_a_killed_worker_costs_the_call_its_speed_not_its_result():
    scn = dict(LQR, duration=600.0)
    with EnginePool(1) as pool:
        pool.warm()
        started = threading.Event()
        out: list[engine.Result] = []
        t = threading.Thread(target=lambda: out.append(pool.run(
            scn, progress=lambda f: f > 0 and started.set())))
        t.start()
        assert started.wait(30), "the run did not start in the worker"
        for pid in pool.worker_pids():
            os.kill(pid, signal.SIGKILL)
        t.join(60)
        assert not t.is_alive() and out and out[0].status == "ok"
        assert out[0].sim.t[-1] == pytest.approx(600.0)
        assert pool.fallbacks == 1 and pool.restarts == 1
        before = pool.remote_runs
        again = pool.run(dict(LQR))  # a fresh pool answers the next call
        assert pool.remote_runs == before + 1 and pool.fallbacks == 1
        _same(again, engine.run(Scenario.from_dict(dict(LQR))))


def test_a_closed_pool_runs_in_this_process():
    pool = EnginePool(1)
    pool.close()
    r = pool.run(dict(LQR))
    assert r.status == "ok" and pool.fallbacks == 1 and pool.remote_runs == 0


def test_other_errors_keep_their_type_and_message():
    from workbench.engine.runner import _pack_error, _unpack_error

    for exc in (ZeroDivisionError("float division by zero"), ImportError("no casadi"),
                KeyError("x")):
        again = _unpack_error(_pack_error(exc))
        assert type(again) is type(exc) and str(again) == str(exc)
