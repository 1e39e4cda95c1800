"""The BARN benchmark's score of one run (Perille et al. 2020; the BARN Challenge's protocol).

A run from the start to the goal through the world's obstacle field scores
``success · t_opt / clip(t, 2·t_opt, 8·t_opt)``: ``t`` the time taken, ``t_opt = L / v_max`` the
time the reference path (start → the world's path cells → goal, length ``L``) takes at the
robot's top speed. A run at twice the optimal time or faster scores 0.5, slower ones less, down
to 1/8 at eight times; a collision or a timeout scores 0.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from surveyor.core.arrays import F64

# The Jackal's top speed in the challenge's t_opt (m/s).
BARN_TOP_SPEED = 2.0


def reference_length(start: F64, path: F64, goal: F64) -> float:
    """Length (m) of start → path points (N, 2) → goal."""
    pts = np.vstack([np.asarray(start, float)[:2], np.asarray(path, float)[:, :2], goal[:2]])
    return float(np.linalg.norm(np.diff(pts, axis=0), axis=1).sum())


def optimal_time(length: float, top_speed: float = BARN_TOP_SPEED) -> float:
    return length / top_speed


def run_score(succeeded: bool, seconds: float, t_opt: float) -> float:
    """The score of one run; 0 unless it succeeded."""
    if not succeeded or t_opt <= 0:
        return 0.0
    return float(t_opt / np.clip(seconds, 2.0 * t_opt, 8.0 * t_opt))


@dataclass(frozen=True, slots=True)
class BarnSummary:
    mean_score: float
    success_rate: float
    collision_rate: float
    timeout_rate: float


def summarise(statuses: list[str], scores: list[float]) -> BarnSummary:
    """Rates over worlds from their statuses (succeeded / collided / timeout / other)."""
    n = max(len(statuses), 1)
    return BarnSummary(
        mean_score=float(np.mean(scores)) if scores else 0.0,
        success_rate=statuses.count("succeeded") / n,
        collision_rate=statuses.count("collided") / n,
        timeout_rate=statuses.count("timeout") / n,
    )
