"""Physical parameters: thesis Table 4.1 and the values it uses without listing (thesis-notes §3).

All values are SI. Keys are the names the equations of motion use; every model reads its
parameters from here and any of them can be overridden through :func:`models.get`.
"""

from __future__ import annotations

G = 9.81
"""Gravitational acceleration (m/s²), implied by the printed discrete models (thesis-notes §3.2)."""

TS = 0.05
"""Controller sample time (s), thesis §4.1."""

TABLE_4_1: dict[str, float] = {
    "h": 0.3,  # body height, bi-rotor (m)
    "L": 0.5,  # rotor spacing, bi-rotor (m)
    "K_d": 3.02e-7,  # rotor drag coefficient (N·m·s²)
    "l": 0.15,  # appendage length, joint to point mass (m)
    "d": 0.3,  # quadrotor arm length (m)
    "M": 1.5,  # body mass (kg)
    "m": 0.75,  # appendage mass (kg)
    "omega_max": 950.0,  # maximum rotor speed (rad/s)
    "I_M": 0.0425,  # bi-rotor pitch inertia (kg·m²)
    "J_xx": 0.0143,  # quadrotor inertia about x (kg·m²)
    "J_yy": 0.0143,
    "J_zz": 0.0276,
    "J_r": 9.89e-5,  # rotor inertia (kg·m²)
    "K_T": 2.83e-5,  # thrust coefficient (N·s²)
}

PRESETS = ("thesis", "consistent")
"""``thesis`` reproduces the thesis with its quirks (thesis-notes §19 E1, E2, E7);
``consistent`` uses one parameter set for design model and plant and applies the joint
torque's reaction."""
