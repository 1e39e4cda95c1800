"""True occupancy of a terrain world as voxel keys: what an ideal 3D map would mark occupied.

A voxel's key is ``floor(coordinate / resolution)`` per axis (int64), so voxel ``(i, j, k)``
spans ``[i·res, (i+1)·res)`` in x, and likewise in y and z.

:func:`surface_voxels` is every voxel the world's solid *surfaces* pass through: the ground
surface where no obstacle stands on it, and each obstacle's sides and top above the ground
(hidden parts, such as ground under a box or a box side buried in a slope, are left out).
Surfaces are sampled on a grid a quarter of a voxel apart, so a voxel that a surface only
clips at a corner by less than that may be missed; every voxel a surface crosses properly is
found. It includes surfaces no sensor can see from the route (box tops above the sensor, the
far side of walls): compare a map with :func:`voxel_keys` of what was actually hit for that.

:func:`voxel_keys` turns points (e.g. the noise-free endpoints of every LiDAR ray of a run)
into their unique keys: the observable part of the occupancy.
"""

from __future__ import annotations

import numpy as np

from surveyor.core.arrays import F64, I64
from surveyor.sim.terrain_world import TerrainWorld

_BITS = 21
_BIAS = 1 << (_BITS - 1)
_MASK = (1 << _BITS) - 1

Bounds = tuple[tuple[float, float, float], tuple[float, float, float]]


def pack_keys(keys: I64) -> I64:
    """One int64 per ``(M, 3)`` key (each axis within ±2^20 voxels), for sets and sorting."""
    k = np.asarray(keys, dtype=np.int64).reshape(-1, 3) + _BIAS
    return (k[:, 0] << (2 * _BITS)) | (k[:, 1] << _BITS) | k[:, 2]


def unpack_keys(packed: I64) -> I64:
    p = np.asarray(packed, dtype=np.int64)
    out = np.column_stack([(p >> (2 * _BITS)) & _MASK, (p >> _BITS) & _MASK, p & _MASK])
    return out - _BIAS


def voxel_keys(points: F64, resolution: float) -> I64:
    """Unique keys ``(M, 3)`` (sorted) of the voxels holding ``points`` ``(N, 3)``."""
    keys = np.floor(np.asarray(points, dtype=np.float64).reshape(-1, 3) / resolution)
    return unpack_keys(np.unique(pack_keys(keys.astype(np.int64))))


def _in_bounds(p: F64, bounds: Bounds) -> F64:
    lo, hi = np.asarray(bounds[0]), np.asarray(bounds[1])
    return p[np.all((p >= lo) & (p <= hi), axis=1)]


def _ground_samples(world: TerrainWorld, step: float, bounds: Bounds) -> F64:
    (x0, y0, _), (x1, y1, _) = bounds
    xs = np.arange(x0, x1 + 1e-9, step)
    ys = np.arange(y0, y1 + 1e-9, step)
    xx, yy = (a.reshape(-1) for a in np.meshgrid(xs, ys))
    p = np.column_stack([xx, yy, world.height_at(xx, yy)])
    return p[~world.inside_obstacle(p, margin=1e-6)]


def _box_samples(box: F64, step: float) -> F64:
    cx, cy, hx, hy, yaw, z0, z1, _ = box
    zs = np.arange(z0, z1 + 1e-9, step)
    us = np.append(np.arange(-hx, hx, step), hx)
    vs = np.append(np.arange(-hy, hy, step), hy)
    faces = []
    for side in (-hx, hx):
        v, z = np.meshgrid(vs, zs)
        faces.append(np.column_stack([np.full(v.size, side), v.ravel(), z.ravel()]))
    for side in (-hy, hy):
        u, z = np.meshgrid(us, zs)
        faces.append(np.column_stack([u.ravel(), np.full(u.size, side), z.ravel()]))
    u, v = np.meshgrid(us, vs)
    faces.append(np.column_stack([u.ravel(), v.ravel(), np.full(u.size, z1)]))
    local = np.vstack(faces)
    c, s = np.cos(yaw), np.sin(yaw)
    x = cx + c * local[:, 0] - s * local[:, 1]
    y = cy + s * local[:, 0] + c * local[:, 1]
    return np.column_stack([x, y, local[:, 2]])


def _cylinder_samples(cyl: F64, step: float) -> F64:
    cx, cy, r, z0, z1, _ = cyl
    ang = np.linspace(0, 2 * np.pi, max(int(np.ceil(2 * np.pi * r / step)), 8), endpoint=False)
    a, z = np.meshgrid(ang, np.append(np.arange(z0, z1, step), z1))
    side = np.column_stack([cx + r * np.cos(a.ravel()), cy + r * np.sin(a.ravel()), z.ravel()])
    rr, aa = np.meshgrid(np.append(np.arange(0, r, step), r), ang)
    top = np.column_stack(
        [cx + rr.ravel() * np.cos(aa.ravel()), cy + rr.ravel() * np.sin(aa.ravel())]
    )
    return np.vstack([side, np.column_stack([top, np.full(len(top), z1)])])


def surface_samples(world: TerrainWorld, step: float, bounds: Bounds | None = None) -> F64:
    """Points ``(N, 3)`` at most ``step`` apart on every visible-from-outside solid surface."""
    bounds = world.bounds if bounds is None else bounds
    parts = [_ground_samples(world, step, bounds)]
    obstacles = [_box_samples(b, step) for b in world.boxes]
    obstacles += [_cylinder_samples(c, step) for c in world.cylinders]
    if obstacles:
        p = np.vstack(obstacles)
        p = p[p[:, 2] >= world.height_at(p[:, 0], p[:, 1])]
        parts.append(p[~world.inside_obstacle(p, margin=1e-6)])
    return _in_bounds(np.vstack(parts), bounds)


def surface_voxels(world: TerrainWorld, resolution: float, bounds: Bounds | None = None) -> I64:
    """Keys ``(M, 3)`` int64 (sorted, unique) of every voxel a solid surface passes through.

    ``bounds`` (min corner, max corner) limits the region, default the whole world.
    """
    return voxel_keys(surface_samples(world, resolution / 4, bounds), resolution)
