"""Finds loop-closure constraints: a node's scan matched against a finished submap.

Branch-and-bound search in a window around the current global estimate, then least-squares
refinement on the submap grid; accepted when the score clears ``min_score``. Matchers (and
their precomputed max-grids) are built once per submap and kept.
"""

from __future__ import annotations

from dataclasses import dataclass

from pydantic import BaseModel, ConfigDict, Field

from surveyor.core import se2
from surveyor.core.arrays import F64
from surveyor.mapping.scan_matching.branch_and_bound import (
    BranchAndBoundMatcher,
    BranchAndBoundOptions,
)
from surveyor.mapping.scan_matching.least_squares import LeastSquaresMatcher, LeastSquaresOptions
from surveyor.mapping.submaps import Submap


class ConstraintBuilderOptions(BaseModel):
    model_config = ConfigDict(extra="forbid")
    sampling_ratio: float = Field(0.3, ge=0.0, le=1.0)
    max_constraint_distance: float = 15.0
    min_score: float = 0.55
    loop_closure_translation_weight: float = 1.1e4
    loop_closure_rotation_weight: float = 1e5
    fast_correlative: BranchAndBoundOptions = Field(default_factory=BranchAndBoundOptions)
    least_squares: LeastSquaresOptions = Field(
        default_factory=lambda: LeastSquaresOptions(
            occupied_space_weight=20.0,
            translation_weight=10.0,
            rotation_weight=1.0,
            max_iterations=10,
        )
    )


@dataclass(slots=True)
class Match:
    relative: F64  # node pose in the submap frame (submap.local_pose⁻¹ ∘ node in grid)
    score: float


class FixedRatioSampler:
    """Accepts a fixed fraction of pulses, evenly spread (Cartographer's FixedRatioSampler)."""

    def __init__(self, ratio: float) -> None:
        self.ratio = ratio
        self.pulses = 0
        self.samples = 0

    def pulse(self) -> bool:
        self.pulses += 1
        if self.ratio > 0 and self.samples / self.pulses < self.ratio:
            self.samples += 1
            return True
        return False


class ConstraintBuilder:
    def __init__(self, options: ConstraintBuilderOptions) -> None:
        self.options = options
        self._matchers: dict[int, BranchAndBoundMatcher] = {}
        self._samplers: dict[int, FixedRatioSampler] = {}
        self.refiner = LeastSquaresMatcher(options.least_squares)
        self.searched = 0
        self.found = 0
        self.window_sum = 0.0  # linear half-widths of the windowed searches, for the report

    def _matcher(self, submap_id: int, submap: Submap) -> BranchAndBoundMatcher:
        m = self._matchers.get(submap_id)
        if m is None:
            m = BranchAndBoundMatcher(submap.grid, self.options.fast_correlative)
            self._matchers[submap_id] = m
        return m

    def sample(self, submap_id: int) -> bool:
        """The per-submap sampler: only a ``sampling_ratio`` share of candidates is searched."""
        sampler = self._samplers.get(submap_id)
        if sampler is None:
            sampler = FixedRatioSampler(self.options.sampling_ratio)
            self._samplers[submap_id] = sampler
        return sampler.pulse()

    def match(
        self,
        submap_id: int,
        submap: Submap,
        points: F64,
        relative_guess: F64,
        full: bool = False,
        window: tuple[float, float] | None = None,
        min_score: float | None = None,
    ) -> Match | None:
        """Search for ``points`` (tracking frame) near ``relative_guess`` (node in submap frame);
        ``window`` = (linear, angular) half-widths, ``min_score`` instead of the options'."""
        self.searched += 1
        matcher = self._matcher(submap_id, submap)
        in_grid = se2.compose(submap.local_pose, relative_guess)
        if full:
            res = matcher.match_full_submap(points, self.options.fast_correlative.global_min_score)
        else:
            lin, ang = window if window is not None else (None, None)
            if lin is not None:
                self.window_sum += lin
            score = self.options.min_score if min_score is None else min_score
            res = matcher.match(points, in_grid, score, lin, ang)
        if res is None:
            return None
        refined = self.refiner.match(submap.grid, points, res.pose, prior_pose=res.pose).pose
        self.found += 1
        return Match(se2.between(submap.local_pose, refined), res.score)
