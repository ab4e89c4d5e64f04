"""What a new user does with the project itself: install it from a wheel and use it from
another folder (every sub-command, the bench included); start it twice with
``./scripts/start.sh``. Each test builds one fresh virtual environment and does all it checks
in it (pip's cache makes the dependencies quick: about 30 s each)."""

from __future__ import annotations

import json
import os
import re
import shutil
import subprocess
import sys
import time
import urllib.request
import zipfile
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
SETUPTOOLS_WARNING = re.compile(r"SetuptoolsDeprecationWarning|BuildBackendWarning|"
                                r"SetuptoolsWarning|_Warning|InformationOnly|deprecated")
"""What a build backend complains with (pip's own notes about this machine's index
configuration are not the project's)."""
URL = re.compile(r"appendage workbench: (http://127\.0\.0\.1:\d+)")
PACKAGES = ("models", "controllers", "planner", "workbench", "static")
"""The checkout's top-level packages (pyproject.toml's packages.find include)."""


def _copy_checkout(dest: Path) -> Path:
    """The project as a fresh clone has it (no venv, no build leftovers)."""
    anywhere = shutil.ignore_patterns(".venv", ".git", "build", "*.egg-info", "__pycache__",
                                      ".pytest_cache")
    outputs = {"reports", "out", "test-output"}  # output folders at the top (not workbench/reports)

    def ignore(folder: str, names: list[str]) -> set[str]:
        top = Path(folder) == ROOT
        return set(anywhere(folder, names)) | ({n for n in names if n in outputs} if top else set())

    shutil.copytree(ROOT, dest, ignore=ignore)
    return dest


def _pip_env() -> dict[str, str]:
    """This machine's environment for pip (its index settings), without our PYTHONPATH."""
    return {k: v for k, v in os.environ.items() if k not in ("PYTHONPATH", "VIRTUAL_ENV")}


def _user_env(venv: Path) -> dict[str, str]:
    """A user's shell with ``venv`` activated: nothing of this checkout on any path."""
    return {"PATH": f"{venv / 'bin'}:/usr/bin:/bin", "HOME": os.environ.get("HOME", "/tmp"),
            "MPLBACKEND": "Agg", "LANG": "C.UTF-8"}


def _serve(cmd: list[str], *, cwd: Path, env: dict[str, str], timeout: float = 120.0
           ) -> tuple[str, str]:
    """Start a server command, wait for its URL, GET it; (URL, everything it printed)."""
    proc = subprocess.Popen(cmd, cwd=cwd, env=env, stdout=subprocess.PIPE,
                            stderr=subprocess.STDOUT, text=True, errors="replace")
    out = []
    try:
        deadline = time.monotonic() + timeout
        url = None
        while url is None and time.monotonic() < deadline:
            line = proc.stdout.readline()
            if not line and proc.poll() is not None:
                break
            out.append(line)
            m = URL.search(line)
            url = m.group(1) if m else None
        assert url, "no URL:\n" + "".join(out)
        with urllib.request.urlopen(url, timeout=30) as response:
            assert response.status == 200
            assert b"<html" in response.read(4096).lower()
        return url, "".join(out)
    finally:
        proc.send_signal(2)  # Ctrl-C: the server stops its sessions and workers
        try:
            proc.wait(30)
        except subprocess.TimeoutExpired:
            proc.kill()
            proc.wait(10)


def test_a_wheel_installed_outside_the_checkout_works(tmp_path):
    src = _copy_checkout(tmp_path / "src")
    build = subprocess.run([sys.executable, "-m", "pip", "wheel", "-v", "--no-deps", "-w",
                            str(tmp_path / "dist"), str(src)], capture_output=True, text=True,
                           env=_pip_env(), timeout=300)
    assert build.returncode == 0, build.stdout[-3000:] + build.stderr[-3000:]
    warnings = [line for line in (build.stdout + build.stderr).splitlines()
                if SETUPTOOLS_WARNING.search(line)]
    assert not warnings, "\n".join(warnings)
    (wheel,) = (tmp_path / "dist").glob("appendage_workbench-*.whl")
    # Every module and shipped file of the checkout's packages travels in the wheel (a
    # subpackage missing from it fails only once installed: `workbench bench` did).
    packed = set(zipfile.ZipFile(wheel).namelist())
    shipped = {p.relative_to(src).as_posix() for top in PACKAGES for p in (src / top).rglob("*")
               if p.is_file() and "__pycache__" not in p.parts}
    assert shipped and not shipped - packed, sorted(shipped - packed)

    venv = tmp_path / "venv"
    subprocess.run([sys.executable, "-m", "venv", str(venv)], check=True, timeout=120)
    install = subprocess.run([str(venv / "bin" / "python"), "-m", "pip", "install", "-q",
                              str(wheel)], capture_output=True, text=True, env=_pip_env(),
                             timeout=600)
    assert install.returncode == 0, install.stderr[-3000:]
    shutil.rmtree(src)  # nothing may come from a source tree any more

    elsewhere = tmp_path / "elsewhere"
    elsewhere.mkdir()
    env = _user_env(venv)

    def workbench(*args: str) -> subprocess.CompletedProcess:
        return subprocess.run(["workbench", *args], cwd=elsewhere, env=env,
                              capture_output=True, text=True, timeout=300)

    where = subprocess.run(["python", "-c", "import static, workbench; "
                            "print(workbench.__file__); print(static.folder('maps'))"],
                           cwd=elsewhere, env=env, capture_output=True, text=True, timeout=60)
    assert where.returncode == 0, where.stderr
    assert all(line.startswith(str(venv)) for line in where.stdout.split()), where.stdout

    research = elsewhere / "research"  # a user's project with its own models/ package
    (research / "models").mkdir(parents=True)
    (research / "models" / "__init__.py").write_text("")
    clash = subprocess.run(["python", "-c", "import workbench.engine"], cwd=research, env=env,
                           capture_output=True, text=True, timeout=60)
    assert clash.returncode != 0
    assert (f"{research / 'models'} shadows the workbench's own package 'models' "
            f"({venv}") in clash.stderr.splitlines()[-1], clash.stderr

    listed = workbench("reproduce", "--list")
    assert listed.returncode == 0, listed.stderr
    ids = [line.split()[0] for line in listed.stdout.splitlines()]
    assert len(ids) == len(list((ROOT / "static" / "experiments").glob("*.toml")))
    assert "table_6_3" in ids and "planner" in " ".join(ids)

    plan = workbench("plan", "thesis", "--json")
    assert plan.returncode == 0, plan.stderr
    assert json.loads(plan.stdout)["status"] == "reached"

    scenarios = workbench("run", "--list")
    assert scenarios.returncode == 0 and "quadrotor_appendage_lqr" in scenarios.stdout.split()
    lessons = workbench("lesson", "--list")  # the lessons travel in the wheel and load
    assert lessons.returncode == 0, lessons.stderr
    assert [line.split()[0] for line in lessons.stdout.splitlines()] == sorted(
        p.stem for p in (ROOT / "static" / "lessons").glob("*.toml"))

    run = workbench("run", "quadrotor_appendage_lqr", "--json")
    assert run.returncode == 0, run.stderr
    assert json.loads(run.stdout)["status"] == "ok"

    from workbench.apps.cli import build_parser

    parser = build_parser()
    (sub,) = [a for a in parser._actions if a.dest == "command"]
    assert set(sub.choices) >= {"run", "reproduce", "bench", "serve", "plan", "sweep", "regress"}
    for command in sub.choices:  # every sub-command loads, with its exit statuses
        helped = workbench(command, "--help")
        assert helped.returncode == 0 and "exit status: 0" in helped.stdout, (command, helped)

    bench = workbench("bench", "--quick", "--only", "lqr", "--json")
    assert bench.returncode == 0, bench.stderr[-3000:]
    figures = json.loads(bench.stdout)
    assert figures["bench_failures"] == 0 and figures["bench_missing_extras"] == {}
    assert isinstance(figures["lqr_rtf.quadrotor_appendage"], float)
    # Installed from a wheel, a missing extra is installed by its package name, not from a
    # checkout that is not there.
    hint = subprocess.run(["python", "-c", "from workbench.apps.bench import install_command; "
                           "print(install_command('bench'))"], cwd=elsewhere, env=env,
                          capture_output=True, text=True, timeout=60)
    assert hint.returncode == 0, hint.stderr
    assert hint.stdout.split()[-1] == "'appendage-workbench[bench]'" and " -e " not in hint.stdout
    assert hint.stdout.startswith(str(venv / "bin" / "python")), hint.stdout

    _serve(["workbench", "serve", "--port", "0"], cwd=elsewhere, env=env)


def test_a_second_start_goes_straight_to_the_url(tmp_path):
    clone = _copy_checkout(tmp_path / "clone")
    env = {**_pip_env(), "MPLBACKEND": "Agg"}
    start = [str(clone / "scripts" / "start.sh"), "--port", "0"]
    _, first = _serve(start, cwd=tmp_path, env=env, timeout=600)
    assert "setting up .venv" in first, first
    # `workbench` is not on the PATH after setup: the script says where it is.
    assert f"headless: {clone}/.venv/bin/workbench --help" in first, first
    assert f"source {clone}/.venv/bin/activate" in first, first
    assert (clone / ".venv" / "bin" / "workbench").is_file()
    warnings = [line for line in first.splitlines() if SETUPTOOLS_WARNING.search(line)]
    assert not warnings, "\n".join(warnings)
    _, second = _serve(start, cwd=tmp_path, env=env)
    assert "setting up .venv" not in second and "pip" not in second, second
    # A changed pyproject.toml is installed again: test_setup_runs_pip_when_the_key_changes.


STUB_PYTHON = """#!/bin/sh
echo "$*" >> "$(dirname "$0")/../calls"
"""
"""A .venv/bin/python that records what it was asked to do (pip's arguments) and does nothing."""


def test_setup_runs_pip_when_the_key_changes(tmp_path):
    """scripts/venv.sh's ensure_venv, on a stub venv: pip runs for a venv never set up, not
    again for the same pyproject.toml, Python and checkout, again for ".[test]" after "."
    (and not for "." after ".[test]"), and again when pyproject.toml changes."""
    (tmp_path / "scripts").mkdir()
    shutil.copy(ROOT / "scripts" / "venv.sh", tmp_path / "scripts" / "venv.sh")
    (tmp_path / "pyproject.toml").write_text("[project]\nname = 'x'\n")
    bin_dir = tmp_path / ".venv" / "bin"
    bin_dir.mkdir(parents=True)
    for name in ("python", "workbench"):
        (bin_dir / name).write_text(STUB_PYTHON)
        (bin_dir / name).chmod(0o755)
    calls = tmp_path / ".venv" / "calls"

    def ensure(target: str) -> bool:
        """Whether ensure_venv TARGET ran pip."""
        before = calls.read_text() if calls.exists() else ""
        proc = subprocess.run(["bash", "-c", f". scripts/venv.sh && ensure_venv '{target}'"],
                              cwd=tmp_path, capture_output=True, text=True, timeout=60,
                              env={"PATH": "/usr/bin:/bin"})
        assert proc.returncode == 0, proc.stderr
        ran = (calls.read_text() if calls.exists() else "") != before
        assert ran == ("setting up .venv" in proc.stderr), proc.stderr
        return ran

    assert ensure(".") and "-m pip install -q -e ." in calls.read_text()
    assert not ensure(".")
    assert ensure(".[test]") and not ensure(".[test]") and not ensure(".")
    (tmp_path / "pyproject.toml").write_text("[project]\nname = 'x'\nversion = '2'\n")
    assert ensure(".") and not ensure(".")
