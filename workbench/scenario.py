"""Scenarios: what to fly, read from TOML/JSON and checked field by field.

A scenario file (TOML; JSON with the same keys is accepted too)::

    model = "birotor_appendage"     # birotor | birotor_appendage | quadrotor | quadrotor_appendage
    preset = "thesis"               # thesis | consistent
    controller = "lqr"              # lqr | clqr | mpc | ampc | ampc_ltv
    duration = 20.0                 # s
    plant = "nonlinear"             # nonlinear | linear
    sample_time = 0.05              # s; LQR default: continuous law (thesis); MPC: 0.05

    [weights]                       # diagonals in state / input order
    Q = [1, 1, 1, 0, 1, 1, 1, 0]
    R = [1, 1, 0.01]

    [initial]                       # by state name; angles in degrees (rates in deg/s)
    theta1 = 5

    [reference]                     # set point by state name; others track hover
    x = 1

    [limits]                        # tau_max, tau_rate_max (N·m, N·m/s), F1 = [lo, hi], F1_max, …
    tau_max = 5

    [params]                        # model parameter overrides, e.g. joint_stop = true
"""

from __future__ import annotations

import json
import math
import tomllib
from dataclasses import dataclass, field, fields
from pathlib import Path
from typing import Any

import models
from models import ConfigError

CONTROLLERS = ("lqr", "clqr", "mpc", "ampc", "ampc_ltv")
PLANTS = ("nonlinear", "linear")
MAX_DURATION = 3600.0
MAX_FILE_BYTES = 1_000_000
MIN_OUTPUT_DT = 1e-3

_TOP_KEYS = ("name", "description", "model", "preset", "controller", "duration", "plant",
             "sample_time", "output_dt", "weights", "initial", "reference", "limits", "params",
             "mpc", "lqr")
_WEIGHT_KEYS = ("Q", "R", "scaling", "bryson")
_LQR_KEYS = ("design",)
_MPC_KEYS = ("Np", "Nc", "input_rate_weights", "soft", "slack_weight", "terminal", "scale")


@dataclass
class Scenario:
    """One closed-loop run, as the user wrote it (degrees where files use degrees)."""

    model: str = "birotor_appendage"
    preset: str = "thesis"
    controller: str = "lqr"
    duration: float = 10.0
    plant: str = "nonlinear"
    sample_time: float | None = None
    output_dt: float = 0.01
    weights: dict[str, Any] = field(default_factory=dict)
    initial: dict[str, float] = field(default_factory=dict)
    reference: dict[str, float] = field(default_factory=dict)
    limits: dict[str, Any] = field(default_factory=dict)
    params: dict[str, Any] = field(default_factory=dict)
    mpc: dict[str, Any] = field(default_factory=dict)
    lqr: dict[str, Any] = field(default_factory=dict)
    name: str = ""
    description: str = ""

    # -- reading -------------------------------------------------------------------------
    @classmethod
    def from_file(cls, path: str | Path) -> "Scenario":
        """Read a TOML (or ``.json``) scenario file; errors name the field at fault."""
        path = Path(path)
        if not path.is_file():
            raise ConfigError("scenario", f"no such file: {path}")
        if path.stat().st_size > MAX_FILE_BYTES:
            raise ConfigError("scenario", f"{path} is larger than {MAX_FILE_BYTES} bytes")
        text = path.read_text(encoding="utf-8")
        return cls.from_text(text, json_format=path.suffix.lower() == ".json", source=str(path))

    @classmethod
    def from_text(cls, text: str, *, json_format: bool = False, source: str = "scenario"
                  ) -> "Scenario":
        try:
            data = json.loads(text) if json_format else tomllib.loads(text)
        except (json.JSONDecodeError, tomllib.TOMLDecodeError) as exc:
            kind = "JSON" if json_format else "TOML"
            raise ConfigError("scenario", f"{source} is not valid {kind}: {exc}") from None
        if json_format and isinstance(data, dict) and isinstance(data.get("scenario"), dict):
            data = data["scenario"]  # an exported result or settings file carries its scenario
        return cls.from_dict(data)

    @classmethod
    def from_dict(cls, data: Any) -> "Scenario":
        """Build and validate a scenario from plain data."""
        if not isinstance(data, dict):
            raise ConfigError("scenario", "must be a table of settings")
        _reject_unknown(data, _TOP_KEYS, "")
        kwargs = {k: data[k] for k in data}
        for table in ("weights", "initial", "reference", "limits", "params", "mpc", "lqr"):
            if table in kwargs and not isinstance(kwargs[table], dict):
                raise ConfigError(table, "must be a table")
            kwargs[table] = dict(kwargs.get(table, {}))
        scn = cls(**kwargs)
        scn.validate()
        return scn

    # -- checking ------------------------------------------------------------------------
    def validate(self) -> None:
        """Raise ConfigError on the first bad field; leaves the scenario unchanged."""
        _choice("model", self.model, models.NAMES)
        _choice("preset", self.preset, models.PRESETS)
        _choice("controller", self.controller, CONTROLLERS)
        _choice("plant", self.plant, PLANTS)
        self.duration = _number("duration", self.duration, low=0.0, high=MAX_DURATION,
                                low_open=True)
        self.output_dt = _number("output_dt", self.output_dt, low=MIN_OUTPUT_DT, high=1.0)
        if self.sample_time is not None:
            self.sample_time = _number("sample_time", self.sample_time, low=0.0, high=10.0)
            if self.sample_time == 0:
                self.sample_time = None  # 0 means a continuous law
        if self.controller in ("mpc", "ampc", "ampc_ltv") and self.sample_time is None:
            self.sample_time = models.TS
        if self.sample_time is not None and self.sample_time < self.output_dt:
            raise ConfigError("output_dt", f"must not exceed sample_time = {self.sample_time} s")
        for key in ("name", "description"):
            if not isinstance(getattr(self, key), str):
                raise ConfigError(key, "must be a string")
        _reject_unknown(self.weights, _WEIGHT_KEYS, "weights.")
        _reject_unknown(self.mpc, _MPC_KEYS, "mpc.")
        _reject_unknown(self.lqr, _LQR_KEYS, "lqr.")
        if "design" in self.lqr:
            _choice("lqr.design", self.lqr["design"], ("continuous", "discrete"))
            if self.lqr["design"] == "discrete" and self.sample_time is None:
                raise ConfigError("lqr.design", "a discrete LQR needs sample_time > 0")
        if "scaling" in self.weights:
            _choice("weights.scaling", self.weights["scaling"], ("none", "spans"))
        if "bryson" in self.weights and not isinstance(self.weights["bryson"], bool):
            raise ConfigError("weights.bryson", "must be true or false")
        spec = models.SPECS[self.model]
        for table in ("initial", "reference"):
            for name, value in getattr(self, table).items():
                if name not in spec.state_names:
                    raise ConfigError(f"{table}.{name}", f"unknown state for {self.model}; "
                                      f"states are {', '.join(spec.state_names)}")
                getattr(self, table)[name] = _number(f"{table}.{name}", value,
                                                     low=-1e6, high=1e6)
        # Model parameters are checked by models.get, which names the field.
        models.get(self.model, self.preset, **self.params)

    # -- writing -------------------------------------------------------------------------
    def to_dict(self) -> dict[str, Any]:
        """Plain data that :meth:`from_dict` turns back into the same scenario."""
        out: dict[str, Any] = {}
        for f in fields(self):
            value = getattr(self, f.name)
            if value in (None, "", {}) and f.name not in ("model",):
                continue
            out[f.name] = value
        return out

    def to_toml(self) -> str:
        """The scenario as a TOML file ``workbench run`` accepts unchanged."""
        data = self.to_dict()
        lines = []
        tables = {k: v for k, v in data.items() if isinstance(v, dict)}
        for key, value in data.items():
            if key not in tables:
                lines.append(f"{key} = {_toml_value(value)}")
        for key, table in tables.items():
            lines.append(f"\n[{key}]")
            lines.extend(f"{k} = {_toml_value(v)}" for k, v in table.items())
        return "\n".join(lines) + "\n"


def _toml_value(value: Any) -> str:
    if isinstance(value, bool):
        return "true" if value else "false"
    if isinstance(value, (int, float)):
        if isinstance(value, float) and math.isinf(value):
            return "inf" if value > 0 else "-inf"
        return repr(value)
    if isinstance(value, str):
        return json.dumps(value, ensure_ascii=False)
    if isinstance(value, (list, tuple)):
        return "[" + ", ".join(_toml_value(v) for v in value) + "]"
    raise TypeError(f"cannot write {value!r} to TOML")


def _reject_unknown(data: dict, allowed: tuple[str, ...], prefix: str) -> None:
    for key in data:
        if key not in allowed:
            raise ConfigError(f"{prefix}{key}", f"unknown key; allowed: {', '.join(allowed)}")


def _choice(field_name: str, value: Any, allowed: tuple[str, ...]) -> None:
    if value not in allowed:
        raise ConfigError(field_name, f"{value!r} is not one of {', '.join(allowed)}")


def _number(field_name: str, value: Any, *, low: float, high: float,
            low_open: bool = False) -> float:
    if isinstance(value, bool) or not isinstance(value, (int, float)):
        raise ConfigError(field_name, f"must be a number, got {value!r}")
    value = float(value)
    if not math.isfinite(value):
        raise ConfigError(field_name, f"must be finite, got {value}")
    if value < low or (low_open and value == low) or value > high:
        bracket = "(" if low_open else "["
        raise ConfigError(field_name, f"{value:g} is outside the allowed range "
                          f"{bracket}{low:g}, {high:g}]")
    return value
