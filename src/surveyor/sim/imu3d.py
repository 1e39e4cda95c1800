"""Simulated IMU on a vehicle moving in 3D: gyro and accelerometer with biases and white noise.

The IMU sits at ``offset`` in base_link with base_link's axes. Its true angular velocity (body
frame) and specific force ``Rᵀ (a + g ẑ)`` (an accelerometer at rest reads +g up) come from
central differences of the true trajectory one sample period (``motion.dt``) either side of
each time, the same trajectory every other sensor sees. No orientation is reported.
"""

from __future__ import annotations

import numpy as np

from surveyor.core.arrays import F64
from surveyor.sim.config3d import Imu3dConfig
from surveyor.sim.terrain_drive import TerrainMotion


def true_imu(motion: TerrainMotion, cfg: Imu3dConfig, times: F64) -> tuple[F64, F64]:
    """Noise-free ``(gyro, specific force)``, each ``(len(times), 3)``, in the IMU frame."""
    h = motion.dt
    times = np.clip(np.asarray(times, dtype=np.float64), h, motion.duration - h)
    offset = np.asarray(cfg.offset, dtype=np.float64)
    before = motion.matrices_at(times - h, offset)
    now = motion.matrices_at(times, offset)
    after = motion.matrices_at(times + h, offset)
    acc = (after[:, :3, 3] - 2 * now[:, :3, 3] + before[:, :3, 3]) / (h * h)
    acc[:, 2] += cfg.gravity
    rot = now[:, :3, :3]
    force = np.einsum("nji,nj->ni", rot, acc)
    rel = np.einsum("nji,njk->nik", before[:, :3, :3], after[:, :3, :3])  # R(t-h)^T R(t+h)
    skew = (rel - np.swapaxes(rel, 1, 2)) / 2
    vee = np.column_stack([skew[:, 2, 1], skew[:, 0, 2], skew[:, 1, 0]])
    sin_angle = np.linalg.norm(vee, axis=1, keepdims=True)
    scale = np.where(sin_angle > 1e-12, np.arcsin(np.minimum(sin_angle, 1.0)) / sin_angle, 1.0)
    gyro = vee * scale / (2 * h)
    return gyro, force


def imu3d_samples(
    motion: TerrainMotion, cfg: Imu3dConfig, times: F64, rng: np.random.Generator
) -> tuple[F64, F64]:
    """``(gyro, accel)`` as measured: truth plus constant biases and white noise."""
    gyro, acc = true_imu(motion, cfg, times)
    n = len(gyro)
    gyro = gyro + np.asarray(cfg.gyro_bias) + cfg.gyro_noise * rng.standard_normal((n, 3))
    acc = acc + np.asarray(cfg.accel_bias) + cfg.accel_noise * rng.standard_normal((n, 3))
    return gyro, acc
