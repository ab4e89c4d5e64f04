"""The engine that runs scenarios and experiments, the headless CLI and the viser app.

The library face: build a :class:`Scenario`, :func:`run` it, read the :class:`Result`
(``metrics``, ``summary``, ``violations``, trajectories by name), plot it with
:func:`response_figure`, and reproduce the thesis' experiments with :func:`reproduce`.

>>> from workbench import Scenario, run
>>> result = run(Scenario(model="birotor_appendage", initial={"theta1": 15}))
>>> result.status
'ok'
"""

from importlib import import_module
from typing import Any

from .engine import defaults
from .engine.closed_loop import Result, exceeded, operating_bounds, run, setup, violations
from .engine.scenario import CONTROLLERS, Scenario

_REPORTS = {"get_experiment": ".reports.experiments", "list_experiments": ".reports.experiments",
            "response_figure": ".reports.plots", "reproduce": ".reports.reproduce"}
"""Names of the reports floor, imported on first use: plotly stays out of a process that
only flies runs (an engine worker, the command line answering --help)."""


def __getattr__(name: str) -> Any:
    if name not in _REPORTS:
        raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
    value = getattr(import_module(_REPORTS[name], __name__), name)
    globals()[name] = value
    return value


__all__ = ["CONTROLLERS", "Result", "Scenario", "defaults", "exceeded", "get_experiment",
           "list_experiments", "operating_bounds", "reproduce", "response_figure", "run",
           "setup", "violations"]
