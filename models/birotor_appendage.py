"""P2 — planar bi-rotor with a 1-DOF actively driven appendage (thesis-notes §5, thesis §2.2).

theta2 is the *absolute* rod angle from the +x axis; the rod hangs straight down at
theta2 = π/2. The joint sits h/2 below the body's centre of gravity.

Disturbances (thesis-notes §16), axes ``("x", "z", "pitch")``: a force on the body's centre of
gravity along the world x (right) and z (up) axes, and a torque on the body about the pitch
axis, positive in the sense of theta1. The force enters the generalized forces through the
Jacobian of the point it acts on (the state's x, z is that point), the torque through theta1;
the appendage feels both only through the mass matrix, as it feels the thrust.
"""

from __future__ import annotations

import math

import numpy as np

from .parameters import G, TABLE_4_1
from .spec import PLANAR_AXES, ModelSpec

STATE_NAMES = ("x", "z", "theta1", "theta2", "x_dot", "z_dot", "theta1_dot", "theta2_dot")
INPUT_NAMES = ("F1", "F2", "tau")
EOM_PARAMS = ("M", "m", "I_M", "L", "h", "l", "g", "joint_reaction")


def equations(w=(0, 0, 0)):
    """Symbolic state derivative from the Lagrange equations (thesis-notes §5.3).

    The joint torque enters the theta1 equation as ``-joint_reaction * tau``: 0 is the
    thesis' model (no reaction on the body, E2), 1 an actuator between body and appendage.
    ``w`` is the disturbance wrench in PLANAR_AXES order (thesis-notes §16).
    """
    import sympy as sp

    from .symbolic import generalized_disturbance

    x, z, t1, t2, xd, zd, t1d, t2d = sp.symbols(STATE_NAMES)
    F1, F2, tau = sp.symbols(INPUT_NAMES)
    M, m, I_M, L, h, l, g, jr = sp.symbols(EOM_PARAMS)
    s1, c1, s2, c2 = sp.sin(t1), sp.cos(t1), sp.sin(t2), sp.cos(t2)
    s21, c21 = sp.sin(t2 - t1), sp.cos(t2 - t1)
    mass = sp.Matrix(
        [
            [M + m, 0, m * h / 2 * c1, m * l * s2],
            [0, M + m, m * h / 2 * s1, -m * l * c2],
            [m * h / 2 * c1, m * h / 2 * s1, I_M + m * h**2 / 4, m * l * h / 2 * s21],
            [m * l * s2, -m * l * c2, m * l * h / 2 * s21, m * l**2],
        ]
    )
    coriolis = sp.Matrix(
        [
            m * l * c2 * t2d**2 - m * h / 2 * s1 * t1d**2,
            m * l * s2 * t2d**2 + m * h / 2 * c1 * t1d**2,
            m * l * h / 2 * c21 * t2d**2,
            -m * l * h / 2 * c21 * t1d**2,
        ]
    )
    gravity = sp.Matrix([0, (M + m) * g, m * g * h / 2 * s1, -m * g * l * c2])
    thrust = F1 + F2
    generalized = sp.Matrix(
        [-thrust * s1, thrust * c1, (F2 - F1) * L / 2 - jr * tau, tau]
    ) + generalized_disturbance((x, z, t1, t2), (x, z), t1, w[:2], w[2])
    qdd = _solve_4x4(mass, generalized - coriolis - gravity)
    return [xd, zd, t1d, t2d, *qdd]


def _solve_4x4(mass, rhs):
    """Solve mass·q̈ = rhs symbolically by LU without expanding, so that common
    subexpression elimination keeps the generated code close to a numeric 4×4 solve.
    The pivots never vanish: det M(q) > 0 for every q (thesis-notes §5.3)."""
    return list(mass.LUsolve(rhs))


def default_params(preset: str) -> dict[str, float]:
    p = {k: TABLE_4_1[k] for k in ("M", "m", "I_M", "L", "h", "l", "K_T", "omega_max")}
    p["g"] = G
    p["joint_reaction"] = 0.0 if preset == "thesis" else 1.0
    p["joint_stop"] = 0.0
    p["joint_stop_kinematic"] = 0.0
    p["theta2_min"] = math.pi / 6
    p["theta2_max"] = 5 * math.pi / 6
    return p


def design_params(params: dict[str, float], preset: str, overrides: dict) -> dict[str, float]:
    return dict(params)


def hover(params: dict[str, float]) -> tuple[np.ndarray, np.ndarray]:
    x_e = np.zeros(8)
    x_e[3] = math.pi / 2
    half = (params["M"] + params["m"]) * params["g"] / 2.0
    return x_e, np.array([half, half, 0.0])


VALID_RANGES = (
    ("theta1", -math.pi / 2, math.pi / 2, "the body turned sideways"),
    ("theta2", -math.pi / 2, 3 * math.pi / 2,
     "the appendage swung over the top (enable the joint stop or weight the appendage states)"),
)


SPEC = ModelSpec(
    name="birotor_appendage",
    title="Planar bi-rotor with 1-DOF appendage (P2)",
    state_names=STATE_NAMES,
    input_names=INPUT_NAMES,
    angle_states=("theta1", "theta2"),
    rate_states=("theta1_dot", "theta2_dot"),
    eom_params=EOM_PARAMS,
    extra_params=("joint_stop", "theta2_min", "theta2_max"),
    equations=equations,
    default_params=default_params,
    design_params=design_params,
    hover=hover,
    valid_ranges=VALID_RANGES,
    rotor_inputs=("F1", "F2"),
    planar=True,
    appendage_states=("theta2", "theta2_dot"),
    disturbance_axes=PLANAR_AXES,
    appendage_inputs=("tau",),
    joint_stops=lambda p: (("theta2", "theta2_dot", p["theta2_min"], p["theta2_max"]),),
)
