"""The **Design study** tab (issue 11): its options, Run / Cancel and progress, the benefit
heatmap, and the cell picker that loads a cell into the vehicle view. viser 1.1 sends no
plotly click events to Python, so a cell is picked by its two values."""

from __future__ import annotations

import threading
from typing import Any, Sequence

import models

from ..protocol import Mutation, StudyView
from ..readouts import StudyPlot, cell_markdown, study_markdown
from ..settings import Settings
from ..settings.study import (MAX_STUDY_VALUES, STUDY_AXES, STUDY_RANGES, study_metrics,
                              study_unit, value_text)
from .base import LABEL_BY_CONTROLLER, TITLES, FeaturePanel, put, show_bar


class StudyPanel(FeaturePanel):
    """Study settings, the heatmap and its summary, Load a cell."""

    tab = "Design study"

    def build_tab(self, s: Settings) -> None:
        gui = self.gui
        self._study: StudyView | None = None
        """The design study last drawn (the cell picker redraws it)."""
        self._study_lock = threading.Lock()
        x, y = s.study["axes"]
        with gui.add_folder("Study settings"):
            self.x_axis = gui.add_dropdown("x axis", STUDY_AXES, initial_value=x)
            self.y_axis = gui.add_dropdown("y axis", STUDY_AXES, initial_value=y)
            self.values: dict[str, Any] = {}
            for axis in STUDY_AXES:
                rng = STUDY_RANGES[axis]
                self.values[axis] = gui.add_text(
                    _study_label(axis), _values_text(s.study["values"][axis]),
                    visible=axis in (x, y),
                    hint=f"1 to {MAX_STUDY_VALUES} values in {rng.describe()}, "
                         "comma-separated")
            metrics = study_metrics(s.model) or (s.study["metric"],)
            self.metric = gui.add_dropdown(
                "metric", metrics, initial_value=s.study["metric"],
                hint="the heatmap shows ours / the conventional partner's (< 1: the "
                     "appendage helps); a new choice redraws without re-running")
            self.note = gui.add_markdown("")
            self.run = gui.add_button("Run design study")
            self.cancel = gui.add_button("Cancel design study", color="red")
            self.progress = gui.add_progress_bar(0.0, visible=False, animated=False)
            self.line = gui.add_markdown("")
        self.plot = StudyPlot(gui)
        self.md = gui.add_markdown(
            "*choose two axes and their values, then **Run design study**: every cell "
            "flies the current vehicle's settings and its conventional partner*")
        with gui.add_folder("Load a cell"):
            self.pick = (gui.add_dropdown("cell: x", ("—",)),
                         gui.add_dropdown("cell: y", ("—",)))
            self.cell_md = gui.add_markdown("")
            self.load_cell = gui.add_button("Load this case (with its partner)")

    def wire(self) -> None:
        def change(mutate: Mutation) -> None:  # options only: no run, controls re-set
            self.cmd.change(mutate, rerun=False, resync=True)

        self._on(self.x_axis, lambda e: change(lambda s: s.set_study_axis(0, e.target.value)))
        self._on(self.y_axis, lambda e: change(lambda s: s.set_study_axis(1, e.target.value)))
        for axis, handle in self.values.items():
            self._on(handle, lambda e, a=axis: change(
                lambda s: s.set_study_values(a, e.target.value)))
        self._on(self.metric, self._metric_cb)
        self.run.on_click(lambda e: self.cmd.study_request())
        self.cancel.on_click(lambda e: self.cmd.cancel_study())
        for handle in self.pick:
            self._on(handle, lambda e: self._draw())
        self.load_cell.on_click(lambda e: self._load_cell())

    def sync(self, s: Settings) -> None:
        x, y = s.study["axes"]
        put(self.x_axis, x)
        put(self.y_axis, y)
        for axis, handle in self.values.items():
            shown = axis in (x, y)
            if handle.visible != shown:
                handle.visible = shown
            put(handle, _values_text(s.study["values"][axis]))
        metrics = study_metrics(s.model)
        options = metrics or (s.study["metric"],)
        if tuple(self.metric.options) != options:
            self.metric.options = options
        put(self.metric, s.study["metric"])
        self.metric.disabled = self.run.disabled = not metrics
        n = [len(s.study["values"][a]) for a in (x, y)]
        note = (f"*{n[0]} × {n[1]} = {n[0] * n[1]} cells over the current settings of "
                f"{TITLES[s.model]} ({LABEL_BY_CONTROLLER[s.controller]}), each also flown "
                f"by {TITLES[models.CONVENTIONAL_OF[s.model]]}*" if metrics else
                f"*a design study varies the appendage: pick "
                f"{' or '.join(TITLES[m] for m in models.CONVENTIONAL_OF)} under Vehicle*")
        if self.note.content != note:
            self.note.content = note

    def show(self, view: StudyView | None) -> None:
        """The heatmap, its summary and the cell picker (its options: the study's values;
        a pick that is still one of them stays)."""
        with self._study_lock:
            self._study = view
            if view is None:
                self.plot.clear()
                return
            rec = view.record
            with self.quietly():
                for handle, axis in zip(self.pick, rec.axes):
                    label = f"cell: {_study_label(axis)}"
                    if handle.label != label:
                        handle.label = label
                    options = tuple(value_text(v) for v in rec.values[axis])
                    if tuple(handle.options) != options:
                        keep = handle.value if handle.value in options else options[0]
                        handle.options = options
                        put(handle, keep)
        self._draw()

    def show_progress(self, fraction: float | None, text: str = "") -> None:
        show_bar(self.progress, fraction)
        if self.line.content != text:
            self.line.content = text

    def _metric_cb(self, event: Any) -> None:
        if self.cmd.change(lambda s: s.set_study_metric(event.target.value), rerun=False,
                           resync=True):
            self.cmd.redraw_study()

    def _picked(self) -> tuple[tuple[int, int] | None, dict[str, float] | None]:
        """The cell the picker names: ((row i, column j), {axis: value}), or (None, None)."""
        view = self._study
        if view is None:
            return None, None
        rec = view.record
        index = []
        for handle, axis in zip(self.pick, rec.axes):
            labels = [value_text(v) for v in rec.values[axis]]
            if handle.value not in labels:
                return None, None
            index.append(labels.index(handle.value))
        values = {a: rec.values[a][k] for a, k in zip(rec.axes, index)}
        return (index[1], index[0]), values  # y picks the row, x the column

    def _draw(self) -> None:
        with self._study_lock:
            view = self._study
            if view is None:
                return
            picked, values = self._picked()
            self.plot.update(view, picked)
            self.md.content = study_markdown(view)
            self.cell_md.content = cell_markdown(view, values)

    def _load_cell(self) -> None:
        _, values = self._picked()
        if values is None:
            self.set_status("pick a cell of a design study first (Run design study)",
                            level="warning")
            return
        self.cmd.load_study_cell(values)


def _values_text(values: Sequence[float]) -> str:
    """A design-study axis's values as its text box shows them."""
    return ", ".join(value_text(v) for v in values)


def _study_label(axis: str) -> str:
    return f"{axis} ({study_unit(axis)})"
