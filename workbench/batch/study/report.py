"""A study's report: heatmap data and plotly heatmaps of the report metrics (benefit ratios with
a partner), the summary tables per grid value and per panel — as data, as text (``workbench
sweep``) and as ``report.html``.
"""

from __future__ import annotations

import itertools
import json
import math
import os
import statistics
from html import escape
from pathlib import Path
from typing import TYPE_CHECKING, Any, Mapping, Sequence

from models import ConfigError

from .benefit import RATIO_CLIP, cell_text, verdict_share
from .spec import Study, grid_value_text, same_grid_value

if TYPE_CHECKING:
    from .run import StudyResult


def metric_column(study: Study, metric: str) -> str:
    """The row column a report metric reads: its benefit ratio with a partner."""
    return f"benefit.{metric}" if study.partner else metric


def _row_grid_values(study: Study, row: Mapping[str, Any]) -> dict[str, Any]:
    """{grid key: value} of a row (read from its ``point`` column)."""
    return dict(zip(study.grid, json.loads(row["point"])))


def heatmap_data(study: Study, rows: Sequence[Mapping[str, Any]], metric: str,
                 axes: tuple[str, str] | None = None,
                 where: Mapping[str, Any] | None = None) -> dict[str, Any]:
    """One heatmap panel's data: ``metric`` over the two ``axes`` (x, y), the other grid
    keys fixed by ``where`` (a key not given: its first value).

    Returns
    -------
    dict
        ``x``, ``y`` (axis values as in the grid), ``z`` (len(y) × len(x) nested lists of
        float or None: no row yet, or no value), ``status`` (same shape: ``"ok"``, ours
        when not ok such as ``"diverged"``, ``"partner diverged"``, None: no row yet),
        ``points`` (same shape: each cell's row key, for :meth:`Study.cell`), ``column``
        (the row column read), ``axes``, ``where`` — plain data a browser panel can draw.
    """
    x_key, y_key = axes or study.axes or (None, None)
    if x_key is None:
        raise ConfigError("study.axes", "a heatmap needs two grid keys")
    fixed = {k: (where or {}).get(k, v[0]) for k, v in study.grid.items()
             if k not in (x_key, y_key)}
    column = metric_column(study, metric)
    xs, ys = study.grid[x_key], study.grid[y_key]
    z: list[list[float | None]] = [[None] * len(xs) for _ in ys]
    status: list[list[str | None]] = [[None] * len(xs) for _ in ys]
    points: list[list[str]] = [[""] * len(xs) for _ in ys]
    keys = list(study.grid)
    for i, y in enumerate(ys):
        for k, x in enumerate(xs):
            cell = {**fixed, x_key: x, y_key: y}
            points[i][k] = study.point_key(tuple(cell[key] for key in keys))
    for row in rows:
        p = _row_grid_values(study, row)
        if not all(same_grid_value(p[k], v) for k, v in fixed.items()):
            continue
        i = next(j for j, v in enumerate(ys) if same_grid_value(v, p[y_key]))
        k = next(j for j, v in enumerate(xs) if same_grid_value(v, p[x_key]))
        value = row.get(column)
        z[i][k] = None if value is None else float(value)
        status[i][k] = row["status"] if row["status"] != "ok" or not study.partner else (
            "ok" if row.get("partner.status") == "ok" else f"partner {row.get('partner.status')}")
    return {"x": list(xs), "y": list(ys), "z": z, "status": status, "points": points,
            "column": column, "axes": [x_key, y_key], "where": fixed}


def panels(study: Study, axes: tuple[str, str] | None = None) -> list[dict[str, Any]]:
    """The combinations of the grid keys other than ``axes`` with more than one value: one
    heatmap panel each."""
    axes = axes or study.axes
    others = [k for k, v in study.grid.items() if k not in (axes or ()) and len(v) > 1]
    return [dict(zip(others, combo)) for combo in
            itertools.product(*(study.grid[k] for k in others))]


def heatmap_figure(study: Study, rows: Sequence[Mapping[str, Any]], metric: str,
                   axes: tuple[str, str] | None = None):
    """Plotly heatmaps of ``metric`` (its benefit ratio with a partner: blue < 1, the
    appendage helps; red > 1) over ``axes``, one panel per value of the other grid keys."""
    import plotly.graph_objects as go
    from plotly.subplots import make_subplots

    axes = axes or study.axes
    combos = panels(study, axes)
    n = len(combos)
    cols = min(n, 4 if n != 6 else 3)
    nrows = math.ceil(n / cols)
    titles = [_panel_title(c) if c else metric for c in combos]
    fig = make_subplots(rows=nrows, cols=cols, subplot_titles=titles,
                        horizontal_spacing=0.06, vertical_spacing=min(0.12, 0.6 / nrows))
    ratio = study.partner
    for j, where in enumerate(combos):
        d = heatmap_data(study, rows, metric, axes, where)
        z = [[None if v is None else (min(v, RATIO_CLIP) if ratio else v) for v in line]
             for line in d["z"]]
        text = [[cell_text(v, ratio, st) for v, st in zip(line, sts)]
                for line, sts in zip(d["z"], d["status"])]
        fig.add_trace(go.Heatmap(
            x=[grid_value_text(v) for v in d["x"]], y=[grid_value_text(v) for v in d["y"]],
            z=z, text=text,
            texttemplate="%{text}", colorscale="RdBu_r" if ratio else "Viridis",
            zmin=0.0 if ratio else None, zmax=RATIO_CLIP if ratio else None,
            zmid=1.0 if ratio else None, showscale=j == 0, xgap=1, ygap=1,
            hovertemplate=f"{axes[0]} = %{{x}}<br>{axes[1]} = %{{y}}<br>{d['column']} = "
                          "%{text}<extra></extra>",
            colorbar={"title": "ours / partner" if ratio else metric}),
            row=j // cols + 1, col=j % cols + 1)
        fig.update_xaxes(title_text=axes[0], type="category", row=j // cols + 1,
                         col=j % cols + 1)
        fig.update_yaxes(title_text=axes[1], type="category", row=j // cols + 1,
                         col=j % cols + 1)
    what = (f"benefit in {metric}: ours / partner's (< 1: the appendage helps)" if ratio
            else metric)
    fig.update_layout(title=f"{study.name}: {what}", height=max(360, 300 * nrows),
                      margin={"t": 90, "l": 60, "r": 30})
    fig.update_annotations(font_size=12)
    return fig


def _quantities(values: Sequence[float], partner: bool) -> dict[str, Any]:
    """``points`` (how many ``values``), the shares where the appendage ``helps`` and
    ``hurts`` (None without a partner) and the ``median`` of a metric's values."""
    return {"points": len(values), "helps": verdict_share(values, "helps", partner),
            "hurts": verdict_share(values, "hurts", partner),
            "median": statistics.median(values) if values else None}


def summary_table(study: Study, rows: Sequence[Mapping[str, Any]],
                  metric: str) -> list[dict[str, Any]]:
    """Per grid key and value (and ``all``): points with a value of ``metric``, the
    shares where the appendage helps (ratio < 1 − BENEFIT_TIE) and hurts (> 1 +
    BENEFIT_TIE), and the median ratio (without a partner: the metric's median)."""
    column = metric_column(study, metric)
    parsed = [(_row_grid_values(study, r), r.get(column)) for r in rows]

    def line(key: str, value: Any, values: list[float]) -> dict[str, Any]:
        finite = [v for v in values if not math.isinf(v)]
        return {"key": key, "value": value, **_quantities(values, study.partner),
                "finite_median": statistics.median(finite) if finite else None}

    out = [line("all", "", [float(v) for _, v in parsed if v is not None])]
    for key in study.grid:
        if len(study.grid[key]) < 2:
            continue
        for value in study.grid[key]:
            out.append(line(key, value, [float(v) for p, v in parsed
                                         if v is not None and same_grid_value(p[key], value)]))
    return out


def panel_table(study: Study, rows: Sequence[Mapping[str, Any]]) -> list[dict[str, Any]]:
    """Per heatmap panel (a combination of the grid keys other than the axes): for every
    report metric the points with a value, the share where the appendage helps, where it
    hurts, and the median — the heatmaps in numbers."""
    parsed = [(_row_grid_values(study, r), r) for r in rows]
    out = []
    for where in panels(study) or [{}]:
        mine = [r for p, r in parsed
                if all(same_grid_value(p[k], v) for k, v in where.items())]
        entry: dict[str, Any] = {"panel": where}
        for metric in study.metrics:
            column = metric_column(study, metric)
            entry[column] = _quantities(
                [float(r[column]) for r in mine if r.get(column) is not None], study.partner)
        out.append(entry)
    return out


def panel_text(study: Study, rows: Sequence[Mapping[str, Any]]) -> str:
    """:func:`panel_table` as text: a line per panel, ``helps/hurts median`` per metric."""
    table = panel_table(study, rows)
    columns = [metric_column(study, m) for m in study.metrics]
    width = max([5] + [len(_panel_title(t["panel"])) for t in table]) + 2
    names = [c.removeprefix("benefit.") for c in columns]
    widths = [max(26, len(n) + 2) for n in names]  # a long name keeps its column apart
    head = f"{'panel':<{width}}" + "".join(f"{n:>{w}}" for n, w in zip(names, widths))
    sub = f"{'':<{width}}" + "".join(f"{'helps hurts median':>{w}}" if study.partner
                                     else f"{'median':>{w}}" for w in widths)
    lines = [head, sub]
    for t in table:
        cells = []
        for c in columns:
            e = t[c]
            med = cell_text(e["median"], study.partner)
            cells.append(f"{_pct(e['helps']):>5} {_pct(e['hurts']):>5} {med:>6}"
                         if study.partner else med)
        lines.append(f"{_panel_title(t['panel']):<{width}}"
                     + "".join(f"{c:>{w}}" for c, w in zip(cells, widths)))
    return "\n".join(lines)


def _panel_title(where: Mapping[str, Any]) -> str:
    """A panel named by its fixed grid values (``thesis · m 0.5``; ``all`` for none)."""
    return " · ".join(grid_value_text(v) if isinstance(v, str)
                      else f"{k.split('.')[-1]} {grid_value_text(v)}"
                      for k, v in where.items()) or "all"


# -- the summary tables: built once, rendered as text (the CLI) and as HTML (report.html) -----
SUMMARY_ALIGN = {"grid key": "<22", "value": ">12", "points": ">8", "helps": ">8",
                 "hurts": ">8", "median": ">10"}
"""The summary table's columns and their text alignment and width."""


def _summary_cells(study: Study, rows: Sequence[Mapping[str, Any]],
                   metric: str) -> tuple[list[str], list[list[str]]]:
    """:func:`summary_table` of ``metric`` as cell texts: the column names (helps and hurts
    with a partner only) and one list of cells per line."""
    names = ["grid key", "value", "points"] + (["helps", "hurts"] if study.partner
                                               else []) + ["median"]
    lines = []
    for r in summary_table(study, rows, metric):
        shares = [_pct(r["helps"]), _pct(r["hurts"])] if study.partner else []
        lines.append([r["key"], grid_value_text(r["value"]), str(r["points"]), *shares,
                      cell_text(r["median"], study.partner)])
    return names, lines


def _panels_over(study: Study) -> str | None:
    """``over <x axis> × <y axis>`` when the report has more than one panel, else None."""
    if study.axes and panels(study):
        return f"over {study.axes[0]} × {study.axes[1]}"
    return None


def summary_text(study: Study, rows: Sequence[Mapping[str, Any]]) -> str:
    """The summary tables of every report metric, as text."""
    key_width = max([22] + [len(k) + 2 for k in study.grid])  # a long key keeps apart
    align = {**SUMMARY_ALIGN, "grid key": f"<{key_width}"}

    def text_line(names: list[str], cells: list[str]) -> str:
        return "".join(f"{c:{align[n]}}" for n, c in zip(names, cells))

    blocks = []
    for metric in study.metrics:
        names, lines = _summary_cells(study, rows, metric)
        head = (f"{metric_column(study, metric)}" + (" (ours / partner; < 1: the appendage "
                                                     "helps)" if study.partner else ""))
        blocks.append("\n".join([head, text_line(names, names)]
                                + [text_line(names, cells) for cells in lines]))
    over = _panels_over(study)
    if over:
        blocks.append(f"by panel ({over}):\n" + panel_text(study, rows))
    return "\n\n".join(blocks)


def _summary_html(study: Study, rows: Sequence[Mapping[str, Any]]) -> str:
    """The summary tables of every report metric, as HTML."""
    parts = []
    for metric in study.metrics:
        names, lines = _summary_cells(study, rows, metric)
        head = "<tr>" + "".join(f"<th>{n}</th>" for n in names) + "</tr>"
        body = "".join("<tr>" + "".join(f"<td>{escape(c)}</td>" for c in cells) + "</tr>"
                       for cells in lines)
        parts.append(f"<h3>{escape(metric_column(study, metric))}</h3>"
                     f"<table>{head}{body}</table>")
    over = _panels_over(study)
    if over:
        parts.append(f"<h3>By panel ({escape(over)})</h3>"
                     f"<pre>{escape(panel_text(study, rows))}</pre>")
    return "\n".join(parts)


def _pct(v: float | None) -> str:
    return "—" if v is None else f"{v:.0%}"


def json_safe(value: Any) -> Any:
    """``value`` with non-finite floats as JSON can hold them: "inf", "-inf", None (NaN)."""
    if isinstance(value, float) and not math.isfinite(value):
        return "inf" if value > 0 else ("-inf" if value < 0 else None)
    if isinstance(value, dict):
        return {k: json_safe(v) for k, v in value.items()}
    if isinstance(value, list):
        return [json_safe(v) for v in value]
    return value



def write_report(result: StudyResult, folder: str | Path) -> Path:
    """``report.html``: the heatmaps of every report metric and the summary tables."""
    study, rows = result.study, result.rows
    path = Path(folder) / "report.html"
    figures = []
    if study.axes:
        for i, metric in enumerate(study.metrics):
            fig = heatmap_figure(study, rows, metric)
            figures.append(fig.to_html(full_html=False, include_plotlyjs=i == 0))
    statuses = ", ".join(f"{k} {v}" for k, v in sorted(result.statuses.items()))
    done = f"{len(rows)} of {len(study.points())} grid points"
    note = ("" if len(rows) == len(study.points())
            else " — incomplete: <code>workbench sweep … --resume</code> runs the rest")
    partner = ("Each point is flown by the appendage vehicle and by its conventional partner "
               "with the same settings; a cell is ours / partner's (blue &lt; 1: the appendage "
               "helps; ∞: ours did not settle while the partner's did; 0: the reverse; "
               "div.: ours diverged (ratio ∞); — no figure). Colours are clipped at 2."
               if study.partner else "")
    html = f"""<!DOCTYPE html><html><head><meta charset="utf-8">
<title>{escape(study.name)}</title>
<style>body{{font-family:sans-serif;margin:2em}} table{{border-collapse:collapse;margin:1em 0}}
td,th{{border:1px solid #ccc;padding:2px 8px;text-align:right}}</style></head><body>
<h1>{escape(study.name)}</h1><p>{escape(study.description)}</p>
<p>{done}{note}; statuses: {escape(statuses)}. {partner}</p>
{''.join(figures)}
<h2>Summary</h2>{_summary_html(study, rows)}
</body></html>"""
    tmp = path.with_name(path.name + ".tmp")
    tmp.write_text(html, encoding="utf-8")
    os.replace(tmp, path)
    return path
