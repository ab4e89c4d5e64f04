"""MPC through the engine: scenario keys, solver record, limits from [limits]."""

import numpy as np
import pytest

from models import ConfigError
from workbench import Scenario, run


def test_mpc_scenario_records_the_solver_and_respects_rate_limits():
    r = run(Scenario.from_dict({
        "model": "birotor_appendage", "controller": "mpc", "plant": "linear", "duration": 3.0,
        "initial": {"theta1": 10.0}, "reference": {"x": 1.0},
        "limits": {"tau_max": 2.0, "tau_rate_max": 4.0}, "mpc": {"Np": 30, "Nc": 5}}))
    assert r.status == "ok"
    d = r.to_dict()
    for key in ("solve_ms_median", "solve_ms_p99", "solve_ms_max", "iterations_median", "failures"):
        assert key in d["solver"]
    tau = r.input("tau")[::5]  # one value per 0.05 s sample
    assert np.abs(tau).max() <= 2.0 + 1e-6
    assert np.abs(np.diff(tau)).max() <= 4.0 * 0.05 + 1e-3


@pytest.mark.slow
def test_ampc_reaches_a_unit_step_from_30_degrees():
    r = run(Scenario.from_dict({"model": "birotor_appendage", "controller": "ampc",
                                "duration": 10.0, "initial": {"theta1": 30.0},
                                "reference": {"x": 1.0}}))
    assert r.status == "ok"
    assert r.state("x")[-1] == pytest.approx(1.0, abs=0.05)


@pytest.mark.parametrize("mpc, field", [({"Np": 0}, "mpc.Np"), ({"Np": 10, "Nc": 20}, "mpc.Nc"),
                                         ({"Np": 10_001}, "mpc.Np"), ({"Nq": 3}, "mpc.Nq")])
def test_bad_horizons_name_the_field(mpc, field):
    with pytest.raises(ConfigError) as err:
        run(Scenario.from_dict({"model": "birotor", "controller": "mpc", "mpc": mpc}))
    assert err.value.field == field


def test_rate_limit_on_a_vehicle_without_appendage_is_an_error():
    with pytest.raises(ConfigError) as err:
        run(Scenario.from_dict({"model": "birotor", "controller": "mpc",
                                "limits": {"tau_rate_max": 1.0}}))
    assert err.value.field == "limits.tau_rate_max"
