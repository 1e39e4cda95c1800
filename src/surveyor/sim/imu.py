"""Simulated IMU: gyro and accelerometer with constant biases and white noise.

The robot moves in the plane, so the true angular velocity is ``(0, 0, ω)`` and the specific
force is the planar acceleration of the IMU's mounting point (lever arm included) plus
gravity on +z (an accelerometer at rest reads +g up). The IMU may be yawed on the base; it
reports in its own frame. No orientation is reported.
"""

from __future__ import annotations

import numpy as np

from surveyor.core.arrays import F64
from surveyor.sim.config import ImuConfig
from surveyor.sim.robots import Motion


def imu_samples(
    motion: Motion, cfg: ImuConfig, times: F64, rng: np.random.Generator
) -> tuple[F64, F64]:
    """``(gyro, accel)``, each ``(len(times), 3)``, in the IMU frame at true ``times``."""
    n = len(times)
    v = motion.sample(motion.v, times)
    w = motion.sample(motion.w, times)
    a_long = motion.sample(motion.accel, times)
    alpha = motion.sample(motion.yaw_accel, times)
    rx, ry, yaw = cfg.offset
    # base_link acceleration (tangential, centripetal) plus the rigid-body terms at the lever arm
    ax = a_long - alpha * ry - w * w * rx
    ay = v * w + alpha * rx - w * w * ry
    c, s = np.cos(yaw), np.sin(yaw)
    acc = np.column_stack([c * ax + s * ay, -s * ax + c * ay, np.full(n, cfg.gravity)])
    gyro = np.column_stack([np.zeros(n), np.zeros(n), w])
    gyro += np.asarray(cfg.gyro_bias) + cfg.gyro_noise * rng.standard_normal((n, 3))
    acc += np.asarray(cfg.accel_bias) + cfg.accel_noise * rng.standard_normal((n, 3))
    return gyro, acc
