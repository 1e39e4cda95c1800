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


def _ground_keys(world: TerrainWorld, resolution: float, bounds: Bounds) -> I64:
    """Voxels the ground surface passes through where no obstacle stands on it.

    The ground is cut into squares a quarter voxel wide, aligned with the voxel grid and with
    the heightfield cells when the heightfield spacing is a multiple of it (the built-in
    worlds): over such a square the surface is continuous and at most two planes split along
    the square's diagonal, so it takes every height between its lowest and highest corner and
    no other. Each square adds that vertical run of voxels of its column.
    """
    step = resolution / 4
    (x0, y0, _), (x1, y1, _) = bounds
    i0, i1 = int(np.floor(x0 / step)), int(np.ceil(x1 / step))
    j0, j1 = int(np.floor(y0 / step)), int(np.ceil(y1 / step))
    xs, ys = step * np.arange(i0, i1 + 1), step * np.arange(j0, j1 + 1)
    xx, yy = np.meshgrid(xs, ys)
    h = world.height_at(xx, yy)
    corners = np.stack([h[:-1, :-1], h[:-1, 1:], h[1:, :-1], h[1:, 1:]])
    lo, hi = corners.min(axis=0).ravel(), corners.max(axis=0).ravel()
    cx, cy = (a.ravel() for a in np.meshgrid(xs[:-1] + step / 2, ys[:-1] + step / 2))
    free = ~world.inside_obstacle(np.column_stack([cx, cy, (lo + hi) / 2]), margin=1e-6)
    xy = np.column_stack([cx, cy])[free]
    return _columns(xy, lo[free], hi[free], resolution)


def _columns(xy: F64, z_lo: F64, z_hi: F64, resolution: float) -> I64:
    """Keys of the vertical segments from ``z_lo`` to ``z_hi`` above each point ``xy``."""
    keep = z_hi >= z_lo
    xy, z_lo, z_hi = xy[keep], z_lo[keep], z_hi[keep]
    k_lo = np.floor(z_lo / resolution).astype(np.int64)
    n = np.floor(z_hi / resolution).astype(np.int64) - k_lo + 1
    cols = np.repeat(np.floor(xy / resolution).astype(np.int64), n, axis=0)
    first = np.repeat(np.cumsum(n) - n, n)
    kz = np.repeat(k_lo, n) + (np.arange(int(n.sum())) - first)
    return np.column_stack([cols, kz])


def _outline(box: F64, step: float) -> F64:
    """Points at most ``step`` apart along a box's footprint outline, world frame."""
    cx, cy, hx, hy, yaw = box[:5]
    corners = np.array([(-hx, -hy), (hx, -hy), (hx, hy), (-hx, hy), (-hx, -hy)])
    parts = []
    for a, b in zip(corners[:-1], corners[1:], strict=True):
        n = max(int(np.ceil(np.linalg.norm(b - a) / step)), 1)
        parts.append(a + (b - a) * (np.arange(n + 1) / n)[:, None])
    local = np.vstack(parts)
    c, s = np.cos(yaw), np.sin(yaw)
    return np.column_stack(
        [cx + c * local[:, 0] - s * local[:, 1], cy + s * local[:, 0] + c * local[:, 1]]
    )


def _top(box: F64, step: float) -> F64:
    cx, cy, hx, hy, yaw, _, z1, _ = box
    u, v = np.meshgrid(
        np.append(np.arange(-hx, hx, step), hx), np.append(np.arange(-hy, hy, step), hy)
    )
    c, s = np.cos(yaw), np.sin(yaw)
    x = cx + c * u.ravel() - s * v.ravel()
    y = cy + s * u.ravel() + c * v.ravel()
    return np.column_stack([x, y, np.full(x.size, z1)])


def _disk(cyl: F64, step: float) -> tuple[F64, F64]:
    """A cylinder's outline (dense) and its top face points."""
    cx, cy, r, _, z1, _ = cyl
    ang = np.linspace(0, 2 * np.pi, max(int(np.ceil(2 * np.pi * r / step)), 8), endpoint=False)
    rim = np.column_stack([cx + r * np.cos(ang), cy + r * np.sin(ang)])
    rr, aa = np.meshgrid(np.append(np.arange(0, r, 4 * step), r), ang[::4])
    top = np.column_stack(
        [cx + rr.ravel() * np.cos(aa.ravel()), cy + rr.ravel() * np.sin(aa.ravel())]
    )
    return rim, np.column_stack([top, np.full(len(top), z1)])


def _obstacle_keys(world: TerrainWorld, resolution: float) -> I64:
    """Voxels of the obstacles' sides (exact columns along a dense outline) and tops."""
    fine = resolution / 16
    rims, lows, highs, tops = [], [], [], []
    for box in world.boxes:
        rims.append(_outline(box, fine))
        lows.append(np.full(len(rims[-1]), box[5]))
        highs.append(np.full(len(rims[-1]), box[6]))
        tops.append(_top(box, resolution / 4))
    for cyl in world.cylinders:
        rim, top = _disk(cyl, fine)
        rims.append(rim)
        lows.append(np.full(len(rim), cyl[3]))
        highs.append(np.full(len(rim), cyl[4]))
        tops.append(top)
    if not rims:
        return np.zeros((0, 3), np.int64)
    xy = np.vstack(rims)
    z_lo = np.maximum(np.concatenate(lows), world.height_at(xy[:, 0], xy[:, 1]))
    z_hi = np.concatenate(highs)
    # a side hidden inside another obstacle (a wall end in a wall) is no surface
    mid = np.column_stack([xy, (z_lo + z_hi) / 2])
    free = ~world.inside_obstacle(mid, margin=1e-6)
    sides = _columns(xy[free], z_lo[free], z_hi[free], resolution)
    top = np.vstack(tops)
    top = top[~world.inside_obstacle(top, margin=1e-6)]
    return np.vstack([sides, np.floor(top / resolution).astype(np.int64)])


def surface_voxels(world: TerrainWorld, resolution: float, bounds: Bounds | None = None) -> I64:
    """Keys ``(M, 3)`` int64 (sorted, unique) of every voxel a solid surface passes through.

    ``bounds`` (min corner, max corner) limits the region, default the whole world.
    """
    bounds = world.bounds if bounds is None else bounds
    keys = np.vstack([_ground_keys(world, resolution, bounds), _obstacle_keys(world, resolution)])
    lo = np.floor(np.asarray(bounds[0]) / resolution)
    hi = np.floor(np.asarray(bounds[1]) / resolution)
    keys = keys[np.all((keys >= lo) & (keys <= hi), axis=1)]
    return unpack_keys(np.unique(pack_keys(keys)))
