"""Occupied-cell agreement of a 3D map with the true occupancy: precision, recall and F1 over
voxel keys (``floor(coord / resolution)``) — the terrain-map figure of issue 16.

A map built in another frame (LiDAR odometry starts at its first pose) is first moved into the
truth's frame by ``transform``; its cell centres are then re-binned, which can shift a cell by
one where the frames are not aligned to the grid (the figure then includes that).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from surveyor.core import se3

I64 = NDArray[np.int64]
F64 = NDArray[np.float64]


@dataclass(frozen=True, slots=True)
class CellScores:
    precision: float
    recall: float
    f1: float
    predicted: int
    true: int
    common: int

    def summary(self) -> dict[str, float | int]:
        return {
            "precision": self.precision,
            "recall": self.recall,
            "f1": self.f1,
            "map_cells": self.predicted,
            "true_cells": self.true,
            "common_cells": self.common,
        }


def _pack(keys: I64) -> NDArray[np.int64]:
    k = np.asarray(keys, dtype=np.int64).reshape(-1, 3) + (1 << 20)
    return (k[:, 0] << 42) | (k[:, 1] << 21) | k[:, 2]


def cell_keys(centers: F64, resolution: float, transform: F64 | None = None) -> I64:
    """The voxel keys of cell ``centers`` (moved by ``transform`` 4x4 first), one per cell."""
    c = np.asarray(centers, dtype=np.float64).reshape(-1, 3)
    if transform is not None:
        c = se3.transform_points(np.asarray(transform, dtype=np.float64), c)
    return np.unique(np.floor(c / resolution).astype(np.int64), axis=0)


def occupied_cell_scores(
    map_keys: I64, true_keys: I64, region: tuple[F64, F64] | None = None
) -> CellScores:
    """Scores of ``map_keys`` against ``true_keys``; with ``region`` (lo, hi keys, inclusive),
    only cells inside it count on both sides."""
    a, b = np.asarray(map_keys, np.int64).reshape(-1, 3), np.asarray(true_keys, np.int64)
    b = b.reshape(-1, 3)
    if region is not None:
        lo, hi = (np.asarray(r) for r in region)
        a = a[np.all((a >= lo) & (a <= hi), axis=1)]
        b = b[np.all((b >= lo) & (b <= hi), axis=1)]
    pa, pb = np.unique(_pack(a)), np.unique(_pack(b))
    common = int(np.intersect1d(pa, pb, assume_unique=True).size)
    p = common / len(pa) if len(pa) else 0.0
    r = common / len(pb) if len(pb) else 0.0
    f1 = 2 * p * r / (p + r) if p + r > 0 else 0.0
    return CellScores(p, r, f1, len(pa), len(pb), common)
