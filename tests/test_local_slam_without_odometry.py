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


def test_a_late_scan_does_not_move_the_prediction_chain() -> None:
    e = PoseExtrapolator(None, damping=0.5)
    for k in range(4):  # 5 cm a scan along +x, then a scan captured 5 scans earlier
        e.add_pose(float(k), np.array([0.05 * k, 0.0, 0.0]))
    late = np.array([-0.1, 0.0, 0.0])
    assert e.is_backtrack(late, min_step=0.02, backtrack=0.05)
    # Sideways or slightly back is motion, not lateness; nor is anything when standing still.
    assert not e.is_backtrack(np.array([0.15, 0.2, 0.0]), min_step=0.02, backtrack=0.05)
    assert not e.is_backtrack(np.array([0.12, 0.0, 0.0]), min_step=0.02, backtrack=0.05)
    assert not e.is_backtrack(late, min_step=0.1, backtrack=0.05)
    e.add_late_pose(4.0, late)
    # The next prediction continues from x = 0.15; the rival is the late pose itself.
    np.testing.assert_allclose(e.predict_from_poses(), [0.175, 0.0, 0.0])
    rival = e.predict_skipping_last()
    assert rival is not None
    np.testing.assert_allclose(rival, late)
    # A second pose behind in a row means the robot did turn back: it joins the chain.
    assert not e.is_backtrack(np.array([-0.15, 0.0, 0.0]), min_step=0.02, backtrack=0.05)
    e.add_pose(5.0, np.array([0.2, 0.0, 0.0]))
    np.testing.assert_allclose(e.predict_from_poses(), [0.225, 0.0, 0.0])


def test_backtrack_is_measured_along_the_last_step_in_its_own_frame() -> None:
    e = PoseExtrapolator(None)
    # Driving along +y while heading +90°: the step is +x in the robot frame.
    e.add_pose(0.0, np.array([0.0, 0.0, math.pi / 2]))
    e.add_pose(1.0, np.array([0.0, 0.05, math.pi / 2]))
    assert e.is_backtrack(np.array([0.0, -0.1, math.pi / 2]), min_step=0.02, backtrack=0.1)
    assert not e.is_backtrack(np.array([-0.15, 0.05, math.pi / 2]), 0.02, 0.1)


def _drive_with_late_scan() -> np.ndarray:
    """Driving 6 cm a scan along the room, with one scan delivered late (captured 5 scans
    earlier): the motion into it is -30 cm, so the motion out of it must be +36 cm."""
    x = 2.0 + 0.06 * np.array([0, 1, 2, 3, 4, 5, 6, 7, 8, 3, 9, 10, 11, 12, 13], dtype=float)
    return np.stack([x, np.full_like(x, 2.6), np.full_like(x, 0.3)], axis=1)


def _drive_errors(options: WithoutOdometryOptions) -> tuple[list[float], int]:
    truth = _drive_with_late_scan()
    segs = room_segments(0.025)
    b = LocalTrajectoryBuilder(LocalSlamOptions(without_odometry=options), PoseExtrapolator(None))
    errors = []
    for k, p in enumerate(truth):
        pts = scan_points(p, segs)
        res = b.add_range_data(RangeData(0.1 * k, np.zeros(2), pts, np.zeros((0, 2))))
        est = se2.compose(truth[0], res.local_pose)
        errors.append(float(np.hypot(*(est[:2] - p[:2]))))
    return errors, b.late_scans


def test_blind_profile_continues_past_a_late_scan_on_the_move() -> None:
    # Without the second search, so that the late-scan rule alone is what is tested.
    errors, late = _drive_errors(
        WithoutOdometryOptions(late_scans=True, skip_last_score_margin=None)
    )
    assert late == 1
    assert max(errors) < 0.03, errors
    # Neither: the prediction continues backwards from the late scan, out of the window.
    errors, late = _drive_errors(
        WithoutOdometryOptions(late_scans=False, skip_last_score_margin=None)
    )
    assert late == 0
    assert max(errors) > 0.2, errors
