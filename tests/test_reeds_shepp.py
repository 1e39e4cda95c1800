"""Reeds-Shepp and Dubins shortest paths: known lengths, symmetries, sampled ends."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from surveyor.navigation.reeds_shepp import curve, sample_curve

R = 2.0
coord = st.floats(-8.0, 8.0)
angle = st.floats(-math.pi, math.pi)


def wrap(a: float) -> float:
    return (a + math.pi) % (2 * math.pi) - math.pi


def test_straight_line_forward_and_backward() -> None:
    fwd = curve(np.zeros(3), np.array([5.0, 0.0, 0.0]), R)
    assert fwd.length == pytest.approx(5.0)
    assert list(fwd.steer) == [0] and fwd.lengths[0] == pytest.approx(5.0)
    back = curve(np.zeros(3), np.array([-5.0, 0.0, 0.0]), R)
    assert back.length == pytest.approx(5.0) and np.all(back.lengths < 0)
    # Dubins cannot reverse: a goal behind takes a loop
    assert curve(np.zeros(3), np.array([-5.0, 0.0, 0.0]), R, reverse=False).length > 5.0 + R


@pytest.mark.parametrize("reverse", [True, False])
@pytest.mark.parametrize("side", [1, -1])
def test_pure_quarter_turn(reverse: bool, side: int) -> None:
    goal = np.array([R, side * R, side * math.pi / 2])
    c = curve(np.zeros(3), goal, R, reverse)
    assert c.length == pytest.approx(R * math.pi / 2)
    assert list(c.steer) == [side]


def test_known_dubins_u_turn() -> None:
    # turn around to the left into the lane 2R over: a half circle
    c = curve(np.zeros(3), np.array([0.0, 2 * R, math.pi]), R, reverse=False)
    assert c.length == pytest.approx(math.pi * R)


def test_parallel_parking_uses_both_directions() -> None:
    c = curve(np.zeros(3), np.array([0.0, 0.8, 0.0]), R)
    assert np.any(c.lengths > 0) and np.any(c.lengths < 0)
    assert c.length < curve(np.zeros(3), np.array([0.0, 0.8, 0.0]), R, reverse=False).length


def end_error(start: np.ndarray, goal: np.ndarray, reverse: bool) -> float:
    c = curve(start, goal, R, reverse)
    poses, dirs = sample_curve(start, c, 0.05)
    assert np.allclose(poses[0], start)
    steps = np.hypot(*np.diff(poses[:, :2], axis=0).T)
    assert np.all(steps <= 0.05 + 1e-9)
    dyaw = np.abs(np.angle(np.exp(1j * np.diff(poses[:, 2]))))
    assert np.all(dyaw <= steps / R * (1 + 1e-4) + 1e-12)  # arc over chord: 1 + (s/R)²/24
    assert set(np.unique(dirs)) <= ({-1, 1} if reverse else {1})
    last = poses[-1]
    return float(np.hypot(*(last[:2] - goal[:2])) + abs(wrap(last[2] - goal[2])))


@settings(max_examples=150, deadline=None)
@given(coord, coord, angle, coord, coord, angle)
def test_sampled_paths_end_at_the_goal(
    x0: float, y0: float, a0: float, x1: float, y1: float, a1: float
) -> None:
    start, goal = np.array([x0, y0, a0]), np.array([x1, y1, a1])
    for reverse in (True, False):
        assert end_error(start, goal, reverse) < 1e-6


@settings(max_examples=150, deadline=None)
@given(coord, coord, angle, coord, coord, angle)
def test_lengths_bounds_and_symmetries(
    x0: float, y0: float, a0: float, x1: float, y1: float, a1: float
) -> None:
    s, g = np.array([x0, y0, a0]), np.array([x1, y1, a1])
    rs = curve(s, g, R).length
    du = curve(s, g, R, reverse=False).length
    line = math.hypot(x1 - x0, y1 - y0)
    # a goal a hair (ε) beside the start takes Reeds-Shepp a manoeuvre of O(√ε) that Dubins'
    # degenerate words round away (within its 1e-6 end tolerance): compare away from those
    if line > 1e-3 or abs(wrap(a1 - a0)) > 1e-3:
        assert line - 1e-9 <= rs <= du + 1e-9
    assert np.all(curve(s, g, R, reverse=False).lengths > 0)
    # a Reeds-Shepp path driven backwards joins the goal to the start
    assert curve(g, s, R).length == pytest.approx(rs, abs=1e-7)
    # mirror images across the start's x axis have the same length
    rel = g - s
    c, si = math.cos(-a0), math.sin(-a0)
    local = np.array([c * rel[0] - si * rel[1], si * rel[0] + c * rel[1], rel[2]])
    mirrored = np.array([local[0], -local[1], -local[2]])
    assert curve(np.zeros(3), mirrored, R).length == pytest.approx(rs, abs=1e-7)
    assert curve(np.zeros(3), local, R).length == pytest.approx(rs, abs=1e-7)


def test_reeds_shepp_is_shortest_against_sampled_two_arc_paths() -> None:
    """Against a brute force over C|C and CSC-like words of a few arcs and a straight."""
    rng = np.random.default_rng(3)
    for _ in range(20):
        t, u = rng.uniform(-math.pi, math.pi, 2)
        s1, s2 = rng.choice([-1, 1], 2)
        # the end of arc t, straight u·R, arc ... : build a goal a known short word reaches
        from surveyor.navigation.reeds_shepp import Curve

        known = Curve(np.array([s1, 0, s2]), np.array([t * R, u * R, -t * R]), R)
        poses, _ = sample_curve(np.zeros(3), known, 0.01)
        assert curve(np.zeros(3), poses[-1], R).length <= known.length + 1e-6
