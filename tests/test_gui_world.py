"""The browser's **Disturbances & sensors** folder (issue 19), driven in-process as
tests/test_gui.py drives the other controls: each control writes the scenario keys
docs/gui.md documents and re-runs the engine; a bad value is refused or clipped naming the
field, the settings kept; the plots (``workbench.reports.plots.response_figure``, shared with
``workbench run --out``) draw the disturbance, a moving reference dashed and the estimate
beside the state; in compare mode both vehicles meet the same gust and the same noise; and
the settings round-trip through export → ``workbench run`` → import.
"""

from __future__ import annotations

import json
import math
import re
from types import SimpleNamespace

import numpy as np
import pytest

from workbench import Scenario, run
from workbench.apps import cli
from workbench.apps.gui.settings import Settings
from workbench.apps.gui.settings.vehicle import default_scenario
from workbench.apps.gui.settings.world import NOISE_UNIT, STEP
from workbench.reports.plots import disturbance_title, response_figure, write_result

from conftest import make_session

DURATION = 3.0
"""s: every re-run here is short."""


@pytest.fixture
def session(server):
    s = make_session(server, duration=DURATION)
    yield s
    s.close()


def _set(session, handle, value, timeout=60):
    """A browser's change of ``handle``; returns the runs it caused."""
    runs = session.runs_done
    handle.value = value
    assert session.wait_idle(timeout), "the re-run did not finish"
    return session.runs_done - runs


def _state(session) -> str:
    return json.dumps(session.settings.to_dict(), sort_keys=True)


def _world(fig) -> list[dict]:
    """The world's traces of a plotly figure (or its dict): those ``plots`` tags."""
    data = fig["data"] if isinstance(fig, dict) else fig.data
    return [t for t in data if (t.get("meta") if isinstance(t, dict) else t.meta)]


# -- each control writes its keys and re-runs ------------------------------------------------
def test_the_gust_controls_write_one_gust_entry_and_rerun(session):
    w = session.panels.world
    assert _set(session, w.start, 1.0) == 0  # off: the slider alone only checks its value
    assert "disturbances" not in session.settings.scenario
    assert _set(session, w.gust, True) == 1
    gust = {"kind": "gust", "axis": "x", "start": 1.0, "duration": 0.5, "magnitude": 2.0}
    assert session.settings.scenario["disturbances"] == [gust]
    assert session.result.scenario.disturbances == [gust]
    assert _set(session, w.magnitude, -3.0) == 1
    assert _set(session, w.duration, 1.0) == 1
    assert session.result.scenario.disturbances == [{**gust, "magnitude": -3.0,
                                                     "duration": 1.0}]
    # The applied force is the 1 − cos gust: its peak at mid-gust, zero outside [1, 2) s.
    r = session.result
    w_x = r.disturbance_inputs[:, r.model.disturbance_axes.index("x")]
    t = r.sim.t
    assert w_x[np.argmin(abs(t - 1.5))] == pytest.approx(-3.0, rel=1e-9)
    assert np.all(w_x[(t < 1.0) | (t >= 2.0)] == 0)
    assert _set(session, w.axis, "pitch") == 1  # a torque axis: the peak clipped to ±1 N·m
    assert session.settings.scenario["disturbances"][0]["axis"] == "pitch"
    assert session.settings.scenario["disturbances"][0]["magnitude"] == -1.0
    assert "gust.magnitude" in session.message and "[-1, 1] N·m" in session.message
    assert w.magnitude.label == "gust peak (N·m)" and w.magnitude.value == -1.0
    assert _set(session, w.gust, False) == 1
    assert "disturbances" not in session.settings.scenario
    assert session.result.disturbance_inputs is None


def test_turbulence_spans_the_run_on_the_gust_axis_and_follows_its_duration(session):
    w = session.panels.world
    assert _set(session, w.turbulence, 0.5) == 1
    turbulence = {"kind": "turbulence", "axis": "x", "start": 0.0, "duration": DURATION,
                  "magnitude": 0.5, "correlation_time": 0.3, "seed": 1}
    assert session.result.scenario.disturbances == [turbulence]
    _set(session, session.panels.vehicle.duration, 4.0)
    assert session.result.scenario.disturbances == [{**turbulence, "duration": 4.0}]
    assert _set(session, w.axis, "z") == 1
    assert session.settings.scenario["disturbances"][0]["axis"] == "z"
    r = session.result
    applied = r.disturbance_inputs[:, r.model.disturbance_axes.index("z")]
    assert np.all(applied[:-1] != 0)  # over [0, 4) s: an event acts on [start, end)
    assert np.all(r.disturbance_inputs[:, 0] == 0)
    assert _set(session, w.turbulence, 0.0) == 1
    assert "disturbances" not in session.settings.scenario


@pytest.mark.parametrize("model", ["birotor_appendage", "quadrotor"])
def test_the_noise_level_scales_sigma_per_state_kind(server, model):
    session = make_session(server, model, duration=DURATION)
    try:
        assert _set(session, session.panels.world.noise, 2.0) == 1
        noise = session.result.scenario.noise
        m = session.result.model
        assert list(noise) == list(m.state_names)  # every state measured (the default)
        for name, sigma in noise.items():
            unit = (0.5 if name in m.spec.angle_states or name in m.spec.rate_states
                    else 0.01)  # degrees and deg/s; m and m/s
            assert sigma == pytest.approx(2.0 * unit), name
        assert session.result.sim.measurement is not None  # the loop reads a sensor
        assert _set(session, session.panels.world.noise, 0.0) == 1
        assert "noise" not in session.settings.scenario
        assert session.result.sim.measurement is None
    finally:
        session.close()
    assert NOISE_UNIT == {"position": 0.01, "velocity": 0.01, "angle": 0.5, "rate": 0.5}


def test_the_estimator_and_the_mass_mismatch(session):
    w = session.panels.world
    assert _set(session, w.noise, 1.0) == 1
    assert _set(session, w.estimator, "kalman") == 1
    assert session.result.scenario.estimator == {"kind": "kalman"}
    assert session.result.sim.estimate is not None
    assert _set(session, w.estimator, "none") == 1
    assert "estimator" not in session.settings.scenario  # kind none alone would sample
    assert session.result.sim.estimate is None
    assert _set(session, w.mass, 20.0) == 1
    assert session.settings.scenario["plant_params"] == {"M": 1.8}  # 1.5 kg × 1.2
    out = session.result.to_dict()
    assert out["params"]["M"] == 1.8 and out["design_params"]["M"] == 1.5
    assert out["params"]["m"] == out["design_params"]["m"]  # the appendage stays nominal
    assert _set(session, w.mass, 0.0) == 1
    assert "plant_params" not in session.settings.scenario


def test_the_reference_choice_writes_a_trajectory_and_gives_the_steps_back(session):
    w, steps = session.panels.world, session.panels.vehicle.reference
    _set(session, steps["z"], 0.5)
    assert session.settings.scenario["reference"] == {"x": 1.0, "z": 0.5}
    assert _set(session, w.reference, "ramp") == 1
    # The ramp names x: its step goes, z's stays; the x slider is off but keeps its value.
    assert session.result.scenario.reference == {"z": 0.5, "trajectory": "ramp"}
    assert steps["x"].disabled and not steps["z"].disabled and steps["x"].value == 1.0
    r = session.result
    assert r.reference_trajectory is not None
    t, x_ref = r.sim.t, r.reference_trajectory[:, 0]
    assert x_ref[np.argmin(abs(t - 2.5))] == pytest.approx(0.6)  # 0.4 m/s from t = 1 s
    assert "ramp" in w.note.content
    assert _set(session, w.reference, "figure8") == 1
    assert session.settings.scenario["reference"] == {"trajectory": "figure8"}  # x and z
    assert steps["z"].disabled
    assert _set(session, w.reference, STEP) == 1
    assert session.settings.scenario["reference"] == {"x": 1.0, "z": 0.5}
    assert not steps["x"].disabled and session.result.reference_trajectory is None


# -- bad values ---------------------------------------------------------------------------------
@pytest.mark.parametrize("control, field", [
    ("start", "gust.start"), ("magnitude", "gust.magnitude"), ("duration", "gust.duration"),
    ("turbulence", "turbulence.rms"), ("noise", "noise.level"), ("mass", "mass mismatch")])
def test_a_value_that_is_not_a_number_is_refused_and_the_settings_kept(session, control,
                                                                       field):
    session.panels.world.gust.value = True
    assert session.wait_idle(60)
    before = _state(session)
    assert _set(session, getattr(session.panels.world, control), math.nan) == 0
    assert field in session.message and "finite" in session.message
    assert _state(session) == before


@pytest.mark.parametrize("control, value, field, allowed, used", [
    ("start", 100.0, "gust.start", "[0, 60] s", 60.0),
    ("duration", 0.0, "gust.duration", "[0.05, 5] s", 0.05),
    ("magnitude", 1e9, "gust.magnitude", "[-20, 20] N", 20.0),
    ("turbulence", -1.0, "turbulence.rms", "[0, 5] N", 0.0),
    ("noise", 50.0, "noise.level", "[0, 10] ×", 10.0),
    ("mass", -90.0, "mass mismatch", "[-50, 100] %", -50.0)])
def test_a_value_outside_its_range_is_clipped_with_a_message(session, control, value, field,
                                                             allowed, used):
    session.panels.world.gust.value = True
    assert session.wait_idle(60)
    handle = getattr(session.panels.world, control)
    _set(session, handle, value)
    assert f"{field}: {value:g} is outside the allowed range {allowed}" in session.message
    assert handle.value == used  # the slider put back in range


@pytest.mark.parametrize("control, value, field", [
    ("estimator", "bogus", "estimator.kind"), ("reference", "/etc/passwd", "reference"),
    ("reference", "../static/trajectories/ramp.csv", "reference"), ("axis", "roll", "gust.axis")])
def test_an_unknown_choice_is_refused_by_name(session, control, value, field):
    before = _state(session)
    assert _set(session, getattr(session.panels.world, control), value) == 0
    assert session.message.startswith(f"{field}: ") and "allowed" in session.message
    assert _state(session) == before
    assert getattr(session.panels.world, control).value != value  # put back


def test_a_step_on_a_state_that_follows_a_trajectory_is_refused(session):
    _set(session, session.panels.world.reference, "ramp")
    before = _state(session)
    assert _set(session, session.panels.vehicle.reference["x"], 2.0) == 0
    assert session.message.startswith("reference.x: follows the trajectory 'ramp'")
    assert _state(session) == before


def test_an_imported_trajectory_path_is_refused_before_it_is_read(session, tmp_path):
    secret = tmp_path / "secret.csv"
    secret.write_text("t,x\nhunter2,1\n")
    before = _state(session)
    for value in (str(secret), "/etc/passwd", "nosuch"):
        scn = {**default_scenario(), "reference": {"trajectory": value}}
        assert not session.import_text(json.dumps(scn), filename="s.json")
        assert session.message.startswith("import: reference.trajectory: the browser flies "
                                          "the shipped trajectories"), session.message
        assert "hunter2" not in session.message
    assert _state(session) == before


# -- the plots ----------------------------------------------------------------------------------
def test_the_plot_of_a_gust_run_has_the_disturbance_trace(session):
    _set(session, session.panels.world.gust, True)
    fig = session.panels.results.plot.figure.to_dict()
    titles = [a["text"] for a in fig["layout"]["annotations"]]
    assert titles[-1] == disturbance_title("x") == "disturbance x (N)"  # after the signals
    traces = [t for t in _world(fig) if t["meta"]["world"] == "disturbance"]
    assert [t["meta"]["name"] for t in traces] == ["x"]  # only the axis pushed
    assert max(traces[0]["y"]) == pytest.approx(2.0, rel=1e-3)  # the gust's peak, N
    assert not [t for t in _world(fig) if t["meta"]["world"] != "disturbance"]
    # A still-air run has no disturbance subplot (the figure is laid out anew).
    _set(session, session.panels.world.gust, False)
    fig = session.panels.results.plot.figure.to_dict()
    assert not [a for a in fig["layout"]["annotations"] if a["text"].startswith("disturbance")]
    assert not _world(fig)


def test_a_trajectory_run_has_the_reference_dashed(session):
    _set(session, session.panels.world.reference, "ramp")
    fig = session.panels.results.plot.figure.to_dict()
    refs = [t for t in _world(fig) if t["meta"]["world"] == "reference"]
    assert [t["meta"]["name"] for t in refs] == ["x"]  # z does not move
    assert refs[0]["line"]["dash"] == "dash"
    t, y = np.asarray(refs[0]["x"]), np.asarray(refs[0]["y"])
    np.testing.assert_allclose(y, np.clip(0.4 * (t - 1.0), 0.0, 2.0), atol=1e-9)
    x_trace = next(tr for tr in fig["data"] if not tr.get("meta")
                   and tr["xaxis"] == refs[0]["xaxis"])
    assert x_trace["yaxis"] == refs[0]["yaxis"]  # in the x subplot, beside the state


def test_an_ekf_run_has_the_estimate_beside_the_measured_state(session):
    w = session.panels.world
    _set(session, w.noise, 1.0)
    _set(session, w.estimator, "ekf")
    r = session.result
    fig = session.panels.results.plot.figure.to_dict()
    est = {t["meta"]["name"]: t for t in _world(fig) if t["meta"]["world"] == "estimate"}
    meas = {t["meta"]["name"]: t for t in _world(fig) if t["meta"]["world"] == "measurement"}
    assert set(est) == set(meas) == {"x", "z", "theta1", "theta2"}  # the plotted states
    assert est["x"]["line"]["dash"] == "dot"
    t = np.asarray(est["theta1"]["x"])
    rows = np.searchsorted(r.sim.t, t)
    i = r.model.state_index("theta1")
    np.testing.assert_allclose(est["theta1"]["y"], np.degrees(r.sim.estimate[rows, i]))
    np.testing.assert_allclose(meas["theta1"]["y"], np.degrees(r.sim.measurement[rows, i]))
    assert "estimate error RMS" in session.panels.results.metrics.content


def test_the_cli_html_draws_the_same_world(tmp_path):
    scn = {**default_scenario(), "duration": DURATION,
           "disturbances": [{"kind": "gust", "axis": "x", "start": 1.0, "duration": 0.5,
                             "magnitude": 2.0}],
           "noise": {"x": 0.01, "theta1": 0.5}, "estimator": {"kind": "kalman"},
           "reference": {"trajectory": "ramp"}}
    r = run(Scenario.from_dict(scn))
    assert r.status == "ok", r.reason
    fig = response_figure([r])
    kinds = {(t.meta["world"], t.meta["name"]) for t in _world(fig)}
    # Every state is measured (the default), the unnamed ones exactly; x alone moves.
    assert kinds == {("disturbance", "x"), ("reference", "x")} | {
        (kind, n) for kind in ("estimate", "measurement") for n in ("x", "z", "theta1",
                                                                      "theta2")}
    html = write_result(r, tmp_path)[2].read_text()
    assert "disturbance x (N)" in html
    for kind in ("disturbance", "reference", "estimate", "measurement"):
        assert re.search(rf'"world":\s*"{kind}"', html), kind


class _Rounded:
    """A planar run as response_figure reads it, made certain (a real run's rounding noise
    depends on the CPU): x moves; z and its estimate are ±1e-17 m of floating-point noise
    around 0; the wind pushes along x with ``push`` N (a 1 − cos gust's shape)."""

    def __init__(self, push: float, reading_sigma: float = 0.0) -> None:
        import models

        self.model = models.get("birotor_appendage")
        t = np.linspace(0.0, 4.0, 201)
        n = len(self.model.state_names)
        self._x = np.zeros((len(t), n))
        self._x[:, self.model.state_index("x")] = 1 - np.exp(-t)
        self._x[:, self.model.state_index("z")] = 6e-17 * np.sin(7 * t)
        estimate = self._x.copy()
        estimate[:, self.model.state_index("z")] = -4e-17 * np.cos(5 * t)
        reading = self._x + reading_sigma * np.random.default_rng(1).standard_normal(
            self._x.shape)
        self.sim = SimpleNamespace(t=t, estimate=estimate, measurement=reading)
        self.scenario = SimpleNamespace(name="rounded")
        self.x_ref, self.reference_trajectory = np.zeros(n), None
        self.disturbance_inputs = np.zeros((len(t), len(self.model.disturbance_axes)))
        gust = (t > 1.0) & (t < 1.5)
        self.disturbance_inputs[gust, 0] = push * (1 - np.cos(2 * np.pi * (t[gust] - 1) / 0.5))
        self._u = np.zeros((len(t), len(self.model.input_names)))

    def state(self, name: str) -> np.ndarray:
        return self._x[:, self.model.state_index(name)]

    def input(self, name: str) -> np.ndarray:
        return self._u[:, self.model.input_index(name)]


def _subplot(fig, title: str) -> list:
    """The traces of the subplot titled ``title``."""
    k = [a.text for a in fig.layout.annotations].index(title)
    return [t for t in fig.data if t.yaxis == ("y" if k == 0 else f"y{k + 1}")]


def test_the_flat_rule_holds_for_a_state_with_its_world_and_for_the_disturbance():
    """classroom's rule (a subplot whose traces together span less than its unit's floor is
    drawn at its value) over the world's traces too: z's ±1e-17 m and its estimate's are
    drawn at 0 together; a reading of σ 1 cm beside it is real and keeps the subplot as it
    is; a nanonewton-scale push is drawn flat at 0 in its subplot, a 2 N gust as applied."""
    fig = response_figure([_Rounded(push=1e-12)], states=["x", "z"], inputs=[])
    z = _subplot(fig, "z (m)")
    assert {t.meta["world"] for t in z if t.meta} == {"estimate", "measurement"}
    assert all(np.all(np.asarray(t.y) == 0.0) for t in z)  # state, estimate, reading
    (push,) = _subplot(fig, disturbance_title("x"))
    assert np.all(np.asarray(push.y) == 0.0)
    x = _subplot(fig, "x (m)")
    assert all(np.ptp(np.asarray(t.y)) > 0.9 for t in x)  # motion is never flattened

    loud = _Rounded(push=1.0, reading_sigma=0.01)
    fig = response_figure([loud], states=["x", "z"], inputs=[])
    z = {(t.meta or {}).get("world", "state"): np.asarray(t.y) for t in _subplot(fig, "z (m)")}
    np.testing.assert_array_equal(z["state"], loud.state("z"))  # drawn as they are
    np.testing.assert_array_equal(z["estimate"], loud.sim.estimate[:, 1])
    (push,) = _subplot(fig, disturbance_title("x"))
    np.testing.assert_array_equal(push.y, loud.disturbance_inputs[:, 0])  # as applied
    # disturbances=False leaves the disturbance's subplot out, the world beside the states in
    quiet = response_figure([loud], states=["x", "z"], inputs=[], disturbances=False)
    assert not [a for a in quiet.layout.annotations if a.text.startswith("disturbance")]
    assert {t.meta["world"] for t in _world(quiet)} == {"estimate", "measurement"}


# -- compare mode -------------------------------------------------------------------------------
def test_compare_mode_gives_both_vehicles_the_same_gust_and_noise(session):
    w = session.panels.world
    for handle, value in ((w.gust, True), (w.turbulence, 0.3), (w.noise, 1.0),
                          (w.estimator, "kalman"), (w.mass, 10.0),
                          (session.panels.vehicle.compare, True)):
        _set(session, handle, value)
    main, partner = session.result, session.partner
    assert main.status == partner.status == "ok", session.message
    assert partner.model.name == "birotor"
    np.testing.assert_array_equal(partner.disturbance_inputs, main.disturbance_inputs)
    assert partner.scenario.disturbances == main.scenario.disturbances
    shared = set(partner.model.state_names)
    assert partner.scenario.noise == {k: v for k, v in main.scenario.noise.items()
                                      if k in shared}
    assert partner.scenario.estimator == {"kind": "kalman"}
    assert partner.scenario.plant_params == {"M": 1.65}  # the same payload on the body
    names = {t["name"] for t in _world(session.panels.results.plot.figure.to_dict())}
    assert {"birotor (w/o appendage): disturbance x (N)",
            "birotor_appendage (w/ appendage): disturbance x (N)"} <= names
    # The other way round: a conventional vehicle's appendage partner meets the same world.
    s = Settings.from_dict(session.settings.to_dict())
    s.set_model("birotor")
    other = s.partner_scenario()
    assert other["model"] == "birotor_appendage"
    for key in ("disturbances", "estimator", "plant_params"):
        assert other[key] == s.scenario[key], key
    assert {k: v for k, v in other["noise"].items() if k in shared} == s.scenario["noise"]


# -- files --------------------------------------------------------------------------------------
def test_export_runs_headless_and_imports_back_with_the_world(server, session, tmp_path,
                                                              capsys):
    w = session.panels.world
    for handle, value in ((w.axis, "z"), (w.gust, True), (w.turbulence, 0.4), (w.noise, 0.5),
                          (w.estimator, "ekf"), (w.mass, -10.0), (w.reference, "figure8")):
        _set(session, handle, value)
    assert session.result.status == "ok", session.message
    path = tmp_path / "world.json"
    path.write_text(session.export_json())
    assert cli.main(["run", str(path), "--json"]) == 0
    headless = json.loads(capsys.readouterr().out)
    ours = session.result.to_dict()
    for key in ("disturbance_inputs", "estimate", "measurement", "reference_trajectory",
                "params"):
        assert headless[key] == ours[key], key
    toml = tmp_path / "world.toml"
    toml.write_text(session.export_toml())
    assert cli.main(["run", str(toml), "--json"]) == 0
    assert json.loads(capsys.readouterr().out)["estimate"] == ours["estimate"]

    other = make_session(server, duration=DURATION)
    try:
        assert other.import_text(path.read_text(), filename="world.json"), other.message
        assert other.wait_idle(60)
        assert other.settings.to_dict() == session.settings.to_dict()
        ow = other.panels.world
        assert (ow.gust.value, ow.axis.value, ow.turbulence.value, ow.noise.value,
                ow.estimator.value, ow.mass.value, ow.reference.value) == \
            (True, "z", 0.4, 0.5, "ekf", -10.0, "figure8")
        assert ow.turbulence.label == "turbulence RMS (N)"
        assert other.panels.vehicle.reference["x"].disabled
        np.testing.assert_array_equal(other.result.sim.x, session.result.sim.x)
    finally:
        other.close()


def test_what_the_folder_does_not_show_is_listed_and_kept(session):
    scn = {**default_scenario(), "duration": DURATION,
           "disturbances": [{"kind": "impulse", "axis": "z", "start": 1.0, "magnitude": 0.2},
                            {"kind": "gust", "axis": "x", "start": 1.5, "duration": 0.4,
                             "magnitude": 1.0}],
           "noise": {"x": 0.02, "seed": 4}, "estimator": {"kind": "kalman",
                                                          "measured": ["x", "z", "theta1",
                                                                       "theta2"]}}
    assert session.import_text(json.dumps(scn), filename="s.json"), session.message
    assert session.wait_idle(60)
    w = session.panels.world
    assert (w.gust.value, w.start.value, w.noise.value) == (True, 1.5, 2.0)
    extras = session.panels.files.extras.content
    assert "disturbances[0] = " in extras and "impulse" in extras
    assert "noise = {'x': 0.02}" in extras and "noise.seed = 4" in extras
    assert "estimator.measured" in extras
    # The noise slider rewrites the table on the measured states only, the seed kept.
    _set(session, w.noise, 1.0)
    assert session.settings.scenario["noise"] == {"x": 0.01, "z": 0.01, "theta1": 0.5,
                                                  "theta2": 0.5, "seed": 4}
    assert session.result.status == "ok", session.message
    assert session.settings.scenario["disturbances"][0]["kind"] == "impulse"  # kept
