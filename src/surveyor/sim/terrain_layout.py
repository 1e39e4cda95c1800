"""The built-in terrain world: a 40 m x 40 m yard with a ramp, a curb, hills and structure.

Ground: flat at z = 0 with a 12 % ramp (x from 5 to 10 m) up to a 0.6 m plateau on the east
side, a 0.15 m curb (a one-cell step at x = -11 m) up to a raised strip on the west side, three
gentle hills and a few centimetres of long-wave undulation. Standing on it: a perimeter wall
with three openings, inner walls, two buildings, ten crates and fourteen poles, spread so that
every part of the route sees vertical surfaces in several directions. The closed route
(about 106 m, counter-clockwise) climbs and descends the ramp and crosses the curb twice.
"""

from __future__ import annotations

import numpy as np

from surveyor.core.arrays import F64
from surveyor.core.errors import ConfigError
from surveyor.sim.terrain_world import RouteCurve, TerrainWorld

HALF_EXTENT = 22.0  # heightfield from -22 m to 22 m in x and y
RESOLUTION = 0.1
SINK = 0.05  # obstacles reach this far below the lowest ground under them
# No face lies on a 0.1 m voxel plane (faces there belong to two voxels: an ambiguous truth).

ROUTE = [
    (-14.0, -13.0),
    (0.0, -14.0),
    (13.0, -13.0),
    (16.0, -4.0),
    (15.0, 6.0),
    (10.0, 12.0),
    (0.0, 10.0),
    (-8.0, 13.0),
    (-15.0, 10.0),
    (-16.0, 0.0),
]
# walls: x1, y1, x2, y2, height, thickness
WALLS = [
    (-20.0, -20.0, 6.0, -20.0, 2.5, 0.3),
    (9.0, -20.0, 20.0, -20.0, 2.5, 0.3),
    (20.0, -20.0, 20.0, 2.0, 2.5, 0.3),
    (20.0, 5.0, 20.0, 20.0, 2.5, 0.3),
    (20.0, 20.0, -4.0, 20.0, 2.5, 0.3),
    (-7.0, 20.0, -20.0, 20.0, 2.5, 0.3),
    (-20.0, 20.0, -20.0, -20.0, 2.5, 0.3),
    (7.0, 3.0, 7.0, 8.0, 2.0, 0.25),
    (-9.0, -7.0, -4.0, -7.0, 1.8, 0.25),
    (-6.0, 6.0, -2.0, 6.0, 2.2, 0.25),
]
# buildings and crates: cx, cy, size_x, size_y, yaw, height, reflectivity
BLOCKS = [
    (-2.0, 0.0, 5.0, 3.5, 0.3, 3.0, 0.5),
    (9.0, -4.0, 3.0, 2.5, -0.5, 2.5, 0.5),
    (6.0, -16.5, 1.0, 0.8, 0.2, 0.8, 0.7),
    (-8.0, -16.5, 1.2, 1.2, 0.25, 1.0, 0.7),
    (18.5, -9.0, 0.8, 0.8, 0.4, 0.6, 0.7),
    (18.5, 9.0, 1.0, 0.6, -0.3, 1.2, 0.7),
    (-18.3, 4.0, 1.0, 1.0, 0.1, 0.9, 0.7),
    (-4.0, 14.5, 1.5, 0.8, 0.5, 0.7, 0.7),
    (5.0, 13.5, 0.8, 0.8, 0.15, 1.0, 0.7),
    (10.0, -9.5, 1.0, 1.0, 0.7, 1.1, 0.7),
    (-12.0, -9.0, 1.0, 1.0, 0.3, 0.8, 0.7),
    (12.0, 0.0, 1.2, 0.8, 1.2, 1.0, 0.7),
]
# poles: cx, cy, radius, height
POLES = [
    (-12.0, -16.0, 0.1, 3.5),
    (-2.0, -17.0, 0.12, 4.0),
    (8.0, -16.5, 0.08, 3.0),
    (18.5, -3.0, 0.15, 4.5),
    (18.0, 3.5, 0.1, 3.5),
    (13.0, 15.0, 0.12, 4.0),
    (3.0, 13.0, 0.08, 3.0),
    (-10.0, 16.0, 0.1, 3.5),
    (-18.5, -6.0, 0.15, 4.0),
    (-13.0, -4.0, 0.1, 3.0),
    (3.0, -10.0, 0.12, 3.5),
    (11.0, 4.0, 0.1, 3.0),
    (-16.0, 15.0, 0.1, 4.0),
    (16.0, -16.0, 0.12, 3.5),
]


def ground_height(x: F64, y: F64) -> F64:
    """The built-in world's analytic ground height (sampled onto the heightfield grid)."""
    ramp = 0.6 * np.clip((x - 5.0) / 5.0, 0.0, 1.0)
    curb = 0.15 * np.clip((-11.0 - x) / RESOLUTION + 0.5, 0.0, 1.0)
    hills = (
        0.35 * np.exp(-((x + 3.0) ** 2 + (y + 18.0) ** 2) / (2 * 3.0**2))
        + 0.8 * np.exp(-(x**2 + y**2) / (2 * 4.0**2))
        + 0.3 * np.exp(-((x - 16.0) ** 2 + (y - 16.0) ** 2) / (2 * 3.0**2))
    )
    waves = 0.03 * np.sin(0.7 * x) * np.cos(0.5 * y)
    return ramp + curb + hills + waves


def _ground_range(
    world: TerrainWorld, cx: float, cy: float, hx: float, hy: float, yaw: float
) -> tuple[float, float]:
    """Lowest and centre ground height under a footprint (sampled at the grid spacing)."""
    u = np.arange(-hx, hx + 1e-9, world.resolution / 2)
    v = np.arange(-hy, hy + 1e-9, world.resolution / 2)
    uu, vv = np.meshgrid(np.append(u, hx), np.append(v, hy))
    c, s = np.cos(yaw), np.sin(yaw)
    h = world.height_at(cx + c * uu - s * vv, cy + s * uu + c * vv)
    centre = float(world.height_at(np.array([cx]), np.array([cy]))[0])
    return float(h.min()), centre


def _obstacles(world: TerrainWorld) -> tuple[F64, F64]:
    boxes = []
    for x1, y1, x2, y2, height, thick in WALLS:
        length = float(np.hypot(x2 - x1, y2 - y1)) + thick  # overlapping corners close them
        yaw = float(np.arctan2(y2 - y1, x2 - x1))
        cx, cy = (x1 + x2) / 2, (y1 + y2) / 2
        low, mid = _ground_range(world, cx, cy, length / 2, thick / 2, yaw)
        boxes.append((cx, cy, length / 2, thick / 2, yaw, low - SINK, mid + height, 0.5))
    for cx, cy, sx, sy, yaw, height, refl in BLOCKS:
        low, mid = _ground_range(world, cx, cy, sx / 2, sy / 2, yaw)
        boxes.append((cx, cy, sx / 2, sy / 2, yaw, low - SINK, mid + height, refl))
    cylinders = []
    for cx, cy, r, height in POLES:
        low, mid = _ground_range(world, cx, cy, r, r, 0.0)
        cylinders.append((cx, cy, r, low - SINK, mid + height, 0.9))
    return np.array(boxes), np.array(cylinders)


def terrain_world() -> TerrainWorld:
    """The built-in ``terrain`` world (deterministic: no random parts)."""
    n = int(round(2 * HALF_EXTENT / RESOLUTION)) + 1
    grid = -HALF_EXTENT + RESOLUTION * np.arange(n)
    xx, yy = np.meshgrid(grid, grid)
    bare = TerrainWorld(
        name="terrain",
        x0=-HALF_EXTENT,
        y0=-HALF_EXTENT,
        resolution=RESOLUTION,
        heights=ground_height(xx, yy),
        boxes=np.zeros((0, 8)),
        cylinders=np.zeros((0, 6)),
        route=RouteCurve.through(np.array(ROUTE)),
    )
    bare.boxes, bare.cylinders = _obstacles(bare)
    return bare


TERRAIN_WORLDS = {"terrain": terrain_world}


def list_terrain_worlds() -> list[str]:
    return list(TERRAIN_WORLDS)


def get_terrain_world(name: str) -> TerrainWorld:
    try:
        return TERRAIN_WORLDS[name]()
    except KeyError:
        known = ", ".join(TERRAIN_WORLDS)
        raise ConfigError(f"unknown terrain world {name!r} (known: {known})") from None
