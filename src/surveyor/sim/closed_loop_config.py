"""Options of the closed-loop simulator's robot, and presets for the BARN Jackal and its LiDAR."""

from __future__ import annotations

import math

from pydantic import BaseModel, ConfigDict, Field

from surveyor.sim.config import LidarConfig, OdometryConfig, RobotConfig


class ClosedLoopRobot(BaseModel):
    """A commanded robot: its drive's limits, the footprint it collides with, its odometry."""

    model_config = ConfigDict(extra="forbid")

    # kind and limits of the drive; ``speed`` is the top forward speed here, ``max_accel``,
    # ``max_yaw_rate`` / ``max_yaw_accel`` (differential drive) and ``wheelbase``,
    # ``max_steering`` / ``max_steering_rate`` (Ackermann) bound what a command achieves; the
    # route-following fields (lookahead, rate, lateral acceleration) are not used
    drive: RobotConfig = Field(default_factory=RobotConfig)
    # top reverse speed (m/s, as a positive number); 0 forbids driving backwards
    max_reverse_speed: float = Field(0.5, ge=0)
    # footprint rectangle: length along the heading and width (m)
    length: float = Field(0.508, gt=0)
    width: float = Field(0.430, gt=0)
    # how far the footprint's centre lies ahead of base_link (m; negative: behind)
    footprint_offset: float = 0.0
    # errors of the wheel odometry integrated from the executed motion (the per-wheel or speed
    # and steering figures of the simulator's odometry section); None: exact odometry
    odometry: OdometryConfig | None = None


def jackal_robot(odometry: OdometryConfig | None = None) -> ClosedLoopRobot:
    """Clearpath Jackal as the BARN challenge drives it: 0.508 × 0.430 m, up to 2 m/s."""
    drive = RobotConfig(
        kind="diff_drive",
        speed=2.0,
        max_accel=2.0,
        max_yaw_rate=3.14,
        max_yaw_accel=6.0,
        track_width=0.37559,
        wheel_radius=0.098,
    )
    return ClosedLoopRobot(drive=drive, max_reverse_speed=2.0, odometry=odometry)


def hokuyo_ust10lx(range_noise: float = 0.01) -> LidarConfig:
    """Hokuyo UST-10LX as mounted on the BARN Jackal: 270° in 0.25° steps (1081 beams), 10 m,
    0.065 m behind base_link, 40 Hz."""
    return LidarConfig(
        beams=1081,
        fov=math.radians(270.0),
        min_range=0.06,
        max_range=10.0,
        range_noise=range_noise,
        dropout_prob=0.0,
        no_return_value="inf",
        rate=40.0,
        offset=(-0.065, 0.0, 0.0),
    )
