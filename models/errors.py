"""The one error type for bad input, shared by every layer above the models, and the checks
every layer's messages share (unknown keys with a suggestion, whole numbers in a range)."""

from __future__ import annotations

import difflib
from typing import Any, Iterable, Mapping, Sequence


class ConfigError(ValueError):
    """A setting is out of its allowed range; ``field`` names it for the user.

    Parameters
    ----------
    field
        Dotted name of the offending setting as the user wrote it, e.g. ``weights.Q``.
    message
        What is wrong and what is allowed.

    ``str(exc)`` is ``"<field>: <message>"``: the one spelling every layer shows (the CLI
    prints it after ``error:``).
    """

    def __init__(self, field: str, message: str) -> None:
        self.field = field
        self.message = message
        super().__init__(f"{field}: {message}")

    def __reduce__(self):  # intact across a process pool (the default passes one argument)
        return type(self), (self.field, self.message)


def did_you_mean(value: Any, allowed: Iterable[str]) -> str:
    """`` (did you mean 'x'?)`` for the allowed name closest to ``value``, or ``""``: the
    one suggestion every layer's error messages use."""
    hint = difflib.get_close_matches(str(value)[:100], list(allowed), n=1)
    return f" (did you mean {hint[0]!r}?)" if hint else ""


def reject_unknown(data: Mapping[str, Any], allowed: Sequence[str], prefix: str,
                   what: str = "key") -> None:
    """Raise ConfigError for the first key of ``data`` not in ``allowed``, named
    ``<prefix><key>``, with a suggestion and the allowed keys."""
    for key in data:
        if key not in allowed:
            raise ConfigError(f"{prefix}{key}", f"unknown {what}{did_you_mean(key, allowed)}; "
                              f"allowed: {', '.join(allowed)}")


def whole_number(field: str, value: Any, low: int, high: int) -> int:
    """``value`` if it is an int in [low, high] (not a bool), else ConfigError naming ``field``."""
    if isinstance(value, bool) or not isinstance(value, int) or not low <= value <= high:
        raise ConfigError(field, f"must be a whole number in [{low}, {high}], got {value!r}")
    return value
