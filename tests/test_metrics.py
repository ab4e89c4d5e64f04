"""Metric definitions on signals with known answers."""

import math
from pathlib import Path

import numpy as np
import pytest

from workbench.engine.metrics import crossings, quadratic_cost, step_metrics

T = np.linspace(0, 20, 20001)


def test_first_order_step():
    tau = 0.7
    y = 1 - np.exp(-T / tau)
    m = step_metrics(T, y, 1.0)
    assert m["overshoot_pct"] == 0
    assert m["settling_time"] == pytest.approx(tau * math.log(50), abs=2e-3)
    assert m["steady_state_error_pct"] < 1e-6


def test_second_order_overshoot_formula():
    zeta, wn = 0.4, 3.0
    wd = wn * math.sqrt(1 - zeta**2)
    y = 1 - np.exp(-zeta * wn * T) * (np.cos(wd * T)
                                      + zeta / math.sqrt(1 - zeta**2) * np.sin(wd * T))
    m = step_metrics(T, 2 + 3 * y, 5.0)  # offset start, step of 3
    expected = 100 * math.exp(-zeta * math.pi / math.sqrt(1 - zeta**2))
    assert m["overshoot_pct"] == pytest.approx(expected, abs=1e-3)


def test_regulation_crossings_ignore_ripple():
    y = 5 * np.exp(-T) * np.cos(2 * T) + 1e-9 * np.sin(40 * T)
    m = step_metrics(T, y, 0.0)
    first, last = m["zero_crossing_first"], m["zero_crossing_last"]
    assert first == pytest.approx(math.pi / 4, abs=1e-3)
    assert last < 6.0  # the 1e-9 ripple late in the run does not count


def test_crossings_interpolate():
    assert crossings(np.array([0.0, 1.0]), np.array([-1.0, 3.0])) == [0.25]


def test_quadratic_cost_of_a_constant_error():
    t = np.linspace(0, 2, 201)
    x = np.ones((201, 2))
    u = np.zeros((201, 1))
    total, mean = quadratic_cost(t, x, u, np.zeros(2), np.zeros(1), np.eye(2), np.eye(1))
    assert total == pytest.approx(4.0) and mean == pytest.approx(2.0)


@pytest.mark.parametrize("noise", [0.0, 1e-15, 1e-9])
def test_a_signal_that_never_leaves_the_band_has_no_step_figures(noise):
    # Numerical noise around a state that starts at its set point and stays there (y, φ, ψ
    # of a quadrotor flying an x step): no settling time, overshoot or steady-state error.
    y = noise * np.sin(7 * T) * np.exp(-0.1 * T)
    m = step_metrics(T, y, 0.0)
    for key in ("settling_time", "overshoot_pct", "steady_state_error_pct",
                "zero_crossing_first", "zero_crossing_last"):
        assert m[key] is None, (key, m[key])
    assert m["abs_max"] == pytest.approx(abs(y).max())  # the extremes are still reported


def test_a_real_excursion_from_the_set_point_still_settles():
    # z of a bi-rotor flying an x step: starts at its set point, dips 2 cm, comes back.
    y = -0.02 * T * np.exp(-T)
    m = step_metrics(T, y, 0.0)
    assert m["settling_time"] is not None and 3.0 < m["settling_time"] < 10.0
    assert m["overshoot_pct"] is None and m["steady_state_error_pct"] is None  # no step


def test_q2_lqr_scenario_reports_no_settling_time_for_the_untouched_states():
    from workbench import Scenario, run

    r = run(Scenario.from_file(Path(__file__).resolve().parents[1] / "static" / "scenarios"
                               / "quadrotor_appendage_lqr.toml"))
    assert r.status == "ok"
    for name in ("y", "phi", "psi", "phi_a", "vy", "p", "r", "phi_a_dot"):
        assert np.abs(r.state(name)).max() < 1e-9, name  # x/z/θ only: these stay put
        assert r.metrics[name]["settling_time"] is None, (name, r.metrics[name])
    assert r.metrics["x"]["settling_time"] is not None


def _responses():
    """Normalized step responses (final value 1): settling, overshooting, still ringing at
    the end, creeping, and settled from the first sample."""
    rng = np.random.default_rng(7)
    for _ in range(40):
        zeta, wn = rng.uniform(0.05, 1.5), rng.uniform(0.3, 5.0)
        if zeta < 1:
            wd = wn * math.sqrt(1 - zeta**2)
            y = 1 - np.exp(-zeta * wn * T) * (np.cos(wd * T) + zeta / math.sqrt(1 - zeta**2)
                                              * np.sin(wd * T))
        else:
            y = 1 - (1 + wn * T) * np.exp(-wn * T)
        yield y + rng.normal(0, 1e-3) * np.sin(3 * T)
    yield 1 - np.cos(T)  # never settles
    yield np.where(T > 0, 1.0, 0.0)  # settled at the second sample


def test_overshoot_and_settling_time_are_python_controls_step_info():
    """The step figures are written out (python-control loads matplotlib); they are its
    ``step_info``'s, bit for bit."""
    import control as ct

    compared = 0
    for y in _responses():
        signal = 2 + 3 * y  # towards 5 from y(0) ≈ 2
        m = step_metrics(T, signal, 5.0)
        normalized = (signal - signal[0]) / (5.0 - signal[0])
        if normalized.max() < 0.9:
            continue
        info = ct.step_info(normalized, T, final_output=1.0, SettlingTimeThreshold=0.02)
        assert m["overshoot_pct"] == float(info["Overshoot"])
        settled = info["SettlingTime"]
        assert m["settling_time"] == (None if math.isnan(settled) else settled)
        compared += 1
    assert compared >= 30
