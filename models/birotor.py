"""P1 — conventional planar bi-rotor in the sagittal x–z plane (thesis-notes §4, thesis §2.1).

z is up, theta1 is the body pitch (counter-clockwise positive), rotor 2 sits on the +x side.

Disturbances (thesis-notes §16), axes ``("x", "z", "pitch")``: a force on the body's centre of
gravity along the world x (right) and z (up) axes, and a torque on the body about the pitch
axis, positive in the sense of theta1. They enter as generalized forces of q = (x, z, theta1).
"""

from __future__ import annotations

import math

import numpy as np

from .parameters import G, TABLE_4_1
from .spec import PLANAR_AXES, ModelSpec

STATE_NAMES = ("x", "z", "theta1", "x_dot", "z_dot", "theta1_dot")
INPUT_NAMES = ("F1", "F2")
EOM_PARAMS = ("M", "I_M", "L", "g")


def equations(w=(0, 0, 0)):
    """Symbolic state derivative, in STATE_NAMES order (sympy expressions).

    ``w`` is the disturbance wrench in PLANAR_AXES order; the generalized forces are those of
    a force at the centre of gravity (x, z) and a torque through theta1, with the diagonal mass
    matrix diag(M, M, I_M).
    """
    import sympy as sp

    from .symbolic import generalized_disturbance

    x, z, th, xd, zd, thd = sp.symbols(STATE_NAMES)
    F1, F2 = sp.symbols(INPUT_NAMES)
    M, I_M, L, g = sp.symbols(EOM_PARAMS)
    thrust = F1 + F2
    Qx, Qz, Qth = generalized_disturbance((x, z, th), (x, z), th, w[:2], w[2])
    return [
        xd,
        zd,
        thd,
        (-thrust * sp.sin(th) + Qx) / M,
        (thrust * sp.cos(th) + Qz) / M - g,
        ((F2 - F1) * L / 2 + Qth) / I_M,
    ]


def default_params(preset: str) -> dict[str, float]:
    p = {k: TABLE_4_1[k] for k in ("M", "I_M", "L", "m", "K_T", "omega_max")}
    p["g"] = G
    return p


def design_params(params: dict[str, float], preset: str, overrides: dict) -> dict[str, float]:
    """Parameters of the model the controllers are designed on.

    The thesis designed its conventional bi-rotor on M + m = 2.25 kg with the inertia scaled
    by the same factor, 0.06375 kg·m², but simulated the bare 1.5 kg body (thesis-notes §19
    E1): only that pairing reproduces (4.2), (6.4) and Tables 6.2/6.3.
    """
    d = dict(params)
    if preset == "thesis":
        d["M"] = params["M"] + params["m"]
        d["I_M"] = params["I_M"] * (params["M"] + params["m"]) / params["M"]
    d["M"] = overrides.get("design_M", d["M"])
    d["I_M"] = overrides.get("design_I_M", d["I_M"])
    return d


def hover(params: dict[str, float]) -> tuple[np.ndarray, np.ndarray]:
    half = params["M"] * params["g"] / 2.0
    return np.zeros(6), np.array([half, half])


# Beyond ±90° the thrust points down and the linear controllers lose any meaning.
VALID_RANGES = (("theta1", -math.pi / 2, math.pi / 2, "the body turned sideways"),)


SPEC = ModelSpec(
    name="birotor",
    title="Planar bi-rotor (P1)",
    state_names=STATE_NAMES,
    input_names=INPUT_NAMES,
    angle_states=("theta1",),
    rate_states=("theta1_dot",),
    eom_params=EOM_PARAMS,
    extra_params=("design_M", "design_I_M"),
    equations=equations,
    default_params=default_params,
    design_params=design_params,
    hover=hover,
    valid_ranges=VALID_RANGES,
    rotor_inputs=("F1", "F2"),
    planar=True,
    disturbance_axes=PLANAR_AXES,
)
