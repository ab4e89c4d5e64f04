"""``workbench bench`` group "load": the server under load through real websocket
connections.

The workbench runs as its own process (``python -m workbench serve`` on 127.0.0.1, a free
port), so its resident memory can be read from ``/proc/<pid>/status``. Eight
:class:`~workbench.apps.bench.probe.Probe` clients connect as browsers would; each one moves its
session's ``Q·z`` slider (LQR, the default scenario: 5° tilt, 1 m step in x, 10 s) through
values no other session uses and waits for the result of each change before the next one
(closed loop, no think time: eight runs always in flight on the server). A result is
recognised by the session's "run weights" note (``Panels.run_weights``), which carries
the weights the shown result was computed with; so every result received can be
attributed to the session whose value it carries.

Measurements
-------
``load_sessions``
    Concurrent sessions (8).
``load_latency_ms_p50``, ``load_latency_ms_p95``
    From sending a change (the browser's ``GuiUpdateMessage``) to receiving that change's
    result in the same session; goal for LQR re-runs, 8 sessions on 2 cores: p95 ≤ 300 ms.
    The clients (decoding every frame, plotly figures included) share the machine with the
    server, as browsers on the same machine would.
``load_crosstalk``
    Results delivered to a session that carry another session's weights (must be 0).
``memory_growth_ratio``
    Resident memory of the server *and its engine worker processes* (every descendant of
    the ``serve`` process: workers and the forkserver) after 1000 re-runs over the same
    after 100 (re-runs counted over all sessions; quick mode: 300 over 50), with
    ``load_rss_mib_<n>`` the readings. The README promises ≤ 1.10; ``workbench bench``
    counts a ratio above it in ``bench_goals_missed``.

Also: ``load_paced_latency_ms_p50`` / ``_p95`` (then each session one change a second,
staggered: a lighter, steadier load, same goal), ``load_reruns`` and ``load_reruns_per_s``
(closed loop), ``load_server_cpu_ms_per_rerun`` (from ``/proc/<pid>/stat``),
``load_client_cpu_ms_per_rerun`` (this process), ``load_missed`` (no result in 30 s),
``load_rss_mib_idle`` / ``_connected`` / ``_after_disconnect`` (server and workers, as
``load_rss_mib_<n>``), ``load_rss_mib_children`` (the workers alone, after the closed
loop), ``load_connect_s``,
``load_machine_loadavg`` (before starting: other work on the machine shows in the figures).

``serve`` runs the engine part of every re-run in two worker processes
(:mod:`workbench.engine.runner`; ``load_workers_cpu_ms_per_rerun``), the GUI side (figures,
messages, playback) in the server's threads. With the engine in the server's threads
(``serve --engine-processes 0``), the GIL kept the closed loop to about one core and p95
was 540–640 ms; with the workers, about 250 ms on a quiet machine. When other work already
fills both cores the workers gain nothing: the figures depend on the machine's load.
"""

from __future__ import annotations

import contextlib
import math
import os
import re
import signal
import socket
import subprocess
import sys
import threading
import time
from collections import deque
from dataclasses import dataclass, field
from pathlib import Path
from typing import TYPE_CHECKING, Any, Callable, Sequence

import numpy as np

if TYPE_CHECKING:
    from .probe import Element

Log = Callable[[str], None] | None
SESSIONS = 8
GOAL_P95_MS = 300.0
MODEL = "birotor_appendage"
WEIGHT = "z"
_Q = re.compile(r"Q = diag\(([^)]*)\)")


# -- values no two sessions share ----------------------------------------------------------
def session_weights(sessions: int, per_session: int) -> list[list[float]]:
    """The z weights each session sets, in order: 0.5, 0.501, …; session i takes every
    ``sessions``-th one from i (4 significant digits, so the slider's log₁₀ position
    maps back to exactly this weight). 1 (the default) is left out, so the first result
    of every session is attributable to none."""
    values = [round(0.5 + 0.001 * j, 3) for j in range(sessions * per_session + sessions)]
    values = [v for v in values if v != 1.0]
    return [values[i::sessions][:per_session] for i in range(sessions)]


def result_weight(markdown: str, index: int) -> float | None:
    """The ``index``-th Q weight of the first result a run-weights note lists."""
    m = _Q.search(markdown)
    if m is None:
        return None
    try:
        return float(m.group(1).split(",")[index])
    except (IndexError, ValueError):
        return None


def weight_key(weight: float) -> int:
    """A weight of :func:`session_weights` as an exact dictionary key."""
    return round(weight * 1000)


# -- one session seen from its client -------------------------------------------------------
@dataclass
class LoadSession:
    """A probe session changing one weight through its own values.

    ``owners`` maps every value in play (``weight_key(weight)``) to the session that sets it.
    """

    index: int
    url: str
    values: list[float]
    owners: dict[int, int]
    storage: dict[str, str] = field(default_factory=dict)
    weight_index: int = 1
    query: str = ""
    """The page's query string (``"?presenter=TOKEN"``: the class's presenter)."""
    received: dict[int, float] = field(default_factory=dict)
    """Own values whose result arrived → receive time."""
    crosstalk: int = 0
    unattributed: int = 0
    results: int = 0
    latencies_ms: list[float] = field(default_factory=list)
    missed: int = 0
    next: int = 0
    """Index of the next value of ``values`` to set."""

    def __post_init__(self) -> None:
        from .probe import Probe

        self._seen: deque[str] = deque(maxlen=4)
        self.probe = Probe(self.url, storage=self.storage, on_update=self._on_update,
                           query=self.query)

    def _on_update(self, element: Element, updates: dict[str, Any], t: float) -> None:
        text = updates.get("_markdown")
        if not isinstance(text, str) or not text.startswith("*run "):
            return
        if text in self._seen:
            return  # the same note sent again
        self._seen.append(text)
        self.results += 1
        w = result_weight(text, self.weight_index)
        owner = self.owners.get(weight_key(w)) if w is not None else None
        if owner is None:
            self.unattributed += 1
        elif owner != self.index:
            self.crosstalk += 1
        else:
            self.received[weight_key(w)] = t

    def ready(self, timeout: float = 60.0) -> None:
        """Wait for the GUI and the first result."""
        self.slider = self.probe.wait_for(f"Q·{WEIGHT}", type="GuiSliderMessage",
                                          timeout=timeout)
        if not self.probe.wait_until(lambda: self.results > 0, timeout=timeout):
            raise TimeoutError(f"session {self.index}: no first result after {timeout:g} s")

    def change(self, weight: float, *, timeout: float = 30.0) -> float | None:
        """Set the weight, wait for its result; the latency in ms, or None (missed)."""
        key = weight_key(weight)
        self.received.pop(key, None)
        sent = self.probe.set_value(self.slider, math.log10(weight))
        if not self.probe.wait_until(lambda: key in self.received, timeout=timeout):
            self.missed += 1
            return None
        ms = (self.received[key] - sent) * 1e3
        self.latencies_ms.append(ms)
        return ms

    def change_next(self, *, timeout: float = 30.0) -> float | None:
        """:meth:`change` to this session's next value (None also when none are left)."""
        if self.next >= len(self.values):
            return None
        self.next += 1
        return self.change(self.values[self.next - 1], timeout=timeout)

    def close(self) -> None:
        self.probe.close()


def owners_of(values: Sequence[Sequence[float]]) -> dict[int, int]:
    out: dict[int, int] = {}
    for i, vs in enumerate(values):
        for v in vs:
            if weight_key(v) in out:
                raise ValueError(f"weight {v} is given to two sessions")
            out[weight_key(v)] = i
    return out


# -- the server process ---------------------------------------------------------------------
def _free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return int(s.getsockname()[1])


class ServerProcess:
    """``python -m workbench serve --host 127.0.0.1 --port <free> [args]`` as a child
    process."""

    def __init__(self, *, timeout: float = 60.0, args: Sequence[str] = ()) -> None:
        self.port = _free_port()
        env = {**os.environ, "MPLBACKEND": "Agg", "PYTHONUNBUFFERED": "1"}
        self.proc = subprocess.Popen(
            [sys.executable, "-m", "workbench", "serve", "--host", "127.0.0.1",
             "--port", str(self.port), *args],
            env=env, stdin=subprocess.DEVNULL, stdout=subprocess.PIPE,
            stderr=subprocess.PIPE, text=True, encoding="utf-8", errors="replace")
        self.output: deque[str] = deque(maxlen=200)
        self._url = threading.Event()
        for stream in (self.proc.stdout, self.proc.stderr):
            threading.Thread(target=self._drain, args=(stream,), daemon=True).start()
        try:
            self._wait_ready(timeout)
        except BaseException:
            self.stop()
            raise

    def _drain(self, stream) -> None:
        for line in stream:
            self.output.append(line.rstrip())
            m = re.search(r"appendage workbench: http://127\.0\.0\.1:(\d+)", line)
            if m:
                self.port = int(m.group(1))  # viser moves a busy port to the next one
                self._url.set()

    def _wait_ready(self, timeout: float) -> None:
        deadline = time.monotonic() + timeout
        while not self._url.wait(0.1):
            if self.proc.poll() is not None or time.monotonic() > deadline:
                raise RuntimeError("workbench serve did not start:\n"
                                   + "\n".join(list(self.output)[-20:]))
        while True:
            with contextlib.suppress(OSError), socket.create_connection(
                    ("127.0.0.1", self.port), timeout=1.0):
                return
            if self.proc.poll() is not None or time.monotonic() > deadline:
                raise RuntimeError(f"workbench serve does not accept connections on "
                                   f"{self.port}")
            time.sleep(0.1)

    @property
    def url(self) -> str:
        return f"ws://127.0.0.1:{self.port}"

    def rss_mib(self) -> float:
        """Resident memory (MiB) of the server process alone."""
        for line in Path(f"/proc/{self.proc.pid}/status").read_text().splitlines():
            if line.startswith("VmRSS:"):
                return int(line.split()[1]) / 1024.0
        return float("nan")

    def total_rss_mib(self) -> float:
        """Resident memory (MiB) of the server and all its descendants (engine workers):
        what ``serve`` costs, wherever the engine runs."""
        return self.rss_mib() + self.children_rss_mib()

    def descendants(self) -> list[int]:
        """Pids of the server's child processes and theirs (engine workers, forkserver)."""
        children: dict[int, list[int]] = {}
        for stat in Path("/proc").glob("[0-9]*/stat"):
            with contextlib.suppress(OSError, ValueError, IndexError):
                ppid = int(stat.read_text().rsplit(")", 1)[1].split()[1])
                children.setdefault(ppid, []).append(int(stat.parent.name))
        out, todo = [], [self.proc.pid]
        while todo:
            for pid in children.get(todo.pop(), []):
                out.append(pid)
                todo.append(pid)
        return out

    def children_rss_mib(self) -> float:
        """Total RSS of :meth:`descendants` (0 when the engine runs in the server)."""
        total = 0.0
        for pid in self.descendants():
            with contextlib.suppress(OSError, ValueError, IndexError):
                for line in Path(f"/proc/{pid}/status").read_text().splitlines():
                    if line.startswith("VmRSS:"):
                        total += int(line.split()[1]) / 1024.0
        return total

    def children_cpu_s(self) -> float:
        """CPU time (s) of the live :meth:`descendants` (the engine workers)."""
        total = 0.0
        for pid in self.descendants():
            with contextlib.suppress(OSError, ValueError, IndexError):
                fields = Path(f"/proc/{pid}/stat").read_text().rsplit(")", 1)[1].split()
                total += (int(fields[11]) + int(fields[12])) / os.sysconf("SC_CLK_TCK")
        return total

    def cpu_s(self) -> float:
        fields = Path(f"/proc/{self.proc.pid}/stat").read_text().rsplit(")", 1)[1].split()
        return (int(fields[11]) + int(fields[12])) / os.sysconf("SC_CLK_TCK")

    def stop(self) -> None:
        """Ctrl-C (the server stops its sessions), then terminate, then kill."""
        if self.proc.poll() is None:
            self.proc.send_signal(signal.SIGINT)
            try:
                self.proc.wait(10)
            except subprocess.TimeoutExpired:
                self.proc.terminate()
                try:
                    self.proc.wait(5)
                except subprocess.TimeoutExpired:
                    self.proc.kill()
                    self.proc.wait(5)


# -- the bench -----------------------------------------------------------------------------
def _loadavg() -> float:
    try:
        return float(Path("/proc/loadavg").read_text().split()[0])
    except (OSError, ValueError, IndexError):
        return float("nan")


def _percentile(values: Sequence[float], q: float) -> float:
    return float(np.percentile(values, q)) if values else float("inf")


def _closed_loop(sessions: list[LoadSession], server: ServerProcess, marks: Sequence[int],
                 time_cap: float, say: Callable[[str], None]) -> tuple[dict[int, float], float]:
    """Every session changes, waits for its result, changes again; server RSS read when the
    total re-run count passes each mark. Returns the readings and the elapsed time."""
    stop = threading.Event()
    done = [0]
    progress = threading.Condition()

    def drive(s: LoadSession) -> None:
        while not stop.is_set() and s.next < len(s.values):
            if s.change_next() is not None:
                with progress:
                    done[0] += 1
                    progress.notify_all()

    start = time.perf_counter()
    threads = [threading.Thread(target=drive, args=(s,), name=f"load{s.index}", daemon=True)
               for s in sessions]
    for t in threads:
        t.start()
    readings: dict[int, float] = {}
    try:
        for mark in marks:
            with progress:
                progress.wait_for(lambda mark=mark: done[0] >= mark
                                  or time.perf_counter() - start > time_cap
                                  or not any(t.is_alive() for t in threads), timeout=time_cap)
                count = done[0]
            readings[mark] = server.total_rss_mib() if count >= mark else float("nan")
            late = "" if count >= mark else (f" (only {count}: cap {time_cap:.0f} s or values "
                                             "out; NOT MEASURED)")
            say(f"  after {count:5d} re-runs ({time.perf_counter() - start:5.1f} s): server + "
                f"workers RSS {readings[mark]:.0f} MiB{late}")
    finally:
        stop.set()
        for t in threads:
            t.join(60)
    return readings, time.perf_counter() - start


def _paced(sessions: list[LoadSession], window_s: float, period_s: float = 1.0) -> list[float]:
    """Every session changes once per ``period_s`` (staggered over the sessions) for
    ``window_s``; the latencies."""
    start = time.perf_counter() + 0.2
    marks = [len(s.latencies_ms) for s in sessions]

    def drive(s: LoadSession) -> None:
        k = 0
        while True:
            at = start + period_s * (k + s.index / len(sessions))
            if at - start > window_s:
                return
            time.sleep(max(0.0, at - time.perf_counter()))
            s.change_next()
            k += 1

    threads = [threading.Thread(target=drive, args=(s,), daemon=True) for s in sessions]
    for t in threads:
        t.start()
    for t in threads:
        t.join(window_s + 60)
    return [v for s, m in zip(sessions, marks) for v in s.latencies_ms[m:]]


def run(*, log: Log = None, quick: bool = False) -> dict[str, float]:
    """Load the server with 8 websocket sessions; returns flat ``name: number`` pairs.

    Phases: connect the sessions, a closed loop of re-runs (latency, CPU, memory at two
    marks), a paced phase (one change per second per session), crosstalk and misses."""
    say = log or (lambda _: None)
    first, target = (50, 300) if quick else (100, 1000)
    time_cap, paced_s = (150.0, 6.0) if quick else (400.0, 15.0)
    values = session_weights(SESSIONS, 2 * target // SESSIONS + 40)
    owners = owners_of(values)
    out: dict[str, float] = {"load_sessions": float(SESSIONS)}
    if quick:
        say(f"quick: memory read after {first} and {target} re-runs (full: 100 and 1000), "
            f"paced phase {paced_s:g} s (full: 15 s)")
    loadavg = _loadavg()
    say(f"machine: {os.cpu_count()} cores, load average {loadavg:.2f} before starting "
        "(other work on the machine slows the server)")
    out["load_machine_loadavg"] = loadavg
    server = ServerProcess()
    sessions: list[LoadSession] = []
    try:
        _connect(server, sessions, values, owners, out, say)
        readings = _closed_loop_phase(server, sessions, (first, target), time_cap, out, say)
        _paced_phase(sessions, paced_s, out, say)
        _attribution(sessions, out, say)
        _memory_report(server, readings, (first, target), out, say)
    finally:
        _disconnect(server, sessions, out, say)
    return out


def _connect(server: "ServerProcess", sessions: list, values, owners, out: dict, say) -> None:
    """Connect the sessions; server + workers memory idle and connected."""
    out["load_rss_mib_idle"] = server.total_rss_mib()
    t0 = time.perf_counter()
    for i in range(SESSIONS):
        sessions.append(LoadSession(i, server.url, values[i], owners))
    for s in sessions:
        s.ready()
    out["load_connect_s"] = time.perf_counter() - t0
    out["load_rss_mib_connected"] = server.total_rss_mib()
    say(f"{SESSIONS} sessions connected in {out['load_connect_s']:.1f} s; server + workers RSS "
        f"{out['load_rss_mib_idle']:.0f} MiB idle, "
        f"{out['load_rss_mib_connected']:.0f} MiB with {SESSIONS} sessions")


def _closed_loop_phase(server: "ServerProcess", sessions: list, marks: tuple[int, int],
                       time_cap: float, out: dict, say) -> dict[int, float]:
    """Each session changes its weight and waits for its own result, again and again:
    latency, throughput, CPU per re-run; returns the memory readings at the two marks."""
    first, target = marks
    say(f"closed loop: each session sets Q·{WEIGHT} (LQR, {MODEL}, 10 s) and waits for "
        "that result before the next change")
    cpu0, client0, work0 = server.cpu_s(), time.process_time(), server.children_cpu_s()
    readings, elapsed = _closed_loop(sessions, server, marks, time_cap, say)
    cpu, client_cpu = server.cpu_s() - cpu0, time.process_time() - client0
    workers_cpu = server.children_cpu_s() - work0
    lat = [v for s in sessions for v in s.latencies_ms]
    reruns = len(lat)

    def per_rerun(seconds: float) -> float:
        return seconds / reruns * 1e3 if reruns else float("nan")

    out.update({
        "load_latency_ms_p50": _percentile(lat, 50),
        "load_latency_ms_p95": _percentile(lat, 95),
        "load_latency_ms_max": max(lat) if lat else float("inf"),
        "load_reruns": float(reruns),
        "load_reruns_per_s": reruns / elapsed if elapsed > 0 else 0.0,
        "load_server_cpu_ms_per_rerun": per_rerun(cpu),
        "load_client_cpu_ms_per_rerun": per_rerun(client_cpu),
        "load_workers_cpu_ms_per_rerun": per_rerun(workers_cpu),
        f"load_rss_mib_{first}": readings[first],
        f"load_rss_mib_{target}": readings[target],
        "memory_growth_ratio": readings[target] / readings[first],
    })
    out["load_rss_mib_children"] = server.children_rss_mib()
    p95 = out["load_latency_ms_p95"]
    say(f"  {reruns} re-runs in {elapsed:.1f} s ({out['load_reruns_per_s']:.1f}/s); CPU per "
        f"re-run: server {out['load_server_cpu_ms_per_rerun']:.0f} ms + its engine workers "
        f"{out['load_workers_cpu_ms_per_rerun']:.0f} ms, the 8 clients "
        f"{out['load_client_cpu_ms_per_rerun']:.0f} ms")
    say(f"  latency change → own result: p50 {out['load_latency_ms_p50']:.0f} ms, p95 "
        f"{p95:.0f} ms (goal p95 ≤ {GOAL_P95_MS:.0f} ms: "
        f"{'met' if p95 <= GOAL_P95_MS else 'MISSED'}), max "
        f"{out['load_latency_ms_max']:.0f} ms")
    return readings


def _paced_phase(sessions: list, paced_s: float, out: dict, say) -> None:
    """One change a second per session (staggered): the latency a person would see."""
    paced = _paced(sessions, paced_s)
    out["load_paced_latency_ms_p50"] = _percentile(paced, 50)
    out["load_paced_latency_ms_p95"] = pp95 = _percentile(paced, 95)
    say(f"paced: each session one change a second (staggered), {paced_s:g} s: "
        f"{len(paced)} re-runs, p50 {out['load_paced_latency_ms_p50']:.0f} ms, p95 "
        f"{pp95:.0f} ms (goal p95 ≤ {GOAL_P95_MS:.0f} ms: "
        f"{'met' if pp95 <= GOAL_P95_MS else 'MISSED'})")


def _attribution(sessions: list, out: dict, say) -> None:
    """Crosstalk (a result with another session's weights) and misses."""
    out["load_crosstalk"] = float(sum(s.crosstalk for s in sessions))
    out["load_missed"] = float(sum(s.missed for s in sessions))
    say(f"crosstalk: {out['load_crosstalk']:.0f} results carried another session's "
        f"weights (must be 0); missed (no result in 30 s): {out['load_missed']:.0f}; "
        f"{sum(s.unattributed for s in sessions)} first results (default weights)")


def _memory_report(server: "ServerProcess", readings: dict[int, float],
                   marks: tuple[int, int], out: dict, say) -> None:
    first, target = marks
    ratio = out["memory_growth_ratio"]
    verdict = ("not measured" if not math.isfinite(ratio) else
               "kept" if ratio <= 1.10 else "MISSED")
    say(f"memory (server + workers): RSS {readings[first]:.0f} MiB after {first} re-runs, "
        f"{readings[target]:.0f} MiB after {target}: growth ratio {ratio:.3f} "
        f"(promise ≤ 1.10: {verdict})")
    say(f"  of which the server's child processes (engine workers, forkserver): RSS "
        f"{out['load_rss_mib_children']:.0f} MiB after the closed loop")


def _disconnect(server: "ServerProcess", sessions: list, out: dict, say) -> None:
    """Close every session, read the memory once they are gone, stop the server."""
    for s in sessions:
        with contextlib.suppress(Exception):
            s.close()
    if sessions and server.proc.poll() is None:
        time.sleep(1.0)
        with contextlib.suppress(Exception):
            out["load_rss_mib_after_disconnect"] = server.total_rss_mib()
            say(f"server + workers RSS {out['load_rss_mib_after_disconnect']:.0f} MiB "
                "after all clients disconnected")
    server.stop()
