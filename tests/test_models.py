"""The four vehicle models: generated code, exact Jacobians, trims, reference matrices."""

import math
from pathlib import Path

import numpy as np
import pytest

import models
from models import codegen

RNG = np.random.default_rng(20261213)


INPUT_SPREAD = {"U1": 5.0, "U2": 0.5, "U3": 0.5, "U4": 0.05}
"""Within the rotors' range: beyond it a rotor speed clamps at 0 and f has a kink."""


def random_point(m):
    x_e, u_e = m.hover()
    x = x_e + RNG.uniform(-0.6, 0.6, m.n_states)
    spread = np.array([INPUT_SPREAD.get(n, 0.5) for n in m.input_names])
    u = u_e * RNG.uniform(0.8, 1.2, m.n_inputs) + RNG.uniform(-1, 1, m.n_inputs) * spread
    return x, u


@pytest.mark.slow
@pytest.mark.parametrize("name", models.NAMES)
def test_generated_code_is_up_to_date(name):
    path = Path(codegen.__file__).with_name("_generated") / f"{name}.py"
    assert path.read_text() == codegen.generate(name), "run: python -m models.codegen"


@pytest.mark.parametrize("preset", models.PRESETS)
@pytest.mark.parametrize("name", models.NAMES)
def test_jacobians_match_central_differences(name, preset):
    m = models.get(name, preset)
    for _ in range(20):
        x, u = random_point(m)
        A, B = m.linearize(x, u)
        h = 1e-6
        A_fd = np.column_stack([(m.f(x + h * e, u) - m.f(x - h * e, u)) / (2 * h)
                                for e in np.eye(m.n_states)])
        B_fd = np.column_stack([(m.f(x, u + h * e) - m.f(x, u - h * e)) / (2 * h)
                                for e in np.eye(m.n_inputs)])
        scale = max(1.0, np.abs(A).max(), np.abs(B).max())
        assert np.abs(A - A_fd).max() / scale < 1e-6
        assert np.abs(B - B_fd).max() / scale < 1e-6


@pytest.mark.parametrize("preset", models.PRESETS)
@pytest.mark.parametrize("name", models.NAMES)
def test_hover_is_an_equilibrium(name, preset):
    m = models.get(name, preset)
    x_e, u_e = m.hover()
    assert np.abs(m.f(x_e, u_e)).max() < 1e-12
    d = m.discretize()
    assert np.allclose(d.Ad @ x_e + d.Bd @ u_e + d.dd, x_e, atol=1e-12)


def test_affine_term_off_equilibrium_is_exact_at_the_point():
    m = models.get("birotor_appendage")
    x, u = random_point(m)
    A, B, d = m.affine(x, u)
    assert np.allclose(A @ x + B @ u + d, m.f(x, u), atol=1e-12)


# spec Appendix A.1 (reproduces (4.2)) and A.2 (reproduces (4.4))
A1 = np.array([
    [1, 0, -0.0122625, 0.05, 0, -0.000204375, 1.001838e-05, -1.001838e-05],
    [0, 1, 0, 0, 0.05, 0, 0.0005555556, 0.0005555556],
    [0, 0, 1, 0, 0, 0.05, -0.004901961, 0.004901961],
    [0, 0, -0.4905, 1, 0, -0.0122625, 0.0008014706, -0.0008014706],
    [0, 0, 0, 0, 1, 0, 0.02222222, 0.02222222],
    [0, 0, 0, 0, 0, 1, -0.1960784, 0.1960784]])
A2 = np.array([
    [1, 0, -0.01813897, 0.005876468, 0.05, 0, -0.0003040056, 9.963056e-05, 2.980391e-05, -2.980391e-05, -0.005324697],  # noqa: E501 (printed table)
    [0, 1, 0, 0, 0, 0.05, 0, 0, 0.0005555556, 0.0005555556, 0],
    [0, 0, 0.9685424, 0.03145756, 0, 0, 0.04946906, 0.0005309368, -0.007274372, 0.007274372, -0.02850385],  # noqa: E501 (printed table)
    [0, 0, 0.1502972, 0.8497028, 0, 0, 0.002536698, 0.0474633, 0.006977553, -0.006977553, 0.1361851],  # noqa: E501 (printed table)
    [0, 0, -0.7154948, 0.2249948, 1, 0, -0.01813897, 0.005876468, 0.00237433, -0.00237433, -0.2038689],  # noqa: E501 (printed table)
    [0, 0, 0, 0, 0, 1, 0, 0, 0.02222222, 0.02222222, 0],
    [0, 0, -1.218723, 1.218723, 0, 0, 0.9685424, 0.03145756, -0.2878713, 0.2878713, -1.104291],
    [0, 0, 5.822788, -5.822788, 0, 0, 0.1502972, 0.8497028, 0.2642741, -0.2642741, 5.276057]])


def close(a, b):
    """Appendix A is printed to 7 significant digits."""
    return np.all(np.abs(a - b) <= 1e-6 * np.abs(b) + 5e-9)


def test_birotor_discrete_matches_appendix_a1():
    d = models.get("birotor", "thesis").design.discretize()
    assert close(np.hstack([d.Ad, d.Bd]), A1)


def test_birotor_appendage_discrete_matches_appendix_a2():
    d = models.get("birotor_appendage", "thesis").discretize()
    assert close(np.hstack([d.Ad, d.Bd]), A2)


def test_joint_reaction_changes_the_torque_column():
    """Thesis-notes §18: with the reaction on the body B_d(θ̇1, τ) = −2.256 instead of −1.104."""
    d = models.get("birotor_appendage", "consistent").discretize()
    assert d.Bd[6, 2] == pytest.approx(-2.256, abs=1e-3)


def test_quadrotor_b_matches_appendix_a3():
    m = models.get("quadrotor", "thesis").design
    assert m.params["M"] == 1.7
    Bd = m.discretize().Bd
    s = m.state_index
    expect = {("x", 2): -0.0001786495, ("y", 1): 0.0001786495, ("z", 0): -0.0007352941,
              ("phi", 1): 0.08741259, ("theta", 2): 0.08741259, ("psi", 3): 0.04528986,
              ("vx", 2): -0.01429196, ("vy", 1): 0.01429196, ("vz", 0): -0.02941176,
              ("p", 1): 3.496503, ("q", 2): 3.496503, ("r", 3): 1.811594}
    for (state, j), v in expect.items():
        assert Bd[s(state), j] == pytest.approx(v, rel=1e-6)
    assert np.count_nonzero(np.abs(Bd) > 1e-12) == len(expect)


def test_quadrotor_appendage_matches_appendix_a4():
    m = models.get("quadrotor_appendage", "thesis")
    d = m.discretize()
    s = m.state_index
    a = {("x", "theta"): -0.0182695, ("x", "theta_a"): 0.00600696, ("x", "q"): -0.000305317,
         ("x", "theta_a_dot"): 0.000100942, ("y", "phi_a"): -0.00600696,
         ("phi_a", "phi"): 0.120139, ("phi_a", "p"): 0.00201883, ("phi_a", "phi_a_dot"): 0.0479812,
         ("vx", "theta"): -0.725848, ("vx", "theta_a"): 0.235348, ("vy", "phi_a"): -0.235348,
         ("phi_a_dot", "phi"): 4.70695, ("phi_a_dot", "phi_a"): -4.70695,
         ("theta_a_dot", "q"): 0.120139, ("phi_a", "phi_a"): 0.879861,
         ("theta_a_dot", "theta_a_dot"): 0.879861}
    for (r, c), v in a.items():
        assert d.Ad[s(r), s(c)] == pytest.approx(v, rel=2e-5)
    b = {("x", "tau_ay"): -0.00544294, ("y", "tau_ax"): 0.00544294, ("z", "U1"): -0.000555556,
         ("phi_a", "U2"): 0.00177195, ("phi_a", "tau_ax"): 0.108859, ("vx", "tau_ay"): -0.21325,
         ("vz", "U1"): -0.0222222, ("phi_a_dot", "U2"): 0.141177,
         ("theta_a_dot", "tau_ay"): 4.26499}
    for (r, c), v in b.items():
        assert d.Bd[s(r), m.input_index(c)] == pytest.approx(v, rel=2e-5)


def test_hover_continuous_p2_matches_spec_5_5():
    m = models.get("birotor_appendage")
    A, B = m.linearize()
    assert A[4, 2:4] == pytest.approx([-14.715, 4.905])
    assert A[6, 2:4] == pytest.approx([-25.96765, 25.96765], rel=1e-6)
    assert A[7, 2:4] == pytest.approx([124.06765, -124.06765], rel=1e-6)
    assert B[7] == pytest.approx([5.88235, -5.88235, 112.4183], rel=1e-5)
    # undamped pendulum mode at ±12.249j (thesis-notes §3.3)
    assert np.max(np.abs(np.linalg.eigvals(A).imag)) == pytest.approx(12.249, abs=1e-3)


@pytest.mark.slow
def test_p2_equations_agree_with_an_independent_lagrange_derivation():
    """Derive P2 from its energies (thesis-notes §5.2) with sympy and compare accelerations."""
    import sympy as sp
    t = sp.symbols("t")
    M, m_, I, L, h, l, g = 1.5, 0.75, 0.0425, 0.5, 0.3, 0.15, 9.81
    qs = [sp.Function(n)(t) for n in ("x", "z", "th1", "th2")]
    x, z, t1, t2 = qs
    xm = x - l * sp.cos(t2) + h / 2 * sp.sin(t1)
    zm = z - l * sp.sin(t2) - h / 2 * sp.cos(t1)
    T = (M * (x.diff(t) ** 2 + z.diff(t) ** 2) + I * t1.diff(t) ** 2
         + m_ * (xm.diff(t) ** 2 + zm.diff(t) ** 2)) / 2
    V = M * g * z + m_ * g * zm
    F1, F2, tau = sp.symbols("F1 F2 tau")
    Q = [-(F1 + F2) * sp.sin(t1), (F1 + F2) * sp.cos(t1), (F2 - F1) * L / 2, tau]
    Lag = T - V
    eqs = [sp.diff(Lag.diff(q.diff(t)), t) - Lag.diff(q) - Qi for q, Qi in zip(qs, Q)]
    acc = sp.symbols("a0:4")
    vel = sp.symbols("v0:4")
    pos = sp.symbols("p0:4")
    subs = {}
    for q, a, v, p in zip(qs, acc, vel, pos):
        subs[q.diff(t, 2)] = a
    for q, v in zip(qs, vel):
        subs[q.diff(t)] = v
    lin = [e.subs(subs) for e in eqs]
    lin = [e.subs(dict(zip(qs, pos))) for e in lin]
    sol = sp.solve(lin, acc, dict=True)[0]
    model = models.get("birotor_appendage", "thesis")
    for _ in range(5):
        xs, us = random_point(model)
        vals = {**dict(zip(pos, xs[:4])), **dict(zip(vel, xs[4:])),
                F1: us[0], F2: us[1], tau: us[2]}
        ref = [float(sol[a].subs(vals)) for a in acc]
        assert model.f(xs, us)[4:] == pytest.approx(ref, rel=1e-9, abs=1e-9)


def test_corrected_appendage_sign_body_accelerating_in_y_increases_phi_a():
    """Thesis-notes §7.3: thrust tilted towards +y accelerates the body in +y and must swing the
    pendulum towards −y, i.e. increase φa (the printed (3.36) gets this wrong, E3)."""
    m = models.get("quadrotor_appendage")
    x_e, u_e = m.hover()
    x = x_e.copy()
    x[m.state_index("phi")] = math.radians(5)
    xd = m.f(x, u_e)
    assert xd[m.state_index("vy")] > 0
    assert xd[m.state_index("phi_a_dot")] > 0


def test_presets_and_design_models():
    conv = models.get("birotor", "thesis")
    assert conv.params["M"] == 1.5 and conv.design.params["M"] == pytest.approx(2.25)
    assert conv.design.params["I_M"] == pytest.approx(0.06375)
    cons = models.get("birotor", "consistent")
    assert cons.design is cons
    assert models.get("birotor_appendage", "thesis").params["joint_reaction"] == 0
    assert models.get("birotor_appendage", "consistent").params["joint_reaction"] == 1
    assert models.get("birotor_appendage", joint_reaction=True).params["joint_reaction"] == 1
    q2 = models.get("quadrotor_appendage", m=0.5)
    assert q2.params["I_px"] == pytest.approx(0.5 * 0.15 ** 2)


@pytest.mark.parametrize("kwargs, field", [
    ({"name": "hexacopter"}, "model"),
    ({"name": "birotor", "preset": "fancy"}, "preset"),
    ({"name": "birotor", "M": -1.0}, "params.M"),
    ({"name": "birotor", "M": float("nan")}, "params.M"),
    ({"name": "birotor", "wingspan": 1.0}, "params.wingspan"),
    ({"name": "birotor_appendage", "joint_stop": 2}, "params.joint_stop"),
])
def test_bad_model_parameters_name_the_field(kwargs, field):
    kwargs = dict(kwargs)
    name = kwargs.pop("name")
    with pytest.raises(models.ConfigError) as err:
        models.get(name, **kwargs)
    assert err.value.field == field
