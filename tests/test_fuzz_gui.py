"""GUI values, fuzzed (hardening issue): whatever a browser sends — any float incl. NaN and
±inf, huge or out-of-range numbers, strings, unknown names, malformed or oversize files,
a path where a map name belongs — ends in a message naming the field (and its allowed
range) with the settings unchanged, or in a valid value within range. Never an exception
escaping, never a client string used as a file path.

Three layers: the Settings mutation API directly (where the checks live), the panels'
handles of an in-process session (what a browser's change does, cf. tests/test_gui.py),
and Session.import_text / the Import button. Every case runs in ``fuzz.case()``
(tests/conftest.py): counted and bounded in time.
"""

from __future__ import annotations

import copy
import json
import math

import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

import models
from models import ConfigError
from workbench import Scenario
from workbench.engine import results
from workbench.engine.scenario import CONTROLLERS
import planner
from workbench.apps.gui.settings import Settings
from workbench.apps.gui.settings.fields import FieldRange, check_number
from workbench.apps.gui.settings.planner import PLANNER_VEHICLES, planner_map
from workbench.apps.gui.settings.vehicle import (DURATION, NC, NP, REFERENCE, TAU_MAX,
                                                 TAU_RATE_MAX, angle_range, angle_states,
                                                 has_appendage, position_states)
from workbench.apps.gui.settings.view import SPEED
from workbench.apps.gui.settings.weights import LOG_MAX, LOG_MIN, WEIGHT_LOG
from workbench.apps.gui.settings import world


from conftest import make_session as shared_session  # noqa: E402


FUZZ = dict(deadline=None, derandomize=True, database=None,
            suppress_health_check=[HealthCheck.too_slow,
                                   HealthCheck.function_scoped_fixture])

FLOAT = st.one_of(st.floats(allow_nan=True, allow_infinity=True),
                  st.sampled_from([math.nan, math.inf, -math.inf, 1e308, -1e308, 5e-324,
                                   0.0, -0.0, 1e9, -1e9]))
BROWSER = st.one_of(FLOAT, st.integers(-10**20, 10**20), st.booleans(), st.none(),
                    st.text(max_size=5), st.sampled_from(["1", "nan", "1e999", "", "0x10"]),
                    st.lists(st.integers(), max_size=2), st.dictionaries(st.text(max_size=1),
                                                                         st.integers(),
                                                                         max_size=1))
"""What a value can be once it reaches Python (viser casts slider values with float(),
so a browser sends any float; the Settings API itself also sees other types)."""

MODEL = st.sampled_from(models.NAMES)


def _controls(model: str) -> list[tuple[str, FieldRange]]:
    out = [("duration", DURATION), ("mpc.Np", NP), ("mpc.Nc", NC)]
    out += [(f"initial.{n}", angle_range(n)) for n in angle_states(model)]
    out += [(f"reference.{n}", REFERENCE) for n in position_states(model)]
    if has_appendage(model):
        out += [("limits.tau_max", TAU_MAX), ("limits.tau_rate_max", TAU_RATE_MAX)]
    return out


def _state(s: Settings) -> str:
    return json.dumps(s.to_dict(), sort_keys=True, default=repr)


@st.composite
def operations(draw):
    """One mutation as the panels make it, with a browser value."""
    kind = draw(st.sampled_from(["value", "value", "value", "weight", "weight", "choice",
                                 "model", "speed", "world", "world"]))
    if kind == "value":
        model = draw(MODEL)
        key, rng = draw(st.sampled_from(_controls(model)))
        return kind, model, (key, draw(BROWSER), rng)
    if kind == "weight":
        model = draw(MODEL)
        spec = models.SPECS[model]
        matrix = draw(st.sampled_from(["Q", "R", "S"]))
        names = spec.state_names if matrix == "Q" else spec.input_names
        name = draw(st.one_of(st.sampled_from(names), st.just("bogus")))
        return kind, model, (matrix, name, draw(BROWSER))
    if kind == "choice":
        key = draw(st.sampled_from(["preset", "controller"]))
        value = draw(st.one_of(st.sampled_from(list(models.PRESETS) + list(CONTROLLERS)),
                               BROWSER.filter(lambda v: not isinstance(v, (list, dict)))))
        return kind, draw(MODEL), (key, value)
    if kind == "model":
        return kind, draw(MODEL), (draw(st.one_of(MODEL, BROWSER.filter(
            lambda v: not isinstance(v, (list, dict))))),)
    if kind == "world":  # one Disturbances & sensors control, a valid or a browser value
        key = draw(st.sampled_from(world.CHOICES[:-1]))
        valid = {"gust": st.booleans(), "axis": st.sampled_from(["x", "y", "z", "pitch",
                                                                 "roll", "yaw"]),
                 "estimator": st.sampled_from(world.ESTIMATORS),
                 "reference": st.sampled_from(world.reference_choices())}.get(
            key, st.floats(-100, 100))
        values = {key: draw(st.one_of(valid, BROWSER))}
        if key == "reference":
            values["steps"] = {"x": draw(st.one_of(st.floats(-10, 10), BROWSER))}
        return kind, draw(MODEL), (values,)
    return kind, draw(MODEL), (draw(BROWSER),)


def _apply(s: Settings, kind: str, args: tuple):
    if kind == "value":
        key, value, rng = args
        return s.set_value(key, value, rng)
    if kind == "weight":
        return s.set_weight(*args)
    if kind == "choice":
        return None, s.set_choice(*args)
    if kind == "model":
        return None, s.set_model(*args)
    if kind == "world":
        return None, s.set_world(**args[0])
    s.speed, warning = check_number("speed", args[0], SPEED)
    return s.speed, warning


@settings(max_examples=400, **FUZZ)
@given(st.lists(operations(), min_size=1, max_size=4))
def test_settings_refuse_or_accept_in_range(fuzz, ops):
    with fuzz.case():
        s = Settings()
        for kind, model, args in ops:
            s.set_model(model)
            before = _state(s)
            try:
                value, warning = _apply(s, kind, args)
            except ConfigError as exc:
                assert exc.field and exc.message
                assert _state(s) == before, "a refused value changed the settings"
                moving = exc.message.startswith("follows")  # a step on a trajectory's state
                if kind in ("value", "speed") and not moving or (
                        kind == "weight" and exc.field.endswith("]")):
                    assert "must be" in exc.message and "[" in exc.message  # the range
                continue
            if kind == "value":
                key, raw, rng = args
                assert rng.low <= value <= rng.high
                table, _, name = key.rpartition(".")
                stored = (s.scenario[table] if table else s.scenario)[name]
                assert stored == value or (key == "mpc.Nc" and stored <= s.horizons()[0])
                if warning:
                    assert key in warning and (rng.describe() in warning or "Np" in warning)
                else:
                    assert value == raw
            elif kind == "weight":
                assert LOG_MIN <= value <= LOG_MAX
                if warning:
                    assert f"weights.{args[0]}[{args[1]}]" in warning
            elif kind == "speed":
                assert SPEED.low <= value <= SPEED.high
            elif kind == "world" and warning:
                assert warning.startswith(("gust.", "turbulence.rms", "noise.level",
                                           "mass mismatch", "reference.")), warning
            # What the settings hold is always a scenario the engine reads (or refuses
            # with a field-naming error, e.g. a rate limit kept for an MPC switched off).
            try:
                Scenario.from_dict(s.scenario_copy())
            except ConfigError as exc:
                assert exc.field.startswith("limits."), str(exc)


# -- the panels of a live (in-process) session ----------------------------------------------
def make_session(server, model="birotor_appendage"):
    return shared_session(server, model, duration=2.0, debounce_s=0.0)  # short re-runs


@pytest.fixture(scope="module")
def session(server):
    s = make_session(server)
    yield s
    s.close()


def _handles(panels):
    out = [("duration", panels.vehicle.duration, DURATION), ("speed", panels.playback.speed, SPEED),
           ("mpc.Np", panels.vehicle.np_, NP), ("mpc.Nc", panels.vehicle.nc, NC),
           ("limits.tau_max", panels.limits.tau_max, TAU_MAX)]
    out += [(f"weights.Q[{n}]", h, WEIGHT_LOG) for n, h in panels.weights.q.items()]
    out += [(f"weights.R[{n}]", h, WEIGHT_LOG) for n, h in panels.weights.r.items()]
    out += [(f"initial.{n}", h, angle_range(n)) for n, h in panels.vehicle.initial.items()]
    out += [(f"reference.{n}", h, REFERENCE) for n, h in panels.vehicle.reference.items()]
    w = panels.world  # (the gust's sliders with the gust off are only checked, as a limit's)
    out += [("gust.start", w.start, world.GUST_START), ("gust.duration", w.duration,
                                                        world.GUST_DURATION),
            ("gust.magnitude", w.magnitude, world.peak_range(w.axis.value)),
            ("turbulence.rms", w.turbulence, world.rms_range(w.axis.value)),
            ("noise.level", w.noise, world.NOISE_LEVEL),
            ("mass mismatch", w.mass, world.MASS_MISMATCH)]
    return out


@settings(max_examples=60, **FUZZ)
@given(st.data())
def test_panel_values_from_a_browser(fuzz, session, data):
    handles = _handles(session.panels)
    label, handle, rng = data.draw(st.sampled_from(handles))
    value = data.draw(FLOAT)
    if isinstance(handle.value, int) and not math.isfinite(value):
        value = data.draw(st.floats(-1e6, 1e6))  # viser itself refuses int(nan) for an int
    with fuzz.case():
        before = session.settings.to_dict()
        if label == "duration":  # keep re-runs short: durations above 5 s are clipped to
            value = value if not (math.isfinite(value) and value > 5) else 5.0  # 5 s here
        session.messages.clear()
        handle.value = value  # fires the callback, as a browser's change does
        assert session.wait_idle(30)
        after = session.settings.to_dict()
        said = " | ".join(text for _, text in session.messages)  # the run's outcome follows
        if not math.isfinite(value):
            assert label in said and "finite" in said, said
            assert after == before
        elif not rng.low <= value <= rng.high and label != "speed" and "limits" not in label:
            assert label in said, said
            assert rng.describe() in said or label == "mpc.Nc", said
        if "limits" not in label:  # (a limit slider with its switch off is only checked)
            assert rng.low <= handle.value <= rng.high or not math.isfinite(handle.value)
        Scenario.from_dict(copy.deepcopy(after["scenario"]))


# -- import: Session.import_text and the Import button ---------------------------------------
def _exported(session) -> dict:
    return json.loads(session.export_json())


JUNK = st.one_of(BROWSER, st.just({"bogus": 1}), st.just([]), st.just("thesis"),
                 st.just("/etc/passwd"), st.just("../static/maps/thesis.json"))
POINTS = st.lists(st.one_of(st.floats(-2.0, 20.0), BROWSER), min_size=0, max_size=4)
"""A start or goal of any length: inside, outside or on an obstacle of either map."""


@st.composite
def import_files(draw):
    """(filename, text): an export with one field replaced or added, a bare scenario, a
    TOML text or garbage."""
    kind = draw(st.sampled_from(["export", "export", "export", "scenario", "toml",
                                 "garbage"]))
    if kind == "garbage":
        return draw(st.sampled_from(["a.json", "a.toml", "settings.json"])), \
            draw(st.text(max_size=200))
    if kind == "toml":
        body = draw(st.sampled_from([
            'model = "birotor"\nduration = 1.0\n', 'model = "birotor\n', 'model = 3\n',
            'model = "quadrotor"\n[initial]\ntheta = 90\n', '[weights]\nQ = "x"\n',
            'model = "birotor"\n[limits]\nF1 = "x"\n', 'duraton = 3\n']))
        return "s.toml", body
    if kind == "scenario":
        scn = {"model": draw(MODEL), "duration": 1.0}
        key = draw(st.sampled_from(["duration", "initial", "weights", "limits", "mpc",
                                    "controller", "dur"]))
        scn[key] = draw(JUNK)
        return "bare.json", json.dumps(scn, allow_nan=True)
    planner = draw(st.sampled_from([  # a planar and a 3-D map's options
        {"map": "thesis", "seed": 0, "start": None, "goal": None, "runs": 2,
         "angles_deg": [0.0, 30.0]},
        {"map": "wall_window", "model": "quadrotor", "seed": 0, "start": [2.0, 2.0, 2.0],
         "goal": [14.0, 7.0, 2.0], "runs": 2, "angles_deg": [0.0]}]))
    data = {"format": results.EXPORT_FORMAT, "scenario": {"model": "birotor", "duration": 1.0},
            "view": {"compare": False, "signals": None, "speed": 1.0}, "planner": planner}
    path = draw(st.sampled_from([
        ("format",), ("scenario",), ("view",), ("planner",), ("view", "compare"),
        ("view", "signals"), ("view", "speed"), ("view", "colour"), ("planner", "map"),
        ("planner", "seed"), ("planner", "start"), ("planner", "goal"), ("planner", "model"),
        ("planner", "runs"), ("planner", "angles_deg"), ("planner", "mapp"),
        ("scenario", "duration"), ("scenario", "weights"), ("scenario", "limits"),
        ("result",), ("extra",)]))
    target = data
    for key in path[:-1]:
        target = target[key]
    target[path[-1]] = draw(st.one_of(JUNK, POINTS) if path[-1] in ("start", "goal")
                            else JUNK)
    return "export.json", json.dumps(data, allow_nan=True)


@settings(max_examples=100, **FUZZ)
@given(import_files())
def test_import_refuses_with_a_message_or_loads(fuzz, session, case):
    filename, text = case
    with fuzz.case():
        before = session.settings.to_dict()
        ok = session.import_text(text, filename=filename)
        assert session.wait_idle(30)
        if ok:
            s = session.settings
            Scenario.from_dict(s.scenario_copy())
            assert s.planner["map"] in planner.list_maps(None)
            omap = planner_map(s.planner)  # its start and goal are free points of its map
            assert s.planner["model"] in (None, *PLANNER_VEHICLES[omap.dim])
            assert SPEED.low <= s.speed <= SPEED.high
        else:
            assert session.message.startswith("import: "), session.message
            assert session.settings.to_dict() == before


@settings(max_examples=60, **FUZZ)
@given(st.one_of(
    st.binary(max_size=300),
    st.sampled_from([b"\xff\xfe{}", b'{"model": "birotor"}\x00', b"\x80" * 10,
                     b"[" * 100_000, b'{"model": ' + b"9" * 5000 + b"}",
                     b"x = " + b"[" * 100_000, "model = 'bírotor'".encode("utf-16")]),
    st.text(max_size=100).map(lambda t: t.encode("utf-8"))),
    st.sampled_from(["a.json", "a.toml", "../../etc/passwd.json", "C:\\x\\a.toml", None, "",
                     "a.exe", "x" * 5000 + ".json"]))
def test_upload_refuses_with_a_message_or_loads(fuzz, session, content, name):
    with fuzz.case():
        before = session.settings.to_dict()
        ok = session.panels.files.import_upload(name, content)
        assert session.wait_idle(30)
        if not ok:
            assert session.message.startswith("import: "), session.message
            assert session.settings.to_dict() == before
        assert len(session.message) < 2000


def test_oversize_and_binary_uploads_are_refused(fuzz, session):
    good = json.dumps({"model": "birotor", "duration": 1.0}).encode()
    with fuzz.case():
        before = session.settings.to_dict()
        big = good[:-1] + b', "description": "' + b"x" * results.MAX_DOCUMENT_BYTES + b'"}'
        for name, content, expect in [
                ("big.json", big, "MiB"),
                ("bin.json", b"\x89PNG\r\n\x1a\n\x00\x00" + bytes(range(256)), "not UTF-8"),
                ("nul.toml", b'model = "birotor"\x00', "NUL"),
                ("deep.json", b"[" * 100_000 + b"]" * 100_000, "nested too deeply"),
                ("prog.py", good, "import takes"),
                ("s.json", "not bytes", "no file content")]:
            assert not session.panels.files.import_upload(name, content)
            assert session.message.startswith("import: file: ") and expect in session.message, \
                session.message
            assert session.settings.to_dict() == before
        # The shown name is the base name only: never a path.
        assert not session.panels.files.import_upload("../../secret/x.json", b"{")
        assert "'../" not in session.message and "x.json is not valid JSON" in session.message
        # A good file still loads.
        assert session.panels.files.import_upload("ok.json", good), session.message
        assert session.wait_idle(30)
        assert session.settings.model == "birotor"


def test_map_choice_is_a_shipped_name_never_a_path(fuzz, server, tmp_path):
    from planner.maps import load_shipped_map

    evil = tmp_path / "evil.json"
    evil.write_text(json.dumps({"bounds": [0, 5, 0, 5], "obstacles": [], "start": [1, 1],
                                "goal": [4, 4]}))
    s = make_session(server)
    try:
        with fuzz.case():
            before = s.settings.to_dict()
            for ref in (str(evil), str(tmp_path / "evil"), "../maps/thesis", "/etc/passwd",
                        "thesis.json", "", "THESIS"):
                s.panels.planner.set_options(map=ref, start=None, goal=None)
                assert s.wait_idle(30)
                assert s.message.startswith("planner.map: ") and "not a shipped map" in s.message
                assert s.settings.to_dict() == before
                with pytest.raises(ConfigError):
                    load_shipped_map(ref)
            for name in planner.list_maps(None):  # every shipped map is a valid choice
                s.panels.planner.set_options(map=name, start=None, goal=None, plan=False)
                assert s.settings.planner["map"] == name
            # A file (or the browser's stored settings) naming a path is refused as a whole.
            exported = _exported(s)
            exported["planner"]["map"] = str(evil)
            with pytest.raises(ConfigError) as err:
                Settings.from_dict(exported)
            assert err.value.field == "planner.map"
            keep = s.settings.to_dict()
            assert not s.import_text(json.dumps(exported), filename="x.json")
            assert "planner.map" in s.message and s.settings.to_dict() == keep
    finally:
        s.close()


def test_import_of_a_bare_result_json(fuzz, session):
    """A `workbench run --json` result imports (its scenario and the result itself)."""
    from workbench import run

    with fuzz.case():
        r = run(Scenario.from_dict({"model": "birotor", "duration": 1.0}))
        assert session.import_text(r.to_json(), filename="result.json"), session.message
        assert session.wait_idle(30)
        assert session.settings.scenario["model"] == "birotor"
        assert session.result is not None and session.result.scenario.duration == 1.0


def _broken_results() -> dict[str, dict]:
    from workbench import run

    r = json.loads(run(Scenario.from_dict({"model": "birotor", "duration": 1.0})).to_json())
    return {
        "t shorter than the states": {**r, "t": r["t"][:5]},
        "states shorter than t": {**r, "states": {k: v[:3] for k, v in r["states"].items()}},
        "metrics not tables": {**r, "metrics": {"x": 1}},
        "summary empty": {**r, "summary": {}},
    }


@pytest.mark.parametrize("case", ["t shorter than the states", "states shorter than t",
                                  "metrics not tables", "summary empty", "deeply nested"])
def test_import_text_refuses_a_malformed_result(server, case):
    s = make_session(server, "birotor")
    try:
        text = "[" * 100_000 if case == "deeply nested" else json.dumps(_broken_results()[case])
        before = s.settings.to_dict()
        assert not s.import_text(text, filename="result.json")
        assert s.message.startswith("import: ") and s.settings.to_dict() == before
    finally:
        s.close()
