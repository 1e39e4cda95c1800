"""The world ``surveyor navigate`` drives in: a built-in world, a ``map.yaml``, or a Gazebo SDF
world, as obstacles for the simulator and (when the robot is given a map) an occupancy map.

A built-in world's map is its walls rasterized (what a perfect SLAM run would give); a map.yaml
is its own map and its occupied cells become the simulator's walls; an SDF world has no map:
the robot perceives its obstacles only through its LiDAR (the BARN protocol).
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np

from surveyor.core.arrays import F64
from surveyor.core.errors import InputError
from surveyor.io.map_files import OccupancyMap, read_map
from surveyor.io.sdf_world import read_sdf_world
from surveyor.sim.obstacle_world import (
    ObstacleWorld,
    world_from_builtin,
    world_from_occupancy,
    world_from_sdf,
)
from surveyor.sim.worlds import get_world, list_worlds

# Free space added around an SDF world's obstacles for the costmap (m).
SDF_MARGIN = 5.0


@dataclass(slots=True)
class NavigationWorld:
    name: str
    obstacles: ObstacleWorld
    occupancy: OccupancyMap | None  # the map the robot is given (None: none)
    bounds: tuple[float, float, float, float]  # x0, y0, x1, y1 the costmap covers
    start: F64 | None  # a default start pose (built-in worlds)


def rasterize_segments(
    segments: F64, resolution: float, bounds: tuple[float, float, float, float]
) -> OccupancyMap:
    """An occupancy map of wall segments ``(M, 4)``: their cells occupied, the rest free."""
    x0, y0, x1, y1 = bounds
    w = int(np.ceil((x1 - x0) / resolution))
    h = int(np.ceil((y1 - y0) / resolution))
    grid = np.zeros((h, w), np.float32)
    seg = np.asarray(segments, float).reshape(-1, 4)
    lengths = np.hypot(seg[:, 2] - seg[:, 0], seg[:, 3] - seg[:, 1])
    n = np.maximum(2, np.ceil(lengths / (0.25 * resolution)).astype(int) + 1)
    owner = np.repeat(np.arange(len(seg)), n)
    t = np.concatenate([np.linspace(0.0, 1.0, k) for k in n]) if len(seg) else np.zeros(0)
    px = seg[owner, 0] + t * (seg[owner, 2] - seg[owner, 0])
    py = seg[owner, 1] + t * (seg[owner, 3] - seg[owner, 1])
    ix = np.floor((px - x0) / resolution).astype(int)
    iy = np.floor((py - y0) / resolution).astype(int)
    ok = (ix >= 0) & (iy >= 0) & (ix < w) & (iy < h)
    grid[iy[ok], ix[ok]] = 1.0
    return OccupancyMap(grid, resolution, (x0, y0, 0.0))


def load_world(spec: str, resolution: float = 0.05) -> NavigationWorld:
    """WORLD as ``surveyor navigate`` takes it: a built-in name, a map.yaml or an SDF file."""
    if spec in list_worlds():
        obstacles = world_from_builtin(spec)
        x0, y0, x1, y1 = obstacles.bounds
        bounds = (x0 - 1.0, y0 - 1.0, x1 + 1.0, y1 + 1.0)
        occupancy = rasterize_segments(obstacles.segments, resolution, bounds)
        return NavigationWorld(spec, obstacles, occupancy, bounds, get_world(spec).start_pose)
    path = Path(spec)
    if not path.exists():
        known = ", ".join(list_worlds())
        raise InputError(spec, f"no such file, and not a built-in world ({known})")
    if path.suffix in (".yaml", ".yml"):
        occ = read_map(path)
        obstacles = world_from_occupancy(occ.grid, occ.resolution, occ.origin)
        h, w = occ.grid.shape
        ox, oy = occ.origin[0], occ.origin[1]
        bounds = (ox, oy, ox + w * occ.resolution, oy + h * occ.resolution)
        return NavigationWorld(path.stem, obstacles, occ, bounds, None)
    if path.suffix in (".world", ".sdf"):
        sdf = read_sdf_world(path)
        obstacles = world_from_sdf(sdf)
        if len(obstacles.circles) == 0 and len(obstacles.segments) == 0:
            raise InputError(spec, "the SDF world has no cylinder or box obstacles")
        x0, y0, x1, y1 = obstacles.bounds
        m = SDF_MARGIN
        return NavigationWorld(path.stem, obstacles, None, (x0 - m, y0 - m, x1 + m, y1 + m), None)
    raise InputError(spec, "a world is a built-in name, a map .yaml or an SDF .world file")
