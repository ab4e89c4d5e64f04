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
                if not (_starts_with_interpreter(args)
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
