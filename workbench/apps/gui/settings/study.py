"""The design study's options (``Settings.study``): two axes, their values and the metric the
heatmap shows; their checks, with messages named ``study.<axis>``, the changes the study
controls make, and the :class:`workbench.batch.study.Study` they describe."""

from __future__ import annotations

import copy
import math
from typing import Any, Mapping

import models
from models import ConfigError
from models.errors import did_you_mean, reject_unknown

from ....batch import study
from .fields import FieldRange
from .vehicle import BODY_ANGLE, TAU_MAX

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
    # The initial-angle sliders' range of the body pitch (:func:`~.vehicle.angle_range`).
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


def axis_label(axis: str, value: float) -> str:
    """``appendage mass = 0.25 kg``."""
    return f"{axis} = {value_text(value)} {study_unit(axis)}"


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


def check_study_metric(metric: Any, allowed: tuple[str, ...], model_name: str = "") -> str:
    """``metric`` if it is in ``allowed``, else ConfigError ``study.metric``."""
    if not isinstance(metric, str) or metric not in allowed:
        of = f" of {model_name}" if model_name else ""
        raise ConfigError("study.metric", f"{str(metric)[:60]!r} is not a design-study "
                          f"metric{of}{did_you_mean(str(metric), allowed)}; metrics: "
                          f"{', '.join(allowed)}")
    return metric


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


# -- the changes the study controls make (each returns new options) --------------------------
def with_axis(options: Mapping[str, Any], index: int, axis: Any) -> dict[str, Any]:
    """``options`` with the x (``index`` 0) or y (1) axis ``axis``; choosing the other
    axis's swaps the two (the axes always differ).

    Raises
    ------
    ConfigError
        ``study.axes`` for a name not in :data:`STUDY_AXES`.
    """
    axis = check_study_axis(axis)
    axes = list(options["axes"])
    if axes[1 - index] == axis:
        axes[1 - index] = axes[index]
    axes[index] = axis
    return {**options, "axes": axes}


def with_values(options: Mapping[str, Any], axis: Any, text: Any) -> dict[str, Any]:
    """``options`` with one axis's values from its text box (:func:`parse_study_values`).

    Raises
    ------
    ConfigError
        ``study.<axis>`` with the allowed range.
    """
    axis = check_study_axis(axis)
    values = parse_study_values(text, axis)
    return {**options, "values": {**options["values"], axis: values}}


def with_metric(options: Mapping[str, Any], metric: Any, model_name: str) -> dict[str, Any]:
    """``options`` with the metric the heatmap shows: one of :func:`study_metrics` of
    ``model_name``; any design-study metric for a vehicle without a partner, which cannot
    run one."""
    allowed = study_metrics(model_name) or ALL_STUDY_METRICS
    return {**options, "metric": check_study_metric(metric, allowed, model_name)}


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
