"""Simulator configuration: one pydantic model per section, every field overridable by ``--set``.

Rates are Hz, lengths metres, angles radians, times seconds. Offsets ``(x, y, yaw)`` place a
sensor in ``base_link``. Noise figures are one standard deviation.
"""

from __future__ import annotations

import math
from typing import Literal

from pydantic import BaseModel, ConfigDict, Field, model_validator


class _Section(BaseModel):
    model_config = ConfigDict(extra="forbid")


class RobotConfig(_Section):
    kind: Literal["diff_drive", "ackermann"] = "diff_drive"
    speed: float = Field(1.0, gt=0, description="cruise speed (m/s)")
    max_accel: float = Field(0.6, gt=0, description="longitudinal acceleration limit (m/s^2)")
    lookahead: float = Field(0.6, gt=0, description="pure-pursuit look-ahead distance (m)")
    rate: float = Field(200.0, gt=0, description="internal integration rate (Hz)")
    # differential drive
    wheel_radius: float = Field(0.1, gt=0)
    track_width: float = Field(0.5, gt=0)
    max_yaw_rate: float = Field(1.2, gt=0, description="rad/s")
    max_yaw_accel: float = Field(3.0, gt=0, description="rad/s^2")
    # Ackermann (base_link on the rear axle centre)
    wheelbase: float = Field(1.0, gt=0)
    max_steering: float = Field(0.5, gt=0, lt=math.pi / 2)
    max_steering_rate: float = Field(0.8, gt=0, description="rad/s")
    max_lateral_accel: float = Field(1.5, gt=0, description="m/s^2, slows down in curves")


class LidarConfig(_Section):
    enabled: bool = True
    topic: str = "/scan"
    frame_id: str = "laser"
    rate: float = Field(10.0, gt=0)
    beams: int = Field(360, ge=2)
    fov: float = Field(2 * math.pi, gt=0, le=2 * math.pi)
    min_range: float = Field(0.1, ge=0)
    max_range: float = Field(30.0, gt=0)
    range_noise: float = Field(0.01, ge=0)
    dropout_prob: float = Field(0.005, ge=0, le=1)
    dropout_value: Literal["nan", "max_range"] = "nan"
    no_return_value: Literal["inf", "nan", "max_range"] = "inf"
    motion_distortion: bool = Field(
        False, description="cast each beam from the pose at its own time (a rotating sensor)"
    )
    offset: tuple[float, float, float] = (0.2, 0.0, 0.0)


class OdometryConfig(_Section):
    enabled: bool = True
    topic: str = "/odom"
    frame_id: str = "odom"
    child_frame_id: str = "base_link"
    rate: float = Field(50.0, gt=0, description="wheel measurement and odometry rate")
    publish_tf: bool = True
    # differential drive: per-wheel (left, right) errors of the measured wheel speed
    wheel_scale_error: tuple[float, float] = (0.002, 0.0)
    wheel_bias: tuple[float, float] = (0.0, 0.0005)
    wheel_noise: float = Field(0.01, ge=0, description="m/s per sample")
    # Ackermann: measured rear-axle speed and steering angle
    speed_scale_error: float = 0.01
    speed_bias: float = 0.0
    speed_noise: float = Field(0.02, ge=0)
    steering_bias: float = 0.002
    steering_noise: float = Field(0.005, ge=0)
    # raw wheel topic: encoder ticks (diff drive) or speed + steering (Ackermann)
    wheels_enabled: bool = True
    wheels_topic: str | None = Field(None, description="default /wheel_ticks or /wheel_state")
    wheels_rate: float | None = Field(None, gt=0, description="default: the odometry rate")
    ticks_per_rev: int = Field(2048, ge=1)


class ImuConfig(_Section):
    enabled: bool = True
    topic: str = "/imu"
    frame_id: str = "imu"
    rate: float = Field(100.0, gt=0)
    gyro_noise: float = Field(0.002, ge=0, description="rad/s per sample")
    gyro_bias: tuple[float, float, float] = (0.0005, -0.0003, 0.001)
    accel_noise: float = Field(0.02, ge=0, description="m/s^2 per sample")
    accel_bias: tuple[float, float, float] = (0.01, -0.01, 0.02)
    gravity: float = 9.80665
    offset: tuple[float, float, float] = (0.0, 0.0, 0.0)


class GpsConfig(_Section):
    enabled: bool = False
    topic: str = "/gps/fix"
    frame_id: str = "gps"
    rate: float = Field(5.0, gt=0)
    origin: tuple[float, float, float] = Field(
        (48.137154, 11.576124, 520.0), description="latitude, longitude (deg), altitude (m)"
    )
    heading: float = Field(0.0, description="angle of the map x axis from east, CCW (rad)")
    horizontal_noise: float = Field(0.5, ge=0)
    vertical_noise: float = Field(1.0, ge=0)
    outages: list[tuple[float, float]] = Field(
        default_factory=list, description="[start, end] seconds from the start: no fixes"
    )
    offset: tuple[float, float, float] = (0.0, 0.0, 0.0)


class ClockOffsets(_Section):
    """Constant offsets (s) added to each sensor's header stamps; log times stay true."""

    lidar: float = 0.0
    odometry: float = 0.0
    wheels: float = 0.0
    imu: float = 0.0
    gps: float = 0.0


class ClockConfig(_Section):
    start_time: float = Field(1.7e9, ge=0, description="true time of the first sample (s)")
    offsets: ClockOffsets = Field(default_factory=ClockOffsets)


class KidnapConfig(_Section):
    """Teleport the robot once: the truth jumps, odometry, IMU and encoders do not notice."""

    at: float = Field(..., gt=0, description="seconds of robot time")
    to: tuple[float, float, float] | None = Field(
        None,
        description="new pose (x, y, yaw) near the route; default: the route point farthest "
        "away among those a quarter to three quarters of a lap ahead",
    )


ObstacleBox = tuple[float, float, float, float, float]  # cx, cy, w, h, yaw


class SimConfig(_Section):
    robot: RobotConfig = Field(default_factory=RobotConfig)
    lidar: LidarConfig = Field(default_factory=LidarConfig)
    odometry: OdometryConfig = Field(default_factory=OdometryConfig)
    imu: ImuConfig = Field(default_factory=ImuConfig)
    gps: GpsConfig = Field(default_factory=GpsConfig)
    clock: ClockConfig = Field(default_factory=ClockConfig)
    duration: float | None = Field(
        None, gt=0, description="seconds of robot time; default: the world's route once"
    )
    # obstacles the LiDAR sees but the world definition (hence a map of it) does not have
    obstacles: list[ObstacleBox] = Field(
        default_factory=list, description="boxes [cx, cy, w, h, yaw] (m, rad)"
    )
    random_obstacles: int = Field(
        0, ge=0, description="boxes of 0.3-0.8 m side placed from the seed, >= 1 m off the route"
    )
    people: int = Field(0, ge=0, description="person-sized octagons (0.45 m) placed the same way")
    kidnap: KidnapConfig | None = None

    @model_validator(mode="after")
    def _check(self) -> SimConfig:
        if self.lidar.min_range >= self.lidar.max_range:
            raise ValueError("lidar.min_range must be below lidar.max_range")
        for a, b in self.gps.outages:
            if b < a:
                raise ValueError(f"gps outage [{a}, {b}] ends before it starts")
        for box in self.obstacles:
            if box[2] <= 0 or box[3] <= 0:
                raise ValueError(f"obstacle {list(box)}: width and height must be positive")
        k = self.kidnap
        if k is not None and self.duration is not None and k.at >= self.duration:
            raise ValueError(f"kidnap.at {k.at} s is not before the end ({self.duration} s)")
        return self
