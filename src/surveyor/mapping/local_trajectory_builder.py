"""Local SLAM: match each scan against the active submap, then insert it (Cartographer's 2D
local trajectory builder).

:meth:`LocalTrajectoryBuilder.add_range_data` is one scan's local SLAM, step by step: filter
the returns, predict the pose, choose the correlative match among a few pose hypotheses
(:mod:`surveyor.mapping.pose_hypotheses`), refine it by least squares against the probability
grid, feed the pose to the extrapolator, and insert the scan into both active submaps when the
motion filter accepts it. Every scan gets a local pose; only inserted scans become pose-graph
nodes.

:meth:`LocalTrajectoryBuilder.add_scan` is the entry for a stream of scans: it levels each scan
by the IMU's tilt when there is a gravity estimator (mapping.gravity_alignment) and, with
``num_accumulated_range_data`` > 1, merges that many consecutive scans before matching
(mapping.range_data_accumulator); the scans merged before the last one get their poses from the
match of the merged scan moved by the predicted motion between them.
"""

from __future__ import annotations

import math
from collections import Counter
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
from pydantic import BaseModel, ConfigDict, Field

from surveyor.core import se2
from surveyor.core.arrays import F64
from surveyor.mapping.gravity_alignment import GravityEstimator
from surveyor.mapping.imu_rotation import GyroYaw
from surveyor.mapping.local_matchers import LocalMatchers
from surveyor.mapping.log_gaps import GapDetector
from surveyor.mapping.motion_filter import MotionFilter, MotionFilterOptions
from surveyor.mapping.pose_hypotheses import (
    ODOMETRY_HEADING,
    POSE_ONLY,
    PREDICTION,
    RIVALS,
    SKIP_LAST,
    WIDE,
    Hypothesis,
    prefer,
)
from surveyor.mapping.probability_grid import ProbabilityGrid
from surveyor.mapping.range_data_accumulator import AccumulatedRangeData, RangeDataAccumulator
from surveyor.mapping.scan_matching.least_squares import (
    LeastSquaresOptions,
    interpolate,
)
from surveyor.mapping.scan_matching.real_time_correlative import (
    CorrelativeResult,
    RealTimeCorrelativeMatcher,
    RealTimeCorrelativeOptions,
)
from surveyor.mapping.submaps import ActiveSubmaps, Submap, SubmapsOptions
from surveyor.odometry.odometry_calibration import OdometryCalibrationOptions
from surveyor.odometry.pose_extrapolator import PoseExtrapolator
from surveyor.sensors.point_filters import (
    AdaptiveVoxelFilterOptions,
    adaptive_voxel_filter,
    voxel_filter,
)
from surveyor.sensors.scan_points import RangeData


class WithoutOdometryOptions(BaseModel):
    """Matching of scans that no odometry covers (laser-only logs, odometry gaps): the
    prediction from past motion alone is much poorer, so the search is wider and the pull
    toward the prediction weaker."""

    model_config = ConfigDict(extra="forbid")
    enabled: bool = True
    # Fraction of the last per-scan motion assumed to continue: 1, constant velocity; less
    # pulls toward standing still, for zigzagging stamps (the delivery_time_stamps profile).
    prediction_damping: float = Field(1.0, ge=0.0, le=1.0)
    linear_search_window: float = Field(0.3, ge=0.0)  # m
    angular_search_window: float = Field(math.radians(30.0), ge=0.0, le=math.pi)  # rad
    translation_delta_cost_weight: float = Field(1e-1, ge=0.0)
    translation_weight: float = Field(1.0, ge=0.0)
    rotation_weight: float = Field(1.0, ge=0.0)
    # The skip_last hypothesis (mapping.pose_hypotheses): search also around the prediction
    # from the pose before the last, taken when it scores higher by this margin (None: don't),
    # and only when the first search scored below skip_last_below_score.
    skip_last_score_margin: float | None = Field(0.05, ge=0.0)
    skip_last_below_score: float = Field(1.0, ge=0.0, le=1.0)
    # A blind match more than late_scan_backtrack (m) behind the last pose, against a last step
    # of at least late_scan_min_step (m), is taken as a scan delivered late: the next prediction
    # continues from before it, and the late pose is the rival searched as well. Scans come late
    # only with delivery-time stamps (the delivery_time_stamps profile turns this on).
    late_scans: bool = False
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
    # Odometry's scale and heading drift learnt from the matched motion, taken out of the
    # prediction and the graph's odometry edges (odometry.odometry_calibration).
    odometry_calibration: OdometryCalibrationOptions = Field(
        default_factory=OdometryCalibrationOptions
    )
    # The pose_only hypothesis: odometry can be wrong outright, so when the odometry prediction
    # and the one from past matched poses differ by more than this (m), both are searched and
    # the pose-only one is taken if its score is higher by the margin.
    odometry_doubt_distance: float = 0.05
    odometry_doubt_score_margin: float = 0.05
    # The odometry_heading hypothesis: a correlative match turning the scan more than this (rad)
    # away from the prediction must beat the match within that angle by the margin. Wheel
    # headings over one scan are rarely off by degrees; a weak match can be.
    rotation_doubt_angle: float = Field(math.radians(5.0), gt=0.0)
    rotation_doubt_score_margin: float = Field(0.05, ge=0.0)
    # The correlative's best heading is taken only when it beats the best match at the predicted
    # heading by this score, else least squares starts from and pulls toward the predicted one
    # (None: always, as Cartographer): candidates a cell apart let a fraction of a degree of turn
    # win by making up for a translation a fraction of a cell off.
    turn_score_margin: float | None = Field(None, ge=0.0)
    # While odometry's measured heading noise σ for the step (odometry_calibration, from
    # prior-free searches) is at most this (rad), the correlative score is weighed by
    # exp(-Δθ²/2σ²) instead of rotation_delta_cost_weight (None: never). The score is no
    # likelihood: against worse odometry the prior holds headings the scans should correct.
    heading_prior_below: float | None = Field(None, gt=0.0)
    # After the least-squares match, match again with these weak (translation, rotation) prior
    # weights and keep that pose when its misfit is lower by this fraction: the prediction,
    # not the scan, was holding the pose (None: no second match).
    # Below this correlative score the scan is searched again in a window of ± (the usual
    # window + wide_search_per_meter × the predicted step, at most wide_search_max_window m;
    # headings within rotation_doubt_angle), taken when it scores higher by
    # wide_search_score_margin (None: no such search).
    wide_search_below_score: float | None = None
    wide_search_per_meter: float = Field(2.0, ge=0.0)
    wide_search_max_window: float = Field(1.0, gt=0.0)
    wide_search_score_margin: float = Field(0.05, ge=0.0)
    prior_check_weights: tuple[float, float] | None = (1.0, 1.0)
    prior_check_margin: float = 0.5
    # A scan this many seconds after the last one, the prediction having moved more than
    # gap_travel m meanwhile (mapping.log_gaps), comes after a gap in the
    # log: the active submaps are finished and the pose graph ties it to the scans before by
    # its prediction only, weakly (pose_graph.gap_*), so loop closure can place it.
    gap_seconds: float = Field(10.0, gt=0.0)
    gap_travel: float = Field(5.0, ge=0.0)
    without_odometry: WithoutOdometryOptions = Field(
        default_factory=lambda: WithoutOdometryOptions()
    )
    # Consecutive scans merged into one before matching (Cartographer's option of this name):
    # for scanners that publish a revolution in parts, or too few points per message. 1: none.
    num_accumulated_range_data: int = Field(1, ge=1)
    # Logs with an IMU: level each scan by the IMU's tilt before matching and insertion
    # (mapping.gravity_alignment), as Cartographer does with use_imu_data.
    use_imu_gravity_alignment: bool = True
    # Seconds; the complementary filter's tilt correction toward the accelerometer (used when
    # the IMU reports no orientation). Long, so that what is left of the motion barely tips it.
    imu_gravity_time_constant: float = Field(10.0, gt=0.0)
    # Take the matched motion's own acceleration (turning, speeding up, braking) out of the
    # accelerometer before it is read as gravity (mapping.matched_motion).
    imu_gravity_motion_compensation: bool = True
    # m/s²: the accelerometer corrects the tilt only while ||a| − g| is below this.
    imu_gravity_accel_tolerance: float = Field(0.2, gt=0.0)
    # rad/s: IMU samples the matched motion does not cover correct the tilt only below this.
    imu_gravity_max_yaw_rate: float = Field(0.2, ge=0.0)
    # Seconds an IMU sample waits for the matched motion before it is taken without it.
    imu_gravity_motion_wait: float = Field(1.0, gt=0.0)
    # Seconds at least between the matched poses differenced for that motion: longer smooths
    # the matches' position noise (differenced twice), shorter follows quick changes of speed.
    imu_gravity_motion_window: float = Field(0.25, gt=0.0)


@dataclass(slots=True)
class LocalResult:
    stamp: float
    local_pose: F64  # tracking frame in the local SLAM frame
    matched_points: F64  # filtered returns used for matching (tracking frame)
    range_data: RangeData  # the full scan (tracking frame)
    inserted_into: list[Submap]  # empty when the motion filter dropped the scan
    score: float  # correlative score (mean probability), NaN when not run
    # The first scan after a gap in the log (see gap_seconds): metres estimated travelled
    # across it, the longer of the predicted motion and the robot's mean speed over the gap.
    gap_travel: float = 0.0
    # With it, odometry's heading drift (rad/m) as measured against matching by the online
    # calibration, when that has measured it: what the heading across the gap may be off by.
    gap_heading_drift: float | None = None


class LocalTrajectoryBuilder:
    def __init__(
        self,
        options: LocalSlamOptions,
        extrapolator: PoseExtrapolator,
        gravity: GravityEstimator | None = None,
        matchers: LocalMatchers | None = None,
        imu_rotation: GyroYaw | None = None,
    ) -> None:
        self.options = options
        self.extrapolator = extrapolator
        self.gravity = gravity
        self.imu_rotation = imu_rotation  # turns the prediction of scans without odometry
        self.matchers = matchers or LocalMatchers.from_options(options)
        self.accumulator = RangeDataAccumulator(options.num_accumulated_range_data)
        self.submaps = ActiveSubmaps(options.submaps)
        self.motion_filter = MotionFilter(options.motion_filter)
        self.turns_declined = 0  # correlative turns not taken (turn_score_margin)
        self.heading_priors = 0  # scans searched with the measured heading prior
        self._last_match: tuple[float, F64] | None = None
        self._match_motion: tuple[float, F64] | None = None  # (Δt, motion) of the last two
        self.num_scans = 0
        self.scans_without_odometry = 0
        self.scans_with_imu_rotation = 0  # of those, the ones the gyro turned
        self._gyro_turned = False  # the gyro turned this scan's prediction
        self.hypotheses_chosen: Counter[str] = Counter({name: 0 for name in RIVALS})
        self.prior_overruled = 0  # scans whose weak-prior match replaced the first
        self.late_scans = 0  # blind scans taken as delivered out of capture order
        self.gaps = 0  # gaps in the log met (see LocalSlamOptions.gap_seconds)
        o = options
        self.gap_detector = GapDetector(o.gap_seconds, o.gap_travel)

    # --- the stream -------------------------------------------------------------------------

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

    # --- one scan ---------------------------------------------------------------------------

    def add_range_data(
        self, data: RangeData, parts: Sequence[RangeData] | None = None
    ) -> LocalResult:
        """Local SLAM for one scan. ``parts`` (accumulated scans, in ``data``'s frame) are
        inserted each from its own origin instead of ``data`` as one."""
        points = self._filter(data.hits)
        blind = self._is_blind(data.stamp)
        predicted = self._predict(data.stamp, blind)
        if len(points) == 0:  # nothing to match or insert; the scan keeps its prediction
            self._record_pose(data.stamp, predicted)
            return LocalResult(data.stamp, predicted, points, data, [], math.nan)
        pose, score = predicted, math.nan
        gap = self.gap_detector.travel_across(
            data.stamp, predicted, blind, self._odometry_silence(data.stamp)
        )
        drift = None
        if gap > 0:
            self.gaps += 1
            self.submaps.restart()
            drift = self.extrapolator.measured_heading_drift()
        submap = self.submaps.matching_submap
        if submap is not None and submap.num_range_data > 0:
            pose, score = self._match(data.stamp, submap.grid, points, predicted, blind)
        self._record_pose(data.stamp, pose, blind)
        self.num_scans += 1
        inserted = self._insert(data, pose, parts)
        return LocalResult(data.stamp, pose, points, data, inserted, score, gap, drift)

    def _filter(self, hits: F64) -> F64:
        """The returns matching uses: voxel filter, then the adaptive voxel filter."""
        o = self.options
        return adaptive_voxel_filter(
            voxel_filter(hits, o.voxel_filter_size), o.adaptive_voxel_filter
        )

    def _odometry_silence(self, stamp: float) -> float:
        """Longest odometry silence since the last match; only asked where a gap may be."""
        if self._last_match is None or stamp - self._last_match[0] < self.options.gap_seconds:
            return 0.0
        return self.extrapolator.odometry_silence(self._last_match[0], stamp)

    def _is_blind(self, stamp: float) -> bool:
        blind = self.options.without_odometry.enabled and not self.extrapolator.uses_odometry_at(
            stamp
        )
        self.scans_without_odometry += blind
        return blind

    def _predict(self, stamp: float, blind: bool) -> F64:
        if blind:
            damping = self.options.without_odometry.prediction_damping
            e, gyro = self.extrapolator, self.imu_rotation
            dyaw = None if gyro is None else gyro.yaw_between(e.last_time, stamp)
            self._gyro_turned = dyaw is not None
            if dyaw is not None:
                self.scans_with_imu_rotation += 1
                return e.predict_with_rotation(dyaw, damping)
            return e.predict_from_poses(damping)
        return self.extrapolator.predict(stamp)

    def _match(
        self, stamp: float, grid: ProbabilityGrid, points: F64, predicted: F64, blind: bool
    ) -> tuple[F64, float]:
        """The correlative match among the pose hypotheses, then least squares from it."""
        o = self.options
        initial, score = predicted, math.nan
        if o.use_online_correlative_scan_matching:
            best = self._choose_hypothesis(stamp, grid, points, predicted, blind)
            predicted, initial, score = best.prediction, best.match.pose, best.score
            if o.turn_score_margin is not None and not blind:
                initial = self._turn_if_supported(best.match, o.turn_score_margin)
        # As Cartographer: translation pulled toward the prediction, rotation toward the
        # correlative result (the correlative search is only good to about one cell).
        prior = np.array([predicted[0], predicted[1], initial[2]])
        matcher = self.matchers.blind_least_squares if blind else self.matchers.least_squares
        pose = matcher.match(grid, points, initial, prior_pose=prior).pose
        # Blind matching already pulls weakly: a second weak match would repeat it.
        if o.prior_check_weights is not None and not blind:
            pose = self.check_prior(grid, points, pose, prior)
        return pose, score

    def _choose_hypothesis(
        self, stamp: float, grid: ProbabilityGrid, points: F64, predicted: F64, blind: bool
    ) -> Hypothesis:
        """The search around the prediction, challenged by each doubt's rival in turn; a rival
        wins only by a margin (mapping.pose_hypotheses)."""
        o, m, wo = self.options, self.matchers, self.options.without_odometry
        search = m.blind_correlative if blind else self._prior_search(stamp)
        best = Hypothesis(PREDICTION, predicted, search.match(grid, points, predicted))
        if not blind:
            self.extrapolator.note_heading_deviation(stamp, best.match.raw_turn)
        alt = self._pose_only_prediction(stamp, predicted)
        if alt is not None:
            rival = Hypothesis(POSE_ONLY, alt, m.correlative.match(grid, points, alt))
            best = self._decide(POSE_ONLY, best, rival, o.odometry_doubt_score_margin)
        turn = abs(math.remainder(best.match.pose[2] - best.prediction[2], 2 * math.pi))
        # The heading doubt needs a measured heading: odometry's, or the gyro's when blind.
        if (not blind or self._gyro_turned) and turn > o.rotation_doubt_angle:
            near = m.narrow_correlative.match(grid, points, best.prediction)
            heading = Hypothesis(ODOMETRY_HEADING, best.prediction, near)
            best = self._decide(ODOMETRY_HEADING, heading, best, o.rotation_doubt_score_margin)
        if (
            blind
            and wo.skip_last_score_margin is not None
            and best.score < wo.skip_last_below_score
        ):
            skip = self.extrapolator.predict_skipping_last(wo.prediction_damping)
            if skip is not None:
                rival = Hypothesis(SKIP_LAST, skip, search.match(grid, points, skip))
                best = self._decide(SKIP_LAST, best, rival, wo.skip_last_score_margin)
        if o.wide_search_below_score is not None and best.score < o.wide_search_below_score:
            best = self._wide_search(grid, points, best)
        return best

    def _prior_search(self, stamp: float) -> RealTimeCorrelativeMatcher:
        """The correlative matcher around the prediction: with the measured heading prior
        while odometry's measured heading noise allows it (heading_prior_below)."""
        rtc, limit = self.options.real_time_correlative, self.options.heading_prior_below
        sigma = None if limit is None else self.extrapolator.heading_noise(stamp)
        if limit is None or sigma is None or sigma > limit:
            return self.matchers.correlative
        self.heading_priors += 1
        # The score's exp(-(w_r·Δθ)²) is then the Gaussian exp(-Δθ²/2σ²).
        weight = 1.0 / (math.sqrt(2.0) * max(sigma, 1e-6))
        return RealTimeCorrelativeMatcher(
            rtc.model_copy(update={"rotation_delta_cost_weight": weight})
        )

    def _turn_if_supported(self, match: CorrelativeResult, margin: float) -> F64:
        """The match's pose when its turn away from the searched heading gains ``margin`` of
        score, else the best pose at the searched heading (counted in turns_declined)."""
        if match.unturned_pose is None or match.score - match.unturned_score >= margin:
            return match.pose
        if match.unturned_pose[2] != match.pose[2]:
            self.turns_declined += 1
        return match.unturned_pose

    def _wide_search(self, grid: ProbabilityGrid, points: F64, best: Hypothesis) -> Hypothesis:
        """The ``wide`` rival: a window grown by the step predicted since the last pose."""
        o = self.options
        last = self._last_match[1] if self._last_match is not None else best.prediction
        step = float(np.hypot(*se2.between(last, best.prediction)[:2]))
        rtc = o.real_time_correlative
        window = min(
            rtc.linear_search_window + o.wide_search_per_meter * step, o.wide_search_max_window
        )
        # Odometry that got the direction wrong still turned right: heading within the doubt.
        update = {
            "linear_search_window": window,
            "angular_search_window": min(o.rotation_doubt_angle, rtc.angular_search_window),
        }
        wide = RealTimeCorrelativeMatcher(rtc.model_copy(update=update))
        found = wide.match(grid, points, best.prediction)
        rival = Hypothesis(WIDE, found.pose, found)
        return self._decide(WIDE, best, rival, o.wide_search_score_margin)

    def _decide(
        self, doubt: str, incumbent: Hypothesis, rival: Hypothesis, margin: float
    ) -> Hypothesis:
        winner = prefer(incumbent, rival, margin)
        if winner.name == doubt:
            self.hypotheses_chosen[doubt] += 1
        return winner

    def _pose_only_prediction(self, stamp: float, predicted: F64) -> F64 | None:
        if not self.extrapolator.uses_odometry_at(stamp):
            return None
        alt = self.extrapolator.predict_from_poses()
        if np.hypot(*(alt[:2] - predicted[:2])) <= self.options.odometry_doubt_distance:
            return None
        return alt

    def check_prior(self, grid: ProbabilityGrid, pts: F64, pose: F64, prior: F64) -> F64:
        """The pose again with a weak pull toward the prediction; taken when the scan fits
        clearly better there, i.e. when the prediction, not the geometry, held the match."""
        weak = self.matchers.weak_least_squares.match(grid, pts, pose, prior_pose=prior).pose
        if _misfit(grid, pts, weak) < (1.0 - self.options.prior_check_margin) * _misfit(
            grid, pts, pose
        ):
            self.prior_overruled += 1
            return weak
        return pose

    def _record_pose(self, stamp: float, pose: F64, blind: bool = False) -> None:
        wo = self.options.without_odometry
        if (
            blind
            and wo.late_scans
            and self.extrapolator.is_backtrack(pose, wo.late_scan_min_step, wo.late_scan_backtrack)
        ):
            self.late_scans += 1
            self.extrapolator.add_late_pose(stamp, pose)
            return  # nor does it set the motion rate used to deskew accumulated parts
        self.extrapolator.add_pose(stamp, pose)
        self.gap_detector.add_pose(stamp, pose)
        if self.gravity is not None:
            self.gravity.add_matched_pose(stamp, pose)
        if self.imu_rotation is not None:
            self.imu_rotation.add_matched_heading(stamp, float(pose[2]))
        if self._last_match is not None:
            t0, p0 = self._last_match
            self._match_motion = (stamp - t0, se2.between(p0, pose))
        self._last_match = (stamp, pose)

    def _insert(
        self, data: RangeData, pose: F64, parts: Sequence[RangeData] | None
    ) -> list[Submap]:
        """Into both active submaps, unless the motion filter finds the scan too close to the
        last inserted one."""
        if self.motion_filter.is_similar(data.stamp, pose):
            return []
        pieces = [data] if parts is None else list(parts)
        located = [
            (
                se2.transform_points(pose, p.hits),
                se2.transform_points(pose, p.origin[None, :])[0],
                se2.transform_points(pose, p.misses),
            )
            for p in pieces
        ]
        if parts is None:
            hits, origin, misses = located[0]
            return self.submaps.insert(hits, origin, misses)
        return self.submaps.insert_parts(located)

    # --- accumulated scans ------------------------------------------------------------------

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


def _misfit(grid: ProbabilityGrid, pts: F64, pose: F64) -> float:
    p, _ = interpolate(grid, se2.transform_points(pose, pts))
    return float(np.mean((1.0 - p) ** 2))
