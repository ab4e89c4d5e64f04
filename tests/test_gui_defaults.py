"""Every vehicle × controller the browser offers flies from the browser's defaults: a new
user picks a model and a controller, changes nothing, and gets a run that ends "ok" with
every bounded state and input within its bounds. No viser needed: the settings are the
browser's (the same ``Settings`` the panels write), the run is the engine's."""

from __future__ import annotations

import pytest

import models
from workbench import Scenario, run
from workbench.engine import closed_loop as engine
from workbench.apps.gui.settings import Settings
from workbench.apps.gui.settings.vehicle import CONTROLLER_LABELS

SOFT_TOLERANCE = 1e-3
"""m, rad: how far a state bound may be crossed by solver accuracy (engine.EXCEEDED)."""
HARD_TOLERANCE = 1e-9
"""Hard bounds (input saturation, joint stops) hold to rounding."""
def _cases():
    for model in models.NAMES:
        for controller in CONTROLLER_LABELS.values():
            yield pytest.param(model, controller, id=f"{model}-{controller}")


def picked(model: str, controller: str) -> Settings:
    """The settings after a new browser picks ``model``, then ``controller``."""
    s = Settings()
    s.set_model(model)
    s.set_choice("controller", controller)
    return s


@pytest.mark.parametrize("model,controller", list(_cases()))
def test_every_model_and_controller_flies_from_its_gui_defaults(model, controller):
    s = picked(model, controller)
    other = Settings()  # the other order a user may pick in
    other.set_choice("controller", controller)
    other.set_model(model)
    assert other.scenario == s.scenario
    scn = Scenario.from_dict(s.scenario_copy())
    r = run(scn)
    assert r.status == "ok", r.reason
    m, x = r.model, r.sim.x
    # Every bound of the vehicle's operating envelope (Tables 6.4/6.7: states and inputs,
    # whatever the controller; workbench.engine.operating_bounds) holds: inputs exactly, the
    # states to solver accuracy (the MPC family's state bounds are soft).
    for name, excess in r.violations.items():
        limit = SOFT_TOLERANCE if name in m.state_names else HARD_TOLERANCE
        assert excess <= limit, (name, excess)
    assert not engine.exceeded(r)  # and the GUI message says nothing about bounds

    # Joint stops (constrained LQR turns them on): hard.
    for ia, _, lo, hi, _ in m.joint_stops():
        assert lo - HARD_TOLERANCE <= x[:, ia].min() and x[:, ia].max() <= hi + HARD_TOLERANCE


def test_q2_lqr_defaults_weigh_the_appendage_and_reset_keeps_them():
    s = picked("quadrotor_appendage", "lqr")
    q, r = s.weights()
    names = models.SPECS["quadrotor_appendage"].state_names
    for n in ("phi_a", "theta_a", "phi_a_dot", "theta_a_dot"):
        assert q[names.index(n)] == pytest.approx(0.1), n  # the thesis' 0 drifts (E15)
    assert s.scenario["weights"]["Q"] == q  # what the sliders show is what runs
    s.set_weight("Q", "x", 1.0)
    s.reset_weights()
    assert s.weights() == (q, r)
    s.set_choice("controller", "mpc")  # the MPC family has its own (table) weights
    assert "weights" not in s.scenario
    s.set_choice("controller", "clqr")
    assert s.weights() == (q, r)
    # The thesis' first approach stays the engine's default for a file without [weights].
    bare = run(Scenario.from_dict({"model": "quadrotor_appendage", "initial": {"theta": 5.0},
                                   "reference": {"x": 1.0}}))
    assert bare.status == "diverged" and "theta_a" in bare.reason


def test_the_weights_line_says_where_a_preset_departs_from_the_tables():
    """Under `consistent` the appendage bi-rotor's MPC tuning differs from Table 6.4 in the
    torque's rate weight (thesis-notes R7): the line beside the sliders says so, and stops
    saying so when the scenario sets that weight itself."""
    s = picked("birotor_appendage", "ampc")
    assert s.weights_source() == "thesis MPC tuning (Table 6.4/6.7)"
    s.set_choice("preset", "consistent")
    line = s.weights_source()
    assert "consistent: input_rate_weights = [0.1, 0.1, 0.3]" in line, line
    flown = run(Scenario.from_dict({**s.scenario_copy(), "duration": 0.2}))
    assert flown.solver["input_rate_weights"] == [0.1, 0.1, 0.3]
    s.scenario.setdefault("mpc", {})["input_rate_weights"] = [0.1, 0.1, 0.1]
    assert s.weights_source() == "thesis MPC tuning (Table 6.4/6.7)"
    conventional = picked("birotor", "ampc")
    conventional.set_choice("preset", "consistent")
    assert conventional.weights_source() == "thesis MPC tuning (Table 6.4/6.7)"
