"""A 3D terrain world: ground as a heightfield, with walls, boxes and poles standing on it.

The ground is a grid of vertex heights (``heights[j, i]`` at ``(x0 + i·res, y0 + j·res)``);
between vertices it is two planar triangles per cell, split along the cell diagonal from its
(0, 0) to its (1, 1) corner (:mod:`surveyor.sim.raycast3d` casts rays on exactly this
surface, :meth:`TerrainWorld.height_at` evaluates it). Obstacles (label 1 for the LiDAR):

- boxes ``(K, 8)``: ``cx, cy, half_x, half_y, yaw, z_min, z_max, reflectivity`` (oriented in
  yaw, vertical sides; walls are thin boxes), sunk a little into the ground so no gap shows;
- cylinders ``(C, 6)``: ``cx, cy, radius, z_min, z_max, reflectivity`` (poles, capped).

A world carries a closed route (periodic waypoints in the plane) the vehicle drives on.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray
from scipy.interpolate import CubicSpline

from surveyor.core.arrays import F64
from surveyor.core.errors import ConfigError
from surveyor.sim.raycast3d import block_max


@dataclass(slots=True)
class RouteCurve:
    """A closed smooth curve through the route waypoints, parametrised by arc length."""

    length: float
    _x: CubicSpline
    _y: CubicSpline

    @classmethod
    def through(cls, waypoints: F64) -> RouteCurve:
        p = np.asarray(waypoints, dtype=np.float64)
        p = np.vstack([p, p[:1]])
        chord = np.concatenate([[0.0], np.cumsum(np.linalg.norm(np.diff(p, axis=0), axis=1))])
        sx = CubicSpline(chord, p[:, 0], bc_type="periodic")
        sy = CubicSpline(chord, p[:, 1], bc_type="periodic")
        # re-parametrise by true arc length (the chord length only approximates it)
        u = np.linspace(0.0, chord[-1], 20001)
        seg = np.hypot(np.diff(sx(u)), np.diff(sy(u)))
        s = np.concatenate([[0.0], np.cumsum(seg)])
        px, py = sx(u), sy(u)
        px[-1], py[-1] = px[0], py[0]
        return cls(
            float(s[-1]),
            CubicSpline(s, px, bc_type="periodic"),
            CubicSpline(s, py, bc_type="periodic"),
        )

    def point(self, s: F64) -> F64:
        """``(N, 2)`` points at arc lengths ``s`` (taken modulo the length: laps repeat)."""
        u = np.mod(np.asarray(s, dtype=np.float64), self.length)
        return np.column_stack([self._x(u), self._y(u)])

    def heading(self, s: F64) -> F64:
        u = np.mod(np.asarray(s, dtype=np.float64), self.length)
        return np.arctan2(self._y(u, 1), self._x(u, 1))

    def curvature(self, s: F64) -> F64:
        u = np.mod(np.asarray(s, dtype=np.float64), self.length)
        dx, dy = self._x(u, 1), self._y(u, 1)
        ddx, ddy = self._x(u, 2), self._y(u, 2)
        return (dx * ddy - dy * ddx) / np.maximum((dx * dx + dy * dy) ** 1.5, 1e-12)


@dataclass(slots=True)
class TerrainWorld:
    name: str
    x0: float  # heightfield origin (the (0, 0) vertex)
    y0: float
    resolution: float
    heights: F64  # (ny, nx) vertex heights (m)
    boxes: F64  # (K, 8)
    cylinders: F64  # (C, 6)
    route: RouteCurve
    ground_reflectivity: float = 0.25
    block_max: F64 | None = None  # per-block maximum heights for the ray caster

    def __post_init__(self) -> None:
        self.heights = np.ascontiguousarray(self.heights, dtype=np.float64)
        self.boxes = np.ascontiguousarray(np.asarray(self.boxes, dtype=np.float64).reshape(-1, 8))
        cyl = np.asarray(self.cylinders, dtype=np.float64).reshape(-1, 6)
        self.cylinders = np.ascontiguousarray(cyl)
        if self.heights.ndim != 2 or min(self.heights.shape) < 2:
            raise ConfigError("a terrain heightfield needs at least 2 x 2 vertices")
        self.block_max = block_max(self.heights)

    @property
    def bounds(self) -> tuple[tuple[float, float, float], tuple[float, float, float]]:
        """``(min corner, max corner)`` of the heightfield and everything on it."""
        ny, nx = self.heights.shape
        top = float(self.heights.max())
        if len(self.boxes):
            top = max(top, float(self.boxes[:, 6].max()))
        if len(self.cylinders):
            top = max(top, float(self.cylinders[:, 4].max()))
        lo = (self.x0, self.y0, float(self.heights.min()))
        hi = (self.x0 + (nx - 1) * self.resolution, self.y0 + (ny - 1) * self.resolution, top)
        return lo, hi

    def height_at(self, x: F64, y: F64) -> F64:
        """Ground height at points ``(x, y)`` (the triangulated surface; clamped at the edge)."""
        x = np.asarray(x, dtype=np.float64)
        y = np.asarray(y, dtype=np.float64)
        ny, nx = self.heights.shape
        fx = np.clip((x - self.x0) / self.resolution, 0.0, nx - 1 - 1e-9)
        fy = np.clip((y - self.y0) / self.resolution, 0.0, ny - 1 - 1e-9)
        i = np.floor(fx).astype(np.int64)
        j = np.floor(fy).astype(np.int64)
        u, v = fx - i, fy - j
        h = self.heights
        h00, h10, h01, h11 = h[j, i], h[j, i + 1], h[j + 1, i], h[j + 1, i + 1]
        lower = h00 + (h10 - h00) * u + (h01 - h00) * v
        upper = h11 + (h01 - h11) * (1 - u) + (h10 - h11) * (1 - v)
        return np.where(u + v <= 1.0, lower, upper)

    def inside_obstacle(self, p: F64, margin: float = 0.0) -> NDArray[np.bool_]:
        """Points ``(N, 3)`` strictly inside some box or cylinder (shrunk by ``margin``)."""
        p = np.asarray(p, dtype=np.float64).reshape(-1, 3)
        inside = np.zeros(len(p), dtype=bool)
        for cx, cy, hx, hy, yaw, z0, z1, _ in self.boxes:
            c, s = np.cos(yaw), np.sin(yaw)
            dx, dy = p[:, 0] - cx, p[:, 1] - cy
            lx, ly = c * dx + s * dy, -s * dx + c * dy
            inside |= (
                (np.abs(lx) < hx - margin)
                & (np.abs(ly) < hy - margin)
                & (p[:, 2] > z0 + margin)
                & (p[:, 2] < z1 - margin)
            )
        for cx, cy, r, z0, z1, _ in self.cylinders:
            rr = np.hypot(p[:, 0] - cx, p[:, 1] - cy)
            inside |= (rr < r - margin) & (p[:, 2] > z0 + margin) & (p[:, 2] < z1 - margin)
        return inside

    def footprint_clearance(self, xy: F64) -> float:
        """Smallest horizontal distance from points ``(N, 2)`` to any obstacle footprint."""
        xy = np.asarray(xy, dtype=np.float64).reshape(-1, 2)
        best = np.inf
        for cx, cy, hx, hy, yaw, *_ in self.boxes:
            c, s = np.cos(yaw), np.sin(yaw)
            dx, dy = xy[:, 0] - cx, xy[:, 1] - cy
            lx, ly = np.abs(c * dx + s * dy) - hx, np.abs(-s * dx + c * dy) - hy
            out = np.hypot(np.maximum(lx, 0), np.maximum(ly, 0)) + np.minimum(np.maximum(lx, ly), 0)
            best = min(best, float(out.min()))
        for cx, cy, r, *_ in self.cylinders:
            best = min(best, float((np.hypot(xy[:, 0] - cx, xy[:, 1] - cy) - r).min()))
        return best
