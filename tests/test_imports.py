"""What a process loads: a design-time or plotting library only when it designs or plots.

python-control loads matplotlib; plotly is for reports. The command line answers --help and
argument errors without either, and an engine worker that flies MPC loads neither (its
fallback LQR gain and the step metrics come from SciPy and NumPy). Each check runs in a fresh
interpreter, and each also shows the library arriving once it is needed, so the check can
fail.
"""

from __future__ import annotations

import json
import os
import re
import subprocess
import sys
import textwrap
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
HEAVY = ("control", "matplotlib", "plotly")


PRELUDE = f"""
import contextlib, io, json, sys

def loaded():
    return sorted(m for m in {HEAVY!r} if m in sys.modules)
"""


def _fresh(code: str) -> dict:
    """Run ``code`` in a new interpreter (with ``loaded()``: which of HEAVY it has loaded);
    it prints one JSON line last."""
    env = {**os.environ, "PYTHONPATH": str(ROOT), "MPLBACKEND": "Agg"}
    proc = subprocess.run([sys.executable, "-c", PRELUDE + textwrap.dedent(code)],
                          capture_output=True, text=True, timeout=300, cwd=ROOT, env=env)
    assert proc.returncode == 0, proc.stdout[-2000:] + proc.stderr[-3000:]
    return json.loads(proc.stdout.strip().splitlines()[-1])


def test_the_command_line_answers_help_and_argument_errors_without_control_or_plots():
    out = _fresh("""
        import workbench.apps.cli as cli
        after_import = loaded()
        cli.build_parser()
        after_parser = loaded()
        codes = []
        for argv in (["--help"], ["run", "--no-such-flag"], ["sweep"], ["plan", "--help"]):
            with contextlib.redirect_stdout(io.StringIO()), \\
                    contextlib.redirect_stderr(io.StringIO()):
                try:
                    cli.main(argv)
                except SystemExit as exc:
                    codes.append(exc.code)
        after_errors = loaded()
        import numpy as np
        import controllers
        controllers.lqr_gain(np.zeros((1, 1)), np.eye(1), np.eye(1), np.eye(1))  # a design
        print(json.dumps({"import": after_import, "parser": after_parser, "codes": codes,
                          "errors": after_errors, "design": loaded()}))
    """)
    assert out["codes"] == [0, 2, 2, 0]
    assert out["import"] == out["parser"] == out["errors"] == []
    assert {"control", "matplotlib"} <= set(out["design"])


def test_an_engine_worker_flying_mpc_loads_no_plotting_library():
    out = _fresh("""
        from workbench.engine import Scenario, run
        status = {}
        for controller in ("mpc", "ampc", "ampc_ltv", "nmpc"):
            scn = Scenario(model="birotor_appendage", controller=controller, duration=1.0,
                           initial={"theta1": 10.0}, reference={"x": 1.0},
                           mpc={"max_iter": 3})  # every fallback, the LQR one included
            r = run(scn)
            status[controller] = (r.status, r.solver["fallbacks"]["lqr"],
                                  r.metrics["theta1"]["overshoot_pct"] is not None)
        flew = loaded()
        r = run(Scenario(model="birotor_appendage", controller="lqr", duration=1.0,
                         initial={"theta1": 10.0}))
        print(json.dumps({"status": status, "mpc": flew, "lqr": loaded()}))
    """)
    assert out["mpc"] == [], out
    for controller, (status, lqr_fallbacks, judged) in out["status"].items():
        assert status == "ok" and judged, controller
    assert sum(n for _, n, _ in out["status"].values()) > 0  # the LQR fallback was flown
    assert "control" in out["lqr"]  # an LQR run designs its gain with python-control


def _imports_of(path: Path) -> set[str]:
    return {m.group(1) for m in re.finditer(r"^\s*(?:from|import)\s+([\w.]+)",
                                            path.read_text(encoding="utf-8"), re.M)}


def test_the_tuning_tables_know_nothing_of_the_solver():
    """controllers.tuning is read by the solver and the engine, and imports neither."""
    imports = _imports_of(ROOT / "controllers" / "tuning.py")
    assert imports and not imports & {".mpc", ".qp", ".modes", "osqp", "controllers.mpc"}
    for engine_module in ("scenario", "defaults", "mpc_setup", "planning"):
        text = (ROOT / "workbench" / "engine" / f"{engine_module}.py").read_text()
        assert "THESIS_MPC" not in text or "from controllers.tuning import" in text
        assert not re.search(r"from controllers\.mpc import [^\n]*(THESIS_MPC|mpc_tuning)", text)
