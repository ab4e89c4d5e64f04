"""Controllers on linear models and QPs: LQR, constrained LQR, MPC, adaptive MPC.

Knows models, never a GUI. ``simulate`` closes the loop around a ``models.plant.Plant``.
"""

from .lqr import LQR, lqr_gain
from .simulate import Cancelled, SimResult, simulate
from .weights import bryson, check_weights, diagonal, scaled, spans

__all__ = ["Cancelled", "LQR", "SimResult", "bryson", "check_weights", "diagonal", "lqr_gain",
           "scaled", "simulate", "spans"]
