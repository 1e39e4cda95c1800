"""Gaps in a log: stretches where nothing was recorded while the robot drove on.

A scan ``gap_seconds`` after the last matched one, with the prediction moved more than
``gap_distance`` or turned more than ``gap_angle`` (or no odometry to tell), comes after a gap.
How far the robot went across it: the predicted motion when odometry was recorded through the
gap; where odometry is missing too (it then draws a straight line between its ends), the
longer of that and what the robot's mean speed while moving covers in the silent time.
"""

from __future__ import annotations

import math

import numpy as np

from surveyor.core import se2
from surveyor.core.arrays import F64

MOVING_STEP_M = 0.01  # matched steps shorter than this are standing, not moving


class GapDetector:
    def __init__(
        self,
        gap_seconds: float,
        gap_distance: float,
        gap_angle: float,
        recorded_gap_distance: float = 5.0,
    ) -> None:
        self.gap_seconds = gap_seconds
        # With odometry recorded through the silence, only a longer predicted motion than
        # this (m) is a gap: shorter, odometry bridges it as it does any step.
        self.recorded_gap_distance = recorded_gap_distance
        self.gap_distance = gap_distance
        self.gap_angle = gap_angle
        self._last: tuple[float, F64] | None = None
        self._moved = 0.0  # m of matched motion between scans while moving, and its seconds
        self._moving_seconds = 0.0

    def add_pose(self, stamp: float, pose: F64) -> None:
        """A matched pose, in stamp order."""
        if self._last is not None:
            t0, p0 = self._last
            step = float(np.hypot(*se2.between(p0, pose)[:2]))
            if step > MOVING_STEP_M and stamp - t0 < self.gap_seconds:
                self._moved += step
                self._moving_seconds += stamp - t0
        self._last = (stamp, np.asarray(pose, dtype=np.float64).copy())

    def travel_across(
        self, stamp: float, predicted: F64, blind: bool, odometry_silence: float = 0.0
    ) -> float:
        """Metres travelled across a gap before the scan at ``stamp``; 0 when there is none.
        ``odometry_silence``: the longest stretch of the gap odometry did not record (s)."""
        if self._last is None or stamp - self._last[0] < self.gap_seconds:
            return 0.0
        t0, last = self._last
        step = se2.between(last, predicted)
        dist = float(math.hypot(step[0], step[1]))
        if not blind and dist <= self.gap_distance and abs(step[2]) <= self.gap_angle:
            return 0.0
        if not blind and odometry_silence < self.gap_seconds:  # odometry saw the whole way
            return dist if dist > self.recorded_gap_distance else 0.0
        speed = self._moved / self._moving_seconds if self._moving_seconds > 0 else 0.0
        return max(dist, speed * (stamp - t0), 1e-3)
