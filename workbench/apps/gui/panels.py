"""The controls of one browser (viser GUI, grouped in folders) and the results panel.

The panels draw what their session holds (they are its :class:`~.protocol.View`) and turn
the user's changes into the session's :class:`~.protocol.Commands`: a change of settings
is a :class:`~.settings.Settings` method handed to ``change``. They never run the engine,
hold the session's lock or see its worker, and this module does not import the session.
Values typed outside a slider's range are clipped by the settings and the slider is put
back, with a message naming the field and range.

Setting a control from Python fires its callbacks at once, in the same thread (viser).
While the panels put controls at the settings' values (:meth:`Panels._quietly`) the
callbacks that fire in that thread are dropped; a browser's change, in viser's thread
pool, is not.
"""

from __future__ import annotations

import contextlib
import threading
import time
from typing import Any, Callable, Iterator, Sequence

import models
from ...engine.defaults import MPC_MODES as MPC_CONTROLLERS
from models import ConfigError

from ...reports.experiments import list_experiments, runs
from . import settings as st
from .protocol import (Commands, Mutation, PlannerState, PlaybackView, Progress, ResultsView,
                       StudyView)
from .readouts import ResponsePlot, StudyPlot, cell_markdown, default_signals
from .readouts import metrics_markdown, planner_markdown, run_weights_markdown, study_markdown

TITLES = {name: models.SPECS[name].title for name in models.NAMES}
MODEL_BY_TITLE = {title: name for name, title in TITLES.items()}
LABEL_BY_CONTROLLER = {v: k for k, v in st.CONTROLLER_LABELS.items()}
WEIGHT_MARKS = ((-2, "0.01"), (0, "1"), (2, "100"))
"""Slider marks of a log₁₀ weight (the left end is 0 for Q, 1e-4 for R)."""


class _Quiet(threading.local):
    depth = 0
    """> 0 while the panels set control values in this thread."""


class Panels:
    """All GUI elements of one session, and the glue from them to its commands.

    Parameters
    ----------
    gui
        Where the elements go (``client.gui``, or ``server.gui`` without a browser).
    commands
        The session, as far as the panels see it.
    settings
        What the controls start at.
    """

    def __init__(self, gui: Any, commands: Commands, settings: st.Settings) -> None:
        self.gui, self.cmd = gui, commands
        self._quiet = _Quiet()
        self._built_for = ""
        """The model the vehicle-dependent controls were built for (late events of the
        previous vehicle's sliders are dropped)."""
        self._vehicle_handles: list[Any] = []
        self.q: dict[str, Any] = {}
        self.r: dict[str, Any] = {}
        self.initial: dict[str, Any] = {}
        self.reference: dict[str, Any] = {}
        self.signal_boxes: dict[str, Any] = {}
        self._last_slider_sync = 0.0
        self._progress_lock = threading.Lock()
        self._study: StudyView | None = None
        """The design study last drawn (the cell picker redraws it)."""
        self._study_lock = threading.Lock()

        self._build_status(gui)
        self._build_vehicle(gui, settings)
        self._build_presets(gui)
        self._build_weights(gui)
        self._build_limits(gui)
        self.ir_folder = gui.add_folder("Initial angles & reference steps", order=50)
        self._build_horizons(gui, settings)
        self._build_simulation(gui, settings)
        self._build_playback(gui, settings)
        self._build_planner(gui, settings.planner)
        self._build_session(gui)
        self._build_results(gui, settings)
        self.rebuild(settings)

    # -- callbacks: the user's changes, never the panels' own -------------------------
    @contextlib.contextmanager
    def _quietly(self) -> Iterator[None]:
        """Set control values without their callbacks acting (in this thread only)."""
        self._quiet.depth += 1
        try:
            yield
        finally:
            self._quiet.depth -= 1

    def _on(self, handle: Any, callback: Callable[[Any], Any]) -> None:
        """``callback(event)`` on each change of ``handle`` by the user."""
        def cb(event: Any) -> None:
            if not self._quiet.depth:
                callback(event)
        handle.on_update(cb)

    def _change(self, mutate: Mutation, **kw: Any) -> Callable[[Any], None]:
        """A callback that hands ``mutate`` to the session (see :meth:`Commands.change`)."""
        return lambda event: self.cmd.change(mutate, **kw)

    # -- building: one folder each ------------------------------------------------------
    def _build_status(self, gui: Any) -> None:
        self.status = gui.add_markdown("Starting…", order=0)
        self.progress = gui.add_progress_bar(0.0, visible=False, animated=False, order=1)

    def _build_vehicle(self, gui: Any, s: st.Settings) -> None:
        with gui.add_folder("Vehicle", order=10):
            self.model = gui.add_dropdown("model", list(TITLES.values()),
                                          initial_value=TITLES[s.model])
            self.preset = gui.add_dropdown("preset", list(models.PRESETS),
                                           initial_value=s.scenario.get("preset", "thesis"),
                                           hint="thesis: as published (quirks E1, E2, E7); "
                                                "consistent: one parameter set")
            self.controller = gui.add_dropdown("controller", list(st.CONTROLLER_LABELS),
                                               initial_value=LABEL_BY_CONTROLLER[s.controller],
                                               hint="LQR family or MPC family (MPC, A-MPC, "
                                                    "A-MPC along the prediction, NMPC)")
            self.compare = gui.add_checkbox("compare vehicles", s.compare,
                                            hint="also fly the conventional / appendage "
                                                 "vehicle with the same scenario and weights")
        # An unknown title or label (a client can send any string) passes through as
        # itself, so the setter refuses it with the allowed names.
        self._on(self.model, lambda e: self.cmd.change(
            lambda s: s.set_model(MODEL_BY_TITLE.get(e.target.value, e.target.value))))
        self._on(self.preset, lambda e: self.cmd.change(
            lambda s: s.set_choice("preset", e.target.value)))
        self._on(self.controller, lambda e: self.cmd.change(lambda s: s.set_choice(
            "controller", st.CONTROLLER_LABELS.get(e.target.value, e.target.value))))
        self._on(self.compare, lambda e: self.cmd.change(
            lambda s: setattr(s, "compare", bool(e.target.value))))

    def _build_presets(self, gui: Any) -> None:
        self._experiments: dict[str, Any] = {}
        try:
            for exp in list_experiments():
                if exp.kind in ("table", "figure"):
                    self._experiments[f"{exp.id}: {exp.title[:48]}"] = exp
        except Exception:  # a broken experiment file must not cost the GUI
            self._experiments = {}
        self._exp_runs: dict[str, dict] = {}
        with gui.add_folder("Teaching presets (workbench reproduce)", order=20,
                            expand_by_default=False):
            self.experiment = gui.add_dropdown("experiment", ["—", *self._experiments])
            self.exp_run = gui.add_dropdown("row / case", ["—"])
            self.load_run = gui.add_button("Load preset")
        self._on(self.experiment, lambda e: self._experiment_selected())
        self._on(self.exp_run, lambda e: self._load_run())
        self.load_run.on_click(lambda e: self._load_run())

    def _build_weights(self, gui: Any) -> None:
        self.weights_folder = gui.add_folder("Weights (log₁₀)", order=30)
        with self.weights_folder:
            self.weights_note = gui.add_markdown("", order=0)
            self.reset = gui.add_button("Reset weights", order=1000)
        self.reset.on_click(self._change(lambda s: s.reset_weights(), resync=True))

    def _build_limits(self, gui: Any) -> None:
        self.limits_folder = gui.add_folder("Appendage limits", order=40)
        with self.limits_folder:
            self.tau_on = gui.add_checkbox("limit torque", False, hint="saturate |τ| ≤ τ_max")
            self.tau_max = gui.add_slider("τ_max (N·m)", st.TAU_MAX.low, st.TAU_MAX.high, 0.05,
                                          5.0)
            self.rate_on = gui.add_checkbox("limit torque rate", False,
                                            hint="|Δτ| ≤ rate·Ts (MPC controllers only)")
            self.rate_max = gui.add_slider("τ rate max (N·m/s)", st.TAU_RATE_MAX.low,
                                           st.TAU_RATE_MAX.high, 0.1, 50.0)
        for key, toggle, slider, rng in (
                ("limits.tau_max", self.tau_on, self.tau_max, st.TAU_MAX),
                ("limits.tau_rate_max", self.rate_on, self.rate_max, st.TAU_RATE_MAX)):
            self._on(toggle, lambda e, k=key, h=slider, r=rng: self.cmd.change(
                lambda s: s.set_limit(k, e.target.value, h.value, r)))
            self._on(slider, self._limit_cb(key, toggle, rng))

    def _build_horizons(self, gui: Any, s: st.Settings) -> None:
        with gui.add_folder("MPC horizons", order=60, expand_by_default=False):
            np_, nc = s.horizons()
            self.np_ = gui.add_slider("Np (steps)", int(st.NP.low), int(st.NP.high), 1,
                                      min(max(np_, int(st.NP.low)), int(st.NP.high)))
            self.nc = gui.add_slider("Nc (steps)", int(st.NC.low), int(st.NC.high), 1,
                                     min(max(nc, int(st.NC.low)), int(st.NC.high)))
        self._on(self.np_, self._value_cb("mpc.Np", st.NP))
        self._on(self.nc, self._value_cb("mpc.Nc", st.NC))

    def _build_simulation(self, gui: Any, s: st.Settings) -> None:
        with gui.add_folder("Simulation", order=70):
            self.duration = gui.add_slider("duration (s)", st.DURATION.low, st.DURATION.high,
                                           0.5, float(s.scenario.get("duration", 10.0)))
        self._on(self.duration, self._value_cb("duration", st.DURATION))

    def _build_playback(self, gui: Any, s: st.Settings) -> None:
        with gui.add_folder("Playback", order=80):
            self.view_mode = gui.add_button_group("scene", ("Vehicle", "Planner"))
            self.play = gui.add_button("Pause")
            self.time = gui.add_slider("time (s)", 0.0, 10.0, 0.01, 0.0)
            self.speed = gui.add_slider("speed (×)", st.SPEED.low, st.SPEED.high, 0.1, s.speed)
        self.view_mode.on_click(lambda e: self.cmd.set_view(e.target.value.lower()))
        self.play.on_click(lambda e: self.cmd.toggle_playing())
        self._on(self.time, lambda e: self.cmd.seek(e.target.value))
        self._on(self.speed, lambda e: self.cmd.change(lambda s: s.set_speed(e.target.value),
                                                       rerun=False))

    def _build_planner(self, gui: Any, p: dict[str, Any]) -> None:
        import planner

        try:  # planar maps first (the thesis'), then the quadrotors' 3-D maps
            planar, spatial = list(planner.list_maps(2)), list(planner.list_maps(3))
        except ConfigError as exc:  # no maps installed: the planner says so when used
            self.set_status(f"{exc.field}: {exc.message}", level="error")
            planar, spatial = ["thesis"], []
        maps = planar + spatial
        with gui.add_folder("Planner", order=90, expand_by_default=False):
            self.map = gui.add_dropdown(
                "map", maps, initial_value=p["map"] if p["map"] in maps else maps[0],
                hint=f"planar (x–z, the bi-rotor): {', '.join(planar)}; 3-D (z up, the "
                     f"quadrotors): {', '.join(spatial) or 'none'}")
            self.map_note = gui.add_markdown("")
            self.planner_vehicle = gui.add_dropdown(
                "vehicle", [TITLES[m] for m in st.PLANNER_VEHICLES[2]],
                hint="who flies the plan: planar maps the appendage bi-rotor; 3-D maps the "
                     "appendage quadrotor or the conventional one")
            self.seed = gui.add_number("graph seed", int(p["seed"]), min=int(st.SEED.low),
                                       max=int(st.SEED.high), step=1)
            self.regenerate = gui.add_button("Regenerate graph")
            self.start = gui.add_vector2("start (x, z)", (0.0, 0.0), step=0.1)
            self.goal = gui.add_vector2("goal (x, z)", (0.0, 0.0), step=0.1)
            hint = "m, the map's frame: x forward, y left, z up"
            self.start_3d = gui.add_vector3("start (x, y, z)", (0.0, 0.0, 0.0), step=0.1,
                                            hint=hint, visible=False)
            self.goal_3d = gui.add_vector3("goal (x, y, z)", (0.0, 0.0, 0.0), step=0.1,
                                           hint=hint, visible=False)
            self.fly = gui.add_button("Run plan (A-MPC flight)")
            self.mc_runs = gui.add_number("Monte Carlo runs per angle", int(p["runs"]),
                                          min=int(st.RUNS.low), max=int(st.RUNS.high), step=1)
            self.mc_angles = gui.add_text(_angles_label(2), _angles_text(p["angles_deg"]))
            self.montecarlo = gui.add_button("Run Monte Carlo batch")
            self.cancel = gui.add_button("Cancel planner job", color="red")
        self._wire_planner()

    def points(self, dimension: int) -> tuple[Any, Any]:
        """The (start, goal) controls of maps of ``dimension``."""
        return (self.start, self.goal) if dimension == 2 else (self.start_3d, self.goal_3d)

    def _wire_planner(self) -> None:
        change = self._planner_change
        self._on(self.map, lambda e: change(map=e.target.value, start=None, goal=None))
        # An unknown title passes through as itself: the settings refuse it by name.
        self._on(self.planner_vehicle, lambda e: change(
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

    def _build_session(self, gui: Any) -> None:
        with gui.add_folder("Session", order=100, expand_by_default=False):
            self.export_json = gui.add_button("Export settings + results (JSON)")
            self.export_toml = gui.add_button("Export scenario (TOML)")
            self.upload = gui.add_upload_button("Import JSON / TOML", mime_type="*/*")
            self.extras = gui.add_markdown("")
        self.export_json.on_click(lambda e: self.cmd.export("json"))
        self.export_toml.on_click(lambda e: self.cmd.export("toml"))
        self.upload.on_upload(lambda e: self.import_upload(e.target.value.name,
                                                           e.target.value.content))

    def _build_results(self, gui: Any, s: st.Settings) -> None:
        self.results_panel = gui.add_panel()
        with self.results_panel.add_tab("Response"):
            self.plot = ResponsePlot(gui)
            self.metrics = gui.add_markdown("*no result yet*")
            self.run_weights = gui.add_markdown("")
            self.signals_folder = gui.add_folder("Signals plotted", expand_by_default=False)
        with self.results_panel.add_tab("Planner"):
            self.planner_md = gui.add_markdown("*regenerate the graph to plan*")
        with self.results_panel.add_tab("Design study"):
            self._build_study(gui, s)
        gui.main_panel.dock_left()  # keep the middle of the page for the 3-D scene
        self.results_panel.dock_right()
        self.results_panel.set_width(520)

    def _build_study(self, gui: Any, s: st.Settings) -> None:
        """The design study (issue 11): options, Run / Cancel and progress, the heatmap,
        and the cell picker that loads a cell into the vehicle view. viser 1.1 sends no
        plotly click events to Python, so a cell is picked by its two values."""
        x, y = s.study["axes"]
        with gui.add_folder("Study settings"):
            self.study_x = gui.add_dropdown("x axis", st.STUDY_AXES, initial_value=x)
            self.study_y = gui.add_dropdown("y axis", st.STUDY_AXES, initial_value=y)
            self.study_values: dict[str, Any] = {}
            for axis in st.STUDY_AXES:
                rng = st.STUDY_RANGES[axis]
                self.study_values[axis] = gui.add_text(
                    _study_label(axis), _values_text(s.study["values"][axis]),
                    visible=axis in (x, y),
                    hint=f"1 to {st.MAX_STUDY_VALUES} values in {rng.describe()}, "
                         "comma-separated")
            metrics = st.study_metrics(s.model) or (s.study["metric"],)
            self.study_metric = gui.add_dropdown(
                "metric", metrics, initial_value=s.study["metric"],
                hint="the heatmap shows ours / the conventional partner's (< 1: the "
                     "appendage helps); a new choice redraws without re-running")
            self.study_note = gui.add_markdown("")
            self.study_run = gui.add_button("Run design study")
            self.study_cancel = gui.add_button("Cancel design study", color="red")
            self.study_progress = gui.add_progress_bar(0.0, visible=False, animated=False)
            self.study_line = gui.add_markdown("")
        self.study_plot = StudyPlot(gui)
        self.study_md = gui.add_markdown(
            "*choose two axes and their values, then **Run design study**: every cell "
            "flies the current vehicle's settings and its conventional partner*")
        with gui.add_folder("Load a cell"):
            self.study_pick = (gui.add_dropdown("cell: x", ("—",)),
                               gui.add_dropdown("cell: y", ("—",)))
            self.cell_md = gui.add_markdown("")
            self.load_cell = gui.add_button("Load this case (with its partner)")
        self._wire_study()

    def _wire_study(self) -> None:
        def change(mutate: Mutation) -> None:  # options only: no run, controls re-set
            self.cmd.change(mutate, rerun=False, resync=True)

        self._on(self.study_x, lambda e: change(lambda s: s.set_study_axis(0, e.target.value)))
        self._on(self.study_y, lambda e: change(lambda s: s.set_study_axis(1, e.target.value)))
        for axis, handle in self.study_values.items():
            self._on(handle, lambda e, a=axis: change(
                lambda s: s.set_study_values(a, e.target.value)))
        self._on(self.study_metric, self._metric_cb)
        self.study_run.on_click(lambda e: self.cmd.study_request())
        self.study_cancel.on_click(lambda e: self.cmd.cancel_study())
        for handle in self.study_pick:
            self._on(handle, lambda e: self._draw_study())
        self.load_cell.on_click(lambda e: self._load_cell())

    def _metric_cb(self, event: Any) -> None:
        if self.cmd.change(lambda s: s.set_study_metric(event.target.value), rerun=False,
                           resync=True):
            self.cmd.redraw_study()

    def _picked(self) -> tuple[tuple[int, int] | None, dict[str, float] | None]:
        """The cell the picker names: ((row i, column j), {axis: value}), or (None, None)."""
        view = self._study
        if view is None:
            return None, None
        rec = view.record
        index = []
        for handle, axis in zip(self.study_pick, rec.axes):
            labels = [st.value_text(v) for v in rec.values[axis]]
            if handle.value not in labels:
                return None, None
            index.append(labels.index(handle.value))
        values = {a: rec.values[a][k] for a, k in zip(rec.axes, index)}
        return (index[1], index[0]), values  # y picks the row, x the column

    def _draw_study(self) -> None:
        with self._study_lock:
            view = self._study
            if view is None:
                return
            picked, values = self._picked()
            self.study_plot.update(view, picked)
            self.study_md.content = study_markdown(view)
            self.cell_md.content = cell_markdown(view, values)

    def _load_cell(self) -> None:
        _, values = self._picked()
        if values is None:
            self.set_status("pick a cell of a design study first (Run design study)",
                            level="warning")
            return
        self.cmd.load_study_cell(values)

    # -- the controls of one vehicle ----------------------------------------------------
    def rebuild(self, settings: st.Settings) -> None:
        """Re-create the controls that depend on the vehicle, then sync all values."""
        for h in self._vehicle_handles:
            h.remove()
        self._vehicle_handles.clear()
        for table in (self.q, self.r, self.initial, self.reference, self.signal_boxes):
            table.clear()
        self._built_for = settings.model
        self._add_weight_sliders(settings)
        self._add_initial_and_reference(settings)
        self._add_signal_boxes(settings)
        self.sync(settings)

    def _add_weight_sliders(self, s: st.Settings) -> None:
        spec = models.SPECS[s.model]
        q, r = s.weights()
        with self.weights_folder:
            for kind, names, values, order, low, what, into in (
                    ("Q", spec.state_names, q, 10, "0", "{name}; leftmost = 0", self.q),
                    ("R", spec.input_names, r, 100, "1e-4", "input {name}", self.r)):
                for i, (name, value) in enumerate(zip(names, values)):
                    h = self.gui.add_slider(f"{kind}·{name}", st.LOG_MIN, st.LOG_MAX,
                                            st.LOG_STEP, round(st.to_log(value), 2),
                                            order=order + i,
                                            marks=((int(st.LOG_MIN), low), *WEIGHT_MARKS),
                                            hint="log₁₀ of the weight on "
                                                 + what.format(name=name))
                    self._on(h, self._weight_cb(kind, name))
                    into[name] = h
        self._vehicle_handles += [*self.q.values(), *self.r.values()]

    def _add_initial_and_reference(self, s: st.Settings) -> None:
        with self.ir_folder:
            for name in st.angle_states(s.model):
                rng = st.angle_range(name)
                hint = f"initial {name}" + (" — absolute; hangs down at 90°"
                                            if name == "theta2" else "")
                h = self.gui.add_slider(f"{name}(0) (deg)", rng.low, rng.high, 0.5,
                                        _clip(s.initial(name), rng), hint=hint)
                self._on(h, self._value_cb(f"initial.{name}", rng))
                self.initial[name] = h
            for name in st.position_states(s.model):
                rng = st.REFERENCE
                hint = "set point; z points down for the quadrotors" if name == "z" else "set point"
                h = self.gui.add_slider(f"{name} step (m)", rng.low, rng.high, 0.1,
                                        _clip(s.reference(name), rng), hint=hint)
                self._on(h, self._value_cb(f"reference.{name}", rng))
                self.reference[name] = h
        self._vehicle_handles += [*self.initial.values(), *self.reference.values()]

    def _add_signal_boxes(self, s: st.Settings) -> None:
        spec = models.SPECS[s.model]
        with self.signals_folder:
            chosen = s.signals or default_signals(s.plotted_models())
            for name in (*spec.state_names, *spec.input_names):
                h = self.gui.add_checkbox(name, name in chosen)
                self._on(h, self._signal_cb)
                self.signal_boxes[name] = h
        self._vehicle_handles += list(self.signal_boxes.values())

    # -- callbacks that need more than one line -----------------------------------------
    def _weight_cb(self, matrix: str, name: str) -> Callable[[Any], None]:
        model = self._built_for

        def cb(event: Any) -> None:
            if self._built_for != model:
                return  # a late event from a slider of the previous vehicle
            self.cmd.change(lambda s: s.set_weight(matrix, name, event.target.value)[1])
        return cb

    def _value_cb(self, key: str, rng: st.FieldRange) -> Callable[[Any], None]:
        model = self._built_for
        per_vehicle = key.split(".")[0] in ("initial", "reference")

        def cb(event: Any) -> None:
            if per_vehicle and self._built_for != model:
                return
            self.cmd.change(lambda s: s.set_value(key, event.target.value, rng)[1])
        return cb

    def _limit_cb(self, key: str, toggle: Any, rng: st.FieldRange) -> Callable[[Any], None]:
        def cb(event: Any) -> None:
            if toggle.value:
                self.cmd.change(lambda s: s.set_value(key, event.target.value, rng)[1])
            else:  # the slider alone does not switch the limit on; still check the value
                self.cmd.change(lambda s: st.check_number(key, event.target.value, rng)[1],
                                rerun=False, resync=True)
        return cb

    def _signal_cb(self, event: Any) -> None:
        chosen = [n for n, h in self.signal_boxes.items() if h.value]
        if self.cmd.change(lambda s: setattr(s, "signals", chosen), rerun=False):
            self.cmd.redraw()

    def _experiment_selected(self) -> None:
        exp = self._experiments.get(self.experiment.value)
        self._exp_runs = {}
        if exp is not None:
            for run in runs(exp):
                label = f"{run['row']} — {run['vehicle_label']}" if exp.kind == "table" \
                    else str(run["row"])
                if run.get("axis"):
                    label += f" — {run['axis']}"
                self._exp_runs[label] = run
        with self._quietly():
            self.exp_run.options = ("—", *self._exp_runs)
            self.exp_run.value = "—"

    def _load_run(self) -> None:
        run = self._exp_runs.get(self.exp_run.value)
        exp = self._experiments.get(self.experiment.value)
        if run is None or exp is None:
            return
        self.cmd.load_preset(run["scenario"], presets=exp.presets,
                             label=f"{exp.id} {self.exp_run.value}")

    def import_upload(self, name: Any, content: Any) -> bool:
        """The Import button: the session checks the file before it parses it."""
        return self.cmd.import_file(name, content)

    def _planner_change(self, *, plan: bool = True, **values: Any) -> None:
        """Planner options from their controls (:meth:`Settings.set_planner`); a new map,
        vehicle, seed, start or goal re-plans (``plan``). A new map also cancels the old
        one's flight or batch and re-draws the planner controls (planar ↔ 3-D)."""
        new_map = "map" in values
        if self.cmd.change(lambda s: s.set_planner(**values), rerun=False, resync=new_map):
            if new_map:
                self.cmd.cancel_planner()
            if plan:
                self.cmd.planner_request("graph")

    # -- settings → controls ----------------------------------------------------------
    def sync(self, settings: st.Settings) -> None:
        """Put every control at the value the settings hold (callbacks ignored)."""
        with self._quietly():
            self._sync_vehicle(settings)
            self._sync_weights(settings)
            self._sync_limits(settings)
            self._sync_values(settings)
            self._sync_signals(settings)
            self._sync_planner(settings.planner)
            self._sync_study(settings)
        self.refresh_notes(settings)

    def _sync_vehicle(self, s: st.Settings) -> None:
        _set(self.model, TITLES[s.model])
        _set(self.preset, s.scenario.get("preset", "thesis"))
        _set(self.controller, LABEL_BY_CONTROLLER[s.controller])
        _set(self.compare, s.compare)

    def _sync_weights(self, s: st.Settings) -> None:
        q, r = s.weights()
        spec = models.SPECS[s.model]
        for handles, names, values in ((self.q, spec.state_names, q),
                                       (self.r, spec.input_names, r)):
            for name, value in zip(names, values):
                if name in handles:
                    _set(handles[name], round(st.to_log(value), 2))

    def _sync_limits(self, s: st.Settings) -> None:
        limits = s.scenario.get("limits", {})
        self.limits_folder.visible = st.has_appendage(s.model)
        for key, toggle, slider in (("tau_max", self.tau_on, self.tau_max),
                                    ("tau_rate_max", self.rate_on, self.rate_max)):
            _set(toggle, key in limits)
            if key in limits:
                _set(slider, float(limits[key]))
        self.rate_on.disabled = self.rate_max.disabled = s.controller not in MPC_CONTROLLERS

    def _sync_values(self, s: st.Settings) -> None:
        for name, h in self.initial.items():
            _set(h, s.initial(name))
        for name, h in self.reference.items():
            _set(h, s.reference(name))
        np_, nc = s.horizons()
        _set(self.np_, np_)
        _set(self.nc, nc)
        self.np_.disabled = self.nc.disabled = s.controller not in MPC_CONTROLLERS
        _set(self.duration, float(s.scenario.get("duration", 10.0)))
        _set(self.speed, s.speed)

    def _sync_signals(self, s: st.Settings) -> None:
        chosen = s.signals or default_signals(s.plotted_models())
        for name, h in self.signal_boxes.items():
            _set(h, name in chosen)

    def _sync_planner(self, p: dict[str, Any]) -> None:
        try:
            omap = st.shipped_map(p["map"])
        except ConfigError:  # cannot be in the settings; the planner says so when used
            return
        dim = omap.dim
        for d in (2, 3):
            for handle in self.points(d):
                if handle.visible != (d == dim):
                    handle.visible = d == dim
        for name, handle, default in zip(("start", "goal"), self.points(dim),
                                         (omap.start, omap.goal)):
            _set(handle, tuple(float(v) for v in p.get(name) or default))  # None: the map's
        options = tuple(TITLES[m] for m in st.PLANNER_VEHICLES[dim])
        if tuple(self.planner_vehicle.options) != options:
            self.planner_vehicle.options = options
        _set(self.planner_vehicle, TITLES[st.planner_model(p, dim)])
        self.planner_vehicle.disabled = len(options) == 1
        _set(self.map, p["map"])
        note = _map_note(omap, st.planner_model(p, dim))
        if self.map_note.content != note:
            self.map_note.content = note
        if self.mc_angles.label != _angles_label(dim):
            self.mc_angles.label = _angles_label(dim)
        _set(self.seed, int(p["seed"]))
        _set(self.mc_runs, int(p["runs"]))
        _set(self.mc_angles, _angles_text(p["angles_deg"]))

    def _sync_study(self, s: st.Settings) -> None:
        x, y = s.study["axes"]
        _set(self.study_x, x)
        _set(self.study_y, y)
        for axis, handle in self.study_values.items():
            shown = axis in (x, y)
            if handle.visible != shown:
                handle.visible = shown
            _set(handle, _values_text(s.study["values"][axis]))
        metrics = st.study_metrics(s.model)
        options = metrics or (s.study["metric"],)
        if tuple(self.study_metric.options) != options:
            self.study_metric.options = options
        _set(self.study_metric, s.study["metric"])
        self.study_metric.disabled = self.study_run.disabled = not metrics
        n = [len(s.study["values"][a]) for a in (x, y)]
        note = (f"*{n[0]} × {n[1]} = {n[0] * n[1]} cells over the current settings of "
                f"{TITLES[s.model]} ({LABEL_BY_CONTROLLER[s.controller]}), each also flown "
                f"by {TITLES[models.CONVENTIONAL_OF[s.model]]}*" if metrics else
                f"*a design study varies the appendage: pick "
                f"{' or '.join(TITLES[m] for m in models.CONVENTIONAL_OF)} under Vehicle*")
        if self.study_note.content != note:
            self.study_note.content = note

    def refresh_notes(self, settings: st.Settings) -> None:
        """The weights as numbers and the settings no control shows."""
        q, r = settings.weights()
        note = (f"Q = diag({', '.join(f'{v:g}' for v in q)})  \n"
                f"R = diag({', '.join(f'{v:g}' for v in r)})  \n"
                f"*{settings.weights_source()}*")
        if self.weights_note.content != note:
            self.weights_note.content = note
        extras = settings.extras()
        text = ("**also set (kept, run and exported):**  \n"
                + "  \n".join(f"`{e}`" for e in extras)) if extras else ""
        if self.extras.content != text:
            self.extras.content = text

    def show_planner_points(self, start: Sequence[float], goal: Sequence[float]) -> None:
        """Show the start and goal the plan used (the map's unless moved): [x, z] on a
        planar map, [x, y, z] on a 3-D one (m)."""
        with self._quietly():
            for handle, point in zip(self.points(len(start)), (start, goal)):
                _set(handle, tuple(float(v) for v in point))

    def sync_playback(self, view: PlaybackView, *, throttle: bool = False) -> None:
        """Time slider range/position and the play button's label."""
        now = time.monotonic()
        if throttle and now - self._last_slider_sync < 0.25:
            return  # the slider follows at 4 Hz; the scene moves at the animator's rate
        self._last_slider_sync = now
        with self._quietly():
            end = max(view.end, 0.01)
            if abs(self.time.max - end) > 1e-9:
                self.time.max = end
            _set(self.time, round(min(view.time, end), 2))
            label = "Pause" if view.playing else "Play"
            if self.play.label != label:
                self.play.label = label

    # -- the design study ---------------------------------------------------------------
    def show_study(self, view: StudyView | None) -> None:
        """The heatmap, its summary and the cell picker (its options: the study's values;
        a pick that is still one of them stays)."""
        with self._study_lock:
            self._study = view
            if view is None:
                self.study_plot.clear()
                return
            rec = view.record
            with self._quietly():
                for handle, axis in zip(self.study_pick, rec.axes):
                    label = f"cell: {_study_label(axis)}"
                    if handle.label != label:
                        handle.label = label
                    options = tuple(st.value_text(v) for v in rec.values[axis])
                    if tuple(handle.options) != options:
                        keep = handle.value if handle.value in options else options[0]
                        handle.options = options
                        _set(handle, keep)
        self._draw_study()

    def show_study_progress(self, fraction: float | None, text: str = "") -> None:
        _show_bar(self.study_progress, fraction)
        if self.study_line.content != text:
            self.study_line.content = text

    # -- status -----------------------------------------------------------------------
    def set_status(self, text: str, *, level: str = "info") -> None:
        tag = {"info": "", "warning": "**warning:** ", "error": "**error:** "}.get(level, "")
        self.status.content = f"{tag}{text}"

    def set_progress(self, fraction: float | None) -> None:
        """Show a fraction in [0, 1], or hide the bar (None)."""
        with self._progress_lock:
            _show_bar(self.progress, fraction)

    def progress_reporter(self, *, scale: float = 1.0, offset: float = 0.0,
                          always: bool = False) -> Progress:
        """A ``progress(fraction)`` for the engine: shows the bar once a job has run for
        0.3 s (or at once with ``always``), at most 10 updates a second."""
        start = time.perf_counter()
        last = [0.0]

        def report(fraction: float) -> None:
            now = time.perf_counter()
            if (always or now - start > 0.3) and now - last[0] > 0.1:
                last[0] = now
                self.set_progress(offset + scale * float(fraction))
        return report

    # -- results ----------------------------------------------------------------------
    def show_results(self, view: ResultsView) -> None:
        """Plots, metrics (with the bounds' excess) and the weights of the runs shown."""
        results, labels = view.results, view.labels
        if not results:
            return
        signals = view.signals or default_signals([r.model.name for r in results])
        self.plot.update(results, labels, signals)
        states = [n for n in signals if any(n in r.model.state_names for r in results)]
        self.metrics.content = metrics_markdown(results, labels, states)
        marker = run_weights_markdown(results, labels, view.run)
        if self.run_weights.content != marker:
            self.run_weights.content = marker

    def show_planner(self, state: PlannerState) -> None:
        self.planner_md.content = planner_markdown(state)


def _set(handle: Any, value: Any) -> None:
    """Assign only a changed value (each assignment is a message to the browser)."""
    if handle.value != value:
        handle.value = value


def _clip(value: float, rng: st.FieldRange) -> float:
    return min(max(float(value), rng.low), rng.high)


def _show_bar(bar: Any, fraction: float | None) -> None:
    """A progress bar at ``fraction`` of [0, 1] (clipped), or hidden (None); a handle is
    only written when it changes (each write is a websocket message)."""
    if fraction is None:
        if bar.visible:
            bar.visible = False
        return
    bar.value = float(min(max(fraction, 0.0), 1.0) * 100.0)
    if not bar.visible:
        bar.visible = True


def _values_text(values: Sequence[float]) -> str:
    """A design-study axis's values as its text box shows them."""
    return ", ".join(st.value_text(v) for v in values)


def _study_label(axis: str) -> str:
    return f"{axis} ({st.study_unit(axis)})"


def _angles_text(angles: Sequence[float]) -> str:
    return ", ".join(f"{a:g}" for a in angles)


def _angles_label(dimension: int) -> str:
    """The Monte Carlo angle box's label: the field its messages name."""
    return f"{st.ANGLE_LABEL[dimension]} (deg, comma-separated)"


def _map_note(omap: Any, model: str) -> str:
    """One line under the map choice: its kind, frame, size and the vehicle that flies it."""
    span = " × ".join(f"{omap.bounds[2 * i + 1] - omap.bounds[2 * i]:g}"
                      for i in range(omap.dim))
    frame = "x–z plane" if omap.dim == 2 else "z up, x forward, y left"
    return (f"*{st.DIMENSION_LABEL[omap.dim]} map, {span} m ({frame}), "
            f"{len(omap.obstacles)} obstacles; flown by {TITLES[model]}*")
