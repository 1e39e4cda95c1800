"""A growing, time-sorted buffer of 2D odometry poses answering "where was odom at time t"."""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

from surveyor.core import se2


class OdometryBuffer:
    def __init__(self, capacity: int = 1024) -> None:
        self._t = np.empty(capacity)
        self._p = np.empty((capacity, 3))
        self._n = 0
        self.rejected = 0  # out-of-order samples that were dropped
        # Seconds added to every stamp on lookup: the odometry's latency relative to the scans,
        # once estimated (mapping.odometry_lag).
        self.time_offset = 0.0

    def __len__(self) -> int:
        return self._n

    def add(self, stamp: float, pose: NDArray[np.float64]) -> None:
        if self._n and stamp < self._t[self._n - 1]:
            self.rejected += 1  # the sensors layer reorders; a late sample here is noise
            return
        if self._n == len(self._t):
            self._t = np.concatenate([self._t, np.empty(len(self._t))])
            self._p = np.concatenate([self._p, np.empty_like(self._p)])
        self._t[self._n] = stamp
        self._p[self._n] = pose
        self._n += 1

    @property
    def last_time(self) -> float:
        return float(self._t[self._n - 1]) + self.time_offset if self._n else float("nan")

    def covers(self, t: float, tolerance: float = 0.0) -> bool:
        t = t - self.time_offset
        return self._n > 0 and self._t[0] - tolerance <= t <= self._t[self._n - 1] + tolerance

    def at(self, t: float) -> NDArray[np.float64]:
        """Interpolated odometry pose at t (clamped to the buffered span)."""
        return self.at_many(np.array([t]))[0]

    def at_many(self, t: NDArray[np.float64]) -> NDArray[np.float64]:
        if self._n == 0:
            raise ValueError("no odometry buffered")
        return se2.interpolate_trajectory(
            self._t[: self._n], self._p[: self._n], np.asarray(t) - self.time_offset
        )

    def longest_silence(self, t0: float, t1: float) -> float:
        """Seconds of the longest stretch between samples (or an end of the buffer) inside
        ``[t0, t1]`` (stamps as used, time offset applied): how much of it odometry missed."""
        t = self._t[: self._n]
        lo, hi = np.searchsorted(t, [t0 - self.time_offset, t1 - self.time_offset], side="right")
        inside = t[lo:hi] + self.time_offset
        edges = np.concatenate([[t0], inside[inside < t1], [t1]])
        return float(np.max(np.diff(edges)))

    def raw(self) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
        """Stamps (without the offset) and poses buffered so far (views)."""
        return self._t[: self._n], self._p[: self._n]
