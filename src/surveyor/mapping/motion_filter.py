"""Drops scans that moved too little since the last accepted one (Cartographer's motion filter)."""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray
from pydantic import BaseModel, ConfigDict

from surveyor.core import se2


class MotionFilterOptions(BaseModel):
    model_config = ConfigDict(extra="forbid")
    max_time_seconds: float = 5.0
    max_distance_meters: float = 0.2
    max_angle_radians: float = float(np.radians(1.0))


class MotionFilter:
    def __init__(self, options: MotionFilterOptions) -> None:
        self.options = options
        self._last: tuple[float, NDArray[np.float64]] | None = None
        self.accepted = 0
        self.dropped = 0

    def is_similar(self, t: float, pose: NDArray[np.float64]) -> bool:
        """True (drop) when time, distance and angle are all below their thresholds."""
        o = self.options
        if self._last is not None:
            t0, p0 = self._last
            d = se2.between(p0, pose)
            if (
                t - t0 <= o.max_time_seconds
                and np.hypot(d[0], d[1]) <= o.max_distance_meters
                and abs(d[2]) <= o.max_angle_radians
            ):
                self.dropped += 1
                return True
        self._last = (t, np.asarray(pose, dtype=np.float64).copy())
        self.accepted += 1
        return False
