"""Integrating a model as a plant: held inputs, saturation, joint stops, divergence.

Two integrators, chosen by what the loop needs:

* inputs held over a sample (sampled controllers, MPC): classical RK4 with fixed 5 ms
  steps. The open-loop plant between samples is non-stiff (fastest mode ≈ 12 rad/s); at
  states far from hover (angles ±30°, rates ±30°/s) the error over one 0.05 s sample is
  below 5e-7 against an rtol 1e-12 reference (tests/test_simulation.py);
* a continuous control law (the thesis' LQR loops, E8): LSODA (``scipy.integrate.odeint``)
  at rtol 1e-8 / atol 1e-9, because the closed loop is stiff (the appendage-torque loop
  of K_app has a pole near −239 rad/s). The run is cut into chunks so that divergence
  stops it early.

With a joint stop enabled both use 1 ms RK4 steps: the stop is an inelastic contact
(position clamped, an impulse along the joint-torque direction removes the approach
velocity) and a locked joint while the load pushes into the stop — the stop acts through
the same generalized-force direction as the joint torque, so it is felt by the body exactly
as the torque is. ``joint_stop_kinematic`` replaces this by a plain clamp of angle and rate.

A disturbance schedule (models/disturbances.py, thesis-notes §16) makes the plant
time-varying: ``hold`` then integrates from a given start time with w(t) evaluated at each
RK4 stage time, cut at the events' edges; an impulse J at time t changes the rates by
f_w(x, u, J) − f_w(x, u, 0) at that instant (exact: the equations are affine in w, so this is
the velocity jump of a force J acting for a unit time). Where no event acts, the undisturbed
code runs unchanged.
"""

from __future__ import annotations

import math
import warnings
from dataclasses import dataclass
from typing import Callable, Sequence

import numpy as np
from scipy.integrate import ODEintWarning, odeint

from .disturbances import DisturbanceSchedule
from .model import Model

ODE_RTOL = 1e-8
ODE_ATOL = 1e-9
MAX_STEPS = 5000
"""LSODA's default budget of internal steps between two output samples (``mxstep``)."""
STOP_STEP = 1e-3
DIVERGENCE_LIMIT = 1e6
"""Any state magnitude beyond this is taken as divergence."""


@dataclass
class Divergence(Exception):
    """The plant left the range where its model means anything."""

    t: float
    reason: str


class IntegratorFailure(Divergence):
    """The ODE solver could not continue: a numerical fault, not the vehicle's motion."""


class _NonFinite(Exception):
    """Raised inside LSODA's right-hand side to stop it at a non-finite derivative."""

    def __init__(self, t: float, what: str) -> None:
        super().__init__(what)
        self.t, self.what = t, what


class Plant:
    """A model integrated in time, nonlinear or linearized at hover.

    Parameters
    ----------
    model : Model
        Supplies f(x, u), its parameters and joint stops.
    kind : {"nonlinear", "linear"}
        ``linear`` integrates ẋ = A (x − x_e) + B (u − u_e) with A, B at hover.
    lower, upper : (k,) arrays, optional
        Input saturation applied to whatever the controller asks (−inf/inf: none).
    max_steps : int
        LSODA's budget of internal steps between two output samples (continuous laws);
        beyond it the run ends as an :class:`IntegratorFailure` (scenario ``lqr.max_steps``).
    disturbance : DisturbanceSchedule, optional
        Forces and torques on the body over time, on the model's ``disturbance_axes``
        (default none). With one, :meth:`hold` needs the start time ``t``.
    """

    def __init__(self, model: Model, kind: str = "nonlinear",
                 lower: Sequence[float] | None = None, upper: Sequence[float] | None = None,
                 *, max_steps: int = MAX_STEPS,
                 disturbance: DisturbanceSchedule | None = None) -> None:
        if kind not in ("nonlinear", "linear"):
            raise ValueError(f"plant kind {kind!r}: expected 'nonlinear' or 'linear'")
        if isinstance(max_steps, bool) or not isinstance(max_steps, int) or max_steps < 1:
            raise ValueError(f"max_steps must be a whole number ≥ 1, got {max_steps!r}")
        self.model = model
        self.kind = kind
        self.max_steps = max_steps
        k = model.n_inputs
        self.lower = [-math.inf] * k if lower is None else [float(v) for v in lower]
        self.upper = [math.inf] * k if upper is None else [float(v) for v in upper]
        self._lo, self._hi = np.array(self.lower), np.array(self.upper)
        self._bounded = bool(np.isfinite(self._lo).any() or np.isfinite(self._hi).any())
        self.stops = model.joint_stops()
        self.kinematic_stop = bool(model.params.get("joint_stop_kinematic", 0.0))
        self.n = model.n_states
        if disturbance is not None and tuple(disturbance.axes) != model.disturbance_axes:
            raise ValueError(f"the disturbance schedule's axes {disturbance.axes} are not "
                             f"{model.name}'s {model.disturbance_axes}")
        self.disturbance = disturbance if disturbance is not None and len(disturbance) else None
        if kind == "linear":
            x_e, u_e = model.hover()
            A, B = model.linearize(x_e, u_e)
            self._A, self._B, self._xe, self._ue = A, B, x_e, u_e
            self._E = model.disturbance_matrix(x_e, u_e)
            self._f = self._f_linear
            self._fw = self._fw_linear
        else:
            self._f = model.f_list
            self._fw = model.f_w_list

    def _f_linear(self, x: list, u: list) -> list:
        dx, du = np.asarray(x) - self._xe, np.asarray(u) - self._ue
        return (self._A @ dx + self._B @ du).tolist()

    def _fw_linear(self, x: list, u: list, w: list) -> list:
        dx, du = np.asarray(x) - self._xe, np.asarray(u) - self._ue
        return (self._A @ dx + self._B @ du + self._E @ np.asarray(w)).tolist()

    def applied_disturbance(self, times: Sequence[float]) -> np.ndarray:
        """The wrench w(t) (m, n_w) the plant applies at each time, in ``disturbance_axes``
        order (N, N·m; zeros without a schedule). Impulses are not in it: they are
        ``disturbance.impulses``."""
        if self.disturbance is None:
            return np.zeros((len(times), len(self.model.disturbance_axes)))
        return self.disturbance.wrench_at(times)

    def saturate(self, u: Sequence[float]) -> list:
        """Clip each input to [lower, upper]."""
        return [min(max(v, lo), hi) for v, lo, hi in zip(u, self.lower, self.upper)]

    # -- dynamics with the joint stops ---------------------------------------------------
    def _torque_response(self, x: list, u: list, itau: int, xd: list,
                         w: list | None = None) -> list:
        """∂ẋ/∂τ at (x, u): the stop reacts like extra joint torque (same generalized-force
        direction), and ẋ is affine in τ, so one probe gives it exactly."""
        probe = list(u)
        probe[itau] += 1.0
        f = self._f(x, probe) if w is None else self._fw(x, probe, w)
        return [a - b for a, b in zip(f, xd)]

    def derivative(self, x: list, u: list, w: list | None = None) -> list:
        """ẋ with a locked joint where the load pushes the appendage into its stop; ``w`` is
        the disturbance wrench (None: none)."""
        xd = self._f(x, u) if w is None else self._fw(x, u, w)
        if self.kinematic_stop:
            return xd
        for ia, ir, lo, hi, itau in self.stops:
            at_lo = x[ia] <= lo + 1e-9 and x[ir] <= 1e-9 and xd[ir] < 0
            at_hi = x[ia] >= hi - 1e-9 and x[ir] >= -1e-9 and xd[ir] > 0
            if at_lo or at_hi:
                gain = self._torque_response(x, u, itau, xd, w)[ir]
                locked = list(u)
                locked[itau] += -xd[ir] / gain
                xd = self._f(x, locked) if w is None else self._fw(x, locked, w)
                xd[ia] = 0.0
        return xd

    def _impact(self, x: list, u: list, slack: float = 0.0) -> list:
        """Inelastic contact: clamp the angle, cancel the approach speed by an impulse.

        With ``joint_stop_kinematic`` the angle and its rate are only clamped: no
        constraint force or impulse reaches the other coordinates (a plain projection).
        ``slack`` counts a joint within that distance of its stop as at the stop (after a
        disturbance impulse, which changes the rates of a joint resting on its stop).
        """
        for ia, ir, lo, hi, itau in self.stops:
            limit = lo if x[ia] < lo + slack else hi if x[ia] > hi - slack else None
            if limit is None:
                continue
            x[ia] = limit
            if self.kinematic_stop:
                x[ir] = max(x[ir], 0.0) if limit == lo else min(x[ir], 0.0)
            elif (limit == lo and x[ir] < 0) or (limit == hi and x[ir] > 0):
                dv = self._torque_response(x, u, itau, self._f(x, u))
                impulse = -x[ir] / dv[ir]
                half = self.n // 2  # the second half of every state vector is the rates
                for i in range(half, self.n):
                    x[i] += impulse * dv[i]
                x[ir] = 0.0
        return x

    def _rk4(self, x: list, u: list, h: float,
             wrench: Callable[[float], list] | None = None, t: float = 0.0) -> list:
        """One RK4 step of length h from time t; ``wrench(t)`` gives the disturbance at each
        stage time (None: no disturbance, the undisturbed derivative)."""
        d = self.derivative
        if wrench is None:
            k1 = d(x, u)
            k2 = d([a + 0.5 * h * b for a, b in zip(x, k1)], u)
            k3 = d([a + 0.5 * h * b for a, b in zip(x, k2)], u)
            k4 = d([a + h * b for a, b in zip(x, k3)], u)
        else:
            w_mid = wrench(t + 0.5 * h)
            k1 = d(x, u, wrench(t))
            k2 = d([a + 0.5 * h * b for a, b in zip(x, k1)], u, w_mid)
            k3 = d([a + 0.5 * h * b for a, b in zip(x, k2)], u, w_mid)
            k4 = d([a + h * b for a, b in zip(x, k3)], u, wrench(t + h))
        x = [a + h / 6.0 * (b + 2.0 * c + 2.0 * e + g) for a, b, c, e, g in zip(x, k1, k2, k3, k4)]
        return self._impact(x, u) if self.stops else x

    def kick(self, x: Sequence[float], u: Sequence[float], impulse: Sequence[float]) -> list:
        """The state (n,) just after a wrench impulse J (n_w,; N·s, N·m·s) at (x, u): the rates
        (second half of the state) jump by f_w(x, u, J) − f_w(x, u, 0), the velocity change of
        a force J acting for a unit time (exact, the equations being affine in w, with no
        product of w and u); the positions do not move. A joint resting on its stop keeps
        out of it (the stop's impulse removes the approach speed)."""
        x, u, impulse = list(x), list(u), [float(v) for v in impulse]
        jump = self._fw(x, u, impulse)
        rest = self._fw(x, u, [0.0] * len(impulse))
        half = self.n // 2
        x = x[:half] + [a + b - c for a, b, c in zip(x[half:], jump[half:], rest[half:])]
        return self._impact(x, u, slack=1e-9) if self.stops else x

    def _advance(self, x: list, u: list, t: float | None, duration: float, steps: int) -> list:
        """``steps`` RK4 steps over ``duration`` from time t with u held, the disturbance
        applied: each piece between breakpoints gets steps of at most duration/steps."""
        if self.disturbance is None:
            h = duration / steps
            for _ in range(steps):
                x = self._rk4(x, u, h)
            return x
        if t is None:
            raise ValueError("a plant with a disturbance needs the start time t of each hold")
        h_max = duration / steps
        pieces = self.disturbance.segments(t, duration)
        for a, b, wrench, kick in pieces:
            if kick is not None:
                x = self.kick(x, u, kick)
            span = b - a
            n = steps if len(pieces) == 1 else max(1, math.ceil(span / h_max - 1e-9))
            h = span / n
            for i in range(n):
                x = self._rk4(x, u, h, wrench, t + a + i * h)
        return x

    def _closed_step(self, x: list, law: Callable[[np.ndarray, float], np.ndarray], t: float,
                     h: float) -> list:
        """ẋ = f(x, sat(law(x, t)), w(t)) over [t, t + h] by RK4 with the law evaluated at every
        stage (fourth order, unlike a law held over the step), cut at the events' edges, the
        impulses applied where they fall."""
        sat, d = self.saturate, self.derivative

        def control(y: list, when: float) -> list:
            return sat(law(np.array(y), when).tolist())

        for a, b, wrench, kick in self.disturbance.segments(t, h):
            if kick is not None:
                x = self.kick(x, control(x, t + a), kick)
            span, t0 = b - a, t + a
            w0 = w1 = w2 = None
            if wrench is not None:
                w0, w1, w2 = wrench(t0), wrench(t0 + 0.5 * span), wrench(t0 + span)
            k1 = d(x, control(x, t0), w0)
            y = [p + 0.5 * span * q for p, q in zip(x, k1)]
            k2 = d(y, control(y, t0 + 0.5 * span), w1)
            y = [p + 0.5 * span * q for p, q in zip(x, k2)]
            k3 = d(y, control(y, t0 + 0.5 * span), w1)
            y = [p + span * q for p, q in zip(x, k3)]
            u = control(y, t0 + span)
            k4 = d(y, u, w2)
            x = [p + span / 6.0 * (q + 2.0 * r + 2.0 * s + v)
                 for p, q, r, s, v in zip(x, k1, k2, k3, k4)]
            if self.stops:
                x = self._impact(x, u)
        return x

    # -- integrators ---------------------------------------------------------------------
    def hold(self, x: Sequence[float], u: Sequence[float], duration: float,
             substeps: int = 10, t: float | None = None) -> list:
        """State after ``duration`` seconds with the (saturated) input held constant.

        ``t`` is the start time (s), needed with a disturbance: w(t) is evaluated at each RK4
        stage time, the interval is cut at the events' edges, and an impulse at a time in
        [t, t + duration) is applied at that instant (one at the very end belongs to the
        next hold).
        """
        u = self.saturate(u)
        steps = max(substeps, math.ceil(duration / STOP_STEP)) if self.stops else substeps
        return self._advance(list(x), u, t, duration, steps)

    def saturate_array(self, u: np.ndarray) -> np.ndarray:
        """:meth:`saturate` for numpy vectors (k,) or stacks (m, k)."""
        if not self._bounded:
            return u
        return np.minimum(np.maximum(u, self._lo), self._hi)

    def run_continuous(self, x0: Sequence[float],
                       law: Callable[[np.ndarray, float], np.ndarray],
                       t_out: np.ndarray, check: Callable[[float, np.ndarray], None],
                       chunk: float = 2.0) -> np.ndarray:
        """Integrate ẋ = f(x, sat(law(x, t))) and return the states at ``t_out`` (m, n).

        With a disturbance, a chunk in which an event acts is integrated by 1 ms RK4 steps
        of the closed loop (the law evaluated at each stage), with the impulses applied; quiet
        chunks use LSODA (or the joint stops' path) as without.

        ``law`` maps a state (n,) and the time (s) to an input (k,), both numpy.
        ``check(t, states)`` is called after every chunk with that chunk's states;
        it raises :class:`Divergence` (or a cancellation) to end the run early, in which
        case the exception carries the partial trajectory as ``states``.
        """
        t_out = np.asarray(t_out, float)
        out = np.empty((len(t_out), self.n))
        out[0] = x0
        x = list(map(float, x0))
        i = 0
        dist = self.disturbance
        while i < len(t_out) - 1:
            j = int(np.searchsorted(t_out, t_out[i] + chunk - 1e-12, side="right")) - 1
            j = max(min(j, len(t_out) - 1), i + 1)
            seg = t_out[i:j + 1]
            if dist is not None and not dist.quiet(seg[0], seg[-1]):
                # Fixed 1 ms RK4 steps of the closed loop, cut at the events' edges, impulses
                # applied: LSODA's error control would stall at every jump and at the
                # turbulence's kink every grid step, and it cannot apply an impulse.
                rows = [x]
                for a, b in zip(seg[:-1], seg[1:]):
                    steps = max(1, math.ceil((b - a) / STOP_STEP - 1e-9))
                    h = (b - a) / steps
                    for k in range(steps):
                        x = self._closed_step(x, law, float(a + k * h), h)
                    rows.append(x)
                ys = np.array(rows)
            elif self.stops:
                rows = [x]
                for a, b in zip(seg[:-1], seg[1:]):
                    steps = max(1, math.ceil((b - a) / STOP_STEP - 1e-9))
                    h = (b - a) / steps
                    for s in range(steps):
                        x = self._rk4(x, self.saturate(law(np.array(x), a + s * h).tolist()), h)
                    rows.append(x)
                ys = np.array(rows)
            else:
                try:
                    ys = self._lsoda(x, law, seg)
                except IntegratorFailure as exc:
                    exc.states = out[:i + 1]  # type: ignore[attr-defined]
                    raise
            out[i + 1:j + 1] = ys[1:]
            x = ys[-1].tolist()
            start, i = i, j
            try:
                check(float(t_out[i]), out[start:i + 1])
            except Exception as exc:
                exc.states = out[:i + 1]  # type: ignore[attr-defined]
                raise
        return out

    def _lsoda(self, x: list, law: Callable[[np.ndarray, float], np.ndarray], seg: np.ndarray
               ) -> np.ndarray:
        """States (len(seg), n) at the times ``seg`` from ``x`` at ``seg[0]``, by LSODA.

        A non-finite derivative stops it at once (NaN would otherwise pass LSODA's error
        test unnoticed and come out as states), and so does its step budget: both are
        :class:`IntegratorFailure`, whatever the CPU.
        """
        f, sat, names = self._f, self.saturate_array, self.model.state_names

        def rhs(y: np.ndarray, t: float) -> list:
            u = sat(law(y, t))
            xd = f(y.tolist(), u.tolist())
            if not math.isfinite(sum(xd)):  # one sum per call: NaN and ±inf both show
                if not np.all(np.isfinite(u)):
                    raise _NonFinite(t, "the control law returned a non-finite input")
                bad = ", ".join(n for n, v in zip(names, xd) if not math.isfinite(v))
                raise _NonFinite(t, f"the plant's right-hand side is not finite (d/dt of "
                                 f"{bad}): a numerical fault of the model or its parameters")
            return xd

        try:
            with warnings.catch_warnings():  # its warning only says "see full_output"
                warnings.simplefilter("ignore", ODEintWarning)
                ys, info = odeint(rhs, x, seg, rtol=ODE_RTOL, atol=ODE_ATOL,
                                  mxstep=self.max_steps, full_output=True)
        except _NonFinite as exc:
            raise IntegratorFailure(float(exc.t), exc.what) from None
        if info["message"] != "Integration successful.":
            why = info["message"].replace(" (perhaps wrong Dfun type)", "")  # no Dfun
            raise IntegratorFailure(float(seg[0]), (
                f"the integrator (LSODA) gave up before t = {seg[-1]:.2f} s: {why} Its budget "
                f"is {self.max_steps} steps between two output samples (lqr.max_steps = "
                f"{self.max_steps}); the closed loop is too stiff or too fast to integrate at "
                "rtol 1e-8 within it (extreme weights or gains?)"))
        return ys


def divergence_reason(model: Model, states: np.ndarray, *, singular: bool = True) -> str | None:
    """Non-finite or runaway state, or (``singular``) a model singularity, in a state (n,)
    or any row of states (m, n); None if all are fine."""
    states = np.atleast_2d(states)
    finite = np.isfinite(states).all(axis=0)
    if not finite.all():
        bad = [n for n, ok in zip(model.state_names, finite) if not ok]
        return f"non-finite state ({', '.join(bad)}): the run diverged"
    big = (np.abs(states) > DIVERGENCE_LIMIT).any(axis=0)
    if big.any():
        return f"state {model.state_names[int(np.argmax(big))]} exceeded {DIVERGENCE_LIMIT:g}"
    return model.singularity(states) if singular else None
