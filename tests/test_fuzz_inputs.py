"""Bad input, fuzzed (a first slice of the hardening issue): every generated scenario or map
ends in a ConfigError naming a field, or in a valid result — never another exception."""

import math

from hypothesis import HealthCheck, example, given, settings
from hypothesis import strategies as st

import models
import planner
from models import ConfigError
from controllers import simulate
from workbench import Scenario, setup

FINITE = st.floats(allow_nan=False, allow_infinity=False, width=32)
ANY_FLOAT = st.floats(allow_nan=True, allow_infinity=True, width=32)
NUMBER = st.one_of(ANY_FLOAT, st.integers(-10**6, 10**6), st.booleans(), st.text(max_size=3))
NAMES = st.sampled_from(sorted({n for s in models.SPECS.values()
                                for n in s.state_names + s.input_names} | {"bogus", "Q"}))


def weights(n):
    return st.lists(NUMBER, min_size=0, max_size=n + 2)


scenario_dicts = st.fixed_dictionaries(
    {"model": st.sampled_from(list(models.NAMES) + ["hexacopter"])},
    optional={
        "preset": st.sampled_from(["thesis", "consistent", "fancy"]),
        "controller": st.sampled_from(["lqr", "clqr", "mpc", "ampc", "pid"]),
        "duration": NUMBER,
        "plant": st.sampled_from(["nonlinear", "linear", "wooden"]),
        "sample_time": NUMBER,
        "output_dt": NUMBER,
        "weights": st.fixed_dictionaries({}, optional={"Q": weights(16), "R": weights(6),
                                                       "Qq": weights(3)}),
        "initial": st.dictionaries(NAMES, NUMBER, max_size=3),
        "reference": st.dictionaries(NAMES, NUMBER, max_size=3),
        "limits": st.dictionaries(st.sampled_from(["tau_max", "tau_rate_max", "F1", "F1_max",
                                                   "U1_min", "wings"]),
                                  st.one_of(NUMBER, st.lists(NUMBER, max_size=3)), max_size=2),
        "params": st.dictionaries(st.sampled_from(["M", "m", "joint_stop", "l", "spam"]),
                                  NUMBER, max_size=2),
        "mpc": st.dictionaries(st.sampled_from(["Np", "Nc", "soft", "scale", "Npp"]),
                               st.one_of(st.integers(-5, 20000), NUMBER), max_size=2),
        "duraton": NUMBER,
    })

@settings(max_examples=300, deadline=None, derandomize=True, database=None,
          suppress_health_check=[HealthCheck.too_slow])
@given(scenario_dicts)
@example({"model": "birotor_appendage", "params": {"m": 3.5563181761888256e16}})
def test_scenarios_fail_cleanly_or_set_up(data):
    try:
        s = setup(Scenario.from_dict(data))
    except ConfigError as exc:
        assert exc.field and exc.message
        return
    # A scenario that sets up has a finite state, and a short run ends with a status.
    assert all(math.isfinite(v) for v in s.x0)
    res = simulate(s.plant, s.controller, s.x0, min(s.scenario.duration, 0.2),
                   output_dt=min(s.scenario.output_dt, 0.05))
    assert res.status in ("ok", "diverged", "failed")
    assert (res.status == "ok") == (res.reason == "")


coord = st.one_of(FINITE, st.just(float("nan")), st.integers(-50, 50))
rect = st.lists(coord, min_size=3, max_size=5)
map_dicts = st.fixed_dictionaries(
    {"bounds": st.one_of(st.just([0, 20, 0, 20]), st.lists(coord, min_size=3, max_size=5)),
     "obstacles": st.lists(st.one_of(rect, st.just([5, 6, 5, 6]), st.just([6, 5, 5, 6])),
                           max_size=4),
     "start": st.one_of(st.just([2, 2]), st.lists(coord, min_size=1, max_size=3)),
     "goal": st.one_of(st.just([18, 18]), st.lists(coord, min_size=1, max_size=3))},
    optional={"nmae": st.text(max_size=3)})


@settings(max_examples=200, deadline=None, derandomize=True, database=None)
@given(map_dicts)
def test_maps_fail_cleanly_or_load(data):
    try:
        m = planner.ObstacleMap.from_dict(data)
    except ConfigError as exc:
        assert exc.field and exc.message
        return
    assert m.is_free(m.start) and m.is_free(m.goal)
