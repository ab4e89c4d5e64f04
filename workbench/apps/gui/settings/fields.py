"""The range of one control and the check every number a browser sends goes through:
clipped to the range with a warning naming the field, refused if it is not a number."""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

from models import ConfigError


@dataclass(frozen=True)
class FieldRange:
    """The allowed range of one control, in the unit the control shows."""

    low: float
    high: float
    unit: str = ""
    integer: bool = False

    def describe(self) -> str:
        unit = f" {self.unit}" if self.unit else ""
        return f"[{self.low:g}, {self.high:g}]{unit}"


def check_number(field_name: str, value: Any, rng: FieldRange) -> tuple[float, str | None]:
    """``value`` clipped to ``rng`` and the warning to show, if any.

    Raises
    ------
    ConfigError
        If ``value`` is not a finite number.
    """
    if isinstance(value, bool) or not isinstance(value, (int, float)):
        raise ConfigError(field_name, f"must be a number in {rng.describe()}, got {value!r}")
    v = float(value)
    if not math.isfinite(v):
        raise ConfigError(field_name, f"must be a finite number in {rng.describe()}, got {v}")
    clipped = min(max(v, rng.low), rng.high)
    if rng.integer:
        clipped = float(round(clipped))
    if clipped != v:
        return clipped, (f"{field_name}: {v:g} is outside the allowed range {rng.describe()}; "
                         f"using {clipped:g}")
    return v, None
