"""Numerical faults, end to end (hardening issue): an MPC made infeasible on purpose, a
plant that diverges, OSQP stopped by its iteration limit. Each surfaces in the result JSON
with its reason, and the run stops or falls back as documented (README "MPC and adaptive
MPC"; controllers/mpc.py): a failed step falls back to the previous plan, then to a
saturated LQR; hard state bounds that cannot be met are softened and counted; a diverging
plant ends the run early with status "diverged" and why.

(The controller-level fallbacks are tested in tests/test_mpc.py; here the scenario file /
``workbench run --json`` / Result.to_json path.)
"""

import json
import math
import subprocess
import sys
from pathlib import Path

import pytest

from workbench import Scenario, run

ROOT = Path(__file__).resolve().parents[1]
BA = "birotor_appendage"


def result_json(data: dict) -> dict:
    """The engine's result as the JSON a user gets (allow_nan=False: strict JSON)."""
    return json.loads(run(Scenario.from_dict(data)).to_json())


def cli_json(tmp_path: Path, toml: str) -> tuple[int, dict, str]:
    f = tmp_path / "fault.toml"
    f.write_text(toml)
    p = subprocess.run([sys.executable, "-m", "workbench", "run", str(f), "--json"], cwd=ROOT,
                       capture_output=True, text=True, timeout=300,
                       env={"MPLBACKEND": "Agg", "PATH": "/usr/bin:/bin",
                            "PYTHONPATH": str(ROOT)})
    return p.returncode, (json.loads(p.stdout) if p.stdout.strip() else {}), p.stderr


def _steps(r: dict) -> int:
    return round(r["summary"]["duration_simulated_s"] / r["scenario"]["sample_time"])


# -- (a) infeasible on purpose ----------------------------------------------------------------
def test_infeasible_input_bounds_fall_back_to_lqr_and_say_why():
    # τ ∈ [0.5, 5] N·m with |Δτ| ≤ 1 N·m/s · Ts: from the trim τ = 0 the first QP cannot
    # reach the bound (primal infeasible) and there is no state bound to soften. (A lower
    # bound of 1 N·m would be beyond the appendage's gravity moment at its 150° bound, m g l
    # sin 60° = 0.96 N·m: the appendage would have no equilibrium inside its range.)
    r = result_json({"model": BA, "controller": "mpc", "duration": 2.0,
                     "limits": {"tau": [0.5, 5.0], "tau_rate_max": 1.0}})
    s = r["solver"]
    assert s["failures"] >= 1
    assert s["failure_reasons"].get("primal infeasible", 0) >= 1
    assert sum(s["failure_reasons"].values()) == s["failures"]
    assert sum(s["fallbacks"].values()) == s["failures"]
    assert s["fallbacks"]["lqr"] >= 1  # no plan yet: the saturated LQR
    # The run goes on to the end, within the bounds, and says it is fine.
    assert r["status"] == "ok" and r["reason"] == ""
    assert s["steps"] == 40 and r["summary"]["duration_simulated_s"] == pytest.approx(2.0)
    tau = r["inputs"]["tau"]
    assert min(tau[1:]) >= 0.5 - 1e-9 and max(tau) <= 5.0 + 1e-9


@pytest.mark.slow
def test_hard_state_bound_violated_at_start_is_softened_and_reported():
    # x(0) = 30.5 m beyond the hard bound x ≤ 30 m (Table 6.4; soft = "none"): infeasible as
    # posed, so each such step is solved again with the bound softened (thesis-notes §14.4).
    r = result_json({"model": BA, "controller": "mpc", "duration": 2.0,
                     "mpc": {"soft": "none"}, "initial": {"x": 30.5},
                     "reference": {"x": 29.0}})
    s = r["solver"]
    assert s["softened"] >= 1 and s["failures"] == 0
    assert s["soft_violation"]["x"] > 0.1 and s["soft_violation_max"] >= s["soft_violation"]["x"]
    assert r["status"] == "ok" and s["steps"] == 40


# -- (b) a diverging plant -----------------------------------------------------------------
DIVERGING = """model = "birotor_appendage"
duration = 20.0
[initial]
theta1 = 5
[reference]
x = 1
z = 1
[weights]
Q = [10, 1, 10, 0, 1, 1, 1, 0]
R = [1, 1, 0.01]
"""


@pytest.mark.slow
def test_diverging_plant_stops_the_run_with_status_and_reason(tmp_path):
    code, r, err = cli_json(tmp_path, DIVERGING)
    assert code == 3, err  # the CLI's exit status for a run that did not end "ok"
    assert "Traceback" not in err
    assert r["status"] == "diverged"
    assert r["reason"].startswith("t = ") and "theta2" in r["reason"]
    t_end = r["summary"]["duration_simulated_s"]
    assert t_end < 20.0 and r["t"][-1] == pytest.approx(t_end)
    assert len(r["t"]) == len(r["states"]["theta2"]) < 2001  # stopped early
    assert all(v is not None and math.isfinite(v) for v in r["states"]["theta2"])


def test_diverging_mpc_run_keeps_its_solver_record():
    r = result_json({"model": BA, "controller": "mpc", "duration": 2.0,
                     "mpc": {"soft": "none"}, "initial": {"theta1": 59, "theta1_dot": 2000}})
    assert r["status"] == "diverged" and "theta1" in r["reason"]
    assert r["summary"]["duration_simulated_s"] < 2.0
    assert r["solver"]["steps"] >= 1 and r["solver"]["softened"] >= 1


def test_initial_state_at_a_singularity_fails_at_once():
    r = result_json({"model": "quadrotor_appendage", "initial": {"phi_a": 90}})
    assert r["status"] == "failed" and r["reason"].startswith("initial state: phi_a")
    assert len(r["t"]) == 1


# -- (c) OSQP's iteration limit ----------------------------------------------------------------
@pytest.mark.slow
def test_iteration_limit_is_reported_and_the_previous_plan_used(tmp_path):
    code, r, err = cli_json(tmp_path, 'model = "birotor_appendage"\ncontroller = "mpc"\n'
                            "duration = 2.0\n[mpc]\nmax_iter = 3\n")
    assert code == 0, err
    s = r["solver"]
    assert r["scenario"]["mpc"] == {"max_iter": 3}
    assert s["failure_reasons"].get("maximum iterations reached", 0) >= 1
    assert s["failures"] == sum(s["failure_reasons"].values())
    assert s["fallbacks"]["previous_plan"] >= 1  # a plan exists after the (cold) first step
    assert sum(s["fallbacks"].values()) == s["failures"]
    assert s["iterations_median"] <= 3
    assert r["status"] == "ok" and s["steps"] == 40  # falls back, does not stop


def test_iteration_limit_is_checked():
    from models import ConfigError

    for bad in (0, -1, 10**9, 2.5, True, "100"):
        with pytest.raises(ConfigError) as err:
            Scenario.from_dict({"model": BA, "controller": "mpc", "mpc": {"max_iter": bad}})
        assert err.value.field == "mpc.max_iter" and "[1, 100000]" in err.value.message
