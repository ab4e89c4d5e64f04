"""Symbolic helpers shared by the model derivations (sympy is imported lazily)."""

from __future__ import annotations

import sympy as sp


class sqrtp(sp.Function):
    """sqrt of a quantity that is non-negative physically (ω² from the inputs).

    Generated code clamps the argument at a tiny positive value so that a commanded
    U with a negative ω² (beyond the rotors' range) yields zero speed, not a math error.
    """

    def fdiff(self, argindex=1):
        return dsqrtp(self.args[0])


class dsqrtp(sp.Function):
    """Derivative of :class:`sqrtp`: 1/(2√v), and 0 where the clamp is active."""
