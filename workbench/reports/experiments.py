"""Thesis experiments as data: reading ``static/experiments/*.toml`` and running them.

An experiment is one of three kinds:

``matrices``
    computed matrices (discrete models, LQR gains) against the printed ones, entry by entry,
    to the printed number of decimals;
``table``
    rows × vehicles × columns of metrics, each with the thesis value, a tolerance and,
    where the thesis differs for a known reason, a note;
``figure``
    named cases plotted together, with summary columns and checks of the thesis' claims. A
    case with ``partner_of = "<key>"`` flies the conventional partner of an earlier case
    (:func:`~workbench.engine.scenario.partner_of`: the vehicle without the appendage in the
    same world, as a design study's partner), its own ``scenario`` on top.

Every kind may list ``presets``: the runs are repeated under each, the first one is
compared with the thesis, the others are reported beside it. ``checks`` compare two
values (or a value and a constant) and say whether the thesis' claim holds.
"""

from __future__ import annotations

import copy
import math
import tomllib
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Callable

import static
from models import ConfigError
from models.errors import did_you_mean

from ..engine.closed_loop import Result, run
from ..engine.scenario import Scenario, partner_of

EXPERIMENT_DIR = static.folder("experiments")
"""Folder of the experiment files, found through the installed package."""


@dataclass
class Experiment:
    """One experiment file, parsed."""

    id: str
    title: str
    kind: str
    data: dict[str, Any]
    path: Path

    @property
    def presets(self) -> list[str]:
        return list(self.data.get("presets", ["thesis"]))


def list_experiments(directory: Path | None = None) -> list[Experiment]:
    """All experiments, in file-name order (the thesis' order).

    Raises
    ------
    ConfigError
        ``experiments`` when there are none (the installation lacks its data), or the field
        of a malformed file.
    """
    directory = EXPERIMENT_DIR if directory is None else directory
    out = []
    paths = sorted(directory.glob("*.toml"))
    if not paths:
        raise ConfigError("experiments", f"no experiment files in {directory}: this "
                          "installation lacks its data (static/experiments); reinstall "
                          "appendage-workbench")
    for path in paths:
        data = tomllib.loads(path.read_text(encoding="utf-8"))
        for key in ("id", "title", "kind"):
            if key not in data:
                raise ConfigError(f"{path.name}.{key}", "missing")
        if data["kind"] not in ("matrices", "table", "figure", "planner"):
            raise ConfigError(f"{path.name}.kind", "must be matrices, table, figure or planner")
        out.append(Experiment(data["id"], data["title"], data["kind"], data, path))
    return out


def get_experiment(exp_id: str) -> Experiment:
    for exp in list_experiments():
        if exp.id == exp_id:
            return exp
    ids = ", ".join(e.id for e in list_experiments())
    raise ConfigError("experiment", f"unknown experiment {exp_id!r}; known: {ids}")


def deep_merge(base: dict, over: dict) -> dict:
    """``over`` on top of ``base``; tables merge, everything else replaces."""
    out = copy.deepcopy(base)
    for k, v in over.items():
        if isinstance(v, dict) and isinstance(out.get(k), dict):
            out[k] = deep_merge(out[k], v)
        else:
            out[k] = copy.deepcopy(v)
    return out


def lookup(result: Result, path: str) -> float | None:
    """A number from a result by dotted path: ``metrics.x.settling_time``, ``summary.cost_mean``,
    ``solver.step_ms_median``, ``violations.theta2``."""
    node: Any = {"metrics": result.metrics, "summary": result.summary, "solver": result.solver,
                 "violations": result.violations}
    for part in path.split("."):
        if not isinstance(node, dict) or part not in node:
            raise ConfigError("metric", f"no value at {path!r}")
        node = node[part]
    return None if node is None else float(node)


def runs(exp: Experiment) -> list[dict]:
    """Every run of a table or figure experiment, in report order.

    Each item has ``row`` (row or case label), ``vehicle`` (vehicle key or case key),
    ``vehicle_label``, ``axis`` (for ``expand_axes`` tables, else None), index fields, and
    ``scenario``: a plain scenario dict (no preset: the experiment's presets apply) that
    :meth:`Scenario.from_dict` accepts — what the GUI loads as a teaching preset.
    """
    d = exp.data
    base = d.get("base", {})
    runs = []
    if exp.kind == "table":
        axes = d.get("expand_axes")
        for ri, row in enumerate(d["rows"]):
            for veh in d["vehicles"]:
                scn = deep_merge(deep_merge(base, {"model": veh["model"]}), veh.get("scenario", {}))
                scn = deep_merge(scn, row.get("all", {}))
                scn = deep_merge(scn, row.get(veh["key"], {}))
                for ai, axis in enumerate(axes or [None]):
                    s = scn if axis is None else deep_merge(scn, {"reference": {axis: 1.0}})
                    runs.append({"row": row["label"], "row_index": ri, "axis": axis,
                                 "axis_index": ai, "vehicle": veh["key"],
                                 "vehicle_label": veh.get("label", veh["key"]), "scenario": s})
    else:
        by_key: dict[str, dict] = {}
        for ci, case in enumerate(d["cases"]):
            scn = deep_merge(base, case.get("scenario", {}))
            if "partner_of" in case:
                scn = deep_merge(_partner(exp, ci, case["partner_of"], by_key),
                                 case.get("scenario", {}))
            run_ = {"row": case["label"], "row_index": ci, "axis": None, "axis_index": 0,
                    "vehicle": case.get("key", case["label"]), "vehicle_label": case["label"],
                    "scenario": scn}
            by_key[run_["vehicle"]] = scn
            runs.append(run_)
    return runs


def _partner(exp: Experiment, index: int, key: Any, earlier: dict[str, dict]) -> dict:
    """The conventional partner's scenario of the earlier case ``key`` (without a preset:
    the experiment's presets apply)."""
    fld = f"{exp.id}.cases[{index}].partner_of"
    if key not in earlier:
        raise ConfigError(fld, f"{key!r} is not the key of an earlier case"
                          f"{did_you_mean(str(key), tuple(earlier))}; earlier: "
                          f"{', '.join(earlier) or 'none'}")
    try:
        scn = partner_of(earlier[key])
    except ConfigError as exc:
        raise ConfigError(fld, f"{exc.field}: {exc.message}") from None
    scn.pop("preset", None)
    return scn


@dataclass
class Runner:
    """Runs scenarios once each (several cells often share a run)."""

    progress: Callable[[str], None] | None = None
    cache: dict[str, Result] = field(default_factory=dict)

    def run(self, scenario: dict) -> Result:
        key = repr(sorted(_freeze(scenario)))
        if key not in self.cache:
            self.cache[key] = run(Scenario.from_dict(scenario))
            if self.progress and len(self.cache) % 10 == 0:
                self.progress(f"  … {len(self.cache)} runs")
        return self.cache[key]


def _freeze(d: Any) -> Any:
    if isinstance(d, dict):
        return tuple(sorted((k, _freeze(v)) for k, v in d.items()))
    if isinstance(d, list):
        return tuple(_freeze(v) for v in d)
    return d


def printed_tolerance(text: str) -> float:
    """Half a unit in the last printed digit of a number as printed ("−0.0002" → 5e-5)."""
    t = text.strip().replace("−", "-")
    if "e" in t.lower():
        mant, _, exp = t.lower().partition("e")
        decimals = len(mant.partition(".")[2])
        return 0.5 * 10 ** (int(exp) - decimals)
    decimals = len(t.partition(".")[2])
    return 0.5 * 10 ** (-decimals)


def parse_printed(text: str) -> float:
    return float(text.strip().replace("−", "-"))


def is_missing(value: Any) -> bool:
    return value is None or (isinstance(value, str) and value.strip() in ("", "—", "-"))


def fmt(v: float | None, digits: int = 4) -> str:
    if v is None or (isinstance(v, float) and not math.isfinite(v)):
        return "—"
    return f"{v:.{digits}g}" if abs(v) >= 1e-3 or v == 0 else f"{v:.3e}"
