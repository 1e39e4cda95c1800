"""Goal checker: tolerances, the stateful position latch, goals without a heading."""

from __future__ import annotations

import numpy as np
from hypothesis import given
from hypothesis import strategies as st

from surveyor.navigation.goal_checker import GoalChecker, GoalCheckerOptions

GOAL = np.array([1.0, 2.0, 0.5])


def test_reached_only_inside_both_tolerances() -> None:
    gc = GoalChecker(xy_tolerance=0.2, yaw_tolerance=0.1, stateful=False)
    assert gc.is_reached([1.1, 2.1, 0.55], GOAL)
    assert not gc.is_reached([1.2, 2.2, 0.5], GOAL)  # 0.28 m away
    assert not gc.is_reached([1.0, 2.0, 0.7], GOAL)  # heading 0.2 rad off


def test_stateful_checks_only_yaw_once_position_reached() -> None:
    gc = GoalChecker(xy_tolerance=0.2, yaw_tolerance=0.1)
    assert not gc.is_reached([1.0, 2.0, 2.0], GOAL)  # position reached, heading not
    assert gc.xy_reached
    # Drifted out of the position tolerance while turning: still only the heading counts.
    assert gc.is_reached([1.3, 2.0, 0.52], GOAL)
    gc.reset()
    assert not gc.is_reached([1.3, 2.0, 0.52], GOAL)


def test_stateless_forgets_the_position() -> None:
    gc = GoalChecker(GoalCheckerOptions(xy_tolerance=0.2, yaw_tolerance=0.1, stateful=False))
    assert not gc.is_reached([1.0, 2.0, 2.0], GOAL)
    assert not gc.is_reached([1.3, 2.0, 0.52], GOAL)


def test_a_new_goal_clears_the_latch() -> None:
    gc = GoalChecker(xy_tolerance=0.2, yaw_tolerance=0.1)
    gc.is_reached([1.0, 2.0, 2.0], GOAL)
    assert gc.xy_reached
    assert not gc.is_reached([1.0, 2.0, 0.5], [5.0, 5.0, 0.5])
    assert not gc.xy_reached


def test_goal_without_heading_is_position_only() -> None:
    gc = GoalChecker(xy_tolerance=0.2, yaw_tolerance=0.1)
    assert gc.is_reached([1.1, 2.0, 3.0], [1.0, 2.0])
    assert gc.is_reached([1.1, 2.0, 3.0], [1.0, 2.0])  # same goal again: no NaN confusion


@given(st.floats(-10, 10), st.floats(-0.09, 0.09))
def test_heading_wraps_around_pi(turns: float, err: float) -> None:
    gc = GoalChecker(xy_tolerance=0.2, yaw_tolerance=0.1)
    goal = np.array([0.0, 0.0, np.pi - 0.01])
    yaw = goal[2] + err + 2 * np.pi * round(turns)
    assert gc.is_reached([0.0, 0.0, yaw], goal)
