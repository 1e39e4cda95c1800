"""The accumulated cloud of a 3D mapping run: every registered scan's points in the map frame,
thinned to one point per voxel so a long run stays bounded (the export behind ``cloud.ply``).

A point keeps the first position seen in its voxel; later scans only add voxels that were empty.
Scans are buffered and merged in batches (one sort per batch, not per scan).
"""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

from surveyor.sensors.point_filters import voxel_filter_indices

F32 = NDArray[np.float32]


class CloudAccumulator:
    """One point per ``voxel`` (m) over all added scans, with an optional per-point label."""

    def __init__(self, voxel: float, batch_points: int = 2_000_000) -> None:
        if not voxel > 0:
            raise ValueError("voxel must be > 0")
        self.voxel = float(voxel)
        self._batch = int(batch_points)
        self._points = np.empty((0, 3), np.float32)
        self._labels = np.empty(0, np.uint8)
        self._pending: list[tuple[F32, NDArray[np.uint8]]] = []
        self._pending_n = 0

    def add(self, points: F32, labels: NDArray[np.uint8] | None = None) -> None:
        """Add map-frame points (N, 3); ``labels`` (N,) e.g. 1 = ground, 0 = not."""
        pts = np.asarray(points, dtype=np.float32).reshape(-1, 3)
        if not len(pts):
            return
        lab = np.zeros(len(pts), np.uint8) if labels is None else np.asarray(labels, np.uint8)
        keep = voxel_filter_indices(pts, self.voxel)  # thin the scan before buffering it
        self._pending.append((pts[keep], lab[keep]))
        self._pending_n += len(keep)
        if self._pending_n >= self._batch:
            self._merge()

    def _merge(self) -> None:
        if not self._pending:
            return
        pts = np.concatenate([self._points, *(p for p, _ in self._pending)])
        lab = np.concatenate([self._labels, *(lab for _, lab in self._pending)])
        keep = voxel_filter_indices(pts, self.voxel)  # the first in input order: old points win
        self._points, self._labels = pts[keep], lab[keep]
        self._pending.clear()
        self._pending_n = 0

    def cloud(self) -> tuple[F32, NDArray[np.uint8]]:
        """All points so far (M, 3) and their labels (M,)."""
        self._merge()
        return self._points, self._labels

    def __len__(self) -> int:
        self._merge()
        return len(self._points)
