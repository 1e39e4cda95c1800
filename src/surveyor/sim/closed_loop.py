"""A stepping simulator for navigation in the loop: command, step, scan, check for contact.

Each :meth:`ClosedLoopSim.step` holds a command over ``dt``: the executed velocities first move
towards the command within the drive's limits, then the robot follows the exact arc of those
velocities (as :mod:`surveyor.sim.robots` integrates). Commands are

- differential drive: ``(v, w)`` m/s and rad/s; ``|w| ≤ max_yaw_rate``, ``dv/dt ≤ max_accel``,
  ``dw/dt ≤ max_yaw_accel``;
- Ackermann: ``(speed, steering angle)``; ``|δ| ≤ max_steering``, ``dδ/dt ≤ max_steering_rate``,
  yaw rate ``v · tan δ / wheelbase`` (base_link on the rear axle, as in ``robots.py``).

Speeds stay within ``[-max_reverse_speed, drive.speed]``. There is no contact physics: touching
an obstacle is reported (:meth:`collided`, :attr:`collision_time`), the robot is not stopped.

The LiDAR scans at the current pose (no motion distortion) through its mount offset, against
wall segments and circles exactly, then adds Gaussian range noise and dropouts; beams with
nothing within ``max_range`` report the configured no-return value. Wheel odometry integrates
the executed velocities as the wheels would measure them (scale, bias and noise of the robot's
``odometry`` options); it starts at the start pose, so without errors it equals the truth.
"""

from __future__ import annotations

import math

import numpy as np
from numpy.typing import ArrayLike

from surveyor.core import se2
from surveyor.core.arrays import F32, F64
from surveyor.core.errors import ConfigError
from surveyor.sim.closed_loop_config import ClosedLoopRobot
from surveyor.sim.config import LidarConfig
from surveyor.sim.lidar import beam_angles
from surveyor.sim.lidar_circles import scan_world
from surveyor.sim.obstacle_geometry import footprint_corners, polygon_hits
from surveyor.sim.obstacle_world import ObstacleWorld


def _arc(pose: F64, v: float, w: float, dt: float) -> F64:
    """The pose after ``dt`` at constant ``(v, w)`` (exact circular arc)."""
    half = 0.5 * w * dt
    chord = 1.0 - half * half / 6.0 if abs(half) < 1e-9 else math.sin(half) / half
    x = pose[0] + v * dt * chord * math.cos(pose[2] + half)
    y = pose[1] + v * dt * chord * math.sin(pose[2] + half)
    th = pose[2] + w * dt
    return np.array([x, y, math.atan2(math.sin(th), math.cos(th))])


def _toward(value: float, target: float, step: float) -> float:
    return value + min(max(target - value, -step), step)


class ClosedLoopSim:
    """One robot in a world of ``segments (M, 4)`` and ``circles (N, 3)``, stepped by ``dt``."""

    def __init__(
        self,
        segments: ArrayLike,
        circles: ArrayLike,
        robot: ClosedLoopRobot,
        lidar_config: LidarConfig,
        dt: float,
        seed: int = 0,
        start: ArrayLike = (0.0, 0.0, 0.0),
    ) -> None:
        if not (math.isfinite(dt) and dt > 0):
            raise ConfigError(f"closed-loop dt must be a positive number of seconds, got {dt}")
        start_pose = np.asarray(start, dtype=np.float64).reshape(-1)
        if start_pose.shape != (3,) or not np.isfinite(start_pose).all():
            raise ConfigError(f"start pose must be three finite numbers (x, y, yaw), got {start}")
        world = ObstacleWorld(np.asarray(segments), np.asarray(circles))
        self.segments = world.segments
        self.circles = world.circles
        self.robot = robot
        self.lidar = lidar_config
        self.dt = float(dt)
        self._rng = np.random.default_rng(seed)
        self._pose = start_pose.copy()
        self._odom = start_pose.copy()
        self._v = 0.0
        self._w = 0.0
        self._steer = 0.0
        self._time = 0.0
        self._steps = 0
        self._angle_min, self._increment = beam_angles(lidar_config)
        self._collided = self._touching()
        self.collision_time: float | None = 0.0 if self._collided else None

    @classmethod
    def from_world(
        cls,
        world: ObstacleWorld,
        robot: ClosedLoopRobot,
        lidar_config: LidarConfig,
        dt: float,
        seed: int = 0,
        start: ArrayLike = (0.0, 0.0, 0.0),
    ) -> ClosedLoopSim:
        return cls(world.segments, world.circles, robot, lidar_config, dt, seed, start)

    # --- state ---------------------------------------------------------------------------------

    @property
    def pose(self) -> F64:
        """True pose ``(x, y, yaw)`` of base_link in the map frame."""
        return self._pose.copy()

    @property
    def velocity(self) -> F64:
        """Executed ``(v, w)``: forward speed (m/s) and yaw rate (rad/s) over the last step."""
        return np.array([self._v, self._w])

    @property
    def steering(self) -> float:
        """Executed steering angle (rad; zero for a differential drive)."""
        return self._steer

    @property
    def time(self) -> float:
        """Seconds simulated since the start."""
        return self._time

    @property
    def odom_pose(self) -> F64:
        """Wheel-odometry pose: the start pose plus the measured motion integrated."""
        return self._odom.copy()

    @property
    def laser_pose(self) -> F64:
        """Pose of the LiDAR in the map frame (base_link composed with the mount offset)."""
        return se2.compose(self._pose, np.asarray(self.lidar.offset, dtype=np.float64))

    @property
    def beam_angles(self) -> F64:
        """``(beams,)`` beam angles in the LiDAR frame (rad)."""
        return self._angle_min + self._increment * np.arange(self.lidar.beams)

    def footprint(self) -> F64:
        """``(4, 2)`` corners of the robot's footprint at the current pose."""
        r = self.robot
        return footprint_corners(self._pose, r.length, r.width, r.footprint_offset)

    # --- stepping ------------------------------------------------------------------------------

    def step(self, command: ArrayLike) -> None:
        """Hold ``command`` for ``dt``: ``(v, w)`` or, for Ackermann, ``(speed, steering)``."""
        cmd = np.asarray(command, dtype=np.float64).reshape(-1)
        if cmd.shape != (2,) or not np.isfinite(cmd).all():
            raise ConfigError(f"a command is two finite numbers, got {command!r}")
        d = self.robot.drive
        dt = self.dt
        v_cmd = min(max(float(cmd[0]), -self.robot.max_reverse_speed), d.speed)
        self._v = _toward(self._v, v_cmd, d.max_accel * dt)
        if d.kind == "diff_drive":
            w_cmd = min(max(float(cmd[1]), -d.max_yaw_rate), d.max_yaw_rate)
            self._w = _toward(self._w, w_cmd, d.max_yaw_accel * dt)
        else:
            s_cmd = min(max(float(cmd[1]), -d.max_steering), d.max_steering)
            self._steer = _toward(self._steer, s_cmd, d.max_steering_rate * dt)
            self._w = self._v * math.tan(self._steer) / d.wheelbase
        self._pose = _arc(self._pose, self._v, self._w, dt)
        v_meas, w_meas = self._measured()
        self._odom = _arc(self._odom, v_meas, w_meas, dt)
        self._steps += 1
        self._time = self._steps * dt
        self._collided = self._touching()
        if self._collided and self.collision_time is None:
            self.collision_time = self._time

    def _measured(self) -> tuple[float, float]:
        """The executed ``(v, w)`` as the wheel odometry measures it over this step."""
        o = self.robot.odometry
        if o is None:
            return self._v, self._w
        d = self.robot.drive
        # noise figures are per odometry sample; averaged over a step of dt they scale so the
        # integrated error matches sampling at ``o.rate``
        k = 1.0 / math.sqrt(max(o.rate * self.dt, 1e-12))
        n = self._rng.standard_normal(2)
        if d.kind == "diff_drive":
            half = d.track_width / 2
            left = self._v - self._w * half
            right = self._v + self._w * half
            left = left * (1 + o.wheel_scale_error[0]) + o.wheel_bias[0] + o.wheel_noise * k * n[0]
            right = (
                right * (1 + o.wheel_scale_error[1]) + o.wheel_bias[1] + o.wheel_noise * k * n[1]
            )
            return (left + right) / 2, (right - left) / d.track_width
        speed = self._v * (1 + o.speed_scale_error) + o.speed_bias + o.speed_noise * k * n[0]
        steer = self._steer + o.steering_bias + o.steering_noise * k * n[1]
        return speed, speed * math.tan(steer) / d.wheelbase

    # --- sensing -------------------------------------------------------------------------------

    def true_ranges(self) -> F64:
        """Exact ranges of a scan at the current pose (``inf`` beyond max range), no errors."""
        lp = self.laser_pose
        return scan_world(
            lp[:2],
            float(lp[2]) + self._angle_min,
            self._increment,
            self.lidar.beams,
            self.segments,
            self.circles,
            self.lidar.max_range,
        )

    def scan(self) -> F32:
        """A LiDAR scan at the current pose as the sensor reports it, ``(beams,)`` float32."""
        cfg = self.lidar
        true = self.true_ranges()
        # every random number drawn whatever the options, so options do not reshuffle the noise
        noise = self._rng.standard_normal(cfg.beams) * cfg.range_noise
        dropped = self._rng.random(cfg.beams) < cfg.dropout_prob
        hit = np.isfinite(true)
        no_return = {"inf": np.inf, "nan": np.nan, "max_range": cfg.max_range}[cfg.no_return_value]
        r = np.where(hit, np.maximum(true + noise, 0.0), no_return)
        r = np.where(dropped, np.nan if cfg.dropout_value == "nan" else cfg.max_range, r)
        return r.astype(np.float32)

    # --- contact -------------------------------------------------------------------------------

    def _touching(self) -> bool:
        return bool(polygon_hits(self.footprint(), self.segments, self.circles))

    def collided(self) -> bool:
        """Whether the footprint touches a wall segment or a circle at the current pose."""
        return self._collided
