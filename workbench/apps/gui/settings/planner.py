"""The planner's options (``Settings.planner``): a shipped map, the vehicle that flies it, the
graph's seed, start and goal, the Monte Carlo batch; their checks, with messages named
``planner.<key>``, and the change the planner controls make (:func:`updated`)."""

from __future__ import annotations

from typing import Any, Mapping

import models
from models import ConfigError
from models.errors import did_you_mean, reject_unknown, whole_number

from .fields import FieldRange, check_number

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

SEED = FieldRange(0, 10_000, integer=True)
RUNS = FieldRange(1, 1000, integer=True)
MC_ANGLE = FieldRange(-80.0, 80.0, "deg")
MAX_MC_ANGLES = 20
PLANNER_KEYS = ("map", "model", "seed", "start", "goal", "runs", "angles_deg")


def default_planner() -> dict[str, Any]:
    """A new browser's planner: the thesis' map, its vehicle, seed 0, the map's start and
    goal, two Monte Carlo runs per angle at 0°, 30° and 60°."""
    return {"map": "thesis", "model": None, "seed": 0, "start": None, "goal": None, "runs": 2,
            "angles_deg": [0.0, 30.0, 60.0]}


def shipped_map(name: Any) -> Any:
    """The shipped map a browser chose, planar or 3-D, by its name only (never a path): the
    planner's :func:`planner.maps.load_shipped_map`, its errors named ``planner.map``."""
    from planner.maps import load_shipped_map

    return load_shipped_map(name, dimension=None, field="planner.map")


def check_map_name(name: Any) -> str:
    """``name`` if it is a shipped map (:func:`shipped_map`), else ConfigError."""
    shipped_map(name)
    return name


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


def updated(current: Mapping[str, Any], values: Mapping[str, Any]
            ) -> tuple[dict[str, Any], str | None]:
    """The planner options ``current`` changed as the planner controls send ``values``
    (:meth:`~workbench.apps.gui.settings.Settings.set_planner`), and the warning to show.

    A new map forgets a start and goal of the old one, and a vehicle that does not fly
    maps of its dimension (said in the warning).

    Raises
    ------
    ConfigError
        ``planner.<key>`` (``planner.start`` outside the bounds or in an obstacle,
        ``planner.model`` of the other dimension …).
    """
    reject_unknown(values, PLANNER_KEYS, "planner.")
    p = dict(current)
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
    return p, "; ".join(warnings) or None
