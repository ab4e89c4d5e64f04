"""The one error type for bad input, shared by every layer above the models."""

from __future__ import annotations


class ConfigError(ValueError):
    """A setting is out of its allowed range; ``field`` names it for the user.

    Parameters
    ----------
    field
        Dotted name of the offending setting as the user wrote it, e.g. ``weights.Q``.
    message
        What is wrong and what is allowed.
    """

    def __init__(self, field: str, message: str) -> None:
        self.field = field
        self.message = message
        super().__init__(f"{field}: {message}")
