"""Gaps in a log: a scan long after the last one, the robot moved meanwhile (local SLAM)."""

from __future__ import annotations

import numpy as np

from surveyor.mapping.local_trajectory_builder import LocalSlamOptions, LocalTrajectoryBuilder
from surveyor.odometry.pose_extrapolator import PoseExtrapolator


def _builder() -> LocalTrajectoryBuilder:
    b = LocalTrajectoryBuilder(LocalSlamOptions(), PoseExtrapolator())
    b._last_match = (100.0, np.zeros(3))
    return b


def test_a_long_silence_with_motion_is_a_gap() -> None:
    b = _builder()
    assert b._after_gap(130.0, np.array([5.0, 0.0, 0.0]), blind=False)
    assert b._after_gap(130.0, np.array([0.0, 0.0, 1.0]), blind=False)  # turned on the spot


def test_standing_still_or_a_short_silence_is_not() -> None:
    b = _builder()
    assert not b._after_gap(130.0, np.array([0.1, 0.0, 0.05]), blind=False)  # stood still
    assert not b._after_gap(105.0, np.array([5.0, 0.0, 0.0]), blind=False)  # 5 s: too short


def test_without_odometry_a_long_silence_is_a_gap() -> None:
    assert _builder()._after_gap(130.0, np.zeros(3), blind=True)
