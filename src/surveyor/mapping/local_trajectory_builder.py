"""Local SLAM: match each scan against the active submap, then insert it (Cartographer's 2D
local trajectory builder).

Per scan: predict the pose (odometry or past motion), voxel-filter the returns, optionally run
the real-time correlative matcher around the prediction, refine with the least-squares matcher,
and — when the motion filter accepts the scan — insert it into both active submaps. Every scan
gets a local pose; only accepted scans become pose-graph nodes.

:meth:`LocalTrajectoryBuilder.add_scan` is the entry for a stream of scans: it levels each scan
by the IMU's tilt when there is a gravity estimator (mapping.gravity_alignment) and, with
``num_accumulated_range_data`` > 1, merges that many consecutive scans before matching
(mapping.range_data_accumulator); the scans merged before the last one get their poses from the
match of the merged scan moved by the predicted motion between them.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Literal

import numpy as np
from pydantic import BaseModel, ConfigDict, Field

from surveyor.core import se2
from surveyor.core.arrays import F64
from surveyor.mapping.gravity_alignment import GravityEstimator
from surveyor.mapping.motion_filter import MotionFilter, MotionFilterOptions
from surveyor.mapping.probability_grid import ProbabilityGrid
from surveyor.mapping.range_data_accumulator import AccumulatedRangeData, RangeDataAccumulator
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


class WithoutOdometryOptions(BaseModel):
    """Matching of scans that no odometry covers.

    Measured on 150 s of intel around an in-place turn, odometry removed (laser-only): the
    defaults for odometry-covered scans give 0.44 m mean relation error; half of the last motion
    as the prediction, weights 1/1, a ±0.3 m / ±30° correlative window give 0.022 m (0.020 m
    with odometry). The stamps there are delivery times, so consecutive scans zigzag by up to
    20° and repeating the last motion overshoots.
    """

    model_config = ConfigDict(extra="forbid")
    enabled: bool = True
    prediction_damping: float = Field(0.5, ge=0.0, le=1.0)
    linear_search_window: float = Field(0.3, ge=0.0)
    angular_search_window: float = Field(math.radians(30.0), ge=0.0, le=math.pi)
    # Cartographer's; 2 gave 0.0222 m on the full intel 60 s gap but 0.037 m (vs 0.0275) on the
    # 250 s span of tests/test_map_sensors.py and 0.054 (vs 0.022) on 150 s laser-only.
    translation_delta_cost_weight: float = Field(1e-1, ge=0.0)
    translation_weight: float = Field(1.0, ge=0.0)
    rotation_weight: float = Field(1.0, ge=0.0)
    # Also search around the prediction from the pose before the last, and take it when it
    # scores higher by this margin (None: don't). A late scan (captured ~30° of turn earlier)
    # otherwise drags the next prediction out of the window: laser-only intel 4.54 → 0.24 m,
    # aces 1.73 → 1.56 m, the 150 s segment 0.0221 → 0.0216 m; margin 0: 0.31 / 1.77 m.
    skip_last_score_margin: float | None = Field(0.05, ge=0.0)
    # ... but only when the first search scored below this (a good match needs no rival).
    skip_last_below_score: float = Field(1.0, ge=0.0, le=1.0)
    # A blind match more than late_scan_backtrack (m) behind the last pose, against a last
    # step of at least late_scan_min_step (m), is taken as a scan delivered late: the next
    # prediction continues from before it, and the late pose is the rival searched as well.
    # "auto": on when the scan stamps are delivery times (mapping.log_mapper finds bursts);
    # corridors let a blind match slide, so there the prediction decides. Intel with 60 s
    # of odometry gone: 0.0245 → 0.0238 m; off on aces, where laser-only went 1.56 → 1.87 m.
    late_scans: Literal["auto"] | bool = "auto"
    late_scan_backtrack: float = Field(0.07, gt=0.0)
    late_scan_min_step: float = Field(0.02, ge=0.0)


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
    # The converse, for rotation: when the correlative match turns the scan more than this (rad)
    # away from the odometry heading, the heading within this much of the prediction is searched
    # as well, and the wide match is kept only if it scores higher by the margin. Wheel headings
    # over one scan are rarely off by degrees, but a weak match can be: fr079 with 60-scan
    # submaps turned 35° in two scans at score 0.38 and bent the map (1.55 m).
    rotation_doubt_angle: float = Field(math.radians(5.0), gt=0.0)
    rotation_doubt_score_margin: float = Field(0.05, ge=0.0)
    # After the least-squares match, match again with these weak (translation, rotation) prior
    # weights and keep that pose when its misfit is lower by this fraction: the prediction,
    # not the scan, was holding the pose (None: no second match).
    prior_check_weights: tuple[float, float] | None = (1.0, 1.0)
    prior_check_margin: float = 0.5
    # Scans no odometry covers (laser-only logs, odometry gaps): the pose-only prediction is
    # much poorer, so search wider and pull less toward it.
    without_odometry: WithoutOdometryOptions = Field(
        default_factory=lambda: WithoutOdometryOptions()
    )
    # Consecutive scans merged into one before matching (Cartographer's option of this name):
    # for scanners that publish a revolution in parts, or too few points per message. 1: none.
    num_accumulated_range_data: int = Field(1, ge=1)
    # Logs with an IMU: level each scan by the IMU's tilt before matching and insertion
    # (mapping.gravity_alignment). On by default, as Cartographer with use_imu_data: on the
    # simulated level worlds the estimate stays near 0.5° (3.6° while the robot first speeds
    # up), ranges change by < 0.2 %, and ATE does not suffer (office 3.7 mm either way, loop
    # 8.9 → 8.5 mm); a robot pitched 8.6° maps at 10 mm with it, 34 mm without.
    use_imu_gravity_alignment: bool = True
    # Seconds; the complementary filter's tilt correction toward the accelerometer (used when
    # the IMU reports no orientation). Long, so accelerating and braking barely tip it.
    imu_gravity_time_constant: float = Field(10.0, gt=0.0)


@dataclass(slots=True)
class LocalResult:
    stamp: float
    local_pose: F64  # tracking frame in the local SLAM frame
    matched_points: F64  # filtered returns used for matching (tracking frame)
    range_data: RangeData  # the full scan (tracking frame)
    inserted_into: list[Submap]  # empty when the motion filter dropped the scan
    score: float  # correlative score (mean probability), NaN when not run


class LocalTrajectoryBuilder:
    def __init__(
        self,
        options: LocalSlamOptions,
        extrapolator: PoseExtrapolator,
        gravity: GravityEstimator | None = None,
    ) -> None:
        self.options = options
        self.extrapolator = extrapolator
        self.gravity = gravity
        self.accumulator = RangeDataAccumulator(options.num_accumulated_range_data)
        self._last_match: tuple[float, F64] | None = None
        self._match_motion: tuple[float, F64] | None = None  # (Δt, motion) of the last two
        self.submaps = ActiveSubmaps(options.submaps)
        self.motion_filter = MotionFilter(options.motion_filter)
        self.correlative = RealTimeCorrelativeMatcher(options.real_time_correlative)
        self.least_squares = LeastSquaresMatcher(options.least_squares)
        # Within rotation_doubt_angle of the prediction (the rotation doubt's rival search).
        self._narrow_correlative = RealTimeCorrelativeMatcher(
            options.real_time_correlative.model_copy(
                update={
                    "angular_search_window": min(
                        options.rotation_doubt_angle,
                        options.real_time_correlative.angular_search_window,
                    )
                }
            )
        )
        wo = options.without_odometry
        self._blind_correlative = RealTimeCorrelativeMatcher(
            options.real_time_correlative.model_copy(
                update={
                    "linear_search_window": wo.linear_search_window,
                    "angular_search_window": wo.angular_search_window,
                    "translation_delta_cost_weight": wo.translation_delta_cost_weight,
                }
            )
        )
        self._blind_least_squares = LeastSquaresMatcher(
            options.least_squares.model_copy(
                update={
                    "translation_weight": wo.translation_weight,
                    "rotation_weight": wo.rotation_weight,
                }
            )
        )
        self.scans_without_odometry = 0
        self.num_scans = 0
        self.odometry_overruled = 0  # scans whose odometry prediction lost to the pose-only one
        self.rotation_kept = 0  # scans whose wide-angle match lost to the odometry heading
        self.prior_overruled = 0
        self.last_skipped = 0  # blind scans matched around the pose before the last
        self.late_scans = 0  # blind scans taken as delivered out of capture order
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

    def add_scan(self, data: RangeData) -> list[LocalResult]:
        """One scan of the stream; returns the results of the scans it completes (none while
        accumulating), oldest first, one per input scan."""
        if self.gravity is not None:
            data = self.gravity.level(data)
        if self.options.num_accumulated_range_data == 1:
            return [self.add_range_data(data)]
        if not self.accumulator.add(data):
            return []
        return self.flush()

    def flush(self) -> list[LocalResult]:
        """Match what is accumulated, even fewer scans than asked (the end of a log)."""
        acc = self.accumulator.take(self._relative_motion)
        return [] if acc is None else self._add_accumulated(acc)

    def _add_accumulated(self, acc: AccumulatedRangeData) -> list[LocalResult]:
        parts = acc.parts if len(acc.parts) > 1 else None
        res = self.add_range_data(acc.merged, parts)
        empty = np.zeros((0, 2))
        out = [
            LocalResult(src.stamp, se2.compose(res.local_pose, rel), empty, src, [], math.nan)
            for src, rel in zip(acc.sources[:-1], acc.part_poses[:-1], strict=True)
        ]
        out.append(res)
        return out

    def _relative_motion(self, t_part: float, t_last: float) -> F64:
        """The tracking frame at ``t_part`` as a pose in the one at ``t_last``: from odometry,
        as the extrapolator predicts; else the last matched motion at its rate."""
        e = self.extrapolator
        a, b = e.odometry_at(t_part), e.odometry_at(t_last)
        if a is not None and b is not None:
            return se2.between(b, a)
        if self._match_motion is None or self._match_motion[0] <= 0:
            return np.zeros(3)
        dt, motion = self._match_motion
        return motion * ((t_part - t_last) / dt)

    def _record_pose(self, stamp: float, pose: F64, blind: bool = False) -> None:
        wo = self.options.without_odometry
        if (
            blind
            and wo.late_scans is True
            and self.extrapolator.is_backtrack(pose, wo.late_scan_min_step, wo.late_scan_backtrack)
        ):
            self.late_scans += 1
            self.extrapolator.add_late_pose(stamp, pose)
            return  # nor does it set the motion rate used to deskew accumulated parts
        self.extrapolator.add_pose(stamp, pose)
        if self._last_match is not None:
            t0, p0 = self._last_match
            self._match_motion = (stamp - t0, se2.between(p0, pose))
        self._last_match = (stamp, pose)

    def add_range_data(
        self, data: RangeData, parts: Sequence[RangeData] | None = None
    ) -> LocalResult:
        """Match and insert one range data; ``parts`` (accumulated scans, in ``data``'s frame)
        are inserted each from its own origin instead of ``data`` as one."""
        o = self.options
        pts = voxel_filter(data.hits, o.voxel_filter_size)
        pts = adaptive_voxel_filter(pts, o.adaptive_voxel_filter)
        wo = o.without_odometry
        blind = wo.enabled and not self.extrapolator.uses_odometry_at(data.stamp)
        if blind:
            self.scans_without_odometry += 1
            predicted = self.extrapolator.predict_from_poses(wo.prediction_damping)
        else:
            predicted = self.extrapolator.predict(data.stamp)
        correlative = self._blind_correlative if blind else self.correlative
        least_squares = self._blind_least_squares if blind else self.least_squares
        pose = predicted
        score = float("nan")
        submap = self.submaps.matching_submap
        if len(pts) == 0:
            # Nothing to match or insert; the scan still gets a (predicted) pose.
            self._record_pose(data.stamp, pose)
            return LocalResult(data.stamp, pose, pts, data, [], score)
        if submap is not None and submap.num_range_data > 0:
            initial = predicted
            if o.use_online_correlative_scan_matching:
                res = correlative.match(submap.grid, pts, predicted)
                alt = self._pose_only_hypothesis(data.stamp, predicted)
                if alt is not None:
                    res_alt = self.correlative.match(submap.grid, pts, alt)
                    if res_alt.score > res.score + o.odometry_doubt_score_margin:
                        predicted, res = alt, res_alt
                        self.odometry_overruled += 1
                turn = abs(math.remainder(res.pose[2] - predicted[2], 2 * math.pi))
                if not blind and turn > o.rotation_doubt_angle:
                    res_near = self._narrow_correlative.match(submap.grid, pts, predicted)
                    if res.score <= res_near.score + o.rotation_doubt_score_margin:
                        res = res_near
                        self.rotation_kept += 1
                if (
                    blind
                    and wo.skip_last_score_margin is not None
                    and res.score < wo.skip_last_below_score
                ):
                    skip = self.extrapolator.predict_skipping_last(wo.prediction_damping)
                    if skip is not None:
                        res_skip = correlative.match(submap.grid, pts, skip)
                        if res_skip.score > res.score + wo.skip_last_score_margin:
                            predicted, res = skip, res_skip
                            self.last_skipped += 1
                initial, score = res.pose, res.score
            # As Cartographer: translation pulled toward the prediction, rotation toward the
            # correlative result (the correlative search is only good to about one cell).
            prior = np.array([predicted[0], predicted[1], initial[2]])
            pose = least_squares.match(submap.grid, pts, initial, prior_pose=prior).pose
            # Blind matching already pulls weakly: a second weak match would repeat it.
            if o.prior_check_weights is not None and not blind:
                pose = self._check_prior(submap.grid, pts, pose, prior)
        self._record_pose(data.stamp, pose, blind)
        self.num_scans += 1
        inserted: list[Submap] = []
        if not self.motion_filter.is_similar(data.stamp, pose):
            if parts is None:
                hits = se2.transform_points(pose, data.hits)
                misses = se2.transform_points(pose, data.misses)
                origin = se2.transform_points(pose, data.origin[None, :])[0]
                inserted = self.submaps.insert(hits, origin, misses)
            else:
                inserted = self.submaps.insert_parts(
                    [
                        (
                            se2.transform_points(pose, p.hits),
                            se2.transform_points(pose, p.origin[None, :])[0],
                            se2.transform_points(pose, p.misses),
                        )
                        for p in parts
                    ]
                )
        return LocalResult(data.stamp, pose, pts, data, inserted, score)


def _misfit(grid: ProbabilityGrid, pts: F64, pose: F64) -> float:
    p, _ = interpolate(grid, se2.transform_points(pose, pts))
    return float(np.mean((1.0 - p) ** 2))
