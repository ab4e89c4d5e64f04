"""The **Disturbances & sensors** controls as scenario keys: a gust, turbulence, a noise level,
the estimator, the plant's mass mismatch and the reference (the step sliders or a shipped
trajectory). Their ranges, what each control writes, and what the controls show of a
scenario. Pure data and checks: the engine reads the keys (``[[disturbances]]``, ``[noise]``,
``[estimator]``, ``[plant_params]``, ``[reference]``; thesis-notes §16, R15–R17) exactly as
``workbench run`` does.

What each control writes (docs/gui.md, "Disturbances & sensors"):

* **gust** on: one ``[[disturbances]]`` entry ``{kind = "gust", axis, start, duration,
  magnitude}`` — the list's first gust, which the sliders edit; off removes it.
* **axis**: the gust's and the turbulence's axis (both move; a peak or RMS outside the new
  axis' range, force or torque, is clipped with a warning).
* **turbulence RMS** > 0: one entry ``{kind = "turbulence", axis, start = 0, duration = the
  run's, magnitude = RMS, correlation_time = 0.3 s, seed = 1}`` (the list's first turbulence;
  a file's correlation time and seed are kept); 0 removes it. An entry over the whole run
  (start 0, duration the run's) follows a change of the run's duration.
* **noise level** L > 0: ``[noise]`` σ = L × :data:`NOISE_UNIT` on every measured state
  (1 cm, 1 cm/s, 0.5°, 0.5°/s per unit of L; a file's seed kept); 0 removes the table.
* **estimator**: ``[estimator] kind`` = kalman | ekf; none removes the kind (and the table,
  when nothing else is in it: ``kind = "none"`` alone would sample the loop, R15).
* **mass mismatch** p %: ``[plant_params] M`` = M × (1 + p/100), M the design model's body
  mass (``[params] M`` or the preset's); 0 % removes it. The body only — a payload on the
  body, the appendage's ``m`` stays nominal — so that a comparison's two vehicles, whose
  bodies weigh the same, carry the same extra kilograms (the partner keeps ``M``, never the
  appendage's ``m``: :func:`workbench.engine.scenario.partner_of`).
* **reference** step: the step sliders' values at ``[reference] x, y, z``; a shipped
  trajectory's name: ``[reference] trajectory = "<name>"`` and the steps of the states it
  names removed (the engine refuses a state given twice); the other positions keep their
  steps. The browser flies shipped trajectories only: a path from a file is refused
  (:func:`check_loaded`), so no browser's string is ever opened as a file.

Anything else a file sets there (more events, turbulence beyond the run, a partial noise
table, ``measured``, other plant parameters) is kept, run and exported, and listed by
:func:`extras`.
"""

from __future__ import annotations

import copy
import functools
import math
from dataclasses import dataclass
from typing import Any, Mapping

import models
from models import ConfigError
from models.spec import FORCE_AXES

from ....engine import references
from ....engine.sensing import KINDS as ESTIMATORS
from .fields import FieldRange, check_number
from .vehicle import REFERENCE, position_states

__all__ = ["ESTIMATORS", "GUST_DEFAULTS", "NOISE_UNIT", "WorldControls", "controls",
           "extras", "updated"]

GUST_START = FieldRange(0.0, 60.0, "s")
GUST_DURATION = FieldRange(0.05, 5.0, "s")
FORCE_PEAK = FieldRange(-20.0, 20.0, "N")
TORQUE_PEAK = FieldRange(-1.0, 1.0, "N·m")
FORCE_RMS = FieldRange(0.0, 5.0, "N")
TORQUE_RMS = FieldRange(0.0, 0.5, "N·m")
NOISE_LEVEL = FieldRange(0.0, 10.0, "×")
MASS_MISMATCH = FieldRange(-50.0, 100.0, "%")

GUST_DEFAULTS = {"axis": "x", "start": 2.0, "magnitude": 2.0, "duration": 0.5}
"""What the gust sliders start at (a 2 N, 0.5 s gust along x at 2 s: the issue's example)."""
TURBULENCE_CORRELATION_S = 0.3
TURBULENCE_SEED = 1
NOISE_UNIT = {"position": 0.01, "velocity": 0.01, "angle": 0.5, "rate": 0.5}
"""σ per unit of the noise level, in the units of ``[noise]``: m, m/s, degrees, deg/s."""
STEP = "step"
"""The reference choice that flies the step sliders."""
CHOICES = ("gust", "axis", "start", "magnitude", "duration", "turbulence", "noise",
           "estimator", "mass", "reference", "steps")
"""The keys :func:`updated` takes (one per control; ``steps`` goes with ``reference``)."""


def reference_choices() -> tuple[str, ...]:
    """The reference dropdown: the step sliders or a shipped trajectory by name."""
    return (STEP, *references.shipped_trajectories())


def peak_range(axis: str) -> FieldRange:
    """The gust's peak range on ``axis``: N on a force axis, N·m on a torque axis."""
    return FORCE_PEAK if axis in FORCE_AXES else TORQUE_PEAK


def rms_range(axis: str) -> FieldRange:
    """The turbulence RMS range on ``axis``: N on a force axis, N·m on a torque axis."""
    return FORCE_RMS if axis in FORCE_AXES else TORQUE_RMS


def state_kind(model_name: str, state: str) -> str:
    """"position", "velocity", "angle" or "rate" (angular): which :data:`NOISE_UNIT` applies."""
    spec = models.SPECS[model_name]
    if state in spec.rate_states:
        return "rate"
    if state in spec.angle_states:
        return "angle"
    return "position" if state in ("x", "y", "z") else "velocity"


@functools.lru_cache(maxsize=None)
def trajectory_states(model_name: str, name: str) -> tuple[str, ...]:
    """The states of ``model_name`` a shipped trajectory names (its other columns are the
    other vehicles' and are skipped, engine/references.py)."""
    columns = references.read_trajectory(name)
    return tuple(n for n in models.SPECS[model_name].state_names if n in columns)


def moving_states(model_name: str, reference: Mapping[str, Any]) -> tuple[str, ...]:
    """States whose ``[reference]`` moves: a time table, or named by the (shipped)
    trajectory; their step sliders are off."""
    out = [n for n, v in reference.items() if isinstance(v, Mapping)]
    trajectory = reference.get(references.TRAJECTORY_KEY)
    if trajectory in references.shipped_trajectories():
        out += trajectory_states(model_name, trajectory)
    return tuple(n for n in models.SPECS[model_name].state_names if n in out)


# -- reading: what the controls show ---------------------------------------------------------
@dataclass(frozen=True)
class WorldControls:
    """What the folder's controls show of a scenario. ``axis`` None: neither event is on
    (the dropdown keeps its own value); ``noise_uniform`` False: the table is not one
    level's (:func:`extras` lists it)."""

    gust: bool
    axis: str | None
    start: float
    magnitude: float
    duration: float
    turbulence: float
    noise: float
    noise_uniform: bool
    estimator: str
    mass: float
    reference: str


def _first(events: list, kind: str) -> int | None:
    return next((i for i, e in enumerate(events)
                 if isinstance(e, Mapping) and e.get("kind") == kind), None)


def nominal_mass(scenario: Mapping[str, Any]) -> float:
    """The body mass M (kg) the controller is designed on: ``[params] M`` or the preset's."""
    model = scenario.get("model", "birotor_appendage")
    params = scenario.get("params", {})
    if "M" in params:
        return float(params["M"])
    return float(models.SPECS[model].default_params(scenario.get("preset", "thesis"))["M"])


def noise_table(model_name: str, level: float, measured: Any = None) -> dict[str, float]:
    """The σ the noise slider writes at ``level``: level × :data:`NOISE_UNIT` of each state's
    kind, on the measured states (``estimator.measured``; default every state)."""
    return {n: float(f"{level * NOISE_UNIT[state_kind(model_name, n)]:.6g}")
            for n in models.SPECS[model_name].state_names
            if not isinstance(measured, list) or n in measured}


def noise_level(model_name: str, noise: Mapping[str, Any], measured: Any = None
                ) -> tuple[float, bool]:
    """(level, uniform) of a ``[noise]`` table: the largest σ / :data:`NOISE_UNIT` over its
    states, and whether the table is what the slider writes at that level
    (:func:`noise_table`; an empty table: level 0)."""
    sigma = {n: v for n, v in noise.items() if n != "seed"}
    ratios = [float(v) / NOISE_UNIT[state_kind(model_name, n)] for n, v in sigma.items()
              if isinstance(v, (int, float)) and not isinstance(v, bool)]
    if not sigma:
        return 0.0, True
    level = max(ratios, default=0.0)
    ideal = noise_table(model_name, level, measured)
    return level, set(sigma) == set(ideal) and all(
        isinstance(v, (int, float)) and math.isclose(v, ideal[n], rel_tol=1e-5)
        for n, v in sigma.items())


def controls(scenario: Mapping[str, Any]) -> WorldControls:
    """What the folder shows of ``scenario``."""
    model = scenario.get("model", "birotor_appendage")
    events = scenario.get("disturbances", [])
    ig, it = _first(events, "gust"), _first(events, "turbulence")
    gust = events[ig] if ig is not None else {}
    turb = events[it] if it is not None else {}
    level, uniform = noise_level(model, scenario.get("noise", {}),
                                 scenario.get("estimator", {}).get("measured"))
    plant_m = scenario.get("plant_params", {}).get("M")
    mass = 0.0 if plant_m is None else round((float(plant_m) / nominal_mass(scenario) - 1.0)
                                             * 100.0, 6)
    trajectory = scenario.get("reference", {}).get(references.TRAJECTORY_KEY)
    return WorldControls(
        gust=ig is not None, axis=gust.get("axis", turb.get("axis")),
        start=float(gust.get("start", GUST_DEFAULTS["start"])),
        magnitude=float(gust.get("magnitude", GUST_DEFAULTS["magnitude"])),
        duration=float(gust.get("duration", GUST_DEFAULTS["duration"])),
        turbulence=float(turb.get("magnitude", 0.0)), noise=level, noise_uniform=uniform,
        estimator=scenario.get("estimator", {}).get("kind", "none"), mass=mass,
        reference=STEP if trajectory is None else str(trajectory))


def extras(scenario: Mapping[str, Any]) -> list[str]:
    """What a scenario sets here that no control shows (kept, run and exported as it is)."""
    model = scenario.get("model", "birotor_appendage")
    events = scenario.get("disturbances", [])
    ig, it = _first(events, "gust"), _first(events, "turbulence")
    out = [f"disturbances[{i}] = {e!r}" for i, e in enumerate(events) if i not in (ig, it)]
    if it is not None:
        turb = events[it]
        own = {"start": 0.0, "duration": float(scenario.get("duration", 10.0)),
               "correlation_time": TURBULENCE_CORRELATION_S, "seed": TURBULENCE_SEED}
        out += [f"disturbances[{it}].{k} = {turb[k]!r}" for k, v in own.items()
                if k in turb and turb[k] != v]
    noise = scenario.get("noise", {})
    if not noise_level(model, noise, scenario.get("estimator", {}).get("measured"))[1]:
        out.append(f"noise = {dict((k, v) for k, v in noise.items() if k != 'seed')!r}")
    if "seed" in noise:
        out.append(f"noise.seed = {noise['seed']!r}")
    out += [f"estimator.{k} = {v!r}" for k, v in scenario.get("estimator", {}).items()
            if k != "kind"]
    out += [f"plant_params.{k} = {v!r}" for k, v in scenario.get("plant_params", {}).items()
            if k != "M"]
    return out


# -- writing -----------------------------------------------------------------------------------
def check_loaded(scenario: Mapping[str, Any]) -> None:
    """What the browser refuses of a loaded scenario (a file, a preset) beyond the engine's
    checks: a trajectory that is not a shipped one's name (a path is ``workbench run``'s:
    the browser opens no file a client names)."""
    trajectory = scenario.get("reference", {})
    if isinstance(trajectory, Mapping) and references.TRAJECTORY_KEY in trajectory:
        value = trajectory[references.TRAJECTORY_KEY]
        shipped = references.shipped_trajectories()
        if value not in shipped:
            raise ConfigError(f"reference.{references.TRAJECTORY_KEY}",
                              f"the browser flies the shipped trajectories ({', '.join(shipped)})"
                              f", got {value!r:.60}; a CSV file is flown by workbench run")


def check_gust_value(key: str, value: Any, axis: str) -> tuple[float, str | None]:
    """One gust slider's value (``start``, ``magnitude``, ``duration``) clipped to its range
    on ``axis``, with the warning; ConfigError ``gust.<key>`` if it is not a number."""
    rng = {"start": GUST_START, "duration": GUST_DURATION}.get(key) or peak_range(axis)
    return check_number(f"gust.{key}", value, rng)


def updated(scenario: Mapping[str, Any], values: Mapping[str, Any]
            ) -> tuple[dict[str, Any], str | None]:
    """``scenario`` with the controls' ``values`` written (keys :data:`CHOICES`; the module
    doc says what each writes) and the warnings of clipped values, or ConfigError naming the
    control (``gust.axis``, ``turbulence.rms``, ``noise.level``, ``estimator.kind``, ``mass
    mismatch``, ``reference``) with ``scenario`` untouched (a copy is changed)."""
    unknown = sorted(set(values) - set(CHOICES))
    if unknown:
        raise ConfigError("world", f"unknown control {unknown[0]!r}; controls: "
                          f"{', '.join(CHOICES)}")
    out = copy.deepcopy(dict(scenario))
    model = out.get("model", "birotor_appendage")
    axes = models.SPECS[model].disturbance_axes
    warnings: list[str] = []

    def note(pair: tuple[float, str | None]) -> float:
        if pair[1]:
            warnings.append(pair[1])
        return pair[0]

    events = list(out.get("disturbances", []))
    axis = values.get("axis")
    if axis is not None:
        if not isinstance(axis, str) or axis not in axes:
            described = ", ".join(f"{a} ({'force' if a in FORCE_AXES else 'torque'})"
                                  for a in axes)
            raise ConfigError("gust.axis", f"unknown axis {axis!r:.40}; allowed: {described}")
        for kind, rng, what in (("gust", peak_range, "gust.magnitude"),
                                ("turbulence", rms_range, "turbulence.rms")):
            i = _first(events, kind)
            if i is not None:
                events[i] = {**events[i], "axis": axis}
                events[i]["magnitude"] = note(check_number(what, events[i]["magnitude"],
                                                           rng(axis)))
    axis = axis or controls(out).axis or GUST_DEFAULTS["axis"]

    ig = _first(events, "gust")
    if "gust" in values:
        on = values["gust"]
        if not isinstance(on, bool):
            raise ConfigError("gust", f"must be true or false, got {on!r:.40}")
        if on and ig is None:
            events.append({"kind": "gust", "axis": axis,
                           **{k: GUST_DEFAULTS[k] for k in ("start", "duration", "magnitude")}})
            ig = len(events) - 1
        elif not on and ig is not None:
            del events[ig]
            ig = None
    for key in ("start", "duration", "magnitude"):
        if key in values:
            v = note(check_gust_value(key, values[key], axis))
            if ig is not None:
                events[ig] = {**events[ig], key: v}

    if "turbulence" in values:
        rms = note(check_number("turbulence.rms", values["turbulence"], rms_range(axis)))
        it = _first(events, "turbulence")
        if rms == 0 and it is not None:
            del events[it]
        elif rms > 0 and it is None:
            events.append({"kind": "turbulence", "axis": axis, "start": 0.0,
                           "duration": float(out.get("duration", 10.0)), "magnitude": rms,
                           "correlation_time": TURBULENCE_CORRELATION_S,
                           "seed": TURBULENCE_SEED})
        elif rms > 0:
            events[it] = {**events[it], "magnitude": rms}
    if events:
        out["disturbances"] = events
    else:
        out.pop("disturbances", None)

    if "noise" in values:
        level = note(check_number("noise.level", values["noise"], NOISE_LEVEL))
        _write_noise(out, model, level)
    if "estimator" in values:
        kind = values["estimator"]
        if kind not in ESTIMATORS:
            raise ConfigError("estimator.kind", f"unknown estimator {kind!r:.40}; allowed: "
                              f"{', '.join(ESTIMATORS)}")
        table = {k: v for k, v in out.get("estimator", {}).items() if k != "kind"}
        if kind != "none":
            table["kind"] = kind
        _set_table(out, "estimator", table)
    if "mass" in values:
        pct = note(check_number("mass mismatch", values["mass"], MASS_MISMATCH))
        table = {k: v for k, v in out.get("plant_params", {}).items() if k != "M"}
        if pct != 0:
            table["M"] = float(f"{nominal_mass(out) * (1.0 + pct / 100.0):.6g}")
        _set_table(out, "plant_params", table)
    if "reference" in values:
        out["reference"] = _reference(out, model, values["reference"], values.get("steps", {}),
                                      warnings)
        _set_table(out, "reference", out["reference"])
    return out, "; ".join(warnings) or None


def follow_duration(scenario: dict[str, Any], old: float) -> None:
    """A new run duration carries the turbulence that spanned the old run (start 0,
    duration ``old``) along: it still spans the run."""
    new = float(scenario.get("duration", 10.0))
    for e in scenario.get("disturbances", []):
        if (isinstance(e, dict) and e.get("kind") == "turbulence" and e.get("start") == 0
                and e.get("duration") == old):
            e["duration"] = new


def check_step(scenario: Mapping[str, Any], state: str) -> None:
    """Refuse a step slider's value for a state whose reference moves (the engine would
    refuse the state given twice): ConfigError ``reference.<state>``."""
    model = scenario.get("model", "birotor_appendage")
    reference = scenario.get("reference", {})
    if state in moving_states(model, reference):
        what = (f"the trajectory {reference[references.TRAJECTORY_KEY]!r}"
                if not isinstance(reference.get(state), Mapping) else "its time table")
        raise ConfigError(f"reference.{state}", f"follows {what}: choose reference = step "
                          "(Disturbances & sensors) to set a step")


def _write_noise(out: dict[str, Any], model: str, level: float) -> None:
    noise = out.get("noise", {})
    if level == 0:
        out.pop("noise", None)
        return
    table: dict[str, Any] = noise_table(model, level, out.get("estimator", {}).get("measured"))
    if "seed" in noise:
        table["seed"] = noise["seed"]
    out["noise"] = table


def _reference(out: Mapping[str, Any], model: str, choice: Any, steps: Any,
               warnings: list[str]) -> dict[str, Any]:
    choices = reference_choices()
    if choice not in choices:
        raise ConfigError("reference", f"unknown reference {choice!r:.40}; allowed: "
                          f"{', '.join(choices)}")
    if not isinstance(steps, Mapping):
        raise ConfigError("reference", f"steps must be a table by state name, got {steps!r:.40}")
    table = {k: v for k, v in out.get("reference", {}).items()
             if k != references.TRAJECTORY_KEY}
    named = () if choice == STEP else trajectory_states(model, choice)
    for n in named:
        table.pop(n, None)
    if choice != STEP:
        table[references.TRAJECTORY_KEY] = choice
    for n in position_states(model):
        if n in steps and n not in named and not isinstance(table.get(n), Mapping):
            v, warning = check_number(f"reference.{n}", steps[n], REFERENCE)
            if warning:
                warnings.append(warning)
            if v != 0 or n in table:
                table[n] = v
    return table


def _set_table(out: dict[str, Any], key: str, table: Mapping[str, Any]) -> None:
    if table:
        out[key] = dict(table)
    else:
        out.pop(key, None)
