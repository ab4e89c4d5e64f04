"""Vehicle physics: the four models of the thesis with their nonlinear dynamics, exact
Jacobians at any operating point and ZOH discretization. Knows nothing of controllers.

>>> import models
>>> p2 = models.get("birotor_appendage")
>>> x_e, u_e = p2.hover()
>>> A, B = p2.linearize(x_e, u_e)
"""

from __future__ import annotations

from . import birotor, birotor_appendage, quadrotor, quadrotor_appendage
from .discretize import DiscreteModel, zoh
from .disturbances import Disturbance, DisturbanceSchedule
from .errors import ConfigError, did_you_mean
from .model import Model, build
from .parameters import G, PRESETS, TABLE_4_1, TS
from .plant import Plant
from .spec import ModelSpec

SPECS: dict[str, ModelSpec] = {
    mod.SPEC.name: mod.SPEC for mod in (birotor, birotor_appendage, quadrotor, quadrotor_appendage)
}
NAMES = tuple(SPECS)

CONVENTIONAL_OF = {"birotor_appendage": "birotor", "quadrotor_appendage": "quadrotor"}
"""The conventional vehicle each appendage vehicle is compared with."""


def get(name: str, preset: str = "thesis", **overrides: float) -> Model:
    """The model ``name`` with the parameters of ``preset`` and any ``overrides``.

    Parameters
    ----------
    name : {"birotor", "birotor_appendage", "quadrotor", "quadrotor_appendage"}
    preset : {"thesis", "consistent"}
        ``thesis`` reproduces the thesis including its quirks (E1, E2, E7);
        ``consistent`` designs on the plant itself and applies the joint reaction torque.
    **overrides
        Any parameter by name (SI), e.g. ``m=0.5``, ``joint_reaction=True``,
        ``joint_stop=True``, ``design_M=2.0``.
    """
    try:
        spec = SPECS[name]
    except KeyError:
        raise ConfigError("model", f"unknown model {name!r}{did_you_mean(name, NAMES)}; "
                          f"allowed: {', '.join(NAMES)}") from None
    return build(spec, preset, **overrides)


__all__ = ["ConfigError", "CONVENTIONAL_OF", "DiscreteModel", "Disturbance",
           "DisturbanceSchedule", "G", "Model", "ModelSpec", "NAMES", "PRESETS", "Plant", "SPECS",
           "TABLE_4_1", "TS", "get", "zoh"]
