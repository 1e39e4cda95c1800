"""Realistic, seeded wheel-odometry errors applied to a known trajectory.

Wheel odometry goes wrong in a few characteristic ways: a wheel-radius error scales every
distance, unequal wheels turn the robot a little for every metre it drives, and slip adds noise
that grows with the motion. :func:`corrupt_trajectory` replays a true trajectory's increments
with those errors, so a log whose poses are known (a corrected log, a simulation) becomes a SLAM
input with odometry as bad as a real robot's and a truth to score against.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike, NDArray

from surveyor.core import se2

Array = NDArray[np.float64]


@dataclass(frozen=True, slots=True)
class OdometryCorruption:
    """Error model of the corrupted odometry, per increment between consecutive poses."""

    scale: float = 0.02  # fraction added to every distance travelled (wheel-radius error)
    heading_bias_per_meter: float = np.radians(0.5)  # rad turned per metre driven (wheel mismatch)
    translation_noise: float = 0.05  # 1σ of the position noise per axis, as a fraction of the step
    rotation_noise: float = 0.05  # 1σ of the heading noise, as a fraction of the step's turn
    rotation_noise_per_meter: float = 0.005  # rad, 1σ of heading noise added per metre driven


def corrupt_increments(
    increments: ArrayLike, corruption: OdometryCorruption, rng: np.random.Generator
) -> Array:
    """The ``(N, 3)`` robot-frame increments (dx, dy, dθ) as the corrupted odometry reports them."""
    inc = np.asarray(increments, dtype=np.float64).reshape(-1, 3)
    dist = np.hypot(inc[:, 0], inc[:, 1])
    out = inc.copy()
    out[:, :2] *= 1.0 + corruption.scale
    out[:, :2] += (
        rng.standard_normal((len(inc), 2)) * (corruption.translation_noise * dist)[:, None]
    )
    rot_sigma = corruption.rotation_noise * np.abs(inc[:, 2])
    rot_sigma += corruption.rotation_noise_per_meter * dist
    out[:, 2] += (
        corruption.heading_bias_per_meter * dist + rng.standard_normal(len(inc)) * rot_sigma
    )
    return out


def corrupt_trajectory(poses: ArrayLike, corruption: OdometryCorruption, seed: int) -> Array:
    """The ``(N, 3)`` odometry poses a robot with ``corruption`` reports while it drives ``poses``.

    The first pose is kept; each later one is the previous corrupted pose composed with the
    corrupted true increment, so the errors accumulate as they do on a robot.
    """
    p = np.asarray(poses, dtype=np.float64).reshape(-1, 3)
    if len(p) < 2:
        return p.copy()
    inc = se2.between(p[:-1], p[1:])
    bad = corrupt_increments(inc, corruption, np.random.default_rng(seed))
    heading = p[0, 2] + np.concatenate([[0.0], np.cumsum(bad[:, 2])])
    c, s = np.cos(heading[:-1]), np.sin(heading[:-1])
    step = np.stack([c * bad[:, 0] - s * bad[:, 1], s * bad[:, 0] + c * bad[:, 1]], axis=1)
    xy = p[0, :2] + np.concatenate([np.zeros((1, 2)), np.cumsum(step, axis=0)])
    return np.column_stack([xy, se2.wrap_angle(heading)])
