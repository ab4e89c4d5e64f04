"""The planner's long jobs as plain functions of plain data: a flight and a Monte Carlo
batch of the options a browser set (:attr:`~.settings.Settings.planner`).

Module-level, with picklable arguments and values, so that a session can hand them to the
server's :class:`~workbench.runner.EnginePool` (``EnginePool.call``: worker processes, off
the server's GIL) as it does the engine runs, or call them in its owner thread without one.
Never called from a browser callback. ``cancel`` is anything with ``is_set()``;
``progress(fraction)`` takes a fraction of the job in [0, 1].
"""

from __future__ import annotations

from typing import Any, Callable, Mapping

from .. import planning
from .settings import planner_map, planner_model

Progress = Callable[[float], None]


def graph_key(p: Mapping[str, Any], omap: Any) -> tuple:
    """What a cover is built from: (map name, seed, start) — Algorithm 1 grows its first node
    at the start, so a moved start is another cover; a moved goal is not."""
    return (p["map"], int(p["seed"]), tuple(float(v) for v in omap.start))


def fly(p: Mapping[str, Any], *, cancel: Any = None,
        progress: Progress | None = None) -> tuple[tuple, dict[str, Any]]:
    """Plan and fly the chosen map with its vehicle (:func:`~.settings.planner_model`).

    Returns
    -------
    graph : tuple
        ``(map, cover, path plan, graph_key)`` the flight flew (drawn with it).
    flight : dict
        :meth:`workbench.planning.FlightResult.to_dict` (``model``, ``positions`` in the
        map's frame, ``trajectory`` in the model's, ``status`` …).
    """
    omap = planner_map(p)
    result = planning.fly(omap, seed=int(p["seed"]), model=planner_model(p, omap.dim),
                          cancel=cancel, progress=progress)
    return (omap, result.cover, result.flight.plan, graph_key(p, omap)), result.to_dict()


def monte_carlo(p: Mapping[str, Any], *, cancel: Any = None,
                progress: Progress | None = None) -> dict[str, Any]:
    """:func:`workbench.planning.monte_carlo` of the chosen map, vehicle, runs per angle,
    initial body pitches (θ1(0) planar, θ(0) 3-D) and seed: its summary, with every run's
    map-frame path (``x``, ``z`` or ``x``, ``y``, ``z``)."""
    omap = planner_map(p)

    def report(done: int, total: int) -> None:
        if progress is not None:
            progress(done / max(total, 1))
    return planning.monte_carlo(omap, runs=int(p["runs"]),
                                initial_angles_deg=list(p["angles_deg"]),
                                model=planner_model(p, omap.dim), seed=int(p["seed"]),
                                cancel=cancel, progress=report)
