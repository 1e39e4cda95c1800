"""LidarOdometry with an IMU's help: a rotation prior through a sudden turn, gravity leveling;
and the wide retry that stands in for the prior when there is no IMU."""

from __future__ import annotations

import numpy as np

from surveyor.mapping3d.lidar_odometry import LidarOdometry, leveling_rotation
from surveyor.mapping3d.lidar_odometry_options import LidarOdometryOptions
from surveyor.mapping3d.se3_kernels import se3_exp
from tests.lidar_scenes import motion, street, sweep

WORLD = street(np.random.default_rng(11))


def _turn(rotation_prior: bool, recovery_inliers: float) -> np.ndarray:
    """Position errors (m) over a drive that goes straight, then turns 50 °/s at once.

    The kernel is the tight one (σ/3): straight driving never deviates enough to shrink σ from
    its initial 2 m, and at the default kernel (σ) the first turning sweep, deskewed as if
    straight, pulls every pose 0.2 m off whatever the prior."""
    rng = np.random.default_rng(13)
    steps = [motion(0.5, 0.0)] * 3 + [motion(0.5, 5.0)] * 4
    opt = LidarOdometryOptions(
        max_range=50.0, recovery_inliers=recovery_inliers, kernel_factor=1.0 / 3.0
    )
    odo = LidarOdometry(opt)
    start = pose = motion(-10.0, 0.0, up=1.8)
    errors = []
    for k, step in enumerate(steps):
        pts, times = sweep(WORLD, pose, step, rng)
        prior = steps[k - 1][:3, :3] if rotation_prior and k > 0 else None
        est = odo.register_frame(pts, times, stamp=0.1 * k, rotation_prior=prior)
        errors.append(np.linalg.norm(est[:3, 3] - np.linalg.solve(start, pose)[:3, 3]))
        pose = pose @ step
    return np.array(errors)


def test_an_imu_rotation_prior_carries_a_sudden_turn() -> None:
    """The constant-velocity prediction misses the turn by 5° a frame; the gyro's increment
    (rotation_prior) does not, so the odometry stays on the truth without any retry."""
    with_prior = _turn(rotation_prior=True, recovery_inliers=0.0)
    without = _turn(rotation_prior=False, recovery_inliers=0.0)
    assert with_prior.max() < 0.04
    assert without[-1] > 0.05 and without[-1] > 2.5 * with_prior[-1]


def test_without_an_imu_a_wide_retry_recovers_the_turn() -> None:
    assert _turn(rotation_prior=False, recovery_inliers=0.75).max() < 0.05


def test_gravity_levels_the_first_pose() -> None:
    tilt = se3_exp(np.array([0, 0, 0, 0.1, -0.05, 0.0]))  # sensor rolled and pitched
    rng = np.random.default_rng(14)
    pts, _ = sweep(WORLD, motion(0.0, 0.0, up=1.8) @ tilt, np.eye(4), rng)
    g_sensor = tilt[:3, :3].T @ np.array([0.0, 0.0, -9.81])
    pose = LidarOdometry().register_frame(pts, gravity=g_sensor)
    np.testing.assert_allclose(pose[:3, :3] @ g_sensor / 9.81, [0, 0, -1], atol=1e-12)
    np.testing.assert_allclose(leveling_rotation(np.array([0, 0, -1.0])), np.eye(3))
