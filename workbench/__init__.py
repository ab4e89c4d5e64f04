"""The engine that runs scenarios and experiments, the headless CLI and the viser app.

The library face: build a :class:`Scenario`, :func:`run` it, read the :class:`Result`
(``metrics``, ``summary``, ``violations``, trajectories by name), plot it with
:func:`response_figure` (or write its JSON, CSV and plot with :func:`write_result`), and
reproduce the thesis' experiments with :func:`reproduce`.

>>> from workbench import Scenario, run
>>> result = run(Scenario(model="birotor_appendage", initial={"theta1": 15}))
>>> result.status
'ok'

The names load on first use (PEP 562): ``import workbench`` alone, or a worker process that
imports the engine, loads neither plotly nor the reports. Importing ``workbench`` first
checks that ``models``, ``controllers``, ``planner`` and ``static`` are this project's own
(a user's folder of the same name earlier on ``sys.path`` would shadow them).
"""

from __future__ import annotations

import importlib
import importlib.util
import os
from typing import TYPE_CHECKING, Any

SIBLINGS = ("models", "controllers", "planner", "static")
"""The project's other top-level packages, installed beside ``workbench``."""

_EXPORTS = {
    "CONTROLLERS": ".engine.scenario", "Scenario": ".engine.scenario",
    "Result": ".engine.closed_loop", "exceeded": ".engine.closed_loop",
    "operating_bounds": ".engine.closed_loop", "run": ".engine.closed_loop",
    "setup": ".engine.closed_loop", "violations": ".engine.closed_loop",
    "get_experiment": ".reports.experiments", "list_experiments": ".reports.experiments",
    "response_figure": ".reports.plots", "write_result": ".reports.plots",
    "reproduce": ".reports.reproduce",
}
"""Each public name and the module that defines it."""
_MODULES = {"defaults": ".engine.defaults"}
"""Public names that are modules."""

__all__ = ["CONTROLLERS", "Result", "Scenario", "defaults", "exceeded", "get_experiment",
           "list_experiments", "operating_bounds", "reproduce", "response_figure", "run",
           "setup", "violations", "write_result"]

if TYPE_CHECKING:  # what the names are, for type checkers and editors
    from .engine import defaults
    from .engine.closed_loop import Result, exceeded, operating_bounds, run, setup, violations
    from .engine.scenario import CONTROLLERS, Scenario
    from .reports.experiments import get_experiment, list_experiments
    from .reports.plots import response_figure, write_result
    from .reports.reproduce import reproduce


def __getattr__(name: str) -> Any:
    if name in _MODULES:
        value = importlib.import_module(_MODULES[name], __name__)
    elif name in _EXPORTS:
        value = getattr(importlib.import_module(_EXPORTS[name], __name__), name)
    else:
        raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
    globals()[name] = value  # once: later lookups are plain attributes
    return value


def __dir__() -> list[str]:
    return sorted(set(globals()) | set(__all__))


class ShadowedPackage(ImportError):
    """One of the project's top-level packages is not the project's: a module or folder of
    the same name comes earlier on ``sys.path``."""


def _real(path: str) -> str:
    return os.path.normcase(os.path.realpath(path))


def check_siblings(names: tuple[str, ...] = SIBLINGS) -> None:
    """Raise :class:`ShadowedPackage` unless each of ``names`` would be imported from beside
    this ``workbench`` (where the wheel, or a checkout, puts them). Finds them without
    importing them: a user's ``models/__init__.py`` is never run.

    Raises
    ------
    ShadowedPackage
        Naming the package, the module or folder that shadows it, where ours is, and what
        to do.
    """
    home = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
    for name in names:
        ours = os.path.join(home, name)
        spec = importlib.util.find_spec(name)
        found = None if spec is None else (
            list(spec.submodule_search_locations or []) or [spec.origin or "?"])
        if found and any(_real(p) == _real(ours) for p in found):
            continue
        if found is None:
            raise ShadowedPackage(
                f"appendage-workbench: its package {name!r} is missing (expected at {ours}); "
                "reinstall appendage-workbench")
        where = found[0]
        raise ShadowedPackage(
            f"appendage-workbench: {where} shadows the workbench's own package {name!r} "
            f"({ours}): a module or folder named {name!r} comes earlier on sys.path (the "
            f"current folder, PYTHONPATH or the script's folder). Rename yours, or start "
            f"Python from another folder / take {os.path.dirname(where)} off PYTHONPATH.",
            name=name, path=where)


check_siblings()
