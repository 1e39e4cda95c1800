"""The odometry lag estimator recovers a known shift between odometry and scan stamps."""

from __future__ import annotations

import numpy as np
from hypothesis import given, settings
from hypothesis import strategies as st

from surveyor.mapping.odometry_lag import OdometryLagOptions, OdometryLagTracker, estimate_lag


def _heading(t: np.ndarray) -> np.ndarray:
    # A robot that keeps turning back and forth, as in an office run.
    return 0.8 * np.sin(0.7 * t) + 0.3 * np.sin(2.1 * t + 0.5)


@settings(max_examples=25, deadline=None)
@given(lag=st.floats(-0.4, 0.4), seed=st.integers(0, 1000))
def test_recovers_lag(lag: float, seed: int) -> None:
    rng = np.random.default_rng(seed)
    scan_t = np.cumsum(rng.uniform(0.15, 0.3, 400))
    matched = _heading(scan_t) + rng.normal(0, 0.002, len(scan_t))
    # Odometry stamped ``lag`` too early: its pose stamped s is the robot's pose at s + lag.
    odom_t = np.arange(scan_t[0] - 2, scan_t[-1] + 2, 0.1)
    odom_h = _heading(odom_t + lag)
    est = estimate_lag(scan_t, matched, odom_t, odom_h, 0.0, OdometryLagOptions())
    assert est is not None
    assert abs(est.lag - lag) <= 0.01
    if abs(lag) > 0.05:
        assert est.confidence > 0.5


def test_no_turning_no_estimate() -> None:
    t = np.arange(300) * 0.2
    est = estimate_lag(t, np.zeros_like(t), t, np.zeros_like(t), 0.0, OdometryLagOptions())
    assert est is None


def test_tracker_keeps_current_lag_when_no_better() -> None:
    opt = OdometryLagOptions(min_scans=50, every_scans=50)
    tr = OdometryLagTracker(opt)
    t = np.cumsum(np.full(200, 0.2))
    for s, h in zip(t, _heading(t), strict=True):
        tr.add(float(s), float(h))
    assert tr.due()
    odom_t = np.arange(-1, 45, 0.1)
    assert tr.update(odom_t, _heading(odom_t), 0.0) is None  # already right
    assert tr.latest is not None and abs(tr.latest.lag) <= 0.005
    assert tr.update(odom_t, _heading(odom_t + 0.2), 0.0) is not None
