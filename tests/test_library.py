"""The library face: the README's first Python block runs as written, every numbered example
runs, the packages' docstring examples hold, and the layers import downward only."""

from __future__ import annotations

import doctest
import importlib
import re
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parent.parent
EXAMPLES = sorted((ROOT / "docs" / "examples").glob("[0-9][0-9]_*.py"))
LAYERS = ["models", "controllers", "planner", "workbench"]
"""Lowest first: a package may import only the ones before it."""


def _first_python_block(text: str, heading: str) -> str:
    section = text[text.index(heading):]
    match = re.search(r"```python\n(.*?)```", section, re.S)
    assert match, f"no python block under {heading!r}"
    return match.group(1)


def test_readme_library_block_runs_as_written(tmp_path, monkeypatch):
    code = _first_python_block((ROOT / "README.md").read_text(), "## Use it as a library")
    monkeypatch.chdir(tmp_path)
    namespace: dict = {}
    exec(compile(code, "README.md", "exec"), namespace)  # noqa: S102 (our own README)
    assert namespace["result"].status == "ok"
    assert (tmp_path / "ampc.html").stat().st_size > 100_000  # plotly included
    assert len(namespace["theta2"]) == len(namespace["result"].sim.t)


def test_examples_are_numbered_and_run(tmp_path):
    assert [p.name[:2] for p in EXAMPLES] == [f"{i:02d}" for i in range(1, len(EXAMPLES) + 1)]
    for path in EXAMPLES:
        proc = subprocess.run([sys.executable, str(path), str(tmp_path)], capture_output=True,
                              text=True, timeout=300, cwd=tmp_path)
        assert proc.returncode == 0, f"{path.name}:\n{proc.stderr[-2000:]}"
        assert proc.stdout.strip(), f"{path.name} printed nothing"


@pytest.mark.parametrize("package", ["models", "controllers", "planner", "workbench"])
def test_package_docstring_examples_hold(package):
    module = importlib.import_module(package)
    failures, tried = doctest.testmod(module, optionflags=doctest.ELLIPSIS)
    assert tried > 0 and failures == 0


def test_each_package_exports_what_it_documents():
    import controllers
    import models
    import planner
    import workbench

    for module in (models, controllers, planner, workbench):
        for name in module.__all__:
            assert hasattr(module, name), (module.__name__, name)
    for name in ("MPC", "thesis_mpc", "simulate", "SampledController", "LQR"):
        assert name in controllers.__all__
    assert "Plant" in models.__all__
    assert {"Scenario", "run", "Result", "response_figure", "reproduce"} <= set(workbench.__all__)


def _imports_of(path: Path) -> set[str]:
    names = set()
    for line in path.read_text(encoding="utf-8").splitlines():
        m = re.match(r"\s*(?:from|import)\s+([a-zA-Z_][\w.]*)", line)
        if m:
            names.add(m.group(1).split(".")[0])
    return names


def test_dependencies_point_downward_only():
    for i, layer in enumerate(LAYERS):
        above = set(LAYERS[i + 1:])
        for path in (ROOT / layer).rglob("*.py"):
            bad = _imports_of(path) & above
            assert not bad, f"{path.relative_to(ROOT)} imports {sorted(bad)} (a layer above)"


def test_the_engine_pulls_in_no_gui_and_no_benchmark():
    code = ("import sys, models, controllers, planner, workbench, workbench.engine, "
            "workbench.apps.cli; bad = sorted(m for m in sys.modules if m.startswith(('viser', "
            "'workbench.apps.gui', 'workbench.apps.bench', 'cvxpy', 'casadi', 'distributed'))); "
            "print(bad); sys.exit(1 if bad else 0)")
    proc = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                          timeout=120, cwd=ROOT)
    assert proc.returncode == 0, proc.stdout + proc.stderr
