"""Bad input, fuzzed (hardening issue): every generated scenario, scenario text or map ends
in a ConfigError naming a field, or in a valid result — never another exception, a hang or
a silent default. Each case runs inside ``fuzz.case()`` (tests/conftest.py): counted, and
bounded in wall-clock time (a hang detector, not a speed test).

* ``test_scenarios_fail_cleanly_or_set_up``: random scenario dicts (every table, wrong
  types, NaN/inf/huge numbers, wrong-length weights, reversed limits, unknown keys) plus
  the named edge cases as explicit examples;
* ``test_edge_case``: the named edge cases again, each with the outcome it must have
  (the field an error names, or that it runs);
* ``test_unknown_keys_are_named_with_a_suggestion``: a typo at every table level;
* ``test_scenario_text_*``: malformed TOML/JSON text through ``Scenario.from_text``;
* ``test_maps_*``: random and named maps (overlapping, degenerate, out-of-bounds obstacles).
"""

import copy
import math
import time
from pathlib import Path

import pytest
from hypothesis import HealthCheck, event, example, given, settings
from hypothesis import strategies as st

import models
import planner
from controllers import simulate
from models import ConfigError
from workbench import Scenario, setup
from workbench.engine import planning
from workbench.engine.scenario import _TOP_KEYS as TOP_KEYS  # the file's top-level keys
from workbench.engine.scenario import MAX_DURATION, MAX_HORIZON

ROOT = Path(__file__).resolve().parents[1]
FUZZ = dict(deadline=None, derandomize=True, database=None,
            suppress_health_check=[HealthCheck.too_slow])
RUN_S = 0.2
"""A scenario that sets up is flown for this long (or its duration, if shorter)."""

FINITE = st.floats(allow_nan=False, allow_infinity=False, width=32)
ANY_FLOAT = st.floats(allow_nan=True, allow_infinity=True, width=32)
HUGE = st.sampled_from([1e12, 1e13, 1e300, -1e300, 1.7976931348623157e308, 5e-324])
NUMBER = st.one_of(ANY_FLOAT, HUGE, st.integers(-10**6, 10**6), st.integers(-10**30, 10**30),
                   st.booleans(), st.text(max_size=3), st.none())
NAMES = st.sampled_from(sorted({n for s in models.SPECS.values()
                                for n in s.state_names + s.input_names} | {"bogus", "Q"}))
ANGLES = st.sampled_from([0.0, 5.0, 60.0, 89.9, 90.0, -90.0, 120.0, 180.0, -180.0, 270.0,
                          360.0, 1e4])


def sometimes_bad(good, bad, odds=3):
    """``good`` ``odds`` times as often as ``bad``: most cases get past the first check.
    (A drawn ``random.Random`` decides: hypothesis' own choices lean to the first branch.)"""
    return st.randoms(use_true_random=True).flatmap(
        lambda r: bad if r.random() * (odds + 1) < 1 else good)


def weights(n, low=0.0):
    good = st.lists(st.sampled_from([low or 0.0, 0.01, 0.1, 1.0, 10.0, 1e3, 1e12]),
                    min_size=n, max_size=n)
    bad = st.one_of(st.lists(NUMBER, min_size=0, max_size=n + 2),
                    st.lists(st.floats(0, 1e13), min_size=n - 1, max_size=n + 1),
                    NUMBER, st.dictionaries(st.text(max_size=2), NUMBER, max_size=2))
    return sometimes_bad(good, bad, odds=2)


limit_values = st.one_of(NUMBER, st.lists(NUMBER, max_size=3),
                         st.tuples(FINITE, FINITE).map(list),
                         st.just([30.0, 0.0]), st.just([5.0, 5.0]), st.just(0.0),
                         st.just(float("inf")), st.just(-1.0), st.just([0.0, 20.0]),
                         st.sampled_from([0.5, 5.0, 20.0]))


TRAJECTORIES = ["ramp", "figure8", "waypoints", "figure9", "no/such.csv", ""]


def tables():
    """``{t = [...], value = [...]}``: mostly increasing times of the values' length."""
    good = st.integers(1, 4).flatmap(lambda k: st.fixed_dictionaries({
        "t": st.just([0.5 * i for i in range(k)]),
        "value": st.lists(st.sampled_from([0.0, 0.5, 1.0, -2.0]), min_size=k, max_size=k)}))
    bad = st.one_of(
        st.fixed_dictionaries({"t": st.lists(NUMBER, max_size=3),
                               "value": st.lists(NUMBER, max_size=3)}),
        st.fixed_dictionaries({"t": st.just([0.0, 1.0, 1.0]), "value": st.just([0, 1, 2])}),
        st.fixed_dictionaries({"t": st.just([0.0, 1.0])}),
        st.dictionaries(st.sampled_from(["t", "value", "values"]), NUMBER, max_size=2))
    return sometimes_bad(good, bad)


def events(spec):
    """One ``[[disturbances]]`` table, on the model's axes mostly, any field sometimes bad."""
    axes = spec.disturbance_axes if spec else ("x",)
    good = st.one_of(
        st.fixed_dictionaries({"kind": st.just("impulse"), "axis": st.sampled_from(axes),
                               "start": st.sampled_from([0.0, 0.05, 0.1]),
                               "magnitude": st.sampled_from([0.01, -0.1, 0.5])}),
        st.fixed_dictionaries({"kind": st.sampled_from(["step", "gust"]),
                               "axis": st.sampled_from(axes),
                               "start": st.sampled_from([0.0, 0.05, 1e3]),
                               "duration": st.sampled_from([0.05, 0.2, 3600.0]),
                               "magnitude": st.sampled_from([0.5, -2.0, 10.0])}),
        st.fixed_dictionaries({"kind": st.just("turbulence"), "axis": st.sampled_from(axes),
                               "start": st.just(0.0), "duration": st.sampled_from([0.1, 1.0]),
                               "magnitude": st.sampled_from([0.0, 0.3, 2.0]),
                               "correlation_time": st.sampled_from([0.02, 0.3, 5.0])},
                              optional={"seed": st.integers(0, 5)}))
    bad = st.dictionaries(st.sampled_from(["kind", "axis", "start", "duration", "magnitude",
                                           "correlation_time", "seed", "strength"]),
                          st.one_of(NUMBER, st.sampled_from(["gust", "roll", "x", "breeze"])),
                          max_size=6)
    return sometimes_bad(good, st.one_of(bad, NUMBER))


@st.composite
def scenario_dicts(draw):
    model = draw(sometimes_bad(st.sampled_from(models.NAMES),
                               st.sampled_from(["hexacopter", "", 3, None]), odds=12))
    spec = models.SPECS.get(model) if isinstance(model, str) else None
    states = spec.state_names if spec else ("x",)
    inputs = spec.input_names if spec else ("F1",)
    n, k = len(states), len(inputs)
    own = st.sampled_from(states + inputs)
    name = sometimes_bad(own, NAMES)
    out = {"model": model}
    optional = {
        "preset": sometimes_bad(st.sampled_from(models.PRESETS), st.just("fancy"), odds=6),
        "controller": sometimes_bad(st.sampled_from(["lqr", "clqr", "mpc", "ampc",
                                                     "ampc_ltv"]), st.just("pid"), odds=8),
        "duration": sometimes_bad(st.sampled_from([0.01, 0.5, 10.0, MAX_DURATION]),
                                  st.one_of(NUMBER, st.sampled_from([0, -1, 1e4]))),
        "plant": sometimes_bad(st.sampled_from(["nonlinear", "linear"]), st.just("wooden")),
        "sample_time": sometimes_bad(st.sampled_from([0, 0.01, 0.05, 0.1]),
                                     st.one_of(NUMBER, st.just(11.0))),
        "output_dt": sometimes_bad(st.sampled_from([0.001, 0.01, 0.05]),
                                   st.one_of(NUMBER, st.just(2.0))),
        "weights": st.fixed_dictionaries({}, optional={
            "Q": weights(n), "R": weights(k, low=1e-4),
            "bryson": sometimes_bad(st.booleans(), NUMBER),
            "scaling": sometimes_bad(st.sampled_from(["none", "spans"]), st.just("log"))}),
        "initial": st.dictionaries(name, sometimes_bad(ANGLES, NUMBER), max_size=3),
        "reference": st.dictionaries(
            sometimes_bad(name, st.just("trajectory")),
            sometimes_bad(st.one_of(st.sampled_from([-1.0, 1.0, 5.0]), tables()),
                          st.one_of(NUMBER, st.sampled_from(TRAJECTORIES))), max_size=3),
        "limits": st.dictionaries(
            st.sampled_from(["tau_max", "tau_rate_max", "tau_ax", "wings"]
                            + [f"{i}{side}" for i in inputs for side in ("", "_min", "_max")]),
            limit_values, max_size=3),
        "params": st.dictionaries(st.sampled_from(["M", "m", "joint_stop", "l", "spam"]),
                                  sometimes_bad(st.sampled_from([0.1, 1.0, 2.0]), NUMBER),
                                  max_size=2),
        "mpc": st.dictionaries(
            st.sampled_from(["Np", "Nc", "soft", "scale", "slack_weight", "terminal", "weighting",
                             "max_iter", "input_rate_weights", "preview"]),
            st.one_of(st.integers(-5, 12000), st.sampled_from([0, 1, 2, 5, 30, 10_000]),
                      NUMBER, st.booleans(), st.sampled_from(["outputs", "none"]),
                      st.lists(own, max_size=2), weights(k),
                      st.dictionaries(name, NUMBER, max_size=2)),
            max_size=3),
        "lqr": st.dictionaries(st.just("design"), sometimes_bad(
            st.sampled_from(["continuous", "discrete"]), st.sampled_from(["fancy", 1])),
            max_size=1),
        # the world of issue 19
        "disturbances": st.lists(events(spec), max_size=3),
        "noise": st.dictionaries(sometimes_bad(st.sampled_from(states + ("seed",)), NAMES),
                                 sometimes_bad(st.sampled_from([0.0, 0.01, 0.5, 3]), NUMBER),
                                 max_size=3),
        "estimator": st.fixed_dictionaries({}, optional={
            "kind": sometimes_bad(st.sampled_from(["none", "kalman", "ekf"]),
                                  st.sampled_from(["particle", 1, None])),
            "measured": sometimes_bad(st.lists(st.sampled_from(states), max_size=n,
                                               unique=True),
                                      st.one_of(NUMBER, st.lists(NAMES, max_size=3))),
            "process_noise": st.dictionaries(name, sometimes_bad(
                st.sampled_from([0.0, 0.5, 100.0]), NUMBER), max_size=2)}),
        "plant_params": st.dictionaries(st.sampled_from(["M", "m", "l", "design_M", "spam"]),
                                        sometimes_bad(st.sampled_from([0.2, 1.0, 2.5]),
                                                      NUMBER), max_size=2),
    }
    coin = draw(st.randoms(use_true_random=True))
    for key, strategy in optional.items():
        if coin.random() < 0.4:
            out[key] = draw(strategy)
    if coin.random() < 0.1:  # a typo, at the top or inside a table
        typo = draw(st.sampled_from(["duraton", "Model", "weights.q", "mpc.npp", "lqr.desing",
                                     "limits.tau_mx", "params.spam", "initial.thta1",
                                     "noise.thta1", "estimator.knd", "plant_params.spam",
                                     "disturbance"]))
        table, _, key = typo.rpartition(".")
        target = out.setdefault(table, {}) if table else out
        if isinstance(target, dict):
            target[key] = 1
    return out


def outcome(data):
    """("error", ConfigError) or ("run", SimResult, Setup); asserts the generic contract."""
    try:
        scn = Scenario.from_dict(copy.deepcopy(data))
        s = setup(scn)
    except ConfigError as exc:
        assert isinstance(exc.field, str) and exc.field and exc.message
        assert f"{exc.field}: {exc.message}" == str(exc)
        return "error", exc, None
    # No silent default: the scenario reads back as what was given (normalised).
    again = Scenario.from_dict(copy.deepcopy(scn.to_dict()))
    assert again.to_dict() == scn.to_dict()
    assert Scenario.from_text(scn.to_toml()).to_dict() == scn.to_dict()
    assert 0 < scn.duration <= MAX_DURATION
    assert all(math.isfinite(v) for v in s.x0)
    res = simulate(s.plant, s.controller, s.x0, min(scn.duration, RUN_S),
                   output_dt=min(scn.output_dt, 0.05), estimator=s.estimator)
    assert res.status in ("ok", "diverged", "failed")
    assert (res.status == "ok") == (res.reason == "")
    return "run", res, s


def _m(model, **kw):
    return {"model": model, **kw}


BA, B, Q1, Q2 = "birotor_appendage", "birotor", "quadrotor", "quadrotor_appendage"
MPC = {"controller": "mpc"}
EDGE = {
    # horizons
    "Np 0": (_m(BA, **MPC, mpc={"Np": 0}), "mpc.Np"),
    "Np 1 (default Nc 10)": (_m(BA, **MPC, mpc={"Np": 1}), "mpc.Nc"),
    "Np 1 Nc 1": (_m(BA, **MPC, mpc={"Np": 1, "Nc": 1}), "run"),
    "Np 10000": (_m(BA, **MPC, mpc={"Np": 10_000}), "mpc.Np"),
    "Nc 10000": (_m(Q2, **MPC, mpc={"Nc": 10_000}), "mpc.Nc"),
    "Nc 0": (_m(B, **MPC, mpc={"Nc": 0}), "mpc.Nc"),
    "Nc > Np": (_m(B, **MPC, mpc={"Np": 5, "Nc": 6}), "mpc.Nc"),
    "Np float": (_m(B, **MPC, mpc={"Np": 45.0}), "mpc.Np"),
    "Np at the limit runs bounded": (_m(B, **MPC, mpc={"Np": MAX_HORIZON, "Nc": 50}), "run"),
    # durations
    "duration 0": (_m(BA, duration=0), "duration"),
    "duration negative": (_m(BA, duration=-5.0), "duration"),
    "duration hours": (_m(BA, duration=1e4), "duration"),
    "duration one hour (max)": (_m(BA, duration=MAX_DURATION), "run"),
    "duration nan": (_m(BA, duration=float("nan")), "duration"),
    "duration inf": (_m(BA, duration=float("inf")), "duration"),
    "duration string": (_m(BA, duration="10"), "duration"),
    "duration bool": (_m(BA, duration=True), "duration"),
    "too many samples": (_m(BA, duration=MAX_DURATION, output_dt=0.001), "output_dt"),
    "sample_time negative": (_m(BA, sample_time=-0.05), "sample_time"),
    "sample_time huge": (_m(BA, sample_time=11.0), "sample_time"),
    "output_dt above sample_time": (_m(BA, **MPC, output_dt=0.1), "output_dt"),
    # limits
    "tau_max 0": (_m(BA, limits={"tau_max": 0}), "limits.tau_max"),
    "tau_max negative": (_m(BA, limits={"tau_max": -1.0}), "limits.tau_max"),
    "tau_max nan": (_m(BA, limits={"tau_max": float("nan")}), "limits.tau_max"),
    "tau_max inf (no limit)": (_m(BA, limits={"tau_max": float("inf")}), "run"),
    "tau_max on a birotor": (_m(B, limits={"tau_max": 1.0}), "limits.tau_max"),
    "tau_rate_max 0": (_m(BA, **MPC, limits={"tau_rate_max": 0.0}), "limits.tau_rate_max"),
    "tau_rate_max with LQR": (_m(BA, limits={"tau_rate_max": 1.0}), "limits.tau_rate_max"),
    "F1 reversed": (_m(B, controller="clqr", limits={"F1": [30, 0]}), "limits.F1"),
    "F1 zero width": (_m(B, controller="clqr", limits={"F1": [5, 5]}), "limits.F1"),
    "F1 one number": (_m(B, limits={"F1": 5}), "limits.F1"),
    "F1 three numbers": (_m(B, limits={"F1": [0, 1, 2]}), "limits.F1"),
    "F1_min above F1_max": (_m(B, limits={"F1_min": 10, "F1_max": 5}), "limits.F1_min"),
    "F1_max 0 below the table's 0": (_m(B, controller="clqr", limits={"F1_max": 0}),
                                     "limits.F1"),
    "U1 half-open": (_m(Q1, controller="clqr", limits={"U1": [0, float("inf")]}), "run"),
    # initial angles at / past a singularity
    "theta1 90": (_m(BA, initial={"theta1": 90}), "failed:theta1"),
    "theta1 -90": (_m(B, initial={"theta1": -90}), "failed:theta1"),
    "theta1 180": (_m(BA, initial={"theta1": 180}), "failed:theta1"),
    "theta2 270": (_m(BA, initial={"theta2": 270}), "failed:theta2"),
    "theta2 -90": (_m(BA, initial={"theta2": -90}), "failed:theta2"),
    "quadrotor theta 90": (_m(Q1, initial={"theta": 90}), "failed:theta"),
    "quadrotor phi -90": (_m(Q1, initial={"phi": -90}), "failed:phi"),
    "phi_a 90": (_m(Q2, initial={"phi_a": 90}), "failed:phi_a"),
    "theta_a 180": (_m(Q2, initial={"theta_a": 180}), "failed:theta_a"),
    "psi 180 (no singularity)": (_m(Q1, initial={"psi": 180}), "run"),
    "theta1 89.9 (just inside)": (_m(B, initial={"theta1": 89.9}), "run"),
    "initial out of range": (_m(B, initial={"x": 1e7}), "initial.x"),
    "initial rate nan": (_m(B, initial={"theta1_dot": float("nan")}), "initial.theta1_dot"),
    # weights
    "Q too short": (_m(B, weights={"Q": [1, 1]}), "weights.Q"),
    "Q too long": (_m(B, weights={"Q": [1] * 7}), "weights.Q"),
    "R empty": (_m(BA, weights={"R": []}), "weights.R"),
    "Q nan": (_m(B, weights={"Q": [1, 1, float("nan"), 1, 1, 1]}), "weights.Q"),
    "Q inf": (_m(B, weights={"Q": [1, 1, float("inf"), 1, 1, 1]}), "weights.Q"),
    "Q huge": (_m(B, weights={"Q": [1e300] * 6}), "weights.Q"),
    "Q at the limit": (_m(B, weights={"Q": [1e12] * 6}), "run"),
    "Q negative": (_m(B, weights={"Q": [1, 1, -1, 1, 1, 1]}), "weights.Q"),
    "Q zeros (unstabilizable)": (_m(B, weights={"Q": [0] * 6}), "weights"),
    "R zero": (_m(B, weights={"R": [1, 0]}), "weights.R"),
    "R string": (_m(B, weights={"R": "1, 1"}), "weights.R"),
    "R of strings": (_m(B, weights={"R": ["1", "1"]}), "weights.R"),
    "MPC R wrong length": (_m(Q2, **MPC, weights={"R": [1] * 4}), "weights.R"),
    "rate weights wrong length": (_m(BA, **MPC, mpc={"input_rate_weights": [0.1]}),
                                  "mpc.input_rate_weights"),
    "rate weights nan": (_m(B, **MPC, mpc={"input_rate_weights": [0.1, float("nan")]}),
                         "mpc.input_rate_weights"),
    # other [mpc] values
    "slack_weight string": (_m(B, **MPC, mpc={"slack_weight": "x"}), "mpc.slack_weight"),
    "slack_weight 0": (_m(B, **MPC, mpc={"slack_weight": 0}), "mpc.slack_weight"),
    "terminal not a bool": (_m(B, **MPC, mpc={"terminal": "no"}), "mpc.terminal"),
    "soft not a name": (_m(B, **MPC, mpc={"soft": 5}), "mpc.soft"),
    "soft unknown state": (_m(B, **MPC, mpc={"soft": ["thta1"]}), "mpc.soft"),
    "scale 0": (_m(B, **MPC, mpc={"weighting": "scaled", "scale": {"x": 0}}), "mpc.scale.x"),
    "scale without scaled weighting": (_m(B, **MPC, mpc={"scale": {"x": 2.0}}), "mpc.scale"),
    "unknown weighting": (_m(B, **MPC, mpc={"weighting": "toolbox"}), "mpc.weighting"),
    "max_iter 0": (_m(B, **MPC, mpc={"max_iter": 0}), "mpc.max_iter"),
    "max_iter huge": (_m(B, **MPC, mpc={"max_iter": 10**9}), "mpc.max_iter"),
    "max_iter 1": (_m(B, **MPC, mpc={"max_iter": 1}), "run"),
    # parameters
    "mass 0": (_m(B, params={"M": 0}), "params.M"),
    "mass negative": (_m(BA, params={"m": -1}), "params.m"),
    "mass huge": (_m(BA, params={"m": 3.5563181761888256e16}), "params.m"),
    # tables of the wrong type
    "weights a list": (_m(B, weights=[1, 2]), "weights"),
    "initial a number": (_m(B, initial=5), "initial"),
    "not a table": ([1, 2, 3], "scenario"),
    # the world: disturbances, sensors, mismatch, moving references
    "event not a table": (_m(B, disturbances=[5]), "disturbances[0]"),
    "events a table": (_m(B, disturbances={"kind": "gust"}), "disturbances"),
    "event without kind": (_m(B, disturbances=[{"axis": "x"}]), "disturbances[0].kind"),
    "event axis yaw on a planar vehicle": (_m(B, disturbances=[
        {"kind": "step", "axis": "yaw", "start": 0.0, "magnitude": 1.0}]),
        "disturbances[0].axis"),
    "gust without duration": (_m(B, disturbances=[
        {"kind": "gust", "axis": "x", "start": 0.0, "magnitude": 1.0}]),
        "disturbances[0].duration"),
    "turbulence too fast": (_m(Q1, disturbances=[
        {"kind": "turbulence", "axis": "roll", "start": 0.0, "duration": 1.0,
         "magnitude": 0.1, "correlation_time": 0.001}]), "disturbances[0].correlation_time"),
    "impulse at the start runs": (_m(Q2, disturbances=[
        {"kind": "impulse", "axis": "z", "start": 0.0, "magnitude": 0.2}]), "run"),
    "every kind at once runs": (_m(BA, controller="ampc", disturbances=[
        {"kind": "impulse", "axis": "pitch", "start": 0.05, "magnitude": 0.01},
        {"kind": "step", "axis": "z", "start": 0.0, "magnitude": 0.5},
        {"kind": "gust", "axis": "x", "start": 0.0, "duration": 0.1, "magnitude": 1.0},
        {"kind": "turbulence", "axis": "x", "start": 0.0, "duration": 0.2, "magnitude": 0.3,
         "correlation_time": 0.05}]), "run"),
    "noise nan": (_m(B, noise={"x": float("nan")}), "noise.x"),
    "noise seed float": (_m(B, noise={"x": 0.1, "seed": 1.5}), "noise.seed"),
    "noise on an unmeasured state": (_m(B, noise={"z": 0.1}, estimator={
        "kind": "kalman", "measured": ["x", "theta1"]}), "noise.z"),
    "measured twice": (_m(B, estimator={"kind": "ekf", "measured": ["x", "x", "z"]}),
                       "estimator.measured"),
    "measured nothing": (_m(B, estimator={"kind": "ekf", "measured": []}),
                         "estimator.measured"),
    "measured a string": (_m(B, estimator={"kind": "ekf", "measured": "x"}),
                          "estimator.measured"),
    "estimator a list": (_m(B, estimator=["ekf"]), "estimator"),
    "ekf on Q2 runs": (_m(Q2, controller="ampc", noise={"x": 0.01, "phi_a": 1.0},
                          estimator={"kind": "ekf"}), "run"),
    "kalman with LQR on P2 runs": (_m(BA, noise={"theta2": 1.0}, estimator={
        "kind": "kalman", "measured": ["x", "z", "theta1", "theta2"]}), "run"),
    "noise with max_steps": (_m(B, noise={"x": 0.01}, lqr={"max_steps": 100}), "lqr.max_steps"),
    "plant_params huge": (_m(BA, plant_params={"m": 1e9}), "plant_params.m"),
    "plant_params joint stop runs": (_m(BA, plant_params={"joint_stop": True}), "run"),
    "reference table of one point runs": (_m(B, reference={"x": {"t": [1.0], "value": [2.0]}}),
                                          "run"),
    "reference table huge value": (_m(B, reference={"x": {"t": [0, 1], "value": [0, 1e9]}}),
                                   "reference.x.value"),
    "reference table of strings": (_m(B, reference={"z": {"t": ["0"], "value": [0]}}),
                                   "reference.z.t"),
    "trajectory a number": (_m(B, reference={"trajectory": 3}), "reference.trajectory"),
    "trajectory with a table on its state": (_m(B, reference={
        "trajectory": "ramp", "x": {"t": [0, 1], "value": [0, 1]}}), "reference.x"),
    "trajectory and a constant elsewhere runs": (_m(Q1, controller="mpc", reference={
        "trajectory": "waypoints", "psi": 10.0}), "run"),
    "preview off runs": (_m(B, **MPC, reference={"trajectory": "ramp"}, mpc={"preview": False}),
                         "run"),
}


def _edge_examples(f):
    for data, _ in EDGE.values():
        if not (isinstance(data, dict) and data.get("mpc", {}).get("Np") == MAX_HORIZON):
            f = example(data)(f)
    return f


@pytest.mark.slow
@settings(max_examples=300, **FUZZ)
@given(scenario_dicts())
@_edge_examples
def test_random_scenarios_end_in_a_named_error_or_a_valid_run(fuzz, data):
    """Any generated scenario ends in a ConfigError naming a field of the scenario file (its
    first part a top-level key, a key the file has — a typo is named as typed — or
    ``scenario`` itself) or in a run with a known status; :func:`outcome` checks each
    branch's contract."""
    with fuzz.case():
        kind, value, _ = outcome(data)
    if kind == "error":
        root = value.field.split(".")[0].split("[")[0]
        assert root in TOP_KEYS or root == "scenario" or root in data, value.field
    else:
        assert kind == "run" and value.status in ("ok", "diverged", "failed")
    event(f"error {value.field.split('.')[0]}" if kind == "error" else f"run {value.status}")


@pytest.mark.slow
@pytest.mark.parametrize("case", list(EDGE))
def test_edge_case(fuzz, case):
    data, expected = EDGE[case]
    with fuzz.case():
        kind, value, s = outcome(data)
    if expected == "run":
        assert kind == "run", f"{case}: {value}"
        # A closed loop too stiff to integrate is a "failed" run that says so, not an error.
        assert value.status in ("ok", "diverged") or (
            value.status == "failed" and "integrator (LSODA) gave up" in value.reason), \
            value.reason
    elif expected.startswith("failed:"):
        assert kind == "run", f"{case}: {value}"
        state = expected.partition(":")[2]
        assert value.status == "failed" and value.reason.startswith(f"initial state: {state} ")
    else:
        assert kind == "error", f"{case}: ran, status {value.status}"
        assert value.field == expected, str(value)
        if "range" in value.message:  # a range message says what is allowed
            assert "[" in value.message or "(" in value.message


TYPOS = [
    ({"model": B, "duraton": 3}, "duraton", "duration"),
    ({"model": B, "weights": {"q": [1] * 6}}, "weights.q", "Q"),
    ({"model": B, "controller": "mpc", "mpc": {"np": 30}}, "mpc.np", "Np"),
    ({"model": B, "controller": "mpc", "mpc": {"Npp": 30}}, "mpc.Npp", "Np"),
    ({"model": B, "controller": "mpc", "mpc": {"max_iters": 30}}, "mpc.max_iters", "max_iter"),
    ({"model": B, "controller": "mpc", "mpc": {"weighting": "scaled", "scale": {"thta1": 1.0}}},
     "mpc.scale.thta1", "theta1"),
    ({"model": B, "lqr": {"desing": "discrete"}}, "lqr.desing", "design"),
    ({"model": B, "initial": {"thta1": 5}}, "initial.thta1", "theta1"),
    ({"model": B, "reference": {"xx": 1}}, "reference.xx", "x"),
    ({"model": BA, "limits": {"tau_mx": 1}}, "limits.tau_mx", "tau_max"),
    ({"model": B, "limits": {"F3": [0, 1]}}, "limits.F3", "F1"),
    ({"model": B, "params": {"MM": 2.0}}, "params.MM", "M"),
    ({"model": B, "plant_params": {"MM": 2.0}}, "plant_params.MM", "M"),
    ({"model": B, "noise": {"thta1": 0.1}}, "noise.thta1", "theta1"),
    ({"model": B, "estimator": {"knd": "ekf"}}, "estimator.knd", "kind"),
    ({"model": B, "estimator": {"kind": "ekf", "process_noise": {"x_dt": 1.0}}},
     "estimator.process_noise.x_dt", "x_dot"),
    ({"model": B, "disturbances": [{"kind": "gust", "axis": "x", "start": 0, "duration": 1,
                                    "magnitud": 1}]}, "disturbances[0].magnitud", "magnitude"),
    ({"model": B, "disturbances": [{"kind": "gus", "axis": "x"}]}, "disturbances[0].kind",
     "gust"),
    ({"model": B, "reference": {"trajectroy": "ramp"}}, "reference.trajectroy", "trajectory"),
    ({"model": B, "reference": {"trajectory": "figure9"}}, "reference.trajectory", "figure8"),
]


@pytest.mark.parametrize("data, fld, suggestion", TYPOS, ids=[t[1] for t in TYPOS])
def test_unknown_keys_are_named_with_a_suggestion(fuzz, data, fld, suggestion):
    with fuzz.case():
        with pytest.raises(ConfigError) as err:
            setup(Scenario.from_dict(data))
    assert err.value.field == fld
    assert repr(suggestion) in err.value.message or f" {suggestion}," in err.value.message \
        or err.value.message.endswith(f" {suggestion}")


# -- scenario text ------------------------------------------------------------------------
SHIPPED = {p.name: p.read_text() for p in sorted((ROOT / "static" / "scenarios").glob("*.toml"))}
JUNK = st.sampled_from([
    '"text"', "[1, \"a\"]", "{ a = 1 }", "true", "nan", "inf", "-inf", "-1", "0", "1e400",
    "1" * 5000, "[" * 3000 + "]" * 3000, '"' + "a" * 200_000 + '"', "[[1], [2]]", "{}", "[]",
    "1979-05-27T07:32:00Z", "0x10", '"""multi\nline"""', "\x00", "'\\'"])


def _mutated(text: str, draw) -> str:
    lines = text.splitlines()
    i = draw(st.integers(0, len(lines) - 1))
    key = lines[i].partition("=")[0].strip() if "=" in lines[i] else "spam"
    lines[i] = f"{key} = {draw(JUNK)}"
    return "\n".join(lines)


@st.composite
def scenario_texts(draw):
    kind = draw(st.sampled_from(["truncated", "mutated", "garbage", "binary", "nested",
                                 "json", "json-garbage", "huge"]))
    base = draw(st.sampled_from(sorted(SHIPPED.values())))
    if kind == "truncated":
        return base[:draw(st.integers(0, len(base)))], False
    if kind == "mutated":
        return _mutated(base, draw), False
    if kind == "garbage":
        return draw(st.text(max_size=300)), draw(st.booleans())
    if kind == "binary":
        return draw(st.binary(max_size=300)).decode("latin-1"), draw(st.booleans())
    if kind == "nested":
        n = draw(st.sampled_from([10, 100, 1000, 5000, 50_000]))
        j = draw(st.booleans())
        return ("[" * n + "]" * n if j else "x = " + "[" * n + "]" * n), j
    if kind == "json":
        import json
        data = draw(scenario_dicts())
        return json.dumps(data), True
    if kind == "json-garbage":
        return draw(st.sampled_from(["", "null", "[]", "42", '"model"', "{", '{"model": ',
                                     '{"model": "birotor", "model": "quadrotor"}',
                                     '{"scenario": [1]}', "NaN", "1" * 5000])), True
    return f'name = "{"x" * draw(st.sampled_from([10, 10**5, 10**6 + 1]))}"\nmodel = "birotor"', \
        False


@pytest.mark.slow
@settings(max_examples=300, **FUZZ)
@given(scenario_texts())
@example(("x = " + "[" * 100_000 + "]" * 100_000, False))
@example(("[" * 100_000 + "]" * 100_000, True))
@example(("duration = " + "9" * 5000, False))
@example(("9" * 5000, True))
@example(("model = 'birotor'\nduration = 1e400", False))
@example(('{"model": "birotor", "duration": Infinity}', True))
@example(("model = 'birotor'\n[weights]\nQ = [1, 1, nan, 1, 1, 1]", False))
def test_scenario_text_fails_cleanly_or_loads(fuzz, case):
    text, as_json = case
    with fuzz.case():
        try:
            scn = Scenario.from_text(text, json_format=as_json, source="fuzz.file")
        except ConfigError as exc:
            assert exc.field and exc.message
            if exc.field == "scenario" and "unknown key" not in exc.message:
                # a parse error names the file and the format
                assert "fuzz.file" in exc.message or "must be a table" in exc.message
            return
        try:
            setup(scn)
        except ConfigError as exc:
            assert exc.field and exc.message


def test_scenario_text_limits_name_the_source(fuzz):
    with fuzz.case():
        for text, as_json, expect in [
                ("model = 'birotor", False, "not valid TOML"),
                ("{", True, "not valid JSON"),
                ("x = " + "[" * 100_000, False, "nested too deeply"),
                ("[" * 100_000, True, "nested too deeply"),
                ("x = " + "1" * 5000, False, "not valid TOML"),
                ("a" * 1_000_001, False, "larger than")]:
            with pytest.raises(ConfigError) as err:
                Scenario.from_text(text, json_format=as_json, source="my.toml")
            assert err.value.field == "scenario" and "my.toml" in err.value.message
            assert expect in err.value.message


# -- maps ---------------------------------------------------------------------------------
coord = st.one_of(FINITE, st.just(float("nan")), st.integers(-50, 50))
rect = st.lists(coord, min_size=3, max_size=5)
grid = st.integers(0, 20).map(float)
grid_rect = st.tuples(grid, grid, grid, grid).map(
    lambda r: [min(r[0], r[1]), max(r[0], r[1]), min(r[2], r[3]), max(r[2], r[3])])
polygon = st.lists(st.tuples(grid, grid).map(list), min_size=0, max_size=5).map(
    lambda v: {"polygon": v})
map_dicts = st.fixed_dictionaries(
    {"bounds": st.one_of(st.just([0, 20, 0, 20]), st.lists(coord, min_size=3, max_size=5),
                         st.just([20, 0, 0, 20]), st.just([0, 0, 0, 20])),
     "obstacles": st.lists(st.one_of(rect, grid_rect, polygon, st.just([5, 6, 5, 6]),
                                     st.just([6, 5, 5, 6]), st.just([5, 5, 5, 6]),
                                     st.just([-5, 6, 5, 6]), st.just([15, 25, 5, 6]),
                                     st.just("wall"), st.just({"circle": 3})),
                           max_size=5),
     "start": st.one_of(st.just([2, 2]), st.lists(coord, min_size=1, max_size=3)),
     "goal": st.one_of(st.just([18, 18]), st.lists(coord, min_size=1, max_size=3))},
    optional={"nmae": st.text(max_size=3), "name": st.one_of(st.text(max_size=5), NUMBER)})

W = [0, 20, 0, 20]
MAP_EDGE = {
    "overlapping obstacles": ({"bounds": W, "obstacles": [[5, 10, 5, 10], [8, 12, 8, 12],
                                                          [5, 10, 5, 10]],
                               "start": [2, 2], "goal": [18, 18]}, "plan"),
    "obstacle touching the bounds": ({"bounds": W, "obstacles": [[0, 5, 5, 6]],
                                      "start": [2, 2], "goal": [18, 18]}, "plan"),
    "degenerate rectangle": ({"bounds": W, "obstacles": [[5, 5, 5, 6]], "start": [2, 2],
                              "goal": [18, 18]}, "obstacles[0]"),
    "reversed rectangle": ({"bounds": W, "obstacles": [[6, 5, 5, 6]], "start": [2, 2],
                            "goal": [18, 18]}, "obstacles[0]"),
    "out of bounds": ({"bounds": W, "obstacles": [[15, 25, 5, 6]], "start": [2, 2],
                       "goal": [18, 18]}, "obstacles[0]"),
    "collinear polygon": ({"bounds": W, "obstacles": [{"polygon": [[1, 1], [2, 2], [3, 3]]}],
                           "start": [2, 8], "goal": [18, 18]}, "obstacles[0].polygon"),
    "concave polygon": ({"bounds": W, "obstacles": [{"polygon": [[5, 5], [10, 5], [6, 6],
                                                                 [5, 10]]}],
                         "start": [2, 2], "goal": [18, 18]}, "obstacles[0].polygon"),
    "start in an obstacle": ({"bounds": W, "obstacles": [[1, 3, 1, 3]], "start": [2, 2],
                              "goal": [18, 18]}, "start"),
    "goal outside": ({"bounds": W, "obstacles": [], "start": [2, 2], "goal": [25, 18]},
                     "goal"),
    "reversed bounds": ({"bounds": [20, 0, 0, 20], "obstacles": [], "start": [2, 2],
                         "goal": [18, 18]}, "bounds"),
    "nan bounds": ({"bounds": [0, float("nan"), 0, 20], "obstacles": [], "start": [2, 2],
                    "goal": [18, 18]}, "bounds[1]"),
    "typo key": ({"bounds": W, "obstacles": [], "start": [2, 2], "goal": [18, 18],
                  "nmae": "x"}, "nmae"),
    "wall-to-wall obstacle (no path)": ({"bounds": W, "obstacles": [[9, 11, 0, 20]],
                                         "start": [2, 2], "goal": [18, 18]}, "plan"),
}


@pytest.mark.slow
@settings(max_examples=300, **FUZZ)
@given(map_dicts)
def test_maps_fail_cleanly_or_load(fuzz, data):
    with fuzz.case():
        try:
            m = planner.ObstacleMap.from_dict(data)
        except ConfigError as exc:
            assert exc.field and exc.message
            return
        assert m.is_free(m.start) and m.is_free(m.goal)
        assert planner.ObstacleMap.from_dict(m.to_dict()) == m


@pytest.mark.parametrize("case", list(MAP_EDGE))
def test_map_edge_case(fuzz, case):
    data, expected = MAP_EDGE[case]
    with fuzz.case():
        try:
            m = planning.load_map(data)
        except ConfigError as exc:
            assert expected != "plan", str(exc)
            assert exc.field == expected, str(exc)
            if case == "typo key":
                assert "did you mean 'name'" in exc.message
            return
        assert expected == "plan"
        start = time.perf_counter()
        cover, path = planning.plan(m, seed=0)
        assert path.status in ("found", "no_path") or path.message
        assert time.perf_counter() - start < 10.0
