"""The engine that runs scenarios and experiments, the headless CLI and the viser app.

>>> from workbench import Scenario, run
>>> result = run(Scenario(model="birotor_appendage", initial={"theta1": 15}))
"""

from .engine import Result, run, setup
from .scenario import Scenario

__all__ = ["Result", "Scenario", "run", "setup"]
