"""Sensor message types shared by every layer: plain dataclasses holding numpy arrays.

Stamps are float64 seconds. Frames follow REP 105 names (``base_link``, ``odom``, ``laser``...).
"""

from __future__ import annotations

from dataclasses import dataclass, field
from enum import StrEnum

import numpy as np
from numpy.typing import NDArray

F32 = NDArray[np.float32]
F64 = NDArray[np.float64]


class EchoMode(StrEnum):
    FIRST = "first"
    LAST = "last"
    STRONGEST = "strongest"


@dataclass(slots=True)
class LaserScan:
    stamp: float
    frame_id: str
    angle_min: float
    angle_increment: float
    ranges: F32
    range_min: float = 0.0
    range_max: float = float("inf")
    intensities: F32 | None = None
    time_increment: float = 0.0
    scan_time: float = 0.0

    @property
    def angles(self) -> F64:
        return self.angle_min + self.angle_increment * np.arange(len(self.ranges))

    def valid_mask(self) -> NDArray[np.bool_]:
        r = self.ranges
        return np.isfinite(r) & (r >= self.range_min) & (r < self.range_max)

    def to_points(self, include_max_range: bool = False) -> F64:
        """Cartesian ``(N, 2)`` points of the valid returns, in the scan's frame."""
        mask = self.valid_mask()
        if include_max_range:
            mask = np.isfinite(self.ranges) & (self.ranges >= self.range_min)
        a = self.angles[mask]
        r = self.ranges[mask].astype(np.float64)
        return np.stack([r * np.cos(a), r * np.sin(a)], axis=1)


def select_echo(
    echo_ranges: list[F32], echo_intensities: list[F32] | None, mode: EchoMode
) -> tuple[F32, F32 | None]:
    """Pick one echo per beam from a multi-echo scan (lists of per-beam echo arrays).

    Beams without echoes become NaN so that later filters drop them.
    """
    n = len(echo_ranges)
    ranges = np.full(n, np.nan, dtype=np.float32)
    inten = np.full(n, np.nan, dtype=np.float32) if echo_intensities is not None else None
    for i, echoes in enumerate(echo_ranges):  # multi-echo scans are small (<= a few k beams)
        if len(echoes) == 0:
            continue
        e = np.asarray(echoes, dtype=np.float32)
        ok = np.isfinite(e)
        if not ok.any():
            continue
        idx = np.flatnonzero(ok)
        if mode is EchoMode.FIRST:
            k = idx[0]
        elif mode is EchoMode.LAST:
            k = idx[-1]
        else:
            if echo_intensities is not None and len(echo_intensities[i]) == len(e):
                k = idx[int(np.argmax(np.asarray(echo_intensities[i])[idx]))]
            else:
                k = idx[0]
        ranges[i] = e[k]
        if inten is not None and echo_intensities is not None and len(echo_intensities[i]) > k:
            inten[i] = echo_intensities[i][k]
    return ranges, inten


@dataclass(slots=True)
class PointCloud:
    stamp: float
    frame_id: str
    points: F32  # (N, 3)
    intensity: F32 | None = None
    ring: NDArray[np.uint16] | None = None
    times: F64 | None = None  # per-point offset (s) from ``stamp``


@dataclass(slots=True)
class Imu:
    stamp: float
    frame_id: str
    angular_velocity: F64  # (3,) rad/s
    linear_acceleration: F64  # (3,) m/s^2, includes gravity
    orientation: F64 | None = None  # (4,) x y z w, None when the sensor gives none


@dataclass(slots=True)
class Odometry:
    stamp: float
    frame_id: str
    child_frame_id: str
    position: F64  # (3,)
    orientation: F64  # (4,) x y z w
    linear_velocity: F64 = field(default_factory=lambda: np.zeros(3))
    angular_velocity: F64 = field(default_factory=lambda: np.zeros(3))

    @property
    def pose2d(self) -> F64:
        x, y, z, w = self.orientation
        yaw = np.arctan2(2 * (w * z + x * y), 1 - 2 * (y * y + z * z))
        return np.array([self.position[0], self.position[1], yaw])


@dataclass(slots=True)
class Twist:
    stamp: float
    frame_id: str
    linear: F64  # (3,)
    angular: F64  # (3,)


@dataclass(slots=True)
class WheelState:
    """Wheel measurements: speed + steering (Ackermann) or encoder ticks (differential drive)."""

    stamp: float
    frame_id: str = "base_link"
    speed: float | None = None  # m/s
    steering: float | None = None  # rad
    left_ticks: int | None = None
    right_ticks: int | None = None


@dataclass(slots=True)
class NavSatFix:
    stamp: float
    frame_id: str
    latitude: float
    longitude: float
    altitude: float
    status: int = 0  # sensor_msgs/NavSatStatus: -1 no fix, 0 fix, 1 SBAS, 2 GBAS
    covariance: F64 | None = None  # (3, 3) ENU m^2


@dataclass(slots=True)
class TransformStamped:
    stamp: float
    parent: str
    child: str
    translation: F64  # (3,)
    rotation: F64  # (4,) x y z w
    static: bool = False


@dataclass(slots=True)
class PoseStamped:
    stamp: float
    frame_id: str
    position: F64
    orientation: F64


Message = (
    LaserScan
    | PointCloud
    | Imu
    | Odometry
    | Twist
    | WheelState
    | NavSatFix
    | TransformStamped
    | PoseStamped
)
