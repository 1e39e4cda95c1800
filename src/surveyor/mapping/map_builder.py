"""2D SLAM over a stream of sensor messages: the object every mapping job drives.

Feed it scans, odometry, IMU and transforms in stamp order (``add_scan``, ``add_odometry``,
``add_imu``, ``add_transform``: :class:`~surveyor.mapping.local_slam_stream.LocalSlamStream`),
then ``finish()``. Per scan, local SLAM matches it against the active submap and inserts it;
scans the motion filter accepts become nodes of the pose graph
(:class:`~surveyor.mapping.pose_graph.pose_graph_2d.PoseGraph`), which searches loop closures
and optimizes as it grows. ``finish()`` runs the final optimization and the trajectory
refinement (:mod:`surveyor.mapping.trajectory_refinement`) and renders the map; ``state()``
is what localization in the frozen map loads (:mod:`surveyor.mapping.map_state`). No I/O here.
"""

from __future__ import annotations

import time
from collections import Counter
from dataclasses import dataclass, field

import numpy as np

from surveyor.core import se2
from surveyor.core.arrays import F64
from surveyor.core.trajectory import Trajectory
from surveyor.mapping.local_slam_stream import (
    LocalSlamStream,
    MapInputs,
    PhaseProgress,
    ScanProgress,
)
from surveyor.mapping.local_trajectory_builder import LocalResult
from surveyor.mapping.map_config import MapConfig
from surveyor.mapping.map_render import render_grid
from surveyor.mapping.map_state import FrozenSubmap, MapState
from surveyor.mapping.pose_graph.frozen_trajectories import add_frozen
from surveyor.mapping.pose_graph.pose_graph_2d import PoseGraph
from surveyor.mapping.probability_grid import ProbabilityGrid
from surveyor.mapping.scan_trajectory import scan_poses_from_nodes
from surveyor.mapping.trajectory_refinement import RefinementResult, refine_trajectory
from surveyor.sensors.scan_points import RangeData

__all__ = [
    "MapBuilder",
    "MapInputs",
    "MapResult",
    "PhaseProgress",
    "ScanProgress",
]


@dataclass
class MapResult:
    trajectory: Trajectory  # every scan: the tracking frame in the map frame
    scan_poses: Trajectory  # every scan: the scanner in the map frame
    grid: ProbabilityGrid  # the map, rendered from the nodes' scans at output.resolution
    stats: dict[str, object]  # counts and timings for the report
    warnings: list[str] = field(default_factory=list)
    skipped: Counter[str] = field(default_factory=Counter)  # messages not used, per reason
    # The scanner's poses from the pose graph before the refinement (None: no refinement ran).
    graph_scan_poses: Trajectory | None = None


class MapBuilder(LocalSlamStream):
    def __init__(
        self,
        config: MapConfig,
        inputs: MapInputs,
        progress: ScanProgress | None = None,
        on_phase: PhaseProgress | None = None,
        frozen: MapState | None = None,
        hold: bool = True,
    ) -> None:
        """``frozen``: a saved state (with its node scans) whose trajectories this run's join,
        held fixed (``hold`` false: optimized with the new ones); the log fed then starts a new
        trajectory."""
        super().__init__(config, inputs, progress)
        self.on_phase = on_phase
        self.graph = PoseGraph(config.pose_graph)
        self.final_seconds = 0.0
        self.refinement: RefinementResult | None = None
        self.scan_last_node: list[int] = []  # newest node at or before each scan, -1 if none
        self.scan_hits: list[F64] = []  # every scan's returns, for the refinement
        self.node_scans: list[RangeData] = []
        self._trajectory_start = False  # the next node starts a new trajectory
        self.frozen_nodes = 0  # the graph's first nodes, loaded from ``frozen``
        if frozen is not None:
            if frozen.node_scans is None:
                raise ValueError("a frozen state needs its node scans")
            add_frozen(self.graph, frozen, hold)
            self.node_scans = list(frozen.node_scans)
            self.frozen_nodes = len(self.node_scans)
            self._trajectory_start = True

    def on_trajectory_start(self) -> None:
        self._trajectory_start = True

    def _start_pose(self) -> np.ndarray | None:
        """The known start of the trajectory the next node begins (input.start_poses)."""
        pose = self.config.input.start_poses.get(self.graph.trajectory + 1)
        return None if pose is None else np.asarray(pose, dtype=np.float64)

    def on_local_result(self, res: LocalResult) -> None:
        if self.config.refinement.enabled:
            self.scan_hits.append(res.range_data.hits)
        if res.inserted_into:
            odom = None
            if self.config.input.odometry_constraints:
                odom = self.local.extrapolator.graph_odometry(res.stamp)
            self.graph.add_node(
                res.stamp,
                res.local_pose,
                res.matched_points,
                res.inserted_into,
                odom,
                res.gap_travel,
                res.gap_heading_drift,
                self._trajectory_start,
                self._start_pose() if self._trajectory_start else None,
            )
            self._trajectory_start = False
            self.node_scans.append(res.range_data)
        self.scan_last_node.append(len(self.graph.nodes) - 1)

    def on_odometry_shifted(self) -> None:
        if self.config.input.odometry_constraints and self.graph.nodes and self.odometry:
            stamps = np.array([n.stamp for n in self.graph.nodes])
            poses = self.odometry.buffer.at_many(stamps)
            for node, pose in zip(self.graph.nodes, poses, strict=True):
                if node.odometry is not None:
                    node.odometry = pose

    # --- the end of the log ---------------------------------------------------------------

    def finish(self) -> MapResult:
        """Match what is still waiting, optimize the whole graph, refine every scan's pose
        and render the map."""
        self.drain()
        self._phase("final optimization")
        t0 = time.perf_counter()
        g = self.graph
        g.search_unchecked_submaps()
        g.optimize(final=True)
        graph_scanner = None
        if self.config.refinement.enabled and g.nodes:
            self._phase("trajectory refinement")
            graph = self._graph_poses()
            graph_scanner = se2.compose(graph, self.scan_mount_poses())
            self._refine(graph)
        self.final_seconds = time.perf_counter() - t0
        self._phase("rendering the map")
        traj = self.trajectory()
        scanner = se2.compose(traj.se2(), self.scan_mount_poses())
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
            self.input_warnings(),
            Counter(self.skipped),
            None if graph_scanner is None else Trajectory.from_se2(traj.stamps, graph_scanner),
        )

    def _refine(self, graph_poses: F64) -> None:
        # A node's row is the scan at which the newest node changes.
        rows = np.flatnonzero(np.diff(np.asarray(self.scan_last_node), prepend=-1))
        # This run's scans and nodes (frozen ones stay as they were).
        new_scans = self.node_scans[self.frozen_nodes :]
        self.refinement = refine_trajectory(
            graph_poses, self.scan_hits, rows, new_scans, self.config.refinement
        )
        refined = self.refinement.poses
        for node, row in zip(self.graph.nodes[self.frozen_nodes :], rows, strict=True):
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
            np.array([n.trajectory for n in nodes], np.int64),
        )

    def state(self) -> MapState:
        """Everything a later run needs of this one, as plain arrays (after ``finish``)."""
        g = self.graph
        submaps = [
            FrozenSubmap(
                e.submap.local_pose.copy(), e.global_pose.copy(), e.submap.grid, e.submap.finished
            )
            for e in g.submaps
        ]
        cs = g.constraints
        return MapState(
            config=self.config.model_dump(mode="json"),
            submaps=submaps,
            node_stamp=np.array([n.stamp for n in g.nodes]),
            node_local_pose=np.array([n.local_pose for n in g.nodes]).reshape(-1, 3),
            node_global_pose=np.array([n.global_pose for n in g.nodes]).reshape(-1, 3),
            node_points=[n.loop_points for n in g.nodes],
            constraints={
                "submap": [c.submap_id for c in cs],
                "node": [c.node_id for c in cs],
                "relative": [c.relative for c in cs],
                "weights": [(c.translation_weight, c.rotation_weight) for c in cs],
                "loop_closure": [c.loop_closure for c in cs],
            },
            tracking_frame=self.config.input.tracking_frame,
            node_trajectory=np.array([n.trajectory for n in g.nodes], np.int64),
            node_scans=list(self.node_scans),
        )

    def stats(self) -> dict[str, object]:
        """What the report says of the SLAM run (counts, timings, estimates)."""
        g = self.graph
        out = self.input_stats()
        out.update(
            {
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
                "odometry_constraints_gated": g.odometry_constraints_gated,
                "trajectories": _trajectory_stats(g),
            }
        )
        return out


def _trajectory_stats(g: PoseGraph) -> list[dict[str, object]]:
    """Each trajectory: its nodes and, after the first, where it started and when agreeing
    matches linked it into the map (None: never; its part of the map then floats)."""
    counts = Counter(n.trajectory for n in g.nodes)
    held = any(n.frozen for n in g.nodes)  # loaded and held fixed (--add-to), not --resume
    out: list[dict[str, object]] = [
        {"trajectory": t, "nodes": counts[t], "from_state": True, "held": held}
        for t in range(g.frozen_trajectories)
    ] or [{"trajectory": 0, "nodes": counts[0]}]
    for link in g.links:
        linked = link.linked_node is not None
        out.append(
            {
                "trajectory": link.trajectory,
                "nodes": counts[link.trajectory],
                "start_stamp": link.start_stamp,
                "linked": linked,
                "linked_at_node": link.linked_node - link.first_node if linked else None,
                "linked_after_s": (
                    link.linked_stamp - link.start_stamp if link.linked_stamp is not None else None
                ),
                "searches": link.searches if linked else None,
            }
        )
    return out


def _refinement_stats(r: RefinementResult | None) -> dict[str, object] | None:
    if r is None:
        return None
    return {
        "seconds": r.seconds,
        "mean_correction_m": r.mean_correction,
        "shift_per_iteration_m": r.shift_per_iteration,
    }
