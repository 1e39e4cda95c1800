"""Ground removal for 3D clouds: one entry point over the methods.

* ``don`` — difference of normals (seed 002 §3.4; :mod:`surveyor.sensors.ground_don`);
* ``grid`` — local plane fits in polar bins, the baseline (:mod:`surveyor.sensors.ground_grid`);
* ``patchwork`` — Patchwork++ through the optional ``pypatchworkpp``, for comparison
  (:mod:`surveyor.sensors.ground_patchwork`).

Clouds are in the sensor frame with z up (roughly: the cloud is levelled on the ground near
the sensor). Masks are (N,) bool, True for ground; NaN/inf points are never ground.
"""

from __future__ import annotations

from typing import Literal

import numpy as np
from numpy.typing import NDArray
from pydantic import BaseModel, ConfigDict, Field

from surveyor.core.messages import PointCloud
from surveyor.sensors.ground_don import DonGroundOptions, don_ground
from surveyor.sensors.ground_grid import GridGroundOptions, grid_ground
from surveyor.sensors.ground_patchwork import PatchworkOptions, patchwork_ground

Mask = NDArray[np.bool_]
Method = Literal["don", "grid", "patchwork"]


class GroundRemovalOptions(BaseModel):
    model_config = ConfigDict(extra="forbid")
    method: Method = Field("don", description="don, grid (baseline) or patchwork (optional).")
    sensor_height: float | None = Field(
        None, gt=0.0, description="Sensor height above the ground (m); when set, it replaces "
        "the chosen method's own sensor_height (the one number a user usually knows)."
    )  # fmt: skip
    don: DonGroundOptions = Field(default_factory=DonGroundOptions, description="For don.")
    grid: GridGroundOptions = Field(default_factory=GridGroundOptions, description="For grid.")
    patchwork: PatchworkOptions = Field(
        default_factory=PatchworkOptions, description="For patchwork."
    )  # fmt: skip


def ground_mask(
    points: NDArray[np.floating],
    opt: GroundRemovalOptions | None = None,
    intensity: NDArray[np.floating] | None = None,
) -> Mask:
    """(N,) True for the ground points of ``points`` (N, 3) by ``opt.method``."""
    opt = opt or GroundRemovalOptions()
    h = {} if opt.sensor_height is None else {"sensor_height": opt.sensor_height}
    if opt.method == "don":
        return don_ground(points, opt.don.model_copy(update=h))
    if opt.method == "grid":
        return grid_ground(points, opt.grid.model_copy(update=h))
    return patchwork_ground(points, intensity, opt.patchwork.model_copy(update=h))


def split_ground(
    cloud: PointCloud, opt: GroundRemovalOptions | None = None
) -> tuple[PointCloud, PointCloud]:
    """(ground, obstacles) clouds of ``cloud``; per-point channels follow their points and NaN
    points go to neither."""
    pts = np.asarray(cloud.points)
    ground = ground_mask(pts, opt, cloud.intensity)
    finite = np.isfinite(pts[:, :3]).all(axis=1) if len(pts) else np.zeros(0, dtype=bool)
    return _subset(cloud, ground), _subset(cloud, finite & ~ground)


def _subset(cloud: PointCloud, keep: Mask) -> PointCloud:
    def take(a: NDArray | None) -> NDArray | None:
        return None if a is None or len(a) != len(keep) else np.asarray(a)[keep]

    return PointCloud(
        stamp=cloud.stamp,
        frame_id=cloud.frame_id,
        points=np.asarray(cloud.points)[keep],
        intensity=take(cloud.intensity),
        ring=take(cloud.ring),
        times=take(cloud.times),
    )
