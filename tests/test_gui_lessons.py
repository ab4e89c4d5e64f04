"""The Lessons tab (issue 20.3, the browser's half): choose a shipped lesson, Back / Next;
each step's settings are applied as one change of settings (checked as an import is) and
run like any other change, its heading, text and what to look at shown beside the plot; the
presenter's step is followed. In-process: a handle's ``value`` set here is the browser's
change."""

from __future__ import annotations

import copy
from types import SimpleNamespace

import pytest

from conftest import make_session
from workbench.apps.gui.classroom import Classroom
from workbench.apps.gui.panels.lessons import NO_LESSON, shipped_titles
from workbench.engine.scenario import Scenario
from workbench.reports.lessons import list_lessons, load_lesson


@pytest.fixture
def session(server):
    s = make_session(server)
    yield s
    s.close()


def _same_run(result, step) -> bool:
    """Whether ``result`` is the run of ``step``'s scenario (both normalised)."""
    return Scenario.from_dict(copy.deepcopy(step.scenario)).to_dict() == \
        result.scenario.to_dict()


def _choose(session, title: str) -> None:
    session.panels.lessons.choice.value = title  # the browser's pick
    assert session.wait_idle(60), session.message


def test_the_tab_lists_every_shipped_lesson(session):
    titles = [title for _, title in list_lessons()]
    assert len(titles) >= 5 and list(session.panels.lessons.choice.options) == \
        [NO_LESSON, *titles]
    assert shipped_titles() == tuple(list_lessons())


def test_a_lesson_steps_through_its_settings_with_next_and_back(session):
    lesson = load_lesson("lqr_weights")
    panel = session.panels.lessons
    _choose(session, lesson.title)
    step = lesson.steps[0]
    assert session.lesson.index == 0 and _same_run(session.result, step), session.message
    assert f"step 1 of {len(lesson.steps)}" in panel.where.content
    assert step.heading in panel.text.content and step.text[:40] in panel.text.content
    assert panel.look.content == f"**What to look at:** {step.look_at.text}"
    assert session.settings.signals == list(step.look_at.signals)
    assert panel.plot.handle.visible and panel.plot.figure is not None
    # the controls show the step's settings like any other change
    assert session.panels.weights.q["theta2"].value == session.panels.weights.q["theta2"].min

    panel.next.value = True  # Next
    assert session.wait_idle(60)
    assert session.lesson.index == 1 and _same_run(session.result, lesson.steps[1])
    assert lesson.steps[1].heading in panel.text.content
    assert session.result.R[2, 2] == pytest.approx(0.1)
    assert session.panels.results.plot.figure.data[0]["y"] is not None

    panel.back.value = True  # Back
    assert session.wait_idle(60)
    assert session.lesson.index == 0 and _same_run(session.result, step)


def test_quick_clicks_run_only_the_newest_step_and_the_ends_are_refused(session):
    lesson = load_lesson("lqr_weights")
    _choose(session, lesson.title)
    for _ in range(3):
        assert session.lesson_step(1)  # faster than the runs: the newest wins
    assert session.wait_idle(60)
    assert session.lesson.index == 3 and _same_run(session.result, lesson.steps[3])
    while session.lesson.index < len(lesson.steps) - 1:
        assert session.lesson_step(1)
    assert session.wait_idle(60)
    before, runs = session.settings.to_dict(), session.runs_done
    assert not session.lesson_step(1)
    assert "no step" in session.message
    assert session.settings.to_dict() == before and session.runs_done == runs


def test_a_planner_step_runs_its_planner_job(session):
    lesson = load_lesson("planning_boxes")
    assert lesson.steps[0].run == "graph" and lesson.steps[3].planner["map"] != "thesis"
    _choose(session, lesson.title)
    assert session.view_mode == "planner" and session.planner.plan is not None
    assert session.planner.plan.found, session.message
    assert not session.panels.lessons.plot.handle.visible  # a planner step has no plot
    for _ in range(3):
        session.lesson_step(1)
        assert session.wait_idle(120), session.message
    step = lesson.steps[3]
    assert session.settings.planner["map"] == step.planner["map"]
    assert session.planner.omap.name == step.planner["map"]
    assert session.planner.flight is not None  # a "fly" step flew it


def test_a_name_that_is_not_shipped_is_refused_and_never_read(session, tmp_path):
    lesson_file = tmp_path / "mine.toml"
    lesson_file.write_text((load_lesson("lqr_weights").source).read_text())
    before = session.settings.to_dict()
    for sent in (str(lesson_file), "../../etc/passwd", "no_such_lesson"):
        session.panels.lessons.choice.value = sent  # a browser can send any string
        assert session.wait_idle(10)
        assert "is not a shipped lesson" in session.message and session.lesson is None
        assert session.settings.to_dict() == before


def test_a_step_the_engine_refuses_is_a_message_and_the_settings_stay(session):
    good = load_lesson("lqr_weights")
    bad_document = good.steps[0].document()
    bad_document["scenario"]["duration"] = -3.0
    step = SimpleNamespace(number=1, heading="bad", text="", run="vehicle",
                           look_at=SimpleNamespace(text="", signals=()),
                           document=lambda: copy.deepcopy(bad_document))
    lesson = SimpleNamespace(name="bad", title="A bad lesson", steps=(step,))
    before, runs = session.settings.to_dict(), session.runs_done
    assert not session._go(lesson, 0)
    assert session.message.startswith("duration:"), session.message
    assert session.settings.to_dict() == before and session.runs_done == runs
    assert session.lesson is None


def test_the_presenters_step_is_followed(server):
    room = Classroom("class-token-42", poll_s=0.02)
    presenter = make_session(server, classroom=room, presenter=True)
    student = make_session(server, classroom=room)
    try:
        room.join(presenter), room.join(student)
        student.panels.classroom.follow.value = True
        lesson = load_lesson("appendage_torque")
        _choose(presenter, lesson.title)
        presenter.lesson_step(1)
        assert presenter.wait_idle(60) and room.wait_idle(10)
        assert student.lesson == presenter.lesson and student.lesson.index == 1
        for part in ("where", "text", "look"):
            assert getattr(student.panels.lessons, part).content == \
                getattr(presenter.panels.lessons, part).content
        assert student.result is presenter.result and _same_run(student.result,
                                                               lesson.steps[1])
        assert student.panels.lessons.choice.value == lesson.title
        assert student.panels.lessons.next.disabled and student.panels.lessons.choice.disabled
        # a follower's Next is refused; the presenter stays on its step
        student.panels.lessons.next.value = True
        assert student.wait_idle(10) and presenter.lesson.index == 1
        assert "untick Follow presenter" in student.message
    finally:
        student.close(), presenter.close()
        room.stop()
