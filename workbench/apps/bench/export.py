"""``workbench bench`` group "export": the exported C step against our Python step of the same
scenario, in the same run (issue 21).

Scenario: the MPC bench's (θ(0) = 30° body pitch, unit step in x, nonlinear plant, thesis
tuning; LQR with the browser's weights), flown by ``workbench export``'s ``closed_loop``
(built with plain ``make``: CFLAGS -O3) and by the Python controller
(:func:`workbench.engine.closed_loop.setup`). Both steps are timed from outside the call: the
C example with ``clock_gettime`` around ``controller_step``, the Python one with
``time.perf_counter`` around ``step`` (MPC family) or the law (LQR). Medians over the closed
loop, each figure the median of three flights' (one with ``--quick``). The C step's parts
(``controller_last()``): the design model's Jacobians, the ZOH, the QP update (data written,
OSQP's update with its refactorization, warm start) and the solve.

Keys end in ``.<controller>.<model>``: ``export_c_step_us``, ``export_python_step_us``,
``export_c_speedup_vs_python``, ``export_c_input_gap_n`` (largest |u_C − u_Python| over the
run: the two flew the same flight), for the MPC family ``export_c_model_us``,
``export_c_discretize_us``, ``export_c_update_us``, ``export_c_solve_us`` and the same step
built with ``-O3 -march=native`` (``export_c_native_step_us``,
``export_c_native_speedup_vs_python``: -std=c99 keeps floating-point contraction off, so the
flight is the same to the bit). Without a C toolchain every figure is null (NOT MEASURED)
and the log says what to install.
"""

from __future__ import annotations

import math
import statistics
import tempfile
import time
from pathlib import Path
from typing import Any

import numpy as np

from controllers.simulate import simulate

from ...engine import defaults
from ...engine.closed_loop import setup
from ...engine.scenario import Scenario
from ..export import export_scenario
from ..export.build import build, fly, missing_tools
from . import Measurements, Log
from .mpc import BENCH_MODELS, SCENARIO

CONTROLLERS = ("lqr", "mpc", "ampc")
NATIVE_CFLAGS = "-O3 -march=native"


def scenario(controller: str, model: str, duration: float) -> Scenario:
    """The bench's scenario for one controller on one model."""
    pitch = "theta1" if model.startswith("birotor") else "theta"
    data: dict[str, Any] = {"model": model, "controller": controller, "duration": duration,
                            "initial": {pitch: SCENARIO["pitch_deg"]},
                            "reference": {"x": SCENARIO["x_ref"]}}
    if controller == "lqr" and model in defaults.GUI_LQR_WEIGHTS:
        q, r = defaults.GUI_LQR_WEIGHTS[model]
        data["weights"] = {"Q": q, "R": r}
    return Scenario.from_dict(data)


def python_flight(scn: Scenario) -> tuple[np.ndarray, np.ndarray, Any]:
    """(step times s, applied inputs (m, k) at the output samples, the controller) of the
    Python closed loop, each step timed from outside."""
    s = setup(scn)
    ctrl = s.controller
    times: list[float] = []
    name = "step" if ctrl.sample_time is not None else "law"
    inner = getattr(ctrl, name)

    def timed(*args):
        t0 = time.perf_counter()
        u = inner(*args)
        times.append(time.perf_counter() - t0)
        return u

    setattr(ctrl, name, timed)
    try:
        sim = simulate(s.plant, ctrl, s.x0, scn.duration, output_dt=scn.output_dt)
    finally:
        delattr(ctrl, name)
    if sim.status != "ok":
        raise RuntimeError(f"the Python flight ended {sim.status}: {sim.reason}")
    return np.array(times), sim.u, ctrl


def _c_flights(folder: Path, repeats: int) -> tuple[Any, dict[str, float]]:
    """(the first flight, the median over ``repeats`` flights of each part's median, µs)."""
    flights = [fly(folder) for _ in range(repeats)]
    if flights[0].returncode != 0:
        raise RuntimeError(f"closed_loop: {flights[0].message}")
    parts = {}
    for part in ("step", "model", "discretize", "update", "solve"):
        parts[part] = statistics.median(float(np.median(f.step_figure(f"{part}_s")))
                                        for f in flights) * 1e6
    return flights[0], parts


def bench_case(controller: str, model: str, *, duration: float, native: bool,
               repeats: int = 3, log: Log = None) -> Measurements:
    """The figures of one controller on one model (keys without the ``.<ctrl>.<model>``),
    each the median over ``repeats`` flights of a flight's median (the machines are noisy)."""
    scn = scenario(controller, model, duration)
    medians = []
    for _ in range(repeats):
        py_times, py_u, _ = python_flight(scn)
        medians.append(statistics.median(py_times) * 1e6)
    python_us = statistics.median(medians)
    out: Measurements = {}
    with tempfile.TemporaryDirectory(prefix="bench-export-") as tmp:
        folder = Path(tmp) / "export"
        export_scenario(scn, folder)
        build(folder)
        flight, c = _c_flights(folder, repeats)
        c_u = flight.rows[:, -py_u.shape[1]:]  # the last columns: the inputs
        n = min(len(c_u), len(py_u))
        c_us = c["step"]
        out["export_c_step_us"] = c_us
        out["export_python_step_us"] = python_us
        out["export_c_speedup_vs_python"] = python_us / c_us
        out["export_c_input_gap_n"] = float(np.abs(c_u[:n] - py_u[:n]).max())
        parts = ""
        if controller != "lqr":
            for part in ("model", "discretize", "update", "solve"):
                out[f"export_c_{part}_us"] = c[part]
            parts = (f" (model {out['export_c_model_us']:.1f} µs, ZOH "
                     f"{out['export_c_discretize_us']:.1f}, QP update "
                     f"{out['export_c_update_us']:.0f}, solve {out['export_c_solve_us']:.0f})")
            if native:
                build(folder, cflags=NATIVE_CFLAGS)
                native_us = _c_flights(folder, repeats)[1]["step"]
                out["export_c_native_step_us"] = native_us
                out["export_c_native_speedup_vs_python"] = python_us / native_us
                parts += f"; {NATIVE_CFLAGS}: {native_us:.0f} µs"
    if log:
        log(f"export {controller} {model}: C step {c_us:.1f} µs{parts}; Python step "
            f"{python_us:.1f} µs → {out['export_c_speedup_vs_python']:.2f}×; inputs within "
            f"{out['export_c_input_gap_n']:.1e}")
    return out


def run(*, quick: bool = False, log: Log = None) -> Measurements:
    """Every controller of :data:`CONTROLLERS` on :data:`BENCH_MODELS` (the group's
    entry point); ``quick`` flies 3 s instead of 10 s and skips the native build."""
    keys = ["export_c_step_us", "export_python_step_us", "export_c_speedup_vs_python",
            "export_c_input_gap_n"]
    mpc_keys = ["export_c_model_us", "export_c_discretize_us", "export_c_update_us",
                "export_c_solve_us", "export_c_native_step_us",
                "export_c_native_speedup_vs_python"]
    out: Measurements = {}
    missing = missing_tools()
    if missing and log:
        log(f"export: {' and '.join(missing)} not found (Debian: apt-get install "
            "build-essential): the C figures are not measured")
    for model in BENCH_MODELS:
        for controller in CONTROLLERS:
            wanted = keys + (mpc_keys if controller != "lqr" else [])
            if quick:
                wanted = [k for k in wanted if "native" not in k]
            figures: Measurements = dict.fromkeys(wanted, math.nan)
            if not missing:
                figures.update(bench_case(controller, model, duration=3.0 if quick else 10.0,
                                          native=not quick, repeats=1 if quick else 3,
                                          log=log))
            out.update({f"{k}.{controller}.{model}": v for k, v in figures.items()})
    return out
