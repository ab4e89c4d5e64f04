"""The controls and result views of one browser (viser GUI, grouped in folders).

Every callback is a one-liner into :meth:`Session.change` (settings) or a job request; the
panels never run the engine themselves. Values typed outside a slider's range are clipped
by the settings and the slider is put back, with a message naming the field and range.
"""

from __future__ import annotations

import math
import threading
import time
from types import SimpleNamespace
from typing import TYPE_CHECKING, Any, Callable, Sequence

import numpy as np
import plotly.graph_objects as go
import plotly.io as pio

import models
from models import ConfigError

from ..experiments import fmt
from ..plots import response_figure
from . import settings as st

if TYPE_CHECKING:
    from .session import Session

TITLES = {name: models.SPECS[name].title for name in models.NAMES}
MODEL_BY_TITLE = {title: name for name, title in TITLES.items()}
LABEL_BY_CONTROLLER = {v: k for k, v in st.CONTROLLER_LABELS.items()}
PLOT_POINTS = 400
"""Samples per trace sent to the browser: enough for the eye, a fifth of a 10 s run."""
VELOCITIES = ("vx", "vy", "vz", "p", "q", "r")


def default_signals(model_names: Sequence[str]) -> list[str]:
    """Positions, angles and inputs (the plots' default), over all plotted vehicles."""
    out: list[str] = []
    for name in model_names:
        spec = models.SPECS[name]
        for n in (*spec.state_names, *spec.input_names):
            if n not in out and not n.endswith("_dot") and n not in VELOCITIES:
                out.append(n)
    return out


class _Thinned:
    """A result seen through every k-th sample (what ``response_figure`` reads)."""

    def __init__(self, result: Any, max_points: int) -> None:
        n = len(result.sim.t)
        idx = np.arange(0, n, max(1, math.ceil(n / max_points)))
        if n and idx[-1] != n - 1:
            idx = np.append(idx, n - 1)
        self._r, self._idx = result, idx
        self.model, self.scenario = result.model, result.scenario
        self.sim = SimpleNamespace(t=result.sim.t[idx])

    def state(self, name: str) -> np.ndarray:
        return self._r.state(name)[self._idx]

    def input(self, name: str) -> np.ndarray:
        return self._r.input(name)[self._idx]


class PreparedFigure:
    """A figure as plotly data: ``{"data": [...], "layout": {...}}`` with numpy arrays.

    viser serialises whatever it is given with ``to_json()``; skipping plotly's object
    validation on every run keeps an update at about 3 ms instead of 30 ms.
    """

    def __init__(self, spec: dict) -> None:
        self.spec = spec

    def to_json(self) -> str:
        return pio.to_json(self.spec, validate=False)

    def to_dict(self) -> dict:
        return self.spec

    @property
    def data(self) -> list[dict]:
        return self.spec["data"]


class ResponsePlot:
    """One plotly element; the figure is laid out by :func:`workbench.plots.response_figure`
    when the set of vehicles or signals changes, otherwise only trace data are replaced."""

    def __init__(self, gui: Any) -> None:
        self.handle = gui.add_plotly(go.Figure(layout={"height": 200}), aspect=1.0)
        self._key: tuple = ()
        self._spec: dict | None = None
        self._slots: list[tuple[int, str, str]] = []
        self.updates = 0

    @property
    def figure(self) -> PreparedFigure | None:
        """The figure last sent, or None before the first run."""
        return None if self._spec is None else PreparedFigure(self._spec)

    def update(self, results: Sequence[Any], labels: Sequence[str], signals: Sequence[str]
               ) -> None:
        views = [_Thinned(r, PLOT_POINTS) for r in results]
        states = [n for n in signals if any(n in r.model.state_names for r in results)]
        inputs = [n for n in signals if any(n in r.model.input_names for r in results)
                  and n not in states]
        key = (tuple(labels), tuple(r.model.name for r in results), tuple(states),
               tuple(inputs))
        if key != self._key or self._spec is None:
            fig = response_figure(views, states=states, inputs=inputs, labels=labels)
            rows = max(1, math.ceil((len(states) + len(inputs)) / 2))
            fig.update_layout(height=None, margin={"t": 40, "l": 45, "r": 10, "b": 60},
                              uirevision="keep", font={"size": 10}, title=None,
                              legend={"orientation": "h", "y": -0.12 / rows ** 0.5})
            fig.update_annotations(font_size=11)
            self.handle.aspect = 0.12 + 0.27 * rows  # viser: height = width × aspect
            self._spec, self._key = fig.to_plotly_json(), key
            self._slots = [(j, kind, n) for j, r in enumerate(views)
                           for kind, n in [("state", s) for s in states]
                           + [("input", s) for s in inputs]
                           if n in (r.model.state_names if kind == "state"
                                    else r.model.input_names)]
        for trace, (j, kind, n) in zip(self._spec["data"], self._slots):
            v = views[j]
            y = v.state(n) if kind == "state" else v.input(n)
            if kind == "state" and v.model.is_angle(n):
                y = np.degrees(y)
            trace["x"], trace["y"] = np.asarray(v.sim.t, float), np.asarray(y, float)
        self.handle.figure = PreparedFigure(self._spec)  # viser serialises and sends it
        self.updates += 1


def metrics_markdown(results: Sequence[Any], labels: Sequence[str], states: Sequence[str]
                     ) -> str:
    """Overshoot, settling time and steady-state error per state; cost per vehicle."""
    if not results:
        return "*no result yet*"
    blocks = []
    for r, label in zip(results, labels):
        names = [n for n in states if n in r.model.state_names]
        lines = [f"**{label}** — {r.scenario.controller}, {r.status}",
                 "", "| state | overshoot % | settling s | ss error % | peak |",
                 "|---|---:|---:|---:|---:|"]
        for n in names:
            d = r.metrics[n]
            unit = "_deg" if r.model.is_angle(n) else ""
            peak = d.get("abs_max" + unit)
            lines.append(f"| {n} | {fmt(d['overshoot_pct'], 3)} | {fmt(d['settling_time'], 3)} "
                         f"| {fmt(d['steady_state_error_pct'], 3)} | {fmt(peak, 3)}"
                         f"{'°' if unit else ''} |")
        s = r.summary
        lines += ["", f"cost ∫(eᵀQe + ūᵀRū)dt = **{fmt(s['cost_integral'])}**, "
                      f"thrust effort {fmt(s['thrust_effort'])} N·s, "
                      f"run {r.wall_time * 1e3:.0f} ms"]
        blocks.append("\n".join(lines))
    return "\n\n".join(blocks)


def run_weights_markdown(results: Sequence[Any], labels: Sequence[str], run: int) -> str:
    """The weights each shown result was computed with (the sliders' note follows the
    sliders at once; this follows the results), tagged with the session's run count."""
    lines = [f"*run {run}*"]
    for r, label in zip(results, labels):
        q = ", ".join(f"{v:g}" for v in np.diag(r.Q))
        rr = ", ".join(f"{v:g}" for v in np.diag(r.R))
        lines.append(f"{label}: Q = diag({q}), R = diag({rr})")
    return "  \n".join(lines)


class Panels:
    """All GUI elements of one session, and the glue from them to the session."""

    def __init__(self, gui: Any, session: "Session") -> None:
        self.gui, self.s = gui, session
        s = session.settings
        self._model_handles: list[Any] = []
        self.q: dict[str, Any] = {}
        self.r: dict[str, Any] = {}
        self.initial: dict[str, Any] = {}
        self.reference: dict[str, Any] = {}
        self.signal_boxes: dict[str, Any] = {}
        self._last_slider_sync = 0.0
        self._map_points: dict[str, tuple[float, float]] = {}
        self._progress_lock = threading.Lock()

        self.status = gui.add_markdown("Starting…", order=0)
        self.progress = gui.add_progress_bar(0.0, visible=False, animated=False, order=1)

        with gui.add_folder("Vehicle", order=10):
            self.model = gui.add_dropdown("model", list(TITLES.values()),
                                          initial_value=TITLES[s.model])
            self.preset = gui.add_dropdown("preset", list(models.PRESETS),
                                           initial_value=s.scenario.get("preset", "thesis"),
                                           hint="thesis: as published (quirks E1, E2, E7); "
                                                "consistent: one parameter set")
            self.controller = gui.add_dropdown("controller", list(st.CONTROLLER_LABELS),
                                               initial_value=LABEL_BY_CONTROLLER[s.controller])
            self.compare = gui.add_checkbox("compare vehicles", s.compare,
                                            hint="also fly the conventional / appendage "
                                                 "vehicle with the same scenario and weights")
        self._build_presets(gui)
        self.weights_folder = gui.add_folder("Weights (log₁₀)", order=30)
        with self.weights_folder:
            self.weights_note = gui.add_markdown("", order=0)
            self.reset = gui.add_button("Reset weights", order=1000)
        self.limits_folder = gui.add_folder("Appendage limits", order=40)
        with self.limits_folder:
            self.tau_on = gui.add_checkbox("limit torque", False, hint="saturate |τ| ≤ τ_max")
            self.tau_max = gui.add_slider("τ_max (N·m)", st.TAU_MAX.low, st.TAU_MAX.high, 0.05,
                                          5.0)
            self.rate_on = gui.add_checkbox("limit torque rate", False,
                                            hint="|Δτ| ≤ rate·Ts (MPC controllers only)")
            self.rate_max = gui.add_slider("τ rate max (N·m/s)", st.TAU_RATE_MAX.low,
                                           st.TAU_RATE_MAX.high, 0.1, 50.0)
        self.ir_folder = gui.add_folder("Initial angles & reference steps", order=50)
        with gui.add_folder("MPC horizons", order=60, expand_by_default=False):
            np_, nc = s.horizons()
            self.np_ = gui.add_slider("Np (steps)", int(st.NP.low), int(st.NP.high), 1,
                                      min(max(np_, 2), 150))
            self.nc = gui.add_slider("Nc (steps)", int(st.NC.low), int(st.NC.high), 1,
                                     min(max(nc, 1), 50))
        with gui.add_folder("Simulation", order=70):
            self.duration = gui.add_slider("duration (s)", st.DURATION.low, st.DURATION.high,
                                           0.5, float(s.scenario.get("duration", 10.0)))
        with gui.add_folder("Playback", order=80):
            self.view_mode = gui.add_button_group("scene", ("Vehicle", "Planner"))
            self.play = gui.add_button("Pause")
            self.time = gui.add_slider("time (s)", 0.0, 10.0, 0.01, 0.0)
            self.speed = gui.add_slider("speed (×)", st.SPEED.low, st.SPEED.high, 0.1, s.speed)
        self._build_planner(gui)
        with gui.add_folder("Session", order=100, expand_by_default=False):
            self.export_json = gui.add_button("Export settings + results (JSON)")
            self.export_toml = gui.add_button("Export scenario (TOML)")
            self.upload = gui.add_upload_button("Import JSON / TOML", mime_type="*/*")
            self.extras = gui.add_markdown("")

        self.results_panel = gui.add_panel()
        with self.results_panel.add_tab("Response"):
            self.plot = ResponsePlot(gui)
            self.metrics = gui.add_markdown("*no result yet*")
            self.run_weights = gui.add_markdown("")
            self.signals_folder = gui.add_folder("Signals plotted", expand_by_default=False)
        with self.results_panel.add_tab("Planner"):
            self.planner_md = gui.add_markdown("*regenerate the graph to plan*")
        gui.main_panel.dock_left()  # keep the middle of the page for the 3-D scene
        self.results_panel.dock_right()
        self.results_panel.set_width(520)

        self._wire()
        self.rebuild()

    # -- building -------------------------------------------------------------------
    def _build_presets(self, gui: Any) -> None:
        from ..experiments import list_experiments, runs

        self._experiments: dict[str, Any] = {}
        try:
            for exp in list_experiments():
                if exp.kind in ("table", "figure"):
                    self._experiments[f"{exp.id}: {exp.title[:48]}"] = exp
        except Exception:  # a broken experiment file must not cost the GUI
            self._experiments = {}
        self._exp_runs: dict[str, dict] = {}
        self._runs_of = runs
        with gui.add_folder("Teaching presets (workbench reproduce)", order=20,
                            expand_by_default=False):
            self.experiment = gui.add_dropdown("experiment", ["—", *self._experiments])
            self.exp_run = gui.add_dropdown("row / case", ["—"])
            self.load_run = gui.add_button("Load preset")

    def _build_planner(self, gui: Any) -> None:
        p = self.s.settings.planner
        import planner

        try:
            maps = list(planner.list_maps())
        except ConfigError as exc:  # no maps installed: the planner says so when used
            self.set_status(f"{exc.field}: {exc.message}", level="error")
            maps = ["thesis"]
        with gui.add_folder("Planner", order=90, expand_by_default=False):
            self.map = gui.add_dropdown("map", maps, initial_value=p["map"] if p["map"] in maps
                                        else maps[0])
            self.seed = gui.add_number("graph seed", int(p["seed"]), min=0, max=10_000, step=1)
            self.regenerate = gui.add_button("Regenerate graph")
            self.start = gui.add_vector2("start (x, z)", tuple(p["start"] or (0.0, 0.0)),
                                         step=0.1)
            self.goal = gui.add_vector2("goal (x, z)", tuple(p["goal"] or (0.0, 0.0)), step=0.1)
            self.fly = gui.add_button("Run plan (A-MPC flight)")
            self.mc_runs = gui.add_number("Monte Carlo runs per angle", int(p["runs"]), min=1,
                                          max=1000, step=1)
            self.mc_angles = gui.add_text("initial θ1 (deg, comma-separated)",
                                          ", ".join(f"{a:g}" for a in p["angles_deg"]))
            self.montecarlo = gui.add_button("Run Monte Carlo batch")
            self.cancel = gui.add_button("Cancel planner job", color="red")

    def rebuild(self) -> None:
        """Re-create the controls that depend on the vehicle, then sync all values."""
        gui, s = self.gui, self.s.settings
        for h in self._model_handles:
            h.remove()
        self._model_handles.clear()
        self.q.clear(), self.r.clear(), self.initial.clear(), self.reference.clear()
        self.signal_boxes.clear()
        spec = models.SPECS[s.model]
        q, r = s.weights()
        with self.weights_folder:
            for kind, names, values, order, low, what, into in (
                    ("Q", spec.state_names, q, 10, "0", "{name}; leftmost = 0", self.q),
                    ("R", spec.input_names, r, 100, "1e-4", "input {name}", self.r)):
                for i, (name, value) in enumerate(zip(names, values)):
                    h = gui.add_slider(f"{kind}·{name}", st.LOG_MIN, st.LOG_MAX, st.LOG_STEP,
                                       round(st.to_log(value), 2), order=order + i,
                                       marks=((-4, low), (-2, "0.01"), (0, "1"), (2, "100")),
                                       hint="log₁₀ of the weight on " + what.format(name=name))
                    h.on_update(self._weight_cb(kind, name))
                    into[name] = h
        self._model_handles += [*self.q.values(), *self.r.values()]
        with self.ir_folder:
            for name in st.angle_states(s.model):
                rng = st.angle_range(name)
                value = s.scenario.get("initial", {}).get(name, 90.0 if name == "theta2" else 0.0)
                h = gui.add_slider(f"{name}(0) (deg)", rng.low, rng.high, 0.5,
                                   min(max(float(value), rng.low), rng.high),
                                   hint=f"initial {name}" + (" — absolute; hangs down at 90°"
                                                             if name == "theta2" else ""))
                h.on_update(self._value_cb(f"initial.{name}", rng))
                self.initial[name] = h
            for name in st.position_states(s.model):
                value = s.scenario.get("reference", {}).get(name, 0.0)
                rng = st.REFERENCE
                hint = "set point; z points down for the quadrotors" if name == "z" else "set point"
                h = gui.add_slider(f"{name} step (m)", rng.low, rng.high, 0.1,
                                   min(max(float(value), rng.low), rng.high), hint=hint)
                h.on_update(self._value_cb(f"reference.{name}", rng))
                self.reference[name] = h
        self._model_handles += [*self.initial.values(), *self.reference.values()]
        with self.signals_folder:
            chosen = s.signals or default_signals(self._plotted_models())
            for name in (*spec.state_names, *spec.input_names):
                h = gui.add_checkbox(name, name in chosen)
                h.on_update(self._signal_cb)
                self.signal_boxes[name] = h
        self._model_handles += list(self.signal_boxes.values())
        self.sync()

    def _plotted_models(self) -> list[str]:
        s = self.s.settings
        return [s.model, st.partner_model(s.model)] if s.compare else [s.model]

    # -- callbacks --------------------------------------------------------------------
    def _wire(self) -> None:
        S = self.s
        # An unknown title (a client can send any string) passes through as itself, so the
        # setter refuses it with the allowed names.
        self.model.on_update(lambda e: S.change(lambda s: s.set_model(
            MODEL_BY_TITLE.get(e.target.value, e.target.value))))
        self.preset.on_update(lambda e: S.change(lambda s: s.set_choice("preset", e.target.value)))
        self.controller.on_update(lambda e: S.change(lambda s: s.set_choice(
            "controller", st.CONTROLLER_LABELS.get(e.target.value, e.target.value))))
        self.compare.on_update(lambda e: S.change(lambda s: setattr(s, "compare",
                                                                    bool(e.target.value))))
        self.reset.on_click(lambda e: S.change(lambda s: s.reset_weights(), resync=True))
        self.tau_on.on_update(lambda e: S.change(self._tau_toggle("limits.tau_max", self.tau_max,
                                                                  st.TAU_MAX, e.target.value)))
        self.tau_max.on_update(self._limit_cb("limits.tau_max", self.tau_on, st.TAU_MAX))
        self.rate_on.on_update(lambda e: S.change(self._tau_toggle(
            "limits.tau_rate_max", self.rate_max, st.TAU_RATE_MAX, e.target.value)))
        self.rate_max.on_update(self._limit_cb("limits.tau_rate_max", self.rate_on,
                                               st.TAU_RATE_MAX))
        self.np_.on_update(self._value_cb("mpc.Np", st.NP))
        self.nc.on_update(self._value_cb("mpc.Nc", st.NC))
        self.duration.on_update(self._value_cb("duration", st.DURATION))
        self.experiment.on_update(lambda e: self._experiment_selected())
        self.exp_run.on_update(lambda e: self._load_run())
        self.load_run.on_click(lambda e: self._load_run())
        self.view_mode.on_click(lambda e: S.set_view(e.target.value.lower()))
        self.play.on_click(lambda e: S.set_playing(not S.playback.playing))
        self.time.on_update(lambda e: None if S.quiet else S.seek(e.target.value))
        self.speed.on_update(lambda e: S.change(self._speed(e.target.value), rerun=False))
        self.export_json.on_click(lambda e: S.download("workbench-session.json",
                                                       S.export_json()))
        self.export_toml.on_click(lambda e: self._export_toml())
        self.upload.on_upload(lambda e: self.import_upload(e.target.value.name,
                                                           e.target.value.content))
        self.map.on_update(lambda e: self._planner_change(map=e.target.value, start=None,
                                                          goal=None))
        self.seed.on_update(lambda e: self._planner_change(seed=e.target.value))
        self.regenerate.on_click(lambda e: S.planner_request("graph"))
        self.start.on_update(lambda e: self._planner_change(start=list(e.target.value)))
        self.goal.on_update(lambda e: self._planner_change(goal=list(e.target.value)))
        self.fly.on_click(lambda e: S.planner_request("fly"))
        self.mc_runs.on_update(lambda e: self._planner_change(runs=e.target.value, plan=False))
        self.mc_angles.on_update(lambda e: self._planner_change(angles_deg=e.target.value,
                                                                plan=False))
        self.montecarlo.on_click(lambda e: S.planner_request("montecarlo"))
        self.cancel.on_click(lambda e: [S.worker.cancel(k) for k in ("fly", "montecarlo")])

    def _weight_cb(self, matrix: str, name: str) -> Callable[[Any], None]:
        model = self.s.settings.model

        def cb(event: Any) -> None:
            if self.s.settings.model != model:
                return  # a late event from a slider of the previous vehicle
            self.s.change(lambda s: s.set_weight(matrix, name, event.target.value)[1])
        return cb

    def _value_cb(self, key: str, rng: st.FieldRange) -> Callable[[Any], None]:
        model = self.s.settings.model

        def cb(event: Any) -> None:
            if key.split(".")[0] in ("initial", "reference") and self.s.settings.model != model:
                return
            self.s.change(lambda s: s.set_value(key, event.target.value, rng)[1])
        return cb

    def _tau_toggle(self, key: str, slider: Any, rng: st.FieldRange, on: bool
                    ) -> Callable[[st.Settings], str | None]:
        def mutate(s: st.Settings) -> str | None:
            if not on:
                s.clear_value(key)
                return None
            return s.set_value(key, slider.value, rng)[1]
        return mutate

    def _limit_cb(self, key: str, toggle: Any, rng: st.FieldRange) -> Callable[[Any], None]:
        def cb(event: Any) -> None:
            if toggle.value:
                self.s.change(lambda s: s.set_value(key, event.target.value, rng)[1])
            else:  # the slider alone does not switch the limit on; still check the value
                self.s.change(lambda s: st.check_number(key, event.target.value, rng)[1],
                              rerun=False, resync=True)
        return cb

    def _speed(self, value: Any) -> Callable[[st.Settings], str | None]:
        def mutate(s: st.Settings) -> str | None:
            s.speed, warning = st.check_number("speed", value, st.SPEED)
            return warning
        return mutate

    def _signal_cb(self, event: Any) -> None:
        def mutate(s: st.Settings) -> None:
            s.signals = [n for n, h in self.signal_boxes.items() if h.value]
            return None
        if self.s.change(mutate, rerun=False):
            self.s.redraw()

    def _experiment_selected(self) -> None:
        exp = self._experiments.get(self.experiment.value)
        self._exp_runs = {}
        if exp is not None:
            for run in self._runs_of(exp):
                label = f"{run['row']} — {run['vehicle_label']}" if exp.kind == "table" \
                    else str(run["row"])
                if run.get("axis"):
                    label += f" — {run['axis']}"
                self._exp_runs[label] = run
        with self.s.quietly():
            self.exp_run.options = ("—", *self._exp_runs)
            self.exp_run.value = "—"

    def _load_run(self) -> None:
        if self.s.quiet:
            return
        run = self._exp_runs.get(self.exp_run.value)
        exp = self._experiments.get(self.experiment.value)
        if run is None or exp is None:
            return
        current = self.s.settings.scenario.get("preset", "thesis")
        preset = current if current in exp.presets else exp.presets[0]
        self.s.load_experiment_run(run["scenario"], preset=preset,
                                   label=f"{exp.id} {self.exp_run.value} ({preset})")

    def _export_toml(self) -> None:
        try:
            text = self.s.export_toml()
        except Exception as exc:
            from .session import describe_error

            self.s.show_message(describe_error(exc), level="error")
            return
        self.s.download("workbench-scenario.toml", text)

    def import_upload(self, name: Any, content: Any) -> bool:
        """The Import button: size, UTF-8 and JSON syntax are checked before the session
        parses the file (settings.read_upload); the name is never used as a path."""
        try:
            filename, text = st.read_upload(name, content)
        except st.ConfigError as exc:
            with self.s.lock:
                self.s.show_message(f"import: {exc.field}: {exc.message}", level="error")
            return False
        return self.s.import_text(text, filename=filename)

    def _planner_change(self, *, plan: bool = True, **values: Any) -> None:
        if self.s.quiet:
            return

        def mutate(s: st.Settings) -> str | None:
            p = dict(s.planner)
            warning = None
            for key, v in values.items():
                if key in ("seed", "runs"):
                    rng = (st.FieldRange(0, 10_000, integer=True) if key == "seed"
                           else st.FieldRange(1, 1000, integer=True))
                    v, warning = st.check_number(f"planner.{key}", v, rng)
                    v = int(v)
                elif key == "angles_deg":
                    try:
                        v = [float(a) for a in str(v).replace(";", ",").split(",") if a.strip()]
                    except ValueError:
                        raise st.ConfigError("initial θ1", "must be numbers in degrees separated "
                                             "by commas, e.g. 0, 30, 60") from None
                    if not v or any(not -80 <= a <= 80 for a in v):
                        raise st.ConfigError("initial θ1", "give 1 or more angles in [-80, 80] deg")
                p[key] = v
            if {"start", "goal", "map"} & set(values):
                from planner.maps import load_shipped_map

                omap = load_shipped_map(st.check_map_name(p["map"]))  # a name, never a path
                if p.get("start") is not None or p.get("goal") is not None:
                    omap.with_points(start=p.get("start"), goal=p.get("goal"))  # checks both
            s.planner = p
            return warning
        if self.s.change(mutate, rerun=False) and plan:
            self.s.planner_request("graph")

    # -- settings → controls ----------------------------------------------------------
    def sync(self) -> None:
        """Put every control at the value the settings hold (callbacks ignored)."""
        s = self.s.settings
        scn = s.scenario
        with self.s.quietly():
            _set(self.model, TITLES[s.model])
            _set(self.preset, scn.get("preset", "thesis"))
            _set(self.controller, LABEL_BY_CONTROLLER[s.controller])
            _set(self.compare, s.compare)
            q, r = s.weights()
            for name, value in zip(models.SPECS[s.model].state_names, q):
                if name in self.q:
                    _set(self.q[name], round(st.to_log(value), 2))
            for name, value in zip(models.SPECS[s.model].input_names, r):
                if name in self.r:
                    _set(self.r[name], round(st.to_log(value), 2))
            limits = scn.get("limits", {})
            app = st.has_appendage(s.model)
            mpc = s.controller in st.MPC_CONTROLLERS
            self.limits_folder.visible = app
            _set(self.tau_on, "tau_max" in limits)
            if "tau_max" in limits:
                _set(self.tau_max, float(limits["tau_max"]))
            _set(self.rate_on, "tau_rate_max" in limits)
            if "tau_rate_max" in limits:
                _set(self.rate_max, float(limits["tau_rate_max"]))
            self.rate_on.disabled = self.rate_max.disabled = not mpc
            for name, h in self.initial.items():
                default = 90.0 if name == "theta2" else 0.0
                _set(h, float(scn.get("initial", {}).get(name, default)))
            for name, h in self.reference.items():
                _set(h, float(scn.get("reference", {}).get(name, 0.0)))
            np_, nc = s.horizons()
            _set(self.np_, np_)
            _set(self.nc, nc)
            self.np_.disabled = self.nc.disabled = not mpc
            _set(self.duration, float(scn.get("duration", 10.0)))
            _set(self.speed, s.speed)
            chosen = s.signals or default_signals(self._plotted_models())
            for name, h in self.signal_boxes.items():
                _set(h, name in chosen)
            p = s.planner
            for name, handle in (("start", self.start), ("goal", self.goal)):
                point = p.get(name) or self._map_points.get(name)
                if point is not None:
                    _set(handle, tuple(float(v) for v in point))
            _set(self.map, p["map"])
            _set(self.seed, int(p["seed"]))
            _set(self.mc_runs, int(p["runs"]))
        self.refresh_notes()

    def refresh_notes(self) -> None:
        """The weights as numbers and the settings no control shows."""
        s = self.s.settings
        q, r = s.weights()
        w = s.scenario.get("weights", {})
        source = ("from the scenario" if "Q" in w else "Bryson's rule" if w.get("bryson")
                  else "thesis MPC tuning (Table 6.4/6.7)"
                  if s.controller in st.MPC_CONTROLLERS else "thesis LQR weights (6.3)/(6.6)")
        note = (f"Q = diag({', '.join(f'{v:g}' for v in q)})  \n"
                f"R = diag({', '.join(f'{v:g}' for v in r)})  \n*{source}*")
        if self.weights_note.content != note:
            self.weights_note.content = note
        extras = s.extras()
        text = ("**also set (kept, run and exported):**  \n"
                + "  \n".join(f"`{e}`" for e in extras)) if extras else ""
        if self.extras.content != text:
            self.extras.content = text

    def sync_planner_points(self, omap: Any) -> None:
        """Show the start and goal the plan used (the map's unless moved)."""
        self._map_points = {"start": tuple(float(v) for v in omap.start),
                            "goal": tuple(float(v) for v in omap.goal)}
        with self.s.quietly():
            _set(self.start, self._map_points["start"])
            _set(self.goal, self._map_points["goal"])

    def sync_playback(self, *, throttle: bool = False) -> None:
        """Time slider range/position and the play button's label."""
        now = time.monotonic()
        if throttle and now - self._last_slider_sync < 0.25:
            return  # the slider follows at 4 Hz; the scene moves at the animator's rate
        self._last_slider_sync = now
        pb = self.s.playback
        with self.s.quietly():
            end = max(self.s.duration(), 0.01)
            if abs(self.time.max - end) > 1e-9:
                self.time.max = end
            _set(self.time, round(min(pb.time, end), 2))
            label = "Pause" if pb.playing else "Play"
            if self.play.label != label:
                self.play.label = label

    # -- status -----------------------------------------------------------------------
    def set_status(self, text: str, *, level: str = "info") -> None:
        tag = {"info": "", "warning": "**warning:** ", "error": "**error:** "}.get(level, "")
        self.status.content = f"{tag}{text}"

    def set_progress(self, fraction: float | None) -> None:
        """Show a fraction in [0, 1], or hide the bar (None)."""
        with self._progress_lock:
            if fraction is None:
                if self.progress.visible:
                    self.progress.visible = False
                return
            self.progress.value = float(min(max(fraction, 0.0), 1.0) * 100.0)
            if not self.progress.visible:
                self.progress.visible = True

    def progress_reporter(self, *, scale: float = 1.0, offset: float = 0.0,
                          always: bool = False) -> Callable[[float], None]:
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
    def show_results(self) -> None:
        results, labels = self.s.results()
        if not results:
            return
        signals = self.s.settings.signals or default_signals([r.model.name for r in results])
        self.plot.update(results, labels, signals)
        states = [n for n in signals if any(n in r.model.state_names for r in results)]
        self.metrics.content = metrics_markdown(results, labels, states)
        marker = run_weights_markdown(results, labels, self.s.runs_done)
        if self.run_weights.content != marker:
            self.run_weights.content = marker

    def show_planner(self) -> None:
        ps = self.s.planner
        lines = []
        if ps.plan is not None:
            lines += [f"**graph**: {len(ps.cover.bounds)} nodes, coverage "
                      f"{ps.cover.coverage:.0%}; **path**: {ps.plan.status} — {ps.plan.message}"]
        if ps.flight is not None:
            f = ps.flight
            v = f.get("violations", {})
            lines += ["", f"**flight**: {f['status']} {f.get('reason') or ''}  ",
                      f"time to goal: {fmt(f.get('time_to_goal_s'))} s, violations: "
                      f"{v.get('count', 0) if isinstance(v, dict) else v}, "
                      f"replans: {f.get('replans', 0)}"]
        if ps.montecarlo is not None:
            rows = ps.montecarlo.get("table", [])
            lines += ["", "**Monte Carlo**", "",
                      "| θ1(0) deg | runs | success | collision | timeout | violating |",
                      "|---:|---:|---:|---:|---:|---:|"]
            for r in rows:
                lines.append(f"| {r.get('theta1_deg', 0):g} | {r['runs']} | "
                             f"{r['success_rate']:.0%} | {r['collision_rate']:.0%} | "
                             f"{r['timeout_rate']:.0%} | {r['violation_rate']:.0%} |")
        self.planner_md.content = "\n".join(lines) or "*regenerate the graph to plan*"


def _set(handle: Any, value: Any) -> None:
    """Assign only a changed value (each assignment is a message to the browser)."""
    if handle.value != value:
        handle.value = value
