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


def generalized_disturbance(q, point, angle, force, torque):
    """Generalized forces of a force on a point and a torque on a body (virtual work).

    δW = F·δr + τ·δθ, so Q = (∂r/∂q)ᵀ F + (∂θ/∂q)ᵀ τ: the force acts through the Jacobian of
    its point of application, the torque through the body's angle (thesis-notes §16).

    Parameters
    ----------
    q : sequence of sympy symbols
        Generalized coordinates (length n).
    point : sequence of sympy expressions
        Position of the point the force acts on, as functions of q (length d).
    angle : sympy expression
        The angle of the body the torque acts on, as a function of q.
    force : sequence (length d), torque : expression
        The force's components along the axes of ``point`` and the torque.

    Returns
    -------
    sympy Matrix (n, 1)
    """
    qv = sp.Matrix(q)
    return (sp.Matrix(point).jacobian(qv).T * sp.Matrix(force)
            + sp.Matrix([angle]).jacobian(qv).T * torque)
