"""Configuration of the 3D simulator: one pydantic model per section, overridable by ``--set``.

Rates are Hz, lengths metres, times seconds. Angles are degrees where a datasheet gives them
in degrees (beam elevations, azimuth step), radians otherwise. Offsets ``(x, y, z)`` place a
sensor in ``base_link``. Noise figures are one standard deviation.
"""

from __future__ import annotations

from pydantic import BaseModel, ConfigDict, Field, model_validator


class _Section(BaseModel):
    model_config = ConfigDict(extra="forbid")


class VehicleConfig(_Section):
    speed: float = Field(1.2, gt=0, description="cruise speed on straights (m/s)")
    max_accel: float = Field(0.5, gt=0, description="start-up acceleration (m/s^2)")
    max_lateral_accel: float = Field(
        0.6, gt=0, description="slows down in turns so that v^2 * curvature stays below this"
    )
    wheelbase: float = Field(0.8, gt=0, description="front-rear axle distance: pitch follows it")
    track_width: float = Field(0.6, gt=0, description="left-right wheel distance: roll follows it")
    wheel_radius: float = Field(
        0.15, gt=0, description="height of base_link (the axle centre) above the ground contact"
    )
    suspension_time: float = Field(
        0.05,
        ge=0,
        description="std (s) of the smoothing of z, roll and pitch: a curb is a short bump, "
        "not a jump, so the IMU sees finite accelerations",
    )
    rate: float = Field(1000.0, gt=0, description="rate (Hz) the true trajectory is sampled at")


class SpinningLidarConfig(_Section):
    enabled: bool = True
    topic: str = "/points"
    frame_id: str = Field("lidar", description="frame of the points (the sensor at each time)")
    rate: float = Field(10.0, gt=0, description="rotations per second; one sweep per rotation")
    rings: int = Field(16, ge=1, description="beams stacked in elevation (ring 0 = lowest)")
    elevation_min: float = Field(-15.0, ge=-89, le=89, description="lowest beam (deg)")
    elevation_max: float = Field(15.0, ge=-89, le=89, description="highest beam (deg)")
    azimuth_step: float = Field(
        0.4, gt=0, le=10, description="degrees turned between firings (VLP-16: 0.2 at 10 Hz)"
    )
    min_range: float = Field(0.5, ge=0, description="closer returns are dropped (m)")
    max_range: float = Field(100.0, gt=0, description="farther surfaces give no return (m)")
    range_noise: float = Field(0.015, ge=0, description="range noise std (m)")
    motion_distortion: bool = Field(
        True, description="cast each firing from the pose at its own time (a real sweep)"
    )
    offset: tuple[float, float, float] = Field(
        (0.0, 0.0, 1.2), description="sensor position in base_link (m), axes aligned"
    )


class TiltedLidarConfig(_Section):
    enabled: bool = True
    topic: str = "/scan_tilted"
    frame_id: str = "laser_tilted"
    rate: float = Field(40.0, gt=0, description="scans per second (one mirror turn each)")
    fov: float = Field(270.0, gt=0, le=360, description="field of view (deg), centred ahead")
    angle_step: float = Field(0.5, gt=0, le=10, description="degrees between beams")
    pitch: float = Field(
        20.0, ge=-89, le=89, description="downward tilt of the scan plane (deg): sees the ground"
    )
    min_range: float = Field(0.05, ge=0)
    max_range: float = Field(30.0, gt=0)
    range_noise: float = Field(0.01, ge=0, description="range noise std (m)")
    offset: tuple[float, float, float] = Field(
        (0.35, 0.0, 0.35), description="sensor position in base_link (m)"
    )


class Imu3dConfig(_Section):
    enabled: bool = True
    topic: str = "/imu"
    frame_id: str = "imu"
    rate: float = Field(200.0, gt=0, description="samples per second")
    gyro_noise: float = Field(0.002, ge=0, description="rad/s per sample")
    gyro_bias: tuple[float, float, float] = Field(
        (0.0005, -0.0003, 0.001), description="constant gyro bias (rad/s)"
    )
    accel_noise: float = Field(0.02, ge=0, description="m/s^2 per sample")
    accel_bias: tuple[float, float, float] = Field(
        (0.01, -0.01, 0.02), description="constant accelerometer bias (m/s^2)"
    )
    gravity: float = Field(9.80665, gt=0, description="an accelerometer at rest reads +g up")
    offset: tuple[float, float, float] = Field(
        (0.1, 0.0, 0.1), description="IMU position in base_link (m), axes aligned"
    )


class Clock3dConfig(_Section):
    start_time: float = Field(
        1.7e9, ge=0, description="true time (s) of the first sample: a plausible epoch stamp"
    )


class Sim3dConfig(_Section):
    vehicle: VehicleConfig = Field(default_factory=VehicleConfig)
    lidar: SpinningLidarConfig = Field(default_factory=SpinningLidarConfig)
    tilted: TiltedLidarConfig = Field(default_factory=TiltedLidarConfig)
    imu: Imu3dConfig = Field(default_factory=Imu3dConfig)
    clock: Clock3dConfig = Field(default_factory=Clock3dConfig)
    duration: float | None = Field(
        None, gt=0, description="seconds of robot time; default: the world's route once"
    )
    occupancy_resolution: float = Field(
        0.1, gt=0, description="voxel size (m) of the true occupancy written beside the log"
    )
    sweeps_per_batch: int = Field(
        8, ge=1, description="sweeps cast per kernel call (memory against call overhead)"
    )

    @model_validator(mode="after")
    def _check(self) -> Sim3dConfig:
        if self.lidar.elevation_min > self.lidar.elevation_max:
            raise ValueError("lidar.elevation_min must not exceed lidar.elevation_max")
        for name, sensor in (("lidar", self.lidar), ("tilted", self.tilted)):
            if sensor.min_range >= sensor.max_range:
                raise ValueError(f"{name}.min_range must be below {name}.max_range")
        return self
