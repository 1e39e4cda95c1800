"""Synthetic 3D scenes for the LiDAR odometry tests: a street (gently rolling ground, two
walls, poles), and sweeps of it taken by a sensor moving at constant velocity."""

from __future__ import annotations

import numpy as np

from surveyor.mapping3d.se3_kernels import se3_exp, se3_log


def street(rng: np.random.Generator, n_ground: int = 30000, n_pole: int = 200) -> np.ndarray:
    """Points (M, 3) on a 120 m x 24 m street: rolling ground, walls at y = ±12 m, 40 poles,
    30 boxes."""
    x = rng.uniform(-60, 60, n_ground)
    y = rng.uniform(-12, 12, n_ground)
    ground = np.stack([x, y, 0.15 * np.sin(x / 4.0) * np.cos(y / 5.0)], axis=1)
    wx = rng.uniform(-60, 60, 2 * n_ground // 3)
    wz = rng.uniform(0, 6, wx.size)
    wy = np.where(rng.random(wx.size) < 0.5, -12.0, 12.0) + 0.2 * np.sin(wx / 2.0)
    walls = np.stack([wx, wy, wz], axis=1)
    centres = np.stack([rng.uniform(-60, 60, 40), rng.uniform(-10, 10, 40)], axis=1)
    a = rng.uniform(0, 2 * np.pi, (40, n_pole))
    h = rng.uniform(0, 4, (40, n_pole))
    poles = np.stack(
        [centres[:, :1] + 0.3 * np.cos(a), centres[:, 1:] + 0.3 * np.sin(a), h], axis=-1
    ).reshape(-1, 3)
    return np.concatenate([ground, walls, poles, _boxes(rng, 30, 400)])


def _boxes(rng: np.random.Generator, count: int, per_box: int) -> np.ndarray:
    """Points on the vertical faces of ``count`` boxes (cars, kiosks) along the street."""
    out = []
    for _ in range(count):
        cx, cy = rng.uniform(-58, 58), rng.choice([-1.0, 1.0]) * rng.uniform(4, 10)
        hx, hy, hz = rng.uniform(0.8, 3.0), rng.uniform(0.8, 2.0), rng.uniform(1.0, 3.0)
        u, v = rng.uniform(-1, 1, per_box), rng.uniform(0, 1, per_box)
        side = rng.integers(0, 4, per_box)
        x = np.where(side < 2, cx + hx * u, cx + np.where(side == 2, -hx, hx))
        y = np.where(side < 2, cy + np.where(side == 0, -hy, hy), cy + hy * u)
        out.append(np.stack([x, y, hz * v], axis=1))
    return np.concatenate(out)


def sweep(
    world: np.ndarray,
    pose: np.ndarray,
    sweep_motion: np.ndarray,
    rng: np.random.Generator,
    duration: float = 0.1,
    keep: float = 0.5,
    noise: float = 0.01,
    max_range: float = 50.0,
) -> tuple[np.ndarray, np.ndarray]:
    """(points in the sensor frame, times) of one sweep starting at ``pose`` and moving by
    ``sweep_motion`` over ``duration`` s; each point is seen at its azimuth's time."""
    local = (world - pose[:3, 3]) @ pose[:3, :3]
    near = np.linalg.norm(local, axis=1) < max_range
    pick = near & (rng.random(len(world)) < keep)
    local, pw = local[pick], world[pick]
    frac = (np.arctan2(local[:, 1], local[:, 0]) + np.pi) / (2 * np.pi)
    xi = se3_log(np.ascontiguousarray(sweep_motion, dtype=np.float64))
    out = np.empty_like(pw)
    for b in range(64):  # poses per 1/64 of the sweep: fine enough for the distortion
        sel = (frac >= b / 64) & (frac < (b + 1) / 64)
        t = pose @ se3_exp(xi * (b + 0.5) / 64)
        out[sel] = (pw[sel] - t[:3, 3]) @ t[:3, :3]
    frac = (np.floor(frac * 64) + 0.5) / 64
    out += rng.normal(0, noise, out.shape)
    return out, frac * duration


def motion(forward: float, yaw_deg: float, up: float = 0.0) -> np.ndarray:
    """A motion increment: ``forward`` (m) along x, ``up`` (m) along z, turning ``yaw_deg``."""
    return se3_exp(np.array([forward, 0.0, up, 0.0, 0.0, np.radians(yaw_deg)]))
