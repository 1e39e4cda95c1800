"""The acceleration of a point on the robot from the matched poses (mapping.matched_motion)."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from surveyor.mapping.matched_motion import MatchedMotion


def _feed(motion: MatchedMotion, stamps: np.ndarray, poses: np.ndarray) -> None:
    for t, p in zip(stamps, poses, strict=True):
        motion.add_pose(float(t), p)


@settings(max_examples=30, deadline=None)
@given(
    st.floats(0.1, 2.0),
    st.floats(-2.5, 2.5).filter(lambda w: abs(w) > 1e-3),
    st.floats(-0.3, 0.3),
    st.floats(-0.3, 0.3),
)
def test_a_circle_at_constant_speed_gives_the_centripetal_and_lever_arm_terms(
    v: float, w: float, rx: float, ry: float
) -> None:
    t = np.arange(0.0, 3.0, 0.1)
    theta = w * t
    poses = np.column_stack([v / w * np.sin(theta), v / w * (1 - np.cos(theta)), theta])
    motion = MatchedMotion(lever=np.array([rx, ry]), window=0.3)
    _feed(motion, t, poses)
    span = motion.span
    assert span is not None and span[0] == 0.0 and span[1] > 2.0
    s = np.linspace(span[0], span[1], 50)
    acc = motion.acceleration(s, np.full(len(s), w))
    # the tracking origin's ω × v (v forward), and ω × (ω × r) at the lever arm
    want = np.array([-w * w * rx, v * w - w * w * ry])
    np.testing.assert_allclose(acc, np.broadcast_to(want, acc.shape), atol=1e-9)


@given(st.floats(-1.0, 1.0), st.floats(0.0, 1.5), st.floats(-math.pi, math.pi))
def test_speeding_up_and_braking_in_a_straight_line(a: float, v0: float, heading: float) -> None:
    t = np.arange(0.0, 2.0, 0.1)
    d = v0 * t + 0.5 * a * t * t
    poses = np.column_stack(
        [d * math.cos(heading), d * math.sin(heading), np.full_like(t, heading)]
    )
    motion = MatchedMotion(window=0.1)
    _feed(motion, t, poses)
    acc = motion.acceleration(np.linspace(0.0, 1.8, 20), np.zeros(20))
    np.testing.assert_allclose(acc, np.broadcast_to([a, 0.0], acc.shape), atol=1e-9)


def test_matches_closer_than_the_window_are_skipped_and_a_gap_restarts_the_chain() -> None:
    motion = MatchedMotion(window=0.25, max_gap=1.0)
    assert motion.span is None
    assert not np.any(motion.acceleration(np.array([0.5]), np.array([1.0])))
    _feed(motion, np.arange(0.0, 1.0, 0.1), np.zeros((10, 3)))
    assert motion.span == pytest.approx(
        (0.0, 0.75)
    )  # knots at 0.15, 0.45, 0.75 from matches 0.3 s apart
    motion.add_pose(5.0, np.zeros(3))  # 4.1 s after the last match used: motion unknown
    assert motion.span is None
    motion.add_pose(5.3, np.zeros(3))
    motion.add_pose(5.6, np.zeros(3))
    assert motion.span == pytest.approx((5.0, 5.45))
