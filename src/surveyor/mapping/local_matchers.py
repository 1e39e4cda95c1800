"""The scan matchers local SLAM uses (mapping.local_trajectory_builder), built from its options.

One set per trajectory builder; kept across trajectories of one run (the matchers hold no
state of the trajectory, only their options).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import TYPE_CHECKING

from surveyor.mapping.scan_matching.least_squares import LeastSquaresMatcher
from surveyor.mapping.scan_matching.real_time_correlative import RealTimeCorrelativeMatcher

if TYPE_CHECKING:
    from surveyor.mapping.local_trajectory_builder import LocalSlamOptions


@dataclass
class LocalMatchers:
    """The scan matchers local SLAM uses, built from its options."""

    correlative: RealTimeCorrelativeMatcher  # around the prediction
    narrow_correlative: RealTimeCorrelativeMatcher  # within rotation_doubt_angle of it
    blind_correlative: RealTimeCorrelativeMatcher  # scans without odometry: a wider window
    least_squares: LeastSquaresMatcher
    blind_least_squares: LeastSquaresMatcher  # weaker pull toward the prediction
    weak_least_squares: LeastSquaresMatcher  # the prior check's second match

    @classmethod
    def from_options(cls, o: LocalSlamOptions) -> LocalMatchers:
        rtc, ls, wo = o.real_time_correlative, o.least_squares, o.without_odometry
        narrow = min(o.rotation_doubt_angle, rtc.angular_search_window)
        blind = {
            "linear_search_window": wo.linear_search_window,
            "angular_search_window": wo.angular_search_window,
            "translation_delta_cost_weight": wo.translation_delta_cost_weight,
        }
        w = o.prior_check_weights or (1.0, 1.0)
        return cls(
            RealTimeCorrelativeMatcher(rtc),
            RealTimeCorrelativeMatcher(rtc.model_copy(update={"angular_search_window": narrow})),
            RealTimeCorrelativeMatcher(rtc.model_copy(update=blind)),
            LeastSquaresMatcher(ls),
            LeastSquaresMatcher(
                ls.model_copy(
                    update={
                        "translation_weight": wo.translation_weight,
                        "rotation_weight": wo.rotation_weight,
                    }
                )
            ),
            LeastSquaresMatcher(
                ls.model_copy(update={"translation_weight": w[0], "rotation_weight": w[1]})
            ),
        )
