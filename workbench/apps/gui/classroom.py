"""The class on one server (:class:`Classroom`): the presenter — the browser that opened
``/?presenter=TOKEN`` — and the student sessions that follow it.

The presenter's session only tells the classroom that something it shows changed (a
counter, microseconds: :meth:`Classroom.changed`); one thread of the classroom takes a
snapshot of the presenter's state (settings, the result objects it delivered, planner,
lesson, tab: ``class_state``) and hands that same snapshot to every follower, which draws
it (``mirror``). Nothing is re-run per follower: the followers draw the presenter's result
objects, and the plot's JSON and the scene's poses of a run are computed once for all
(:mod:`.shared`). One thread for all followers, not one each, leaves the presenter's own
threads their share of the interpreter however many students follow. While it hands a
snapshot round a newer one may come: the followers not yet served get the newer one and
the others get it next (the newest state wins, as in a session's worker).

The presenter's page reports the tabs it shows (:func:`.page.watch_tabs`); the classroom
reads that every :attr:`Classroom.poll_s` while anyone follows. Playback time is not
carried here: a follower's animator tick reads the presenter's.

A session taking part has ``is_presenter``, ``following``, ``class_state(version)``,
``mirror(state)``, ``poll_tabs()`` and ``show_followers(n)``
(:class:`~.session.classroom.ClassroomPart`).
"""

from __future__ import annotations

import secrets
import sys
import threading
import time
import traceback
from typing import Any

from . import page

TOKEN_PARAMETER = "presenter"
"""The query parameter of the presenter's URL: ``/?presenter=TOKEN``."""


class Classroom:
    """The presenter of one server and its followers.

    Parameters
    ----------
    token : str
        The presenter's token (``workbench serve --presenter-token``).
    poll_s : float
        How often the presenter's shown tabs are read while someone follows (s).
    """

    def __init__(self, token: str, *, poll_s: float = 0.25) -> None:
        self.token = token
        self.poll_s = poll_s
        self._cond = threading.Condition()
        self._presenter: Any = None
        self._followers: dict[Any, int] = {}
        """Each follower → the version it was last given (−1: none yet)."""
        self._version = 0
        self._snapshot: tuple[int, Any] = (-1, None)
        self._busy = False
        self._stopped = False
        self._counted = -1
        """The follower count the presenter shows."""
        self.mirrors = 0
        """Snapshots handed to followers so far (tests, bench)."""
        self._thread = threading.Thread(target=self._loop, name="workbench-classroom",
                                        daemon=True)
        self._thread.start()

    # -- who is who ------------------------------------------------------------------------
    def is_presenter_query(self, query: str) -> bool:
        """Whether a page's query string carries this classroom's token (compared in
        constant time); a wrong or missing token is an ordinary session."""
        given = page.query_value(query or "", TOKEN_PARAMETER)
        return given is not None and secrets.compare_digest(given.encode("utf-8"),
                                                            self.token.encode("utf-8"))

    @property
    def presenter(self) -> Any:
        """The presenter's session, or None while no presenter is connected."""
        return self._presenter

    def followers(self) -> list[Any]:
        with self._cond:
            return list(self._followers)

    def join(self, session: Any) -> None:
        """A session of this server connected; a presenter's takes over from an earlier
        presenter tab (its followers follow the newest)."""
        if not session.is_presenter:
            return
        with self._cond:
            self._presenter = session
            self._counted = -1
            self._bump()

    def leave(self, session: Any) -> None:
        """A session closed: it follows no more; a presenter's followers keep what they
        show and wait for the next presenter."""
        with self._cond:
            self._followers.pop(session, None)
            if self._presenter is session:
                self._presenter = None
            self._bump()

    def follow(self, session: Any, on: bool) -> None:
        """Add (``on``) or remove a follower; a new one is given the presenter's state at
        once."""
        with self._cond:
            if on:
                self._followers[session] = -1
            else:
                self._followers.pop(session, None)
            self._cond.notify_all()

    def changed(self, session: Any) -> None:
        """``session`` shows something new: if it is the presenter, its followers will."""
        if session is not self._presenter:
            return
        with self._cond:
            self._bump()

    def _bump(self) -> None:
        self._version += 1
        self._cond.notify_all()

    # -- the thread ------------------------------------------------------------------------
    def _stale(self) -> bool:
        return any(v != self._version for v in self._followers.values()) or (
            self._presenter is not None and self._counted != len(self._followers))

    def wait_idle(self, timeout: float = 10.0) -> bool:
        """Block until every follower shows the presenter's newest state (tests, bench)."""
        deadline = time.monotonic() + timeout
        with self._cond:
            while self._stale() or self._busy:
                left = deadline - time.monotonic()
                if left <= 0:
                    return False
                self._cond.wait(min(left, 0.05))
        return True

    def stop(self) -> None:
        with self._cond:
            self._stopped = True
            self._cond.notify_all()
        self._thread.join(timeout=5.0)

    def _loop(self) -> None:
        next_poll = 0.0
        while True:
            with self._cond:
                while not self._stopped and not self._stale():
                    polling = self._presenter is not None and bool(self._followers)
                    wait = max(0.0, next_poll - time.monotonic()) if polling else None
                    if wait == 0.0:
                        break
                    self._cond.wait(wait)
                if self._stopped:
                    return
                self._busy = True
                presenter = self._presenter
                has_followers = bool(self._followers)
            try:
                if presenter is not None and has_followers and time.monotonic() >= next_poll:
                    next_poll = time.monotonic() + self.poll_s
                    if presenter.poll_tabs():
                        self.changed(presenter)
                self._serve(presenter)
            except Exception:  # the classroom's thread must survive anything
                print("[workbench] classroom: mirroring failed", file=sys.stderr)
                traceback.print_exc()
            finally:
                with self._cond:
                    self._busy = False
                    self._cond.notify_all()

    def _serve(self, presenter: Any) -> None:
        """Give every follower behind the newest version the snapshot of it; stop early
        when a newer one comes (the next round serves everyone with that)."""
        with self._cond:
            version = self._version
            todo = [f for f, v in self._followers.items() if v != version]
            count = len(self._followers)
            tell = presenter is not None and self._counted != count
            self._counted = count if presenter is not None else self._counted
        if tell:
            presenter.show_followers(count)
        if not todo:
            return
        state = None
        if presenter is not None:
            cached_version, state = self._snapshot
            if cached_version != version:
                state = presenter.class_state(version)
                self._snapshot = (version, state)
        for follower in todo:
            try:
                follower.mirror(state)
                self.mirrors += 1
            except Exception:  # one follower's closing connection must not stop the rest
                traceback.print_exc()
            with self._cond:
                if follower in self._followers:
                    self._followers[follower] = version
                if self._version != version:
                    return
