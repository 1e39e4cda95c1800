"""Point filters on ``(N, 2)`` or ``(N, 3)`` arrays: range, box, ellipse, voxel, adaptive voxel."""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray
from pydantic import BaseModel, ConfigDict

F64 = NDArray[np.float64]


def range_filter(points: F64, min_range: float, max_range: float) -> NDArray[np.bool_]:
    """Mask of points whose distance from the sensor origin lies in [min_range, max_range]."""
    r = np.linalg.norm(points[:, :2], axis=1)
    return (r >= min_range) & (r <= max_range)


def box_filter(points: F64, lower: F64, upper: F64, keep_inside: bool = True) -> NDArray[np.bool_]:
    d = points.shape[1]
    inside = np.all((points >= np.asarray(lower)[:d]) & (points <= np.asarray(upper)[:d]), axis=1)
    return inside if keep_inside else ~inside


def ellipse_filter(points: F64, a: float, b: float, keep_inside: bool = False) -> NDArray[np.bool_]:
    """Points inside the ellipse x²/a² + y²/b² <= 1 (seed 000 Eq. 1–2): e.g. the robot's body."""
    inside = (points[:, 0] / a) ** 2 + (points[:, 1] / b) ** 2 <= 1.0
    return inside if keep_inside else ~inside


def voxel_filter(points: F64, size: float) -> F64:
    """One point per voxel (the first one in input order), order preserved."""
    if len(points) == 0 or size <= 0:
        return points
    cells = np.floor(points / size).astype(np.int64)
    _, first = np.unique(cells, axis=0, return_index=True)
    return points[np.sort(first)]


class AdaptiveVoxelFilterOptions(BaseModel):
    model_config = ConfigDict(extra="forbid")
    max_length: float = 0.5
    min_num_points: int = 200
    max_range: float = 50.0


def adaptive_voxel_filter(points: F64, opt: AdaptiveVoxelFilterOptions) -> F64:
    """Cartographer's adaptive voxel filter: the coarsest voxel keeping >= min_num_points.

    Binary search over voxel edge length in (0, max_length], as in Cartographer, but on the
    points within ``max_range`` only.
    """
    pts = points[range_filter(points, 0.0, opt.max_range)]
    if len(pts) <= opt.min_num_points:
        return pts
    coarse = voxel_filter(pts, opt.max_length)
    if len(coarse) >= opt.min_num_points:
        return coarse
    low, high = 0.0, opt.max_length
    best = pts
    # Each halving of the bracket costs one voxel pass; 10 passes reach ~0.05 % of max_length.
    for _ in range(10):
        mid = 0.5 * (low + high)
        cand = voxel_filter(pts, mid)
        if len(cand) >= opt.min_num_points:
            best, low = cand, mid
        else:
            high = mid
    return best
