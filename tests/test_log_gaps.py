"""Gaps in a log: a scan long after the last one, the robot moved meanwhile (mapping.log_gaps)."""

from __future__ import annotations

import numpy as np

from surveyor.mapping.log_gaps import GapDetector


def _detector() -> GapDetector:
    g = GapDetector(10.0, 0.5, np.radians(30.0))
    for k in range(11):  # 0.5 m/s for 10 s
        g.add_pose(90.0 + k, np.array([0.5 * k, 0.0, 0.0]))
    return g


def test_a_long_silence_with_motion_is_a_gap_as_long_as_the_speed_covers() -> None:
    g = _detector()
    last = np.array([5.0, 0.0, 0.0])
    # 30 s at 0.5 m/s, odometry silent as long: 15 m; recorded through the gap: its 2 m
    assert g.travel_across(130.0, last + [2.0, 0.0, 0.0], blind=False, odometry_silence=30) == 15
    assert g.travel_across(130.0, last + [2.0, 0.0, 0.0], blind=False, odometry_silence=1) == 0
    assert g.travel_across(130.0, last + [8.0, 0.0, 0.0], blind=False, odometry_silence=1) == 8
    turned = g.travel_across(130.0, last + [0.0, 0.0, 1.0], blind=False, odometry_silence=30)
    assert turned > 0  # turned on the spot
    longer = g.travel_across(120.0, last + [20.0, 0, 0], blind=False, odometry_silence=20)
    assert longer == 20.0  # the prediction is longer than the speed covers


def test_standing_still_or_a_short_silence_is_not() -> None:
    g = _detector()
    last = np.array([5.0, 0.0, 0.0])
    assert g.travel_across(130.0, last + [0.1, 0.0, 0.05], blind=False) == 0.0  # stood still
    assert g.travel_across(105.0, last + [5.0, 0.0, 0.0], blind=False) == 0.0  # 5 s: too short


def test_without_odometry_a_long_silence_is_a_gap() -> None:
    assert _detector().travel_across(130.0, np.array([5.0, 0.0, 0.0]), blind=True) > 0


def test_the_search_after_a_gap_widens_with_the_travel_and_lasts_its_nodes() -> None:
    from surveyor.mapping.pose_graph.gap_search import GapSearch

    s = GapSearch(nodes=2, translation_noise=0.1, rotation_noise=0.02)
    assert not s.take()  # no gap yet
    s.gap(20.0)
    assert s.radius(15.0) == 15.0 + 6.0
    lin, ang = s.window(7.0, 0.5)
    assert lin == 13.0 and np.isclose(ang, 0.5 + 1.2)
    assert s.take() and s.take() and not s.take()
    s.gap(1000.0)
    assert s.window(7.0, 0.5)[1] == np.pi  # never more than all headings
