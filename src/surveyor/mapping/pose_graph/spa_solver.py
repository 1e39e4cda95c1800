"""Sparse pose adjustment (Konolige et al. 2010) for 2D pose graphs: LM with a robust loss.

Residual of an edge i→j with measurement z (pose of j in i's frame), as in Cartographer's
SPA cost: ``e = [R_iᵀ (t_j - t_i) - t_z, wrap(θ_j - θ_i - θ_z)]``, whitened by the square root of
the edge's information matrix. Huber-robustified edges are reweighted each iteration (IRLS).
Normal equations are filled in numba straight into a CSC matrix whose pattern (and a
fill-reducing variable order) is fixed once per solve, and solved with a sparse LU (scipy).
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numba as nb
import numpy as np
import scipy.sparse as sp
import scipy.sparse.linalg as spla
from numpy.typing import NDArray
from pydantic import BaseModel, ConfigDict

from surveyor.core.arrays import F64


class SolverOptions(BaseModel):
    model_config = ConfigDict(extra="forbid")
    max_iterations: int = 50
    function_tolerance: float = 1e-7  # relative cost decrease that ends the solve
    initial_lambda: float = 1e-4
    max_lambda: float = 1e8


@dataclass
class SpaProblem:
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


@nb.njit(cache=True, nogil=True)
def _wrap(a: float) -> float:
    return (a + np.pi) % (2.0 * np.pi) - np.pi


@nb.njit(cache=True, nogil=True)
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


@nb.njit(cache=True, nogil=True)
def _normal_equations(poses, ei, ej, L, w, r, var_index, base, stride, data, g):  # type: ignore[no-untyped-def]
    """JᵀWJ into ``data`` (the CSC values of the fixed pattern) and JᵀWr into ``g``.

    Edge k's block (row block s // 2, column block s % 2 of its [a, b] pair) starts at
    ``data[base[k, s]]``; its columns are ``stride[k, s]`` apart (-1 = a fixed pose)."""
    data[:] = 0.0
    g[:] = 0.0
    ra = np.zeros((3, 3))
    rb = np.zeros((3, 3))
    rb[2, 2] = 1.0
    ra[2, 2] = -1.0
    ja = np.empty((3, 3))
    jb = np.empty((3, 3))
    for k in range(len(ei)):
        va = var_index[ei[k]]
        vb = var_index[ej[k]]
        if va < 0 and vb < 0:
            continue
        a = poses[ei[k]]
        b = poses[ej[k]]
        c = np.cos(a[2])
        s = np.sin(a[2])
        dx = b[0] - a[0]
        dy = b[1] - a[1]
        # Raw (unwhitened) Jacobians of e w.r.t. pose a and pose b.
        ra[0, 0] = -c
        ra[0, 1] = -s
        ra[0, 2] = -s * dx + c * dy
        ra[1, 0] = s
        ra[1, 1] = -c
        ra[1, 2] = -c * dx - s * dy
        rb[0, 0] = c
        rb[0, 1] = s
        rb[1, 0] = -s
        rb[1, 1] = c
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
        for p1 in range(2):
            vp = va if p1 == 0 else vb
            if vp < 0:
                continue
            jp = ja if p1 == 0 else jb
            for q in range(3):
                acc = 0.0
                for m in range(3):
                    acc += jp[m, q] * r[k, m]
                g[vp * 3 + q] += wk * acc
            for p2 in range(2):
                st = stride[k, 2 * p1 + p2]
                if st < 0:
                    continue
                b0 = base[k, 2 * p1 + p2]
                jq = ja if p2 == 0 else jb
                for q1 in range(3):
                    for q2 in range(3):
                        acc = 0.0
                        for m in range(3):
                            acc += jp[m, q1] * jq[m, q2]
                        data[b0 + q2 * st + q1] += wk * acc


@nb.njit(cache=True, nogil=True)
def _apply_step(poses, var_index, dx):  # type: ignore[no-untyped-def]
    out = poses.copy()
    for n in range(len(poses)):
        v = var_index[n]
        if v >= 0:
            out[n, 0] += dx[v * 3]
            out[n, 1] += dx[v * 3 + 1]
            out[n, 2] = _wrap(out[n, 2] + dx[v * 3 + 2])
    return out


# Symmetric mode with no pivoting: the damped normal equations are SPD. Minimum-degree
# ordering matters: scipy's default COLAMD leaves far more fill in the factor of a pose graph,
# and a large graph's solve becomes far slower (see _fill_reducing_order).
_LU_OPTIONS: dict = {"diag_pivot_thresh": 0.0, "options": {"SymmetricMode": True}}


@dataclass
class _Pattern:
    """CSC sparsity of JᵀWJ (3×3 blocks, diagonal included) and where each edge's blocks go."""

    indices: NDArray[np.int32]
    indptr: NDArray[np.int32]
    base: NDArray[np.int64]  # (E, 4) data offset of block [a, b][s // 2] × [a, b][s % 2]
    stride: NDArray[np.int64]  # (E, 4) offset between that block's columns, -1 = fixed pose
    diagonal: NDArray[np.int64]  # (n_var,) data offset of each diagonal entry

    @property
    def nnz(self) -> int:
        return len(self.indices)


def _pattern(va: NDArray[np.int64], vb: NDArray[np.int64], n_free: int) -> _Pattern:
    """Block structure of JᵀWJ for edges between free variables ``va``/``vb`` (-1 = fixed)."""
    # Row and column block of each edge's four blocks aa, ab, ba, bb.
    rb = np.stack([va, va, vb, vb], axis=1)
    cb = np.stack([va, vb, va, vb], axis=1)
    valid = (rb >= 0) & (cb >= 0)
    diag = np.arange(n_free, dtype=np.int64)
    keys = np.concatenate([cb[valid] * n_free + rb[valid], diag * (n_free + 1)])
    uniq, inv = np.unique(keys, return_inverse=True)
    ucol, urow = np.divmod(uniq, n_free)
    per_col = np.bincount(ucol, minlength=n_free)
    col_start = np.concatenate([[0], np.cumsum(per_col)])
    # Block u's element (r, q) sits at ubase + q * ustride + r: its column 3·col + q holds the
    # column's blocks one after the other, each three rows tall.
    ubase = 9 * col_start[ucol] + 3 * (np.arange(len(uniq)) - col_start[ucol])
    ustride = 3 * per_col[ucol]
    three = np.arange(3)
    indptr = np.append(
        (9 * col_start[:-1, None] + 3 * per_col[:, None] * three).ravel(), 9 * len(uniq)
    )
    indices = np.empty(9 * len(uniq), np.int32)
    at = ubase[:, None, None] + ustride[:, None, None] * three[None, :, None] + three
    indices[at.ravel()] = np.broadcast_to(3 * urow[:, None, None] + three, at.shape).ravel()
    n_valid = int(valid.sum())
    base = np.full(rb.shape, -1, np.int64)
    stride = np.full(rb.shape, -1, np.int64)
    base[valid] = ubase[inv[:n_valid]]
    stride[valid] = ustride[inv[:n_valid]]
    d = inv[n_valid:]
    diagonal = (ubase[d, None] + (ustride[d, None] + 1) * three).ravel()
    return _Pattern(indices, indptr.astype(np.int32), base, stride, diagonal)


def _fill_reducing_order(va: NDArray[np.int64], vb: NDArray[np.int64], n_free: int) -> NDArray:
    """New index of each free pose so that the Cholesky-like factor stays sparse.

    Minimum degree on the pose-level graph (a third the size of the scalar one, same fill):
    computed once per solve, the factorizations then run with the natural order instead of
    re-ordering each time, which saves the ordering's share of every factorization."""
    ok = (va >= 0) & (vb >= 0) & (va != vb)
    rows = np.concatenate([va[ok], vb[ok]])
    cols = np.concatenate([vb[ok], va[ok]])
    adj = sp.csc_matrix((np.ones(len(rows)), (rows, cols)), shape=(n_free, n_free))
    adj.data[:] = -1.0
    # Diagonally dominant with the graph's pattern: factorizes without pivoting; only the
    # ordering SuperLU picks for it is used.
    m = (adj + sp.diags(np.diff(adj.indptr) + 1.0)).tocsc()
    return spla.splu(m, **_LU_OPTIONS, permc_spec="MMD_AT_PLUS_A").perm_c


def solve(graph: SpaProblem, options: SolverOptions | None = None) -> SolveSummary:
    """Optimise ``graph.poses`` in place with Levenberg–Marquardt; returns the cost history."""
    opt = options or SolverOptions()
    n = len(graph.poses)
    fixed = graph.fixed if graph.fixed is not None else np.zeros(n, dtype=bool)
    if not fixed.any() and n:
        fixed = fixed.copy()
        fixed[0] = True  # gauge freedom: hold the first pose
    n_free = int((~fixed).sum())
    n_var = n_free * 3
    ei, ej = graph.i.astype(np.int64), graph.j.astype(np.int64)
    args = (ei, ej, graph.z, graph.sqrt_info)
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
    # The edges stay the same through the solve: order the variables and lay out the matrix
    # once, then each iteration only refills the values.
    var_index = np.full(n, -1, dtype=np.int64)
    var_index[~fixed] = np.arange(n_free)
    var_index[~fixed] = _fill_reducing_order(var_index[ei], var_index[ej], n_free)
    pat = _pattern(var_index[ei], var_index[ej], n_free)
    data = np.empty(pat.nnz)
    damped = np.empty(pat.nnz)
    g = np.empty(n_var)
    for it in range(1, opt.max_iterations + 1):  # noqa: B007 - iteration count is reported
        _normal_equations(
            poses, ei, ej, graph.sqrt_info, w, r, var_index, pat.base, pat.stride, data, g
        )
        diag = np.maximum(data[pat.diagonal], 1e-9)
        improved = False
        while lam <= opt.max_lambda:
            damped[:] = data
            damped[pat.diagonal] += lam * diag
            a = sp.csc_matrix((damped, pat.indices, pat.indptr), shape=(n_var, n_var))
            try:
                step = spla.splu(a, **_LU_OPTIONS, permc_spec="NATURAL").solve(-g)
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
