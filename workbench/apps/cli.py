"""``workbench`` command line: run, reproduce, bench, serve, plan, sweep, regress, export.

Bad input ends in one line ``error: <field>: <what is allowed>`` and exit status 2.
"""

from __future__ import annotations

import argparse
import json
import os
import sys
from pathlib import Path
from typing import Sequence

INTERNAL = "internal error"
BAD_INPUT = "bad input"
INTERRUPTED = "interrupted (Ctrl-C)"
EXIT_CODES: dict[str, dict[int, str]] = {
    # The one table of exit statuses: each command's --help epilog is built from it, and the
    # README's table must say the same (tests/test_readme.py). 3 always means "it ran, but
    # the outcome is not ok", distinct from 1 (a crash), so that a CI script can tell them.
    "run": {0: 'the run ended "ok"', 1: INTERNAL, 2: BAD_INPUT,
            3: 'it ended "diverged", "failed" or "cancelled" (the result still prints, with '
               'its reason)', 130: INTERRUPTED},
    "reproduce": {0: "the report is written (or the list printed)", 1: INTERNAL,
                  2: BAD_INPUT, 130: INTERRUPTED},
    "bench": {0: "every figure measured and every goal kept", 1: INTERNAL, 2: BAD_INPUT,
              3: "a figure could not be measured (null in --json, counted in bench_failures; "
                 "a missing extra is named with its install command) or missed its goal "
                 "(bench_goals_missed)", 130: INTERRUPTED},
    "sweep": {0: "every grid point has its row (a point that diverged or failed is a row "
                 "with its status and reason)",
              1: "internal error, or the Dask cluster was lost (the finished rows are kept)",
              2: "bad input, refused before anything runs or is written",
              3: "incomplete (a grid point without its row)",
              130: "interrupted (the finished rows are kept: --resume runs the rest)"},
    "regress": {0: "every case held (or --update wrote the goldens)", 1: INTERNAL,
                2: "bad input (a missing or malformed golden file, a refused scenario: the "
                   "file is named, before anything runs)",
                3: "a case drifted (each is named)", 130: INTERRUPTED},
    "plan": {0: "the flight reached the goal (a Monte Carlo batch: it ran)", 1: INTERNAL,
             2: BAD_INPUT, 3: "the flight did not reach the goal (the result still prints, "
                              "with its status and reason)", 130: INTERRUPTED},
    "export": {0: "the C controller is written", 1: INTERNAL, 2: BAD_INPUT, 130: INTERRUPTED},
    "serve": {0: "stopped by Ctrl-C or SIGTERM", 1: INTERNAL, 2: BAD_INPUT,
              130: "interrupted while starting (Ctrl-C)"},
    "lesson": {0: "the lesson checks (and its handout is written, or the list printed)",
               1: INTERNAL, 2: "bad input (the step and the field are named, before anything "
               "runs)", 3: "a step's run did not end ok (a run diverged or failed, a flight "
               "missed its goal): the handout is still written and says so",
               130: INTERRUPTED},
}
"""Exit status → what it means, per command."""


def exit_epilog(command: str) -> str:
    """``exit status: 0 …; 1 …; …`` of ``command``, from :data:`EXIT_CODES`."""
    return "exit status: " + "; ".join(f"{code} {text}"
                                       for code, text in EXIT_CODES[command].items())


EXIT_STATUSES = """exit status, every command: 0 done; 1 internal error (one line; --debug shows
the traceback); 2 bad input (one line "error: <field>: <what is allowed>"); 3 the command ran
but its outcome is not ok (a run ended "diverged", "failed" or "cancelled", a flight did not
reach its goal, a bench figure could not be measured or missed its goal, a regression case
drifted, a sweep is incomplete: the output says which); 130 interrupted. `workbench COMMAND
--help` lists each command's own."""

os.environ.setdefault("MPLBACKEND", "Agg")  # python-control imports matplotlib
# The engine's matrices are small (≤ 30×30, sparse QPs): BLAS threads only contend with
# the other workers on a busy machine. Parallel work uses processes instead. Set before
# numpy is imported; an explicit user setting wins.
for _var in ("OPENBLAS_NUM_THREADS", "OMP_NUM_THREADS", "MKL_NUM_THREADS"):
    os.environ.setdefault(_var, "1")


def _cmd_run(args: argparse.Namespace) -> int:
    from models import ConfigError

    from ..engine.closed_loop import run
    from ..engine.scenario import Scenario, scenario_path, shipped_scenarios

    if args.list:
        for name in shipped_scenarios():
            print(name)
        return 0
    if args.scenario is None:
        raise ConfigError("scenario", "give a scenario file or the name of a shipped one "
                          f"({', '.join(shipped_scenarios())})")
    scn = Scenario.from_file(scenario_path(args.scenario))
    result = run(scn)
    if args.out:
        from ..reports.plots import write_result

        for path in write_result(result, args.out, stem=Path(args.scenario).stem):
            print(f"wrote {path}", file=sys.stderr)
    if args.json:
        print(result.to_json())
    elif not args.out:
        _print_summary(result)
    return 0 if result.status == "ok" else 3


def _print_summary(result) -> None:
    from ..engine.closed_loop import display_unit, exceeded, excess_figure

    m = result.model
    over = exceeded(result)
    print(f"{m.title} — {result.scenario.controller}, preset {m.preset}: {result.status}"
          + (f" ({result.reason})" if result.reason else "")
          + (f"; bounds exceeded: {', '.join(over)}" if over else ""))
    # min, max and excess are in the row's unit (angles in degrees, else SI).
    print(f"{'state':<12}{'unit':<7}{'overshoot %':>12}{'settling s':>12}{'ss error %':>12}"
          f"{'min':>12}{'max':>12}{'excess':>12}")
    for name in m.state_names:
        d = result.metrics[name]
        deg = "_deg" if m.is_angle(name) else ""
        excess = result.violations.get(name)
        print(f"{name:<12}{display_unit(m, name):<7}{_fmt(d['overshoot_pct']):>12}"
              f"{_fmt(d['settling_time']):>12}{_fmt(d['steady_state_error_pct']):>12}"
              f"{_fmt(d['peak_min' + deg]):>12}{_fmt(d['peak_max' + deg]):>12}"
              f"{'—' if excess is None else excess_figure(m, name, excess):>12}")
    inputs = [f"{n} {excess_figure(m, n, result.violations[n])} {display_unit(m, n)}"
              for n in m.input_names if n in result.violations]
    if inputs:
        print("input excess beyond bounds: " + ", ".join(inputs))
    s = result.summary
    print(f"cost ∫(eᵀQe+ūᵀRū)dt = {s['cost_integral']:.4f}, mean {s['cost_mean']:.4f} over "
          f"{s['cost_horizon_s']:.1f} s; thrust effort {s['thrust_effort']:.3f} N·s; "
          f"wall {result.wall_time * 1e3:.0f} ms")
    for line in _world_lines(result):
        print(line)


def _world_lines(result) -> list[str]:
    """The world's figures, briefly: attitude and tracking RMS; per disturbance event its
    peak and recovery (worst over the positions and body angles); the estimate's and the
    readings' error (metrics module doc)."""
    from math import degrees

    s, m = result.summary, result.model
    lines = [f"body angle RMS {_fmt(s.get('body_angle_rms_deg'))}°, tracking RMS "
             f"{_fmt(s.get('tracking_rms_m'))} m"]
    body = {"theta1", "phi", "theta"}
    for e in result.disturbances:
        peak = e.get("peak") or {}
        pos = [v for n, v in peak.items() if v is not None and not m.is_angle(n)]
        ang = [v for n, v in peak.items() if v is not None and n in body]
        rec = [v for n, v in (e.get("recovery_s") or {}).items()
               if n in body or not m.is_angle(n)]
        worst = "never" if not rec or None in rec else f"{max(rec):.3g} s"
        lines.append(f"disturbance {e['kind']} {e['axis']} at {e['start']:g} s: peak "
                     f"{_fmt(max(pos, default=None))} m, "
                     f"{_fmt(degrees(max(ang)) if ang else None)}°; recovered {worst}")
    if s.get("measurement_rms") is not None or s.get("measurement_rms_deg") is not None:
        lines.append(f"estimate error RMS {_fmt(s.get('estimate_rms'))} m, "
                     f"{_fmt(s.get('estimate_rms_deg'))}° (readings "
                     f"{_fmt(s.get('measurement_rms'))} m, {_fmt(s.get('measurement_rms_deg'))}°)")
    return lines


SUMMARY_FLOOR = 1e-9
"""A figure of the summary below this magnitude (SI, or degrees) prints as 0: rounding noise
of a signal that did not move (y, ψ of a quadrotor flying an x step), not a value."""


def _fmt(v) -> str:
    """A summary figure: 4 significant digits in fixed notation (never an exponent), 0 below
    :data:`SUMMARY_FLOOR`, — for none."""
    from ..engine.closed_loop import fixed

    if v is None:
        return "—"
    return "0" if abs(v) < SUMMARY_FLOOR else fixed(v, 4)


def _cmd_reproduce(args: argparse.Namespace) -> int:
    from ..reports.reproduce import list_experiments, reproduce

    if args.list:
        for exp in list_experiments():
            print(f"{exp.id:<22}{exp.title}")
        return 0
    paths = reproduce(args.experiments or None, out_dir=Path(args.out),
                      progress=lambda msg: print(msg, file=sys.stderr), mc_runs=args.mc_runs)
    for path in paths:
        print(f"wrote {path}")
    return 0


def _cmd_bench(args: argparse.Namespace) -> int:
    from .bench import run_bench

    figures = run_bench(quick=args.quick, only=args.only,
                        log=(lambda s: print(s, file=sys.stderr, flush=True)) if args.json
                        else (lambda s: print(s, flush=True)))
    if args.json:
        print(json.dumps(figures, sort_keys=True, allow_nan=False))
    return 3 if figures["bench_failures"] or figures["bench_goals_missed"] else 0


def _runner_options(args: argparse.Namespace) -> tuple[int | None, str | None]:
    """(processes, scheduler) of ``--processes`` / ``--scheduler``: one or the other."""
    from models import ConfigError

    from ..batch.jobs import check_processes

    if args.processes is not None and args.scheduler is not None:
        raise ConfigError("--processes", "the Dask cluster's workers run the jobs with "
                          "--scheduler; --processes sizes the local pool only")
    if args.processes is not None:
        check_processes(args.processes)
    return args.processes, args.scheduler


def _cmd_sweep(args: argparse.Namespace) -> int:
    from ..batch import jobs as batch
    from ..batch.study import ResultStore, Study, StudyResult, run_study, study_path, summary_text
    from ..batch.study import write_report

    processes, scheduler = _runner_options(args)
    study = Study.from_file(study_path(args.study))  # every point checked before any runs
    out = Path(args.out)
    # The pool (or the cluster) is reached before DIR gets a file: a sweep refused for its
    # --processes or --scheduler leaves no empty results behind.
    pool = batch.executor(processes, scheduler)
    shown = batch.TerminalProgress(sys.stderr, unit="points")
    print(f"sweep {study.name}: {len(study.points())} grid points"
          + (" with the conventional partner" if study.partner else "") + f" → {out}",
          file=sys.stderr)
    try:
        result = run_study(study, out=out, resume=args.resume, pool=pool, progress=shown,
                           log=lambda s: print(s, file=sys.stderr))
    except BaseException as exc:
        pool.stop_now()  # Ctrl-C or a lost cluster: running jobs end now
        if not isinstance(exc, (KeyboardInterrupt, batch.BatchLost)):
            raise
        shown.close()
        rows = ResultStore.read_rows(out)
        if out.is_dir():  # not when stopped before the folder was made
            write_report(StudyResult(study, rows, 0, 0, 0.0, False, out), out)
        what = ("interrupted" if isinstance(exc, KeyboardInterrupt)
                else f"error: --scheduler: {exc}")
        print(f"{what}: {len(rows)} of {len(study.points())} rows kept in {out}; "
              f"`workbench sweep {args.study} --out {args.out} --resume` runs the rest",
              file=sys.stderr)
        return 130 if isinstance(exc, KeyboardInterrupt) else 1
    finally:
        pool.shutdown(wait=True)  # nothing left after stop_now
    shown.close()
    report = write_report(result, out)
    for name in (ResultStore.DB, ResultStore.CSV):
        print(f"wrote {out / name}", file=sys.stderr)
    print(f"wrote {report}", file=sys.stderr)
    if args.json:
        print(json.dumps(result.to_dict(), allow_nan=False))
    else:
        print(f"{len(result.rows)} of {len(study.points())} rows ({result.new_rows} new, "
              f"{result.runs} engine runs in {result.wall_time_s:.1f} s); statuses: "
              + ", ".join(f"{k} {v}" for k, v in sorted(result.statuses.items())))
        print()
        print(summary_text(study, result.rows))
    return 0 if result.complete else 3


def _cmd_regress(args: argparse.Namespace) -> int:
    from ..batch import jobs as batch
    from ..batch.regress import junit_xml, run_suite, table

    processes, scheduler = _runner_options(args)
    shown = batch.TerminalProgress(sys.stderr, unit="cases")
    try:
        result = run_suite(args.suite, update=args.update, rtol=args.rtol, atol=args.atol,
                           processes=processes, scheduler=scheduler, progress=shown,
                           log=lambda s: print(s, file=sys.stderr))
    finally:
        shown.close()
    print(table(result))
    if args.junit:
        Path(args.junit).write_text(junit_xml(result), encoding="utf-8")
        print(f"wrote {args.junit}", file=sys.stderr)
    return 3 if result.drifted and not result.updated else 0


def _add_runner_options(p: argparse.ArgumentParser) -> None:
    p.add_argument("--processes", type=int, metavar="N",
                   help="local worker processes, 0 to 64 (default: the cores here; 0 runs "
                   "in this process)")
    from ..batch.jobs import add_scheduler_option

    add_scheduler_option(p)


def build_parser() -> argparse.ArgumentParser:
    # Every sub-command is part of the package: a module that fails to import is a broken
    # installation and must say so (main), not vanish from the choices.
    from .export_cli import add_export_parser
    from .lesson_cli import add_lesson_parser
    from .plan_cli import add_plan_parser
    from .server import add_serve_parser

    p = argparse.ArgumentParser(prog="workbench", description=__doc__.splitlines()[0],
                                epilog=EXIT_STATUSES)
    p.add_argument("--debug", action="store_true", help="show tracebacks of internal errors")
    sub = p.add_subparsers(dest="command", required=True)

    r = sub.add_parser("run", help="run one scenario file (TOML or JSON) or a shipped scenario")
    r.add_argument("scenario", nargs="?",
                   help="scenario file, or the name of a shipped scenario (see --list)")
    r.add_argument("--list", action="store_true", help="list the shipped scenarios")
    r.add_argument("--json", action="store_true", help="print the result as JSON")
    r.add_argument("--out", metavar="DIR", help="write JSON, CSV and a plotly HTML into DIR")
    r.set_defaults(func=_cmd_run)

    rp = sub.add_parser("reproduce", help="rerun the thesis experiments and write a report")
    rp.add_argument("experiments", nargs="*", help="experiment ids (default: all)")
    rp.add_argument("--list", action="store_true", help="list the experiments")
    rp.add_argument("--out", default="reports", metavar="DIR", help="report folder")
    rp.add_argument("--mc-runs", type=int, metavar="N", dest="mc_runs",
                    help="Monte Carlo runs per angle (default: the experiment's, 100)")
    rp.set_defaults(func=_cmd_reproduce)

    b = sub.add_parser("bench", help="measure speed; figures and ratios")
    b.add_argument("--json", action="store_true",
                   help="one flat JSON object of numbers (null: not measured), and "
                   "bench_missing_extras: {figure: {package, extra, install}} for figures "
                   "whose baseline library is not installed; the log goes to stderr")
    b.add_argument("--quick", action="store_true", help="fewer repetitions (every group)")
    b.add_argument("--only", action="append", help="run only these groups (repeatable)")
    b.set_defaults(func=_cmd_bench)

    sw = sub.add_parser("sweep", help="run every point of a design study's grid (and its "
                        "conventional partner); rows as they finish, report.html")
    sw.add_argument("study", help="study file (TOML: [base], [grid], [study]) or the name of "
                    "a shipped study (appendage_benefit)")
    sw.add_argument("--out", required=True, metavar="DIR",
                    help="folder for results.csv, results.sqlite (table runs) and report.html")
    sw.add_argument("--resume", action="store_true",
                    help="run only the grid points without a row in DIR")
    sw.add_argument("--json", action="store_true", help="print the outcome as JSON")
    _add_runner_options(sw)
    sw.set_defaults(func=_cmd_sweep)

    rg = sub.add_parser("regress", help="run a folder of scenarios and compare each with its "
                        "golden result (<name>.golden.json)")
    rg.add_argument("suite", metavar="SUITE_DIR", help="folder of scenario files (.toml, .json, "
                    "GUI exports) with their goldens and an optional regress.toml")
    rg.add_argument("--update", action="store_true", help="write the golden results")
    rg.add_argument("--junit", metavar="FILE", help="also write JUnit XML (one testcase per "
                    "scenario)")
    rg.add_argument("--rtol", type=float, metavar="R", help="relative tolerance (default "
                    "1e-3, or the suite's regress.toml)")
    rg.add_argument("--atol", type=float, metavar="A", help="absolute tolerance (default "
                    "1e-6, or the suite's regress.toml)")
    _add_runner_options(rg)
    rg.set_defaults(func=_cmd_regress)

    add_serve_parser(sub)
    add_plan_parser(sub)
    add_export_parser(sub)
    add_lesson_parser(sub)
    for name, command in sub.choices.items():
        command.epilog = exit_epilog(name)
    return p


def main(argv: Sequence[str] | None = None) -> int:
    from models import ConfigError

    try:
        parser = build_parser()
    except ImportError as exc:  # a broken installation: say which module, not "invalid choice"
        if "--debug" in (sys.argv[1:] if argv is None else argv):
            raise
        print(f"error: internal: cannot load the command line: {type(exc).__name__}: {exc} "
              "(a broken installation? rerun with --debug)", file=sys.stderr)
        return 1
    args = parser.parse_args(argv)
    try:
        return args.func(args)
    except ConfigError as exc:
        print(f"error: {exc}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        return 130
    except BrokenPipeError:  # e.g. piped into head
        return 0
    except Exception as exc:  # last line of defence: one line, not a traceback
        if args.debug:
            raise
        print(f"error: internal: {type(exc).__name__}: {exc} (rerun with --debug)",
              file=sys.stderr)
        return 1


if __name__ == "__main__":
    sys.exit(main())
