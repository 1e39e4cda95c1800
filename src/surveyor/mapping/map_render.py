"""Render the final occupancy grid: every node's scan inserted at its optimized global pose."""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

from surveyor.core import se2
from surveyor.core.arrays import F64
from surveyor.mapping.probability_grid import ProbabilityGrid
from surveyor.mapping.range_insertion import RangeDataInserter, RangeDataInserterOptions
from surveyor.sensors.scan_points import RangeData


def render_grid(
    poses: F64,
    scans: Sequence[RangeData],
    resolution: float,
    inserter_options: RangeDataInserterOptions,
) -> ProbabilityGrid:
    """One probability grid over the whole map (cropped to what was observed)."""
    inserter = RangeDataInserter(inserter_options)
    if len(scans) == 0:
        return ProbabilityGrid(resolution)
    grid = ProbabilityGrid.centered(resolution, poses[0, :2])
    # Grow once to the whole map so the grid is not reallocated scan after scan.
    lo = np.full(2, np.inf)
    hi = np.full(2, -np.inf)
    for pose, data in zip(poses, scans, strict=True):
        pts = se2.transform_points(pose, np.vstack([data.hits, data.misses, data.origin[None]]))
        lo = np.minimum(lo, pts.min(axis=0))
        hi = np.maximum(hi, pts.max(axis=0))
    grid.grow_to_include(lo - resolution, hi + resolution)
    for pose, data in zip(poses, scans, strict=True):
        origin = se2.transform_points(pose, data.origin[None, :])[0]
        inserter.insert(
            grid,
            se2.transform_points(pose, data.hits),
            origin,
            se2.transform_points(pose, data.misses),
        )
    return grid.cropped()
