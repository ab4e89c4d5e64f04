"""The view options (a session file's ``view``): the comparison vehicle on or off, the
plotted signals, the playback speed."""

from __future__ import annotations

from typing import Any, Mapping

import models
from models import ConfigError
from models.errors import reject_unknown

from ....engine.scenario import partner_model
from .fields import FieldRange, check_number

SPEED = FieldRange(0.1, 4.0, "×")


def check_view(view: Any, model_name: str) -> tuple[bool, list[str] | None, float]:
    """(compare, signals, speed) of a file's ``view`` table, checked."""
    if not isinstance(view, Mapping):
        raise ConfigError("view", "must be an object with keys compare, signals, speed")
    reject_unknown(view, ("compare", "signals", "speed"), "view.")
    compare = view.get("compare", False)
    if not isinstance(compare, bool):
        raise ConfigError("view.compare", f"must be true or false, got {compare!r}")
    signals = view.get("signals")
    if signals is not None:
        names = set()
        for m in (model_name, partner_model(model_name)):
            names |= set(models.SPECS[m].state_names) | set(models.SPECS[m].input_names)
        if not isinstance(signals, list) or not all(isinstance(n, str) and n in names
                                                    for n in signals):
            raise ConfigError("view.signals", "must be a list of state/input names of "
                              f"{model_name} or its comparison vehicle, got {signals!r}"[:300])
        signals = list(dict.fromkeys(signals))
    speed = 1.0
    if "speed" in view:
        speed, warning = check_number("view.speed", view["speed"], SPEED)
        if warning:
            raise ConfigError("view.speed", f"must be in {SPEED.describe()}, got "
                              f"{view['speed']!r}")
    return compare, signals, speed
