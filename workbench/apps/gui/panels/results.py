"""The **Response** tab: the overlaid responses (plotly), the metrics table with each
bounded state's and input's excess beyond its bound, the weights the runs used, and the
signals plotted (one checkbox per state and input of the vehicle)."""

from __future__ import annotations

from typing import Any

import models

from ..protocol import ResultsView
from ..readouts import ResponsePlot, default_signals, metrics_markdown, run_weights_markdown
from ..settings import Settings
from .base import FeaturePanel, put


class ResultsPanel(FeaturePanel):
    """The plots, the metrics, the weights note of the runs shown, Signals plotted."""

    tab = "Response"

    def build_tab(self, s: Settings) -> None:
        gui = self.gui
        self.plot = ResponsePlot(gui)
        self.metrics = gui.add_markdown("*no result yet*")
        self.run_weights = gui.add_markdown("")
        self.signals_folder = gui.add_folder("Signals plotted", expand_by_default=False)
        self.signal_boxes: dict[str, Any] = {}

    def rebuild(self, s: Settings) -> None:
        self._drop_vehicle_controls(s)
        self.signal_boxes.clear()
        spec = models.SPECS[s.model]
        with self.signals_folder:
            chosen = s.signals or default_signals(s.plotted_models())
            for name in (*spec.state_names, *spec.input_names):
                h = self.gui.add_checkbox(name, name in chosen)
                self._on(h, self._signal_cb)
                self.signal_boxes[name] = h
        self._vehicle_handles += list(self.signal_boxes.values())

    def sync(self, s: Settings) -> None:
        chosen = s.signals or default_signals(s.plotted_models())
        for name, h in self.signal_boxes.items():
            put(h, name in chosen)

    def show(self, view: ResultsView) -> None:
        """Plots, metrics (with the bounds' excess) and the weights of the runs shown."""
        results, labels = view.results, view.labels
        if not results:
            return
        signals = view.signals or default_signals([r.model.name for r in results])
        self.plot.update(results, labels, signals)
        states = [n for n in signals if any(n in r.model.state_names for r in results)]
        self.metrics.content = metrics_markdown(results, labels, states)
        marker = run_weights_markdown(results, labels, view.run)
        if self.run_weights.content != marker:
            self.run_weights.content = marker

    def _signal_cb(self, event: Any) -> None:
        chosen = [n for n, h in self.signal_boxes.items() if h.value]
        if self.cmd.change(lambda s: setattr(s, "signals", chosen), rerun=False):
            self.cmd.redraw()
