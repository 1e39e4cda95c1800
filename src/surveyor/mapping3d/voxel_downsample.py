"""Voxel-grid downsampling: one point per occupied voxel, the first one met (not a centroid),
so every point kept is a real measurement."""

from __future__ import annotations

import numpy as np
from numba import njit

from surveyor.mapping3d.voxel_keys import EMPTY, cell_of, pack_cell, table_capacity, table_position


@njit(cache=True)
def _first_per_voxel(points: np.ndarray, inv_size: float, capacity: int) -> np.ndarray:
    keys = np.full(capacity, EMPTY, dtype=np.int64)
    keep = np.empty(points.shape[0], dtype=np.int64)
    n = 0
    for idx in range(points.shape[0]):
        i, j, k = cell_of(points[idx], inv_size)
        key = pack_cell(i, j, k)
        pos = table_position(keys, key)
        if keys[pos] == EMPTY:
            keys[pos] = key
            keep[n] = idx
            n += 1
    return keep[:n]


def voxel_downsample_indices(points: np.ndarray, voxel_size: float) -> np.ndarray:
    """Indices (in input order) of the first point of each occupied voxel of ``voxel_size``."""
    pts = np.ascontiguousarray(points, dtype=np.float64)
    if pts.shape[0] == 0:
        return np.zeros(0, dtype=np.int64)
    return _first_per_voxel(pts, 1.0 / voxel_size, table_capacity(pts.shape[0]))


def voxel_downsample(points: np.ndarray, voxel_size: float) -> np.ndarray:
    """``points`` (N, 3) with one point kept per voxel of edge ``voxel_size`` (m)."""
    pts = np.ascontiguousarray(points, dtype=np.float64)
    return pts[voxel_downsample_indices(pts, voxel_size)]
