"""Bench group "fuzz": run the property-based input tests and report how many cases ran.

``run()`` runs ``pytest tests/test_fuzz_inputs.py tests/test_fuzz_gui.py`` in a subprocess
from the repository root; tests/conftest.py counts the hypothesis cases and, with
``WORKBENCH_FUZZ_COUNT=<file>``, writes ``{"fuzz_cases": N, "fuzz_failures": F}`` there.
Needs a source checkout (tests/) and hypothesis; without them it logs why and returns the
figures as None (not measured: ``bench_failures`` counts them).
"""

from __future__ import annotations

import importlib.util
import json
import os
import subprocess
import sys
import tempfile
import time
from pathlib import Path
from typing import Callable

ROOT = Path(__file__).resolve().parents[3]  # workbench/apps/bench/fuzz.py → the checkout
TESTS = ("tests/test_fuzz_inputs.py", "tests/test_fuzz_gui.py")
TIMEOUT_S = 900.0
FIGURES = ("fuzz_cases", "fuzz_failures", "fuzz_seconds")


def _not_measured() -> dict[str, float | None]:
    return dict.fromkeys(FIGURES)


def run(*, log: Callable[[str], None] | None = None, quick: bool = False
        ) -> dict[str, float | None]:
    """``{"fuzz_cases": N, "fuzz_failures": F, "fuzz_seconds": wall}``, each None if the
    fuzz tests cannot run here. ``quick`` runs the scenario/map fuzz only (no GUI server)."""
    say = log or (lambda msg: None)
    tests = TESTS[:1] if quick else TESTS
    missing = [t for t in tests if not (ROOT / t).is_file()]
    if missing or not (ROOT / "tests" / "conftest.py").is_file():
        say(f"fuzz: not measured: no {', '.join(missing) or 'tests/conftest.py'} under {ROOT} "
            "(the fuzz tests need a source checkout)")
        return _not_measured()
    for module in ("pytest", "hypothesis"):
        if importlib.util.find_spec(module) is None:
            say(f"fuzz: not measured: {module} is not installed (pip install -e '.[test]')")
            return _not_measured()
    with tempfile.TemporaryDirectory(prefix="workbench-fuzz-") as tmp:
        count = Path(tmp) / "count.json"
        env = dict(os.environ, WORKBENCH_FUZZ_COUNT=str(count), MPLBACKEND="Agg")
        cmd = [sys.executable, "-m", "pytest", "-q", "-p", "no:cacheprovider", *tests]
        start = time.perf_counter()
        try:
            proc = subprocess.run(cmd, cwd=ROOT, env=env, capture_output=True, text=True,
                                  timeout=TIMEOUT_S)
        except subprocess.TimeoutExpired:
            say(f"fuzz: not measured: pytest did not finish within {TIMEOUT_S:g} s")
            return _not_measured()
        wall = time.perf_counter() - start
        if not count.is_file():
            tail = (proc.stdout + proc.stderr).strip().splitlines()[-5:]
            say("fuzz: not measured: pytest wrote no case count (exit status "
                f"{proc.returncode}): " + " | ".join(tail))
            return _not_measured()
        data = json.loads(count.read_text())
    out = {"fuzz_cases": float(data.get("fuzz_cases", 0)),
           "fuzz_failures": float(data.get("fuzz_failures", 0)),
           "fuzz_seconds": wall}
    summary = (proc.stdout.strip().splitlines() or [""])[-1]
    say(f"fuzz: {out['fuzz_cases']:.0f} cases, {out['fuzz_failures']:.0f} failing tests, "
        f"{wall:.1f} s ({summary})")
    return out


if __name__ == "__main__":
    print(json.dumps(run(log=lambda m: print(m, file=sys.stderr),
                         quick="--quick" in sys.argv[1:])))
