"""The gyro's heading change between two scans: the rotation of local SLAM's prediction when a
log has an IMU but no odometry (Cartographer's PoseExtrapolator with IMU data and no odometry:
rotation from the integrated gyro, translation from the pose velocity of the last scans).

Each IMU message gives one yaw rate: the gyro (in the tracking frame through the IMU's mount)
projected on "up", the mean accelerometer direction of the first ``gravity_samples`` messages
(an accelerometer at rest reads +g up). The rates are integrated (trapezoid) into a cumulative
yaw; the heading change between two stamps is the difference of the cumulative yaw interpolated
at them, less the gyro bias times the interval.

Without wheels there is no "standing still" to read the bias at; the scan matches tell it
instead: over each stretch of about ``bias_window`` s of matched scans, the gyro's heading
change minus the matched one, per second, is one bias sample, and the bias is the median of
the last ``bias_samples`` of them (a median, so that a failed match does not move it).
No I/O here.
"""

from __future__ import annotations

import math
from bisect import bisect_left
from collections import deque

import numpy as np

from surveyor.core.arrays import F64
from surveyor.core.messages import Imu

_KEEP = 4096  # samples of history kept (≈ 40 s at 100 Hz); scans ask about the last second


class GyroYaw:
    """Streams IMU messages (stamp order); answers the heading change between two stamps.

    ``mount``: the IMU's rotation in the tracking frame (3x3, IMU vectors → tracking frame).
    Virtual IMU messages (gravity only, no measured rate) and non-finite ones are skipped.
    """

    def __init__(
        self,
        mount: F64 | None = None,
        gravity_samples: int = 30,
        bias_window: float = 1.0,
        bias_samples: int = 300,
    ) -> None:
        self.mount = np.eye(3) if mount is None else np.asarray(mount, dtype=np.float64)
        self.gravity_samples = gravity_samples  # messages averaged for "up"
        self.bias_window = bias_window  # s of matched scans per bias sample
        self.bias = 0.0  # rad/s, the median of the bias samples (0 before the first)
        self._bias_samples: deque[float] = deque(maxlen=bias_samples)
        self.messages = 0
        self.skipped = 0
        self._window: tuple[float, float] | None = None  # (stamp, heading) the stretch began
        self._gravity_sum = np.zeros(3)
        self._gravity_n = 0
        self._t: list[float] = []
        self._yaw: list[float] = []  # cumulative integral of the raw (biased) yaw rate
        self._last_rate = 0.0

    @property
    def up(self) -> F64:
        """Unit "up" in the tracking frame (its z axis before any accelerometer reading)."""
        n = float(np.linalg.norm(self._gravity_sum))
        return self._gravity_sum / n if n > 0 else np.array([0.0, 0.0, 1.0])

    def add(self, msg: Imu) -> None:
        g = np.asarray(msg.angular_velocity, dtype=np.float64)
        a = np.asarray(msg.linear_acceleration, dtype=np.float64)
        t = float(msg.stamp)
        finite = math.isfinite(t) and bool(np.all(np.isfinite(g)) and np.all(np.isfinite(a)))
        if msg.virtual or not finite or (self._t and t <= self._t[-1]):
            self.skipped += 1
            return
        self.messages += 1
        acc = self.mount @ a
        if self._gravity_n < self.gravity_samples:
            self._gravity_sum += acc
            self._gravity_n += 1
        rate = float(self.up @ (self.mount @ g))
        if self._t:
            dt = t - self._t[-1]
            self._yaw.append(self._yaw[-1] + 0.5 * (rate + self._last_rate) * dt)
        else:
            self._yaw.append(0.0)
        self._t.append(t)
        self._last_rate = rate
        if len(self._t) > 2 * _KEEP:
            del self._t[:_KEEP], self._yaw[:_KEEP]

    def add_matched_heading(self, t: float, heading: float) -> None:
        """A scan's matched heading (local SLAM frame): closes a bias sample every
        ``bias_window`` s of matches."""
        w = self._window
        if w is None or not self.covers(w[0], t):
            self._window = (t, heading)
            return
        if t - w[0] < self.bias_window:
            return
        gyro = self._yaw_at(t) - self._yaw_at(w[0])
        matched = heading - w[1]
        # the gyro's turn decides the revolution of the matched one (wrapped to ±π)
        matched = gyro + math.remainder(matched - gyro, 2 * math.pi)
        self._bias_samples.append((gyro - matched) / (t - w[0]))
        self.bias = float(np.median(self._bias_samples))
        self._window = (t, heading)

    def covers(self, t0: float, t1: float, tolerance: float = 0.05) -> bool:
        """Whether the samples span ``[t0, t1]`` (within ``tolerance`` s at either end)."""
        return bool(self._t) and self._t[0] <= t0 + tolerance and self._t[-1] >= t1 - tolerance

    def _yaw_at(self, t: float) -> float:
        ts, ys = self._t, self._yaw
        i = bisect_left(ts, t)
        if i == 0:
            return ys[0]
        if i == len(ts):  # held beyond the last sample at its rate
            return ys[-1] + self._last_rate * (t - ts[-1])
        w = (t - ts[i - 1]) / (ts[i] - ts[i - 1])
        return (1.0 - w) * ys[i - 1] + w * ys[i]

    def yaw_between(self, t0: float, t1: float) -> float | None:
        """The bias-corrected heading change (rad) from ``t0`` to ``t1``; None when the IMU does
        not cover the interval."""
        if not self.covers(t0, t1):
            return None
        return self._yaw_at(t1) - self._yaw_at(t0) - self.bias * (t1 - t0)

    def stats(self) -> dict[str, object]:
        return {
            "imu_messages": self.messages,
            "imu_skipped": self.skipped,
            "gyro_bias_rad_s": self.bias,
            "gyro_bias_samples": len(self._bias_samples),
        }
