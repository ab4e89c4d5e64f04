"""Regression suites: did this change move any result?

A suite is a folder of scenario files (``.toml``, ``.json``, or the GUI's exported session
files); the golden result of ``<name>.toml`` is ``<name>.golden.json`` beside it.
``workbench regress SUITE_DIR --update`` writes the goldens; without ``--update`` every case
runs (through :mod:`workbench.batch.jobs`, like a sweep) and is compared with its golden:

* the scenario must be the one the golden was written from (else the case file changed:
  the golden no longer says anything about it),
* ``status`` equal,
* every metric (``<state>.<metric>``), summary value (``summary.<key>``) and bound excess
  (``violations.<name>``) of the result JSON within tolerance:
  ``|now − golden| ≤ atol + rtol·|golden|``; None (e.g. never settled) only equals None;
  a quantity present on one side only has drifted.

Tolerances: rtol 1e-3 and atol 1e-6 unless the suite's optional ``regress.toml`` says
otherwise; ``--rtol`` / ``--atol`` on the command line replace the suite's; per-quantity
entries (shell patterns on the quantity name) apply on top::

    rtol = 1e-3
    atol = 1e-6
    [quantities]
    "*.settling_time" = { atol = 0.011 }     # settling times move in output samples
"""

from __future__ import annotations

import fnmatch
import json
import math
import os
import threading
import time
import tomllib
import xml.etree.ElementTree as ET
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Callable, Mapping

from models import ConfigError
from models.errors import reject_unknown

from . import jobs as batch
from ..engine.scenario import MAX_FILE_BYTES, Scenario

GOLDEN_SUFFIX = ".golden.json"
GOLDEN_FORMAT = "appendage-workbench/golden-1"
CONFIG_FILE = "regress.toml"
CASE_SUFFIXES = (".toml", ".json")
RTOL = 1e-3
ATOL = 1e-6
_CONFIG_KEYS = ("rtol", "atol", "quantities")
_GOLDEN_KEYS = ("status", "reason", "metrics", "summary", "violations", "scenario")


@dataclass(frozen=True)
class Tolerance:
    """``|now − golden| ≤ atol + rtol·|golden|``."""

    rtol: float = RTOL
    atol: float = ATOL

    def holds(self, golden: float, now: float) -> bool:
        return abs(now - golden) <= self.atol + self.rtol * abs(golden)

    def bound(self, golden: float) -> float:
        return self.atol + self.rtol * abs(golden)


@dataclass
class Tolerances:
    """The suite's tolerance, and per-quantity overrides by shell pattern (first match)."""

    default: Tolerance = field(default_factory=Tolerance)
    patterns: list[tuple[str, Tolerance]] = field(default_factory=list)

    def of(self, quantity: str) -> Tolerance:
        for pattern, tol in self.patterns:
            if fnmatch.fnmatchcase(quantity, pattern):
                return tol
        return self.default


@dataclass
class Case:
    """One scenario file of a suite."""

    name: str
    path: Path
    scenario: dict[str, Any]

    @property
    def golden_path(self) -> Path:
        return self.path.with_name(self.name + GOLDEN_SUFFIX)


@dataclass
class Drift:
    """One quantity that moved: its name, golden and current values, and the bound."""

    quantity: str
    golden: Any
    now: Any
    bound: float | None = None

    def describe(self) -> str:
        if self.quantity == "scenario":
            return "scenario: the case file changed since its golden was written (--update)"
        if self.bound is None:
            return f"{self.quantity}: {_show(self.golden)} → {_show(self.now)}"
        delta = abs(float(self.now) - float(self.golden))
        return (f"{self.quantity}: {_show(self.golden)} → {_show(self.now)} "
                f"(|Δ| {delta:.3g} > {self.bound:.3g})")


def _show(v: Any) -> str:
    if v is None:
        return "none"
    if isinstance(v, float):
        return f"{v:.6g}"
    return str(v) if not isinstance(v, str) else repr(v)


@dataclass
class CaseResult:
    case: Case
    status: str
    drifts: list[Drift]
    wall_time_s: float
    reason: str = ""

    @property
    def held(self) -> bool:
        return not self.drifts


@dataclass
class SuiteResult:
    folder: Path
    cases: list[CaseResult]
    updated: bool
    wall_time_s: float

    @property
    def drifted(self) -> list[CaseResult]:
        return [c for c in self.cases if not c.held]


# -- reading a suite -----------------------------------------------------------------------
def load_cases(folder: str | Path) -> list[Case]:
    """The suite's scenario files, by name.

    Raises
    ------
    ConfigError
        ``SUITE_DIR`` missing or without scenario files; a file's scenario refused
        (named by its path and field); two files with one name (``a.toml``, ``a.json``).
    """
    folder = Path(folder)
    if not folder.is_dir():
        raise ConfigError("SUITE_DIR", f"no such folder: {folder}")
    cases: dict[str, Case] = {}
    for path in sorted(folder.iterdir()):
        if (not path.is_file() or path.suffix.lower() not in CASE_SUFFIXES
                or path.name == CONFIG_FILE or path.name.endswith(GOLDEN_SUFFIX)):
            continue
        name = path.stem
        if name in cases:
            raise ConfigError(str(path), f"two cases named {name!r} ({cases[name].path.name} "
                              f"and {path.name}): their goldens would be one file")
        try:
            scn = Scenario.from_file(path)
        except ConfigError as exc:
            raise ConfigError(f"{path}: {exc.field}", exc.message) from None
        cases[name] = Case(name, path, scn.to_dict())
    if not cases:
        raise ConfigError("SUITE_DIR", f"{folder} holds no scenario files (.toml, .json)")
    return list(cases.values())


def load_tolerances(folder: str | Path, rtol: float | None = None,
                    atol: float | None = None) -> Tolerances:
    """The suite's tolerances: ``regress.toml`` if present, ``rtol`` / ``atol`` (the command
    line's) replacing its defaults."""
    path = Path(folder) / CONFIG_FILE
    data: dict[str, Any] = {}
    if path.is_file():
        try:
            data = tomllib.loads(path.read_text(encoding="utf-8"))
        except (ValueError, UnicodeDecodeError) as exc:
            raise ConfigError(str(path), f"not valid TOML: {exc}") from None
        reject_unknown(data, _CONFIG_KEYS, f"{path}: ")
    default = Tolerance(
        _tol("--rtol", rtol) if rtol is not None else _tol(f"{path}: rtol", data.get("rtol", RTOL)),
        _tol("--atol", atol) if atol is not None else _tol(f"{path}: atol", data.get("atol", ATOL)))
    patterns = []
    quantities = data.get("quantities", {})
    if not isinstance(quantities, dict):
        raise ConfigError(f"{path}: quantities", "must be a table of pattern = {rtol, atol}")
    for pattern, entry in quantities.items():
        fld = f"{path}: quantities.{pattern}"
        if not isinstance(entry, dict):
            raise ConfigError(fld, "must be a table such as { atol = 0.01 }")
        reject_unknown(entry, ("rtol", "atol"), f"{fld}.")
        patterns.append((pattern, Tolerance(_tol(f"{fld}.rtol", entry.get("rtol", default.rtol)),
                                            _tol(f"{fld}.atol", entry.get("atol", default.atol)))))
    return Tolerances(default, patterns)


def _tol(fld: str, value: Any) -> float:
    if isinstance(value, bool) or not isinstance(value, (int, float)) or not (
            math.isfinite(value) and value >= 0):
        raise ConfigError(fld, f"must be a finite number ≥ 0, got {value!r}")
    return float(value)


def load_golden(case: Case) -> dict[str, Any]:
    """A case's golden result.

    Raises
    ------
    ConfigError
        Naming the golden file: missing, not JSON, or not a golden of this format.
    """
    path = case.golden_path
    if not path.is_file():
        raise ConfigError(str(path), f"missing: the golden of {case.path.name}; write the "
                          "suite's goldens with `workbench regress SUITE_DIR --update`")
    if path.stat().st_size > 10 * MAX_FILE_BYTES:
        raise ConfigError(str(path), "too large for a golden result")
    try:
        data = json.loads(path.read_text(encoding="utf-8"))
    except (ValueError, UnicodeDecodeError) as exc:
        raise ConfigError(str(path), f"malformed: not valid JSON ({exc}); rewrite it with "
                          "--update") from None
    if not isinstance(data, dict) or data.get("format") != GOLDEN_FORMAT:
        raise ConfigError(str(path), f"malformed: not a golden result (expected \"format\": "
                          f"{GOLDEN_FORMAT!r}); rewrite it with --update")
    missing = [k for k in _GOLDEN_KEYS if k not in data]
    if missing:
        raise ConfigError(str(path), f"malformed: no {missing[0]!r}; rewrite it with --update")
    for key in ("metrics", "summary", "violations", "scenario"):
        if not isinstance(data[key], dict):
            raise ConfigError(str(path), f"malformed: {key!r} must be an object")
    if not all(isinstance(v, dict) for v in data["metrics"].values()):
        raise ConfigError(str(path), "malformed: 'metrics' must map states to objects")
    return data


# -- comparing -----------------------------------------------------------------------------
def quantities(result: Mapping[str, Any]) -> dict[str, Any]:
    """Every compared quantity of a result, by name: ``<state>.<metric>``,
    ``summary.<key>``, ``violations.<name>``."""
    return batch.flat_values(result, groups=("summary", "violations"))


def compare(golden: Mapping[str, Any], now: Mapping[str, Any], scenario: Mapping[str, Any],
            tolerances: Tolerances) -> list[Drift]:
    """The drifts of ``now`` from ``golden``: scenario, status, then every quantity in the
    golden's order (and any the golden lacks)."""
    drifts = []
    if json.dumps(golden["scenario"], sort_keys=True) != json.dumps(dict(scenario),
                                                                    sort_keys=True):
        drifts.append(Drift("scenario", None, None))
    if golden["status"] != now["status"]:
        drifts.append(Drift("status", golden["status"], now["status"]))
    g, n = quantities(golden), quantities(now)
    for name in list(g) + [k for k in n if k not in g]:
        a, b = g.get(name, _MISSING), n.get(name, _MISSING)
        if a is _MISSING or b is _MISSING:
            drifts.append(Drift(name, None if a is _MISSING else a,
                                "missing" if b is _MISSING else b))
        elif a is None or b is None:
            if not (a is None and b is None):
                drifts.append(Drift(name, a, b))
        elif isinstance(a, (int, float)) and isinstance(b, (int, float)):
            tol = tolerances.of(name)
            if not tol.holds(float(a), float(b)):
                drifts.append(Drift(name, a, b, tol.bound(float(a))))
        elif a != b:
            drifts.append(Drift(name, a, b))
    return drifts


_MISSING = object()


def golden_of(case: Case, result: Mapping[str, Any]) -> dict[str, Any]:
    """The golden file's content for a case's result."""
    return {"format": GOLDEN_FORMAT, "case": case.path.name, "scenario": case.scenario,
            **{k: result[k] for k in ("status", "reason", "metrics", "summary", "violations")}}


# -- running -------------------------------------------------------------------------------
def run_suite(folder: str | Path, *, update: bool = False, rtol: float | None = None,
              atol: float | None = None, pool: Any = None, processes: int | None = None,
              scheduler: str | None = None, cancel: threading.Event | None = None,
              progress: Callable[[batch.Progress], None] | None = None,
              log: Callable[[str], None] | None = None) -> SuiteResult:
    """Run every case of a suite; write the goldens (``update``) or compare with them.

    Every input (cases, ``regress.toml``, and without ``update`` every golden) is read
    before anything runs: ConfigError names the file at fault.
    """
    start = time.perf_counter()
    folder = Path(folder)
    cases = load_cases(folder)
    tolerances = load_tolerances(folder, rtol, atol)
    goldens = {} if update else {c.name: load_golden(c) for c in cases}
    own = pool is None
    pool = batch.executor(processes, scheduler) if own else pool
    if log:
        log(f"regress {folder}: {len(cases)} cases on {getattr(pool, 'describe', str)()}")
    by_name = {c.name: c for c in cases}
    results: dict[str, CaseResult] = {}
    try:
        done = 0
        for outcome in batch.run_jobs(batch.run_scenario, ((c.name, c.scenario) for c in cases),
                                      pool, cancel=cancel):
            case = by_name[outcome.key]
            now = outcome.value if outcome.error is None else {
                "status": "error", "reason": outcome.error, "metrics": {}, "summary": {},
                "violations": {}, "wall_time_s": 0.0}
            if update:
                _write_json(case.golden_path, golden_of(case, now))
                drifts: list[Drift] = []
            else:
                drifts = compare(goldens[case.name], now, case.scenario, tolerances)
            results[case.name] = CaseResult(case, now["status"], drifts,
                                            float(now.get("wall_time_s", 0.0)), now["reason"])
            done += 1
            if progress:
                progress(batch.Progress.measure(done, len(cases), start, done))
    except BaseException:
        if own:
            pool.stop_now()
            own = False
        raise
    finally:
        if own:
            pool.shutdown(wait=True)
    ordered = [results[c.name] for c in cases if c.name in results]
    return SuiteResult(folder, ordered, update, time.perf_counter() - start)


def _write_json(path: Path, data: Mapping[str, Any]) -> None:
    tmp = path.with_name(path.name + ".tmp")
    tmp.write_text(json.dumps(data, indent=1, allow_nan=False) + "\n", encoding="utf-8")
    os.replace(tmp, path)


# -- reporting -----------------------------------------------------------------------------
def table(result: SuiteResult) -> str:
    """The cases, their status and the first drifted quantity of each."""
    width = max([4] + [len(c.case.name) for c in result.cases]) + 2
    lines = [f"{'case':<{width}}{'status':<11}{'result':<9}first drift"]
    for c in result.cases:
        verdict = "written" if result.updated else ("held" if c.held else "DRIFT")
        first = c.drifts[0].describe() if c.drifts else ""
        more = f" (+{len(c.drifts) - 1} more)" if len(c.drifts) > 1 else ""
        lines.append(f"{c.case.name:<{width}}{c.status:<11}{verdict:<9}{first}{more}".rstrip())
    n = len(result.cases)
    if result.updated:
        lines.append(f"{n} goldens written in {result.folder}")
    else:
        drifted = result.drifted
        lines.append(f"{n} cases: {n - len(drifted)} held, {len(drifted)} drifted"
                     + (f" ({', '.join(c.case.name for c in drifted)})" if drifted else ""))
    return "\n".join(lines)


def junit_xml(result: SuiteResult) -> str:
    """JUnit XML: one testcase per scenario (a drift is a failure listing every drifted
    quantity), so CI systems show the suite natively."""
    name = f"regress.{result.folder.name}"
    failures = 0 if result.updated else len(result.drifted)
    suites = ET.Element("testsuites", name="workbench regress", tests=str(len(result.cases)),
                        failures=str(failures), errors="0",
                        time=f"{result.wall_time_s:.3f}")
    suite = ET.SubElement(suites, "testsuite", name=name, tests=str(len(result.cases)),
                          failures=str(failures), errors="0", skipped="0",
                          time=f"{result.wall_time_s:.3f}")
    for c in result.cases:
        tc = ET.SubElement(suite, "testcase", classname=name, name=c.case.name,
                           file=str(c.case.path), time=f"{c.wall_time_s:.3f}")
        if c.drifts and not result.updated:
            fail = ET.SubElement(tc, "failure", type="drift",
                                 message=c.drifts[0].describe())
            fail.text = "\n".join(d.describe() for d in c.drifts)
        if c.reason:
            ET.SubElement(tc, "system-out").text = f"status {c.status}: {c.reason}"
    ET.indent(suites)
    return '<?xml version="1.0" encoding="UTF-8"?>\n' + ET.tostring(suites, encoding="unicode") \
        + "\n"
