"""Obstacles the world definition does not have: configured boxes, random boxes and people.

They are added to what the LiDAR sees only, so a map built from a run without them describes the
plain world, and a run with them tests localization against clutter the map does not know.
Random ones are drawn from the run's seed in the free space the robot can reach, at least
``ROUTE_CLEARANCE`` from its route and ``WALL_CLEARANCE`` from the walls and from each other, so
the route stays collision-free. Where no such place is found, the obstacle is skipped and the
placement says how many are missing.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import NDArray
from scipy import ndimage

from surveyor.core.arrays import F64
from surveyor.sim.config import SimConfig
from surveyor.sim.geometry import (
    inside_polygon,
    polygon_segments,
    polyline_segments,
    segment_set_distance,
)
from surveyor.sim.worlds import World

BOX_SIDE = (0.3, 0.8)  # m, each side of a random box
PERSON_DIAMETER = 0.45  # m, across the corners of a person's octagon
ROUTE_CLEARANCE = 1.0  # m from the route polyline to any random obstacle
WALL_CLEARANCE = 0.3  # m from walls, and between obstacles
GRID = 0.1  # m, cells of the free-space grid that candidate centres are drawn from
TRIES = 200  # candidate places per obstacle before it is skipped


@dataclass(slots=True, frozen=True)
class Obstacle:
    kind: str  # "box" or "person"
    source: str  # "config" or "random"
    center: tuple[float, float]
    size: tuple[float, float]  # width, height (a person: its diameter twice)
    yaw: float
    polygon: F64  # (K, 2) corners, counter-clockwise, map frame

    def radii(self) -> tuple[float, float]:
        """(inradius, circumradius) around the centre: the obstacle covers the inner disc and
        lies within the outer one."""
        inner = min(self.size) / 2 * (np.cos(np.pi / 8) if self.kind == "person" else 1.0)
        outer = float(np.linalg.norm(self.polygon - np.asarray(self.center), axis=1).max())
        return float(inner), outer

    def as_dict(self) -> dict[str, Any]:
        return {
            "kind": self.kind,
            "source": self.source,
            "center": [float(v) for v in self.center],
            "size": [float(v) for v in self.size],
            "yaw": float(self.yaw),
            "polygon": [[float(x), float(y)] for x, y in self.polygon],
        }


@dataclass(slots=True)
class ObstaclePlacement:
    obstacles: list[Obstacle]
    requested: dict[str, int]  # per config key: obstacles, random_obstacles, people
    placed: dict[str, int]

    def segments(self) -> F64:
        """Every obstacle side as a wall segment ``(M, 4)``."""
        if not self.obstacles:
            return np.zeros((0, 4))
        return np.vstack([polygon_segments(o.polygon) for o in self.obstacles])

    def missing(self) -> dict[str, int]:
        return {k: n - self.placed[k] for k, n in self.requested.items() if self.placed[k] < n}

    def summary(self) -> str:
        parts = [f"{self.placed[k]} of {n} {k}" for k, n in self.requested.items() if n]
        return "obstacles placed: " + (", ".join(parts) if parts else "none")

    def as_dict(self) -> dict[str, Any]:
        return {
            "requested": dict(self.requested),
            "placed": dict(self.placed),
            "obstacles": [o.as_dict() for o in self.obstacles],
        }


def box_polygon(cx: float, cy: float, w: float, h: float, yaw: float) -> F64:
    corners = np.array([(-w / 2, -h / 2), (w / 2, -h / 2), (w / 2, h / 2), (-w / 2, h / 2)])
    return _place(corners, cx, cy, yaw)


def octagon(cx: float, cy: float, diameter: float, yaw: float) -> F64:
    a = np.arange(8) * (np.pi / 4)
    corners = 0.5 * diameter * np.column_stack([np.cos(a), np.sin(a)])
    return _place(corners, cx, cy, yaw)


def _place(corners: F64, cx: float, cy: float, yaw: float) -> F64:
    c, s = np.cos(yaw), np.sin(yaw)
    rot = np.array([[c, -s], [s, c]])
    return corners @ rot.T + np.array([cx, cy])


@dataclass(slots=True)
class FreeSpace:
    """Grid cells the route reaches without crossing a wall, with approximate distances (to
    within a cell) from their centres to the walls and to the route."""

    centres: F64  # (K, 2)
    wall_d: F64  # (K,)
    route_d: F64  # (K,)

    def pick(self, rng: np.random.Generator, inradius: float) -> F64 | None:
        """A random point of a cell where an obstacle of this inradius may fit (a necessary
        condition: the obstacle covers the disc of its inradius), or None."""
        ok = np.flatnonzero(
            (self.wall_d >= WALL_CLEARANCE + inradius - GRID)
            & (self.route_d >= ROUTE_CLEARANCE + inradius - GRID)
        )
        if len(ok) == 0:
            return None
        return self.centres[ok[rng.integers(len(ok))]] + rng.uniform(-GRID / 2, GRID / 2, 2)


def _raster(segments: F64, shape: tuple[int, int], origin: F64) -> NDArray[np.bool_]:
    """Cells touched by the segments (sampled at a quarter cell), as a boolean grid."""
    mask = np.zeros(shape, dtype=bool)
    for x1, y1, x2, y2 in segments:
        n = max(2, int(np.ceil(np.hypot(x2 - x1, y2 - y1) / (GRID / 4))) + 1)
        u = np.linspace(0.0, 1.0, n)
        ix = ((x1 + u * (x2 - x1) - origin[0]) / GRID).astype(int)
        iy = ((y1 + u * (y2 - y1) - origin[1]) / GRID).astype(int)
        keep = (ix >= 0) & (ix < shape[0]) & (iy >= 0) & (iy < shape[1])
        mask[ix[keep], iy[keep]] = True
    return mask


def free_space(world: World, keep_out: F64) -> FreeSpace:
    """The free space of ``world`` reachable from its route; ``keep_out`` are the route legs."""
    x0, y0, x1, y1 = world.bounds
    origin = np.array([x0, y0]) - GRID  # a cell of margin: walls on the bounds are in the grid
    shape = (int(np.ceil((x1 - x0) / GRID)) + 3, int(np.ceil((y1 - y0) / GRID)) + 3)
    walls = _raster(world.segments, shape, origin)
    wall_d = ndimage.distance_transform_edt(~walls) * GRID
    route_d = ndimage.distance_transform_edt(~_raster(keep_out, shape, origin)) * GRID
    # the band around the walls is several cells wide: the flood fill cannot leak through
    labels, _ = ndimage.label(wall_d >= WALL_CLEARANCE)
    ix = np.clip(((world.route[:, 0] - origin[0]) / GRID).astype(int), 0, shape[0] - 1)
    iy = np.clip(((world.route[:, 1] - origin[1]) / GRID).astype(int), 0, shape[1] - 1)
    reach = np.isin(labels, np.setdiff1d(labels[ix, iy], [0]))
    gx, gy = np.nonzero(reach)
    centres = origin + (np.column_stack([gx, gy]) + 0.5) * GRID
    return FreeSpace(centres, wall_d[gx, gy], route_d[gx, gy])


def _clear_of_others(new: Obstacle, placed: list[Obstacle]) -> bool:
    sides = polygon_segments(new.polygon)
    inner, outer = new.radii()
    for other in placed:
        gap = float(np.hypot(new.center[0] - other.center[0], new.center[1] - other.center[1]))
        other_inner, other_outer = other.radii()
        if gap < inner + other_inner + WALL_CLEARANCE:  # the inner discs alone are too close
            return False
        if gap >= outer + other_outer + WALL_CLEARANCE:  # the outer discs are far enough apart
            continue
        if segment_set_distance(sides, polygon_segments(other.polygon)) < WALL_CLEARANCE:
            return False
        if inside_polygon(new.polygon, other.polygon).any():
            return False
        if inside_polygon(other.polygon, new.polygon).any():
            return False
    return True


def _fits(new: Obstacle, walls: F64, keep_out: F64, placed: list[Obstacle]) -> bool:
    """The exact checks: clearances to the obstacles placed so far, the walls and the route."""
    if not _clear_of_others(new, placed):
        return False
    sides = polygon_segments(new.polygon)
    if segment_set_distance(sides, walls) < WALL_CLEARANCE:
        return False
    if segment_set_distance(sides, keep_out) < ROUTE_CLEARANCE:
        return False
    return not inside_polygon(keep_out[:, :2], new.polygon).any()


def _draw(kind: str, rng: np.random.Generator, space: FreeSpace) -> Obstacle | None:
    """One candidate: a random size and yaw, then a random place it may fit."""
    if kind == "box":
        w, h = rng.uniform(*BOX_SIDE, 2)
        yaw = float(rng.uniform(0.0, np.pi))
        inradius = min(w, h) / 2
    else:
        w = h = PERSON_DIAMETER
        yaw = float(rng.uniform(0.0, np.pi / 4))
        inradius = PERSON_DIAMETER / 2 * np.cos(np.pi / 8)
    centre = space.pick(rng, inradius)
    if centre is None:
        return None
    cx, cy = float(centre[0]), float(centre[1])
    poly = box_polygon(cx, cy, w, h, yaw) if kind == "box" else octagon(cx, cy, w, yaw)
    return Obstacle(kind, "random", (cx, cy), (float(w), float(h)), yaw, poly)


def place_obstacles(
    world: World, cfg: SimConfig, rng: np.random.Generator, keep_clear: F64 | None = None
) -> ObstaclePlacement:
    """The configured boxes as given, then ``cfg.random_obstacles`` boxes and ``cfg.people``
    people drawn from ``rng``. ``world`` carries the route the robot drives; ``keep_clear``
    are extra points (e.g. a kidnap target) kept as far from obstacles as the route is."""
    placed = [
        Obstacle("box", "config", (cx, cy), (w, h), yaw, box_polygon(cx, cy, w, h, yaw))
        for cx, cy, w, h, yaw in cfg.obstacles
    ]
    requested = {"obstacles": len(cfg.obstacles), "random_obstacles": cfg.random_obstacles}
    requested["people"] = cfg.people
    counts = {"obstacles": len(placed), "random_obstacles": 0, "people": 0}
    if cfg.random_obstacles + cfg.people == 0:
        return ObstaclePlacement(placed, requested, counts)
    keep_out = polyline_segments(world.route, world.closed)
    if keep_clear is not None and len(keep_clear):
        pts = np.asarray(keep_clear, dtype=np.float64).reshape(-1, 2)
        keep_out = np.vstack([keep_out, np.hstack([pts, pts])])
    space = free_space(world, keep_out)
    todo = [("random_obstacles", "box")] * cfg.random_obstacles
    todo += [("people", "person")] * cfg.people
    for key, kind in todo:
        for _ in range(TRIES):
            obstacle = _draw(kind, rng, space)
            if obstacle is None:
                break
            if _fits(obstacle, world.segments, keep_out, placed):
                placed.append(obstacle)
                counts[key] += 1
                break
    return ObstaclePlacement(placed, requested, counts)
