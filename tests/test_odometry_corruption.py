"""Seeded odometry corruption of a known trajectory (sim.odometry_corruption)."""

from __future__ import annotations

import numpy as np
from hypothesis import given, settings
from hypothesis import strategies as st

from surveyor.core import se2
from surveyor.sim.odometry_corruption import OdometryCorruption, corrupt_trajectory

NONE = OdometryCorruption(0.0, 0.0, 0.0, 0.0, 0.0)


def _path(steps: np.ndarray) -> np.ndarray:
    """Poses driving ``steps`` (robot-frame increments) from the origin."""
    poses = [np.zeros(3)]
    for s in steps:
        poses.append(se2.compose(poses[-1], s))
    return np.array(poses)


increments = st.lists(
    st.tuples(st.floats(-1.0, 1.0), st.floats(-0.2, 0.2), st.floats(-1.0, 1.0)),  # fmt: skip
    min_size=1,
    max_size=30,
)


@given(increments)
@settings(max_examples=60, deadline=None)
def test_no_corruption_replays_the_trajectory(steps: list[tuple[float, float, float]]) -> None:
    truth = _path(np.array(steps))
    got = corrupt_trajectory(truth, NONE, seed=3)
    assert np.allclose(got[:, :2], truth[:, :2], atol=1e-9)
    assert np.allclose(se2.wrap_angle(got[:, 2] - truth[:, 2]), 0.0, atol=1e-9)


def test_scale_error_lengthens_a_straight_drive() -> None:
    truth = _path(np.tile([1.0, 0.0, 0.0], (10, 1)))
    got = corrupt_trajectory(truth, OdometryCorruption(0.02, 0.0, 0.0, 0.0, 0.0), seed=0)
    assert np.allclose(got[-1], [10.2, 0.0, 0.0])


def test_heading_bias_turns_the_robot_per_metre_driven() -> None:
    truth = _path(np.tile([0.5, 0.0, 0.0], (20, 1)))  # 10 m straight
    bias = np.radians(0.5)
    got = corrupt_trajectory(truth, OdometryCorruption(0.0, bias, 0.0, 0.0, 0.0), seed=0)
    assert np.isclose(got[-1, 2], 10.0 * bias)
    assert got[-1, 1] > 0.3  # it drifted to the left of the true line


def test_noise_is_seeded_and_grows_with_the_motion() -> None:
    truth = _path(np.tile([1.0, 0.0, 0.3], (200, 1)))
    c = OdometryCorruption(0.0, 0.0, 0.05, 0.05, 0.0)
    a, b = corrupt_trajectory(truth, c, seed=7), corrupt_trajectory(truth, c, seed=7)
    assert np.array_equal(a, b)
    assert not np.array_equal(a, corrupt_trajectory(truth, c, seed=8))
    inc = se2.between(a[:-1], a[1:])
    assert 0.03 < np.std(inc[:, 0] - 1.0) < 0.07  # 5 % of a 1 m step
    assert 0.01 < np.std(inc[:, 2] - 0.3) < 0.02  # 5 % of a 0.3 rad turn
