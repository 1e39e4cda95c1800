"""2D SLAM over a stream of sensor messages: the object every mapping job drives.

Feed it scans, odometry, IMU and transforms in stamp order (``add_scan``, ``add_odometry``,
``add_imu``, ``add_transform``), then ``finish()``. Per scan, local SLAM
(:class:`~surveyor.mapping.local_trajectory_builder.LocalTrajectoryBuilder`) matches it against
the active submap and inserts it; scans the motion filter accepts become nodes of the pose graph
(:class:`~surveyor.mapping.pose_graph.pose_graph_2d.PoseGraph`), which searches loop closures
and optimizes as it grows. ``finish()`` runs the final optimization and the trajectory
refinement (:mod:`surveyor.mapping.trajectory_refinement`) and renders the map.

Scans wait (up to ``input.odometry_wait_seconds`` of log time) for odometry covering their
stamp, so the prediction interpolates odometry rather than extrapolating it. No I/O here.
"""

from __future__ import annotations

import math
import time
from collections import Counter, deque
from collections.abc import Callable
from dataclasses import dataclass, field

import numpy as np

from surveyor.core import se2
from surveyor.core.arrays import F64
from surveyor.core.messages import Imu, LaserScan, Odometry, TransformStamped, WheelState
from surveyor.core.trajectory import Trajectory
from surveyor.mapping.gravity_alignment import GravityEstimator
from surveyor.mapping.local_trajectory_builder import LocalResult, LocalTrajectoryBuilder
from surveyor.mapping.map_config import MapConfig
from surveyor.mapping.map_render import render_grid
from surveyor.mapping.odometry_input import OdometryInput
from surveyor.mapping.odometry_lag import OdometryLagTracker
from surveyor.mapping.pose_graph.pose_graph_2d import PoseGraph
from surveyor.mapping.probability_grid import ProbabilityGrid
from surveyor.mapping.scan_input import ScanFilter, ScanInput
from surveyor.mapping.scan_trajectory import scan_poses_from_nodes
from surveyor.mapping.trajectory_refinement import RefinementResult, refine_trajectory
from surveyor.odometry.pose_extrapolator import PoseExtrapolator
from surveyor.odometry.wheel_params import WheelParams
from surveyor.sensors.scan_points import RangeData

ScanProgress = Callable[[int, float], None]  # scans done, log seconds since the first scan
PhaseProgress = Callable[[str], None]  # the name of the phase starting

NONFINITE_SCAN_STAMP = "scan with a non-finite stamp"


@dataclass
class MapInputs:
    """What the log offers (the runner decides it from the log's topics)."""

    odometry: bool = False  # Odometry or WheelState messages will come
    wheels: WheelParams | None = None  # robot geometry: integrate WheelState, fuse wheels
    fuse_imu: bool = False  # fuse IMU messages with the odometry for the prediction
    level_with_imu: bool = False  # level scans by the IMU's tilt
    scan_filter: ScanFilter | None = None  # point filters on each scan (sensor frame)


@dataclass
class MapResult:
    trajectory: Trajectory  # every scan: the tracking frame in the map frame
    scan_poses: Trajectory  # every scan: the scanner in the map frame
    grid: ProbabilityGrid  # the map, rendered from the nodes' scans at output.resolution
    stats: dict[str, object]  # counts and timings for the report
    warnings: list[str] = field(default_factory=list)
    skipped: Counter[str] = field(default_factory=Counter)  # messages not used, per reason


class MapBuilder:
    def __init__(
        self,
        config: MapConfig,
        inputs: MapInputs,
        progress: ScanProgress | None = None,
        on_phase: PhaseProgress | None = None,
    ) -> None:
        self.config = config
        c = config.input
        self.odometry: OdometryInput | None = None
        if inputs.odometry:
            fusion = c.fusion if inputs.fuse_imu else None
            self.odometry = OdometryInput(inputs.wheels, fusion)
        self.gravity: GravityEstimator | None = None
        if inputs.level_with_imu:
            self.gravity = GravityEstimator(config.local_slam.imu_gravity_time_constant)
        self._imu_mounted = False
        r = config.range
        self.scans = ScanInput(
            c.tracking_frame,
            r.min_range,
            r.max_range,
            r.missing_data_ray_length,
            inputs.scan_filter,
        )
        buffer = self.odometry.buffer if self.odometry is not None else None
        self.local = LocalTrajectoryBuilder(
            config.local_slam, PoseExtrapolator(buffer), gravity=self.gravity
        )
        self.graph = PoseGraph(config.pose_graph)
        self.lag_tracker: OdometryLagTracker | None = None
        if buffer is not None:
            if c.odometry_time_offset == "auto":
                self.lag_tracker = OdometryLagTracker(c.odometry_lag)
            else:
                buffer.time_offset = float(c.odometry_time_offset)
        self.progress, self.on_phase = progress, on_phase
        self.skipped: Counter[str] = Counter()
        self.final_seconds = 0.0
        self.refinement: RefinementResult | None = None
        self._waiting: deque[LaserScan] = deque()
        self._first_stamp: float | None = None
        # Per scan, in the order matched:
        self.scan_stamps: list[float] = []
        self.scan_local: list[F64] = []
        self.scan_mounts: list[F64] = []  # the scanner's pose on the robot
        self.scan_last_node: list[int] = []  # newest node at or before each scan, -1 if none
        self.scan_hits: list[F64] = []  # every scan's returns, for the refinement
        self.node_scans: list[RangeData] = []

    # --- messages in ----------------------------------------------------------------------

    def add_transform(self, msg: TransformStamped) -> None:
        self.scans.add_transform(msg)

    def add_odometry(self, msg: Odometry | WheelState) -> None:
        if self.odometry is not None:
            self.odometry.add(msg)
            self._release_covered()

    def add_imu(self, msg: Imu) -> None:
        if self.gravity is not None:
            if not self._imu_mounted:  # mounted sensor: its rotation is looked up once
                self._imu_mounted = True
                mount = self.scans.rotation(msg.frame_id, msg.stamp)
                if mount is not None:  # else the IMU's axes are taken as the tracking frame's
                    self.gravity.mount = mount
            self.gravity.add(msg)
        if self.odometry is not None:
            if self.odometry.fusion is not None:
                self.odometry.add(msg)
            self._release_covered()

    def add_scan(self, scan: LaserScan) -> None:
        if not np.isfinite(scan.stamp):
            self.skipped[NONFINITE_SCAN_STAMP] += 1
            return
        if self.odometry is None:
            self._match(scan)
            return
        self._waiting.append(scan)
        wait = self.config.input.odometry_wait_seconds
        while self._waiting and scan.stamp - self._waiting[0].stamp > wait:
            self._match(self._waiting.popleft())

    def _release_covered(self) -> None:
        assert self.odometry is not None
        while self._waiting and self.odometry.last_time >= self._waiting[0].stamp:
            self._match(self._waiting.popleft())

    # --- local SLAM, then the pose graph --------------------------------------------------

    def _match(self, scan: LaserScan) -> None:
        if self._first_stamp is None:
            self._first_stamp = scan.stamp
        data, mount = self.scans.range_data(scan)
        self.scan_mounts.append(mount)
        for res in self.local.add_scan(data):
            self._record(res)
        if self.progress is not None:
            self.progress(len(self.scan_mounts), scan.stamp - self._first_stamp)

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
            if self.config.input.odometry_constraints:
                odom = self.local.extrapolator.odometry_at(res.stamp)
            self.graph.add_node(
                res.stamp, res.local_pose, res.matched_points, res.inserted_into, odom
            )
            self.node_scans.append(res.range_data)
        self.scan_last_node.append(len(self.graph.nodes) - 1)

    def _update_odometry_lag(self) -> None:
        assert self.lag_tracker is not None and self.odometry is not None
        buffer = self.odometry.buffer
        t, p = buffer.raw()
        lag = self.lag_tracker.update(t, p[:, 2], buffer.time_offset)
        if lag is None:
            return
        buffer.time_offset = lag
        self.local.extrapolator.odometry_changed()
        if self.config.input.odometry_constraints and self.graph.nodes:
            stamps = np.array([n.stamp for n in self.graph.nodes])
            for node, pose in zip(self.graph.nodes, buffer.at_many(stamps), strict=True):
                if node.odometry is not None:
                    node.odometry = pose

    # --- the end of the log ---------------------------------------------------------------

    def drain(self) -> None:
        """Match the scans still waiting for odometry or accumulating (the end of the log)."""
        if self.odometry is not None:
            self.odometry.flush()
        while self._waiting:
            self._match(self._waiting.popleft())
        for res in self.local.flush():
            self._record(res)

    def finish(self) -> MapResult:
        """Match what is still waiting, optimize the whole graph, refine every scan's pose
        and render the map."""
        self.drain()
        self._phase("final optimization")
        t0 = time.perf_counter()
        g = self.graph
        g.search_unchecked_submaps()
        g.optimize(final=True)
        if self.config.refinement.enabled and g.nodes:
            self._phase("trajectory refinement")
            self._refine()
        self.final_seconds = time.perf_counter() - t0
        self._phase("rendering the map")
        traj = self.trajectory()
        scanner = se2.compose(traj.se2(), np.array(self.scan_mounts).reshape(-1, 3))
        grid = render_grid(
            np.array([n.global_pose for n in g.nodes]).reshape(-1, 3),
            self.node_scans,
            self.config.output.resolution,
            self.config.local_slam.submaps.range_data_inserter,
        )
        return MapResult(
            traj,
            Trajectory.from_se2(traj.stamps, scanner),
            grid,
            self.stats(),
            self.warnings(),
            Counter(self.skipped),
        )

    def _refine(self) -> None:
        # A node's row is the scan at which the newest node changes.
        rows = np.flatnonzero(np.diff(np.asarray(self.scan_last_node), prepend=-1))
        self.refinement = refine_trajectory(
            self._graph_poses(), self.scan_hits, rows, self.node_scans, self.config.refinement
        )
        refined = self.refinement.poses
        for node, row in zip(self.graph.nodes, rows, strict=True):
            node.global_pose = refined[row].copy()

    def _phase(self, name: str) -> None:
        if self.on_phase is not None:
            self.on_phase(name)

    def trajectory(self) -> Trajectory:
        """Every scan's pose: refined when the final refinement ran, else the pose graph's."""
        t = np.asarray(self.scan_stamps)
        if self.refinement is not None:
            return Trajectory.from_se2(t, self.refinement.poses)
        return Trajectory.from_se2(t, self._graph_poses())

    def _graph_poses(self) -> F64:
        nodes = self.graph.nodes
        return scan_poses_from_nodes(
            np.asarray(self.scan_stamps),
            np.asarray(self.scan_local).reshape(-1, 3),
            np.asarray(self.scan_last_node),
            np.array([n.stamp for n in nodes]),
            np.array([n.local_pose for n in nodes]).reshape(-1, 3),
            np.array([n.global_pose for n in nodes]).reshape(-1, 3),
        )

    def warnings(self) -> list[str]:
        out = list(self.scans.warnings)
        buffer = self.odometry.buffer if self.odometry is not None else None
        # Worth a warning from 20 ms on; below that it is within a scan-matching step of zero.
        if buffer is not None and self.lag_tracker is not None and abs(buffer.time_offset) >= 0.02:
            out.append(
                f"the odometry lags the scans by {buffer.time_offset:+.3f} s (estimated from "
                "the matched scans); its stamps were shifted by that much"
            )
        return out

    def stats(self) -> dict[str, object]:
        """What the report says of the SLAM run (counts, timings, estimates)."""
        g, local = self.graph, self.local
        buffer = self.odometry.buffer if self.odometry is not None else None
        adopted = self.lag_tracker.adopted if self.lag_tracker is not None else None
        stamps = self.scan_stamps
        return {
            "scans_used": len(stamps),
            "log_seconds": stamps[-1] - stamps[0] if len(stamps) > 1 else 0.0,
            "nodes": len(g.nodes),
            "submaps": len(g.submaps),
            "constraints": len(g.constraints),
            "loop_closure_constraints": g.num_loop_closures,
            "loop_closure_searches": g.builder.searched,
            "loop_closure_mean_window_m": g.builder.window_sum / max(g.builder.searched, 1),
            "optimizations": len(g.optimization_seconds),
            "optimization_seconds_total": float(sum(g.optimization_seconds)),
            "final_optimization_seconds": self.final_seconds,
            "refinement": _refinement_stats(self.refinement),
            "points_filtered": dict(self.scans.points_filtered),
            **(
                self.odometry.stats()
                if self.odometry is not None
                else {"fusion": None, "odometry_samples_rejected": 0}
            ),
            "odometry_constraints_gated": g.odometry_constraints_gated,
            "odometry_time_offset": buffer.time_offset if buffer is not None else None,
            "odometry_lag_confidence": adopted.confidence if adopted is not None else None,
            "hypotheses_chosen": dict(local.hypotheses_chosen),
            "prior_overruled": local.prior_overruled,
            "scans_without_odometry": local.scans_without_odometry,
            "late_scans": local.late_scans,
            "gravity_alignment": (
                {
                    "imu_messages": self.gravity.messages,
                    "max_tilt_deg": math.degrees(self.gravity.max_tilt),
                }
                if self.gravity is not None
                else None
            ),
        }


def _refinement_stats(r: RefinementResult | None) -> dict[str, object] | None:
    if r is None:
        return None
    return {
        "seconds": r.seconds,
        "mean_correction_m": r.mean_correction,
        "shift_per_iteration_m": r.shift_per_iteration,
    }
