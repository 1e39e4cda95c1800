"""Scans no odometry covers are matched with a wider, weaker profile (intel's odometry gaps)."""

from __future__ import annotations

import math

import numpy as np

from surveyor.core import se2
from surveyor.mapping.local_trajectory_builder import (
    LocalSlamOptions,
    LocalTrajectoryBuilder,
    WithoutOdometryOptions,
)
from surveyor.odometry.odometry_buffer import OdometryBuffer
from surveyor.odometry.pose_extrapolator import PoseExtrapolator
from surveyor.sensors.scan_points import RangeData
from tests.room_scans import room_segments, scan_points


def _zigzag_turn() -> np.ndarray:
    """Turning in place with scans out of capture order (delivery-time stamps): the heading
    steps alternate +19° / -13°, so repeating the last step misses by 32°."""
    steps = np.radians([0.0, 5.0, 19.0, -13.0, 19.0, -13.0, 19.0, -13.0, 19.0, -13.0, 19.0, -13.0])
    heading = np.cumsum(steps)
    return np.stack([np.full_like(heading, 3.7), np.full_like(heading, 2.6), heading], axis=1)


def _run(options: LocalSlamOptions, truth: np.ndarray, odom: OdometryBuffer | None) -> np.ndarray:
    segs = room_segments(0.025)
    b = LocalTrajectoryBuilder(options, PoseExtrapolator(odom))
    start = truth[0]
    errors = []
    for k, p in enumerate(truth):
        # Scans in the tracking frame; the local frame starts at the first pose.
        pts = scan_points(p, segs)
        res = b.add_range_data(RangeData(0.1 * k, np.zeros(2), pts, np.zeros((0, 2))))
        est = se2.compose(start, res.local_pose)
        errors.append(abs(math.remainder(est[2] - p[2], 2 * math.pi)))
    return np.degrees(errors)


def test_blind_profile_tracks_a_zigzag_turn_the_default_loses() -> None:
    truth = _zigzag_turn()
    blind = _run(LocalSlamOptions(), truth, None)
    assert blind.max() < 1.0, blind
    off = LocalSlamOptions(without_odometry=WithoutOdometryOptions(enabled=False))
    default = _run(off, truth, None)
    assert default.max() > 5.0, default


def test_scans_with_odometry_keep_the_default_profile() -> None:
    truth = _zigzag_turn()
    odom = OdometryBuffer()
    start = truth[0]
    for k, p in enumerate(truth):
        odom.add(0.1 * k, se2.between(start, p))  # perfect odometry
    b = LocalTrajectoryBuilder(LocalSlamOptions(), PoseExtrapolator(odom))
    segs = room_segments(0.025)
    for k, p in enumerate(truth):
        b.add_range_data(RangeData(0.1 * k, np.zeros(2), scan_points(p, segs), np.zeros((0, 2))))
    assert b.scans_without_odometry == 0
    errs = _run(LocalSlamOptions(), truth, odom)
    assert errs.max() < 1.0, errs


def _turn_with_late_scan() -> np.ndarray:
    """Turning 5° a scan, with one scan delivered late: captured 25° of turn earlier, it comes
    between two in order, so the motion into and out of it is -25° then +30°."""
    heading = np.radians([0.0, 5, 10, 15, 20, 25, 30, 35, 40, 15, 45, 50, 55, 60])
    return np.stack([np.full_like(heading, 3.7), np.full_like(heading, 2.6), heading], axis=1)


def test_blind_profile_searches_past_a_late_scan() -> None:
    truth = _turn_with_late_scan()
    errs = _run(LocalSlamOptions(), truth, None)
    assert errs.max() < 1.0, errs
    # Around the late scan's pose alone, the next scan lies outside the ±30° window.
    alone = LocalSlamOptions(without_odometry=WithoutOdometryOptions(skip_last_score_margin=None))
    assert _run(alone, truth, None)[10:].max() > 5.0


def test_prediction_skipping_the_last_pose() -> None:
    e = PoseExtrapolator(None, damping=0.5)
    assert e.predict_skipping_last() is None
    for k, h in enumerate([0.0, 0.1, 0.2, -0.3]):
        e.add_pose(float(k), np.array([k * 1.0, 0.0, h]))
    # From the pose before the last (x=2, 0.2 rad), half its own step (1 m, 0.1 rad).
    p = e.predict_skipping_last()
    assert p is not None
    np.testing.assert_allclose(p[2], 0.25)
    np.testing.assert_allclose(
        p[:2],
        se2.compose(
            np.array([2.0, 0.0, 0.2]),
            0.5 * se2.between(np.array([1.0, 0.0, 0.1]), np.array([2.0, 0.0, 0.2])),
        )[:2],
    )
