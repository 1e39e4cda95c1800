"""Wheel measurements and the wheel odometry integrated from them (so it drifts).

The wheels are measured at the odometry rate. Each interval's true wheel travel gets a scale
error (a wrong wheel radius), a bias and white noise (slip); bias and noise act only while
the robot moves, so a parked robot's encoders stay still. Odometry integrates the measured
travel with the nominal geometry; the raw wheel topic (encoder ticks or speed + steering)
samples the same measured signal, so both tell the same story.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from surveyor.core.arrays import F64
from surveyor.sim.config import OdometryConfig, RobotConfig
from surveyor.sim.robots import Motion, arc


@dataclass(slots=True)
class WheelMeasurements:
    times: F64  # (N,) true seconds from the start, times[0] = 0
    left: F64 | None  # (N,) cumulative measured wheel travel (m), differential drive
    right: F64 | None
    speed: F64 | None  # (N,) measured speed over the interval ending here, Ackermann
    steering: F64 | None  # (N,) measured steering angle, Ackermann
    odom: F64  # (N, 3) integrated odometry pose in the odom frame (starts at zero)
    odom_v: F64  # (N,) linear velocity over the interval ending here
    odom_w: F64  # (N,) angular velocity over the interval ending here


def _integrate(ds: F64, dth: F64) -> F64:
    """Poses after each of a chain of arcs, starting at the origin (vectorised)."""
    th_prev = np.concatenate([[0.0], np.cumsum(dth)[:-1]])
    steps = arc(np.column_stack([np.zeros_like(ds), np.zeros_like(ds), th_prev]), ds, dth)
    xy = np.cumsum(steps[:, :2], axis=0)
    th = np.cumsum(dth)
    return np.column_stack([xy, np.arctan2(np.sin(th), np.cos(th))])


def measure_wheels(
    motion: Motion, robot: RobotConfig, cfg: OdometryConfig, rng: np.random.Generator
) -> WheelMeasurements:
    n = int(np.floor(motion.duration * cfg.rate + 1e-9)) + 1
    times = np.arange(n) / cfg.rate
    dt = np.diff(times)
    noise = rng.standard_normal((2, n - 1))
    if robot.kind == "diff_drive":
        d_l, d_r = motion.wheel_distances_at(times, robot.track_width)
        inc = np.stack([np.diff(d_l), np.diff(d_r)])
        moving = (np.abs(inc) > 1e-12).any(axis=0)
        scale = 1.0 + np.asarray(cfg.wheel_scale_error)[:, None]
        bias = np.asarray(cfg.wheel_bias)[:, None]
        meas = scale * inc + (bias + cfg.wheel_noise * noise) * dt * moving
        ds = meas.mean(axis=0)
        dth = (meas[1] - meas[0]) / robot.track_width
        left = np.concatenate([[0.0], np.cumsum(meas[0])])
        right = np.concatenate([[0.0], np.cumsum(meas[1])])
        speed = steering = None
    else:
        inc = np.diff(motion.distance_at(times))
        moving = np.abs(inc) > 1e-12
        ds = (1.0 + cfg.speed_scale_error) * inc
        ds += (cfg.speed_bias + cfg.speed_noise * noise[0]) * dt * moving
        steer_true = motion.sample(motion.steer, times)
        steer_noise = cfg.steering_noise * rng.standard_normal(n)
        steering = steer_true + cfg.steering_bias + steer_noise
        # the steering reading at the end of each interval stands for the whole interval
        dth = ds * np.tan(steering[1:]) / robot.wheelbase
        speed = np.concatenate([[0.0], ds / dt])
        left = right = None
    odom = np.vstack([np.zeros((1, 3)), _integrate(ds, dth)])
    odom_v = np.concatenate([[0.0], ds / dt])
    odom_w = np.concatenate([[0.0], dth / dt])
    return WheelMeasurements(times, left, right, speed, steering, odom, odom_v, odom_w)


def ticks_at(meas: WheelMeasurements, t: F64, robot: RobotConfig, ticks_per_rev: int) -> F64:
    """Encoder counts ``(len(t), 2)`` (left, right) at true times ``t``."""
    assert meas.left is not None and meas.right is not None
    per_metre = ticks_per_rev / (2 * np.pi * robot.wheel_radius)
    left = np.interp(t, meas.times, meas.left) * per_metre
    right = np.interp(t, meas.times, meas.right) * per_metre
    return np.floor(np.column_stack([left, right]))
