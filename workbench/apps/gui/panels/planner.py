"""The **Planner** tab: a shipped map (planar or 3-D), the vehicle that flies it, the graph's
seed, start and goal, Run plan, the Monte Carlo batch and Cancel, and under them the plan's,
the flight's and the batch's numbers — all in the tab a student opens to plan."""

from __future__ import annotations

from typing import Any, Sequence

from models import ConfigError

from ..protocol import PlannerState
from ..readouts import planner_markdown
from ..settings import Settings
from ..settings.planner import (ANGLE_LABEL, DIMENSION_LABEL, PLANNER_VEHICLES, RUNS, SEED,
                                planner_model, shipped_map)
from .base import MODEL_BY_TITLE, TITLES, FeaturePanel, put


class PlannerPanel(FeaturePanel):
    """The planner's options, jobs and summary (the Planner tab)."""

    tab = "Planner"

    def build_tab(self, s: Settings) -> None:
        import planner

        gui, p = self.gui, s.planner
        try:  # planar maps first (the thesis'), then the quadrotors' 3-D maps
            planar, spatial = list(planner.list_maps(2)), list(planner.list_maps(3))
        except ConfigError as exc:  # no maps installed: the planner says so when used
            self.set_status(str(exc), level="error")
            planar, spatial = ["thesis"], []
        maps = planar + spatial
        with gui.add_folder("Plan", order=10):
            self.map = gui.add_dropdown(
                "map", maps, initial_value=p["map"] if p["map"] in maps else maps[0],
                hint=f"planar (x–z, the bi-rotor): {', '.join(planar)}; 3-D (z up, the "
                     f"quadrotors): {', '.join(spatial) or 'none'}")
            self.map_note = gui.add_markdown("")
            self.vehicle = gui.add_dropdown(
                "vehicle", [TITLES[m] for m in PLANNER_VEHICLES[2]],
                hint="who flies the plan: planar maps the appendage bi-rotor; 3-D maps the "
                     "appendage quadrotor or the conventional one")
            self.seed = gui.add_number("graph seed", int(p["seed"]), min=int(SEED.low),
                                       max=int(SEED.high), step=1)
            self.regenerate = gui.add_button("Regenerate graph")
            self.start = gui.add_vector2("start (x, z)", (0.0, 0.0), step=0.1)
            self.goal = gui.add_vector2("goal (x, z)", (0.0, 0.0), step=0.1)
            hint = "m, the map's frame: x forward, y left, z up"
            self.start_3d = gui.add_vector3("start (x, y, z)", (0.0, 0.0, 0.0), step=0.1,
                                            hint=hint, visible=False)
            self.goal_3d = gui.add_vector3("goal (x, y, z)", (0.0, 0.0, 0.0), step=0.1,
                                           hint=hint, visible=False)
            self.fly = gui.add_button("Run plan (A-MPC flight)")
        with gui.add_folder("Monte Carlo batch", order=20):
            self.mc_runs = gui.add_number("Monte Carlo runs per angle", int(p["runs"]),
                                          min=int(RUNS.low), max=int(RUNS.high), step=1)
            self.mc_angles = gui.add_text(_angles_label(2), _angles_text(p["angles_deg"]))
            self.montecarlo = gui.add_button("Run Monte Carlo batch")
        self.cancel = gui.add_button("Cancel planner job", color="red", order=30)
        self.md = gui.add_markdown("*regenerate the graph to plan*", order=40)

    def wire(self) -> None:
        change = self.set_options
        self._on(self.map, lambda e: change(map=e.target.value, start=None, goal=None))
        # An unknown title passes through as itself: the settings refuse it by name.
        self._on(self.vehicle, lambda e: change(
            model=MODEL_BY_TITLE.get(e.target.value, e.target.value)))
        self._on(self.seed, lambda e: change(seed=e.target.value))
        for dimension in (2, 3):
            start, goal = self.points(dimension)
            self._on(start, lambda e: change(start=list(e.target.value)))
            self._on(goal, lambda e: change(goal=list(e.target.value)))
        self._on(self.mc_runs, lambda e: change(runs=e.target.value, plan=False))
        self._on(self.mc_angles, lambda e: change(angles_deg=e.target.value, plan=False))
        self.regenerate.on_click(lambda e: self.cmd.planner_request("graph"))
        self.fly.on_click(lambda e: self.cmd.planner_request("fly"))
        self.montecarlo.on_click(lambda e: self.cmd.planner_request("montecarlo"))
        self.cancel.on_click(lambda e: self.cmd.cancel_planner())

    def set_options(self, *, plan: bool = True, **values: Any) -> None:
        """Planner options from their controls (:meth:`Settings.set_planner`); a new map,
        vehicle, seed, start or goal re-plans (``plan``). A new map also cancels the old
        one's flight or batch and re-draws the planner controls (planar ↔ 3-D)."""
        new_map = "map" in values
        if self.cmd.change(lambda s: s.set_planner(**values), rerun=False, resync=new_map):
            if new_map:
                self.cmd.cancel_planner()
            if plan:
                self.cmd.planner_request("graph")

    def points(self, dimension: int) -> tuple[Any, Any]:
        """The (start, goal) controls of maps of ``dimension``."""
        return (self.start, self.goal) if dimension == 2 else (self.start_3d, self.goal_3d)

    def sync(self, s: Settings) -> None:
        p = s.planner
        try:
            omap = shipped_map(p["map"])
        except ConfigError:  # cannot be in the settings; the planner says so when used
            return
        dim = omap.dim
        for d in (2, 3):
            for handle in self.points(d):
                if handle.visible != (d == dim):
                    handle.visible = d == dim
        for name, handle, default in zip(("start", "goal"), self.points(dim),
                                         (omap.start, omap.goal)):
            put(handle, tuple(float(v) for v in p.get(name) or default))  # None: the map's
        options = tuple(TITLES[m] for m in PLANNER_VEHICLES[dim])
        if tuple(self.vehicle.options) != options:
            self.vehicle.options = options
        put(self.vehicle, TITLES[planner_model(p, dim)])
        self.vehicle.disabled = len(options) == 1
        put(self.map, p["map"])
        note = _map_note(omap, planner_model(p, dim))
        if self.map_note.content != note:
            self.map_note.content = note
        if self.mc_angles.label != _angles_label(dim):
            self.mc_angles.label = _angles_label(dim)
        put(self.seed, int(p["seed"]))
        put(self.mc_runs, int(p["runs"]))
        put(self.mc_angles, _angles_text(p["angles_deg"]))

    def show_points(self, start: Sequence[float], goal: Sequence[float]) -> None:
        """Show the start and goal the plan used (the map's unless moved): [x, z] on a
        planar map, [x, y, z] on a 3-D one (m)."""
        with self.quietly():
            for handle, point in zip(self.points(len(start)), (start, goal)):
                put(handle, tuple(float(v) for v in point))

    def show(self, state: PlannerState) -> None:
        self.md.content = planner_markdown(state)


def _angles_text(angles: Sequence[float]) -> str:
    return ", ".join(f"{a:g}" for a in angles)


def _angles_label(dimension: int) -> str:
    """The Monte Carlo angle box's label: the field its messages name."""
    return f"{ANGLE_LABEL[dimension]} (deg, comma-separated)"


def _map_note(omap: Any, model: str) -> str:
    """One line under the map choice: its kind, frame, size and the vehicle that flies it."""
    span = " × ".join(f"{omap.bounds[2 * i + 1] - omap.bounds[2 * i]:g}"
                      for i in range(omap.dim))
    frame = "x–z plane" if omap.dim == 2 else "z up, x forward, y left"
    return (f"*{DIMENSION_LABEL[omap.dim]} map, {span} m ({frame}), "
            f"{len(omap.obstacles)} obstacles; flown by {TITLES[model]}*")
