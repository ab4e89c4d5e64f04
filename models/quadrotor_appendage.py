"""Q2 — quadrotor with a 2-DOF appendage, a spherical point-mass pendulum (thesis-notes §7).

phi_a, theta_a are absolute angles about Earth-parallel gimbal axes at the body's centre of
gravity (E13, E14); the pendulum hangs straight down (+z) at phi_a = theta_a = 0. The
appendage equations are the corrected ones of thesis-notes §7.3–§7.4 (E3, E4); the joint inertias
default to I_px = I_py = m·l² (E5).

Disturbances (thesis-notes §16), axes ``("x", "y", "z", "roll", "pitch", "yaw")``: a force on
the body's centre of gravity along the Earth axes (z *down*, as gravity) and a torque on the
body about its body axes. The force is one more external force on the body: it adds to the
thrust F wherever F enters, so the pendulum (tension eliminated, §7.4) sees the body's
whole non-gravitational specific force (F + w)/M. The torque adds to the body moments; the
gimbal sits at the centre of gravity, so it reaches the appendage only through the attitude.
"""

from __future__ import annotations

import math

import numpy as np

from .parameters import G, TABLE_4_1
from .quadrotor import VALID_RANGES as _Q1_RANGES
from .quadrotor import attitude_equations, external_force, rotor_speed_sum
from .spec import SPATIAL_AXES, ModelSpec

STATE_NAMES = (
    "x", "y", "z", "phi", "theta", "psi", "phi_a", "theta_a",
    "vx", "vy", "vz", "p", "q", "r", "phi_a_dot", "theta_a_dot",
)
INPUT_NAMES = ("U1", "U2", "U3", "U4", "tau_ax", "tau_ay")
EOM_PARAMS = (
    "M", "m", "l", "I_px", "I_py", "J_xx", "J_yy", "J_zz", "J_r", "K_T", "K_d", "d", "g",
    "joint_reaction",
)


def equations(w=(0, 0, 0, 0, 0, 0)):
    """Symbolic state derivative (thesis-notes §7.3, §7.4); ``w`` is the disturbance wrench in
    SPATIAL_AXES order (force in E, torque in B)."""
    import sympy as sp

    (x, y, z, phi, theta, psi, pa, ta, vx, vy, vz, p, q, r, pad, tad) = sp.symbols(STATE_NAMES)
    U1, U2, U3, U4, tax, tay = sp.symbols(INPUT_NAMES)
    (M, m, l, I_px, I_py, J_xx, J_yy, J_zz, J_r, K_T, K_d, d, g, jr) = sp.symbols(EOM_PARAMS)
    # The body's non-gravitational force: thrust and disturbance. The rod tension is the only
    # other force on the body, and eliminating it below needs nothing else.
    Fx, Fy, Fz = external_force(phi, theta, psi, U1, w)
    spa, cpa, sta, cta = sp.sin(pa), sp.cos(pa), sp.sin(ta), sp.cos(ta)
    Mt = M + m
    # Pendulum accelerations with the rod tension eliminated (thesis-notes §7.4); gravity cancels
    # because body and pendulum fall together.
    padd = (sta * spa * Fx + cpa * Fy + cta * spa * Fz) / (M * l) - tad**2 * spa * cpa \
        + Mt / M * tax / I_px
    tadd = (-cta * Fx + sta * Fz) / (M * l * cpa) + 2 * tad * pad * sp.tan(pa) \
        + Mt / M * tay / I_py
    ax = Fx - m * l * (tadd * cta * cpa - tad**2 * sta * cpa - 2 * tad * pad * cta * spa
                       - padd * sta * spa - pad**2 * sta * cpa)
    ay = Fy + m * l * (padd * cpa - pad**2 * spa)
    az = Fz + Mt * g + m * l * (tadd * sta * cpa + tad**2 * cta * cpa - 2 * tad * pad * sta * spa
                                + padd * cta * spa + pad**2 * cta * cpa)
    # Reaction of the joint torques on the body (joint_reaction = 1): the torque vector is
    # τ_ay about Earth y plus τ_ax about the gimbal's inner axis R_y(θa)·e_x, mapped into B.
    cf, sf, ct, st, cp, sps = (sp.cos(phi), sp.sin(phi), sp.cos(theta), sp.sin(theta),
                               sp.cos(psi), sp.sin(psi))
    C_BE = sp.Matrix([[cp, -sps, 0], [sps, cp, 0], [0, 0, 1]]) \
        * sp.Matrix([[ct, 0, st], [0, 1, 0], [-st, 0, ct]]) \
        * sp.Matrix([[1, 0, 0], [0, cf, -sf], [0, sf, cf]])
    torque_E = sp.Matrix([tax * cta, tay, -tax * sta])
    reaction = -jr * (C_BE.T * torque_E)
    body_torque = [a + b for a, b in zip(reaction, w[3:])]
    U_R = rotor_speed_sum(U1, U2, U3, U4, K_T, K_d, d)
    phid, thetad, psid, pd, qd, rd = attitude_equations(
        phi, theta, p, q, r, U2, U3, U4, U_R, J_xx, J_yy, J_zz, J_r, body_torque=body_torque
    )
    return [vx, vy, vz, phid, thetad, psid, pad, tad,
            ax / Mt, ay / Mt, az / Mt, pd, qd, rd, padd, tadd]


def default_params(preset: str) -> dict[str, float]:
    keys = ("M", "m", "l", "J_xx", "J_yy", "J_zz", "J_r", "K_T", "K_d", "d", "omega_max")
    p = {k: TABLE_4_1[k] for k in keys}
    p["g"] = G
    p["I_px"] = p["I_py"] = p["m"] * p["l"] ** 2
    p["joint_reaction"] = 0.0 if preset == "thesis" else 1.0
    p["joint_stop"] = 0.0
    p["joint_stop_kinematic"] = 0.0
    p["appendage_angle_max"] = math.pi / 3
    return p


def design_params(params: dict[str, float], preset: str, overrides: dict) -> dict[str, float]:
    return dict(params)


def hover(params: dict[str, float]) -> tuple[np.ndarray, np.ndarray]:
    # +(M+m)g: the thesis prints the sign wrong (E6).
    return np.zeros(16), np.array([(params["M"] + params["m"]) * params["g"], 0, 0, 0, 0, 0.0])


VALID_RANGES = _Q1_RANGES + (
    ("phi_a", -math.pi / 2 + 1e-3, math.pi / 2 - 1e-3, "the gimbal singularity at ±90° "
     "(enable the joint stop or weight the appendage states, E15)"),
    ("theta_a", -math.pi, math.pi, "the appendage swung over the top "
     "(enable the joint stop or weight the appendage states, E15)"),
)


SPEC = ModelSpec(
    name="quadrotor_appendage",
    title="Quadrotor with 2-DOF appendage (Q2)",
    state_names=STATE_NAMES,
    input_names=INPUT_NAMES,
    angle_states=("phi", "theta", "psi", "phi_a", "theta_a"),
    rate_states=("p", "q", "r", "phi_a_dot", "theta_a_dot"),
    eom_params=EOM_PARAMS,
    extra_params=("joint_stop", "appendage_angle_max"),
    equations=equations,
    default_params=default_params,
    design_params=design_params,
    hover=hover,
    valid_ranges=VALID_RANGES,
    rotor_inputs=("U1", "U2", "U3", "U4"),
    planar=False,
    disturbance_axes=SPATIAL_AXES,
    appendage_states=("phi_a", "theta_a", "phi_a_dot", "theta_a_dot"),
    appendage_inputs=("tau_ax", "tau_ay"),
    joint_stops=lambda p: tuple(
        (a, r, -p["appendage_angle_max"], p["appendage_angle_max"])
        for a, r in (("phi_a", "phi_a_dot"), ("theta_a", "theta_a_dot"))
    ),
)
