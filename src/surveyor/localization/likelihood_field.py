"""What AMCL precomputes from a frozen occupancy map: the likelihood field, the ray-casting
grids and the free cells.

Cells are classified with map_server's thresholds: occupied when p > 0.65, free when p < 0.196,
anything else (and NaN) unknown. The kernels work in the *grid frame*: metres from cell (0, 0)'s
corner along the grid axes (the map origin's yaw removed); ``to_grid`` / ``to_world`` convert.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from scipy.ndimage import distance_transform_edt

from surveyor.core import se2
from surveyor.core.arrays import F32, F64, I64
from surveyor.io.map_files import FREE_THRESH, OCCUPIED_THRESH, OccupancyMap


@dataclass(frozen=True, slots=True)
class MapModel:
    resolution: float  # m per cell
    origin: F64  # (3,) x, y, yaw of cell (0, 0)'s corner in the map frame
    occupied: np.ndarray  # (H, W) bool, p > 0.65
    free_cells: I64  # (K, 2) (ix, iy) of the free cells (p < 0.196)
    distance: F32  # (H, W) m to the nearest occupied cell centre, capped at max_dist
    max_dist: float  # laser_likelihood_max_dist (m)
    hit_field: F32  # (H, W) exp(-d² / 2σ²) of ``distance``: the Gaussian part of the field
    hit_far: float  # the same at max_dist: what an endpoint off the map scores
    # (H, W) uint8: 0 where a ray stops (occupied or unknown, as nav2's map_calc_range), else
    # the whole cells from the cell's centre to the nearest such cell's centre (floor, ≤ 255)
    clearance: np.ndarray

    @property
    def shape(self) -> tuple[int, int]:
        return self.occupied.shape  # type: ignore[return-value]

    def to_grid(self, poses: F64) -> F64:
        """``(N, 3)`` map-frame poses to the grid frame."""
        return se2.compose(se2.inverse(self.origin), np.asarray(poses, dtype=np.float64))

    def to_world(self, poses: F64) -> F64:
        """``(N, 3)`` grid-frame poses to the map frame."""
        return se2.compose(self.origin, np.asarray(poses, dtype=np.float64))

    def world_to_cell(self, xy: F64) -> I64:
        """``(N, 2)`` map-frame points to integer ``(ix, iy)`` cells (may be off the grid)."""
        pts = np.asarray(xy, dtype=np.float64).reshape(-1, 2)
        local = se2.transform_points(se2.inverse(self.origin), pts)
        return np.floor(local / self.resolution).astype(np.int64)

    def cell_to_world(self, cells: I64) -> F64:
        """``(N, 2)`` cells to the map-frame points of their centres."""
        c = (np.asarray(cells, dtype=np.float64).reshape(-1, 2) + 0.5) * self.resolution
        return se2.transform_points(self.origin, c)

    def grid_args(self) -> tuple[float, float, float, float, float]:
        """Origin x, y, cos yaw, sin yaw and resolution, as the kernels take them."""
        ox, oy, yaw = (float(v) for v in self.origin)
        return ox, oy, math.cos(yaw), math.sin(yaw), self.resolution

    def random_free_poses(self, n: int, rng: np.random.Generator) -> F64:
        """``n`` map-frame poses uniform over the free cells (uniform within each cell) with
        uniform headings: nav2's ``uniformPoseGenerator``, jittered inside the cell."""
        if len(self.free_cells) == 0:
            raise ValueError("the map has no free cells to place particles in")
        pick = self.free_cells[rng.integers(0, len(self.free_cells), n)]
        local = (pick + rng.random((n, 2))) * self.resolution
        yaw = rng.uniform(-math.pi, math.pi, n)
        return self.to_world(np.column_stack([local, yaw]))


def build_map_model(
    occupancy: OccupancyMap, max_dist: float, sigma_hit: float, unknown_hit: float | None = None
) -> MapModel:
    """Classify the cells and precompute the distance fields (``scipy`` EDT, exact).
    ``unknown_hit``: the hit field on unknown cells (None: from the distance, as nav2)."""
    g = occupancy.grid
    known = np.isfinite(g)
    occupied = known & (g > OCCUPIED_THRESH)
    free = known & (g < FREE_THRESH)
    res = float(occupancy.resolution)
    d = distance_transform_edt(~occupied) * res if occupied.any() else np.full(g.shape, np.inf)
    distance = np.minimum(d, max_dist).astype(np.float32)
    hit_field = np.exp(-(distance.astype(np.float64) ** 2) / (2.0 * sigma_hit**2))
    if unknown_hit is not None:
        hit_field[~known] = unknown_hit
    clearance = distance_transform_edt(free) if (~free).any() else np.full(g.shape, 255.0)
    iy, ix = np.nonzero(free)
    return MapModel(
        resolution=res,
        origin=np.asarray(occupancy.origin, dtype=np.float64),
        occupied=occupied,
        free_cells=np.column_stack([ix, iy]).astype(np.int64),
        distance=distance,
        max_dist=float(max_dist),
        hit_field=np.ascontiguousarray(hit_field, dtype=np.float32),
        hit_far=math.exp(-(max_dist**2) / (2.0 * sigma_hit**2)),
        clearance=np.ascontiguousarray(np.minimum(np.floor(clearance), 255), dtype=np.uint8),
    )
