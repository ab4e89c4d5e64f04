"""Controllers on linear models and QPs: LQR, constrained LQR, MPC, adaptive MPC, NMPC.

Knows models, never a GUI. :func:`simulate` closes the loop around a :class:`models.Plant`.

>>> import models, controllers
>>> p2 = models.get("birotor_appendage")
>>> mpc = controllers.thesis_mpc(p2, mode="ampc", x_ref={"x": 1.0})
>>> x0 = p2.hover()[0]
>>> run = controllers.simulate(models.Plant(p2, "nonlinear", mpc.u_min, mpc.u_max), mpc, x0, 2.0)
>>> run.status
'ok'
"""

from .estimator import KINDS as ESTIMATOR_KINDS
from .estimator import Estimator, ExtendedKalman, KalmanFilter, RawMeasurement, make_estimator
from .lqr import LQR, lqr_gain
from .modes import MPC_MODES
from .mpc import MPC, Plan, thesis_mpc
from .prediction import rk4_linearize, zoh_affine
from .reference import Reference
from .sensor import SENSOR_SAMPLE_TIME, Sensor
from .simulate import (Cancelled, ContinuousController, Controller, SampledController, SimResult,
                       simulate)
from .tuning import PRESET_MPC_CHANGES, THESIS_MPC, mpc_tuning
from .weights import bryson, check_weights, diagonal, scaled, spans

MODES = MPC_MODES
"""The earlier name of :data:`MPC_MODES`, kept because it is a public export."""

__all__ = ["Cancelled", "ContinuousController", "Controller", "LQR", "MODES", "MPC", "MPC_MODES",
           "PRESET_MPC_CHANGES", "Plan", "SampledController", "SimResult", "THESIS_MPC", "bryson",
           "check_weights", "diagonal", "lqr_gain", "mpc_tuning", "rk4_linearize", "scaled",
           "simulate", "spans", "thesis_mpc", "zoh_affine"]
__all__ += ["ESTIMATOR_KINDS", "Estimator", "ExtendedKalman", "KalmanFilter", "RawMeasurement",
            "Reference", "SENSOR_SAMPLE_TIME", "Sensor", "make_estimator"]
