"""Algorithm 2 — flying a planned node path with a constrained tracking controller
(thesis-notes §14.4; in 3-D §14.6).

Every control step the reference is the centroid of the overlap between the current node
and the next one on the path (the goal itself once the vehicle is in the goal node), and
the current node's bounds are hard position constraints of the controller. Nodes advance
when the vehicle enters the next node; when it leaves the cover a node is grown around it
and the path is re-planned from there.

The same loop flies planar maps (positions x, z) and 3-D maps (x, y, z): the map's
coordinates are tied to the model's states by a :class:`StateAxes`, the one place where a
map coordinate becomes a state (and, for the quadrotors, z up becomes z down).

The controller is reached through the small :class:`TrackingController` interface, so any
MPC that can move its set point and position bounds cheaply fits (``controllers.mpc``).
"""

from __future__ import annotations

import functools
import math
import threading
from dataclasses import dataclass, field
from typing import Any, Callable, Mapping, Protocol, Sequence

import numpy as np

from .boxes import AxisBox
from .cover import Cover
from .graph import PathPlan, plan_path
from .maps import MapBase


class TrackingController(Protocol):
    """What the tracker needs from a controller."""

    sample_time: float

    def set_reference(self, x_ref: Mapping[str, float]) -> None: ...

    def set_state_bounds(self, lower: Mapping[str, float], upper: Mapping[str, float], *,
                         hard: bool = True) -> None: ...

    def step(self, t: float, x: np.ndarray) -> np.ndarray: ...

    def stats(self) -> dict: ...


class PlantLike(Protocol):
    """What the tracker needs from a plant (``models.plant.Plant``)."""

    def saturate(self, u: Sequence[float]) -> list: ...

    def hold(self, x: Sequence[float], u: Sequence[float], duration: float,
             substeps: int = 10) -> list: ...


@dataclass(frozen=True)
class StateAxes:
    """Which model states are the map's coordinates: the map ↔ model conversion, in one place.

    Map axis ``i`` is the state ``positions[i]`` times ``signs[i]`` (its rate is
    ``velocities[i]`` times the same sign). Planar maps: ``x, z`` are the bi-rotors' ``x, z``
    (z up in both). 3-D maps: z up, the quadrotors' earth frame z down (thesis-notes §2.2),
    so ``(x, y, z)_map = (x, −y, −z)_model`` — a rotation by π about x (thesis-notes §14.6).

    Attributes
    ----------
    positions, velocities
        State names per map axis.
    signs
        +1 or −1 per map axis.
    """

    positions: tuple[str, ...]
    velocities: tuple[str, ...]
    signs: tuple[float, ...]

    def indices(self, state_names: Sequence[str]) -> tuple[list[int], list[int]]:
        """The state indices of the positions and the velocities."""
        names = list(state_names)
        return [names.index(s) for s in self.positions], [names.index(s) for s in self.velocities]

    def to_map(self, states: np.ndarray, index: Sequence[int]) -> np.ndarray:
        """Map coordinates (or rates) of a state vector ``(n,)`` or trajectory ``(T, n)``."""
        return np.asarray(states)[..., list(index)] * np.asarray(self.signs)

    def point(self, q: Sequence[float]) -> dict[str, float]:
        """A map point as ``{state: value}`` (a reference, an initial position)."""
        return {s: float(sign * v) for s, sign, v in zip(self.positions, self.signs, q)}

    def box(self, lo: Sequence[float], hi: Sequence[float]
            ) -> tuple[dict[str, float], dict[str, float]]:
        """Map-frame bounds as state bounds ``(lower, upper)``: a flipped axis swaps them."""
        lower, upper = {}, {}
        for s, sign, a, b in zip(self.positions, self.signs, lo, hi):
            lower[s], upper[s] = (float(a), float(b)) if sign > 0 else (-float(b), -float(a))
        return lower, upper


@dataclass(frozen=True)
class InputNoise:
    """Zero-mean white Gaussian noise added to the inputs, held over each sample.

    ``sigma`` maps input names to standard deviations (SI). The default of thesis-notes §14.5 is
    10 % of the hover thrust on each rotor (1.1 N) and 0.1 N·m on the joint torque.
    """

    sigma: Mapping[str, float]

    def sample(self, rng: np.random.Generator, input_names: Sequence[str]) -> np.ndarray:
        s = np.array([float(self.sigma.get(n, 0.0)) for n in input_names])
        return rng.standard_normal(len(s)) * s


DEFAULT_NOISE = InputNoise({"F1": 1.1, "F2": 1.1, "tau": 0.1})


@dataclass(frozen=True)
class FlightSettings:
    """When a flight ends, and what disturbs it.

    goal_tolerance (m), speed_tolerance (m/s): the goal counts as reached when the vehicle is
    within both; time_limit (s) ends the flight otherwise. ``noise`` (None: noise-free) with
    its own ``noise_seed``.
    """

    goal_tolerance: float = 0.05
    speed_tolerance: float = 0.05
    time_limit: float = 60.0
    noise: InputNoise | None = None
    noise_seed: int = 0
    violation_tolerance: float = 1e-6
    reach: float = 2.0
    """m: the set point given to the controller lies at most this far from the vehicle,
    on the way to the overlap centroid (a reference governor): the tuned MPC handles
    unit steps well, the many-metre jumps to a far centroid are not what it was tuned for."""
    margin: float = 0.25
    """m by which the node bounds given to the controller are shrunk (constraint
    tightening): the prediction model is linear, the plant is not, and nodes end within
    one expansion step (δ) of an obstacle. Violations are counted against the true node."""
    hold: bool = False
    """Widen the tightened box, face by face, to hold the set point (overlap centroid or
    goal) and the vehicle's position now and one sample ahead — never beyond the node
    itself (thesis-notes §14.6). Without it a thin overlap (under ``margin`` from the
    node's face) or a goal near an obstacle lies outside the box and is never reached, and
    entering a node across its tightened face makes the hard QP infeasible."""


@dataclass
class Violation:
    """The vehicle was outside its current node's bounds (the hard constraint) at t."""

    t: float
    node: int
    depth: float  # m beyond the node's face


@dataclass
class Flight:
    """One flight of Algorithm 2 on the nonlinear plant.

    ``status``: ``reached`` | ``collision`` | ``timeout`` | ``no_path`` | ``diverged`` |
    ``cancelled``; ``reason`` says more. ``x`` holds the model states ``(T, n)``;
    ``positions`` the same trajectory in map coordinates ``(T, d)``. ``nodes[k]`` is the
    current node at step k and ``references[k]`` the map-frame set point; ``cover``/``plan``
    are the final ones (with any grown nodes and re-plans).
    """

    t: np.ndarray
    x: np.ndarray
    u: np.ndarray
    status: str
    reason: str
    nodes: list[int]
    references: np.ndarray
    violations: list[Violation]
    cover: Cover
    plan: PathPlan
    replans: int = 0
    grown: list[int] = field(default_factory=list)
    stats: dict = field(default_factory=dict)
    positions: np.ndarray | None = None

    @property
    def time_to_goal(self) -> float | None:
        return float(self.t[-1]) if self.status == "reached" else None

    @property
    def max_violation(self) -> float:
        return max((v.depth for v in self.violations), default=0.0)


class _Route:
    """The Algorithm 2 bookkeeping: current node, next node, reference (map frame)."""

    def __init__(self, cover: Cover, plan: PathPlan) -> None:
        self.cover, self.plan = cover, plan
        self.current: int | None = None
        self.reference = np.asarray(cover.obstacle_map.goal, float)
        self.replans = 0
        self.grown: list[int] = []

    @property
    def goal(self) -> np.ndarray:
        return np.asarray(self.cover.obstacle_map.goal, float)

    @property
    def node(self) -> AxisBox:
        """The current node's box."""
        return self.cover.nodes[self.current]

    def _aim(self) -> None:
        """ref ← the centroid of the overlap with the next node (the goal in the last)."""
        nxt = self.plan.next(self.current) if self.current is not None else None
        if nxt is None:
            self.reference = self.goal
        else:
            self.reference = np.asarray(nxt[1].center, float)

    def _replan(self, q: np.ndarray) -> bool:
        """Dijkstra again from ``q``; currentNode ← the path's node holding it."""
        self.plan = plan_path(self.cover, start=q)
        self.replans += 1
        if not self.plan.found:
            return False
        self.current = self.plan.locate(q)
        self._aim()
        return True

    def update(self, q: np.ndarray) -> str | None:
        """Advance along the path for the position q; a reason string if no way on."""
        plan = self.plan
        goal_node = plan.node_indices[-1]
        if self.current is None:  # currentNode ← node holding q_curr
            self.current = plan.locate(q)
            if self.current is None:
                return self._leave_cover(q)
            self._aim()
        if self.current == goal_node or self.cover.nodes[goal_node].contains(q):
            self.current = goal_node  # q_curr ∈ goalNode: ref ← q_goal
            self.reference = self.goal
            return None
        nxt = plan.next(self.current)
        if nxt is not None and self.cover.nodes[nxt[0]].contains(q):
            self.current = nxt[0]  # q_curr ∈ nextNode: advance
            self._aim()
            return None
        if self.node.contains(q):
            return None
        # Left the current node: find where we are, or grow a node and re-plan.
        located = plan.locate(q)
        if located is not None:
            self.current = located
            self._aim()
            return None
        if self.cover.contains(q):
            return None if self._replan(q) else f"no path from {_at(q)}"
        return self._leave_cover(q)

    def _leave_cover(self, q: np.ndarray) -> str | None:
        """q_curr ∉ B: grow a node around it, add it, re-run Dijkstra from it."""
        cover, idx = self.cover.with_grown_node(q)
        if idx is None:
            return f"cannot grow a node at {_at(q)}: not in free space"
        self.cover = cover
        self.grown.append(idx)
        return None if self._replan(q) else f"no path from {_at(q)}"

    def step_violation(self, q: np.ndarray) -> float:
        """How far ``q`` lies outside the current node (0 inside) — moving on into the next
        node is what the overlap is for, so that counts as inside."""
        nxt = self.plan.next(self.current)
        if nxt is not None and self.cover.nodes[nxt[0]].contains(q):
            return 0.0
        return self.node.distance_outside(q)


def _at(q: np.ndarray) -> str:
    return "(" + ", ".join(f"{v:.2f}" for v in q) + ")"


def _constraint_box(node: AxisBox, q: np.ndarray, v: np.ndarray, Ts: float,
                    reference: np.ndarray, settings: FlightSettings
                    ) -> tuple[np.ndarray, np.ndarray]:
    """The hard position bounds ``(lo, hi)``: the node shrunk by the margin (constraint
    tightening), widened to hold set point and vehicle when ``settings.hold``."""
    lo, hi = node.shrunk(settings.margin)
    if settings.hold:
        ahead = q + v * Ts
        lo = np.maximum(np.minimum.reduce([lo, reference, q, ahead]), node.lo)
        hi = np.minimum(np.maximum.reduce([hi, reference, q, ahead]), node.hi)
    return lo, hi


def _set_point(reference: np.ndarray, q: np.ndarray, lo: np.ndarray, hi: np.ndarray,
               reach: float) -> np.ndarray:
    """The reference governor: at most ``reach`` from ``q`` towards the reference, inside the
    tightened node."""
    gap = reference - q
    dist = float(functools.reduce(np.hypot, gap))
    ref = q + gap * (reach / dist) if dist > reach else reference
    return np.clip(ref, lo, hi)


class _Log:
    """What a flight records, step by step."""

    def __init__(self, x0: np.ndarray) -> None:
        self.t, self.x = [0.0], [x0.copy()]
        self.u: list[np.ndarray] = []
        self.nodes: list[int] = []
        self.refs: list[np.ndarray] = []
        self.violations: list[Violation] = []

    def record(self, t: float, x: np.ndarray, u: np.ndarray, route: _Route) -> None:
        self.t.append(t)
        self.x.append(x)
        self.u.append(u)
        self.nodes.append(route.current)
        self.refs.append(route.reference.copy())

    def flight(self, status: str, reason: str, route: _Route, stats: dict,
               axes: StateAxes, ipos: Sequence[int], n_inputs: int) -> Flight:
        """The :class:`Flight` (the last input repeated, so ``u`` has a row per sample)."""
        u = self.u + [self.u[-1] if self.u else np.zeros(n_inputs)]
        xs = np.array(self.x)
        return Flight(np.array(self.t), xs, np.array(u), status, reason, self.nodes,
                      np.array(self.refs).reshape(-1, route.cover.dim), self.violations,
                      route.cover, route.plan, route.replans, route.grown, stats,
                      positions=axes.to_map(xs, ipos))


def _outcome(omap: MapBase, q: np.ndarray, speed: float, t: float, goal: np.ndarray,
             settings: FlightSettings) -> tuple[str, str] | None:
    """A collision (checked against the raw obstacles, not the cover) or the goal reached."""
    if not omap.is_free(q):
        return "collision", f"hit an obstacle at {_at(q)}, t = {t:.2f} s"
    if np.linalg.norm(q - goal) < settings.goal_tolerance and speed < settings.speed_tolerance:
        return "reached", ""
    return None


def _command(controller: TrackingController, route: _Route, q: np.ndarray, v: np.ndarray,
             axes: StateAxes, settings: FlightSettings) -> None:
    """What ``AdaptiveMPC(q_curr, ref, bounds of currentNode)`` is given: the governed set
    point and the tightened node box, as model states."""
    lo, hi = _constraint_box(route.node, q, v, controller.sample_time, route.reference,
                             settings)
    ref = _set_point(route.reference, q, lo, hi, settings.reach)
    controller.set_reference(axes.point(ref))
    controller.set_state_bounds(*axes.box(lo, hi), hard=True)


def _apply(plant: PlantLike, u: np.ndarray, x: np.ndarray, Ts: float,
           settings: FlightSettings, rng: np.random.Generator,
           input_names: Sequence[str]) -> tuple[np.ndarray, np.ndarray]:
    """The input (with any noise, saturated) held for one sample on the plant: ``(x, u)``."""
    if settings.noise is not None:
        u = u + settings.noise.sample(rng, input_names)
    u = np.asarray(plant.saturate(u.tolist()))
    return np.asarray(plant.hold(x.tolist(), u.tolist(), Ts)), u


def _check(log: _Log, route: _Route, q: np.ndarray, speed: float, x: np.ndarray, t: float,
           settings: FlightSettings,
           diverged: Callable[[np.ndarray], str | None] | None) -> tuple[str, str] | None:
    """After a step: count a node-constraint violation; the flight's end, if it ended."""
    depth = route.step_violation(q)
    if depth > settings.violation_tolerance:
        log.violations.append(Violation(t, route.current, depth))
    why = diverged(x) if diverged is not None else None
    if why:
        return "diverged", why
    return _outcome(route.cover.obstacle_map, q, speed, t, route.goal, settings)


def fly(cover: Cover, plan: PathPlan, plant: PlantLike, controller: TrackingController,
        x0: np.ndarray, *, state_names: Sequence[str], input_names: Sequence[str],
        axes: StateAxes | None = None,
        settings: FlightSettings = FlightSettings(),
        cancel: threading.Event | None = None,
        progress: Callable[[float], None] | None = None,
        diverged: Callable[[np.ndarray], str | None] | None = None) -> Flight:
    """Fly ``plan`` from ``x0`` (SI, model order) with ``controller`` on ``plant``.

    Parameters
    ----------
    state_names, input_names
        The model's orders.
    axes
        The map ↔ state tie; default the planar one (``x``, ``z`` with rates ``x_dot``,
        ``z_dot``).
    diverged
        Optional check of a state; a returned reason ends the flight as ``diverged``.
    """
    axes = axes or StateAxes(("x", "z"), ("x_dot", "z_dot"), (1.0, 1.0))
    ipos, ivel = axes.indices(state_names)
    Ts = controller.sample_time
    route = _Route(cover, plan)
    rng = np.random.default_rng(settings.noise_seed)
    x = np.asarray(x0, float)
    log = _Log(x)
    status, reason = "timeout", f"goal not reached within {settings.time_limit:g} s"
    if not plan.found:
        status, reason = "no_path", plan.message
    for k in range(int(math.ceil(settings.time_limit / Ts)) if plan.found else 0):
        if cancel is not None and cancel.is_set():
            status, reason = "cancelled", "cancelled by a newer request"
            break
        q = axes.to_map(x, ipos)
        why = route.update(q)  # goal node / next node / leave the cover
        if why:
            status, reason = "no_path", why
            break
        _command(controller, route, q, axes.to_map(x, ivel), axes, settings)
        x, u = _apply(plant, np.asarray(controller.step(k * Ts, x), float), x, Ts, settings,
                      rng, input_names)
        t = (k + 1) * Ts
        log.record(t, x, u, route)
        ending = _check(log, route, axes.to_map(x, ipos), math.hypot(*axes.to_map(x, ivel)), x,
                        t, settings, diverged)
        if ending:
            status, reason = ending
            break
        if progress is not None and k % 20 == 0:
            progress(t / settings.time_limit)
    stats = controller.stats() if plan.found else {}
    return log.flight(status, reason, route, stats, axes, ipos, len(input_names))


def flight_dict(f: Flight, state_names: Sequence[str], input_names: Sequence[str]
                ) -> dict[str, Any]:
    """JSON-ready flight; ``nodes``, ``path``, ``trajectory``, ``violations``, ``status``,
    ``reason`` are contract keys (issue 4, the same in 3-D).

    ``trajectory`` holds ``t`` and every model state by name (SI, the model's frame);
    ``positions`` the flown path in map coordinates by axis name (``x``, ``z`` planar;
    ``x``, ``y``, ``z`` with z up in 3-D); ``nodes`` and ``references`` are map-frame.
    """
    def floats(a):
        return [float(v) for v in np.asarray(a, float)]

    traj = {"t": floats(f.t)}
    traj.update({n: floats(f.x[:, i]) for i, n in enumerate(state_names)})
    axes = f.cover.obstacle_map.axes
    positions = f.positions if f.positions is not None else np.zeros((0, len(axes)))
    return {
        "status": f.status,
        "reason": f.reason,
        "dimension": f.cover.dim,
        "nodes": [list(map(float, b)) for b in f.cover.bounds],
        "path": [int(i) for i in f.plan.node_indices],
        "references": [floats(r) for r in f.plan.references],
        "trajectory": traj,
        "positions": {a: floats(positions[:, i]) for i, a in enumerate(axes)},
        "inputs": {n: floats(f.u[:, i]) for i, n in enumerate(input_names)},
        "current_node": [int(n) for n in f.nodes],
        "violations": {"count": len(f.violations), "max_depth_m": f.max_violation,
                       "events": [{"t": v.t, "node": v.node, "depth_m": v.depth}
                                  for v in f.violations]},
        "replans": f.replans,
        "grown_nodes": [int(i) for i in f.grown],
        "time_to_goal_s": f.time_to_goal,
        "solver": f.stats,
    }


__all__ = ["DEFAULT_NOISE", "Flight", "FlightSettings", "InputNoise", "PlantLike", "StateAxes",
           "TrackingController", "Violation", "fly", "flight_dict"]
