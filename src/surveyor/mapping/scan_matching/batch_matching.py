"""Many scans refined against one grid in one parallel kernel, each with its match curvature.

Trajectory refinement re-matches every scan of a trajectory against a finished grid; each
result carries the curvature (Hessian) of its occupied-space cost, which says how sure the match
is in each direction.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from numba import njit, prange

from surveyor.core.arrays import F64
from surveyor.mapping.probability_grid import ProbabilityGrid
from surveyor.mapping.scan_matching.grid_interpolation import bicubic, grid_args
from surveyor.mapping.scan_matching.least_squares import LeastSquaresOptions, solve_pose


@dataclass(frozen=True, slots=True)
class BatchMatch:
    poses: F64  # (M, 3) optimised poses in the grid frame
    information: F64  # (M, 3, 3) curvature of the occupied-space cost at each result


# Finite-difference steps of the curvature (m, m, rad): a fifth of a 5 cm cell and about the
# angle that moves a point at 3 m as far, so the cost is sampled where it is still quadratic.
_CURVATURE_STEPS = (0.01, 0.01, 0.0035)


def match_batch(
    grid: ProbabilityGrid,
    points: F64,
    offsets: np.ndarray,
    initial_poses: F64,
    options: LeastSquaresOptions,
) -> BatchMatch:
    """Refine many scans against one grid in one parallel kernel.

    Scan ``k`` is ``points[offsets[k]:offsets[k+1]]`` (tracking frame), started and pulled
    toward ``initial_poses[k]``. Each scan also gets the curvature (Hessian) of its
    occupied-space cost at the result, by finite differences and with negative curvature
    clipped: near zero along a corridor, high across it, which is how sure the match is in each
    direction. (The Gauss-Newton JᵀJ would not do: at a well-aligned optimum the points sit on
    the probability ridge, where the gradient and with it JᵀJ vanish.)
    """
    pts = np.ascontiguousarray(np.asarray(points, dtype=np.float64)[:, :2])
    off = np.ascontiguousarray(offsets, dtype=np.int64)
    init = np.ascontiguousarray(initial_poses, dtype=np.float64).reshape(-1, 3)
    if len(off) != len(init) + 1:
        raise ValueError("offsets must have one entry more than initial_poses")
    poses = np.empty_like(init)
    info = np.zeros((len(init), 3, 3))
    o = options
    _match_batch(
        *grid_args(grid),
        pts,
        off,
        init,
        o.occupied_space_weight,
        o.translation_weight,
        o.rotation_weight,
        o.max_iterations,
        o.function_tolerance,
        o.parameter_tolerance,
        np.array(_CURVATURE_STEPS),
        poses,
        info,
    )
    return BatchMatch(poses, info)


@njit(cache=True)
def _occupied_cost(values, table, ox, oy, res, pts, x, y, th, w_o):  # pragma: no cover - numba
    c = math.cos(th)
    s = math.sin(th)
    cost = 0.0
    for i in range(pts.shape[0]):
        m, _, _ = bicubic(
            values,
            table,
            ox,
            oy,
            res,
            c * pts[i, 0] - s * pts[i, 1] + x,
            s * pts[i, 0] + c * pts[i, 1] + y,
        )
        r = w_o * (1.0 - m)
        cost += r * r
    return 0.5 * cost


@njit(cache=True)
def _curvature(values, table, ox, oy, res, pts, pose, w_o, steps, out):  # pragma: no cover
    """Finite-difference Hessian of the occupied-space cost, projected to PSD, into out.

    Central differences on the diagonal, one-sided for the cross terms: 10 cost evaluations."""
    h = np.zeros((3, 3))
    plus = np.zeros(3)
    p = pose.copy()
    c0 = _occupied_cost(values, table, ox, oy, res, pts, p[0], p[1], p[2], w_o)
    for a in range(3):
        p[:] = pose
        p[a] += steps[a]
        plus[a] = _occupied_cost(values, table, ox, oy, res, pts, p[0], p[1], p[2], w_o)
        p[a] -= 2.0 * steps[a]
        cm = _occupied_cost(values, table, ox, oy, res, pts, p[0], p[1], p[2], w_o)
        h[a, a] = (plus[a] - 2.0 * c0 + cm) / (steps[a] * steps[a])
    for a in range(3):
        for b in range(a + 1, 3):
            p[:] = pose
            p[a] += steps[a]
            p[b] += steps[b]
            cab = _occupied_cost(values, table, ox, oy, res, pts, p[0], p[1], p[2], w_o)
            h[a, b] = (cab - plus[a] - plus[b] + c0) / (steps[a] * steps[b])
            h[b, a] = h[a, b]
    ev, vec = np.linalg.eigh(h)
    for i in range(3):
        ev[i] = max(ev[i], 0.0)
    for i in range(3):
        for j in range(3):
            acc = 0.0
            for k in range(3):
                acc += vec[i, k] * ev[k] * vec[j, k]
            out[i, j] = acc


@njit(cache=True, parallel=True)
def _match_batch(
    values,
    table,
    ox,
    oy,
    res,
    pts,
    off,
    init,
    w_occ,
    w_t,
    w_r,
    max_iter,
    ftol,
    ptol,
    steps,
    poses,
    info,
):  # pragma: no cover - numba
    for k in prange(init.shape[0]):
        a = off[k]
        b = off[k + 1]
        x, y, th = init[k, 0], init[k, 1], init[k, 2]
        if b - a == 0:
            poses[k, 0], poses[k, 1], poses[k, 2] = x, y, th
            continue
        scan = pts[a:b]
        w_o = w_occ / math.sqrt(b - a)
        out, _, _, _, _ = solve_pose(
            values,
            table,
            ox,
            oy,
            res,
            scan,
            x,
            y,
            th,
            x,
            y,
            th,
            w_o,
            w_t,
            w_r,
            max_iter,
            ftol,
            ptol,
        )
        out[2] = (out[2] + math.pi) % (2.0 * math.pi) - math.pi
        poses[k, 0], poses[k, 1], poses[k, 2] = out[0], out[1], out[2]
        _curvature(values, table, ox, oy, res, scan, out, w_o, steps, info[k])
