"""Drive a vehicle along a terrain world's route: the true 6-DoF trajectory of ``base_link``.

The path in the plane is the route curve; the speed starts at 0, rises at ``max_accel`` to the
cruise speed and drops in turns (``v² · |curvature| ≤ max_lateral_accel``, smoothed along the
path so the vehicle brakes before a turn). Yaw is the path heading. Height, roll and pitch
follow the ground under the four wheels (a plane through their contact heights), smoothed over
``suspension_time``. ``base_link`` is the axle centre, ``wheel_radius`` above the contact.

The trajectory is sampled at ``rate``; :meth:`TerrainMotion.pose_at` interpolates linearly
between samples (positions and roll/pitch/unwrapped yaw), which is the truth every sensor uses.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numba import njit
from scipy.ndimage import gaussian_filter1d

from surveyor.core.arrays import F64
from surveyor.sim.config3d import VehicleConfig
from surveyor.sim.terrain_world import TerrainWorld


def rpy_matrices(rpy: F64) -> F64:
    """Rotation matrices ``(N, 3, 3)`` of ``Rz(yaw) Ry(pitch) Rx(roll)`` for rows ``rpy``."""
    rpy = np.asarray(rpy, dtype=np.float64).reshape(-1, 3)
    cr, sr = np.cos(rpy[:, 0]), np.sin(rpy[:, 0])
    cp, sp = np.cos(rpy[:, 1]), np.sin(rpy[:, 1])
    cy, sy = np.cos(rpy[:, 2]), np.sin(rpy[:, 2])
    r = np.empty((len(rpy), 3, 3))
    r[:, 0, 0] = cy * cp
    r[:, 0, 1] = cy * sp * sr - sy * cr
    r[:, 0, 2] = cy * sp * cr + sy * sr
    r[:, 1, 0] = sy * cp
    r[:, 1, 1] = sy * sp * sr + cy * cr
    r[:, 1, 2] = sy * sp * cr - cy * sr
    r[:, 2, 0] = -sp
    r[:, 2, 1] = cp * sr
    r[:, 2, 2] = cp * cr
    return r


@dataclass(slots=True)
class TerrainMotion:
    dt: float
    t: F64  # (N,) seconds from the start
    position: F64  # (N, 3) base_link in the world frame
    rpy: F64  # (N, 3) roll, pitch, yaw (yaw unwrapped)
    distance: F64  # (N,) arc length driven

    @property
    def duration(self) -> float:
        return float(self.t[-1])

    def pose_at(self, t: F64) -> tuple[F64, F64]:
        """``(positions (M, 3), rotations (M, 3, 3))`` of base_link at times ``t``."""
        t = np.atleast_1d(np.asarray(t, dtype=np.float64)).reshape(-1)
        f = np.clip(t / self.dt, 0.0, len(self.t) - 1.0)
        k = np.minimum(np.floor(f).astype(np.int64), len(self.t) - 2)
        a = (f - k)[:, None]
        pos = self.position[k] * (1 - a) + self.position[k + 1] * a
        rpy = self.rpy[k] * (1 - a) + self.rpy[k + 1] * a
        return pos, rpy_matrices(rpy)

    def matrices_at(self, t: F64, offset: F64 | None = None) -> F64:
        """``(M, 4, 4)`` poses at ``t``, of a frame at ``offset`` in base_link when given."""
        pos, rot = self.pose_at(t)
        out = np.tile(np.eye(4), (len(pos), 1, 1))
        out[:, :3, :3] = rot
        out[:, :3, 3] = pos
        if offset is not None:
            out[:, :3, 3] += rot @ np.asarray(offset, dtype=np.float64)
        return out


@njit(cache=True)
def _integrate_speed(v_limit, ds_grid, v0_max, accel, dt, n):  # type: ignore[no-untyped-def]
    """Arc length and speed at each of ``n`` steps: accelerate up to the local limit."""
    s = np.zeros(n)
    v = np.zeros(n)
    m = v_limit.shape[0]
    for k in range(1, n):
        idx = min(int(s[k - 1] / ds_grid), m - 1)
        v[k] = min(v[k - 1] + accel * dt, v_limit[idx], v0_max)
        s[k] = s[k - 1] + 0.5 * (v[k - 1] + v[k]) * dt
    return s, v


def _speed_limits(world: TerrainWorld, cfg: VehicleConfig, laps: int, ds: float) -> F64:
    """Allowed speed on a grid of arc lengths (``ds`` apart) covering ``laps`` laps."""
    s = np.arange(0.0, laps * world.route.length + ds, ds)
    kappa = np.abs(world.route.curvature(s))
    v = np.minimum(cfg.speed, np.sqrt(cfg.max_lateral_accel / np.maximum(kappa, 1e-9)))
    # braking ahead of turns: take the minimum over the next few metres, then smooth
    ahead = int(round(2.0 / ds))
    padded = np.concatenate([v, np.full(ahead, v[-1])])
    windows = np.lib.stride_tricks.sliding_window_view(padded, ahead + 1)
    return gaussian_filter1d(windows.min(axis=1), sigma=1.0 / ds, mode="nearest")


def _ground_attitude(world: TerrainWorld, cfg: VehicleConfig, xy: F64, yaw: F64) -> F64:
    """``(N, 3)`` z, roll, pitch of the plane through the four wheel contacts."""
    c, s = np.cos(yaw), np.sin(yaw)
    half_l, half_w = cfg.wheelbase / 2, cfg.track_width / 2
    h = {}
    for name, (fx, fy) in {
        "fl": (half_l, half_w),
        "fr": (half_l, -half_w),
        "rl": (-half_l, half_w),
        "rr": (-half_l, -half_w),
    }.items():
        h[name] = world.height_at(xy[:, 0] + c * fx - s * fy, xy[:, 1] + s * fx + c * fy)
    z = (h["fl"] + h["fr"] + h["rl"] + h["rr"]) / 4
    front, rear = (h["fl"] + h["fr"]) / 2, (h["rl"] + h["rr"]) / 2
    left, right = (h["fl"] + h["rl"]) / 2, (h["fr"] + h["rr"]) / 2
    pitch = -np.arctan2(front - rear, cfg.wheelbase)  # nose up is negative pitch (about +y)
    roll = np.arctan2(left - right, cfg.track_width)
    return np.column_stack([z, roll, pitch])


def drive_terrain(world: TerrainWorld, cfg: VehicleConfig, duration: float | None) -> TerrainMotion:
    """The true motion for ``duration`` seconds (default: until one lap is done)."""
    dt = 1.0 / cfg.rate
    ds = 0.05
    lap_time = 2.0 * world.route.length / min(cfg.speed, cfg.max_lateral_accel**0.5) + 10.0
    horizon = duration if duration is not None else lap_time
    laps = int(np.ceil(horizon * cfg.speed / world.route.length)) + 1
    limits = _speed_limits(world, cfg, laps, ds)
    n = int(np.floor(horizon / dt + 1e-9)) + 1
    s, _ = _integrate_speed(limits, ds, cfg.speed, cfg.max_accel, dt, n)
    if duration is None:  # one lap: stop at the first sample past the start line
        n = int(np.searchsorted(s, world.route.length)) + 1
        s = s[: min(n, len(s))]
        n = len(s)
    t = dt * np.arange(n)
    xy = world.route.point(s)
    yaw = np.unwrap(world.route.heading(s))
    att = _ground_attitude(world, cfg, xy, yaw)
    if cfg.suspension_time > 0:
        att = gaussian_filter1d(att, sigma=cfg.suspension_time / dt, axis=0, mode="nearest")
    pos = np.column_stack([xy, att[:, 0] + cfg.wheel_radius])
    rpy = np.column_stack([att[:, 1], att[:, 2], yaw])
    return TerrainMotion(dt=dt, t=t, position=pos, rpy=rpy, distance=s)
