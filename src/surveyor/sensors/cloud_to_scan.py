"""The laserscan virtualizer: a 3D point cloud → a 2D LaserScan in a height band.

As ROS ``pointcloud_to_laserscan`` / IRA ``laserscan_virtualizer`` (seed 002 §3.2.1): points
with z in [z_min, z_max] are projected on the x-y plane of the cloud's frame; each beam keeps the
nearest return (planar range) among the points whose bearing is within half an angle step of
it. Beams with no return read ``+inf`` ("nothing within range", REP 117) or NaN. To virtualize
into another frame, transform the cloud first (``scan_merge.merge_to_scan`` does that with the
transform tree).
"""

from __future__ import annotations

import math
from typing import Literal

import numpy as np
from numba import njit
from numpy.typing import NDArray
from pydantic import BaseModel, ConfigDict, Field, model_validator

from surveyor.core.messages import LaserScan, PointCloud

Index = NDArray[np.int64]


class VirtualScanOptions(BaseModel):
    model_config = ConfigDict(extra="forbid")
    z_min: float = -math.inf
    z_max: float = math.inf
    angle_min: float = -math.pi
    angle_max: float = math.pi
    angle_increment: float = Field(math.pi / 180.0, gt=0.0)
    range_min: float = Field(0.0, ge=0.0)
    range_max: float = Field(math.inf, gt=0.0)
    empty_beam: Literal["inf", "nan"] = "inf"

    @model_validator(mode="after")
    def _check(self) -> VirtualScanOptions:
        if self.z_min > self.z_max:
            raise ValueError(f"z_min {self.z_min} > z_max {self.z_max}")
        if not self.angle_min < self.angle_max:
            raise ValueError(f"angle_min {self.angle_min} >= angle_max {self.angle_max}")
        if self.range_min >= self.range_max:
            raise ValueError(f"range_min {self.range_min} >= range_max {self.range_max}")
        return self

    @property
    def num_beams(self) -> int:
        # As pointcloud_to_laserscan: ceil(span / step); -pi..pi at 1° is 360 beams.
        return max(1, math.ceil((self.angle_max - self.angle_min) / self.angle_increment - 1e-9))

    @property
    def full_circle(self) -> bool:
        return self.num_beams * self.angle_increment >= 2.0 * math.pi - 1e-9


@njit(cache=True)
def _nearest_per_beam(
    points, z_min, z_max, r_min2, r_max2, angle_min, inc, n_beams, wrap, best2, idx
):  # pragma: no cover - numba
    has_z = points.shape[1] >= 3
    inv = 1.0 / inc
    for i in range(points.shape[0]):
        x = points[i, 0]
        y = points[i, 1]
        if has_z:
            z = points[i, 2]
            if not (z >= z_min and z <= z_max):
                continue
        r2 = x * x + y * y
        if not (r2 >= r_min2 and r2 <= r_max2):  # also drops NaN
            continue
        k = int(math.floor((math.atan2(y, x) - angle_min) * inv + 0.5))
        if wrap:
            k %= n_beams
        elif k < 0 or k >= n_beams:
            continue
        if r2 < best2[k]:
            best2[k] = r2
            idx[k] = i


def points_to_ranges(
    points: NDArray[np.floating],
    opt: VirtualScanOptions,
    keep: NDArray[np.bool_] | None = None,
) -> tuple[NDArray[np.float32], Index]:
    """Per-beam nearest planar range (float32) and the index of that point (-1: none).

    ``keep`` (N,) bool, when given, limits the scan to those points (e.g. the non-ground ones
    of :func:`surveyor.sensors.ground_removal.ground_mask`); indices stay those of ``points``.
    """
    p = np.asarray(points)
    if p.ndim != 2 or p.shape[1] < 2:
        raise ValueError(f"points must be (N, 2) or (N, 3+), got shape {p.shape}")
    if keep is not None:
        keep = np.asarray(keep, dtype=bool)
        if keep.shape != (p.shape[0],):
            raise ValueError(f"keep must be ({p.shape[0]},) bool, got shape {keep.shape}")
        p = np.where(keep[:, None], p, np.nan)  # dropped points read as NaN: never in a beam
    if p.dtype not in (np.float32, np.float64):
        p = p.astype(np.float64)
    n = opt.num_beams
    best2 = np.full(n, np.inf)
    idx = np.full(n, -1, dtype=np.int64)
    if p.shape[1] == 2 and not opt.z_min <= 0.0 <= opt.z_max:
        p = p[:0]  # 2D points lie at z = 0, outside this band
    _nearest_per_beam(
        p,
        float(opt.z_min),
        float(opt.z_max),
        float(opt.range_min) ** 2,
        float(opt.range_max) ** 2,
        float(opt.angle_min),
        float(opt.angle_increment),
        n,
        opt.full_circle,
        best2,
        idx,
    )
    ranges = np.sqrt(best2).astype(np.float32)
    if opt.empty_beam == "nan":
        ranges[idx < 0] = np.nan
    return ranges, idx


def cloud_to_scan(
    cloud: PointCloud,
    opt: VirtualScanOptions,
    frame_id: str | None = None,
    keep: NDArray[np.bool_] | None = None,
) -> LaserScan:
    """The virtual LaserScan of ``cloud`` in the cloud's own frame (named ``frame_id``), of the
    points ``keep`` selects (all when None)."""
    ranges, idx = points_to_ranges(cloud.points, opt, keep)
    inten = None
    if cloud.intensity is not None and len(cloud.intensity) == len(cloud.points):
        inten = np.full(len(ranges), np.nan, dtype=np.float32)
        hit = idx >= 0
        inten[hit] = np.asarray(cloud.intensity)[idx[hit]]
    return LaserScan(
        stamp=cloud.stamp,
        frame_id=frame_id or cloud.frame_id,
        angle_min=opt.angle_min,
        angle_increment=opt.angle_increment,
        ranges=ranges,
        range_min=opt.range_min,
        range_max=opt.range_max,
        intensities=inten,
    )
