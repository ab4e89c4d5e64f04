"""What one browser has set: a scenario (the engine's own plain-data form) plus view and
planner options. Pure data and checks, no viser: the panels write here, the session runs
what is here, export writes it out (:mod:`workbench.engine.results`: the document format).

Defaults come from the engine (:mod:`workbench.engine.defaults`: weights, horizons; Bryson's rule
through :func:`workbench.engine.weights`); the shared checks from :mod:`models` (unknown
keys with a suggestion, whole numbers) and the planner (a map is a shipped name).

Every setter clips a value outside its control's range and returns the warning to show
(naming the field and the allowed range); a value that is not a number raises
:class:`models.ConfigError` and leaves the settings unchanged.
"""

from __future__ import annotations

import copy
import math
from dataclasses import dataclass, field
from typing import Any, Mapping

import models
from ...engine.defaults import MPC_MODES as MPC_CONTROLLERS
from models import ConfigError
from models.errors import did_you_mean, reject_unknown, whole_number

from ...engine import defaults, closed_loop as engine, results
from ...batch import study
from ...engine.scenario import CONTROLLERS, Scenario, partner_model, transfer

CONTROLLER_LABELS: dict[str, str] = {
    "LQR": "lqr", "constrained LQR": "clqr", "MPC": "mpc", "A-MPC": "ampc",
    "A-MPC (LTV)": "ampc_ltv", "NMPC": "nmpc",
}
"""Dropdown label → scenario ``controller`` (every controller the engine has)."""
assert set(CONTROLLER_LABELS.values()) == set(CONTROLLERS)

LOG_MIN, LOG_MAX, LOG_STEP = -4.0, 3.0, 0.1
"""Weight sliders move log₁₀ of the weight; a Q (or MPC output) weight at LOG_MIN is 0."""

BODY_ANGLE = {"birotor": "theta1", "birotor_appendage": "theta1", "quadrotor": "theta",
              "quadrotor_appendage": "theta"}
"""The body angle a new session starts tilted in (the thesis' test cases)."""
HOVER_ANGLE = {"theta2": 90.0}
"""Hover values (deg) of angles that are not 0 at hover: the rod hangs down at 90°."""


@dataclass(frozen=True)
class FieldRange:
    """The allowed range of one control, in the unit the control shows."""

    low: float
    high: float
    unit: str = ""
    integer: bool = False

    def describe(self) -> str:
        unit = f" {self.unit}" if self.unit else ""
        return f"[{self.low:g}, {self.high:g}]{unit}"


DURATION = FieldRange(1.0, 60.0, "s")
TAU_MAX = FieldRange(0.05, 50.0, "N·m")
TAU_RATE_MAX = FieldRange(0.1, 500.0, "N·m/s")
NP = FieldRange(2, 150, "steps", integer=True)
NC = FieldRange(1, 50, "steps", integer=True)
REFERENCE = FieldRange(-5.0, 5.0, "m")
WEIGHT_LOG = FieldRange(LOG_MIN, LOG_MAX, "log₁₀")
SPEED = FieldRange(0.1, 4.0, "×")


def angle_range(state: str) -> FieldRange:
    """Initial-angle range (degrees) within which every model still means something."""
    if state == "theta2":
        return FieldRange(30.0, 150.0, "deg")  # absolute rod angle; hangs down at 90°
    if state in ("phi_a", "theta_a"):
        return FieldRange(-55.0, 55.0, "deg")
    if state == "psi":
        return FieldRange(-90.0, 90.0, "deg")
    return FieldRange(-60.0, 60.0, "deg")


def check_number(field_name: str, value: Any, rng: FieldRange) -> tuple[float, str | None]:
    """``value`` clipped to ``rng`` and the warning to show, if any.

    Raises
    ------
    ConfigError
        If ``value`` is not a finite number.
    """
    if isinstance(value, bool) or not isinstance(value, (int, float)):
        raise ConfigError(field_name, f"must be a number in {rng.describe()}, got {value!r}")
    v = float(value)
    if not math.isfinite(v):
        raise ConfigError(field_name, f"must be a finite number in {rng.describe()}, got {v}")
    clipped = min(max(v, rng.low), rng.high)
    if rng.integer:
        clipped = float(round(clipped))
    if clipped != v:
        return clipped, (f"{field_name}: {v:g} is outside the allowed range {rng.describe()}; "
                         f"using {clipped:g}")
    return v, None


def shipped_map(name: Any) -> Any:
    """The shipped map a browser chose, planar or 3-D, by its name only (never a path): the
    planner's :func:`planner.maps.load_shipped_map`, its errors named ``planner.map``."""
    from planner.maps import load_shipped_map

    return load_shipped_map(name, dimension=None, field="planner.map")


def check_map_name(name: Any) -> str:
    """``name`` if it is a shipped map (:func:`shipped_map`), else ConfigError."""
    shipped_map(name)
    return name


PLANNER_VEHICLES: dict[int, tuple[str, ...]] = {
    2: ("birotor_appendage",),
    3: ("quadrotor_appendage", "quadrotor"),
}
"""Who flies the browser's planner, per map dimension, the default first: the thesis'
appendage bi-rotor on planar maps (the planar planner as it always was; the conventional one
is ``workbench plan MAP --model birotor``), the appendage quadrotor or the conventional one on
3-D maps (thesis-notes §14.6)."""
DIMENSION_LABEL = {2: "planar", 3: "3-D"}
ANGLE_LABEL = {2: "initial θ1", 3: "initial θ"}
"""The Monte Carlo angle box per map dimension: the body pitch each batch varies."""


def check_planner_model(model: Any, dimension: int, map_name: str = "") -> str | None:
    """``model`` if it flies the browser's planner on maps of ``dimension``; None (the
    map's default vehicle) for None or the default itself.

    Raises
    ------
    ConfigError
        ``planner.model``: a vehicle of the other dimension (a bi-rotor on a 3-D map, a
        quadrotor on a planar one), or one the browser does not fly, with the allowed ones.
    """
    if model is None:
        return None
    allowed = PLANNER_VEHICLES[dimension]
    if model in allowed:
        return None if model == allowed[0] else model
    where = f"the {DIMENSION_LABEL[dimension]} map {map_name!r}" if map_name \
        else f"a {DIMENSION_LABEL[dimension]} map"
    other = PLANNER_VEHICLES[5 - dimension]
    if model in other or model in models.NAMES:
        kind = "planar" if models.SPECS[model].planar else "3-D"
        why = (f"{model!r} flies {kind} maps" if kind != DIMENSION_LABEL[dimension]
               else f"the browser does not fly {model!r} (workbench plan MAP --model {model})")
    else:
        why = f"unknown vehicle {str(model)[:60]!r}{did_you_mean(model, allowed + other)}"
    raise ConfigError("planner.model", f"{why}; {where} is flown by {' or '.join(allowed)}")


def check_point(value: Any, key: str, omap: Any) -> list[float]:
    """A start or goal for ``omap``: ``omap.dim`` numbers, strictly inside its bounds and
    outside every obstacle (``planner.start`` / ``planner.goal`` in the messages).

    Raises
    ------
    ConfigError
        ``planner.<key>``, with the map's bounds or the obstacle it lies in.
    """
    axes = ", ".join(omap.axes)
    if (not isinstance(value, (list, tuple)) or len(value) != omap.dim
            or any(isinstance(v, bool) or not isinstance(v, (int, float)) for v in value)):
        raise ConfigError(f"planner.{key}", f"must be [{axes}] in m (the "
                                            f"{DIMENSION_LABEL[omap.dim]} map {omap.name!r}) "
                                            f"or null, got {str(value)[:80]}")
    try:
        omap.with_points(**{key: tuple(float(v) for v in value)})
    except ConfigError as exc:
        raise ConfigError(f"planner.{key}", exc.message) from None
    return [float(v) for v in value]


def planner_map(p: Mapping[str, Any]) -> Any:
    """The map of planner options ``p`` (:attr:`Settings.planner`): the shipped map with the
    chosen start and goal."""
    omap = shipped_map(p["map"])
    start, goal = p.get("start"), p.get("goal")
    if start is not None or goal is not None:
        omap = omap.with_points(start=start, goal=goal)
    return omap


def planner_model(p: Mapping[str, Any], dimension: int) -> str:
    """The vehicle that flies planner options ``p`` on a map of ``dimension``: the chosen
    one, else the dimension's default (:data:`PLANNER_VEHICLES`)."""
    return p.get("model") or PLANNER_VEHICLES[dimension][0]


SEED = FieldRange(0, 10_000, integer=True)
RUNS = FieldRange(1, 1000, integer=True)
MC_ANGLE = FieldRange(-80.0, 80.0, "deg")
MAX_MC_ANGLES = 20
PLANNER_KEYS = ("map", "model", "seed", "start", "goal", "runs", "angles_deg")


def parse_angles(text: Any, label: str = ANGLE_LABEL[2]) -> list[float]:
    """Monte Carlo initial angles as the browser's text box holds them ("0, 30, 60"), deg.

    Parameters
    ----------
    label
        The box's label, the field the messages name (:data:`ANGLE_LABEL`: θ1 for planar
        maps, θ for 3-D ones).

    Raises
    ------
    ConfigError
        Field ``label`` unless 1 to :data:`MAX_MC_ANGLES` numbers in :data:`MC_ANGLE`.
    """
    try:
        values = [float(a) for a in str(text).replace(";", ",").split(",") if a.strip()]
    except ValueError:
        raise ConfigError(label, "must be numbers in degrees separated by commas, "
                          "e.g. 0, 30, 60") from None
    if not 1 <= len(values) <= MAX_MC_ANGLES or any(
            not MC_ANGLE.low <= a <= MC_ANGLE.high for a in values):
        raise ConfigError(label, f"give 1 to {MAX_MC_ANGLES} angles in "
                          f"{MC_ANGLE.describe()}")
    return values


def check_planner(data: Any, current: Mapping[str, Any] | None = None) -> dict[str, Any]:
    """Planner options from a file (or the browser's storage), checked: ``map`` a shipped
    map name (planar or 3-D), ``model`` None or a vehicle of that map's dimension
    (:data:`PLANNER_VEHICLES`), ``seed`` / ``runs`` whole numbers, ``start`` / ``goal`` None
    or a free point of the map ([x, z] planar, [x, y, z] 3-D), ``angles_deg`` 1…20 angles.
    Keys ``data`` lacks are checked against ``current`` (the options they join). Unknown
    keys are errors."""
    if not isinstance(data, Mapping):
        raise ConfigError("planner", "must be an object with keys " + ", ".join(PLANNER_KEYS))
    reject_unknown(data, PLANNER_KEYS, "planner.")
    base = {**(current or {}), **data}
    out: dict[str, Any] = {}
    name = base.get("map", "thesis")
    omap = shipped_map(name)  # a name, never a path
    if "map" in data:
        out["map"] = name
    if "model" in data:
        out["model"] = check_planner_model(data["model"], omap.dim, name)
    if "seed" in data:
        out["seed"] = whole_number("planner.seed", data["seed"], int(SEED.low), int(SEED.high))
    if "runs" in data:
        out["runs"] = whole_number("planner.runs", data["runs"], int(RUNS.low), int(RUNS.high))
    for key in ("start", "goal"):
        if key in data:
            out[key] = None if data[key] is None else check_point(data[key], key, omap)
    if "angles_deg" in data:
        angles = data["angles_deg"]
        if not isinstance(angles, list) or not 1 <= len(angles) <= MAX_MC_ANGLES:
            raise ConfigError("planner.angles_deg", f"must be a list of 1 to {MAX_MC_ANGLES} "
                              f"angles in {MC_ANGLE.describe()}")
        checked = [check_number("planner.angles_deg", a, MC_ANGLE) for a in angles]
        if any(w for _, w in checked):
            raise ConfigError("planner.angles_deg", f"angles must lie in {MC_ANGLE.describe()}")
        out["angles_deg"] = [v for v, _ in checked]
    return out


def angle_states(model_name: str) -> tuple[str, ...]:
    """Angles (not rates) of a model: the initial-angle controls."""
    spec = models.SPECS[model_name]
    return tuple(n for n in spec.angle_states)


def position_states(model_name: str) -> tuple[str, ...]:
    """Positions of a model: the reference-step controls."""
    return tuple(n for n in models.SPECS[model_name].state_names if n in ("x", "y", "z"))


def default_weights(model_name: str, controller: str) -> tuple[list[float], list[float]]:
    """The weights the engine uses when a scenario gives none: the thesis' LQR weights, or
    the MPC output/input weights of Tables 6.4/6.7 for the MPC controllers."""
    return defaults.weights(model_name, controller)


def gui_weights(model_name: str, controller: str) -> tuple[list[float], list[float]] | None:
    """The browser's own (Q, R) where it departs from the engine's defaults (LQR family,
    :data:`workbench.engine.defaults.GUI_LQR_WEIGHTS`: why there), else None."""
    own = defaults.weights(model_name, controller, browser=True)
    return None if own == defaults.weights(model_name, controller) else own


def bryson_weights(model_name: str, preset: str) -> tuple[list[float], list[float]]:
    """(Q, R) diagonals of Bryson's rule for this vehicle, as the engine computes them for
    a scenario with ``weights.bryson = true``."""
    scn = Scenario(model=model_name, preset=preset, weights={"bryson": True})
    Q, R = engine.weights(models.get(model_name, preset), scn)
    return [float(v) for v in Q.diagonal()], [float(v) for v in R.diagonal()]


def default_horizons(model_name: str) -> tuple[int, int]:
    """(Np, Nc) of the thesis' MPC tuning (Tables 6.4/6.7), steps."""
    return defaults.horizons(model_name)


def to_log(weight: float) -> float:
    """Slider position of a weight (0 → LOG_MIN)."""
    if weight <= 0:
        return LOG_MIN
    return min(max(math.log10(weight), LOG_MIN), LOG_MAX)


def from_log(position: float, *, zero_at_min: bool) -> float:
    """Weight at a slider position; rounded so that files show 0.01, not 0.010000000000000002."""
    if zero_at_min and position <= LOG_MIN + 1e-9:
        return 0.0
    return float(f"{10.0 ** position:.4g}")


def default_scenario(model_name: str = "birotor_appendage") -> dict[str, Any]:
    """A new browser's scenario: Table 6.1's test case — tilted 5°, unit step in x, LQR
    with the thesis' weights (Q2: :func:`gui_weights`, written out so that the file runs
    as the browser shows it)."""
    out: dict[str, Any] = {"model": model_name, "preset": "thesis", "controller": "lqr",
                           "duration": 10.0, "initial": {BODY_ANGLE[model_name]: 5.0},
                           "reference": {"x": 1.0}}
    own = gui_weights(model_name, "lqr")
    if own is not None:
        out["weights"] = {"Q": own[0], "R": own[1]}
    return out




def has_appendage(model_name: str) -> bool:
    return bool(models.SPECS[model_name].appendage_states)


def comparison_scenario(scenario: Mapping[str, Any]) -> dict[str, Any]:
    """The comparison vehicle's scenario ("compare vehicles"): an appendage vehicle's
    conventional partner exactly as a design study flies it (:func:`workbench.batch.study.
    partner_of`: :func:`transfer` without the appendage's own parameters, so a loaded
    study cell's appendage mass does not become the bi-rotor's design mass, quirk E1);
    a conventional vehicle's appendage counterpart by :func:`transfer`."""
    model = scenario.get("model", "birotor_appendage")
    if model in models.CONVENTIONAL_OF:
        return study.partner_of(scenario)
    return transfer(scenario, partner_model(model))


# -- the design study ------------------------------------------------------------------------
STUDY_AXES = study.DESIGN_AXES
"""What a browser's design study varies, two at a time
(:func:`workbench.batch.study.design_study`)."""
STUDY_RANGES: dict[str, FieldRange] = {
    # Up to 2 kg the rotors still hover the appendage bi-rotor with a third of their thrust
    # spare ((M + m) g = 34 N of 2 K_T ω_max² = 51 N); the engine takes up to 1e4.
    "appendage mass": FieldRange(0.05, 2.0, "kg"),
    # The rod of Table 4.1 is 0.15 m long, hanging 0.3 m (h) below the rotors' 0.5 m arms.
    "appendage length": FieldRange(0.05, 0.5, "m"),
    "torque limit": FieldRange(TAU_MAX.low, TAU_MAX.high, "N·m"),
    # The initial-angle sliders' range of the body pitch (:func:`angle_range`).
    "initial tilt": FieldRange(-60.0, 60.0, "deg"),
}
"""The values each axis takes in the browser (a study stays a comparison of flyable
vehicles, not a probe of where the models break)."""
STUDY_DEFAULT_VALUES: dict[str, list[float]] = {
    "appendage mass": [0.25, 0.5, 0.75, 1.0], "appendage length": [0.1, 0.15, 0.2, 0.3],
    "torque limit": [1.0, 2.0, 3.0, 5.0], "initial tilt": [5.0, 10.0, 20.0, 30.0]}
MAX_STUDY_VALUES = 6
"""Values per axis at most: 36 cells (plus their partners) stay a study of seconds."""
STUDY_KEYS = ("axes", "values", "metric")
DEFAULT_STUDY_METRIC = "x.settling_time"


def study_metrics(model_name: str) -> tuple[str, ...]:
    """The metrics a design study of ``model_name`` shows as a benefit ratio (ours /
    partner's): settling time, overshoot and steady-state error of the positions and angles
    both vehicles have, then the thrust summaries (:data:`workbench.batch.study.BENEFIT_STEP`,
    :data:`~workbench.batch.study.BENEFIT_SUMMARY`); none for a vehicle without a partner."""
    conv = models.CONVENTIONAL_OF.get(model_name)
    if conv is None:
        return ()
    ours, theirs = models.SPECS[model_name], models.SPECS[conv]
    shared = [n for n in theirs.state_names  # positions and angles, not their rates
              if n in ours.state_names and (n in ("x", "y", "z") or n in theirs.angle_states)]
    return (tuple(f"{n}.{m}" for m in study.BENEFIT_STEP for n in shared)
            + tuple(f"summary.{k}" for k in study.BENEFIT_SUMMARY))


ALL_STUDY_METRICS = tuple(dict.fromkeys(m for name in models.CONVENTIONAL_OF
                                        for m in study_metrics(name)))


def study_unit(axis: str) -> str:
    return STUDY_RANGES[axis].unit


def value_text(v: float) -> str:
    """An axis value as the browser shows it: short, yet one text per value (12 digits)."""
    return f"{v:.12g}"


def check_study_axis(axis: Any) -> str:
    """``axis`` if it is one of :data:`STUDY_AXES`, else ConfigError ``study.axes``."""
    if not isinstance(axis, str) or axis not in STUDY_AXES:
        raise ConfigError("study.axes", f"unknown design axis {str(axis)[:60]!r}"
                          f"{did_you_mean(str(axis), STUDY_AXES)}; axes: "
                          f"{', '.join(STUDY_AXES)}")
    return axis


def _study_values_message(axis: str) -> str:
    rng = STUDY_RANGES[axis]
    example = ", ".join(f"{v:g}" for v in STUDY_DEFAULT_VALUES[axis][:3])
    return (f"give 1 to {MAX_STUDY_VALUES} different numbers in {rng.describe()}, "
            f"e.g. {example}")


def check_study_values(axis: str, values: Any) -> list[float]:
    """The values of one axis, checked: 1 to :data:`MAX_STUDY_VALUES` different finite
    numbers within :data:`STUDY_RANGES` (unit as the axis shows it: kg, m, N·m, deg).

    Raises
    ------
    ConfigError
        ``study.<axis>`` (e.g. ``study.appendage mass``) with the allowed range.
    """
    fld = f"study.{axis}"
    rng = STUDY_RANGES[axis]
    if not isinstance(values, (list, tuple)) or any(
            isinstance(v, bool) or not isinstance(v, (int, float)) for v in values):
        raise ConfigError(fld, f"must be a list of numbers: {_study_values_message(axis)}")
    out = [float(v) for v in values]
    if not 1 <= len(out) <= MAX_STUDY_VALUES:
        raise ConfigError(fld, f"{len(out)} values: {_study_values_message(axis)}")
    for v in out:
        if not math.isfinite(v) or not rng.low <= v <= rng.high:
            raise ConfigError(fld, f"{v:g} is outside the allowed range {rng.describe()}: "
                              f"{_study_values_message(axis)}")
    labels = [value_text(v) for v in out]  # what the heatmap and the picker tell apart
    if len(set(labels)) != len(labels):
        twice = next(t for t in labels if labels.count(t) > 1)
        raise ConfigError(fld, f"{twice} is given twice: {_study_values_message(axis)}")
    return out


def parse_study_values(text: Any, axis: str) -> list[float]:
    """An axis's values as its text box holds them ("0.25, 0.5, 1"), in the axis's unit.

    Raises
    ------
    ConfigError
        ``study.<axis>`` unless :func:`check_study_values` accepts them.
    """
    if not isinstance(text, str):
        raise ConfigError(f"study.{axis}", f"must be text such as \"0.25, 0.5\": "
                          f"{_study_values_message(axis)}")
    try:
        values = [float(v) for v in text.replace(";", ",").split(",") if v.strip()]
    except ValueError:
        raise ConfigError(f"study.{axis}", f"must be numbers separated by commas: "
                          f"{_study_values_message(axis)}") from None
    return check_study_values(axis, values)


def default_study() -> dict[str, Any]:
    """A new browser's design study: appendage mass × initial tilt, x settling time."""
    return {"axes": ["appendage mass", "initial tilt"],
            "values": copy.deepcopy(STUDY_DEFAULT_VALUES), "metric": DEFAULT_STUDY_METRIC}


def check_study(data: Any, current: Mapping[str, Any] | None = None) -> dict[str, Any]:
    """Design-study options from a file (or the browser's storage), checked: ``axes`` two
    different :data:`STUDY_AXES`, ``values`` {axis: 1…6 numbers within
    :data:`STUDY_RANGES`} (axes it lacks keep ``current``'s), ``metric`` one of
    :data:`ALL_STUDY_METRICS`. Unknown keys are errors.

    Raises
    ------
    ConfigError
        ``study``, ``study.axes``, ``study.values``, ``study.<axis>``, ``study.metric``.
    """
    if not isinstance(data, Mapping):
        raise ConfigError("study", "must be an object with keys " + ", ".join(STUDY_KEYS))
    reject_unknown(data, STUDY_KEYS, "study.")
    out: dict[str, Any] = {}
    if "axes" in data:
        axes = data["axes"]
        if not isinstance(axes, list) or len(axes) != 2:
            raise ConfigError("study.axes", f"must be two of {', '.join(STUDY_AXES)}, got "
                              f"{str(axes)[:80]}")
        axes = [check_study_axis(a) for a in axes]
        if axes[0] == axes[1]:
            raise ConfigError("study.axes", f"needs two different axes, got {axes[0]!r} twice")
        out["axes"] = axes
    if "values" in data:
        values = data["values"]
        if not isinstance(values, Mapping):
            raise ConfigError("study.values", "must be an object {axis: [numbers]} with axes "
                              + ", ".join(STUDY_AXES))
        reject_unknown(values, STUDY_AXES, "study.values.", "axis")
        out["values"] = {**copy.deepcopy(dict((current or {}).get("values", {}))),
                         **{a: check_study_values(a, v) for a, v in values.items()}}
    if "metric" in data:
        out["metric"] = check_study_metric(data["metric"], ALL_STUDY_METRICS)
    return out


def check_study_metric(metric: Any, allowed: tuple[str, ...], model_name: str = "") -> str:
    """``metric`` if it is in ``allowed``, else ConfigError ``study.metric``."""
    if not isinstance(metric, str) or metric not in allowed:
        of = f" of {model_name}" if model_name else ""
        raise ConfigError("study.metric", f"{str(metric)[:60]!r} is not a design-study "
                          f"metric{of}{did_you_mean(str(metric), allowed)}; metrics: "
                          f"{', '.join(allowed)}")
    return metric


def map_metric(metric: str, old_model: str, new_model: str) -> str:
    """A study metric carried over to another vehicle: the body pitch's metric becomes the
    new body pitch's (θ1 ↔ θ), one the new vehicle lacks the default."""
    allowed = study_metrics(new_model)
    if not allowed or metric in allowed:
        return metric
    state, _, what = metric.rpartition(".")
    if state == BODY_ANGLE.get(old_model):
        moved = f"{BODY_ANGLE[new_model]}.{what}"
        if moved in allowed:
            return moved
    return DEFAULT_STUDY_METRIC


def design_study(base: Mapping[str, Any], options: Mapping[str, Any]) -> study.Study:
    """The :class:`workbench.batch.study.Study` of a browser's design-study options over the
    scenario ``base`` (its two axes, their values, with the conventional partner).

    Raises
    ------
    ConfigError
        ``study`` (a vehicle without a conventional partner), ``study.metric``, or
        ``study.<axis>`` when a value makes a scenario the engine refuses (say which).
    """
    model = base.get("model", "birotor_appendage")
    if not isinstance(model, str) or model not in models.CONVENTIONAL_OF:
        raise ConfigError("study", f"a design study varies the appendage and compares with "
                          f"the conventional vehicle; {str(model)[:40]} has no appendage: pick "
                          f"{' or '.join(models.CONVENTIONAL_OF)} (Vehicle → model)")
    check_study_metric(options["metric"], study_metrics(model), model)
    axes = list(options["axes"])
    grid = {a: list(options["values"][a]) for a in axes}
    keys = {study.design_axis_key(a, model): a for a in axes}
    try:
        return study.design_study(copy.deepcopy(dict(base)), grid, metric=options["metric"],
                                  name="design study")
    except ConfigError as exc:  # grid."params.m": … → the axis the browser shows
        for key, axis in keys.items():
            if exc.field == f'grid."{key}"':
                raise ConfigError(f"study.{axis}", exc.message) from None
        if exc.field in ("grid", "study.partner"):  # a combination of values, or its partner
            raise ConfigError("study", exc.message) from None
        raise


def axis_label(axis: str, value: float) -> str:
    """``appendage mass = 0.25 kg``."""
    return f"{axis} = {value_text(value)} {study_unit(axis)}"


STUDY_ROW_KEEP = ("point", "status", "reason", "partner.status", "partner.reason")


def slim_row(row: Mapping[str, Any], metrics: tuple[str, ...]) -> dict[str, Any]:
    """What the browser keeps of a study row: its key, both statuses, and for each metric
    ours, the partner's and the benefit (``m``, ``partner.m``, ``benefit.m``); a 36-cell
    study stays tens of kB in an export."""
    out = {k: row[k] for k in STUDY_ROW_KEEP if k in row}
    for m in metrics:
        for col in (m, f"partner.{m}", f"benefit.{m}"):
            if col in row:
                out[col] = row[col]
    return out


@dataclass
class StudyRecord:
    """A design study the session keeps: what it varied, over which scenario, its rows.

    Attributes
    ----------
    axes : (str, str)
        The heatmap's x and y axes (:data:`STUDY_AXES`).
    values : dict
        Axis → its values (kg, m, N·m or deg, as the axis shows them).
    base : dict
        The session's scenario the study varied (plain data, as the settings held it).
    rows : list of dict
        One per finished cell (:func:`slim_row` of :func:`workbench.batch.study.make_row`):
        ``point``, ``status``, ``partner.status``, ``<metric>``, ``partner.<metric>``,
        ``benefit.<metric>`` (float, ``inf`` or None).
    complete : bool
        Every cell ran (False: cancelled, the finished cells kept).
    runs : int
        Engine runs (partners shared by several cells count once).
    wall_time_s : float
    study : workbench.batch.study.Study
        The study itself (grid keys, cells' scenarios), rebuilt from the rest on import.
    """

    axes: tuple[str, str]
    values: dict[str, list[float]]
    base: dict[str, Any]
    rows: list[dict[str, Any]]
    study: Any = field(repr=False, compare=False)
    complete: bool = True
    runs: int = 0
    wall_time_s: float = 0.0

    @property
    def cells(self) -> int:
        return len(self.values[self.axes[0]]) * len(self.values[self.axes[1]])

    @property
    def model(self) -> str:
        return self.base.get("model", "birotor_appendage")

    def keys(self) -> dict[str, str]:
        """Axis → the scenario key it sets (``params.m`` …)."""
        return {a: study.design_axis_key(a, self.model) for a in self.axes}

    def cell_scenario(self, values: Mapping[str, Any]) -> dict[str, Any]:
        """The scenario of one cell, {axis: value} of both axes: the base with the cell's
        values, named for the plots' legend (runs as ``study.scenario`` of the cell).

        Raises
        ------
        ConfigError
            ``cell.<axis>`` for a value that is not one of the study's, or a missing axis.
        """
        reject_unknown(values, self.axes, "cell.", "axis")
        data = copy.deepcopy(self.base)
        for axis, key in self.keys().items():
            if axis not in values:
                raise ConfigError(f"cell.{axis}", "missing: a cell names a value of both axes")
            v = values[axis]
            match = [w for w in self.values[axis] if not isinstance(v, bool)
                     and isinstance(v, (int, float)) and w == v]
            if not match:
                raise ConfigError(f"cell.{axis}", f"{str(v)[:40]} is not a value of this "
                                  f"study; values: "
                                  f"{', '.join(f'{w:g}' for w in self.values[axis])}")
            table, _, name = key.rpartition(".")
            data.setdefault(table, {})[name] = match[0]
        data["name"] = "design study: " + ", ".join(axis_label(a, float(values[a]))
                                                    for a in self.axes)
        return data

    def row(self, values: Mapping[str, Any]) -> dict[str, Any] | None:
        """The row of the cell {axis: value} (None: not run, or not a cell)."""
        try:  # the grid's keys are the axes' keys, in the axes' order (design_study)
            key = self.study.point_key(tuple(values[a] for a in self.axes))
        except (KeyError, TypeError):
            return None
        return next((r for r in self.rows if r.get("point") == key), None)

    def to_dict(self) -> dict[str, Any]:
        """Plain JSON data (an infinite ratio is the string ``"inf"``)."""
        return {"axes": list(self.axes), "values": copy.deepcopy(self.values),
                "base": copy.deepcopy(self.base),
                "rows": [study.json_safe(dict(r)) for r in self.rows],
                "complete": self.complete, "runs": self.runs,
                "wall_time_s": self.wall_time_s}

    @classmethod
    def from_dict(cls, data: Any) -> "StudyRecord":
        """A record from :meth:`to_dict` (an imported file), checked: the options as
        :func:`check_study`, the base a scenario, every row a cell of the grid with
        numbers, ``"inf"`` or null.

        Raises
        ------
        ConfigError
            Naming the field: ``study_result``, ``study_result.axes`` …,
            ``study_result.rows[3].benefit.x.settling_time``.
        """
        fld = "study_result"
        keys = ("axes", "values", "base", "rows", "complete", "runs", "wall_time_s")
        if not isinstance(data, Mapping):
            raise ConfigError(fld, "must be an object with keys " + ", ".join(keys))
        reject_unknown(data, keys, f"{fld}.")
        for key in ("axes", "values", "base", "rows"):
            if key not in data:
                raise ConfigError(f"{fld}.{key}", "missing")
        try:
            options = check_study({"axes": data["axes"], "values": data["values"]})
        except ConfigError as exc:
            raise ConfigError(f"{fld}.{exc.field.removeprefix('study.')}", exc.message) \
                from None
        axes = tuple(options["axes"])
        values = {a: options["values"][a] for a in axes if a in options["values"]}
        missing = [a for a in axes if a not in values]
        if missing:
            raise ConfigError(f"{fld}.values.{missing[0]}", "missing: the values of each axis")
        if not isinstance(data["base"], Mapping):
            raise ConfigError(f"{fld}.base", "must be a scenario object")
        base = copy.deepcopy(dict(data["base"]))
        model = base.get("model", "birotor_appendage")
        metrics = study_metrics(model) if isinstance(model, str) else ()
        try:
            s = design_study(base, {"axes": axes, "values": values,
                                    "metric": metrics[0] if metrics else ""})
        except ConfigError as exc:
            raise ConfigError(f"{fld}.{exc.field}", exc.message) from None
        rows = _check_rows(data["rows"], s, fld)
        complete = data.get("complete", len(rows) == len(s.points()))
        if not isinstance(complete, bool):
            raise ConfigError(f"{fld}.complete", f"must be true or false, got {complete!r}")
        runs = whole_number(f"{fld}.runs", data.get("runs", 0), 0, 10 * study.MAX_POINTS)
        wall = data.get("wall_time_s", 0.0)
        if isinstance(wall, bool) or not isinstance(wall, (int, float)) or not wall >= 0:
            raise ConfigError(f"{fld}.wall_time_s", f"must be a number ≥ 0, got {wall!r}")
        return cls(axes, values, base, rows, s, complete, runs, float(wall))


def _check_rows(rows: Any, s: study.Study, fld: str) -> list[dict[str, Any]]:
    """A study record's rows from a file: at most one per grid point, each value a
    number, ``"inf"``/``"-inf"``, a string status/reason, or null."""
    points = {s.point_key(p) for p in s.points()}
    if not isinstance(rows, list) or len(rows) > len(points):
        raise ConfigError(f"{fld}.rows", f"must be a list of at most {len(points)} rows (one "
                          "per cell)")
    out, seen = [], set()
    for i, row in enumerate(rows):
        where = f"{fld}.rows[{i}]"
        if not isinstance(row, Mapping) or not isinstance(row.get("point"), str):
            raise ConfigError(where, "must be an object with the cell's \"point\"")
        if row["point"] not in points:
            raise ConfigError(f"{where}.point", f"{row['point'][:60]!r} is not a cell of "
                              "the study's axes")
        if row["point"] in seen:
            raise ConfigError(f"{where}.point", f"{row['point']} is given twice")
        seen.add(row["point"])
        clean: dict[str, Any] = {}
        for key, v in row.items():
            if not isinstance(key, str) or len(key) > 80:
                raise ConfigError(where, f"column {str(key)[:40]!r} is not a study column")
            if key in STUDY_ROW_KEEP:
                if not (v is None or isinstance(v, str)) or (key == "status" and v is None):
                    raise ConfigError(f"{where}.{key}", f"must be a string, got "
                                      f"{str(v)[:40]!r}")
                clean[key] = v if not isinstance(v, str) else v[:400]
            elif v in ("inf", "-inf"):
                clean[key] = math.inf if v == "inf" else -math.inf
            elif v is None or (isinstance(v, (int, float)) and not isinstance(v, bool)
                               and math.isfinite(v)):
                clean[key] = None if v is None else float(v)
            else:
                raise ConfigError(f"{where}.{key}", f"must be a number, \"inf\" or null, "
                                  f"got {str(v)[:40]!r}")
        if "status" not in clean:
            raise ConfigError(f"{where}.status", "missing")
        out.append(clean)
    return out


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
        :data:`PLANNER_VEHICLES`), ``seed``, ``start``/``goal`` (None: the map's; [x, z] or
        [x, y, z] m), ``runs``, ``angles_deg``.
    study : dict
        The design study's options: ``axes`` (x, y: two of :data:`STUDY_AXES`),
        ``values`` {axis: values}, ``metric`` (one of :func:`study_metrics`).
    """

    scenario: dict[str, Any] = field(default_factory=default_scenario)
    compare: bool = False
    signals: list[str] | None = None
    speed: float = 1.0
    planner: dict[str, Any] = field(default_factory=lambda: {
        "map": "thesis", "model": None, "seed": 0, "start": None, "goal": None, "runs": 2,
        "angles_deg": [0.0, 30.0, 60.0]})
    study: dict[str, Any] = field(default_factory=default_study)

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
        if self.controller in MPC_CONTROLLERS:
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
        for table in ("initial", "reference"):
            out += [f"{table}.{k} = {v!r}" for k, v in s.get(table, {}).items()
                    if k not in shown]
        return out

    def initial(self, state: str) -> float:
        """Initial value of an angle (deg) the slider shows: the scenario's, else hover."""
        return float(self.scenario.get("initial", {}).get(state, HOVER_ANGLE.get(state, 0.0)))

    def reference(self, state: str) -> float:
        """Set point of a position (m) the slider shows: the scenario's, else hover (0)."""
        return float(self.scenario.get("reference", {}).get(state, 0.0))

    def plotted_models(self) -> list[str]:
        """The vehicles the plots show: this one, and its comparison vehicle if on."""
        return [self.model, partner_model(self.model)] if self.compare else [self.model]

    def scenario_copy(self) -> dict[str, Any]:
        return copy.deepcopy(self.scenario)

    def partner_scenario(self) -> dict[str, Any]:
        """The same scenario and weights on the comparison vehicle
        (:func:`comparison_scenario`)."""
        return comparison_scenario(self.scenario)

    def study_grid(self) -> dict[str, list[float]]:
        """The design study's two axes (x first) with their values."""
        return {a: list(self.study["values"][a]) for a in self.study["axes"]}

    # -- writing (each returns a warning to show, or None) -----------------------------
    def set_model(self, model_name: str) -> str | None:
        if model_name not in models.NAMES:
            raise ConfigError("model", f"{model_name!r} is not one of {', '.join(models.NAMES)}")
        if model_name != self.model:
            self.study["metric"] = map_metric(self.study["metric"], self.model, model_name)
            self.scenario = transfer(self.scenario, model_name)
            self.reset_weights()  # weights mean something else on another vehicle
            body = BODY_ANGLE[model_name]
            if not self.scenario.get("initial"):
                self.scenario["initial"] = {body: 5.0}
            self.signals = None
        return None

    def set_choice(self, key: str, value: str) -> str | None:
        allowed = {"preset": models.PRESETS, "controller": CONTROLLERS}[key]
        if value not in allowed:
            raise ConfigError(key, f"{value!r} is not one of {', '.join(allowed)}")
        warning = None
        if key == "controller":
            if value not in MPC_CONTROLLERS:
                self.scenario.get("limits", {}).pop("tau_rate_max", None)
            family = (self.controller in MPC_CONTROLLERS, value in MPC_CONTROLLERS)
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
                               "defaults: the two controller families weigh differently "
                               "scaled variables")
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
        where the browser departs from them (:func:`gui_weights`)."""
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
        if key == "mpc.Nc":
            np_ = self.horizons()[0]
            if v > np_:
                v, warning = float(np_), f"mpc.Nc: must not exceed Np = {np_}; using {np_}"
        target = self.scenario.setdefault(table, {}) if table else self.scenario
        target[name] = int(v) if rng.integer else v
        if key == "mpc.Np" and self.horizons()[1] > v:
            self.scenario["mpc"]["Nc"] = int(v)
        return v, warning

    def set_limit(self, key: str, on: bool, value: Any, rng: FieldRange) -> str | None:
        """Switch a limit (``limits.tau_max``, ``limits.tau_rate_max``) on at ``value``
        (clipped to ``rng``) or off."""
        if not on:
            self.clear_value(key)
            return None
        return self.set_value(key, value, rng)[1]

    def set_speed(self, value: Any) -> str | None:
        """Playback speed factor, clipped to :data:`SPEED`."""
        self.speed, warning = check_number("speed", value, SPEED)
        return warning

    def set_planner(self, **values: Any) -> str | None:
        """Planner options as the planner controls send them: ``map`` (a shipped name,
        planar or 3-D), ``model`` (None: the map's default vehicle), ``seed``, ``runs``,
        ``start`` / ``goal`` (None: the map's; else [x, z] or [x, y, z] m, a free point of
        the map), ``angles_deg`` (the text box's text).

        A new map forgets a start and goal of the old one, and a vehicle that does not fly
        maps of its dimension (said in the returned warning).

        Raises
        ------
        ConfigError
            ``planner.<key>`` (``planner.start`` outside the bounds or in an obstacle,
            ``planner.model`` of the other dimension …); the settings are unchanged.
        """
        reject_unknown(values, PLANNER_KEYS, "planner.")
        p = dict(self.planner)
        warnings = []
        omap = shipped_map(values.get("map", p["map"]))  # a name, never a path
        if "map" in values and values["map"] != p["map"]:
            p["map"] = values["map"]
            for key in ("start", "goal"):
                if key not in values:
                    p[key] = None  # a point of the old map means nothing on this one
            if "model" not in values and p.get("model") is not None:
                try:
                    check_planner_model(p["model"], omap.dim, omap.name)
                except ConfigError:
                    warnings.append(f"planner.model: {p['model']} does not fly "
                                    f"{DIMENSION_LABEL[omap.dim]} maps; {p['map']} is flown "
                                    f"by {PLANNER_VEHICLES[omap.dim][0]}")
                    p["model"] = None
        for key, v in values.items():
            if key in ("seed", "runs"):
                v, warning = check_number(f"planner.{key}", v, SEED if key == "seed" else RUNS)
                warnings += [warning] if warning else []
                v = int(v)
            elif key == "angles_deg":
                v = parse_angles(v, ANGLE_LABEL[omap.dim])
            elif key == "model":
                v = check_planner_model(v, omap.dim, omap.name)
            elif key in ("start", "goal") and v is not None:
                v = check_point(v, key, omap)
            elif key == "map":
                continue
            p[key] = v
        self.planner = p
        return "; ".join(warnings) or None

    def set_study_axis(self, index: int, axis: Any) -> str | None:
        """The design study's x (``index`` 0) or y (1) axis; choosing the other axis's
        swaps the two (the axes always differ).

        Raises
        ------
        ConfigError
            ``study.axes`` for a name not in :data:`STUDY_AXES`.
        """
        axis = check_study_axis(axis)
        axes = list(self.study["axes"])
        if axes[1 - index] == axis:
            axes[1 - index] = axes[index]
        axes[index] = axis
        self.study = {**self.study, "axes": axes}
        return None

    def set_study_values(self, axis: Any, text: Any) -> str | None:
        """One axis's values from its text box (:func:`parse_study_values`).

        Raises
        ------
        ConfigError
            ``study.<axis>`` with the allowed range; the settings are unchanged.
        """
        axis = check_study_axis(axis)
        values = parse_study_values(text, axis)
        self.study = {**self.study, "values": {**self.study["values"], axis: values}}
        return None

    def set_study_metric(self, metric: Any) -> str | None:
        """The metric the heatmap shows (one of :func:`study_metrics` of this vehicle;
        any design-study metric for a vehicle without a partner, which cannot run one)."""
        allowed = study_metrics(self.model) or ALL_STUDY_METRICS
        self.study = {**self.study, "metric": check_study_metric(metric, allowed,
                                                                 self.model)}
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
        Scenario.from_dict(copy.deepcopy(data))  # raises ConfigError naming the field
        self.scenario = data
        self.signals = None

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
            out.compare, out.signals, out.speed = _check_view(data.get("view", {}), out.model)
            if "planner" in data:
                out.planner.update(check_planner(data["planner"], out.planner))
            if "study" in data:
                out.study.update(check_study(data["study"], out.study))
        return out


def _check_view(view: Any, model_name: str) -> tuple[bool, list[str] | None, float]:
    """(compare, signals, speed) of a file's ``view`` table, checked."""
    if not isinstance(view, Mapping):
        raise ConfigError("view", "must be an object with keys compare, signals, speed")
    reject_unknown(view, ("compare", "signals", "speed"), "view.")
    compare = view.get("compare", False)
    if not isinstance(compare, bool):
        raise ConfigError("view.compare", f"must be true or false, got {compare!r}")
    signals = view.get("signals")
    if signals is not None:
        names = set()
        for m in (model_name, partner_model(model_name)):
            names |= set(models.SPECS[m].state_names) | set(models.SPECS[m].input_names)
        if not isinstance(signals, list) or not all(isinstance(n, str) and n in names
                                                    for n in signals):
            raise ConfigError("view.signals", "must be a list of state/input names of "
                              f"{model_name} or its comparison vehicle, got {signals!r}"[:300])
        signals = list(dict.fromkeys(signals))
    speed = 1.0
    if "speed" in view:
        speed, warning = check_number("view.speed", view["speed"], SPEED)
        if warning:
            raise ConfigError("view.speed", f"must be in {SPEED.describe()}, got "
                              f"{view['speed']!r}")
    return compare, signals, speed
