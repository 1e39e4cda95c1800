"""IMU-aided dead reckoning of a whole run: the wheel distance along the IMU yaw (batch)."""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from surveyor.core.arrays import F64
from surveyor.core.errors import SurveyorError
from surveyor.core.messages import Imu
from surveyor.core.trajectory import Trajectory
from surveyor.odometry.planar_integration import integrate


@dataclass
class ImuRecord:
    """The IMU samples of a run (for the batch yaw of the IMU-aided trajectory)."""

    stamps: list[float] = field(default_factory=list)
    gyro: list[F64] = field(default_factory=list)
    accel: list[F64] = field(default_factory=list)
    orientation: list[F64] = field(default_factory=list)
    at_rest: list[bool] = field(default_factory=list)  # the wheels stood still

    def add(self, m: Imu, at_rest: bool) -> None:
        self.stamps.append(m.stamp)
        self.gyro.append(np.asarray(m.angular_velocity, dtype=np.float64))
        self.accel.append(np.asarray(m.linear_acceleration, dtype=np.float64))
        q = m.orientation
        self.orientation.append(np.zeros(4) if q is None else np.asarray(q, dtype=np.float64))
        self.at_rest.append(at_rest)

    def __len__(self) -> int:
        return len(self.stamps)


def gyro_bias_at_rest(imu: ImuRecord, min_samples: int = 10) -> tuple[F64, str]:
    """Gyro bias ``(3,)`` and how it was found: the mean rate while the wheels stood still,
    else :func:`estimate_gyro_bias`'s quiet-IMU windows, else zero."""
    from surveyor.odometry.imu_mechanization import estimate_gyro_bias

    g = np.asarray(imu.gyro)
    rest = np.asarray(imu.at_rest, dtype=bool)
    if rest.sum() >= min_samples:
        return g[rest].mean(axis=0), f"wheels at rest ({int(rest.sum())} samples)"
    try:
        return estimate_gyro_bias(imu.stamps, g, np.asarray(imu.accel)), "quiet IMU windows"
    except SurveyorError:
        return np.zeros(3), "none (no rest found)"


def imu_aided_trajectory(
    stamps: F64, ds: F64, pose0: F64, imu: ImuRecord, use_orientation: bool
) -> tuple[Trajectory, F64, str]:
    """Wheel distance along the IMU yaw, from ``pose0``; also the gyro bias used and its source.

    The yaw is :func:`yaw_from_imu` (tilt-corrected gyro integration, or the IMU's orientation
    when ``use_orientation``), bias-corrected, taken relative to its value at the first wheel
    stamp.
    """
    from surveyor.odometry.imu_mechanization import yaw_from_imu

    t_imu = np.asarray(imu.stamps, dtype=np.float64)
    order = np.argsort(t_imu, kind="stable")
    bias, how = gyro_bias_at_rest(imu)
    gyro = np.asarray(imu.gyro)[order]
    accel = np.asarray(imu.accel)[order]
    orient = np.asarray(imu.orientation)[order] if use_orientation else None
    yaw = np.unwrap(yaw_from_imu(t_imu[order], gyro, accel, orient, gyro_bias=bias))
    yaw_w = np.interp(stamps, t_imu[order], yaw)
    poses = integrate(pose0, ds[1:], np.diff(yaw_w), "rk2")
    return Trajectory.from_se2(stamps, poses), bias, how
