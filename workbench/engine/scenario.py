"""Scenarios: what to fly, read from TOML/JSON and checked field by field.

A scenario file (TOML; JSON with the same keys is accepted too)::

    model = "birotor_appendage"     # birotor | birotor_appendage | quadrotor | quadrotor_appendage
    preset = "thesis"               # thesis | consistent
    controller = "lqr"              # lqr | clqr | mpc | ampc | ampc_ltv | nmpc
    duration = 20.0                 # s
    plant = "nonlinear"             # nonlinear | linear
    sample_time = 0.05              # s; LQR default: continuous law (thesis); MPC: 0.05

    [weights]                       # diagonals in state / input order
    Q = [1, 1, 1, 0, 1, 1, 1, 0]
    R = [1, 1, 0.01]

    [initial]                       # by state name; angles in degrees (rates in deg/s)
    theta1 = 5

    [reference]                     # by state name; others track hover: a set point (a
    x = 1                           # step), a table {t = [...], value = [...]} (s; units as
                                    # [initial]) or trajectory = "figure8" | "file.csv"
                                    # (engine/references.py)

    [limits]                        # tau_max, tau_rate_max (N·m, N·m/s), F1 = [lo, hi], F1_max, …
    tau_max = 5

    [params]                        # model parameter overrides, e.g. joint_stop = true

    [lqr]                           # design = "continuous" | "discrete" (needs sample_time),
                                    # max_steps = 5000 (LSODA steps per output sample)

    [mpc]                           # Np, Nc (1 … MAX_HORIZON steps), input_rate_weights,
                                    # soft, slack_weight, terminal, weighting, scale,
                                    # max_iter, preview (the reference over the horizon)

    [[disturbances]]                # any number: kind, axis, start, duration, magnitude,
    kind = "gust"                   # correlation_time, seed (models/disturbances.py)
    axis = "x"
    start = 2.0
    duration = 0.5
    magnitude = 2.0

    [noise]                         # measurement noise std by state (units of [initial]),
    x = 0.01                        # seed; [estimator] kind, measured, process_noise
                                    # (engine/sensing.py)

    [plant_params]                  # the plant's parameters where they differ from the
    m = 0.85                        # model the controller is designed on (mismatch)

Every field is checked here, before anything runs: an unknown key (a typo) is an error
naming it (with the closest allowed key), a number outside its range names the range.
``duration`` is at most MAX_DURATION (one hour) and ``duration / output_dt`` at most
MAX_SAMPLES; horizons at most MAX_HORIZON steps (each OSQP step is also bounded by its
``max_iter``, controllers/mpc.py).
"""

from __future__ import annotations

import copy
import json
import math
import tomllib
from dataclasses import dataclass, field, fields
from pathlib import Path
from typing import Any, Mapping

import models
import static
from controllers.modes import MPC_MODES
from controllers.mpc import WEIGHTINGS
from controllers.tuning import THESIS_MPC, mpc_tuning
from models import ConfigError
from models.disturbances import parse_event
from models.errors import did_you_mean, reject_unknown, whole_number

from . import defaults, references, sensing

SCENARIO_DIR = static.folder("scenarios")
"""Folder of the shipped scenarios (``static/scenarios/*.toml``), through the package."""
CONTROLLERS = ("lqr", "clqr") + MPC_MODES
"""Scenario ``controller`` values: LQR, constrained LQR and the MPC family."""
PLANTS = ("nonlinear", "linear")
MAX_DURATION = 3600.0
MAX_FILE_BYTES = 1_000_000
MIN_OUTPUT_DT = 1e-3
MAX_SAMPLES = 1_000_000
"""Largest ``duration / output_dt``: the samples a run keeps (memory, not speed)."""
MAX_HORIZON = 2000
"""Largest MPC prediction / control horizon (steps)."""
MAX_WEIGHT = 1e12
"""Largest weight entry (Q, R, rate weights): beyond it the Riccati equations lose digits."""
MAX_ITER = 100_000
"""Largest ``[mpc] max_iter`` (OSQP iterations of a warm-started step)."""
MAX_LSODA_STEPS = 1_000_000
"""Largest ``[lqr] max_steps`` (LSODA steps between two output samples; default 5000)."""
MAX_EVENTS = 1000
"""Most ``[[disturbances]]`` events in one scenario."""

_TOP_KEYS = ("name", "description", "model", "preset", "controller", "duration", "plant",
             "sample_time", "output_dt", "weights", "initial", "reference", "limits", "params",
             "mpc", "lqr", "disturbances", "noise", "estimator", "plant_params")
_TABLES = ("weights", "initial", "reference", "limits", "params", "mpc", "lqr", "noise",
           "estimator", "plant_params")
_WEIGHT_KEYS = ("Q", "R", "scaling", "bryson")
_LQR_KEYS = ("design", "max_steps")
_MPC_KEYS = ("Np", "Nc", "input_rate_weights", "soft", "slack_weight", "terminal", "weighting",
             "scale", "max_iter", "preview")


def read_file(path: str | Path, field_name: str) -> str:
    """The text of a user's file (UTF-8, at most MAX_FILE_BYTES), or a ConfigError naming
    ``field_name``."""
    path = Path(path)
    if path.is_dir():
        raise ConfigError(field_name, f"{path} is a folder, not a file")
    if not path.is_file():
        raise ConfigError(field_name, f"no such file: {path}")
    if path.stat().st_size > MAX_FILE_BYTES:
        raise ConfigError(field_name, f"{path} is larger than {MAX_FILE_BYTES} bytes")
    try:
        return path.read_text(encoding="utf-8")
    except UnicodeDecodeError:
        raise ConfigError(field_name, f"{path} is not UTF-8 text") from None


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
    reference: dict[str, Any] = field(default_factory=dict)
    limits: dict[str, Any] = field(default_factory=dict)
    params: dict[str, Any] = field(default_factory=dict)
    mpc: dict[str, Any] = field(default_factory=dict)
    lqr: dict[str, Any] = field(default_factory=dict)
    disturbances: list[dict[str, Any]] = field(default_factory=list)
    noise: dict[str, Any] = field(default_factory=dict)
    estimator: dict[str, Any] = field(default_factory=dict)
    plant_params: dict[str, Any] = field(default_factory=dict)
    name: str = ""
    description: str = ""

    # -- reading -------------------------------------------------------------------------
    @classmethod
    def from_file(cls, path: str | Path) -> "Scenario":
        """Read a TOML (or ``.json``) scenario file; errors name the field at fault."""
        path = Path(path)
        text = read_file(path, "scenario")
        return cls.from_text(text, json_format=path.suffix.lower() == ".json", source=str(path))

    @classmethod
    def from_text(cls, text: str, *, json_format: bool = False, source: str = "scenario"
                  ) -> "Scenario":
        """Parse TOML (or JSON) text; any parse failure is a ConfigError naming ``source``."""
        kind = "JSON" if json_format else "TOML"
        if not isinstance(text, str):
            raise ConfigError("scenario", f"{source}: expected text, got {type(text).__name__}")
        if len(text) > MAX_FILE_BYTES:
            raise ConfigError("scenario", f"{source} is larger than {MAX_FILE_BYTES} bytes")
        try:
            data = json.loads(text) if json_format else tomllib.loads(text)
        except RecursionError:
            raise ConfigError("scenario", f"{source} is not valid {kind}: nested too "
                              "deeply") from None
        except ValueError as exc:  # JSONDecodeError, TOMLDecodeError, a 5000-digit integer
            raise ConfigError("scenario", f"{source} is not valid {kind}: {exc}") from None
        if json_format and isinstance(data, dict) and isinstance(data.get("scenario"), dict):
            data = data["scenario"]  # an exported result or settings file carries its scenario
        if data == {}:  # an empty file is a mistake, not a request for the default scenario
            models_ = " | ".join(json.dumps(n) for n in models.NAMES)
            raise ConfigError("scenario", f"{source} is empty (no settings); a scenario file "
                              f"sets at least model = {models_}")
        return cls.from_dict(data)

    @classmethod
    def from_dict(cls, data: Any) -> "Scenario":
        """Build and validate a scenario from plain data."""
        if not isinstance(data, dict):
            raise ConfigError("scenario", "must be a table of settings")
        reject_unknown(data, _TOP_KEYS, "")
        kwargs = {k: data[k] for k in data}
        for table in _TABLES:
            if table in kwargs and not isinstance(kwargs[table], dict):
                raise ConfigError(table, "must be a table")
            kwargs[table] = dict(kwargs.get(table, {}))
        events = kwargs.get("disturbances", [])
        if not isinstance(events, list):
            raise ConfigError("disturbances", "must be a list of events ([[disturbances]] "
                              f"tables), got {type(events).__name__}")
        kwargs["disturbances"] = [dict(e) if isinstance(e, dict) else e for e in events]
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
        if self.controller in CONTROLLERS[2:] and self.sample_time is None:
            self.sample_time = models.TS
        if self.sample_time is not None and self.sample_time < self.output_dt:
            raise ConfigError("output_dt", f"must not exceed sample_time = {self.sample_time} s")
        for key in ("name", "description"):
            if not isinstance(getattr(self, key), str):
                raise ConfigError(key, "must be a string")
        reject_unknown(self.weights, _WEIGHT_KEYS, "weights.")
        reject_unknown(self.mpc, _MPC_KEYS, "mpc.")
        reject_unknown(self.lqr, _LQR_KEYS, "lqr.")
        samples = self.duration / self.output_dt
        if samples > MAX_SAMPLES:
            raise ConfigError("output_dt", f"duration / output_dt = {samples:.3g} samples; at "
                              f"most {MAX_SAMPLES:g} (raise output_dt or shorten duration)")
        is_sensed = sensing.sensed(self.noise, self.estimator)
        if "design" in self.lqr:
            _choice("lqr.design", self.lqr["design"], ("continuous", "discrete"))
            if (self.lqr["design"] == "discrete" and self.sample_time is None
                    and not is_sensed):
                raise ConfigError("lqr.design", "a discrete LQR needs sample_time > 0")
        if "max_steps" in self.lqr:
            whole_number("lqr.max_steps", self.lqr["max_steps"], 1, MAX_LSODA_STEPS)
            if self.sample_time is not None:
                raise ConfigError("lqr.max_steps", "bounds LSODA on a continuous law; this "
                                  f"scenario is sampled (sample_time = {self.sample_time} s)")
            if is_sensed:
                raise ConfigError("lqr.max_steps", "bounds LSODA on a continuous law; with "
                                  "[noise] or [estimator] the LQR reads its sensor every "
                                  f"{models.TS} s (sampled)")
        if "scaling" in self.weights:
            _choice("weights.scaling", self.weights["scaling"], ("none", "spans"))
        if "bryson" in self.weights and not isinstance(self.weights["bryson"], bool):
            raise ConfigError("weights.bryson", "must be true or false")
        spec = models.SPECS[self.model]
        for key, names, low in (("Q", spec.state_names, 0.0), ("R", spec.input_names, None)):
            if key in self.weights:
                _check_weights(f"weights.{key}", self.weights[key], names, low)
        for name, value in self.initial.items():
            if name not in spec.state_names:
                raise ConfigError(f"initial.{name}", f"unknown state for {self.model}; "
                                  f"states are {', '.join(spec.state_names)}")
            self.initial[name] = _number(f"initial.{name}", value, low=-1e6, high=1e6)
        for name in self.reference:  # names first: a typo is named before any file is read
            if name != references.TRAJECTORY_KEY and name not in spec.state_names:
                allowed = spec.state_names + (references.TRAJECTORY_KEY,)
                raise ConfigError(f"reference.{name}", f"unknown state for {self.model}"
                                  f"{did_you_mean(name, allowed)}; states are "
                                  f"{', '.join(spec.state_names)} (or trajectory)")
        _check_limits(self.limits, spec)
        _check_mpc(self.mpc, spec)
        for key in ("noise", "estimator", "plant_params"):
            if not isinstance(getattr(self, key), dict):
                raise ConfigError(key, "must be a table")
        self.disturbances = _check_disturbances(self.disturbances, spec)
        # Model parameters are checked by models.get, which names the field.
        model = models.get(self.model, self.preset, **self.params)
        self.reference = references.check_reference(model, self.reference)
        _check_plant_params(self)
        sensing.check(model, self.noise, self.estimator, self.sample_time)

    # -- writing -------------------------------------------------------------------------
    def to_dict(self) -> dict[str, Any]:
        """Plain data that :meth:`from_dict` turns back into the same scenario."""
        out: dict[str, Any] = {}
        for f in fields(self):
            value = getattr(self, f.name)
            if (value is None or (isinstance(value, (str, dict, list)) and not value)) \
                    and f.name not in ("model",):
                continue
            out[f.name] = copy.deepcopy(value)
        return out

    def to_toml(self) -> str:
        """The scenario as a TOML file ``workbench run`` accepts unchanged (tables as
        ``[table]``, the disturbance events as ``[[disturbances]]``, nested tables inline)."""
        data = self.to_dict()
        lines = []
        tables = {k: v for k, v in data.items() if isinstance(v, dict)}
        arrays = {k: v for k, v in data.items()
                  if isinstance(v, list) and v and all(isinstance(e, dict) for e in v)}
        for key, value in data.items():
            if key not in tables and key not in arrays:
                lines.append(f"{key} = {_toml_value(value)}")
        for key, table in tables.items():
            lines.append(f"\n[{key}]")
            lines.extend(f"{_toml_key(k)} = {_toml_value(v)}" for k, v in table.items())
        for key, entries in arrays.items():
            for entry in entries:
                lines.append(f"\n[[{key}]]")
                lines.extend(f"{_toml_key(k)} = {_toml_value(v)}" for k, v in entry.items())
        return "\n".join(lines) + "\n"


def shipped_names(folder: Path, field_name: str, what: str) -> tuple[str, ...]:
    """Names of the shipped ``folder/*.toml`` files (``what``: "scenarios", "lessons" …),
    sorted.

    Raises
    ------
    ConfigError
        ``field_name`` when there are none: the installation lacks its data.
    """
    names = tuple(sorted(p.stem for p in folder.glob("*.toml")))
    if not names:
        raise ConfigError(field_name, f"no shipped {what} in {folder}: this installation "
                          f"lacks its data (static/{folder.name}); reinstall "
                          "appendage-workbench")
    return names


def shipped_file(name_or_path: str | Path, folder: Path, field_name: str, what: str) -> Path:
    """A file of the user's (an existing path) or a shipped one by name (``folder/<name>.toml``;
    ``what`` names its kind, "scenario" …).

    Raises
    ------
    ConfigError
        ``field_name`` when it is neither, listing the shipped names.
    """
    path = Path(name_or_path)
    if path.is_file():
        return path
    if path.is_dir():
        hint = (f"; `workbench regress {path}` runs a folder of scenarios"
                if what == "scenario" else "")
        raise ConfigError(field_name, f"{path} is a folder, not a {what} file{hint}")
    name = str(name_or_path)
    shipped = shipped_names(folder, field_name, f"{what}s")
    stem = name[:-5] if name.endswith(".toml") else name
    if "/" not in name and stem in shipped:
        return folder / f"{stem}.toml"
    raise ConfigError(field_name, f"no such file or shipped {what}: {name[:200]}"
                      f"{did_you_mean(stem, shipped)}; shipped: {', '.join(shipped)}")


def shipped_scenarios() -> tuple[str, ...]:
    """Names of the shipped scenario files (``static/scenarios/<name>.toml``).

    Raises
    ------
    ConfigError
        ``scenario`` when there are none: the installation lacks its data.
    """
    return shipped_names(SCENARIO_DIR, "scenario", "scenarios")


def scenario_path(name_or_path: str | Path) -> Path:
    """A scenario file: an existing path, or a shipped scenario by name (``quadrotor_lqr``).

    Raises
    ------
    ConfigError
        ``scenario`` when it is neither, listing the shipped names.
    """
    return shipped_file(name_or_path, SCENARIO_DIR, "scenario", "scenario")


def _toml_key(key: str) -> str:
    """A bare key where TOML allows one, else a quoted one."""
    if key and all(c.isascii() and (c.isalnum() or c in "_-") for c in key):
        return key
    return json.dumps(key, ensure_ascii=False)


def _toml_value(value: Any) -> str:
    if isinstance(value, dict):
        return "{ " + ", ".join(f"{_toml_key(str(k))} = {_toml_value(v)}"
                                for k, v in value.items()) + " }"
    if isinstance(value, bool):
        return "true" if value else "false"
    if isinstance(value, (int, float)):
        if isinstance(value, float) and math.isinf(value):
            return "inf" if value > 0 else "-inf"
        if isinstance(value, float) and math.isnan(value):
            return "nan"
        return repr(value)
    if isinstance(value, str):
        return json.dumps(value, ensure_ascii=False)
    if isinstance(value, (list, tuple)):
        return "[" + ", ".join(_toml_value(v) for v in value) + "]"
    raise TypeError(f"cannot write {value!r} to TOML")


def _check_weights(field_name: str, values: Any, names: tuple[str, ...],
                   low: float | None) -> None:
    """A diagonal: one number per name, finite, ≥ 0 (Q) or > 0 (R: ``low`` None)."""
    if not isinstance(values, list) or len(values) != len(names):
        got = f"{len(values)} entries" if isinstance(values, list) else repr(values)
        raise ConfigError(field_name, f"needs {len(names)} numbers in the order "
                          f"{', '.join(names)}; got {got}")
    for name, v in zip(names, values):
        try:
            _number(field_name, v, low=0.0, high=MAX_WEIGHT, low_open=low is None)
        except ConfigError as exc:
            raise ConfigError(field_name, f"entry {name}: {exc.message}") from None


def _limit_number(field_name: str, value: Any, *, positive: bool = False) -> float:
    """A bound: a number, ±inf allowed (no bound), NaN not."""
    if isinstance(value, bool) or not isinstance(value, (int, float)) or math.isnan(value):
        raise ConfigError(field_name, f"must be a number (inf: no bound), got {value!r}")
    if positive and value <= 0:
        raise ConfigError(field_name, f"must be > 0 (or inf for no limit), got {value:g}")
    return float(value)


def _check_limits(limits: dict[str, Any], spec: Any) -> None:
    """``[limits]`` keys and value shapes (the engine applies them, engine.input_bounds)."""
    inputs = spec.input_names
    allowed = (["tau_max", "tau_rate_max"] if spec.appendage_inputs else []) + [
        f"{n}{side}" for n in inputs for side in ("", "_min", "_max")]
    for key, value in limits.items():
        fld = f"limits.{key}"
        if key in ("tau_max", "tau_rate_max") and not spec.appendage_inputs:
            raise ConfigError(fld, f"{spec.name} has no appendage torque")
        reject_unknown({key: None}, allowed, "limits.", "limit")
        if key in ("tau_max", "tau_rate_max"):
            _limit_number(fld, value, positive=True)
        elif key in inputs:
            if not (isinstance(value, list) and len(value) == 2):
                raise ConfigError(fld, f"must be [lower, upper], got {value!r}")
            lo, hi = (_limit_number(fld, v) for v in value)
            if not lo < hi:
                raise ConfigError(fld, f"lower bound {lo:g} must be below upper {hi:g}")
        else:
            _limit_number(fld, value)
    for name in inputs:
        if f"{name}_min" in limits and f"{name}_max" in limits:
            lo, hi = limits[f"{name}_min"], limits[f"{name}_max"]
            if not lo < hi:
                raise ConfigError(f"limits.{name}_min", f"{lo:g} must be below "
                                  f"{name}_max = {hi:g}")


def _check_disturbances(events: Any, spec: Any) -> list[dict[str, Any]]:
    """``[[disturbances]]``: each event checked on the model's axes (models/disturbances.py,
    fields ``disturbances[i].<key>``), returned as plain tables with a turbulence event's
    default seed (its index) written out."""
    if not isinstance(events, list):
        raise ConfigError("disturbances", "must be a list of events ([[disturbances]] tables)")
    if len(events) > MAX_EVENTS:
        raise ConfigError("disturbances", f"{len(events)} events; at most {MAX_EVENTS}")
    return [parse_event(e, spec.disturbance_axes, f"disturbances[{i}]", i).as_dict()
            for i, e in enumerate(events)]


def _check_plant_params(scn: "Scenario") -> None:
    """``[plant_params]``: parameters of the plant only (mismatch), checked by models.get on
    top of ``[params]``; errors name ``plant_params.<key>``."""
    for key in scn.plant_params:
        if key.startswith("design_"):
            raise ConfigError(f"plant_params.{key}", "a design-model parameter: the controller's "
                              "model is set in [params]; [plant_params] changes the plant only")
    if not scn.plant_params:
        return
    try:
        models.get(scn.model, scn.preset, **{**scn.params, **scn.plant_params})
    except ConfigError as exc:
        key = exc.field.partition(".")[2]
        if exc.field.startswith("params.") and key in scn.plant_params:
            raise ConfigError(f"plant_params.{key}", exc.message) from None
        raise


def _check_mpc(mpc: dict[str, Any], spec: Any) -> None:
    """``[mpc]`` value types and ranges (the controller checks the rest, mpc_setup)."""
    for key in ("Np", "Nc"):
        if key in mpc:
            whole_number(f"mpc.{key}", mpc[key], 1, MAX_HORIZON)
    if "Nc" in mpc:
        Np = mpc.get("Np", THESIS_MPC[spec.name]["Np"])
        if mpc["Nc"] > Np:
            raise ConfigError("mpc.Nc", f"the control horizon ({mpc['Nc']}) must not exceed "
                              f"Np = {Np}")
    if "max_iter" in mpc:
        whole_number("mpc.max_iter", mpc["max_iter"], 1, MAX_ITER)
    if "slack_weight" in mpc:
        _number("mpc.slack_weight", mpc["slack_weight"], low=0.0, high=1e12, low_open=True)
    for key in ("terminal", "preview"):
        if key in mpc and not isinstance(mpc[key], bool):
            raise ConfigError(f"mpc.{key}", f"must be true or false, got {mpc[key]!r:.40}")
    if "soft" in mpc:
        soft = mpc["soft"]
        names = [soft] if isinstance(soft, str) else soft
        if not isinstance(names, list) or not all(isinstance(n, str) for n in names):
            raise ConfigError("mpc.soft", f'must be "outputs", "none" or a list of state '
                              f"names, got {soft!r}")
        for n in names:
            if n not in ("outputs", "all", "none") and n not in spec.state_names:
                hint = did_you_mean(n, spec.state_names)
                raise ConfigError("mpc.soft", f"unknown state {n!r}{hint}"
                                  f"; states are {', '.join(spec.state_names)}")
    if "input_rate_weights" in mpc:
        w = mpc["input_rate_weights"]
        k = len(spec.input_names)
        if not isinstance(w, list) or len(w) != k:
            raise ConfigError("mpc.input_rate_weights", f"needs {k} numbers in the order "
                              f"{', '.join(spec.input_names)}, got {w!r}")
        for name, v in zip(spec.input_names, w):
            try:
                _number("mpc.input_rate_weights", v, low=0.0, high=MAX_WEIGHT)
            except ConfigError as exc:
                raise ConfigError(exc.field, f"entry {name}: {exc.message}") from None
    if "weighting" in mpc:
        _choice("mpc.weighting", mpc["weighting"], WEIGHTINGS)
    if "scale" in mpc:
        if mpc.get("weighting", "si") != "scaled":
            raise ConfigError("mpc.scale", 'scale factors apply only with weighting = "scaled"')
        scale = mpc["scale"]
        if not isinstance(scale, dict):
            raise ConfigError("mpc.scale", "must be a table of scale factors by state/input name")
        names = list(spec.state_names + spec.input_names)
        reject_unknown(scale, names, "mpc.scale.", "state or input")
        for name, v in scale.items():
            _number(f"mpc.scale.{name}", v, low=0.0, high=1e6, low_open=True)


def _choice(field_name: str, value: Any, allowed: tuple[str, ...]) -> None:
    if value not in allowed:
        raise ConfigError(field_name, f"unknown value {value!r}{did_you_mean(value, allowed)}; "
                          f"allowed: {', '.join(allowed)}")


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


# -- the other vehicle ----------------------------------------------------------------------
def _model_keys(model_name: str) -> set[str]:
    spec = models.SPECS[model_name]
    return set(spec.default_params("thesis")) | set(spec.extra_params)


def transfer(scenario: Mapping[str, Any], model_name: str) -> dict[str, Any]:
    """``scenario`` (a scenario dict) moved onto another vehicle: what applies is kept
    (controller, preset, duration, initial values and references by state name — tables and
    the trajectory too —, weights by state/input name, limits the vehicle has, horizons,
    parameters and plant parameters it has, disturbance events on the axes it has, noise by
    state name with its seed, the estimator with its measured states and process noise
    filtered to the states it has); the rest takes the vehicle's defaults. How the browser's
    comparison and the batch runner's partner fly "the same settings" on the other vehicle:
    the partners of a comparison share their disturbance axes, so both meet every event."""
    src = copy.deepcopy(dict(scenario))
    spec = models.SPECS[model_name]
    out = {k: v for k, v in src.items()
           if k not in ("model", "weights", "initial", "reference", "limits", "params",
                        "disturbances", "noise", "estimator", "plant_params")}
    out["model"] = model_name
    for table in ("initial", "reference", "noise"):
        values = {k: v for k, v in src.get(table, {}).items()
                  if k in spec.state_names or (table, k) in (("reference", "trajectory"),
                                                             ("noise", "seed"))}
        if values:
            out[table] = values
    events = [e for e in src.get("disturbances", [])
              if not isinstance(e, dict) or e.get("axis") in spec.disturbance_axes]
    if events:
        out["disturbances"] = events
    estimator = dict(src.get("estimator", {}))
    if isinstance(estimator.get("measured"), list):
        measured = [n for n in estimator["measured"] if n in spec.state_names]
        if measured:
            estimator["measured"] = measured
        else:
            del estimator["measured"]
    if isinstance(estimator.get("process_noise"), dict):
        estimator["process_noise"] = {k: v for k, v in estimator["process_noise"].items()
                                      if k in spec.state_names}
        if not estimator["process_noise"]:
            del estimator["process_noise"]
    if estimator or "estimator" in src:
        out["estimator"] = estimator
    old_model = src.get("model", model_name)
    w = src.get("weights", {})
    if "Q" in w or "R" in w:
        old_spec = models.SPECS[old_model]
        controller = src.get("controller", "lqr")
        q_new, r_new = defaults.weights(model_name, controller)
        q_old, r_old = defaults.weights(old_model, controller)
        q_src = dict(zip(old_spec.state_names, w.get("Q", q_old)))
        r_src = dict(zip(old_spec.input_names, w.get("R", r_old)))
        out["weights"] = {
            "Q": [q_src.get(n, d) for n, d in zip(spec.state_names, q_new)],
            "R": [r_src.get(n, d) for n, d in zip(spec.input_names, r_new)],
        }
    else:
        out["weights"] = {}
    for key in ("bryson", "scaling"):
        if key in w:
            out["weights"][key] = w[key]
    if not out["weights"]:
        del out["weights"]
    limits = {}
    for key, value in src.get("limits", {}).items():
        if key in ("tau_max", "tau_rate_max"):
            if spec.appendage_inputs:
                limits[key] = value
        elif key.rpartition("_")[0] in spec.input_names or key in spec.input_names:
            limits[key] = value
    if limits:
        out["limits"] = limits
    for table in ("params", "plant_params"):
        values = {k: v for k, v in src.get(table, {}).items() if k in _model_keys(model_name)}
        if values:
            out[table] = values
    rates = src.get("mpc", {}).get("input_rate_weights")
    if isinstance(rates, list) and len(rates) == len(models.SPECS[old_model].input_names):
        by_name = dict(zip(models.SPECS[old_model].input_names, rates))  # by input name
        table = mpc_tuning(model_name, src.get("preset", "thesis"))["input_rate_weights"]
        out["mpc"] = {**out["mpc"], "input_rate_weights": [
            by_name.get(n, d) for n, d in zip(spec.input_names, table)]}
    return out


def partner_of(scenario: Mapping[str, Any]) -> dict[str, Any]:
    """The conventional partner's scenario of an appendage vehicle's scenario (plain data,
    normalised by :meth:`Scenario.from_dict`): what a design study's partner flies and the
    browser's comparison vehicle, so that a study cell loaded into the vehicle view is
    compared with the very partner its benefit was computed against.

    The partner is the conventional vehicle (``models.CONVENTIONAL_OF``) flying the
    scenario moved over by :func:`transfer` (controller, preset, duration, initial values
    and references by state name, weights by name, limits it has, horizons), without the
    appendage's own parameters: a parameter of the appendage vehicle's equations of motion
    that the partner's equations do not have (``m``, ``l``, ``h``, ``joint_reaction``) is
    dropped, even where the partner carries a parameter of that name for another purpose
    (the bi-rotor's ``m`` is the thesis' design-mass quirk E1: its controller is designed
    on M + m of Table 4.1). The scenario's name and description are not carried over.

    Raises
    ------
    ConfigError
        ``model`` when the vehicle has no conventional partner.
    """
    model = scenario.get("model", "birotor_appendage")
    conventional = models.CONVENTIONAL_OF.get(model)
    if conventional is None:
        raise ConfigError("model", f"{model} has no conventional partner (partners exist "
                          f"for {', '.join(models.CONVENTIONAL_OF)})")
    data = transfer(scenario, conventional)
    appendage_own = (set(models.SPECS[model].eom_params)
                     - set(models.SPECS[conventional].eom_params))
    for table in ("params", "plant_params"):
        values = {k: v for k, v in data.pop(table, {}).items() if k not in appendage_own}
        if values:
            data[table] = values
    data.pop("name", None)
    data.pop("description", None)
    return Scenario.from_dict(data).to_dict()


def partner_model(model_name: str) -> str:
    """The vehicle a model is compared with: conventional ↔ with appendage."""
    for app, conv in models.CONVENTIONAL_OF.items():
        if model_name == app:
            return conv
        if model_name == conv:
            return app
    raise ConfigError("model", f"no comparison vehicle for {model_name}")
