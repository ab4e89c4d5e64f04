"""Algorithm 2 — flying a planned node path with a constrained tracking controller.

Every control step the reference is the centroid of the overlap between the current node
and the next one on the path (the goal itself once the vehicle is in the goal node), and
the current node's bounds are hard x/z constraints of the controller. Nodes advance when
the vehicle enters the next node; when it leaves the cover a node is grown around it and
the path is re-planned from there (thesis-notes §14.4).

The controller is reached through the small :class:`TrackingController` interface, so any
MPC that can move its set point and position bounds cheaply fits (``controllers.mpc``).
"""

from __future__ import annotations

import math
import threading
from dataclasses import dataclass, field
from typing import Any, Callable, Mapping, Protocol, Sequence

import numpy as np

from .cover import Cover
from .graph import PathPlan, plan_path
from .maps import Rect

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


@dataclass
class Violation:
    """The vehicle was outside its current node's bounds (the hard constraint) at t."""

    t: float
    node: int
    depth: float  # m beyond the node's edge


@dataclass
class Flight:
    """One flight of Algorithm 2 on the nonlinear plant.

    ``status``: ``reached`` | ``collision`` | ``timeout`` | ``no_path`` | ``diverged`` |
    ``cancelled``; ``reason`` says more. ``nodes[k]`` is the current node at step k and
    ``references[k]`` the (x, z) set point; ``cover``/``plan`` are the final ones (with any
    grown nodes and re-plans).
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

    @property
    def time_to_goal(self) -> float | None:
        return float(self.t[-1]) if self.status == "reached" else None

    @property
    def max_violation(self) -> float:
        return max((v.depth for v in self.violations), default=0.0)


def _tightened(rect: Rect, margin: float) -> tuple[np.ndarray, np.ndarray]:
    """Bounds of rect shrunk by margin on every side (to its centre line if too thin)."""
    c = rect.center
    lo = np.minimum([rect.xmin + margin, rect.zmin + margin], c)
    hi = np.maximum([rect.xmax - margin, rect.zmax - margin], c)
    return lo, hi


def _inside_depth(rect: Rect, q: Sequence[float]) -> float:
    """How far q lies outside rect (0 inside)."""
    dx = max(rect.xmin - q[0], 0.0, q[0] - rect.xmax)
    dz = max(rect.zmin - q[1], 0.0, q[1] - rect.zmax)
    return math.hypot(dx, dz)


class _Route:
    """The Algorithm 2 bookkeeping: current node, next node, reference."""

    def __init__(self, cover: Cover, plan: PathPlan) -> None:
        self.cover, self.plan = cover, plan
        self.current: int | None = None
        self.reference = np.asarray(cover.obstacle_map.goal, float)
        self.replans = 0
        self.grown: list[int] = []

    @property
    def goal(self) -> np.ndarray:
        return np.asarray(self.cover.obstacle_map.goal, float)

    def _aim(self) -> None:
        nxt = self.plan.next(self.current) if self.current is not None else None
        if nxt is None:
            self.reference = self.goal
        else:
            self.reference = np.asarray(nxt[1].center, float)

    def _replan(self, q: np.ndarray) -> bool:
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
        if self.current is None:
            self.current = plan.locate(q)
            if self.current is None:
                return self._leave_cover(q)
            self._aim()
        if self.current == goal_node or self.cover.nodes[goal_node].contains(q):
            self.current = goal_node
            self.reference = self.goal
            return None
        nxt = plan.next(self.current)
        if nxt is not None and self.cover.nodes[nxt[0]].contains(q):
            self.current = nxt[0]
            self._aim()
            return None
        if self.cover.nodes[self.current].contains(q):
            return None
        # Left the current node: find where we are, or grow a node and re-plan.
        located = plan.locate(q)
        if located is not None:
            self.current = located
            self._aim()
            return None
        if self.cover.contains(q):
            return None if self._replan(q) else f"no path from ({q[0]:.2f}, {q[1]:.2f})"
        return self._leave_cover(q)

    def _leave_cover(self, q: np.ndarray) -> str | None:
        cover, idx = self.cover.with_grown_node(q)
        if idx is None:
            return f"cannot grow a node at ({q[0]:.2f}, {q[1]:.2f}): not in free space"
        self.cover = cover
        self.grown.append(idx)
        return None if self._replan(q) else f"no path from ({q[0]:.2f}, {q[1]:.2f})"


def fly(cover: Cover, plan: PathPlan, plant: PlantLike, controller: TrackingController,
        x0: np.ndarray, *, state_names: Sequence[str], input_names: Sequence[str],
        settings: FlightSettings = FlightSettings(),
        cancel: threading.Event | None = None,
        progress: Callable[[float], None] | None = None,
        diverged: Callable[[np.ndarray], str | None] | None = None) -> Flight:
    """Fly ``plan`` from ``x0`` (SI, model order) with ``controller`` on ``plant``.

    Parameters
    ----------
    state_names, input_names
        The model's orders; positions are the states ``x`` and ``z``.
    diverged
        Optional check of a state; a returned reason ends the flight as ``diverged``.
    """
    ix, iz = state_names.index("x"), state_names.index("z")
    ivx, ivz = state_names.index("x_dot"), state_names.index("z_dot")
    Ts = controller.sample_time
    omap = cover.obstacle_map
    route = _Route(cover, plan)
    rng = np.random.default_rng(settings.noise_seed)
    x = np.asarray(x0, float)
    ts, xs, us, nodes, refs, violations = [0.0], [x.copy()], [], [], [], []
    status, reason = "timeout", f"goal not reached within {settings.time_limit:g} s"
    if not plan.found:
        return Flight(np.array(ts), np.array(xs), np.zeros((1, len(input_names))), "no_path",
                      plan.message, [], np.zeros((0, 2)), [], cover, plan)
    steps = int(math.ceil(settings.time_limit / Ts))
    for k in range(steps):
        if cancel is not None and cancel.is_set():
            status, reason = "cancelled", "cancelled by a newer request"
            break
        q = x[[ix, iz]]
        why = route.update(q)
        if why:
            status, reason = "no_path", why
            break
        lo, hi = _tightened(route.cover.nodes[route.current], settings.margin)
        ref = route.reference
        gap = ref - q
        dist = float(np.hypot(*gap))
        if dist > settings.reach:
            ref = q + gap * (settings.reach / dist)
        ref = np.clip(ref, lo, hi)
        controller.set_reference({"x": float(ref[0]), "z": float(ref[1])})
        controller.set_state_bounds({"x": lo[0], "z": lo[1]}, {"x": hi[0], "z": hi[1]}, hard=True)
        u = np.asarray(controller.step(k * Ts, x), float)
        if settings.noise is not None:
            u = u + settings.noise.sample(rng, input_names)
        u = np.asarray(plant.saturate(u.tolist()))
        x = np.asarray(plant.hold(x.tolist(), u.tolist(), Ts))
        t = (k + 1) * Ts
        ts.append(t)
        xs.append(x)
        us.append(u)
        nodes.append(route.current)
        refs.append(route.reference.copy())
        q = x[[ix, iz]]
        depth = _inside_depth(route.cover.nodes[route.current], q)
        nxt = route.plan.next(route.current)
        if nxt is not None and route.cover.nodes[nxt[0]].contains(q):
            depth = 0.0  # moving on into the next node is what the overlap is for
        if depth > settings.violation_tolerance:
            violations.append(Violation(t, route.current, depth))
        if diverged is not None:
            why = diverged(x)
            if why:
                status, reason = "diverged", why
                break
        if not omap.is_free(q):
            status, reason = "collision", f"hit an obstacle at ({q[0]:.2f}, {q[1]:.2f}), t = {t:.2f} s"
            break
        speed = math.hypot(x[ivx], x[ivz])
        if (np.linalg.norm(q - route.goal) < settings.goal_tolerance
                and speed < settings.speed_tolerance):
            status, reason = "reached", ""
            break
        if progress is not None and k % 20 == 0:
            progress(t / settings.time_limit)
    us.append(us[-1] if us else np.zeros(len(input_names)))
    return Flight(np.array(ts), np.array(xs), np.array(us), status, reason, nodes,
                  np.array(refs).reshape(-1, 2), violations, route.cover, route.plan,
                  route.replans, route.grown, controller.stats())


def flight_dict(f: Flight, state_names: Sequence[str], input_names: Sequence[str]
                ) -> dict[str, Any]:
    """JSON-ready flight; ``nodes``, ``path``, ``trajectory``, ``violations``, ``status``,
    ``reason`` are contract keys (issue 4)."""
    def floats(a):
        return [float(v) for v in np.asarray(a, float)]

    traj = {"t": floats(f.t)}
    traj.update({n: floats(f.x[:, i]) for i, n in enumerate(state_names)})
    return {
        "status": f.status,
        "reason": f.reason,
        "nodes": [list(map(float, b)) for b in f.cover.bounds],
        "path": [int(i) for i in f.plan.node_indices],
        "references": [floats(r) for r in f.plan.references],
        "trajectory": traj,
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
