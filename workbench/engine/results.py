"""Results in files: a run's JSON back into a :class:`~workbench.engine.Result`, and the
session document the browser exports and imports (settings plus the last good results).

Writing one result is the engine's (:meth:`Result.to_dict`, :meth:`Result.to_json`);
reading it back, checked for what its readers use (one length for ``t``, states and
inputs; metric and summary fields; the bound excesses), is here, as is the document
format around it, so that the CLI and the GUI read the same files the same way.

A session document (``format`` :data:`EXPORT_FORMAT`) is a JSON object with
``scenario`` (what ``workbench run`` reads), ``view``, ``planner`` and ``study`` (the
browser's own options), and optionally ``result`` and ``compare_result``
(``Result.to_dict()`` each) and ``study_result`` (the browser's last design study).
``workbench run`` accepts it unchanged: its ``scenario`` key holds the scenario.
"""

from __future__ import annotations

import copy
import json
import math
from pathlib import Path
from typing import Any, Mapping

import numpy as np

import models
from controllers import SimResult
from models import ConfigError
from models.errors import reject_unknown

from . import closed_loop as engine
from .scenario import Scenario

EXPORT_FORMAT = "appendage-workbench/session-1"
"""``format`` of a session document; any ``appendage-workbench/…`` is read."""
DOCUMENT_KEYS = ("format", "scenario", "view", "planner", "study", "result", "compare_result",
                 "study_result")
"""Top-level keys of a session document (``study``: the browser's design-study options;
``study_result``: its last design study, checked by ``workbench.apps.gui.settings``)."""
MAX_DOCUMENT_BYTES = 1 << 20
"""Largest document read from a browser (1 MiB; an export of a 60 s run is ≈ 0.3 MiB)."""
MAX_NAME_CHARS = 200
"""A document's file name is shown in messages only, cut to this length."""
DOCUMENT_SUFFIXES = (".json", ".toml")

METRIC_KEYS = ("overshoot_pct", "settling_time", "steady_state_error_pct")
"""Per-state metrics every result carries (numbers or null)."""
SUMMARY_KEYS = ("cost_integral", "thrust_effort")
"""Summary entries every result carries (numbers or null)."""


# -- one result ----------------------------------------------------------------------------
def is_result(data: Any) -> bool:
    """Whether ``data`` looks like a ``Result.to_dict()`` (not a session document)."""
    return isinstance(data, Mapping) and "t" in data and "states" in data


def result_from_dict(data: Mapping[str, Any]) -> engine.Result:
    """An engine result back from its ``to_dict()`` JSON (NaN where it holds null).

    Results written before bound excesses were recorded get them recomputed from their
    trajectories (:func:`workbench.engine.violations`).

    Raises
    ------
    ConfigError
        Field ``result`` (or ``result.<table>.<entry>``) if the data is not a result of
        this workbench.
    """
    try:
        scn = Scenario.from_dict(copy.deepcopy(data["scenario"]))
        model = models.get(data["model"], data.get("preset", scn.preset), **scn.params)
        t, x, u = _trajectories(data, model)
        check_shape(model, t, x, u, data["metrics"], data["summary"])
        solver = dict(data.get("solver", {}))
        sim = SimResult(t, x, u, data.get("status", "ok"), data.get("reason", ""), solver)
        x_ref = np.array([data["reference"][n] for n in model.state_names], float)
        u_e = np.array([data["trim"][n] for n in model.input_names], float)
        Q = np.diag(_column(data["weights"]["Q"]))
        R = np.diag(_column(data["weights"]["R"]))
        gain = None if data.get("gain") is None else np.array(data["gain"], float)
        excess = _violations(data.get("violations"), model, scn, x, u)
        n = len(t)
        sim.measurement = _by_name(data, "measurement", model.state_names, n, partial=True)
        sim.estimate = _by_name(data, "estimate", model.state_names, n)
        r_t = _by_name(data, "reference_trajectory", model.state_names, n, partial=True)
        if r_t is not None:
            r_t = np.where(np.isnan(r_t), x_ref, r_t)
        wrench = _by_name(data, "disturbance_inputs", model.disturbance_axes, n)
        events = data.get("disturbances", [])
        if not isinstance(events, list) or not all(isinstance(e, Mapping) for e in events):
            raise ConfigError("result.disturbances", "must be a list of event tables")
        return engine.Result(scn, model, sim, x_ref, u_e, Q, R, gain, dict(data["metrics"]),
                             dict(data["summary"]), float(data.get("wall_time_s", 0.0)),
                             solver=solver, violations=excess, reference_trajectory=r_t,
                             disturbance_inputs=wrench,
                             disturbances=[dict(e) for e in events],
                             plant_params=dict(data["params"]) if scn.plant_params else None)
    except ConfigError:
        raise
    except (KeyError, TypeError, ValueError, IndexError) as exc:
        raise ConfigError("result", f"not a workbench result: {type(exc).__name__}: {exc}"
                          ) from None


def _column(values: Any) -> np.ndarray:
    """A JSON list (null for a non-finite sample) as a float array."""
    return np.array([np.nan if v is None else v for v in values], float)


def _by_name(data: Mapping[str, Any], key: str, names: tuple[str, ...], length: int, *,
             partial: bool = False) -> np.ndarray | None:
    """A result's table of series by name (``estimate``, ``disturbance_inputs``, …) as an
    array (length, len(names)), NaN for a name a ``partial`` table leaves out; None when the
    result has no such table.

    Raises
    ------
    ConfigError
        ``result.<key>`` (not a table, an unknown name, a missing one), ``result.<key>.<name>``
        (a series of another length than t).
    """
    table = data.get(key)
    if table is None:
        return None
    if not isinstance(table, Mapping):
        raise ConfigError(f"result.{key}", "must be a table of series by name")
    reject_unknown(table, names, f"result.{key}.", what="name")
    out = np.full((length, len(names)), np.nan)
    for j, name in enumerate(names):
        if name not in table:
            if partial:
                continue
            raise ConfigError(f"result.{key}", f"has no series {name}")
        column = _column(table[name])
        if column.shape != (length,):
            raise ConfigError(f"result.{key}.{name}", f"{column.size} samples for "
                              f"{length} times")
        out[:, j] = column
    return out


def _trajectories(data: Mapping[str, Any], model: models.Model
                  ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(t (m,), x (m, n), u (m, k)) of a result's JSON, in the model's order."""
    t = _column(data["t"])
    x = np.column_stack([_column(data["states"][n]) for n in model.state_names])
    u = np.column_stack([_column(data["inputs"][n]) for n in model.input_names])
    return t, x, u


def check_shape(model: models.Model, t: np.ndarray, x: np.ndarray, u: np.ndarray,
                metrics: Any, summary: Any) -> None:
    """What readers of a result use is there: t (m,), x (m, n), u (m, k) of one length
    m ≥ 1; per state the :data:`METRIC_KEYS`, and the :data:`SUMMARY_KEYS`, numbers or null.

    Raises
    ------
    ConfigError
        ``result`` for the lengths, ``result.metrics.<state>`` / ``result.summary.<key>``.
    """
    if t.ndim != 1 or len(t) < 1 or x.shape[0] != len(t) or u.shape[0] != len(t):
        raise ConfigError("result", f"t has {t.size} samples, states {x.shape[0]}, inputs "
                          f"{u.shape[0]}: they must be of one length ≥ 1")
    if not isinstance(metrics, Mapping) or not isinstance(summary, Mapping):
        raise ConfigError("result", "metrics and summary must be tables")
    for name in model.state_names:
        entry = metrics.get(name)
        if not isinstance(entry, Mapping) or any(
                k not in entry or not _number_or_none(entry[k]) for k in METRIC_KEYS):
            raise ConfigError(f"result.metrics.{name}",
                              f"needs {', '.join(METRIC_KEYS)} as numbers or null")
    for key in SUMMARY_KEYS:
        if not _number_or_none(summary.get(key, "missing")):
            raise ConfigError(f"result.summary.{key}", "must be a number or null")


def _violations(data: Any, model: models.Model, scn: Scenario, x: np.ndarray, u: np.ndarray
                ) -> dict[str, float]:
    """The result's bound excesses (SI, ≥ 0, by state/input name), or recomputed."""
    if data is None:
        return engine.violations(model, x, u, *engine.operating_bounds(model, scn))
    names = (*model.state_names, *model.input_names)
    if not isinstance(data, Mapping):
        raise ConfigError("result.violations", "must be a table of state/input names")
    reject_unknown(data, names, "result.violations.", what="state or input")
    out = {}
    for name, value in data.items():
        if not _number_or_none(value) or (value is not None and not value >= 0):
            raise ConfigError(f"result.violations.{name}", f"must be a number ≥ 0, got "
                              f"{value!r}"[:200])
        out[name] = math.nan if value is None else float(value)
    return out


def _number_or_none(v: Any) -> bool:
    return v is None or (isinstance(v, (int, float)) and not isinstance(v, bool))


def load_result(path: str | Path) -> engine.Result:
    """A result from a ``workbench run --json`` file (or the ``result`` of a session
    document).

    Raises
    ------
    ConfigError
        ``result``: no such file, too large, not JSON, not a result.
    """
    p = Path(path)
    if not p.is_file():
        raise ConfigError("result", f"no such file: {p}")
    if p.stat().st_size > 64 * MAX_DOCUMENT_BYTES:
        raise ConfigError("result", f"{p} is larger than {64 * MAX_DOCUMENT_BYTES} bytes")
    try:
        data = json.loads(p.read_text(encoding="utf-8"))
    except (RecursionError, ValueError) as exc:  # JSONDecodeError, UnicodeDecodeError
        raise ConfigError("result", f"{p} is not JSON: {type(exc).__name__}") from None
    if isinstance(data, Mapping) and not is_result(data) and isinstance(data.get("result"),
                                                                          Mapping):
        data = data["result"]
    if not isinstance(data, Mapping):
        raise ConfigError("result", f"{p} is not a workbench result")
    return result_from_dict(data)


def save_result(result: engine.Result, path: str | Path) -> Path:
    """Write ``result`` as JSON (non-finite samples as null; :func:`load_result` reads it)."""
    p = Path(path)
    p.write_text(dumps(json_ready(result)))
    return p


def json_ready(result: engine.Result) -> dict[str, Any]:
    """``result.to_dict()`` with every NaN/±inf as None (JSON has neither)."""
    return _finite(result.to_dict())


# -- the session document ------------------------------------------------------------------
def export_document(settings: Mapping[str, Any], result: engine.Result | None = None,
                    partner: engine.Result | None = None) -> dict[str, Any]:
    """The session document of ``settings`` (a browser's ``scenario``, ``view`` and
    ``planner``) and its last good results."""
    out: dict[str, Any] = {"format": EXPORT_FORMAT, **copy.deepcopy(dict(settings))}
    if result is not None:
        out["result"] = json_ready(result)
    if partner is not None:
        out["compare_result"] = json_ready(partner)
    return out


def dumps(document: Mapping[str, Any]) -> str:
    """A document as JSON. Results carry null for non-finite samples; a scenario limit of
    ±inf is written as ±Infinity, which ``workbench run`` reads."""
    return json.dumps(document, indent=1, default=_json_default)


def check_header(data: Mapping[str, Any]) -> None:
    """A session document's top-level keys and ``format``.

    Raises
    ------
    ConfigError
        Naming an unknown top-level key, or ``format`` if it is not a workbench export.
    """
    reject_unknown(data, DOCUMENT_KEYS, "")
    fmt = data.get("format", EXPORT_FORMAT)
    if not (isinstance(fmt, str) and fmt.startswith("appendage-workbench/")):
        raise ConfigError("format", f"{fmt!r} is not a workbench export "
                          f"(expected {EXPORT_FORMAT!r})")


def results_of(data: Any) -> tuple[engine.Result | None, engine.Result | None]:
    """(result, comparison result) a document carries: a session document's ``result``
    and ``compare_result``, a bare result JSON itself, else (None, None).

    Raises
    ------
    ConfigError
        Field ``result`` if a result in it is malformed.
    """
    if not isinstance(data, Mapping):
        return None, None
    if is_result(data):
        return result_from_dict(data), None
    result = partner = None
    if isinstance(data.get("result"), Mapping):
        result = result_from_dict(data["result"])
        if isinstance(data.get("compare_result"), Mapping):
            partner = result_from_dict(data["compare_result"])
    return result, partner


def decode(name: Any, content: Any) -> tuple[str, str]:
    """(file name, text) of a document a browser sent, checked before anything parses it.

    The name is only shown and tells JSON from TOML (it is never a path); the content must
    be at most :data:`MAX_DOCUMENT_BYTES` of UTF-8 text, and JSON must parse.

    Raises
    ------
    ConfigError
        Field ``file``: too large, not UTF-8 text, not valid JSON, nested too deeply.
    """
    shown = str(name or "settings.json").replace("\\", "/").rsplit("/", 1)[-1]
    shown = "".join(c for c in shown if c.isprintable())[:MAX_NAME_CHARS] or "settings.json"
    if not shown.lower().endswith(DOCUMENT_SUFFIXES):
        raise ConfigError("file", f"{shown!r}: import takes a .json (exported settings or "
                          "result) or .toml (scenario) file")
    if not isinstance(content, (bytes, bytearray)):
        raise ConfigError("file", f"{shown}: no file content received")
    if len(content) > MAX_DOCUMENT_BYTES:
        raise ConfigError("file", f"{shown} is {len(content) / 2**20:.1f} MiB; at most "
                          f"{MAX_DOCUMENT_BYTES / 2**20:g} MiB can be imported")
    try:
        text = bytes(content).decode("utf-8")
    except UnicodeDecodeError as exc:
        raise ConfigError("file", f"{shown} is not UTF-8 text (byte {exc.start}): import "
                          "takes an exported JSON or a scenario TOML file") from None
    if "\x00" in text:
        raise ConfigError("file", f"{shown} contains NUL bytes: not a text file")
    if shown.lower().endswith(".json"):
        try:
            json.loads(text)
        except RecursionError:
            raise ConfigError("file", f"{shown} is not valid JSON: nested too deeply") from None
        except ValueError as exc:  # JSONDecodeError, a 5000-digit integer
            raise ConfigError("file", f"{shown} is not valid JSON: {exc}") from None
    return shown, text


def parse(text: str, *, filename: str = "settings.json") -> Any:
    """The plain data of a document's text: a scenario TOML (``.toml``, checked by
    :class:`Scenario`) as its scenario keys, else the JSON as it is.

    Raises
    ------
    ConfigError
        ``file`` if the JSON does not parse; the scenario's field for a bad TOML.
    """
    if filename.lower().endswith(".toml"):
        return Scenario.from_text(text, source=filename).to_dict()
    try:
        return json.loads(text)
    except json.JSONDecodeError as exc:
        raise ConfigError("file", f"{filename} is not valid JSON: {exc}") from None
    except (RecursionError, ValueError) as exc:  # nesting / digits beyond limits
        raise ConfigError("file", f"{filename} is not a workbench file: "
                          f"{type(exc).__name__}") from None


# -- JSON details --------------------------------------------------------------------------
def _json_default(value: Any) -> Any:
    if isinstance(value, (np.floating, np.integer)):
        return value.item()
    if isinstance(value, np.ndarray):
        return value.tolist()
    raise TypeError(f"{type(value).__name__} is not JSON serialisable")


def _finite(value: Any) -> Any:
    """NaN/inf → None, recursively."""
    if isinstance(value, float) and not math.isfinite(value):
        return None
    if isinstance(value, dict):
        return {k: _finite(v) for k, v in value.items()}
    if isinstance(value, list):
        return [_finite(v) for v in value]
    return value
