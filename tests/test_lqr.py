"""LQR gains and the thesis' LQR tables, computed."""

import numpy as np
import pytest

import models
from controllers import lqr_gain
from models import ConfigError
from workbench import Scenario, run

K_CONV = [[0.7071, 0.7071, -5.3949, 1.1304, 1.4460, -1.3696],
          [-0.7071, 0.7071, 5.3949, -1.1304, 1.4460, 1.3696]]
K_APP = [[0.3501, 0.7071, -1.1010, -0.0678, 0.4403, 1.4460, -0.3393, -0.0479],
         [-0.3501, 0.7071, 1.1010, 0.0678, -0.4403, 1.4460, 0.3393, 0.0479],
         [8.6886, 0, -53.9866, -0.5573, 13.2109, 0, -10.3399, 0.5297]]


def test_printed_gains_6_4_and_6_5_to_four_decimals():
    conv = models.get("birotor", "thesis").design
    K = lqr_gain(*conv.linearize(), np.eye(6), np.eye(2))
    assert np.abs(np.round(K, 4) - K_CONV).max() < 1e-9
    app = models.get("birotor_appendage", "thesis").design
    K = lqr_gain(*app.linearize(), np.diag([1, 1, 1, 0, 1, 1, 1, 0]), np.diag([1, 1, 0.01]))
    assert np.abs(np.round(K, 4) - K_APP).max() < 1e-9


def test_discrete_lqr_is_not_what_the_thesis_printed():
    """E8: the DARE gain at Ts = 0.05 differs (thesis-notes §11.1 gives its first row)."""
    conv = models.get("birotor", "thesis").design
    K = lqr_gain(*conv.linearize(), np.eye(6), np.eye(2), Ts=0.05)
    assert K[0] == pytest.approx([0.5408, 0.6847, -4.3608, 0.8794, 1.4176, -1.1636], abs=1e-4)


ROWS = [  # Table 6.3 rows 1–4: (Q_conv, R_conv, Q_app, R_app, conv (deg, s), app (deg, s))
    ([1, 1, 1, 1, 1, 1], [1, 1], [1, 1, 1, 0, 1, 1, 1, 0], [1, 1, .01], (-6.52, 1.18), (-6.03, 1.04)),  # noqa: E501 (printed table)
    ([1, 1, 1, 1, 1, 1], [10, 10], [1, 1, 1, 0, 1, 1, 1, 0], [10, 10, .01], (-5.38, 1.56), (-6.55, 0.97)),  # noqa: E501 (printed table)
    ([1, 1, 10, 1, 1, 1], [1, 1], [1, 1, 10, 0, 1, 1, 1, 0], [1, 1, .01], (-6.06, 1.21), (-5.51, 1.07)),  # noqa: E501 (printed table)
    ([1, 1, 10, 1, 1, 1], [10, 10], [1, 1, 10, 0, 1, 1, 1, 0], [10, 10, .01], (-5.12, 1.58), (-6.04, 1.01)),  # noqa: E501 (printed table)
]


@pytest.mark.parametrize("row", range(4))
def test_table_6_3_rows_1_to_4(row):
    qc, rc, qa, ra, conv, app = ROWS[row]
    for model, Q, R, (deg, cross) in (("birotor", qc, rc, conv),
                                      ("birotor_appendage", qa, ra, app)):
        r = run(Scenario.from_dict({"model": model, "duration": 20.0, "initial": {"theta1": 5.0},
                                    "reference": {"x": 1.0, "z": 1.0},
                                    "weights": {"Q": Q, "R": R}}))
        m = r.metrics["theta1"]
        assert m["peak_min_deg"] == pytest.approx(deg, abs=0.1), model
        assert m["zero_crossing_last"] == pytest.approx(cross, abs=0.03), model


@pytest.mark.parametrize("weights, field", [
    ({"Q": [1, 1, 1]}, "weights.Q"),
    ({"Q": [1, 1, -1, 1, 1, 1]}, "weights.Q"),
    ({"R": [1, float("inf")]}, "weights.R"),
    ({"R": [1, 0]}, "weights.R"),
    ({"Q": [0, 0, 0, 0, 0, 0]}, "weights"),
])
def test_bad_weights_are_reported(weights, field):
    with pytest.raises(ConfigError) as err:
        run(Scenario.from_dict({"model": "birotor", "weights": weights}))
    assert err.value.field == field


@pytest.mark.parametrize("preset", ["thesis", "consistent"])
@pytest.mark.parametrize("name", models.NAMES)
def test_the_mpc_fallback_gain_is_python_controls_lqr_gain_bit_for_bit(name, preset):
    """care_gain (SciPy, no python-control: the MPC's last resort) gives lqr_gain's numbers
    exactly, for the thesis' LQR weights and for the MPC tables' weights."""
    from controllers.lqr import care_gain
    from controllers.tuning import mpc_tuning
    from workbench.engine.defaults import LQR_WEIGHTS

    design = models.get(name, preset).design
    A, B = design.linearize()
    table = mpc_tuning(name, preset)
    for q, r in (LQR_WEIGHTS[name], (table["output_weights"], table["input_weights"])):
        Q, R = np.diag(np.array(q, float)), np.diag(np.array(r, float))
        K = care_gain(A, B, Q, R)
        assert K.shape == (design.n_inputs, design.n_states)
        assert np.array_equal(K, lqr_gain(A, B, Q, R))


@pytest.mark.parametrize("Q, R, field", [
    (np.zeros((2, 2)), np.eye(1), "weights"),  # the double integrator's modes unseen
    (np.eye(2), np.zeros((1, 1)), "weights.R"),
])
def test_the_mpc_fallback_gain_refuses_what_lqr_gain_refuses(Q, R, field):
    from controllers.lqr import care_gain

    A, B = np.array([[0.0, 1.0], [0.0, 0.0]]), np.array([[0.0], [1.0]])
    for design in (care_gain, lqr_gain):
        with pytest.raises(ConfigError) as err:
            design(A, B, Q, R)
        assert err.value.field == field, design.__name__
