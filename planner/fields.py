"""Validation of map fields, shared by planar and 3-D maps (thesis-notes §14.1, §14.6).

Every error names its field (``bounds``, ``obstacles[2]``, ``start[1]`` …) and the allowed
range, in one line. The axis names (``("x", "z")`` planar, ``("x", "y", "z")`` 3-D) make the
same checks speak of the right coordinates.
"""

from __future__ import annotations

import json
import math
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

import numpy as np

from models.errors import ConfigError, reject_unknown

__all__ = ["MAP_KEYS", "REQUIRED_KEYS", "box_bounds", "fmt", "free_point", "map_fields",
           "number", "numbers", "read_json", "sequence", "text", "workspace_bounds"]

MAP_KEYS = ("name", "description", "bounds", "obstacles", "start", "goal")
REQUIRED_KEYS = ("bounds", "start", "goal")


def fmt(v: float) -> str:
    """A coordinate as the messages show it."""
    return f"{v:g}"


def number(value: Any, fld: str) -> float:
    """A finite number (metres), else ConfigError naming ``fld``."""
    if isinstance(value, bool) or not isinstance(value, (int, float, np.integer, np.floating)):
        raise ConfigError(fld, f"must be a finite number (metres), got {value!r}")
    out = float(value)
    if not math.isfinite(out):
        raise ConfigError(fld, f"must be a finite number (metres), got {value!r}")
    return out


def sequence(value: Any) -> bool:
    """Whether ``value`` is a list-like of items (not a string or a mapping)."""
    return (not isinstance(value, (str, bytes, Mapping))
            and isinstance(value, (Sequence, np.ndarray)))


def numbers(value: Any, fld: str, n: int, what: str) -> tuple[float, ...]:
    """Exactly ``n`` finite numbers; ``what`` describes them (``"[x, z]"``)."""
    if not sequence(value):
        raise ConfigError(fld, f"must be a list of {n} numbers {what}, got {value!r}")
    if len(value) != n:
        raise ConfigError(fld, f"must have exactly {n} numbers {what}, got {len(value)}")
    return tuple(number(v, f"{fld}[{k}]") for k, v in enumerate(value))


def text(value: Any, fld: str) -> str:
    """A string, else ConfigError naming ``fld``."""
    if not isinstance(value, str):
        raise ConfigError(fld, f"must be a string, got {value!r}")
    return value


def _layout(axes: Sequence[str]) -> str:
    return "[" + ", ".join(f"{a}min, {a}max" for a in axes) + "]"


def _ordered(b: Sequence[float], fld: str, axes: Sequence[str], prefix: str) -> None:
    for i, a in enumerate(axes):
        lo, hi = b[2 * i], b[2 * i + 1]
        if not lo < hi:
            raise ConfigError(fld, f"{prefix}needs {a}min < {a}max, got {a}min={fmt(lo)}, "
                                   f"{a}max={fmt(hi)}")


def workspace_bounds(value: Any, axes: Sequence[str]) -> tuple[float, ...]:
    """The ``bounds`` field: ``2·len(axes)`` numbers, each axis' min below its max."""
    b = numbers(value, "bounds", 2 * len(axes), _layout(axes))
    _ordered(b, "bounds", axes, "")
    return b


def _span(b: Sequence[float], axes: Sequence[str], brackets: str = "[]") -> str:
    o, c = brackets
    return ", ".join(f"{a} in {o}{fmt(b[2 * i])}, {fmt(b[2 * i + 1])}{c}"
                     for i, a in enumerate(axes))


def check_inside(b: Sequence[float], fld: str, W: Sequence[float], axes: Sequence[str]) -> None:
    """An obstacle's bounding box ``b`` must lie in the workspace ``W``."""
    if any(b[2 * i] < W[2 * i] or b[2 * i + 1] > W[2 * i + 1] for i in range(len(axes))):
        shown = " x ".join(f"[{fmt(b[2 * i])}, {fmt(b[2 * i + 1])}]" for i in range(len(axes)))
        raise ConfigError(fld, f"obstacle {shown} leaves the bounds; allowed {_span(W, axes)}")


def box_bounds(value: Any, fld: str, W: Sequence[float], axes: Sequence[str],
               what: str) -> tuple[float, ...]:
    """A box obstacle: ``2·len(axes)`` numbers, not degenerate, inside ``W``; ``what`` is
    ``"rectangle"`` or ``"box"``."""
    b = numbers(value, fld, 2 * len(axes), _layout(axes))
    _ordered(b, fld, axes, f"degenerate {what}: ")
    check_inside(b, fld, W, axes)
    return b


def free_point(value: Any, fld: str, W: Sequence[float], axes: Sequence[str]
               ) -> tuple[float, ...]:
    """``start`` / ``goal``: ``len(axes)`` numbers strictly inside ``W`` (obstacles are the
    map's own check)."""
    q = numbers(value, fld, len(axes), "[" + ", ".join(axes) + "]")
    if not all(W[2 * i] < q[i] < W[2 * i + 1] for i in range(len(axes))):
        raise ConfigError(fld, f"{point_text(q)} is outside the bounds; allowed "
                               f"{_span(W, axes, '()')}, strictly inside")
    return q


def point_text(q: Sequence[float]) -> str:
    """``(x, z)`` / ``(x, y, z)`` as the messages show it."""
    return "(" + ", ".join(fmt(float(v)) for v in q) + ")"


def in_obstacle_error(q: Sequence[float], fld: str, k: int, where: str) -> ConfigError:
    """The error for a start or goal inside (or on) ``obstacles[k]``."""
    return ConfigError(fld, f"{point_text(q)} lies in obstacles[{k}] ({where}); it must be a "
                            "free point (outside every obstacle, not on its edge)")


def map_fields(d: Any) -> dict[str, Any]:
    """The keyword arguments of a map class from its JSON-like dictionary: a JSON object with
    no unknown keys and the required ones."""
    if not isinstance(d, Mapping):
        raise ConfigError("map", f"must be a JSON object with keys {', '.join(MAP_KEYS)}, got "
                                 f"{type(d).__name__}")
    reject_unknown(d, MAP_KEYS, "")
    for key in REQUIRED_KEYS:
        if key not in d:
            raise ConfigError(key, f"missing; required keys are {', '.join(REQUIRED_KEYS)}")
    return {"bounds": d["bounds"], "obstacles": d.get("obstacles", ()), "start": d["start"],
            "goal": d["goal"], "name": d.get("name", ""),
            "description": d.get("description", "")}


def read_json(path: str | Path) -> Any:
    """A map file's JSON; an unnamed map is named after the file stem."""
    path = Path(path)
    try:
        raw = path.read_text(encoding="utf-8")
    except OSError as exc:
        raise ConfigError("map", f"cannot read map file {path}: {exc.strerror or exc}") from exc
    try:
        data = json.loads(raw)
    except json.JSONDecodeError as exc:
        raise ConfigError("map", f"{path} is not valid JSON: {exc}") from exc
    if isinstance(data, dict) and "name" not in data:
        data = {"name": path.stem, **data}
    return data
