"""Collision tests of a car's footprint rectangle on a costmap, for :mod:`hybrid_astar`.

The rectangle (``length`` × ``width``, the pose at the rear axle ``rear`` from its back) is
padded so that the precomputed cells cover it for a pose anywhere in its cell and a heading
anywhere in its bin; per heading bin the cells are stored relative to the pose's cell, those
nearest the boundary first (they meet obstacles first, so a collision ends the test early). A
distance-to-obstacle transform of the costmap answers poses far from any obstacle with one look.
"""

from __future__ import annotations

import math
from functools import lru_cache

import numpy as np
from numba import njit
from numpy.typing import NDArray

from surveyor.core.arrays import F64
from surveyor.navigation.costmap import INSCRIBED, NO_INFORMATION
from surveyor.navigation.reeds_shepp import advance

OCTILE_OVER_EUCLID = 1.0824  # max ratio of the octile to the Euclidean distance


@lru_cache(maxsize=8)
def footprint_cells(
    length: float, width: float, rear: float, res: float, bins: int
) -> tuple[NDArray[np.int32], NDArray[np.int64], F64, float]:
    """The padded footprint cut across into slabs about half its width long: per heading bin
    the cell offsets (from the pose's cell) it covers, grouped by slab and boundary cells first
    within each; per bin the index where each slab's cells start (bins, slabs + 1); the slab
    centres along the car (m from the pose); the radius of the disc about a centre that holds
    its slab."""
    r_max = math.hypot(max(rear, length - rear), width / 2)
    # pose anywhere in its cell, heading anywhere in its bin, cells touched by a corner
    pad = res * math.sqrt(2) + r_max * math.pi / bins
    lp, wp = length + 2 * pad, width + 2 * pad
    slabs = max(1, math.ceil(lp / (wp / 2)))
    a = lp / slabs
    centres = -rear - pad + a * (np.arange(slabs) + 0.5)
    n = int(math.ceil((r_max + pad) / res)) + 1
    dx, dy = np.meshgrid(np.arange(-n, n + 1), np.arange(-n, n + 1))
    px, py = dx.ravel() * res, dy.ravel() * res
    per_bin, starts = [], np.zeros((bins, slabs + 1), np.int64)
    for b in range(bins):
        c, s = math.cos(2 * math.pi * b / bins), math.sin(2 * math.pi * b / bins)
        u, v = c * px + s * py, -s * px + c * py
        inside_by = np.minimum.reduce([u + rear + pad, lp - rear - pad - u, wp / 2 - np.abs(v)])
        sel = np.flatnonzero(inside_by >= 0)
        slab = np.minimum(((u[sel] + rear + pad) / a).astype(np.int64), slabs - 1)
        order = np.lexsort((inside_by[sel], slab))
        sel, slab = sel[order], slab[order]
        starts[b, 1:] = np.cumsum(np.bincount(slab, minlength=slabs))
        per_bin.append(np.stack([dx.ravel()[sel], dy.ravel()[sel]], axis=1))
    cells = np.zeros((bins, max(len(p) for p in per_bin), 2), np.int32)
    for b, p in enumerate(per_bin):
        cells[b, : len(p)] = p
    return cells, starts, centres, math.hypot(a / 2, wp / 2)


@njit(cache=True)
def blocked(c, threshold, allow_unknown):  # type: ignore[no-untyped-def]
    if c == NO_INFORMATION:
        return not allow_unknown
    return c >= threshold


@njit(cache=True)
def clearance_transform(costs, threshold, allow_unknown):  # type: ignore[no-untyped-def]
    """Octile distance (cells) from each cell to the nearest blocked cell or to the map's
    edge (two-pass chamfer), a Euclidean distance ≥ 1/1.0824 of it."""
    h, w = costs.shape
    d = np.empty((h, w), np.float32)
    s2 = np.float32(math.sqrt(2.0))
    for y in range(h):
        for x in range(w):
            v = np.float32(min(x + 1, y + 1, w - x, h - y))  # the first cell past the edge
            if blocked(costs[y, x], threshold, allow_unknown):
                v = np.float32(0.0)
            if x > 0:
                v = min(v, d[y, x - 1] + 1)
            if y > 0:
                v = min(v, d[y - 1, x] + 1)
                if x > 0:
                    v = min(v, d[y - 1, x - 1] + s2)
                if x < w - 1:
                    v = min(v, d[y - 1, x + 1] + s2)
            d[y, x] = v
    for y in range(h - 1, -1, -1):
        for x in range(w - 1, -1, -1):
            v = d[y, x]
            if x < w - 1:
                v = min(v, d[y, x + 1] + 1)
            if y < h - 1:
                v = min(v, d[y + 1, x] + 1)
                if x < w - 1:
                    v = min(v, d[y + 1, x + 1] + s2)
                if x > 0:
                    v = min(v, d[y + 1, x - 1] + s2)
            d[y, x] = v
    return d


@njit(cache=True)
def collides(x, y, yaw, geo, costs, clear, cells, starts, centres, unk):  # type: ignore[no-untyped-def]
    """Whether the footprint at pose (x, y, yaw) meets a blocked or off-map cell. ``geo``:
    origin x, y, resolution, slab disc radius, cost threshold, circle (1) or rectangle (0)."""
    h, w = costs.shape
    ox, oy, res = geo[0], geo[1], geo[2]
    ix, iy = int(math.floor((x - ox) / res)), int(math.floor((y - oy) / res))
    if ix < 0 or iy < 0 or ix >= w or iy >= h:
        return True
    if geo[5] > 0:  # circle: the centre may not be within the inscribed radius
        return blocked(costs[iy, ix], INSCRIBED, unk)
    thr = int(geo[4])
    # a slab is free when no blocked cell is nearer its disc's centre than the disc radius,
    # with a cell's half-diagonal for where the centre lies in its cell and for the pose's
    free_at = (geo[3] / res + math.sqrt(2.0)) * OCTILE_OVER_EUCLID
    nb = cells.shape[0]
    b = int(math.floor(yaw / (2 * math.pi) * nb + 0.5)) % nb
    c, s = math.cos(yaw), math.sin(yaw)
    for k in range(centres.shape[0]):
        jx = int(math.floor((x + centres[k] * c - ox) / res))
        jy = int(math.floor((y + centres[k] * s - oy) / res))
        if 0 <= jx < w and 0 <= jy < h and clear[jy, jx] > free_at:
            continue
        for i in range(starts[b, k], starts[b, k + 1]):
            qx, qy = ix + cells[b, i, 0], iy + cells[b, i, 1]
            if qx < 0 or qy < 0 or qx >= w or qy >= h:
                return True
            if blocked(costs[qy, qx], thr, unk):
                return True
    return False


@njit(cache=True)
def word_free(x, y, yaw, bs, bl, radius, step, geo, costs, clear, cells, starts, centres, unk):  # type: ignore[no-untyped-def]
    """Whether the word (bs, bl) from (x, y, yaw) is collision-free, tested ≤ ``step`` apart."""
    for i in range(bs.shape[0]):
        if bl[i] == 0:
            continue
        k = max(1, int(math.ceil(abs(bl[i]) / step)))
        for q in range(1, k + 1):
            px, py, pw = advance(x, y, yaw, bs[i], bl[i] * q / k, radius)
            if collides(px, py, pw, geo, costs, clear, cells, starts, centres, unk):
                return False
        x, y, yaw = advance(x, y, yaw, bs[i], bl[i], radius)
    return True


@njit(cache=True)
def arc_free(x, y, yaw, steer, s, radius, step, geo, costs, clear, cells, starts, centres, unk):  # type: ignore[no-untyped-def]
    """Whether one primitive (``steer``, signed length ``s``) from (x, y, yaw) is free."""
    k = max(1, int(math.ceil(abs(s) / step)))
    for q in range(1, k + 1):
        px, py, pw = advance(x, y, yaw, steer, s * q / k, radius)
        if collides(px, py, pw, geo, costs, clear, cells, starts, centres, unk):
            return False
    return True
