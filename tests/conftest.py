import contextlib
import json
import os
import signal
import sys
import threading
import time
from pathlib import Path

import pytest

os.environ.setdefault("MPLBACKEND", "Agg")
ROOT = Path(__file__).resolve().parents[1]
if str(ROOT) not in sys.path:
    sys.path.insert(0, str(ROOT))

# -- tests by kind -------------------------------------------------------------------------------
KINDS = {
    # A file's kind; a file not named here holds unit tests. Inside a unit file, a test that
    # flies long closed loops carries @pytest.mark.slow itself.
    "browser": ("test_browser.py", "test_remote.py"),  # real Chromium (and nginx)
    "install": ("test_install.py",),  # wheels and fresh virtual environments
    "slow": ("test_batch.py", "test_classroom.py", "test_cli.py", "test_fuzz_gui.py",
             "test_gui.py", "test_gui_lessons.py", "test_gui_polish.py",
             "test_gui_defaults.py", "test_gui_planner3d.py", "test_gui_study.py",
             "test_gui_world.py", "test_imports.py", "test_library.py", "test_load.py",
             "test_mpc_quality.py",
             "test_planner_flight.py", "test_readme.py", "test_regress.py", "test_runner.py",
             "test_sweep.py"),  # subprocesses, servers, process pools, many closed loops
}
"""Test kinds (markers ``unit``, ``slow``, ``browser``, ``install``; pyproject.toml registers
them): ``pytest -m unit`` runs the fast unit tests alone, CI runs every kind."""
_KIND_OF = {name: kind for kind, names in KINDS.items() for name in names}


def file_kind(path: Path) -> str:
    return _KIND_OF.get(Path(path).name, "unit")


def pytest_ignore_collect(collection_path, config):
    """``-m unit`` does not even import the files that hold no unit test."""
    if (config.getoption("markexpr", "") == "unit" and collection_path.suffix == ".py"
            and collection_path.name.startswith("test_") and file_kind(collection_path) != "unit"):
        return True
    return None


def pytest_collection_modifyitems(config, items):
    for item in items:
        kind = file_kind(item.path)
        if kind == "unit" and item.get_closest_marker("slow"):
            kind = "slow"
        item.add_marker(kind)


CASE_SECONDS = 10.0
"""Wall-clock bound of one fuzz case: a hang detector, not a speed test."""
HANG_SECONDS = 30.0
"""A case still running after this long is interrupted (SIGALRM) and fails as a hang."""


class FuzzCounter:
    """Counts the fuzz cases run (hypothesis examples, incl. explicit ones and shrinking
    replays) and bounds each in time. Fuzz tests take the session fixture ``fuzz`` and run
    each case body in ``with fuzz.case():``. ``failures`` counts failed fuzz tests (one
    failing test = hypothesis found at least one bad case)."""

    def __init__(self) -> None:
        self.cases = 0
        self.failures = 0
        self.slowest = 0.0

    @contextlib.contextmanager
    def case(self, bound: float = CASE_SECONDS):
        self.cases += 1
        alarm = threading.current_thread() is threading.main_thread()
        if alarm:
            def hang(signum, frame):
                raise TimeoutError(f"fuzz case still running after {HANG_SECONDS:g} s: a hang")
            previous = signal.signal(signal.SIGALRM, hang)
            signal.setitimer(signal.ITIMER_REAL, HANG_SECONDS)
        start = time.perf_counter()
        try:
            yield
        finally:
            if alarm:
                signal.setitimer(signal.ITIMER_REAL, 0.0)
                signal.signal(signal.SIGALRM, previous)
        elapsed = time.perf_counter() - start
        self.slowest = max(self.slowest, elapsed)
        assert elapsed < bound, f"fuzz case took {elapsed:.1f} s (bound {bound:g} s)"


_FUZZ = FuzzCounter()


@pytest.fixture(scope="session")
def fuzz() -> FuzzCounter:
    return _FUZZ


@pytest.hookimpl(hookwrapper=True)
def pytest_runtest_makereport(item, call):
    outcome = yield
    report = outcome.get_result()
    if report.when == "call" and report.failed and "fuzz" in getattr(item, "fixturenames", ()):
        _FUZZ.failures += 1


def pytest_sessionfinish(session, exitstatus):
    """With WORKBENCH_FUZZ_COUNT=<file>: write {"fuzz_cases": N, "fuzz_failures": F}."""
    target = os.environ.get("WORKBENCH_FUZZ_COUNT")
    if target:
        Path(target).write_text(json.dumps({"fuzz_cases": _FUZZ.cases,
                                            "fuzz_failures": _FUZZ.failures,
                                            "fuzz_slowest_case_s": round(_FUZZ.slowest, 3)}))


# -- in-process GUI sessions (test_gui.py, test_fuzz_gui.py) ----------------------------------
_session_count = iter(range(100_000))


@pytest.fixture(scope="module")
def server():
    """A real viser server on 127.0.0.1 (free port); sessions put their elements on it."""
    import viser
    srv = viser.ViserServer(host="127.0.0.1", port=0, verbose=False)
    yield srv
    srv.stop()


def make_session(server, model: str = "birotor_appendage", *, duration: float | None = None,
                 debounce_s: float = 0.005, **kw):
    """A browser-less Session on ``server`` with its first run done."""
    from workbench.apps.gui.session import Session
    from workbench.apps.gui.settings import Settings
    from workbench.apps.gui.settings.vehicle import default_scenario

    n = next(_session_count)
    settings = kw.pop("settings", None)
    if settings is None:
        scn = default_scenario(model)
        if duration is not None:
            scn["duration"] = duration
        settings = Settings(scenario=scn)
    s = Session(gui=server.gui, scene=server.scene, settings=settings, prefix=f"/t{n}",
                name=f"test{n}", debounce_s=debounce_s, **kw)
    s.request_run()
    assert s.wait_idle(60), "the first run did not finish"
    return s
