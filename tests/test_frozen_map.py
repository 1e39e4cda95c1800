"""The frozen-map localizer's correction step: bounded at the robot, not at the local origin."""

from __future__ import annotations

import math

import numpy as np
from hypothesis import given
from hypothesis import strategies as st

from surveyor.core import se2
from surveyor.localization.frozen_map import step_toward

coord = st.floats(-50.0, 50.0)
angle = st.floats(-math.pi, math.pi)
pose = st.tuples(coord, coord, angle).map(np.array)
MAX_T, MAX_R = 0.02, math.radians(0.5)


def _moved(a: np.ndarray, b: np.ndarray) -> tuple[float, float]:
    return float(np.hypot(*(a[:2] - b[:2]))), abs(math.remainder(float(a[2] - b[2]), 2 * math.pi))


@given(pose, pose, pose)
def test_the_output_pose_moves_at_most_one_step_toward_the_target(current, target, local) -> None:
    new = step_toward(current, target, local, MAX_T, MAX_R)
    before, after = se2.compose(current, local), se2.compose(new, local)
    dt, dr = _moved(after, before)
    assert dt <= MAX_T + 1e-9 and dr <= MAX_R + 1e-9
    # and it went toward the target, never away from it
    goal = se2.compose(target, local)
    assert _moved(after, goal)[0] <= _moved(before, goal)[0] + 1e-9
    assert _moved(after, goal)[1] <= _moved(before, goal)[1] + 1e-9


@given(pose, pose)
def test_a_target_within_one_step_is_reached(current, local) -> None:
    goal = se2.compose(se2.compose(current, local), np.array([0.01, -0.01, 0.003]))
    target = se2.compose(goal, se2.inverse(local))
    new = step_toward(current, target, local, MAX_T, MAX_R)
    assert np.allclose(se2.compose(new, local)[:2], goal[:2], atol=1e-9)


def test_a_small_turn_far_from_the_local_origin_is_no_jump() -> None:
    """0.5° about the local origin would carry a robot 30 m away by 0.26 m in one scan."""
    current = np.zeros(3)
    target = np.array([0.0, 0.0, math.radians(0.5)])
    local = np.array([30.0, 0.0, 0.0])
    new = step_toward(current, target, local, MAX_T, MAX_R)
    dt, _ = _moved(se2.compose(new, local), local)
    assert dt <= MAX_T + 1e-9
    assert float(np.hypot(*(se2.compose(target, local)[:2] - local[:2]))) > 0.25
