"""The comparison baselines of ``surveyor map --method hector|odometry``.

They read the log exactly as graph SLAM does (:mod:`surveyor.pipelines.map_job`: topic choice,
profile, the sensors layer, the scan filters, scans waiting for odometry that covers their
stamp, the scanner's mount from the transform tree) and write the same products:
``config.yaml``, ``trajectory.tum`` (base_link), ``scan_poses.tum`` (the scanner),
``map.yaml`` + ``map.pgm`` + ``map.png`` (with the trajectory overlaid, ``output.map_overlays``),
``run.mcap`` (``output.write_mcap``; both by graph SLAM's own
:func:`~surveyor.pipelines.map_mcap.write_map_views`) and ``report.json`` (with ``method``).
Not written: ``state.npz`` (a frozen map for ``surveyor localize`` is graph SLAM's submaps).

- ``hector``: :class:`~surveyor.mapping.hector_slam.HectorSlam`, scan-to-map matching on a
  multi-resolution grid, no loop closure; the map is its finest level.
- ``odometry``: the odometry pose at each scan, the map the scans inserted at those poses
  (every scan after the robot moved ``ODOMETRY_INSERT_DISTANCE`` / ``ODOMETRY_INSERT_ANGLE``),
  with graph SLAM's renderer. The odometry's time offset is ``input.odometry_time_offset`` when
  a number, else 0 (graph SLAM's "auto" estimate needs the matched scans).
"""

from __future__ import annotations

import time
from collections import Counter
from collections.abc import Callable, Iterable
from pathlib import Path
from typing import Any

import numpy as np

from surveyor.core import se2
from surveyor.core.arrays import F64
from surveyor.core.errors import ConfigError, InputError
from surveyor.core.messages import Imu, LaserScan, Message, Odometry, TransformStamped, WheelState
from surveyor.core.trajectory import Trajectory
from surveyor.io.read_report import ReadReport
from surveyor.mapping.hector_slam import HectorOptions, HectorSlam, moved_enough
from surveyor.mapping.local_slam_stream import MapInputs
from surveyor.mapping.map_config import MapConfig
from surveyor.mapping.map_render import render_grid
from surveyor.mapping.odometry_input import OdometryInput
from surveyor.mapping.probability_grid import ProbabilityGrid
from surveyor.mapping.scan_input import ScanInput
from surveyor.mapping.scan_queue import NONFINITE_SCAN_STAMP, ScanQueue
from surveyor.pipelines.log_profile import choose_inputs
from surveyor.pipelines.log_source import LogSource, time_window
from surveyor.pipelines.map_feed import map_inputs
from surveyor.pipelines.map_job import MappingResult, Progress, repair_summary
from surveyor.pipelines.map_mcap import ScanKeeper, write_map_views
from surveyor.pipelines.products import Products
from surveyor.pipelines.profiles import (
    AUTO,
    ProfileChoice,
)
from surveyor.pipelines.read_loss import read_loss
from surveyor.pipelines.scan_filters import scan_filter
from surveyor.sensors.scan_points import RangeData

BASELINES = ("hector", "odometry")
ODOMETRY_INSERT_DISTANCE = 0.2  # m: the odometry map takes a scan after this much travel
ODOMETRY_INSERT_ANGLE = 0.2  # rad: ... or this much turning


class HectorMapper:
    """Hector SLAM on each scan's returns."""

    def __init__(self, options: HectorOptions) -> None:
        self.slam = HectorSlam(options)

    def add(self, data: RangeData, odometry: F64 | None) -> F64:
        return self.slam.add_scan(data.hits, data.origin, odometry)

    def grid(self) -> ProbabilityGrid:
        return self.slam.grid.levels[0].to_probability_grid()

    def stats(self) -> dict[str, object]:
        stats = self.slam.stats()
        return {
            "scans_inserted": stats.pop("scans_inserted"),
            "hector": {**stats, "options": self.slam.options.model_dump()},
        }


class OdometryMapper:
    """The odometry pose at each scan (the previous one where there is no odometry yet)."""

    def __init__(self, cfg: MapConfig) -> None:
        self.cfg = cfg
        self.pose = np.zeros(3)
        self.poses: list[F64] = []
        self.scans: list[RangeData] = []
        self.last: F64 | None = None
        self.without_odometry = 0

    def add(self, data: RangeData, odometry: F64 | None) -> F64:
        if odometry is None:
            self.without_odometry += 1
        else:
            self.pose = np.asarray(odometry, dtype=np.float64).copy()
        if moved_enough(self.last, self.pose, ODOMETRY_INSERT_DISTANCE, ODOMETRY_INSERT_ANGLE):
            self.poses.append(self.pose)
            self.scans.append(data)
            self.last = self.pose
        return self.pose

    def grid(self) -> ProbabilityGrid:
        poses = np.array(self.poses).reshape(-1, 3)
        inserter = self.cfg.local_slam.submaps.range_data_inserter
        return render_grid(poses, self.scans, self.cfg.output.resolution, inserter)

    def stats(self) -> dict[str, object]:
        return {"scans_inserted": len(self.scans), "scans_without_odometry": self.without_odometry}


Mapper = HectorMapper | OdometryMapper


class BaselineStream:
    """Messages in stamp order in, one pose per scan out: the scan queue and odometry input of
    graph SLAM's :class:`~surveyor.mapping.local_slam_stream.LocalSlamStream`, then the
    baseline's mapper."""

    def __init__(self, cfg: MapConfig, inputs: MapInputs, mapper: Mapper, scan_topic: str):
        c, r = cfg.input, cfg.range
        self.mapper = mapper
        self.scan_topic = scan_topic
        self.scans = ScanInput(
            c.tracking_frame, r.min_range, r.max_range, r.missing_data_ray_length,
            inputs.scan_filter,
        )  # fmt: skip
        self.odometry: OdometryInput | None = None
        if inputs.odometry:
            self.odometry = OdometryInput(inputs.wheels, c.fusion if inputs.fuse_imu else None)
            if c.odometry_time_offset != "auto":
                self.odometry.buffer.time_offset = float(c.odometry_time_offset)
        self._waiting = ScanQueue(c.odometry_wait_seconds)
        self.skipped: Counter[str] = Counter()
        self.stamps: list[float] = []
        self.poses: list[F64] = []
        self.mounts: list[F64] = []
        self.on_scan: Progress | None = None
        self.total = -1

    def add(self, topic: str, msg: Message) -> bool:
        """One message; True when it was a scan of the scan topic."""
        if isinstance(msg, TransformStamped):
            self.scans.add_transform(msg)
        elif isinstance(msg, (Odometry, WheelState, Imu)):
            if self.odometry is not None and (
                not isinstance(msg, Imu) or self.odometry.fusion is not None
            ):
                self.odometry.add(msg)
                for scan in self._waiting.covered(self.odometry.last_time):
                    self._process(scan)
        elif isinstance(msg, LaserScan) and topic == self.scan_topic:
            if not np.isfinite(msg.stamp):
                self.skipped[NONFINITE_SCAN_STAMP] += 1
            elif self.odometry is None:
                self._process(msg)
            else:
                for scan in self._waiting.push(msg):
                    self._process(scan)
            return True
        return False

    def drain(self) -> None:
        if self.odometry is not None:
            self.odometry.flush()
        for scan in self._waiting.drain():
            self._process(scan)

    def _process(self, scan: LaserScan) -> None:
        data, mount = self.scans.range_data(scan)
        odom = None
        if self.odometry is not None and len(self.odometry.buffer):
            odom = self.odometry.buffer.at(scan.stamp)  # clamped to the odometry's span
        self.poses.append(self.mapper.add(data, odom))
        self.stamps.append(scan.stamp)
        self.mounts.append(mount)
        if self.on_scan is not None:
            self.on_scan(len(self.stamps), self.total, scan.stamp - self.stamps[0])


def baseline_map_log(
    path: str | Path,
    out_dir: str | Path,
    method: str,
    config: MapConfig | None = None,
    progress: Progress | None = None,
    profile: str = AUTO,
    on_profile: Callable[[ProfileChoice], None] | None = None,
    hector: HectorOptions | None = None,
) -> MappingResult:
    """Map ``path`` with a baseline (``hector`` or ``odometry``) into ``out_dir``."""
    if method not in BASELINES:
        raise ConfigError(f"--method {method!r}: one of graph, {', '.join(BASELINES)}")
    cfg = config or MapConfig()
    path = Path(path)
    wall0 = time.perf_counter()
    products = Products(out_dir)
    with LogSource(path, echo=cfg.input.echo) as src:
        scan_stamps, stamps, choice, cfg, topics = choose_inputs(src, cfg, profile)
        scan = topics.scan
        if method == "odometry" and topics.odometry is None:
            raise InputError(str(path), "--method odometry needs an odometry topic; there is none")
        if on_profile is not None:
            on_profile(choice)
        products.config(cfg)
        mapper: Mapper = HectorMapper(hector or HectorOptions())
        if method == "odometry":
            mapper = OdometryMapper(cfg)
        inputs = map_inputs(cfg, src, topics, scan_filter(cfg.sensors))
        run = BaselineStream(cfg, inputs, mapper, scan)
        run.on_scan, run.total = progress, src.count(scan)
        window = time_window(
            src.stream(cfg.sensors, topics.streamed()), cfg.input.start, cfg.input.end
        )
        kept = ScanKeeper(scan, cfg.output.write_mcap)  # the scans, for run.mcap's /scan
        scans_read = _feed(run, kept.wrap(window))
        run.drain()
        read_report, sensor_report = src.read_report, src.sensor_report
        loss = read_loss(read_report, scan, scan_stamps, src.count(scan))
    if not run.stamps:
        raise InputError(str(path), f"no usable scans on {scan}")
    poses = np.array(run.poses).reshape(-1, 3)
    traj = Trajectory.from_se2(run.stamps, poses)
    products.trajectory(traj, "trajectory.tum")
    mounts = np.array(run.mounts).reshape(-1, 3)
    scanner = Trajectory.from_se2(run.stamps, se2.compose(poses, mounts))
    products.trajectory(scanner, "scan_poses.tum")
    grid = mapper.grid()
    products.occupancy(grid, png=cfg.output.write_png)
    write_map_views(products, cfg, traj, scanner, grid, kept.scans)  # map.png overlays, run.mcap
    wall = time.perf_counter() - wall0
    report = _report(method, path, choice, topics.odometry, run, mapper, scans_read, wall)
    report.update(_read_problems(path, run, read_report, sensor_report, loss))
    report["scan_stamp_burst_fraction"] = stamps.burst_fraction
    products.report(report)
    return MappingResult(traj, report, report["warnings"], choice)


def _feed(run: BaselineStream, stream: Iterable[tuple[str, Message]]) -> int:
    return sum(run.add(topic, msg) for topic, msg in stream)


def _report(
    method: str,
    path: Path,
    choice: ProfileChoice,
    odom_topic: str | None,
    run: BaselineStream,
    mapper: Mapper,
    scans_read: int,
    wall: float,
) -> dict[str, Any]:
    log_seconds = run.stamps[-1] - run.stamps[0]
    return {
        "method": method,
        "input": str(path),
        "profile": choice.name,
        "profile_reasons": choice.reasons,
        "scan_topic": run.scan_topic,
        "odom_topic": odom_topic,
        "scans_read": scans_read,
        "scans_used": len(run.stamps),
        "log_seconds": log_seconds,
        "points_filtered": dict(run.scans.points_filtered),
        "odometry_time_offset": run.odometry.buffer.time_offset if run.odometry else None,
        **mapper.stats(),
        "wall_seconds": wall,
        "real_time_factor": log_seconds / wall if wall > 0 else None,
    }


def _read_problems(
    path: Path,
    run: BaselineStream,
    read_report: ReadReport,
    sensor_report: dict[str, Any],
    loss: str,
) -> dict[str, Any]:
    """What the reader and the sensors layer skipped, repaired or lost, and the warnings."""
    warnings = [f"{path}: {w}" for w in run.scans.warnings]
    if loss:
        warnings.insert(0, f"{path}: damaged log: {loss}")
    repairs = repair_summary(sensor_report)
    if repairs:
        warnings.append(f"{path}: sensor repairs: {repairs}")
    read_report.skipped.update(run.skipped)
    return {
        "messages_skipped": dict(read_report.skipped),
        "problems": read_report.problems[:20],
        "read_loss": loss,
        "sensors": sensor_report,
        "warnings": warnings,
    }
