"""``workbench export SCENARIO --out DIR``: the scenario's controller as a self-contained C99
library, with an example that flies the scenario on the plant in C (issue 21).

What DIR holds (its README.md says how to use it):

* ``controller.h`` / ``controller.c`` — ``controller_init()`` and ``controller_step(x, ref,
  u)``, the Python step (:meth:`controllers.mpc.MPC.step`, or the LQR law) in the same
  order; ``controller_data.h`` / ``.c`` — its numbers, read from the built controller
  (:mod:`controllers.embedded`), exact;
* ``model.h`` / ``model.c`` — the model's f and exact Jacobians, printed from the same
  sympy expressions as the Python (:func:`models.codegen.generate_c`): A-MPC's prediction
  and the example's plant;
* ``osqp/`` — OSQP's generated solver of the controller's QP (MPC family);
* ``closed_loop.c`` with ``scenario.h`` — the example: the scenario flown on the plant,
  CSV on stdout as ``workbench run`` writes it;
* ``Makefile`` (plain ``make``: ``libcontroller.a`` and ``closed_loop``), ``README.md`` and
  ``scenario.toml`` (the scenario exported, normalized).

Only the tuning of the scenario goes in: weights, horizons, bounds, preset, limits, as
:func:`workbench.engine.closed_loop.setup` builds the controller for ``workbench run``. A
moving reference is handed to each step: with the MPC's preview over the horizon (1 + Np
rows: r(k), then the targets r(k+1) … r(k+Np)), else r(k) (r(t) for a continuous law);
``closed_loop`` evaluates the scenario's. ``[plant_params]`` are the example plant's.
Disturbances, sensor noise and estimators are not exported (:data:`_NOT_EXPORTED`).
"""

from __future__ import annotations

import importlib.resources
import math
import re
import shutil
from pathlib import Path
from typing import Any

import numpy as np

from controllers.embedded import lqr_data, mpc_data, reference_data, write_solver
from controllers.simulate import RK4_STEP
from models import ConfigError, codegen

from ...engine.closed_loop import Setup, setup
from ...engine.scenario import Scenario
from . import c_source as c

EXPORTABLE = ("lqr", "mpc", "ampc")
"""The controllers ``workbench export`` writes as C."""

SOLVER_PARAMETERS = {"mpc": "matrices", "ampc": "matrices"}
"""OSQP's embedded mode per controller. "vectors" (mode 1) would do for MPC, whose matrices
never change, but mode 1 has no ρ adaptation and keeps ρ fixed when a constraint becomes an
equality (the cold start's hard-first solve): its iterates, and so the closed loop, differ
from the Python solver's. Mode 2 is the Python extension's algorithm."""

LAW_STEP = 1e-3
"""s: the RK4 step of ``closed_loop`` for a continuous law, evaluated at every stage."""

_TEMPLATES = importlib.resources.files(__package__).joinpath("templates")

_NOT_EXPORTED = {
    "disturbances": "the example's plant has no disturbance schedule",
    "noise": "the exported step reads the state it is given (no sensor, no estimator)",
    "estimator": "the exported step reads the state it is given (no sensor, no estimator)",
}
"""Scenario settings the C export does not carry (yet), with why."""


def template(name: str, **values: Any) -> str:
    """A file of ``templates/`` with every ``@KEY@`` replaced by ``values[KEY]``."""
    text = _TEMPLATES.joinpath(name).read_text(encoding="utf-8")
    for key, value in values.items():
        text = text.replace(f"@{key}@", str(value))
    left = re.search(r"@[A-Z_]+@", text)
    if left:
        raise AssertionError(f"template {name}: no value for {left.group()}")
    return text


def check_exportable(scn: Scenario) -> None:
    """Raise ConfigError naming the field when the scenario cannot be exported."""
    if scn.controller not in EXPORTABLE:
        raise ConfigError("controller", f"{scn.controller!r} cannot be exported to C; "
                          f"allowed: {', '.join(EXPORTABLE)}")
    for key, why in _NOT_EXPORTED.items():
        if getattr(scn, key, None):  # scenario tables of the engine's world (issue 19)
            raise ConfigError(key, f"cannot be exported yet: {why}; export without it")
    if scn.params.get("joint_stop"):
        raise ConfigError("params.joint_stop", "the exported closed-loop example's plant has "
                          "no joint stops, so it would not fly what `workbench run` flies; "
                          "export without the stop (the controller does not use it)")


def export_scenario(scn: Scenario, out: str | Path) -> dict[str, Any]:
    """Write the C controller of ``scn`` into the folder ``out`` (created; files of an
    earlier export there are replaced).

    Returns
    -------
    dict
        ``out``, ``model``, ``preset``, ``controller``, ``files`` (every file written,
        relative to ``out``, sorted) and ``problem``: ``n_states``, ``n_inputs``,
        ``sample_time`` (s, None for a continuous law) and for the MPC family ``Np``,
        ``Nc``, ``n_var``, ``n_con``, ``nnz_P``, ``nnz_A``, ``osqp_parameters``.

    Raises
    ------
    ConfigError
        ``controller`` for one that cannot be exported, ``--out`` for a file in the way,
        any field of the scenario (checked as ``workbench run`` checks it).
    """
    check_exportable(scn)
    s = setup(scn)
    out = Path(out)
    if out.exists() and not out.is_dir():
        raise ConfigError("--out", f"{out} is a file, not a folder")
    out.mkdir(parents=True, exist_ok=True)
    kind = scn.controller
    files: dict[str, str] = dict(codegen.generate_c(s.model.name, jacobians=kind == "ampc"))
    problem: dict[str, Any] = {"n_states": s.model.n_states, "n_inputs": s.model.n_inputs,
                               "sample_time": s.controller.sample_time}
    shutil.rmtree(out / "osqp", ignore_errors=True)  # an earlier export's solver
    settings = None
    preview = kind != "lqr" and bool(s.controller.tracking is not None
                                     and s.controller.preview)
    problem["reference"] = ("previewed" if preview else "moving" if s.reference.moving
                            else "set point")
    if kind == "lqr":
        data = _lqr_data(s)
        lib = ["controller.o", "controller_data.o"]
        files["controller.c"] = template("controller_lqr.c")
    else:
        data, problem_mpc, settings = _mpc_data(s)
        problem.update(problem_mpc)
        write_solver(s.controller, str(out / "osqp"), SOLVER_PARAMETERS[kind])
        for extra in ("emosqp.c", "Makefile"):  # OSQP's own example: the Makefile here builds
            (out / "osqp" / extra).unlink(missing_ok=True)
        lib = ["controller.o", "controller_data.o", "$(OSQP_OBJS)"]
        if kind == "ampc":
            lib.insert(2, "model.o")
        files["controller.c"] = template("controller_mpc.c")
    files["controller_data.h"], files["controller_data.c"] = data.header(), data.source()
    scenario_h = _scenario_data(s)
    files["scenario.h"] = scenario_h
    files["controller.h"] = template(
        "controller.h", TITLE=f"{s.model.title}: {kind} controller",
        NX=s.model.n_states, NU=s.model.n_inputs,
        STATE_NAMES=", ".join(s.model.state_names), INPUT_NAMES=", ".join(s.model.input_names),
        KIND=kind, SAMPLE_TIME=c.double(s.controller.sample_time or 0.0),
        HORIZON=problem.get("Np", 0), MOVES=problem.get("Nc", 0),
        PREVIEW=int(preview), REF_ROWS="(1 + CONTROLLER_HORIZON)" if preview else "1",
        REF_SIZE="CONTROLLER_REF_ROWS * NX" if preview else "NX")
    files["closed_loop.c"] = template("closed_loop.c", LAW_STEP_MS=f"{LAW_STEP * 1e3:g}")
    example = [] if "model.o" in lib else ["model.o"]
    files["Makefile"] = template(
        "Makefile", LIB_OBJS=" ".join(lib), EXAMPLE_OBJS=" ".join(["closed_loop.o"] + example),
        OSQP="1" if kind != "lqr" else "0")
    files["scenario.toml"] = scn.to_toml()
    files["README.md"] = _readme(s, problem, settings)
    for name, text in files.items():
        (out / name).write_text(text, encoding="utf-8")
    written = sorted([*files, *(str(p.relative_to(out)) for p in (out / "osqp").rglob("*")
                                if p.is_file())])
    return {"out": str(out), "model": s.model.name, "preset": s.model.preset,
            "controller": kind, "files": written, "problem": problem}


def _common(s: Setup, comment: str) -> c.DataFile:
    data = c.DataFile("controller_data", comment)
    data.define("CTRL_NX", s.model.n_states)
    data.define("CTRL_NU", s.model.n_inputs)
    data.define("CTRL_STATE_NAMES", c.strings(s.model.state_names))
    data.define("CTRL_INPUT_NAMES", c.strings(s.model.input_names))
    return data


def _lqr_data(s: Setup) -> c.DataFile:
    d = lqr_data(s.controller)
    data = _common(s, "The LQR law's gain and trim (controllers/lqr.py).")
    data.array("double", "ctrl_K", d["K"])
    data.array("double", "ctrl_u_e", d["u_e"])
    return data


def _mpc_data(s: Setup) -> tuple[c.DataFile, dict[str, Any], dict[str, Any]]:
    """The step's numbers as C, the problem's size for ``--json``, and the OSQP settings
    (warm and cold) for the README."""
    d = mpc_data(s.controller)
    data = _common(s, f"The {d['mode']} step's numbers, read from controllers/mpc.py's MPC.")
    off = d["offsets"]
    for key, value in (("NP", d["Np"]), ("NC", d["Nc"]), ("NB", d["nb"]), ("NR", d["nr"]),
                       ("NVAR", d["n_var"]), ("NCON", d["n_con"]), ("NNZA", d["nnz_A"])):
        data.define(f"CTRL_{key}", value)
    for key, value in off.items():
        data.define(f"CTRL_{key.upper()}", value)
    adaptive = d["mode"] == "ampc"
    finite = np.isfinite(d["state_lo"]) | np.isfinite(d["state_hi"])
    flags = {"ADAPTIVE": adaptive, "HAS_K": d["K"] is not None, "HAS_PN": d["P_N"] is not None,
             "SOFT_ANY": bool(d["soft"].any()),
             "HARD_BOUNDS": bool(np.any(~d["soft"] & finite)),
             "SOFTEN": d["soften_on_infeasible"],
             "SHIFTED": bool(np.any(d["trim_offset"] != 0.0))}
    for key, value in flags.items():
        data.define(f"CTRL_{key}", value)
    data.define("CTRL_TS", float(d["Ts"]))
    data.define("CTRL_RHO", float(d["settings"].get("rho", 0.1)))
    for which in ("warm", "cold"):
        st = d[f"{which}_settings"]
        data.define(f"CTRL_{which.upper()}_EPS_ABS", float(st["eps_abs"]))
        data.define(f"CTRL_{which.upper()}_EPS_REL", float(st["eps_rel"]))
        data.define(f"CTRL_{which.upper()}_MAX_ITER", int(st["max_iter"]))
    data.define("CTRL_HARD_FIRST_MAX_ITER", int(d["hard_first_max_iter"]))
    arrays = {
        "x_e": d["x_e"], "u_e": d["u_e"], "x_ref": d["x_ref"], "u_min": d["u_min"],
        "u_max": d["u_max"], "du_min": d["du_min"], "du_max": d["du_max"],
        "q0": d["q"], "l0": d["l"], "u0": d["u"], "A0": d["A_data"], "D": d["D"],
        "qscale": d["qscale"], "yscale": d["yscale"], "E": d["E"], "Qy": d["Qy"],
        "Rdu": d["Rdu"], "PN": d["P_N"] if d["P_N"] is not None else [],
        "q_u0_base": d["q_u0_base"], "du_lo": d["du_lo"], "du_hi": d["du_hi"],
        "Ad_h": d["Ad_h"], "dd_h": d["dd_h"],
        "caps": np.where(d["soft"], np.inf, 0.0),
        "K": d["K"] if d["K"] is not None else [],
    }
    for name, values in arrays.items():
        data.array("double", f"ctrl_{name}", values)
    for name, values in (("soft", d["soft"].astype(int)), ("rate_inputs", d["rate_inputs"]),
                         ("shift_z", d["shift_z"]), ("shift_y", d["shift_y"])):
        data.array("int", f"ctrl_{name}", values)
    if adaptive:
        data.define("CTRL_N_AD", int(d["Ad_mask"].sum()))
        data.define("CTRL_N_BD", int(d["Bd_mask"].sum()))
        data.array("int", "ctrl_ad_slot", np.flatnonzero(d["Ad_mask"]))
        data.array("int", "ctrl_bd_slot", np.flatnonzero(d["Bd_mask"]))
        data.array("int", "ctrl_pos_Ad", d["pos_Ad"])
        data.array("double", "ctrl_fac_Ad", d["fac_Ad"])
        data.array("int", "ctrl_pos_Bd", d["pos_Bd"])
        data.array("double", "ctrl_fac_Bd", d["fac_Bd"])
        data.array("double", "ctrl_design_p", d["design_params"])
        data.array("double", "ctrl_trim_offset", d["trim_offset"])
        data.array("double", "ctrl_ps", d["expm"]["ps"])
        data.array("double", "ctrl_ps_diag", d["expm"]["ps_diag"])
        data.define("ctrl_c12", float(d["expm"]["c12"]))
    qp = s.controller.qp
    problem = {"Np": d["Np"], "Nc": d["Nc"], "n_var": d["n_var"], "n_con": d["n_con"],
               "nnz_P": int(qp.P.nnz), "nnz_A": d["nnz_A"],
               "osqp_parameters": SOLVER_PARAMETERS[d["mode"]],
               "bounded_states": [s.model.state_names[i] for i in d["bounded"]],
               "soft_states": [s.model.state_names[i] for i, soft in zip(d["bounded"], d["soft"])
                               if soft],
               "rate_limited_inputs": [s.model.input_names[i] for i in d["rate_inputs"]]}
    return data, problem, {"warm": d["settings"], "cold": d["cold_settings"]}


def _scenario_data(s: Setup) -> str:
    """scenario.h: the example's plant, start, reference, saturation and time grid."""
    scn, m = s.scenario, s.model
    data = c.DataFile("scenario", f"The scenario {scn.name or m.name} for closed_loop.c.")
    n_out = int(round(scn.duration / scn.output_dt))
    data.define("N_OUT", n_out)
    data.define("OUTPUT_DT", float(scn.output_dt))
    Ts = s.controller.sample_time
    data.define("SAMPLED", Ts is not None)
    if Ts is not None:
        per = max(1, int(round(Ts / scn.output_dt)))  # controllers/simulate.py, the same
        h = Ts / per
        substeps = max(1, round(h / RK4_STEP))
        data.define("SAMPLE_TIME", float(Ts))
        data.define("PER", per)
        data.define("SUBSTEPS", substeps)
        data.define("RK4_STEP", h / substeps)
    else:
        steps = max(1, math.ceil(scn.output_dt / LAW_STEP - 1e-9))
        data.define("LAW_STEPS", steps)
        data.define("LAW_STEP", scn.output_dt / steps)
    linear = s.plant.kind == "linear"
    pm = s.plant.model  # the scenario's model with [plant_params] on top
    data.define("PLANT_LINEAR", linear)
    data.array("double", "plant_p", [pm.params[k] for k in pm.spec.eom_params])
    data.array("double", "x_init", s.x0)
    data.array("double", "x_reference", s.x_ref)
    data.array("double", "u_lower", s.plant.lower)
    data.array("double", "u_upper", s.plant.upper)
    ref = reference_data(s.reference)
    data.array("double", "ref_base", ref["base"])
    for kind, entries in (("table", ref["tables"]), ("slope", ref["slopes"])):
        data.define(f"N_REF_{kind.upper()}S", len(entries))
        data.array("int", f"ref_{kind}_state", [i for i, _, _ in entries])
        starts = np.cumsum([0] + [t.size for _, t, _ in entries])[:-1]
        data.array("int", f"ref_{kind}_start", starts)
        data.array("int", f"ref_{kind}_len", [t.size for _, t, _ in entries])
        times = np.concatenate([t for _, t, _ in entries]) if entries else []
        values = np.concatenate([v for _, _, v in entries]) if entries else []
        data.array("double", "ref_t" if kind == "table" else "ref_slope_t", times)
        data.array("double", "ref_v" if kind == "table" else "ref_slope_v", values)
        if kind == "slope":
            data.array("int", "ref_slope_vstart",
                       np.cumsum([0] + [v.size for _, _, v in entries])[:-1])
    x_e, u_e = pm.hover()
    A, B = pm.linearize(x_e, u_e)
    data.array("double", "plant_A", A)
    data.array("double", "plant_B", B)
    data.array("double", "plant_x_e", x_e)
    data.array("double", "plant_u_e", u_e)
    ranges = m.spec.valid_ranges
    data.define("N_RANGES", len(ranges))
    data.array("int", "range_state", [m.state_index(r[0]) for r in ranges])
    data.array("double", "range_lo", [r[1] for r in ranges])
    data.array("double", "range_hi", [r[2] for r in ranges])
    whys = [r[3].replace("\\", "/").replace('"', "'")
            for r in ranges] or [""]
    data.defs.append(f"const char *const range_why[{len(whys)}] = {c.strings(whys)};")
    return data.inline_header()


_LQR_DETAILS = """u = u_e − K (x − ref) with the gain `workbench run` designs for the scenario
(`controllers/lqr.py`; K and the hover trim u_e in `controller_data.c`). The vehicle's input
saturation is not part of the law: apply it where the inputs reach the actuators (the
example does, as the Python plant does)."""

_MPC_DETAILS = """As `controllers/mpc.py` does, in the same order with the same numbers (read
from the controller `workbench run` builds, not recomputed): write x(k), u(k−1) and, for
A-MPC, the design model linearized at (x(k), u(k−1)) with its affine term and discretized by
ZOH (the same scaling-and-squaring Taylor exponential as `controllers/prediction.py`, which
keeps the structural zeros exactly zero) into the equilibrated QP; solve it with OSQP
warm-started from the previous solution shifted one stage. Without a previous plan the solve
is cold: tighter tolerances and more iterations, and soft state bounds solved hard first. A
failed solve applies the previous plan shifted (at most Nc times in a row), else the LQR
input, else the last input; every input is clipped to the input and rate bounds.

OSQP's settings are the Python controller's: `scaling` 0 (the QP is equilibrated once, its
factors folded into every value written), warm start, `check_termination` 5, ρ adapted every
25 iterations, eps_abs = eps_rel = @EPS@, at most @MAX_ITER@ iterations (@COLD_MAX_ITER@ cold),
no time limit. OSQP's embedded mode is `matrices` for MPC too: only that mode has the Python
solver's ρ adaptation and its ρ update when a bound turns into an equality (the cold start's
hard-first solve), so that the iterates agree with the Python solver's to rounding; with
`vectors` they do not (measured: 0.46 N apart on the first step of the appendage bi-rotor).

`controller_init()` in a fresh program is the Python controller after `reset()`. Called
again it restores the QP's data and OSQP's initial ρ (its closest equivalent: OSQP's
embedded workspace cannot be set up anew)."""


def _readme(s: Setup, problem: dict[str, Any], settings: dict[str, Any] | None) -> str:
    m, kind = s.model, s.scenario.controller
    orders = "\n".join([f"| x, ref | {', '.join(m.state_names)} |",
                        f"| u | {', '.join(m.input_names)} |"])
    if kind == "lqr":
        law = ("continuous: evaluate it as often as the flight loop runs"
               if s.controller.sample_time is None else
               f"sampled every {s.controller.sample_time:g} s: compute once per sample, hold")
        size = f"u = u_e − K (x − ref), K {m.n_inputs} × {m.n_states}; the law is {law}."
        step = "0 (a law has no solver)"
        details = _LQR_DETAILS
        ref = "The law takes it at every call."
    else:
        size = (f"One sparse QP: {problem['n_var']} variables, {problem['n_con']} constraints, "
                f"{problem['nnz_P']} + {problem['nnz_A']} nonzeros (P, A); horizons Np = "
                f"{problem['Np']}, Nc = {problem['Nc']}; OSQP's embedded mode "
                f"`{problem['osqp_parameters']}`.")
        step = ("OSQP's status of the step's last QP: 1 solved, 2 solved inaccurate (both "
                "used); anything else means the step applied a fallback")
        warm, cold = settings["warm"], settings["cold"]
        details = (_MPC_DETAILS.replace("@EPS@", f"{warm['eps_abs']:g}")
                   .replace("@MAX_ITER@", str(warm["max_iter"]))
                   .replace("@COLD_MAX_ITER@", str(cold["max_iter"])))
        if problem["reference"] == "previewed":
            ref = ("This scenario's reference moves and the MPC previews it (`[mpc] preview`, "
                   "the default): the step takes the reference over the horizon instead, "
                   "`CONTROLLER_REF_ROWS` = 1 + Np rows of NX — r(k) (the fallback's set "
                   "point), then r(k+1) … r(k+Np), the targets of the predicted states x(k+1) "
                   "… x(k+Np) — written into the cost at every step. `closed_loop.c`'s "
                   "`reference_rows` builds them from the scenario's reference.")
        else:
            ref = ("The MPC holds it over the horizon" + (
                " (the scenario's reference moves, held: `[mpc] preview = false`; hand the "
                "step r(k))" if problem["reference"] == "moving" else " (a set point)")
                + "; a reference that differs from the last step's rewrites the cost's linear "
                "term (cheap, no refactorization).")
    if kind == "lqr" and problem["reference"] == "moving":
        ref += (" The scenario's reference moves: hand the law r(t) at every call "
                "(`closed_loop.c`'s `reference_at` gives the scenario's).")
    return template(
        "README.md", TITLE=m.title, KIND=kind, PRESET=m.preset, ORDERS=orders, SIZE=size,
        STEP_STATUS=step, SAMPLE_TIME=f"{s.controller.sample_time or 0:g}",
        NX=m.n_states, NU=m.n_inputs, STEP_DETAILS=details, REF_DETAILS=ref,
        REF_SIZE="CONTROLLER_REF_ROWS * NX" if problem["reference"] == "previewed" else "NX")
