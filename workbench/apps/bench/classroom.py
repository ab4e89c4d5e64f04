"""``workbench bench`` group "classroom": does a class that follows the presenter slow the
presenter down?

``workbench serve --presenter-token`` runs as its own process (as the load group runs it).
One :class:`~workbench.apps.bench.probe.Probe` client opens the presenter's page
(``?presenter=TOKEN``) and moves its ``Q·z`` slider (LQR, the default scenario: 5° tilt,
1 m step in x, 10 s) through values of its own, one change at a time, waiting for its
result (the run-weights note, as the load group recognises a result) and then for a pause
of :data:`PAUSE_S` (a presenter talks between changes; each run plays back meanwhile).
First alone, then with :data:`FOLLOWERS` more probe clients that tick **Follow presenter**:
each follower must receive every result of the presenter (its run-weights note carries the
presenter's weight), computed once on the server and handed to all of them.

Measurements
-------
``presenter_latency_ms.0``, ``presenter_latency_ms.30``
    Median time from the presenter's change to its own result, with 0 and with 30
    followers.
``presenter_latency_ratio.30_vs_0``
    Their ratio; goal ≤ 1.5 (thirty followers must not slow the presenter's re-runs),
    counted in ``bench_goals_missed`` when missed.

Also: ``presenter_latency_ms_p95.0`` / ``.30``, ``presenter_follower_lag_ms_p50`` /
``_p95`` (from the presenter's change to the last follower receiving its result; the issue
asks for one second), ``presenter_followers_missed`` (results a follower did not receive
within 10 s), ``presenter_changes``, ``presenter_followers_connect_s``,
``presenter_server_cpu_ms_per_change.0`` / ``.30``.

The 31 clients decode every frame they receive in this process, on the same machine as the
server (the plotly figure alone is some 60 kB per follower and result), as the browsers of a
class on one machine would not: the figures with followers are an upper bound.
"""

from __future__ import annotations

import contextlib
import math
import os
import statistics
import threading
import time
from typing import Any, Callable

from .load import (MODEL, WEIGHT, LoadSession, ServerProcess, _loadavg, _percentile,
                   owners_of, result_weight, session_weights, weight_key)

Log = Callable[[str], None] | None
FOLLOWERS = 30
GOAL_RATIO = 1.5
PAUSE_S = 0.5
"""Between a result and the presenter's next change."""
TOKEN = "bench-presenter-token"
FOLLOWER_TIMEOUT_S = 10.0


class Follower:
    """A probe client that ticks Follow presenter and notes when each of the presenter's
    results (by the weight its run-weights note carries) reaches it."""

    def __init__(self, url: str, weight_index: int = 1) -> None:
        from .probe import Probe

        self.weight_index = weight_index
        self.received: dict[int, float] = {}
        self._lock = threading.Lock()
        self.probe = Probe(url, on_update=self._on_update)

    def _on_update(self, element: Any, updates: dict[str, Any], t: float) -> None:
        text = updates.get("_markdown")
        if not isinstance(text, str) or not text.startswith("*run "):
            return
        w = result_weight(text, self.weight_index)
        if w is not None:
            with self._lock:
                self.received.setdefault(weight_key(w), t)

    def follow(self, timeout: float = 60.0) -> None:
        """Tick Follow presenter once the page is up (its first result shown), as a
        student would; a tick before the server has wired the checkbox would be lost."""
        box = self.probe.wait_for("Follow presenter", type="GuiCheckboxMessage",
                                  timeout=timeout)
        if not self.probe.wait_until(lambda: bool(self.received), timeout=timeout):
            raise TimeoutError(f"a follower's page showed no result after {timeout:g} s")
        self.probe.set_value(box, True)

    def got(self, key: int) -> float | None:
        with self._lock:
            return self.received.get(key)

    def wait(self, key: int, deadline: float) -> float | None:
        """When the result ``key`` arrived (``time.perf_counter()``), waiting until the
        ``time.monotonic()`` ``deadline``; None if it did not."""
        self.probe.wait_until(lambda: self.got(key) is not None,
                              timeout=max(0.0, deadline - time.monotonic()))
        return self.got(key)

    def close(self) -> None:
        self.probe.close()


def _host(url: str, count: int, conn: Any) -> None:
    """The followers' process: connect ``count`` followers, tick Follow presenter, then
    answer ``("wait", key, timeout)`` with every follower's receive time (or None) until
    ``("stop",)``."""
    followers: list[Follower] = []
    try:
        followers = [Follower(url) for _ in range(count)]
        for f in followers:
            f.follow()
        conn.send(("ready", None))
        while True:
            message = conn.recv()
            if message[0] != "wait":
                break
            _, key, timeout = message
            deadline = time.monotonic() + timeout
            conn.send(("got", [f.wait(key, deadline) for f in followers]))
    except BaseException as exc:  # noqa: BLE001 - the parent reports it
        with contextlib.suppress(Exception):
            conn.send(("error", f"{type(exc).__name__}: {exc}"))
    finally:
        for f in followers:
            with contextlib.suppress(Exception):
                f.close()


class FollowerHost:
    """:data:`FOLLOWERS` followers in a process of their own: their clients decode every
    frame the server sends them (the plotly figure, the scene's frames), which in this
    process would compete for its interpreter with the presenter's client and slow what is
    measured, the presenter's latency. Students' browsers are not on the presenter's
    machine either; all share the machine's cores here."""

    def __init__(self, url: str, count: int, *, timeout: float = 300.0) -> None:
        import multiprocessing

        ctx = multiprocessing.get_context("spawn")
        self._conn, child = ctx.Pipe()
        self.process = ctx.Process(target=_host, args=(url, count, child), daemon=True,
                                   name="classroom-followers")
        self.process.start()
        self._reply("ready", timeout)

    def _reply(self, kind: str, timeout: float) -> Any:
        if not self._conn.poll(timeout):
            raise TimeoutError(f"the followers' process did not answer in {timeout:g} s")
        got, value = self._conn.recv()
        if got != kind:
            raise RuntimeError(f"the followers' process failed: {value}")
        return value

    def wait(self, key: int, timeout: float) -> list[float | None]:
        """Every follower's receive time of the result ``key`` (None: not within
        ``timeout`` s)."""
        self._conn.send(("wait", key, timeout))
        return self._reply("got", timeout + 30.0)

    def stop(self) -> None:
        with contextlib.suppress(Exception):
            self._conn.send(("stop",))
        self.process.join(30.0)
        if self.process.is_alive():
            self.process.terminate()
            self.process.join(5.0)


def _changes(presenter: LoadSession, followers: FollowerHost | None, count: int,
             server: ServerProcess, lags: list[float], missed: list[int]
             ) -> tuple[list[float], float]:
    """``count`` changes of the presenter, each waited for (and, with followers, until
    every follower has its result); returns the latencies and the server's CPU s.
    ``lags`` gets the last follower's lag of each change, ``missed`` the number of
    followers without the result after :data:`FOLLOWER_TIMEOUT_S`, per change."""
    latencies: list[float] = []
    cpu0 = server.cpu_s() + server.children_cpu_s()
    for _ in range(count):
        if presenter.next >= len(presenter.values):
            break
        weight = presenter.values[presenter.next]
        sent = time.perf_counter()
        ms = presenter.change_next(timeout=30.0)
        if ms is None:
            continue
        latencies.append(ms)
        if followers is not None:
            times = followers.wait(weight_key(weight), FOLLOWER_TIMEOUT_S)
            lost = sum(t is None for t in times)
            missed.append(lost)
            if not lost:
                lags.append((max(times) - sent) * 1e3)
        time.sleep(PAUSE_S)
    return latencies, server.cpu_s() + server.children_cpu_s() - cpu0


def run(*, log: Log = None, quick: bool = False) -> dict[str, float]:
    """The presenter's latency alone and with :data:`FOLLOWERS` followers; flat
    ``name: number`` pairs."""
    say = log or (lambda _: None)
    changes = 8 if quick else 20
    values = session_weights(1, 2 * changes + 6)
    owners = owners_of(values)
    out: dict[str, float] = {}
    say(f"machine: {os.cpu_count()} cores, load average {_loadavg():.2f} before starting")
    server = ServerProcess(args=["--presenter-token", TOKEN])
    presenter: LoadSession | None = None
    followers: FollowerHost | None = None
    try:
        presenter = LoadSession(0, server.url, values[0], owners, query=f"?presenter={TOKEN}")
        presenter.ready()
        presenter.change_next()  # warm-up, not counted: the first change after connecting
        say(f"presenter: sets Q·{WEIGHT} (LQR, {MODEL}, 10 s), waits for its result, "
            f"pauses {PAUSE_S:g} s; {changes} changes alone, then {changes} with "
            f"{FOLLOWERS} followers")
        missed: list[int] = []
        lags: list[float] = []
        alone, cpu_alone = _changes(presenter, None, changes, server, lags, missed)
        t0 = time.perf_counter()
        followers = FollowerHost(server.url, FOLLOWERS)
        # every follower shows the presenter's current result before the clock starts
        followers.wait(weight_key(presenter.values[presenter.next - 1]), 60.0)
        out["presenter_followers_connect_s"] = time.perf_counter() - t0
        say(f"  {FOLLOWERS} followers connected and following in "
            f"{out['presenter_followers_connect_s']:.1f} s")
        with_class, cpu_class = _changes(presenter, followers, changes, server, lags, missed)
    finally:
        if followers is not None:
            followers.stop()
        if presenter is not None:
            with contextlib.suppress(Exception):
                presenter.close()
        server.stop()
    for n, lat, cpu in ((0, alone, cpu_alone), (FOLLOWERS, with_class, cpu_class)):
        out[f"presenter_latency_ms.{n}"] = statistics.median(lat) if lat else math.inf
        out[f"presenter_latency_ms_p95.{n}"] = _percentile(lat, 95)
        out[f"presenter_server_cpu_ms_per_change.{n}"] = cpu / len(lat) * 1e3 if lat \
            else math.inf
    base, loaded = out["presenter_latency_ms.0"], out[f"presenter_latency_ms.{FOLLOWERS}"]
    ratio = loaded / base if base > 0 and math.isfinite(base) else math.inf
    out[f"presenter_latency_ratio.{FOLLOWERS}_vs_0"] = ratio
    out["presenter_follower_lag_ms_p50"] = _percentile(lags, 50)
    out["presenter_follower_lag_ms_p95"] = _percentile(lags, 95)
    out["presenter_followers_missed"] = float(sum(missed))
    out["presenter_changes"] = float(len(alone) + len(with_class))
    say(f"  presenter's latency change → own result: median {base:.0f} ms alone "
        f"(p95 {out['presenter_latency_ms_p95.0']:.0f}), {loaded:.0f} ms with {FOLLOWERS} "
        f"followers (p95 {out[f'presenter_latency_ms_p95.{FOLLOWERS}']:.0f}): ratio "
        f"{ratio:.2f} (goal ≤ {GOAL_RATIO:g}: {'met' if ratio <= GOAL_RATIO else 'MISSED'})")
    say(f"  server + workers CPU per change: "
        f"{out['presenter_server_cpu_ms_per_change.0']:.0f} ms alone, "
        f"{out[f'presenter_server_cpu_ms_per_change.{FOLLOWERS}']:.0f} ms with the class")
    say(f"  followers: the last of {FOLLOWERS} has the presenter's result "
        f"{out['presenter_follower_lag_ms_p50']:.0f} ms after the change (p50; p95 "
        f"{out['presenter_follower_lag_ms_p95']:.0f} ms; the issue asks ≤ 1000 ms); "
        f"results not received within {FOLLOWER_TIMEOUT_S:g} s: {sum(missed)} (per change: "
        f"{', '.join(map(str, missed))})")
    return out
