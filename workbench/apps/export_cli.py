"""``workbench export SCENARIO --out DIR [--json]``: the scenario's controller as C
(:mod:`workbench.apps.export`)."""

from __future__ import annotations

import argparse
import json
import sys


def add_export_parser(sub) -> None:
    # Its epilog (the exit statuses) is set by workbench.apps.cli from its one table.
    p = sub.add_parser("export", help="write the scenario's controller (lqr, mpc, ampc) as a "
                       "C library with a closed-loop example")
    p.add_argument("scenario", help="scenario file (TOML, JSON, a browser export) or the name "
                   "of a shipped scenario")
    p.add_argument("--out", required=True, metavar="DIR",
                   help="folder for controller.h/.c, the solver, closed_loop.c, Makefile, "
                   "README.md (created)")
    p.add_argument("--json", action="store_true",
                   help="print what was written and the problem's size as JSON")
    p.set_defaults(func=_cmd_export)


def _cmd_export(args: argparse.Namespace) -> int:
    from ..engine.scenario import Scenario, scenario_path
    from .export import export_scenario

    scn = Scenario.from_file(scenario_path(args.scenario))
    info = export_scenario(scn, args.out)
    if args.json:
        print(json.dumps(info, allow_nan=False))
    else:
        p = info["problem"]
        size = (f"QP {p['n_var']} variables × {p['n_con']} constraints, Np {p['Np']}, "
                f"Nc {p['Nc']}" if "n_var" in p else f"gain {p['n_inputs']} × {p['n_states']}")
        print(f"wrote {len(info['files'])} files to {info['out']} ({info['controller']} on "
              f"{info['model']}, {size}); build with: make -C {info['out']}", file=sys.stderr)
    return 0
