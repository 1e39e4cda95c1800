"""Obstacle geometry of the closed-loop simulator: footprint contact, boxes and grids as walls.

Walls are segments ``(x1, y1, x2, y2)``, round obstacles circles ``(x, y, r)``, boxes oriented
rectangles ``(x, y, yaw, size_x, size_y)``; all in the map frame (metres, radians).
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit
from numpy.typing import NDArray

from surveyor.core.arrays import F64


def footprint_corners(pose: F64, length: float, width: float, offset: float) -> F64:
    """``(4, 2)`` corners (counter-clockwise) of a ``length × width`` rectangle centred
    ``offset`` ahead of ``pose`` along its heading."""
    x, y, th = float(pose[0]), float(pose[1]), float(pose[2])
    c, s = math.cos(th), math.sin(th)
    hl, hw = length / 2, width / 2
    local = np.array([[-hl, -hw], [hl, -hw], [hl, hw], [-hl, hw]]) + (offset, 0.0)
    return np.stack(
        [x + c * local[:, 0] - s * local[:, 1], y + s * local[:, 0] + c * local[:, 1]], 1
    )


@njit(cache=True)
def _orient(ax: float, ay: float, bx: float, by: float, px: float, py: float) -> float:
    return (bx - ax) * (py - ay) - (by - ay) * (px - ax)


@njit(cache=True)
def _on_segment(ax: float, ay: float, bx: float, by: float, px: float, py: float) -> bool:
    return min(ax, bx) <= px <= max(ax, bx) and min(ay, by) <= py <= max(ay, by)


@njit(cache=True)
def segments_touch(p: F64, q: F64) -> bool:
    """Whether segments ``p`` and ``q`` (``x1, y1, x2, y2``) cross or touch."""
    d1 = _orient(q[0], q[1], q[2], q[3], p[0], p[1])
    d2 = _orient(q[0], q[1], q[2], q[3], p[2], p[3])
    d3 = _orient(p[0], p[1], p[2], p[3], q[0], q[1])
    d4 = _orient(p[0], p[1], p[2], p[3], q[2], q[3])
    if ((d1 > 0 and d2 < 0) or (d1 < 0 and d2 > 0)) and (
        (d3 > 0 and d4 < 0) or (d3 < 0 and d4 > 0)
    ):
        return True
    # collinear or touching cases: an end of one lies on the other
    if d1 == 0 and _on_segment(q[0], q[1], q[2], q[3], p[0], p[1]):
        return True
    if d2 == 0 and _on_segment(q[0], q[1], q[2], q[3], p[2], p[3]):
        return True
    if d3 == 0 and _on_segment(p[0], p[1], p[2], p[3], q[0], q[1]):
        return True
    return d4 == 0 and _on_segment(p[0], p[1], p[2], p[3], q[2], q[3])


@njit(cache=True)
def _inside_convex(poly: F64, px: float, py: float) -> bool:
    """Whether ``(px, py)`` is inside or on a counter-clockwise convex polygon."""
    k = len(poly)
    for i in range(k):
        j = (i + 1) % k
        if _orient(poly[i, 0], poly[i, 1], poly[j, 0], poly[j, 1], px, py) < 0:
            return False
    return True


@njit(cache=True)
def _point_segment_sq(px: float, py: float, ax: float, ay: float, bx: float, by: float) -> float:
    ex = bx - ax
    ey = by - ay
    den = ex * ex + ey * ey
    u = 0.0 if den == 0.0 else ((px - ax) * ex + (py - ay) * ey) / den
    u = min(max(u, 0.0), 1.0)
    dx = ax + u * ex - px
    dy = ay + u * ey - py
    return dx * dx + dy * dy


@njit(cache=True)
def polygon_hits(poly: F64, segments: F64, circles: F64) -> bool:
    """Whether a convex counter-clockwise polygon ``(K, 2)`` touches any segment or circle
    (closed sets: touching counts)."""
    k = len(poly)
    cx = 0.0
    cy = 0.0
    for i in range(k):
        cx += poly[i, 0] / k
        cy += poly[i, 1] / k
    reach = 0.0  # the polygon lies within this radius of (cx, cy)
    for i in range(k):
        reach = max(reach, math.hypot(poly[i, 0] - cx, poly[i, 1] - cy))
    edge = np.empty(4)
    for m in range(len(circles)):
        x, y, r = circles[m, 0], circles[m, 1], circles[m, 2]
        if math.hypot(x - cx, y - cy) > reach + r:
            continue
        if _inside_convex(poly, x, y):
            return True
        for i in range(k):
            j = (i + 1) % k
            if _point_segment_sq(x, y, poly[i, 0], poly[i, 1], poly[j, 0], poly[j, 1]) <= r * r:
                return True
    for m in range(len(segments)):
        s = segments[m]
        if _point_segment_sq(cx, cy, s[0], s[1], s[2], s[3]) > reach * reach:
            continue
        if _inside_convex(poly, s[0], s[1]):
            return True
        for i in range(k):
            j = (i + 1) % k
            edge[0], edge[1], edge[2], edge[3] = poly[i, 0], poly[i, 1], poly[j, 0], poly[j, 1]
            if segments_touch(edge, s):
                return True
    return False


def box_segments(boxes: F64) -> F64:
    """The four sides of each oriented rectangle ``(x, y, yaw, size_x, size_y)``, ``(4M, 4)``."""
    b = np.asarray(boxes, dtype=np.float64).reshape(-1, 5)
    c, s = np.cos(b[:, 2]), np.sin(b[:, 2])
    hx, hy = b[:, 3] / 2, b[:, 4] / 2
    lx = np.stack([-hx, hx, hx, -hx], axis=1)  # (M, 4) corners, counter-clockwise
    ly = np.stack([-hy, -hy, hy, hy], axis=1)
    x = b[:, :1] + c[:, None] * lx - s[:, None] * ly
    y = b[:, 1:2] + s[:, None] * lx + c[:, None] * ly
    corners = np.stack([x, y], axis=2)  # (M, 4, 2)
    nxt = np.roll(corners, -1, axis=1)
    return np.concatenate([corners, nxt], axis=2).reshape(-1, 4)


def _runs(
    edges: NDArray[np.bool_],
) -> tuple[NDArray[np.int64], NDArray[np.int64], NDArray[np.int64]]:
    """Maximal runs of True along each row of ``edges``: (row, first, one past last)."""
    padded = np.zeros((edges.shape[0], edges.shape[1] + 2), dtype=np.int8)
    padded[:, 1:-1] = edges
    step = np.diff(padded, axis=1)
    rows, starts = np.nonzero(step == 1)
    _, ends = np.nonzero(step == -1)  # row-major order pairs each start with its end
    return rows, starts, ends


def occupancy_segments(
    grid: NDArray[np.floating],
    resolution: float,
    origin: tuple[float, float, float] = (0.0, 0.0, 0.0),
    occupied_thresh: float = 0.65,
) -> F64:
    """Walls of an occupancy grid: the cell edges between occupied and other cells, merged.

    ``grid[iy, ix]`` is the occupancy probability of the cell whose lower-left corner is
    ``origin + (ix, iy) · resolution`` (rotated by the origin's yaw), row 0 at the smallest y, as
    a ``map.yaml`` map reads. Cells above ``occupied_thresh`` are occupied; free, unknown (NaN)
    and outside-the-grid cells are not, so an occupied blob is outlined all round. Collinear
    neighbouring edges are merged into one segment along each row and column.
    """
    occ = np.nan_to_num(np.asarray(grid, dtype=np.float64), nan=0.0) > occupied_thresh
    h, w = occ.shape
    pad = np.zeros((h + 2, w + 2), dtype=bool)
    pad[1:-1, 1:-1] = occ
    horizontal = pad[1:, 1:-1] != pad[:-1, 1:-1]  # (h+1, w): edge on line y = iy
    vertical = pad[1:-1, 1:] != pad[1:-1, :-1]  # (h, w+1): edge on line x = ix
    hy, hx0, hx1 = _runs(horizontal)
    vx, vy0, vy1 = _runs(vertical.T)
    local = np.concatenate(
        [
            np.stack([hx0, hy, hx1, hy], axis=1),
            np.stack([vx, vy0, vx, vy1], axis=1),
        ]
    ).astype(np.float64) * float(resolution)
    ox, oy, yaw = (float(v) for v in origin)
    c, s = math.cos(yaw), math.sin(yaw)
    out = np.empty_like(local)
    out[:, 0] = ox + c * local[:, 0] - s * local[:, 1]
    out[:, 1] = oy + s * local[:, 0] + c * local[:, 1]
    out[:, 2] = ox + c * local[:, 2] - s * local[:, 3]
    out[:, 3] = oy + s * local[:, 2] + c * local[:, 3]
    return out
