"""Options of the odometry fusion (``surveyor odometry``): one YAML file, every key overridable.

Noise figures are one standard deviation. Process noises are per √second (white-noise
densities): the variance added in a prediction of ``dt`` seconds is ``σ² dt``. Measurement
noises are used when a message carries no covariance (the core Odometry and Imu messages carry
none; a NavSatFix may) or an all-zero one.
"""

from __future__ import annotations

from typing import Literal

from pydantic import BaseModel, ConfigDict, Field

from surveyor.odometry.wheel_params import WheelParams

UpAxis = Literal["auto", "x", "y", "z", "-x", "-y", "-z"]


class _Section(BaseModel):
    model_config = ConfigDict(extra="forbid")


class FusionInputOptions(_Section):
    odom_topic: str | None = None  # Odometry or WheelState; default: first Odometry, else wheels
    imu_topic: str | None = None  # default: the first Imu topic
    gps_topic: str | None = None  # default: the first NavSatFix topic
    pose_topic: str | None = None  # absolute poses (SLAM/localization); never auto-detected
    # How an Odometry message becomes a wheel measurement: its twist (v, ω), or the delta of
    # consecutive poses divided by the time between them; "auto" uses the twist unless it is
    # exactly zero while the pose moved (logs that fill only the pose, e.g. converted CARMEN).
    wheel_source: Literal["auto", "twist", "pose_delta"] = "auto"
    # Messages are re-sorted by header stamp within this window (s of stamp time): topics are
    # recorded by receive time, a filter must see them by measurement time.
    reorder_window: float = Field(0.1, ge=0)
    # When a wheel reading applies: "interval" = it is the mean over the interval since the
    # previous one (pose deltas, the WheelOdometer's twist), fused at the interval's start;
    # "instant" = sampled at its stamp (a robot's own odometry twist); "auto" picks per source.
    wheel_timing: Literal["auto", "instant", "interval"] = "auto"
    # Integration method of the wheel odometer for WheelState logs (ticks / speed + steering).
    wheel_integrator: Literal["euler", "rk2", "exact"] = "exact"


class ProcessNoise(_Section):
    # Stands for the wheel odometry's systematic errors (scale, slip), which are not white: set
    # too small, the global filter grows so sure of its prediction that its gate rejects good
    # GPS fixes, and the GPS no longer corrects the drift.
    position: float = Field(0.1, ge=0, description="m/√s, model error of the xy prediction")
    heading: float = Field(0.005, ge=0, description="rad/√s")
    velocity: float = Field(1.0, ge=0, description="m/s/√s: unmodelled acceleration")
    yaw_rate: float = Field(1.0, ge=0, description="rad/s/√s: unmodelled yaw acceleration")
    accel: float = Field(2.0, ge=0, description="m/s²/√s (when acceleration is estimated)")
    gyro_bias: float = Field(1e-4, ge=0, description="rad/s/√s random walk of the gyro bias")


class InitialStd(_Section):
    position: float = Field(0.01, ge=0, description="m (odom frame: starts where odom starts)")
    heading: float = Field(0.01, ge=0)
    velocity: float = Field(1.0, ge=0)
    yaw_rate: float = Field(1.0, ge=0)
    accel: float = Field(1.0, ge=0)
    gyro_bias: float = Field(0.01, ge=0)


class MeasurementNoise(_Section):
    wheel_speed: float = Field(0.05, gt=0, description="m/s")
    # Large on purpose: skid-steer wheel yaw rates are off by tens of percent in turns (the
    # wheels slip sideways), so with an IMU the heading should follow the gyro.
    wheel_yaw_rate: float = Field(0.1, gt=0, description="rad/s")
    imu_yaw_rate: float = Field(0.01, gt=0, description="rad/s")
    imu_yaw: float = Field(0.05, gt=0, description="rad, orientation yaw (relative to its first)")
    gps_position: float = Field(2.0, gt=0, description="m, when the fix has no covariance")
    pose_position: float = Field(0.1, gt=0, description="m")
    pose_heading: float = Field(0.05, gt=0, description="rad")
    # A stationary robot (wheel |v|, |ω| below the thresholds) turns at zero rate: a
    # pseudo-measurement ω = 0 with zero_yaw_rate noise keeps the heading still at rest, and
    # the gyro samples taken then give its bias (imu.rest_bias). The thresholds sit above
    # the wheel noise of a parked robot, well below any real motion.
    zero_yaw_rate: float = Field(0.002, gt=0, description="rad/s")
    zero_speed_threshold: float = Field(0.01, ge=0, description="m/s")
    zero_yaw_rate_threshold: float = Field(0.02, ge=0, description="rad/s")


class GateOptions(_Section):
    enabled: bool = True
    probability: float = Field(0.999, gt=0, lt=1, description="chi-squared quantile")
    # Measurement types to gate (wheel, wheel_delta, imu_yaw_rate, imu_yaw, gps, pose,
    # zero_velocity); None gates every type.
    kinds: list[str] | None = None
    max_consecutive_rejections: int = Field(
        50, ge=0, description="then let one through (0: never): recovers after long outages"
    )


class FuseOptions(_Section):
    """Which inputs the filters use (each still needs its topic in the log)."""

    wheel_speed: bool = True
    # "auto": the wheel yaw rate only while no IMU yaw rate arrived in the last
    # imu_timeout seconds (before the IMU's up axis is known, in IMU dropouts). Wheel and
    # gyro yaw rates disagree systematically (skid-steer slip, a wheel-radius error), and
    # fusing both lets the gyro-bias state soak up the wheel's error: the heading would then
    # drift like the wheels' over a few minutes.
    wheel_yaw_rate: Literal["auto"] | bool = "auto"
    imu_timeout: float = Field(0.5, gt=0, description="s")
    imu_yaw_rate: bool = True
    # Off by default: a magnetometer-referenced yaw can bend far from the gyro's heading
    # (magnetic disturbances around a robot), and an IMU without a magnetometer reports the
    # gyro integral again, bias included: it adds error, or nothing, to the heading.
    imu_orientation: bool = False
    zero_velocity: bool = True
    gps: bool = False  # only the global (map → odom) filter ever takes GPS
    pose: bool = True  # absolute poses, when input.pose_topic is set (global filter only)


class FilterOptions(_Section):
    kind: Literal["ekf", "ukf"] = "ekf"
    estimate_accel: bool = False
    estimate_gyro_bias: bool = False  # a bias state; see imu.rest_bias for the default way
    max_step: float = Field(0.05, gt=0, description="s, longest single prediction step")
    # Unscented transform spread (Van der Merwe scaled sigma points). alpha = 1, kappa = 0 puts
    # the points at ±√n σ with a zero-weight centre: no negative weights to break Σ.
    ukf_alpha: float = Field(1.0, gt=0, le=1)
    ukf_beta: float = Field(2.0, ge=0)
    ukf_kappa: float = 0.0


class ImuOptions(_Section):
    # The IMU axis that points up; "auto" takes the mean accelerometer direction over the
    # first gravity_samples messages (an accelerometer at rest reads +g up). The yaw rate
    # is the gyro projected on it, so a sideways-mounted IMU (the Husky's: y up) works.
    up_axis: UpAxis = "auto"
    gravity_samples: int = Field(30, ge=1)
    # Gyro bias from the samples taken while the wheels stand still (causal running mean),
    # subtracted before fusion. It needs no filter state: a bias *state* is observable only at
    # rest (the wheel yaw rate is not fused with an IMU, see fuse.wheel_yaw_rate), and while
    # driving its prior uncertainty becomes heading uncertainty growing as σ_b·t, which the
    # UKF's mean turns into a shortened trajectory (sigma points spread over headings average
    # to a shorter step).
    rest_bias: bool = True
    rest_bias_min_samples: int = Field(10, ge=1)
    # ... and from quiet stretches while the wheels drive straight (see
    # rest_gyro_bias.RestGyroBias); quiet_max_wheel_yaw_rate = 0 uses standstill only.
    quiet_window: float = Field(0.5, gt=0, description="s")
    quiet_gyro_std: float = Field(0.01, gt=0, description="rad/s")
    quiet_accel_std: float = Field(0.05, gt=0, description="m/s²")
    quiet_max_wheel_yaw_rate: float = Field(0.02, ge=0, description="rad/s, window mean")


class GpsOptions(_Section):
    origin: tuple[float, float, float] | None = Field(
        None, description="latitude, longitude (deg), altitude (m); None: the first good fix"
    )
    min_status: int = Field(0, description="drop fixes with status below (-1 = no fix)")
    max_horizontal_std: float = Field(10.0, gt=0, description="m: drop fixes less certain")
    use_message_covariance: bool = True
    # The global filter's heading is unknown at the first fix; it starts once the GPS track
    # has moved this far, from an SE(2) fit of the odometry path to the track so far.
    init_distance: float = Field(5.0, gt=0, description="m")
    antenna_offset: tuple[float, float] = Field((0.0, 0.0), description="x, y in base_link (m)")


class CompareOptions(_Section):
    alignment: Literal["se2", "none", "given"] = "se2"
    transform: tuple[float, float, float] = Field(
        (0.0, 0.0, 0.0), description="x, y, yaw mapping the trajectory into ENU (alignment=given)"
    )
    max_time_gap: float = Field(0.5, gt=0, description="s: longest gap interpolated over")


class FusionConfig(_Section):
    input: FusionInputOptions = Field(default_factory=FusionInputOptions)
    filter: FilterOptions = Field(default_factory=FilterOptions)
    fuse: FuseOptions = Field(default_factory=FuseOptions)
    process_noise: ProcessNoise = Field(default_factory=ProcessNoise)
    initial_std: InitialStd = Field(default_factory=InitialStd)
    noise: MeasurementNoise = Field(default_factory=MeasurementNoise)
    gate: GateOptions = Field(default_factory=GateOptions)
    imu: ImuOptions = Field(default_factory=ImuOptions)
    gps: GpsOptions = Field(default_factory=GpsOptions)
    compare: CompareOptions = Field(default_factory=CompareOptions)
    # Geometry for logs with raw WheelState messages only (defaults: the simulator's robot).
    wheels: WheelParams = Field(default_factory=WheelParams)
