"""3-D obstacle maps for the quadrotors (thesis-notes §14.6).

The planar map with boxes instead of rectangles. JSON (one object; unknown keys are errors),
told apart from a planar map by the length of ``bounds``::

    {
      "name": "wall_window",                            # optional, string
      "description": "...",                             # optional, string
      "bounds": [xmin, xmax, ymin, ymax, zmin, zmax],   # metres, each min < max
      "obstacles": [[xmin, xmax, ymin, ymax, zmin, zmax], ...],   # boxes inside bounds
      "start": [x, y, z],                               # free point inside bounds
      "goal": [x, y, z]                                 # free point inside bounds
    }

**Frame: z is up.** A map is written the way a person sees the room: x forward, y to the
left, z up (altitude above the floor ``zmin``), right-handed — the frame the browser draws
the quadrotors in. The quadrotor models fly in the thesis' earth frame with z along gravity
(down, thesis-notes §2.2); their states are the map coordinates rotated by π about x:
``x_model = x``, ``y_model = −y``, ``z_model = −z``. That conversion happens in one place,
:class:`planner.motion.StateAxes` (``workbench.engine.planning.QUADROTOR_AXES``); everything in
``planner/`` — covers, graphs, references, node bounds — is in map coordinates.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import ClassVar

from .boxes import Box
from .maps import MapBase

__all__ = ["ObstacleMap3D"]


@dataclass(frozen=True)
class ObstacleMap3D(MapBase):
    """A 3-D map: box workspace, box obstacles, start and goal, z up (module docstring).

    Parameters
    ----------
    bounds
        Workspace ``W`` as ``(xmin, xmax, ymin, ymax, zmin, zmax)`` in metres.
    obstacles
        :class:`~planner.boxes.Box` obstacles (raw ``[xmin, xmax, ymin, ymax, zmin, zmax]``
        lists are accepted and converted). Each must lie inside ``bounds``; they may overlap.
    start, goal
        Free points ``(x, y, z)`` strictly inside ``bounds``, not on or in any obstacle.
    name, description
        Free text.

    Raises
    ------
    ConfigError
        Naming the offending field (``bounds``, ``obstacles[2]``, ``start`` …) and the
        allowed range.
    """

    dim: ClassVar[int] = 3
    axes: ClassVar[tuple[str, ...]] = ("x", "y", "z")
    box_word: ClassVar[str] = "box"

    @property
    def workspace(self) -> Box:
        """``W`` as a :class:`~planner.boxes.Box`."""
        return Box(*self.bounds)

    def obstacle_volume(self) -> float:
        """Exact volume of the union of the obstacles (m³); overlapping obstacles count once."""
        return self.obstacle_measure()

    def free_volume(self) -> float:
        """Exact volume of ``W_free`` (m³)."""
        return self.free_measure()
