"""The scenario's ``[reference]``: set points, time tables and trajectories, checked and turned
into a :class:`controllers.reference.Reference` (SI).

Forms (units as ``[initial]``: m, degrees, deg/s; times in s)::

    [reference]
    x = 1.0                                              # a step: a set point, as before
    z = { t = [0, 2, 4, 6], value = [0, 0.5, 0.5, 0] }   # piecewise linear in time
    trajectory = "figure8"                               # or "path/to/file.csv"

A trajectory is a CSV file: a header row with ``t`` and state names, one row per time
(``t`` strictly increasing), lines starting with ``#`` are comments. Its values are in the
units of ``[initial]``. It is read as a table per column, with the same rules as the tables
above (linear in between, held beyond the ends, the rates of moving positions and angles
derived from the slopes unless a rate column is given). A column naming a state the vehicle
does not have but another vehicle of the workbench has (``y`` on a planar vehicle, ``theta2``
on the conventional bi-rotor) is skipped, so that one file serves every vehicle and a
comparison partner flies the same file; a column that names no state at all is an error.

``trajectory`` is a path when it ends in ``.csv`` or contains a ``/`` (relative to the working
directory), else the name of a shipped trajectory (``static/trajectories/<name>.csv``):

* ``ramp`` — x from 0 to 2 m at 0.4 m/s between t = 1 s and 6 s, then held;
* ``figure8`` — a figure-8 in the x–z plane over 16 s: x = 0.5 sin(2φ), z = 0.5 (1 − cos φ),
  φ = 2π t / 16 s (1 m tall, 1 m wide, at most 0.4 m/s), sampled every 0.1 s;
* ``waypoints`` — a tour of four waypoints in x, y, z (1.5 m sides, 0.5 m in z) with 1 s holds,
  back at the start at t = 16 s; planar vehicles fly its x–z projection.

``z`` is each vehicle's own axis: up for the planar vehicles, down for the 3-D ones, whose
Table 6.7 bound z ≥ 0 keeps them at or below their start; the shipped trajectories keep
z ≥ 0, so both fly them within their bounds (the 3-D vehicles mirrored in height).
"""

from __future__ import annotations

import csv
import io
import math
from pathlib import Path
from typing import Any, Mapping

import numpy as np

import models
import static
from controllers.reference import Reference
from models import ConfigError, Model
from models.errors import did_you_mean, reject_unknown

TRAJECTORY_DIR = static.folder("trajectories")
"""Folder of the shipped trajectories (``static/trajectories/*.csv``), through the package."""
TRAJECTORY_KEY = "trajectory"
MAX_TRAJECTORY_BYTES = 1_000_000
MAX_ROWS = 100_000
"""Largest trajectory (rows): ample for an hour at 0.05 s."""
TABLE_KEYS = ("t", "value")
MAX_VALUE = 1e6
"""Largest |value| of a reference (m, degrees, deg/s), as ``[initial]``'s."""

ALL_STATES = frozenset(n for spec in models.SPECS.values() for n in spec.state_names)
"""Every state name of every vehicle: a trajectory column may name any of them."""


def shipped_trajectories() -> tuple[str, ...]:
    """Names of the shipped trajectories (``static/trajectories/<name>.csv``)."""
    return tuple(sorted(p.stem for p in TRAJECTORY_DIR.glob("*.csv")))


def trajectory_path(value: Any, field: str = f"reference.{TRAJECTORY_KEY}") -> Path:
    """The file a ``trajectory`` value names: a path (``.csv`` or with a ``/``), or a shipped
    trajectory by name.

    Raises
    ------
    ConfigError
        ``field`` for a value that is not a string, a missing file, an unknown name.
    """
    if not isinstance(value, str) or not value:
        raise ConfigError(field, f'must be the name of a shipped trajectory '
                          f'({", ".join(shipped_trajectories())}) or a path to a .csv file, '
                          f"got {value!r:.60}")
    if value.lower().endswith(".csv") or "/" in value or "\\" in value:
        path = Path(value)
        if not path.is_file():
            raise ConfigError(field, f"no such file: {value}")
        return path
    shipped = shipped_trajectories()
    if value not in shipped:
        raise ConfigError(field, f"no shipped trajectory {value!r}{did_you_mean(value, shipped)}"
                          f"; shipped: {', '.join(shipped)} (or give a path to a .csv file)")
    return TRAJECTORY_DIR / f"{value}.csv"


def read_trajectory(value: Any, field: str = f"reference.{TRAJECTORY_KEY}"
                    ) -> dict[str, list[float]]:
    """The columns of a trajectory file (``t`` and state names, in the file's units), checked
    for shape: a header, numbers only, every row as long as the header.

    Raises
    ------
    ConfigError
        ``field``: no such file or name, too large, not UTF-8, no header or no ``t`` column,
        a repeated column, a cell that is not a finite number, a short or long row.
    """
    path = trajectory_path(value, field)
    if path.stat().st_size > MAX_TRAJECTORY_BYTES:
        raise ConfigError(field, f"{path} is larger than {MAX_TRAJECTORY_BYTES} bytes")
    try:
        text = path.read_text(encoding="utf-8")
    except UnicodeDecodeError:
        raise ConfigError(field, f"{path} is not UTF-8 text") from None
    lines = [line for line in text.splitlines() if line.strip() and not line.lstrip()
             .startswith("#")]
    rows = list(csv.reader(io.StringIO("\n".join(lines))))
    if not rows:
        raise ConfigError(field, f"{path.name}: no header row (t and state names)")
    header = [h.strip() for h in rows[0]]
    if "t" not in header:
        raise ConfigError(field, f"{path.name}: the header {','.join(header)[:80]!r} has no "
                          "column t (s)")
    for name in header:
        if header.count(name) > 1:
            raise ConfigError(field, f"{path.name}: column {name!r} appears twice")
    if len(rows) - 1 > MAX_ROWS:
        raise ConfigError(field, f"{path.name}: {len(rows) - 1} rows; at most {MAX_ROWS}")
    columns: dict[str, list[float]] = {name: [] for name in header}
    for number, row in enumerate(rows[1:], start=2):
        if len(row) != len(header):
            raise ConfigError(field, f"{path.name}, row {number}: {len(row)} cells for "
                              f"{len(header)} columns")
        for name, cell in zip(header, row):
            try:
                v = float(cell)
            except ValueError:
                v = math.nan
            if not math.isfinite(v):
                raise ConfigError(field, f"{path.name}, row {number}, column {name}: "
                                  f"{cell.strip()[:40]!r} is not a finite number")
            columns[name].append(v)
    if not columns["t"]:
        raise ConfigError(field, f"{path.name}: no rows after the header")
    return columns


def _to_si(model: Model, name: str, values: list[float]) -> list[float]:
    return [math.radians(v) for v in values] if model.is_angle(name) else list(values)


def check_reference(model: Model, table: Mapping[str, Any], field: str = "reference"
                    ) -> dict[str, Any]:
    """``[reference]`` in plain, normalized form (numbers as floats, tables as lists of
    floats, the trajectory's name or path as given), after building it once: every error
    a :func:`build_reference` would raise is raised here, naming its field."""
    out: dict[str, Any] = {}
    for name, entry in table.items():
        if name == TRAJECTORY_KEY:
            out[name] = entry
        elif isinstance(entry, Mapping):
            reject_unknown(entry, TABLE_KEYS, f"{field}.{name}.")
            out[name] = {k: ([_plain(v) for v in entry[k]] if isinstance(entry[k], list)
                             else entry[k]) for k in entry}
        else:
            out[name] = _plain(entry)
    build_reference(model, out, field=field)
    return out


def _plain(v: Any) -> Any:
    """An int as float (so that a file reads back as written); anything else as given (the
    Reference's checks name it)."""
    return float(v) if isinstance(v, int) and not isinstance(v, bool) else v


def build_reference(model: Model, table: Mapping[str, Any], *, field: str = "reference",
                    base: np.ndarray | None = None) -> Reference:
    """The :class:`~controllers.reference.Reference` of ``[reference]`` (module doc) for
    ``model``, SI; states named nowhere stay at ``base`` (default the hover trim).

    Raises
    ------
    ConfigError
        Naming the field: ``reference.<state>`` (unknown state, not a number, range),
        ``reference.<state>.t`` / ``.value`` (a table), ``reference.trajectory`` (the file) and
        ``reference.trajectory.<column>``.
    """
    spec: dict[str, Any] = {}
    for name, entry in table.items():
        if name == TRAJECTORY_KEY:
            continue
        if name not in model.state_names:
            raise ConfigError(f"{field}.{name}", f"unknown state for {model.name}"
                              f"{did_you_mean(name, model.state_names + (TRAJECTORY_KEY,))}; "
                              f"states are {', '.join(model.state_names)} (or trajectory)")
        if isinstance(entry, Mapping):
            value = entry.get("value")
            if isinstance(value, list) and all(_is_number(v) for v in value):
                _in_range(f"{field}.{name}.value", value)
                value = _to_si(model, name, value)
            spec[name] = {**entry, "value": value} if "value" in entry else dict(entry)
        else:
            if not _is_number(entry) or abs(entry) > MAX_VALUE:
                raise ConfigError(f"{field}.{name}", f"must be a number in [-{MAX_VALUE:g}, "
                                  f"{MAX_VALUE:g}] "
                                  "(m, degrees, deg/s) or a table {t = [...], value = [...]}, "
                                  f"got {entry!r:.60}")
            spec[name] = math.radians(entry) if model.is_angle(name) else float(entry)
    trajectory = None
    if TRAJECTORY_KEY in table:
        where = f"{field}.{TRAJECTORY_KEY}"
        columns = read_trajectory(table[TRAJECTORY_KEY], where)
        trajectory = {"t": columns.pop("t")}
        for name, values in columns.items():
            if name in model.state_names:
                _in_range(f"{where}.{name}", values)
                trajectory[name] = _to_si(model, name, values)
            elif name not in ALL_STATES:
                hint = did_you_mean(name, ALL_STATES)
                raise ConfigError(f"{where}.{name}", f"unknown state{hint}; a trajectory's "
                                  "columns are t and state names")
        if len(trajectory) == 1:
            raise ConfigError(where, f"names none of {model.name}'s states (its columns: "
                              f"{', '.join(columns)}; states are {', '.join(model.state_names)})")
    return Reference.build(model, spec, trajectory=trajectory, base=base, field=field)


def _in_range(field: str, values: list[float]) -> None:
    worst = max((abs(v) for v in values), default=0.0)
    if worst > MAX_VALUE:
        raise ConfigError(field, f"{worst:g} is outside the allowed range [-{MAX_VALUE:g}, "
                          f"{MAX_VALUE:g}] (m, degrees, deg/s)")


def _is_number(v: Any) -> bool:
    return (isinstance(v, (int, float)) and not isinstance(v, bool)
            and math.isfinite(v))
