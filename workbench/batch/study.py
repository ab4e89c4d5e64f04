"""Design studies: a base scenario, a grid of dotted scenario keys, every combination run
through the batch runner (:mod:`workbench.batch.jobs`), with the conventional partner flown
alongside, rows stored as they finish, and a report of where the appendage helps.

A study file (TOML; ``workbench sweep STUDY.toml --out DIR``)::

    [base]                  # a scenario, exactly as `workbench run` reads it
    model = "birotor_appendage"
    controller = "lqr"
    [base.initial]
    theta1 = 5.0

    [grid]                  # dotted scenario keys → values; every combination is run
    "params.m" = [0.25, 0.5, 0.75]
    "initial.theta1" = [5.0, 15.0, 30.0]
    "preset" = ["thesis", "consistent"]

    [study]
    partner = true          # also fly the conventional partner with the same settings
    axes = ["params.m", "initial.theta1"]   # heatmap axes (default: the first two keys
                                            # with more than one value)
    metrics = ["x.settling_time", "summary.thrust_effort"]   # heatmaps of the report

Rows (one per grid point; SQLite table ``runs`` of ``results.sqlite`` and ``results.csv``):
``point`` (the grid point's values as JSON: the row's key), a column per grid key named as
in ``[grid]``, ``status``, ``reason``, ``<state>.<metric>`` for every metric of the result
JSON and ``summary.<key>`` for every summary value; with a partner the same prefixed
``partner.`` and the benefit ratios ``benefit.<state>.<metric>`` / ``benefit.summary.<key>``
(:func:`benefit`).

The partner
    The conventional vehicle (``models.CONVENTIONAL_OF``) flying the cell's scenario moved
    over by :func:`workbench.engine.scenario.transfer` (the one rule, the browser's too: controller,
    preset, duration, initial values and references by state name, weights by name,
    limits it has, horizons), without the appendage's own parameters: a parameter of the
    appendage vehicle's equations of motion that the partner's equations do not have
    (``m``, ``l``, ``h``, ``joint_reaction``) is dropped, even where the partner carries a
    parameter of that name for another purpose (the bi-rotor's ``m`` is the thesis'
    design-mass quirk E1: its controller is designed on M + m of Table 4.1). Partners that
    come out identical (every point that differs only in appendage settings) are flown
    once.
Durability
    A row is committed to SQLite (a transaction each, synchronous = FULL) before it is
    appended to the CSV with one ``write`` and an ``fsync``; a sweep killed at any moment
    keeps every committed row, and ``--resume`` rewrites the CSV from the database (any
    torn last line goes) and runs only the grid points without a row.
"""

from __future__ import annotations

import copy
import csv
import io
import itertools
import json
import math
import os
import sqlite3
import statistics
import threading
import time
import tomllib
from dataclasses import dataclass, field, fields
from importlib.resources import files
from pathlib import Path
from typing import Any, Callable, Iterable, Mapping, Sequence

import models
from models import ConfigError
from models.errors import did_you_mean, reject_unknown

from . import jobs as batch
from ..engine.scenario import Scenario, read_file, transfer

STUDY_DIR = Path(str(files("static").joinpath("studies")))
"""Folder of the shipped studies (``static/studies/*.toml``), through the package."""
STUDY_KEYS = ("base", "grid", "study")
STUDY_OPTIONS = ("partner", "axes", "metrics", "name", "description")
MAX_POINTS = 100_000
"""Largest grid (points): beyond it a study is far more than a batch of runs should be."""
TABLES = tuple(f.name for f in fields(Scenario) if f.default_factory is dict)
"""Scenario keys that are tables (``params``, ``initial``, …): grid keys ``<table>.<name>``."""
SCALARS = tuple(f.name for f in fields(Scenario) if f.name not in TABLES
                and f.name not in ("name", "description"))
"""Scenario keys a grid key may name directly (``preset``, ``controller``, ``duration``, …)."""

STEP_METRICS = ("peak_min", "peak_max", "abs_max", "final", "zero_crossing_first",
                "zero_crossing_last", "overshoot_pct", "settling_time",
                "steady_state_error_pct")
"""Per-state metrics of the result JSON (``metrics.step_metrics``; angles add ``*_deg`` of
the four extremes)."""
DEGREE_METRICS = ("peak_min_deg", "peak_max_deg", "abs_max_deg", "final_deg")
BENEFIT_STEP = ("settling_time", "overshoot_pct", "steady_state_error_pct")
"""Per-state metrics with a benefit ratio (smaller is better), for the states both vehicles
have."""
BENEFIT_SUMMARY = ("thrust_effort", "thrust_effort_sq", "thrust_total_variation")
"""Summary values with a benefit ratio (smaller is better). ``cost_integral`` has none: its
weights Q, R differ between the vehicles (the appendage's states and torque are weighted
too), so the ratio would compare different costs."""
BENEFIT_TIE = 0.01
"""A ratio within 1 % of 1 counts as a tie in the summary (settling times move in steps of
the output sample)."""


def benefit_verdict(ratio: float | None) -> str | None:
    """A benefit ratio (ours / partner's) read: ``"helps"`` below 1 − :data:`BENEFIT_TIE`,
    ``"hurts"`` above 1 + it, else ``"tie"``; None for no ratio."""
    if ratio is None:
        return None
    return "helps" if ratio < 1 - BENEFIT_TIE else "hurts" if ratio > 1 + BENEFIT_TIE else "tie"


def _share(values: Sequence[float], verdict: str, partner: bool) -> float | None:
    """The share of ``values`` (benefit ratios) with ``verdict``; None without a partner
    (no ratios) or without values."""
    if not values or not partner:
        return None
    return sum(benefit_verdict(v) == verdict for v in values) / len(values)
DEFAULT_METRICS = ("x.settling_time", "z.settling_time", "summary.thrust_effort")


def _summary_keys(model_name: str) -> tuple[str, ...]:
    """The summary keys of a result of ``model_name`` (``engine._result``; a test keeps
    this in step with the engine)."""
    spec = models.SPECS[model_name]
    per_input = tuple(f"{n}_{s}" for n in spec.input_names for s in ("abs_max", "min"))
    return ("cost_integral", "cost_mean", "cost_horizon_s", "thrust_effort",
            "thrust_effort_sq", "duration_simulated_s") + per_input + (
        "thrust_total_variation", "bound_excess_deg", "bound_excess_m")


# -- the study file ------------------------------------------------------------------------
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
            partner = _partner(ours)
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
        label = ", ".join(f"{k} = {_label(v)}" for k, v in zip(self.grid, point))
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
            match = [v for v in self.grid[key] if _same(value, v)]
            if not match:
                raise ConfigError(f"cell.{key}", f"{value!r} is not a grid value; values: "
                                  f"{', '.join(_label(v) for v in self.grid[key])}")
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
                    raise ConfigError(f'grid."{key}"', f"value {_label(value)} is refused: "
                                      f"{exc.field}: {exc.message}") from None
        for point in self.points():
            try:
                self.scenario(point)
            except ConfigError as exc:
                raise ConfigError("grid", f"point {self._describe(point)} is refused: "
                                  f"{exc.field}: {exc.message}") from None
            if self.partner:
                try:
                    self.partner_key(point)
                except ConfigError as exc:
                    raise ConfigError("study.partner", f"the partner of point "
                                      f"{self._describe(point)} is refused: {exc.field}: "
                                      f"{exc.message}") from None

    def _describe(self, point: Point) -> str:
        return "{" + ", ".join(f"{k} = {_label(v)}" for k, v in zip(self.grid, point)) + "}"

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
            shared = _shared_states(names)
            return ([f"{s}.{m}" for s in shared for m in BENEFIT_STEP]
                    + [f"summary.{k}" for k in BENEFIT_SUMMARY])
        out: list[str] = []
        for name in names:
            spec = models.SPECS[name]
            for s in spec.state_names:
                extra = DEGREE_METRICS if s in spec.angle_states else ()
                out += [f"{s}.{m}" for m in STEP_METRICS + extra if f"{s}.{m}" not in out]
            out += [f"summary.{k}" for k in _summary_keys(name) if f"summary.{k}" not in out]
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
            if not _plain(v):
                raise ConfigError(fld, f"value #{i + 1} {v!r}: a grid value is a number, "
                                  "string, true/false or a list of those")
            if any(_same(v, w) for w in values[:i]):
                raise ConfigError(fld, f"value {_label(v)} is given twice")
        grid[key] = list(values)
        total *= len(values)
    if total > MAX_POINTS:
        raise ConfigError("grid", f"{total} points; at most {MAX_POINTS}")
    return grid


def _check_grid_key(key: str) -> None:
    parts = key.split(".")
    fld = f'grid."{key}"'
    top = parts[0]
    if top in ("name", "description"):
        raise ConfigError(fld, "names are not swept; sweep a setting")
    if top not in TABLES + SCALARS:
        raise ConfigError(fld, f"unknown scenario key {top!r}"
                          f"{did_you_mean(top, TABLES + SCALARS)}; keys: "
                          f"{', '.join(SCALARS)}, or <table>.<name> for a table of "
                          f"{', '.join(TABLES)}")
    if top in SCALARS and len(parts) > 1:
        raise ConfigError(fld, f"{top!r} is a single setting, not a table")
    if top in TABLES and (len(parts) < 2 or not all(parts[1:])):
        raise ConfigError(fld, f"{top!r} is a table: name an entry, e.g. \"{top}.<name>\"")


def _assign(data: dict[str, Any], key: str, value: Any) -> None:
    """Set the dotted scenario key in plain scenario data."""
    parts = key.split(".")
    node = data
    for i, part in enumerate(parts[:-1]):
        child = node.setdefault(part, {})
        if not isinstance(child, dict):
            raise ConfigError(f'grid."{key}"', f"{'.'.join(parts[:i + 1])} is not a table")
        node = child
    node[parts[-1]] = value


def _plain(v: Any) -> bool:
    if isinstance(v, (bool, int, float, str)):
        return True
    return isinstance(v, list) and all(isinstance(x, (bool, int, float, str)) for x in v)


def _same(a: Any, b: Any) -> bool:
    """Equal as grid values: of one kind (True is not 1) and value."""
    return type(a) is type(b) and a == b or (
        isinstance(a, (int, float)) and isinstance(b, (int, float))
        and not isinstance(a, bool) and not isinstance(b, bool) and a == b)


def _label(v: Any) -> str:
    if isinstance(v, bool):
        return "true" if v else "false"
    if isinstance(v, float):
        return f"{v:g}"
    if isinstance(v, list):
        return "[" + ", ".join(_label(x) for x in v) + "]"
    return str(v)


def _appendage_own_params(model_name: str, partner_name: str) -> set[str]:
    """Parameters of the appendage vehicle's equations of motion that its partner's
    equations do not have (``m``, ``l``, … of the appendage)."""
    return set(models.SPECS[model_name].eom_params) - set(models.SPECS[partner_name].eom_params)


def _partner(ours: dict[str, Any]) -> dict[str, Any]:
    """The conventional partner's scenario (module docstring: the partner)."""
    model = ours.get("model", "birotor_appendage")
    conv = models.CONVENTIONAL_OF.get(model)
    if conv is None:
        raise ConfigError("model", f"{model} has no conventional partner (partners exist "
                          f"for {', '.join(models.CONVENTIONAL_OF)})")
    data = transfer(ours, conv)
    own = _appendage_own_params(model, conv)
    params = {k: v for k, v in data.get("params", {}).items() if k not in own}
    data.pop("params", None)
    if params:
        data["params"] = params
    data.pop("name", None)
    data.pop("description", None)
    return Scenario.from_dict(data).to_dict()


def partner_of(scenario: Mapping[str, Any]) -> dict[str, Any]:
    """The conventional partner's scenario of an appendage vehicle's scenario (plain data,
    normalised; the module docstring's rule): what a study's partner flies, and the
    browser's comparison vehicle, so that a heatmap cell loaded into the vehicle view is
    compared with the very partner its benefit was computed against.

    Raises
    ------
    ConfigError
        ``model`` when the vehicle has no conventional partner.
    """
    return _partner(dict(scenario))


def _shared_states(model_names: Iterable[str]) -> list[str]:
    out: list[str] = []
    for name in model_names:
        conv = models.CONVENTIONAL_OF.get(name)
        if conv is None:
            continue
        ours = models.SPECS[name].state_names
        out += [s for s in models.SPECS[conv].state_names if s in ours and s not in out]
    return out


# -- rows ----------------------------------------------------------------------------------
def flatten(result: Mapping[str, Any], prefix: str = "") -> dict[str, Any]:
    """``<prefix>status``, ``<prefix>reason``, ``<prefix><state>.<metric>`` and
    ``<prefix>summary.<key>`` of a result (the values of its JSON)."""
    return {f"{prefix}status": result["status"], f"{prefix}reason": result["reason"],
            **batch.figures(result, prefix=prefix)}


def benefit(ours: Any, partner: Any, *, status: tuple[str, str] = ("ok", "ok"),
            censored: bool = False) -> float | None:
    """The appendage's benefit in one metric: ours / partner's (smaller is better, so
    < 1 means the appendage helps).

    Parameters
    ----------
    ours, partner : float or None
        The metric of each run (None: the run has no such figure).
    status : (str, str)
        The runs' statuses. A run that did not end ``ok`` (diverged, failed, refused) has
        lost: ours not ok and partner ok → inf; partner not ok and ours ok → 0; both not
        ok → None.
    censored : bool
        The metric is a settling time, whose None means "never settled within the run":
        ours None and partner's a number → inf; the reverse → 0; both None → None. For
        other metrics a None on either side gives None (no figure to compare).

    Returns
    -------
    float or None
        The ratio; 1 when both are 0; inf when only the partner's is 0.
    """
    ok_ours, ok_partner = status[0] == "ok", status[1] == "ok"
    if not (ok_ours and ok_partner):
        if ok_ours:
            return 0.0
        return math.inf if ok_partner else None
    if ours is None or partner is None:
        if not censored or (ours is None and partner is None):
            return None
        return math.inf if ours is None else 0.0
    ours, partner = float(ours), float(partner)
    if not (math.isfinite(ours) and math.isfinite(partner)):
        return None
    if partner == 0.0:
        return 1.0 if ours == 0.0 else math.inf
    return ours / partner


def benefits(ours: Mapping[str, Any], partner: Mapping[str, Any], model: str
             ) -> dict[str, float | None]:
    """Every benefit column of a row: ``benefit.<state>.<metric>`` for the states both
    vehicles have and ``benefit.summary.<key>`` (:data:`BENEFIT_STEP`,
    :data:`BENEFIT_SUMMARY`)."""
    status = (ours["status"], partner["status"])
    out: dict[str, float | None] = {}
    om, pm = ours.get("metrics", {}), partner.get("metrics", {})
    for state in _shared_states([model]):
        for metric in BENEFIT_STEP:
            out[f"benefit.{state}.{metric}"] = benefit(
                om.get(state, {}).get(metric), pm.get(state, {}).get(metric), status=status,
                censored=metric == "settling_time")
    os_, ps = ours.get("summary", {}), partner.get("summary", {})
    for key in BENEFIT_SUMMARY:
        out[f"benefit.summary.{key}"] = benefit(os_.get(key), ps.get(key), status=status)
    return out


def make_row(study: Study, point: Point, ours: Mapping[str, Any],
             partner: Mapping[str, Any] | None) -> dict[str, Any]:
    """The row of one grid point (column order: point, grid keys, ours, partner, benefit)."""
    row: dict[str, Any] = {"point": study.point_key(point)}
    for key, value in zip(study.grid, point):
        row[key] = json.dumps(value) if isinstance(value, list) else value
    row.update(flatten(ours))
    if partner is not None:
        row.update(flatten(partner, "partner."))
        row.update(benefits(ours, partner, study.scenario(point).get("model",
                                                                      "birotor_appendage")))
    return row


# -- storage -------------------------------------------------------------------------------
class MemoryStore:
    """Rows in memory (the GUI's studies, the bench): the interface of :class:`ResultStore`."""

    def __init__(self) -> None:
        self._rows: dict[str, dict[str, Any]] = {}
        self._partners: dict[str, dict[str, Any]] = {}

    def done_points(self) -> set[str]:
        return set(self._rows)

    def partner_results(self) -> dict[str, dict[str, Any]]:
        return dict(self._partners)

    def save_partner(self, key: str, result: Mapping[str, Any]) -> None:
        self._partners[key] = dict(result)

    def write_row(self, row: Mapping[str, Any]) -> None:
        if row["point"] in self._rows:
            raise RuntimeError(f"row {row['point']} written twice")
        self._rows[row["point"]] = dict(row)

    def rows(self) -> list[dict[str, Any]]:
        return list(self._rows.values())

    def close(self) -> None:
        pass


class ResultStore(MemoryStore):
    """``results.sqlite`` (table ``runs``; ``partner_runs``, ``meta``) and ``results.csv``
    in a folder, written row by row (module docstring: durability).

    Raises
    ------
    ConfigError
        ``--out`` when the folder holds another study's rows, or rows without
        ``resume``, or a file that is not a sweep's database.
    """

    DB = "results.sqlite"
    CSV = "results.csv"
    TABLE = "runs"

    def __init__(self, folder: str | Path, study: Study, *, resume: bool = False) -> None:
        self.folder = Path(folder)
        if self.folder.exists() and not self.folder.is_dir():
            raise ConfigError("--out", f"{self.folder} is a file, not a folder")
        self.folder.mkdir(parents=True, exist_ok=True)
        self.db_path = self.folder / self.DB
        self.csv_path = self.folder / self.CSV
        try:
            self.db = sqlite3.connect(self.db_path, isolation_level=None)
            self.db.execute("PRAGMA synchronous = FULL")
            self.db.execute("PRAGMA journal_mode = DELETE")
            self.db.execute(f'CREATE TABLE IF NOT EXISTS {self.TABLE} '
                            '("point" TEXT PRIMARY KEY)')
            self.db.execute("CREATE TABLE IF NOT EXISTS partner_runs "
                            "(scenario TEXT PRIMARY KEY, result TEXT NOT NULL)")
            self.db.execute("CREATE TABLE IF NOT EXISTS meta (key TEXT PRIMARY KEY, value TEXT)")
            rows = self.db.execute(f"SELECT COUNT(*) FROM {self.TABLE}").fetchone()[0]
            found = self.db.execute("SELECT value FROM meta WHERE key = 'fingerprint'"
                                    ).fetchone()
        except sqlite3.DatabaseError as exc:
            raise ConfigError("--out", f"{self.db_path} is not a sweep's results database "
                              f"({exc})") from None
        if rows and not resume:
            self.db.close()
            raise ConfigError("--out", f"{self.folder} already holds {rows} rows of a sweep; "
                              "add --resume to run only the missing points, or choose "
                              "another folder")
        if rows and found is not None and found[0] != study.fingerprint():
            self.db.close()
            raise ConfigError("--resume", f"{self.db_path} holds rows of a different study "
                              "(its base scenario, grid keys or partner setting differ); "
                              "choose another --out folder")
        self._put_meta("fingerprint", study.fingerprint())
        self._put_meta("study", json.dumps(study.to_dict(), sort_keys=True))
        self._columns = self._table_columns()
        self._rewrite_csv()  # heals a CSV line torn by a kill; creates it for a new sweep

    def _put_meta(self, key: str, value: str) -> None:
        self.db.execute("INSERT OR REPLACE INTO meta (key, value) VALUES (?, ?)", (key, value))

    def _table_columns(self) -> list[str]:
        return [r[1] for r in self.db.execute(f"PRAGMA table_info({self.TABLE})")]

    def done_points(self) -> set[str]:
        return {r[0] for r in self.db.execute(f'SELECT "point" FROM {self.TABLE}')}

    def partner_results(self) -> dict[str, dict[str, Any]]:
        return {k: json.loads(v) for k, v in self.db.execute(
            "SELECT scenario, result FROM partner_runs")}

    def save_partner(self, key: str, result: Mapping[str, Any]) -> None:
        self.db.execute("INSERT OR REPLACE INTO partner_runs (scenario, result) VALUES (?, ?)",
                        (key, json.dumps(dict(result))))

    def write_row(self, row: Mapping[str, Any]) -> None:
        """Commit one row, then append it to the CSV (rewritten when a row brings new
        columns: a model's first row, a failed run's last)."""
        new = [c for c in row if c not in self._columns]
        self.db.execute("BEGIN IMMEDIATE")
        try:
            for c in new:
                self.db.execute(f"ALTER TABLE {self.TABLE} ADD COLUMN {_quote(c)}")
            names = list(row)
            self.db.execute(f"INSERT INTO {self.TABLE} ({', '.join(map(_quote, names))}) "
                            f"VALUES ({', '.join('?' * len(names))})",
                            [_sql_value(row[c]) for c in names])
            self.db.execute("COMMIT")
        except BaseException:
            self.db.execute("ROLLBACK")
            raise
        if new:
            self._columns += new
            self._rewrite_csv()
        else:
            self._append_csv(row)

    def rows(self) -> list[dict[str, Any]]:
        cur = self.db.execute(f"SELECT * FROM {self.TABLE} ORDER BY rowid")
        names = [d[0] for d in cur.description]
        return [dict(zip(names, r)) for r in cur]

    def _csv_line(self, values: Iterable[Any]) -> bytes:
        buf = io.StringIO()
        csv.writer(buf, lineterminator="\n").writerow([_csv_value(v) for v in values])
        return buf.getvalue().encode("utf-8")

    def _append_csv(self, row: Mapping[str, Any]) -> None:
        line = self._csv_line(row.get(c) for c in self._columns)
        fd = os.open(self.csv_path, os.O_WRONLY | os.O_APPEND | os.O_CREAT, 0o644)
        try:
            os.write(fd, line)  # one write: a kill leaves the line whole or absent
            os.fsync(fd)
        finally:
            os.close(fd)

    def _rewrite_csv(self) -> None:
        tmp = self.csv_path.with_name(self.csv_path.name + ".tmp")
        with open(tmp, "wb") as f:
            f.write(self._csv_line(self._columns))
            for row in self.rows():
                f.write(self._csv_line(row.get(c) for c in self._columns))
            f.flush()
            os.fsync(f.fileno())
        os.replace(tmp, self.csv_path)

    def close(self) -> None:
        self.db.close()

    @classmethod
    def read_rows(cls, folder: str | Path) -> list[dict[str, Any]]:
        """The rows stored in a sweep's folder (none when it has no database)."""
        path = Path(folder) / cls.DB
        if not path.is_file():
            return []
        db = sqlite3.connect(path)
        try:
            cur = db.execute(f"SELECT * FROM {cls.TABLE} ORDER BY rowid")
            names = [d[0] for d in cur.description]
            return [dict(zip(names, r)) for r in cur]
        finally:
            db.close()


def _quote(name: str) -> str:
    return '"' + name.replace('"', '""') + '"'


def _sql_value(v: Any) -> Any:
    if isinstance(v, bool):
        return int(v)
    if isinstance(v, (list, dict)):
        return json.dumps(v)
    return v


def _csv_value(v: Any) -> str:
    if v is None:
        return ""
    if isinstance(v, bool):
        return "true" if v else "false"
    if isinstance(v, float):
        return repr(v)  # exact: float(text) gives the same number back
    return str(v)


# -- running ---------------------------------------------------------------------------------
@dataclass
class StudyResult:
    """What a study run left: every row (this session's and earlier ones'), and counts."""

    study: Study
    rows: list[dict[str, Any]]
    new_rows: int
    runs: int
    """Engine runs this session (partners shared by several points count once)."""
    wall_time_s: float
    complete: bool
    folder: Path | None = None

    @property
    def statuses(self) -> dict[str, int]:
        out: dict[str, int] = {}
        for r in self.rows:
            out[r["status"]] = out.get(r["status"], 0) + 1
        return out

    def to_dict(self) -> dict[str, Any]:
        """The outcome as JSON-ready data (``sweep --json``): counts, files, and the
        summary tables (an infinite ratio is the string ``"inf"``)."""
        return {
            "study": self.study.name, "source": self.study.source,
            "out": None if self.folder is None else str(self.folder),
            "points": len(self.study.points()), "rows": len(self.rows),
            "new_rows": self.new_rows, "runs": self.runs, "wall_time_s": self.wall_time_s,
            "complete": self.complete, "statuses": self.statuses,
            "partner": self.study.partner,
            "summary": {metric_column(self.study, m): json_safe(
                summary_table(self.study, self.rows, m)) for m in self.study.metrics},
        }

    def figure(self, metric: str | None = None, axes: tuple[str, str] | None = None):
        """The heatmap figure of one metric (:func:`heatmap_figure`)."""
        return heatmap_figure(self.study, self.rows, metric or self.study.metrics[0], axes)


def run_study(study: Study, *, out: str | Path | None = None, resume: bool = False,
              pool: Any = None, processes: int | None = None, scheduler: str | None = None,
              cancel: threading.Event | None = None,
              progress: Callable[[batch.Progress], None] | None = None,
              on_row: Callable[[dict[str, Any]], None] | None = None,
              log: Callable[[str], None] | None = None) -> StudyResult:
    """Run every grid point without a row (and its partner) and store the rows.

    Parameters
    ----------
    out : path, optional
        Folder for ``results.sqlite`` and ``results.csv``; None keeps the rows in memory.
    resume : bool
        Complete the rows already in ``out`` (without it, a folder with rows is refused).
    pool : Executor, optional
        Used as given (the GUI's long-lived workers); otherwise one is made from
        ``processes`` / ``scheduler`` (:func:`batch.executor`) and shut down at the end
        (at once on KeyboardInterrupt: running jobs are ended).
    cancel : threading.Event, optional
        Stop: no new runs, queued ones dropped; the finished rows are kept and returned.
    progress : callable, optional
        Called with a :class:`batch.Progress` of the rows after every row.
    on_row : callable, optional
        Called with every new row as it is stored.
    log : callable, optional
        Told (one line) how many points run, and where.
    """
    store: MemoryStore = ResultStore(out, study, resume=resume) if out is not None \
        else MemoryStore()
    own_pool = pool is None
    try:
        todo = len(study.points()) - len(store.done_points())
        if own_pool:  # nothing to run (a finished sweep resumed): no pool to start
            pool = batch.executor(processes, scheduler) if todo else batch.executor(0)
        if log:
            log(f"{todo} points to run ({len(study.points()) - todo} have their row) on "
                f"{getattr(pool, 'describe', lambda: type(pool).__name__)()}")
        return _run(study, store, pool, cancel, progress, on_row,
                    Path(out) if out is not None else None)
    except BaseException:
        if own_pool and pool is not None:
            pool.stop_now()
            pool = None
        raise
    finally:
        if own_pool and pool is not None:
            pool.shutdown(wait=True)
        store.close()


def _run(study: Study, store: MemoryStore, pool: Any, cancel: threading.Event | None,
         progress: Callable[[batch.Progress], None] | None,
         on_row: Callable[[dict[str, Any]], None] | None, folder: Path | None) -> StudyResult:
    start = time.perf_counter()
    points = study.points()
    done = store.done_points()
    todo = [p for p in points if study.point_key(p) not in done]
    by_key = {study.point_key(p): p for p in todo}
    partners = store.partner_results() if study.partner else {}
    waiting: dict[str, list[str]] = {}  # partner key → points whose own run is done
    ours_results: dict[str, dict[str, Any]] = {}
    submitted: set[str] = set()
    total, finished, new_rows, runs = len(points), len(points) - len(todo), 0, 0

    def jobs():
        for p in todo:
            key = study.point_key(p)
            if study.partner:
                pkey = study.partner_key(p)
                if pkey not in partners and pkey not in submitted:
                    submitted.add(pkey)
                    yield ("partner", pkey), study.partner_scenario(p)
            yield ("ours", key), study.scenario(p)

    def write(key: str, ours: dict[str, Any], partner: dict[str, Any] | None) -> None:
        nonlocal finished, new_rows
        row = make_row(study, by_key[key], ours, partner)
        store.write_row(row)
        finished += 1
        new_rows += 1
        if on_row:
            on_row(row)
        if progress:
            progress(batch.Progress.measure(finished, total, start, new_rows))

    if progress:
        progress(batch.Progress.measure(finished, total, start, 0))
    for outcome in batch.run_jobs(batch.run_scenario, jobs(), pool, cancel=cancel):
        kind, key = outcome.key
        result = outcome.value if outcome.error is None else {
            "status": "error", "reason": outcome.error, "metrics": {}, "summary": {}}
        if (cancel is not None and cancel.is_set()) or result.get("status") == "cancelled":
            break  # a run the cancel stopped is no result: its point stays for --resume
        runs += 1
        if kind == "partner":
            store.save_partner(key, result)
            partners[key] = result
            for pkey in waiting.pop(key, []):
                write(pkey, ours_results.pop(pkey), result)
        elif not study.partner:
            write(key, result, None)
        else:
            pkey = study.partner_key(by_key[key])
            if pkey in partners:
                write(key, result, partners[pkey])
            else:
                ours_results[key] = result
                waiting.setdefault(pkey, []).append(key)
    return StudyResult(study, store.rows(), new_rows, runs, time.perf_counter() - start,
                       finished == total, folder)


# -- the report ----------------------------------------------------------------------------
def metric_column(study: Study, metric: str) -> str:
    """The row column a report metric reads: its benefit ratio with a partner."""
    return f"benefit.{metric}" if study.partner else metric


def _row_point(study: Study, row: Mapping[str, Any]) -> Point:
    return tuple(json.loads(row["point"]))


def heatmap_data(study: Study, rows: Sequence[Mapping[str, Any]], metric: str,
                 axes: tuple[str, str] | None = None,
                 where: Mapping[str, Any] | None = None) -> dict[str, Any]:
    """One heatmap panel's data: ``metric`` over the two ``axes`` (x, y), the other grid
    keys fixed by ``where`` (a key not given: its first value).

    Returns
    -------
    dict
        ``x``, ``y`` (axis values as in the grid), ``z`` (len(y) × len(x) nested lists of
        float or None: no row yet, or no figure), ``status`` (same shape: ``"ok"``, ours
        when not ok such as ``"diverged"``, ``"partner diverged"``, None: no row yet),
        ``points`` (same shape: each cell's row key, for :meth:`Study.cell`), ``column``
        (the row column read), ``axes``, ``where`` — plain data a browser panel can draw.
    """
    x_key, y_key = axes or study.axes or (None, None)
    if x_key is None:
        raise ConfigError("study.axes", "a heatmap needs two grid keys")
    fixed = {k: (where or {}).get(k, v[0]) for k, v in study.grid.items()
             if k not in (x_key, y_key)}
    column = metric_column(study, metric)
    xs, ys = study.grid[x_key], study.grid[y_key]
    z: list[list[float | None]] = [[None] * len(xs) for _ in ys]
    status: list[list[str | None]] = [[None] * len(xs) for _ in ys]
    points: list[list[str]] = [[""] * len(xs) for _ in ys]
    keys = list(study.grid)
    for i, y in enumerate(ys):
        for k, x in enumerate(xs):
            cell = {**fixed, x_key: x, y_key: y}
            points[i][k] = study.point_key(tuple(cell[key] for key in keys))
    for row in rows:
        p = dict(zip(keys, _row_point(study, row)))
        if not all(_same(p[k], v) for k, v in fixed.items()):
            continue
        i = next(j for j, v in enumerate(ys) if _same(v, p[y_key]))
        k = next(j for j, v in enumerate(xs) if _same(v, p[x_key]))
        value = row.get(column)
        z[i][k] = None if value is None else float(value)
        status[i][k] = row["status"] if row["status"] != "ok" or not study.partner else (
            "ok" if row.get("partner.status") == "ok" else f"partner {row.get('partner.status')}")
    return {"x": list(xs), "y": list(ys), "z": z, "status": status, "points": points,
            "column": column, "axes": [x_key, y_key], "where": fixed}


def panels(study: Study, axes: tuple[str, str] | None = None) -> list[dict[str, Any]]:
    """The combinations of the grid keys other than ``axes`` with more than one value: one
    heatmap panel each."""
    axes = axes or study.axes
    others = [k for k, v in study.grid.items() if k not in (axes or ()) and len(v) > 1]
    return [dict(zip(others, combo)) for combo in
            itertools.product(*(study.grid[k] for k in others))]


RATIO_CLIP = 2.0
"""Heatmap colours of a benefit ratio stop at this (a cell's text is its true ratio)."""


def cell_text(v: float | None, ratio: bool, status: str | None = "ok") -> str:
    """A heatmap cell's or table's text: the status of a run that did not end ok, — for
    no value, ∞, or the value (a ratio to 2 decimals)."""
    if status not in ("ok", None):
        return status.replace("diverged", "div.").replace("partner ", "partner<br>")
    if v is None:
        return "—"
    if math.isinf(v):
        return "∞"
    return f"{v:.2f}" if ratio else f"{v:.3g}"


def heatmap_figure(study: Study, rows: Sequence[Mapping[str, Any]], metric: str,
                   axes: tuple[str, str] | None = None):
    """Plotly heatmaps of ``metric`` (its benefit ratio with a partner: blue < 1, the
    appendage helps; red > 1) over ``axes``, one panel per value of the other grid keys."""
    import plotly.graph_objects as go
    from plotly.subplots import make_subplots

    axes = axes or study.axes
    combos = panels(study, axes)
    n = len(combos)
    cols = min(n, 4 if n != 6 else 3)
    nrows = math.ceil(n / cols)
    titles = [_panel_label(c) if c else metric for c in combos]
    fig = make_subplots(rows=nrows, cols=cols, subplot_titles=titles,
                        horizontal_spacing=0.06, vertical_spacing=min(0.12, 0.6 / nrows))
    ratio = study.partner
    for j, where in enumerate(combos):
        d = heatmap_data(study, rows, metric, axes, where)
        z = [[None if v is None else (min(v, RATIO_CLIP) if ratio else v) for v in line]
             for line in d["z"]]
        text = [[cell_text(v, ratio, st) for v, st in zip(line, sts)]
                for line, sts in zip(d["z"], d["status"])]
        fig.add_trace(go.Heatmap(
            x=[_label(v) for v in d["x"]], y=[_label(v) for v in d["y"]], z=z, text=text,
            texttemplate="%{text}", colorscale="RdBu_r" if ratio else "Viridis",
            zmin=0.0 if ratio else None, zmax=RATIO_CLIP if ratio else None,
            zmid=1.0 if ratio else None, showscale=j == 0, xgap=1, ygap=1,
            hovertemplate=f"{axes[0]} = %{{x}}<br>{axes[1]} = %{{y}}<br>{d['column']} = "
                          "%{text}<extra></extra>",
            colorbar={"title": "ours / partner" if ratio else metric}),
            row=j // cols + 1, col=j % cols + 1)
        fig.update_xaxes(title_text=axes[0], type="category", row=j // cols + 1,
                         col=j % cols + 1)
        fig.update_yaxes(title_text=axes[1], type="category", row=j // cols + 1,
                         col=j % cols + 1)
    what = (f"benefit in {metric}: ours / partner's (< 1: the appendage helps)" if ratio
            else metric)
    fig.update_layout(title=f"{study.name}: {what}", height=max(360, 300 * nrows),
                      margin={"t": 90, "l": 60, "r": 30})
    fig.update_annotations(font_size=12)
    return fig


def summary_table(study: Study, rows: Sequence[Mapping[str, Any]],
                  metric: str) -> list[dict[str, Any]]:
    """Per grid key and value (and ``all``): points with a figure of ``metric``, the
    shares where the appendage helps (ratio < 1 − BENEFIT_TIE) and hurts (> 1 +
    BENEFIT_TIE), and the median ratio (without a partner: the metric's median)."""
    column = metric_column(study, metric)
    keys = list(study.grid)
    parsed = [(dict(zip(keys, _row_point(study, r))), r.get(column)) for r in rows]

    def line(key: str, value: Any, values: list[float]) -> dict[str, Any]:
        finite = [v for v in values if not math.isinf(v)]
        med = statistics.median(values) if values else None
        return {"key": key, "value": value, "points": len(values),
                "helps": _share(values, "helps", study.partner),
                "hurts": _share(values, "hurts", study.partner),
                "median": med, "finite_median": statistics.median(finite) if finite else None}

    out = [line("all", "", [float(v) for _, v in parsed if v is not None])]
    for key in keys:
        if len(study.grid[key]) < 2:
            continue
        for value in study.grid[key]:
            out.append(line(key, value, [float(v) for p, v in parsed
                                         if v is not None and _same(p[key], value)]))
    return out


def panel_table(study: Study, rows: Sequence[Mapping[str, Any]]) -> list[dict[str, Any]]:
    """Per heatmap panel (a combination of the grid keys other than the axes): for every
    report metric the points with a figure, the share where the appendage helps, where it
    hurts, and the median — the heatmaps in numbers."""
    keys = list(study.grid)
    parsed = [(dict(zip(keys, _row_point(study, r))), r) for r in rows]
    out = []
    for where in panels(study) or [{}]:
        mine = [r for p, r in parsed if all(_same(p[k], v) for k, v in where.items())]
        entry: dict[str, Any] = {"panel": where}
        for metric in study.metrics:
            column = metric_column(study, metric)
            values = [float(r[column]) for r in mine if r.get(column) is not None]
            entry[column] = {
                "points": len(values),
                "helps": _share(values, "helps", study.partner),
                "hurts": _share(values, "hurts", study.partner),
                "median": statistics.median(values) if values else None}
        out.append(entry)
    return out


def panel_text(study: Study, rows: Sequence[Mapping[str, Any]]) -> str:
    """:func:`panel_table` as text: a line per panel, ``helps/hurts median`` per metric."""
    table = panel_table(study, rows)
    columns = [metric_column(study, m) for m in study.metrics]
    width = max([5] + [len(_panel_label(t["panel"])) for t in table]) + 2
    head = f"{'panel':<{width}}" + "".join(f"{c.removeprefix('benefit.'):>26}" for c in columns)
    sub = f"{'':<{width}}" + "".join(f"{'helps hurts median':>26}" if study.partner
                                     else f"{'median':>26}" for _ in columns)
    lines = [head, sub]
    for t in table:
        cells = []
        for c in columns:
            e = t[c]
            med = cell_text(e["median"], study.partner)
            cells.append(f"{_pct(e['helps']):>5} {_pct(e['hurts']):>5} {med:>6}"
                         if study.partner else med)
        lines.append(f"{_panel_label(t['panel']):<{width}}" + "".join(f"{c:>26}" for c in cells))
    return "\n".join(lines)


def _panel_label(where: Mapping[str, Any]) -> str:
    return " · ".join(_label(v) if isinstance(v, str) else f"{k.split('.')[-1]} {_label(v)}"
                      for k, v in where.items()) or "all"


def summary_text(study: Study, rows: Sequence[Mapping[str, Any]]) -> str:
    """The summary tables of every report metric, as text."""
    blocks = []
    for metric in study.metrics:
        table = summary_table(study, rows, metric)
        head = (f"{metric_column(study, metric)}" + (" (ours / partner; < 1: the appendage "
                                                     "helps)" if study.partner else ""))
        lines = [head, f"{'grid key':<22}{'value':>12}{'points':>8}"
                 + (f"{'helps':>8}{'hurts':>8}" if study.partner else "") + f"{'median':>10}"]
        for r in table:
            shares = (f"{_pct(r['helps']):>8}{_pct(r['hurts']):>8}" if study.partner else "")
            lines.append(f"{r['key']:<22}{_label(r['value']):>12}{r['points']:>8}{shares}"
                         f"{cell_text(r['median'], study.partner):>10}")
        blocks.append("\n".join(lines))
    if study.axes and panels(study):
        blocks.append(f"by panel (over {study.axes[0]} × {study.axes[1]}):\n"
                      + panel_text(study, rows))
    return "\n\n".join(blocks)


def json_safe(value: Any) -> Any:
    """``value`` with non-finite floats as JSON can hold them: "inf", "-inf", None (NaN)."""
    if isinstance(value, float) and not math.isfinite(value):
        return "inf" if value > 0 else ("-inf" if value < 0 else None)
    if isinstance(value, dict):
        return {k: json_safe(v) for k, v in value.items()}
    if isinstance(value, list):
        return [json_safe(v) for v in value]
    return value


def _pct(v: float | None) -> str:
    return "—" if v is None else f"{v:.0%}"


def _summary_html(study: Study, rows: Sequence[Mapping[str, Any]]) -> str:
    from html import escape

    parts = []
    for metric in study.metrics:
        table = summary_table(study, rows, metric)
        head = "<tr><th>grid key</th><th>value</th><th>points</th>" + (
            "<th>helps</th><th>hurts</th>" if study.partner else "") + "<th>median</th></tr>"
        body = "".join(
            f"<tr><td>{escape(r['key'])}</td><td>{escape(_label(r['value']))}</td>"
            f"<td>{r['points']}</td>"
            + (f"<td>{_pct(r['helps'])}</td><td>{_pct(r['hurts'])}</td>" if study.partner
               else "")
            + f"<td>{escape(cell_text(r['median'], study.partner))}</td></tr>" for r in table)
        parts.append(f"<h3>{escape(metric_column(study, metric))}</h3>"
                     f"<table>{head}{body}</table>")
    if study.axes and panels(study):
        parts.append(f"<h3>By panel (over {escape(study.axes[0])} × {escape(study.axes[1])})"
                     f"</h3><pre>{escape(panel_text(study, rows))}</pre>")
    return "\n".join(parts)


def write_report(result: StudyResult, folder: str | Path) -> Path:
    """``report.html``: the heatmaps of every report metric and the summary tables."""
    from html import escape

    study, rows = result.study, result.rows
    path = Path(folder) / "report.html"
    figures = []
    if study.axes:
        for i, metric in enumerate(study.metrics):
            fig = heatmap_figure(study, rows, metric)
            figures.append(fig.to_html(full_html=False, include_plotlyjs=i == 0))
    statuses = ", ".join(f"{k} {v}" for k, v in sorted(result.statuses.items()))
    done = f"{len(rows)} of {len(study.points())} grid points"
    note = ("" if len(rows) == len(study.points())
            else " — incomplete: <code>workbench sweep … --resume</code> runs the rest")
    partner = ("Each point is flown by the appendage vehicle and by its conventional partner "
               "with the same settings; a cell is ours / partner's (blue &lt; 1: the appendage "
               "helps; ∞: ours did not settle while the partner's did; 0: the reverse; "
               "div.: ours diverged (ratio ∞); — no figure). Colours are clipped at 2."
               if study.partner else "")
    html = f"""<!DOCTYPE html><html><head><meta charset="utf-8">
<title>{escape(study.name)}</title>
<style>body{{font-family:sans-serif;margin:2em}} table{{border-collapse:collapse;margin:1em 0}}
td,th{{border:1px solid #ccc;padding:2px 8px;text-align:right}}</style></head><body>
<h1>{escape(study.name)}</h1><p>{escape(study.description)}</p>
<p>{done}{note}; statuses: {escape(statuses)}. {partner}</p>
{''.join(figures)}
<h2>Summary</h2>{_summary_html(study, rows)}
</body></html>"""
    tmp = path.with_name(path.name + ".tmp")
    tmp.write_text(html, encoding="utf-8")
    os.replace(tmp, path)
    return path


# -- shipped studies and the browser's design studies ---------------------------------------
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


BODY_ANGLE = {"birotor_appendage": "theta1", "quadrotor_appendage": "theta"}
"""The initial tilt a design study varies, per appendage vehicle."""
DESIGN_AXES = ("appendage mass", "appendage length", "torque limit", "initial tilt")
"""The browser's design-study axes (:func:`design_study`)."""


def design_axis_key(axis: str, model: str) -> str:
    """The dotted scenario key of a design-study axis for ``model``."""
    keys = {"appendage mass": "params.m", "appendage length": "params.l",
            "torque limit": "limits.tau_max",
            "initial tilt": f"initial.{BODY_ANGLE.get(model, 'theta1')}"}
    if axis not in keys:
        raise ConfigError("axis", f"unknown design axis {axis!r}{did_you_mean(axis, keys)}; "
                          f"axes: {', '.join(DESIGN_AXES)}")
    return keys[axis]


def design_study(scenario: Mapping[str, Any], axes: Mapping[str, Sequence[Any]], *,
                 metric: str = "x.settling_time", name: str = "design study") -> Study:
    """The browser's design study: two axes of :data:`DESIGN_AXES` (or dotted keys) with
    their values over the session's scenario, flown with the partner.

    ``run_study(design_study(...), pool=workers, progress=..., cancel=event)`` runs it;
    ``result.figure(metric)`` or :func:`heatmap_data` draws it; ``study.cell({key:
    value, …})`` gives a clicked cell's scenario and its partner's.
    """
    model = scenario.get("model", "birotor_appendage")
    if len(axes) != 2:
        raise ConfigError("axes", f"a design study has two axes, got {len(axes)}")
    grid = {}
    for axis, values in axes.items():
        key = axis if "." in axis else design_axis_key(axis, model)
        grid[key] = [float(v) if isinstance(v, int) and not isinstance(v, bool) else v
                     for v in values]
    keys = list(grid)
    return Study.from_dict({"base": dict(scenario), "grid": grid,
                            "study": {"partner": True, "axes": keys, "metrics": [metric],
                                      "name": name}}, source=name)
