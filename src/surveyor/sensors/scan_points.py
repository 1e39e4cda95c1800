"""LaserScan → hit points and miss rays in the tracking frame, with range limits applied."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from surveyor.core import se2
from surveyor.core.arrays import F64
from surveyor.core.messages import LaserScan


@dataclass(slots=True)
class RangeData:
    """One scan ready for SLAM: everything in the tracking frame (``base_link``)."""

    stamp: float
    origin: F64  # (2,) sensor position
    hits: F64  # (N, 2) returns within [min_range, max_range]
    misses: F64  # (M, 2) ends of rays that returned nothing (or beyond max_range)


def scan_to_range_data(
    scan: LaserScan,
    sensor_pose: F64,
    min_range: float,
    max_range: float,
    missing_data_ray_length: float,
) -> RangeData:
    """``sensor_pose`` is the laser's (x, y, θ) in the tracking frame.

    Returns beyond ``max_range`` (or at the sensor's own ``range_max``) and non-finite returns
    become misses of length ``missing_data_ray_length``: free space, no hit.
    """
    r = np.asarray(scan.ranges, dtype=np.float64)
    a = scan.angle_min + scan.angle_increment * np.arange(len(r))
    lo = max(min_range, scan.range_min)
    hi = min(max_range, scan.range_max) if np.isfinite(scan.range_max) else max_range
    finite = np.isfinite(r)
    hit = finite & (r >= lo) & (r < hi)
    # A zero/tiny reading is "no return" on many lasers; only long or max readings are misses.
    miss = (~finite & (r > 0)) | (finite & (r >= hi))
    c, s = np.cos(a), np.sin(a)
    hits = np.column_stack([r[hit] * c[hit], r[hit] * s[hit]])
    ml = missing_data_ray_length
    misses = np.column_stack([ml * c[miss], ml * s[miss]])
    return RangeData(
        scan.stamp,
        np.asarray(sensor_pose[:2], dtype=np.float64).copy(),
        se2.transform_points(sensor_pose, hits),
        se2.transform_points(sensor_pose, misses),
    )
