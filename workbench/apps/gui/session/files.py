"""A session's files and presets (:class:`FilesPart`): a ``workbench reproduce`` case
loaded as the scenario, the session document exported (settings, last good results, the
last design study: ``workbench run`` accepts it unchanged) or the scenario as TOML, and a
file imported back (checked first; refused with a message naming the field, everything
kept)."""

from __future__ import annotations

import copy
from typing import Any, Mapping, Sequence

from models import ConfigError

from ....engine import closed_loop as engine, results
from ....engine.scenario import Scenario
from ..settings import Settings
from ..settings.study_record import StudyRecord
from .base import SessionBase, describe_error


class FilesPart(SessionBase):
    """Load a preset; export, import and restore settings and results (uses the runs, the
    planner and the design study to adopt what a file brings)."""

    def load_preset(self, scenario: Mapping[str, Any], *, presets: Sequence[str],
                    label: str) -> None:
        """Load one run of a ``workbench reproduce`` experiment and run it, in the
        session's preset if the experiment has it, else in ``presets[0]``."""
        with self.lock:
            current = self.settings.scenario.get("preset", "thesis")
        preset = current if current in presets else presets[0]
        label = f"{label} ({preset})"

        def mutate(s: Settings) -> None:
            s.load_scenario(scenario, preset=preset)
        if self.change(mutate, rebuild=True, notice=f"loaded preset {label}"):
            self.show_message(f"loaded preset {label}; running…")

    def export_dict(self) -> dict[str, Any]:
        """The session document (:func:`workbench.engine.results.export_document`): settings,
        last good results and the last design study (``study_result``); ``workbench run``
        accepts it unchanged."""
        with self.lock:
            doc = results.export_document(self.settings.to_dict(), self.result, self.partner)
            if self.study is not None:
                doc["study_result"] = self.study.to_dict()
            return doc

    def export_json(self) -> str:
        """:meth:`export_dict` as JSON (:func:`workbench.engine.results.dumps`)."""
        return results.dumps(self.export_dict())

    def export_toml(self) -> str:
        """The scenario as a TOML file ``workbench run`` reads."""
        with self.lock:
            return Scenario.from_dict(self.settings.scenario_copy()).to_toml()

    def export(self, kind: str) -> None:
        """Send the browser a file: "json" (settings + results) or "toml" (scenario)."""
        try:
            if kind == "toml":
                name, text = "workbench-scenario.toml", self.export_toml()
            else:
                name, text = "workbench-session.json", self.export_json()
        except Exception as exc:
            with self.lock:
                self.show_message(describe_error(exc), level="error")
            return
        self.download(name, text)

    def import_file(self, name: Any, content: Any) -> bool:
        """The Import button: size, UTF-8 and JSON syntax are checked before the file is
        parsed (:func:`workbench.engine.results.decode`); the name is never used as a path."""
        try:
            filename, text = results.decode(name, content)
        except ConfigError as exc:
            with self.lock:
                self.show_message(f"import: {exc}", level="error")
            return False
        return self.import_text(text, filename=filename)

    def import_text(self, text: str, *, filename: str = "settings.json") -> bool:
        """Load settings (and results, if the file has them) from an exported JSON, a
        result JSON or a scenario TOML; on error say why and keep everything."""
        try:
            data = results.parse(text, filename=filename)
            settings = Settings.from_dict(data)
            result, partner = results.results_of(data)
            record = None
            if isinstance(data, Mapping) and not results.is_result(data) \
                    and data.get("study_result") is not None:
                record = StudyRecord.from_dict(data["study_result"])
        except ConfigError as exc:
            with self.lock:
                self.show_message(f"import: {exc}", level="error")
            return False
        self.restore(settings, result=result, partner=partner, study=record)
        self.show_message(f"imported {filename}")
        return True

    def restore(self, settings: Settings, *, result: engine.Result | None = None,
                partner: engine.Result | None = None, study: StudyRecord | None = None
                ) -> None:
        """Adopt settings (and results, and a design study): controls follow; re-run unless
        the result is of exactly these settings."""
        with self.lock:
            replan = settings.planner != self.settings.planner
            self.settings = settings
            self.panels.rebuild(self.settings)
            self._remember()
            if study is not None:
                self.adopt_study(study)
            current = result is not None and _same_scenario(settings.scenario, result)
            if result is not None:
                self.result, self.partner, self.failed = result, partner, None
                self._show_results()
                self.view.set_runs(self.tracks())
                self.playback.time = 0.0
                self.show_frame()
        if not current:
            self.request_run()
        if replan:  # another map, vehicle, start or goal: its graph, not the last one's
            self.cancel_planner()
            self.planner_request("graph", show=False)

    def download(self, filename: str, content: str) -> None:
        if self.client is not None:
            self.client.send_file_download(filename, content.encode("utf-8"))


def _same_scenario(scenario: Mapping[str, Any], result: engine.Result) -> bool:
    """Whether ``result`` is the run of ``scenario`` (both normalised by Scenario)."""
    try:
        return Scenario.from_dict(copy.deepcopy(dict(scenario))).to_dict() == \
            result.scenario.to_dict()
    except ConfigError:
        return False
