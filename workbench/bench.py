"""``workbench bench``: speed figures, each against a baseline measured in the same run.

Figures are medians of repeated runs (the machines are noisy); every group prints what it
measured and returns flat ``name: number`` pairs for ``--json``.
"""

from __future__ import annotations

import math
import statistics
import time
from typing import Callable, Iterable

import numpy as np
from scipy.integrate import solve_ivp

import models

from .engine import setup
from .scenario import Scenario

Log = Callable[[str], None] | None

LQR_SCENARIOS = {
    # A 20 s closed-loop LQR run on the nonlinear plant: unit step in x from a tilted start.
    "birotor": {"initial": {"theta1": 15.0}, "reference": {"x": 1.0}},
    "birotor_appendage": {"initial": {"theta1": 15.0}, "reference": {"x": 1.0}},
    "quadrotor": {"initial": {"theta": 15.0}, "reference": {"x": 1.0}},
    "quadrotor_appendage": {"initial": {"theta": 15.0}, "reference": {"x": 1.0},
                            "weights": {"Q": [1, 1, 1, 1, 1, 1, .1, .1, 1, 1, 1, 1, 1, 1, .1, .1]}},
}


def _median_time(fn: Callable[[], object], repeats: int) -> float:
    times = []
    for _ in range(repeats):
        start = time.perf_counter()
        fn()
        times.append(time.perf_counter() - start)
    return statistics.median(times)


def bench_lqr(*, repeats: int = 5, log: Log = None) -> dict[str, float]:
    """Real-time factor of a 20 s LQR run per model; baseline: scipy's RK45 ``solve_ivp``
    on the same closed loop (rtol 1e-6), the straightforward way to integrate it."""
    from controllers import simulate

    out: dict[str, float] = {}
    duration = 20.0
    for name, extra in LQR_SCENARIOS.items():
        scn = Scenario.from_dict({"model": name, "duration": duration, **extra})
        s = setup(scn)
        ours = _median_time(lambda: simulate(s.plant, s.controller, s.x0, duration), repeats)
        f, law = s.model.f, s.controller.law
        naive = _median_time(lambda: solve_ivp(lambda t, x: f(x, law(x)), (0, duration), s.x0,
                                               rtol=1e-6, atol=1e-9), max(1, repeats // 2))
        out[f"lqr_rtf.{name}"] = duration / ours
        out[f"lqr_run20s_ms.{name}"] = ours * 1e3
        out[f"lqr_speedup_vs_solve_ivp.{name}"] = naive / ours
        if log:
            log(f"LQR 20 s on {name:<20} {ours * 1e3:7.1f} ms  real-time factor "
                f"{duration / ours:7.0f}×  (solve_ivp RK45: {naive * 1e3:7.1f} ms, "
                f"{naive / ours:4.1f}× slower)")
    return out


def bench_models(*, repeats: int = 2000, log: Log = None) -> dict[str, float]:
    """Cost of one f(x, u) and one exact linearization per model; baseline: a central
    finite-difference Jacobian built from the same f (2(n+k) evaluations)."""
    out: dict[str, float] = {}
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


GROUPS: dict[str, Callable[..., dict[str, float]]] = {
    "models": bench_models,
    "lqr": bench_lqr,
}


def _optional_groups() -> dict[str, Callable[..., dict[str, float]]]:
    """Groups contributed by layers that may not be installed in every checkout."""
    extra: dict[str, Callable[..., dict[str, float]]] = {}
    try:
        from controllers.mpc_bench import bench_all as mpc_bench
    except ImportError:
        pass
    else:
        extra["mpc"] = mpc_bench
    for module, name in (("workbench.plan_bench", "planner"), ("workbench.gui_bench", "gui"),
                         ("workbench.load_bench", "load"), ("workbench.fuzz_bench", "fuzz")):
        try:
            mod = __import__(module, fromlist=["run"])
        except ImportError:
            continue
        extra[name] = mod.run
    return extra


def run_bench(*, quick: bool = False, only: Iterable[str] | None = None, log: Log = None
              ) -> dict[str, float]:
    """Run the benchmark groups (all, or ``only``) and return every figure by name."""
    groups = {**GROUPS, **_optional_groups()}
    names = list(only) if only else list(groups)
    unknown = [n for n in names if n not in groups]
    if unknown:
        raise models.ConfigError("bench --only", f"unknown group {unknown[0]!r}; groups: "
                                 f"{', '.join(groups)}")
    out: dict[str, float] = {}
    for name in names:
        if log:
            log(f"== {name}")
        kwargs = {"log": log}
        if quick:
            kwargs["quick"] = True
        try:
            figures = groups[name](**kwargs)
        except TypeError:
            kwargs.pop("quick", None)
            figures = groups[name](**kwargs)
        out.update({k: float(v) for k, v in figures.items() if v is not None and math.isfinite(v)})
    return out
