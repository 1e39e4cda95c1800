"""The local map of the odometry: a voxel hash map holding a few real points per voxel.

Each occupied voxel owns a slot of ``max_points_per_voxel`` points; new points fill a voxel
until it is full, then are dropped (the map keeps the first measurements of a place, so it
does not smear as the odometry drifts). Voxels whose first point is farther than a radius
from the sensor are removed, which bounds the map to the neighbourhood being registered.
Nearest-neighbour queries look only at the voxels a search ball touches (at most 3x3x3).
"""

from __future__ import annotations

import numpy as np
from numba import njit

from surveyor.mapping3d.voxel_keys import (
    EMPTY,
    cell_of,
    pack_cell,
    table_capacity,
    table_get,
    table_position,
)


@njit(cache=True)
def _add(
    points: np.ndarray,
    inv_size: float,
    keys: np.ndarray,
    values: np.ndarray,
    slots: np.ndarray,
    counts: np.ndarray,
    cell_keys: np.ndarray,
    n_voxels: int,
    min_d2: float,
) -> int:
    cap = slots.shape[1]
    for idx in range(points.shape[0]):
        i, j, k = cell_of(points[idx], inv_size)
        key = pack_cell(i, j, k)
        pos = table_position(keys, key)
        if keys[pos] == EMPTY:
            keys[pos] = key
            values[pos] = n_voxels
            cell_keys[n_voxels] = key
            slots[n_voxels, 0] = points[idx]
            counts[n_voxels] = 1
            n_voxels += 1
        else:
            s = values[pos]
            if counts[s] >= cap:
                continue
            near = False
            for m in range(counts[s]):  # keep a voxel's points spread over it
                dx = slots[s, m, 0] - points[idx, 0]
                dy = slots[s, m, 1] - points[idx, 1]
                dz = slots[s, m, 2] - points[idx, 2]
                if dx * dx + dy * dy + dz * dz < min_d2:
                    near = True
                    break
            if not near:
                slots[s, counts[s]] = points[idx]
                counts[s] += 1
    return n_voxels


@njit(cache=True)
def _keep_near(
    origin: np.ndarray,
    radius: float,
    slots: np.ndarray,
    counts: np.ndarray,
    cell_keys: np.ndarray,
    n_voxels: int,
) -> int:
    """Compact the slots, keeping voxels whose first point is within ``radius``; new count."""
    r2 = radius * radius
    n = 0
    for s in range(n_voxels):
        d = slots[s, 0] - origin
        if d[0] * d[0] + d[1] * d[1] + d[2] * d[2] <= r2:
            if n != s:
                slots[n] = slots[s]
                counts[n] = counts[s]
                cell_keys[n] = cell_keys[s]
            n += 1
    return n


@njit(cache=True)
def _rebuild(
    cell_keys: np.ndarray,
    n_voxels: int,
    keys: np.ndarray,
    values: np.ndarray,
) -> None:
    keys[:] = EMPTY
    for s in range(n_voxels):
        pos = table_position(keys, cell_keys[s])
        keys[pos] = cell_keys[s]
        values[pos] = s


@njit(cache=True)
def nearest_in_map(
    q: np.ndarray,
    max_dist: float,
    inv_size: float,
    keys: np.ndarray,
    values: np.ndarray,
    slots: np.ndarray,
    counts: np.ndarray,
) -> tuple[int, int, float]:
    """Nearest map point to ``q`` within ``max_dist`` (and within the 27 voxels around
    ``q``'s): (index of its slot, index in the slot, squared distance), or slot -1."""
    lo = cell_of(q - max_dist, inv_size)
    hi = cell_of(q + max_dist, inv_size)
    c = cell_of(q, inv_size)
    best, best_s, best_m = max_dist * max_dist, -1, -1
    for i in range(max(lo[0], c[0] - 1), min(hi[0], c[0] + 1) + 1):
        for j in range(max(lo[1], c[1] - 1), min(hi[1], c[1] + 1) + 1):
            for k in range(max(lo[2], c[2] - 1), min(hi[2], c[2] + 1) + 1):
                s = table_get(keys, values, pack_cell(i, j, k))
                if s < 0:
                    continue
                for m in range(counts[s]):
                    dx = slots[s, m, 0] - q[0]
                    dy = slots[s, m, 1] - q[1]
                    dz = slots[s, m, 2] - q[2]
                    d2 = dx * dx + dy * dy + dz * dz
                    if d2 < best:
                        best, best_s, best_m = d2, s, m
    return best_s, best_m, best


@njit(cache=True)
def _flatten(
    slots: np.ndarray,
    counts: np.ndarray,
    n_voxels: int,
) -> np.ndarray:
    out = np.empty((int(counts[:n_voxels].sum()), 3))
    n = 0
    for s in range(n_voxels):
        for m in range(counts[s]):
            out[n] = slots[s, m]
            n += 1
    return out


class VoxelHashMap:
    """Points of the local map, ``max_points_per_voxel`` at most per voxel of ``voxel_size``."""

    def __init__(self, voxel_size: float, max_points_per_voxel: int) -> None:
        self.voxel_size = float(voxel_size)
        self.inv_size = 1.0 / self.voxel_size
        self.max_points_per_voxel = int(max_points_per_voxel)
        # A point closer than this to one already in its voxel adds nothing: the voxel's
        # points spread over it (voxel / sqrt(max points), as KISS-ICP), so later frames keep
        # filling it where earlier ones left gaps instead of being refused by a full voxel.
        self.min_spacing = self.voxel_size / np.sqrt(self.max_points_per_voxel)
        self.n_voxels = 0
        self._allocate(1024)

    def _allocate(self, capacity: int) -> None:
        slots = np.zeros((capacity, self.max_points_per_voxel, 3))
        counts = np.zeros(capacity, dtype=np.int64)
        cell_keys = np.full(capacity, EMPTY, dtype=np.int64)
        if self.n_voxels:
            n = self.n_voxels
            slots[:n], counts[:n], cell_keys[:n] = (
                self.slots[:n],
                self.counts[:n],
                self.cell_keys[:n],
            )
        self.slots, self.counts, self.cell_keys = slots, counts, cell_keys
        self.keys = np.full(table_capacity(capacity), EMPTY, dtype=np.int64)
        self.values = np.full(self.keys.shape[0], -1, dtype=np.int64)
        _rebuild(self.cell_keys, self.n_voxels, self.keys, self.values)

    def __len__(self) -> int:
        return self.n_voxels

    @property
    def empty(self) -> bool:
        return self.n_voxels == 0

    def add_points(self, points: np.ndarray) -> None:
        """Insert ``points`` (N, 3), already in the map frame."""
        pts = np.ascontiguousarray(points, dtype=np.float64)
        if self.n_voxels + pts.shape[0] > self.slots.shape[0]:
            self._allocate(max(2 * self.slots.shape[0], self.n_voxels + pts.shape[0]))
        self.n_voxels = _add(
            pts, self.inv_size, self.keys, self.values, self.slots, self.counts,
            self.cell_keys, self.n_voxels, self.min_spacing**2,
        )  # fmt: skip

    def remove_far(self, origin: np.ndarray, radius: float) -> None:
        """Drop the voxels whose first point is farther than ``radius`` (m) from ``origin``."""
        o = np.ascontiguousarray(origin, dtype=np.float64)
        n = _keep_near(o, float(radius), self.slots, self.counts, self.cell_keys, self.n_voxels)
        if n != self.n_voxels:
            self.n_voxels = n
            _rebuild(self.cell_keys, n, self.keys, self.values)

    def update(self, points: np.ndarray, origin: np.ndarray, radius: float) -> None:
        """Add a registered frame (map frame) seen from ``origin``, then forget far voxels."""
        self.add_points(points)
        self.remove_far(origin, radius)

    def points(self) -> np.ndarray:
        """Every point of the map (M, 3), voxel by voxel."""
        return _flatten(self.slots, self.counts, self.n_voxels)

    def nearest(self, queries: np.ndarray, max_dist: float) -> tuple[np.ndarray, np.ndarray]:
        """Nearest map point of each query within ``max_dist``: (points (Q, 3), distances (Q,)),
        distance ``inf`` (and point NaN) where there is none."""
        return _nearest_batch(
            np.ascontiguousarray(queries, dtype=np.float64), float(max_dist), self.inv_size,
            self.keys, self.values, self.slots, self.counts,
        )  # fmt: skip


@njit(cache=True)
def _nearest_batch(
    queries: np.ndarray,
    max_dist: float,
    inv_size: float,
    keys: np.ndarray,
    values: np.ndarray,
    slots: np.ndarray,
    counts: np.ndarray,
) -> tuple[np.ndarray, np.ndarray]:
    out = np.full((queries.shape[0], 3), np.nan)
    dist = np.full(queries.shape[0], np.inf)
    for n in range(queries.shape[0]):
        s, m, d2 = nearest_in_map(queries[n], max_dist, inv_size, keys, values, slots, counts)
        if s >= 0:
            out[n] = slots[s, m]
            dist[n] = np.sqrt(d2)
    return out, dist
