"""Local SLAM lets the scan win over a prediction that is plainly wrong (fr079's reversing), and
keeps the predicted heading against a turn the correlative search barely prefers."""

from __future__ import annotations

import math

import numpy as np

from surveyor.core import se2
from surveyor.mapping.local_trajectory_builder import LocalSlamOptions, LocalTrajectoryBuilder
from surveyor.mapping.probability_grid import ProbabilityGrid
from surveyor.mapping.range_insertion import RangeDataInserter
from surveyor.mapping.scan_matching.least_squares import LeastSquaresMatcher
from surveyor.mapping.scan_matching.real_time_correlative import CorrelativeResult
from surveyor.odometry.pose_extrapolator import PoseExtrapolator
from tests.room_scans import build_grid, room_segments, scan_points, survey_poses


def _setup() -> tuple[ProbabilityGrid, np.ndarray, np.ndarray, LocalTrajectoryBuilder]:
    segs = room_segments(0.025)
    g = ProbabilityGrid.centered(0.05, np.array([4.0, 3.0]), 40)
    build_grid(g, RangeDataInserter(), segs, survey_poses(20))
    truth = np.array([3.7, 2.6, 0.3])
    pts = scan_points(truth, segs)
    return g, truth, pts, LocalTrajectoryBuilder(LocalSlamOptions(), PoseExtrapolator())


def test_wrong_prediction_is_overruled() -> None:
    g, truth, pts, b = _setup()
    prior = se2.compose(truth, [0.08, 0.0, 0.0])  # odometry says forward, the robot backed up
    # The correlative search found the scan near the truth; the prediction pulls it away.
    start = se2.compose(truth, [0.01, 0.0, 0.0])
    strong = LeastSquaresMatcher(b.options.least_squares).match(g, pts, start, prior).pose
    assert math.hypot(*(strong[:2] - truth[:2])) > 0.02  # the default pull holds it off
    pose = b.check_prior(g, pts, strong, prior)
    assert b.prior_overruled == 1
    assert math.hypot(*(pose[:2] - truth[:2])) < 0.01


def test_right_prediction_is_kept() -> None:
    g, truth, pts, b = _setup()
    prior = se2.compose(truth, [0.01, 0.0, 0.002])
    strong = LeastSquaresMatcher(b.options.least_squares).match(g, pts, prior, prior).pose
    pose = b.check_prior(g, pts, strong, prior)
    assert b.prior_overruled == 0
    np.testing.assert_array_equal(pose, strong)


def _correlative(gain: float) -> CorrelativeResult:
    best, unturned = np.array([1.0, 2.0, 0.31]), np.array([1.05, 2.0, 0.30])
    return CorrelativeResult(best, 0.6 + gain, 100, unturned, 0.6)


def test_a_turn_that_gains_less_than_the_margin_is_declined() -> None:
    b = LocalTrajectoryBuilder(LocalSlamOptions(turn_score_margin=0.03), PoseExtrapolator())
    np.testing.assert_array_equal(b._turn_if_supported(_correlative(0.01), 0.03)[2], 0.30)
    assert b.turns_declined == 1
    np.testing.assert_array_equal(b._turn_if_supported(_correlative(0.05), 0.03)[2], 0.31)
    assert b.turns_declined == 1
