"""Disturbances as generalized forces (thesis-notes §16), checked from first principles.

The momenta are computed here from the positions and velocities of the body's centre of gravity
and of the appendage's point mass (the kinematics of thesis-notes §5.2 and §7), never from the
models' equations of motion: a disturbance wired into the wrong equation, through the wrong
Jacobian or with the wrong mass shows as a wrong momentum change.
"""

from __future__ import annotations

import math

import numpy as np
import pytest
from scipy.integrate import solve_ivp

import models
from controllers import LQR, lqr_gain, simulate
from models import ConfigError, DisturbanceSchedule, Plant
from models.disturbances import EDGE, MIN_CORRELATION_TIME, TURBULENCE_STEP

TS = models.TS
G = models.G
T_KICK = 0.02
"""The impulse falls inside the sample (0, TS), so that the plant must cut the sample there."""
FORCE = ("x", "y", "z")


def schedule(m, *events):
    return DisturbanceSchedule(list(events), m.disturbance_axes)


def impulse(m, axis, magnitude, start=T_KICK):
    return schedule(m, {"kind": "impulse", "axis": axis, "start": start, "magnitude": magnitude})


def moving_state(m):
    """A state well away from hover: tilted, swinging, moving (SI)."""
    x = m.hover()[0].copy()
    offsets = {"x": 0.1, "z": -0.2, "theta1": 0.2, "theta2": 0.3, "x_dot": 0.3, "z_dot": -0.2,
               "theta1_dot": 0.5, "theta2_dot": -0.4,
               "y": 0.05, "phi": 0.1, "theta": -0.15, "psi": 0.3, "phi_a": 0.2, "theta_a": -0.1,
               "vx": 0.3, "vy": -0.2, "vz": 0.1, "p": 0.2, "q": -0.1, "r": 0.05,
               "phi_a_dot": 0.3, "theta_a_dot": -0.2}
    for name, dv in offsets.items():
        if name in m.state_names:
            x[m.state_index(name)] += dv
    return x


def inputs(m, which):
    """``hover``: the trim input held (thrust balancing weight); ``free``: no input at all."""
    return m.hover()[1].copy() if which == "hover" else np.zeros(m.n_inputs)


# -- first-principles mechanics --------------------------------------------------------
def rotation(phi, theta, psi):
    """C_B^E = R_z(ψ) R_y(θ) R_x(φ) (thesis-notes §2.2)."""
    cf, sf, ct, st, cp, sp_ = (math.cos(phi), math.sin(phi), math.cos(theta), math.sin(theta),
                               math.cos(psi), math.sin(psi))
    rz = np.array([[cp, -sp_, 0], [sp_, cp, 0], [0, 0, 1]])
    ry = np.array([[ct, 0, st], [0, 1, 0], [-st, 0, ct]])
    rx = np.array([[1, 0, 0], [0, cf, -sf], [0, sf, cf]])
    return rz @ ry @ rx


def masses(m, x):
    """[(mass, position, velocity)] of the body's CG and the appendage's point mass: (x, z)
    in the planar models, Earth (x, y, z) in 3-D."""
    P, v = m.params, dict(zip(m.state_names, x))
    if m.spec.planar:
        out = [(P["M"], np.array([v["x"], v["z"]]), np.array([v["x_dot"], v["z_dot"]]))]
        if "theta2" in v:
            l, h, t1, t2, w1, w2 = P["l"], P["h"], v["theta1"], v["theta2"], v["theta1_dot"], \
                v["theta2_dot"]
            r = out[0][1] + np.array([-l * math.cos(t2) + h / 2 * math.sin(t1),
                                      -l * math.sin(t2) - h / 2 * math.cos(t1)])
            vel = out[0][2] + np.array([l * math.sin(t2) * w2 + h / 2 * math.cos(t1) * w1,
                                        -l * math.cos(t2) * w2 + h / 2 * math.sin(t1) * w1])
            out.append((P["m"], r, vel))
        return out
    out = [(P["M"], np.array([v["x"], v["y"], v["z"]]), np.array([v["vx"], v["vy"], v["vz"]]))]
    if "phi_a" in v:
        pa, ta, wa, wt, l = v["phi_a"], v["theta_a"], v["phi_a_dot"], v["theta_a_dot"], P["l"]
        e = np.array([math.sin(ta) * math.cos(pa), -math.sin(pa), math.cos(ta) * math.cos(pa)])
        de_dpa = np.array([-math.sin(ta) * math.sin(pa), -math.cos(pa),
                           -math.cos(ta) * math.sin(pa)])
        de_dta = np.array([math.cos(ta) * math.cos(pa), 0.0, -math.sin(ta) * math.cos(pa)])
        out.append((P["m"], out[0][1] + l * e, out[0][2] + l * (de_dpa * wa + de_dta * wt)))
    return out


def linear_momentum(m, x):
    return sum(mass * vel for mass, _, vel in masses(m, x))


def cross2(r, f):
    """z-less planar cross product: positive counter-clockwise with x right, z up (θ1's sense)."""
    return r[0] * f[1] - r[1] * f[0]


def planar_angular_momentum(m, x, about=(0.0, 0.0)):
    """Body spin plus the moment of momentum of both masses about a point fixed in space."""
    o = np.asarray(about)
    spin = m.params["I_M"] * x[m.state_index("theta1_dot")]
    return spin + sum(mass * cross2(r - o, vel) for mass, r, vel in masses(m, x))


def planar_angular_momentum_about_cm(m, x):
    parts = masses(m, x)
    total = sum(mass for mass, _, _ in parts)
    r_cm = sum(mass * r for mass, r, _ in parts) / total
    v_cm = sum(mass * v for mass, _, v in parts) / total
    spin = m.params["I_M"] * x[m.state_index("theta1_dot")]
    return spin + sum(mass * cross2(r - r_cm, v - v_cm) for mass, r, v in parts)


def spatial_angular_momentum(m, x):
    """Angular momentum about the Earth origin (3-D): both masses' moments of momentum plus
    the body's spin J·ω turned into E."""
    R = rotation(*(x[m.state_index(n)] for n in ("phi", "theta", "psi")))
    return R @ body_spin(m, x) + sum(mass * np.cross(r, v) for mass, r, v in masses(m, x))


def body_spin(m, x):
    """J·ω of the body in body axes (kg·m²/s)."""
    P = m.params
    return np.array([P["J_xx"], P["J_yy"], P["J_zz"]]) * x[[m.state_index(n)
                                                            for n in ("p", "q", "r")]]


def external_force(m, x, u):
    """Thrust plus gravity on the whole vehicle (N), from the rotors' known directions."""
    parts = masses(m, x)
    weight = sum(mass for mass, _, _ in parts) * G
    if m.spec.planar:
        t1 = x[m.state_index("theta1")]
        return (u[0] + u[1]) * np.array([-math.sin(t1), math.cos(t1)]) - np.array([0, weight])
    phi, theta, psi = (x[m.state_index(n)] for n in ("phi", "theta", "psi"))
    return -u[0] * rotation(phi, theta, psi)[:, 2] + np.array([0, 0, weight])


def planar_external_moment(m, x, u):
    """Moment about the origin (N·m) of thrust (at the rotors, ±L/2 along the body axis),
    gravity, and — in the thesis' model, where the joint torque has no reaction (E2) — τ."""
    P = m.params
    parts = masses(m, x)
    t1 = x[m.state_index("theta1")]
    thrust = (u[0] + u[1]) * np.array([-math.sin(t1), math.cos(t1)])
    moment = cross2(parts[0][1], thrust) + (u[1] - u[0]) * P["L"] / 2
    moment += sum(-mass * G * r[0] for mass, r, _ in parts)
    if "tau" in m.input_names:
        moment += u[2] * (1.0 - P["joint_reaction"])
    return moment


def fine_run(m, plant, x0, u, t_end=TS, dt=1e-3):
    """States every dt (1 ms) from t = 0, for the integrals of the bounds."""
    xs, x = [np.array(x0, float)], list(x0)
    for k in range(int(round(t_end / dt))):
        x = plant.hold(x, u, dt, substeps=1, t=k * dt)
        xs.append(np.array(x))
    return xs


def integral_of_difference(values_a, values_b, dt=1e-3):
    """∫|a − b| dt by the trapezoid rule (a, b sampled every dt)."""
    d = [float(np.linalg.norm(np.atleast_1d(a - b))) for a, b in zip(values_a, values_b)]
    return dt * (sum(d) - 0.5 * (d[0] + d[-1]))


def axis_cases():
    return [(name, axis) for name in models.NAMES
            for axis in models.SPECS[name].disturbance_axes]


def unit(m, axis, magnitude):
    w = np.zeros(len(m.disturbance_axes))
    w[m.disturbance_axes.index(axis)] = magnitude
    return w


MAGNITUDE = {"force": 0.2, "torque": 0.005}
"""N·s and N·m·s: a velocity change of ~0.1 m/s and a rate change of ~0.1–0.35 rad/s."""


def magnitude(axis):
    return MAGNITUDE["force" if axis in FORCE else "torque"]


# -- the equations ---------------------------------------------------------------------
@pytest.mark.parametrize("preset", models.PRESETS)
@pytest.mark.parametrize("name", models.NAMES)
def test_the_wrench_is_affine_and_zero_gives_the_undisturbed_equations(name, preset):
    m = models.get(name, preset)
    rng = np.random.default_rng(7)
    n_w = len(m.disturbance_axes)
    for _ in range(5):
        x = moving_state(m) + rng.uniform(-0.1, 0.1, m.n_states)
        u = m.hover()[1] * rng.uniform(0.9, 1.1, m.n_inputs)
        w1, w2 = rng.normal(size=n_w), rng.normal(size=n_w)
        f0 = m.f_w(x, u, np.zeros(n_w))
        assert f0 == pytest.approx(m.f(x, u), rel=1e-12, abs=1e-12)
        E = m.disturbance_matrix(x, u)
        assert m.f_w(x, u, w1 + 2 * w2) == pytest.approx(f0 + E @ (w1 + 2 * w2), abs=1e-10)
        half = m.n_states // 2
        assert np.all(E[:half] == 0), "a wrench moves no position directly"


# -- impulses --------------------------------------------------------------------------
@pytest.mark.parametrize("preset", models.PRESETS)
@pytest.mark.parametrize("name, axis", axis_cases())
def test_an_impulse_changes_the_momenta_at_once_by_itself(name, axis, preset):
    """At the instant of an impulse J (force at the body's CG, or torque on the body) the
    total linear momentum jumps by the force part, the total angular momentum about a fixed
    point by r_CG × J_force + J_torque (planar), the body's J·ω by J_torque (3-D, the gimbal is
    at the CG); positions do not move. Exact: only rounding is allowed."""
    m = models.get(name, preset)
    x, u = moving_state(m), inputs(m, "hover")
    J = unit(m, axis, magnitude(axis))
    after = np.array(Plant(m).kick(x, u, J))
    half = m.n_states // 2
    assert np.array_equal(after[:half], x[:half])
    if len(masses(m, x)) == 2:
        # The appendage hangs from a free joint: the rod passes on an impulse only along
        # itself, so the point mass's velocity changes along the rod or not at all.
        (_, r_b, _), (_, r_m, v_m) = masses(m, x)
        (_, _, _), (_, _, v_m_after) = masses(m, after)
        joint = r_b if not m.spec.planar else r_b + m.params["h"] / 2 * np.array(
            [math.sin(x[m.state_index("theta1")]), -math.cos(x[m.state_index("theta1")])])
        rod = (r_m - joint) / np.linalg.norm(r_m - joint)
        dv = v_m_after - v_m
        across = cross2(dv, rod) if m.spec.planar else np.cross(dv, rod)
        assert np.abs(across).max() < 1e-12
    force = np.array([J[m.disturbance_axes.index(a)] for a in m.disturbance_axes if a in FORCE])
    assert linear_momentum(m, after) - linear_momentum(m, x) == pytest.approx(force, abs=1e-12)
    if m.spec.planar:
        r_cg = masses(m, x)[0][1]
        expect = cross2(r_cg, force) + J[2]
        got = planar_angular_momentum(m, after) - planar_angular_momentum(m, x)
        assert got == pytest.approx(expect, abs=1e-12)
    else:
        got = body_spin(m, after) - body_spin(m, x)
        assert got == pytest.approx(J[3:], abs=1e-12)
        R = rotation(*(x[m.state_index(n)] for n in ("phi", "theta", "psi")))
        r_cg = masses(m, x)[0][1]
        expect = np.cross(r_cg, force) + R @ J[3:]  # body spin in E, plus moments of momentum
        got = spatial_angular_momentum(m, after) - spatial_angular_momentum(m, x)
        assert got == pytest.approx(expect, abs=1e-12)
        if "phi_a" in m.state_names and axis not in FORCE:
            # A torque on the body reaches neither the pendulum nor the CG at once.
            rates = [m.state_index(n) for n in ("vx", "vy", "vz", "phi_a_dot", "theta_a_dot")]
            assert after[rates] == pytest.approx(x[rates], abs=1e-14)


@pytest.mark.parametrize("which", ["hover", "free"])
@pytest.mark.parametrize("name, axis", axis_cases())
def test_an_impulse_changes_the_linear_momentum_by_itself_one_sample_later(name, axis, which):
    """Two runs over one sample TS from the same state with the same held input, one with an
    impulse J at T_KICK inside the sample: their momenta differ by J's force part.

    Tolerance, and why: gravity is the same in both runs and cancels; the held input is the
    same too, but the thrust acts along the attitude, which the impulse changes, so the runs'
    thrust impulses differ by at most ∫|ΔF_thrust| dt over the sample. That integral is taken
    on 1 ms runs of both and doubled (the trapezoid on a smooth integrand is far closer than
    that); 1e-9 N·s covers the integration. With no input ("free") the bound is 1e-9 alone.
    """
    m = models.get(name)
    x0, u = moving_state(m), inputs(m, which)
    J = magnitude(axis)
    a = Plant(m, disturbance=impulse(m, axis, J)).hold(x0, u, TS, substeps=10, t=0.0)
    b = Plant(m).hold(x0, u, TS, substeps=10)
    got = linear_momentum(m, np.array(a)) - linear_momentum(m, np.array(b))
    force_axes = [ax for ax in m.disturbance_axes if ax in FORCE]
    expect = np.array([J if ax == axis else 0.0 for ax in force_axes])
    fa = fine_run(m, Plant(m, disturbance=impulse(m, axis, J)), x0, u)
    fb = fine_run(m, Plant(m), x0, u)
    bound = integral_of_difference([external_force(m, x, u) for x in fa],
                                   [external_force(m, x, u) for x in fb])
    assert np.abs(got - expect).max() <= 2 * bound + 1e-9
    if axis in FORCE:
        assert bound < 0.05 * J  # the bound is tight enough to mean something
    if which == "free":
        assert bound == 0.0


@pytest.mark.parametrize("which", ["hover", "free"])
@pytest.mark.parametrize("preset", models.PRESETS)
@pytest.mark.parametrize("name, axis", [c for c in axis_cases() if "birotor" in c[0]])
def test_an_impulse_changes_the_planar_angular_momentum_one_sample_later(name, axis, preset,
                                                                         which):
    """Total angular momentum of body + point mass about the origin (fixed): an impulse adds
    r_CG × J_force + J_torque. Tolerance as for the linear momentum: twice ∫|ΔM_ext| dt, the
    difference of the external moments (thrust at the rotors, gravity, and the thesis'
    reaction-free joint torque) between the two runs, plus 1e-9."""
    m = models.get(name, preset)
    x0, u = moving_state(m), inputs(m, which)
    J = unit(m, axis, magnitude(axis))
    plant = Plant(m, disturbance=impulse(m, axis, magnitude(axis)))
    a = np.array(plant.hold(x0, u, TS, substeps=10, t=0.0))
    b = np.array(Plant(m).hold(x0, u, TS, substeps=10))
    fa, fb = fine_run(m, plant, x0, u), fine_run(m, Plant(m), x0, u)
    at_kick = fa[int(round(T_KICK / 1e-3))]  # the CG does not move during the impulse
    expect = cross2(masses(m, at_kick)[0][1], J[:2]) + J[2]
    got = planar_angular_momentum(m, a) - planar_angular_momentum(m, b)
    bound = integral_of_difference([planar_external_moment(m, x, u) for x in fa],
                                   [planar_external_moment(m, x, u) for x in fb])
    assert abs(got - expect) <= 2 * bound + 1e-9
    assert bound < 0.1 * max(abs(expect), 1e-3)


@pytest.mark.parametrize("preset", models.PRESETS)
@pytest.mark.parametrize("name, axis", [c for c in axis_cases() if "quadrotor" in c[0]])
def test_an_impulse_changes_the_body_spin_by_its_torque_one_sample_later(name, axis, preset):
    """From hover with the hover input held, the body's J·ω (body axes) one sample after an
    impulse differs from the undisturbed run by exactly the torque part, for every axis.

    Why exactly: Euler's equation J ω̇ = τ_rotors + τ − ω × Jω − ω × h_rotors (+ the joint
    actuators' reaction under ``consistent``); here the rotor moments are zero, the rotors'
    angular momentum h_rotors = J_r U_R vanishes at hover, ω lies along one principal axis
    (so ω × Jω = 0), and the appendage torques are zero, so nothing but the impulse changes
    J·ω. A force at the CG exerts no moment on the body, and the gimbal at the CG transmits
    none (Q2)."""
    m = models.get(name, preset)
    x0, u = m.hover()
    J = unit(m, axis, magnitude(axis))
    a = np.array(Plant(m, disturbance=impulse(m, axis, magnitude(axis))).hold(
        x0, u, TS, substeps=10, t=0.0))
    b = np.array(Plant(m).hold(x0, u, TS, substeps=10))
    assert body_spin(m, a) - body_spin(m, b) == pytest.approx(J[3:], abs=1e-12)


@pytest.mark.parametrize("preset", models.PRESETS)
@pytest.mark.parametrize("axis", ["roll", "pitch", "yaw"])
def test_q2_body_spin_with_driven_appendage_thesis_exact_consistent_feels_the_reaction(axis,
                                                                                    preset):
    """Q2 with the appendage torques τ_ax, τ_ay ≠ 0 held over the sample.

    ``thesis`` (no reaction on the body, E2): the body's rotation is decoupled from the
    appendage, so J·ω still changes by exactly the torque impulse. ``consistent``: the joint
    actuators push back on the body with −C_B^Eᵀ [τ_ax cos θa, τ_ay, −τ_ax sin θa] (thesis-notes
    §7.4), which depends on the attitude the impulse changes, and the body then turns about
    more than one axis (so −ω × Jω of Euler's equation no longer vanishes): J·ω changes by the
    impulse plus the difference of the two runs' ∫(reaction − ω × Jω) dt, computed here from
    0.25 ms runs (to 2 % of that difference, which is itself ~1e-3 of the impulse and must not
    vanish)."""
    m = models.get("quadrotor_appendage", preset)
    x0, u = m.hover()
    u = u.copy()
    u[4:] = [0.02, -0.03]
    J = unit(m, axis, magnitude(axis))
    plant = Plant(m, disturbance=impulse(m, axis, magnitude(axis)))
    a = np.array(plant.hold(x0, u, TS, substeps=10, t=0.0))
    b = np.array(Plant(m).hold(x0, u, TS, substeps=10))
    residual = body_spin(m, a) - body_spin(m, b) - J[3:]
    if preset == "thesis":
        assert np.abs(residual).max() < 1e-12
        return

    def torque(x):
        s = m.state_index
        C = rotation(x[s("phi")], x[s("theta")], x[s("psi")])
        ta = x[s("theta_a")]
        reaction = -C.T @ np.array([u[4] * math.cos(ta), u[5], -u[4] * math.sin(ta)])
        omega = x[[s("p"), s("q"), s("r")]]
        return reaction - np.cross(omega, body_spin(m, x))

    fa, fb = fine_run(m, plant, x0, u, dt=2.5e-4), fine_run(m, Plant(m), x0, u, dt=2.5e-4)
    d = [torque(xa) - torque(xb) for xa, xb in zip(fa, fb)]
    expect = 2.5e-4 * (sum(d) - 0.5 * (d[0] + d[-1]))
    assert np.abs(expect).max() > 1e-6
    assert np.abs(residual - expect).max() < 0.02 * np.abs(expect).max()


# -- steps -----------------------------------------------------------------------------
STEP = {"start": 0.013, "duration": 0.021}
"""Both edges inside the sample, off the RK4 grid: the plant must cut the sample there."""


@pytest.mark.parametrize("name, axis", axis_cases())
def test_a_step_changes_the_momentum_by_force_times_duration(name, axis):
    """Free vehicle (no input: gravity is the only other force, uniform): over one sample,
    a force F held for D changes the linear momentum by F·D + (M + m) g·TS from any state;
    a torque τ held for D changes the angular momentum about the vehicle's centre of mass by
    τ·D (planar: gravity has no moment about the CM; 3-D from hover: the body's J·ω, as in the
    impulse test). Integration error only: 1e-9 (RK4 steps of ≤ 5 ms, cut at both edges)."""
    m = models.get(name)
    F = 1.5 if axis in FORCE else 0.04
    ev = {"kind": "step", "axis": axis, "magnitude": F, **STEP}
    plant = Plant(m, disturbance=schedule(m, ev))
    u = inputs(m, "free")
    total = sum(mass for mass, _, _ in masses(m, moving_state(m)))
    if axis in FORCE:
        x0 = moving_state(m)
        x1 = np.array(plant.hold(x0, u, TS, substeps=10, t=0.0))
        g = np.array([0.0, -G]) if m.spec.planar else np.array([0.0, 0.0, G])
        force_axes = [a for a in m.disturbance_axes if a in FORCE]
        expect = np.array([F * STEP["duration"] if a == axis else 0.0 for a in force_axes])
        got = linear_momentum(m, x1) - linear_momentum(m, x0) - total * g * TS
        assert got == pytest.approx(expect, abs=1e-9)
    elif m.spec.planar:
        x0 = moving_state(m)
        x1 = np.array(plant.hold(x0, u, TS, substeps=10, t=0.0))
        got = planar_angular_momentum_about_cm(m, x1) - planar_angular_momentum_about_cm(m, x0)
        assert got == pytest.approx(F * STEP["duration"], abs=1e-9)
    else:
        x0 = m.hover()[0]
        x1 = np.array(plant.hold(x0, u, TS, substeps=10, t=0.0))
        got = body_spin(m, x1) - body_spin(m, x0)
        assert got == pytest.approx(unit(m, axis, F * STEP["duration"])[3:], abs=1e-9)


def test_a_step_without_duration_stays_on():
    m = models.get("birotor")
    s = schedule(m, {"kind": "step", "axis": "z", "start": 1.0, "magnitude": 2.0})
    w = s.wrench_at([0.5, 1.0, 10.0, 3000.0])
    assert w[:, 1].tolist() == [0.0, 2.0, 2.0, 2.0]
    assert s.breakpoints == (1.0,)


# -- gusts -----------------------------------------------------------------------------
def test_the_gust_has_the_one_minus_cosine_shape_and_its_peak():
    m = models.get("quadrotor")
    start, duration, peak = 2.0, 0.5, -3.0  # a gust from the other side: negative peak
    s = schedule(m, {"kind": "gust", "axis": "y", "start": start, "duration": duration,
                     "magnitude": peak})
    t = start + duration * np.linspace(0.0, 1.0, 1001)
    w = s.wrench_at(t)
    assert np.all(w[:, [0, 2, 3, 4, 5]] == 0)
    y = w[:, 1]
    assert y[0] == 0.0 and y[-1] == 0.0  # zero at both ends (the end itself is outside)
    assert y[500] == pytest.approx(peak, rel=1e-15)  # the peak at mid-duration
    assert np.abs(y).max() == pytest.approx(abs(peak), rel=1e-12)
    assert y == pytest.approx(y[::-1], abs=1e-12)  # symmetric
    assert y[250] == pytest.approx(peak / 2, rel=1e-12)  # half the peak at a quarter
    assert y == pytest.approx(peak * (1 - np.cos(2 * np.pi * (t - start) / duration)) / 2,
                              abs=1e-12)
    assert np.all(s.wrench_at([start - 1e-6, start + duration + 1e-6]) == 0)


def test_the_plant_applies_the_gust():
    """A free P1 under a gust along x: its momentum changes by the gust's integral,
    peak · duration / 2, plus nothing else along x (Simpson's rule in each RK4 step)."""
    m = models.get("birotor")
    s = schedule(m, {"kind": "gust", "axis": "x", "start": 0.1, "duration": 0.3,
                     "magnitude": 2.0})
    plant = Plant(m, disturbance=s)
    x0 = moving_state(m)
    x = list(x0)
    for k in range(10):
        x = plant.hold(x, [0.0, 0.0], TS, substeps=10, t=k * TS)
    got = linear_momentum(m, np.array(x)) - linear_momentum(m, x0)
    assert got[0] == pytest.approx(2.0 * 0.3 / 2, abs=1e-9)


# -- turbulence ------------------------------------------------------------------------
TURB = {"kind": "turbulence", "axis": "x", "start": 0.0, "magnitude": 1.5,
        "correlation_time": 0.05, "seed": 11}


def test_turbulence_has_the_requested_rms_and_correlation_time():
    """1000 s of turbulence of RMS 1.5 N and correlation time τ = 0.05 s, as the plant
    applies it (sampled every 5 ms = τ/10).

    Standard errors at T/τ = 20000 (and measured over 60 seeds while writing this test):
    the RMS sd is √(τ/2T) = 0.5 % (measured 0.5 %), the correlation time from a
    least-squares fit of ln ρ(lag) = −lag/τ over lags up to τ about 1.4 % (measured): the
    10 % band is 20 and 7 standard errors wide. The 1 ms linear interpolation lowers the RMS
    by 0.3 %."""
    m = models.get("birotor")
    plant = Plant(m, disturbance=schedule(m, {**TURB, "duration": 1000.0}))
    dt, tau = 0.005, TURB["correlation_time"]
    t = np.arange(0.0, 1000.0, dt)
    w = plant.applied_disturbance(t)
    assert np.all(w[:, 1:] == 0)
    f = w[:, 0]
    rms = math.sqrt(np.mean(f ** 2))
    assert rms == pytest.approx(1.5, rel=0.10)
    d = f - f.mean()
    spectrum = np.fft.rfft(d, 2 * len(d))
    rho = np.fft.irfft(spectrum * np.conj(spectrum))[:len(d)]
    rho /= rho[0]
    k = int(round(tau / dt))
    lags = dt * np.arange(1, k + 1)
    fitted = -np.sum(lags ** 2) / np.sum(lags * np.log(rho[1:k + 1]))
    assert fitted == pytest.approx(tau, rel=0.10)
    # the process really is coloured: at 3τ the correlation is e⁻³, not 1 or 0
    assert rho[3 * k] == pytest.approx(math.exp(-3), abs=0.03)


def test_turbulence_same_seed_same_series_another_seed_another():
    m = models.get("quadrotor")
    t = np.arange(0.0, 20.0, 0.01)
    run = [schedule(m, {**TURB, "axis": "roll", "duration": 20.0, "seed": seed}).wrench_at(t)
           for seed in (11, 11, 12)]
    assert np.array_equal(run[0], run[1])
    assert np.corrcoef(run[0][:, 3], run[2][:, 3])[0, 1] < 0.2
    longer = schedule(m, {**TURB, "axis": "roll", "duration": 40.0}).wrench_at(t)
    assert np.array_equal(longer, run[0])  # a longer duration only extends the series
    # without a seed, an event takes its index: two unseeded events differ
    two = schedule(m, *[{k: v for k, v in {**TURB, "duration": 20.0, "axis": a}.items()
                         if k != "seed"} for a in ("x", "y")]).wrench_at(t)
    assert np.corrcoef(two[:, 0], two[:, 1])[0, 1] < 0.2


def test_turbulence_is_stationary_from_its_first_sample_and_active_over_its_window():
    m = models.get("birotor")
    firsts = np.array([schedule(m, {**TURB, "start": 3.0, "duration": 0.01, "seed": s})
                       .wrench_at([3.0])[0, 0] for s in range(2000)])
    assert firsts.std() == pytest.approx(1.5, rel=0.05)  # 2000 draws: sd of the sd ≈ 1.6 %
    one = schedule(m, {**TURB, "start": 3.0, "duration": 1.0})
    assert np.all(one.wrench_at([2.999, 4.0, 5.0])[:, 0] == 0)
    assert one.breakpoints == (3.0, 4.0)
    grid = one.series(0)
    knots = one.wrench_at(3.0 + TURBULENCE_STEP * np.arange(10))[:, 0]
    assert knots == pytest.approx(grid[:10], abs=1e-12)  # linear between the grid points


def test_the_plant_applies_turbulence_exactly_over_its_grid():
    """Free P1 under 1 s of turbulence on x, RK4 steps on the turbulence grid: the momentum
    changes by the integral of the applied force (trapezoid on the grid, exact for a
    piecewise-linear force; Simpson's rule in each step is exact too)."""
    m = models.get("birotor")
    plant = Plant(m, disturbance=schedule(m, {**TURB, "start": 0.0, "duration": 1.0}))
    x0 = moving_state(m)
    x1 = np.array(plant.hold(x0, [0.0, 0.0], 1.0, substeps=1000, t=0.0))
    t = np.arange(0.0, 1.0 + 1e-12, TURBULENCE_STEP)
    w = plant.applied_disturbance(t)[:, 0]
    w[-1] = plant.disturbance.series(0)[1000]  # the left limit at the window's end
    integral = TURBULENCE_STEP * (w.sum() - 0.5 * (w[0] + w[-1]))
    got = linear_momentum(m, x1) - linear_momentum(m, x0)
    assert got[0] == pytest.approx(integral, abs=1e-9)
    assert abs(integral) > 1e-3


# -- the plant's bookkeeping -----------------------------------------------------------
class Hover:
    """A sampled controller that holds the trim input."""

    sample_time = TS

    def __init__(self, m):
        self.u = m.hover()[1]

    def step(self, t, x):
        return self.u

    def stats(self):
        return {}


def test_sampled_runs_pass_the_time_and_a_quiet_schedule_changes_nothing():
    m = models.get("birotor_appendage")
    x0 = moving_state(m)
    plain = simulate(Plant(m), Hover(m), x0, 2.0)
    gust = {"kind": "gust", "axis": "x", "start": 1.0, "duration": 0.3, "magnitude": 1.0}
    later = simulate(Plant(m, disturbance=schedule(m, {**gust, "start": 5.0})), Hover(m), x0, 2.0)
    assert np.array_equal(later.x, plain.x)  # bit for bit
    hit = simulate(Plant(m, disturbance=schedule(m, gust)), Hover(m), x0, 2.0)
    before = plain.t <= 1.0 + 1e-12
    assert np.array_equal(hit.x[before], plain.x[before])
    assert np.abs(hit.x[~before] - plain.x[~before]).max() > 1e-3


def test_a_sampled_run_applies_an_impulse_at_its_time():
    """P1 at hover, hover input: an impulse of 0.3 N·s along x at 0.52 s (inside a sample,
    on an output step) gives ẋ = J/M from the next output sample on, nothing before."""
    m = models.get("birotor")
    J = 0.3
    res = simulate(Plant(m, disturbance=impulse(m, "x", J, start=0.52)), Hover(m),
                   m.hover()[0], 1.0)
    xd = res.x[:, m.state_index("x_dot")]
    k = int(round(0.52 / 0.01))
    assert np.all(xd[:k + 1] == 0.0)
    assert xd[k + 1:] == pytest.approx(J / m.params["M"], rel=1e-12)


def test_an_impulse_on_an_interval_edge_is_applied_exactly_once():
    m = models.get("birotor")
    plant = Plant(m, disturbance=impulse(m, "z", 0.3, start=0.3))
    x = list(m.hover()[0])
    for k in range(60):  # 0.01 s holds: 0.3 is an edge, reached by rounding from both sides
        x = plant.hold(x, [0.0, 0.0], 0.01, substeps=2, t=k * 0.01)
    assert x[m.state_index("z_dot")] == pytest.approx(0.3 / m.params["M"] - G * 0.6, abs=1e-12)


def test_hold_needs_the_time_with_a_disturbance_and_the_axes_must_match():
    m = models.get("birotor")
    plant = Plant(m, disturbance=impulse(m, "x", 0.1))
    with pytest.raises(ValueError, match="start time"):
        plant.hold(m.hover()[0], m.hover()[1], TS)
    q = models.get("quadrotor")
    with pytest.raises(ValueError, match="axes"):
        Plant(q, disturbance=impulse(m, "x", 0.1))
    assert Plant(m).applied_disturbance([0.0, 1.0]).shape == (2, 3)
    assert not np.any(Plant(m).applied_disturbance([0.0, 1.0]))


def test_the_linear_plant_takes_the_disturbance_through_the_hover_jacobian():
    m = models.get("birotor_appendage")
    E = m.disturbance_matrix()
    plant = Plant(m, "linear", disturbance=schedule(
        m, {"kind": "step", "axis": "z", "start": 0.0, "magnitude": 2.0},
        {"kind": "impulse", "axis": "x", "start": 0.0, "magnitude": 0.1}))
    x_e, u_e = m.hover()
    x1 = np.array(plant.hold(x_e, u_e, 0.2, substeps=40, t=0.0))
    # vertical: ż = (2 N / (M + m))·t, the impulse along x gives ẋ = 0.1/M (rod vertical:
    # the horizontal impulse does not reach the point mass at once)
    assert E[m.state_index("z_dot"), 1] == pytest.approx(1 / (m.params["M"] + m.params["m"]))
    assert x1[m.state_index("z_dot")] == pytest.approx(2.0 * 0.2 / 2.25, rel=1e-12)
    assert E[m.state_index("x_dot"), 0] == pytest.approx(1 / m.params["M"])


def test_continuous_lqr_with_an_impulse_and_a_step_matches_a_reference():
    """P1 under its continuous LQR law: an impulse J along x at 0.505 s (between output
    samples; ẋ jumps by J/M, from the momentum alone) and a step torque from 1.2 s to 1.7 s.
    Reference: DOP853 at rtol 1e-11, restarted at each event edge with the jump applied by
    hand. The plant's 1 ms RK4 steps of the closed loop agree to 1e-7 (LSODA's own tolerance
    is rtol 1e-8 / atol 1e-9)."""
    m = models.get("birotor", "consistent")
    A, B = m.linearize()
    x_e, u_e = m.hover()
    law = LQR(lqr_gain(A, B, np.eye(6), np.eye(2)), x_e, u_e)
    J, tau = 0.4, 0.05
    s = schedule(m, {"kind": "impulse", "axis": "x", "start": 0.505, "magnitude": J},
                 {"kind": "step", "axis": "pitch", "start": 1.2, "duration": 0.5,
                  "magnitude": tau})
    x0 = x_e.copy()
    x0[2] = 0.1
    res = simulate(Plant(m, disturbance=s), law, x0, 2.5)
    assert res.status == "ok"
    pieces = [(0.0, 0.505, 0.0), (0.505, 1.2, 0.0), (1.2, 1.7, tau), (1.7, 2.5, 0.0)]
    x, ref = x0.copy(), {}
    for a, b, w in pieces:
        if a == 0.505:
            x[m.state_index("x_dot")] += J / m.params["M"]
        inside = res.t[(res.t > a) & (res.t < b)]
        sol = solve_ivp(lambda t, y: m.f_w(y, law.law(y), [0.0, 0.0, w]), (a, b), x,
                        method="DOP853", rtol=1e-11, atol=1e-12, t_eval=[*inside, b])
        ref.update(zip(np.round(sol.t, 9), sol.y.T))
        x = sol.y[:, -1]
    expect = np.array([ref[round(t, 9)] for t in res.t[1:]])
    assert np.abs(expect - res.x[1:]).max() < 1e-7
    # the events really acted: the undisturbed run is far away
    plain = simulate(Plant(m), law, x0, 2.5)
    assert np.abs(plain.x - res.x).max() > 1e-2


def test_a_quiet_schedule_leaves_the_continuous_run_on_lsoda_bit_for_bit():
    m = models.get("birotor_appendage")
    x_e, u_e = m.hover()
    A, B = m.linearize()
    law = LQR(lqr_gain(A, B, np.eye(8), np.eye(3)), x_e, u_e)
    x0 = moving_state(m)
    plain = simulate(Plant(m), law, x0, 2.0)
    late = schedule(m, {"kind": "step", "axis": "x", "start": 10.0, "magnitude": 1.0})
    assert np.array_equal(simulate(Plant(m, disturbance=late), law, x0, 2.0).x, plain.x)


@pytest.mark.slow
def test_joint_stops_keep_working_under_a_disturbance():
    """P2 with its joint stop (θ2 ∈ [30°, 150°]) under LQR: a 10 N push along x for 0.5 s and
    an impulse swing the appendage onto both stops; the angle never leaves the range and rests
    on a stop for a while."""
    m = models.get("birotor_appendage", "consistent", joint_stop=True)
    x_e, u_e = m.hover()
    A, B = m.linearize()
    law = LQR(lqr_gain(A, B, np.eye(8), np.eye(3) * 10), x_e, u_e)
    s = schedule(m, {"kind": "step", "axis": "x", "start": 0.2, "duration": 0.5,
                     "magnitude": 10.0},
                 {"kind": "impulse", "axis": "x", "start": 0.5, "magnitude": 1.0})
    res = simulate(Plant(m, disturbance=s), law, x_e, 2.0)
    assert res.status == "ok"
    th2 = res.x[:, m.state_index("theta2")]
    lo, hi = m.params["theta2_min"], m.params["theta2_max"]
    assert th2.min() >= lo - 1e-12 and th2.max() <= hi + 1e-12
    assert (np.abs(th2 - lo) < 1e-9).sum() >= 5 and (np.abs(th2 - hi) < 1e-9).sum() >= 5


@pytest.mark.parametrize("kinematic", [False, True])
def test_an_impulse_into_a_stop_leaves_the_joint_resting_on_it(kinematic):
    """The appendage resting on its lower stop, an impulse on the body that would drive it
    further in: the stop absorbs the approach speed (inelastic, like an impact), the angle
    stays, and one that pulls it away lets it go."""
    m = models.get("birotor_appendage", "consistent", joint_stop=True,
                   joint_stop_kinematic=kinematic)
    plant = Plant(m)
    x = m.hover()[0].copy()
    ia, ir = m.state_index("theta2"), m.state_index("theta2_dot")
    x[ia] = m.params["theta2_min"]
    u = m.hover()[1]
    into = -np.sign(m.disturbance_matrix(x, u)[ir, 0])  # the x impulse that lowers θ̇2
    after = plant.kick(x, u, [into * 0.5, 0.0, 0.0])
    assert after[ia] == m.params["theta2_min"] and after[ir] == 0.0
    assert after[m.state_index("x_dot")] != 0.0  # the body itself was pushed
    away = plant.kick(x, u, [-into * 0.5, 0.0, 0.0])
    assert away[ir] > 0.1


def test_the_wrenches_of_several_events_add():
    m = models.get("birotor")
    s = schedule(m, {"kind": "step", "axis": "x", "start": 0.0, "duration": 2.0, "magnitude": 1},
                 {"kind": "step", "axis": "x", "start": 1.0, "magnitude": 0.5},
                 {"kind": "impulse", "axis": "pitch", "start": 1.5, "magnitude": 0.1},
                 {"kind": "impulse", "axis": "pitch", "start": 1.5, "magnitude": 0.2})
    assert s.wrench_at([0.5, 1.5, 2.5])[:, 0].tolist() == [1.0, 1.5, 0.5]
    assert s.wrench(1.5) == [1.5, 0.0, 0.0]
    assert s.impulses == ((1.5, (0.0, 0.0, pytest.approx(0.3))),)
    assert s.breakpoints == (0.0, 1.0, 1.5, 2.0)



def test_an_interval_is_cut_at_the_edges_inside_it_wherever_it_falls():
    """segments() against its docstring, on intervals that fall inside a gap between edges
    (asked for again and again by a run), straddle edges or end within EDGE of one: the cuts
    are the edges strictly inside, each piece's wrench is that of the events acting inside
    it, each impulse is applied once, on the piece it starts."""
    m = models.get("birotor")
    s = schedule(m, {**TURB, "start": 0.2, "duration": 0.6},
                 {"kind": "step", "axis": "z", "start": 0.35, "duration": 0.2, "magnitude": 0.4},
                 {"kind": "gust", "axis": "pitch", "start": 0.5, "duration": 0.1,
                  "magnitude": 0.01},
                 {"kind": "impulse", "axis": "x", "start": 0.3, "magnitude": 0.2},
                 {"kind": "impulse", "axis": "z", "start": 0.42, "magnitude": -0.1})
    rng = np.random.default_rng(5)
    edges = np.array(s.breakpoints)
    starts = np.concatenate([rng.uniform(0.0, 1.0, 300),
                             rng.choice(edges, 100) + rng.uniform(-2e-9, 2e-9, 100)])
    for t0 in starts:
        for duration in (0.01, 0.005, float(rng.uniform(0.001, 0.2))):
            for _ in range(2):  # the second time from the cache of its gap
                pieces = s.segments(t0, duration)
            t1 = t0 + duration
            cuts = [b - t0 for b in s.breakpoints if t0 + EDGE < b < t1 - EDGE]
            assert [a for a, *_ in pieces] == [0.0, *cuts]
            assert [b for _, b, *_ in pieces] == [*cuts, duration]
            kicked = [(t0 + a, k) for a, _, _, k in pieces if k is not None]
            due = [(t, list(j)) for t, j in s.impulses if t0 - EDGE <= t < t1 - EDGE]
            assert [k for _, k in kicked] == [j for _, j in due]
            assert all(abs(t - u) <= EDGE for (t, _), (u, _) in zip(kicked, due))
            for a, b, wrench, _ in pieces:
                inside = t0 + a + (b - a) * np.array([0.25, 0.5, 0.75])
                expect = [s.wrench(t) for t in inside]
                got = [[0.0] * 3 if wrench is None else wrench(t) for t in inside]
                assert got == expect, (t0, duration, a, b)


# -- bad input -------------------------------------------------------------------------
GOOD = {"kind": "gust", "axis": "x", "start": 1.0, "duration": 0.5, "magnitude": 2.0}


@pytest.mark.parametrize("events, field, phrase", [
    ({"kind": "gust"}, "disturbances", "list"),
    ([GOOD, 3], "disturbances[1]", "table"),
    ([{**GOOD, "kind": "gusty"}], "disturbances[0].kind", "did you mean 'gust'"),
    ([{k: v for k, v in GOOD.items() if k != "kind"}], "disturbances[0].kind", "required"),
    ([GOOD, {**GOOD, "axis": "y"}], "disturbances[1].axis", "allowed: x (force), z (force), "
                                                            "pitch (torque)"),
    ([{**GOOD, "axis": "roll"}], "disturbances[0].axis", "allowed"),
    ([{**GOOD, "duration": -0.5}], "disturbances[0].duration", "outside (0, 3600] s"),
    ([{**GOOD, "duration": 0}], "disturbances[0].duration", "outside (0"),
    ([{k: v for k, v in GOOD.items() if k != "duration"}], "disturbances[0].duration",
     "required for kind = 'gust'"),
    ([{**GOOD, "start": -1}], "disturbances[0].start", "outside [0, 3600] s"),
    ([{**GOOD, "magnitude": "big"}], "disturbances[0].magnitude", "finite number (N)"),
    ([{**GOOD, "magnitude": float("nan")}], "disturbances[0].magnitude", "finite number"),
    ([{**GOOD, "magnitude": 1e9}], "disturbances[0].magnitude", "outside"),
    ([{**GOOD, "magnitude": True}], "disturbances[0].magnitude", "finite number"),
    ([{**GOOD, "seed": 1}], "disturbances[0].seed", "turbulence only"),
    ([{**GOOD, "strength": 1}], "disturbances[0].strength", "unknown key"),
    ([{**GOOD, "kind": "impulse"}], "disturbances[0].duration", "instantaneously"),
    ([{**TURB, "duration": 5.0, "magnitude": -1.0}], "disturbances[0].magnitude",
     "outside [0, 10000] N"),
    ([{k: v for k, v in TURB.items() if k != "correlation_time"} | {"duration": 5.0}],
     "disturbances[0].correlation_time", "required for kind = 'turbulence'"),
    ([{**TURB, "duration": 5.0, "correlation_time": 0.001}],
     "disturbances[0].correlation_time", f"outside [{MIN_CORRELATION_TIME:g}, 3600] s"),
    ([{**TURB, "duration": 5.0, "seed": -1}], "disturbances[0].seed", "whole number"),
    ([{**TURB, "duration": 5.0, "seed": 1.5}], "disturbances[0].seed", "whole number"),
    ([{"kind": "impulse", "axis": "pitch", "start": 0.0, "magnitude": "x"}],
     "disturbances[0].magnitude", "N·m·s"),
])
def test_bad_disturbances_name_the_field_and_what_is_allowed(events, field, phrase):
    m = models.get("birotor")
    with pytest.raises(ConfigError) as err:
        DisturbanceSchedule(events, m.disturbance_axes)
    assert err.value.field == field
    assert phrase in err.value.message
    assert "\n" not in str(err.value)


def test_a_good_event_round_trips_as_a_table():
    m = models.get("quadrotor_appendage")
    s = DisturbanceSchedule([GOOD, {**TURB, "duration": 2.0, "axis": "yaw"}],
                            m.disturbance_axes, field="base.disturbances")
    again = DisturbanceSchedule([e.as_dict() for e in s.events], m.disturbance_axes)
    assert again.events == s.events
    with pytest.raises(ConfigError) as err:
        DisturbanceSchedule([{**GOOD, "axis": "w"}], m.disturbance_axes, field="base.disturbances")
    assert err.value.field == "base.disturbances[0].axis"
