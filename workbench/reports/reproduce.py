"""``workbench reproduce``: rerun the thesis experiments, write a Markdown and HTML report.

Each table cell puts our number next to the thesis number with a verdict:

* ``match`` — within the experiment's tolerance (matrices: within half a unit of the
  last printed digit);
* ``differs`` — outside it; the cell's note (from the experiment file, thesis-notes §15/§19)
  says why, or the report says the difference is unexplained;
* ``not comparable`` — the thesis quantity is undefined (its "average cost" J, E10);
* ``failed`` — our run diverged or could not be built; the reason is shown.

Nothing here is fitted or stored to match: every number is computed in this run.
"""

from __future__ import annotations

import html
import time
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Callable, Sequence

import numpy as np

import models
from controllers import diagonal, lqr_gain

from .experiments import (Experiment, Runner, deep_merge, fmt, get_experiment, is_missing,
                          list_experiments, lookup, parse_printed, printed_tolerance, runs)
from .plots import response_figure

__all__ = ["list_experiments", "reproduce", "evaluate"]


NOT_APPLICABLE = "n/a"


@dataclass
class Cell:
    row: str
    vehicle: str
    column: str
    thesis: str
    ours: str
    verdict: str
    note: str = ""
    extra: dict[str, str] = field(default_factory=dict)  # other presets' values


@dataclass
class Section:
    experiment: Experiment
    cells: list[Cell]
    checks: list[tuple[str, str, str]]  # (claim, preset, outcome)
    figures: list[Any]
    seconds: float
    failures: list[str] = field(default_factory=list)


# -- matrices -------------------------------------------------------------------------
def _matrix(spec: dict) -> np.ndarray:
    model = models.get(spec["model"], spec.get("preset", "thesis"), **spec.get("params", {}))
    if spec.get("design", True):
        model = model.design
    what = spec["what"]
    if what in ("Ad", "Bd"):
        d = model.discretize(Ts=spec.get("Ts", models.TS))
        return d.Ad if what == "Ad" else d.Bd
    if what == "K":
        A, B = model.linearize()
        Q = diagonal(spec["Q"], model.state_names, "Q")
        R = diagonal(spec["R"], model.input_names, "R")
        return lqr_gain(A, B, Q, R, Ts=spec.get("Ts"))
    raise ValueError(f"unknown matrix {what!r}")


def _run_matrices(exp: Experiment) -> list[Cell]:
    cells = []
    for spec in exp.data["matrices"]:
        M = _matrix(spec)
        notes = spec.get("notes", {})
        printed = spec["printed"]
        if np.shape(printed) != M.shape:
            raise ValueError(f"{exp.id}: printed {spec['label']} has shape {np.shape(printed)}, "
                             f"computed {M.shape}")
        rows = spec.get("row_names", [str(i + 1) for i in range(M.shape[0])])
        cols = spec.get("col_names", [str(j + 1) for j in range(M.shape[1])])
        for i in range(M.shape[0]):
            for j in range(M.shape[1]):
                text = printed[i][j]
                note = notes.get(f"{i + 1},{j + 1}", "")
                if is_missing(text):
                    verdict = "not printed"
                else:
                    tol = printed_tolerance(text) * 1.0001
                    ok = abs(M[i, j] - parse_printed(text)) <= tol
                    verdict = "match" if ok else "differs"
                    if not ok and not note:
                        note = spec.get("note", "unexplained")
                cells.append(Cell(f"{rows[i]}", spec["label"], cols[j], text, f"{M[i, j]:.6g}",
                                  verdict, note))
    return cells


# -- tables and figures -----------------------------------------------------------------
def _cell_value(runner: Runner, scenario: dict, preset: str, metric: str
                ) -> tuple[float | None, str]:
    """(value, failure reason) of one metric of one run under a preset."""
    try:
        result = runner.run(deep_merge(scenario, {"preset": preset}))
    except models.ConfigError as exc:
        return None, f"setup failed: {exc}"
    if result.status != "ok":
        return None, f"{result.status}: {result.reason}"
    try:
        return lookup(result, metric), ""
    except models.ConfigError:
        return None, NOT_APPLICABLE


def _thesis_value(column: dict, run: dict) -> Any:
    values = column.get("thesis", {}).get(run["vehicle"])
    if values is None:
        return None
    v = values[run["row_index"]]
    if run["axis"] is not None:
        v = v[run["axis_index"]] if isinstance(v, list) else v
    return v


def _note(exp: Experiment, row: str, vehicle: str, column: str, axis: str | None = None) -> str:
    texts = []
    for n in exp.data.get("notes", []):
        if (n.get("row", row) in (row, "*") and n.get("vehicle", vehicle) in (vehicle, "*")
                and n.get("column", column) in (column, "*") and n.get("axis", axis) == axis):
            texts.append(n["text"])
    return " ".join(texts)


def _run_table(exp: Experiment, runner: Runner) -> tuple[list[Cell], list[tuple[str, str, str]]]:
    d = exp.data
    cells = []
    values: dict[tuple, float | None] = {}
    for run in runs(exp):
        for col in d["columns"]:
            metric = col["metric"].replace("{axis}", run["axis"] or "")
            label = col["label"] + (f" ({run['axis']})" if run["axis"] else "")
            ours, why = _cell_value(runner, run["scenario"], exp.presets[0], metric)
            values[(exp.presets[0], run["row"], run["axis"], run["vehicle"], col["label"])] = ours
            extra = {}
            for preset in exp.presets[1:]:
                other, other_why = _cell_value(runner, run["scenario"], preset, metric)
                values[(preset, run["row"], run["axis"], run["vehicle"], col["label"])] = other
                extra[preset] = fmt(other) if not other_why else other_why.split(":")[0]
            thesis = _thesis_value(col, run)
            note = _note(exp, run["row"], run["vehicle"], col["label"], run["axis"])
            if why:
                verdict, ours_text = "failed", why
            else:
                ours_text = fmt(ours)
                verdict = _verdict(col, thesis, ours)
            if verdict == "differs" and not note:
                note = "unexplained"
            cells.append(Cell(run["row"], run["vehicle_label"], label,
                              "—" if is_missing(thesis) else str(thesis), ours_text, verdict,
                              note, extra))
    return cells, _table_checks(exp, values)


def _verdict(col: dict, thesis: Any, ours: float | None) -> str:
    if not col.get("compare", True):
        return "not comparable"
    if is_missing(thesis):
        return "no thesis value"
    if ours is None:
        return "differs"
    return "match" if abs(ours - float(thesis)) <= col.get("tolerance", 0.0) + 1e-12 else "differs"


def _table_checks(exp: Experiment, values: dict) -> list[tuple[str, str, str]]:
    """For columns with ``better``: in how many rows the appendage vehicle wins."""
    d = exp.data
    out = []
    keys = [v["key"] for v in d["vehicles"]]
    if len(keys) != 2:
        return out
    conv, app = keys
    axes = d.get("expand_axes") or [None]
    for col in d["columns"]:
        if "better" not in col:
            continue
        for preset in exp.presets:
            wins, total, failed = 0, 0, 0
            for row in d["rows"]:
                for axis in axes:
                    a = values.get((preset, row["label"], axis, app, col["label"]))
                    c = values.get((preset, row["label"], axis, conv, col["label"]))
                    if a is None or c is None:
                        failed += 1
                        continue
                    total += 1
                    lower = col["better"] == "lower"
                    wins += (a < c) if lower else (a > c)
            claim = col.get("claim", f"{col['label']}: {col['better']} with the appendage")
            outcome = f"appendage better in {wins}/{total} runs"
            if failed:
                outcome += f" ({failed} not comparable: a run failed)"
            out.append((claim, preset, outcome + (" — holds" if total and wins == total
                                                  else " — does not hold everywhere")))
    return out


def _run_figure(exp: Experiment, runner: Runner) -> tuple[list[Cell], list, list]:
    d = exp.data
    cells: list[Cell] = []
    all_runs = runs(exp)
    for run in all_runs:
        for col in d.get("columns", []):
            ours, why = _cell_value(runner, run["scenario"], exp.presets[0], col["metric"])
            extra = {}
            for preset in exp.presets[1:]:
                other, other_why = _cell_value(runner, run["scenario"], preset, col["metric"])
                extra[preset] = fmt(other) if not other_why else other_why.split(":")[0]
            thesis = _thesis_value(col, {**run, "vehicle": run["vehicle"]})
            if why == NOT_APPLICABLE:
                verdict, ours_text = "n/a", "—"
            else:
                verdict = "failed" if why else _verdict(col, thesis, ours)
                ours_text = why or fmt(ours)
            cells.append(Cell(run["row"], "", col["label"],
                              "—" if is_missing(thesis) else str(thesis), ours_text, verdict,
                              _note(exp, run["row"], "*", col["label"]), extra))
    checks = []
    by_key = {run["vehicle"]: run for run in all_runs}
    for chk in d.get("checks", []):
        for preset in exp.presets:
            checks.append((chk["text"], preset, _check(runner, by_key, chk, preset)))
    figures = []
    for plot in d.get("plots", []):
        for preset in plot.get("presets", exp.presets[:1]):
            results, labels = [], []
            for key in plot["cases"]:
                try:
                    res = runner.run(deep_merge(by_key[key]["scenario"], {"preset": preset}))
                except models.ConfigError:
                    continue
                results.append(res)
                labels.append(by_key[key]["vehicle_label"])
            if results:
                figures.append(response_figure(results, states=plot.get("states"),
                                               inputs=plot.get("inputs", []), labels=labels,
                                               title=f"{plot['title']} — preset {preset}",
                                               disturbances=True))
    return cells, checks, figures


def _check(runner: Runner, by_key: dict, chk: dict, preset: str) -> str:
    def side(spec: dict) -> tuple[float | None, str]:
        if "value" in spec:
            return float(spec["value"]), ""
        return _cell_value(runner, by_key[spec["case"]]["scenario"], preset, spec["metric"])

    left, lw = side(chk["left"])
    right, rw = side(chk["right"])
    if lw or rw:
        return f"cannot tell: {lw or rw}"
    if left is None or right is None:
        return "cannot tell: a value is undefined (e.g. the response never settled)"
    op = chk["op"]
    ok = {"<": left < right, "<=": left <= right, ">": left > right, ">=": left >= right}[op]
    return f"{fmt(left)} {op} {fmt(right)}: {'confirmed' if ok else 'not confirmed'}"


def _run_planner(exp: Experiment, mc_runs: int | None, progress) -> tuple[list, list, list]:
    """Figs. 6.8–6.10: graph, path, nominal flight, Monte Carlo table per θ1(0)."""
    from ..engine import planning
    from .planning_plots import flight_figure, map_figure, monte_carlo_figure

    d = exp.data
    if d.get("dimension") == 3:
        return _run_planner_3d(exp, mc_runs, progress)
    cells: list[Cell] = []
    checks: list[tuple[str, str, str]] = []
    figures: list = []
    preset = exp.presets[0]
    for map_name in d["maps"]:
        nominal = planning.fly(map_name, seed=d.get("seed", 0), preset=preset,
                               time_limit=d.get("time_limit", 120.0))
        f = nominal.flight
        cover = nominal.cover
        for label, value in (("nodes", len(cover.nodes)), ("coverage %", 100 * cover.coverage),
                             ("path nodes", len(f.plan.node_indices)),
                             ("nominal flight", f.status), ("time to goal s", f.time_to_goal),
                             ("node-constraint violations", len(f.violations)),
                             ("re-plans", f.replans)):
            text = value if isinstance(value, str) else fmt(value)
            cells.append(Cell(map_name, "nominal (no noise)", label, "—", text, "no thesis value"))
        ok = f.status == "reached" and not f.violations
        checks.append((f"{map_name}: the nominal run reaches the goal with no collision and "
                       "no node-constraint violation", preset,
                       f"{f.status}, {len(f.violations)} violations: "
                       f"{'confirmed' if ok else 'not confirmed'}"))
        figures.append(map_figure(cover.obstacle_map.to_dict(), nodes=cover.bounds.tolist(),
                                  title=f"Fig. 6.8 — {map_name}: {len(cover.nodes)} nodes "
                                        f"(seed {nominal.seed}, coverage {cover.coverage:.1%})"))
        figures.append(flight_figure(nominal))
    mc = d.get("monte_carlo")
    if mc:
        runs = mc_runs or mc["runs"]
        if progress:
            progress(f"  Monte Carlo: {runs} runs × {len(mc['angles'])} angles on {mc['map']}")
        summary = planning.monte_carlo(
            mc["map"], runs=runs, initial_angles_deg=mc["angles"], seed=d.get("seed", 0),
            preset=preset, processes=mc.get("processes", 2), time_limit=mc.get("time_limit", 90.0),
            progress=(lambda k, n: progress(f"  … {k}/{n}") if progress and k % 50 == 0 else None))
        for row in summary["table"]:
            key = f"θ1(0) = {row['theta1_deg']:g}°"
            for label, key_ in (("success %", "success_rate"), ("collision %", "collision_rate"),
                                 ("timeout %", "timeout_rate"),
                                 ("runs with violations %", "violation_rate"),
                                 ("violations in first node %", "violations_in_first_node_share"),
                                 ("deepest violation m", "violation_depth_max_m"),
                                 ("mean time to goal s", "time_to_goal_mean_s")):
                v = row[key_]
                v = None if v is None else (100 * v if label.endswith("%") else v)
                cells.append(Cell(key, f"Monte Carlo ({row['runs']} runs)", label, "—", fmt(v),
                                  "no thesis value"))
        table = {r["theta1_deg"]: r for r in summary["table"]}
        if 60.0 in table and 0.0 in table:
            worse = table[60.0]["success_rate"] < table[0.0]["success_rate"]
            verdict = ("confirmed" if worse and table[60.0]["collision_rate"] > 0
                       else "not confirmed")
            checks.append(("failures (collisions) appear for large initial body angles such as 60°",
                           preset, f"success {table[60.0]['success_rate']:.0%} at 60° against "
                                   f"{table[0.0]['success_rate']:.0%} at 0°, collisions "
                                   f"{table[60.0]['collision_rate']:.0%}: "
                                   f"{verdict}"))
        share = table.get(60.0, {}).get("violations_in_first_node_share")
        if share is not None:
            checks.append(("node-constraint violations happen mostly in the first node", preset,
                           f"{share:.0%} of violations in the first node: "
                           f"{'confirmed' if share > 0.5 else 'not confirmed'}"))
        figures.append(monte_carlo_figure(summary))
    return cells, checks, figures


def _run_planner_3d(exp: Experiment, mc_runs: int | None, progress) -> tuple[list, list, list]:
    """MPC-Graph in 3-D (not in the thesis, thesis-notes §14.6): per map and quadrotor the
    nominal flight; a Monte Carlo table per quadrotor and θ(0); does the appendage help?"""
    from ..engine import planning
    from .planning_plots import flight_figure, monte_carlo_figure

    d = exp.data
    cells: list[Cell] = []
    checks: list[tuple[str, str, str]] = []
    figures: list = []
    preset = exp.presets[0]
    vehicles = d.get("models", list(planning.PLANNER_MODELS_3D))
    for map_name in d["maps"]:
        for model in vehicles:
            r = planning.fly(map_name, seed=d.get("seed", 0), model=model, preset=preset,
                             time_limit=d.get("time_limit", 90.0))
            f = r.flight
            for label, value in (("nodes", len(r.cover.nodes)),
                                 ("coverage %", 100 * r.cover.coverage),
                                 ("path nodes", len(f.plan.node_indices)),
                                 ("nominal flight", f.status),
                                 ("time to goal s", f.time_to_goal),
                                 ("node-constraint violations", len(f.violations)),
                                 ("re-plans", f.replans)):
                text = value if isinstance(value, str) else fmt(value)
                cells.append(Cell(map_name, f"{model}, nominal", label, "—", text,
                                  "not in the thesis"))
            ok = f.status == "reached" and not f.violations
            checks.append((f"3-D {map_name}, {model}: the nominal run reaches the goal with no "
                           "collision and no node-constraint violation", preset,
                           f"{f.status}, {len(f.violations)} violations: "
                           f"{'confirmed' if ok else 'not confirmed'}"))
            if model == vehicles[0]:
                figures.append(flight_figure(r))
    mc = d.get("monte_carlo")
    if not mc:
        return cells, checks, figures
    runs = mc_runs or mc["runs"]
    rates: dict[str, tuple[float, float | None]] = {}
    for model in vehicles:
        if progress:
            progress(f"  Monte Carlo 3-D ({model}): {runs} runs × {len(mc['angles'])} angles "
                     f"on {mc['map']}")
        summary = planning.monte_carlo(
            mc["map"], runs=runs, initial_angles_deg=mc["angles"], seed=d.get("seed", 0),
            model=model, preset=preset, processes=mc.get("processes", 2),
            time_limit=mc.get("time_limit", 90.0))
        for row in summary["table"]:
            for label, key in (("success %", "success_rate"), ("collision %", "collision_rate"),
                               ("timeout %", "timeout_rate"),
                               ("runs with violations %", "violation_rate"),
                               ("deepest violation m", "violation_depth_max_m"),
                               ("mean time to goal s", "time_to_goal_mean_s"),
                               (f"within {planning.GOAL_REGION:g} m of the goal %",
                                "goal_region_rate"),
                               (f"mean time to within {planning.GOAL_REGION:g} m s",
                                "goal_region_time_mean_s")):
                v = row.get(key)
                v = None if v is None else (100 * v if label.endswith("%") else v)
                cells.append(Cell(f"θ(0) = {row[summary['angle_key']]:g}°",
                                  f"{model}, Monte Carlo ({row['runs']} runs)", label, "—",
                                  fmt(v), "not in the thesis"))
        done = summary["runs"]
        n = max(len(done), 1)
        near = [x["goal_region_time_s"] for x in done if x["goal_region_time_s"] is not None]
        rates[model] = {"success": sum(x["status"] == "reached" for x in done) / n,
                        "near": len(near) / n,
                        "time": sum(near) / len(near) if near else None,
                        "collision": sum(x["status"] == "collision" for x in done) / n}
        figures.append(monte_carlo_figure(summary))
    if len(vehicles) == 2:
        checks += _appendage_checks_3d(rates, preset, planning.GOAL_REGION)
    return cells, checks, figures


def _appendage_checks_3d(rates: dict[str, dict[str, Any]], preset: str,
                         region: float) -> list[tuple[str, str, str]]:
    """Does the appendage help in 3-D? Its quadrotor against the conventional one, over all
    Monte Carlo runs: goal reached (strict test), near the goal, collisions, time."""
    (app, a), (conv, c) = rates.items()

    def verdict(ok: bool) -> str:
        return "confirmed" if ok else "not confirmed"

    out = [(f"3-D (not in the thesis): under input noise {app} passes the goal test (0.05 m, "
            f"0.05 m/s) at least as often as {conv}", preset,
            f"{a['success']:.0%} against {c['success']:.0%} of all runs: "
            f"{verdict(a['success'] >= c['success'])}"),
           (f"3-D (not in the thesis): {app} comes within {region:g} m of the goal at least as "
            f"often as {conv}", preset, f"{a['near']:.0%} against {c['near']:.0%}: "
                                        f"{verdict(a['near'] >= c['near'])}"),
           (f"3-D (not in the thesis): {app} collides no more often than {conv}", preset,
            f"{a['collision']:.0%} against {c['collision']:.0%}: "
            f"{verdict(a['collision'] <= c['collision'])}")]
    if a["time"] is not None and c["time"] is not None:
        out.append((f"3-D (not in the thesis): {app} gets within {region:g} m of the goal no "
                    f"later than {conv} on average", preset,
                    f"{a['time']:.2f} s against {c['time']:.2f} s: "
                    f"{verdict(a['time'] <= c['time'])}"))
    return out


def evaluate(exp: Experiment, runner: Runner | None = None, *, mc_runs: int | None = None,
             progress: Callable[[str], None] | None = None) -> Section:
    """Run one experiment and collect its cells, checks and figures."""
    runner = runner or Runner()
    start = time.perf_counter()
    checks: list = []
    figures: list = []
    if exp.kind == "planner":
        cells, checks, figures = _run_planner(exp, mc_runs, progress)
    elif exp.kind == "matrices":
        cells = _run_matrices(exp)
    elif exp.kind == "table":
        cells, checks = _run_table(exp, runner)
    else:
        cells, checks, figures = _run_figure(exp, runner)
    return Section(exp, cells, checks, figures, time.perf_counter() - start)


# -- report -----------------------------------------------------------------------------
def _counts(cells: Sequence[Cell]) -> str:
    tally: dict[str, int] = {}
    for c in cells:
        tally[c.verdict] = tally.get(c.verdict, 0) + 1
    return ", ".join(f"{v} {k}" for k, v in sorted(tally.items()))


def claims_by_preset(sections: Sequence[Section]) -> list[tuple[str, str, dict[str, str]]]:
    """(experiment id, claim, {preset: outcome}) for every checked claim."""
    rows: dict[tuple[str, str], dict[str, str]] = {}
    for s in sections:
        for claim, preset, outcome in s.checks:
            rows.setdefault((s.experiment.id, claim), {})[preset] = outcome
    return [(exp_id, claim, by) for (exp_id, claim), by in rows.items()]


def _markdown(sections: Sequence[Section]) -> str:
    lines = ["# Thesis reproduction report", "",
             "Every number below was computed by `workbench reproduce` in this run. "
             "Verdicts: *match* (within the stated tolerance), *differs* (with the reason, "
             "or 'unexplained'), *not comparable* (the thesis quantity is undefined), "
             "*failed* (our run diverged).", ""]
    claims = claims_by_preset(sections)
    if claims:
        lines += ["## Does the appendage still win under the `consistent` preset?", "",
                  "The thesis' claims, checked under its own quirks (`thesis`: design/plant "
                  "mass mismatch E1/E7, joint torque without reaction E2) and under "
                  "`consistent` (one parameter set, reaction torque on the body):", "",
                  "| experiment | claim | thesis | consistent |", "|---|---|---|---|"]
        for exp_id, claim, by in claims:
            lines.append(f"| {exp_id} | {claim} | {by.get('thesis', '—')} | "
                         f"{by.get('consistent', '—')} |")
        lines.append("")
    for s in sections:
        d = s.experiment.data
        lines += [f"## {s.experiment.title}", "", f"*{d.get('source', '')}* — id "
                  f"`{s.experiment.id}`, {len(s.cells)} cells ({_counts(s.cells)}), "
                  f"{s.seconds:.1f} s", ""]
        if d.get("setup"):
            lines += [d["setup"].strip(), ""]
        if d.get("claim"):
            lines += [f"**Thesis claim:** {d['claim'].strip()}", ""]
        presets = s.experiment.presets
        extra_heads = [f"ours ({p})" for p in presets[1:]]
        head = ["row", "vehicle / matrix", "quantity", "thesis", f"ours ({presets[0]})",
                "verdict", *extra_heads, "note"]
        lines += ["| " + " | ".join(head) + " |", "|" + "---|" * len(head)]
        for c in s.cells:
            row = [c.row, c.vehicle, c.column, c.thesis, c.ours, c.verdict,
                   *(c.extra.get(p, "") for p in presets[1:]), c.note]
            lines.append("| " + " | ".join(str(v).replace("|", "/") for v in row) + " |")
        lines.append("")
        if s.checks:
            lines += ["**Claims checked:**", ""]
            lines += [f"- {claim} — *{preset}*: {outcome}" for claim, preset, outcome in s.checks]
            lines.append("")
        if d.get("discussion"):
            lines += [d["discussion"].strip(), ""]
    return "\n".join(lines)


def _html(sections: Sequence[Section]) -> str:
    parts = ["<!doctype html><html><head><meta charset='utf-8'>",
             "<title>Thesis reproduction report</title><style>",
             "body{font-family:system-ui,sans-serif;max-width:1200px;margin:2em auto;"
             "padding:0 1em}",
             "table{border-collapse:collapse;font-size:13px;margin:1em 0}",
             "td,th{border:1px solid #ccc;padding:3px 6px;text-align:left}",
             ".match{background:#e6f4ea}.differs{background:#fdecea}.failed{background:#fde2c8}",
             "</style></head><body><h1>Thesis reproduction report</h1>"]
    claims = claims_by_preset(sections)
    if claims:
        parts.append("<h2>Does the appendage still win under the consistent preset?</h2>"
                     "<table><tr><th>experiment</th><th>claim</th><th>thesis</th>"
                     "<th>consistent</th></tr>")
        for exp_id, claim, by in claims:
            parts.append("<tr>" + "".join(f"<td>{html.escape(v)}</td>" for v in (
                exp_id, claim, by.get("thesis", "—"), by.get("consistent", "—"))) + "</tr>")
        parts.append("</table>")
    first = True
    for s in sections:
        d = s.experiment.data
        presets = s.experiment.presets
        parts.append(f"<h2>{html.escape(s.experiment.title)}</h2><p><i>"
                     f"{html.escape(d.get('source', ''))}</i> — {len(s.cells)} cells "
                     f"({html.escape(_counts(s.cells))})</p>")
        for key in ("setup", "claim"):
            if d.get(key):
                parts.append(f"<p><b>{key.title()}:</b> {html.escape(d[key].strip())}</p>")
        head = ["row", "vehicle / matrix", "quantity", "thesis", f"ours ({presets[0]})",
                "verdict", *[f"ours ({p})" for p in presets[1:]], "note"]
        parts.append("<table><tr>" + "".join(f"<th>{html.escape(h)}</th>" for h in head) + "</tr>")
        for c in s.cells:
            vals = [c.row, c.vehicle, c.column, c.thesis, c.ours, c.verdict,
                    *(c.extra.get(p, "") for p in presets[1:]), c.note]
            parts.append(f"<tr class='{c.verdict.split()[0]}'>"
                         + "".join(f"<td>{html.escape(str(v))}</td>" for v in vals) + "</tr>")
        parts.append("</table>")
        if s.checks:
            parts.append("<ul>" + "".join(
                f"<li>{html.escape(c)} — <i>{p}</i>: {html.escape(o)}</li>" for c, p, o in s.checks)
                + "</ul>")
        if d.get("discussion"):
            parts.append(f"<p>{html.escape(d['discussion'].strip())}</p>")
        for fig in s.figures:
            parts.append(fig.to_html(full_html=False, include_plotlyjs=first))
            first = False
    parts.append("</body></html>")
    return "\n".join(parts)


def reproduce(ids: Sequence[str] | None = None, *, out_dir: Path = Path("reports"),
              progress: Callable[[str], None] | None = None,
              mc_runs: int | None = None) -> list[Path]:
    """Run the named experiments (default: all) and write ``report.md`` and ``report.html``."""
    exps = [get_experiment(i) for i in ids] if ids else list_experiments()
    runner = Runner(progress=progress)
    sections = []
    for exp in exps:
        if progress:
            progress(f"{exp.id}: {exp.title}")
        sections.append(evaluate(exp, runner, mc_runs=mc_runs, progress=progress))
    out_dir.mkdir(parents=True, exist_ok=True)
    md = _markdown(sections)
    paths = [out_dir / "report.md", out_dir / "report.html"]
    paths[0].write_text(md, encoding="utf-8")
    paths[1].write_text(_html(sections), encoding="utf-8")
    return paths
