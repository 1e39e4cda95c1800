"""Local SLAM: match each scan against the active submap, then insert it (Cartographer's 2D
local trajectory builder).

Per scan: predict the pose (odometry or past motion), voxel-filter the returns, optionally run
the real-time correlative matcher around the prediction, refine with the least-squares matcher,
and — when the motion filter accepts the scan — insert it into both active submaps. Every scan
gets a local pose; only accepted scans become pose-graph nodes.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray
from pydantic import BaseModel, ConfigDict, Field

from surveyor.core import se2
from surveyor.mapping.motion_filter import MotionFilter, MotionFilterOptions
from surveyor.mapping.probability_grid import ProbabilityGrid
from surveyor.mapping.scan_matching.least_squares import (
    LeastSquaresMatcher,
    LeastSquaresOptions,
    interpolate,
)
from surveyor.mapping.scan_matching.real_time_correlative import (
    RealTimeCorrelativeMatcher,
    RealTimeCorrelativeOptions,
)
from surveyor.mapping.submaps import ActiveSubmaps, Submap, SubmapsOptions
from surveyor.odometry.pose_extrapolator import PoseExtrapolator
from surveyor.sensors.point_filters import (
    AdaptiveVoxelFilterOptions,
    adaptive_voxel_filter,
    voxel_filter,
)
from surveyor.sensors.scan_points import RangeData

F64 = NDArray[np.float64]


class LocalSlamOptions(BaseModel):
    model_config = ConfigDict(extra="forbid")
    voxel_filter_size: float = 0.025
    adaptive_voxel_filter: AdaptiveVoxelFilterOptions = Field(
        default_factory=AdaptiveVoxelFilterOptions
    )
    use_online_correlative_scan_matching: bool = True
    real_time_correlative: RealTimeCorrelativeOptions = Field(
        default_factory=RealTimeCorrelativeOptions
    )
    least_squares: LeastSquaresOptions = Field(default_factory=LeastSquaresOptions)
    motion_filter: MotionFilterOptions = Field(default_factory=MotionFilterOptions)
    submaps: SubmapsOptions = Field(default_factory=SubmapsOptions)
    # Odometry can be wrong outright (fr079's reports forward motion while the robot backs up):
    # when the odometry prediction and the prediction from past matched poses differ by more
    # than this (m), the correlative matcher searches around both and takes the pose-only one
    # if its score is higher by the margin.
    odometry_doubt_distance: float = 0.05
    odometry_doubt_score_margin: float = 0.05
    # After the least-squares match, match again with these weak (translation, rotation) prior
    # weights and keep that pose when its misfit is lower by this fraction: the prediction,
    # not the scan, was holding the pose (None: no second match).
    prior_check_weights: tuple[float, float] | None = (1.0, 1.0)
    prior_check_margin: float = 0.5


@dataclass(slots=True)
class LocalResult:
    stamp: float
    local_pose: F64  # tracking frame in the local SLAM frame
    matched_points: F64  # filtered returns used for matching (tracking frame)
    range_data: RangeData  # the full scan (tracking frame)
    inserted_into: list[Submap]  # empty when the motion filter dropped the scan
    score: float  # correlative score (mean probability), NaN when not run


class LocalTrajectoryBuilder:
    def __init__(self, options: LocalSlamOptions, extrapolator: PoseExtrapolator) -> None:
        self.options = options
        self.extrapolator = extrapolator
        self.submaps = ActiveSubmaps(options.submaps)
        self.motion_filter = MotionFilter(options.motion_filter)
        self.correlative = RealTimeCorrelativeMatcher(options.real_time_correlative)
        self.least_squares = LeastSquaresMatcher(options.least_squares)
        self.num_scans = 0
        self.odometry_overruled = 0  # scans whose odometry prediction lost to the pose-only one
        self.prior_overruled = 0
        w = options.prior_check_weights or (1.0, 1.0)
        self._weak_matcher = LeastSquaresMatcher(
            options.least_squares.model_copy(
                update={"translation_weight": w[0], "rotation_weight": w[1]}
            )
        )

    def _pose_only_hypothesis(self, stamp: float, predicted: F64) -> F64 | None:
        if not self.extrapolator.uses_odometry_at(stamp):
            return None
        alt = self.extrapolator.predict_from_poses()
        if np.hypot(*(alt[:2] - predicted[:2])) <= self.options.odometry_doubt_distance:
            return None
        return alt

    def _check_prior(self, grid: ProbabilityGrid, pts: F64, pose: F64, prior: F64) -> F64:
        """The pose again with a weak pull toward the prediction; taken when the scan fits
        clearly better there, i.e. when the prediction, not the geometry, held the match."""
        o = self.options
        weak = self._weak_matcher.match(grid, pts, pose, prior_pose=prior).pose
        fit_strong = _misfit(grid, pts, pose)
        fit_weak = _misfit(grid, pts, weak)
        if fit_weak < (1.0 - o.prior_check_margin) * fit_strong:
            self.prior_overruled += 1
            return weak
        return pose

    def add_range_data(self, data: RangeData) -> LocalResult:
        o = self.options
        pts = voxel_filter(data.hits, o.voxel_filter_size)
        pts = adaptive_voxel_filter(pts, o.adaptive_voxel_filter)
        predicted = self.extrapolator.predict(data.stamp)
        pose = predicted
        score = float("nan")
        submap = self.submaps.matching_submap
        if len(pts) == 0:
            # Nothing to match or insert; the scan still gets a (predicted) pose.
            self.extrapolator.add_pose(data.stamp, pose)
            return LocalResult(data.stamp, pose, pts, data, [], score)
        if submap is not None and submap.num_range_data > 0:
            initial = predicted
            if o.use_online_correlative_scan_matching:
                res = self.correlative.match(submap.grid, pts, predicted)
                alt = self._pose_only_hypothesis(data.stamp, predicted)
                if alt is not None:
                    res_alt = self.correlative.match(submap.grid, pts, alt)
                    if res_alt.score > res.score + o.odometry_doubt_score_margin:
                        predicted, res = alt, res_alt
                        self.odometry_overruled += 1
                initial, score = res.pose, res.score
            # As Cartographer: translation pulled toward the prediction, rotation toward the
            # correlative result (the correlative search is only good to about one cell).
            prior = np.array([predicted[0], predicted[1], initial[2]])
            pose = self.least_squares.match(submap.grid, pts, initial, prior_pose=prior).pose
            if o.prior_check_weights is not None:
                pose = self._check_prior(submap.grid, pts, pose, prior)
        self.extrapolator.add_pose(data.stamp, pose)
        self.num_scans += 1
        inserted: list[Submap] = []
        if not self.motion_filter.is_similar(data.stamp, pose):
            hits = se2.transform_points(pose, data.hits)
            misses = se2.transform_points(pose, data.misses)
            origin = se2.transform_points(pose, data.origin[None, :])[0]
            inserted = self.submaps.insert(hits, origin, misses)
        return LocalResult(data.stamp, pose, pts, data, inserted, score)


def _misfit(grid: ProbabilityGrid, pts: F64, pose: F64) -> float:
    p, _ = interpolate(grid, se2.transform_points(pose, pts))
    return float(np.mean((1.0 - p) ** 2))
