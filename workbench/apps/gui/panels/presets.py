"""**Teaching presets**: one row or case of a ``workbench reproduce`` experiment (Table 6.1's
rows, Fig. 6.1's cases …) loaded as the session's scenario, exactly as the CLI runs it."""

from __future__ import annotations

from typing import Any

from ....reports.experiments import list_experiments, runs
from ..settings import Settings
from .base import FeaturePanel


class PresetsPanel(FeaturePanel):
    """An experiment, one of its rows or cases, and Load preset."""

    def build(self, s: Settings) -> None:
        gui = self.gui
        self._experiments: dict[str, Any] = {}
        try:
            for exp in list_experiments():
                if exp.kind in ("table", "figure"):
                    self._experiments[f"{exp.id}: {exp.title[:48]}"] = exp
        except Exception:  # a broken experiment file must not cost the GUI
            self._experiments = {}
        self._exp_runs: dict[str, dict] = {}
        with gui.add_folder("Teaching presets (workbench reproduce)", order=20,
                            expand_by_default=False):
            self.experiment = gui.add_dropdown("experiment", ["—", *self._experiments])
            self.exp_run = gui.add_dropdown("row / case", ["—"])
            self.load_run = gui.add_button("Load preset")

    def wire(self) -> None:
        self._on(self.experiment, lambda e: self._experiment_selected())
        self._on(self.exp_run, lambda e: self._load_run())
        self.load_run.on_click(lambda e: self._load_run())

    def _experiment_selected(self) -> None:
        exp = self._experiments.get(self.experiment.value)
        self._exp_runs = {}
        if exp is not None:
            for run in runs(exp):
                label = f"{run['row']} — {run['vehicle_label']}" if exp.kind == "table" \
                    else str(run["row"])
                if run.get("axis"):
                    label += f" — {run['axis']}"
                self._exp_runs[label] = run
        with self.quietly():
            self.exp_run.options = ("—", *self._exp_runs)
            self.exp_run.value = "—"

    def _load_run(self) -> None:
        run = self._exp_runs.get(self.exp_run.value)
        exp = self._experiments.get(self.experiment.value)
        if run is None or exp is None:
            return
        self.cmd.load_preset(run["scenario"], presets=exp.presets,
                             label=f"{exp.id} {self.exp_run.value}")
