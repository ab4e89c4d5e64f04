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
"""

from __future__ import annotations

import math
import warnings
from dataclasses import dataclass
from typing import Callable, Sequence

import numpy as np
from scipy.integrate import ODEintWarning, odeint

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
    """

    def __init__(self, model: Model, kind: str = "nonlinear",
                 lower: Sequence[float] | None = None, upper: Sequence[float] | None = None,
                 *, max_steps: int = MAX_STEPS) -> None:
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
        if kind == "linear":
            x_e, u_e = model.hover()
            A, B = model.linearize(x_e, u_e)
            self._A, self._B, self._xe, self._ue = A, B, x_e, u_e
            self._f = self._f_linear
        else:
            self._f = model.f_list

    def _f_linear(self, x: list, u: list) -> list:
        dx, du = np.asarray(x) - self._xe, np.asarray(u) - self._ue
        return (self._A @ dx + self._B @ du).tolist()

    def saturate(self, u: Sequence[float]) -> list:
        """Clip each input to [lower, upper]."""
        return [min(max(v, lo), hi) for v, lo, hi in zip(u, self.lower, self.upper)]

    # -- dynamics with the joint stops ---------------------------------------------------
    def _torque_response(self, x: list, u: list, itau: int, xd: list) -> list:
        """∂ẋ/∂τ at (x, u): the stop reacts like extra joint torque (same generalized-force
        direction), and ẋ is affine in τ, so one probe gives it exactly."""
        probe = list(u)
        probe[itau] += 1.0
        return [a - b for a, b in zip(self._f(x, probe), xd)]

    def derivative(self, x: list, u: list) -> list:
        """ẋ with a locked joint where the load pushes the appendage into its stop."""
        xd = self._f(x, u)
        if self.kinematic_stop:
            return xd
        for ia, ir, lo, hi, itau in self.stops:
            at_lo = x[ia] <= lo + 1e-9 and x[ir] <= 1e-9 and xd[ir] < 0
            at_hi = x[ia] >= hi - 1e-9 and x[ir] >= -1e-9 and xd[ir] > 0
            if at_lo or at_hi:
                gain = self._torque_response(x, u, itau, xd)[ir]
                locked = list(u)
                locked[itau] += -xd[ir] / gain
                xd = self._f(x, locked)
                xd[ia] = 0.0
        return xd

    def _impact(self, x: list, u: list) -> list:
        """Inelastic contact: clamp the angle, cancel the approach speed by an impulse.

        With ``joint_stop_kinematic`` the angle and its rate are only clamped: no
        constraint force or impulse reaches the other coordinates (a plain projection).
        """
        for ia, ir, lo, hi, itau in self.stops:
            limit = lo if x[ia] < lo else hi if x[ia] > hi else None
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

    def _rk4(self, x: list, u: list, h: float) -> list:
        d = self.derivative
        k1 = d(x, u)
        k2 = d([a + 0.5 * h * b for a, b in zip(x, k1)], u)
        k3 = d([a + 0.5 * h * b for a, b in zip(x, k2)], u)
        k4 = d([a + h * b for a, b in zip(x, k3)], u)
        x = [a + h / 6.0 * (b + 2.0 * c + 2.0 * e + g) for a, b, c, e, g in zip(x, k1, k2, k3, k4)]
        return self._impact(x, u) if self.stops else x

    # -- integrators ---------------------------------------------------------------------
    def hold(self, x: Sequence[float], u: Sequence[float], duration: float,
             substeps: int = 10) -> list:
        """State after ``duration`` seconds with the (saturated) input held constant."""
        u = self.saturate(u)
        steps = max(substeps, math.ceil(duration / STOP_STEP)) if self.stops else substeps
        h = duration / steps
        x = list(x)
        for _ in range(steps):
            x = self._rk4(x, u, h)
        return x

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
        while i < len(t_out) - 1:
            j = int(np.searchsorted(t_out, t_out[i] + chunk - 1e-12, side="right")) - 1
            j = max(min(j, len(t_out) - 1), i + 1)
            seg = t_out[i:j + 1]
            if self.stops:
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
