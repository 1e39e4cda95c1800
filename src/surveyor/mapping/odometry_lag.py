"""Estimates how far the odometry stamps lag the scan stamps, from the scans themselves.

Logs often stamp odometry and scans on different latencies: the odometry pose stamped t is
then the robot's pose some time before the scan stamped t. Interpolating odometry at scan
stamps then mispredicts every turn, by the heading turned in that time. Scan matching measures
the heading change between scans independently of odometry, so the lag is the shift that makes
odometry's heading increments agree best with the matched ones: a 1-D search over candidate
lags, re-run as the log goes on.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from pydantic import BaseModel, ConfigDict, Field

from surveyor.core.arrays import F64


class OdometryLagOptions(BaseModel):
    model_config = ConfigDict(extra="forbid")
    max_lag: float = Field(0.5, ge=0.0)  # s, searched both ways
    step: float = Field(0.005, gt=0.0)
    # Needs this much turning (rad, summed over the window) before the lag is observable.
    min_turning: float = Field(3.0, gt=0.0)
    min_scans: int = Field(100, ge=10)
    window_scans: int = Field(1000, ge=10)
    every_scans: int = Field(250, ge=1)
    # The new lag is adopted only when it explains the matched motion this much better than
    # the lag in use (relative cost reduction), so noise does not make it wander.
    min_improvement: float = Field(0.1, ge=0.0, lt=1.0)
    # Increments disagreeing by more than this (rad) are matching or odometry failures, not lag.
    outlier: float = Field(0.05, gt=0.0)


@dataclass(frozen=True, slots=True)
class OdometryLagEstimate:
    lag: float  # s to add to the odometry stamps
    cost: float  # robust mean squared heading-increment disagreement at that lag (rad²)
    cost_at_current: float
    confidence: float  # 1 - cost / cost_at_current, clipped to [0, 1]


def lag_cost(
    scan_t: F64, scan_heading: F64, odom_t: F64, odom_heading: F64, lags: F64, outlier: float
) -> F64:
    """Robust cost of each candidate lag: odometry shifted by ``lag`` (its stamps + lag)."""
    unwrapped = np.unwrap(odom_heading)
    matched = np.diff(np.unwrap(scan_heading))
    q = scan_t[None, :] - lags[:, None]
    h = np.interp(q.ravel(), odom_t, unwrapped).reshape(q.shape)
    d = np.diff(h, axis=1) - matched[None, :]
    return np.mean(np.minimum(d * d, outlier * outlier), axis=1)


def estimate_lag(
    scan_t: F64,
    scan_heading: F64,
    odom_t: F64,
    odom_heading: F64,
    current: float,
    options: OdometryLagOptions,
) -> OdometryLagEstimate | None:
    """The best lag over the window, or None when the window turns too little to tell."""
    if len(scan_t) < options.min_scans or len(odom_t) < 2:
        return None
    if np.abs(np.diff(np.unwrap(scan_heading))).sum() < options.min_turning:
        return None
    n = int(round(options.max_lag / options.step))
    lags = np.arange(-n, n + 1) * options.step
    lags = np.append(lags, current)
    cost = lag_cost(scan_t, scan_heading, odom_t, odom_heading, lags, options.outlier)
    best = int(np.argmin(cost[:-1]))
    c_best, c_now = float(cost[best]), float(cost[-1])
    conf = 0.0 if c_now <= 0 else float(np.clip(1.0 - c_best / c_now, 0.0, 1.0))
    return OdometryLagEstimate(float(lags[best]), c_best, c_now, conf)


class OdometryLagTracker:
    """Collects matched scan headings and says when the odometry lag should change."""

    def __init__(self, options: OdometryLagOptions) -> None:
        self.options = options
        self._t: list[float] = []
        self._h: list[float] = []
        self._since = 0
        self.latest: OdometryLagEstimate | None = None
        self.adopted: OdometryLagEstimate | None = None  # the estimate behind the lag in use

    def add(self, stamp: float, heading: float) -> None:
        self._t.append(stamp)
        self._h.append(heading)
        self._since += 1

    def due(self) -> bool:
        o = self.options
        if len(self._t) < o.min_scans:
            return False
        # Early on every min_scans, to correct the first stretch quickly; then every every_scans.
        period = o.min_scans if self.latest is None else o.every_scans
        return self._since >= period

    def update(self, odom_t: F64, odom_heading: F64, current: float) -> float | None:
        """A new lag to use, or None to keep ``current``."""
        self._since = 0
        w = self.options.window_scans
        t = np.asarray(self._t[-w:])
        h = np.asarray(self._h[-w:])
        est = estimate_lag(t, h, odom_t, odom_heading, current, self.options)
        if est is None:
            return None
        self.latest = est
        if est.lag != current and est.confidence >= self.options.min_improvement:
            self.adopted = est
            return est.lag
        return None
