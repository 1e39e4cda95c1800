"""``MotionFilter``: a scan passes when time, distance or angle since the last accepted one
exceeds its threshold; it is dropped only when all three stay within them."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import assume, given, settings
from hypothesis import strategies as st

from surveyor.core import se2
from surveyor.mapping.motion_filter import MotionFilter, MotionFilterOptions

OPTS = MotionFilterOptions(max_time_seconds=5.0, max_distance_meters=0.2, max_angle_radians=0.1)
START = np.array([1.0, -2.0, 0.7])


def _filter(first: np.ndarray = START, t: float = 10.0) -> MotionFilter:
    f = MotionFilter(OPTS)
    assert not f.is_similar(t, first)  # the first scan always passes
    return f


def test_the_first_scan_passes() -> None:
    f = MotionFilter(OPTS)
    assert not f.is_similar(0.0, np.zeros(3))
    assert (f.accepted, f.dropped) == (1, 0)


def test_all_below_the_thresholds_is_dropped() -> None:
    f = _filter()
    assert f.is_similar(14.0, se2.compose(START, [0.1, 0.1, 0.05]))
    assert (f.accepted, f.dropped) == (1, 1)


def test_time_alone_lets_a_scan_through() -> None:
    f = _filter()
    assert f.is_similar(15.0, START)  # exactly at the threshold: still similar
    assert not f.is_similar(15.01, START)
    assert (f.accepted, f.dropped) == (2, 1)


@pytest.mark.parametrize("direction", [0.0, 1.0, math.pi / 2, -2.5, math.pi])
def test_distance_alone_lets_a_scan_through(direction: float) -> None:
    f = _filter()
    c, s = math.cos(direction), math.sin(direction)
    assert f.is_similar(10.1, se2.compose(START, [0.19 * c, 0.19 * s, 0.0]))
    assert not f.is_similar(10.2, se2.compose(START, [0.21 * c, 0.21 * s, 0.0]))


@pytest.mark.parametrize("sign", [1.0, -1.0])
def test_angle_alone_lets_a_scan_through(sign: float) -> None:
    f = _filter()
    assert f.is_similar(10.1, se2.compose(START, [0.0, 0.0, sign * 0.09]))
    assert not f.is_similar(10.2, se2.compose(START, [0.0, 0.0, sign * 0.11]))


def test_distance_is_measured_in_the_plane_not_per_axis() -> None:
    f = _filter()
    # 0.15 m along x and along y: each within 0.2 m, together 0.21 m
    assert not f.is_similar(10.1, se2.compose(START, [0.15, 0.15, 0.0]))


def test_angle_is_wrapped() -> None:
    f = _filter(np.array([0.0, 0.0, math.pi - 0.02]))
    # from just below +pi to just above -pi: a 0.04 rad turn, not 2 pi - 0.04
    assert f.is_similar(10.1, np.array([0.0, 0.0, -math.pi + 0.02]))


def test_motion_is_measured_from_the_last_accepted_scan() -> None:
    f = _filter()
    # steps of 0.08 m, each dropped, until the sum since the accepted scan exceeds 0.2 m
    poses = [se2.compose(START, [0.08 * k, 0.0, 0.0]) for k in range(1, 6)]
    got = [f.is_similar(10.0 + 0.1 * k, p) for k, p in enumerate(poses, 1)]
    assert got == [True, True, False, True, True]  # 0.24 m passes; then 0.08, 0.16 from there
    assert (f.accepted, f.dropped) == (2, 4)


def test_the_accepted_pose_is_copied() -> None:
    f = MotionFilter(OPTS)
    pose = np.array([0.0, 0.0, 0.0])
    assert not f.is_similar(0.0, pose)
    pose[0] = 5.0  # the caller reuses its array
    assert f.is_similar(0.1, np.zeros(3))


def test_default_options_are_cartographers() -> None:
    o = MotionFilterOptions()
    assert o.max_time_seconds == 5.0 and o.max_distance_meters == 0.2
    assert o.max_angle_radians == pytest.approx(math.radians(1.0))


@settings(max_examples=300, deadline=None)
@given(
    dt=st.floats(0.0, 10.0),
    dist=st.floats(0.0, 0.5),
    heading=st.floats(-math.pi, math.pi),
    turn=st.floats(-0.3, 0.3),
    yaw0=st.floats(-math.pi, math.pi),
)
def test_dropped_exactly_when_all_three_are_within(
    dt: float, dist: float, heading: float, turn: float, yaw0: float
) -> None:
    first = np.array([3.0, 4.0, yaw0])
    f = _filter(first, t=100.0)
    pose = se2.compose(first, [dist * math.cos(heading), dist * math.sin(heading), turn])
    assume(min(abs(dt - 5.0), abs(dist - 0.2), abs(abs(turn) - 0.1)) > 1e-9)  # rounding
    within = dt <= 5.0 and dist <= 0.2 and abs(turn) <= 0.1
    assert f.is_similar(100.0 + dt, pose) == within
    assert (f.accepted, f.dropped) == ((1, 1) if within else (2, 0))
