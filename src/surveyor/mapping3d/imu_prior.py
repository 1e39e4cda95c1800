"""The rotation an IMU measured between two LiDAR scans: the gyro integrated over the interval,
turned into the LiDAR's frame — the rotation prior of the next registration (seed 000 feeds
Cartographer's 3D mode its IMU, or a virtual one when the log has none; without an IMU the
odometry predicts with constant velocity instead)."""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

from surveyor.core.messages import Imu

F64 = NDArray[np.float64]
MAX_SAMPLE_GAP = 0.1  # s: a longer silence of the gyro leaves that interval without a prior


def _exp(w: F64) -> F64:
    """Rotation matrix of the rotation vector ``w`` (rad)."""
    a = float(np.linalg.norm(w))
    k = np.array([[0.0, -w[2], w[1]], [w[2], 0.0, -w[0]], [-w[1], w[0], 0.0]])
    if a < 1e-12:
        return np.eye(3) + k
    k /= a
    return np.eye(3) + np.sin(a) * k + (1.0 - np.cos(a)) * (k @ k)


class ImuPrior:
    """Gyro samples in, the rotation increment between consecutive scan stamps out."""

    def __init__(self, lidar_from_imu: F64 | None = None) -> None:
        self.r_li = np.eye(3) if lidar_from_imu is None else np.asarray(lidar_from_imu, float)
        self._t: list[float] = []
        self._w: list[F64] = []
        self._last_scan: float | None = None

    def add(self, msg: Imu) -> None:
        if msg.virtual:  # gravity only: a virtual IMU measures no rotation
            return
        w = np.asarray(msg.angular_velocity, dtype=np.float64)
        if not np.isfinite(w).all() or (self._t and msg.stamp <= self._t[-1]):
            return
        self._t.append(float(msg.stamp))
        self._w.append(w)

    def rotation_since(self, stamp: float) -> F64 | None:
        """The LiDAR's rotation from the previous scan's stamp to ``stamp`` (None for the first
        scan, or when the gyro does not cover the interval)."""
        start, self._last_scan = self._last_scan, float(stamp)
        if start is None or not self._t:
            return None
        t = np.asarray(self._t)
        w = np.asarray(self._w)
        if t[0] > start + MAX_SAMPLE_GAP or t[-1] < stamp - MAX_SAMPLE_GAP:
            return None
        # samples held over their interval, clipped to [start, stamp]
        edges = np.clip(np.concatenate([t, [np.inf]]), start, stamp)
        dt = np.diff(edges)
        inner = (t[1:] > start) & (t[:-1] < stamp)
        if np.any(np.diff(t)[inner] > MAX_SAMPLE_GAP):
            return None
        first = max(int(np.searchsorted(t, start, side="right")) - 1, 0)
        r = np.eye(3)
        for k in range(first, len(t)):  # one sample per step: ~20 per scan, not per point
            if dt[k] > 0:
                r = r @ _exp(w[k] * dt[k])
        keep = max(int(np.searchsorted(t, stamp, side="right")) - 1, 0)
        del self._t[:keep], self._w[:keep]  # older samples are never needed again
        return self.r_li @ r @ self.r_li.T
