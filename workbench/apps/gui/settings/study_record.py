"""The design study a session keeps (:class:`StudyRecord`): what it varied, over which
scenario, and its rows as the browser keeps them; written to and checked from an exported
session's ``study_result``."""

from __future__ import annotations

import copy
import math
from dataclasses import dataclass, field
from typing import Any, Mapping

from models import ConfigError
from models.errors import reject_unknown, whole_number

from ....batch import study
from .study import axis_label, check_study, design_study, study_metrics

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

