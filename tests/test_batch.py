"""The batch runner (workbench.batch.jobs): its executor factory (local pool, this process, a
Dask scheduler), its job loop (cancel, a worker that dies), and the same rows on a real
Dask ``LocalCluster`` with worker processes as from single runs and the local pool."""

from __future__ import annotations

import os
import socket
import threading
import time

import pytest

from models import ConfigError
from workbench.batch import jobs as batch
from workbench.engine import planning
from workbench.engine import run
from workbench.engine.scenario import Scenario
from workbench.batch.study import Study, run_study

SMALL = {
    "base": {"model": "birotor_appendage", "controller": "lqr", "duration": 4.0,
             "initial": {"theta1": 5.0}, "reference": {"x": 1.0}},
    "grid": {"params.m": [0.5, 0.75], "preset": ["thesis", "consistent"]},
    "study": {"partner": True},
}


def _crash_on_three(n: int) -> int:
    """A job that takes its worker process down on 3 (a segfault, the OOM killer)."""
    if n == 3:
        os._exit(1)
    time.sleep(0.05)
    return n * n


def _slow(n: int) -> int:
    time.sleep(0.3)
    return n


def _free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


# -- the executor factory ------------------------------------------------------------------
def test_the_factory_gives_a_local_pool_of_other_processes_that_run_engine_jobs():
    pool = batch.executor(2)
    try:
        assert pool.kind == "local" and pool.workers == 2
        assert "2 processes" in pool.describe()
        pids = {pool.submit(batch._probe).result(timeout=120)["pid"] for _ in range(4)}
        assert os.getpid() not in pids
        data = Scenario(model="birotor", duration=2.0, initial={"theta1": 5.0}).to_dict()
        remote = pool.submit(batch.run_scenario, data).result(timeout=120)
    finally:
        pool.shutdown()
    local = run(Scenario.from_dict(data)).to_dict()
    assert remote["status"] == local["status"] == "ok"
    assert remote["metrics"] == local["metrics"] and remote["summary"] == local["summary"]
    inline = batch.executor(0)
    try:
        assert inline.kind == "inline"
        assert inline.submit(batch._probe).result()["pid"] == os.getpid()
    finally:
        inline.shutdown()


@pytest.mark.parametrize("processes", [-1, 65, 1.5, True, "2"])
def test_the_factory_refuses_a_pool_size_out_of_range(processes):
    with pytest.raises(ConfigError) as err:
        batch.executor(processes)
    assert err.value.field == "--processes" and "[0, 64]" in err.value.message


def test_the_factory_names_what_is_wrong_with_a_scheduler(monkeypatch):
    with pytest.raises(ConfigError) as err:
        batch.executor(scheduler="127.0.0.1:8786")
    assert err.value.field == "--scheduler" and "tcp://" in err.value.message
    with monkeypatch.context() as m:
        m.setitem(__import__("sys").modules, "distributed", None)  # not installed
        with pytest.raises(ConfigError) as err:
            batch.executor(scheduler="tcp://127.0.0.1:8786")
        assert "cluster" in err.value.message and "pip install" in err.value.message
    monkeypatch.setattr(batch, "CONNECT_TIMEOUT_S", 2.0)
    start = time.monotonic()
    with pytest.raises(ConfigError) as err:
        batch.executor(scheduler=f"tcp://127.0.0.1:{_free_port()}")
    assert err.value.field == "--scheduler" and "cannot reach" in err.value.message
    assert time.monotonic() - start < 30


def test_monte_carlo_executor_runs_a_planner_batch_like_the_in_process_one():
    kw = dict(runs=1, initial_angles_deg=[0.0, 30.0], time_limit=15.0)
    alone = planning.monte_carlo("thesis", **kw)
    pool = batch.monte_carlo_executor(2)
    try:
        pooled = planning.monte_carlo("thesis", processes=2, executor=pool, **kw)
    finally:
        pool.shutdown()
    assert pooled["complete"] and pooled["runs"] == alone["runs"]
    assert pooled["table"] == alone["table"]
    default = batch.monte_carlo_executor()  # plan's --processes 1: this process, as before
    try:
        assert default.kind == "inline"
    finally:
        default.shutdown()


# -- the job loop --------------------------------------------------------------------------
def test_a_job_that_kills_its_worker_is_an_error_and_the_batch_goes_on():
    pool = batch.executor(2)
    try:
        outcomes = {o.key: o for o in batch.run_jobs(_crash_on_three,
                                                     ((n, n) for n in range(8)), pool)}
    finally:
        pool.shutdown()
    assert sorted(outcomes) == list(range(8))
    assert outcomes[3].value is None and "worker process died" in outcomes[3].error
    assert all(outcomes[n].error is None and outcomes[n].value == n * n
               for n in range(8) if n != 3)
    assert pool.restarts >= 1


def test_cancel_stops_submitting_and_ends_without_waiting():
    pool = batch.executor(0)
    cancel = threading.Event()
    seen = []
    start = time.monotonic()
    try:
        for outcome in batch.run_jobs(_slow, ((n, n) for n in range(40)), pool, cancel=cancel,
                                      window=2):
            seen.append(outcome.key)
            cancel.set()
    finally:
        pool.shutdown(wait=True, cancel_futures=True)
    assert 1 <= len(seen) <= 2
    assert time.monotonic() - start < 5  # 40 jobs would take 12 s


def test_progress_has_a_rate_and_an_eta():
    p = batch.Progress.measure(3, 10, time.perf_counter() - 1.5, 3)
    assert p.rate_per_s == pytest.approx(2.0, rel=0.2) and p.eta_s == pytest.approx(3.5, rel=0.2)
    assert p.line().startswith("3/10 points, ") and "ETA 0:0" in p.line()
    assert batch.Progress.measure(0, 10, time.perf_counter(), 0).line() == \
        "0/10 points, —, ETA —"


# -- a real Dask cluster -------------------------------------------------------------------
@pytest.fixture(scope="module")
def cluster():
    import distributed  # in the test extra: a missing one is a broken install, not a skip
    c = distributed.LocalCluster(n_workers=2, threads_per_worker=1, host="127.0.0.1",
                                 # Its HTTP routes on a free loopback port (None: 8787, every
                        # interface, and a warning when another cluster has it).
                        dashboard_address="127.0.0.1:0", processes=True)
    try:
        yield c
    finally:
        c.close()


def test_a_sweep_on_a_dask_cluster_gives_the_rows_of_single_runs(cluster, tmp_path):
    study = Study.from_dict(SMALL)
    pool = batch.executor(scheduler=cluster.scheduler_address)
    try:
        assert pool.kind == "dask" and pool.workers == 2
        pids = {pool.submit(batch._probe).result(timeout=60)["pid"] for _ in range(4)}
        assert os.getpid() not in pids  # worker processes, not this one
        result = run_study(study, out=tmp_path / "dask", pool=pool)
    finally:
        pool.shutdown()
    assert result.complete and len(result.rows) == 4
    local = run_study(study, processes=2)
    by_point = {r["point"]: r for r in local.rows}
    for row in result.rows:
        assert row == by_point[row["point"]]
    point = study.points()[1]
    single = run(Scenario.from_dict(study.scenario(point))).to_dict()
    row = next(r for r in result.rows if r["point"] == study.point_key(point))
    assert row["status"] == single["status"]
    for state, metrics in single["metrics"].items():
        for name, value in metrics.items():
            assert row[f"{state}.{name}"] == value, (state, name)
    for key, value in single["summary"].items():
        assert row[f"summary.{key}"] == value, key


def test_a_monte_carlo_batch_on_a_dask_cluster_matches_the_local_run(cluster):
    kw = dict(runs=2, initial_angles_deg=[15.0], time_limit=15.0)
    pool = batch.monte_carlo_executor(1, cluster.scheduler_address)
    try:
        on_dask = planning.monte_carlo("thesis", executor=pool, **kw)
    finally:
        pool.shutdown()
    alone = planning.monte_carlo("thesis", **kw)
    assert on_dask["complete"] and on_dask["runs"] == alone["runs"]


def test_a_cluster_that_goes_away_stops_the_sweep_and_keeps_its_rows(tmp_path):
    import distributed  # in the test extra: a missing one is a broken install, not a skip
    doomed = distributed.LocalCluster(n_workers=1, threads_per_worker=1, host="127.0.0.1",
                                      # Its HTTP routes on a free loopback port (None: 8787, every
                        # interface, and a warning when another cluster has it).
                        dashboard_address="127.0.0.1:0", processes=True)
    study = Study.from_dict({**SMALL, "grid": {"initial.theta1": [1.0, 2.0, 3.0, 4.0, 5.0,
                                                                  6.0, 7.0, 8.0]}})
    pool = batch.executor(scheduler=doomed.scheduler_address)
    closing = []

    def on_row(row):
        if not closing:  # the user's cluster stops after the first row
            closing.append(threading.Thread(target=doomed.close))
            closing[0].start()

    try:
        with pytest.raises(batch.BatchLost, match="scheduler"):
            run_study(study, out=tmp_path, pool=pool, on_row=on_row)
    finally:
        pool.shutdown(wait=False)
        for t in closing:
            t.join(30)
    from workbench.batch.study import ResultStore

    kept = ResultStore.read_rows(tmp_path)
    assert 1 <= len(kept) < 8 and all(r["status"] == "ok" for r in kept)
