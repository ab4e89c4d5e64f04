"""The world of issue 19 through the engine: disturbances, noisy sensors and estimators, a plant
that differs from the design model, and references that move — scenario keys (checked, every
bad input one line naming its field through ``workbench run``), the engine's wiring, the
result's keys and their JSON round trip, the metrics' definitions, the shipped trajectories."""

from __future__ import annotations

import json
import math

import numpy as np
import pytest

import models
from controllers import lqr_gain
from controllers.reference import Reference
from controllers.sensor import SENSOR_SAMPLE_TIME
from models import ConfigError, Disturbance, TS
from workbench import Scenario, run, setup
from workbench.apps import cli
from workbench.batch.study import summary_keys
from workbench.engine import closed_loop as engine, defaults, metrics, references, results
from workbench.engine.scenario import partner_of, transfer

GUST = {"kind": "gust", "axis": "x", "start": 0.5, "duration": 0.4, "magnitude": 2.0}
NOISE = {"x": 0.01, "z": 0.01, "theta1": 0.5, "seed": 4}


def _write(tmp_path, text: str):
    path = tmp_path / "s.toml"
    path.write_text(text)
    return path


# -- bad input, through `workbench run` ------------------------------------------------------
P2 = 'model = "birotor_appendage"\nduration = 1.0\n'
BAD = {
    "unknown kind": (P2 + '[[disturbances]]\nkind = "gust"\naxis = "x"\nstart = 1.0\n'
                     'duration = 0.5\nmagnitude = 1.0\n[[disturbances]]\nkind = "breeze"\n'
                     'axis = "x"\nstart = 1.0\nmagnitude = 1.0\n', "disturbances[1].kind"),
    "unknown axis": (P2 + '[[disturbances]]\nkind = "impulse"\naxis = "x"\nstart = 1.0\n'
                     'magnitude = 0.1\n[[disturbances]]\nkind = "step"\naxis = "roll"\n'
                     'start = 1.0\nmagnitude = 1.0\n', "disturbances[1].axis"),
    "negative duration": (P2 + '[[disturbances]]\nkind = "gust"\naxis = "z"\nstart = 1.0\n'
                          'duration = -0.5\nmagnitude = 1.0\n', "disturbances[0].duration"),
    "negative RMS": (P2 + '[[disturbances]]\nkind = "turbulence"\naxis = "x"\nstart = 0.0\n'
                     'duration = 1.0\nmagnitude = -0.3\ncorrelation_time = 0.3\n',
                     "disturbances[0].magnitude"),
    "negative start": (P2 + '[[disturbances]]\nkind = "impulse"\naxis = "pitch"\n'
                       'start = -1.0\nmagnitude = 0.1\n', "disturbances[0].start"),
    "impulse with a duration": (P2 + '[[disturbances]]\nkind = "impulse"\naxis = "x"\n'
                                'start = 1.0\nduration = 1.0\nmagnitude = 0.1\n',
                                "disturbances[0].duration"),
    "not a list of tables": (P2 + 'disturbances = 3\n', "disturbances"),
    "times not increasing": (P2 + '[reference]\nz = { t = [0, 2, 2, 4], value = [0, 1, 1, 0] }\n',
                             "reference.z.t"),
    "table lengths differ": (P2 + '[reference]\nz = { t = [0, 2, 4], value = [0, 1] }\n',
                             "reference.z.value"),
    "table key typo": (P2 + '[reference]\nz = { t = [0, 2], values = [0, 1] }\n',
                       "reference.z.values"),
    "reference state typo": (P2 + '[reference]\nthta1 = 5\n', "reference.thta1"),
    "noise on a state the model lacks": ('model = "birotor"\n[noise]\ntheta2 = 0.5\n',
                                         "noise.theta2"),
    "negative noise": (P2 + '[noise]\nx = -0.01\n', "noise.x"),
    "noise seed": (P2 + '[noise]\nx = 0.01\nseed = -1\n', "noise.seed"),
    "unknown estimator": (P2 + '[estimator]\nkind = "particle"\n', "estimator.kind"),
    "estimator key typo": (P2 + '[estimator]\nkind = "ekf"\nmeasurd = ["x"]\n',
                           "estimator.measurd"),
    "unobservable measured set": (P2 + '[estimator]\nkind = "kalman"\n'
                                  'measured = ["x_dot", "z_dot", "theta1_dot", "theta2_dot"]\n',
                                  "estimator.measured"),
    "raw reading of a subset": (P2 + '[estimator]\nmeasured = ["x", "z"]\n',
                                "estimator.measured"),
    "process noise on a position": (P2 + '[estimator]\nkind = "ekf"\n'
                                    'process_noise = { x = 1.0 }\n',
                                    "estimator.process_noise.x"),
    "missing trajectory file": (P2 + '[reference]\ntrajectory = "no/such/path.csv"\n',
                                "reference.trajectory"),
    "unknown shipped trajectory": (P2 + '[reference]\ntrajectory = "figure9"\n',
                                   "reference.trajectory"),
    "unknown plant parameter": (P2 + '[plant_params]\nmass = 2.0\n', "plant_params.mass"),
    "plant parameter out of range": (P2 + '[plant_params]\nm = -1.0\n', "plant_params.m"),
    "design parameter in plant_params": ('model = "birotor"\n[plant_params]\ndesign_M = 2.0\n',
                                         "plant_params.design_M"),
    "preview not a bool": (P2 + 'controller = "ampc"\n[mpc]\npreview = "yes"\n', "mpc.preview"),
}


@pytest.mark.parametrize("case", sorted(BAD))
def test_bad_input_is_one_line_naming_the_field(case, tmp_path, capsys):
    text, field = BAD[case]
    code = cli.main(["run", str(_write(tmp_path, text))])
    err = capsys.readouterr().err.strip().splitlines()
    assert code == 2, err
    assert len(err) == 1 and err[0].startswith(f"error: {field}: "), err


def test_a_bad_event_is_named_by_the_real_command_line(tmp_path):
    import subprocess
    import sys
    from pathlib import Path

    root = Path(__file__).resolve().parents[1]
    p = subprocess.run([sys.executable, "-m", "workbench", "run",
                        str(_write(tmp_path, BAD["unknown axis"][0]))], cwd=root,
                       capture_output=True, text=True, timeout=300,
                       env={"MPLBACKEND": "Agg", "PATH": "/usr/bin:/bin",
                            "PYTHONPATH": str(root)})
    assert p.returncode == 2 and p.stderr.startswith("error: disturbances[1].axis: "), p.stderr
    assert "did you mean" not in p.stderr or "roll" not in p.stderr.split("did you mean")[1]
    assert "pitch (torque)" in p.stderr  # the allowed axes, with what each carries


def test_a_bad_trajectory_file_names_the_row_and_column(tmp_path):
    bad = tmp_path / "bad.csv"
    bad.write_text("t,x,theta1\n0,0,0\n1,0.5,oops\n")
    with pytest.raises(ConfigError) as exc:
        Scenario.from_dict({"model": "birotor", "reference": {"trajectory": str(bad)}})
    assert exc.value.field == "reference.trajectory"
    assert "row 3, column theta1" in exc.value.message
    bad.write_text("t,x,hight\n0,0,0\n1,1,1\n")
    with pytest.raises(ConfigError) as exc:
        Scenario.from_dict({"model": "birotor", "reference": {"trajectory": str(bad)}})
    assert exc.value.field == "reference.trajectory.hight"
    bad.write_text("t,phi_a\n0,0\n1,1\n")  # only a state another vehicle has
    with pytest.raises(ConfigError) as exc:
        Scenario.from_dict({"model": "birotor", "reference": {"trajectory": str(bad)}})
    assert exc.value.field == "reference.trajectory" and "names none" in exc.value.message


# -- the scenario file round trip, and the partner ------------------------------------------
FULL = {
    "model": "birotor_appendage", "controller": "ampc", "duration": 2.0,
    "disturbances": [GUST, {"kind": "turbulence", "axis": "pitch", "start": 0.0,
                            "duration": 2.0, "magnitude": 0.05, "correlation_time": 0.2}],
    "noise": {**NOISE, "theta2": 1.0},
    "estimator": {"kind": "ekf", "measured": ["x", "z", "theta1", "theta2"],
                  "process_noise": {"theta2_dot": 200.0, "x_dot": 0.4}},
    "plant_params": {"m": 0.7},
    "reference": {"x": 1, "z": {"t": [0, 1, 2], "value": [0, 0.5, 0.5]},
                  "theta1": {"t": [0, 2], "value": [0, 2]}},
    "mpc": {"preview": False},
}


def test_every_new_key_round_trips_through_the_file_and_json():
    scn = Scenario.from_dict(FULL)
    data = scn.to_dict()
    assert data["disturbances"][1]["seed"] == 1  # turbulence's default seed, written out
    assert data["reference"]["x"] == 1.0 and data["reference"]["z"]["t"] == [0.0, 1.0, 2.0]
    assert Scenario.from_text(scn.to_toml()).to_dict() == data
    assert "[[disturbances]]" in scn.to_toml() and "process_noise = { " in scn.to_toml()
    assert Scenario.from_text(json.dumps(data), json_format=True).to_dict() == data


def test_the_partner_meets_the_same_world_on_the_states_it_has():
    data = {**FULL, "reference": {**FULL["reference"], "theta2": 95.0},
            "plant_params": {"m": 0.7, "M": 1.6}}
    partner = partner_of(data)
    assert partner["model"] == "birotor"
    assert partner["disturbances"] == Scenario.from_dict(FULL).to_dict()["disturbances"]
    assert partner["noise"] == NOISE  # theta2 dropped, the seed kept
    assert partner["estimator"] == {"kind": "ekf", "measured": ["x", "z", "theta1"],
                                    "process_noise": {"x_dot": 0.4}}
    assert partner["plant_params"] == {"M": 1.6}  # the appendage's m is not the partner's
    assert "theta2" not in partner["reference"] and partner["reference"]["z"]["t"] == [0, 1, 2]
    assert partner["mpc"] == {"preview": False}
    # A 3-D vehicle keeps the planar events on the axes it has (by name), the trajectory too.
    moved = transfer({**FULL, "reference": {"trajectory": "figure8"}}, "quadrotor")
    assert [e["axis"] for e in moved["disturbances"]] == ["x", "pitch"]
    assert moved["reference"] == {"trajectory": "figure8"}
    planar = transfer({"model": "quadrotor", "disturbances": [
        {**GUST, "axis": "y"}, {**GUST, "axis": "z"}]}, "birotor")
    assert [e["axis"] for e in planar["disturbances"]] == ["z"]


# -- the engine's wiring ---------------------------------------------------------------------
def test_plant_params_change_the_plant_only():
    """The gain and the QP are designed on the nominal model; the flight differs."""
    base = {"model": "birotor_appendage", "duration": 3.0, "initial": {"theta1": 5.0},
            "reference": {"x": 1.0}}
    for controller in ("lqr", "ampc"):
        nominal = setup(Scenario.from_dict({**base, "controller": controller}))
        wrong = setup(Scenario.from_dict({**base, "controller": controller,
                                          "plant_params": {"m": 0.8, "M": 1.8}}))
        assert wrong.model.params == nominal.model.params
        assert wrong.plant.model.params["m"] == 0.8 and wrong.plant.model.params["M"] == 1.8
        assert nominal.plant.model is nominal.model
        np.testing.assert_array_equal(wrong.u_e, nominal.u_e)  # the trim it believes in
        if controller == "lqr":
            np.testing.assert_array_equal(wrong.gain, nominal.gain)
        else:
            a, b = nominal.controller.qp.matrices(), wrong.controller.qp.matrices()
            for m_a, m_b in zip(a, b):
                m_a = m_a.toarray() if hasattr(m_a, "toarray") else m_a
                m_b = m_b.toarray() if hasattr(m_b, "toarray") else m_b
                np.testing.assert_array_equal(m_a, m_b)
        r_nom = run(nominal.scenario)
        r_wrong = run(wrong.scenario)
        assert r_nom.status == r_wrong.status == "ok"
        # heavier than the trim holds: it sinks before the loop catches it
        assert r_wrong.state("z").min() < r_nom.state("z").min() - 0.01
        d = r_wrong.to_dict()
        assert d["params"]["m"] == 0.8
        assert d["design_params"]["m"] == nominal.model.params["m"] != 0.8


def test_a_sensed_lqr_is_sampled_with_the_discrete_gain_and_the_browser_weights():
    for name in ("birotor_appendage", "quadrotor_appendage", "birotor"):
        s = setup(Scenario.from_dict({"model": name, "noise": {"x": 0.01}}))
        assert s.controller.sample_time == SENSOR_SAMPLE_TIME == TS
        q, r = defaults.weights(name, "lqr", browser=True)
        np.testing.assert_array_equal(np.diag(s.Q), q)
        A, B = s.model.design.linearize()
        np.testing.assert_allclose(s.gain, lqr_gain(A, B, np.diag(q), np.diag(r), Ts=TS),
                                   rtol=1e-12)
        assert s.estimator is not None and s.estimator.sensor.std[0] == 0.01
    # Given weights are the user's, and a given sample time keeps the thesis' design.
    s = setup(Scenario.from_dict({"model": "birotor", "noise": {"x": 0.01},
                                  "weights": {"Q": [2] * 6}, "sample_time": 0.02}))
    assert s.controller.sample_time == 0.02 and s.Q[0, 0] == 2.0
    A, B = s.model.design.linearize()
    np.testing.assert_allclose(s.gain, lqr_gain(A, B, s.Q, s.R), rtol=1e-12)
    plain = setup(Scenario.from_dict({"model": "birotor_appendage"}))
    assert plain.controller.sample_time is None and plain.estimator is None


@pytest.mark.parametrize("name", ["birotor_appendage", "quadrotor_appendage"])
def test_why_the_first_approach_weights_do_not_fly_sampled(name):
    """thesis-notes R15, on the linear closed loop (no integrator, no nonlinearity): sampled
    at TS, the discrete-Riccati gain of the first-approach weights (appendage unweighted, τ
    cheap) moves the body by swinging the unweighted appendage far — over 60° for a 1 m step
    (P2 65°, Q2 192°) — which the nonlinear plant cannot follow; the browser's weights keep it
    within 20°."""
    from controllers import LQR, simulate
    from models.plant import Plant

    m = models.get(name)  # thesis preset
    x_e, u_e = m.hover()
    ref = x_e.copy()
    ref[0] = 1.0
    app = m.state_index("theta2" if m.spec.planar else "theta_a")
    swing = {}
    for browser in (False, True):
        q, r = defaults.weights(name, "lqr", browser=browser)
        K = lqr_gain(*m.design.linearize(), np.diag(q), np.diag(r), Ts=TS)
        res = simulate(Plant(m, "linear"), LQR(K, ref, u_e, sample_time=TS), x_e, 8.0)
        assert res.status == "ok"
        swing[browser] = math.degrees(np.abs(res.x[:, app] - x_e[app]).max())
    assert swing[False] > 60.0 and swing[True] < 20.0, swing


def test_a_sensed_run_records_what_the_controller_saw():
    base = {"model": "birotor_appendage", "duration": 2.0, "initial": {"theta1": 5.0},
            "noise": NOISE}
    raw = run(Scenario.from_dict(base))
    kf = run(Scenario.from_dict({**base, "estimator": {"kind": "kalman",
                                                      "measured": ["x", "z", "theta1",
                                                                   "theta2"]}}))
    for r in (raw, kf):
        assert r.status == "ok", r.reason
    d_raw, d_kf = raw.to_dict(), kf.to_dict()
    assert "estimate" not in d_raw and list(d_raw["measurement"]) == list(raw.model.state_names)
    assert raw.summary["estimate_rms"] is None and raw.summary["measurement_rms"] > 0.005
    assert list(d_kf["measurement"]) == ["x", "z", "theta1", "theta2"]
    assert list(d_kf["estimate"]) == list(kf.model.state_names)
    assert all(len(v) == len(d_kf["t"]) for v in d_kf["estimate"].values())
    # At the sample instants the reading is the true state plus the sensor's noise.
    per = round(TS / kf.scenario.output_dt)
    y = kf.sim.measurement[::per, 0] - kf.sim.x[::per, 0]
    assert np.std(y) == pytest.approx(NOISE["x"], rel=0.35)
    assert kf.summary["measurement_rms"] == pytest.approx(
        math.sqrt(np.mean(y ** 2) + np.mean((kf.sim.measurement[::per, 1]
                                             - kf.sim.x[::per, 1]) ** 2)), rel=1e-9)


def test_with_preview_mpc_tracks_the_ramp_closer_than_held():
    rms = {}
    for preview in (True, False):
        r = run(Scenario.from_dict({"model": "birotor_appendage", "controller": "ampc",
                                    "duration": 8.0, "reference": {"trajectory": "ramp"},
                                    "mpc": {"preview": preview}}))
        assert r.status == "ok" and r.solver["failures"] == 0, r.reason
        rms[preview] = r.summary["tracking_rms_m"]
        assert r.metrics["x"]["settling_time"] is None  # no step to time (metrics doc)
        if preview:
            assert r.metrics["x"]["final"] == pytest.approx(2.0, abs=0.02)
    # measured: 0.020 m with preview, 0.46 m held (0.4 m/s ramp)
    assert rms[True] < 0.3 * rms[False], rms


@pytest.mark.parametrize("trajectory", references.shipped_trajectories())
@pytest.mark.parametrize("name", ["birotor_appendage", "quadrotor_appendage"])
def test_every_shipped_trajectory_flies_on_a_planar_and_a_3d_vehicle(name, trajectory):
    """A-MPC with the thesis tuning, within every bound (the 3-D vehicles' z ≥ 0 of Table 6.7
    too: the files keep z ≥ 0); measured tracking RMS 0.013–0.058 m."""
    columns = references.read_trajectory(trajectory)
    duration = columns["t"][-1] + 2.0
    r = run(Scenario.from_dict({"model": name, "controller": "ampc", "duration": duration,
                                "reference": {"trajectory": trajectory}}))
    assert r.status == "ok" and not engine.exceeded(r), (r.reason, engine.exceeded(r))
    d = r.to_dict()
    m = r.model
    used = [c for c in columns if c in m.state_names]
    assert set(used) <= set(d["reference_trajectory"]) and "x" in used
    for c in used:  # the vehicle was asked for the file's path, in its own units, and flew it
        r_t = np.interp(r.sim.t, columns["t"], columns[c])
        np.testing.assert_allclose(r.reference_trajectory[:, m.state_index(c)], r_t, atol=1e-9)
    assert r.summary["tracking_rms_m"] < 0.1, r.summary["tracking_rms_m"]
    assert ("y" in used) == (trajectory == "waypoints" and not m.spec.planar)


def test_a_gust_that_throws_the_vehicle_past_its_bounds_says_so():
    base = {"model": "birotor_appendage", "preset": "consistent", "duration": 4.0}
    calm = run(Scenario.from_dict(base))
    gust = run(Scenario.from_dict({**base, "disturbances": [
        {"kind": "gust", "axis": "pitch", "start": 1.0, "duration": 0.4, "magnitude": 1.0}]}))
    assert calm.status == gust.status == "ok"
    assert not engine.exceeded(calm)
    assert gust.violations["theta2"] > engine.EXCEEDED  # measured: 6.2° beyond 150°
    assert any(e.startswith("theta2 by ") for e in engine.exceeded(gust))
    assert gust.summary["bound_excess_deg"] == pytest.approx(
        math.degrees(gust.violations["theta2"]))


# -- the result ------------------------------------------------------------------------------
@pytest.fixture(scope="module")
def world() -> engine.Result:
    return run(Scenario.from_dict({**FULL, "duration": 3.0, "disturbances": [
        GUST, {"kind": "impulse", "axis": "pitch", "start": 2.0, "magnitude": 0.02},
        {"kind": "step", "axis": "z", "start": 2.5, "magnitude": 0.5}]}))


def test_the_result_keys_have_their_shapes_and_read_back(world, tmp_path):
    assert world.status == "ok", world.reason
    d = world.to_dict()
    m, n_t = world.model, len(d["t"])
    assert list(d["disturbance_inputs"]) == list(m.disturbance_axes)
    assert all(len(v) == n_t for v in d["disturbance_inputs"].values())
    assert [e["kind"] for e in d["disturbances"]] == ["gust", "impulse", "step"]
    tracked = [n for n in m.state_names[:m.n_states // 2]]
    for e in d["disturbances"]:
        assert list(e["peak"]) == list(e["recovery_s"]) == list(e["band"]) == tracked
        assert all(v >= 0 for v in e["peak"].values())
    assert d["disturbances"][2]["end"] is None  # an endless step
    assert all(v is None for v in d["disturbances"][2]["recovery_s"].values())
    assert list(d["estimate"]) == list(m.state_names)
    assert set(d["reference_trajectory"]) == {"z", "z_dot", "theta1", "theta1_dot"}
    for key in metrics.WORLD_SUMMARY:
        assert key in d["summary"]
    assert tuple(world.summary) == summary_keys(m.name)  # what a study tabulates
    assert world.metrics["x"]["steady_state_error_pct"] is not None  # a constant one: a step
    assert world.metrics["z"]["settling_time"] is None and world.metrics["z"]["final"] > 0.3
    text = results.dumps(results.json_ready(world))
    back = results.load_result(results.save_result(world, tmp_path / "w.json"))
    assert results.dumps(results.json_ready(back)) == text
    np.testing.assert_array_equal(back.disturbance_inputs, world.disturbance_inputs)
    np.testing.assert_array_equal(back.sim.estimate, world.sim.estimate)
    np.testing.assert_array_equal(back.reference_trajectory, world.reference_trajectory)
    data = json.loads(text)
    data["estimate"]["x"] = data["estimate"]["x"][:-1]
    with pytest.raises(ConfigError) as exc:
        results.result_from_dict(data)
    assert exc.value.field == "result.estimate.x"


def test_impulses_are_listed_not_traced(world):
    """The trace is the wrench the integrator applies over time; an impulse is a jump of the
    momenta at one instant (models/disturbances.py) and is only in ``disturbances``."""
    w = world.disturbance_inputs
    t = world.sim.t
    pitch = world.model.disturbance_axes.index("pitch")
    x = world.model.disturbance_axes.index("x")
    turbulence_free = w[:, pitch]  # FULL's pitch turbulence is replaced: only the impulse
    assert np.all(turbulence_free == 0.0)
    mid = np.argmin(np.abs(t - 0.7))  # the gust's peak at mid-duration
    assert w[mid, x] == pytest.approx(2.0, rel=1e-6)
    assert world.disturbances[1]["peak"]["theta1"] > math.radians(0.5)  # it did kick


def test_disturbance_peak_and_recovery_follow_their_definition():
    m = models.get("birotor")
    t = np.linspace(0.0, 10.0, 1001)
    e = np.zeros((t.size, m.n_states))
    # x leaves 0.2 m at the event, peaks at 0.5 m + 0.2, returns by t = 6 s
    e[:, 0] = 0.2 + 0.5 * np.exp(-((t - 3.0) / 0.8) ** 2) * (t >= 1.0)
    e[:, 2] = math.radians(3.0) * np.sin(t) * (t > 1.0) * (t < 2.0)  # θ1: back at t = 2 s
    events = [Disturbance("gust", "x", 1.0, 2.0, duration=1.0),
              Disturbance("step", "z", 20.0, 1.0)]
    out = metrics.disturbance_response(m, t, e, events)
    g = out[0]
    assert g["end"] == 2.0 and g["peak"]["x"] == pytest.approx(0.5, abs=1e-3)
    band = metrics.RECOVERY_FRACTION * g["peak"]["x"]
    assert g["band"]["x"] == pytest.approx(band)
    e0 = e[np.searchsorted(t, 1.0), 0]  # where x was at the event's start
    outside = t[(t > 2.0) & (np.abs(e[:, 0] - e0) > band)].max()  # its last sample outside
    assert g["recovery_s"]["x"] == pytest.approx(outside + 0.01 - 2.0, abs=1e-9)
    assert 2.0 < g["recovery_s"]["x"] < 3.0
    assert g["band"]["z"] == metrics.RECOVERY_FLOOR["position"] and g["recovery_s"]["z"] == 0
    assert g["band"]["theta1"] == pytest.approx(max(0.1 * g["peak"]["theta1"],
                                                    metrics.RECOVERY_FLOOR["angle"]))
    assert g["recovery_s"]["theta1"] == 0.0  # within its band from the event's end on
    assert all(v is None for v in out[1]["peak"].values())  # after the run
    summary = metrics.world_summary(m, t, e, np.zeros(m.n_states), out, None, None)
    assert summary["disturbance_peak_m"] == g["peak"]["x"]
    assert summary["disturbance_recovery_s"] == g["recovery_s"]["x"]  # the worst; the
    # second event starts after the run and counts as none. An endless step never recovers:
    endless = metrics.disturbance_response(m, t, e, [Disturbance("step", "z", 1.0, 1.0)])
    assert metrics.world_summary(m, t, e, np.zeros(m.n_states), endless, None,
                                 None)["disturbance_recovery_s"] is None
    assert summary["estimate_rms"] is None
    assert summary["tracking_rms_m"] == pytest.approx(np.sqrt(np.mean(e[:, 0] ** 2)))


def test_a_moving_reference_tracks_r_of_t_in_the_cost():
    spec = {"x": {"t": [0, 2], "value": [0, 1]}}
    r = run(Scenario.from_dict({"model": "birotor", "duration": 2.0, "reference": spec}))
    ref = Reference.build(r.model, spec)
    np.testing.assert_array_equal(r.reference_trajectory, ref.at_many(r.sim.t))
    e = r.sim.x - ref.at_many(r.sim.t)
    cost, _ = metrics.quadratic_cost(r.sim.t, r.sim.x, r.sim.u, ref.at_many(r.sim.t), r.u_e,
                                     r.Q, r.R)
    assert r.summary["cost_integral"] == pytest.approx(cost)
    assert r.summary["tracking_rms_m"] == pytest.approx(
        float(np.sqrt(np.mean(e[:, 0] ** 2 + e[:, 1] ** 2))))
    for key in metrics.MOVING_NULL:
        assert r.metrics["x"][key] is None and r.metrics["x_dot"][key] is None


def test_the_command_line_summary_shows_the_world(tmp_path, capsys):
    text = (P2 + '[[disturbances]]\nkind = "gust"\naxis = "x"\nstart = 0.5\nduration = 0.4\n'
            'magnitude = 2.0\n[noise]\nx = 0.01\n[estimator]\nkind = "ekf"\n')
    assert cli.main(["run", str(_write(tmp_path, text))]) == 0
    out = capsys.readouterr().out
    assert "body angle RMS" in out and "tracking RMS" in out
    assert "disturbance gust x at 0.5 s: peak" in out
    assert "estimate error RMS" in out and "readings" in out


def test_every_realism_bench_scenario_flies():
    from workbench.apps.bench import GOALS, GROUPS, realism

    assert GROUPS["realism"] == "workbench.apps.bench.realism:run"
    for name in ("birotor_appendage", "quadrotor_appendage"):
        assert GOALS[f"realism_overhead.ampc.{name}"] == 1.5
        plain, world = realism.scenarios(name)
        r = run(Scenario.from_dict({**world, "duration": 2.0}))
        assert r.status == "ok" and r.summary["estimate_rms"] < r.summary["measurement_rms"]
        assert Scenario.from_dict(plain).disturbances == []
