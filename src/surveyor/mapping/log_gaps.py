"""Gaps in a log: stretches where nothing was recorded while the robot drove on.

A scan ``gap_seconds`` after the last matched one comes after a gap when the prediction moved
more than ``gap_travel`` metres meanwhile (without odometry: when the robot's mean speed while
moving covers that in the silent time). A robot that stood still for long and then moved a
metre did not leave a gap. How far the robot went across a gap — what sizes the search after
it — is the predicted motion when odometry was recorded through the silence; where odometry was
silent too (it then draws a straight line between its ends), the longer of that and what the
mean speed covers in the silent time.
"""

from __future__ import annotations

import math

import numpy as np

from surveyor.core import se2
from surveyor.core.arrays import F64

MOVING_STEP_M = 0.01  # matched steps shorter than this are standing, not moving


class GapDetector:
    def __init__(self, gap_seconds: float, gap_travel: float) -> None:
        self.gap_seconds = gap_seconds
        self.gap_travel = gap_travel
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
        predicted_m = float(math.hypot(step[0], step[1]))
        speed = self._moved / self._moving_seconds if self._moving_seconds > 0 else 0.0
        covered = speed * (stamp - t0)
        if (covered if blind else predicted_m) <= self.gap_travel:
            return 0.0
        if blind or odometry_silence >= self.gap_seconds:
            return max(predicted_m, covered)
        return predicted_m
