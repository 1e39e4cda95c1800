"""The static layer: an occupancy map turned into costs, as Nav2's ``StaticLayer``.

Nav2 reads the map through map_server, which has already thresholded it (trinary mode):
``p ≥ occupied_thresh`` → occupied → ``LETHAL``; ``p ≤ free_thresh`` → free → ``FREE``;
unknown cells and the values in between → unknown → ``NO_INFORMATION``, or ``FREE`` when
unknown space is not tracked (``track_unknown=False``). With ``trinary=False`` the in-between
values keep a cost that grows with the occupancy instead (map_server's *scale* mode read by a
non-trinary static layer): ``LETHAL · (p − free) / (occupied − free)``, below ``LETHAL``.

The grid and its geometry are taken as arrays (``io.map_files.OccupancyMap``'s fields), so
navigation never reads files.
"""

from __future__ import annotations

import math

import numpy as np
from numpy.typing import NDArray
from pydantic import BaseModel, ConfigDict, Field, model_validator

from surveyor.core.errors import ConfigError
from surveyor.navigation.costmap import FREE, LETHAL, NO_INFORMATION, Costmap


class StaticLayerOptions(BaseModel):
    model_config = ConfigDict(extra="forbid")

    # occupancy probability from which a cell is an obstacle (map_server's occupied_thresh)
    occupied_thresh: float = Field(0.65, gt=0.0, le=1.0)
    # occupancy probability up to which a cell is free (map_server's free_thresh)
    free_thresh: float = Field(0.196, ge=0.0, lt=1.0)
    # unknown cells stay NO_INFORMATION (True) or are taken as free space (False)
    track_unknown: bool = True
    # True: values between the thresholds are unknown; False: they get a scaled cost
    trinary: bool = True

    @model_validator(mode="after")
    def _ordered(self) -> StaticLayerOptions:
        if self.free_thresh >= self.occupied_thresh:
            raise ValueError("free_thresh must be below occupied_thresh")
        return self


def static_costmap(
    grid: NDArray[np.floating],
    resolution: float,
    origin: tuple[float, ...],
    options: StaticLayerOptions | None = None,
) -> Costmap:
    """Costs of an occupancy probability grid ``(H, W)`` (NaN or negative = unknown; row 0 =
    lowest y) whose cell (0, 0)'s corner is at ``origin`` (x, y[, yaw]). A rotated map (yaw ≠
    0) is refused: costmaps are axis-aligned, as in Nav2."""
    opts = options or StaticLayerOptions()
    p = np.asarray(grid, dtype=np.float32)
    if p.ndim != 2 or p.size == 0:
        raise ConfigError(f"an occupancy grid is a non-empty (H, W) array, got shape {p.shape}")
    if not (resolution > 0 and math.isfinite(resolution)):
        raise ConfigError(f"resolution must be positive, got {resolution}")
    if len(origin) not in (2, 3) or not all(math.isfinite(v) for v in origin):
        raise ConfigError(f"origin must be finite (x, y[, yaw]), got {origin}")
    if len(origin) == 3 and abs(origin[2]) > 1e-9:
        raise ConfigError(f"a rotated map (origin yaw {origin[2]}) cannot be a costmap")
    unknown_cost = NO_INFORMATION if opts.track_unknown else FREE
    costs = np.full(p.shape, unknown_cost, np.uint8)
    with np.errstate(invalid="ignore"):
        known = p >= 0.0  # NaN and ROS's -1 are unknown
        costs[known & (p <= opts.free_thresh)] = FREE
        costs[known & (p >= opts.occupied_thresh)] = LETHAL
        if not opts.trinary:
            mid = known & (p > opts.free_thresh) & (p < opts.occupied_thresh)
            span = opts.occupied_thresh - opts.free_thresh
            scaled = np.floor(LETHAL * (p[mid] - opts.free_thresh) / span)
            costs[mid] = np.clip(scaled, FREE, LETHAL - 1).astype(np.uint8)
    return Costmap(costs, float(resolution), (float(origin[0]), float(origin[1])))
