"""The library face: the README's first Python block runs as written, every numbered example
runs, the packages' docstring examples hold, and the layers import downward only."""

from __future__ import annotations

import ast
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
FLOORS = ["engine", "batch", "reports", "apps"]
"""The floors inside ``workbench``, lowest first: a module may import its own floor and the
ones below (``workbench/__init__`` and ``__main__`` are the facade, outside the floors)."""
PRESENTATION = ("plotly", "matplotlib", "viser")
"""What the engine and the packages below it never import."""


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


def _imports_of(path: Path, root: Path = ROOT) -> set[str]:
    """Every module ``path`` imports, absolute, wherever the import stands (at the top, in a
    function, under ``TYPE_CHECKING``): ``from X.Y import name`` counts as ``X.Y``, ``from X
    import name`` as ``X.name`` (a subpackage, or a name of X's facade)."""
    package = list(path.relative_to(root).parent.parts)
    names = set()
    for node in ast.walk(ast.parse(path.read_text(encoding="utf-8"), str(path))):
        if isinstance(node, ast.Import):
            names.update(alias.name for alias in node.names)
        elif isinstance(node, ast.ImportFrom):
            if node.level:
                base = package[:len(package) - node.level + 1]
                module = ".".join(base + ([node.module] if node.module else []))
            else:
                module = node.module or ""
            if "." in module:
                names.add(module)
            else:
                names.update(f"{module}.{alias.name}" for alias in node.names)
    return names


def layer_violations(root: Path = ROOT) -> list[str]:
    """Imports against :data:`LAYERS` (the top-level packages) and :data:`FLOORS` (inside
    ``workbench``), and plotting or GUI libraries imported below the reports floor, read
    from the source of every module under ``root``; one line each."""
    bad = []
    for i, layer in enumerate(LAYERS):
        above = set(LAYERS[i + 1:])
        for path in sorted((root / layer).rglob("*.py")):
            tops = {name.split(".")[0] for name in _imports_of(path, root)}
            for name in sorted(tops & above):
                bad.append(f"{path.relative_to(root)} imports {name} (a layer above)")
            if layer != "workbench":
                for name in sorted(tops & set(PRESENTATION)):
                    bad.append(f"{path.relative_to(root)} imports {name} (presentation)")
    for i, floor in enumerate(FLOORS):
        allowed = set(FLOORS[:i + 1])
        for path in sorted((root / "workbench" / floor).rglob("*.py")):
            for name in sorted(_imports_of(path, root)):
                parts = name.split(".")
                if parts[0] == "workbench" and len(parts) > 1 and parts[1] not in allowed:
                    what = (f"a floor above ({parts[1]})" if parts[1] in FLOORS else
                            "the facade: import from the module that defines it")
                    bad.append(f"{path.relative_to(root)} imports {name}: {what}")
                if floor == "engine" and parts[0] in PRESENTATION:
                    bad.append(f"{path.relative_to(root)} imports {name}: the engine imports "
                               "no presentation")
    return sorted(set(bad))


def test_dependencies_point_downward_only():
    assert layer_violations() == []


def test_the_dependency_check_fails_on_an_import_against_the_floors(tmp_path):
    """The check above can fail: a copy of the layout with one import against each rule,
    lazy (inside a function) or not."""
    files = {
        "models/__init__.py": "def f():\n    import controllers\n",
        "controllers/__init__.py": "import plotly.graph_objects as go\n",
        "planner/__init__.py": "",
        "workbench/__init__.py": "from .reports import plots\n",  # the facade: exempt
        "workbench/engine/__init__.py": "",
        "workbench/engine/closed_loop.py": ("def write(result):\n"
                                            "    from ..reports.plots import response_figure\n"),
        "workbench/engine/pool.py": "from . import closed_loop\nfrom .. import run\n",
        "workbench/batch/jobs.py": "from workbench.apps import cli\nfrom ..engine import pool\n",
        "workbench/reports/plots.py": "from .. import batch, engine\n",
        "workbench/apps/cli.py": "from ..reports import plots\nfrom ..batch import jobs\n",
    }
    for name, text in files.items():
        (tmp_path / name).parent.mkdir(parents=True, exist_ok=True)
        (tmp_path / name).write_text(text)
    found = layer_violations(tmp_path)
    assert found == sorted([
        "controllers/__init__.py imports plotly (presentation)",
        "models/__init__.py imports controllers (a layer above)",
        "workbench/batch/jobs.py imports workbench.apps: a floor above (apps)",
        "workbench/engine/closed_loop.py imports workbench.reports.plots: a floor above "
        "(reports)",
        "workbench/engine/pool.py imports workbench.run: the facade: import from the module "
        "that defines it",
    ]), found


def test_the_engine_pulls_in_no_gui_and_no_benchmark():
    code = ("import sys, models, controllers, planner, workbench, workbench.engine, "
            "workbench.apps.cli; bad = sorted(m for m in sys.modules if m.startswith(('viser', "
            "'workbench.apps.gui', 'workbench.apps.bench', 'cvxpy', 'casadi', 'distributed'))); "
            "print(bad); sys.exit(1 if bad else 0)")
    proc = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                          timeout=120, cwd=ROOT)
    assert proc.returncode == 0, proc.stdout + proc.stderr


def test_the_engine_and_its_workers_load_no_plotting():
    """``import workbench``, the engine, a run through ``workbench.engine.run`` and a run in
    an EnginePool worker leave plotly (and the reports floor) unloaded, here and there."""
    code = """
import sys
import workbench, workbench.engine
from workbench.engine import Scenario, run
from workbench.engine.runner import EnginePool

def loaded():
    return sorted(m for m in sys.modules if m.split(".")[0] in ("plotly", "matplotlib.pyplot")
                  or m.startswith("workbench.reports"))

assert run(Scenario(model="birotor_appendage", duration=1.0)).status == "ok"
here = loaded()
with EnginePool(1) as pool:
    assert pool.run({"model": "birotor", "duration": 1.0}).status == "ok"
    assert pool.remote_runs == 1
    there = pool._pool().submit(eval, "sorted(m for m in __import__('sys').modules "
                                "if m.split('.')[0] == 'plotly' "
                                "or m.startswith('workbench.reports'))").result(60)
print(here, there)
sys.exit(1 if here or there else 0)
"""
    proc = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                          timeout=300, cwd=ROOT)
    assert proc.returncode == 0, proc.stdout + proc.stderr[-3000:]
    assert proc.stdout.strip() == "[] []"


def test_the_facade_loads_its_names_on_first_use():
    code = ("import sys, workbench; before = 'workbench.reports.plots' in sys.modules; "
            "from workbench import Scenario, run, response_figure, reproduce; "
            "import workbench.reports.plots as p, workbench.reports.reproduce as r; "
            "ok = response_figure is p.response_figure and reproduce is r.reproduce; "
            "print(before, ok, 'reproduce' in dir(workbench))")
    proc = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                          timeout=120, cwd=ROOT)
    assert proc.returncode == 0, proc.stderr[-3000:]
    assert proc.stdout.split() == ["False", "True", "True"]
    with pytest.raises(AttributeError, match="no attribute 'nothing'"):
        import workbench

        workbench.nothing  # noqa: B018


@pytest.mark.parametrize("mine", ["models", "planner", "static.py"])
def test_a_users_own_package_of_our_name_is_named_at_once(tmp_path, mine):
    """A research project's own ``models/`` (or ``planner/``, or a ``static.py``) in the
    current folder or on PYTHONPATH comes before ours on sys.path: the first import of the
    workbench says so, instead of failing deep inside with an AttributeError."""
    if mine.endswith(".py"):
        (tmp_path / mine).write_text("print('my own module')\n")
    else:
        (tmp_path / mine).mkdir()
        (tmp_path / mine / "__init__.py").write_text("SPECS = {}\n")
    name = mine.removesuffix(".py")
    env = {"PATH": "/usr/bin:/bin", "MPLBACKEND": "Agg", "PYTHONPATH": str(ROOT)}
    script = Path(sys.executable).with_name("workbench")
    assert script.is_file(), "the project is not installed in this environment"
    runs = [  # the current folder first on sys.path (-c, -m), then PYTHONPATH first
        subprocess.run([sys.executable, "-c", "import workbench.engine"], cwd=tmp_path,
                       env=env, capture_output=True, text=True, timeout=120),
        subprocess.run([sys.executable, "-m", "workbench", "--help"], cwd=tmp_path,
                       env=env, capture_output=True, text=True, timeout=120),
        subprocess.run([str(script), "--help"], cwd=tmp_path,
                       env={**env, "PYTHONPATH": f"{tmp_path}:{ROOT}"},
                       capture_output=True, text=True, timeout=120),
    ]
    for proc in runs:
        assert proc.returncode != 0, proc.stdout
        last = proc.stderr.strip().splitlines()[-1]
        assert last.startswith("workbench.ShadowedPackage: appendage-workbench: "), proc.stderr
        assert f"{tmp_path / mine} shadows the workbench's own package {name!r} " \
               f"({ROOT / name})" in last, last
        assert "Rename yours" in last and "AttributeError" not in proc.stderr
        assert "my own module" not in proc.stdout  # found, never run
    fine = subprocess.run([sys.executable, "-m", "workbench", "--help"], cwd=ROOT, env=env,
                          capture_output=True, text=True, timeout=120)
    assert fine.returncode == 0, fine.stderr


def test_the_fast_unit_tests_run_alone():
    """``pytest -m unit`` (README) collects unit tests only: nothing of a browser, install or
    slow file, no test marked slow — and the kinds cover every collected test."""
    from conftest import KINDS

    def collected(*args: str) -> tuple[list[str], str]:
        proc = subprocess.run([sys.executable, "-m", "pytest", "--co", "-q", "-p",
                               "no:cacheprovider", *args], capture_output=True, text=True,
                              timeout=300, cwd=ROOT)
        assert proc.returncode == 0, proc.stdout[-2000:] + proc.stderr[-2000:]
        lines = proc.stdout.splitlines()
        return [line for line in lines if "::" in line], lines[-1]

    unit, _ = collected("-m", "unit")
    heavy = {name for kind in ("browser", "install", "slow") for name in KINDS[kind]}
    assert unit and not {t.split("::")[0].rpartition("/")[2] for t in unit} & heavy
    assert "tests/test_mpc.py::test_ampc_reaches_target_from_30_degrees" not in unit  # marked
    # Every test has a kind: selecting all four kinds deselects nothing.
    every, summary = collected("-m", "unit or slow or browser or install")
    assert "tests collected" in summary and "deselected" not in summary, summary
    assert len(every) > len(unit) and set(unit) < set(every)
