"""Design studies: a base scenario, a grid of dotted scenario keys, every combination run
through the batch runner (:mod:`workbench.batch.jobs`), with the conventional partner flown
alongside, rows stored as they finish, and a report of where the appendage helps.

One module per idea:

:mod:`.spec`
    The study file (``[base]``, ``[grid]``, ``[study]``; ``workbench sweep STUDY.toml``),
    read and checked: :class:`Study`, its grid points and their scenarios.
:mod:`.benefit`
    Ours / the partner's in one metric (:func:`benefit`), the benefit columns of a row,
    how a ratio is read (:func:`benefit_verdict`) and shown (:func:`cell_text`).
:mod:`.store`
    The rows: in memory or ``results.sqlite`` + ``results.csv`` (:class:`ResultStore`,
    durable row by row, ``--resume``).
:mod:`.run`
    :func:`run_study` → :class:`StudyResult`.
:mod:`.report`
    Heatmap data and plotly heatmaps, the summary tables as data, text and
    ``report.html``.
:mod:`.design`
    The browser's design studies (:func:`design_study`).

The partner
    The conventional vehicle flying the cell's scenario moved over by the engine's one
    rule, :func:`workbench.engine.scenario.partner_of` (the browser's comparison vehicle
    too): :func:`~workbench.engine.scenario.transfer` without the appendage's own
    parameters. Partners that come out identical (every point that differs only in
    appendage settings) are flown once.
"""

from __future__ import annotations

from ...engine.scenario import partner_of
from .benefit import (BENEFIT_CENSORED, BENEFIT_QUIET, BENEFIT_STEP, BENEFIT_SUMMARY,
                      BENEFIT_TIE, RATIO_CLIP, benefit,
                      benefit_verdict, benefits, cell_text, shared_states)
from .design import BODY_ANGLE, DESIGN_AXES, design_axis_key, design_study
from .report import (heatmap_data, heatmap_figure, json_safe, metric_column, panel_table,
                     panel_text, panels, summary_table, summary_text, write_report)
from .run import StudyResult, flatten, make_row, run_study
from .spec import (DEFAULT_METRICS, DEGREE_METRICS, LISTS, MAX_POINTS, SCALARS, STEP_METRICS,
                   STUDY_DIR, STUDY_KEYS, STUDY_OPTIONS, TABLES, Point, Study, grid_path,
                   shipped_studies, study_path, summary_keys)
from .store import MemoryStore, ResultStore

__all__ = [
    "BENEFIT_CENSORED", "BENEFIT_QUIET", "BENEFIT_STEP", "BENEFIT_SUMMARY", "BENEFIT_TIE",
    "BODY_ANGLE", "DEFAULT_METRICS", "DEGREE_METRICS", "DESIGN_AXES", "LISTS", "MAX_POINTS",
    "MemoryStore", "Point", "RATIO_CLIP", "ResultStore", "SCALARS", "STEP_METRICS", "STUDY_DIR",
    "STUDY_KEYS", "STUDY_OPTIONS", "Study", "StudyResult", "TABLES", "benefit", "benefit_verdict",
    "benefits", "cell_text", "design_axis_key", "design_study", "flatten", "grid_path",
    "heatmap_data", "heatmap_figure", "json_safe", "make_row", "metric_column", "panel_table",
    "panel_text", "panels", "partner_of", "run_study", "shared_states", "shipped_studies",
    "study_path", "summary_keys", "summary_table", "summary_text", "write_report",
]
