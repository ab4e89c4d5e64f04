"""``workbench bench`` group "models": one f(x, u) and one exact linearization per vehicle,
against finite differences of the same f."""

from __future__ import annotations

import numpy as np

import models

from . import Measurements, Log, median_time

def bench_models(*, quick: bool = False, log: Log = None) -> Measurements:
    """Cost of one f(x, u) and one exact linearization per model; baseline: a central
    finite-difference Jacobian built from the same f (2(n+k) evaluations)."""
    repeats = 400 if quick else 2000
    out: Measurements = {}
    rng = np.random.default_rng(0)
    for name in models.NAMES:
        m = models.get(name)
        x_e, u_e = m.hover()
        x = x_e + 0.05 * rng.standard_normal(m.n_states)
        u = u_e + 0.05 * rng.standard_normal(m.n_inputs)
        t_f = median_time(lambda: [m.f(x, u) for _ in range(100)], repeats // 100) / 100
        t_j = median_time(lambda: [m.linearize(x, u) for _ in range(100)], repeats // 100) / 100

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

        t_fd = median_time(lambda: [fd() for _ in range(10)], max(3, repeats // 400)) / 10
        out[f"f_us.{name}"] = t_f * 1e6
        out[f"linearize_us.{name}"] = t_j * 1e6
        out[f"linearize_speedup_vs_fd.{name}"] = t_fd / t_j
        if log:
            log(f"{name:<20} f {t_f * 1e6:6.1f} µs   exact Jacobians {t_j * 1e6:6.1f} µs   "
                f"(finite differences {t_fd * 1e6:7.1f} µs, {t_fd / t_j:4.1f}× slower)")
    return out


