"""Nonlinear scan-to-grid matcher: Levenberg-Marquardt on the bicubically smoothed grid.

Minimises, over the pose ``T = (x, y, θ)``,

    ½ Σ_k (w_o/√N · (1 - M(T·p_k)))²  +  ½ w_t² |t - t_prior|²  +  ½ w_r² (θ - θ_prior)²

where ``M`` is the Catmull-Rom bicubic interpolation of the cell probabilities sampled at cell
centres (unknown and off-grid cells count as MIN_PROBABILITY) — the residual layout of
Cartographer's ``CeresScanMatcher2D`` (occupied-space, translation-delta and rotation-delta
costs, with the occupied-space residuals scaled by 1/√N). The Jacobians are analytic (bicubic
derivative), and the whole solve is one numba kernel, so a match costs no Python per iteration.

With Cartographer's weights the priors are strong: started off the truth with the prior at the
start, the result stays well short of the truth (benchmarks/bench_scan_matching.py measures how
far). Cartographer pulls the translation toward the motion *prediction* and the rotation toward
the correlative result; pass ``prior_pose`` accordingly.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from numba import njit
from pydantic import BaseModel, ConfigDict, Field

from surveyor.core.arrays import F64
from surveyor.mapping.probability_grid import ProbabilityGrid
from surveyor.mapping.scan_matching.grid_interpolation import bicubic, grid_args, interpolate_many


class LeastSquaresOptions(BaseModel):
    """Cartographer's 2D ``ceres_scan_matcher`` defaults (weights and iteration budget)."""

    model_config = ConfigDict(extra="forbid")

    occupied_space_weight: float = Field(1.0, gt=0.0)
    translation_weight: float = Field(10.0, ge=0.0)
    rotation_weight: float = Field(40.0, ge=0.0)
    max_iterations: int = Field(20, ge=1)
    # Stop when the cost falls by less than this fraction (Ceres' function_tolerance).
    function_tolerance: float = Field(1e-6, gt=0.0)
    # Stop when the step is below this, in metres / radians (Ceres' parameter_tolerance, abs.).
    parameter_tolerance: float = Field(1e-8, gt=0.0)


@dataclass(frozen=True, slots=True)
class LeastSquaresResult:
    pose: F64  # (3,) optimised pose in the grid frame
    initial_cost: float
    cost: float
    iterations: int
    converged: bool


class LeastSquaresMatcher:
    def __init__(self, options: LeastSquaresOptions | None = None) -> None:
        self.options = options or LeastSquaresOptions()

    def match(
        self,
        grid: ProbabilityGrid,
        points: F64,
        initial_pose: F64,
        prior_pose: F64 | None = None,
    ) -> LeastSquaresResult:
        """Refine ``initial_pose`` for ``(N, 2)`` points (tracking frame) against ``grid``.

        ``prior_pose`` is where the translation/rotation costs pull (the motion prediction in
        local SLAM); it defaults to ``initial_pose``.
        """
        o = self.options
        p0 = np.asarray(initial_pose, dtype=np.float64).copy()
        prior = p0 if prior_pose is None else np.asarray(prior_pose, dtype=np.float64)
        pts = np.ascontiguousarray(np.asarray(points, dtype=np.float64)[:, :2])
        if len(pts) == 0:
            return LeastSquaresResult(p0, 0.0, 0.0, 0, True)
        # Unwrap the prior next to the start so the rotation cost sees the short way round.
        prior_th = p0[2] + math.remainder(prior[2] - p0[2], 2 * math.pi)
        out, c0, c1, iters, conv = solve_pose(
            *grid_args(grid),
            pts,
            p0[0],
            p0[1],
            p0[2],
            prior[0],
            prior[1],
            prior_th,
            o.occupied_space_weight / math.sqrt(len(pts)),
            o.translation_weight,
            o.rotation_weight,
            o.max_iterations,
            o.function_tolerance,
            o.parameter_tolerance,
        )
        out[2] = math.remainder(out[2], 2 * math.pi)
        return LeastSquaresResult(out, float(c0), float(c1), int(iters), bool(conv))


def interpolate(grid: ProbabilityGrid, points: F64) -> tuple[F64, F64]:
    """Smoothed probability ``M`` and its gradient ``(dM/dx, dM/dy)`` at ``(N, 2)`` points."""
    pts = np.ascontiguousarray(np.asarray(points, dtype=np.float64)[:, :2])
    out = np.empty((len(pts), 3))
    interpolate_many(*grid_args(grid), pts, out)
    return out[:, 0], out[:, 1:]


@njit(cache=True)
def _evaluate(
    values, table, ox, oy, res, pts, x, y, th, px, py, pth, w_o, w_t, w_r, jtj, jtr
):  # pragma: no cover - numba
    """Cost at (x, y, th); fills the normal equations J^T J and J^T r."""
    c = math.cos(th)
    s = math.sin(th)
    for a in range(3):
        jtr[a] = 0.0
        for b in range(3):
            jtj[a, b] = 0.0
    cost = 0.0
    for i in range(pts.shape[0]):
        qx = pts[i, 0]
        qy = pts[i, 1]
        wx = c * qx - s * qy + x
        wy = s * qx + c * qy + y
        m, gx, gy = bicubic(values, table, ox, oy, res, wx, wy)
        r = w_o * (1.0 - m)
        j0 = -w_o * gx
        j1 = -w_o * gy
        j2 = -w_o * (gx * (-s * qx - c * qy) + gy * (c * qx - s * qy))
        cost += r * r
        jtr[0] += j0 * r
        jtr[1] += j1 * r
        jtr[2] += j2 * r
        jtj[0, 0] += j0 * j0
        jtj[0, 1] += j0 * j1
        jtj[0, 2] += j0 * j2
        jtj[1, 1] += j1 * j1
        jtj[1, 2] += j1 * j2
        jtj[2, 2] += j2 * j2
    rx = w_t * (x - px)
    ry = w_t * (y - py)
    rt = w_r * (th - pth)
    cost += rx * rx + ry * ry + rt * rt
    jtr[0] += w_t * rx
    jtr[1] += w_t * ry
    jtr[2] += w_r * rt
    jtj[0, 0] += w_t * w_t
    jtj[1, 1] += w_t * w_t
    jtj[2, 2] += w_r * w_r
    jtj[1, 0] = jtj[0, 1]
    jtj[2, 0] = jtj[0, 2]
    jtj[2, 1] = jtj[1, 2]
    return 0.5 * cost


@njit(cache=True)
def _solve3(a, b, out):  # pragma: no cover - numba
    """Solve the symmetric positive definite 3x3 system a·out = b (Cholesky, no allocation)."""
    l00 = math.sqrt(a[0, 0])
    l10 = a[1, 0] / l00
    l20 = a[2, 0] / l00
    l11 = math.sqrt(max(a[1, 1] - l10 * l10, 1e-300))
    l21 = (a[2, 1] - l20 * l10) / l11
    l22 = math.sqrt(max(a[2, 2] - l20 * l20 - l21 * l21, 1e-300))
    z0 = b[0] / l00
    z1 = (b[1] - l10 * z0) / l11
    z2 = (b[2] - l20 * z0 - l21 * z1) / l22
    out[2] = z2 / l22
    out[1] = (z1 - l21 * out[2]) / l11
    out[0] = (z0 - l10 * out[1] - l20 * out[2]) / l00


@njit(cache=True)
def solve_pose(
    values, table, ox, oy, res, pts, x, y, th, px, py, pth, w_o, w_t, w_r, max_iter, ftol, ptol
):  # pragma: no cover - numba
    jtj = np.zeros((3, 3))
    jtr = np.zeros(3)
    new_jtj = np.zeros((3, 3))
    new_jtr = np.zeros(3)
    a = np.zeros((3, 3))
    rhs = np.zeros(3)
    step = np.zeros(3)
    cost = _evaluate(
        values, table, ox, oy, res, pts, x, y, th, px, py, pth, w_o, w_t, w_r, jtj, jtr
    )
    initial = cost
    lam = 1e-4  # Ceres' initial trust region radius 1e4
    nu = 2.0
    converged = False
    it = 0
    while it < max_iter:
        it += 1
        for i in range(3):
            for j in range(3):
                a[i, j] = jtj[i, j]
            a[i, i] += lam * max(jtj[i, i], 1e-12)
            rhs[i] = -jtr[i]
        _solve3(a, rhs, step)
        nx_ = x + step[0]
        ny_ = y + step[1]
        nth = th + step[2]
        # Cost and normal equations at the trial point in one pass (kept only if accepted).
        new = _evaluate(
            values,
            table,
            ox,
            oy,
            res,
            pts,
            nx_,
            ny_,
            nth,
            px,
            py,
            pth,
            w_o,
            w_t,
            w_r,
            new_jtj,
            new_jtr,
        )
        # Gain ratio: actual vs. decrease predicted by the damped linear model.
        pred = 0.0
        for i in range(3):
            pred += step[i] * (lam * max(jtj[i, i], 1e-12) * step[i] - jtr[i])
        pred *= 0.5
        step_norm = math.sqrt(step[0] ** 2 + step[1] ** 2 + step[2] ** 2)
        if new < cost and pred > 0.0:
            rho = (cost - new) / pred
            decrease = cost - new
            x, y, th = nx_, ny_, nth
            cost = new
            for i in range(3):
                jtr[i] = new_jtr[i]
                for j in range(3):
                    jtj[i, j] = new_jtj[i, j]
            lam *= max(1.0 / 3.0, 1.0 - (2.0 * rho - 1.0) ** 3)
            nu = 2.0
            if decrease <= ftol * (cost + decrease) or step_norm < ptol:
                converged = True
                break
        else:
            lam *= nu
            nu *= 2.0
            if step_norm < ptol or lam > 1e16:
                converged = True
                break
    out = np.empty(3)
    out[0] = x
    out[1] = y
    out[2] = th
    return out, initial, cost, it, converged
