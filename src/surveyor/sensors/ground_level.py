"""What both ground removers share: levelling the cloud and a local lowest-ground reference.

Levelling: a LiDAR on a robot that stands on a slope sees the ground tilted. A plane is fitted
to the low points near the sensor (iteratively, dropping the points far from it) and the cloud
is rotated so that this plane is horizontal; slopes and heights are then measured against
the ground the robot stands on, not against the sensor's own axes.

Local reference: the lowest point among a cell and its 8 neighbours of a horizontal grid; a
point's height above it is how far it stands above the local ground.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit
from numpy.typing import NDArray

F64 = NDArray[np.float64]
Mask = NDArray[np.bool_]


def cell_ids(points: F64, size: float) -> NDArray[np.int64]:
    """(N,) dense ids 0..M-1 of the ``size``-cells (of any dimension) the points fall in."""
    keys = np.floor(points / size).astype(np.int64)
    keys -= keys.min(axis=0)
    flat = np.zeros(len(points), dtype=np.int64)
    for j in range(keys.shape[1]):
        flat = flat * (int(keys[:, j].max()) + 1) + keys[:, j]
    _, ids = np.unique(flat, return_inverse=True)
    return ids.reshape(-1)


def finite_rows(points: NDArray[np.floating]) -> Mask:
    """(N,) True where x, y and z are all finite."""
    p = np.asarray(points)
    if p.ndim != 2 or p.shape[1] < 3:
        raise ValueError(f"points must be (N, 3), got shape {p.shape}")
    return np.isfinite(p[:, :3]).all(axis=1)


def _fit_plane(p: F64) -> tuple[F64, float]:
    """Unit normal (z >= 0) and offset d of the least-squares plane n·x = d."""
    c = p.mean(axis=0)
    _, vecs = np.linalg.eigh(np.cov((p - c).T))
    n = vecs[:, 0] if vecs[2, 0] >= 0 else -vecs[:, 0]
    return n, float(n @ c)


def level_rotation(
    points: F64, sensor_height: float, inner: float = 2.0, outer: float = 15.0
) -> tuple[F64, float]:
    """Rotation (3, 3) that makes the ground near the sensor horizontal, and the sensor's height
    above that ground; (identity, ``sensor_height``) when too few ground-like points are seen.

    Seeds: points between ``inner`` and ``outer`` metres (horizontal) whose z lies within a band
    around the expected ground that widens with range (a 20 % tilt is allowed); three rounds
    of plane fit, each on the seeds near the last plane (0.4 m, then 0.2, then 0.1).
    """
    rho = np.hypot(points[:, 0], points[:, 1])
    band = 0.3 + 0.2 * rho
    sel = (rho > inner) & (rho < outer) & (np.abs(points[:, 2] + sensor_height) < band)
    seeds = points[sel]
    if len(seeds) < 30:
        return np.eye(3), sensor_height
    # start from a level plane through the low seeds, then refit on what lies near the plane
    n, d = np.array([0.0, 0.0, 1.0]), float(np.percentile(seeds[:, 2], 20.0))
    for tol in (0.4, 0.2, 0.1, 0.1):
        keep = np.abs(seeds @ n - d) < tol
        if keep.sum() < 30:
            break
        n, d = _fit_plane(seeds[keep])
    if n[2] < math.cos(math.radians(30.0)):
        return np.eye(3), sensor_height
    return _rotation_to_z(n), -d


def _rotation_to_z(n: F64) -> F64:
    """The smallest rotation that takes the unit vector ``n`` to +z (Rodrigues)."""
    z = np.array([0.0, 0.0, 1.0])
    axis = np.cross(n, z)
    s = float(np.linalg.norm(axis))
    c = float(n @ z)
    if s < 1e-12:
        return np.eye(3)
    k = axis / s
    kx = np.array([[0.0, -k[2], k[1]], [k[2], 0.0, -k[0]], [-k[1], k[0], 0.0]])
    return np.eye(3) + s * kx + (1.0 - c) * (kx @ kx)


@njit(cache=True)
def _height_above_local_min(pts, cell, out):  # pragma: no cover - numba
    n = pts.shape[0]
    if n == 0:
        return
    x0 = pts[0, 0]
    y0 = pts[0, 1]
    x1 = x0
    y1 = y0
    for i in range(n):
        x0 = min(x0, pts[i, 0])
        x1 = max(x1, pts[i, 0])
        y0 = min(y0, pts[i, 1])
        y1 = max(y1, pts[i, 1])
    nx = int((x1 - x0) / cell) + 3
    ny = int((y1 - y0) / cell) + 3
    low = np.full((nx, ny), np.inf)
    ix = np.empty(n, dtype=np.int64)
    iy = np.empty(n, dtype=np.int64)
    for i in range(n):
        ix[i] = int((pts[i, 0] - x0) / cell) + 1
        iy[i] = int((pts[i, 1] - y0) / cell) + 1
        low[ix[i], iy[i]] = min(low[ix[i], iy[i]], pts[i, 2])
    for i in range(n):
        m = np.inf
        for a in range(ix[i] - 1, ix[i] + 2):
            for b in range(iy[i] - 1, iy[i] + 2):
                m = min(m, low[a, b])
        out[i] = pts[i, 2] - m


def height_above_local_ground(points: F64, cell: float) -> F64:
    """(N,) height of each (finite) point above the lowest point of its 3x3 cell block."""
    out = np.zeros(len(points))
    # a grid of at most ~4000 x 4000 cells: far points are clamped into the border cells
    span = 2000.0 * cell
    pts = np.ascontiguousarray(points, dtype=np.float64).copy()
    pts[:, :2] = np.clip(pts[:, :2], -span, span)
    _height_above_local_min(pts, float(cell), out)
    return out


@njit(cache=True)
def _overhung(
    xy, z, ix, iy, keys, order, starts, top, width, radius, height, out
):  # pragma: no cover
    r2 = radius * radius
    for i in range(xy.shape[0]):
        for a in range(ix[i] - 1, ix[i] + 2):
            for b in range(iy[i] - 1, iy[i] + 2):
                key = a * width + b
                c = np.searchsorted(keys, key)
                if c >= keys.shape[0] or keys[c] != key or top[c] - z[i] <= height:
                    continue
                for m in range(starts[c], starts[c + 1]):
                    j = order[m]
                    if z[j] - z[i] > height:
                        dx = xy[j, 0] - xy[i, 0]
                        dy = xy[j, 1] - xy[i, 1]
                        if dx * dx + dy * dy < r2:
                            out[i] = True
                            break
                if out[i]:
                    break
            if out[i]:
                break


def overhung(points: F64, radius: float, height: float) -> Mask:
    """(N,) True where another point within ``radius`` (horizontal) stands more than ``height``
    above the point: the foot of a wall, a pole or a box, not open ground. The rings of a
    spinning LiDAR fire at one azimuth, so a vertical surface stacks its points."""
    n = len(points)
    out = np.zeros(n, dtype=bool)
    if n == 0:
        return out
    xy = np.ascontiguousarray(points[:, :2], dtype=np.float64)
    cells = np.floor(xy / radius).astype(np.int64)
    cells -= cells.min(axis=0) - 1
    width = int(cells[:, 1].max()) + 2
    flat = cells[:, 0] * width + cells[:, 1]
    order = np.argsort(flat, kind="stable")
    keys, starts = np.unique(flat[order], return_index=True)
    starts = np.append(starts, n).astype(np.int64)
    z = np.ascontiguousarray(points[:, 2], dtype=np.float64)
    top = np.maximum.reduceat(z[order], starts[:-1])  # highest point of each cell
    args = (keys, order, starts, top, width, radius, height, out)
    _overhung(xy, z, cells[:, 0], cells[:, 1], *args)
    return out
