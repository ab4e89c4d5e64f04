"""The planner's side of a session (:class:`PlannerPart`): the graph (Algorithm 1's cover
and Dijkstra's path) of the chosen map, seed, start and goal, the A-MPC flight along it and
the Monte Carlo batch, computed in the owner thread (flight and batch in the server's engine
processes when there are some: :mod:`..jobs`) and drawn on this map only."""

from __future__ import annotations

import copy
import threading
from typing import Any, Callable, Mapping

from .. import jobs
from ..protocol import PlannerState
from ..scene import track_from_trajectory
from ..settings.planner import planner_map
from .base import SessionBase


class PlannerPart(SessionBase):
    """Planner jobs and their delivery (uses the playback to fly a new flight)."""

    def __init__(self, **kw: Any) -> None:
        super().__init__(**kw)
        self.planner = PlannerState()

    def _job_finished(self, kind: str, cancelled: bool, idle: bool) -> None:
        super()._job_finished(kind, cancelled, idle)
        if cancelled and idle and kind in ("fly", "montecarlo"):
            with self.lock:
                self.show_message(f"{'flight' if kind == 'fly' else 'Monte Carlo'} cancelled")

    def planner_request(self, kind: str, *, show: bool = True) -> None:
        """"graph" (cover + Dijkstra), "fly" (A-MPC flight) or "montecarlo"; ``show``
        switches the scene to the planner when the result arrives."""
        with self.lock:
            p = copy.deepcopy(self.settings.planner)
        job = {"graph": self._plan_job, "fly": self._fly_job, "montecarlo": self._mc_job}[kind]
        self.worker.submit(kind, lambda cancel: job(p, cancel),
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
            from ....engine import planning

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

