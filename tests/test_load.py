"""The workbench server through real websocket connections (:mod:`workbench.apps.bench.probe`
speaks viser's protocol, as a browser tab does): sessions at once keep to their own
results, and a tab that drops — mid-run or while it connects — leaves no work behind.

The server runs in this process (``workbench.apps.server.start``) so the app can be inspected;
``workbench bench --only load`` runs the same clients against a ``workbench serve`` process.
"""

from __future__ import annotations

import contextlib
import io
import json
import threading
import time

import pytest


from workbench.apps.bench.probe import Probe  # noqa: E402
from workbench.apps.gui.settings import Settings  # noqa: E402
from workbench.apps.bench.load import (LoadSession, owners_of, session_weights,  # noqa: E402
                                       weight_key)
from workbench.apps.server import start  # noqa: E402

pytestmark = pytest.mark.filterwarnings("ignore:Queued a .* on a closed connection")


@pytest.fixture(scope="module", params=[0, 2], ids=["engine-in-threads", "engine-workers"])
def served(request):
    """The server as tests build it (engine in its threads) and as ``serve`` runs it (the
    engine in two worker processes: cancellation must cross the process boundary)."""
    with contextlib.redirect_stdout(io.StringIO()):  # viser's banner
        server, app = start(host="127.0.0.1", port=0, engine_processes=request.param)
    try:
        yield app, f"ws://127.0.0.1:{server.get_port()}"
    finally:
        app.stop()
        server.stop()


def _workers() -> list[str]:
    """Names of live session owner threads (``workbench-client<id>``)."""
    return [t.name for t in threading.enumerate() if t.name.startswith("workbench-client")]


def _wait(predicate, timeout: float) -> bool:
    deadline = time.monotonic() + timeout
    while not predicate():
        if time.monotonic() > deadline:
            return False
        time.sleep(0.05)
    return True


def _all_gone(app, timeout: float = 10.0) -> bool:
    return _wait(lambda: not app.live_sessions() and not _workers(), timeout)


def _session_of(app, storage: dict):
    """The server's session of the probe whose localStorage is ``storage``."""
    token = storage.get("workbench.token")
    hits = [s for s in app.live_sessions() if s.token == token]
    return hits[0] if hits else None


def test_eight_sessions_get_their_own_results_and_nothing_else(served):
    app, url = served
    changes = 3
    values = session_weights(8, changes)
    owners = owners_of(values)
    sessions: list[LoadSession] = []
    try:
        for i in range(8):
            sessions.append(LoadSession(i, url, values[i], owners))
        for s in sessions:
            s.ready(timeout=60)
        errors: list[BaseException] = []

        def drive(s: LoadSession) -> None:
            try:
                for _ in range(changes):
                    s.change_next(timeout=30)
            except BaseException as exc:  # reported below
                errors.append(exc)

        threads = [threading.Thread(target=drive, args=(s,)) for s in sessions]
        for t in threads:
            t.start()
        for t in threads:
            t.join(90)
        assert not errors, errors
        for s in sessions:
            assert s.crosstalk == 0, f"session {s.index} got another session's result"
            assert s.missed == 0 and len(s.latencies_ms) == changes, s.index
            assert set(s.received) == {weight_key(v) for v in values[s.index]}
            server_side = _session_of(app, s.storage)
            assert server_side is not None
            assert server_side.result.Q[1, 1] == pytest.approx(values[s.index][-1])
    finally:
        for s in sessions:
            s.close()
    assert _all_gone(app), (app.live_sessions(), _workers())

    # the server still answers: a new tab gets its GUI, a result and a re-run
    late = LoadSession(0, url, [0.777], {weight_key(0.777): 0})
    try:
        late.ready(timeout=30)
        assert late.change_next(timeout=30) is not None and late.crosstalk == 0
    finally:
        late.close()
    assert _all_gone(app)


def test_tab_dropped_mid_run_frees_its_work_and_exported_settings_carry_on(served):
    app, url = served
    storage: dict[str, str] = {}
    with Probe(url, storage=storage) as tab:
        tab.wait_for("Q·z")
        assert _wait(lambda: (s := _session_of(app, storage)) is not None and s.runs_done, 30)
        session = _session_of(app, storage)

        def scn() -> dict:
            return session.settings.scenario
        # a long run: adaptive MPC along the prediction, Np = 150, 60 s (about 13 s alone)
        for label, value, applied in (
                ("controller", "A-MPC (LTV)", lambda: scn().get("controller") == "ampc_ltv"
                 # as a person would, move Np once the page shows it enabled
                 and tab.find("Np (steps)").props.get("disabled") is False),
                ("Np (steps)", 150, lambda: scn().get("mpc", {}).get("Np") == 150),
                ("duration (s)", 60.0, lambda: scn().get("duration") == 60.0)):
            tab.set_value(label, value)  # one at a time, as a person would
            assert _wait(lambda a=applied, k=label, v=value: a() and tab.find(k).value == v,
                         10), (label, session.settings.scenario)
        time.sleep(1.0)
        assert session.worker.running_kind == "run"
        runs = session.runs_done
        exported = session.export_json()  # what the Export button sends to the browser
        dropped = time.perf_counter()
    # the tab is gone mid-run: its run is cancelled and its owner thread stops at once
    assert _wait(lambda: f"workbench-{session.name}" not in _workers(), 5.0), \
        "the dropped tab's run kept going"
    assert time.perf_counter() - dropped < 5.0
    assert session not in app.live_sessions()
    assert session.runs_done == runs  # the cancelled run was not delivered
    token = storage["workbench.token"]
    assert _wait(lambda: (saved := app.store.get(token)) is not None
                 and saved.settings.scenario.get("duration") == 60.0, 5.0)

    # the same browser comes back: settings resume, the stale result re-runs; it drops again
    with Probe(url, storage=storage) as back:
        assert back.wait_for("controller").value == "A-MPC (LTV)"
        assert back.wait_for("duration (s)").value == pytest.approx(60.0)
        assert _wait(lambda: _session_of(app, storage) is not None, 10)
        resumed = _session_of(app, storage)
        assert resumed is not session
        assert resumed.settings.to_dict() == Settings.from_dict(json.loads(exported)).to_dict()
        assert _wait(lambda: resumed.result is not None, 10)  # the last good run is kept
        assert resumed.result.scenario.controller == "lqr"
        assert _wait(lambda: resumed.worker.running_kind == "run", 5)
    assert _all_gone(app, 5.0)

    # another tab (no saved state) imports the exported file and carries on
    with Probe(url) as other:
        other.wait_for("Q·z")
        assert _wait(lambda: len(app.live_sessions()) == 1, 10)
        fresh = app.live_sessions()[0]
        assert fresh.wait_idle(30) and fresh.result.scenario.controller == "lqr"
        assert fresh.import_text(exported, filename="workbench-session.json"), fresh.message
        assert other.wait_until(lambda: other.find("controller").value == "A-MPC (LTV)", timeout=10)
        runs = fresh.runs_done
        other.set_value("duration (s)", 3.0)  # a shorter run replaces the long one
        assert other.wait_until(lambda: fresh.runs_done > runs and fresh.worker.running_kind
                                is None, timeout=30), fresh.message
        r = fresh.result
        assert (r.scenario.controller, r.scenario.duration, r.scenario.mpc["Np"]) == \
            ("ampc_ltv", 3.0, 150), fresh.message
        shown = fresh.panels.results.run_weights.content  # the tab receives this result too
        assert shown.startswith(f"*run {fresh.runs_done}*")
        assert other.wait_until(lambda: shown in [e.markdown for e in other.markdowns()],
                                timeout=10)
    assert _all_gone(app)


def test_tab_closed_while_connecting_leaves_no_session(served):
    """viser runs connect and disconnect callbacks in its thread pool: a tab that closes
    while its session is being built must not leave that session (and its worker) behind."""
    app, url = served
    for delay in (0.0, 0.05, 0.2, 0.5):  # before, during and after the storage reads
        tab = Probe(url)
        time.sleep(delay)
        tab.close()
    assert _all_gone(app, 10.0), (app.live_sessions(), _workers())
