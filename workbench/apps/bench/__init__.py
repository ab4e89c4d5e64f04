"""``workbench bench``: speed figures, each against a baseline measured in the same run.

Measurements are medians of repeated runs (the machines are noisy); every group logs what it
measured and returns flat ``name: number`` pairs for ``--json``.

A figure a group could not measure (NaN, ±inf or None: a latency with no samples, a
baseline whose library is missing) stays in the output as None (JSON null) and is counted
in ``bench_failures``; a figure beyond a promise of the README (:data:`GOALS`) is counted in
``bench_goals_missed``. ``workbench bench`` exits with status 3 when either is non-zero.
A figure whose baseline needs an optional package (:data:`NEEDS`) that is not installed is
named in ``bench_missing_extras`` with the package, its extra and the command that installs
it (:func:`install_command`), and so is it in the log.

The groups live one module each in this package (``dynamics``, ``lqr``, ``mpc``,
``planner``, ``gui``, ``load``, ``classroom``, ``fuzz``, ``batch``, ``realism``, ``export``;
``probe`` is the websocket client the load and classroom groups drive the server with) and
are imported only when they run: nothing outside ``workbench.apps.bench`` imports them.
"""

from __future__ import annotations

import fnmatch
import importlib
import inspect
import math
import os
import platform
import shlex
import statistics
import sys
import time
from pathlib import Path
from typing import Any, Callable, Iterable

import models

Log = Callable[[str], None] | None
Measurements = dict[str, float | None]

GROUPS: dict[str, str | Callable[..., Measurements]] = {
    # "module:function", imported when the group runs: a module that fails to import fails
    # its group with the real cause instead of disappearing from the list.
    "models": "workbench.apps.bench.dynamics:bench_models",
    "lqr": "workbench.apps.bench.lqr:bench_lqr",
    "mpc": "workbench.apps.bench.mpc:bench_all",
    "planner": "workbench.apps.bench.planner:run",
    "gui": "workbench.apps.bench.gui:run",
    "load": "workbench.apps.bench.load:run",
    "classroom": "workbench.apps.bench.classroom:run",
    "fuzz": "workbench.apps.bench.fuzz:run",
    "batch": "workbench.apps.bench.batch:run",
    "realism": "workbench.apps.bench.realism:run",
    "export": "workbench.apps.bench.export:run",
}
"""Benchmark groups by name; each takes ``log`` and ``quick`` keywords."""

GOALS: dict[str, float] = {
    "memory_growth_ratio": 1.10,  # README: server + workers grow ≤ 10 % from 100 to 1000 re-runs
    # issue 20: thirty followers must not slow the presenter's re-runs
    "presenter_latency_ratio.30_vs_0": 1.5,
    # MPC on the large-tilt scenario (θ(0) = 30°, unit step in x): speed with its quality.
    # The step-time goals are ratios within the run (the team's decision, issue 21), so that
    # a slower CPU does not miss a goal that holds: the worst step within a fifth of Ts, the
    # p99 within 5× the median; the median's own figure is kept, without a goal.
    "ampc_step_ms_max.birotor_appendage": 10.0,  # a fifth of Ts = 0.05 s
    "ampc_step_ms_max.quadrotor_appendage": 10.0,
    "ampc_step_p99_over_median.birotor_appendage": 5.0,
    "ampc_step_p99_over_median.quadrotor_appendage": 5.0,
    "ampc_bound_excess_deg.birotor_appendage": 0.5,
    "ampc_bound_excess_deg.quadrotor_appendage": 0.5,
    "ampc_thrust_tv_n.birotor_appendage": 30.0,
    "ampc_thrust_tv_n.quadrotor_appendage": 30.0,
    "ampc_first_move_gap_vs_cvxpy_n.birotor_appendage": 0.1,  # the same QP, solved by cvxpy
    "ampc_first_move_gap_vs_cvxpy_n.quadrotor_appendage": 0.1,
    "nmpc_step_ms_median.birotor_appendage": 5.0,
    "nmpc_cost_gap_vs_ipopt.birotor_appendage": 0.01,
    # Turbulence, a noisy sensor and the EKF over the same A-MPC run plain (issue 19).
    "realism_overhead.ampc.birotor_appendage": 1.5,
    "realism_overhead.ampc.quadrotor_appendage": 1.5,
    # The 3-D planner (issue 12), per shipped 3-D map.
    **{f"planner3d_graph_ms.{name}": 500.0 for name in ("wall_window", "warehouse",
                                                         "pillar_forest")},
}
"""Upper bounds the README promises: a figure above its bound is counted as missed."""

GOALS_AT_LEAST: dict[str, float] = {
    "ampc_speedup_vs_cvxpy_dpp.birotor_appendage": 5.0,  # the same QP, cvxpy with Parameters
    "ampc_speedup_vs_cvxpy_dpp.quadrotor_appendage": 5.0,
    "nmpc_speedup_vs_ipopt.birotor_appendage": 10.0,
    "sweep_speedup.2_vs_1": 1.7,  # the batch runner: 2 processes against 1, same study
    "sweep_dask_vs_local.2": 0.75,  # a LocalCluster of 2 workers against the local pool
    **{f"planner3d_flight_rtf.{name}": 5.0 for name in ("wall_window", "warehouse",
                                                         "pillar_forest")},
    # The exported C step against our Python step of the same scenario, same run (issue 21).
    "export_c_speedup_vs_python.mpc.birotor_appendage": 3.0,
    "export_c_speedup_vs_python.mpc.quadrotor_appendage": 3.0,
    "export_c_speedup_vs_python.ampc.birotor_appendage": 2.0,
    "export_c_speedup_vs_python.ampc.quadrotor_appendage": 2.0,
}
"""Lower bounds: a figure below its bound is counted as missed."""

EXTRAS: dict[str, str] = {"cvxpy": "bench", "casadi": "bench", "distributed": "cluster"}
"""Optional packages some figures' baselines need → the extra of pyproject.toml that
installs each."""

NEEDS: dict[str, str] = {
    # figure (a shell pattern) → the optional package its baseline runs on
    "ampc_speedup_vs_cvxpy_dpp.*": "cvxpy",
    "ampc_speedup_vs_baseline.*": "cvxpy",
    "ampc_first_move_gap_vs_cvxpy_n.*": "cvxpy",
    "nmpc_cost_gap_vs_ipopt.*": "casadi",  # IPOPT through CasADi
    "nmpc_speedup_vs_ipopt.*": "casadi",
    "ipopt_step_ms_median.*": "casadi",
    "sweep_runs_per_s.dask2": "distributed",  # a Dask LocalCluster
    "sweep_dask_vs_local.2": "distributed",
}
"""Measurements that need an optional package (:data:`EXTRAS`): without it they are null."""

ROOT = Path(__file__).resolve().parents[3]
"""The folder holding the ``workbench`` package: a checkout, or site-packages."""


def median_time(fn: Callable[[], object], repeats: int) -> float:
    times = []
    for _ in range(repeats):
        start = time.perf_counter()
        fn()
        times.append(time.perf_counter() - start)
    return statistics.median(times)


def group(name: str) -> Callable[..., Measurements]:
    """The function of benchmark group ``name``.

    Raises
    ------
    ConfigError
        ``bench --only`` for an unknown name.
    RuntimeError
        When the group's module cannot be imported (its cause attached and named).
    """
    if name not in GROUPS:
        raise models.ConfigError("bench --only", f"unknown group {name!r}; groups: "
                                 f"{', '.join(GROUPS)}")
    target = GROUPS[name]
    if callable(target):
        return target
    module, _, attr = target.partition(":")
    try:
        return getattr(importlib.import_module(module), attr)
    except (ImportError, AttributeError) as exc:
        raise RuntimeError(f"bench group {name!r} cannot be loaded from {target}: "
                           f"{type(exc).__name__}: {exc}") from exc


def _finite_or_none(value: object) -> float | None:
    if value is None or isinstance(value, bool):
        return None
    v = float(value)  # type: ignore[arg-type]
    return v if math.isfinite(v) else None


def machine() -> str:
    """The machine the figures were measured on, in one line: the absolute goals (step
    times) depend on the CPU, so a figure is read with it."""
    info: dict[str, str] = {}
    try:  # Linux: the first processor's entries (platform.processor() is often empty)
        with open("/proc/cpuinfo", encoding="utf-8") as fh:
            for line in fh:
                key, _, value = line.partition(":")
                info.setdefault(key.strip(), value.strip())
    except OSError:
        pass
    cpu = info.get("model name") or platform.processor() or platform.machine()
    try:
        mhz = float(info["cpu MHz"])
    except (KeyError, ValueError):
        mhz = None
    load = os.getloadavg()[0] if hasattr(os, "getloadavg") else float("nan")
    import osqp  # the solver behind every MPC figure

    return (f"machine: {cpu}{f' at {mhz:.0f} MHz' if mhz else ''}, {os.cpu_count()} cores, "
            f"load {load:.2f}; Python {platform.python_version()}, OSQP {osqp.__version__}")


def installed(package: str) -> bool:
    """Whether the optional ``package`` can be imported here."""
    try:
        importlib.import_module(package)
    except ImportError:
        return False
    return True


def install_command(extra: str) -> str:
    """The command that installs ``extra`` into the environment this runs in: from a
    checkout (the project's pyproject.toml beside the package) ``<python> -m pip install -e
    '<checkout>[extra]'`` (editable, as scripts/start.sh and scripts/test.sh install it),
    from an installed wheel ``<python> -m pip install 'appendage-workbench[extra]'``."""
    python = shlex.quote(sys.executable)
    pyproject = ROOT / "pyproject.toml"
    try:
        checkout = 'name = "appendage-workbench"' in pyproject.read_text(encoding="utf-8")
    except OSError:
        checkout = False
    target = (f"-e {shlex.quote(f'{ROOT}[{extra}]')}" if checkout
              else shlex.quote(f"appendage-workbench[{extra}]"))
    return f"{python} -m pip install {target}"


def missing_extras(figures: Measurements) -> dict[str, dict[str, str]]:
    """For every figure that was not measured (None) and needs an optional package that is
    not installed (:data:`NEEDS`): ``{figure: {"package", "extra", "install"}}``."""
    out: dict[str, dict[str, str]] = {}
    known: dict[str, bool] = {}
    for name, value in figures.items():
        if value is not None:
            continue
        package = next((p for pattern, p in NEEDS.items() if fnmatch.fnmatchcase(name, pattern)),
                       None)
        if package is None:
            continue
        if package not in known:
            known[package] = installed(package)
        if not known[package]:
            extra = EXTRAS[package]
            out[name] = {"package": package, "extra": extra, "install": install_command(extra)}
    return out


def run_bench(*, quick: bool = False, only: Iterable[str] | None = None, log: Log = None
              ) -> dict[str, Any]:
    """Run the benchmark groups (all, or ``only``) and return every figure by name, plus
    ``bench_failures`` (figures not measured: None), ``bench_goals_missed`` and
    ``bench_missing_extras`` (:func:`missing_extras`: why some of those figures are None).

    Raises
    ------
    ConfigError
        ``bench --only`` for an unknown group; ``bench --quick`` for a group without a
        quick mode (asked for, it is never silently ignored).
    RuntimeError
        A group that cannot be loaded.
    """
    names = list(only) if only else list(GROUPS)
    functions = {name: group(name) for name in names}  # every name checked before any runs
    if quick:
        slow = [n for n, fn in functions.items() if "quick" not in inspect.signature(fn).parameters]
        if slow:
            raise models.ConfigError("bench --quick", f"group {slow[0]!r} has no quick mode; "
                                     "run it without --quick")
    out: Measurements = {}
    if log:
        log(machine())
    for name, fn in functions.items():
        if log:
            log(f"== {name}")
        figures = fn(log=log, quick=True) if quick else fn(log=log)
        out.update({k: _finite_or_none(v) for k, v in figures.items()})
    failures = sorted(k for k, v in out.items() if v is None)
    missed = sorted([f"{k} = {out[k]:.3f} > {bound:g}" for k, bound in GOALS.items()
                     if out.get(k) is not None and out[k] > bound]  # type: ignore[operator]
                    + [f"{k} = {out[k]:.3f} < {bound:g}" for k, bound in GOALS_AT_LEAST.items()
                       if out.get(k) is not None and out[k] < bound])  # type: ignore[operator]
    extras = missing_extras(out)
    if log:
        if failures:
            log(f"NOT MEASURED ({len(failures)}): {', '.join(failures)} (null in --json)")
        for package in sorted({e["package"] for e in extras.values()}):
            names = [k for k, e in extras.items() if e["package"] == package]
            e = extras[names[0]]
            log(f"MISSING EXTRA: {package} (the '{e['extra']}' extra) is not installed, so "
                f"{len(names)} figure{'s' if len(names) > 1 else ''} could not be measured "
                f"({', '.join(names)}); install it with: {e['install']}")
        for line in missed:
            log(f"GOAL MISSED: {line}")
    result: dict[str, Any] = dict(out)
    result["bench_failures"] = float(len(failures))
    result["bench_goals_missed"] = float(len(missed))
    result["bench_missing_extras"] = extras
    return result
