"""A lesson's handout: every step computed by the engine, one self-contained HTML page.

``workbench lesson NAME --out DIR`` writes ``DIR/index.html``: the lesson's title, and for
each step its heading, its text, what it changes, what to look at, how its run ended, a
small table of the figures the text speaks of and its plotly figures — the closed-loop
responses (:func:`~workbench.reports.plots.response_figure`, with the comparison vehicle
when the step compares) or the planner's map, graph, flight and Monte Carlo fan
(:mod:`workbench.reports.planning_plots`). plotly.js is inlined once, before the first
figure; the page loads nothing from elsewhere.
"""

from __future__ import annotations

import copy
import html
import math
import time
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Callable

import numpy as np

from ..engine import planning
from ..engine.closed_loop import Result, exceeded, run
from ..engine.scenario import Scenario
from . import markdown
from .lessons import Lesson, Step
from .planning_plots import flight_figure, flight_signals_figure, map_figure, monte_carlo_figure
from .plots import response_figure, signal_unit


@dataclass
class StepOutcome:
    """What one step's run gave.

    Attributes
    ----------
    step : Step
    ok : bool
        Every run of the step ended as it should: ``ok`` (closed loop), a path found
        (graph), the goal reached (flight), the batch complete (Monte Carlo).
    outcome : str
        One line saying how it ended (plain text).
    header, rows : list
        A small table of the figures the step's text speaks of (plain text cells).
    figures : list of plotly Figure
    preformatted : str
        A text table to show as is (the Monte Carlo summary), or "".
    seconds : float
        Wall time of the step's runs.
    """

    step: Step
    ok: bool
    outcome: str
    header: list[str] = field(default_factory=list)
    rows: list[list[str]] = field(default_factory=list)
    figures: list[Any] = field(default_factory=list)
    preformatted: str = ""
    seconds: float = 0.0


def run_step(step: Step, *, cancel: Any = None) -> StepOutcome:
    """Compute one step (its ``run``) with the engine."""
    start = time.perf_counter()
    compute = {"vehicle": _vehicle, "graph": _graph, "fly": _fly,
               "montecarlo": _montecarlo, "none": _text_only}[step.run]
    out = compute(step, cancel)
    out.seconds = time.perf_counter() - start
    return out


def _text_only(step: Step, cancel: Any) -> StepOutcome:
    return StepOutcome(step, True, "text only: nothing to run")


def _label(result: Result) -> str:
    m = result.model
    return f"{m.name} ({m.preset}, {result.scenario.controller})"


def _vehicle(step: Step, cancel: Any) -> StepOutcome:
    results = [run(Scenario.from_dict(copy.deepcopy(step.scenario)), cancel=cancel)]
    other = step.comparison_scenario()
    if other is not None:
        results.append(run(Scenario.from_dict(other), cancel=cancel))
    labels = [_label(r) for r in results]
    signals = step.look_at.signals
    states = [n for n in signals if any(n in r.model.state_names for r in results)]
    inputs = [n for n in signals if n not in states]
    fig = response_figure(results, labels=labels, states=states or None,
                          inputs=inputs or None, title="", disturbances=True)
    lines = []
    for r, lab in zip(results, labels):
        over = exceeded(r)
        lines.append(f"{lab}: {r.status}" + (f" ({r.reason})" if r.reason else "")
                     + (f"; bounds exceeded: {', '.join(over)}" if over else ""))
    header, rows = _response_table(results, labels, states or _positions_and_angles(results),
                                   inputs)
    return StepOutcome(step, all(r.status == "ok" for r in results), "; ".join(lines),
                       header, rows, [fig])


def _positions_and_angles(results: list[Result]) -> list[str]:
    m = results[0].model
    return [n for n in m.state_names if n in ("x", "y", "z") or n in m.spec.angle_states]


def _response_table(results: list[Result], labels: list[str], states: list[str],
                    inputs: list[str]) -> tuple[list[str], list[list[str]]]:
    """Per run: for each state its settling time and range, for each input its range, the
    world's figures where a run has them (:data:`WORLD_COLUMNS`: under disturbances the
    body angle's RMS and peak, the position's peak and the recovery time; with an estimator
    its RMS error), the thrust effort and total variation and the bounds exceeded (display
    units: degrees, m, N, N·m)."""
    model = results[0].model
    header = ["run", "status"]
    for n in states:
        unit = signal_unit(next(r.model for r in results if n in r.model.state_names),
                           "state", n)
        header += [f"{n} settles (s)", f"{n} range ({unit})"]
    header += [f"{n} range ({signal_unit(model, 'input', n)})" for n in inputs]
    disturbed = any(r.disturbances for r in results)
    world = [(head, key, digits) for head, key, digits in WORLD_COLUMNS
             if (disturbed and key != "estimate_rms")
             or (key == "estimate_rms" and any(r.summary.get(key) is not None
                                               for r in results))]
    header += [head for head, _, _ in world]
    header += ["thrust effort (N·s)", "thrust variation (N)", "bounds exceeded"]
    rows = []
    for r, lab in zip(results, labels):
        row = [lab, r.status]
        for n in states:
            if n not in r.model.state_names:
                row += ["—", "—"]
                continue
            settle = r.metrics[n]["settling_time"]
            row += ["—" if settle is None else f"{settle:.2f}", _range(r.state(n),
                                                                      r.model.is_angle(n))]
        for n in inputs:
            row.append(_range(r.input(n), False) if n in r.model.input_names else "—")
        for _, key, digits in world:
            v = r.summary.get(key)
            row.append("—" if v is None else f"{v:.{digits}f}")
        row += [f"{r.summary['thrust_effort']:.2f}",
                f"{r.summary['thrust_total_variation']:.1f}", ", ".join(exceeded(r)) or "none"]
        rows.append(row)
    return header, rows


WORLD_COLUMNS = (("body angle RMS (°)", "body_angle_rms_deg", 2),
                 ("body-angle peak (°)", "disturbance_peak_deg", 2),
                 ("position peak (m)", "disturbance_peak_m", 3),
                 ("recovery (s)", "disturbance_recovery_s", 2),
                 ("estimate RMS (m)", "estimate_rms", 4))
"""(column, summary key, decimals) of the world's figures in a step's table: the body angle
RMS and the disturbance figures when a run meets disturbances, the estimate's error when an
estimator ran (recovery "—": never within the run)."""


def _range(values: np.ndarray, angle: bool) -> str:
    v = np.degrees(values) if angle else np.asarray(values)
    v = v[np.isfinite(v)]
    if not v.size:
        return "—"
    digits = 1 if angle else 3
    return f"{v.min():.{digits}f} … {v.max():.{digits}f}"


def _graph(step: Step, cancel: Any) -> StepOutcome:
    omap = step.planner_map()
    cover, path = planning.plan(omap, seed=step.planner["seed"])
    fig = map_figure(omap.to_dict(), nodes=cover.bounds, path=list(path.node_indices),
                     title=f"{omap.name}: {len(cover.nodes)} nodes, path "
                           f"{list(path.node_indices)}")
    outcome = (f"{omap.name} (seed {step.planner['seed']}): {len(cover.nodes)} nodes covering "
               f"{cover.coverage:.1%} of the free space; "
               + (f"path through nodes {list(path.node_indices)}" if path.found
                  else f"no path: {path.message}"))
    return StepOutcome(step, bool(path.found), outcome, figures=[fig])


def _fly(step: Step, cancel: Any) -> StepOutcome:
    omap = step.planner_map()
    result = planning.fly(omap, seed=step.planner["seed"], model=step.planner_model(),
                          cancel=cancel)
    f = result.flight
    outcome = (f"{omap.name}, {result.model.name}: {f.status}" + (f" ({f.reason})" if f.reason
                                                                 else "")
               + f" after {f.t[-1]:.1f} s; {len(result.cover.nodes)} nodes, path "
               f"{list(f.plan.node_indices)}; {len(f.violations)} node-bound violations "
               f"(deepest {f.max_violation:.3f} m), {f.replans} re-plans")
    figures = [flight_figure(result)]
    if step.look_at.signals:
        figures.append(flight_signals_figure(result, step.look_at.signals))
    header = ["vehicle", "status", "flight time (s)", "violations"]
    names = list(step.look_at.signals)
    header += [f"{n} range ({signal_unit(result.model, _kind(result.model, n), n)})"
               for n in names]
    row = [result.model.name, f.status, f"{f.t[-1]:.1f}", str(len(f.violations))]
    for n in names:
        if n in result.model.state_names:
            row.append(_range(f.x[:, result.model.state_index(n)], result.model.is_angle(n)))
        else:
            row.append(_range(f.u[:, result.model.input_index(n)], False))
    return StepOutcome(step, f.status == "reached", outcome, header, [row], figures)


def _kind(model: Any, name: str) -> str:
    return "state" if name in model.state_names else "input"


def _montecarlo(step: Step, cancel: Any) -> StepOutcome:
    p = step.planner
    omap = step.planner_map()
    summary = planning.monte_carlo(omap, runs=p["runs"], initial_angles_deg=p["angles_deg"],
                                   seed=p["seed"], model=step.planner_model(), cancel=cancel)
    counts: dict[str, int] = {}
    for r in summary["runs"]:
        counts[r["status"]] = counts.get(r["status"], 0) + 1
    done = ", ".join(f"{k} {v}" for k, v in sorted(counts.items()))
    outcome = (f"{omap.name}, {summary['model']}: {len(summary['runs'])} noisy flights "
               f"({p['runs']} per initial angle): {done}"
               + ("" if summary["complete"] else " (incomplete)"))
    return StepOutcome(step, bool(summary["complete"]), outcome,
                       figures=[monte_carlo_figure(summary)],
                       preformatted=planning.monte_carlo_table(summary))


# -- the page --------------------------------------------------------------------------------
_STYLE = """body{font-family:system-ui,sans-serif;max-width:1100px;margin:2em auto;padding:0 1em;
line-height:1.45;color:#222}
h1{margin-bottom:.2em}section{border-top:1px solid #ddd;margin-top:2em;padding-top:.5em}
.look{background:#eef5fb;border-left:4px solid #1f77b4;padding:.4em .8em;margin:1em 0}
.sets{font-size:90%;color:#444}.outcome{font-size:90%}
.bad{background:#fdecea;border-left:4px solid #d62728;padding:.4em .8em}
table{border-collapse:collapse;font-size:13px;margin:.6em 0}
td,th{border:1px solid #ccc;padding:3px 6px;text-align:left}pre{font-size:12px}
code{background:#f3f3f3;padding:0 .2em}"""


def settings_text(changes: dict[str, Any], prefix: str = "") -> list[str]:
    """A step's changes as ``key = value`` lines, tables dotted (``initial.theta1 = 30``)."""
    out = []
    for key, value in changes.items():
        if isinstance(value, dict):
            out += settings_text(value, f"{prefix}{key}.")
        else:
            out.append(f"{prefix}{key} = {_value(value)}")
    return out


def _value(v: Any) -> str:
    if isinstance(v, bool):
        return "true" if v else "false"
    if isinstance(v, str):
        return f'"{v}"'
    if isinstance(v, float) and math.isinf(v):
        return "inf" if v > 0 else "-inf"
    if isinstance(v, list):
        return "[" + ", ".join(_value(x) for x in v) + "]"
    return repr(v)


def handout_html(lesson: Lesson, outcomes: list[StepOutcome]) -> str:
    """The handout page of ``lesson`` with the outcomes of its steps (one each, in order)."""
    esc = html.escape
    parts = ["<!doctype html><html lang='en'><head><meta charset='utf-8'>",
             f"<title>{esc(lesson.title)}</title><style>{_STYLE}</style></head><body>",
             f"<h1>{esc(lesson.title)}</h1>"]
    if lesson.description:
        parts.append(markdown.to_html(lesson.description))
    parts.append(f"<p class='sets'>Lesson <code>{esc(lesson.name)}</code>, "
                 f"{len(lesson.steps)} steps. Every figure was computed by "
                 f"<code>workbench lesson {esc(lesson.name)}</code> from the step's settings; "
                 "each step's settings apply on top of the previous step's.</p>")
    bad = [o for o in outcomes if not o.ok]
    if bad:
        parts.append("<div class='bad'><b>Not every run ended as it should:</b><ul>"
                     + "".join(f"<li>step {o.step.number} ({esc(o.step.heading)}): "
                               f"{esc(o.outcome)}</li>" for o in bad) + "</ul></div>")
    first = True
    for o in outcomes:
        s = o.step
        parts.append(f"<section id='step-{s.number}'><h2>Step {s.number}: {esc(s.heading)}</h2>")
        parts.append(markdown.to_html(s.text))
        changes = settings_text(s.changes)
        if changes:
            parts.append("<p class='sets'><b>This step sets</b> "
                         + ", ".join(f"<code>{esc(c)}</code>" for c in changes) + "</p>")
        signals = (" <span class='sets'>(plotted: " + ", ".join(
            f"<code>{esc(n)}</code>" for n in s.look_at.signals) + ")</span>"
                   if s.look_at.signals else "")
        parts.append(f"<div class='look'><b>Look at:</b> "
                     f"{markdown.to_html(s.look_at.text)}{signals}</div>")
        parts.append(f"<p class='outcome{'' if o.ok else ' bad'}'><b>Run:</b> "
                     f"{esc(o.outcome)} ({o.seconds:.1f} s)</p>")
        if o.rows:
            parts.append("<table><tr>" + "".join(f"<th>{esc(h)}</th>" for h in o.header)
                         + "</tr>" + "".join("<tr>" + "".join(f"<td>{esc(c)}</td>" for c in r)
                                             + "</tr>" for r in o.rows) + "</table>")
        if o.preformatted:
            parts.append(f"<pre>{esc(o.preformatted)}</pre>")
        for fig in o.figures:
            parts.append(fig.to_html(full_html=False, include_plotlyjs=first))
            first = False
        parts.append("</section>")
    parts.append("</body></html>")
    return "\n".join(parts)


def write_handout(lesson: Lesson, out_dir: str | Path, *,
                  progress: Callable[[str], None] | None = None,
                  cancel: Any = None) -> tuple[Path, list[StepOutcome]]:
    """Run every step of ``lesson`` and write ``out_dir/index.html`` (the folder is created).
    A step whose run does not end as it should is still shown, and said so at the top.

    Parameters
    ----------
    progress
        Called with one line per step as it finishes (``step 2/5: heading: outcome``).

    Returns
    -------
    path : Path
        The page written.
    outcomes : list of StepOutcome
        One per step, in order.
    """
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    outcomes = []
    for s in lesson.steps:
        o = run_step(s, cancel=cancel)
        outcomes.append(o)
        if progress is not None:
            progress(f"step {s.number}/{len(lesson.steps)}: {s.heading}: "
                     f"{'' if o.ok else 'NOT OK: '}{o.outcome} ({o.seconds:.1f} s)")
    path = out / "index.html"
    path.write_text(handout_html(lesson, outcomes), encoding="utf-8")
    return path, outcomes
