"""What one browser has set (:class:`Settings`): a scenario (the engine's own plain-data
form) plus view, planner and design-study options. Pure data and checks, no viser: the
panels write here, the session runs what is here, export writes it out
(:mod:`workbench.engine.results`: the document format).

One module per feature holds its ranges, defaults and checks; :class:`Settings` ties them
together, one setter per change a control makes:

* :mod:`.fields` — :class:`~.fields.FieldRange` and :func:`~.fields.check_number`, the
  check every number goes through;
* :mod:`.vehicle` — model, controller, initial angles, reference steps, horizons, duration,
  the appendage's limits; a new browser's scenario and the comparison vehicle's;
* :mod:`.weights` — the engine's default weights (:mod:`workbench.engine.defaults`), the
  browser's own, Bryson's rule, the log₁₀ slider scale;
* :mod:`.view` — compare, plotted signals, playback speed;
* :mod:`.planner` — the planner's options (a map is a shipped name:
  :func:`planner.maps.load_shipped_map`);
* :mod:`.study` — the design study's options; :mod:`.study_record` — a study the session
  keeps, and its check on import;
* :mod:`.world` — Disturbances & sensors: gust, turbulence, noise level, estimator, mass
  mismatch, reference choice, and the scenario keys each writes.

Every setter clips a value outside its control's range and returns the warning to show
(naming the field and the allowed range); a value that is not a number raises
:class:`models.ConfigError` and leaves the settings unchanged.
"""

from __future__ import annotations

import copy
from dataclasses import dataclass, field
from typing import Any, Mapping

import models
from models import ConfigError

from ....engine import defaults, results
from ....engine.defaults import MPC_MODES
from ....engine.scenario import CONTROLLERS, Scenario, partner_model, transfer
from . import planner as planner_options, study as study_options, world
from .fields import FieldRange, check_number
from .vehicle import (BODY_ANGLE, HOVER_ANGLE, angle_states, comparison_scenario,
                      default_horizons, default_scenario, position_states)
from .view import SPEED, check_view
from .weights import WEIGHT_LOG, bryson_weights, default_weights, from_log, gui_weights


@dataclass
class Settings:
    """One browser's settings.

    Attributes
    ----------
    scenario : dict
        Plain scenario data, exactly what :meth:`Scenario.from_dict` and ``workbench run``
        take; it may hold keys no control shows (from a preset file), which are kept.
    compare : bool
        Also fly the comparison vehicle (conventional ↔ appendage) and overlay it.
    signals : list of str or None
        Plotted states/inputs; None: positions, angles and inputs.
    speed : float
        Playback speed factor.
    planner : dict
        ``map`` (planar or 3-D), ``model`` (None: the map's default vehicle, see
        :data:`~.planner.PLANNER_VEHICLES`), ``seed``, ``start``/``goal`` (None: the map's;
        [x, z] or [x, y, z] m), ``runs``, ``angles_deg``.
    study : dict
        The design study's options: ``axes`` (x, y: two of :data:`~.study.STUDY_AXES`),
        ``values`` {axis: values}, ``metric`` (one of :func:`~.study.study_metrics`).
    """

    scenario: dict[str, Any] = field(default_factory=default_scenario)
    compare: bool = False
    signals: list[str] | None = None
    speed: float = 1.0
    planner: dict[str, Any] = field(default_factory=planner_options.default_planner)
    study: dict[str, Any] = field(default_factory=study_options.default_study)

    # -- reading ---------------------------------------------------------------------
    @property
    def model(self) -> str:
        return self.scenario.get("model", "birotor_appendage")

    @property
    def controller(self) -> str:
        return self.scenario.get("controller", "lqr")

    def weights(self) -> tuple[list[float], list[float]]:
        """(Q, R) diagonals the sliders show: the scenario's, Bryson's rule, or defaults."""
        w = self.scenario.get("weights", {})
        q_def, r_def = default_weights(self.model, self.controller)
        if w.get("bryson") and "Q" not in w:
            return bryson_weights(self.model, self.scenario.get("preset", "thesis"))
        return list(w.get("Q", q_def)), list(w.get("R", r_def))

    def weights_source(self) -> str:
        """Where the weights the sliders show come from, in words."""
        w = self.scenario.get("weights", {})
        if "Q" in w:
            return "from the scenario"
        if w.get("bryson"):
            return "Bryson's rule"
        if self.controller in MPC_MODES:
            preset = self.scenario.get("preset", "thesis")
            own = self.scenario.get("mpc", {})
            departs = [f"{key} = {value}" for key, value
                       in defaults.mpc_departures(self.model, preset).items() if key not in own]
            if departs:
                return (f"thesis MPC tuning (Table 6.4/6.7); {preset}: {', '.join(departs)} "
                        "(thesis-notes R7)")
            return "thesis MPC tuning (Table 6.4/6.7)"
        return "thesis LQR weights (6.3)/(6.6)"

    def horizons(self) -> tuple[int, int]:
        """(Np, Nc) the horizon sliders show: the scenario's, else the thesis' (steps)."""
        np_def, nc_def = default_horizons(self.model)
        mpc = self.scenario.get("mpc", {})
        return int(mpc.get("Np", np_def)), int(mpc.get("Nc", nc_def))

    def extras(self) -> list[str]:
        """Scenario settings no control shows (kept, run and exported as they are)."""
        s = self.scenario
        out = [f"{k} = {s[k]!r}" for k in ("plant", "sample_time", "output_dt", "name")
               if k in s]
        for table in ("params", "lqr"):
            out += [f"{table}.{k} = {v!r}" for k, v in s.get(table, {}).items()]
        out += [f"weights.{k} = {v!r}" for k, v in s.get("weights", {}).items()
                if k in ("bryson", "scaling")]
        out += [f"mpc.{k} = {v!r}" for k, v in s.get("mpc", {}).items() if k not in ("Np", "Nc")]
        shown = set(angle_states(self.model)) | set(position_states(self.model))
        shown_reference = shown | {"trajectory"}  # the reference dropdown: a shipped name
        for table, names in (("initial", shown), ("reference", shown_reference)):
            out += [f"{table}.{k} = {v!r}" for k, v in s.get(table, {}).items()
                    if k not in names or isinstance(v, Mapping)]  # a time table: no slider
        return out + world.extras(s)

    def initial(self, state: str) -> float:
        """Initial value of an angle (deg) the slider shows: the scenario's, else hover."""
        return float(self.scenario.get("initial", {}).get(state, HOVER_ANGLE.get(state, 0.0)))

    def reference(self, state: str) -> float:
        """Set point of a position (m) the slider shows: the scenario's step, else hover (0;
        also for a state whose reference moves, :meth:`moving_states`)."""
        value = self.scenario.get("reference", {}).get(state, 0.0)
        return float(value) if isinstance(value, (int, float)) else 0.0

    def moving_states(self) -> tuple[str, ...]:
        """States whose reference moves (a time table or the trajectory): no step slider."""
        return world.moving_states(self.model, self.scenario.get("reference", {}))

    def world_controls(self) -> world.WorldControls:
        """What the Disturbances & sensors controls show (:func:`~.world.controls`)."""
        return world.controls(self.scenario)

    def plotted_models(self) -> list[str]:
        """The vehicles the plots show: this one, and its comparison vehicle if on."""
        return [self.model, partner_model(self.model)] if self.compare else [self.model]

    def scenario_copy(self) -> dict[str, Any]:
        return copy.deepcopy(self.scenario)

    def partner_scenario(self) -> dict[str, Any]:
        """The same scenario and weights on the comparison vehicle
        (:func:`~.vehicle.comparison_scenario`)."""
        return comparison_scenario(self.scenario)

    def study_grid(self) -> dict[str, list[float]]:
        """The design study's two axes (x first) with their values."""
        return {a: list(self.study["values"][a]) for a in self.study["axes"]}

    # -- writing (each returns a warning to show, or None) -----------------------------
    def set_model(self, model_name: str) -> str | None:
        if model_name not in models.NAMES:
            raise ConfigError("model", f"{model_name!r} is not one of {', '.join(models.NAMES)}")
        if model_name != self.model:
            self.study["metric"] = study_options.map_metric(self.study["metric"], self.model,
                                                            model_name)
            self.scenario = transfer(self.scenario, model_name)
            self.reset_weights()  # weights mean something else on another vehicle
            body = BODY_ANGLE[model_name]
            if not self.scenario.get("initial"):
                self.scenario["initial"] = {body: 5.0}
            self.signals = None
            np_, nc = self.horizons()
            if nc > np_:  # a control horizon kept from a vehicle with a longer Np
                self.scenario.setdefault("mpc", {})["Nc"] = np_
                return f"mpc.Nc: must not exceed Np = {np_} steps of {model_name}; using {np_}"
        return None

    def set_choice(self, key: str, value: str) -> str | None:
        allowed = {"preset": models.PRESETS, "controller": CONTROLLERS}[key]
        if value not in allowed:
            raise ConfigError(key, f"{value!r} is not one of {', '.join(allowed)}")
        warning = None
        if key == "controller":
            if value not in MPC_MODES:
                self.scenario.get("limits", {}).pop("tau_rate_max", None)
            family = (self.controller in MPC_MODES, value in MPC_MODES)
            if family[0] != family[1]:
                # LQR weights and MPC (scaled output) weights differ: the new family's
                # defaults; a warning only if the user had set weights of their own.
                w = self.scenario.get("weights", {})
                own = gui_weights(self.model, self.controller)
                custom = "Q" in w and (own is None or [w.get("Q"), w.get("R")] != list(own))
                self.scenario[key] = value
                self.reset_weights()
                if custom:
                    warning = (f"weights reset to the {'MPC' if family[1] else 'LQR'} "
                               "defaults: each family has the thesis' weights tuned for its "
                               "own cost")
        self.scenario[key] = value
        return warning

    def set_weight(self, matrix: str, name: str, position: float) -> tuple[float, str | None]:
        """Set one weight from its log₁₀ slider position; returns the position used."""
        names = (models.SPECS[self.model].state_names if matrix == "Q"
                 else models.SPECS[self.model].input_names)
        if name not in names:
            raise ConfigError(f"weights.{matrix}", f"unknown entry {name!r}; entries are "
                              f"{', '.join(names)}")
        pos, warning = check_number(f"weights.{matrix}[{name}]", position, WEIGHT_LOG)
        q, r = self.weights()
        values = q if matrix == "Q" else r
        values[names.index(name)] = from_log(pos, zero_at_min=matrix == "Q")
        w = self.scenario.setdefault("weights", {})
        w.pop("bryson", None)
        w["Q"], w["R"] = q, r
        return pos, warning

    def reset_weights(self) -> None:
        """The defaults of this vehicle and controller family: the engine's, or written out
        where the browser departs from them (:func:`~.weights.gui_weights`)."""
        w = self.scenario.setdefault("weights", {})
        for key in ("Q", "R", "bryson"):
            w.pop(key, None)
        own = gui_weights(self.model, self.controller)
        if own is not None:
            w["Q"], w["R"] = own
        if not w:
            self.scenario.pop("weights", None)

    def set_value(self, key: str, value: Any, rng: FieldRange) -> tuple[float, str | None]:
        """A number at a dotted scenario key (``duration``, ``initial.theta1``,
        ``reference.x``, ``limits.tau_max``, ``mpc.Np`` …), clipped to ``rng``."""
        v, warning = check_number(key, value, rng)
        table, _, name = key.rpartition(".")
        if table == "reference":
            world.check_step(self.scenario, name)  # a moving state has no step
        old_duration = float(self.scenario.get("duration", 10.0))
        if key == "mpc.Nc":
            np_ = self.horizons()[0]
            if v > np_:
                v, warning = float(np_), f"mpc.Nc: must not exceed Np = {np_}; using {np_}"
        target = self.scenario.setdefault(table, {}) if table else self.scenario
        target[name] = int(v) if rng.integer else v
        if key == "mpc.Np" and self.horizons()[1] > v:
            self.scenario["mpc"]["Nc"] = int(v)
        if key == "duration":
            world.follow_duration(self.scenario, old_duration)
        return v, warning

    def set_limit(self, key: str, on: bool, value: Any, rng: FieldRange) -> str | None:
        """Switch a limit (``limits.tau_max``, ``limits.tau_rate_max``) on at ``value``
        (clipped to ``rng``) or off."""
        if not on:
            self.clear_value(key)
            return None
        return self.set_value(key, value, rng)[1]

    def set_speed(self, value: Any) -> str | None:
        """Playback speed factor, clipped to :data:`~.view.SPEED`."""
        self.speed, warning = check_number("speed", value, SPEED)
        return warning

    def set_planner(self, **values: Any) -> str | None:
        """Planner options as the planner controls send them: ``map`` (a shipped name,
        planar or 3-D), ``model`` (None: the map's default vehicle), ``seed``, ``runs``,
        ``start`` / ``goal`` (None: the map's; else [x, z] or [x, y, z] m, a free point of
        the map), ``angles_deg`` (the text box's text); checked, and a new map's
        consequences drawn, by :func:`~.planner.updated` (ConfigError ``planner.<key>``:
        the settings are unchanged).
        """
        self.planner, warning = planner_options.updated(self.planner, values)
        return warning

    def set_world(self, **values: Any) -> str | None:
        """The Disturbances & sensors controls as the panel sends them — ``gust`` (on/off),
        ``axis``, ``start``, ``magnitude``, ``duration``, ``turbulence`` (RMS), ``noise``
        (level), ``estimator``, ``mass`` (mismatch, %), ``reference`` (``step`` or a
        shipped trajectory) with ``steps`` (the step sliders, by position) — written to
        the scenario's keys by :func:`~.world.updated` (ConfigError naming the control:
        the settings are unchanged)."""
        self.scenario, warning = world.updated(self.scenario, values)
        return warning

    def set_study_axis(self, index: int, axis: Any) -> str | None:
        """The design study's x (``index`` 0) or y (1) axis; choosing the other axis's
        swaps the two (:func:`~.study.with_axis`)."""
        self.study = study_options.with_axis(self.study, index, axis)
        return None

    def set_study_values(self, axis: Any, text: Any) -> str | None:
        """One axis's values from its text box (:func:`~.study.with_values`)."""
        self.study = study_options.with_values(self.study, axis, text)
        return None

    def set_study_metric(self, metric: Any) -> str | None:
        """The metric the heatmap shows (:func:`~.study.with_metric`)."""
        self.study = study_options.with_metric(self.study, metric, self.model)
        return None

    def clear_value(self, key: str) -> None:
        """Remove a dotted scenario key (and its table, once empty)."""
        table, _, name = key.rpartition(".")
        target = self.scenario.get(table, {}) if table else self.scenario
        target.pop(name, None)
        if table and not target:
            self.scenario.pop(table, None)

    def load_scenario(self, data: Mapping[str, Any], *, preset: str | None = None) -> None:
        """Replace the scenario by ``data`` (checked first; unchanged on error)."""
        data = copy.deepcopy(dict(data))
        if preset is not None and "preset" not in data:
            data["preset"] = preset
        world.check_loaded(data)  # a trajectory by a shipped name only: before it is read
        Scenario.from_dict(copy.deepcopy(data))  # raises ConfigError naming the field
        self.scenario = data
        self.signals = None

    def load_document(self, data: Mapping[str, Any]) -> str | None:
        """A session document's ``scenario``, ``view`` (compare, signals) and ``planner``
        as one change (a lesson step's settings: ``workbench.reports.lessons.Step.document``),
        checked as Import checks a file (:meth:`from_dict`; unchanged on error); the
        playback speed and the design study's options stay (its metric carried over to a
        new vehicle)."""
        new = Settings.from_dict(data)
        if new.model != self.model:
            self.study["metric"] = study_options.map_metric(self.study["metric"], self.model,
                                                            new.model)
        self.scenario, self.compare, self.signals = new.scenario, new.compare, new.signals
        if "planner" in data:
            self.planner = new.planner
        return None

    # -- files -------------------------------------------------------------------------
    def to_dict(self) -> dict[str, Any]:
        return {"scenario": self.scenario_copy(), "view": {"compare": self.compare,
                                                            "signals": self.signals,
                                                            "speed": self.speed},
                "planner": copy.deepcopy(self.planner), "study": copy.deepcopy(self.study)}

    @classmethod
    def from_dict(cls, data: Mapping[str, Any]) -> "Settings":
        """Settings from :meth:`to_dict` output, an exported session, a result JSON (its
        ``scenario``) or bare scenario keys; checked, raises ConfigError naming the field
        (an unknown key too: a typo is reported, not ignored)."""
        if not isinstance(data, Mapping):
            raise ConfigError("settings", "must be a JSON object")
        result = results.is_result(data)  # a result JSON carries many keys of its own
        if "scenario" in data:
            scenario = data["scenario"]
            if not isinstance(scenario, Mapping):
                raise ConfigError("scenario", "must be an object of scenario settings")
            if not result:
                results.check_header(data)
        else:
            scenario = {k: v for k, v in data.items() if k not in results.DOCUMENT_KEYS}
        out = cls()
        out.load_scenario(scenario)
        if not result:
            out.compare, out.signals, out.speed = check_view(data.get("view", {}), out.model)
            if "planner" in data:
                out.planner.update(planner_options.check_planner(data["planner"], out.planner))
            if "study" in data:
                out.study.update(study_options.check_study(data["study"], out.study))
        return out
