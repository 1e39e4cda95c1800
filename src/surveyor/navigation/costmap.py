"""A 2D costmap with costmap_2d's cost conventions, so maps and costs read as in Nav2.

Cells hold uint8 costs: ``FREE`` (0) up to ``INSCRIBED`` (253: the robot's inscribed circle
centred there touches an obstacle, so the centre must not go there), ``LETHAL`` (254: an
obstacle), ``NO_INFORMATION`` (255: unknown). Between free and inscribed, the inflation layer
writes a cost that decays with the distance to the nearest obstacle
(:mod:`surveyor.navigation.inflation`).

Frames: cell ``(ix, iy)`` covers ``[ox + ix·r, ox + (ix+1)·r) × [oy + iy·r, oy + (iy+1)·r)``;
``costs[iy, ix]`` (row 0 = lowest y, as the occupancy maps of ``io.map_files``).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from surveyor.core.arrays import F64

FREE = 0
INSCRIBED = 253
LETHAL = 254
NO_INFORMATION = 255

U8 = NDArray[np.uint8]


@dataclass(slots=True)
class Costmap:
    costs: U8  # (H, W)
    resolution: float  # m per cell
    origin: tuple[float, float]  # x, y of cell (0, 0)'s corner (m)

    @classmethod
    def empty(
        cls, width_m: float, height_m: float, resolution: float, origin: tuple[float, float]
    ) -> Costmap:
        """A free costmap covering ``width_m × height_m`` from ``origin``."""
        w = max(1, int(np.ceil(width_m / resolution)))
        h = max(1, int(np.ceil(height_m / resolution)))
        return cls(
            np.zeros((h, w), np.uint8), float(resolution), (float(origin[0]), float(origin[1]))
        )

    @property
    def shape(self) -> tuple[int, int]:
        """(H, W)."""
        return self.costs.shape  # type: ignore[return-value]

    def world_to_cell(self, xy: F64) -> NDArray[np.int64]:
        """Cell indices ``(N, 2)`` as (ix, iy) of points ``(N, 2)``; out-of-map cells too."""
        p = np.asarray(xy, dtype=np.float64).reshape(-1, 2)
        o = np.asarray(self.origin)
        return np.floor((p - o) / self.resolution).astype(np.int64)

    def cell_to_world(self, cells: NDArray[np.int64]) -> F64:
        """Centres ``(N, 2)`` of cells ``(N, 2)`` given as (ix, iy)."""
        c = np.asarray(cells, dtype=np.float64).reshape(-1, 2)
        return np.asarray(self.origin) + (c + 0.5) * self.resolution

    def inside(self, cells: NDArray[np.int64]) -> NDArray[np.bool_]:
        c = np.asarray(cells).reshape(-1, 2)
        h, w = self.shape
        return (c[:, 0] >= 0) & (c[:, 1] >= 0) & (c[:, 0] < w) & (c[:, 1] < h)

    def cost_at(self, xy: F64, outside: int = NO_INFORMATION) -> U8:
        """Costs of points ``(N, 2)``; ``outside`` for points off the map."""
        cells = self.world_to_cell(xy)
        ok = self.inside(cells)
        out = np.full(len(cells), outside, np.uint8)
        out[ok] = self.costs[cells[ok, 1], cells[ok, 0]]
        return out

    def copy(self) -> Costmap:
        return Costmap(self.costs.copy(), self.resolution, self.origin)
