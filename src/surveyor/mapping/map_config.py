"""The configuration of a mapping run (``surveyor map``): one YAML file, every key overridable."""

from __future__ import annotations

import math
from typing import Literal

from pydantic import BaseModel, ConfigDict, Field

from surveyor.core.messages import EchoMode
from surveyor.mapping.local_trajectory_builder import LocalSlamOptions
from surveyor.mapping.odometry_lag import OdometryLagOptions
from surveyor.mapping.pose_graph.pose_graph_2d import PoseGraphOptions
from surveyor.mapping.trajectory_refinement import RefinementOptions
from surveyor.odometry.fusion_config import FusionConfig
from surveyor.odometry.wheel_params import WheelParams
from surveyor.sensors.sensor_pipeline import SensorOptions
from surveyor.sensors.virtual_imu import VirtualImuOptions


class MapInputOptions(BaseModel):
    model_config = ConfigDict(extra="forbid")
    scan_topic: str | None = None  # default: the first LaserScan topic
    odom_topic: str | None = None  # default: the first Odometry topic
    use_odometry: bool = True
    # The frame whose trajectory is estimated: scans, and odometry of another body frame, are
    # moved onto it through the log's TF.
    tracking_frame: str = "base_link"
    echo: EchoMode = EchoMode.FIRST
    # Scans wait this long (log time) for odometry covering their stamp before going on without.
    odometry_wait_seconds: float = 1.0
    # Only the messages whose stamps lie this many seconds after the log's first stamp or later
    # (start) and before end are used; None: from the beginning / to the end.
    start: float | None = Field(None, ge=0.0)
    end: float | None = Field(None, gt=0.0)
    # Odometry constraints between consecutive nodes in the pose graph.
    odometry_constraints: bool = True
    # Above this fraction of scan stamps arriving in bursts, the log is taken to carry
    # delivery-time stamps and the delivery_time_stamps profile is chosen.
    burst_threshold: float = Field(0.1, ge=0.0, le=1.0)
    # Median distance (m) / turn (rad) between consecutive moving scans, by odometry, above
    # which the scans count as sparse and the sparse_scans profile is chosen.
    sparse_step_threshold: float = Field(0.2, gt=0.0)
    sparse_turn_threshold: float = Field(math.radians(5.0), gt=0.0)
    # Median share of a scan's beams with a return under which the scans have few returns
    # and the few_returns profile is chosen.
    few_returns_threshold: float = Field(0.5, ge=0.0, le=1.0)
    # Map a second time with the odometry_led profile over the chosen one and keep the map
    # that agrees with itself at more revisits (loop closures per search).
    odometry_led_trial: bool = False
    # Seconds added to the odometry stamps; "auto" estimates them from the matched scans as the
    # log goes on (mapping.odometry_lag).
    odometry_time_offset: Literal["auto"] | float = "auto"
    odometry_lag: OdometryLagOptions = Field(default_factory=OdometryLagOptions)
    # Wheel geometry for logs with encoder ticks or speed+steering but no odometry topic;
    # default: what the reader knows of its robot (rover .dat), else the simulator's robot.
    wheels: WheelParams | None = None
    # Logs with an IMU: fuse it with the wheel odometry (odometry.fused_odometer) for the
    # pose extrapolator; without odometry, its gyro turns the prediction of each scan
    # (mapping.imu_rotation) and the last matched scans give the translation.
    fuse_imu: bool = True
    fusion: FusionConfig = Field(default_factory=FusionConfig)
    # Cut the log into this many trajectories of equal duration (seed 000, Table 5): local
    # SLAM starts afresh at each cut, no odometry across it, the start pose unknown; the pose
    # graph links each part in by a search in every finished submap. 1: one trajectory.
    split: int = Field(1, ge=1)
    # Where later trajectories (logs after the first, or --split parts) start, when known:
    # trajectory number → (x, y, yaw) in the frame of the first trajectory's first node. The
    # others' starts are unknown and searched for.
    start_poses: dict[int, tuple[float, float, float]] = Field(default_factory=dict)


class RangeOptions(BaseModel):
    model_config = ConfigDict(extra="forbid")
    min_range: float = 0.0
    max_range: float = 30.0
    missing_data_ray_length: float = 5.0


class OutputOptions(BaseModel):
    model_config = ConfigDict(extra="forbid")
    resolution: float = 0.05
    write_png: bool = True
    # map.png with the trajectory, axes in metres and a scale bar; false: the bare grid image.
    map_overlays: bool = True
    # Also write run.mcap (ROS 2: /map, /scan, /tf, /tf_static, /trajectory) for Foxglove.
    write_mcap: bool = True


def _map_sensors() -> SensorOptions:
    # 2D SLAM does not use an IMU yet, so no virtual one is made for it by default.
    return SensorOptions(virtual_imu=VirtualImuOptions(enabled="off"))


class MapConfig(BaseModel):
    model_config = ConfigDict(extra="forbid")
    input: MapInputOptions = Field(default_factory=MapInputOptions)
    sensors: SensorOptions = Field(default_factory=_map_sensors)
    range: RangeOptions = Field(default_factory=RangeOptions)
    local_slam: LocalSlamOptions = Field(default_factory=LocalSlamOptions)
    pose_graph: PoseGraphOptions = Field(default_factory=PoseGraphOptions)
    refinement: RefinementOptions = Field(default_factory=RefinementOptions)
    output: OutputOptions = Field(default_factory=OutputOptions)
