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
