"""End to end in a real headless Chromium: page → 3-D canvas → first result → move a
Q-weight slider (its number box) → a new result arrives (plot data and metrics change),
while a second browser's session stays as it was. A screenshot of every run goes to
``test-output/``.

Needs Debian's ``chromium`` (/usr/bin/chromium) and Playwright's Python package (its own
browser download does not work on these machines). Without them the test skips locally
and fails when ``CI`` is set.
"""

from __future__ import annotations

import contextlib
import os
import time
from pathlib import Path
from typing import Any, Iterator

from browser_support import (ARGS, CHROMIUM, METRICS, OUT, PLOT_DATA, PLOTLY_LOG, SHOWN_TAB,
                             TIMEOUT_MS, labelled_input, number_box, plotly_log,
                             require_browser, script_errors, slider_thumb, wait_until)
from workbench.apps.gui.settings import Settings


def test_slider_change_in_the_browser_brings_a_new_result():
    sync_playwright = require_browser()
    from playwright.sync_api import TimeoutError as PlaywrightTimeout

    from workbench.apps.server import start

    server, app = start(host="127.0.0.1", port=0)
    url = f"http://127.0.0.1:{server.get_port()}/"
    OUT.mkdir(exist_ok=True)
    shot = OUT / f"browser-{time.strftime('%Y%m%d-%H%M%S')}-{os.getpid()}.png"
    try:
        with sync_playwright() as pw:
            browser = pw.chromium.launch(executable_path=CHROMIUM, args=ARGS, headless=True)
            try:
                page = browser.new_page(viewport={"width": 1100, "height": 720})
                page.set_default_timeout(TIMEOUT_MS)
                # a second browser (own context: own localStorage), loading alongside; its
                # session must stay untouched by the first one's sliders
                other = browser.new_context(viewport={"width": 480, "height": 360}).new_page()
                other.set_default_timeout(TIMEOUT_MS)
                page.goto(url)
                wait_until(lambda: app.live_sessions(), 60, "the first browser's session")
                (session,) = app.live_sessions()
                other.goto(url)
                page.locator('canvas[data-engine^="three.js"]').first.wait_for(
                    state="attached", timeout=TIMEOUT_MS)
                wait_until(lambda: len([s for s in app.live_sessions() if s.runs_done]) >= 2,
                            60, "both browsers' first runs")
                second = next(s for s in app.live_sessions() if s is not session)
                # Pause playback (each run plays once): software WebGL redraws every
                # animated frame, and two cores serve the browsers, the server and the test.
                if session.playback.playing:
                    try:
                        page.get_by_role("button", name="Pause").dispatch_event("click",
                                                                                timeout=5000)
                    except PlaywrightTimeout:
                        pass  # it has finished playing meanwhile
                wait_until(lambda: not session.playback.playing, 30, "playback to stop")
                page.wait_for_function(f"() => ({PLOT_DATA})().length > 10",
                                       timeout=TIMEOUT_MS)
                page.wait_for_function(f"() => ({METRICS})().length > 0", timeout=TIMEOUT_MS)
                plot_before, metrics_before = page.evaluate(PLOT_DATA), page.evaluate(METRICS)
                second_runs = second.runs_done

                box = number_box(page, "Q·x")
                box.fill("-0.5")  # log₁₀ weight: Q[x] = 0.316
                box.press("Enter")
                wait_until(lambda: session.result is not None
                            and abs(session.result.Q[0, 0] - 10 ** -0.5) < 1e-3, 30,
                            "the engine to re-run with the new weight")
                page.wait_for_function(f"before => ({PLOT_DATA})() !== before", arg=plot_before,
                                       timeout=TIMEOUT_MS)
                page.wait_for_function(f"before => ({METRICS})() !== before",
                                       arg=metrics_before, timeout=TIMEOUT_MS)
                page.screenshot(path=str(shot))

                assert second.runs_done == second_runs
                # the other session keeps its own (default) weights
                assert (second.settings.scenario.get("weights")
                        == Settings().scenario.get("weights"))
                assert number_box(other, "Q·x").input_value() == "0"
                assert number_box(page, "Q·x").input_value() == "-0.5"
            finally:
                browser.close()
    finally:
        app.stop()
        server.stop()
    assert shot.exists() and shot.stat().st_size > 10_000


@contextlib.contextmanager
def _one_page(kind: str, *, height: int, **serve: Any) -> Iterator[tuple[Any, Any, Any, Path]]:
    """A server (``serve``: :func:`workbench.apps.server.start`'s options), headless Chromium and
    one page on it, logging plotly.js calls; yields (app, the page's session, page, the
    screenshot's path). Afterwards the page's script errors (less the logged upstream race)
    fail the test, and so does a missing screenshot."""
    sync_playwright = require_browser()

    from workbench.apps.server import start

    server, app = start(host="127.0.0.1", port=0, **serve)
    url = f"http://127.0.0.1:{server.get_port()}/"
    OUT.mkdir(exist_ok=True)
    shot = OUT / f"browser-{kind}-{time.strftime('%Y%m%d-%H%M%S')}-{os.getpid()}.png"
    errors: list[str] = []
    log: list = []
    try:
        with sync_playwright() as pw:
            browser = pw.chromium.launch(executable_path=CHROMIUM, args=ARGS, headless=True)
            try:
                page = browser.new_page(viewport={"width": 1100, "height": height})
                page.set_default_timeout(TIMEOUT_MS)
                page.on("pageerror", lambda exc: errors.append(str(exc)))
                page.add_init_script(PLOTLY_LOG)
                page.goto(url)
                wait_until(lambda: app.live_sessions(), 60, "the browser's session")
                (session,) = app.live_sessions()
                yield app, session, page, shot
                log = plotly_log(page)
            finally:
                browser.close()
    finally:
        app.stop()
        server.stop()
    assert not script_errors(errors, log), (errors, log)
    assert shot.exists() and shot.stat().st_size > 10_000


def test_a_3d_map_picked_in_the_browser_is_planned_flown_and_drawn():
    """Planner tab → map dropdown → wall_window: the session plans on the 3-D map, the
    [x, y, z] start/goal boxes appear, Run plan flies the quadrotor, and the page draws the
    batched node mesh, screen-width lines and the vehicle without a script error."""
    with _one_page("3d", height=720) as (app, session, page, shot):
        wait_until(lambda: session.runs_done and session.planner.plan is not None,
                    60, "the first run and graph")
        page.get_by_role("tab", name="Planner").click()  # the planner's controls are there
        page.locator("xpath=//label[normalize-space(text())='map']"
                     "/ancestor::div[contains(@class,'mantine-Flex-root')][1]"
                     "//input").first.click()
        page.get_by_role("option", name="wall_window").click()
        wait_until(lambda: session.planner.omap.dim == 3, 30, "the 3-D map's graph")
        page.locator("xpath=//label[normalize-space(text())='start (x, y, z)']"
                     ).wait_for(state="visible")
        page.get_by_role("button", name="Run plan (A-MPC flight)").click()
        wait_until(lambda: session.planner.flight is not None, 60, "the flight")
        assert session.planner.flight["model"] == "quadrotor_appendage"
        page.wait_for_timeout(2000)  # a few frames of playback
        page.screenshot(path=str(shot))


def test_a_lesson_in_the_browser_steps_through_its_settings():
    """Lessons tab → a lesson → its first step is applied and run, its heading and text
    beside the plot; Next → the next step's settings run and its text shows."""
    from workbench.reports.lessons import load_lesson

    lesson = load_lesson("lqr_weights")
    with _one_page("lesson", height=900) as (app, session, page, shot):
        wait_until(lambda: session.runs_done, 60, "the first run")
        session.set_playing(False)
        page.get_by_role("tab", name="Lessons").click()
        page.locator("xpath=//label[normalize-space(text())='lesson']"
                     "/ancestor::div[contains(@class,'mantine-Flex-root')][1]"
                     "//input").first.click()
        page.get_by_role("option", name=lesson.title).click()
        wait_until(lambda: session.lesson is not None and session.result.R[2, 2] == 0.01,
                   60, "the lesson's first step")
        page.get_by_role("heading", name=lesson.steps[0].heading).wait_for()
        page.wait_for_function(f"() => ({PLOT_DATA})().length > 10")
        before = page.evaluate(PLOT_DATA)
        page.get_by_role("button", name="Next").click()
        wait_until(lambda: session.lesson.index == 1 and session.result.R[2, 2] == 0.1
                   and not session.worker.running_kind, 60, "the second step")
        page.get_by_role("heading", name=lesson.steps[1].heading).wait_for()
        page.get_by_text("step 2 of", exact=False).first.wait_for()
        page.wait_for_function(f"before => ({PLOT_DATA})() !== before", arg=before)
        page.screenshot(path=str(shot))


HEATMAP = """() => Array.from(document.querySelectorAll('.js-plotly-plot'))
    .flatMap(gd => (gd.data || []).filter(d => d.type === 'heatmap'))
    .flatMap(d => Array.from(d.text || []).flat())
    .filter(t => /^([0-9]+[.][0-9]+|∞)$/.test(String(t))).length"""
"""How many heatmap cells the page shows a ratio in."""


def test_a_design_study_run_in_the_browser_draws_its_heatmap_and_loads_a_cell():
    """Design study tab → Run: the study runs in the server's engine workers, the page
    draws the benefit heatmap (4 × 4 cells); the cell picker → Load this case: the cell
    flies beside its partner (compare on), without a script error."""
    # engine_processes=1: in worker processes, as `serve` runs it
    with _one_page("study", height=900, engine_processes=1) as (app, session, page, shot):
        wait_until(lambda: session.runs_done, 60, "the first run")
        page.get_by_role("tab", name="Design study").click()
        remote = app.engine_pool.remote_runs
        page.get_by_role("button", name="Run design study").click()
        wait_until(lambda: session.study is not None and session.study.complete, 60,
                    "the design study")
        assert len(session.study.rows) == 16, session.message
        assert app.engine_pool.remote_runs >= remote + session.study.runs
        page.wait_for_function(f"() => ({HEATMAP})() === 16", timeout=TIMEOUT_MS)
        page.locator("xpath=//label[normalize-space(text())="
                     "'cell: appendage mass (kg)']/ancestor::div[contains(@class,"
                     "'mantine-Flex-root')][1]//input").first.click()
        page.get_by_role("option", name="0.5", exact=True).click()
        wait_until(lambda: session.panels.study.pick[0].value == "0.5", 30,
                    "the picked cell")
        page.get_by_role("button", name="Load this case (with its partner)").click()
        wait_until(lambda: session.partner is not None
                    and session.result.scenario.params == {"m": 0.5}, 60,
                    "the cell and its partner")
        assert session.settings.compare
        page.wait_for_timeout(1000)
        page.screenshot(path=str(shot))


def test_only_the_logged_upstream_purge_race_is_forgiven():
    race = "TypeError: Cannot read properties of undefined (reading '_redrawFromAutoMarginCount')"
    other = "TypeError: x is undefined"
    raced = [[10, "react", True, 0, 7], [300, "purge", False, 0, 0], [305, "react", True, 601, 7]]
    assert script_errors([race, other], raced) == [other]
    assert script_errors([race], [[10, "react", True, 0, 7]]) == [race]  # no purge logged
    never_redrawn = raced[:2] + [[305, "react", True, 0, 7]]
    assert script_errors([race], never_redrawn) == [race]


def test_a_student_follows_the_presenter_in_a_second_browser():
    """Two real browsers on a server with a presenter token: the teacher's page
    (``?presenter=TOKEN``) is the presenter; the student's, opened with a wrong token, is an
    ordinary session that ticks Follow presenter. The teacher moves a weight: the student's
    plot and slider follow, the student's controls are disabled, the teacher's tab is shown
    on the student's page; unticking and changing a weight there leaves the teacher's
    session as it was."""
    sync_playwright = require_browser()
    from workbench.apps.server import start

    token = "teacher-token-20"
    server, app = start(host="127.0.0.1", port=0, presenter_token=token)
    url = f"http://127.0.0.1:{server.get_port()}/"
    OUT.mkdir(exist_ok=True)
    shot = OUT / f"browser-follow-{time.strftime('%Y%m%d-%H%M%S')}-{os.getpid()}.png"
    errors: dict[str, list[str]] = {"teacher": [], "student": []}
    logs: dict[str, list] = {"teacher": [], "student": []}
    try:
        with sync_playwright() as pw:
            browser = pw.chromium.launch(executable_path=CHROMIUM, args=ARGS, headless=True)
            try:
                teacher = browser.new_context(viewport={"width": 1100, "height": 720}).new_page()
                student = browser.new_context(viewport={"width": 1100, "height": 720}).new_page()
                for who, page in (("teacher", teacher), ("student", student)):
                    page.set_default_timeout(TIMEOUT_MS)
                    page.on("pageerror", lambda exc, who=who: errors[who].append(str(exc)))
                    page.add_init_script(PLOTLY_LOG)
                teacher.goto(f"{url}?presenter={token}")
                wait_until(lambda: app.classroom.presenter is not None, 60, "the presenter")
                presenter = app.classroom.presenter
                student.goto(f"{url}?presenter=not-the-token")
                wait_until(lambda: len(app.live_sessions()) == 2
                           and all(s.runs_done for s in app.live_sessions()), 60,
                           "both browsers' first runs")
                follower = next(s for s in app.live_sessions() if s is not presenter)
                assert not follower.is_presenter  # a wrong token: an ordinary session
                # playback off in both (software WebGL redraws every animated frame)
                presenter.set_playing(False)
                follower.set_playing(False)
                student.wait_for_function(f"() => ({PLOT_DATA})().length > 10")
                labelled_input(student, "Follow presenter").check()
                wait_until(lambda: follower.following and app.classroom.wait_idle(5), 30,
                           "the student to follow")
                before = student.evaluate(PLOT_DATA)

                box = number_box(teacher, "Q·x")
                box.fill("-0.5")
                box.press("Enter")
                wait_until(lambda: abs(presenter.result.Q[0, 0] - 10 ** -0.5) < 1e-3, 30,
                           "the presenter's run")
                student.wait_for_function(f"before => ({PLOT_DATA})() !== before",
                                          arg=before)
                thumb = slider_thumb(student, "Q·x")
                thumb.wait_for(state="attached")
                student.wait_for_function("e => e.getAttribute('aria-valuenow') === '-0.5'",
                                          arg=thumb.element_handle())
                assert follower.result is presenter.result
                assert number_box(student, "Q·x").input_value() == "-0.5"
                assert thumb.get_attribute("aria-disabled") == "true"  # read-only
                assert slider_thumb(teacher, "Q·x").get_attribute("aria-disabled") != "true"
                assert labelled_input(student, "compare vehicles").is_disabled()
                # what the page still lets through (viser's number box beside a slider) is
                # refused by the server and put back
                typed = number_box(student, "Q·z")
                typed.fill("2")
                typed.press("Enter")
                student.wait_for_function(
                    "e => e.value === '0'", arg=typed.element_handle())
                assert presenter.settings.weights()[0][1] == 1.0
                assert "untick Follow presenter" in follower.message
                # the teacher opens the Design study tab: the student's page shows it
                teacher.get_by_role("tab", name="Design study").click()
                student.wait_for_function(SHOWN_TAB, arg="Design study")
                student.screenshot(path=str(shot))

                # untick: the student's own session, from the teacher's settings
                labelled_input(student, "Follow presenter").uncheck()
                wait_until(lambda: not follower.following, 30, "the student to stop following")
                theirs, their_result = presenter.settings.to_dict(), presenter.result
                mine = number_box(student, "Q·z")
                mine.wait_for(state="visible")
                assert mine.is_enabled()
                mine.fill("1.5")
                mine.press("Enter")
                wait_until(lambda: follower.result is not their_result
                           and abs(follower.result.Q[1, 1] - 10 ** 1.5) < 1e-2, 30,
                           "the student's own run")
                assert abs(follower.result.Q[0, 0] - 10 ** -0.5) < 1e-3  # from the copy
                assert presenter.settings.to_dict() == theirs
                assert presenter.result is their_result
                assert number_box(teacher, "Q·z").input_value() == "0"
                logs = {"teacher": plotly_log(teacher), "student": plotly_log(student)}
            finally:
                browser.close()
    finally:
        app.stop()
        server.stop()
    for who in errors:  # each page's errors against its own plotly log
        assert not script_errors(errors[who], logs[who]), (who, errors[who], logs[who])
    assert shot.exists() and shot.stat().st_size > 10_000
