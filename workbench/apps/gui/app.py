"""The viser application: one :class:`Session` per browser, a store that keeps settings
and results across dropped connections, one animator thread for playback, and the class
(:class:`~.classroom.Classroom`: the presenter and the students who follow it)."""

from __future__ import annotations

import collections
import contextlib
import copy
import json
import secrets
import threading
import time
from dataclasses import dataclass, field
from typing import Any

from . import page
from .classroom import Classroom
from .scene import CAMERAS
from .session import SETTINGS_KEY, Session
from .settings import Settings

TOKEN_KEY = "workbench.token"
"""The browser's localStorage key of its session token."""


@dataclass
class Saved:
    """What outlives a browser connection."""

    settings: Settings
    result: Any = None
    partner: Any = None
    study: Any = None
    """The last design study (:class:`~.settings.study_record.StudyRecord`)."""
    saved_at: float = field(default_factory=time.time)


class SessionStore:
    """Settings and last good results by browser token (kept in the browser's
    localStorage), newest ``capacity`` kept; a reload or a dropped connection resumes."""

    def __init__(self, capacity: int = 200) -> None:
        self.capacity = capacity
        self._saved: collections.OrderedDict[str, Saved] = collections.OrderedDict()
        self._lock = threading.Lock()

    def save(self, token: str, session: Session) -> None:
        saved = Saved(*session.saved_state())
        with self._lock:
            self._saved[token] = saved
            self._saved.move_to_end(token)
            while len(self._saved) > self.capacity:
                self._saved.popitem(last=False)

    def get(self, token: str | None) -> Saved | None:
        with self._lock:
            return self._saved.get(token) if token else None

    def __len__(self) -> int:
        return len(self._saved)


class Animator:
    """One thread for all sessions: advances playback at ``fps`` frames per second."""

    def __init__(self, app: "WorkbenchApp", *, fps: float = 30.0) -> None:
        self.app, self.period = app, 1.0 / fps
        self._stop = threading.Event()
        self._thread = threading.Thread(target=self._loop, name="workbench-animator",
                                        daemon=True)
        self._thread.start()

    def _loop(self) -> None:
        last = time.perf_counter()
        while not self._stop.wait(self.period):
            now = time.perf_counter()
            dt, last = min(now - last, 0.2), now
            connected = self.app.server.get_clients()  # skip a tab that just closed
            for session in self.app.live_sessions():
                client = session.client
                if client is not None and client.client_id not in connected:
                    continue
                ctx = client.atomic() if client is not None else contextlib.nullcontext()
                try:
                    with ctx:
                        session.tick(dt)
                except Exception:  # a closing connection: skip, the next frame decides
                    pass

    def stop(self) -> None:
        self._stop.set()


class WorkbenchApp:
    """The workbench on a running :class:`viser.ViserServer`.

    Parameters
    ----------
    server : viser.ViserServer
    restore_timeout_s : float
        How long to wait for a browser's localStorage when it connects.
    engine_processes : int
        Worker processes for the engine part of the sessions' re-runs (a
        :class:`~workbench.engine.runner.EnginePool`, started now, stopped by :meth:`stop`);
        0 runs the engine in the sessions' threads (in-process tests).
    presenter_token : str, optional
        The browser that opens ``/?presenter=TOKEN`` is the presenter (None: a random
        token, ``self.classroom.token``).
    """

    def __init__(self, server: Any, *, restore_timeout_s: float = 2.0,
                 engine_processes: int = 0, presenter_token: str | None = None) -> None:
        self.server = server
        self.classroom = Classroom(presenter_token or secrets.token_urlsafe(12))
        self.engine_pool = None
        if engine_processes > 0:
            from ...engine.runner import EnginePool

            self.engine_pool = EnginePool(engine_processes)
            self.engine_pool.warm()
        self.store = SessionStore()
        self.restore_timeout_s = restore_timeout_s
        self._sessions: dict[int, Session] = {}
        self._gone: set[int] = set()
        """Clients that disconnected before their session was registered."""
        self._lock = threading.Lock()
        server.gui.configure_theme(control_width="medium", show_share_button=False)
        # The floor under the vehicles (y ≈ 0), the planar maps (x in [0, 20], in the x–z
        # plane) and the 3-D maps (x, y in [0, 20], z up from 0).
        server.scene.add_grid("/grid", width=24.0, height=36.0, cell_size=0.5,
                              section_size=2.0, position=(10.0, 6.0, 0.0), plane="xy")
        server.initial_camera.position, server.initial_camera.look_at = CAMERAS["vehicle"]
        server.on_client_connect(self._connect)
        server.on_client_disconnect(self._disconnect)
        self.animator = Animator(self)

    def live_sessions(self) -> list[Session]:
        with self._lock:
            return list(self._sessions.values())

    def session_of(self, client_id: int) -> Session | None:
        with self._lock:
            return self._sessions.get(client_id)

    # -- connections ------------------------------------------------------------------
    def _restore(self, client: Any) -> tuple[str, Saved | None]:
        """The browser's token and what was saved for it (None: start fresh)."""
        def read(key: str) -> str | None:
            try:
                return client.local_storage.get_item(key, timeout=self.restore_timeout_s)
            except Exception:
                return None

        token = read(TOKEN_KEY)
        live = {s.token for s in self.live_sessions()}
        saved = self.store.get(token)
        if token and token in live:
            # The same browser in a second tab: its own session, starting from a copy.
            token, saved = None, (Saved(copy.deepcopy(saved.settings)) if saved else None)
        if saved is None:
            text = read(SETTINGS_KEY)
            if text:
                try:
                    saved = Saved(Settings.from_dict(json.loads(text)))
                except Exception:
                    saved = None  # stale or foreign data: start fresh
        if not token:
            token = secrets.token_hex(8)
            with contextlib.suppress(Exception):
                client.local_storage.set_item(TOKEN_KEY, token)
        return token, saved

    def _connect(self, client: Any) -> None:
        token, saved = self._restore(client)
        # ?presenter=TOKEN in the page's URL; a wrong token is an ordinary session
        presenter = self.classroom.is_presenter_query(
            page.read_query(client, timeout=self.restore_timeout_s))
        with self._lock:
            if client.client_id in self._gone:  # the tab closed while we read its storage
                self._gone.discard(client.client_id)
                return
        session = Session(gui=client.gui, scene=client.scene, client=client,
                          settings=copy.deepcopy(saved.settings) if saved else None,
                          on_saved=lambda s: self.store.save(s.token, s),
                          name=f"client{client.client_id}", engine_pool=self.engine_pool,
                          classroom=self.classroom, presenter=presenter)
        session.token = token
        with self._lock:
            # viser runs connect and disconnect callbacks in its thread pool: a tab that
            # closes while this one builds its session has already been "disconnected"
            # (with nothing to drop), and the session would live forever.
            gone = client.client_id in self._gone
            self._gone.discard(client.client_id)
            if not gone:
                self._sessions[client.client_id] = session
        if gone:
            session.close()
            return
        self.classroom.join(session)
        if saved is not None and saved.result is not None:
            session.restore(session.settings, result=saved.result, partner=saved.partner,
                            study=saved.study)
            session.show_message("resumed your previous session")
        else:
            session.request_run()
        session.planner_request("graph", show=False)
        if presenter:
            session.show_message("you are the presenter: students who tick Follow presenter "
                                 "see what you show", notify=False)

    def _disconnect(self, client: Any) -> None:
        with self._lock:
            session = self._sessions.pop(client.client_id, None)
            if session is None:  # still connecting: _connect drops it when it sees this
                self._gone.add(client.client_id)
        if session is not None:
            session.close()
            self.store.save(session.token, session)

    def stop(self) -> None:
        self.animator.stop()
        for session in self.live_sessions():
            session.close()
        self.classroom.stop()
        if self.engine_pool is not None:
            self.engine_pool.close()  # runs still in flight finish in their threads
