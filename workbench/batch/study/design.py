"""The browser's design studies: two design axes (appendage mass, appendage length, torque
limit, initial tilt) over the session's scenario, flown with the conventional partner.
"""

from __future__ import annotations

from typing import Any, Mapping, Sequence

from models import ConfigError
from models.errors import did_you_mean

from .spec import Study

BODY_ANGLE = {"birotor_appendage": "theta1", "quadrotor_appendage": "theta"}
"""The initial tilt a design study varies, per appendage vehicle."""
DESIGN_AXES = ("appendage mass", "appendage length", "torque limit", "initial tilt")
"""The browser's design-study axes (:func:`design_study`)."""


def design_axis_key(axis: str, model: str) -> str:
    """The dotted scenario key of a design-study axis for ``model``."""
    keys = {"appendage mass": "params.m", "appendage length": "params.l",
            "torque limit": "limits.tau_max",
            "initial tilt": f"initial.{BODY_ANGLE.get(model, 'theta1')}"}
    if axis not in keys:
        raise ConfigError("axis", f"unknown design axis {axis!r}{did_you_mean(axis, keys)}; "
                          f"axes: {', '.join(DESIGN_AXES)}")
    return keys[axis]


def design_study(scenario: Mapping[str, Any], axes: Mapping[str, Sequence[Any]], *,
                 metric: str = "x.settling_time", name: str = "design study") -> Study:
    """The browser's design study: two axes of :data:`DESIGN_AXES` (or dotted keys) with
    their values over the session's scenario, flown with the partner.

    ``run_study(design_study(...), pool=workers, progress=..., cancel=event)`` runs it;
    ``result.figure(metric)`` or :func:`heatmap_data` draws it; ``study.cell({key:
    value, …})`` gives a clicked cell's scenario and its partner's.
    """
    model = scenario.get("model", "birotor_appendage")
    if len(axes) != 2:
        raise ConfigError("axes", f"a design study has two axes, got {len(axes)}")
    grid = {}
    for axis, values in axes.items():
        key = axis if "." in axis else design_axis_key(axis, model)
        grid[key] = [float(v) if isinstance(v, int) and not isinstance(v, bool) else v
                     for v in values]
    keys = list(grid)
    return Study.from_dict({"base": dict(scenario), "grid": grid,
                            "study": {"partner": True, "axes": keys, "metrics": [metric],
                                      "name": name}}, source=name)
