"""Catmull-Rom bicubic interpolation of a probability grid, as numba kernels.

The cell probabilities are samples at the cell centres; off-grid cells count as
MIN_PROBABILITY. :func:`bicubic` gives the smoothed value ``M`` and its gradient per metre at a
point, which is the cost surface (with an analytic Jacobian) the least-squares matchers descend.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

from surveyor.mapping.probability_grid import MIN_PROBABILITY, VALUE_TO_PROBABILITY, ProbabilityGrid


def grid_args(grid: ProbabilityGrid) -> tuple[np.ndarray, np.ndarray, float, float, float]:
    """What every kernel needs of a grid: values, value→probability table, origin, cell size."""
    return grid.values, VALUE_TO_PROBABILITY, grid.origin[0], grid.origin[1], grid.resolution


@njit(cache=True)
def _cell(values, table, ix, iy):  # pragma: no cover - numba
    if 0 <= ix < values.shape[1] and 0 <= iy < values.shape[0]:
        return table[values[iy, ix]]
    return MIN_PROBABILITY


@njit(cache=True)
def _row(values, table, ix, cy, w0, w1, w2, w3, d0, d1, d2, d3):  # pragma: no cover - numba
    g0 = table[values[cy, ix - 1]]
    g1 = table[values[cy, ix]]
    g2 = table[values[cy, ix + 1]]
    g3 = table[values[cy, ix + 2]]
    return w0 * g0 + w1 * g1 + w2 * g2 + w3 * g3, d0 * g0 + d1 * g1 + d2 * g2 + d3 * g3


@njit(cache=True)
def _row_checked(values, table, ix, cy, w0, w1, w2, w3, d0, d1, d2, d3):  # pragma: no cover
    g0 = _cell(values, table, ix - 1, cy)
    g1 = _cell(values, table, ix, cy)
    g2 = _cell(values, table, ix + 1, cy)
    g3 = _cell(values, table, ix + 2, cy)
    return w0 * g0 + w1 * g1 + w2 * g2 + w3 * g3, d0 * g0 + d1 * g1 + d2 * g2 + d3 * g3


@njit(cache=True)
def bicubic(values, table, ox, oy, res, x, y):  # pragma: no cover - numba
    """Catmull-Rom value and gradient (per metre) at (x, y); samples at cell centres."""
    u = (x - ox) / res - 0.5
    v = (y - oy) / res - 0.5
    iu = math.floor(u)
    iv = math.floor(v)
    t = u - iu
    s = v - iv
    ix = int(iu)
    iy = int(iv)
    t2 = t * t
    t3 = t2 * t
    wx0 = 0.5 * (-t + 2.0 * t2 - t3)
    wx1 = 0.5 * (2.0 - 5.0 * t2 + 3.0 * t3)
    wx2 = 0.5 * (t + 4.0 * t2 - 3.0 * t3)
    wx3 = 0.5 * (-t2 + t3)
    dx0 = 0.5 * (-1.0 + 4.0 * t - 3.0 * t2)
    dx1 = 0.5 * (-10.0 * t + 9.0 * t2)
    dx2 = 0.5 * (1.0 + 8.0 * t - 9.0 * t2)
    dx3 = 0.5 * (-2.0 * t + 3.0 * t2)
    s2 = s * s
    s3 = s2 * s
    wy0 = 0.5 * (-s + 2.0 * s2 - s3)
    wy1 = 0.5 * (2.0 - 5.0 * s2 + 3.0 * s3)
    wy2 = 0.5 * (s + 4.0 * s2 - 3.0 * s3)
    wy3 = 0.5 * (-s2 + s3)
    dy0 = 0.5 * (-1.0 + 4.0 * s - 3.0 * s2)
    dy1 = 0.5 * (-10.0 * s + 9.0 * s2)
    dy2 = 0.5 * (1.0 + 8.0 * s - 9.0 * s2)
    dy3 = 0.5 * (-2.0 * s + 3.0 * s2)
    ny, nx = values.shape
    if 1 <= ix < nx - 2 and 1 <= iy < ny - 2:
        # Interior fast path: no per-sample bounds checks.
        r0 = _row(values, table, ix, iy - 1, wx0, wx1, wx2, wx3, dx0, dx1, dx2, dx3)
        r1 = _row(values, table, ix, iy, wx0, wx1, wx2, wx3, dx0, dx1, dx2, dx3)
        r2 = _row(values, table, ix, iy + 1, wx0, wx1, wx2, wx3, dx0, dx1, dx2, dx3)
        r3 = _row(values, table, ix, iy + 2, wx0, wx1, wx2, wx3, dx0, dx1, dx2, dx3)
    else:
        r0 = _row_checked(values, table, ix, iy - 1, wx0, wx1, wx2, wx3, dx0, dx1, dx2, dx3)
        r1 = _row_checked(values, table, ix, iy, wx0, wx1, wx2, wx3, dx0, dx1, dx2, dx3)
        r2 = _row_checked(values, table, ix, iy + 1, wx0, wx1, wx2, wx3, dx0, dx1, dx2, dx3)
        r3 = _row_checked(values, table, ix, iy + 2, wx0, wx1, wx2, wx3, dx0, dx1, dx2, dx3)
    val = wy0 * r0[0] + wy1 * r1[0] + wy2 * r2[0] + wy3 * r3[0]
    gu = wy0 * r0[1] + wy1 * r1[1] + wy2 * r2[1] + wy3 * r3[1]
    gv = dy0 * r0[0] + dy1 * r1[0] + dy2 * r2[0] + dy3 * r3[0]
    return val, gu / res, gv / res


@njit(cache=True)
def interpolate_many(values, table, ox, oy, res, pts, out):  # pragma: no cover - numba
    for i in range(pts.shape[0]):
        val, gx, gy = bicubic(values, table, ox, oy, res, pts[i, 0], pts[i, 1])
        out[i, 0] = val
        out[i, 1] = gx
        out[i, 2] = gy
