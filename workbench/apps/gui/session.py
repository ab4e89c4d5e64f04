"""One browser's workbench: its settings, its last good results, its planner outputs and
playback, and the worker thread that computes them.

Threads
-------
viser runs browser callbacks in a 32-thread pool; a slider drag fires many at once. The
callbacks (the panels) only send :class:`~.protocol.Commands`: a change of settings is
applied under the session lock (microseconds) and the run is queued on the session's
:class:`~.worker.Worker`, whose one thread runs the engine and then updates this browser's
plots, tables and scene, so viser's event loop never waits for the engine. A design study
(many runs: seconds to a minute) has a worker of its own, so the vehicle view stays live
while it runs; its cells go to the server's engine processes when there are some
(:func:`.jobs.run_study`).

Failures
--------
A bad value, a failed solve, a diverging run or a planner without a path becomes a message
in this browser; the last good result stays (and stays exported) and nothing else is
touched. A run that is "ok" but exceeded a bound of the vehicle's envelope says which
(:func:`workbench.engine.exceeded`).
"""

from __future__ import annotations

import collections
import copy
import json
import sys
import threading
import time
import traceback
from dataclasses import dataclass
from typing import Any, Callable, Mapping, Sequence

from models import ConfigError

from ...batch import jobs as batch
from ...engine import closed_loop as engine, results
from ...engine.scenario import Scenario
from ...batch.study import benefit_verdict
from . import jobs
from .panels import Panels
from .protocol import (Mutation, PlannerState, Playback, PlaybackView, ResultsView,
                       StudyView, View)
from .scene import SceneView, track_from_result, track_from_trajectory
from .settings import (Settings, StudyRecord, axis_label, comparison_scenario,
                       design_study, map_metric, planner_map, slim_row, study_metrics)
from .worker import Worker

STUDY_DRAW_S = 0.5
"""A running design study's heatmap is redrawn at most this often (each draw sends the
whole figure)."""

SETTINGS_KEY = "workbench.settings"
"""The browser's localStorage key of its settings (survive a server restart)."""


def describe_error(exc: BaseException) -> str:
    """One line for the browser: the field and what is allowed, or what failed."""
    if isinstance(exc, ConfigError):
        return f"{exc.field}: {exc.message}"
    if isinstance(exc, ImportError):
        return f"not available yet: {exc}"
    return f"internal error: {type(exc).__name__}: {exc}"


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
        A :class:`~workbench.engine.runner.EnginePool` (or anything with its ``run``): the
        engine part of re-runs goes to its worker processes, off this process's GIL.
        None: ``engine.run`` in the owner thread.
    """

    def __init__(self, *, gui: Any, scene: Any, client: Any = None,
                 settings: Settings | None = None, prefix: str = "/wb",
                 on_saved: Callable[["Session"], None] | None = None,
                 debounce_s: float = 0.025, name: str = "session",
                 engine_pool: Any = None) -> None:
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
        self.study: StudyRecord | None = None
        """The last design study: complete, or cancelled with the cells it finished."""
        self._study_partial: StudyRecord | None = None
        """The running study's record (kept by a user's cancel)."""
        self._closed = False
        self.playback = Playback()
        self.view_mode = "vehicle"
        self._notice: tuple[str, str] = ("", "info")
        self._on_saved = on_saved
        self.engine_pool = engine_pool
        self.worker = Worker(f"workbench-{name}", on_error=self._job_failed,
                             on_finished=self._job_finished, debounce_s=debounce_s)
        self.study_worker = Worker(f"workbench-{name}-study", on_error=self._study_failed,
                                   on_finished=self._study_finished, debounce_s=debounce_s)
        with self.lock:
            self.view = SceneView(scene, prefix=prefix)
            """The 3-D scene (vehicles, planner map)."""
            self.panels: View = Panels(gui, self, self.settings)
            """The controls and results panel, drawn only through :class:`View`; they
            reach this session only through :class:`~.protocol.Commands`."""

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

    def saved_state(self) -> tuple[Settings, engine.Result | None, engine.Result | None,
                                   StudyRecord | None]:
        """(a copy of the settings, the last good result, its comparison, the last design
        study): what outlives the browser's connection."""
        with self.lock:
            return copy.deepcopy(self.settings), self.result, self.partner, self.study

    # -- engine runs -------------------------------------------------------------------
    def request_run(self) -> None:
        """Re-run the engine on the current settings (newest request wins)."""
        with self.lock:
            main = self.settings.scenario_copy()
            compare = self.settings.compare
            notice, self._notice = self._notice, ("", "info")
        partner = (lambda: comparison_scenario(main)) if compare else None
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
            if out.main.status == "cancelled":
                return
            if out.main.status == "ok":
                self.result, self.failed = out.main, None
                self.partner = out.partner if out.partner and out.partner.status == "ok" else None
            else:
                self.failed = out.main
            text, level, notify = self._run_message(out)
            self.show_message(text, level=level, notify=notify)
            self.runs_done += 1
            self._show_results()
            self.latencies_ms.append((time.perf_counter() - out.changed_at) * 1e3)
            self.view.set_runs(self.tracks())
            self.playback.time = 0.0
            self._sync_playback()
            self.show_frame()
        if self._on_saved is not None and out.main.status == "ok":
            self._on_saved(self)

    def _run_message(self, out: RunOutcome) -> tuple[str, str, bool]:
        """(text, level, notify) a delivered run shows: its failure, a comparison
        vehicle's, the change's notice, or "ok"; an ok run that exceeded a bound of the
        vehicle's envelope says which (a warning in the status line, no notification:
        while a slider is dragged through such weights every run would pop one up)."""
        main = out.main
        if main.status != "ok":
            if self._failed_elsewhere():
                kept = (f"; shown for {main.model.title} alone (the last good result, of "
                        f"{self.result.model.title}, is kept for export)")
            else:
                kept = "; the last good result is kept" if self.result else ""
            return f"{main.status}: {main.reason}{kept}", "error", True
        if out.partner is not None and out.partner.status != "ok":
            text, level = (f"comparison vehicle: {out.partner.status}: {out.partner.reason}",
                           "warning")
        elif out.partner_error:
            text, level = f"comparison vehicle: {out.partner_error}", "warning"
        elif out.notice[0]:
            text, level = (f"{out.notice[0]} (run: ok, {main.wall_time * 1e3:.0f} ms)",
                           out.notice[1])
        else:
            text, level = (f"{main.model.title}, {main.scenario.controller}: ok "
                           f"({main.wall_time * 1e3:.0f} ms)"), "info"
        notify = level != "info"
        over = _bounds_exceeded(main, self.partner)
        if over:
            text, level = f"{text}; {over}", "warning" if level == "info" else level
        return text, level, notify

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
        """(track, label, is the comparison vehicle) of every run the scene shows."""
        if self._failed_elsewhere():  # the new vehicle, as far as it flew
            return [(track_from_result(self.failed), _vehicle_label(self.failed), False)]
        out = []
        for r, partner in ((self.result or self.failed, False), (self.partner, True)):
            if r is not None:
                out.append((track_from_result(r), _vehicle_label(r), partner))
        return out

    def _show_results(self) -> None:
        shown, labels = self.results()
        if shown:
            self.panels.show_results(ResultsView(shown, labels, self.settings.signals,
                                                 self.runs_done))

    # -- playback (animator thread or a control) ---------------------------------------
    def duration(self) -> float:
        """Length (s) of what the scene plays in its current mode."""
        return self.view.duration(self.view_mode)

    def show_frame(self) -> None:
        self.view.show(self.playback.time, self.view_mode)

    def _sync_playback(self, *, throttle: bool = False) -> None:
        pb = self.playback
        self.panels.sync_playback(PlaybackView(pb.time, self.duration(), pb.playing),
                                  throttle=throttle)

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
            self._sync_playback(throttle=not finished)
        finally:
            self.lock.release()

    def seek(self, t: float) -> None:
        """Show the run at ``t`` s; scrubbing pauses playback."""
        with self.lock:
            self.playback.time = min(max(float(t), 0.0), self.duration())
            self.playback.playing = False
            self.show_frame()
            self._sync_playback()

    def set_playing(self, playing: bool) -> None:
        """Play (from the start if at the end) or pause."""
        with self.lock:
            if playing and self.playback.time >= self.duration():
                self.playback.time = 0.0  # Play at the end replays
            self.playback.playing = playing
            self._sync_playback()

    def toggle_playing(self) -> None:
        with self.lock:
            self.set_playing(not self.playback.playing)

    def set_view(self, mode: str) -> None:
        """Show the "vehicle" or the "planner" scene, from its start."""
        with self.lock:
            self.view_mode = mode
            self.playback.time = 0.0
            self.view.set_mode(mode)
            self._sync_playback()
            self.show_frame()
            if self.client is not None:
                self.view.aim_camera(self.client.camera, mode)

    # -- redraw without re-running (signal selection) ---------------------------------
    def redraw(self) -> None:
        self.worker.submit("plot", lambda cancel: None, lambda _: self._redraw())

    def _redraw(self) -> None:
        with self.lock:
            self._show_results()

    # -- presets, import, export -------------------------------------------------------
    def load_preset(self, scenario: Mapping[str, Any], *, presets: Sequence[str],
                    label: str) -> None:
        """Load one run of a ``workbench reproduce`` experiment and run it, in the
        session's preset if the experiment has it, else in ``presets[0]``."""
        with self.lock:
            current = self.settings.scenario.get("preset", "thesis")
        preset = current if current in presets else presets[0]
        label = f"{label} ({preset})"

        def mutate(s: Settings) -> None:
            s.load_scenario(scenario, preset=preset)
        if self.change(mutate, rebuild=True, notice=f"loaded preset {label}"):
            self.show_message(f"loaded preset {label}; running…")

    def export_dict(self) -> dict[str, Any]:
        """The session document (:func:`workbench.engine.results.export_document`): settings,
        last good results and the last design study (``study_result``); ``workbench run``
        accepts it unchanged."""
        with self.lock:
            doc = results.export_document(self.settings.to_dict(), self.result, self.partner)
            if self.study is not None:
                doc["study_result"] = self.study.to_dict()
            return doc

    def export_json(self) -> str:
        """:meth:`export_dict` as JSON (:func:`workbench.engine.results.dumps`)."""
        return results.dumps(self.export_dict())

    def export_toml(self) -> str:
        """The scenario as a TOML file ``workbench run`` reads."""
        with self.lock:
            return Scenario.from_dict(self.settings.scenario_copy()).to_toml()

    def export(self, kind: str) -> None:
        """Send the browser a file: "json" (settings + results) or "toml" (scenario)."""
        try:
            if kind == "toml":
                name, text = "workbench-scenario.toml", self.export_toml()
            else:
                name, text = "workbench-session.json", self.export_json()
        except Exception as exc:
            with self.lock:
                self.show_message(describe_error(exc), level="error")
            return
        self.download(name, text)

    def import_file(self, name: Any, content: Any) -> bool:
        """The Import button: size, UTF-8 and JSON syntax are checked before the file is
        parsed (:func:`workbench.engine.results.decode`); the name is never used as a path."""
        try:
            filename, text = results.decode(name, content)
        except ConfigError as exc:
            with self.lock:
                self.show_message(f"import: {exc.field}: {exc.message}", level="error")
            return False
        return self.import_text(text, filename=filename)

    def import_text(self, text: str, *, filename: str = "settings.json") -> bool:
        """Load settings (and results, if the file has them) from an exported JSON, a
        result JSON or a scenario TOML; on error say why and keep everything."""
        try:
            data = results.parse(text, filename=filename)
            settings = Settings.from_dict(data)
            result, partner = results.results_of(data)
            record = None
            if isinstance(data, Mapping) and not results.is_result(data) \
                    and data.get("study_result") is not None:
                record = StudyRecord.from_dict(data["study_result"])
        except ConfigError as exc:
            with self.lock:
                self.show_message(f"import: {exc.field}: {exc.message}", level="error")
            return False
        self.restore(settings, result=result, partner=partner, study=record)
        self.show_message(f"imported {filename}")
        return True

    def restore(self, settings: Settings, *, result: engine.Result | None = None,
                partner: engine.Result | None = None, study: StudyRecord | None = None
                ) -> None:
        """Adopt settings (and results, and a design study): controls follow; re-run unless
        the result is of exactly these settings."""
        with self.lock:
            replan = settings.planner != self.settings.planner
            self.settings = settings
            self.panels.rebuild(self.settings)
            self._remember()
            if study is not None:
                # A study still running is not the one imported: stop it, keep no part of it.
                self._study_partial = None
                self.study_worker.cancel("study")
                self.study = study
                self.panels.show_study(self._study_view())
            current = result is not None and _same_scenario(settings.scenario, result)
            if result is not None:
                self.result, self.partner, self.failed = result, partner, None
                self._show_results()
                self.view.set_runs(self.tracks())
                self.playback.time = 0.0
                self.show_frame()
        if not current:
            self.request_run()
        if replan:  # another map, vehicle, start or goal: its graph, not the last one's
            self.cancel_planner()
            self.planner_request("graph", show=False)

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

    def cancel_planner(self) -> None:
        """Cancel a pending or running flight or Monte Carlo batch."""
        for kind in ("fly", "montecarlo"):
            self.worker.cancel(kind)

    def _plan_job(self, p: Mapping[str, Any], cancel: threading.Event) -> tuple:
        """Algorithm 1 from the chosen start (the cover the flight will fly; cached while
        map, seed and start stay) and Dijkstra to the chosen goal: milliseconds, so in
        the owner thread."""
        import planner

        omap = planner_map(p)
        key = jobs.graph_key(p, omap)
        cover = self.planner.cover
        if cover is None or self.planner.key != key:
            from ...engine import planning

            cover, _ = planning.plan(omap, seed=int(p["seed"]))
        return omap, cover, planner.plan_path(cover, start=omap.start, goal=omap.goal), key

    def _fly_job(self, p: Mapping[str, Any], cancel: threading.Event) -> tuple:
        """:func:`.jobs.fly`, with the graph it flew (shown first when no graph, or
        another map's, is on screen)."""
        return self._offload(jobs.fly, p, cancel)

    def _mc_job(self, p: Mapping[str, Any], cancel: threading.Event) -> dict:
        return self._offload(jobs.monte_carlo, p, cancel)

    def _offload(self, job: Callable[..., Any], p: Mapping[str, Any],
                 cancel: threading.Event) -> Any:
        """A planner job in the engine's worker processes (``engine_pool``), else here in
        the owner thread; either way, it blocks the owner thread until it is done."""
        progress = self.panels.progress_reporter(always=True)
        if self.engine_pool is None:
            return job(p, cancel=cancel, progress=progress)
        return self.engine_pool.call(job, dict(p), cancel=cancel, progress=progress)

    def _deliver_planner(self, kind: str, value: Any, show: bool) -> None:
        deliver = {"graph": self._deliver_graph, "fly": self._deliver_flight,
                   "montecarlo": self._deliver_montecarlo}[kind]
        with self.lock:
            self.panels.set_progress(None)
            deliver(value, show)
            self.panels.show_planner(self.planner)
            if show and self.view_mode != "planner":
                self.set_view("planner")

    def _chosen_map(self) -> str:
        return self.settings.planner["map"]

    def _deliver_graph(self, value: tuple, show: bool) -> None:
        omap, cover, plan, key = value
        if key[0] != self._chosen_map():
            return  # a graph of a map the user has left meanwhile
        st = self.planner
        if self.view.set_map(omap):  # another map: the last one's flight and batch go
            st.flight = st.montecarlo = None
            if self.view_mode == "planner":
                self.playback.time = 0.0
                self._sync_playback()
                if self.client is not None:
                    self.view.aim_camera(self.client.camera, "planner")
        st.omap, st.cover, st.plan, st.key = omap, cover, plan, key
        self.view.set_cover(cover.bounds)
        self.view.set_plan(plan)
        self.panels.show_planner_points(omap.start, omap.goal)
        if not plan.found:
            self.show_message(f"no path: {plan.message}", level="error")
        elif show:
            self.show_message(f"graph: {len(cover.bounds)} nodes; path: {plan.message}")

    def _deliver_flight(self, value: tuple, show: bool) -> None:
        graph, flight = value
        if graph[3][0] != self._chosen_map():
            self.show_message(f"the flight on {graph[3][0]} finished after the map was "
                              f"changed to {self._chosen_map()}: not shown", level="warning")
            return
        if self.planner.key != graph[3]:  # the graph it flew is not the one on screen
            self._deliver_graph(graph, False)
        self.planner.flight = flight
        track = track_from_trajectory(flight["trajectory"], flight.get("model"),
                                      flight.get("inputs"))
        self.view.set_flight(track, flight)
        v = flight.get("violations", {})
        count = v.get("count", 0) if isinstance(v, Mapping) else len(v)
        level = "info" if flight["status"] in ("reached", "ok") else "error"
        self.show_message(f"flight ({flight.get('model')}): {flight['status']}"
                          + (f" ({flight['reason']})" if flight.get("reason") else "")
                          + f", {count} node-bound violations", level=level)
        if self.view_mode == "planner":
            self.playback.time = 0.0
            self.playback.playing = True
            self._sync_playback()

    def _deliver_montecarlo(self, value: dict, show: bool) -> None:
        name = value.get("map", {}).get("name")
        if name != self._chosen_map():
            self.show_message(f"the Monte Carlo batch on {name} finished after the map was "
                              f"changed to {self._chosen_map()}: not shown", level="warning")
            return
        self.planner.montecarlo = value
        self.view.set_montecarlo(value.get("runs", []))
        done = "" if value.get("complete", True) else " (incomplete: cancelled)"
        self.show_message(f"Monte Carlo ({value.get('model')}): "
                          f"{len(value.get('runs', []))} flights{done}")

    # -- the design study --------------------------------------------------------------
    def study_request(self) -> None:
        """Run the design study of the settings over the current scenario in the study
        worker (newest request wins: a running study is cancelled, its cells in flight
        too)."""
        with self.lock:
            options = copy.deepcopy(self.settings.study)
            base = self.settings.scenario_copy()
        self.study_worker.submit("study", lambda cancel: self._study_job(base, options, cancel),
                                 self._deliver_study)

    def cancel_study(self) -> None:
        """Cancel a pending or running design study; the cells it finished are kept."""
        self.study_worker.cancel("study")

    def _study_view(self, record: StudyRecord | None = None, *,
                    running: bool = False) -> StudyView | None:
        record = record if record is not None else self.study
        if record is None:
            return None
        snapshot = copy.copy(record)
        snapshot.rows = list(record.rows)  # drawn while the study thread appends rows
        # the settings' metric is the current vehicle's; a kept study of another one is
        # drawn in its own vehicle's counterpart (θ ↔ θ1), not as a grid of "—"
        metric = map_metric(self.settings.study["metric"], self.settings.model, record.model)
        return StudyView(snapshot, metric, running)

    def redraw_study(self) -> None:
        """Draw the kept study in the metric the settings now choose (milliseconds: no
        re-run, so here in the caller's thread)."""
        with self.lock:
            if self.study is not None and self._study_partial is None:
                self.panels.show_study(self._study_view())

    def _study_job(self, base: dict, options: dict, cancel: threading.Event
                   ) -> StudyRecord | None:
        """Build the study (every cell's scenario checked: a value the engine refuses is a
        message naming ``study.<axis>``), draw its empty grid, run it (:func:`.jobs.
        run_study`), redrawing as rows arrive."""
        self._study_partial = None
        s = design_study(base, options)
        axes = tuple(options["axes"])
        record = StudyRecord(axes, {a: list(options["values"][a]) for a in axes}, base, [], s,
                             complete=False)
        metrics = study_metrics(record.model)
        drawn = [0.0]

        def on_row(row: dict) -> None:
            record.rows.append(slim_row(row, metrics))

        def progress(p: batch.Progress) -> None:
            if cancel.is_set():
                return  # a newer study or a cancel: this one's picture is stale
            with self.lock:
                self.panels.show_study_progress(p.done / max(p.total, 1),
                                                f"{p.line('cells')}")
                now = time.perf_counter()
                if p.done and now - drawn[0] >= STUDY_DRAW_S:
                    drawn[0] = now
                    self.panels.show_study(self._study_view(record, running=True))

        with self.lock:
            if cancel.is_set():
                return None
            self._study_partial = record
            self.panels.show_study(self._study_view(record, running=True))
            self.panels.show_study_progress(0.0, f"0/{record.cells} cells, starting…")
        pool = self.engine_pool
        out = jobs.run_study(s, cancel=cancel, progress=progress, on_row=on_row,
                             call=jobs.call_here if pool is None else pool.call,
                             workers=1 if pool is None else pool.processes)
        record.complete, record.runs, record.wall_time_s = out.complete, out.runs, \
            out.wall_time_s
        return record

    def _deliver_study(self, record: StudyRecord | None) -> None:
        if record is None:
            return
        with self.lock:
            self.study, self._study_partial = record, None
            self.panels.show_study_progress(None)
            self.panels.show_study(self._study_view())
            metric = self.settings.study["metric"]
            ratios = [r.get(f"benefit.{metric}") for r in record.rows]
            helps = [benefit_verdict(v) for v in ratios].count("helps")
            self.show_message(f"design study: {len(record.rows)} cells, {record.runs} runs in "
                              f"{record.wall_time_s:.1f} s; the appendage helps in {helps} "
                              f"({metric})")
        if self._on_saved is not None:
            self._on_saved(self)

    def _study_finished(self, kind: str, cancelled: bool, idle: bool) -> None:
        """After a study job: a cancel by the user (nothing newer pending) keeps the cells
        the study finished, and the study says so; a newer study draws itself."""
        if not cancelled or not idle or self._closed:
            return
        with self.lock:
            partial, self._study_partial = self._study_partial, None
            self.panels.show_study_progress(None)
            if partial is not None and partial.rows:
                partial.complete = False
                self.study = partial
                self.show_message(f"design study cancelled: {len(partial.rows)} of "
                                  f"{partial.cells} cells kept")
            else:
                kept = " (the last study is kept)" if self.study is not None else ""
                self.show_message(f"design study cancelled{kept}")
            self.panels.show_study(self._study_view())
        if partial is not None and partial.rows and self._on_saved is not None:
            self._on_saved(self)  # the kept cells are what a reload brings back

    def _study_failed(self, kind: str, exc: BaseException) -> None:
        if not isinstance(exc, (ConfigError, ImportError)):
            print(f"[workbench] {self.name}: design study failed", file=sys.stderr)
            traceback.print_exception(exc, file=sys.stderr)
        with self.lock:
            self._study_partial = None
            self.panels.show_study_progress(None)
            kept = " (the last design study is kept)" if self.study is not None else ""
            self.show_message(describe_error(exc) + kept, level="error")
            self.panels.show_study(self._study_view())

    def load_study_cell(self, values: Mapping[str, Any]) -> bool:
        """Load one cell of the kept study, {axis: value} of both axes, into the vehicle
        view: the session's scenario becomes the cell's (the study's base with its values)
        and compare is switched on, so the run flies it beside the very partner its ratio
        was computed against (:func:`~.settings.comparison_scenario`)."""
        with self.lock:
            record = self.study
            if self._study_partial is not None:
                # the picker shows the running study's cells, not those of self.study
                self.show_message("a design study is running: load a cell when it has "
                                  "finished (or Cancel design study)", level="warning")
                return False
            if record is None:
                self.show_message("no design study yet: press Run design study",
                                  level="error")
                return False
            try:
                scenario = record.cell_scenario(values)
            except ConfigError as exc:
                self.show_message(describe_error(exc), level="error")
                return False
        where = ", ".join(axis_label(a, float(values[a])) for a in record.axes)

        def mutate(s: Settings) -> None:
            s.load_scenario(scenario)
            s.compare = True
        if not self.change(mutate, resync=True, notice=f"loaded design-study cell {where}"
                           " with its conventional partner"):
            return False
        with self.lock:
            self.show_message(f"loaded design-study cell {where}; running it and its "
                              "partner…")
            if self.view_mode != "vehicle":
                self.set_view("vehicle")
        return True

    # -- life cycle --------------------------------------------------------------------
    def wait_idle(self, timeout: float = 30.0) -> bool:
        """Block until both workers have nothing pending or running (tests, bench)."""
        deadline = time.monotonic() + timeout
        return (self.worker.wait_idle(timeout)
                and self.study_worker.wait_idle(max(deadline - time.monotonic(), 0.0))
                and self.worker.wait_idle(max(deadline - time.monotonic(), 0.0)))

    def close(self) -> None:
        """Stop the owner threads (the browser left); settings/results stay in the store."""
        self._closed = True
        self.worker.stop()
        self.study_worker.stop()


def _bounds_exceeded(main: engine.Result, partner: engine.Result | None) -> str:
    """"bounds exceeded: theta2 by 19°, …" for an ok run (and its comparison vehicle)
    beyond the vehicle's envelope, else ""."""
    parts = []
    over = engine.exceeded(main)
    if over:
        parts.append("bounds exceeded: " + ", ".join(over))
    over = engine.exceeded(partner) if partner is not None else []
    if over:
        parts.append("comparison vehicle's bounds exceeded: " + ", ".join(over))
    return "; ".join(parts)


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
