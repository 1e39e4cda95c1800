"""Map a whole log: stream scans (+ odometry, TF) through local and global SLAM, then write
the products (map_server map, PNG, TUM trajectory with one row per scan, config, report).
"""

from __future__ import annotations

import json
import math
import time
from collections import Counter, deque
from collections.abc import Callable
from dataclasses import dataclass, field, replace
from pathlib import Path
from typing import Any

import numpy as np

from surveyor.core import se2
from surveyor.core.arrays import F64
from surveyor.core.config import dump_config
from surveyor.core.errors import InputError, TransformError
from surveyor.core.messages import Imu, LaserScan, Odometry, TransformStamped, WheelState
from surveyor.core.trajectory import Trajectory
from surveyor.core.transform_tree import TransformTree
from surveyor.io.log_reader import open_log, timed_messages
from surveyor.io.map_files import OccupancyMap, write_map, write_png
from surveyor.io.read_report import ReadReport
from surveyor.io.tum import write_tum
from surveyor.mapping.gravity_alignment import GravityEstimator
from surveyor.mapping.local_trajectory_builder import LocalResult, LocalTrajectoryBuilder
from surveyor.mapping.map_config import MapConfig
from surveyor.mapping.map_render import render_grid
from surveyor.mapping.odometry_lag import OdometryLagTracker
from surveyor.mapping.pose_graph.pose_graph_2d import PoseGraph
from surveyor.mapping.trajectory_refinement import RefinementResult, refine_trajectory
from surveyor.odometry.fused_odometer import FusedOdometer
from surveyor.odometry.odometry_buffer import OdometryBuffer
from surveyor.odometry.pose_extrapolator import PoseExtrapolator
from surveyor.odometry.wheel_odometry import WheelOdometer
from surveyor.odometry.wheel_params import WheelParams
from surveyor.sensors.filter_chain import FilterChain, LiveFilterChain
from surveyor.sensors.scan_points import RangeData, scan_to_range_data
from surveyor.sensors.sensor_pipeline import (
    MergedLog,
    SensorOptions,
    SensorPipeline,
    prescan_log,
)
from surveyor.sensors.stamp_quality import burst_fraction

Progress = Callable[[int, int, float], None]  # scans done, scans total, log seconds done


@dataclass
class MappingResult:
    trajectory: Trajectory  # one row per scan, tracking frame in the map frame
    report: dict[str, object]
    warnings: list[str] = field(default_factory=list)


class SlamSession:
    """Local + global SLAM over a stream of range data (no I/O)."""

    def __init__(
        self,
        config: MapConfig,
        odometry: OdometryBuffer | None,
        odometry_constraints: bool = True,
        gravity: GravityEstimator | None = None,
    ) -> None:
        self.config = config
        self.odometry = odometry
        self.odometry_constraints = odometry_constraints
        self.local = LocalTrajectoryBuilder(
            config.local_slam, PoseExtrapolator(odometry), gravity=gravity
        )
        self.graph = PoseGraph(config.pose_graph)
        self.scan_stamps: list[float] = []
        self.scan_local: list[F64] = []
        self.scan_last_node: list[int] = []  # newest node at or before each scan, -1 if none
        self.node_scans: list[RangeData] = []
        # Every scan's returns, for the final refinement (intel: 13.6k scans, about 40 MB).
        self.scan_hits: list[F64] = []
        self.refinement: RefinementResult | None = None
        offset = config.input.odometry_time_offset
        self.lag_tracker: OdometryLagTracker | None = None
        if odometry is not None:
            if offset == "auto":
                self.lag_tracker = OdometryLagTracker(config.input.odometry_lag)
            else:
                odometry.time_offset = float(offset)

    def add(self, data: RangeData) -> list[LocalResult]:
        """One scan; returns the results it completes (accumulated scans come out together)."""
        results = self.local.add_scan(data)
        for res in results:
            self._record(res)
        return results

    def flush(self) -> list[LocalResult]:
        """Match the scans still accumulating (the end of the log)."""
        results = self.local.flush()
        for res in results:
            self._record(res)
        return results

    def _record(self, res: LocalResult) -> None:
        self.scan_stamps.append(res.stamp)
        self.scan_local.append(res.local_pose)
        if self.config.refinement.enabled:
            self.scan_hits.append(res.range_data.hits)
        # Only scans with odometry around them: across an odometry gap there is nothing to align.
        if (
            self.lag_tracker is not None
            and np.isfinite(res.score)
            and self.local.extrapolator.uses_odometry_at(res.stamp)
        ):
            self.lag_tracker.add(res.stamp, float(res.local_pose[2]))
            if self.lag_tracker.due():
                self._update_odometry_lag()
        if res.inserted_into:
            odom = None
            if self.odometry_constraints:
                odom = self.local.extrapolator.odometry_at(res.stamp)
            self.graph.add_node(
                res.stamp, res.local_pose, res.matched_points, res.inserted_into, odom
            )
            self.node_scans.append(res.range_data)
        self.scan_last_node.append(len(self.graph.nodes) - 1)

    def _update_odometry_lag(self) -> None:
        assert self.lag_tracker is not None and self.odometry is not None
        t, p = self.odometry.raw()
        lag = self.lag_tracker.update(t, p[:, 2], self.odometry.time_offset)
        if lag is None:
            return
        self.odometry.time_offset = lag
        self.local.extrapolator.odometry_changed()
        if self.odometry_constraints and self.graph.nodes:
            stamps = np.array([n.stamp for n in self.graph.nodes])
            for node, pose in zip(self.graph.nodes, self.odometry.at_many(stamps), strict=True):
                if node.odometry is not None:
                    node.odometry = pose

    def finish(self) -> None:
        self.flush()
        g = self.graph
        g.search_unchecked_submaps()
        g.optimize(final=True)
        if self.config.refinement.enabled and g.nodes:
            # A node's row is the scan at which the newest node changes.
            rows = np.flatnonzero(np.diff(np.asarray(self.scan_last_node), prepend=-1))
            self.refinement = refine_trajectory(
                self._graph_trajectory().se2(),
                self.scan_hits,
                rows,
                self.node_scans,
                self.config.refinement,
            )
            refined = self.refinement.poses
            for node, row in zip(g.nodes, rows, strict=True):
                node.global_pose = refined[row].copy()

    def trajectory(self) -> Trajectory:
        """Every scan's pose: refined when the final refinement ran, else the pose graph's."""
        if self.refinement is not None:
            return Trajectory.from_se2(np.asarray(self.scan_stamps), self.refinement.poses)
        return self._graph_trajectory()

    def _graph_trajectory(self) -> Trajectory:
        """Every scan's pose: its local pose moved by the local→global correction of the
        neighbouring nodes, interpolated in time between them."""
        t = np.asarray(self.scan_stamps)
        local = np.asarray(self.scan_local).reshape(-1, 3)
        nodes = self.graph.nodes
        if not nodes:
            return Trajectory.from_se2(t, local)
        nt = np.array([n.stamp for n in nodes])
        corr = np.array([se2.compose(n.global_pose, se2.inverse(n.local_pose)) for n in nodes])
        prev = np.clip(np.asarray(self.scan_last_node), 0, len(nodes) - 1)
        nxt = np.clip(prev + 1, 0, len(nodes) - 1)
        before = np.asarray(self.scan_last_node) < 0
        nxt = np.where(before, 0, nxt)
        span = nt[nxt] - nt[prev]
        alpha = np.where(span > 0, (t - nt[prev]) / np.where(span > 0, span, 1), 0.0)
        c = se2.interpolate(corr[prev], corr[nxt], np.clip(alpha, 0, 1))
        return Trajectory.from_se2(t, se2.compose(c, local))


def _scan_filter(opt: SensorOptions) -> FilterChain | LiveFilterChain | None:
    if opt.filters_file:
        return LiveFilterChain(opt.filters_file)
    return FilterChain(opt.filters) if opt.filters.filters else None


def _filter_scan(
    chain: FilterChain | LiveFilterChain, scan: LaserScan, removed: Counter[str]
) -> LaserScan:
    """The scan with the beams the filters remove turned into no-returns (NaN)."""
    res = chain.apply_scan(scan)
    for name, n in res.stats.removed:
        removed[name] += n
    keep = np.flatnonzero(scan.valid_mask())[res.stats.kept]
    ranges = np.full_like(scan.ranges, np.nan)
    ranges[keep] = scan.ranges[keep]
    return replace(scan, ranges=ranges)


def _repair_summary(rep: dict[str, Any]) -> str:
    """One line of what the sensors layer changed, empty when nothing."""
    parts = [f"{t} {v:+.3f} s" for t, v in rep["clock_offsets"].items() if v != 0.0]
    parts = ["clock " + ", ".join(parts)] if parts else []
    for key in ("reordered", "dropped", "repaired", "removed"):
        items = [f"{k} {n}" for k, n in rep[key].items() if n]
        if items:
            parts.append(f"{key} " + ", ".join(items))
    if rep["virtual_imu"]:
        parts.append(f"virtual IMU messages {rep['virtual_imu']}")
    return "; ".join(parts)


def _wheel_params(cfg: MapConfig, log: object) -> WheelParams:
    return cfg.input.wheels if cfg.input.wheels is not None else WheelParams.of_reader(log)


def _pick_topic(kinds: dict[str, str], wanted: str | None, kind: str, path: Path) -> str | None:
    if wanted is not None:
        if kinds.get(wanted) != kind:
            raise InputError(str(path), f"topic {wanted!r} is not a {kind} topic")
        return wanted
    return next((n for n, k in kinds.items() if k == kind), None)


def map_log(
    path: str | Path,
    out_dir: str | Path,
    config: MapConfig | None = None,
    progress: Progress | None = None,
) -> MappingResult:
    """Run SLAM on a log and write the products into ``out_dir``."""
    cfg = config or MapConfig()
    path, out = Path(path), Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    wall0 = time.perf_counter()
    warnings: list[str] = []
    with open_log(path, echo=cfg.input.echo) as log:
        infos = log.topics()
        kinds = {t.name: t.kind for t in infos}
        scan_topic = _pick_topic(kinds, cfg.input.scan_topic, "LaserScan", path)
        if scan_topic is None:
            raise InputError(str(path), "no LaserScan topic to map")
        odom_topic = (
            _pick_topic(kinds, cfg.input.odom_topic, "Odometry", path)
            if cfg.input.use_odometry
            else None
        )
        wheels: WheelOdometer | None = None
        if odom_topic is None and cfg.input.use_odometry and cfg.input.odom_topic is None:
            # No odometry topic but wheel encoders / speed+steering: integrate them.
            odom_topic = _pick_topic(kinds, None, "WheelState", path)
            if odom_topic is not None:
                wheels = WheelOdometer(_wheel_params(cfg, log))
        total = next(t.count for t in infos if t.name == scan_topic)
        tf_topics = [n for n, k in kinds.items() if k == "TransformStamped"]
        wanted = [scan_topic] + ([odom_topic] if odom_topic else []) + tf_topics
        odom = OdometryBuffer() if odom_topic else None
        bursts = burst_fraction([m.stamp for _, m in log.messages([scan_topic])])
        bursty = bursts > cfg.input.burst_threshold
        wo = cfg.local_slam.without_odometry
        if wo.late_scans == "auto":
            # Scans come late (captured before their stamp) only with delivery-time stamps.
            wo = wo.model_copy(update={"late_scans": bursty})
            local = cfg.local_slam.model_copy(update={"without_odometry": wo})
            cfg = cfg.model_copy(update={"local_slam": local})
        # With an IMU, the extrapolator gets wheel distance + IMU heading fused (REP 105's
        # continuous odom → base_link filter) instead of the wheels alone — not when stamps are
        # delivery times: the filter then gates half the wheel steps away (intel + a synthetic
        # IMU: 0.022 → 0.52 m).
        imu_topic = _pick_topic(kinds, None, "Imu", path) if cfg.input.fuse_imu else None
        fusion: FusedOdometer | None = None
        if imu_topic is not None and odom_topic is not None:
            if bursty:
                warnings.append(
                    f"{path}: {imu_topic} is not fused with the odometry: the scan stamps come "
                    "in bursts (delivery times), which the filter cannot use"
                )
            else:
                fusion = FusedOdometer(cfg.input.fusion, wheels=_wheel_params(cfg, log))
                wanted.append(imu_topic)
        # Scans levelled by the IMU's tilt (mapping.gravity_alignment), with or without fusion.
        level = cfg.local_slam.use_imu_gravity_alignment
        gravity_topic = _pick_topic(kinds, None, "Imu", path) if level else None
        gravity: GravityEstimator | None = None
        if gravity_topic is not None:
            gravity = GravityEstimator(cfg.local_slam.imu_gravity_time_constant)
            if gravity_topic not in wanted:
                wanted.append(gravity_topic)
        use_odometry_constraints = (
            not bursty
            if cfg.input.odometry_constraints == "auto"
            else bool(cfg.input.odometry_constraints)
        )
        if bursty and odom_topic:
            tw, rw = cfg.input.bursty_least_squares_weights
            ls = cfg.local_slam.least_squares.model_copy(
                update={"translation_weight": tw, "rotation_weight": rw}
            )
            # Nor is the pose-only prediction a fair rival to odometry there: both are off in
            # time-varying ways, and letting it win on score cost intel 0.022 → 0.034 m.
            local = cfg.local_slam.model_copy(
                update={
                    "least_squares": ls,
                    "odometry_doubt_distance": math.inf,
                    # the odometry heading at a delivery-time stamp is off by up to 20° in turns
                    "rotation_doubt_angle": math.inf,
                }
            )
            cfg = cfg.model_copy(update={"local_slam": local})
            warnings.append(
                f"{path}: {bursts:.0%} of the scan stamps on {scan_topic} come in bursts "
                "(delivery-time stamps): odometry predicts scan poses with a weaker pull "
                f"(weights {tw}/{rw})"
                + ("" if use_odometry_constraints else " and is left out of the pose graph")
            )
        dump_config(cfg, out / "config.yaml")  # as used, after any adaptation to the log
        session = SlamSession(cfg, odom, use_odometry_constraints, gravity)
        tree = TransformTree(extrapolation=1.0, max_history=2000)
        pending: deque[LaserScan] = deque()
        sensor_poses: dict[str, F64] = {}
        first_stamp: float | None = None
        done = 0
        bad_frames: set[str] = set()

        def sensor_pose(frame: str, t: float) -> F64:
            cached = sensor_poses.get(frame)
            if cached is not None:
                return cached
            try:
                pose = tree.lookup_2d(cfg.input.tracking_frame, frame, t)
                sensor_poses[frame] = pose  # mounted sensors: static, look up once
                return pose
            except TransformError as e:
                if frame not in bad_frames:
                    bad_frames.add(frame)
                    warnings.append(
                        f"{path}: no transform {cfg.input.tracking_frame} → {frame!r} ({e}); "
                        "using the identity"
                    )
                return np.zeros(3)

        scan_mounts: list[F64] = []  # the scanner's pose on the robot, per scan
        imu_mounted = False

        def add_gravity(msg: Imu) -> None:
            nonlocal imu_mounted
            assert gravity is not None
            if not imu_mounted:  # mounted sensor: its rotation on the robot is looked up once
                imu_mounted = True
                try:
                    m = tree.lookup(cfg.input.tracking_frame, msg.frame_id, msg.stamp)
                    gravity.mount = m[:3, :3]
                except TransformError as e:
                    warnings.append(
                        f"{path}: no transform {cfg.input.tracking_frame} → {msg.frame_id!r} "
                        f"({e}); the IMU's axes are taken as the tracking frame's for leveling"
                    )
            gravity.add(msg)

        scan_filter = _scan_filter(cfg.sensors)
        filtered: Counter[str] = Counter()

        def process(scan: LaserScan) -> None:
            nonlocal done, first_stamp
            if scan_filter is not None:
                scan = _filter_scan(scan_filter, scan, filtered)
            if first_stamp is None:
                first_stamp = scan.stamp
            mount = sensor_pose(scan.frame_id, scan.stamp)
            scan_mounts.append(mount)
            data = scan_to_range_data(
                scan,
                mount,
                cfg.range.min_range,
                cfg.range.max_range,
                cfg.range.missing_data_ray_length,
            )
            session.add(data)
            done += 1
            if progress is not None:
                progress(done, total, scan.stamp - first_stamp)

        scans_read = 0
        sensors = SensorPipeline(cfg.sensors.resolved(kinds).model_copy(update={"topics": wanted}))
        # Every topic's clock is estimated (and reported), also those the map does not use.
        pre = prescan_log(log, sensors.options.model_copy(update={"topics": None}))
        merged: MergedLog | None = None
        if any(pre.late.get(t, 0) for t in wanted):  # a clock far off: read topic by topic
            merged = MergedLog(lambda: open_log(path, echo=cfg.input.echo), wanted, pre.offsets)
            stream = merged.timed_messages()
        else:
            stream = timed_messages(log, wanted)
        for topic, msg in sensors.run(stream, pre.offsets):
            if gravity is not None and topic == gravity_topic and isinstance(msg, Imu):
                add_gravity(msg)  # and on to the fusion below
            if isinstance(msg, TransformStamped):
                tree.add(msg)
            elif isinstance(msg, (Odometry, WheelState, Imu)) and odom is not None:
                if fusion is not None:
                    for est in fusion.add_all(msg):
                        odom.add(est.stamp, est.pose2d)
                elif isinstance(msg, WheelState):
                    if wheels is not None and (odo := wheels.update(msg)) is not None:
                        odom.add(odo.stamp, odo.pose2d)
                elif isinstance(msg, Odometry):
                    odom.add(msg.stamp, msg.pose2d)
                while pending and odom.last_time >= pending[0].stamp:
                    process(pending.popleft())
            elif isinstance(msg, LaserScan) and topic == scan_topic:
                scans_read += 1
                if not np.isfinite(msg.stamp):
                    log.report.skip("scan with a non-finite stamp")
                    continue
                if odom is None:
                    process(msg)
                    continue
                pending.append(msg)
                while pending and msg.stamp - pending[0].stamp > cfg.input.odometry_wait_seconds:
                    process(pending.popleft())
        if fusion is not None and odom is not None:
            for est in fusion.flush():
                odom.add(est.stamp, est.pose2d)
        while pending:
            process(pending.popleft())
        session.flush()
        read_report = log.report
        if merged is not None:
            read_report = ReadReport(str(path))
            for r in merged.reports:
                read_report.merge(r)
        sensors.report.merged_by_topic = merged is not None
        sensor_report = sensors.report.to_dict()
        repairs = _repair_summary(sensor_report)
        if repairs:
            warnings.append(f"{path}: sensor repairs: {repairs}")
        log_span = (
            session.scan_stamps[-1] - session.scan_stamps[0]
            if len(session.scan_stamps) > 1
            else 0.0
        )
    if not session.scan_stamps:
        raise InputError(str(path), f"no usable scans on {scan_topic}")
    # Worth a warning from 20 ms on; below that it is within a scan-matching step of zero.
    if odom is not None and abs(odom.time_offset) >= 0.02 and session.lag_tracker is not None:
        warnings.append(
            f"{path}: the odometry on {odom_topic} lags the scans by {odom.time_offset:+.3f} s "
            "(estimated from the matched scans); its stamps were shifted by that much"
        )
    t_final = time.perf_counter()
    session.finish()
    final_seconds = time.perf_counter() - t_final
    traj = session.trajectory()
    write_tum(out / "trajectory.tum", traj)
    # The scanner's own poses: what benchmarks built from laser poses (the Freiburg relations,
    # CARMEN's FLASER poses) measure; differs from trajectory.tum by the mounting offset.
    sensor_traj = Trajectory.from_se2(traj.stamps, se2.compose(traj.se2(), np.array(scan_mounts)))
    write_tum(out / "scan_poses.tum", sensor_traj)
    g = session.graph
    node_poses = np.array([n.global_pose for n in g.nodes]).reshape(-1, 3)
    grid = render_grid(
        node_poses,
        session.node_scans,
        cfg.output.resolution,
        cfg.local_slam.submaps.range_data_inserter,
    )
    occ = OccupancyMap(
        grid.probabilities(unknown=np.nan),
        grid.resolution,
        (float(grid.origin[0]), float(grid.origin[1]), 0.0),
    )
    write_map(occ, out / "map.yaml")
    if cfg.output.write_png:
        write_png(occ, out / "map.png", mode="scale")  # for eyes; the PGM stays trinary
    wall = time.perf_counter() - wall0
    report: dict[str, object] = {
        "input": str(path),
        "scan_topic": scan_topic,
        "odom_topic": odom_topic,
        "scans_read": scans_read,
        "scans_used": len(session.scan_stamps),
        "nodes": len(g.nodes),
        "submaps": len(g.submaps),
        "constraints": len(g.constraints),
        "loop_closure_constraints": g.num_loop_closures,
        "loop_closure_searches": g.builder.searched,
        "loop_closure_mean_window_m": g.builder.window_sum / max(g.builder.searched, 1),
        "optimizations": len(g.optimization_seconds),
        "optimization_seconds_total": float(sum(g.optimization_seconds)),
        "final_optimization_seconds": final_seconds,
        "refinement": (
            {
                "seconds": session.refinement.seconds,
                "mean_correction_m": session.refinement.mean_correction,
                "shift_per_iteration_m": session.refinement.shift_per_iteration,
            }
            if session.refinement is not None
            else None
        ),
        "log_seconds": log_span,
        "wall_seconds": wall,
        "real_time_factor": log_span / wall if wall > 0 else None,
        "messages_skipped": dict(read_report.skipped),
        "imu_topic": imu_topic if fusion is not None else None,
        "fusion": (
            {"gate_rejections": fusion.gate_rejections, "skipped": fusion.skipped}
            if fusion is not None
            else None
        ),
        "points_filtered": dict(filtered),
        "clock_offsets": sensor_report["clock_offsets"],
        "dropped": sensor_report["dropped"],
        "reordered": sensor_report["reordered"],
        "sensors": sensor_report,
        "problems": read_report.problems[:20],
        "warnings": warnings,
        "odometry_samples_rejected": odom.rejected if odom is not None else 0,
        "odometry_constraints_gated": g.odometry_constraints_gated,
        "odometry_time_offset": odom.time_offset if odom is not None else None,
        "odometry_lag_confidence": (
            session.lag_tracker.adopted.confidence
            if session.lag_tracker is not None and session.lag_tracker.adopted is not None
            else None
        ),
        "odometry_predictions_overruled": session.local.odometry_overruled,
        "odometry_headings_kept": session.local.rotation_kept,
        "prior_overruled": session.local.prior_overruled,
        "scans_without_odometry": session.local.scans_without_odometry,
        "late_scans": session.local.late_scans,
        "odometry_constraints": use_odometry_constraints if odom_topic else None,
        "scan_stamp_burst_fraction": bursts,
        "gravity_alignment": (
            {
                "imu_topic": gravity_topic,
                "imu_messages": gravity.messages,
                "max_tilt_deg": math.degrees(gravity.max_tilt),
            }
            if gravity is not None
            else None
        ),
    }
    (out / "report.json").write_text(json.dumps(report, indent=2))
    return MappingResult(traj, report, warnings)
