"""The 3-D scene: vehicle meshes (trimesh, built once per vehicle and cached), their poses
along a run, and the planner's obstacle map.

Display frame: z up, metres. Planar vehicles fly in the x–z plane (y = const); the
quadrotors' earth frame has z down, so it is shown rotated by π about x (x, −y, −z). That
rotation is the planner's own map ↔ model tie (:data:`workbench.engine.planning.QUADROTOR_AXES`,
thesis-notes §14.6), taken from there: the display frame *is* the 3-D maps' frame (z up,
x forward, y left), so a 3-D map, its cover, path and Monte Carlo traces are drawn in their
own coordinates and a quadrotor flight's model states land on its map-frame ``positions``.
Only transforms change during playback; meshes are sent once per scene.
"""

from __future__ import annotations

import functools
import math
from dataclasses import dataclass
from typing import Any, Mapping, Sequence

import numpy as np
import trimesh
from scipy.spatial.transform import Rotation

import models

from ...engine.planning import QUADROTOR_AXES
from .shared import IdentityCache

# -- colours (RGBA) --------------------------------------------------------------------------
BODY = (52, 101, 164, 255)
BODY_PARTNER = (150, 150, 150, 255)
ARM = (60, 60, 60, 255)
ROTOR = (30, 30, 30, 200)
ROD = (200, 120, 40, 255)
MASS = (204, 64, 40, 255)
THRUST = (46, 160, 67, 255)

VEHICLE_HEIGHT = 1.5
"""Hover is drawn this far above the grid, so that steps down stay visible."""
PARTNER_OFFSET_Y = 1.2
"""The comparison vehicle flies beside the main one, shifted in y (out of the x–z plane)."""
THRUST_SCALE = 0.25
"""Length (m) of a thrust bar at the hover thrust of that rotor."""

_FLIP = Rotation.from_matrix(np.diag(QUADROTOR_AXES.signs))
"""NED earth/body → z-up display: the planner's (x, y, z)_map = (x, −y, −z)_model, a rotation
by π about x (positions go through QUADROTOR_AXES itself, attitudes through this)."""


# -- meshes ----------------------------------------------------------------------------------
def _linear(rgba: Sequence[int]) -> np.ndarray:
    """sRGB colour → the linear values glTF stores (else the browser shows it washed out)."""
    c = np.asarray(rgba, float) / 255.0
    rgb = np.where(c[:3] <= 0.04045, c[:3] / 12.92, ((c[:3] + 0.055) / 1.055) ** 2.4)
    return np.append(rgb, c[3:])


def _colored(mesh: trimesh.Trimesh, rgba: Sequence[int]) -> trimesh.Trimesh:
    # viser's client reads vertex colours as sRGB, as given; PBR factors are linear.
    mesh.visual.face_colors = np.tile(np.asarray(rgba, np.uint8), (len(mesh.faces), 1))
    return mesh


def _rotor_disc(radius: float, at: Sequence[float]) -> trimesh.Trimesh:
    disc = trimesh.creation.cylinder(radius=radius, height=0.012, sections=32)
    disc.apply_translation(at)
    return _colored(disc, ROTOR)


def _arm(a: Sequence[float], b: Sequence[float], radius: float) -> trimesh.Trimesh:
    return _colored(trimesh.creation.cylinder(radius=radius, segment=np.array([a, b])), ARM)


@functools.lru_cache(maxsize=None)
def body_mesh(model_name: str, *, partner: bool = False) -> trimesh.Trimesh:
    """Body, rotor arms and rotor discs in the display body frame (z up, x forward).

    Cached: each vehicle is built once per process and reused by every scene.
    """
    spec = models.SPECS[model_name]
    p = spec.default_params("thesis")
    color = BODY_PARTNER if partner else BODY
    parts: list[trimesh.Trimesh] = []
    if spec.planar:
        half_l, h = p["L"] / 2, p.get("h", models.TABLE_4_1["h"])
        parts.append(_colored(trimesh.creation.box(extents=(0.12, 0.12, h)), color))
        for side in (-1, 1):
            tip = (side * half_l, 0.0, h / 2 - 0.02)
            parts.append(_arm((0, 0, h / 2 - 0.02), tip, 0.012))
            parts.append(_colored(trimesh.creation.cylinder(radius=0.02, height=0.05,
                                                            sections=16), ARM)
                         .apply_translation((tip[0], 0, tip[2] + 0.025)))
            parts.append(_rotor_disc(0.11, (tip[0], 0.0, tip[2] + 0.055)))
    else:
        a = p["d"] / math.sqrt(2)
        parts.append(_colored(trimesh.creation.box(extents=(0.16, 0.16, 0.07)), color))
        for sx, sy in _ROTOR_SIGNS:
            tip = (sx * a, sy * a, 0.0)
            parts.append(_arm((0, 0, 0), tip, 0.012))
            parts.append(_rotor_disc(0.1, (tip[0], tip[1], 0.04)))
    return trimesh.util.concatenate(parts)


@functools.lru_cache(maxsize=None)
def appendage_mesh(model_name: str) -> trimesh.Trimesh | None:
    """Rod plus point mass hanging from the joint (origin) along −z; None without one."""
    spec = models.SPECS[model_name]
    if not spec.appendage_states:
        return None
    p = spec.default_params("thesis")
    length = p["l"]
    rod = _colored(trimesh.creation.cylinder(radius=0.008, segment=[(0, 0, 0), (0, 0, -length)]),
                   ROD)
    radius = 0.035 * (p["m"] / 0.75) ** (1 / 3)  # sphere volume follows the mass
    mass = _colored(trimesh.creation.icosphere(subdivisions=2, radius=radius),
                    MASS).apply_translation((0, 0, -length))
    hinge = _colored(trimesh.creation.icosphere(subdivisions=1, radius=0.015), ARM)
    return trimesh.util.concatenate([rod, mass, hinge])


@functools.lru_cache(maxsize=None)
def thrust_bar_mesh() -> trimesh.Trimesh:
    """Unit bar from the origin along +z; scaled in z by the rotor's thrust."""
    bar = trimesh.creation.cylinder(radius=0.012, segment=[(0, 0, 0), (0, 0, 1.0)], sections=12)
    return _colored(bar, THRUST)


@functools.lru_cache(maxsize=None)
def unit_box() -> trimesh.Trimesh:
    """1 × 1 × 1 box centred at the origin: one mesh, many instances (planner nodes)."""
    return trimesh.creation.box(extents=(1.0, 1.0, 1.0))


def translucent(mesh: trimesh.Trimesh, rgba: Sequence[int]) -> trimesh.Trimesh:
    """A copy with one blended PBR material, which glTF viewers draw see-through."""
    out = mesh.copy()
    material = trimesh.visual.material.PBRMaterial(
        baseColorFactor=list(_linear(rgba)), alphaMode="BLEND", doubleSided=True,
        metallicFactor=0.0, roughnessFactor=1.0)
    out.visual = trimesh.visual.TextureVisuals(material=material)
    return out


# Quadrotor "x" rotor layout (display body frame, y flipped): rotors 1..4 are front-left,
# front-right, rear-right, rear-left in the thesis' NED body frame (from the U ↔ ω² map).
_ROTOR_SIGNS = ((1, 1), (1, -1), (-1, -1), (-1, 1))


def rotor_positions(model_name: str) -> np.ndarray:
    """Where each rotor's thrust bar starts, display body frame (r, 3)."""
    spec = models.SPECS[model_name]
    p = spec.default_params("thesis")
    if spec.planar:
        top = p.get("h", models.TABLE_4_1["h"]) / 2 + 0.05
        return np.array([(-p["L"] / 2, 0.0, top), (p["L"] / 2, 0.0, top)])
    a = p["d"] / math.sqrt(2)
    return np.array([(sx * a, sy * a, 0.05) for sx, sy in _ROTOR_SIGNS])


# -- poses along a run -----------------------------------------------------------------------
@dataclass(frozen=True)
class Track:
    """Display poses of one vehicle at every output sample of a run.

    Attributes
    ----------
    t : (m,) s
    body_position : (m, 3), body_wxyz : (m, 4)
    joint_position, joint_wxyz : (m, 3), (m, 4) or None without an appendage
    thrust : (m, r) rotor thrusts as a fraction of hover (bar length / THRUST_SCALE)
    """

    model_name: str
    t: np.ndarray
    body_position: np.ndarray
    body_wxyz: np.ndarray
    joint_position: np.ndarray | None
    joint_wxyz: np.ndarray | None
    thrust: np.ndarray | None

    def index(self, time: float) -> int:
        """Sample at or just before ``time`` (clamped to the run)."""
        k = int(np.searchsorted(self.t, time, side="right")) - 1
        return min(max(k, 0), len(self.t) - 1)

    @property
    def duration(self) -> float:
        return float(self.t[-1]) if len(self.t) else 0.0

    def path(self, max_points: int = 400) -> np.ndarray:
        """Body positions, thinned for a trajectory trace (p, 3)."""
        step = max(1, math.ceil(len(self.t) / max_points))
        pts = self.body_position[::step]
        if len(self.t) and (len(self.t) - 1) % step:
            pts = np.vstack([pts, self.body_position[-1:]])
        return pts


def _about_minus_y(angle: np.ndarray) -> np.ndarray:
    """Quaternions (m, 4) of counter-clockwise rotations in the x–z plane (seen with x
    right and z up, i.e. about −y)."""
    half = 0.5 * np.asarray(angle, float)
    return np.column_stack([np.cos(half), np.zeros_like(half), -np.sin(half),
                            np.zeros_like(half)])


def track_from_states(model: models.Model, t: np.ndarray, x: np.ndarray,
                      u: np.ndarray | None = None) -> Track:
    """Poses of ``model`` along states ``x`` (m, n) (SI, model order) and inputs ``u``."""
    spec = model.spec
    col = {name: x[:, i] for i, name in enumerate(model.state_names)}
    m = len(t)
    p = model.params
    joint_pos = joint_q = None
    if spec.planar:
        th1 = col["theta1"]
        pos = np.column_stack([col["x"], np.zeros(m), col["z"]])
        q_body = _about_minus_y(th1)
        if "theta2" in col:
            half_h = p["h"] / 2
            joint_pos = pos + np.column_stack([half_h * np.sin(th1), np.zeros(m),
                                               -half_h * np.cos(th1)])
            # θ2 is the absolute rod angle; the rod hangs down at θ2 = π/2.
            joint_q = _about_minus_y(col["theta2"] - math.pi / 2)
    else:
        pos = QUADROTOR_AXES.to_map(x, QUADROTOR_AXES.indices(model.state_names)[0])
        ned = Rotation.from_euler("ZYX", np.column_stack([col["psi"], col["theta"], col["phi"]]))
        q_body = (_FLIP * ned * _FLIP).as_quat(scalar_first=True)
        if "phi_a" in col:
            joint_pos = pos.copy()
            pend = (Rotation.from_euler("y", col["theta_a"][:, None])
                    * Rotation.from_euler("x", col["phi_a"][:, None]))
            joint_q = (_FLIP * pend * _FLIP).as_quat(scalar_first=True)
    return Track(model.name, np.asarray(t, float), pos, q_body, joint_pos, joint_q,
                 None if u is None else rotor_thrusts(model, u))


def rotor_thrusts(model: models.Model, u: np.ndarray) -> np.ndarray:
    """Per-rotor thrust as a fraction of its hover value (m, r)."""
    u = np.atleast_2d(np.asarray(u, float))
    _, u_e = model.hover()
    if model.spec.planar:
        idx = [model.input_index(n) for n in model.spec.rotor_inputs]
        return u[:, idx] / u_e[idx]
    p = model.params
    a = p["d"] / math.sqrt(2)
    s = np.column_stack([u[:, 0] / p["K_T"], u[:, 1] / (p["K_T"] * a), u[:, 2] / (p["K_T"] * a),
                         u[:, 3] / p["K_d"]])
    mix = np.array([[1, 1, 1, 1], [1, -1, 1, -1], [1, -1, -1, 1], [1, 1, -1, -1]]) / 4.0
    omega_sq = np.clip(s @ mix.T, 0.0, None)  # ω_i² of rotors 1..4 (thesis-notes §6.3)
    return omega_sq * p["K_T"] / (u_e[0] / 4)


_TRACKS = IdentityCache(16)
"""Poses by the result they are of: a presenter's run is posed once for all its followers."""


def track_from_result(result: Any) -> Track:
    """Poses along an engine :class:`~workbench.engine.Result` (computed once per result
    object: :class:`~.shared.IdentityCache`)."""
    return _TRACKS.get([result], "track", lambda: track_from_states(
        result.model, result.sim.t, result.sim.x, result.sim.u))


def track_from_trajectory(trajectory: Mapping[str, Sequence[float]],
                          model_name: str | None = None,
                          inputs: Mapping[str, Sequence[float]] | None = None) -> Track | None:
    """Poses along a planner flight's ``trajectory`` (``t`` plus each state by name, SI, the
    model's frame) and, given its ``inputs`` (each input by name), the thrust bars."""
    if model_name is None:
        model_name = next((n for n in ("birotor_appendage", "birotor", "quadrotor_appendage",
                                       "quadrotor")
                           if set(models.SPECS[n].state_names) <= set(trajectory)), None)
    if model_name is None or "t" not in trajectory:
        return None
    model = models.get(model_name)
    x = np.column_stack([np.asarray(trajectory[n], float) for n in model.state_names])
    u = None
    if inputs and all(len(inputs.get(n, ())) == len(x) for n in model.input_names):
        u = np.column_stack([np.asarray(inputs[n], float) for n in model.input_names])
    return track_from_states(model, np.asarray(trajectory["t"], float), np.nan_to_num(x),
                             None if u is None else np.nan_to_num(u))


# -- scene nodes of one vehicle ------------------------------------------------------------------
class VehicleNodes:
    """The scene nodes of one vehicle in one scene (a browser's, or the shared one).

    Meshes are added once; :meth:`show` only moves frames and rescales thrust bars.
    """

    def __init__(self, scene: Any, name: str, model_name: str, *, partner: bool = False,
                 label: str = "", offset: Sequence[float] = (0.0, 0.0, 0.0)) -> None:
        self.model_name = model_name
        self.name = name
        self.offset = np.asarray(offset, float)
        self.body = scene.add_frame(f"{name}/body", show_axes=False, position=self.offset)
        scene.add_mesh_trimesh(f"{name}/body/mesh", body_mesh(model_name, partner=partner),
                               cast_shadow=False, receive_shadow=False)
        self.bars = []
        for i, at in enumerate(rotor_positions(model_name)):
            self.bars.append(scene.add_mesh_trimesh(
                f"{name}/body/thrust{i}", thrust_bar_mesh(), position=tuple(at),
                scale=(1.0, 1.0, THRUST_SCALE), cast_shadow=False, receive_shadow=False))
        if label:
            scene.add_label(f"{name}/body/label", label, position=(0.0, 0.0, 0.45))
        mesh = appendage_mesh(model_name)
        self.joint = None
        if mesh is not None:
            self.joint = scene.add_frame(f"{name}/joint", show_axes=False, position=self.offset)
            scene.add_mesh_trimesh(f"{name}/joint/mesh", mesh, cast_shadow=False,
                                   receive_shadow=False)
        self._last_bar: list[float] = [THRUST_SCALE] * len(self.bars)
        self._shown: tuple[Track | None, int] = (None, -1)

    def show(self, track: Track, k: int) -> None:
        """Move the vehicle to sample ``k`` of ``track`` (nothing is sent if it is there)."""
        if self._shown[0] is track and self._shown[1] == k:
            return
        self._shown = (track, k)
        self.body.position = tuple(track.body_position[k] + self.offset)
        self.body.wxyz = tuple(track.body_wxyz[k])
        if self.joint is not None and track.joint_position is not None:
            self.joint.position = tuple(track.joint_position[k] + self.offset)
            self.joint.wxyz = tuple(track.joint_wxyz[k])
        if track.thrust is not None:
            for i, bar in enumerate(self.bars):
                length = max(1e-3, float(track.thrust[k, i]) * THRUST_SCALE)
                if abs(length - self._last_bar[i]) > 1e-3:  # skip unchanged props
                    bar.scale = (1.0, 1.0, length)
                    self._last_bar[i] = length

    def remove(self, scene: Any) -> None:
        scene.remove_by_name(self.name)


def path_segments(points: np.ndarray) -> np.ndarray:
    """Consecutive points as line segments (p−1, 2, 3) for ``add_line_segments``."""
    points = np.asarray(points, float)
    if len(points) < 2:
        return np.zeros((0, 2, 3))
    return np.stack([points[:-1], points[1:]], axis=1)


# -- the planner's map -----------------------------------------------------------------------
NODE_RGBA = (70, 140, 230, 60)
NODE_RGBA_3D = (70, 140, 230, 22)
"""3-D nodes overlap several deep along any line of sight: each much fainter."""
OBSTACLE_RGBA = (90, 90, 90, 255)
OBSTACLE_RGBA_3D = (110, 110, 110, 150)
"""3-D obstacles are see-through (walls would hide the path and the vehicle behind them);
their edges are drawn dark."""
EDGE_RGB = (45, 45, 45)
MAP_DEPTH = 1.0
"""Thickness (y) of the drawn obstacles and nodes; the map itself is the x–z plane."""
LAYERS = {"start": -0.6, "montecarlo": -0.65, "path": -0.7, "centroids": -0.75,
          "flown": -0.8, "vehicle": -0.9}
"""y (m) at which each element of a planar map is drawn, in front of the nodes (|y| <
0.3) and obstacles (|y| < 0.5), seen from −y: the order they cover each other in."""
MARKER_RADIUS = {2: 0.35, 3: 0.25}
"""Start/goal sphere radius (m): 3-D maps are rooms a few metres high."""
LINE_PX = {"path": 4.0, "flown": 3.0, "montecarlo": 1.5, "edges": 1.5, "bounds": 2.0}
"""Line widths (screen pixels) in a 3-D map, seen from anywhere between 2 and 30 m: world
widths thin enough not to hide a 3 m high room are below a pixel from across it. (A planar
map is seen from one distance and keeps world widths.)"""
STATUS_RGB = {"reached": (31, 119, 180), "collision": (214, 39, 40)}
OTHER_RGB = (120, 120, 120)


@functools.lru_cache(maxsize=None)
def node_box(dimension: int = 2) -> trimesh.Trimesh:
    """The unit box every cover node is drawn with (translucent, batched)."""
    return translucent(unit_box(), NODE_RGBA if dimension == 2 else NODE_RGBA_3D)


def display_points(points: Any, dimension: int, layer: str = "path") -> np.ndarray:
    """Map-frame points ``(p, dim)`` in the display frame ``(p, 3)``.

    A planar map is the x–z plane, drawn at ``y = LAYERS[layer]``; a 3-D map's frame is
    the display frame (z up), so its points are drawn as they are.
    """
    q = np.asarray(points, float).reshape(-1, dimension)
    if dimension == 3:
        return q
    return np.column_stack([q[:, 0], np.full(len(q), LAYERS[layer]), q[:, 1]])


def box_corners(b: Sequence[float]) -> np.ndarray:
    """The 8 corners (8, 3) of a box ``[xmin, xmax, ymin, ymax, zmin, zmax]``."""
    x, y, z = b[0:2], b[2:4], b[4:6]
    return np.array([(x[i], y[j], z[k]) for i in (0, 1) for j in (0, 1) for k in (0, 1)],
                    float)


_BOX_EDGES = [(a, b) for a in range(8) for b in range(a + 1, 8)
              if bin(a ^ b).count("1") == 1]  # corners that differ along one axis


def box_edges(boxes: Any) -> np.ndarray:
    """The 12 edges of each box ``(k, 6)`` as line segments ``(12k, 2, 3)``."""
    b = np.asarray(boxes, float).reshape(-1, 6)
    if not len(b):
        return np.zeros((0, 2, 3))
    return np.concatenate([box_corners(r)[np.array(_BOX_EDGES)] for r in b])


def obstacle_mesh(obstacle_map: Any) -> trimesh.Trimesh | None:
    """All obstacles of a map as one mesh: a planar map's extruded MAP_DEPTH in y, a 3-D
    map's boxes as they are (translucent)."""
    from planner import ConvexPolygon

    if obstacle_map.dim == 3:
        b = obstacle_map.boxes
        if not len(b):
            return None
        parts = [trimesh.creation.box(extents=r[1::2] - r[0::2]).apply_translation(
                 (r[0::2] + r[1::2]) / 2) for r in b]
        return translucent(trimesh.util.concatenate(parts), OBSTACLE_RGBA_3D)
    parts = []
    for ob in obstacle_map.obstacles:
        if isinstance(ob, ConvexPolygon):
            v = ob.as_array()
            prism = trimesh.creation.convex_hull(np.vstack([
                np.column_stack([v[:, 0], np.full(len(v), -MAP_DEPTH / 2), v[:, 1]]),
                np.column_stack([v[:, 0], np.full(len(v), MAP_DEPTH / 2), v[:, 1]])]))
            parts.append(prism)
        else:
            box = trimesh.creation.box(extents=(ob.xmax - ob.xmin, MAP_DEPTH, ob.zmax - ob.zmin))
            box.apply_translation(((ob.xmin + ob.xmax) / 2, 0, (ob.zmin + ob.zmax) / 2))
            parts.append(box)
    if not parts:
        return None
    return _colored(trimesh.util.concatenate(parts), OBSTACLE_RGBA)


def node_instances(bounds: np.ndarray, *, depth: float = MAP_DEPTH * 0.6
                   ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Per-instance (wxyzs, positions, scales), each ``(n, 4)``, ``(n, 3)``, ``(n, 3)``, that
    turn the unit box into each node: a rectangle ``[xmin, xmax, zmin, zmax]`` (``depth``
    thick in y) or a box ``[xmin, xmax, ymin, ymax, zmin, zmax]`` (m, map frame)."""
    b = np.asarray(bounds, float)
    b = b.reshape(-1, 6 if b.ndim == 2 and b.shape[1] == 6 else 4)
    n = len(b)
    lo, hi = b[:, 0::2], b[:, 1::2]
    if b.shape[1] == 6:
        positions, scales = (lo + hi) / 2, hi - lo
    else:
        positions = np.column_stack([(lo[:, 0] + hi[:, 0]) / 2, np.zeros(n),
                                     (lo[:, 1] + hi[:, 1]) / 2])
        scales = np.column_stack([hi[:, 0] - lo[:, 0], np.full(n, depth), hi[:, 1] - lo[:, 1]])
    wxyzs = np.tile([1.0, 0.0, 0.0, 0.0], (n, 1))
    return wxyzs, positions, scales


def workspace_edges(bounds: Sequence[float]) -> np.ndarray:
    """The workspace outline as line segments (display frame): a planar map's rectangle in
    the x–z plane, a 3-D map's 12 box edges."""
    if len(bounds) == 6:
        return box_edges([bounds])
    xmin, xmax, zmin, zmax = bounds
    corners = np.array([(xmin, 0, zmin), (xmax, 0, zmin), (xmax, 0, zmax),
                        (xmin, 0, zmax), (xmin, 0, zmin)], float)
    return path_segments(corners)


def map_camera(bounds: Sequence[float]) -> tuple[tuple[float, ...], tuple[float, ...]]:
    """(position, look_at) that shows a map whole. A 3-D map: from the −y side (y is left,
    so x runs left to right), behind its start end and above it. A planar map (its x–z
    plane at y = 0): square on from −y, a little above its middle (the thesis' 20 × 20 m
    map from 32 m)."""
    b = np.asarray(bounds, float)
    lo, hi = b[0::2], b[1::2]
    centre, size = (lo + hi) / 2, hi - lo
    if len(b) == 4:
        reach = float(max(size[0], size[1]))
        look_at = np.array([centre[0], 0.0, centre[1]])
        return (tuple(map(float, look_at + np.array([0.0, -1.6 * reach, 0.2 * reach]))),
                tuple(map(float, look_at)))
    reach = float(max(size[0], size[1]))
    position = centre + np.array([-0.1 * size[0], -0.5 * size[1] - 0.7 * reach,
                                  0.5 * size[2] + 0.5 * reach])
    return tuple(map(float, position)), tuple(map(float, centre))


def trace_segments(runs: Sequence[Mapping[str, Any]], axes: Sequence[str]
                   ) -> tuple[np.ndarray, np.ndarray]:
    """Every Monte Carlo run's path (its map-frame ``axes`` lists) as line segments
    ``(s, 2, 3)`` (display frame) and their colours ``(s, 2, 3)`` by the run's status."""
    segs, colors = [], []
    for r in runs:
        cols = [np.asarray(r.get(a, []), float) for a in axes]
        if min(len(c) for c in cols) < 2 or len({len(c) for c in cols}) != 1:
            continue
        seg = path_segments(display_points(np.column_stack(cols), len(axes), "montecarlo"))
        segs.append(seg)
        rgb = STATUS_RGB.get(r.get("status"), OTHER_RGB)
        colors.append(np.broadcast_to(np.asarray(rgb, np.uint8), seg.shape))
    if not segs:
        return np.zeros((0, 2, 3)), np.zeros((0, 2, 3), np.uint8)
    return np.concatenate(segs), np.concatenate(colors)


VEHICLE_FRAME_PAD = 0.5
"""m around the vehicles' paths the camera keeps in view (a vehicle is about 0.5 m across)."""
VEHICLE_FRAME_MIN = 1.2
"""m: the smallest stretch the vehicle camera frames (a vehicle hovering in place)."""


def vehicle_camera(points: np.ndarray) -> tuple[tuple[float, ...], tuple[float, ...]]:
    """(position, look_at) that frames the vehicles' body positions ``points`` (p, 3),
    display frame: from the −y side and a little above, far enough for the longest extent
    of their box (padded by :data:`VEHICLE_FRAME_PAD`, at least :data:`VEHICLE_FRAME_MIN`).
    A 1 m step of the bi-rotor is seen from about 2.7 m."""
    pts = np.asarray(points, float).reshape(-1, 3)
    if not len(pts) or not np.isfinite(pts).all():
        return CAMERAS["vehicle"]
    lo, hi = pts.min(axis=0) - VEHICLE_FRAME_PAD, pts.max(axis=0) + VEHICLE_FRAME_PAD
    centre = (lo + hi) / 2
    reach = float(max((hi - lo).max(), VEHICLE_FRAME_MIN))
    position = centre + np.array([0.0, -(1.0 * reach + 0.6), 0.3 * reach + 0.3])
    return tuple(map(float, position)), tuple(map(float, centre))


# -- one browser's scene ---------------------------------------------------------------------
TRACE_COLORS = ((31, 119, 180), (214, 39, 40), (44, 160, 44))
CAMERAS = {
    # (position, look_at): the x–z plane seen from −y, slightly from above and the side.
    "vehicle": ((0.1, -2.5, 2.1), (0.5, 0.5, VEHICLE_HEIGHT - 0.05)),
    "planner": ((10.0, -32.0, 14.0), (10.0, 0.0, 10.0)),
}


class SceneView:
    """Everything one session draws: the vehicles of the latest run(s) with their traces,
    and the planner's map, graph, path and flights. Two roots, one visible at a time.

    The planner's root holds a planar map (its x–z plane at y = 0) or a 3-D map (in its own
    frame, the display frame); see :func:`display_points`.
    """

    def __init__(self, scene: Any, *, prefix: str) -> None:
        self.scene = scene
        self.prefix = prefix
        self.vehicle_root = f"{prefix}/vehicles"
        self.planner_root = f"{prefix}/planner"
        self._vroot = scene.add_frame(self.vehicle_root, show_axes=False,
                                      position=(0.0, 0.0, VEHICLE_HEIGHT))
        self._proot = scene.add_frame(self.planner_root, show_axes=False, visible=False)
        self._vehicles: list[tuple[VehicleNodes, Track]] = []
        self._layout: tuple = ()
        self._flight: tuple[VehicleNodes, Track] | None = None
        self._map_key: Any = None
        self.dimension = 2
        """Of the map shown (2 or 3)."""
        self.map_bounds: tuple[float, ...] = ()
        self.nodes: Any = None
        """The cover's node mesh (a batched-mesh handle), or None."""

    # -- vehicles --------------------------------------------------------------------
    def set_runs(self, runs: Sequence[tuple[Track, str, bool]]) -> bool:
        """Show these tracks (main first, then the comparison vehicle). True when the
        vehicles shown changed (another model, the comparison vehicle on or off): the
        camera should frame them anew (:meth:`camera`)."""
        layout = tuple((t.model_name, label, partner) for t, label, partner in runs)
        changed = layout != self._layout
        if changed:
            for nodes, _ in self._vehicles:
                nodes.remove(self.scene)
            self._vehicles = []
            for i, (track, label, partner) in enumerate(runs):
                offset = (0.0, PARTNER_OFFSET_Y if partner else 0.0, 0.0)
                nodes = VehicleNodes(self.scene, f"{self.vehicle_root}/v{i}", track.model_name,
                                     partner=partner, label=label, offset=offset)
                self._vehicles.append((nodes, track))
            self._layout = layout
        else:
            self._vehicles = [(nodes, track) for (nodes, _), (track, _, _) in
                              zip(self._vehicles, runs)]
        for i, (nodes, track) in enumerate(self._vehicles):
            self.scene.add_line_segments(
                f"{self.vehicle_root}/trace{i}", path_segments(track.path() + nodes.offset),
                TRACE_COLORS[i % len(TRACE_COLORS)], thickness=0.012)
        for i in range(len(self._vehicles), 3):
            self.scene.remove_by_name(f"{self.vehicle_root}/trace{i}")
        return changed

    def duration(self, mode: str) -> float:
        if mode == "planner":
            return self._flight[1].duration if self._flight else 0.0
        return max((t.duration for _, t in self._vehicles), default=0.0)

    def show(self, time: float, mode: str) -> None:
        """Pose every vehicle of ``mode`` at ``time`` (s)."""
        if mode == "planner":
            if self._flight is not None:
                nodes, track = self._flight
                nodes.show(track, track.index(time))
            return
        for nodes, track in self._vehicles:
            nodes.show(track, track.index(time))

    def set_mode(self, mode: str) -> None:
        self._vroot.visible = mode == "vehicle"
        self._proot.visible = mode == "planner"

    def camera(self, mode: str) -> tuple[tuple[float, ...], tuple[float, ...]]:
        """(position, look_at) of ``mode``: the vehicles' paths framed
        (:func:`vehicle_camera`), or the map shown (:func:`map_camera`)."""
        if mode == "planner":
            return map_camera(self.map_bounds) if self.map_bounds else CAMERAS[mode]
        if not self._vehicles:
            return CAMERAS[mode]
        lift = np.array([0.0, 0.0, VEHICLE_HEIGHT])  # the vehicles' root frame
        return vehicle_camera(np.vstack([t.path() + n.offset + lift
                                         for n, t in self._vehicles]))

    def aim_camera(self, camera: Any, mode: str) -> None:
        position, look_at = self.camera(mode)
        try:
            camera.position = position
            camera.look_at = look_at
        except Exception:  # a closed connection
            pass

    # -- planner ---------------------------------------------------------------------
    def set_map(self, omap: Any) -> bool:
        """Draw a map (planar or 3-D): obstacles, workspace outline, start and goal.
        True if it is another map than the one shown (its flights are then removed)."""
        root = self.planner_root
        key = (omap.bounds, omap.obstacles)
        changed = key != self._map_key
        if changed:
            self.dimension, self.map_bounds = omap.dim, tuple(omap.bounds)
            mesh = obstacle_mesh(omap)
            if mesh is not None:
                self.scene.add_mesh_trimesh(f"{root}/obstacles", mesh, cast_shadow=False,
                                            receive_shadow=False)
            else:
                self.scene.remove_by_name(f"{root}/obstacles")
            if omap.dim == 3 and len(omap.boxes):
                self._lines("obstacle_edges", box_edges(omap.boxes), EDGE_RGB, "edges")
            else:
                self.scene.remove_by_name(f"{root}/obstacle_edges")
            self._lines("bounds", workspace_edges(omap.bounds), (40, 40, 40), "bounds",
                        world=0.06)
            self.clear_flights()
            self._map_key = key
        radius = MARKER_RADIUS[omap.dim]
        for name, q, color in (("start", omap.start, (30, 170, 60)),
                               ("goal", omap.goal, (220, 50, 50))):
            self.scene.add_icosphere(f"{root}/{name}", radius=radius, color=color,
                                     position=tuple(display_points(q, omap.dim, "start")[0]))
            self.scene.add_label(f"{root}/{name}/label", name,
                                 position=(0.0, 0.0, 1.7 * radius))
        return changed

    def set_cover(self, bounds: np.ndarray) -> None:
        """All nodes (``(n, 4)`` or ``(n, 6)`` bounds, map frame) as instances of one
        translucent unit box."""
        wxyzs, positions, scales = node_instances(bounds)
        if len(positions):
            self.nodes = self.scene.add_batched_meshes_trimesh(
                f"{self.planner_root}/nodes", node_box(self.dimension), wxyzs, positions,
                batched_scales=scales, lod="off", cast_shadow=False, receive_shadow=False)
        else:
            self.scene.remove_by_name(f"{self.planner_root}/nodes")
            self.nodes = None

    def set_plan(self, plan: Any) -> None:
        """The Dijkstra path: a line from start through the overlap references to the goal,
        and the references as points."""
        root = self.planner_root
        for name in ("path", "centroids"):
            self.scene.remove_by_name(f"{root}/{name}")
        if not plan.found:
            return
        dim = self.dimension
        self._lines("path", path_segments(display_points(plan.polyline, dim, "path")),
                    (250, 160, 20), "path", world=0.12)
        refs = np.asarray(plan.references, float).reshape(-1, dim)
        if len(refs):
            self.scene.add_point_cloud(
                f"{root}/centroids", display_points(refs, dim, "centroids"), (250, 120, 0),
                point_size=0.45 if dim == 2 else 0.2, point_shape="circle")

    def set_flight(self, track: Track | None, flight: Mapping[str, Any]) -> None:
        """The executed trajectory (its map-frame ``positions``), and a vehicle to play it
        back (a planar one in front of the map, a quadrotor in the map's own frame)."""
        root = self.planner_root
        dim = self.dimension
        axes = ("x", "z") if dim == 2 else ("x", "y", "z")
        pos = flight.get("positions") or flight.get("trajectory", {})
        if all(a in pos for a in axes):
            q = np.column_stack([np.asarray(pos[a], float) for a in axes])
            step = max(1, len(q) // 600)
            self._lines("flown", path_segments(display_points(q[::step], dim, "flown")),
                        (31, 119, 180), "flown", world=0.08)
        if self._flight is not None:
            self._flight[0].remove(self.scene)
            self._flight = None
        if track is not None:
            offset = (0.0, LAYERS["vehicle"], 0.0) if dim == 2 else (0.0, 0.0, 0.0)
            # labelled: at the scale of a room the vehicle is a few pixels across
            nodes = VehicleNodes(self.scene, f"{root}/vehicle", track.model_name, offset=offset,
                                 label=track.model_name if dim == 3 else "")
            self._flight = (nodes, track)
            nodes.show(track, 0)

    def set_montecarlo(self, runs: Sequence[Mapping[str, Any]]) -> None:
        """Every run's path, blue when it reached the goal, red on a collision, else grey."""
        axes = ("x", "z") if self.dimension == 2 else ("x", "y", "z")
        segs, colors = trace_segments(runs, axes)
        name = f"{self.planner_root}/montecarlo"
        if len(segs):
            self._lines("montecarlo", segs, colors, "montecarlo", world=0.03)
        else:
            self.scene.remove_by_name(name)

    def _lines(self, name: str, segments: np.ndarray, colors: Any, kind: str, *,
               world: float = 0.02) -> None:
        """Line segments under the planner's root: ``world`` m wide on a planar map,
        :data:`LINE_PX` pixels on a 3-D one."""
        if self.dimension == 3:
            self.scene.add_line_segments(f"{self.planner_root}/{name}", segments, colors,
                                         thickness=LINE_PX[kind], thickness_units="screen")
        else:
            self.scene.add_line_segments(f"{self.planner_root}/{name}", segments, colors,
                                         thickness=world)

    def clear_flights(self) -> None:
        """Remove the flight, its vehicle and the Monte Carlo traces (another map)."""
        for name in ("flown", "montecarlo"):
            self.scene.remove_by_name(f"{self.planner_root}/{name}")
        if self._flight is not None:
            self._flight[0].remove(self.scene)
            self._flight = None
