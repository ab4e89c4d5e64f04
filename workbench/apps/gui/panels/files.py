"""**Session**: export the settings and results (the JSON ``workbench run`` accepts), the
scenario (TOML) or its controller as C (the folder ``workbench export`` writes, zipped),
import either file back, and the scenario settings no control shows."""

from __future__ import annotations

from typing import Any

from ..settings import Settings
from .base import FeaturePanel


class FilesPanel(FeaturePanel):
    """Export settings + results (JSON), Export C controller (zip), Export scenario (TOML),
    Import, the extras note."""

    def build(self, s: Settings) -> None:
        gui = self.gui
        with gui.add_folder("Session", order=100, expand_by_default=False):
            self.export_json = gui.add_button("Export settings + results (JSON)")
            self.export_c = gui.add_button("Export C controller")
            self.export_toml = gui.add_button("Export scenario (TOML)")
            self.upload = gui.add_upload_button("Import JSON / TOML", mime_type="*/*")
            self.extras = gui.add_markdown("")

    def wire(self) -> None:
        self.export_json.on_click(lambda e: self.cmd.export("json"))
        self.export_c.on_click(lambda e: self.cmd.export("c"))
        self.export_toml.on_click(lambda e: self.cmd.export("toml"))
        self.upload.on_upload(lambda e: self.import_upload(e.target.value.name,
                                                           e.target.value.content))

    def refresh(self, s: Settings) -> None:
        extras = s.extras()
        text = ("**also set (kept, run and exported):**  \n"
                + "  \n".join(f"`{e}`" for e in extras)) if extras else ""
        if self.extras.content != text:
            self.extras.content = text

    def import_upload(self, name: Any, content: Any) -> bool:
        """The Import button: the session checks the file before it parses it."""
        return self.cmd.import_file(name, content)
