"""Precomputation grids of the branch-and-bound matcher: the submap's max-filter pyramid.

Probabilities are quantised to uint8 (0 ↔ MIN_PROBABILITY, 255 ↔ MAX_PROBABILITY) as in
Cartographer: 8 levels cost 8 bytes per cell, and all sums are integers. Unknown and off-grid
cells score 0. Level ``h`` holds, per cell, the maximum of the ``2^h x 2^h`` cells from it
upwards, so scoring a scan on it bounds every offset of a ``2^h``-wide block (Hess et al. 2016,
Eq. 14). Each level is built from the previous one with two max passes of half its width
(``max[x, x+2w) = max(max[x, x+w), max[x+w, x+2w))``): O(cells) per level.
"""

from __future__ import annotations

import numpy as np
from numba import njit

from surveyor.mapping.probability_grid import (
    MAX_PROBABILITY,
    MIN_PROBABILITY,
    UNKNOWN_VALUE,
    VALUE_TO_PROBABILITY,
    ProbabilityGrid,
)

_SPAN = MAX_PROBABILITY - MIN_PROBABILITY


def _quantise_table() -> np.ndarray:
    p = VALUE_TO_PROBABILITY.astype(np.float64)
    q = np.rint((p - MIN_PROBABILITY) * (255.0 / _SPAN)).clip(0, 255).astype(np.uint8)
    q[UNKNOWN_VALUE] = 0
    return q


_QUANTISE = _quantise_table()


def quantise(grid: ProbabilityGrid) -> np.ndarray:
    """uint8 version of the grid for the precomputation stack (unknown → 0)."""
    return _QUANTISE[grid.values & 0x7FFF]


class PrecomputationGrids:
    """``levels[h]`` (padded by ``pad`` cells low side) is the ``2^h``-wide max filter.

    ``levels[h][j, i] = max(q[j - pad : j - pad + 2^h, i - pad : i - pad + 2^h])`` over the
    quantised grid ``q`` with everything outside it 0; cell ``(ix, iy)`` of the original grid is
    at ``[iy + pad, ix + pad]`` in every level. ``pad = 2^(num_levels - 1) - 1`` so that any
    window reaching into the grid starts inside the padded array.
    """

    def __init__(self, grid: ProbabilityGrid, num_levels: int) -> None:
        self.resolution = grid.resolution
        self.origin = grid.origin.copy()
        self.shape = grid.shape
        self.pad = (1 << (num_levels - 1)) - 1
        self.levels = _build_levels(quantise(grid), num_levels)

    @property
    def num_levels(self) -> int:
        return int(self.levels.shape[0])

    def to_score(self, total: float, num_points: int) -> float:
        return MIN_PROBABILITY + _SPAN * total / (255.0 * num_points)

    def score_threshold(self, min_score: float, num_points: int) -> float:
        """Integer-sum threshold that a candidate must *exceed* to beat ``min_score``."""
        return (min_score - MIN_PROBABILITY) / _SPAN * 255.0 * num_points


@njit(cache=True)
def _build_levels(q, depth):  # pragma: no cover - numba
    ny, nx = q.shape
    pad = (1 << (depth - 1)) - 1
    h_, w_ = ny + pad, nx + pad
    levels = np.zeros((depth, h_, w_), dtype=np.uint8)
    levels[0, pad : pad + ny, pad : pad + nx] = q
    tmp = np.zeros((h_, w_), dtype=np.uint8)
    for h in range(1, depth):
        half = 1 << (h - 1)
        prev = levels[h - 1]
        cur = levels[h]
        for j in range(h_):
            for i in range(w_ - half):
                a = prev[j, i]
                b = prev[j, i + half]
                tmp[j, i] = a if a > b else b
            for i in range(w_ - half, w_):
                tmp[j, i] = prev[j, i]
        for j in range(h_ - half):
            for i in range(w_):
                a = tmp[j, i]
                b = tmp[j + half, i]
                cur[j, i] = a if a > b else b
        for j in range(h_ - half, h_):
            for i in range(w_):
                cur[j, i] = tmp[j, i]
    return levels
