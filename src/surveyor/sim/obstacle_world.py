"""Worlds of the closed-loop simulator: wall segments plus circles, from any of the sources.

- obstacles read from an SDF world (anything with ``circles (N, 3)`` and ``boxes (M, 5)``, such
  as ``surveyor.io.sdf_world.SdfWorld``): circles stay circles, boxes become their four sides;
- the built-in worlds of :mod:`surveyor.sim.worlds` (segments only);
- an occupancy grid (a ``map.yaml`` map's arrays): its occupied cells' outlines.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Protocol

import numpy as np
from numpy.typing import NDArray

from surveyor.core.arrays import F64
from surveyor.sim.obstacle_geometry import box_segments, occupancy_segments
from surveyor.sim.worlds import get_world


@dataclass(slots=True)
class ObstacleWorld:
    """What the robot can hit and the LiDAR see, in the map frame (metres)."""

    segments: F64  # (M, 4) x1 y1 x2 y2
    circles: F64  # (N, 3) x y radius

    def __post_init__(self) -> None:
        self.segments = np.ascontiguousarray(self.segments, dtype=np.float64).reshape(-1, 4)
        self.circles = np.ascontiguousarray(self.circles, dtype=np.float64).reshape(-1, 3)

    @property
    def bounds(self) -> tuple[float, float, float, float]:
        """``(x_min, y_min, x_max, y_max)`` of all obstacles (NaNs for an empty world)."""
        s, c = self.segments, self.circles
        xs = np.concatenate([s[:, 0], s[:, 2], c[:, 0] - c[:, 2], c[:, 0] + c[:, 2]])
        ys = np.concatenate([s[:, 1], s[:, 3], c[:, 1] - c[:, 2], c[:, 1] + c[:, 2]])
        if len(xs) == 0:
            return (np.nan, np.nan, np.nan, np.nan)
        return (float(xs.min()), float(ys.min()), float(xs.max()), float(ys.max()))


class HasObstacles(Protocol):
    """An SDF world's obstacles (``surveyor.io.sdf_world.SdfWorld`` is one)."""

    circles: F64
    boxes: F64


def obstacle_world(
    circles: F64 | None = None, boxes: F64 | None = None, segments: F64 | None = None
) -> ObstacleWorld:
    """A world of circles ``(x, y, r)``, oriented boxes ``(x, y, yaw, sx, sy)`` and segments."""
    walls = [np.zeros((0, 4))]
    if segments is not None:
        walls.append(np.asarray(segments, dtype=np.float64).reshape(-1, 4))
    if boxes is not None:
        walls.append(box_segments(boxes))
    c = np.zeros((0, 3)) if circles is None else circles
    return ObstacleWorld(np.concatenate(walls), c)


def world_from_sdf(sdf: HasObstacles, segments: F64 | None = None) -> ObstacleWorld:
    """The obstacles of an SDF world (plus any extra wall ``segments``)."""
    return obstacle_world(sdf.circles, sdf.boxes, segments)


def world_from_builtin(name: str) -> ObstacleWorld:
    """The walls of a built-in world (``office``, ``corridor``, ``loop``, ...)."""
    return ObstacleWorld(get_world(name).segments, np.zeros((0, 3)))


def world_from_occupancy(
    grid: NDArray[np.floating],
    resolution: float,
    origin: tuple[float, float, float] = (0.0, 0.0, 0.0),
    occupied_thresh: float = 0.65,
) -> ObstacleWorld:
    """The occupied cells of a probability grid as walls (see :func:`occupancy_segments`)."""
    return ObstacleWorld(
        occupancy_segments(grid, resolution, origin, occupied_thresh), np.zeros((0, 3))
    )
