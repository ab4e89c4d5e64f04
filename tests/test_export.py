"""``workbench export``: the C controller flies what Python flies (issue 21).

For P2 and Q2 with LQR, MPC and A-MPC, and three moving references (previewed, held, followed
by an LQR on a mismatched plant), each exported once (the module's fixture): ``make`` builds
it, ``closed_loop`` flies the scenario on the plant in C, and its every sample is compared
with the engine's run of the same scenario file (``workbench run``): positions within 1e-3 m,
angles within 0.1°, inputs within 1e-2 N (N·m), every step's QP status equal. The first A-MPC
QP's plan agrees with the Python QP's solution; the step allocates nothing.
gcc and make are on these machines (``scripts/test.sh`` installs build-essential).
"""

from __future__ import annotations

import contextlib
import io
import json
import math
import subprocess
from pathlib import Path
from unittest import mock

import numpy as np
import pytest

from controllers.mpc import MPC
from models import ConfigError
from workbench.apps import cli
from workbench.apps.export import EXPORTABLE, check_exportable
from workbench.apps.export.build import build, fly, missing_tools
from workbench.engine import closed_loop as engine
from workbench.engine.scenario import Scenario

DURATION = 5.0
"""s: long enough from a 30° tilt for the bounds, the cold start and the warm starts to
act (the first second holds the largest inputs), short enough for the suite."""

WEIGHTS = {  # LQR: the browser's weights (the first-approach ones leave Q2's range, E15)
    "birotor_appendage": {"Q": [1, 1, 1, 0.1, 1, 1, 1, 0.1], "R": [1, 1, 0.1]},
    "quadrotor_appendage": {"Q": [1, 1, 1, 1, 1, 1, 0.1, 0.1, 1, 1, 1, 1, 1, 1, 0.1, 0.1],
                            "R": [1, 1, 1, 1, 0.01, 0.01]},
}
CASES = [(model, controller) for model in WEIGHTS for controller in EXPORTABLE]
MOVING = {
    # A moving reference: previewed over the A-MPC horizon (the step takes 1 + Np rows),
    # held by the MPC (`preview = false`), followed by a continuous LQR on a plant heavier than
    # its model ([plant_params]).
    ("birotor_appendage", "ampc", "previewed"): '[reference]\ntrajectory = "ramp"\n',
    ("quadrotor_appendage", "mpc", "held"): ("[mpc]\npreview = false\n\n[reference]\n"
                                             "x = { t = [0, 1, 4], value = [0, 0, 1.5] }\n"),
    ("birotor_appendage", "lqr", "plant_params"): ('[reference]\ntrajectory = "ramp"\n\n'
                                                   "[plant_params]\nm = 0.2\n"),
}
ALL = CASES + list(MOVING)

POSITION_TOL = 1e-3  # m
ANGLE_TOL = math.radians(0.1)
INPUT_TOL = 1e-2  # N, N·m


def scenario_text(model: str, controller: str, world: str | None = None) -> str:
    """A 30° tilt and a unit step in x, or (``world``) a 10° tilt and a moving reference."""
    pitch = "theta1" if model.startswith("birotor") else "theta"
    lines = [f'model = "{model}"', f'controller = "{controller}"', f"duration = {DURATION}",
             "", "[initial]", f"{pitch} = {10.0 if world else 30.0}", ""]
    if controller == "lqr":
        w = WEIGHTS[model]
        lines += ["[weights]", f"Q = {w['Q']}", f"R = {w['R']}", ""]
    lines += [MOVING[model, controller, world]] if world else ["[reference]", "x = 1.0"]
    return "\n".join(lines) + "\n"


def _cli(*args: str) -> tuple[int, str, str]:
    out, err = io.StringIO(), io.StringIO()
    with contextlib.redirect_stdout(out), contextlib.redirect_stderr(err):
        code = cli.main(list(args))
    return code, out.getvalue(), err.getvalue()


def python_run(path: Path):
    """The engine's run of the scenario file (``workbench run``), with every MPC step's QP
    status recorded."""
    statuses: list[str] = []
    real = MPC.step

    def step(self, t, x):
        u = real(self, t, x)
        statuses.append(self.last_status)
        return u

    with mock.patch.object(MPC, "step", step):
        result = engine.run(Scenario.from_file(path))
    return result, statuses


@pytest.fixture(scope="module")
def exports(tmp_path_factory):
    """Every case exported with ``workbench export --json``, built, flown in C and in Python."""
    assert not missing_tools(), "gcc and make are needed (scripts/test.sh installs them)"
    root = tmp_path_factory.mktemp("export")
    cases = {}
    for case in ALL:
        name = "_".join(case)
        path = root / f"{name}.toml"
        path.write_text(scenario_text(*case))
        out = root / name
        code, stdout, stderr = _cli("export", str(path), "--out", str(out), "--json")
        assert code == 0, stderr
        build(out)
        result, statuses = python_run(path)
        cases[case] = {"path": path, "out": out, "info": json.loads(stdout),
                                    "flight": fly(out), "python": result,
                                    "statuses": statuses}
    return cases


@pytest.mark.slow  # builds and flies nine exports (the module fixture)
@pytest.mark.parametrize("key", ALL, ids="-".join)
def test_closed_loop_in_c_flies_what_workbench_run_flies(exports, key):
    case, controller = exports[key], key[1]
    flight, py = case["flight"], case["python"]
    m = py.model
    assert flight.returncode == 0 and py.status == "ok", flight.message
    assert flight.header == ["t", *m.state_names, *m.input_names]  # the CSV contract
    assert flight.rows.shape == (len(py.sim.t), 1 + m.n_states + m.n_inputs)
    np.testing.assert_allclose(flight.column("t"), py.sim.t, atol=1e-9)
    half = m.n_states // 2  # positions and angles; the second half holds their rates
    for i, name in enumerate(m.state_names[:half]):
        tol = ANGLE_TOL if m.is_angle(name) else POSITION_TOL
        gap = np.abs(flight.column(name) - py.sim.x[:, i]).max()
        assert gap <= tol, (name, gap)
    for j, name in enumerate(m.input_names):
        gap = np.abs(flight.column(name) - py.sim.u[:, j]).max()
        assert gap <= INPUT_TOL, (name, gap)
    if controller == "lqr":  # a law: no QP, status 0 at every output sample
        assert {s["status"] for s in flight.steps} == {"0"}
    else:
        assert [s["status_text"] for s in flight.steps] == case["statuses"]
        assert len(case["statuses"]) == round(DURATION / py.scenario.sample_time)
        moved = np.ptp(py.sim.u, axis=0).max()
        assert moved > 20 * INPUT_TOL  # it means something: the inputs moved that much more


@pytest.mark.slow  # builds and flies nine exports (the module fixture)
@pytest.mark.parametrize("model", list(WEIGHTS))
def test_the_first_ampc_qp_agrees_with_the_python_qp(exports, model, tmp_path):
    case = exports[model, "ampc"]
    out = case["out"]
    driver = tmp_path / "first_qp.c"
    driver.write_text(FIRST_QP)
    exe = tmp_path / "first_qp"
    subprocess.run(["cc", "-std=c99", "-O2", f"-I{out}", str(driver), str(out / "libcontroller.a"),
                    "-lm", "-o", str(exe)], check=True, capture_output=True)
    for shift in (0.0, 1.5):  # the scenario's reference, and one the step is handed anew
        numbers = np.array(subprocess.run([str(exe), repr(shift)], check=True,
                                          capture_output=True, text=True).stdout.split(), float)
        s = engine.setup(Scenario.from_file(case["path"]))
        ctrl = s.controller
        if shift:
            ctrl.set_reference(s.x_ref + shift * np.eye(ctrl.n)[0])
        u_py = ctrl.step(0.0, s.x0)
        plan = ctrl.last_plan
        n_x = plan.x.size
        X, U, u_c = numbers[:n_x].reshape(plan.x.shape), numbers[n_x:-ctrl.k], numbers[-ctrl.k:]
        tol = ctrl.solver_settings["eps_abs"]  # OSQP's tolerance (the cold solve's as tight)
        np.testing.assert_allclose(U.reshape(plan.u.shape), plan.u, rtol=0, atol=tol)
        np.testing.assert_allclose(X, plan.x, rtol=0, atol=tol)
        np.testing.assert_allclose(u_c, u_py, rtol=0, atol=tol)
        assert np.abs(plan.u[0] - ctrl.u_e).max() > 0.1  # a real first move, not the trim
        if not shift:
            first = plan.x.copy()
    assert np.abs(plan.x[-1, 0] - first[-1, 0]) > 0.5  # the new reference moved the plan


FIRST_QP = r"""
#include <stdio.h>
#include <stdlib.h>
#include "controller.h"
#include "scenario.h"

int main(int argc, char **argv) {
    static double X[CONTROLLER_HORIZON * NX], U[CONTROLLER_MOVES * NU];
    double u[NU], ref[NX];
    int i;
    for (i = 0; i < NX; i++) ref[i] = x_reference[i];
    if (argc > 1) ref[0] += atof(argv[1]);  /* the first state (x) moved by argv[1] */
    controller_init();
    controller_step(x_init, ref, u);
    if (!controller_plan(X, U)) return 1;
    for (i = 0; i < CONTROLLER_HORIZON * NX; i++) printf("%.17g\n", X[i]);
    for (i = 0; i < CONTROLLER_MOVES * NU; i++) printf("%.17g\n", U[i]);
    for (i = 0; i < NU; i++) printf("%.17g\n", u[i]);
    return 0;
}
"""

COUNT_ALLOC = r"""
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include "controller.h"
#include "scenario.h"

/* Linked with -Wl,--wrap=malloc,...: every allocation of the program and the library
   passes through here. */
void *__real_malloc(size_t n);
void *__real_calloc(size_t n, size_t m);
void *__real_realloc(void *p, size_t n);
static volatile long calls;
void *__wrap_malloc(size_t n) { calls++; return __real_malloc(n); }
void *__wrap_calloc(size_t n, size_t m) { calls++; return __real_calloc(n, m); }
void *__wrap_realloc(void *p, size_t n) { calls++; return __real_realloc(p, n); }

#define STEPS 30

int main(void) {
    static double first[STEPS][NU], ref[CONTROLLER_REF_ROWS * NX];
    double x[NX], u[NU], gap = 0.0;
    long during = 0, before, probe;
    int flight, k, j;
    for (k = 0; k < CONTROLLER_REF_ROWS; k++) memcpy(ref + k * NX, x_reference, sizeof x);
    for (flight = 0; flight < 2; flight++) {  /* a second flight after controller_init() */
        controller_init();
        before = calls;
        for (k = 0; k < STEPS; k++) {
            memcpy(x, x_init, sizeof x);
            x[0] += 0.01 * k;
            controller_step(x, ref, u);
            for (j = 0; j < NU; j++) {
                if (flight == 0) first[k][j] = u[j];
                else if (fabs(u[j] - first[k][j]) > gap) gap = fabs(u[j] - first[k][j]);
            }
        }
        during += calls - before;
    }
    before = calls;
    {
        void *volatile p = malloc(16);  /* the probe: the counter sees an allocation */
        free(p);
    }
    probe = calls - before;
    printf("%ld %ld %.17g\n", during, probe, gap);
    return 0;
}
"""

ALLOCATORS = {"malloc", "calloc", "realloc", "free", "aligned_alloc", "posix_memalign"}
LIBM_AND_MEMORY = {"sin", "cos", "sincos", "tan", "sqrt", "pow", "exp", "log", "log2", "ldexp",
                   "fabs", "ceil", "floor", "atan2", "memcpy", "memset", "memmove"}


@pytest.mark.slow  # builds and flies nine exports (the module fixture)
@pytest.mark.parametrize("key", ALL, ids="-".join)
def test_the_step_allocates_nothing_and_needs_only_libm(exports, key, tmp_path):
    out = exports[key]["out"]
    driver = tmp_path / "count_alloc.c"
    driver.write_text(COUNT_ALLOC)
    exe = tmp_path / "count_alloc"
    subprocess.run(["cc", "-std=c99", "-O2", f"-I{out}", str(driver), str(out / "libcontroller.a"),
                    "-lm", "-Wl,--wrap=malloc", "-Wl,--wrap=calloc", "-Wl,--wrap=realloc",
                    "-o", str(exe)], check=True, capture_output=True)
    during, probe, gap = subprocess.run([str(exe)], check=True, capture_output=True,
                                        text=True).stdout.split()
    assert int(probe) == 1  # the counter works
    assert int(during) == 0  # 60 steps, two flights: no allocation
    assert float(gap) <= 1e-6  # controller_init() starts the same flight again
    # The library itself: no allocator referenced at all, nothing beyond libm and memcpy.
    nm = subprocess.run(["nm", str(out / "libcontroller.a")], check=True, capture_output=True,
                        text=True).stdout.split("\n")
    defined = {line.split()[-1] for line in nm if len(line.split()) == 3}
    undefined = {line.split()[-1] for line in nm if line.split()[:1] == ["U"]}
    external = undefined - defined
    assert not external & ALLOCATORS, external & ALLOCATORS
    assert external <= LIBM_AND_MEMORY, external - LIBM_AND_MEMORY


@pytest.mark.slow  # builds and flies nine exports (the module fixture)
def test_json_lists_what_was_written_and_the_problems_size(exports):
    for (model, controller, *world), case in exports.items():
        info, out = case["info"], case["out"]
        assert info["problem"]["reference"] == {(): "set point", ("previewed",): "previewed"}.get(
            tuple(world), "moving")
        assert info["model"] == model and info["controller"] == controller
        assert {"controller.h", "controller.c", "Makefile", "README.md", "closed_loop.c",
                "model.c", "scenario.toml"} <= set(info["files"])
        assert all((out / name).is_file() for name in info["files"])
        assert (out / "libcontroller.a").is_file() and (out / "closed_loop").is_file()
        p = info["problem"]
        s = engine.setup(Scenario.from_file(case["path"]))
        assert (p["n_states"], p["n_inputs"]) == (s.model.n_states, s.model.n_inputs)
        if controller == "lqr":
            assert p["sample_time"] is None and "n_var" not in p
        else:
            L = s.controller.layout
            assert (p["Np"], p["Nc"], p["n_var"], p["n_con"]) == (L.Np, L.Nc, L.n_var, L.n_con)
            assert p["nnz_A"] == s.controller.qp.A.nnz and p["osqp_parameters"] == "matrices"
            assert "osqp/ctrl_workspace.c" in info["files"]
        # The tuning exported is the scenario's: the copy in DIR runs to the same result.
        again = engine.run(Scenario.from_file(out / "scenario.toml"))
        np.testing.assert_array_equal(again.sim.u, case["python"].sim.u)


@pytest.mark.slow  # builds and flies nine exports (the module fixture)
def test_the_readme_in_dir_documents_the_api_and_the_orders(exports):
    for (model, controller, *world), case in exports.items():
        text = (case["out"] / "README.md").read_text()
        m = case["python"].model
        previewed = world == ["previewed"]
        ref = "CONTROLLER_REF_ROWS * NX" if previewed else "NX"
        signature = f"controller_step(const double x[NX], const double ref[{ref}], double u[NU])"
        header = (case["out"] / "controller.h").read_text()
        assert signature in text and signature in header
        assert ", ".join(m.state_names) in text and ", ".join(m.input_names) in text
        assert f"#define NX {m.n_states}" in header and f"#define NU {m.n_inputs}" in header
        assert ("the step takes the reference over the horizon instead" in text) == previewed


@pytest.mark.parametrize("text,field", [
    ('model = "birotor_appendage"\ncontroller = "nmpc"\n', "controller"),
    ('model = "birotor_appendage"\ncontroller = "clqr"\n', "controller"),
    ('model = "birotor_appendage"\ncontroller = "ampc_ltv"\n', "controller"),
    ('model = "birotor_appendage"\ncontroller = "pid"\n', "controller"),
    ('model = "birotor_appendage"\ncontroller = "mpc"\n[params]\njoint_stop = true\n',
     "params.joint_stop"),
    ('model = "birotor_appendage"\ncontroller = "ampc"\n[[disturbances]]\nkind = "gust"\n'
     'axis = "x"\nstart = 1.0\nduration = 0.5\nmagnitude = 2.0\n', "disturbances"),
    ('model = "birotor_appendage"\ncontroller = "mpc"\n[noise]\nx = 0.01\n', "noise"),
])
def test_bad_input_exits_2_naming_the_field(text, field, tmp_path):
    path = tmp_path / "bad.toml"
    path.write_text(text)
    code, _, err = _cli("export", str(path), "--out", str(tmp_path / "out"))
    assert code == 2 and err.startswith(f"error: {field}: "), err
    assert len(err.strip().splitlines()) == 1
    assert not (tmp_path / "out").exists()  # refused before anything is written


def test_out_that_is_a_file_exits_2_naming_out(tmp_path):
    path = tmp_path / "ok.toml"
    path.write_text('model = "birotor"\nduration = 1.0\n')
    (tmp_path / "taken").write_text("")
    code, _, err = _cli("export", str(path), "--out", str(tmp_path / "taken"))
    assert code == 2 and err.startswith("error: --out: "), err


def test_disturbances_noise_or_an_estimator_are_refused_naming_the_key():
    # The example's plant has no disturbance schedule and the step reads the state it is
    # handed: such a scenario is refused, naming the key.
    for key, value in (("disturbances", [{"kind": "gust", "axis": "x", "start": 1.0,
                                          "duration": 0.5, "magnitude": 2.0}]),
                       ("noise", {"x": 0.01}), ("estimator", {"kind": "kalman"})):
        scn = Scenario(model="birotor_appendage", controller="ampc")
        setattr(scn, key, value)
        with pytest.raises(ConfigError) as err:
            check_exportable(scn)
        assert err.value.field == key
    check_exportable(Scenario(model="birotor_appendage", controller="ampc",
                              reference={"x": 1.0}))  # a set point exports


def test_a_browser_export_is_accepted_as_the_scenario(tmp_path):
    """The GUI's session file (settings + results, ``{"scenario": …}``) exports like the
    scenario it holds."""
    scn = Scenario.from_text(scenario_text("birotor_appendage", "lqr"))
    doc = tmp_path / "workbench-session.json"
    doc.write_text(json.dumps({"scenario": scn.to_dict(), "result": None}))
    code, stdout, err = _cli("export", str(doc), "--out", str(tmp_path / "out"), "--json")
    assert code == 0, err
    assert Scenario.from_file(tmp_path / "out" / "scenario.toml").to_dict() == scn.to_dict()
