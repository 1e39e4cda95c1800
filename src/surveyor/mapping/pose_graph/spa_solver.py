"""Sparse pose adjustment (Konolige et al. 2010) for 2D pose graphs: LM with a robust loss.

Residual of an edge i→j with measurement z (pose of j in i's frame), as in Cartographer's
SPA cost: ``e = [R_iᵀ (t_j - t_i) - t_z, wrap(θ_j - θ_i - θ_z)]``, whitened by the square root of
the edge's information matrix. Huber-robustified edges are reweighted each iteration (IRLS).
Normal equations are assembled in numba and solved with a sparse LU (scipy).
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numba as nb
import numpy as np
import scipy.sparse as sp
import scipy.sparse.linalg as spla
from numpy.typing import NDArray
from pydantic import BaseModel, ConfigDict

F64 = NDArray[np.float64]


class SolverOptions(BaseModel):
    model_config = ConfigDict(extra="forbid")
    max_iterations: int = 50
    function_tolerance: float = 1e-7  # relative cost decrease that ends the solve
    initial_lambda: float = 1e-4
    max_lambda: float = 1e8


@dataclass
class PoseGraph2D:
    """Variables and edges of a 2D pose graph as plain arrays."""

    poses: F64  # (N, 3)
    i: NDArray[np.int64] = field(default_factory=lambda: np.empty(0, np.int64))
    j: NDArray[np.int64] = field(default_factory=lambda: np.empty(0, np.int64))
    z: F64 = field(default_factory=lambda: np.empty((0, 3)))  # (E, 3) measured j in i
    sqrt_info: F64 = field(default_factory=lambda: np.empty((0, 3, 3)))  # (E, 3, 3), Lᵀ
    huber: F64 = field(default_factory=lambda: np.empty(0))  # (E,) scale, 0 = plain squares
    fixed: NDArray[np.bool_] | None = None  # (N,) poses held constant

    @staticmethod
    def diagonal_sqrt_info(trans_weight: F64, rot_weight: F64) -> F64:
        n = len(trans_weight)
        L = np.zeros((n, 3, 3))
        L[:, 0, 0] = trans_weight
        L[:, 1, 1] = trans_weight
        L[:, 2, 2] = rot_weight
        return L


@dataclass
class SolveSummary:
    initial_cost: float
    final_cost: float
    iterations: int
    converged: bool


@nb.njit(cache=True)
def _wrap(a: float) -> float:
    return (a + np.pi) % (2.0 * np.pi) - np.pi


@nb.njit(cache=True)
def _residuals(poses, ei, ej, z, L, huber, out_w):  # type: ignore[no-untyped-def]
    """Whitened residuals (E, 3), robust weights into out_w, and total robust cost."""
    n_e = len(ei)
    r = np.empty((n_e, 3))
    cost = 0.0
    for k in range(n_e):
        a = poses[ei[k]]
        b = poses[ej[k]]
        c = np.cos(a[2])
        s = np.sin(a[2])
        dx = b[0] - a[0]
        dy = b[1] - a[1]
        e0 = c * dx + s * dy - z[k, 0]
        e1 = -s * dx + c * dy - z[k, 1]
        e2 = _wrap(b[2] - a[2] - z[k, 2])
        for m in range(3):
            r[k, m] = L[k, m, 0] * e0 + L[k, m, 1] * e1 + L[k, m, 2] * e2
        sq = r[k, 0] ** 2 + r[k, 1] ** 2 + r[k, 2] ** 2
        hb = huber[k]
        if hb > 0.0 and sq > hb * hb:
            norm = np.sqrt(sq)
            out_w[k] = hb / norm
            cost += 2.0 * hb * norm - hb * hb
        else:
            out_w[k] = 1.0
            cost += sq
    return r, cost


@nb.njit(cache=True)
def _normal_equations(poses, ei, ej, z, L, w, r, var_index):  # type: ignore[no-untyped-def]
    """COO triplets of JᵀWJ and the dense JᵀWr over free variables (var_index -1 = fixed)."""
    n_e = len(ei)
    rows = np.empty(n_e * 36, np.int64)
    cols = np.empty(n_e * 36, np.int64)
    vals = np.empty(n_e * 36)
    n_free = 0
    for v in var_index:
        if v >= 0:
            n_free += 1
    g = np.zeros(n_free * 3)
    cnt = 0
    ja = np.empty((3, 3))
    jb = np.empty((3, 3))
    for k in range(n_e):
        a = poses[ei[k]]
        b = poses[ej[k]]
        c = np.cos(a[2])
        s = np.sin(a[2])
        dx = b[0] - a[0]
        dy = b[1] - a[1]
        # Raw (unwhitened) Jacobians of e w.r.t. pose a and pose b.
        ra = np.array(
            [
                [-c, -s, -s * dx + c * dy],
                [s, -c, -c * dx - s * dy],
                [0.0, 0.0, -1.0],
            ]
        )
        rb = np.array([[c, s, 0.0], [-s, c, 0.0], [0.0, 0.0, 1.0]])
        for m in range(3):
            for q in range(3):
                sa = 0.0
                sb = 0.0
                for t in range(3):
                    sa += L[k, m, t] * ra[t, q]
                    sb += L[k, m, t] * rb[t, q]
                ja[m, q] = sa
                jb[m, q] = sb
        wk = w[k]
        blocks_idx = (var_index[ei[k]], var_index[ej[k]])
        for p_ in range(2):
            vp = blocks_idx[p_]
            if vp < 0:
                continue
            jp = ja if p_ == 0 else jb
            for q in range(3):
                acc = 0.0
                for m in range(3):
                    acc += jp[m, q] * r[k, m]
                g[vp * 3 + q] += wk * acc
            for p2 in range(2):
                vq = blocks_idx[p2]
                if vq < 0:
                    continue
                jq = ja if p2 == 0 else jb
                for q1 in range(3):
                    for q2 in range(3):
                        acc = 0.0
                        for m in range(3):
                            acc += jp[m, q1] * jq[m, q2]
                        rows[cnt] = vp * 3 + q1
                        cols[cnt] = vq * 3 + q2
                        vals[cnt] = wk * acc
                        cnt += 1
    return rows[:cnt], cols[:cnt], vals[:cnt], g


@nb.njit(cache=True)
def _apply_step(poses, var_index, dx):  # type: ignore[no-untyped-def]
    out = poses.copy()
    for n in range(len(poses)):
        v = var_index[n]
        if v >= 0:
            out[n, 0] += dx[v * 3]
            out[n, 1] += dx[v * 3 + 1]
            out[n, 2] = _wrap(out[n, 2] + dx[v * 3 + 2])
    return out


def _solve_spd(a: sp.csc_matrix, b: F64) -> F64:
    """Solve a sparse SPD system. Minimum-degree ordering on AᵀA+A and symmetric mode matter:
    with scipy's default COLAMD a 21k-variable pose graph takes ~50 s, with these ~0.2 s."""
    lu = spla.splu(
        a,
        permc_spec="MMD_AT_PLUS_A",
        diag_pivot_thresh=0.0,
        options={"SymmetricMode": True},
    )
    return lu.solve(b)


def solve(graph: PoseGraph2D, options: SolverOptions | None = None) -> SolveSummary:
    """Optimise ``graph.poses`` in place with Levenberg–Marquardt; returns the cost history."""
    opt = options or SolverOptions()
    n = len(graph.poses)
    fixed = graph.fixed if graph.fixed is not None else np.zeros(n, dtype=bool)
    if not fixed.any() and n:
        fixed = fixed.copy()
        fixed[0] = True  # gauge freedom: hold the first pose
    var_index = np.full(n, -1, dtype=np.int64)
    var_index[~fixed] = np.arange(int((~fixed).sum()))
    n_var = int((~fixed).sum()) * 3
    args = (graph.i.astype(np.int64), graph.j.astype(np.int64), graph.z, graph.sqrt_info)
    huber = graph.huber if len(graph.huber) == len(graph.i) else np.zeros(len(graph.i))
    w = np.empty(len(graph.i))
    poses = graph.poses.astype(np.float64)
    r, cost = _residuals(poses, *args, huber, w)
    initial = cost
    lam = opt.initial_lambda
    converged = False
    it = 0
    if n_var == 0 or len(graph.i) == 0:
        return SolveSummary(initial, cost, 0, True)
    for it in range(1, opt.max_iterations + 1):  # noqa: B007 - iteration count is reported
        rows, cols, vals, g = _normal_equations(poses, *args, w, r, var_index)
        h = sp.csc_matrix((vals, (rows, cols)), shape=(n_var, n_var))
        diag = h.diagonal()
        improved = False
        while lam <= opt.max_lambda:
            damped = h + sp.diags(lam * np.maximum(diag, 1e-9), format="csc")
            try:
                step = _solve_spd(damped, -g)
            except RuntimeError:
                lam *= 10
                continue
            if not np.all(np.isfinite(step)):
                lam *= 10
                continue
            cand = _apply_step(poses, var_index, step)
            w_c = np.empty(len(graph.i))
            r_c, cost_c = _residuals(cand, *args, huber, w_c)
            if cost_c < cost:
                rel = (cost - cost_c) / max(cost, 1e-300)
                poses, r, w, cost = cand, r_c, w_c, cost_c
                lam = max(lam / 10, 1e-12)
                improved = True
                if rel < opt.function_tolerance:
                    converged = True
                break
            lam *= 10
        if not improved:
            converged = True  # no descent direction left at any damping: at a minimum
            break
        if converged:
            break
    graph.poses[:] = poses
    return SolveSummary(float(initial), float(cost), it, converged)
