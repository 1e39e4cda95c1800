"""Distances between points, segments and polygons in the plane (collision and clearance checks).

Segments are rows ``(x1, y1, x2, y2)``; polygons are ``(K, 2)`` corner arrays, closed implicitly.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

from surveyor.core.arrays import F64

CHUNK = 2000  # points per block: bounded (CHUNK, M) intermediate arrays


def point_segment_distances(points: F64, segments: F64) -> F64:
    """``(N, M)`` distances from each point to each segment."""
    p = np.asarray(points, dtype=np.float64).reshape(-1, 1, 2)
    seg = np.asarray(segments, dtype=np.float64).reshape(1, -1, 4)
    a = seg[..., :2]
    ab = seg[..., 2:] - a
    u = ((p - a) * ab).sum(-1) / np.maximum((ab * ab).sum(-1), 1e-18)
    u = np.clip(u, 0.0, 1.0)
    return np.linalg.norm(a + u[..., None] * ab - p, axis=-1)


def min_distance_to_segments(points: F64, segments: F64) -> F64:
    """``(N,)`` distance from each point to the nearest segment (``inf`` without segments)."""
    points = np.asarray(points, dtype=np.float64).reshape(-1, 2)
    if len(segments) == 0:
        return np.full(len(points), np.inf)
    out = np.empty(len(points))
    for i in range(0, len(points), CHUNK):
        out[i : i + CHUNK] = point_segment_distances(points[i : i + CHUNK], segments).min(axis=1)
    return out


def _cross(o: F64, a: F64, b: F64) -> F64:
    return (a[..., 0] - o[..., 0]) * (b[..., 1] - o[..., 1]) - (a[..., 1] - o[..., 1]) * (
        b[..., 0] - o[..., 0]
    )


def segments_intersect(a: F64, b: F64) -> NDArray[np.bool_]:
    """``(N, M)``: whether segment ``a[i]`` properly crosses or touches segment ``b[j]``."""
    a = np.asarray(a, dtype=np.float64).reshape(-1, 1, 4)
    b = np.asarray(b, dtype=np.float64).reshape(1, -1, 4)
    p1, p2, q1, q2 = a[..., :2], a[..., 2:], b[..., :2], b[..., 2:]
    d1 = _cross(q1, q2, p1)
    d2 = _cross(q1, q2, p2)
    d3 = _cross(p1, p2, q1)
    d4 = _cross(p1, p2, q2)
    return (d1 * d2 <= 0) & (d3 * d4 <= 0)


def segment_set_distance(a: F64, b: F64) -> float:
    """Smallest distance between any segment of ``a`` and any of ``b`` (0 where they cross)."""
    a = np.asarray(a, dtype=np.float64).reshape(-1, 4)
    b = np.asarray(b, dtype=np.float64).reshape(-1, 4)
    if len(a) == 0 or len(b) == 0:
        return float("inf")
    if segments_intersect(a, b).any():
        return 0.0
    ends_a = np.vstack([a[:, :2], a[:, 2:]])
    ends_b = np.vstack([b[:, :2], b[:, 2:]])
    return float(
        min(
            min_distance_to_segments(ends_a, b).min(),
            min_distance_to_segments(ends_b, a).min(),
        )
    )


def polygon_segments(polygon: F64) -> F64:
    """The sides of a closed polygon as segments ``(K, 4)``."""
    p = np.asarray(polygon, dtype=np.float64).reshape(-1, 2)
    return np.hstack([p, np.roll(p, -1, axis=0)])


def polyline_segments(points: F64, closed: bool) -> F64:
    """The legs of a polyline as segments; a closed one also joins its last point to its first."""
    p = np.asarray(points, dtype=np.float64).reshape(-1, 2)
    if closed:
        p = np.vstack([p, p[:1]])
    return np.hstack([p[:-1], p[1:]])


def inside_polygon(points: F64, polygon: F64) -> NDArray[np.bool_]:
    """``(N,)``: whether each point lies inside ``polygon`` (even-odd rule)."""
    p = np.asarray(points, dtype=np.float64).reshape(-1, 1, 2)
    v = np.asarray(polygon, dtype=np.float64).reshape(1, -1, 2)
    w = np.roll(v, -1, axis=1)
    straddles = (v[..., 1] > p[..., 1]) != (w[..., 1] > p[..., 1])
    dy = np.where(straddles, w[..., 1] - v[..., 1], 1.0)
    x_cross = v[..., 0] + (p[..., 1] - v[..., 1]) * (w[..., 0] - v[..., 0]) / dy
    return ((straddles & (p[..., 0] < x_cross)).sum(axis=1) % 2) == 1
