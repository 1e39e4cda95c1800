"""The kidnapped robot: teleported once, it keeps its wheel speeds and drives on from there.

At ``kidnap.at`` the pose jumps; the velocities, the steering angle and hence the wheel
encoders, the odometry integrated from them and the IMU carry on as if nothing happened (the
body-frame motion is continuous), so only the exteroceptive sensors (LiDAR, GPS) and the ground
truth see the jump. The controller then follows the route from the point nearest the new place.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np

from surveyor.core import se2
from surveyor.core.arrays import F64
from surveyor.sim.config import KidnapConfig, RobotConfig
from surveyor.sim.robots import (
    DriveState,
    Motion,
    drive_from,
    motion_from,
    project_on_path,
)
from surveyor.sim.route import Path


@dataclass(slots=True, frozen=True)
class KidnapEvent:
    time: float  # s from the start: the first sample at the new pose
    before: F64  # (3,) pose the robot was taken from
    after: F64  # (3,) pose it was put down at
    s_before: float  # route progress (m along the driven path) before and after
    s_after: float

    @property
    def distance(self) -> float:
        return float(np.linalg.norm(self.after[:2] - self.before[:2]))

    def as_dict(self, start_time: float) -> dict[str, Any]:
        return {
            "stamp": float(start_time + self.time),
            "time_from_start": float(self.time),
            "from": [float(v) for v in self.before],
            "to": [float(v) for v in self.after],
            "jump_m": self.distance,
            "jump_yaw_rad": float(se2.wrap_angle(self.after[2] - self.before[2])),
            "route_progress_from_m": self.s_before,
            "route_progress_to_m": self.s_after,
        }


def _columns(path: Path) -> tuple[F64, F64]:
    return np.ascontiguousarray(path.points[:, 0]), np.ascontiguousarray(path.points[:, 1])


def _pose_on_path(path: Path, s: float) -> F64:
    """The path point at arc length ``s``, facing along the path (its last leg at the end)."""
    a, b = (s, s + 0.5) if s + 0.5 <= path.length else (max(s - 0.5, 0.0), s)
    here, p0, p1 = _points_at(path, np.array([s, a, b]))
    return np.array([here[0], here[1], float(np.arctan2(p1[1] - p0[1], p1[0] - p0[0]))])


def _farthest(path: Path, lap: float, closed: bool, s_now: float, here: F64) -> float:
    """The route progress of the point farthest from ``here`` among those a quarter to three
    quarters of a lap ahead (an open route: anywhere a quarter of its length away)."""
    if closed:
        s = s_now + np.arange(0.25 * lap, 0.75 * lap, 0.25)
        wrapped = s - lap  # the same places one lap earlier on the unrolled path
        s = np.where((s > path.length - 1.0) & (wrapped >= 0.0), wrapped, s)
    else:
        s = np.arange(0.0, path.length, 0.25)
        s = s[np.abs(s - s_now) >= 0.25 * lap]
    s = np.clip(s, 0.0, path.length)
    if len(s) == 0:
        return s_now
    xy = _points_at(path, s)
    return float(s[np.argmax(np.linalg.norm(xy - here[:2], axis=1))])


def _points_at(path: Path, s: F64) -> F64:
    return np.column_stack(
        [np.interp(s, path.s, path.points[:, 0]), np.interp(s, path.s, path.points[:, 1])]
    )


def target(
    path: Path, lap: float, closed: bool, now: F64, s_now: float, to: F64 | None
) -> tuple[F64, float]:
    """The pose the robot is put at and the route progress the controller resumes from.

    Default: on the route, as far as possible from pose ``now``, facing along the route. A given
    pose resumes at the nearest route point ahead, within one lap.
    """
    px, py = _columns(path)
    if to is None:
        s = _farthest(path, lap, closed, s_now, now)
        return _pose_on_path(path, s), s
    pose = np.asarray(to, dtype=np.float64)
    s = project_on_path(px, py, path.s, pose[0], pose[1], s_now, s_now + lap)
    if closed and path.length - s_now < lap:  # not a whole lap left ahead: look behind too
        back = project_on_path(px, py, path.s, pose[0], pose[1], s_now - lap, s_now)
        if _gap(path, back, pose) < _gap(path, s, pose) - 1e-9:
            s = back
    return pose, s


def _gap(path: Path, s: float, pose: F64) -> float:
    xy = _points_at(path, np.array([s]))[0]
    return float(np.hypot(xy[0] - pose[0], xy[1] - pose[1]))


def drive_kidnapped(
    path: Path,
    start: F64,
    cfg: RobotConfig,
    duration: float | None,
    kidnap: KidnapConfig,
    lap: float,
    closed: bool,
) -> tuple[Motion, KidnapEvent]:
    """Drive ``path`` until ``kidnap.at``, teleport, drive on; one Motion with the jump."""
    first, state = drive_from(path, start, cfg, kidnap.at)
    t_jump = first.duration
    before = first.pose[-1].copy()
    to = None if kidnap.to is None else np.asarray(kidnap.to, dtype=np.float64)
    after, s_after = target(path, lap, closed, before, state.s, to)
    resumed = DriveState(state.v, state.w, state.steer, s_after)
    rest = None if duration is None else max(duration - t_jump, 0.0)
    second, _ = drive_from(path, after, cfg, rest, resumed)
    # the last sample of the first leg is where the second starts (the jump)
    motion = motion_from(
        cfg.kind,
        first.dt,
        np.vstack([first.pose[:-1], second.pose]),
        np.concatenate([first.v[:-1], second.v]),
        np.concatenate([first.w[:-1], second.w]),
        np.concatenate([first.steer[:-1], second.steer]),
        np.concatenate([first.accel[:-1], second.accel]),
    )
    return motion, KidnapEvent(t_jump, before, after, state.s, float(s_after))
