"""A class on one server, in-process (issue 20.2): the browser that opens
``/?presenter=TOKEN`` is the presenter, a wrong token an ordinary session; a student who
ticks Follow presenter mirrors the presenter's vehicle, settings, results, plots, playback,
scene and tab, computed once (never re-run per follower), its own controls read-only and
its commands refused; unticking leaves it a copy to change, and the presenter is never
changed by a student. ``workbench serve --presenter-token`` / ``$WORKBENCH_PRESENTER_TOKEN``.

Sessions put their elements on the shared ``server.gui`` (no browser: test_browser.py has
two real ones); setting a handle's ``value`` is the browser's change (viser runs the
callback in this thread).
"""

from __future__ import annotations

import contextlib
import io
import time
from types import SimpleNamespace

import numpy as np
import pytest

import viser

from conftest import make_session
from models import ConfigError
from workbench.apps import cli
from workbench.apps import server as serve
from workbench.apps.gui import page
from workbench.apps.gui.app import WorkbenchApp
from workbench.apps.gui.classroom import Classroom
from workbench.apps.gui.panels import TITLES
from workbench.engine import closed_loop as engine

TOKEN = "class-token-42"


class _Page:
    """What the app uses of a viser client, on the server's shared GUI and scene, with a
    page that runs the workbench's scripts as a browser does: the query script stores
    ``query``; the others are kept in ``scripts``."""

    def __init__(self, server, client_id: int, query: str = "") -> None:
        self.client_id, self.gui, self.scene = client_id, server.gui, server.scene
        self.query = query
        self.storage: dict[str, str] = {}
        self.scripts: list[str] = []
        self.local_storage = SimpleNamespace(
            get_item=lambda key, timeout=None: self.storage.get(key),
            set_item=self.storage.__setitem__,
            remove_item=lambda key: self.storage.pop(key, None))
        self._websock_connection = SimpleNamespace(queue_message=self._run)
        self.camera = SimpleNamespace(position=None, look_at=None)

    def _run(self, message) -> None:
        self.scripts.append(message.source)
        mark = page.SCRIPT_MARK.match(message.source)
        if mark is not None and mark.group(1) == page.QUERY_KIND:
            self.storage[mark.group(2)] = self.query

    def add_notification(self, *a, **kw):
        return None

    def send_file_download(self, *a, **kw):
        return None

    def atomic(self):
        return contextlib.nullcontext()


@pytest.fixture
def room():
    hub = Classroom(TOKEN, poll_s=0.02)
    yield hub
    hub.stop()


@pytest.fixture
def presenter(server, room):
    s = make_session(server, classroom=room, presenter=True)
    room.join(s)
    yield s
    s.close()


def _student(server, room, *, follow: bool = True):
    s = make_session(server, classroom=room)
    room.join(s)
    if follow:
        s.panels.classroom.follow.value = True  # the browser's tick
        assert room.wait_idle(10)
    return s


def _controls(session) -> list:
    return [h for f in session.panels.features for h in f.controls()
            if not isinstance(h, viser.GuiButtonGroupHandle)]


def _wait(predicate, timeout: float) -> bool:
    deadline = time.monotonic() + timeout
    while not predicate():
        if time.monotonic() > deadline:
            return False
        time.sleep(0.02)
    return True


def _changed(presenter, room, handle, value) -> None:
    handle.value = value
    assert presenter.wait_idle(30) and room.wait_idle(10), presenter.message


# -- who is the presenter ------------------------------------------------------------------------
def test_the_token_makes_the_presenter_and_a_wrong_one_an_ordinary_session(server):
    app = WorkbenchApp(server, restore_timeout_s=0.1, presenter_token=TOKEN)
    try:
        pages = {"presenter": _Page(server, 8101, f"?presenter={TOKEN}"),
                 "wrong": _Page(server, 8102, "?presenter=class-token-43"),
                 "plain": _Page(server, 8103, ""),
                 "prefix": _Page(server, 8104, f"?presenter={TOKEN[:-1]}")}
        for p in pages.values():
            app._connect(p)
        sessions = {k: app.session_of(p.client_id) for k, p in pages.items()}
        assert all(s.wait_idle(30) for s in sessions.values())
        assert [k for k, s in sessions.items() if s.is_presenter] == ["presenter"]
        assert app.classroom.presenter is sessions["presenter"]
        for kind in ("wrong", "plain", "prefix"):  # ordinary: a checkbox, own runs
            s = sessions[kind]
            assert s.class_view().presenter_here and not s.following
            assert s.result is not None and s.result is not sessions["presenter"].result
        # the query was read through the page and its key removed again
        assert not any(k.startswith("workbench.query") for k in pages["plain"].storage)
        # the presenter's page reports its tabs
        assert any(page.SCRIPT_MARK.match(src).group(1) == "tabs"
                   for src in pages["presenter"].scripts)
    finally:
        app.stop()


@pytest.mark.parametrize("query, ok", [
    (f"?presenter={TOKEN}", True), (f"presenter={TOKEN}&x=1", True),
    (f"?x=1&presenter={TOKEN}", True), ("?presenter=", False), ("", False),
    (f"?presenter={TOKEN}x", False), (f"?presenter={TOKEN.upper()}", False),
    (f"?Presenter={TOKEN}", False)])
def test_only_the_exact_token_is_the_presenters(room, query, ok):
    assert room.is_presenter_query(query) is ok


# -- following -------------------------------------------------------------------------------------
def test_a_follower_mirrors_the_presenter_computed_once(server, room, presenter, monkeypatch):
    students = [_student(server, room) for _ in range(3)]
    try:
        runs = []
        real_run = engine.run
        monkeypatch.setattr(engine, "run", lambda scn, **kw: runs.append(scn) or
                            real_run(scn, **kw))
        before = [len(s.latencies_ms) for s in students]
        _changed(presenter, room, presenter.panels.weights.q["x"], -0.5)
        assert len(runs) == 1, "one run for the whole class"  # never re-run per follower
        r = presenter.result
        assert r.Q[0, 0] == pytest.approx(10 ** -0.5, rel=1e-3)
        shown = presenter.panels.results.plot.handle.figure
        for s, n in zip(students, before):
            assert s.result is r and s.settings == presenter.settings
            assert s.panels.weights.q["x"].value == pytest.approx(-0.5)  # its slider follows
            assert s.panels.results.plot.handle.figure is shown  # the same JSON, made once
            assert s.panels.results.metrics.content == presenter.panels.results.metrics.content
            assert s.panels.results.run_weights.content == \
                presenter.panels.results.run_weights.content
            assert len(s.latencies_ms) == n  # no run of its own was delivered
            assert "following the presenter" in s.message
        # the presenter sees who follows
        assert "3 students follow" in presenter.panels.classroom.note.content
        assert not presenter.panels.classroom.follow.visible
    finally:
        for s in students:
            s.close()


def test_followers_see_the_presenters_world_patched_in_place(server, room, presenter):
    """The world's traces (issue 19) are in the one shared figure: a follower is handed the
    presenter's figure with its gust, and a new gust peak (the same layout) replaces the
    traces' data in place — the disturbance's too — for the presenter and the followers."""
    s = _student(server, room)

    def push(figure) -> np.ndarray:
        (trace,) = [t for t in figure.data
                    if (t.get("meta") or {}).get("world") == "disturbance"]
        return np.asarray(trace["y"])
    try:
        _changed(presenter, room, presenter.panels.world.gust, True)
        plot = presenter.panels.results.plot
        shown = plot.handle.figure
        assert s.result is presenter.result and s.panels.results.plot.handle.figure is shown
        peak = presenter.result.disturbance_inputs.max()
        assert push(shown).max() == pytest.approx(peak, rel=0.02) and peak > 1.0
        layout = plot.figure.spec["layout"]
        _changed(presenter, room, presenter.panels.world.magnitude, -3.0)
        assert plot.figure.spec["layout"] is layout  # patched, not laid out anew
        shown = plot.handle.figure
        assert s.panels.results.plot.handle.figure is shown
        assert push(shown).min() == pytest.approx(-3.0, rel=0.02)
        assert push(shown).max() == 0.0
    finally:
        s.close()


def test_a_followers_controls_are_read_only_and_its_commands_refused(server, room, presenter):
    s = _student(server, room)
    try:
        controls = _controls(s)
        assert len(controls) > 30 and all(h.disabled for h in controls)
        assert not s.panels.classroom.follow.disabled  # the way out stays
        assert not s.panels.playback.scene.visible  # viser cannot disable a button group
        theirs = presenter.settings.to_dict()
        # what a browser could still send: a weight, a model, a planner job, a seek
        s.panels.weights.q["z"].value = 1.5
        s.panels.vehicle.model.value = TITLES["quadrotor"]
        s.panels.planner.fly.value = True
        s.panels.playback.time.value = 3.0
        assert s.wait_idle(10) and presenter.wait_idle(10) and room.wait_idle(10)
        assert "untick Follow presenter" in s.message
        assert s.settings == presenter.settings and presenter.settings.to_dict() == theirs
        assert s.planner.flight is None and s.panels.weights.q["z"].value == 0.0
        # a model switch of the presenter rebuilds the follower's controls, read-only too
        _changed(presenter, room, presenter.panels.vehicle.model, TITLES["quadrotor_appendage"])
        assert s.settings.model == "quadrotor_appendage"
        assert "theta_a" in s.panels.weights.q and s.result is presenter.result
        assert all(h.disabled for h in _controls(s))
    finally:
        s.close()


def test_unticking_gives_the_student_a_copy_the_presenter_never_sees(server, room, presenter):
    _changed(presenter, room, presenter.panels.weights.q["x"], -0.5)
    s = _student(server, room)
    try:
        assert s.result is presenter.result
        s.panels.classroom.follow.value = False
        assert room.wait_idle(10)
        assert not s.following and s.settings == presenter.settings
        assert s.settings is not presenter.settings  # a copy of its own
        assert not any(h.disabled for h in (s.panels.weights.q["z"], s.panels.vehicle.model,
                                            s.panels.planner.fly))
        assert s.panels.playback.scene.visible
        theirs, their_result = presenter.settings.to_dict(), presenter.result
        _changed(s, room, s.panels.weights.q["z"], 1.5)
        assert s.result is not their_result
        assert s.result.Q[0, 0] == pytest.approx(10 ** -0.5, rel=1e-3)  # from the copy
        assert s.result.Q[1, 1] == pytest.approx(10 ** 1.5, rel=1e-3)
        assert presenter.settings.to_dict() == theirs and presenter.result is their_result
        # the presenter changes on; the student who left is not dragged along
        _changed(presenter, room, presenter.panels.weights.q["x"], 0.5)
        assert s.result.Q[0, 0] == pytest.approx(10 ** -0.5, rel=1e-3)
        assert s.panels.weights.q["x"].value == pytest.approx(-0.5)
    finally:
        s.close()


def test_playback_view_and_planner_follow_the_presenter(server, room, presenter):
    s = _student(server, room)
    try:
        presenter.seek(2.5)
        s.tick(0.03)  # the animator's frame
        assert s.playback.time == pytest.approx(2.5) and not s.playback.playing
        assert s.panels.playback.time.value == pytest.approx(2.5)
        presenter.set_view("planner")
        presenter.planner_request("graph")
        assert presenter.wait_idle(30) and room.wait_idle(10)
        assert s.view_mode == "planner" and s.view._proot.visible
        assert s.planner.plan is presenter.planner.plan
        assert s.view.map_bounds == presenter.view.map_bounds
        assert s.panels.planner.md.content == presenter.panels.planner.md.content
    finally:
        s.close()


def test_the_presenters_tab_is_shown_on_the_followers_pages(server):
    app = WorkbenchApp(server, restore_timeout_s=0.1, presenter_token=TOKEN)
    app.classroom.poll_s = 0.02
    try:
        teacher, student = _Page(server, 8201, f"?presenter={TOKEN}"), _Page(server, 8202)
        app._connect(teacher)
        app._connect(student)
        s = app.session_of(student.client_id)
        p = app.session_of(teacher.client_id)
        assert s.wait_idle(30) and p.wait_idle(30)
        s.panels.classroom.follow.value = True
        key = page.SCRIPT_MARK.match(next(src for src in teacher.scripts
                                          if "workbench:tabs" in src)).group(2)
        teacher.storage[key] = "Design study"  # what the teacher's page reports
        assert _wait(lambda: any('["Design study"]' in src for src in student.scripts), 10)
        assert p.shown_tabs == ("Design study",) and s.shown_tabs == ("Design study",)
    finally:
        app.stop()


def test_followers_wait_when_the_presenter_leaves_and_follow_the_next(server, room):
    first = make_session(server, classroom=room, presenter=True)
    room.join(first)
    s = _student(server, room)
    second = None
    try:
        kept = s.result
        first.close()
        assert room.wait_idle(10)
        assert room.presenter is None and s.following and s.result is kept
        assert "waiting for the presenter" in s.panels.status.content
        second = make_session(server, "birotor", classroom=room, presenter=True)
        room.join(second)
        assert room.wait_idle(10)
        assert s.result is second.result and s.settings.model == "birotor"
    finally:
        s.close()
        if second is not None:
            second.close()


def test_a_session_without_a_class_shows_no_checkbox(server):
    s = make_session(server)
    try:
        assert not s.panels.classroom.follow.visible and not s.class_view().available
    finally:
        s.close()


# -- serve -----------------------------------------------------------------------------------------
def test_serve_takes_the_token_from_the_flag_the_variable_or_makes_one(monkeypatch):
    monkeypatch.delenv(serve.PRESENTER_TOKEN_ENV, raising=False)
    assert serve.presenter_token("my-class.2024") == ("my-class.2024", "--presenter-token")
    token, source = serve.presenter_token(None)
    assert source == "random" and serve.PRESENTER_TOKEN.fullmatch(token)
    assert serve.presenter_token(None)[0] != token
    monkeypatch.setenv(serve.PRESENTER_TOKEN_ENV, "from-the-env")
    assert serve.presenter_token(None) == ("from-the-env", "$WORKBENCH_PRESENTER_TOKEN")
    assert serve.presenter_token("flag-wins-1")[0] == "flag-wins-1"
    for bad, field in (("short", "--presenter-token"), ("has space s", "--presenter-token"),
                       ("a&b=c-long-enough", "--presenter-token")):
        with pytest.raises(ConfigError) as err:
            serve.presenter_token(bad)
        assert err.value.field == field and "8 to 128" in err.value.message
    monkeypatch.setenv(serve.PRESENTER_TOKEN_ENV, "x")
    with pytest.raises(ConfigError, match="WORKBENCH_PRESENTER_TOKEN"):
        serve.presenter_token(None)
    args = cli.build_parser().parse_args(["serve", "--presenter-token", "abcdefgh"])
    assert args.presenter_token == "abcdefgh"
    # the random token is printed in the presenter's URL; a chosen one is never echoed
    assert f"/?presenter={token}" in serve.presenter_line("http://127.0.0.1:8080", token,
                                                          "random")
    line = serve.presenter_line("http://127.0.0.1:8080", "secret-one", "--presenter-token")
    assert "secret-one" not in line and "/?presenter=" in line


def test_start_hands_the_token_to_the_class():
    with contextlib.redirect_stdout(io.StringIO()):
        srv, app = serve.start(port=0, presenter_token="given-token-1")
    try:
        assert app.classroom.token == "given-token-1"
        assert app.classroom.is_presenter_query("?presenter=given-token-1")
    finally:
        app.stop(), srv.stop()
