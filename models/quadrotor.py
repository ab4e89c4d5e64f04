"""Q1 — conventional quadrotor, "x" configuration, Newton–Euler (thesis-notes §6, thesis §3.1).

Earth frame NED-like: z points down along gravity, thrust acts along -z_B, so hover needs
U1 > 0. Euler angles Z-Y-X; body rates p, q, r in the body frame.

Disturbances (thesis-notes §16), axes ``("x", "y", "z", "roll", "pitch", "yaw")``: a force on
the body's centre of gravity along the Earth axes (x north, y east, z *down*: a positive ``z``
force pushes the vehicle towards the ground) and a torque on the body about its body axes
x_B, y_B, z_B (positive in the sense of p, q, r). The force adds to the thrust force in the
Newton equation, the torque to the rotor moments in Euler's equation.
"""

from __future__ import annotations

import math

import numpy as np

from .parameters import G, TABLE_4_1
from .spec import SPATIAL_AXES, ModelSpec

STATE_NAMES = ("x", "y", "z", "phi", "theta", "psi", "vx", "vy", "vz", "p", "q", "r")
INPUT_NAMES = ("U1", "U2", "U3", "U4")
EOM_PARAMS = ("M", "J_xx", "J_yy", "J_zz", "J_r", "K_T", "K_d", "d", "g")


def rotor_speed_sum(U1, U2, U3, U4, K_T, K_d, d):
    """Relative rotor speed U_R = ω1 − ω2 + ω3 − ω4 (3.20) from the inputs (thesis-notes §6.3).

    The ω² → U map has a ±1 Hadamard pattern, so ω_i² follow in closed form.
    """
    from .symbolic import sqrtp

    a = d / (2 ** 0.5)
    s1, s2, s3, s4 = U1 / K_T, U2 / (K_T * a), U3 / (K_T * a), U4 / K_d
    w1 = (s1 + s2 + s3 + s4) / 4
    w2 = (s1 - s2 + s3 - s4) / 4
    w3 = (s1 - s2 - s3 + s4) / 4
    w4 = (s1 + s2 - s3 - s4) / 4
    return sqrtp(w1) - sqrtp(w2) + sqrtp(w3) - sqrtp(w4)


def thrust_in_earth(phi, theta, psi, U1):
    """Thrust force in E: C_B^E · [0, 0, -U1] (3.3)."""
    import sympy as sp

    cf, sf, ct, st, cp, spsi = (
        sp.cos(phi), sp.sin(phi), sp.cos(theta), sp.sin(theta), sp.cos(psi), sp.sin(psi)
    )
    return (
        -(cf * st * cp + sf * spsi) * U1,
        -(cf * st * spsi - sf * cp) * U1,
        -(cf * ct) * U1,
    )


def attitude_equations(phi, theta, p, q, r, U2, U3, U4, U_R, J_xx, J_yy, J_zz, J_r,
                       body_torque=(0, 0, 0)):
    """Euler-angle kinematics and rigid-body rotation (3.6), (3.22)."""
    import sympy as sp

    sf, cf, tt, ct = sp.sin(phi), sp.cos(phi), sp.tan(theta), sp.cos(theta)
    return (
        p + q * sf * tt + r * cf * tt,
        q * cf - r * sf,
        q * sf / ct + r * cf / ct,
        (U2 + body_torque[0] + q * U_R * J_r + (J_yy - J_zz) * q * r) / J_xx,
        (U3 + body_torque[1] - p * U_R * J_r + (J_zz - J_xx) * p * r) / J_yy,
        (U4 + body_torque[2] + (J_xx - J_yy) * p * q) / J_zz,
    )


def external_force(phi, theta, psi, U1, w):
    """Thrust plus the disturbance force ``w[:3]``, in E: every non-gravitational force on the
    body (thesis-notes §16)."""
    return tuple(f + wi for f, wi in zip(thrust_in_earth(phi, theta, psi, U1), w[:3]))


def equations(w=(0, 0, 0, 0, 0, 0)):
    """Symbolic state derivative (3.6), (3.12), (3.22); ``w`` is the disturbance wrench in
    SPATIAL_AXES order (force in E, torque in B)."""
    import sympy as sp

    x, y, z, phi, theta, psi, vx, vy, vz, p, q, r = sp.symbols(STATE_NAMES)
    U1, U2, U3, U4 = sp.symbols(INPUT_NAMES)
    M, J_xx, J_yy, J_zz, J_r, K_T, K_d, d, g = sp.symbols(EOM_PARAMS)
    U_R = rotor_speed_sum(U1, U2, U3, U4, K_T, K_d, d)
    Fx, Fy, Fz = external_force(phi, theta, psi, U1, w)
    phid, thetad, psid, pd, qd, rd = attitude_equations(
        phi, theta, p, q, r, U2, U3, U4, U_R, J_xx, J_yy, J_zz, J_r, body_torque=w[3:]
    )
    return [vx, vy, vz, phid, thetad, psid, Fx / M, Fy / M, Fz / M + g, pd, qd, rd]


def default_params(preset: str) -> dict[str, float]:
    keys = ("M", "J_xx", "J_yy", "J_zz", "J_r", "K_T", "K_d", "d", "omega_max")
    p = {k: TABLE_4_1[k] for k in keys}
    p["g"] = G
    return p


def design_params(params: dict[str, float], preset: str, overrides: dict) -> dict[str, float]:
    """The thesis' quadrotor design model has M = 1.7 kg (only value reproducing (4.6), E7)."""
    d = dict(params)
    if preset == "thesis":
        d["M"] = 1.7
    d["M"] = overrides.get("design_M", d["M"])
    return d


def hover(params: dict[str, float]) -> tuple[np.ndarray, np.ndarray]:
    return np.zeros(12), np.array([params["M"] * params["g"], 0.0, 0.0, 0.0])


_EDGE = math.pi / 2 - 1e-3
VALID_RANGES = (
    ("theta", -_EDGE, _EDGE, "the Euler-angle singularity at ±90°"),
    ("phi", -math.pi / 2, math.pi / 2, "the vehicle is on its side"),
)


SPEC = ModelSpec(
    name="quadrotor",
    title="Quadrotor (Q1)",
    state_names=STATE_NAMES,
    input_names=INPUT_NAMES,
    angle_states=("phi", "theta", "psi"),
    rate_states=("p", "q", "r"),
    eom_params=EOM_PARAMS,
    extra_params=("design_M",),
    equations=equations,
    default_params=default_params,
    design_params=design_params,
    hover=hover,
    valid_ranges=VALID_RANGES,
    rotor_inputs=("U1", "U2", "U3", "U4"),
    planar=False,
    disturbance_axes=SPATIAL_AXES,
)
