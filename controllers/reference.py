"""References that move: the state a controller should follow, r(t), by state name.

Three sources, evaluated alike — linear between breakpoints, held beyond the ends:

* a constant per state (a step: a set point away from the initial state, as before);
* a table per state: ``t`` (s) strictly increasing and ``value`` (SI) of the same length;
* a sampled trajectory: a column ``t`` and columns by state name, sharing that time base (the
  engine reads a CSV or a shipped trajectory into it).

States named nowhere stay at the base (the hover trim).

Rates. The second half of every state vector holds the rates of the first half, in order
(the models' ``STATE_NAMES``: x, z, θ1, ẋ, ż, θ̇1 for the bi-rotor). Where a position or angle
moves and the reference does not give its rate, the rate reference is the table's slope:
piecewise constant, the slope of the segment that starts at or before t (so the slope at a
breakpoint is the one after it), zero beyond the ends. Without it the rate weight of an LQR or
MPC cost pulls towards rest while the position weight pulls along the ramp, and the vehicle
lags a ramp of slope v by a distance proportional to v. ``derive_rates=False`` leaves those
rates at the base.

>>> import models
>>> from controllers.reference import Reference
>>> p1 = models.get("birotor")
>>> r = Reference.build(p1, {"x": {"t": [0, 2], "value": [0, 1]}, "z": 0.5})
>>> r.at(1.0)[[0, 1, 3]].tolist()   # x, z and the derived x_dot
[0.5, 0.5, 0.5]
>>> r.window(0.0, 0.5, 3)[:, 0].tolist()   # x at 0.5, 1.0, 1.5 s
[0.25, 0.5, 0.75]
"""

from __future__ import annotations

import math
from typing import Any, Mapping, Sequence

import numpy as np

from models import ConfigError, Model
from models.errors import did_you_mean, reject_unknown


class Reference:
    """r(t) (n,) in model state order, SI.

    Parameters
    ----------
    state_names : sequence of str
        The model's state order (n names; the second half the rates of the first).
    base : (n,) array
        The value of every state no table names (usually the hover trim).
    tables : mapping state index -> (t (m,), value (m,))
        Piecewise-linear tables, ``t`` strictly increasing (not checked here: use
        :meth:`build` for checked input). A table of one point is a constant.
    derive_rates : bool
        Give a moving position or angle without a table for its rate the table's slope as
        rate reference (module doc).

    Attributes
    ----------
    moving : bool
        False when r(t) is the same at every t (then :attr:`value` is it).
    moving_states : tuple of int
        Indices of the states whose reference follows a table or a derived slope (empty
        when ``moving`` is False), in state order.
    value : (n,) array
        r(0).
    """

    def __init__(self, state_names: Sequence[str], base: np.ndarray,
                 tables: Mapping[int, tuple[np.ndarray, np.ndarray]] | None = None, *,
                 derive_rates: bool = True) -> None:
        self.state_names = tuple(state_names)
        n = len(self.state_names)
        self.base = np.asarray(base, float).copy()
        if self.base.shape != (n,):
            raise ValueError(f"base must have shape ({n},), got {self.base.shape}")
        self._tables: list[tuple[int, np.ndarray, np.ndarray]] = []
        self._slopes: list[tuple[int, np.ndarray, np.ndarray]] = []
        given = set()
        for i, (t, v) in sorted((tables or {}).items()):
            t, v = np.asarray(t, float), np.asarray(v, float)
            given.add(i)
            if t.size == 1:
                self.base[i] = v[0]
            else:
                self._tables.append((i, t, v))
        half = n // 2
        if derive_rates:
            for i, t, v in self._tables:
                if i < half and i + half not in given:
                    self._slopes.append((i + half, t, np.diff(v) / np.diff(t)))
        self.moving = bool(self._tables)
        self.moving_states = tuple(sorted({i for i, _, _ in self._tables}
                                          | {i for i, _, _ in self._slopes}))
        self.value = self.at(0.0)

    @classmethod
    def constant(cls, state_names: Sequence[str], x_ref: np.ndarray) -> Reference:
        """A set point x_ref (n,) held at every time."""
        return cls(state_names, x_ref)

    @classmethod
    def build(cls, model: Model, spec: Mapping[str, Any] | None = None, *,
              trajectory: Mapping[str, Sequence[float]] | None = None,
              base: np.ndarray | None = None, derive_rates: bool = True,
              field: str = "reference") -> Reference:
        """A checked reference from the scenario's form, SI (the engine converts degrees).

        Parameters
        ----------
        model : Model
            Gives the state names and the default base (its hover).
        spec : mapping state name -> number or {"t": [...], "value": [...]}, optional
            Constants and piecewise-linear tables.
        trajectory : mapping column -> sequence, optional
            A sampled trajectory: column ``"t"`` (s) and columns by state name, all of one
            length. A state may not be both in ``spec`` and here.
        base : (n,) array, optional
            Value of every state named nowhere; default ``model.hover()[0]``.
        derive_rates : bool
            See the class.
        field : str
            Prefix of the fields errors name (``reference.z.t``, ``reference.trajectory.x``).

        Raises
        ------
        ConfigError
            Unknown state, non-finite value, ``t`` not strictly increasing, ``value`` of
            another length than ``t``, unknown table key, a state given twice.
        """
        names = model.state_names
        tables: dict[int, tuple[np.ndarray, np.ndarray]] = {}
        for name, entry in (spec or {}).items():
            where = f"{field}.{name}"
            i = _state(names, name, where)
            if isinstance(entry, Mapping):
                reject_unknown(entry, ("t", "value"), f"{where}.")
                for key in ("t", "value"):
                    if key not in entry:
                        raise ConfigError(f"{where}.{key}", "missing: a table needs both t (s) "
                                          "and value (one per time)")
                t = _times(entry["t"], f"{where}.t")
                tables[i] = (t, _column(entry["value"], f"{where}.value", len(t)))
            else:
                value = _number(entry, where, "a finite number (SI) or a table {t, value}")
                tables[i] = (np.zeros(1), np.array([value]))
        if trajectory is not None:
            where = f"{field}.trajectory"
            if "t" not in trajectory:
                raise ConfigError(f"{where}.t", "a trajectory needs a column t (s)")
            t = _times(trajectory["t"], f"{where}.t")
            for name, column in trajectory.items():
                if name == "t":
                    continue
                i = _state(names, name, f"{where}.{name}")
                if i in tables:
                    raise ConfigError(f"{field}.{name}", "given both on its own and in the "
                                      "trajectory: name each state once")
                tables[i] = (t, _column(column, f"{where}.{name}", len(t)))
        base = model.hover()[0] if base is None else base
        return cls(names, base, tables, derive_rates=derive_rates)

    def at(self, t: float) -> np.ndarray:
        """r(t) (n,), SI, at time t (s)."""
        r = self.base.copy()
        for i, ts, vs in self._tables:
            r[i] = np.interp(t, ts, vs)
        for i, ts, slopes in self._slopes:
            j = int(np.searchsorted(ts, t, side="right")) - 1
            r[i] = slopes[j] if 0 <= j < slopes.size else 0.0
        return r

    def at_many(self, times: np.ndarray) -> np.ndarray:
        """r at each of the times (m,), s: (m, n), SI."""
        times = np.asarray(times, float)
        R = np.tile(self.base, (times.size, 1))
        for i, ts, vs in self._tables:
            R[:, i] = np.interp(times, ts, vs)
        for i, ts, slopes in self._slopes:
            j = np.searchsorted(ts, times, side="right") - 1
            inside = (j >= 0) & (j < slopes.size)
            R[:, i] = np.where(inside, slopes[np.clip(j, 0, slopes.size - 1)], 0.0)
        return R

    def window(self, t0: float, Ts: float, N: int) -> np.ndarray:
        """The reference over a horizon: r(t0 + Ts), …, r(t0 + N·Ts) as (N, n), SI.

        Row i is the target of the predicted state x(i + 1) of an MPC sampled at t0 with
        sample time Ts (s) — what ``preview = true`` hands to the horizon QP."""
        return self.at_many(t0 + Ts * np.arange(1, N + 1))

    def held(self, t0: float, N: int) -> np.ndarray:
        """r(t0) repeated over N stages, (N, n): the horizon without preview."""
        return np.tile(self.at(t0), (N, 1))


def _state(names: Sequence[str], name: str, field: str) -> int:
    if name not in names:
        raise ConfigError(field, f"unknown state {name!r}{did_you_mean(name, names)}; states "
                          f"are {', '.join(names)}")
    return names.index(name)


def _number(value: Any, field: str, what: str = "a finite number (SI)") -> float:
    if isinstance(value, bool) or not isinstance(value, (int, float, np.number)) \
            or not math.isfinite(value):
        raise ConfigError(field, f"must be {what}, got {value!r:.60}")
    return float(value)


def _column(values: Any, field: str, length: int | None = None) -> np.ndarray:
    """A list of finite numbers, of ``length`` entries when given."""
    if isinstance(values, (str, bytes, Mapping)) or not isinstance(values, (Sequence, np.ndarray)):
        raise ConfigError(field, f"must be a list of numbers, got {values!r:.60}")
    out = np.array([_number(v, field, "a list of finite numbers") for v in values], float)
    if length is not None and out.size != length:
        raise ConfigError(field, f"must have as many entries as t ({length}), got {out.size}")
    return out


def _times(values: Any, field: str) -> np.ndarray:
    t = _column(values, field)
    if t.size == 0:
        raise ConfigError(field, "must have at least one entry (s)")
    if np.any(np.diff(t) <= 0):
        j = int(np.argmax(np.diff(t) <= 0))
        raise ConfigError(field, f"must be strictly increasing (s): entry {j + 1} "
                          f"({t[j + 1]:g}) follows {t[j]:g}")
    return t
