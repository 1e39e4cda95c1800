"""The adaptive correspondence threshold: how far the registration has had to move the pose
away from the constant-velocity prediction so far.

The deviation of one frame is its translation plus the largest displacement its rotation
causes at ``max_range`` (``2 r sin(θ/2)``); deviations under ``min_motion`` are left out (as
KISS-ICP), so smooth driving and standing still do not shrink the threshold below the noise.
The threshold σ is the root mean square of the deviations kept, or ``initial_threshold``
before the first is kept.
"""

from __future__ import annotations

import math

import numpy as np


class AdaptiveThreshold:
    """σ from the model deviations seen so far (``update``), ``value`` to read it."""

    def __init__(self, initial_threshold: float, min_motion: float, max_range: float) -> None:
        self.initial_threshold = float(initial_threshold)
        self.min_motion = float(min_motion)
        self.max_range = float(max_range)
        self._sum_sq = 0.0
        self._count = 0

    @property
    def value(self) -> float:
        if self._count == 0:
            return self.initial_threshold
        return math.sqrt(self._sum_sq / self._count)

    def deviation(self, prediction: np.ndarray, estimate: np.ndarray) -> float:
        """Translation of ``prediction⁻¹ estimate`` plus its rotation's reach at max range (m)."""
        delta = np.linalg.solve(prediction, estimate)
        c = min(1.0, max(-1.0, 0.5 * (np.trace(delta[:3, :3]) - 1.0)))
        theta = math.acos(c)
        return float(np.linalg.norm(delta[:3, 3]) + 2.0 * self.max_range * math.sin(theta / 2))

    def update(self, prediction: np.ndarray, estimate: np.ndarray, motion: float) -> None:
        """Record one frame: its deviation counts when it exceeds ``min_motion``; ``motion`` (the
        frame's own translation plus rotation reach) is not used by this rule."""
        dev = self.deviation(prediction, estimate)
        if dev > self.min_motion:
            self._sum_sq += dev * dev
            self._count += 1
