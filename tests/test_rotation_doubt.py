"""A wide correlative match that turns the scan away from the odometry heading must beat the
match near that heading by a margin (LocalSlamOptions.rotation_doubt_angle)."""

from __future__ import annotations

import math
from dataclasses import replace

import numpy as np
import pytest

from surveyor.core import se2
from surveyor.mapping.local_trajectory_builder import LocalSlamOptions, LocalTrajectoryBuilder
from surveyor.mapping.pose_hypotheses import ODOMETRY_HEADING
from surveyor.mapping.scan_matching.real_time_correlative import CorrelativeResult
from surveyor.odometry.odometry_buffer import OdometryBuffer
from surveyor.odometry.pose_extrapolator import PoseExtrapolator
from surveyor.sensors.scan_points import RangeData
from tests.room_scans import room_segments, scan_points

START = np.array([3.7, 2.6, 0.3])


class _Fixed:
    """A correlative matcher that answers with a fixed pose offset and score."""

    def __init__(self, turn_deg: float, score: float) -> None:
        self.turn, self.score, self.calls = math.radians(turn_deg), score, 0

    def match(self, grid, points, initial_pose) -> CorrelativeResult:  # type: ignore[no-untyped-def]
        self.calls += 1
        p = np.asarray(initial_pose, dtype=np.float64) + np.array([0.0, 0.0, self.turn])
        return CorrelativeResult(p, self.score, 1)


def _second_scan(
    wide: _Fixed, near: _Fixed, options: LocalSlamOptions | None = None
) -> tuple[LocalTrajectoryBuilder, float]:
    """Two scans from the same pose with perfect odometry; the second matched by the stubs.
    Returns the builder and the heading (deg) the second scan got, relative to the first."""
    odom = OdometryBuffer()
    for t in (0.0, 0.1, 0.2):
        odom.add(t, np.zeros(3))
    opts = options or LocalSlamOptions()
    b = LocalTrajectoryBuilder(opts, PoseExtrapolator(odom))
    segs = room_segments(0.025)
    pts = scan_points(START, segs)
    b.add_range_data(RangeData(0.0, np.zeros(2), pts, np.zeros((0, 2))))
    b.matchers = replace(b.matchers, correlative=wide, narrow_correlative=near)  # type: ignore[arg-type]
    res = b.add_range_data(RangeData(0.1, np.zeros(2), pts, np.zeros((0, 2))))
    return b, math.degrees(se2.between(np.zeros(3), res.local_pose)[2])


def test_a_turn_the_odometry_does_not_see_needs_a_clearly_better_score() -> None:
    wide, near = _Fixed(18.0, 0.40), _Fixed(0.0, 0.38)
    b, heading = _second_scan(wide, near)
    assert near.calls == 1 and b.hypotheses_chosen[ODOMETRY_HEADING] == 1
    assert abs(heading) < 2.0  # least squares refines from the odometry heading
    # Without the doubt, the weak turned match goes through.
    off = LocalSlamOptions(rotation_doubt_angle=math.inf)
    _, heading = _second_scan(_Fixed(18.0, 0.40), _Fixed(0.0, 0.38), off)
    assert abs(heading) > 15.0


def test_a_clearly_better_turned_match_is_kept() -> None:
    wide, near = _Fixed(18.0, 0.60), _Fixed(0.0, 0.38)
    b, _ = _second_scan(wide, near)
    assert near.calls == 1 and b.hypotheses_chosen[ODOMETRY_HEADING] == 0


@pytest.mark.parametrize("turn", [0.0, 4.0])
def test_small_turns_are_not_doubted(turn: float) -> None:
    wide, near = _Fixed(turn, 0.40), _Fixed(0.0, 0.99)
    b, _ = _second_scan(wide, near)
    assert near.calls == 0 and b.hypotheses_chosen[ODOMETRY_HEADING] == 0
