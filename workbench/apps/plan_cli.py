"""``workbench plan MAP``: build the graph, search it, fly it; or a Monte Carlo batch.

Planar maps are flown by the bi-rotors, 3-D maps by the quadrotors (thesis-notes §14.6); the
JSON keys are the same for both.
"""

from __future__ import annotations

import argparse
import json
import sys
import time
from pathlib import Path

from ..batch import jobs as batch


def add_plan_parser(sub) -> None:
    # Its epilog (the exit statuses) is set by workbench.apps.cli from its one table.
    p = sub.add_parser("plan", help="MPC-Graph planning and A-MPC flight on an obstacle map")
    p.add_argument("map", help="a shipped map name (planar: thesis, narrow_passage, cluttered; "
                   "3-D: pillar_forest, wall_window, warehouse) or a JSON file")
    p.add_argument("--seed", type=int, default=0, help="graph seed (default 0)")
    p.add_argument("--json", action="store_true", help="print the result as JSON")
    p.add_argument("--out", metavar="DIR", help="write JSON and a plotly HTML into DIR "
                   "(3-D maps: a 3-D scene)")
    p.add_argument("--monte-carlo", type=int, metavar="N", dest="monte_carlo",
                   help="N noisy runs per initial body angle; prints the summary table")
    p.add_argument("--theta1", type=float, action="append", metavar="DEG",
                   help="planar maps: initial body angle θ1 in degrees; repeatable with "
                   "--monte-carlo only (one batch per angle), a single flight takes one")
    p.add_argument("--pitch", type=float, action="append", metavar="DEG",
                   help="3-D maps: the quadrotor's initial pitch θ in degrees; repeatable "
                   "like --theta1")
    p.add_argument("--model", default=None,
                   help="planar maps: birotor_appendage (default) | birotor; 3-D maps: "
                   "quadrotor_appendage (default) | quadrotor")
    p.add_argument("--preset", default="thesis", help="thesis | consistent")
    p.add_argument("--processes", type=int, default=1, metavar="N",
                   help="local worker processes of a --monte-carlo batch, 0 to 64 (default 1; "
                   "0 and 1 run the flights in this process)")
    batch.add_scheduler_option(p)
    p.add_argument("--time-limit", type=float, default=60.0, dest="time_limit",
                   help="flight time limit in s (default 60)")
    p.set_defaults(func=_cmd_plan)


_ANGLE_OPTIONS = {"theta1": "--theta1", "theta": "--pitch"}
FLAGS = {"runs": "--monte-carlo", "time_limit": "--time-limit", "processes": "--processes"}
"""The engine's names of ``plan``'s settings whose flag is spelled otherwise: an error names
the flag the user typed."""


def _angles(args: argparse.Namespace, angle_state: str) -> list[float] | None:
    """The initial body angles given, checked against the map's dimension."""
    from models import ConfigError

    mine = _ANGLE_OPTIONS[angle_state]
    for state, option in _ANGLE_OPTIONS.items():
        if state != angle_state and getattr(args, option[2:]):
            raise ConfigError(option, f"does not apply to this map; its vehicle's initial body "
                                      f"angle is {mine} DEG")
    angles = getattr(args, mine[2:])
    if args.monte_carlo is None and angles and len(angles) > 1:
        raise ConfigError(mine, "a single flight takes one initial angle (got "
                          f"{', '.join(f'{a:g}' for a in angles)}); repeat {mine} "
                          "only with --monte-carlo N")
    return angles


def _cmd_plan(args: argparse.Namespace) -> int:
    from models import ConfigError

    try:
        return _plan(args)
    except ConfigError as exc:
        if exc.field in FLAGS:
            raise ConfigError(FLAGS[exc.field], exc.message) from None
        raise


def _plan(args: argparse.Namespace) -> int:
    from ..engine import planning

    batch.check_processes(args.processes)  # one rule with sweep and regress, batch or not
    omap = planning.load_map(args.map)
    veh, model = planning.vehicles_for(omap, args.model)
    angles = _angles(args, veh.angle_state)
    if args.monte_carlo is not None:
        shown = batch.TerminalProgress(sys.stderr, unit="runs")
        start = time.perf_counter()
        try:
            summary = planning.monte_carlo(
                omap, runs=args.monte_carlo, initial_angles_deg=angles, seed=args.seed,
                model=model, preset=args.preset, processes=args.processes,
                executor=batch.monte_carlo_executor(args.processes, args.scheduler),
                time_limit=args.time_limit,
                progress=None if args.json else (
                    lambda done, total: shown(batch.Progress.measure(done, total, start, done))))
        finally:
            shown.close()
        if not args.json:
            print(planning.monte_carlo_table(summary))
        if args.out:
            from ..reports.planning_plots import monte_carlo_figure

            _write(Path(args.out), "monte_carlo", summary, monte_carlo_figure(summary))
        if args.json:
            print(json.dumps(summary))
        return 0
    initial = {veh.angle_state: angles[0]} if angles else None
    result = planning.fly(omap, seed=args.seed, initial=initial, model=model,
                          preset=args.preset, time_limit=args.time_limit)
    data = result.to_dict()
    if args.out:
        from ..reports.planning_plots import flight_figure

        _write(Path(args.out), "plan", data, flight_figure(result))
    if args.json:
        print(json.dumps(data))
    elif not args.out:
        f = result.flight
        print(f"{result.cover.obstacle_map.name or args.map}: {len(result.cover.nodes)} nodes "
              f"(coverage {result.cover.coverage:.1%}), path {list(f.plan.node_indices)}")
        print(f"flight ({model}): {f.status}" + (f" ({f.reason})" if f.reason else "")
              + f", {f.t[-1]:.2f} s, {len(f.violations)} node-constraint violations "
              f"(max {f.max_violation:.3f} m), {f.replans} re-plans")
    return 0 if result.status == "reached" else 3


def _write(out: Path, stem: str, data: dict, fig) -> None:
    out.mkdir(parents=True, exist_ok=True)
    (out / f"{stem}.json").write_text(json.dumps(data))
    fig.write_html(out / f"{stem}.html", include_plotlyjs=True)
    print(f"wrote {out / (stem + '.json')} and {out / (stem + '.html')}", file=sys.stderr)

