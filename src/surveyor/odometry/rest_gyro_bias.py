"""The gyro bias about the up axis, streaming, from the samples whose true yaw rate is zero."""

from __future__ import annotations

import numpy as np

from surveyor.core.arrays import F64
from surveyor.odometry.fusion_config import ImuOptions


class _RecentRows:
    """The rows (stamp first) of the last ``span`` seconds, kept contiguous in one array.

    A view of them costs nothing; turning a deque of tuples into an array for each sample cost
    more than the statistics computed on it.
    """

    def __init__(self, width: int, span: float, capacity: int = 256) -> None:
        self.span = span
        self._a = np.empty((capacity, width))
        self._lo = 0
        self._hi = 0

    def push(self, row: tuple[float, ...]) -> None:
        a = self._a
        if self._hi == len(a):
            n = self._hi - self._lo
            if 2 * n > len(a):
                a = np.empty((2 * len(a), a.shape[1]))
            a[:n] = self._a[self._lo : self._hi]  # numpy copies overlapping slices safely
            self._a, self._lo, self._hi = a, 0, n
        a[self._hi] = row
        self._hi += 1
        oldest = row[0] - self.span
        while self._lo < self._hi and a[self._lo, 0] < oldest:
            self._lo += 1

    def rows(self) -> F64:
        return self._a[self._lo : self._hi]


class RestGyroBias:
    """Causal gyro bias (up axis): the running mean rate over samples whose true rate is zero.

    Those are the samples taken while the wheels stand still and, unless switched off, the
    middle sample of a quiet stretch: ``quiet_window`` s with gyro and accelerometer spread
    below ``quiet_gyro_std`` / ``quiet_accel_std`` while the wheels drive straight (their
    mean ``|ω_wheel| < quiet_max_wheel_yaw_rate`` over the window: single wheel readings are
    too noisy). A wheel yaw-rate *scale* error vanishes at ω = 0, and a quiet IMU rules out
    the turns a wheel bias could hide. Taking the middle sample (a half-window delay) keeps
    out the start of a turn the wheels report a sample late: the newest sample would often
    be one where the robot already turns, and bias the estimate. This is
    ``imu_mechanization.standstill_mask``'s test, streaming, plus the wheels' word.
    """

    def __init__(self, opts: ImuOptions) -> None:
        self.opts = opts
        self._sum = 0.0
        self.rest = 0
        self.quiet = 0
        self._win = _RecentRows(6, opts.quiet_window)  # (stamp, rate, ax, ay, az, wheel ω)

    @property
    def bias(self) -> float:
        n = self.rest + self.quiet
        return self._sum / n if n >= self.opts.rest_bias_min_samples else 0.0

    def _quiet_middle(self) -> float | None:
        """The middle sample's rate if the window is quiet and straight, else ``None``."""
        a = self._win.rows()
        o = self.opts
        if len(a) < 5 or a[-1, 0] - a[0, 0] < 0.9 * o.quiet_window:
            return None
        if abs(a[:, 5].mean()) >= o.quiet_max_wheel_yaw_rate:
            return None
        sd = a[:, 1:5].std(axis=0)
        quiet = sd[0] < o.quiet_gyro_std and bool(np.all(sd[1:] < o.quiet_accel_std))
        if quiet and abs(a[:, 1].mean()) < 0.05:
            return float(a[len(a) // 2, 1])
        return None

    def add(self, t: float, rate: float, accel: F64, at_rest: bool, wheel_w: float) -> None:
        ax, ay, az = (float(v) for v in accel)
        self._win.push((t, rate, ax, ay, az, wheel_w))
        if at_rest:
            self._sum += rate
            self.rest += 1
        elif self.opts.quiet_max_wheel_yaw_rate > 0:
            mid = self._quiet_middle()
            if mid is not None:
                self._sum += mid
                self.quiet += 1

    def as_dict(self) -> dict[str, float | int]:
        return {"rad_s": self.bias, "rest_samples": self.rest, "quiet_samples": self.quiet}
