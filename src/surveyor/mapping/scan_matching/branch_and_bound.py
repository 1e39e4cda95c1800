"""Fast correlative scan matcher: branch and bound over precomputed max-grids.

Hess et al. 2016 (Eq. 7-16): the search over ``(angle, x, y)`` candidates is a tree whose
depth-``h`` nodes stand for ``2^h x 2^h`` blocks of whole-cell offsets. A node's bound is the
scan scored on the level-``h`` *precomputation grid*, whose cell holds the maximum of the
``2^h x 2^h`` original cells from it upwards; a bound never underestimates any offset in its
block and is exact at ``h = 0``, so the result is the exact best score of the discretised
search window (or nothing when no candidate beats ``min_score``).

Two departures from Cartographer, both keeping that exactness (property-tested against brute
force) and both for speed:

- Coarse nodes also group neighbouring *angles*: at depth ``h`` a node holds ``2^k``
  consecutive angles, ``k = max(0, h - angle_block_lag)``. Its bound scores the scan at the
  block's middle angle with each point's window widened by ``m_i = ceil(r_i·Δθ/res)`` cells
  (how far point ``i`` at range ``r_i`` can move within the block), read exactly from the
  power-of-two levels as a sparse-table range maximum (up to 4 reads). Most points are much
  closer than the farthest one, which sets the angular step, so the widening is small while
  the number of coarse nodes drops by the block size.
- Nodes are expanded best-first (a max-heap on the bound) rather than depth-first: the first
  leaf popped is optimal, and only nodes whose bound beats the optimum are ever expanded —
  the fewest any exact search of this tree can. Past a memory cap the search continues
  depth-first under the popped node.

``angle_block_lag=None`` gives Cartographer's tree, for comparison
(benchmarks/bench_scan_matching.py runs both).

Probabilities are quantised to uint8 for the precomputation grids
(:mod:`surveyor.mapping.scan_matching.precomputation_grids`).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from pydantic import BaseModel, ConfigDict, Field

from surveyor.core.arrays import F64
from surveyor.mapping.probability_grid import ProbabilityGrid
from surveyor.mapping.scan_matching.branch_and_bound_search import branch_and_bound, window_table
from surveyor.mapping.scan_matching.discrete_scans import (
    SearchWindow,
    discretise_scans,
    make_search_window,
    shrink_to_grid,
)
from surveyor.mapping.scan_matching.precomputation_grids import PrecomputationGrids

# Queued nodes before best-first search turns depth-first (~21 bytes each: 44 MB).
_MAX_HEAP = 1 << 21


class BranchAndBoundOptions(BaseModel):
    """Cartographer's ``fast_correlative_scan_matcher`` (+ constraint builder score) defaults."""

    model_config = ConfigDict(extra="forbid")

    linear_search_window: float = Field(7.0, ge=0.0)
    angular_search_window: float = Field(math.radians(30.0), ge=0.0, le=math.pi)
    branch_and_bound_depth: int = Field(7, ge=1, le=15)
    # Depth h groups 2^max(0, h - lag) angles; None scores every angle separately (Cartographer).
    angle_block_lag: int | None = Field(0, ge=0)
    # Angular step from this quantile of the point ranges (1 = farthest point, as Cartographer;
    # 0.95 halves the work on scans with a few long returns, see make_search_window).
    angular_step_range_quantile: float = Field(1.0, gt=0.0, le=1.0)
    min_score: float = Field(0.55, ge=0.0, le=1.0)
    # Whole-submap search (relocalization): angles ±global_angular_search_window.
    global_min_score: float = Field(0.6, ge=0.0, le=1.0)
    global_angular_search_window: float = Field(math.pi, ge=0.0, le=math.pi)


@dataclass(frozen=True, slots=True)
class BranchAndBoundResult:
    pose: F64  # (3,) best pose in the grid frame
    score: float  # mean (quantised) probability of the scan at that pose
    nodes: int  # tree nodes scored, a measure of the search work


class BranchAndBoundMatcher:
    """Matches scans against one (finished) submap grid; build once, match many times."""

    def __init__(self, grid: ProbabilityGrid, options: BranchAndBoundOptions | None = None) -> None:
        self.options = options or BranchAndBoundOptions()
        depth = self.options.branch_and_bound_depth
        lag = self.options.angle_block_lag
        # With lag 0 the top nodes' widened windows need one level above the tree's top.
        self.grids = PrecomputationGrids(grid, depth + (1 if lag == 0 else 0))
        k = np.zeros(depth, dtype=np.int64)
        if lag is not None:
            k = np.maximum(0, np.arange(depth) - lag)
        self._angle_level = k
        self.max_heap = _MAX_HEAP  # tests lower it to exercise the depth-first fallback

    def match(
        self,
        points: F64,
        initial_pose: F64,
        min_score: float | None = None,
        linear_window: float | None = None,
        angular_window: float | None = None,
    ) -> BranchAndBoundResult | None:
        """Best pose within the local window around ``initial_pose``; None below min_score.

        ``linear_window`` / ``angular_window`` override the options' half-widths for this call.
        """
        o = self.options
        pts = np.asarray(points, dtype=np.float64)[:, :2]
        window = make_search_window(
            pts,
            self.grids.resolution,
            o.linear_search_window if linear_window is None else linear_window,
            o.angular_search_window if angular_window is None else angular_window,
            o.angular_step_range_quantile,
        )
        return self._search(
            pts,
            np.asarray(initial_pose, dtype=np.float64),
            window,
            o.min_score if min_score is None else min_score,
        )

    def match_full_submap(
        self, points: F64, min_score: float | None = None
    ) -> BranchAndBoundResult | None:
        """Best pose anywhere on the submap, any heading (global localization)."""
        o = self.options
        pts = np.asarray(points, dtype=np.float64)[:, :2]
        ny, nx = self.grids.shape
        res = self.grids.resolution
        center = self.grids.origin + 0.5 * res * np.array([nx, ny], dtype=np.float64)
        # Offsets are limited by the grid itself (shrink_to_grid), not by this window.
        window = make_search_window(
            pts,
            res,
            (max(nx, ny) + 1) * res,
            o.global_angular_search_window,
            o.angular_step_range_quantile,
        )
        return self._search(
            pts,
            np.array([center[0], center[1], 0.0]),
            window,
            o.global_min_score if min_score is None else min_score,
        )

    def _search(
        self, pts: F64, p0: F64, window: SearchWindow, min_score: float
    ) -> BranchAndBoundResult | None:
        if len(pts) == 0:
            return None
        g = self.grids
        n_ang = len(window.angles)
        k = self._angle_level if n_ang > 1 else np.zeros_like(self._angle_level)
        block = 1 << int(k[-1])
        # Scans for whole angle blocks: the extra angles past the window's end only serve as
        # block middles for bounds, never as results.
        n_ext = -(-n_ang // block) * block
        step = window.angles[1] - window.angles[0] if n_ang > 1 else 0.0
        angles_ext = window.angles[0] + step * np.arange(n_ext, dtype=np.float64)
        scans = discretise_scans(pts, p0, angles_ext, g.origin, g.resolution)
        window = shrink_to_grid(window, scans[:n_ang], g.shape[1], g.shape[0])
        b = window.bounds
        # One offset box for all angles (the union): angle blocks share their offset bounds.
        bounds = np.array([b[:, 0].min(), b[:, 1].max(), b[:, 2].min(), b[:, 3].max()])
        r = np.hypot(pts[:, 0], pts[:, 1])
        widen = window_table(r, step, g.resolution, k, g.num_levels)
        a, dx, dy, total, nodes = branch_and_bound(
            g.levels,
            g.pad,
            scans,
            n_ang,
            widen,
            k,
            bounds,
            g.score_threshold(min_score, len(pts)),
            self.max_heap,
        )
        if a < 0:
            return None
        pose = np.array(
            [
                p0[0] + dx * g.resolution,
                p0[1] + dy * g.resolution,
                math.remainder(p0[2] + window.angles[a], 2 * math.pi),
            ]
        )
        return BranchAndBoundResult(pose, g.to_score(total, len(pts)), int(nodes))
