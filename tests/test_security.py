"""What a client sends is data: never code, never a path (hardening issue, security)."""

import ast
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
PACKAGES = ("models", "controllers", "planner", "workbench")
# Calls that would run or unpickle text; none may appear in the product's code.
FORBIDDEN_CALLS = {"eval", "exec", "compile"}
FORBIDDEN_ATTRS = {("pickle", "loads"), ("pickle", "load"), ("marshal", "loads"),
                   ("yaml", "load"), ("os", "system")}


BUILD_TOOLS = {"workbench/apps/export/build.py": ("make", "closed_loop")}
"""The one module that starts other programs than this interpreter: ``make`` in a folder
``workbench export`` wrote and the ``closed_loop`` it built (tests and the bench fly it).
No browser reaches it (:func:`test_no_browser_reaches_the_build_tools`)."""


def _sources():
    for pkg in PACKAGES:
        for path in sorted((ROOT / pkg).rglob("*.py")):
            yield path


def _starts_with_interpreter(node) -> bool:
    return (isinstance(node, ast.List) and bool(node.elts)
            and ast.unparse(node.elts[0]) == "sys.executable")


@pytest.mark.slow
def test_no_code_is_evaluated_from_data():
    found = []
    for path in _sources():
        tree = ast.parse(path.read_text(encoding="utf-8"), filename=str(path))
        own = {t.id for node in ast.walk(tree) if isinstance(node, ast.Assign)
               and _starts_with_interpreter(node.value) for t in node.targets
               if isinstance(t, ast.Name)}  # cmd = [sys.executable, "-m", ...]
        allowed = BUILD_TOOLS.get(path.relative_to(ROOT).as_posix(), ())
        named = {t.id for node in ast.walk(tree) if isinstance(node, ast.Assign)
                 and isinstance(node.value, ast.List) and node.value.elts
                 and any(a in ast.unparse(node.value.elts[0]) for a in allowed)
                 for t in node.targets if isinstance(t, ast.Name)}  # args = ["make", …]
        for node in ast.walk(tree):
            if not isinstance(node, ast.Call):
                continue
            f = node.func
            if isinstance(f, ast.Name) and f.id in FORBIDDEN_CALLS:
                found.append(f"{path.relative_to(ROOT)}:{node.lineno} {f.id}()")
            if (isinstance(f, ast.Attribute) and isinstance(f.value, ast.Name)
                    and (f.value.id, f.attr) in FORBIDDEN_ATTRS):
                found.append(f"{path.relative_to(ROOT)}:{node.lineno} {f.value.id}.{f.attr}()")
            if isinstance(f, ast.Attribute) and f.attr == "Popen" or (
                    isinstance(f, ast.Attribute) and f.attr in ("run", "call")
                    and isinstance(f.value, ast.Name) and f.value.id == "subprocess"):
                # Subprocesses may only start this interpreter on our own module.
                args = node.args[0] if node.args else None
                tool = (isinstance(args, ast.List) and bool(args.elts)
                        and any(a in ast.unparse(args.elts[0]) for a in allowed)
                        or isinstance(args, ast.Name) and args.id in named)
                if not (_starts_with_interpreter(args) or tool
                        or isinstance(args, ast.Name) and args.id in own):
                    found.append(f"{path.relative_to(ROOT)}:{node.lineno} subprocess")
    assert not found, "code execution from data: " + ", ".join(found)


@pytest.mark.parametrize("name", ["../../etc/passwd", "/etc/hosts", "static/maps/thesis.json",
                                  "thesis.json", "~/.ssh/id_rsa"])
def test_the_gui_map_choice_is_never_a_path(name):
    from models import ConfigError
    from workbench.apps.gui.settings.planner import check_map_name

    with pytest.raises(ConfigError, match="planner.map"):
        check_map_name(name)
    assert check_map_name("thesis") == "thesis"


def test_no_browser_reaches_the_build_tools():
    """The browser's export writes the folder and zips it; it never builds or runs it: no
    module of the GUI or the server imports the build tools."""
    import re

    for path in [*(ROOT / "workbench" / "apps" / "gui").rglob("*.py"),
                 ROOT / "workbench" / "apps" / "server.py"]:
        text = path.read_text(encoding="utf-8")
        assert not re.search(r"export(\.| import )build|from \.build import", text), path
