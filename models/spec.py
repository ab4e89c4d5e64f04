"""What every vehicle module declares once: names, parameters, equations, trim."""

from __future__ import annotations

from dataclasses import dataclass
from typing import Callable

import numpy as np


@dataclass(frozen=True)
class ModelSpec:
    """Static description of one vehicle.

    Attributes
    ----------
    state_names, input_names
        The contract orders (thesis-notes §4–§7) used by scenarios, results and tests.
    angle_states, rate_states
        States in rad and rad/s; scenario files give them in degrees and degrees per second.
    eom_params
        Parameters the generated equations of motion take, in argument order.
    extra_params
        Further parameters a user may override (design-model values, plant options).
    equations(w=None)
        Returns the symbolic state derivative (sympy), one expression per state; ``w`` is
        the disturbance wrench (sympy expressions in ``disturbance_axes`` order, default
        zeros, which gives exactly the undisturbed expressions).
    default_params(preset), design_params(params, preset, overrides)
        Plant parameters, and those of the model the controllers are designed on.
    hover(params) -> (x_e, u_e)
        The hover trim.
    valid_ranges
        (state, lower, upper, why): open intervals outside which the model stops meaning
        anything (a singularity, a flipped body).
    disturbance_axes
        The axes of the disturbance wrench the equations take (thesis-notes §16): forces on
        the body's centre of gravity along world axes (``x``, ``y``, ``z``) and torques on
        the body about its own axes (``roll``, ``pitch``, ``yaw``), in argument order.
    """

    name: str
    title: str
    state_names: tuple[str, ...]
    input_names: tuple[str, ...]
    angle_states: tuple[str, ...]
    rate_states: tuple[str, ...]
    eom_params: tuple[str, ...]
    extra_params: tuple[str, ...]
    equations: Callable[..., list]
    default_params: Callable[[str], dict]
    design_params: Callable[[dict, str, dict], dict]
    hover: Callable[[dict], tuple[np.ndarray, np.ndarray]]
    valid_ranges: tuple[tuple[str, float, float, str], ...]
    rotor_inputs: tuple[str, ...]
    planar: bool
    disturbance_axes: tuple[str, ...]
    appendage_states: tuple[str, ...] = ()
    appendage_inputs: tuple[str, ...] = ()
    joint_stops: Callable[[dict], tuple[tuple[str, str, float, float], ...]] = lambda p: ()
    """(angle, rate, lower, upper) of each mechanical joint stop, from the parameters."""


PLANAR_AXES = ("x", "z", "pitch")
"""Disturbance axes of the planar models: force along world x, z; torque about the pitch axis."""
SPATIAL_AXES = ("x", "y", "z", "roll", "pitch", "yaw")
"""Disturbance axes of the 3-D models: force along the Earth axes (z down); body torques."""
FORCE_AXES = ("x", "y", "z")
"""Axes that carry a force (N, impulse N·s); the others carry a torque (N·m, N·m·s)."""
