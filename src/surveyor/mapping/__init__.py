"""2D SLAM: probability grids, range insertion, submaps, scan matching, pose graph.

The map builder and its configuration, local SLAM, grids and submaps, refinement and rendering
(the matchers are exported by ``mapping.scan_matching``, the pose graph by ``mapping.pose_graph``).
"""

from surveyor.core.lazy_exports import attach as _attach

_EXPORTS = {
    "GravityEstimator": "gravity_alignment",
    "MatchedMotion": "matched_motion",
    "LocalSlamOptions": "local_trajectory_builder",
    "LocalTrajectoryBuilder": "local_trajectory_builder",
    "WithoutOdometryOptions": "local_trajectory_builder",
    "MapBuilder": "map_builder",
    "MapInputs": "local_slam_stream",
    "LocalSlamStream": "local_slam_stream",
    "MapResult": "map_builder",
    "PhaseProgress": "local_slam_stream",
    "MapState": "map_state",
    "FrozenSubmap": "map_state",
    "MapConfig": "map_config",
    "MapInputOptions": "map_config",
    "render_grid": "map_render",
    "MotionFilter": "motion_filter",
    "MotionFilterOptions": "motion_filter",
    "OdometryInput": "odometry_input",
    "OdometryLagOptions": "odometry_lag",
    "OdometryLagTracker": "odometry_lag",
    "ProbabilityGrid": "probability_grid",
    "RangeDataAccumulator": "range_data_accumulator",
    "RangeDataInserter": "range_insertion",
    "RangeDataInserterOptions": "range_insertion",
    "ScanFilter": "scan_input",
    "ScanInput": "scan_input",
    "scan_poses_from_nodes": "scan_trajectory",
    "ActiveSubmaps": "submaps",
    "Submap": "submaps",
    "SubmapsOptions": "submaps",
    "RefinementOptions": "trajectory_refinement",
    "refine_trajectory": "trajectory_refinement",
}

__all__ = sorted(_EXPORTS)
__getattr__, __dir__ = _attach(__name__, _EXPORTS)
