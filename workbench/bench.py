"""``workbench bench``: speed figures, each against a baseline measured in the same run.

Figures are medians of repeated runs (the machines are noisy); every group logs what it
measured and returns flat ``name: number`` pairs for ``--json``.

A figure a group could not measure (NaN, ±inf or None: a latency with no samples, a
baseline whose library is missing) stays in the output as None (JSON null) and is counted
in ``bench_failures``; a figure beyond a promise of the README (:data:`GOALS`) is counted in
``bench_goals_missed``. ``workbench bench`` exits with status 3 when either is non-zero.
"""

from __future__ import annotations

import importlib
import inspect
import math
import statistics
import time
from typing import Callable, Iterable

import numpy as np
from scipy.integrate import solve_ivp

import models
from models.plant import ODE_ATOL, ODE_RTOL

from . import defaults
from .engine import setup
from .scenario import Scenario

Log = Callable[[str], None] | None
Figures = dict[str, float | None]

LQR_SCENARIOS = {
    # The browser's default scenario flown for 20 s on the nonlinear plant: 5° body tilt,
    # unit step in x, the engine's default weights, for Q2 the browser's (GUI_LQR_WEIGHTS:
    # 0.1 on the appendage; with the thesis' zero weights it leaves its model's range, E15).
    # Not 15°: there the bi-rotor's unweighted appendage swings over the top at t ≈ 2 s,
    # and the figure would time a divergence.
    name: {"initial": {"theta1" if name.startswith("birotor") else "theta": 5.0},
           "reference": {"x": 1.0},
           **({"weights": {"Q": defaults.GUI_LQR_WEIGHTS[name][0],
                           "R": defaults.GUI_LQR_WEIGHTS[name][1]}}
              if name in defaults.GUI_LQR_WEIGHTS else {})}
    for name in models.NAMES
}

GROUPS: dict[str, str | Callable[..., Figures]] = {
    # "module:function", imported when the group runs: a module that fails to import fails
    # its group with the real cause instead of disappearing from the list.
    "models": "workbench.bench:bench_models",
    "lqr": "workbench.bench:bench_lqr",
    "mpc": "controllers.mpc_bench:bench_all",
    "planner": "workbench.plan_bench:run",
    "gui": "workbench.gui_bench:run",
    "load": "workbench.load_bench:run",
    "fuzz": "workbench.fuzz_bench:run",
}
"""Benchmark groups by name; each takes ``log`` and ``quick`` keywords."""

GOALS: dict[str, float] = {
    "memory_growth_ratio": 1.10,  # README: server + workers grow ≤ 10 % from 100 to 1000 re-runs
}
"""Upper bounds the README promises; a figure above its bound is a missed goal."""


def _median_time(fn: Callable[[], object], repeats: int) -> float:
    times = []
    for _ in range(repeats):
        start = time.perf_counter()
        fn()
        times.append(time.perf_counter() - start)
    return statistics.median(times)


def _weights_note(extra: dict) -> str:
    w = extra.get("weights")
    if not w:
        return "default weights"
    return "Q = diag(" + ", ".join(f"{v:g}" for v in w["Q"]) + ")"


def bench_lqr(*, quick: bool = False, log: Log = None) -> Figures:
    """Real-time factor of a 20 s LQR run per model, and the same closed loop integrated
    the straightforward way: ``scipy.integrate.solve_ivp`` with the same integrator
    (LSODA) and tolerances (rtol 1e-8, atol 1e-9), sampled at the same times.

    ``lqr_speedup_vs_solve_ivp.<model>`` is therefore the cost of the wrapper (odeint's
    compiled driver, list-based right-hand side, chunked divergence checks) against
    solve_ivp's Python stepping loop, not of a different method;
    ``lqr_max_diff_vs_solve_ivp.<model>`` (largest state difference, SI) shows both
    computed the same trajectory.
    """
    from controllers import simulate

    repeats = 2 if quick else 5
    out: Figures = {}
    duration = 20.0
    for name, extra in LQR_SCENARIOS.items():
        scn = Scenario.from_dict({"model": name, "duration": duration, **extra})
        s = setup(scn)
        ours = _median_time(lambda: simulate(s.plant, s.controller, s.x0, duration), repeats)
        res = simulate(s.plant, s.controller, s.x0, duration)
        f, law, sat = s.model.f, s.controller.law, s.plant.saturate_array

        def baseline():
            return solve_ivp(lambda t, x: f(x, sat(law(x))), (0.0, duration), s.x0,
                             method="LSODA", rtol=ODE_RTOL, atol=ODE_ATOL, t_eval=res.t)

        naive = _median_time(baseline, max(1, repeats // 2))
        ref = baseline()
        ok = res.status == "ok" and ref.success and ref.y.shape[1] == len(res.t)
        diff = float(np.abs(ref.y.T - res.x).max()) if ok else math.nan
        out[f"lqr_rtf.{name}"] = duration / ours if res.status == "ok" else math.nan
        out[f"lqr_run20s_ms.{name}"] = ours * 1e3 if res.status == "ok" else math.nan
        out[f"lqr_speedup_vs_solve_ivp.{name}"] = naive / ours if ok else math.nan
        out[f"lqr_max_diff_vs_solve_ivp.{name}"] = diff
        if log:
            log(f"LQR 20 s on {name:<20} {ours * 1e3:7.1f} ms  real-time factor "
                f"{duration / ours:7.0f}×  (solve_ivp LSODA, same tolerances: "
                f"{naive * 1e3:7.1f} ms, {naive / ours:4.1f}× slower; max difference "
                f"{diff:.1e})  [{_weights_note(extra)}]"
                + ("" if res.status == "ok" else f"  NOT MEASURED: run {res.status}: "
                   f"{res.reason}"))
    return out


def bench_models(*, quick: bool = False, log: Log = None) -> Figures:
    """Cost of one f(x, u) and one exact linearization per model; baseline: a central
    finite-difference Jacobian built from the same f (2(n+k) evaluations)."""
    repeats = 400 if quick else 2000
    out: Figures = {}
    rng = np.random.default_rng(0)
    for name in models.NAMES:
        m = models.get(name)
        x_e, u_e = m.hover()
        x = x_e + 0.05 * rng.standard_normal(m.n_states)
        u = u_e + 0.05 * rng.standard_normal(m.n_inputs)
        t_f = _median_time(lambda: [m.f(x, u) for _ in range(100)], repeats // 100) / 100
        t_j = _median_time(lambda: [m.linearize(x, u) for _ in range(100)], repeats // 100) / 100

        def fd() -> None:
            h = 1e-6
            for i in range(m.n_states):
                e = np.zeros(m.n_states)
                e[i] = h
                m.f(x + e, u) - m.f(x - e, u)
            for j in range(m.n_inputs):
                e = np.zeros(m.n_inputs)
                e[j] = h
                m.f(x, u + e) - m.f(x, u - e)

        t_fd = _median_time(lambda: [fd() for _ in range(10)], max(3, repeats // 400)) / 10
        out[f"f_us.{name}"] = t_f * 1e6
        out[f"linearize_us.{name}"] = t_j * 1e6
        out[f"linearize_speedup_vs_fd.{name}"] = t_fd / t_j
        if log:
            log(f"{name:<20} f {t_f * 1e6:6.1f} µs   exact Jacobians {t_j * 1e6:6.1f} µs   "
                f"(finite differences {t_fd * 1e6:7.1f} µs, {t_fd / t_j:4.1f}× slower)")
    return out


def group(name: str) -> Callable[..., Figures]:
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


def run_bench(*, quick: bool = False, only: Iterable[str] | None = None, log: Log = None
              ) -> Figures:
    """Run the benchmark groups (all, or ``only``) and return every figure by name, plus
    ``bench_failures`` (figures not measured: None) and ``bench_goals_missed``.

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
    out: Figures = {}
    for name, fn in functions.items():
        if log:
            log(f"== {name}")
        figures = fn(log=log, quick=True) if quick else fn(log=log)
        out.update({k: _finite_or_none(v) for k, v in figures.items()})
    failures = sorted(k for k, v in out.items() if v is None)
    missed = sorted(k for k, bound in GOALS.items() if out.get(k) is not None
                    and out[k] > bound)  # type: ignore[operator]
    if log:
        if failures:
            log(f"NOT MEASURED ({len(failures)}): {', '.join(failures)} (null in --json)")
        for k in missed:
            log(f"GOAL MISSED: {k} = {out[k]:.3f} > {GOALS[k]:g}")
    out["bench_failures"] = float(len(failures))
    out["bench_goals_missed"] = float(len(missed))
    return out
