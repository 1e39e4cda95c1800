"""Adapters from log messages to what the fusion filters take: the planar yaw rate (and
orientation yaw) of an IMU mounted any way round, and wheel samples from ``Odometry`` or raw
``WheelState`` messages. Unusable records are counted, never raised on."""

from __future__ import annotations

import math
from collections import Counter
from dataclasses import dataclass

import numpy as np

from surveyor.core import se2, se3
from surveyor.core.arrays import F64
from surveyor.core.messages import Imu, Message, Odometry, WheelState
from surveyor.odometry.fusion_config import FusionConfig

_AXES = {"x": 0, "y": 1, "z": 2}
NONFINITE_ODOM = "odometry with non-finite values"
NONFINITE_IMU = "imu with non-finite values"
ODOM_BACKWARDS = "odometry stamp not after the previous one"
VIRTUAL_IMU = "virtual imu (no measured rates)"


def finite_imu(m: Imu) -> bool:
    return bool(np.isfinite(m.angular_velocity).all() and np.isfinite(m.linear_acceleration).all())


class ImuPlanar:
    """Yaw rate (and orientation yaw) of a planar robot from an IMU mounted any way round.

    The up axis is the configured one or, with ``auto``, the mean accelerometer direction of
    the first ``gravity_samples`` messages (an accelerometer at rest reads +g up; the Husky's
    IMU has +y up). The yaw rate is the gyro projected on it; the orientation yaw is the world
    heading of a horizontal sensor axis, which turns with the base whatever the mount's yaw.
    """

    def __init__(self, up_axis: str = "auto", gravity_samples: int = 30) -> None:
        self.up: F64 | None = None
        self._acc_sum = np.zeros(3)
        self._acc_n = 0
        self._need = gravity_samples
        self._side: F64 | None = None
        if up_axis != "auto":
            v = np.zeros(3)
            v[_AXES[up_axis[-1]]] = -1.0 if up_axis.startswith("-") else 1.0
            self._set_up(v)

    def _set_up(self, up: F64) -> None:
        self.up = up / np.linalg.norm(up)
        # the sensor axis least aligned with up, made horizontal
        e = np.zeros(3)
        e[int(np.argmin(np.abs(self.up)))] = 1.0
        side = e - (e @ self.up) * self.up
        self._side = side / np.linalg.norm(side)

    def add(self, m: Imu, want_yaw: bool = True) -> tuple[float | None, float | None]:
        """``(yaw rate, orientation yaw)``; ``None`` where not (yet) available or wanted."""
        if self.up is None:
            a = np.asarray(m.linear_acceleration, dtype=np.float64)
            if np.linalg.norm(a) > 1.0:  # skip a zero/garbage reading
                self._acc_sum += a
                self._acc_n += 1
            if self._acc_n >= self._need:
                self._set_up(self._acc_sum)
            return None, None
        rate = float(np.asarray(m.angular_velocity, dtype=np.float64) @ self.up)
        yaw = None
        if want_yaw and m.orientation is not None and self._side is not None:
            h = se3.quat_to_matrix(m.orientation) @ self._side
            if math.hypot(h[0], h[1]) > 0.3:  # not pointing (near) vertical
                yaw = math.atan2(h[1], h[0])
        return rate, yaw


@dataclass(slots=True)
class WheelSample:
    stamp: float
    pose: F64  # (3,) odom frame, as the wheel odometry has it
    v: float
    w: float
    ds: float = 0.0  # signed distance driven since the previous sample (m)
    delta: F64 | None = None  # body-frame pose delta since the previous sample (pose_delta)
    dt: float = 0.0


class WheelInput:
    """Odometry / WheelState messages → :class:`WheelSample` (or ``None`` when skipped)."""

    def __init__(self, cfg: FusionConfig, kind: str, skipped: Counter[str]) -> None:
        self.source = cfg.input.wheel_source
        self.skipped = skipped
        self._odometer = None
        if kind == "WheelState":
            from surveyor.odometry.wheel_odometry import WheelOdometer

            self._odometer = WheelOdometer(cfg.wheels, cfg.input.wheel_integrator)
        self._prev: WheelSample | None = None

    @property
    def wheel_dropped(self) -> Counter[str]:
        return self._odometer.dropped if self._odometer is not None else Counter()

    def add(self, msg: Message) -> WheelSample | None:
        if isinstance(msg, WheelState):
            if self._odometer is None:
                return None
            odom = self._odometer.update(msg)
            if odom is None:
                return None
            msg = odom
        if not isinstance(msg, Odometry):
            return None
        vals = np.concatenate([msg.position, msg.orientation, msg.linear_velocity])
        if not (np.isfinite(vals).all() and np.isfinite(msg.angular_velocity).all()):
            self.skipped[NONFINITE_ODOM] += 1
            return None
        pose = msg.pose2d
        v, w = float(msg.linear_velocity[0]), float(msg.angular_velocity[2])
        prev = self._prev
        if prev is not None and msg.stamp <= prev.stamp:
            self.skipped[ODOM_BACKWARDS] += 1
            return None
        sample = WheelSample(msg.stamp, pose, v, w)
        if prev is not None:
            dt = msg.stamp - prev.stamp
            # WheelOdometer's twist is the mean over the interval; a robot's own is a sample
            mean_v = v if self._odometer is not None else 0.5 * (v + prev.v)
            sample.ds = mean_v * dt
            moved = bool(np.any(np.abs(pose - prev.pose) > 1e-12))
            use_delta = self.source == "pose_delta" or (
                self.source == "auto" and v == 0.0 and w == 0.0 and moved
            )
            if use_delta:
                sample.delta = se2.between(prev.pose, pose)
                sample.dt = msg.stamp - prev.stamp
                chord = math.hypot(sample.delta[0], sample.delta[1])
                arc = chord / float(np.sinc(sample.delta[2] / (2.0 * np.pi)))
                sample.ds = math.copysign(arc, sample.delta[0])
                sample.v = sample.ds / sample.dt
                sample.w = float(sample.delta[2]) / sample.dt
        elif self.source == "pose_delta":
            sample.v = sample.w = 0.0
        self._prev = sample
        return sample
