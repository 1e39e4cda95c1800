"""What a mapping run reads from a log: the topics it maps from, and how their messages reach
the builder."""

from __future__ import annotations

from collections.abc import Callable, Iterable
from dataclasses import dataclass

from surveyor.core.errors import InputError
from surveyor.core.messages import Imu, LaserScan, Message, Odometry, TransformStamped, WheelState
from surveyor.mapping.local_slam_stream import MapInputs
from surveyor.mapping.map_builder import MapBuilder
from surveyor.mapping.map_config import MapConfig
from surveyor.mapping.scan_input import ScanFilter
from surveyor.odometry.wheel_params import WheelParams
from surveyor.pipelines.log_source import LogSource


@dataclass
class MapTopics:
    scan: str
    odometry: str | None  # an Odometry or (integrated here) WheelState topic
    wheels: bool  # the odometry topic carries WheelState messages
    fused_imu: str | None  # fused with the odometry for the prediction
    gravity_imu: str | None  # levels the scans
    transforms: list[str]
    rotation_imu: str | None = None  # no odometry: its gyro turns the prediction

    def streamed(self) -> list[str]:
        out = [self.scan] + ([self.odometry] if self.odometry else []) + self.transforms
        for imu in (self.fused_imu, self.gravity_imu, self.rotation_imu):
            if imu is not None and imu not in out:
                out.append(imu)
        return out


def pick_scan_topic(src: LogSource, cfg: MapConfig) -> str:
    """The LaserScan topic to map: the configured one, else the first."""
    scan = src.pick("LaserScan", cfg.input.scan_topic)
    if scan is None:
        raise InputError(str(src.path), f"no LaserScan topic to map ({src.topic_list})")
    return scan


def pick_topics(src: LogSource, cfg: MapConfig, scan: str) -> MapTopics:
    """The other topics to map from, as the configuration (with its profile) asks or, by
    default, the first of each kind."""
    c = cfg.input
    odom = src.pick("Odometry", c.odom_topic) if c.use_odometry else None
    wheels = False
    if odom is None and c.use_odometry and c.odom_topic is None:
        # No odometry topic but wheel encoders / speed+steering: integrate them.
        odom = src.pick("WheelState")
        wheels = odom is not None
    imu = src.pick("Imu")
    fused = imu if c.fuse_imu and odom is not None else None
    rotation = imu if c.fuse_imu and odom is None else None
    gravity = imu if cfg.local_slam.use_imu_gravity_alignment else None
    tfs = src.topics_of("TransformStamped")
    return MapTopics(scan, odom, wheels, fused, gravity, tfs, rotation)


def map_inputs(
    cfg: MapConfig, src: LogSource, topics: MapTopics, filters: ScanFilter | None = None
) -> MapInputs:
    """What the builder gets from the log: odometry, the wheel geometry, IMU fusion and
    leveling, the scan filters."""
    wheels = None
    if topics.wheels or topics.fused_imu is not None:
        wheels = cfg.input.wheels or WheelParams.of_reader(src.reader)
    return MapInputs(
        odometry=topics.odometry is not None,
        wheels=wheels,
        fuse_imu=topics.fused_imu is not None,
        level_with_imu=topics.gravity_imu is not None,
        rotate_with_imu=topics.rotation_imu is not None,
        scan_filter=filters,
    )


def feed(
    builder: MapBuilder,
    stream: Iterable[tuple[str, Message]],
    scan_topic: str,
    stop: Callable[[], bool] | None = None,
) -> int:
    """Every message of the stream to the builder (until ``stop()`` says to stop); returns the
    scans read on ``scan_topic``."""
    scans = 0
    for topic, msg in stream:
        if stop is not None and stop():
            break
        if isinstance(msg, TransformStamped):
            builder.add_transform(msg)
        elif isinstance(msg, Imu):
            builder.add_imu(msg)
        elif isinstance(msg, (Odometry, WheelState)):
            builder.add_odometry(msg)
        elif isinstance(msg, LaserScan) and topic == scan_topic:
            scans += 1
            builder.add_scan(msg)
    return scans
