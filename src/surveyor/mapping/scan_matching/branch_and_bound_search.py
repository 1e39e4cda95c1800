"""The branch-and-bound tree search of :mod:`surveyor.mapping.scan_matching.branch_and_bound`.

Numba kernels over the precomputation levels: a node's bound (``_score``, widened per point for
angle blocks as tabulated by :func:`window_table`), its children, a max-heap of open nodes, and
the best-first loop (:func:`branch_and_bound`) with its depth-first fallback past the memory cap.
"""

from __future__ import annotations

import numpy as np
from numba import njit

from surveyor.core.arrays import F64


def window_table(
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
def branch_and_bound(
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
