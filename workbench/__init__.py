"""The engine that runs scenarios and experiments, the headless CLI and the viser app.

The library face: build a :class:`Scenario`, :func:`run` it, read the :class:`Result`
(``metrics``, ``summary``, ``violations``, trajectories by name), plot it with
:func:`response_figure`, and reproduce the thesis' experiments with :func:`reproduce`.

>>> from workbench import Scenario, run
>>> result = run(Scenario(model="birotor_appendage", initial={"theta1": 15}))
>>> result.status
'ok'
"""

from .engine import defaults
from .engine.closed_loop import Result, exceeded, operating_bounds, run, setup, violations
from .reports.experiments import get_experiment, list_experiments
from .reports.plots import response_figure
from .reports.reproduce import reproduce
from .engine.scenario import CONTROLLERS, Scenario

__all__ = ["CONTROLLERS", "Result", "Scenario", "defaults", "exceeded", "get_experiment",
           "list_experiments", "operating_bounds", "reproduce", "response_figure", "run",
           "setup", "violations"]
