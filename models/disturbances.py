"""Disturbance schedules: impulses, steps, gusts and turbulence acting on the body.

A schedule is a list of events, each on one axis of the model's disturbance wrench
(``ModelSpec.disturbance_axes``: forces on the body's centre of gravity along world axes,
torques on the body about its axes; thesis-notes §16). It answers what an integrator needs:

* :meth:`DisturbanceSchedule.wrench` — w(t) in axis order, the sum of the active events;
* :attr:`DisturbanceSchedule.impulses` — (time, wrench impulse) of the instantaneous events;
* :attr:`DisturbanceSchedule.breakpoints` — the event edges an integrator must not step across,
  and :meth:`DisturbanceSchedule.segments`, an interval cut at them.

Event kinds (fields as the scenario's ``[[disturbances]]`` table):

``impulse``
    A momentum change ``magnitude`` (N·s or N·m·s) at ``start``, instantaneous.
``step``
    ``magnitude`` (N or N·m) over [start, start + duration); without ``duration`` it stays on.
``gust``
    The 1 − cos gust: ``magnitude`` · (1 − cos(2π (t − start)/duration))/2 over the duration,
    so it rises smoothly from 0 to its peak ``magnitude`` at mid-duration and back.
``turbulence``
    First-order Gauss–Markov (Ornstein–Uhlenbeck) coloured noise of stationary RMS
    ``magnitude`` and autocorrelation exp(−|τ|/``correlation_time``), sampled once from its
    ``seed`` on a fixed grid of TURBULENCE_STEP from ``start`` by the exact discretization,
    stationary from its first sample (drawn from the stationary law), linear between the grid
    points, active over [start, start + duration). The same seed gives the same series (and a
    longer duration only extends it); without a seed an event takes its index in the list.
"""

from __future__ import annotations

import bisect
import math
from array import array
from dataclasses import dataclass, fields
from typing import Any, Callable, Mapping, Sequence

import numpy as np

from .errors import ConfigError, did_you_mean
from .spec import FORCE_AXES

KINDS = ("impulse", "step", "gust", "turbulence")
FIELDS = ("kind", "axis", "start", "duration", "magnitude", "correlation_time", "seed")
KEYS = {
    "impulse": ("kind", "axis", "start", "magnitude"),
    "step": ("kind", "axis", "start", "duration", "magnitude"),
    "gust": ("kind", "axis", "start", "duration", "magnitude"),
    "turbulence": FIELDS,
}
"""The keys each kind takes."""
REQUIRED = {
    "impulse": ("kind", "axis", "start", "magnitude"),
    "step": ("kind", "axis", "start", "magnitude"),
    "gust": ("kind", "axis", "start", "duration", "magnitude"),
    "turbulence": ("kind", "axis", "start", "duration", "magnitude", "correlation_time"),
}
TURBULENCE_STEP = 1e-3
"""Grid of the turbulence series (s): fine against the plant's 5 ms RK4 steps."""
MIN_CORRELATION_TIME = 0.02
"""Shortest correlation time (s): 20 grid steps, so that the linear interpolation keeps the
RMS within 1 % (its mean variance is (1 − step/(3 correlation_time)) of the process')."""
MAX_TIME = 3600.0
"""Latest start and longest duration (s): one hour, the longest run."""
MAX_MAGNITUDE = 1e4
"""Largest |magnitude| (N, N·m, N·s, N·m·s): far beyond anything the vehicles survive."""
MAX_SEED = 2**32 - 1
EDGE = 1e-9
"""Time tolerance (s): an impulse or edge this close to an interval's end belongs to the next
interval, so that consecutive intervals whose ends differ by rounding apply it exactly once."""


@dataclass(frozen=True)
class Disturbance:
    """One event, in SI units; see the module docstring. ``duration`` is None for an
    impulse and for a step that stays on; ``correlation_time`` and ``seed`` are turbulence
    only (None elsewhere)."""

    kind: str
    axis: str
    start: float
    magnitude: float
    duration: float | None = None
    correlation_time: float | None = None
    seed: int | None = None

    @property
    def end(self) -> float:
        """Where it stops acting (s): ``start`` for an impulse, inf for an endless step."""
        if self.kind == "impulse":
            return self.start
        return math.inf if self.duration is None else self.start + self.duration

    def as_dict(self) -> dict[str, Any]:
        """The event as a ``[[disturbances]]`` table (the keys that are set)."""
        return {f.name: getattr(self, f.name) for f in fields(self)
                if getattr(self, f.name) is not None}


class _Event:
    """A checked event with its axis index and, for turbulence, its sampled series."""

    __slots__ = ("spec", "index", "start", "end", "magnitude", "series", "_list", "value")

    def __init__(self, spec: Disturbance, index: int) -> None:
        self.spec, self.index = spec, index
        self.start, self.end, self.magnitude = spec.start, spec.end, spec.magnitude
        self.series = None
        if spec.kind == "step":
            magnitude = spec.magnitude
            self.value = lambda t: magnitude
        elif spec.kind == "gust":
            self.value = self._gust
        elif spec.kind == "turbulence":
            samples = _gauss_markov(spec.magnitude, spec.correlation_time, spec.duration,
                                    spec.seed)
            self._list = array("d", samples.tobytes())  # fast scalar reads as Python floats
            self.series = np.frombuffer(self._list, dtype=float)  # the same memory, for numpy
            self.value = _interpolator(self.start, self._list)

    def _gust(self, t: float) -> float:
        phase = 2.0 * math.pi * (t - self.start) / self.spec.duration
        return self.magnitude * 0.5 * (1.0 - math.cos(phase))

    def values(self, times: np.ndarray) -> np.ndarray:
        """The smooth value at each time (m,), ignoring the edges (the caller masks them)."""
        kind = self.spec.kind
        if kind == "step":
            return np.full(times.shape, self.magnitude)
        if kind == "gust":
            phase = 2.0 * np.pi * (times - self.start) / self.spec.duration
            return self.magnitude * 0.5 * (1.0 - np.cos(phase))
        s = (times - self.start) / TURBULENCE_STEP
        k = np.clip(np.floor(s).astype(int), 0, len(self.series) - 2)
        a = self.series[k]
        return a + (s - k) * (self.series[k + 1] - a)


def _interpolator(start: float, samples: array) -> Callable[[float], float]:
    """t ↦ the series ``samples`` (on the grid k·TURBULENCE_STEP from ``start``) linearly
    interpolated at t (s), clamped to its first and last interval. A closure over locals: it
    runs at every RK4 stage, where attribute look-ups would cost as much as the arithmetic.
    ``int`` truncates towards zero, which differs from ``floor`` only for −1 < s < 0, where
    both clamp to 0."""
    last, step = len(samples) - 2, TURBULENCE_STEP

    def value(t: float) -> float:
        s = (t - start) / step
        k = int(s)
        k = 0 if k < 0 else last if k > last else k
        a = samples[k]
        return a + (s - k) * (samples[k + 1] - a)

    return value


def _gauss_markov(rms: float, correlation_time: float, duration: float, seed: int) -> np.ndarray:
    """Samples x_k at k·TURBULENCE_STEP, k = 0 … ⌈duration/step⌉ (+1 for interpolation):
    x_0 ~ N(0, rms²), x_k = a x_(k−1) + rms √(1 − a²) ξ_k with a = exp(−step/τ), the exact
    discretization of the stationary process (variance rms², autocorrelation a^k)."""
    from scipy.signal import lfilter  # lazily: it costs a second to import, most runs need none

    n = math.ceil(duration / TURBULENCE_STEP - 1e-9) + 2
    a = math.exp(-TURBULENCE_STEP / correlation_time)
    xi = np.random.default_rng(seed).standard_normal(n)
    xi[1:] *= math.sqrt(1.0 - a * a)
    return lfilter([1.0], [1.0, -a], rms * xi)


class DisturbanceSchedule:
    """The events acting on one model.

    Parameters
    ----------
    events : sequence of mapping or Disturbance
        The ``[[disturbances]]`` tables (or events), in any order; several events add.
    axes : sequence of str
        The model's disturbance axes (``ModelSpec.disturbance_axes``), the order of every
        wrench vector this schedule returns.
    field : str
        How the settings are named in error messages: ``disturbances`` gives
        ``disturbances[1].axis: …``.

    Raises
    ------
    ConfigError
        An event is not well formed: its field names the setting and the allowed values.
    """

    def __init__(self, events: Sequence[Mapping[str, Any] | Disturbance], axes: Sequence[str],
                 field: str = "disturbances") -> None:
        self.axes = tuple(axes)
        if isinstance(events, (str, bytes, Mapping)) or not isinstance(events, Sequence):
            raise ConfigError(field, "must be a list of events ([[disturbances]] tables), got "
                              f"{type(events).__name__}")
        checked = [parse_event(e, self.axes, f"{field}[{i}]", i) for i, e in enumerate(events)]
        self.events: tuple[Disturbance, ...] = tuple(checked)
        self._events = [_Event(e, self.axes.index(e.axis)) for e in checked]
        self._continuous = [e for e in self._events if e.spec.kind != "impulse"]
        n = len(self.axes)
        kicks: dict[float, list[float]] = {}
        for e in self._events:
            if e.spec.kind == "impulse":
                kicks.setdefault(e.start, [0.0] * n)[e.index] += e.magnitude
        self.impulses: tuple[tuple[float, tuple[float, ...]], ...] = tuple(
            (t, tuple(j)) for t, j in sorted(kicks.items()))
        """(time s, wrench impulse in axis order, N·s / N·m·s), by time; simultaneous ones add."""
        edges = {t for t, _ in self.impulses}
        for e in self._continuous:
            edges.add(e.start)
            if math.isfinite(e.end):
                edges.add(e.end)
        self.breakpoints: tuple[float, ...] = tuple(sorted(edges))
        """Event edges (s), sorted: where w(t) may jump or kink, or an impulse acts."""
        self._gaps: dict[int, Callable[[float], list] | None] = {}

    @classmethod
    def none(cls, axes: Sequence[str]) -> DisturbanceSchedule:
        """The empty schedule."""
        return cls([], axes)

    def __len__(self) -> int:
        return len(self.events)

    def __repr__(self) -> str:
        return f"DisturbanceSchedule({[e.as_dict() for e in self.events]!r}, {self.axes!r})"

    # -- the wrench --------------------------------------------------------------------
    def wrench(self, t: float) -> list[float]:
        """w(t) (n_w,) in axis order (N, N·m): the sum of the events acting at t, each over
        [start, end); impulses are not part of it (see :attr:`impulses`)."""
        w = [0.0] * len(self.axes)
        for e in self._continuous:
            if e.start <= t < e.end:
                w[e.index] += e.value(t)
        return w

    def wrench_at(self, times: Sequence[float]) -> np.ndarray:
        """:meth:`wrench` at each time: (m, n_w) array."""
        times = np.asarray(times, float)
        out = np.zeros((times.size, len(self.axes)))
        for e in self._continuous:
            mask = (times >= e.start) & (times < e.end)
            if mask.any():
                out[mask, e.index] += e.values(times[mask])
        return out

    def series(self, index: int) -> np.ndarray:
        """The sampled series of turbulence event ``index`` at k·TURBULENCE_STEP from its
        start (the grid's extra last point included)."""
        e = self._events[index]
        if e.series is None:
            raise ValueError(f"event {index} is a {e.spec.kind}, not turbulence")
        return e.series.copy()

    # -- for integrators ---------------------------------------------------------------
    def segments(self, t0: float, duration: float
                 ) -> list[tuple[float, float, Callable[[float], list] | None,
                                 list[float] | None]]:
        """[t0, t0 + duration) cut at the breakpoints inside it.

        Returns
        -------
        list of (a, b, wrench, kick)
            Offsets a < b from t0 (s; the first a is 0.0 and the last b is ``duration``
            itself), ``wrench(t)`` → w (n_w,) at absolute time t — smooth over the piece, the
            events active on it extended to its closed ends — or None where no event acts,
            and ``kick``, the wrench impulse to apply at a before integrating (or None).
            Impulses at t with t0 − EDGE ≤ t < t0 + duration − EDGE belong to the interval.
        """
        t1 = t0 + duration
        bps = self.breakpoints
        lo = bisect.bisect_left(bps, t0 - EDGE)
        hi = bisect.bisect_left(bps, t1 - EDGE)
        if lo == hi and duration > 2.0 * EDGE:
            # No edge and no impulse in the interval (impulses are breakpoints): one piece
            # inside the lo-th gap between breakpoints, where the same events act throughout.
            return [(0.0, duration, self._gap(lo, t0 + 0.5 * duration), None)]
        cuts = [b - t0 for b in bps[lo:hi] if b > t0 + EDGE]
        edges = [0.0, *cuts, duration]
        kicks: dict[int, list[float]] = {}
        for t, j in self.impulses:
            if t0 - EDGE <= t < t1 - EDGE:
                piece = 0 if t <= t0 + EDGE else 1 + cuts.index(t - t0)
                kicks[piece] = list(j)
        out = []
        for i, (a, b) in enumerate(zip(edges[:-1], edges[1:])):
            mid = t0 + 0.5 * (a + b)
            active = [e for e in self._continuous if e.start <= mid < e.end]
            out.append((a, b, self._piece(active) if active else None, kicks.get(i)))
        return out

    def _gap(self, index: int, mid: float) -> Callable[[float], list] | None:
        """The wrench of the events acting between breakpoints ``index`` − 1 and ``index``
        (``mid`` is a time inside that gap), made once per gap: every hold of a run inside
        it asks for the same one."""
        try:
            return self._gaps[index]
        except KeyError:
            active = [e for e in self._continuous if e.start <= mid < e.end]
            piece = self._gaps[index] = self._piece(active) if active else None
            return piece

    def quiet(self, t0: float, t1: float) -> bool:
        """True if nothing acts on [t0, t1): no event overlaps it and no impulse falls in it."""
        if any(t0 - EDGE <= t < t1 - EDGE for t, _ in self.impulses):
            return False
        return not any(e.start < t1 - EDGE and e.end > t0 + EDGE for e in self._continuous)

    def _piece(self, active: list[_Event]) -> Callable[[float], list]:
        n = len(self.axes)
        terms = [(e.index, e.value) for e in active]
        if len(terms) == 1:  # one event (the common case): no loop at every RK4 stage
            ((index, value),) = terms

            def single(t: float) -> list:
                w = [0.0] * n
                w[index] += value(t)
                return w

            return single

        def wrench(t: float) -> list:
            w = [0.0] * n
            for i, value in terms:
                w[i] += value(t)
            return w

        return wrench


# -- checking one event ----------------------------------------------------------------
def parse_event(entry: Mapping[str, Any] | Disturbance, axes: Sequence[str], field: str,
                index: int = 0) -> Disturbance:
    """A checked :class:`Disturbance` from one ``[[disturbances]]`` table.

    ``field`` names the table in messages (``disturbances[1]``); ``index`` is the seed of a
    turbulence event that gives none. Raises ConfigError naming the offending key.
    """
    if isinstance(entry, Disturbance):
        entry = entry.as_dict()
    if not isinstance(entry, Mapping):
        raise ConfigError(field, "must be a table with kind, axis, start, magnitude, … got "
                          f"{type(entry).__name__}")
    kind = entry.get("kind")
    if kind is None:
        raise ConfigError(f"{field}.kind", f"required; allowed: {', '.join(KINDS)}")
    if not isinstance(kind, str) or kind not in KINDS:
        raise ConfigError(f"{field}.kind", f"unknown kind {kind!r}{did_you_mean(kind, KINDS)}; "
                          f"allowed: {', '.join(KINDS)}")
    for key in entry:
        if key not in FIELDS:
            raise ConfigError(f"{field}.{key}", f"unknown key{did_you_mean(key, FIELDS)}; "
                              f"keys of a {kind}: {', '.join(KEYS[kind])}")
        if key not in KEYS[kind]:
            raise ConfigError(f"{field}.{key}", f"does not apply to kind = {kind!r}"
                              f"{_WHY_NOT[kind]}; keys of a {kind}: {', '.join(KEYS[kind])}")
    for key in REQUIRED[kind]:
        if key not in entry:
            raise ConfigError(f"{field}.{key}", f"required for kind = {kind!r} "
                              f"({_MEANING[key](kind)})")
    axis = entry["axis"]
    if not isinstance(axis, str) or axis not in axes:
        described = ", ".join(f"{a} ({'force' if a in FORCE_AXES else 'torque'})" for a in axes)
        raise ConfigError(f"{field}.axis", f"unknown axis {axis!r}{did_you_mean(axis, axes)}; "
                          f"allowed: {described}")
    start = _number(f"{field}.start", entry["start"], 0.0, MAX_TIME, "s")
    torque = axis not in FORCE_AXES
    unit = {"impulse": "N·m·s" if torque else "N·s"}.get(kind, "N·m" if torque else "N")
    low = 0.0 if kind == "turbulence" else -MAX_MAGNITUDE  # an RMS; elsewhere the sign is
    magnitude = _number(f"{field}.magnitude", entry["magnitude"], low, MAX_MAGNITUDE, unit)
    duration = entry.get("duration")
    if duration is not None:
        duration = _number(f"{field}.duration", duration, 0.0, MAX_TIME, "s", low_open=True)
    tau = seed = None
    if kind == "turbulence":
        tau = _number(f"{field}.correlation_time", entry["correlation_time"],
                      MIN_CORRELATION_TIME, MAX_TIME, "s")
        seed = entry.get("seed", index)
        if isinstance(seed, bool) or not isinstance(seed, int) or not 0 <= seed <= MAX_SEED:
            raise ConfigError(f"{field}.seed", f"must be a whole number in [0, {MAX_SEED}], "
                              f"got {seed!r}")
    return Disturbance(kind, axis, float(start), float(magnitude),
                       None if duration is None else float(duration),
                       None if tau is None else float(tau), seed)


_WHY_NOT = {
    "impulse": " (an impulse acts at its start, instantaneously; its magnitude is the "
               "momentum change)",
    "step": " (correlation_time and seed are turbulence only)",
    "gust": " (correlation_time and seed are turbulence only)",
    "turbulence": "",
}
_MEANING: dict[str, Callable[[str], str]] = {
    "kind": lambda k: ", ".join(KINDS),
    "axis": lambda k: "the axis of the force or torque",
    "start": lambda k: f"s, in [0, {MAX_TIME:g}]",
    "duration": lambda k: f"s, in (0, {MAX_TIME:g}]",
    "magnitude": lambda k: {"impulse": "the momentum change, N·s or N·m·s",
                            "turbulence": "the RMS, N or N·m, ≥ 0"}.get(k, "N or N·m"),
    "correlation_time": lambda k: f"s, in [{MIN_CORRELATION_TIME:g}, {MAX_TIME:g}]",
}


def _number(field: str, value: Any, low: float, high: float, unit: str, *,
            low_open: bool = False) -> float:
    if isinstance(value, bool) or not isinstance(value, (int, float)) or not math.isfinite(value):
        raise ConfigError(field, f"must be a finite number ({unit}), got {value!r}")
    if value > high or value < low or (low_open and value == low):
        raise ConfigError(field, f"{value!r} is outside {'(' if low_open else '['}{low:g}, "
                          f"{high:g}] {unit}")
    return float(value)
