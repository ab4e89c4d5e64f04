"""One browser's workbench: its settings, its last good results and its worker.

Threads
-------
viser runs browser callbacks in a 32-thread pool; a slider drag fires many at once. The
callbacks only change this session's :class:`~workbench.gui.settings.Settings` (under the
session lock, microseconds) and :meth:`Worker.submit` a job. Each session has one owner
thread (:class:`Worker`) that runs the engine and then updates this browser's plots,
tables and scene, so viser's event loop never waits for the engine.

Queue
-----
One pending slot per job kind ("run", "graph", "fly", "montecarlo", "plot"): a newer
request replaces the pending one (latest value wins) and sets the cancel event of a
running job of the same kind (the engine stops at its next check and the stale result is
dropped). Debounce is leading-edge: a lone change starts at once, and within a burst jobs
start at most every ``debounce_s`` with the newest value, so a drag never queues its
intermediate values.

Failures
--------
A bad value, a failed solve, a diverging run or a planner without a path becomes a message
in this browser; the last good result stays (and stays exported) and nothing else is
touched.
"""

from __future__ import annotations

import collections
import copy
import json
import math
import sys
import threading
import time
import traceback
from dataclasses import dataclass
from typing import Any, Callable, Mapping

import numpy as np

import models
from models import ConfigError

from .. import engine
from ..scenario import Scenario
from .settings import EXPORT_FORMAT, Settings, partner_model, transfer

Job = Callable[[threading.Event], Any]
Deliver = Callable[[Any], None]


# -- the owner thread ----------------------------------------------------------------------
@dataclass
class _Request:
    kind: str
    job: Job
    deliver: Deliver
    submitted_at: float


class Worker:
    """The owner thread of one session: one pending slot per kind, the newest wins.

    Parameters
    ----------
    name : str
        Thread name (shows in tracebacks).
    on_error : callable(kind, exception)
        Called in the owner thread when a job raises; the thread keeps running.
    on_finished : callable(kind, cancelled, idle), optional
        Called in the owner thread after every job; ``idle``: nothing else is pending.
    debounce_s : float
        Minimum time between job starts; requests in between coalesce (newest wins).
    """

    def __init__(self, name: str, *, on_error: Callable[[str, BaseException], None],
                 on_finished: Callable[[str, bool, bool], None] | None = None,
                 debounce_s: float = 0.03) -> None:
        self.debounce_s = float(debounce_s)
        self._on_error = on_error
        self._on_finished = on_finished
        self._cond = threading.Condition()
        self._pending: dict[str, _Request] = {}
        self._running: _Request | None = None
        self._cancel = threading.Event()
        self._stopped = False
        self._last_start = -math.inf
        self._thread = threading.Thread(target=self._loop, name=name, daemon=True)
        self._thread.start()

    def submit(self, kind: str, job: Job, deliver: Deliver) -> None:
        """Queue ``job`` (run in the owner thread with a cancel event), then ``deliver`` its
        value unless a newer ``kind`` request cancelled it. Never blocks."""
        now = time.perf_counter()
        with self._cond:
            self._pending.pop(kind, None)  # superseded: latest value wins
            self._pending[kind] = _Request(kind, job, deliver, now)
            if self._running is not None and self._running.kind == kind:
                self._cancel.set()
            self._cond.notify_all()

    def cancel(self, kind: str | None = None) -> None:
        """Drop pending requests of ``kind`` (all if None) and cancel the running one."""
        with self._cond:
            for k in list(self._pending):
                if kind is None or k == kind:
                    del self._pending[k]
            if self._running is not None and (kind is None or self._running.kind == kind):
                self._cancel.set()
            self._cond.notify_all()

    @property
    def running_kind(self) -> str | None:
        r = self._running
        return r.kind if r else None

    def wait_idle(self, timeout: float = 30.0) -> bool:
        """Block until nothing is pending or running; False on timeout (tests, bench)."""
        deadline = time.monotonic() + timeout
        with self._cond:
            while self._pending or self._running is not None:
                left = deadline - time.monotonic()
                if left <= 0:
                    return False
                self._cond.wait(left)
        return True

    def stop(self) -> None:
        with self._cond:
            self._stopped = True
            self._pending.clear()
            self._cancel.set()
            self._cond.notify_all()

    def _loop(self) -> None:
        while True:
            with self._cond:
                while not self._pending and not self._stopped:
                    self._cond.wait()
                if self._stopped:
                    return
                kind, req = next(iter(self._pending.items()))
                # Leading-edge debounce: a lone change starts at once; the changes of a
                # burst wait until debounce_s after the last start and only the newest runs.
                delay = self._last_start + self.debounce_s - time.perf_counter()
                if delay > 0:
                    self._cond.wait(delay)
                    continue  # a newer request may have replaced it meanwhile
                del self._pending[kind]
                self._last_start = time.perf_counter()
                self._running = req
                self._cancel = cancel = threading.Event()
            try:
                value = req.job(cancel)
                if not cancel.is_set():
                    req.deliver(value)
            except BaseException as exc:  # the owner thread must survive anything
                if not cancel.is_set():
                    try:
                        self._on_error(kind, exc)
                    except Exception:
                        traceback.print_exc()
            finally:
                with self._cond:
                    idle = not self._pending
                if self._on_finished is not None:
                    try:
                        self._on_finished(kind, cancel.is_set(), idle)
                    except Exception:
                        traceback.print_exc()
                with self._cond:
                    self._running = None
                    self._cond.notify_all()


# -- results from files --------------------------------------------------------------------
def result_from_dict(data: Mapping[str, Any]) -> engine.Result:
    """An engine :class:`~workbench.engine.Result` back from its ``to_dict()`` JSON.

    Raises
    ------
    ConfigError
        If the data is not a result of this workbench (field ``result``).
    """
    from controllers import SimResult

    try:
        scn = Scenario.from_dict(copy.deepcopy(data["scenario"]))
        model = models.get(data["model"], data.get("preset", scn.preset), **scn.params)
        col = lambda values: np.array([np.nan if v is None else v for v in values], float)  # noqa: E731
        t = col(data["t"])
        x = np.column_stack([col(data["states"][n]) for n in model.state_names])
        u = np.column_stack([col(data["inputs"][n]) for n in model.input_names])
        sim = SimResult(t, x, u, data.get("status", "ok"), data.get("reason", ""),
                        dict(data.get("solver", {})))
        x_ref = np.array([data["reference"][n] for n in model.state_names], float)
        u_e = np.array([data["trim"][n] for n in model.input_names], float)
        Q = np.diag(col(data["weights"]["Q"]))
        R = np.diag(col(data["weights"]["R"]))
        gain = None if data.get("gain") is None else np.array(data["gain"], float)
        _check_result_shape(model, t, x, u, data["metrics"], data["summary"])
        return engine.Result(scn, model, sim, x_ref, u_e, Q, R, gain, dict(data["metrics"]),
                             dict(data["summary"]), float(data.get("wall_time_s", 0.0)),
                             solver=dict(data.get("solver", {})))
    except ConfigError:
        raise
    except (KeyError, TypeError, ValueError, IndexError) as exc:
        raise ConfigError("result", f"not a workbench result: {type(exc).__name__}: {exc}"
                          ) from None


_METRIC_KEYS = ("overshoot_pct", "settling_time", "steady_state_error_pct")
_SUMMARY_KEYS = ("cost_integral", "thrust_effort")


def _check_result_shape(model: models.Model, t: np.ndarray, x: np.ndarray, u: np.ndarray,
                        metrics: Any, summary: Any) -> None:
    """What the panels read from a result is there, of one length, numbers or null."""
    if t.ndim != 1 or len(t) < 1 or x.shape[0] != len(t) or u.shape[0] != len(t):
        raise ConfigError("result", f"t has {t.size} samples, states {x.shape[0]}, inputs "
                          f"{u.shape[0]}: they must be of one length ≥ 1")
    if not isinstance(metrics, Mapping) or not isinstance(summary, Mapping):
        raise ConfigError("result", "metrics and summary must be tables")
    for name in model.state_names:
        entry = metrics.get(name)
        if not isinstance(entry, Mapping) or any(
                k not in entry or not _number_or_none(entry[k]) for k in _METRIC_KEYS):
            raise ConfigError(f"result.metrics.{name}",
                              f"needs {', '.join(_METRIC_KEYS)} as numbers or null")
    for key in _SUMMARY_KEYS:
        if not _number_or_none(summary.get(key, "missing")):
            raise ConfigError(f"result.summary.{key}", "must be a number or null")


def _number_or_none(v: Any) -> bool:
    return v is None or (isinstance(v, (int, float)) and not isinstance(v, bool))


def _json_default(value: Any) -> Any:
    if isinstance(value, (np.floating, np.integer)):
        return value.item()
    if isinstance(value, np.ndarray):
        return value.tolist()
    raise TypeError(f"{type(value).__name__} is not JSON serialisable")


def _finite(value: Any) -> Any:
    """NaN/inf → None, recursively (JSON has neither)."""
    if isinstance(value, float) and not math.isfinite(value):
        return None
    if isinstance(value, dict):
        return {k: _finite(v) for k, v in value.items()}
    if isinstance(value, list):
        return [_finite(v) for v in value]
    return value


def describe_error(exc: BaseException) -> str:
    """One line for the browser: the field and what is allowed, or what failed."""
    if isinstance(exc, ConfigError):
        return f"{exc.field}: {exc.message}"
    if isinstance(exc, ImportError):
        return f"not available yet: {exc}"
    return f"internal error: {type(exc).__name__}: {exc}"


# -- one browser's state -------------------------------------------------------------------
@dataclass
class RunOutcome:
    """What one "run" job produced (in the owner thread)."""

    main: engine.Result
    partner: engine.Result | None
    partner_error: str = ""
    changed_at: float = 0.0
    notice: tuple[str, str] = ("", "info")
    """(text, level) from the change that asked for this run (a clipped value, a loaded
    preset): shown with the run's outcome instead of being overwritten by it."""


@dataclass
class PlannerState:
    """The planner side of a session: map, cover, plan, last flight and batch."""

    omap: Any = None
    cover: Any = None
    plan: Any = None
    flight: dict | None = None
    montecarlo: dict | None = None
    key: tuple = ()


@dataclass
class Playback:
    time: float = 0.0
    playing: bool = True
    loop: bool = False
    """Each new run plays once (Play replays it): an idle scene costs the browser nothing."""


class Session:
    """One browser's settings, last good results, owner thread, controls and scene.

    Parameters
    ----------
    gui, scene
        Where this session's elements go: ``client.gui``/``client.scene`` for a browser;
        ``server.gui``/``server.scene`` in tests and the bench (no browser needed).
    client
        The viser client (notifications, downloads, camera, localStorage), or None.
    settings
        Start from these (restored or imported), else the defaults.
    prefix
        Scene-node name prefix, unique per session on a shared scene.
    on_saved
        Called with the session after each good result (the app's session store).
    engine_pool
        A :class:`~workbench.runner.EnginePool` (or anything with its ``run``): the
        engine part of re-runs goes to its worker processes, off this process's GIL.
        None: ``engine.run`` in the owner thread.
    """

    def __init__(self, *, gui: Any, scene: Any, client: Any = None,
                 settings: Settings | None = None, prefix: str = "/wb",
                 on_saved: Callable[["Session"], None] | None = None,
                 debounce_s: float = 0.025, name: str = "session",
                 engine_pool: Any = None) -> None:
        from .panels import Panels
        from .scene import SceneView

        self.gui, self.scene, self.client = gui, scene, client
        self.name = name
        self.token = ""
        self.settings = settings or Settings()
        self.lock = threading.RLock()
        self.result: engine.Result | None = None
        self.partner: engine.Result | None = None
        self.failed: engine.Result | None = None
        self.message = ""
        self.messages: collections.deque[tuple[str, str]] = collections.deque(maxlen=50)
        self.latencies_ms: collections.deque[float] = collections.deque(maxlen=1000)
        self.runs_done = 0
        self.planner = PlannerState()
        self.playback = Playback()
        self.view_mode = "vehicle"
        self._quiet = 0
        self._notice: tuple[str, str] = ("", "info")
        self._on_saved = on_saved
        self.engine_pool = engine_pool
        self.worker = Worker(f"workbench-{name}", on_error=self._job_failed,
                             on_finished=self._job_finished, debounce_s=debounce_s)
        with self.lock:
            self.view = SceneView(scene, prefix=prefix)
            self.panels = Panels(gui, self)

    # -- quiet programmatic updates ---------------------------------------------------
    @property
    def quiet(self) -> bool:
        """True while the session itself sets control values (their callbacks are ignored)."""
        return self._quiet > 0

    def quietly(self) -> "_Quiet":
        return _Quiet(self)

    # -- messages ----------------------------------------------------------------------
    def show_message(self, text: str, *, level: str = "info") -> None:
        """Show a line in this browser's status area (and a notification for errors)."""
        self.message = text
        self.messages.append((level, text))
        self.panels.set_status(text, level=level)
        if self.client is not None and level in ("error", "warning"):
            try:
                self.client.add_notification("Workbench" if level == "warning" else "Error",
                                             text, auto_close_seconds=8.0,
                                             color="yellow" if level == "warning" else "red")
            except Exception:  # a closed connection must not break the session
                pass

    def _job_failed(self, kind: str, exc: BaseException) -> None:
        if not isinstance(exc, (ConfigError, ImportError)):
            print(f"[workbench] {self.name}: {kind} job failed", file=sys.stderr)
            traceback.print_exception(exc, file=sys.stderr)
        with self.lock:
            self.panels.set_progress(None)
            kept = " (the last good result is kept)" if kind == "run" and self.result else ""
            self.show_message(describe_error(exc) + kept, level="error")

    def _job_finished(self, kind: str, cancelled: bool, idle: bool) -> None:
        if idle:
            self.panels.set_progress(None)
        if cancelled and idle and kind in ("fly", "montecarlo"):
            with self.lock:
                self.show_message(f"{'flight' if kind == 'fly' else 'Monte Carlo'} cancelled")

    # -- changing settings (any thread) ------------------------------------------------
    def change(self, mutate: Callable[[Settings], str | None], *, rerun: bool = True,
               rebuild: bool = False, resync: bool = False, notice: str = "") -> bool:
        """Apply ``mutate`` to the settings; on ConfigError restore them and say why.

        Returns True if the change was applied. Ignored while the session itself sets
        control values.
        """
        with self.lock:
            if self.quiet:
                return False
            before = copy.deepcopy(self.settings)
            try:
                warning = mutate(self.settings)
            except Exception as exc:  # a bad value never costs the user their settings
                self.settings = before
                if not isinstance(exc, (ConfigError, ImportError)):
                    traceback.print_exception(exc, file=sys.stderr)
                self.show_message(describe_error(exc), level="error")
                self.panels.sync()
                return False
            if self.settings.model != before.model or rebuild:
                self.panels.rebuild()
            elif warning or resync or self.settings.controller != before.controller:
                self.panels.sync()
            else:
                self.panels.refresh_notes()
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
                self.client.local_storage.set_item("workbench.settings",
                                                   json.dumps(self.settings.to_dict()))
            except Exception:
                pass

    # -- engine runs -------------------------------------------------------------------
    def request_run(self) -> None:
        """Re-run the engine on the current settings (newest request wins)."""
        with self.lock:
            main = self.settings.scenario_copy()
            compare = self.settings.compare
            notice, self._notice = self._notice, ("", "info")
        partner = (lambda: transfer(main, partner_model(main["model"]))) if compare else None
        changed_at = time.perf_counter()
        self.worker.submit("run", lambda cancel: self._compute(main, partner, cancel,
                                                               changed_at, notice),
                           self._deliver_run)

    def _compute(self, main: dict, partner: Callable[[], dict] | None,
                 cancel: threading.Event, changed_at: float,
                 notice: tuple[str, str] = ("", "info")) -> RunOutcome:
        run = engine.run if self.engine_pool is None else self.engine_pool.run
        scn = Scenario.from_dict(main)
        share = 0.5 if partner is not None else 1.0
        progress = self.panels.progress_reporter(scale=share)
        result = run(scn, cancel=cancel, progress=progress)
        other, error = None, ""
        if partner is not None and not cancel.is_set():
            try:
                progress = self.panels.progress_reporter(scale=share, offset=share)
                other = run(Scenario.from_dict(partner()), cancel=cancel, progress=progress)
            except (ConfigError, ImportError) as exc:
                error = describe_error(exc)
        return RunOutcome(result, other, error, changed_at, notice)

    def _deliver_run(self, out: RunOutcome) -> None:
        with self.lock:
            self.panels.set_progress(None)
            main = out.main
            if main.status == "cancelled":
                return
            if main.status == "ok":
                self.result, self.failed = main, None
                self.partner = out.partner if out.partner and out.partner.status == "ok" else None
                if out.partner is not None and out.partner.status != "ok":
                    self.show_message(f"comparison vehicle: {out.partner.status}: "
                                      f"{out.partner.reason}", level="warning")
                elif out.partner_error:
                    self.show_message(f"comparison vehicle: {out.partner_error}",
                                      level="warning")
                elif out.notice[0]:
                    self.show_message(f"{out.notice[0]} (run: ok, {main.wall_time * 1e3:.0f} ms)",
                                      level=out.notice[1])
                else:
                    self.show_message(f"{main.model.title}, {main.scenario.controller}: ok "
                                      f"({main.wall_time * 1e3:.0f} ms)")
            else:
                self.failed = main
                if self._failed_elsewhere():
                    kept = (f"; shown for {main.model.title} alone (the last good result, of "
                            f"{self.result.model.title}, is kept for export)")
                else:
                    kept = "; the last good result is kept" if self.result else ""
                self.show_message(f"{main.status}: {main.reason}{kept}", level="error")
            self.runs_done += 1
            self.panels.show_results()
            self.latencies_ms.append((time.perf_counter() - out.changed_at) * 1e3)
            self.view.set_runs(self.tracks())
            self.playback.time = 0.0
            self.panels.sync_playback()
            self.show_frame()
        if self._on_saved is not None and main.status == "ok":
            self._on_saved(self)

    def _failed_elsewhere(self) -> bool:
        """A failed newer run of another vehicle than the last good result (the model was
        switched): it is shown alone, never in one grid or scene with the other vehicle."""
        return (self.failed is not None and self.result is not None
                and self.failed.model.name != self.result.model.name)

    def results(self) -> tuple[list[engine.Result], list[str]]:
        """What the plots show: the last good run, its comparison, a failed newer run; a
        failed run of another vehicle alone, in that vehicle's layout."""
        if self._failed_elsewhere():
            return [self.failed], [f"{self.failed.status} (not kept)"]
        out, labels = [], []
        if self.result is not None:
            out.append(self.result)
            labels.append(_vehicle_label(self.result))
        if self.partner is not None:
            out.append(self.partner)
            labels.append(_vehicle_label(self.partner))
        if self.failed is not None:
            out.append(self.failed)
            labels.append(f"{self.failed.status} (not kept)")
        return out, labels

    def tracks(self) -> list[tuple[Any, str, bool]]:
        from .scene import track_from_result

        if self._failed_elsewhere():  # the new vehicle, as far as it flew
            return [(track_from_result(self.failed), _vehicle_label(self.failed), False)]
        out = []
        for r, partner in ((self.result or self.failed, False), (self.partner, True)):
            if r is not None:
                out.append((track_from_result(r), _vehicle_label(r), partner))
        return out

    # -- playback (animator thread or a control) ---------------------------------------
    def duration(self) -> float:
        return self.view.duration(self.view_mode)

    def show_frame(self) -> None:
        self.view.show(self.playback.time, self.view_mode)

    def tick(self, dt: float) -> None:
        """Advance playback by ``dt`` wall seconds (the app's animator calls this)."""
        if not self.playback.playing or not self.lock.acquire(blocking=False):
            return  # busy delivering: skip a frame rather than wait
        try:
            end = self.duration()
            if end <= 0:
                return
            t = self.playback.time + dt * self.settings.speed
            finished = False
            if t > end:
                t, finished = (0.0, False) if self.playback.loop else (end, True)
            self.playback.time = t
            self.playback.playing = not finished
            self.show_frame()
            self.panels.sync_playback(throttle=not finished)
        finally:
            self.lock.release()

    def seek(self, t: float) -> None:
        """Show the run at ``t`` s; scrubbing pauses playback."""
        with self.lock:
            self.playback.time = min(max(float(t), 0.0), self.duration())
            self.playback.playing = False
            self.show_frame()
            self.panels.sync_playback()

    def set_playing(self, playing: bool) -> None:
        with self.lock:
            if playing and self.playback.time >= self.duration():
                self.playback.time = 0.0  # Play at the end replays
            self.playback.playing = playing
            self.panels.sync_playback()

    def set_view(self, mode: str) -> None:
        with self.lock:
            self.view_mode = mode
            self.playback.time = 0.0
            self.view.set_mode(mode)
            self.panels.sync_playback()
            self.show_frame()
            if self.client is not None:
                self.view.aim_camera(self.client.camera, mode)

    # -- redraw without re-running (signal selection) ---------------------------------
    def redraw(self) -> None:
        self.worker.submit("plot", lambda cancel: None, lambda _: self._redraw())

    def _redraw(self) -> None:
        with self.lock:
            self.panels.show_results()

    # -- presets, import, export -------------------------------------------------------
    def load_experiment_run(self, scenario: Mapping[str, Any], *, preset: str | None,
                            label: str) -> None:
        """Load one run of a ``workbench reproduce`` experiment and run it."""
        def mutate(s: Settings) -> None:
            s.load_scenario(scenario, preset=preset)
            return None
        if self.change(mutate, rebuild=True, notice=f"loaded preset {label}"):
            self.show_message(f"loaded preset {label}; running…")

    def export_dict(self) -> dict[str, Any]:
        """Settings and last good results; ``workbench run`` accepts the file unchanged
        (its ``scenario`` key holds the scenario)."""
        with self.lock:
            out = {"format": EXPORT_FORMAT, **self.settings.to_dict()}
            if self.result is not None:
                out["result"] = self.result.to_dict()
            if self.partner is not None:
                out["compare_result"] = self.partner.to_dict()
        return out

    def export_json(self) -> str:
        """:meth:`export_dict` as JSON. Results carry null for non-finite samples; a
        scenario limit of ±inf is written as ±Infinity, which ``workbench run`` reads."""
        data = self.export_dict()
        for key in ("result", "compare_result"):
            if key in data:
                data[key] = _finite(data[key])
        return json.dumps(data, indent=1, default=_json_default)

    def export_toml(self) -> str:
        with self.lock:
            return Scenario.from_dict(self.settings.scenario_copy()).to_toml()

    def import_text(self, text: str, *, filename: str = "settings.json") -> bool:
        """Load settings (and results, if the file has them) from an exported JSON, a
        result JSON or a scenario TOML; on error say why and keep everything."""
        try:
            if filename.lower().endswith(".toml"):
                data: Any = Scenario.from_text(text, source=filename).to_dict()
            else:
                try:
                    data = json.loads(text)
                except json.JSONDecodeError as exc:
                    raise ConfigError("file", f"{filename} is not valid JSON: {exc}") from None
                except (RecursionError, ValueError) as exc:  # nesting / digits beyond limits
                    raise ConfigError("file", f"{filename} is not a workbench file: "
                                      f"{type(exc).__name__}") from None
            settings = Settings.from_dict(data)
            result = partner = None
            if isinstance(data, Mapping) and isinstance(data.get("result"), Mapping):
                result = result_from_dict(data["result"])
                if isinstance(data.get("compare_result"), Mapping):
                    partner = result_from_dict(data["compare_result"])
            elif isinstance(data, Mapping) and "t" in data and "states" in data:
                result = result_from_dict(data)  # a bare `workbench run --json` result
        except ConfigError as exc:
            with self.lock:
                self.show_message(f"import: {exc.field}: {exc.message}", level="error")
            return False
        self.restore(settings, result=result, partner=partner)
        self.show_message(f"imported {filename}")
        return True

    def restore(self, settings: Settings, *, result: engine.Result | None = None,
                partner: engine.Result | None = None) -> None:
        """Adopt settings (and results): controls follow; re-run unless the result is
        of exactly these settings."""
        with self.lock:
            self.settings = settings
            self.panels.rebuild()
            self._remember()
            current = result is not None and _same_scenario(settings.scenario, result)
            if result is not None:
                self.result, self.partner, self.failed = result, partner, None
                self.panels.show_results()
                self.view.set_runs(self.tracks())
                self.playback.time = 0.0
                self.show_frame()
        if not current:
            self.request_run()

    def download(self, filename: str, content: str) -> None:
        if self.client is not None:
            self.client.send_file_download(filename, content.encode("utf-8"))

    # -- planner -----------------------------------------------------------------------
    def planner_request(self, kind: str, *, show: bool = True) -> None:
        """"graph" (cover + Dijkstra), "fly" (A-MPC flight) or "montecarlo"; ``show``
        switches the scene to the planner when the result arrives."""
        with self.lock:
            p = copy.deepcopy(self.settings.planner)
        jobs = {"graph": self._plan_job, "fly": self._fly_job, "montecarlo": self._mc_job}
        self.worker.submit(kind, lambda cancel: jobs[kind](p, cancel),
                           lambda value: self._deliver_planner(kind, value, show))

    def _map(self, p: Mapping[str, Any]) -> Any:
        omap = _shipped_map(p["map"])
        if p.get("start") is not None or p.get("goal") is not None:
            omap = omap.with_points(start=p.get("start"), goal=p.get("goal"))
        return omap

    def _plan_job(self, p: Mapping[str, Any], cancel: threading.Event) -> tuple:
        import planner

        omap = self._map(p)
        key = (p["map"], p["seed"])
        cover = self.planner.cover
        if cover is None or self.planner.key != key:
            from .. import planning

            cover, _ = planning.plan(_shipped_map(p["map"]), seed=int(p["seed"]))
        return omap, cover, planner.plan_path(cover, start=omap.start, goal=omap.goal), key

    def _fly_job(self, p: Mapping[str, Any], cancel: threading.Event) -> dict:
        from .. import planning

        progress = self.panels.progress_reporter(always=True)
        result = planning.fly(self._map(p), seed=int(p["seed"]), cancel=cancel,
                              progress=progress)
        return result.to_dict()

    def _mc_job(self, p: Mapping[str, Any], cancel: threading.Event) -> dict:
        from .. import planning

        report = self.panels.progress_reporter(always=True)
        return planning.monte_carlo(self._map(p), runs=int(p["runs"]),
                                    initial_angles_deg=list(p["angles_deg"]),
                                    seed=int(p["seed"]), cancel=cancel,
                                    progress=lambda done, total: report(done / max(total, 1)))

    def _deliver_planner(self, kind: str, value: Any, show: bool) -> None:
        from .scene import track_from_trajectory

        with self.lock:
            self.panels.set_progress(None)
            st = self.planner
            if kind == "graph":
                omap, cover, plan, key = value
                st.omap, st.cover, st.plan, st.key = omap, cover, plan, key
                self.view.set_map(omap)
                self.view.set_cover(cover.bounds)
                self.view.set_plan(plan)
                self.panels.sync_planner_points(omap)
                if plan.found:
                    if show:
                        self.show_message(f"graph: {len(cover.bounds)} nodes; path: "
                                          f"{plan.message}")
                else:
                    self.show_message(f"no path: {plan.message}", level="error")
            elif kind == "fly":
                st.flight = value
                track = track_from_trajectory(value["trajectory"], value.get("model"))
                self.view.set_flight(track, value)
                v = value.get("violations", {})
                count = v.get("count", 0) if isinstance(v, Mapping) else len(v)
                level = "info" if value["status"] in ("reached", "ok") else "error"
                self.show_message(f"flight: {value['status']}"
                                  + (f" ({value['reason']})" if value.get("reason") else "")
                                  + f", {count} node-bound violations", level=level)
                if self.view_mode == "planner":
                    self.playback.time = 0.0
                    self.panels.sync_playback()
            elif kind == "montecarlo":
                st.montecarlo = value
                self.view.set_montecarlo(value.get("runs", []))
                done = "" if value.get("complete", True) else " (incomplete: cancelled)"
                self.show_message(f"Monte Carlo: {len(value.get('runs', []))} flights{done}")
            self.panels.show_planner()
            if show and self.view_mode != "planner":
                self.set_view("planner")

    # -- life cycle --------------------------------------------------------------------
    def wait_idle(self, timeout: float = 30.0) -> bool:
        return self.worker.wait_idle(timeout)

    def close(self) -> None:
        """Stop the owner thread (the browser left); settings/results stay in the store."""
        self.worker.stop()


class _Quiet:
    def __init__(self, session: Session) -> None:
        self.session = session

    def __enter__(self) -> None:
        self.session.lock.acquire()
        self.session._quiet += 1

    def __exit__(self, *exc: Any) -> None:
        self.session._quiet -= 1
        self.session.lock.release()


def _shipped_map(name: Any) -> Any:
    """The map a browser chose: a shipped name, never a path (settings check it too)."""
    from planner.maps import load_shipped_map

    return load_shipped_map(name)


def _same_scenario(scenario: Mapping[str, Any], result: engine.Result) -> bool:
    """Whether ``result`` is the run of ``scenario`` (both normalised by Scenario)."""
    try:
        return Scenario.from_dict(copy.deepcopy(dict(scenario))).to_dict() == \
            result.scenario.to_dict()
    except ConfigError:
        return False


def _vehicle_label(result: engine.Result) -> str:
    app = "w/ appendage" if result.model.spec.appendage_states else "w/o appendage"
    return result.scenario.name or f"{result.model.name} ({app})"
