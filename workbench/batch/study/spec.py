"""The study file: a base scenario, a grid of dotted scenario keys, the study's options — read,
and every grid point's scenario (and its partner's) checked before anything runs.

A study file (TOML; ``workbench sweep STUDY.toml --out DIR``)::

    [base]                  # a scenario, exactly as `workbench run` reads it
    model = "birotor_appendage"
    controller = "lqr"
    [base.initial]
    theta1 = 5.0

    [[base.disturbances]]   # a list of events: a grid key names one by its index
    kind = "gust"
    axis = "x"
    start = 1.0
    duration = 0.5
    magnitude = 2.0

    [grid]                  # dotted scenario keys → values; every combination is run
    "params.m" = [0.25, 0.5, 0.75]
    "initial.theta1" = [5.0, 15.0, 30.0]
    "preset" = ["thesis", "consistent"]
    "disturbances[0].magnitude" = [1.0, 3.0]   # a field of one element of a list

    [study]
    partner = true          # also fly the conventional partner with the same settings
    axes = ["params.m", "initial.theta1"]   # heatmap axes (default: the first two keys
                                            # with more than one value)
    metrics = ["x.settling_time", "summary.thrust_effort"]   # heatmaps of the report

A grid key is a path into the base scenario: names of table entries joined by dots, and an
index in brackets for an element of a list (``disturbances[0].magnitude``; the base must
hold that element: an index past the list's end, an index on a table or a name on a list is
refused, naming the key).
"""

from __future__ import annotations

import copy
import itertools
import json
import re
import tomllib
from dataclasses import dataclass, field, fields
from importlib.resources import files
from pathlib import Path
from typing import Any, Mapping, Sequence

import models
from models import ConfigError
from models.errors import did_you_mean, reject_unknown

from ...engine.metrics import WORLD_SUMMARY
from ...engine.scenario import Scenario, partner_of, read_file
from .benefit import BENEFIT_STEP, BENEFIT_SUMMARY, shared_states

STUDY_DIR = Path(str(files("static").joinpath("studies")))
"""Folder of the shipped studies (``static/studies/*.toml``), through the package."""
STUDY_KEYS = ("base", "grid", "study")
STUDY_OPTIONS = ("partner", "axes", "metrics", "name", "description")
MAX_POINTS = 100_000
"""Largest grid (points): beyond it a study is far more than a batch of runs should be."""
TABLES = tuple(f.name for f in fields(Scenario) if f.default_factory is dict)
"""Scenario keys that are tables (``params``, ``initial``, …): grid keys ``<table>.<name>``."""
LISTS = tuple(f.name for f in fields(Scenario) if f.default_factory is list)
"""Scenario keys that are lists of tables (``disturbances``): grid keys
``<list>[<index>].<field>``."""
SCALARS = tuple(f.name for f in fields(Scenario) if f.name not in TABLES + LISTS
                and f.name not in ("name", "description"))
"""Scenario keys a grid key may name directly (``preset``, ``controller``, ``duration``, …)."""

STEP_METRICS = ("peak_min", "peak_max", "abs_max", "final", "zero_crossing_first",
                "zero_crossing_last", "overshoot_pct", "settling_time",
                "steady_state_error_pct")
"""Per-state metrics of the result JSON (``metrics.step_metrics``; angles add ``*_deg`` of
the four extremes)."""
DEGREE_METRICS = ("peak_min_deg", "peak_max_deg", "abs_max_deg", "final_deg")
DEFAULT_METRICS = ("x.settling_time", "z.settling_time", "summary.thrust_effort")


def summary_keys(model_name: str) -> tuple[str, ...]:
    """The summary keys of a result of ``model_name`` (``engine._result``; a test keeps
    this in step with the engine)."""
    spec = models.SPECS[model_name]
    per_input = tuple(f"{n}_{s}" for n in spec.input_names for s in ("abs_max", "min"))
    return ("cost_integral", "cost_mean", "cost_horizon_s", "thrust_effort",
            "thrust_effort_sq", "duration_simulated_s") + per_input + (
        "thrust_total_variation", "bound_excess_deg", "bound_excess_m") + WORLD_SUMMARY


Point = tuple[Any, ...]
"""A grid point: one value per grid key, in the order of ``[grid]``."""


@dataclass
class Study:
    """A validated study: every grid point's scenario (and partner's) checked.

    Attributes
    ----------
    base : dict
        The base scenario's plain data (``Scenario.to_dict`` form).
    grid : dict
        Dotted scenario key → list of values, in file order.
    partner : bool
        Also fly the conventional partner of every point.
    axes : tuple of two str, or None
        The report's heatmap axes (grid keys); None when the grid has fewer than two keys.
    metrics : tuple of str
        The report's metrics (``<state>.<metric>`` or ``summary.<key>``); with a partner
        the heatmaps show their benefit ratios.
    """

    base: dict[str, Any]
    grid: dict[str, list[Any]]
    partner: bool = False
    axes: tuple[str, str] | None = None
    metrics: tuple[str, ...] = ()
    name: str = ""
    description: str = ""
    source: str = "study"
    _cells: dict[str, tuple[dict, str | None]] = field(default_factory=dict, repr=False)
    _partners: dict[str, dict] = field(default_factory=dict, repr=False)

    # -- reading ---------------------------------------------------------------------
    @classmethod
    def from_file(cls, path: str | Path) -> "Study":
        return cls.from_text(read_file(path, "study"), source=str(path))

    @classmethod
    def from_text(cls, text: str, *, source: str = "study") -> "Study":
        try:
            data = tomllib.loads(text)
        except (ValueError, RecursionError) as exc:
            raise ConfigError("study", f"{source} is not valid TOML: {exc}") from None
        return cls.from_dict(data, source=source)

    @classmethod
    def from_dict(cls, data: Any, *, source: str = "study") -> "Study":
        """Check a study from plain data: every key, every value, every grid point's
        scenario and partner scenario — all before anything runs.

        Raises
        ------
        ConfigError
            Naming the field: ``base.<scenario field>``, ``grid."<key>"``, ``grid`` (a
            combination refused: the point is named), ``study.<option>``.
        """
        if not isinstance(data, dict):
            raise ConfigError("study", "must be a table with [base], [grid] and [study]")
        reject_unknown(data, STUDY_KEYS, "")
        for key in ("base", "grid"):
            if key not in data:
                raise ConfigError(key, f"missing: a study needs [{key}]")
        options = data.get("study", {})
        for key in ("base", "grid", "study"):
            if key in data and not isinstance(data[key], dict):
                raise ConfigError(key, "must be a table")
        reject_unknown(options, STUDY_OPTIONS, "study.", "option")
        base = _base_scenario(data["base"])
        grid = _grid(data["grid"])
        partner = options.get("partner", False)
        if not isinstance(partner, bool):
            raise ConfigError("study.partner", f"must be true or false, got {partner!r}")
        for key in ("name", "description"):
            if not isinstance(options.get(key, ""), str):
                raise ConfigError(f"study.{key}", "must be a string")
        study = cls(base=base, grid=grid, partner=partner,
                    name=options.get("name", "") or Path(source).stem,
                    description=options.get("description", ""), source=source)
        study.axes = study._check_axes(options.get("axes"))
        study.metrics = study._check_metrics(options.get("metrics"))
        study._check_points()
        return study

    # -- the grid --------------------------------------------------------------------
    @property
    def keys(self) -> tuple[str, ...]:
        return tuple(self.grid)

    def points(self) -> list[Point]:
        """Every combination of the grid's values, the last key varying fastest."""
        return list(itertools.product(*self.grid.values()))

    def point_key(self, point: Point) -> str:
        """The row key of a point: its values as compact JSON."""
        return json.dumps(list(point), separators=(",", ":"))

    def point_dict(self, point: Point) -> dict[str, Any]:
        return dict(zip(self.grid, point))

    def scenario(self, point: Point | Mapping[str, Any]) -> dict[str, Any]:
        """The scenario of one grid point (plain, validated data: ``Scenario.from_dict``
        runs it exactly as ``workbench run`` of its ``to_toml`` does)."""
        point = self._as_point(point)
        key = self.point_key(point)
        if key not in self._cells:
            self._cells[key] = (self._cell(point), None)
        return copy.deepcopy(self._cells[key][0])

    def partner_scenario(self, point: Point | Mapping[str, Any]) -> dict[str, Any] | None:
        """The conventional partner's scenario of one grid point (None without a partner)."""
        if not self.partner:
            return None
        return copy.deepcopy(self._partners[self.partner_key(point)])

    def partner_key(self, point: Point | Mapping[str, Any]) -> str:
        """The partner's scenario as canonical JSON: points whose partners are the same
        share one run."""
        point = self._as_point(point)
        key = self.point_key(point)
        ours, pkey = self._cells.get(key, (None, None))
        if ours is None or pkey is None:
            ours = self.scenario(point)
            partner = partner_of(ours)
            pkey = json.dumps(partner, sort_keys=True)
            self._partners.setdefault(pkey, partner)
            self._cells[key] = (ours, pkey)
        return pkey

    def cell(self, values: Mapping[str, Any] | Point | str
             ) -> tuple[dict[str, Any], dict | None]:
        """(our scenario, the partner's or None) of one cell, named for display: what a
        click on a heatmap cell loads into the vehicle view. ``values``: {grid key: value},
        the values in grid order, or a row key (``heatmap_data(...)["points"][i][j]``)."""
        point = self._as_point(values)
        label = self._point_text(point)
        ours = self.scenario(point)
        ours["name"] = f"{self.name}: {label}"
        partner = self.partner_scenario(point)
        if partner is not None:
            partner["name"] = f"{self.name}: {label} (partner)"
        return ours, partner

    def fingerprint(self) -> str:
        """What rows of two sweeps must share to be one study's rows: the base, the grid's
        keys and the partner setting (values may be added: new points run on --resume)."""
        return json.dumps({"base": self.base, "keys": list(self.grid), "partner": self.partner},
                          sort_keys=True)

    def to_dict(self) -> dict[str, Any]:
        out = {"base": self.base, "grid": self.grid,
               "study": {"partner": self.partner, "metrics": list(self.metrics)}}
        if self.axes:
            out["study"]["axes"] = list(self.axes)
        return out

    # -- checks ----------------------------------------------------------------------
    def _as_point(self, values: Mapping[str, Any] | Point | str) -> Point:
        if isinstance(values, str):  # a row key (``point``), as heatmap_data's ``points``
            try:
                values = json.loads(values)
            except ValueError:
                raise ConfigError("cell", f"{values!r} is not a row key") from None
            if not isinstance(values, list):
                raise ConfigError("cell", f"{values!r} is not a row key")
        if isinstance(values, Mapping):
            reject_unknown(values, self.keys, "cell.", "grid key")
            missing = [k for k in self.grid if k not in values]
            if missing:
                raise ConfigError(f"cell.{missing[0]}", "missing: a cell names a value of "
                                  "every grid key")
            point = tuple(values[k] for k in self.grid)
        else:
            point = tuple(values)
        if len(point) != len(self.grid):
            raise ConfigError("cell", f"needs {len(self.grid)} values, got {len(point)}")
        canonical = []
        for key, value in zip(self.grid, point):
            match = [v for v in self.grid[key] if same_grid_value(value, v)]
            if not match:
                raise ConfigError(f"cell.{key}", f"{value!r} is not a grid value; values: "
                                  f"{', '.join(grid_value_text(v) for v in self.grid[key])}")
            canonical.append(match[0])  # the grid's own value: 10 and 10.0 name one row
        return tuple(canonical)

    def _cell(self, point: Point) -> dict[str, Any]:
        data = copy.deepcopy(self.base)
        for key, value in zip(self.grid, point):
            _assign(data, key, copy.deepcopy(value))
        return Scenario.from_dict(data).to_dict()

    def _check_points(self) -> None:
        """Each value alone on the base, then every combination, then the partners."""
        for key, values in self.grid.items():
            for value in values:
                data = copy.deepcopy(self.base)
                _assign(data, key, copy.deepcopy(value))
                try:
                    Scenario.from_dict(data)
                except ConfigError as exc:
                    raise ConfigError(f'grid."{key}"', f"value {grid_value_text(value)} is "
                                      f"refused: {exc}") from None
        for point in self.points():
            try:
                self.scenario(point)
            except ConfigError as exc:
                raise ConfigError("grid", f"point {self._describe(point)} is refused: "
                                  f"{exc}") from None
            if self.partner:
                try:
                    self.partner_key(point)
                except ConfigError as exc:
                    raise ConfigError("study.partner", f"the partner of point "
                                      f"{self._describe(point)} is refused: {exc.field}: "
                                      f"{exc.message}") from None

    def _point_text(self, point: Point) -> str:
        """``key = value, …`` of a point, the values as the study file writes them."""
        return ", ".join(f"{k} = {grid_value_text(v)}" for k, v in zip(self.grid, point))

    def _describe(self, point: Point) -> str:
        return "{" + self._point_text(point) + "}"

    def _check_axes(self, axes: Any) -> tuple[str, str] | None:
        if axes is None:
            varied = [k for k, v in self.grid.items() if len(v) > 1] or list(self.grid)
            keys = (varied + [k for k in self.grid if k not in varied])[:2]
            return (keys[0], keys[1]) if len(keys) == 2 else None
        if (not isinstance(axes, list) or len(axes) != 2
                or not all(isinstance(a, str) for a in axes)):
            raise ConfigError("study.axes", f"must be two grid keys, got {axes!r}")
        for a in axes:
            if a not in self.grid:
                raise ConfigError("study.axes", f"{a!r} is not a grid key"
                                  f"{did_you_mean(a, self.grid)}; keys: {', '.join(self.grid)}")
        if axes[0] == axes[1]:
            raise ConfigError("study.axes", "needs two different grid keys")
        return axes[0], axes[1]

    def _check_metrics(self, metrics: Any) -> tuple[str, ...]:
        allowed = self.metric_names()
        if metrics is None:
            return tuple(m for m in DEFAULT_METRICS if m in allowed)
        if not isinstance(metrics, list) or not metrics or not all(
                isinstance(m, str) for m in metrics):
            raise ConfigError("study.metrics", f"must be a non-empty list of metric names "
                              f"such as \"x.settling_time\", got {metrics!r}")
        for m in metrics:
            if m not in allowed:
                what = "benefit ratio" if self.partner else "metric"
                raise ConfigError("study.metrics", f"{m!r} has no {what}"
                                  f"{did_you_mean(m, allowed)}; allowed: "
                                  f"{_shorten(allowed)}")
        return tuple(metrics)

    def metric_names(self) -> list[str]:
        """Metrics the report can show: with a partner those with a benefit ratio (states
        of both vehicles), else every ``<state>.<metric>`` and ``summary.<key>``."""
        names = self._models()
        if self.partner:
            shared = shared_states(names)
            return ([f"{s}.{m}" for s in shared for m in BENEFIT_STEP]
                    + [f"summary.{k}" for k in BENEFIT_SUMMARY])
        out: list[str] = []
        for name in names:
            spec = models.SPECS[name]
            for s in spec.state_names:
                extra = DEGREE_METRICS if s in spec.angle_states else ()
                out += [f"{s}.{m}" for m in STEP_METRICS + extra if f"{s}.{m}" not in out]
            out += [f"summary.{k}" for k in summary_keys(name) if f"summary.{k}" not in out]
        return out

    def _models(self) -> list[str]:
        values = self.grid.get("model", [self.base.get("model", "birotor_appendage")])
        return [v for v in values if isinstance(v, str) and v in models.SPECS]


def _shorten(names: Sequence[str], n: int = 12) -> str:
    return ", ".join(names[:n]) + (f", … ({len(names)} in all)" if len(names) > n else "")


def _base_scenario(data: Any) -> dict[str, Any]:
    if not isinstance(data, dict):
        raise ConfigError("base", "must be a table of scenario settings")
    try:
        return Scenario.from_dict(copy.deepcopy(data)).to_dict()
    except ConfigError as exc:
        raise ConfigError(f"base.{exc.field}", exc.message) from None


def _grid(data: dict[str, Any]) -> dict[str, list[Any]]:
    if not data:
        raise ConfigError("grid", 'empty: give at least one key, e.g. "params.m" = [0.25, 0.5]')
    grid: dict[str, list[Any]] = {}
    total = 1
    for key, values in data.items():
        fld = f'grid."{key}"'
        _check_grid_key(key)
        if isinstance(values, dict):
            raise ConfigError(fld, f"{key!r} is a table, not a dotted key: write the "
                              "key quoted, e.g. \"params.m\" = [0.25, 0.5]")
        if not isinstance(values, list):
            raise ConfigError(fld, f"must be a list of values, got {values!r}")
        if not values:
            raise ConfigError(fld, "empty list: give at least one value")
        for i, v in enumerate(values):
            if not is_grid_value(v):
                raise ConfigError(fld, f"value #{i + 1} {v!r}: a grid value is a number, "
                                  "string, true/false or a list of those")
            if any(same_grid_value(v, w) for w in values[:i]):
                raise ConfigError(fld, f"value {grid_value_text(v)} is given twice")
        grid[key] = list(values)
        total *= len(values)
    if total > MAX_POINTS:
        raise ConfigError("grid", f"{total} points; at most {MAX_POINTS}")
    return grid


Step = str | int
"""One step of a grid key's path: a table entry's name or a list index."""
_INDEX = re.compile(r"\[(\d+)\]")


def grid_path(key: str) -> list[Step]:
    """The path of a grid key into the scenario: ``"disturbances[0].magnitude"`` →
    ``["disturbances", 0, "magnitude"]``, ``"params.m"`` → ``["params", "m"]``.

    Raises
    ------
    ConfigError
        ``grid."<key>"`` for an empty name or an index that is not a whole number ≥ 0.
    """
    fld = f'grid."{key}"'
    path: list[Step] = []
    for part in key.split("."):
        name, bracket, rest = part.partition("[")
        if not name:
            raise ConfigError(fld, f"{part!r}: every step of a key names an entry "
                              "(e.g. \"params.m\", \"disturbances[0].magnitude\")")
        path.append(name)
        tail = bracket + rest
        while tail:
            match = _INDEX.match(tail)
            if match is None:
                raise ConfigError(fld, f"{part!r}: an index is a whole number ≥ 0 in "
                                  "brackets, e.g. disturbances[0]")
            path.append(int(match.group(1)))
            tail = tail[match.end():]
    return path


def path_text(path: Sequence[Step]) -> str:
    """A path written as a grid key (``disturbances[0].magnitude``)."""
    out = ""
    for step in path:
        out += f"[{step}]" if isinstance(step, int) else (f".{step}" if out else step)
    return out


def _check_grid_key(key: str) -> None:
    """What a key can name, whatever the base holds: a setting, a table's entry, a field of
    one element of a list (the base's contents are checked by :func:`_assign`)."""
    path = grid_path(key)
    fld = f'grid."{key}"'
    top = path[0]
    if top in ("name", "description"):
        raise ConfigError(fld, "names are not swept; sweep a setting")
    if top not in TABLES + SCALARS + LISTS:
        raise ConfigError(fld, f"unknown scenario key {top!r}"
                          f"{did_you_mean(top, TABLES + SCALARS + LISTS)}; keys: "
                          f"{', '.join(SCALARS)}, or <table>.<name> for a table of "
                          f"{', '.join(TABLES)}, or {', '.join(LISTS)}[<index>].<field>")
    if top in SCALARS and len(path) > 1:
        raise ConfigError(fld, f"{top!r} is a single setting, not a table or a list")
    if top in TABLES and (len(path) < 2 or isinstance(path[1], int)):
        raise ConfigError(fld, f"{top!r} is a table: name an entry, e.g. \"{top}.<name>\"")
    if top in LISTS and (len(path) < 3 or not isinstance(path[1], int)):
        raise ConfigError(fld, f"{top!r} is a list of tables: name a field of one element "
                          f"by its index, e.g. \"{top}[0].magnitude\"")


def _assign(data: dict[str, Any], key: str, value: Any) -> None:
    """Set the scenario key ``key`` (a path: :func:`grid_path`) in plain scenario data; a
    missing table entry is created, a list element must exist."""
    path = grid_path(key)
    fld = f'grid."{key}"'
    node: Any = data
    for i, step in enumerate(path):
        here = path_text(path[:i])
        if isinstance(step, int):
            if not isinstance(node, list):
                raise ConfigError(fld, f"{here} is not a list: [{step}] indexes a list")
            if step >= len(node):
                end = f" … {here}[{len(node) - 1}]" if len(node) > 1 else ""
                held = (f"{len(node)} element{'s' if len(node) != 1 else ''} "
                        f"({here}[0]{end})" if node else "none")
                raise ConfigError(fld, f"index {step} is out of range: the base's {here} "
                                  f"has {held}")
        elif not isinstance(node, dict):
            raise ConfigError(fld, f"{here} is not a table")
        if i == len(path) - 1:
            node[step] = value
            return
        if isinstance(step, str) and step not in node:
            if isinstance(path[i + 1], int):
                where = path_text(path[:i + 1])
                hint = f" (add [[base.{where}]])" if i == 0 else " to index"
                raise ConfigError(fld, f"index {path[i + 1]} is out of range: the base has "
                                  f"no {where}{hint}")
            node[step] = {}
        node = node[step]


# -- grid values: numbers, strings, true/false, or lists of those ---------------------------
def is_grid_value(v: Any) -> bool:
    """Whether ``v`` can be a grid value (what TOML gives for a number, string, boolean or a
    list of those)."""
    if isinstance(v, (bool, int, float, str)):
        return True
    return isinstance(v, list) and all(isinstance(x, (bool, int, float, str)) for x in v)


def same_grid_value(a: Any, b: Any) -> bool:
    """Equal as grid values: of one kind (True is not 1) and value."""
    return type(a) is type(b) and a == b or (
        isinstance(a, (int, float)) and isinstance(b, (int, float))
        and not isinstance(a, bool) and not isinstance(b, bool) and a == b)


def grid_value_text(v: Any) -> str:
    """A grid value as the study file writes it (``true``, ``0.25``, ``[1, 2]``): error
    messages, cell names, heatmap ticks and table cells."""
    if isinstance(v, bool):
        return "true" if v else "false"
    if isinstance(v, float):
        return f"{v:g}"
    if isinstance(v, list):
        return "[" + ", ".join(grid_value_text(x) for x in v) + "]"
    return str(v)


# -- shipped studies -------------------------------------------------------------------------
def shipped_studies() -> tuple[str, ...]:
    return tuple(sorted(p.stem for p in STUDY_DIR.glob("*.toml")))


def study_path(name_or_path: str | Path) -> Path:
    """A study file: an existing path, or a shipped study by name (``appendage_benefit``)."""
    path = Path(name_or_path)
    if path.is_file():
        return path
    name = str(name_or_path)
    stem = name[:-5] if name.endswith(".toml") else name
    shipped = shipped_studies()
    if "/" not in name and stem in shipped:
        return STUDY_DIR / f"{stem}.toml"
    raise ConfigError("study", f"no such file or shipped study: {name}"
                      f"{did_you_mean(stem, shipped)}; shipped: {', '.join(shipped) or 'none'}")

