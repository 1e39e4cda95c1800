"""Real-time correlative scan matcher: exhaustive search of a small window around a prior pose.

Every candidate (angle, x offset, y offset) of the window is scored by the mean grid
probability at the scan's cells, times ``exp(-(w_t·|Δt| + w_r·|Δθ|)²)`` so that, of equally
good fits, the one nearest the prior wins (Cartographer's ``RealTimeCorrelativeScanMatcher2D``).
It is the robust first stage before the least-squares refinement when the motion prior is poor.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from numba import njit
from pydantic import BaseModel, ConfigDict, Field

from surveyor.core.arrays import F64
from surveyor.mapping.probability_grid import MIN_PROBABILITY, VALUE_TO_PROBABILITY, ProbabilityGrid
from surveyor.mapping.scan_matching.discrete_scans import discretise_scans, make_search_window


class RealTimeCorrelativeOptions(BaseModel):
    """Cartographer's ``real_time_correlative_scan_matcher`` defaults."""

    model_config = ConfigDict(extra="forbid")

    linear_search_window: float = Field(0.1, ge=0.0)
    angular_search_window: float = Field(math.radians(20.0), ge=0.0, le=math.pi)
    translation_delta_cost_weight: float = Field(1e-1, ge=0.0)
    rotation_delta_cost_weight: float = Field(1e-1, ge=0.0)


@dataclass(frozen=True, slots=True)
class CorrelativeResult:
    pose: F64  # (3,) best pose in the grid frame
    score: float  # penalised mean probability of the best candidate
    num_candidates: int
    # The best candidate at the initial pose's heading (its translation searched as for the
    # rest) and its score: how much the best heading beats it says whether the scan, rather
    # than noise, asks for a turn.
    unturned_pose: F64 | None = None
    unturned_score: float = math.nan
    # The turn (rad, from the initial heading) of the best candidate by mean probability alone,
    # without the penalties: what the scan says of the heading whatever the prior is.
    raw_turn: float = math.nan


class RealTimeCorrelativeMatcher:
    def __init__(self, options: RealTimeCorrelativeOptions | None = None) -> None:
        self.options = options or RealTimeCorrelativeOptions()

    def match(self, grid: ProbabilityGrid, points: F64, initial_pose: F64) -> CorrelativeResult:
        """Best pose for ``(N, 2)`` scan ``points`` (tracking frame) near ``initial_pose``."""
        o = self.options
        p0 = np.asarray(initial_pose, dtype=np.float64)
        pts = np.asarray(points, dtype=np.float64)[:, :2]
        if len(pts) == 0:
            return CorrelativeResult(p0.copy(), 0.0, 0, p0.copy(), 0.0)
        window = make_search_window(
            pts, grid.resolution, o.linear_search_window, o.angular_search_window
        )
        scans = discretise_scans(pts, p0, window.angles, grid.origin, grid.resolution)
        n_lin = int(window.bounds[0, 1])
        a, dx, dy, score, a0, dx0, dy0, score0, raw_a = _search(
            grid.values,
            VALUE_TO_PROBABILITY,
            scans,
            window.angles,
            n_lin,
            grid.resolution,
            o.translation_delta_cost_weight,
            o.rotation_delta_cost_weight,
        )
        pose = np.array(
            [
                p0[0] + dx * grid.resolution,
                p0[1] + dy * grid.resolution,
                math.remainder(p0[2] + window.angles[a], 2 * math.pi),
            ]
        )
        unturned = np.array(
            [
                p0[0] + dx0 * grid.resolution,
                p0[1] + dy0 * grid.resolution,
                math.remainder(p0[2] + window.angles[a0], 2 * math.pi),
            ]
        )
        raw_turn = float(window.angles[raw_a])
        return CorrelativeResult(
            pose, float(score), window.num_candidates, unturned, float(score0), raw_turn
        )


@njit(cache=True)
def _search(values, table, scans, angles, n_lin, res, w_t, w_r):  # pragma: no cover - numba
    ny, nx = values.shape
    n_ang, n = scans.shape[0], scans.shape[1]
    side = 2 * n_lin + 1
    # Per angle, every point adds its (2n+1)² neighbourhood into one accumulator per offset:
    # the reads stay inside a few cache lines around each point.
    acc = np.empty((side, side), dtype=np.float64)
    best = -1.0
    best_a, best_dx, best_dy = 0, 0, 0
    # The angle nearest zero offset: the initial heading.
    a0 = 0
    for a in range(n_ang):
        if abs(angles[a]) < abs(angles[a0]):
            a0 = a
    best0 = -1.0
    best0_dx, best0_dy = 0, 0
    best_raw = -1.0  # the best mean probability without the penalty, and its angle
    raw_a = a0
    inv_n = 1.0 / n
    for a in range(n_ang):
        acc[:, :] = 0.0
        for i in range(n):
            x0 = scans[a, i, 0] - n_lin
            y0 = scans[a, i, 1] - n_lin
            if x0 >= 0 and y0 >= 0 and x0 + side <= nx and y0 + side <= ny:
                for j in range(side):
                    for k in range(side):
                        acc[j, k] += table[values[y0 + j, x0 + k]]
            else:
                for j in range(side):
                    cy = y0 + j
                    for k in range(side):
                        cx = x0 + k
                        if 0 <= cx < nx and 0 <= cy < ny:
                            acc[j, k] += table[values[cy, cx]]
                        else:
                            acc[j, k] += MIN_PROBABILITY
        rot_cost = abs(angles[a]) * w_r
        for j in range(side):
            for k in range(side):
                dx = k - n_lin
                dy = j - n_lin
                cost = math.hypot(dx * res, dy * res) * w_t + rot_cost
                raw = acc[j, k] * inv_n
                if raw > best_raw:
                    best_raw = raw
                    raw_a = a
                score = raw * math.exp(-cost * cost)
                if score > best:
                    best = score
                    best_a, best_dx, best_dy = a, dx, dy
                if a == a0 and score > best0:
                    best0 = score
                    best0_dx, best0_dy = dx, dy
    return best_a, best_dx, best_dy, best, a0, best0_dx, best0_dy, best0, raw_a
