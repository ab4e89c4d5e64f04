"""Every vehicle × controller the browser offers flies from the browser's defaults: a new
user picks a model and a controller, changes nothing, and gets a run that ends "ok" with
every bounded state and input within its bounds. No viser needed: the settings are the
browser's (the same ``Settings`` the panels write), the run is the engine's."""

from __future__ import annotations

import numpy as np
import pytest

import models
from controllers.mpc import THESIS_MPC
from workbench import Scenario, run, setup
from workbench.gui.settings import CONTROLLER_LABELS, Settings

LQR_FAMILY = ("lqr", "clqr")
SOFT_TOLERANCE = 1e-3
"""m, rad: how far a soft state bound (the MPC family's) may be crossed by solver accuracy."""
HARD_TOLERANCE = 1e-9
"""Hard bounds (input saturation, joint stops) hold to rounding."""
MPC_DEFAULTS_ISSUE = "MPC defaults being fixed under issue 14"
BROKEN_MPC_DEFAULTS = {
    # Measured on this branch: the appendage swings past its Table 6.4 bound θ2 ≤ 150°
    # (by 1.8°, 1.4° and 5.0°), and Q2's A-MPC (LTV) takes z 2 cm past its bound z ≥ 0.
    ("birotor_appendage", "mpc"), ("birotor_appendage", "ampc"),
    ("birotor_appendage", "ampc_ltv"), ("quadrotor_appendage", "ampc_ltv"),
}


def _cases():
    for model in models.NAMES:
        for controller in CONTROLLER_LABELS.values():
            marks = ([pytest.mark.xfail(strict=True, reason=MPC_DEFAULTS_ISSUE)]
                     if (model, controller) in BROKEN_MPC_DEFAULTS else [])
            yield pytest.param(model, controller, marks=marks, id=f"{model}-{controller}")


def picked(model: str, controller: str) -> Settings:
    """The settings after a new browser picks ``model``, then ``controller``."""
    s = Settings()
    s.set_model(model)
    s.set_choice("controller", controller)
    return s


def _excess(values: np.ndarray, lo: np.ndarray, hi: np.ndarray) -> np.ndarray:
    """How far each column of ``values`` (m, k) goes beyond [lo, hi] (0 within)."""
    with np.errstate(invalid="ignore"):
        return np.maximum(np.nan_to_num(np.max(lo - values, axis=0), nan=0.0),
                          np.nan_to_num(np.max(values - hi, axis=0), nan=0.0)).clip(min=0.0)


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
    m, x, u = r.model, r.sim.x, r.sim.u

    # Inputs: the bounds the plant was told to hold (Tables 6.4/6.7 for clqr and MPC).
    plant = setup(scn).plant
    over = _excess(u, np.array(plant.lower), np.array(plant.upper))
    assert over.max() <= HARD_TOLERANCE, dict(zip(m.input_names, over))
    if controller != "lqr":
        assert np.all(np.isfinite(plant.lower[:len(m.spec.rotor_inputs)]))  # bounded at all

    # Joint stops (constrained LQR turns them on): hard.
    for ia, _, lo, hi, _ in m.joint_stops():
        assert lo - HARD_TOLERANCE <= x[:, ia].min() and x[:, ia].max() <= hi + HARD_TOLERANCE

    # The MPC family's state bounds (Tables 6.4/6.7): soft, so within solver accuracy.
    if controller not in LQR_FAMILY:
        table = THESIS_MPC[model]
        over = _excess(x, np.array(table["y_min"]), np.array(table["y_max"]))
        bad = {n: round(float(v), 4) for n, v in zip(m.state_names, over) if v > SOFT_TOLERANCE}
        assert not bad, f"beyond the state bounds (SI): {bad}"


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
