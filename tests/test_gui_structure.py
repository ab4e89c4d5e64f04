"""The GUI's house rules, read from its source (no viser needed): it reaches the models'
physics and the controllers only through the engine, its modules import each other
without a cycle, and the session and its panels talk only through ``gui/protocol.py``."""

from __future__ import annotations

import ast
from pathlib import Path

import pytest

from workbench.apps.gui import protocol

GUI = Path(__file__).resolve().parents[1] / "workbench" / "apps" / "gui"
MODULES = sorted(p.stem for p in GUI.glob("*.py") if p.stem != "__init__")


def _tree(module: str) -> ast.Module:
    return ast.parse((GUI / f"{module}.py").read_text(encoding="utf-8"))


def _imports(module: str) -> set[str]:
    """Every module ``module`` imports, anywhere in it (lazy imports included), as dotted
    names; ``.x`` / ``..x`` / ``...x`` resolved to ``workbench.apps.gui.x`` / ``workbench.apps.x``
    / ``workbench.x``."""
    out = set()
    for node in ast.walk(_tree(module)):
        if isinstance(node, ast.Import):
            out |= {a.name for a in node.names}
        elif isinstance(node, ast.ImportFrom):
            base = {0: "", 1: "workbench.apps.gui", 2: "workbench.apps", 3: "workbench"}[node.level]
            name = ".".join(p for p in (base, node.module or "") if p)
            out.add(name)
            if node.module is None:  # from . import settings
                out |= {f"{name}.{a.name}" for a in node.names}
    return out


def _gui_imports(module: str) -> set[str]:
    return {n.rpartition(".")[2] for n in _imports(module)
            if n.startswith("workbench.apps.gui.") and n.rpartition(".")[2] in MODULES}


def test_the_gui_reaches_the_controllers_only_through_the_engine():
    for module in MODULES:
        bad = {n for n in _imports(module) if n.split(".")[0] == "controllers"}
        assert not bad, (f"workbench/apps/gui/{module}.py imports {bad}: ask the engine "
                         "(workbench.engine)")


def test_gui_modules_import_each_other_without_a_cycle():
    graph = {m: _gui_imports(m) for m in MODULES}
    assert "session" not in graph["panels"] and "app" not in graph["panels"]
    assert graph["protocol"] <= {"settings"}, graph["protocol"]
    assert not graph["worker"] and not graph["settings"], "pure modules import no GUI"

    def visit(m: str, path: tuple[str, ...]) -> None:
        for n in graph[m]:
            assert n not in path, f"import cycle: {' → '.join((*path, n))}"
            visit(n, (*path, n))
    for m in MODULES:
        visit(m, (m,))


def _attributes_used(module: str, owner: str, name: str) -> set[str]:
    """Attributes read on ``self.<name>`` inside class ``owner`` of ``module``."""
    cls = next(n for n in _tree(module).body if isinstance(n, ast.ClassDef) and n.name == owner)
    return {node.attr for node in ast.walk(cls)
            if isinstance(node, ast.Attribute) and isinstance(node.value, ast.Attribute)
            and node.value.attr == name and isinstance(node.value.value, ast.Name)
            and node.value.value.id == "self"}


def _members(protocol_cls: type) -> set[str]:
    return {n for n in vars(protocol_cls) if not n.startswith("_")}


@pytest.mark.parametrize("module, owner, handle, interface", [
    ("panels", "Panels", "cmd", protocol.Commands),
    ("session", "Session", "panels", protocol.View),
])
def test_session_and_panels_see_each_other_only_through_the_protocol(module, owner, handle,
                                                                     interface):
    used = _attributes_used(module, owner, handle)
    assert used, f"{owner}.{handle} is never used: the check would pass vacuously"
    assert used <= _members(interface), \
        f"{owner} uses {sorted(used - _members(interface))} of self.{handle}, " \
        f"which {interface.__name__} does not offer"
