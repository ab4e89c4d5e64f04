"""The GUI's house rules, read from its source (no viser needed): it reaches the models'
physics and the controllers only through the engine, its modules import each other
without a cycle, and the session and its panels talk only through ``gui/protocol.py``.

Modules are named as within ``workbench/apps/gui``: ``protocol``, ``settings`` (the
package's ``__init__``), ``settings.planner``, ``panels.study``, ``session.study`` …; the
session, its panels and its settings are packages of one module per feature, and every rule
holds for each of their modules."""

from __future__ import annotations

import ast
from pathlib import Path

import pytest

from workbench.apps.gui import protocol

GUI = Path(__file__).resolve().parents[1] / "workbench" / "apps" / "gui"
PREFIX = "workbench.apps.gui"


def _name(path: Path) -> str:
    parts = path.relative_to(GUI).with_suffix("").parts
    return ".".join(parts[:-1] if parts[-1] == "__init__" else parts)


PATHS = {_name(p): p for p in GUI.rglob("*.py") if _name(p)}  # gui/__init__: the façade
MODULES = sorted(PATHS)


def _in(package: str) -> list[str]:
    """The modules of ``package`` (``session``: the package and its modules)."""
    return [m for m in MODULES if m == package or m.startswith(f"{package}.")]


def _tree(module: str) -> ast.Module:
    return ast.parse(PATHS[module].read_text(encoding="utf-8"))


def _imports(module: str) -> set[str]:
    """Every module ``module`` imports, anywhere in it (lazy imports included), as dotted
    names; relative imports resolved against the module's package (``..x`` in
    ``panels/study.py`` is ``workbench.apps.gui.x``)."""
    package = f"{PREFIX}.{module}".split(".")
    if PATHS[module].name != "__init__.py":
        package = package[:-1]
    out = set()
    for node in ast.walk(_tree(module)):
        if isinstance(node, ast.Import):
            out |= {a.name for a in node.names}
        elif isinstance(node, ast.ImportFrom):
            base = package[:len(package) - node.level + 1] if node.level else []
            name = ".".join([*base, *([node.module] if node.module else [])])
            out.add(name)
            if node.module is None:  # from . import settings
                out |= {f"{name}.{a.name}" for a in node.names}
    return out


def _gui_imports(module: str) -> set[str]:
    """The other GUI modules ``module`` imports (``from ..settings.planner import x``:
    ``settings.planner``; a package's ``from . import x`` names the package itself)."""
    return {n.removeprefix(f"{PREFIX}.") for n in _imports(module)
            if n.startswith(f"{PREFIX}.") and n.removeprefix(f"{PREFIX}.") in PATHS} - {module}


def test_the_module_names_resolve():
    """The checks below see every module, in the packages too (a test of the test)."""
    assert {"protocol", "settings", "settings.planner", "panels", "panels.study",
            "session", "session.study"} <= set(MODULES)
    assert _gui_imports("panels.study") >= {"protocol", "settings", "settings.study",
                                            "panels.base"}


def test_the_gui_reaches_the_controllers_only_through_the_engine():
    for module in MODULES:
        bad = {n for n in _imports(module) if n.split(".")[0] == "controllers"}
        assert not bad, (f"workbench/apps/gui/{PATHS[module].relative_to(GUI)} imports "
                         f"{bad}: ask the engine (workbench.engine)")


def test_gui_modules_import_each_other_without_a_cycle():
    graph = {m: _gui_imports(m) for m in MODULES}
    above_panels = set(_in("session")) | {"app"}
    for m in _in("panels"):
        assert not graph[m] & above_panels, f"{m} imports {graph[m] & above_panels}"
    assert graph["protocol"] <= set(_in("settings")), graph["protocol"]
    assert not graph["worker"], "pure modules import no GUI"
    for m in _in("settings"):
        assert graph[m] <= set(_in("settings")), f"pure modules import no GUI: {m}"

    def visit(m: str, path: tuple[str, ...]) -> None:
        for n in graph[m]:
            assert n not in path, f"import cycle: {' → '.join((*path, n))}"
            visit(n, (*path, n))
    for m in MODULES:
        visit(m, (m,))


def _attributes_used(module: str, name: str) -> set[str]:
    """Attributes read on ``self.<name>`` inside the classes of ``module``."""
    return {node.attr for cls in _tree(module).body if isinstance(cls, ast.ClassDef)
            for node in ast.walk(cls)
            if isinstance(node, ast.Attribute) and isinstance(node.value, ast.Attribute)
            and node.value.attr == name and isinstance(node.value.value, ast.Name)
            and node.value.value.id == "self"}


def _members(protocol_cls: type) -> set[str]:
    return {n for n in vars(protocol_cls) if not n.startswith("_")}


@pytest.mark.parametrize("package, handle, interface", [
    ("panels", "cmd", protocol.Commands),
    ("session", "panels", protocol.View),
])
def test_session_and_panels_see_each_other_only_through_the_protocol(package, handle,
                                                                     interface):
    used_anywhere = set()
    for module in _in(package):
        used = _attributes_used(module, handle)
        used_anywhere |= used
        assert used <= _members(interface), \
            f"{module} uses {sorted(used - _members(interface))} of self.{handle}, " \
            f"which {interface.__name__} does not offer"
    assert used_anywhere, f"self.{handle} is never used: the check would pass vacuously"
