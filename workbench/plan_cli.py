"""``workbench plan MAP``: build the graph, search it, fly it; or a Monte Carlo batch."""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path


def add_plan_parser(sub) -> None:
    p = sub.add_parser("plan", help="MPC-Graph planning and A-MPC flight on an obstacle map",
                       epilog="exit status: 0 the flight reached the goal (a Monte Carlo batch: "
                       "it ran); 2 bad input; 3 the flight did not reach the goal (the result "
                       "still prints, with its status and reason)")
    p.add_argument("map", help="a shipped map name (thesis, narrow_passage, cluttered) or a "
                   "JSON file")
    p.add_argument("--seed", type=int, default=0, help="graph seed (default 0)")
    p.add_argument("--json", action="store_true", help="print the result as JSON")
    p.add_argument("--out", metavar="DIR", help="write JSON and a plotly HTML into DIR")
    p.add_argument("--monte-carlo", type=int, metavar="N", dest="monte_carlo",
                   help="N noisy runs per initial body angle; prints the summary table")
    p.add_argument("--theta1", type=float, action="append", metavar="DEG",
                   help="initial body angle in degrees; repeatable with --monte-carlo only "
                   "(one batch per angle), a single flight takes one")
    p.add_argument("--model", default="birotor_appendage", help="birotor_appendage | birotor")
    p.add_argument("--preset", default="thesis", help="thesis | consistent")
    p.add_argument("--processes", type=int, default=1, help="Monte Carlo worker processes")
    p.add_argument("--time-limit", type=float, default=60.0, dest="time_limit",
                   help="flight time limit in s (default 60)")
    p.set_defaults(func=_cmd_plan)


def _cmd_plan(args: argparse.Namespace) -> int:
    from models import ConfigError

    from . import planning

    if args.monte_carlo is None and args.theta1 and len(args.theta1) > 1:
        raise ConfigError("--theta1", "a single flight takes one initial angle (got "
                          f"{', '.join(f'{a:g}' for a in args.theta1)}); repeat --theta1 "
                          "only with --monte-carlo N")
    if args.monte_carlo is not None:
        angles = args.theta1 or list(planning.MONTE_CARLO_ANGLES)
        summary = planning.monte_carlo(
            args.map, runs=args.monte_carlo, initial_angles_deg=angles, seed=args.seed,
            model=args.model, preset=args.preset, processes=args.processes,
            time_limit=args.time_limit,
            progress=None if args.json else _progress)
        if not args.json:
            print(file=sys.stderr)
            print(planning.monte_carlo_table(summary))
        if args.out:
            from .planning_plots import monte_carlo_figure

            _write(Path(args.out), "monte_carlo", summary, monte_carlo_figure(summary))
        if args.json:
            print(json.dumps(summary))
        return 0
    initial = {"theta1": args.theta1[0]} if args.theta1 else None
    result = planning.fly(args.map, seed=args.seed, initial=initial, model=args.model,
                          preset=args.preset, time_limit=args.time_limit)
    data = result.to_dict()
    if args.out:
        from .planning_plots import flight_figure

        _write(Path(args.out), "plan", data, flight_figure(result))
    if args.json:
        print(json.dumps(data))
    elif not args.out:
        f = result.flight
        print(f"{result.cover.obstacle_map.name or args.map}: {len(result.cover.nodes)} nodes "
              f"(coverage {result.cover.coverage:.1%}), path {list(f.plan.node_indices)}")
        print(f"flight: {f.status}" + (f" ({f.reason})" if f.reason else "")
              + f", {f.t[-1]:.2f} s, {len(f.violations)} node-constraint violations "
              f"(max {f.max_violation:.3f} m), {f.replans} re-plans")
    return 0 if result.status == "reached" else 3


def _write(out: Path, stem: str, data: dict, fig) -> None:
    out.mkdir(parents=True, exist_ok=True)
    (out / f"{stem}.json").write_text(json.dumps(data))
    fig.write_html(out / f"{stem}.html", include_plotlyjs=True)
    print(f"wrote {out / (stem + '.json')} and {out / (stem + '.html')}", file=sys.stderr)


def _progress(done: int, total: int) -> None:
    print(f"\r{done}/{total} runs", end="", file=sys.stderr, flush=True)
