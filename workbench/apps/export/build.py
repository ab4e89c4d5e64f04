"""Building an export and flying its ``closed_loop`` example: what the tests and the bench
do with a folder ``workbench export`` wrote (a user runs ``make`` and ``./closed_loop``)."""

from __future__ import annotations

import csv
import io
import shutil
import subprocess
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from models import ConfigError


def missing_tools() -> list[str]:
    """The build tools (a C compiler, make) not found on this machine: install Debian's
    ``build-essential`` for them."""
    missing = [] if shutil.which("make") else ["make"]
    if not (shutil.which("cc") or shutil.which("gcc")):
        missing.append("cc")
    return missing


def build(out: str | Path, *, cflags: str | None = None, jobs: int = 2,
          timeout: float = 600.0) -> None:
    """``make`` in the export folder (``clean`` first when ``cflags`` are given, so that
    every object is built with them).

    Raises
    ------
    ConfigError
        ``make`` when the tools are missing; RuntimeError when the build fails (its last
        output lines attached).
    """
    missing = missing_tools()
    if missing:
        raise ConfigError("make", f"{' and '.join(missing)} not found: install a C toolchain "
                          "(Debian: apt-get install build-essential)")
    args = ["make", "-C", str(out), f"-j{jobs}"]
    if cflags is not None:
        subprocess.run(["make", "-C", str(out), "clean"], capture_output=True, check=True,
                       timeout=timeout)
        args.append(f"CFLAGS={cflags}")
    proc = subprocess.run(args, capture_output=True, text=True, timeout=timeout)
    if proc.returncode != 0:
        raise RuntimeError(f"make in {out} failed: {(proc.stdout + proc.stderr)[-2000:]}")


@dataclass
class Flight:
    """A run of ``closed_loop``: the CSV (``t``, states, inputs), one record per control
    step, its message and exit status."""

    header: list[str]
    rows: np.ndarray
    steps: list[dict[str, str]]
    message: str
    returncode: int

    def column(self, name: str) -> np.ndarray:
        return self.rows[:, self.header.index(name)]

    def step_figure(self, key: str) -> np.ndarray:
        """One column of the steps file as numbers (``step_s``, ``solve_s``, …)."""
        return np.array([float(r[key]) for r in self.steps])


def fly(out: str | Path, *, timeout: float = 600.0) -> Flight:
    """Run ``closed_loop`` (built by :func:`build`) with a steps file; parse what it wrote."""
    out = Path(out)
    steps = out / "steps.csv"
    proc = subprocess.run([str(out / "closed_loop"), str(steps)], capture_output=True,
                          text=True, timeout=timeout, cwd=out)
    lines = proc.stdout.splitlines()
    if not lines:
        raise RuntimeError(f"closed_loop printed nothing: {proc.stderr[-2000:]}")
    header = lines[0].split(",")
    rows = np.array([[float(v) for v in line.split(",")] for line in lines[1:]])
    records = list(csv.DictReader(io.StringIO(steps.read_text()))) if steps.exists() else []
    return Flight(header, rows, records, proc.stderr.strip(), proc.returncode)
