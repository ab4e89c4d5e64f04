"""Guided lessons (issue 20.3): the shipped data, the loader's checks, the headless handout
and its Markdown."""

import re
import subprocess
import sys
from pathlib import Path

import pytest

from models import ConfigError
from workbench.apps.cli import main
from workbench.apps.gui.settings import Settings
from workbench.engine import planning, run
from workbench.engine.scenario import Scenario
from workbench.reports import markdown
from workbench.reports.lessons import (LESSON_DIR, PLANNER_KEYS, RUNS, load_lesson,
                                       shipped_lessons)

ROOT = Path(__file__).resolve().parents[1]
SHIPPED = sorted(p.stem for p in (ROOT / "static" / "lessons").glob("*.toml"))


def test_the_five_lessons_of_the_issue_are_shipped_inside_the_package():
    assert LESSON_DIR.resolve() == (ROOT / "static" / "lessons").resolve()
    assert shipped_lessons() == tuple(SHIPPED)
    assert {"lqr_weights", "appendage_torque", "constraints_mpc", "ampc_large_tilt",
            "planning_boxes"} <= set(SHIPPED)
    assert '"static.lessons" = ["*.toml"]' in (ROOT / "pyproject.toml").read_text()


@pytest.mark.parametrize("name", SHIPPED)
def test_every_step_of_a_shipped_lesson_passes_the_engines_checks(name):
    lesson = load_lesson(name)
    assert lesson.title and len(lesson.steps) >= 3
    for before, step in zip((None,) + lesson.steps, lesson.steps):
        assert step.heading and step.text and step.look_at.text and step.run in RUNS
        assert step.changes or step.run != before.run, f"{name} step {step.number} is the " \
            "step before again"
        Scenario.from_dict(dict(step.scenario))  # the engine's own checks, once more
        if step.compare:
            Scenario.from_dict(step.comparison_scenario())
        if step.run in ("graph", "fly", "montecarlo"):
            assert sorted(step.planner) == sorted(PLANNER_KEYS)
            omap = step.planner_map()
            assert planning.vehicles_for(omap, step.planner["model"])[1] == step.planner_model()
        # A browser applies a step as one change: its settings document is a session's.
        settings = Settings.from_dict(step.document())
        assert settings.scenario == step.scenario and settings.compare == step.compare
        if step.run == "vehicle":
            assert settings.signals == (list(step.look_at.signals) or None)


def _write(tmp_path, text, name="bad"):
    path = tmp_path / f"{name}.toml"
    path.write_text(text, encoding="utf-8")
    return path


HEAD = 'title = "t"\n'
STEP = '[[steps]]\nheading = "h"\ntext = "t"\n[steps.look_at]\ntext = "l"\n'


def _step(settings="", step="", look=""):
    return (f'[[steps]]\nheading = "h"\ntext = "t"\n{step}[steps.settings]\n{settings}'
            f'[steps.look_at]\ntext = "l"\n{look}')


BAD = {
    "unknown step key": (HEAD + STEP.replace("heading", "hedaing"), "steps[0].hedaing"),
    "unknown settings key": (HEAD + STEP + _step("compre = true\n"), "steps[1].settings.compre"),
    "wrong-length weights": (HEAD + STEP + _step("weights = { Q = [1, 1] }\n"),
                             "steps[1].settings.weights.Q"),
    "zero duration": (HEAD + _step("duration = 0\n"), "steps[0].settings.duration"),
    "unknown state": (HEAD + STEP + STEP + _step("initial = { theta9 = 5 }\n"),
                      "steps[2].settings.initial.theta9"),
    "control horizon past the default prediction horizon":
        (HEAD + _step('controller = "mpc"\n') + _step("mpc = { Nc = 50 }\n"),
         "steps[1].settings.mpc.Nc"),
    "torque limit on a vehicle without a joint, after a model change":
        (HEAD + _step('model = "birotor"\n') + _step("limits = { tau_max = 2 }\n"),
         "steps[1].settings.limits.tau_max"),
    "compare not a bool": (HEAD + _step('compare = "yes"\n'), "steps[0].settings.compare"),
    "unknown map": (HEAD + _step('planner = { map = "atlantis" }\n', 'run = "graph"\n'),
                    "steps[0].settings.planner.map"),
    "start inside an obstacle": (HEAD + _step("planner = { start = [2, 7] }\n"),
                                 "steps[0].settings.planner.start"),
    "planar vehicle on a 3-D map":
        (HEAD + _step('planner = { map = "wall_window", model = "birotor" }\n'),
         "steps[0].settings.planner.model"),
    "unknown planner key": (HEAD + _step("planner = { sed = 3 }\n"),
                            "steps[0].settings.planner.sed"),
    "unknown signal": (HEAD + STEP + _step(look='signals = ["x", "theta3"]\n'),
                       "steps[1].look_at.signals"),
    "signals on a graph step": (HEAD + _step(step='run = "graph"\n', look='signals = ["x"]\n'),
                                "steps[0].look_at.signals"),
    "no look_at": (HEAD + '[[steps]]\nheading = "h"\ntext = "t"\n', "steps[0].look_at"),
    "unknown run": (HEAD + _step(step='run = "flight"\n'), "steps[0].run"),
    "no title": (STEP, "title"),
    "no steps": (HEAD, "steps"),
    "unknown top key": (HEAD + 'titel = "x"\n' + STEP, "titel"),
    "bad toml": ('title = "t\n', ""),
    "disturbances not a list": (HEAD + _step('disturbances = { kind = "gust" }\n'),
                                "steps[0].settings.disturbances"),
    "a bad event": (HEAD + _step('disturbances = [{ kind = "gust", axis = "roll", start = 1.0, '
                                 'duration = 0.5, magnitude = 1.0 }]\n'),
                    "steps[0].settings.disturbances[0].axis"),
    "noise not a table": (HEAD + _step("noise = 0.01\n"), "steps[0].settings.noise"),
    "noise on a state the vehicle lacks, after a model change":
        (HEAD + _step("noise = { theta2 = 0.5 }\n") + _step('model = "birotor"\n'
                                                           "noise = { theta9 = 1 }\n"),
         "steps[1].settings.noise.theta9"),
    "an unknown estimator": (HEAD + _step('estimator = { kind = "luenberger" }\n'),
                             "steps[0].settings.estimator.kind"),
}


@pytest.mark.parametrize("case", sorted(BAD))
def test_a_bad_lesson_is_one_line_naming_the_step_and_field(case, tmp_path, capsys):
    text, field = BAD[case]
    path = _write(tmp_path, text)
    expected = "lessons.bad" + (f".{field}" if field else "")
    with pytest.raises(ConfigError) as err:
        load_lesson(path)
    assert err.value.field == expected
    assert "\n" not in str(err.value)
    out = tmp_path / "out"
    assert main(["lesson", str(path), "--out", str(out)]) == 2
    stdout, stderr = capsys.readouterr()
    lines = stderr.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith(f"error: {expected}:"), stderr
    assert not out.exists()  # checked before anything runs


def test_a_typo_gets_a_suggestion():
    with pytest.raises(ConfigError) as err:
        from workbench.reports.lessons import lesson_from_dict

        lesson_from_dict({"title": "t", "steps": [{"heading": "h", "text": "t",
                                                   "settings": {"compre": True},
                                                   "look_at": {"text": "l"}}]}, "x")
    assert "did you mean 'compare'" in err.value.message


def test_each_step_applies_on_top_of_the_previous_one(tmp_path):
    text = HEAD + "".join([
        _step('model = "birotor_appendage"\ninitial = { theta1 = 5 }\nreference = { x = 1 }\n'
              'weights = { Q = [1, 1, 1, 0, 1, 1, 1, 0], R = [1, 1, 0.01] }\n'
              'planner = { map = "thesis", start = [2, 3] }\n'),
        _step("initial = { theta1 = 30 }\n"),                      # a table merges
        _step('controller = "mpc"\n'),                            # family change: weights go
        _step('model = "birotor"\n'),                             # carried over by name
        _step('planner = { map = "wall_window" }\n'),             # a new map: its own points
    ])
    steps = load_lesson(_write(tmp_path, text, "merge")).steps
    assert steps[1].scenario["initial"] == {"theta1": 30} and steps[1].scenario["reference"] \
        == {"x": 1}
    assert steps[1].scenario["weights"]["R"] == [1, 1, 0.01]
    assert steps[1].planner["start"] == [2, 3]
    assert "weights" not in steps[2].scenario and steps[2].scenario["controller"] == "mpc"
    assert steps[3].scenario["model"] == "birotor"
    assert steps[3].scenario["initial"] == {"theta1": 30}
    assert steps[4].planner["map"] == "wall_window" and steps[4].planner["start"] is None
    assert steps[4].planner_model() == "quadrotor_appendage"
    assert steps[3].changes == {"model": "birotor"}


GUST_EVENT = ('{ kind = "gust", axis = "x", start = 0.5, duration = 0.5, magnitude = %s }')


def test_the_world_merges_by_its_rules(tmp_path):
    """``noise``, ``estimator`` and ``plant_params`` merge key by key like every table; the
    ``disturbances`` list is replaced as a whole by a step that gives it (``[]`` calms the
    air); a reference's time table replaces that state's reference; a new model keeps the
    events and the noise on the states it has."""
    text = HEAD + "".join([
        _step("disturbances = [%s, %s]\nnoise = { x = 0.01, theta2 = 0.5 }\n"
              'estimator = { kind = "kalman" }\nplant_params = { m = 0.8 }\n'
              "reference = { x = 1.0, z = 0.5 }\n" % (GUST_EVENT % 2.0, GUST_EVENT % 3.0)),
        _step("disturbances = [%s]\nnoise = { theta1 = 0.5 }\n"
              'estimator = { kind = "ekf" }\nplant_params = { M = 1.6 }\n'
              "reference = { z = { t = [0.0, 1.0], value = [0.0, 0.5] } }\n"
              % (GUST_EVENT % 4.0)),
        _step('model = "birotor"\n'),
        _step("disturbances = []\n"),
    ])
    steps = load_lesson(_write(tmp_path, text, "world")).steps
    first, second, conventional, calm = (s.scenario for s in steps)
    assert [e["magnitude"] for e in first["disturbances"]] == [2.0, 3.0]
    assert [e["magnitude"] for e in second["disturbances"]] == [4.0]  # replaced, not merged
    assert second["noise"] == {"x": 0.01, "theta2": 0.5, "theta1": 0.5}
    assert second["estimator"] == {"kind": "ekf"}
    assert second["plant_params"] == {"m": 0.8, "M": 1.6}
    assert second["reference"] == {"x": 1.0, "z": {"t": [0.0, 1.0], "value": [0.0, 0.5]}}
    assert conventional["disturbances"] == second["disturbances"]
    assert conventional["noise"] == {"x": 0.01, "theta1": 0.5}  # θ2 is not the bi-rotor's
    assert "disturbances" not in Scenario.from_dict(dict(calm)).to_dict()


def test_a_step_under_a_gust_shows_its_world_figures_and_the_disturbance(tmp_path):
    """A compare step meeting a gust: its table holds the world's figures of both runs as
    the engine computed them, and its plot the applied force as a trace of its own."""
    from workbench.reports.handout import run_step

    text = HEAD + _step('duration = 2.0\ncontroller = "ampc"\ncompare = true\n'
                        "disturbances = [%s]\n" % (GUST_EVENT % 4.0),
                        look='signals = ["x", "theta1"]\n')
    step = load_lesson(_write(tmp_path, text, "gusty")).steps[0]
    outcome = run_step(step)
    assert outcome.ok and len(outcome.rows) == 2
    results = [run(Scenario.from_dict(dict(step.scenario))),
               run(Scenario.from_dict(step.comparison_scenario()))]
    for row, r in zip(outcome.rows, results):
        cells = dict(zip(outcome.header, row))
        assert cells["body angle RMS (°)"] == f"{r.summary['body_angle_rms_deg']:.2f}"
        assert cells["body-angle peak (°)"] == f"{r.summary['disturbance_peak_deg']:.2f}"
        assert cells["position peak (m)"] == f"{r.summary['disturbance_peak_m']:.3f}"
        assert "estimate RMS (m)" not in cells  # no estimator ran
    fig = outcome.figures[0]
    titles = [a.text for a in fig.layout.annotations]
    assert titles[-1] == "disturbance x (N)"  # after the states and inputs
    axis = f"x{len(titles)}"
    traces = [t for t in fig.data if t.xaxis == axis]
    assert len(traces) == 2
    for trace, r in zip(traces, results):
        assert list(trace.y) == list(r.disturbance_inputs[:, 0])
        assert max(trace.y) == pytest.approx(4.0, rel=1e-3)  # the gust's peak, for both
    calm = load_lesson(_write(tmp_path, HEAD + _step("duration = 1.0\n"), "calm")).steps[0]
    still = run_step(calm)
    assert "body angle RMS (°)" not in still.header
    assert not any(a.text.startswith("disturbance") for a in still.figures[0].layout.annotations)


HANDOUT = """title = "A short <lesson>"
description = "Two vehicles, a map."

[[steps]]
heading = "Compare <b>them</b>"
text = "Both *tilted* 10°."
[steps.settings]
model = "birotor_appendage"
duration = 1.0
initial = { theta1 = 10 }
compare = true
[steps.look_at]
text = "x and θ1."
signals = ["x", "theta1", "tau"]

[[steps]]
heading = "Only words"
run = "none"
text = "Nothing runs here."
[steps.look_at]
text = "The text."

[[steps]]
heading = "The graph"
run = "graph"
text = "The cover."
[steps.settings.planner]
map = "thesis"
[steps.look_at]
text = "The orange boxes."
"""


def _sections(page):
    return re.findall(r"<section id='step-(\d+)'>(.*?)</section>", page, flags=re.S)


@pytest.mark.slow
def test_the_handout_is_one_self_contained_page_with_every_step(tmp_path):
    path = _write(tmp_path, HANDOUT, "short")
    out = tmp_path / "handout"
    p = subprocess.run([sys.executable, "-m", "workbench", "lesson", str(path), "--out",
                        str(out)], cwd=tmp_path, capture_output=True, text=True, timeout=300,
                       env={"MPLBACKEND": "Agg", "PATH": "/usr/bin:/bin",
                            "PYTHONPATH": str(ROOT)})
    assert p.returncode == 0, p.stderr
    page = (out / "index.html").read_text(encoding="utf-8")
    assert "<h1>A short &lt;lesson&gt;</h1>" in page
    sections = _sections(page)
    assert [n for n, _ in sections] == ["1", "2", "3"]
    for heading in ("Compare &lt;b&gt;them&lt;/b&gt;", "Only words", "The graph"):
        assert heading in page
    figures = {n: body.count('class="plotly-graph-div"') for n, body in sections}
    assert figures["1"] >= 1 and figures["3"] >= 1 and figures["2"] == 0
    assert "<em>tilted</em>" in sections[0][1]
    assert "birotor (thesis, lqr)" in sections[0][1]  # the comparison vehicle flew
    # plotly.js inlined once, nothing loaded from elsewhere
    assert not re.search(r"<script[^>]*\bsrc\s*=", page)
    assert page.count("plotly.js v") == 1
    progress = [line for line in p.stderr.splitlines() if line.startswith("step ")]
    assert [line.split(":")[0] for line in progress] == ["step 1/3", "step 2/3", "step 3/3"]


@pytest.mark.slow
def test_a_step_that_does_not_end_ok_is_exit_3_and_said_in_the_handout(tmp_path, capsys):
    text = HEAD + _step('duration = 5.0\ninitial = { theta1 = 45 }\n'
                        'reference = { x = 1, z = 1 }\n')
    out = tmp_path / "out"
    assert main(["lesson", str(_write(tmp_path, text, "tips")), "--out", str(out)]) == 3
    page = (out / "index.html").read_text(encoding="utf-8")
    assert "Not every run ended as it should" in page and "diverged" in page
    assert "NOT OK" in capsys.readouterr().err


def test_list_names_every_shipped_lesson_with_its_title(capsys):
    assert main(["lesson", "--list"]) == 0
    out = capsys.readouterr().out.splitlines()
    assert [line.split()[0] for line in out] == SHIPPED
    assert any("LQR weights" in line for line in out)
    assert main(["lesson", "lqr_weights"]) == 0  # checks it and lists its steps
    assert "1. The thesis' weights" in capsys.readouterr().out


@pytest.mark.parametrize("args, field", [(["lesson"], "lesson"),
                                         (["lesson", "lqr_weight"], "lesson")])
def test_a_missing_or_unknown_lesson_is_exit_2(args, field, capsys):
    assert main(args) == 2
    err = capsys.readouterr().err
    assert err.startswith(f"error: {field}:") and len(err.strip().splitlines()) == 1
    if len(args) > 1:
        assert "did you mean 'lqr_weights'" in err


def test_markdown_renders_the_subset_and_escapes_everything_else():
    html = markdown.to_html(
        "A <script>alert(1)</script> **bold** and *em* with `<i>code</i>`, "
        "[ok](https://example.org/a?b=1&c=2) and [bad](javascript:alert(1)) "
        "[worse](JavaScript:void) <img src=x onerror=alert(1)>\n\n"
        "- one\n- two\n  continued\n\n1. first\n2. second\n\nstate_name and x_dot stay.")
    assert "<script" not in html and "<img" not in html and "<i>" not in html
    assert "&lt;script&gt;alert(1)&lt;/script&gt;" in html
    assert "<strong>bold</strong>" in html and "<em>em</em>" in html
    assert "<code>&lt;i&gt;code&lt;/i&gt;</code>" in html
    assert '<a href="https://example.org/a?b=1&amp;c=2">ok</a>' in html
    assert "href=\"javascript" not in html.lower() and "worse" in html
    assert "<ul><li>one</li><li>two continued</li></ul>" in html
    assert "<ol><li>first</li><li>second</li></ol>" in html
    assert "<p>state_name and x_dot stay.</p>" in html
    assert html.count("<p>") == 2


def test_an_installation_without_its_lessons_says_so(tmp_path, monkeypatch, capsys):
    from workbench.reports import lessons

    monkeypatch.setattr(lessons, "LESSON_DIR", tmp_path)
    for args in (["lesson", "--list"], ["lesson", "lqr_weights"]):
        assert main(args) == 2, args
        out, err = capsys.readouterr()
        assert out == "" and err.startswith("error: lesson: no shipped lessons in "), err
        assert "lacks its data" in err and str(tmp_path) in err
