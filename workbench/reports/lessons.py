"""Guided lessons: what to change, step by step, and what to look at (issue 20.3).

A lesson is data, ``static/lessons/NAME.toml`` (or any file of that form)::

    title = "LQR weights: what Q and R do"
    description = "One sentence: what the class will see."   # optional, Markdown

    [[steps]]
    heading = "The thesis' weights"
    text = \"\"\"What to change and what to look for (Markdown: paragraphs, *emphasis*,
    `code`, lists, [links](https://…)).\"\"\"
    run = "vehicle"         # what the step computes (default "vehicle"), see below
    [steps.settings]        # applied on top of the previous step's settings
    model = "birotor_appendage"
    initial = { theta1 = 5 }
    reference = { x = 1 }
    weights = { Q = [1, 1, 1, 0, 1, 1, 1, 0], R = [1, 1, 0.01] }
    compare = false         # also fly the comparison vehicle (conventional ↔ appendage)
    [steps.settings.planner]
    map = "thesis"          # the planner's options: map, model, seed, start, goal,
                            # runs, angles_deg (as the browser's Planner controls)
    [steps.look_at]
    text = "What to look at, in a sentence (Markdown)."
    signals = ["x", "theta1", "F1"]   # optional: the states/inputs to plot, by name

``settings`` holds scenario keys exactly as a scenario file has them (model, preset,
controller, duration, plant, sample_time, output_dt, weights, initial, reference, limits,
params, mpc, lqr, disturbances, noise, estimator, plant_params, name, description:
:mod:`workbench.engine.scenario`), ``compare`` and the ``planner`` table. **A step's
settings apply on top of the previous step's**: the first step starts from the engine's
defaults (:class:`~workbench.engine.scenario.Scenario`: birotor_appendage, thesis, LQR, 10 s
from hover, still air, exact sensors), compare off and :data:`PLANNER_DEFAULTS`; a value
replaces the one before, a table (:data:`SCENARIO_TABLES`: ``weights``, ``initial``,
``reference``, ``limits``, ``params``, ``mpc``, ``lqr``, ``noise``, ``estimator``,
``plant_params``; and ``planner``) merges key by key — so a lesson can change one thing at a
time. A reference merges by state: a state's time table ``{t = [...], value = [...]}``
replaces that state's reference as a whole. ``disturbances`` is a list of events
(``[[steps.settings.disturbances]]``): a step that gives it replaces the whole list
(``disturbances = []`` calms the air again). As in the browser, three changes carry more
with them:

* a new ``model`` carries the settings so far over to that vehicle by name
  (:func:`~workbench.engine.scenario.transfer`) before the step's own apply;
* a change between the LQR family (lqr, clqr) and the MPC family drops the weights ``Q``
  and ``R`` of the steps before (each family has the thesis' weights tuned for its own cost) unless
  the step gives its own;
* a new ``planner.map`` forgets the start and goal of the map before, and a vehicle that
  does not fly maps of its dimension (the new map's own flies it).

A key cannot be removed (TOML has no null): set it back instead (``tau_max = 5``).

``run`` is what a step computes: ``"vehicle"`` (the closed-loop run of the scenario, and
the comparison vehicle's when ``compare`` is on), ``"graph"`` (the planner's cover and
Dijkstra path on its map), ``"fly"`` (plan and fly it with A-MPC), ``"montecarlo"``
(``runs`` noisy flights per initial angle of ``angles_deg``) or ``"none"`` (text only). It
is the step's own, not carried on.

Every step is checked before anything runs: its keys, its text, and its accumulated
settings by the engine's own checks (:meth:`Scenario.from_dict`, the planner's map, vehicle
and points). A bad one is one :class:`~models.ConfigError` naming the step and the field,
``lessons.NAME.steps[2].settings.weights.Q: needs 8 numbers …`` (steps counted from 0, as
the file's array).

For a browser: :func:`list_lessons` (name and title), :func:`load_lesson`, then for step
``i`` of ``lesson.steps``: ``heading``, ``text`` (Markdown), ``look_at`` and
:meth:`Step.document` — the step's whole settings as a session document (``scenario``,
``view``, ``planner``) to apply as one change.
"""

from __future__ import annotations

import copy
import tomllib
from dataclasses import dataclass, fields
from pathlib import Path
from typing import Any, Mapping

import models
import static
from models import ConfigError
from models.errors import did_you_mean, reject_unknown, whole_number

from ..engine import planning
from ..engine.defaults import MPC_MODES
from ..engine.scenario import (Scenario, partner_model, read_file, shipped_file, shipped_names,
                               transfer)

LESSON_DIR = static.folder("lessons")
"""Folder of the shipped lessons (``static/lessons/*.toml``), through the package."""

LESSON_KEYS = ("title", "description", "steps")
STEP_KEYS = ("heading", "text", "run", "settings", "look_at")
LOOK_AT_KEYS = ("text", "signals")
VIEW_KEYS = ("compare", "planner")
"""Settings keys beyond a scenario's: what the browser adds."""
SETTINGS_KEYS = tuple(f.name for f in fields(Scenario)) + VIEW_KEYS
"""The keys of a step's ``settings``: a scenario file's and :data:`VIEW_KEYS`."""
SCENARIO_TABLES = ("weights", "initial", "reference", "limits", "params", "mpc", "lqr",
                   "noise", "estimator", "plant_params")
"""Scenario tables a step merges key by key into the settings before it."""
SCENARIO_LISTS = ("disturbances",)
"""Scenario lists a step replaces as a whole."""
RUNS = ("vehicle", "graph", "fly", "montecarlo", "none")
"""What a step computes (``run``); the planner's three are the browser's planner jobs."""
PLANNER_RUNS = ("graph", "fly", "montecarlo")
PLANNER_KEYS = ("map", "model", "seed", "start", "goal", "runs", "angles_deg")
PLANNER_DEFAULTS: dict[str, Any] = {"map": "thesis", "model": None, "seed": 0, "start": None,
                                    "goal": None, "runs": 2, "angles_deg": [0.0, 30.0, 60.0]}
"""The planner options a lesson starts from (the browser's): the map's own vehicle, start
and goal (None), 2 Monte Carlo runs per angle."""
MAX_SEED = 10_000
MAX_RUNS = 1000
MAX_ANGLES = 20
ANGLE_RANGE = (-80.0, 80.0)
"""deg: the Monte Carlo initial body angles a lesson may ask for (the browser's range)."""
MAX_STEPS = 50
MAX_TEXT_CHARS = 4000
"""A step's text is short: a few paragraphs a student reads beside the plots."""


@dataclass(frozen=True)
class LookAt:
    """What to look at in a step: a sentence (Markdown) and the signals to plot (state and
    input names; empty: the default plots — positions, angles and inputs)."""

    text: str
    signals: tuple[str, ...] = ()


@dataclass(frozen=True)
class Step:
    """One step of a lesson, its settings accumulated over the steps before it.

    Attributes
    ----------
    index : int
        0-based, as in the file's ``steps`` array (and the error messages).
    heading, text : str
        Its heading and its text (Markdown).
    run : str
        What it computes, one of :data:`RUNS`.
    changes : dict
        The settings as the step writes them (what it changes).
    scenario : dict
        The whole scenario after this step (plain data, as written; checked by
        :meth:`Scenario.from_dict`).
    compare : bool
        Fly the comparison vehicle too.
    planner : dict
        The planner's options after this step (every key of :data:`PLANNER_KEYS`).
    look_at : LookAt
    """

    index: int
    heading: str
    text: str
    run: str
    changes: dict[str, Any]
    scenario: dict[str, Any]
    compare: bool
    planner: dict[str, Any]
    look_at: LookAt

    @property
    def number(self) -> int:
        """1-based, as a handout counts."""
        return self.index + 1

    def document(self) -> dict[str, Any]:
        """The step's whole settings as a session document (the browser's
        ``Settings.to_dict`` layout): ``scenario``, ``view`` (``compare``; ``signals``: the
        response plots' states and inputs of a ``vehicle`` step, None for the default
        plots — a flight's signals are its vehicle's, in :attr:`look_at`) and ``planner``.
        A copy: change it freely."""
        signals = list(self.look_at.signals) if self.run == "vehicle" else []
        return {"scenario": copy.deepcopy(self.scenario),
                "view": {"compare": self.compare, "signals": signals or None},
                "planner": copy.deepcopy(self.planner)}

    def comparison_scenario(self) -> dict[str, Any] | None:
        """The comparison vehicle's scenario when ``compare`` is on (the browser's rule: an
        appendage vehicle's conventional partner exactly as a design study flies it,
        :func:`~workbench.engine.scenario.partner_of`; a conventional vehicle's appendage
        counterpart by :func:`~workbench.engine.scenario.transfer`), else None."""
        if not self.compare:
            return None
        return comparison_scenario(self.scenario)

    def planner_model(self) -> str:
        """The vehicle that flies the planner's map: the chosen one or the map's default."""
        omap = self.planner_map()
        return planning.vehicles_for(omap, self.planner["model"])[1]

    def planner_map(self) -> Any:
        """The planner's map with the chosen start and goal."""
        return _planner_map(self.planner)


@dataclass(frozen=True)
class Lesson:
    """A lesson read and checked: :func:`load_lesson`."""

    name: str
    title: str
    description: str
    steps: tuple[Step, ...]
    source: Path | None = None


def comparison_scenario(scenario: Mapping[str, Any]) -> dict[str, Any]:
    """The comparison vehicle's scenario ("compare vehicles") of ``scenario``."""
    from ..engine.scenario import partner_of

    model = scenario.get("model", "birotor_appendage")
    if model in models.CONVENTIONAL_OF:
        return partner_of(scenario)
    return transfer(scenario, partner_model(model))


# -- finding and reading ---------------------------------------------------------------------
def shipped_lessons() -> tuple[str, ...]:
    """Names of the shipped lessons (``static/lessons/<name>.toml``), sorted.

    Raises
    ------
    ConfigError
        ``lesson`` when there are none: the installation lacks its data.
    """
    return shipped_names(LESSON_DIR, "lesson", "lessons")


def lesson_path(name_or_path: str | Path) -> Path:
    """A lesson file: an existing path, or a shipped lesson by name (``lqr_weights``).

    Raises
    ------
    ConfigError
        ``lesson`` when it is neither, listing the shipped names.
    """
    return shipped_file(name_or_path, LESSON_DIR, "lesson", "lesson")


def list_lessons() -> list[tuple[str, str]]:
    """(name, title) of every shipped lesson, by name: what a Lessons menu lists.

    Raises
    ------
    ConfigError
        Naming the lesson and field of a shipped lesson that does not load.
    """
    return [(name, load_lesson(name).title) for name in shipped_lessons()]


def load_lesson(name_or_path: str | Path) -> Lesson:
    """Read a lesson by shipped name or path and check every step (:func:`lesson_from_dict`).

    Raises
    ------
    ConfigError
        ``lesson`` for a missing file; ``lessons.NAME[.steps[i].field…]`` for bad content.
    """
    path = lesson_path(name_or_path)
    name = path.stem
    text = read_file(path, "lesson")
    try:
        data = tomllib.loads(text)
    except (ValueError, RecursionError) as exc:  # TOMLDecodeError, a 5000-digit integer
        raise ConfigError(f"lessons.{name}", f"{path} is not valid TOML: {exc}") from None
    return lesson_from_dict(data, name, source=path)


def lesson_from_dict(data: Any, name: str, *, source: Path | None = None) -> Lesson:
    """Check a lesson's plain data and accumulate its steps' settings.

    Raises
    ------
    ConfigError
        The first bad field, named ``lessons.<name>.<field>``, e.g.
        ``lessons.lqr_weights.steps[2].settings.weights.Q``.
    """
    where = f"lessons.{name}"
    if not isinstance(data, Mapping):
        raise ConfigError(where, "must be a table with keys " + ", ".join(LESSON_KEYS))
    reject_unknown(data, LESSON_KEYS, f"{where}.")
    title = _text(data, "title", where, required=True, limit=200)
    description = _text(data, "description", where, limit=MAX_TEXT_CHARS)
    raw_steps = data.get("steps")
    if not isinstance(raw_steps, list) or not raw_steps:
        raise ConfigError(f"{where}.steps", "needs at least one [[steps]] table")
    if len(raw_steps) > MAX_STEPS:
        raise ConfigError(f"{where}.steps", f"{len(raw_steps)} steps; at most {MAX_STEPS}")
    scenario: dict[str, Any] = {}
    compare = False
    planner_options = copy.deepcopy(PLANNER_DEFAULTS)
    steps = []
    for i, raw in enumerate(raw_steps):
        step = _step(raw, i, f"{where}.steps[{i}]", scenario, compare, planner_options)
        steps.append(step)
        scenario, compare, planner_options = step.scenario, step.compare, step.planner
    return Lesson(name, title, description, tuple(steps), source)


# -- one step ----------------------------------------------------------------------------------
def _step(raw: Any, index: int, where: str, scenario: dict[str, Any], compare: bool,
          planner_options: dict[str, Any]) -> Step:
    if not isinstance(raw, Mapping):
        raise ConfigError(where, "must be a table with keys " + ", ".join(STEP_KEYS))
    reject_unknown(raw, STEP_KEYS, f"{where}.")
    heading = _text(raw, "heading", where, required=True, limit=200)
    text = _text(raw, "text", where, required=True, limit=MAX_TEXT_CHARS)
    run = raw.get("run", "vehicle")
    if run not in RUNS:
        raise ConfigError(f"{where}.run", f"{str(run)[:60]!r} is not one of {', '.join(RUNS)}"
                          f"{did_you_mean(run, RUNS)}")
    changes = raw.get("settings", {})
    if not isinstance(changes, Mapping):
        raise ConfigError(f"{where}.settings", "must be a table of settings")
    changes = copy.deepcopy(dict(changes))
    fld = f"{where}.settings"
    try:
        scenario, compare, planner_options = apply_settings(scenario, compare,
                                                            planner_options, changes)
        Scenario.from_dict(copy.deepcopy(scenario))  # the engine's own checks
        if compare:
            Scenario.from_dict(comparison_scenario(scenario))
    except ConfigError as exc:
        raise ConfigError(f"{fld}.{exc.field}", exc.message) from None
    look_at = _look_at(raw.get("look_at"), f"{where}.look_at", run, scenario, compare,
                       planner_options)
    return Step(index, heading, text, run, changes, scenario, compare, planner_options,
                look_at)


def apply_settings(scenario: Mapping[str, Any], compare: bool,
                   planner_options: Mapping[str, Any], changes: Mapping[str, Any]
                   ) -> tuple[dict[str, Any], bool, dict[str, Any]]:
    """The settings after a step: ``changes`` on top of (scenario, compare, planner) by the
    rules of this module's docstring. Checks the keys and the planner options; the scenario
    is checked by the caller (:meth:`Scenario.from_dict`).

    Raises
    ------
    ConfigError
        Naming the field within the step's settings (``compare``, ``planner.map`` …).
    """
    reject_unknown(changes, SETTINGS_KEYS, "")
    out = copy.deepcopy(dict(scenario))
    changes = copy.deepcopy(dict(changes))
    if "compare" in changes:
        compare = changes.pop("compare")
        if not isinstance(compare, bool):
            raise ConfigError("compare", f"must be true or false, got {compare!r}")
    planner_options = check_planner(changes.pop("planner", {}), planner_options)
    for table in SCENARIO_TABLES:
        if table in changes and not isinstance(changes[table], Mapping):
            raise ConfigError(table, "must be a table")
    for key in SCENARIO_LISTS:
        if key in changes and not isinstance(changes[key], list):
            raise ConfigError(key, "must be a list of events ([[steps.settings."
                              f"{key}]] tables), replaced as a whole")
    if "model" in changes and changes["model"] != out.get("model", "birotor_appendage"):
        if changes["model"] not in models.NAMES:
            raise ConfigError("model", f"{str(changes['model'])[:60]!r} is not one of "
                              f"{', '.join(models.NAMES)}")
        out = transfer(out, changes["model"])
    old_family = out.get("controller", "lqr") in MPC_MODES
    new_family = changes.get("controller", out.get("controller", "lqr")) in MPC_MODES
    if old_family != new_family:
        weights = out.get("weights", {})
        for key in ("Q", "R"):
            weights.pop(key, None)
        if not weights:
            out.pop("weights", None)
    for key, value in changes.items():
        if key in SCENARIO_TABLES:
            out[key] = {**out.get(key, {}), **value}
        else:
            out[key] = value
    return out, compare, planner_options


def check_planner(changes: Any, current: Mapping[str, Any]) -> dict[str, Any]:
    """The planner options after ``changes`` (a step's ``planner`` table), checked: ``map``
    a shipped map (planar or 3-D), ``model`` a vehicle that flies maps of its dimension
    (:func:`~workbench.engine.planning.vehicles_for`), ``seed`` and ``runs`` whole numbers,
    ``start`` / ``goal`` free points of the map, ``angles_deg`` 1 to :data:`MAX_ANGLES`
    angles in :data:`ANGLE_RANGE`. A new map forgets the old start and goal, and a vehicle
    of the other dimension.

    Raises
    ------
    ConfigError
        ``planner.<key>``.
    """
    if not isinstance(changes, Mapping):
        raise ConfigError("planner", "must be a table with keys " + ", ".join(PLANNER_KEYS))
    reject_unknown(changes, PLANNER_KEYS, "planner.")
    out = {**copy.deepcopy(dict(current)), **copy.deepcopy(dict(changes))}
    from planner.maps import load_shipped_map

    omap = load_shipped_map(out["map"], dimension=None, field="planner.map")
    if out["map"] != current["map"]:
        for key in ("start", "goal"):
            if key not in changes:
                out[key] = None
        if "model" not in changes and out["model"] not in (None, *planning.VEHICLES[
                omap.dim].models):
            out["model"] = None
    if out["model"] is not None:
        try:
            planning.vehicles_for(omap, out["model"])
        except ConfigError as exc:
            raise ConfigError("planner.model", exc.message) from None
    whole_number("planner.seed", out["seed"], 0, MAX_SEED)
    whole_number("planner.runs", out["runs"], 1, MAX_RUNS)
    _planner_map(out)
    angles = out["angles_deg"]
    lo, hi = ANGLE_RANGE
    if (not isinstance(angles, list) or not 1 <= len(angles) <= MAX_ANGLES
            or any(isinstance(a, bool) or not isinstance(a, (int, float)) or not lo <= a <= hi
                   for a in angles)):
        raise ConfigError("planner.angles_deg", f"must be a list of 1 to {MAX_ANGLES} angles "
                          f"in [{lo:g}, {hi:g}] deg, got {str(angles)[:80]}")
    out["angles_deg"] = [float(a) for a in angles]
    return out


def _planner_map(options: Mapping[str, Any]) -> Any:
    """The shipped map of ``options`` with its chosen start and goal (checked: the map's
    dimension, inside its bounds, outside every obstacle)."""
    from planner.maps import load_shipped_map

    omap = load_shipped_map(options["map"], dimension=None, field="planner.map")
    points = {}
    for key in ("start", "goal"):
        value = options[key]
        if value is None:
            continue
        if (not isinstance(value, list) or len(value) != omap.dim
                or any(isinstance(v, bool) or not isinstance(v, (int, float)) for v in value)):
            raise ConfigError(f"planner.{key}", f"must be [{', '.join(omap.axes)}] in m on the "
                              f"map {omap.name!r}, got {str(value)[:80]}")
        points[key] = tuple(float(v) for v in value)
    try:
        return omap.with_points(**points) if points else omap
    except ConfigError as exc:
        raise ConfigError(f"planner.{exc.field}", exc.message) from None


def _look_at(raw: Any, where: str, run: str, scenario: Mapping[str, Any], compare: bool,
             planner_options: Mapping[str, Any]) -> LookAt:
    if not isinstance(raw, Mapping):
        raise ConfigError(where, "missing: a table with text (what to look at) and optional "
                          "signals")
    reject_unknown(raw, LOOK_AT_KEYS, f"{where}.")
    text = _text(raw, "text", where, required=True, limit=MAX_TEXT_CHARS)
    signals = raw.get("signals", [])
    if not isinstance(signals, list) or not all(isinstance(s, str) for s in signals):
        raise ConfigError(f"{where}.signals", f"must be a list of state/input names, got "
                          f"{str(signals)[:80]}")
    if signals and run not in ("vehicle", "fly"):
        raise ConfigError(f"{where}.signals", f'a "{run}" step plots no signals over time '
                          '(only "vehicle" and "fly" steps do)')
    if run == "fly":
        omap = _planner_map(planner_options)
        vehicles = [planning.vehicles_for(omap, planner_options["model"])[1]]
    else:
        vehicles = [scenario.get("model", "birotor_appendage")]
        if compare:
            vehicles.append(partner_model(vehicles[0]))
    names: list[str] = []
    for v in vehicles:
        spec = models.SPECS[v]
        names += [n for n in spec.state_names + spec.input_names if n not in names]
    for s in signals:
        if s not in names:
            raise ConfigError(f"{where}.signals", f"{s[:40]!r} is not a state or input of "
                              f"{' or '.join(vehicles)}{did_you_mean(s, names)}; names: "
                              f"{', '.join(names)}")
    return LookAt(text, tuple(dict.fromkeys(signals)))


def _text(data: Mapping[str, Any], key: str, where: str, *, required: bool = False,
          limit: int) -> str:
    value = data.get(key, "")
    if not isinstance(value, str):
        raise ConfigError(f"{where}.{key}", f"must be a string, got {str(value)[:40]!r}")
    value = value.strip()
    if required and not value:
        raise ConfigError(f"{where}.{key}", "missing: give a short text")
    if len(value) > limit:
        raise ConfigError(f"{where}.{key}", f"{len(value)} characters; at most {limit}")
    return value
