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

On the fr079/Intel benchmark scans this scores ~8x fewer nodes than Cartographer's tree and
takes 2.5-4x less time (``angle_block_lag=None`` gives Cartographer's tree, for comparison).

Probabilities are quantised to uint8 (0 ↔ MIN_PROBABILITY, 255 ↔ MAX_PROBABILITY) as in
Cartographer: 8 levels cost 8 bytes per cell, and all sums are integers. Unknown and off-grid
cells score 0. Each level is built from the previous one with two max passes of half its width
(``max[x, x+2w) = max(max[x, x+w), max[x+w, x+2w))``): O(cells) per level.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from numba import njit
from pydantic import BaseModel, ConfigDict, Field

from surveyor.core.arrays import F64
from surveyor.mapping.probability_grid import (
    MAX_PROBABILITY,
    MIN_PROBABILITY,
    UNKNOWN_VALUE,
    VALUE_TO_PROBABILITY,
    ProbabilityGrid,
)
from surveyor.mapping.scan_matching.discrete_scans import (
    SearchWindow,
    discretise_scans,
    make_search_window,
    shrink_to_grid,
)

_SPAN = MAX_PROBABILITY - MIN_PROBABILITY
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
        widen = _window_table(r, step, g.resolution, k, g.num_levels)
        a, dx, dy, total, nodes = _branch_and_bound(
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


def _window_table(
    r: F64, step: float, resolution: float, angle_level: np.ndarray, num_levels: int
) -> np.ndarray:
    """Per tree depth ``h`` and point ``i``: ``[h, 0, i]`` the widening ``m`` (cells point ``i``
    may move within the node's angle block, seen from its middle angle), ``[h, 1, i]`` the level
    read, ``[h, 2, i]`` the second window's shift ``d`` (see ``_score``); level -1 means the
    window is wider than every level and the point scores the trivial bound 255."""
    depth = len(angle_level)
    out = np.zeros((depth, 3, len(r)), dtype=np.int32)
    for h in range(depth):
        k = int(angle_level[h])
        if k == 0:
            out[h, 1] = h
            continue
        # A block of 2^k angles is at most 2^(k-1) steps from its middle; the margin absorbs
        # float error in the discretisation (over-widening keeps the bound valid).
        m = np.ceil(r * ((1 << (k - 1)) * step) / resolution + 1e-6).astype(np.int64)
        width = (1 << h) + 2 * m
        lv = np.floor(np.log2(width)).astype(np.int64)
        lv += (1 << (lv + 1)) <= width  # guard log2 rounding at exact powers of two
        lv -= (1 << lv) > width
        out[h, 0] = m
        out[h, 1] = np.where(lv < num_levels, lv, -1)
        out[h, 2] = width - (1 << lv)
    return out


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


@njit(cache=True)
def _window_max(levels, lv, x, y, d):  # pragma: no cover - numba
    """Max of ``levels[lv]`` over the windows at (x, y), (x + d, y), (x, y + d), (x + d, y + d);
    with the level's width 2^lv and 0 <= d < 2^lv that is the max over a (2^lv + d)² square."""
    hh = levels.shape[1]
    ww = levels.shape[2]
    v = 0
    x2 = x + d
    y2 = y + d
    xin = 0 <= x < ww
    x2in = 0 <= x2 < ww
    if 0 <= y < hh:
        if xin:
            v = levels[lv, y, x]
        if x2in:
            t = levels[lv, y, x2]
            v = t if t > v else v
    if 0 <= y2 < hh:
        if xin:
            t = levels[lv, y2, x]
            v = t if t > v else v
        if x2in:
            t = levels[lv, y2, x2]
            v = t if t > v else v
    return v


@njit(cache=True)
def _score(levels, pad, scans, table, a0, k, h, ox, oy):  # pragma: no cover - numba
    """Bound of the node (angles a0 .. a0 + 2^k - 1, offsets ox/oy .. + 2^h - 1)."""
    n = scans.shape[1]
    hh = levels.shape[1]
    ww = levels.shape[2]
    s = 0
    if k == 0:
        for i in range(n):
            cx = scans[a0, i, 0] + ox + pad
            cy = scans[a0, i, 1] + oy + pad
            if 0 <= cx < ww and 0 <= cy < hh:
                s += levels[h, cy, cx]
        return s
    mid = a0 + (1 << (k - 1))
    for i in range(n):
        m = table[h, 0, i]
        lv = table[h, 1, i]
        if lv < 0:
            s += 255
            continue
        d = table[h, 2, i]
        x = scans[mid, i, 0] + ox - m + pad
        y = scans[mid, i, 1] + oy - m + pad
        x2 = x + d
        y2 = y + d
        if x >= 0 and y >= 0 and x2 < ww and y2 < hh:
            # Sparse-table range max: two overlapping 2^lv windows per axis cover the width.
            a = levels[lv, y, x]
            b = levels[lv, y, x2]
            c = levels[lv, y2, x]
            e = levels[lv, y2, x2]
            s += max(max(a, b), max(c, e))
        else:
            s += _window_max(levels, lv, x, y, d)
    return s


@njit(cache=True)
def _children(levels, pad, scans, widen, angle_level, n_ang, max_x, max_y, a, x, y, d, best, out):
    """Score the children of node (a, x, y, d) that beat ``best``; rows of ``out`` are
    (a, x, y, score). Returns how many."""  # pragma: no cover - numba
    half = 1 << (d - 1)
    k = angle_level[d]
    kc = angle_level[d - 1]
    n_sub = 2 if kc < k else 1
    nk = 0
    for da in range(n_sub):
        aa = a + da * (1 << kc)
        if aa >= n_ang:
            continue
        for ddx in range(2):
            xx = x + ddx * half
            if xx > max_x:
                continue
            for ddy in range(2):
                yy = y + ddy * half
                if yy > max_y:
                    continue
                sc = _score(levels, pad, scans, widen, aa, kc, d - 1, xx, yy)
                if sc > best:
                    out[nk, 0] = aa
                    out[nk, 1] = xx
                    out[nk, 2] = yy
                    out[nk, 3] = sc
                    nk += 1
    return nk


@njit(cache=True)
def _heap_push(ha, hx, hy, hd, hs, n, a, x, y, d, s):  # pragma: no cover - numba
    """Max-heap on (score, -depth): equal bounds pop deeper nodes first (reach leaves sooner)."""
    i = n
    while i > 0:
        p = (i - 1) >> 1
        if hs[p] > s or (hs[p] == s and hd[p] <= d):
            break
        ha[i], hx[i], hy[i], hd[i], hs[i] = ha[p], hx[p], hy[p], hd[p], hs[p]
        i = p
    ha[i], hx[i], hy[i], hd[i], hs[i] = a, x, y, d, s
    return n + 1


@njit(cache=True)
def _heap_pop(ha, hx, hy, hd, hs, n):  # pragma: no cover - numba
    """Remove the top (caller read it from index 0); returns the new size."""
    n -= 1
    a, x, y, d, s = ha[n], hx[n], hy[n], hd[n], hs[n]
    i = 0
    while True:
        c = 2 * i + 1
        if c >= n:
            break
        if c + 1 < n and (hs[c + 1] > hs[c] or (hs[c + 1] == hs[c] and hd[c + 1] < hd[c])):
            c += 1
        if hs[c] < s or (hs[c] == s and hd[c] >= d):
            break
        ha[i], hx[i], hy[i], hd[i], hs[i] = ha[c], hx[c], hy[c], hd[c], hs[c]
        i = c
    if n > 0:
        ha[i], hx[i], hy[i], hd[i], hs[i] = a, x, y, d, s
    return n


@njit(cache=True)
def _branch_and_bound(
    levels, pad, scans, n_ang, widen, angle_level, bounds, threshold, max_heap
):  # pragma: no cover - numba
    """Best-first branch and bound. Returns (angle index, dx, dy, score sum, nodes scored);
    angle index -1 when nothing beats ``threshold``.

    Popping nodes by bound expands only nodes whose bound beats the optimum (the minimum any
    exact search must expand); the first leaf popped is optimal. Past ``max_heap`` queued nodes
    a popped node's subtree is searched depth-first instead, which needs no more memory.
    """
    depth = angle_level.shape[0]
    top = depth - 1
    w = 1 << top
    k_top = angle_level[top]
    ablock = 1 << k_top
    min_x, max_x, min_y, max_y = bounds[0], bounds[1], bounds[2], bounds[3]
    if max_x < min_x or max_y < min_y or n_ang == 0:
        return -1, 0, 0, 0, 0
    n_a = (n_ang + ablock - 1) // ablock
    n_x = (max_x - min_x) // w + 1
    n_y = (max_y - min_y) // w + 1
    count = n_a * n_x * n_y
    cap = max(count + 8, min(4096, max_heap))
    ha = np.empty(cap, dtype=np.int32)
    hx = np.empty(cap, dtype=np.int32)
    hy = np.empty(cap, dtype=np.int32)
    hd = np.empty(cap, dtype=np.int8)
    hs = np.empty(cap, dtype=np.int64)
    n = 0
    for ia in range(n_a):
        for ix in range(n_x):
            for iy in range(n_y):
                a = ia * ablock
                x = min_x + ix * w
                y = min_y + iy * w
                sc = _score(levels, pad, scans, widen, a, k_top, top, x, y)
                if sc > threshold:
                    n = _heap_push(ha, hx, hy, hd, hs, n, a, x, y, top, sc)
    nodes = count
    best = threshold
    best_a, best_x, best_y = -1, 0, 0
    best_sum = 0
    kids = np.empty((8, 4), dtype=np.int64)
    # DFS stack for subtrees searched once the heap is at its memory cap.
    st = np.empty((8 * depth + 8, 5), dtype=np.int64)
    while n > 0:
        a, x, y, d, s = int(ha[0]), int(hx[0]), int(hy[0]), int(hd[0]), hs[0]
        n = _heap_pop(ha, hx, hy, hd, hs, n)
        if s <= best:
            break  # every queued bound is <= this one
        if d == 0:
            best = s
            best_sum = s
            best_a, best_x, best_y = a, x, y
            break  # optimal: no queued node can beat it
        if n + 8 > cap and cap < max_heap:
            cap = min(2 * cap, max_heap)
            ha = _grow(ha, cap)
            hx = _grow(hx, cap)
            hy = _grow(hy, cap)
            hd = _grow(hd, cap)
            hs = _grow(hs, cap)
        if n + 8 <= cap:
            nk = _children(
                levels, pad, scans, widen, angle_level, n_ang, max_x, max_y, a, x, y, d, best, kids
            )
            nodes += nk
            for m in range(nk):
                n = _heap_push(
                    ha, hx, hy, hd, hs, n, kids[m, 0], kids[m, 1], kids[m, 2], d - 1, kids[m, 3]
                )
            continue
        # Heap full: exhaust this subtree depth-first, best child first.
        sp = 1
        st[0, 0], st[0, 1], st[0, 2], st[0, 3], st[0, 4] = a, x, y, d, s
        while sp > 0:
            sp -= 1
            a, x, y, d, s = st[sp, 0], st[sp, 1], st[sp, 2], st[sp, 3], st[sp, 4]
            if s <= best:
                continue
            if d == 0:
                best = s
                best_sum = s
                best_a, best_x, best_y = a, x, y
                continue
            nk = _children(
                levels, pad, scans, widen, angle_level, n_ang, max_x, max_y, a, x, y, d, best, kids
            )
            nodes += nk
            # Ascending insertion sort so the best child is pushed last (expanded first).
            for m in range(1, nk):
                j = m
                while j > 0 and kids[j - 1, 3] > kids[j, 3]:
                    for c in range(4):
                        t = kids[j - 1, c]
                        kids[j - 1, c] = kids[j, c]
                        kids[j, c] = t
                    j -= 1
            for m in range(nk):
                st[sp, 0], st[sp, 1], st[sp, 2] = kids[m, 0], kids[m, 1], kids[m, 2]
                st[sp, 3], st[sp, 4] = d - 1, kids[m, 3]
                sp += 1
    return best_a, best_x, best_y, best_sum, nodes


@njit(cache=True)
def _grow(arr, cap):  # pragma: no cover - numba
    out = np.empty(cap, dtype=arr.dtype)
    out[: arr.shape[0]] = arr
    return out
