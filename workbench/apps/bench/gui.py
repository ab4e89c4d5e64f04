"""``workbench bench`` group "gui": server-side latency from a control change to the
updated figure being sent, and how many browser sessions the server sustains.

Sessions are built exactly as for a browser, on a real viser server (127.0.0.1, free
port), with their elements on the shared GUI; a change is a slider's ``value`` being set,
which runs the same callback a browser's change runs. Latency runs from that callback to
the new plotly figure handed to viser (metrics table included), debounce included.

Measurements
-------
``gui_latency_ms.lqr``
    Worst model's median, LQR, 10 s run of the browser's default scenario (θ(0) = 5°, 1 m
    step in x, the thesis' weights; for Q2 the browser's, 0.1 on the appendage:
    ``defaults.GUI_LQR_WEIGHTS``; goal ≤ 150 ms); per model ``gui_latency_ms.lqr.<model>``.
``gui_latency_ms.ampc``
    Median for a 10 s A-MPC run of the appendage bi-rotor (goal ≤ 1.5 s).
``gui_sessions_sustained``
    Most concurrent sessions, each re-running LQR once a second (staggered), whose median
    latency stays ≤ 150 ms; ``gui_latency_ms.median_at_sustained`` and
    ``gui_latency_ms.p95_at_sustained`` are the latencies there.
"""

from __future__ import annotations

import contextlib
import math
import os
import statistics
import sys
import time
from typing import Callable

import numpy as np

os.environ.setdefault("MPLBACKEND", "Agg")

import models

Log = Callable[[str], None] | None
GOAL_LQR_MS = 150.0
GOAL_AMPC_MS = 1500.0


def _sessions(server, n: int, model: str, **scenario) -> list:
    from ..gui.session import Session
    from ..gui.settings import Settings
    from ..gui.settings.vehicle import default_scenario

    out = []
    for i in range(n):
        scn = {**default_scenario(model), **scenario}
        s = Session(gui=server.gui, scene=server.scene, settings=Settings(scenario=scn),
                    prefix=f"/bench{time.monotonic_ns()}_{i}", name=f"bench{i}")
        s.playback.playing = False  # playback is the browser's business, not measured here
        s.request_run()
        out.append(s)
    for s in out:
        s.wait_idle(120)
    return out


def _toggle(session, k: int) -> None:
    """One control change: the z weight between 1 and 2 (stable for every vehicle)."""
    session.panels.weights.q["z"].value = 0.3 if k % 2 == 0 else 0.0


def _latencies(session, changes: int) -> list[float]:
    out = []
    for k in range(changes):
        done = session.runs_done
        _toggle(session, k)
        session.wait_idle(120)
        if session.runs_done > done:
            out.append(session.latencies_ms[-1])
    return out


def _p95(values: list[float]) -> float:
    return float(np.percentile(values, 95)) if values else float("inf")


def _sustained(server, *, window_s: float, counts: list[int], log: Log
               ) -> tuple[int, float, float]:
    best, best_median, best_p95 = 0, float("nan"), float("nan")
    for n in counts:
        sessions = _sessions(server, n, "birotor_appendage")
        try:
            marks = [len(s.latencies_ms) for s in sessions]
            start = time.perf_counter()
            k = 0
            while time.perf_counter() - start < window_s:
                s = sessions[k % n]  # staggered: one change every 1/n s, each session 1 Hz
                _toggle(s, k // n)
                k += 1
                time.sleep(max(0.0, start + k / n - time.perf_counter()))
            for s in sessions:
                s.wait_idle(120)
            lat = [v for s, m in zip(sessions, marks) for v in list(s.latencies_ms)[m:]]
            median = statistics.median(lat) if lat else float("inf")
            p95 = _p95(lat)
            if log:
                log(f"  {n:3d} sessions × 1 change/s: {len(lat)} runs, median "
                    f"{median:6.1f} ms, p95 {p95:6.1f} ms")
        finally:
            for s in sessions:
                s.close()
        if median > GOAL_LQR_MS:
            break
        best, best_median, best_p95 = n, median, p95
    return best, best_median, best_p95


def run(*, log: Log = None, quick: bool = False) -> dict[str, float]:
    """Measure the GUI's latency and capacity; returns flat ``name: number`` pairs."""
    import viser

    out: dict[str, float] = {}
    with contextlib.redirect_stdout(sys.stderr):  # viser's banner; `bench --json` owns stdout
        server = viser.ViserServer(host="127.0.0.1", port=0, verbose=False)
    try:
        changes = 4 if quick else 10
        worst: float = 0.0
        for model in models.NAMES:
            (s,) = _sessions(server, 1, model)
            try:
                lat = _latencies(s, changes)
            finally:
                s.close()
            med = statistics.median(lat) if lat else float("nan")
            out[f"gui_latency_ms.lqr.{model}"] = med
            worst = max(worst, med) if math.isfinite(med) else float("nan")  # NaN: unmeasured
            if log:
                log(f"LQR, {model:<20} change → figure sent: median {med:6.1f} ms, "
                    f"p95 {_p95(lat):6.1f} ms ({len(lat)} changes; goal ≤ {GOAL_LQR_MS:.0f})")
        out["gui_latency_ms.lqr"] = worst
        (s,) = _sessions(server, 1, "birotor_appendage", controller="ampc", duration=10.0)
        out["gui_latency_ms.ampc"] = float("nan")  # unless measured below
        try:
            if s.result is not None and s.result.scenario.controller == "ampc":
                lat = _latencies(s, 2 if quick else 4)
                med = statistics.median(lat) if lat else float("nan")
                out["gui_latency_ms.ampc"] = med
                if log:
                    log(f"A-MPC 10 s, birotor_appendage: median {med:6.0f} ms "
                        f"(goal ≤ {GOAL_AMPC_MS:.0f})")
            elif log:
                log(f"A-MPC: NOT MEASURED ({s.message})")
        finally:
            s.close()

        counts = [1, 2, 4, 8] if quick else [1, 2, 3, 4, 6, 8, 12, 16, 24, 32]
        n, median, p95 = _sustained(server, window_s=3.0 if quick else 6.0, counts=counts,
                                    log=log)
        out["gui_sessions_sustained"] = float(n)
        out["gui_latency_ms.median_at_sustained"] = median
        out["gui_latency_ms.p95_at_sustained"] = p95
        if log:
            log(f"sessions sustained (each re-running LQR once a second, median ≤ "
                f"{GOAL_LQR_MS:.0f} ms): {n}")
    finally:
        with contextlib.redirect_stdout(sys.stderr):
            server.stop()
    return out
