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
    equations
        Returns the symbolic state derivative (sympy), one expression per state.
    default_params(preset), design_params(params, preset, overrides)
        Plant parameters, and those of the model the controllers are designed on.
    hover(params) -> (x_e, u_e)
        The hover trim.
    valid_ranges
        (state, lower, upper, why): open intervals outside which the model stops meaning
        anything (a singularity, a flipped body).
    """

    name: str
    title: str
    state_names: tuple[str, ...]
    input_names: tuple[str, ...]
    angle_states: tuple[str, ...]
    rate_states: tuple[str, ...]
    eom_params: tuple[str, ...]
    extra_params: tuple[str, ...]
    equations: Callable[[], list]
    default_params: Callable[[str], dict]
    design_params: Callable[[dict, str, dict], dict]
    hover: Callable[[dict], tuple[np.ndarray, np.ndarray]]
    valid_ranges: tuple[tuple[str, float, float, str], ...]
    rotor_inputs: tuple[str, ...]
    planar: bool
    appendage_states: tuple[str, ...] = ()
    appendage_inputs: tuple[str, ...] = ()
    joint_stops: Callable[[dict], tuple[tuple[str, str, float, float], ...]] = lambda p: ()
    """(angle, rate, lower, upper) of each mechanical joint stop, from the parameters."""
