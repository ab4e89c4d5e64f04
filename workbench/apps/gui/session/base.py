"""What every part of a session shares (:class:`SessionBase`): its settings and their lock,
its last good results, the owner thread, the status line, and the one way settings change
(:meth:`SessionBase.change`)."""

from __future__ import annotations

import collections
import copy
import json
import sys
import threading
import traceback
from typing import Any, Callable

from models import ConfigError

from ....engine import closed_loop as engine
from ..protocol import Mutation, View
from ..scene import SceneView
from ..settings import Settings
from ..worker import Worker

SETTINGS_KEY = "workbench.settings"
"""The browser's localStorage key of its settings (survive a server restart)."""


def describe_error(exc: BaseException) -> str:
    """One line for the browser: the field and what is allowed, or what failed."""
    if isinstance(exc, ConfigError):
        return str(exc)
    if isinstance(exc, ImportError):
        return f"not available yet: {exc}"
    return f"internal error: {type(exc).__name__}: {exc}"


class SessionBase:
    """The state and the commands every part of a :class:`~workbench.apps.gui.session.
    Session` uses; each part (:mod:`.results`, :mod:`.playback`, :mod:`.files`,
    :mod:`.planner`, :mod:`.study`) is a subclass that adds its own state in ``__init__``
    and its commands. Parameters as :class:`~workbench.apps.gui.session.Session`'s."""

    view: SceneView
    """The 3-D scene (vehicles, planner map)."""
    panels: View
    """The controls and results panel, drawn only through :class:`View`; they reach this
    session only through :class:`~..protocol.Commands`."""

    def __init__(self, *, gui: Any, scene: Any, client: Any, settings: Settings | None,
                 on_saved: Callable[[Any], None] | None, debounce_s: float, name: str,
                 engine_pool: Any) -> None:
        self.gui, self.scene, self.client = gui, scene, client
        self.name = name
        self.token = ""
        self.settings = settings or Settings()
        self.lock = threading.RLock()
        self.result: engine.Result | None = None
        """The last good run (kept, and exported, while newer runs fail)."""
        self.partner: engine.Result | None = None
        """Its comparison vehicle's run (compare vehicles)."""
        self.failed: engine.Result | None = None
        """A failed run newer than :attr:`result` (drawn as "not kept")."""
        self.message = ""
        self.messages: collections.deque[tuple[str, str]] = collections.deque(maxlen=50)
        self._closed = False
        self._notice: tuple[str, str] = ("", "info")
        self._on_saved = on_saved
        self.engine_pool = engine_pool
        self.debounce_s = debounce_s
        self.worker = Worker(f"workbench-{name}", on_error=self._job_failed,
                             on_finished=self._job_finished, debounce_s=debounce_s)

    def request_run(self) -> None:
        """Re-run the engine on the current settings (:class:`~.results.ResultsPart`)."""
        raise NotImplementedError

    def _shown(self) -> None:
        """Something this session shows changed (a presenter's followers will show it:
        :class:`~.classroom.ClassroomPart`)."""

    # -- messages ----------------------------------------------------------------------
    def show_message(self, text: str, *, level: str = "info", notify: bool = True) -> None:
        """Show a line in this browser's status area, and (``notify``) a notification for
        errors and warnings."""
        self.message = text
        self.messages.append((level, text))
        self.panels.set_status(text, level=level)
        if notify and self.client is not None and level in ("error", "warning"):
            try:
                self.client.add_notification("Workbench" if level == "warning" else "Error",
                                             text, auto_close_seconds=8.0,
                                             color="yellow" if level == "warning" else "red")
            except Exception:  # a closed connection must not break the session
                pass

    def _log_failure(self, what: str, exc: BaseException) -> None:
        """A job's unexpected failure, with its traceback, on the server's stderr (a
        ConfigError or ImportError is only the browser's message)."""
        if not isinstance(exc, (ConfigError, ImportError)):
            print(f"[workbench] {self.name}: {what} failed", file=sys.stderr)
            traceback.print_exception(exc, file=sys.stderr)

    def _job_failed(self, kind: str, exc: BaseException) -> None:
        self._log_failure(f"{kind} job", exc)
        with self.lock:
            self.panels.set_progress(None)
            kept = " (the last good result is kept)" if kind == "run" and self.result else ""
            self.show_message(describe_error(exc) + kept, level="error")

    def _job_finished(self, kind: str, cancelled: bool, idle: bool) -> None:
        if idle:
            self.panels.set_progress(None)

    # -- changing settings (any thread) ------------------------------------------------
    def resync(self) -> None:
        with self.lock:
            self.panels.sync(self.settings)

    def change(self, mutate: Mutation, *, rerun: bool = True, rebuild: bool = False,
               resync: bool = False, notice: str = "") -> bool:
        """Apply ``mutate`` to the settings; on ConfigError restore them and say why.

        Returns True if the change was applied.
        """
        with self.lock:
            before = copy.deepcopy(self.settings)
            try:
                warning = mutate(self.settings)
            except Exception as exc:  # a bad value never costs the user their settings
                self.settings = before
                if not isinstance(exc, (ConfigError, ImportError)):
                    traceback.print_exception(exc, file=sys.stderr)
                self.show_message(describe_error(exc), level="error")
                self.panels.sync(self.settings)
                return False
            if self.settings.model != before.model or rebuild:
                self.panels.rebuild(self.settings)
            elif warning or resync or self.settings.controller != before.controller:
                self.panels.sync(self.settings)
            else:
                self.panels.refresh_notes(self.settings)
            if warning:
                self.show_message(warning, level="warning")
            self._notice = (warning, "warning") if warning else (notice, "info")
            self._remember()
        if rerun:
            self.request_run()
        return True

    def _remember(self) -> None:
        """Keep the settings in the browser's localStorage (survive a server restart)."""
        if self.client is not None:
            try:
                self.client.local_storage.set_item(SETTINGS_KEY,
                                                   json.dumps(self.settings.to_dict()))
            except Exception:
                pass
