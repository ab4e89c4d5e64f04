"""The engine: a scenario in, a result out — the floor every command, batch and app stands on.

Scenarios are read and checked (:mod:`.scenario`), resolved into a plant and a controller
and flown (:mod:`.closed_loop`), judged (:mod:`.metrics`), stored and read back
(:mod:`.results`); :mod:`.runner` flies them in worker processes (from :mod:`.pool`, the one
maker of process pools), :mod:`.planning` flies the motion planner. Imports no plotting and
nothing of the floors above (batch, reports, apps): a result's files with its plot are
:func:`workbench.reports.plots.write_result`.
"""

from .closed_loop import (EXCEEDED, Result, Setup, exceeded, input_bounds, operating_bounds, run,
                          setup, violations, weights)
from .scenario import CONTROLLERS, Scenario

__all__ = ["CONTROLLERS", "EXCEEDED", "Result", "Scenario", "Setup", "exceeded", "input_bounds",
           "operating_bounds", "run", "setup", "violations", "weights"]
