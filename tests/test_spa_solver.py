"""Sparse pose adjustment: recovers ground truth, and agrees with a dense independent solve."""

from __future__ import annotations

import numpy as np
import pytest
import scipy.sparse as sp
import scipy.sparse.linalg as spla
from scipy.optimize import least_squares

from surveyor.core import se2
from surveyor.mapping.pose_graph.spa_solver import SolverOptions, SpaProblem, solve


def _loop_graph(n: int, seed: int, noise: float) -> tuple[np.ndarray, SpaProblem]:
    rng = np.random.default_rng(seed)
    th = np.linspace(0, 2 * np.pi, n, endpoint=False)
    gt = np.column_stack([10 * np.cos(th), 10 * np.sin(th), th + np.pi / 2])
    i = np.concatenate([np.arange(n - 1), rng.integers(0, n, 3 * n)])
    j = np.concatenate([np.arange(1, n), rng.integers(0, n, 3 * n)])
    keep = i != j
    i, j = i[keep], j[keep]
    z = se2.between(gt[i], gt[j]) + rng.normal(scale=[noise, noise, noise / 10], size=(len(i), 3))
    L = SpaProblem.diagonal_sqrt_info(np.full(len(i), 1 / noise), np.full(len(i), 10 / noise))
    init = gt.copy()
    init[1:] += rng.normal(scale=[0.5, 0.5, 0.05], size=(n - 1, 3))
    init[0] = gt[0]
    return gt, SpaProblem(init, i, j, z, L, np.zeros(len(i)))


def test_spa_recovers_ground_truth_on_a_noisy_loop() -> None:
    gt, g = _loop_graph(300, 0, 0.01)
    summary = solve(g)
    assert summary.final_cost < summary.initial_cost
    err = np.linalg.norm(g.poses[:, :2] - gt[:, :2], axis=1)
    assert err.max() < 0.05


def test_spa_matches_dense_least_squares() -> None:
    _, g = _loop_graph(30, 1, 0.05)
    init = g.poses.copy()

    def residual(x: np.ndarray) -> np.ndarray:
        p = np.vstack([init[:1], x.reshape(-1, 3)])
        e = se2.between(p[g.i], p[g.j]) - g.z
        e[:, 2] = se2.wrap_angle(e[:, 2])
        # Translation error of SPA is in i's frame: se2.between gives exactly that.
        return np.einsum("kmt,kt->km", g.sqrt_info, e).ravel()

    ref = least_squares(residual, init[1:].ravel(), xtol=1e-14, ftol=1e-14, gtol=1e-14)
    solve(g)
    want = ref.x.reshape(-1, 3)
    assert np.allclose(g.poses[1:, :2], want[:, :2], atol=1e-6)
    assert np.allclose(se2.wrap_angle(g.poses[1:, 2] - want[:, 2]), 0.0, atol=1e-6)


def test_huber_loss_rejects_a_false_loop_closure() -> None:
    gt, g = _loop_graph(100, 2, 0.01)
    # One wildly wrong closure: pose 10 claimed to be at pose 60's place.
    bad = np.array([[0.0, 0.0, 0.0]])
    g.i = np.append(g.i, 10)
    g.j = np.append(g.j, 60)
    g.z = np.vstack([g.z, bad])
    g.sqrt_info = np.vstack([g.sqrt_info, g.sqrt_info[:1]])
    g.huber = np.append(np.zeros(len(g.i) - 1), 1.0)
    solve(g)
    assert np.linalg.norm(g.poses[:, :2] - gt[:, :2], axis=1).max() < 0.1


def _reference_solve(g: SpaProblem, opt: SolverOptions) -> None:
    """The solver before the fixed-pattern assembly: COO triplets of JᵀWJ (numpy), a fresh
    CSC conversion and minimum-degree ordering each iteration. Same LM loop."""
    n = len(g.poses)
    var_index = np.full(n, -1, dtype=np.int64)
    var_index[1:] = np.arange(n - 1)
    n_var = 3 * (n - 1)
    poses = g.poses.copy()

    def residuals(p: np.ndarray) -> tuple[np.ndarray, np.ndarray, float]:
        e = se2.between(p[g.i], p[g.j]) - g.z
        e[:, 2] = se2.wrap_angle(e[:, 2])
        r = np.einsum("kmt,kt->km", g.sqrt_info, e)
        sq = (r**2).sum(axis=1)
        robust = (g.huber > 0) & (sq > g.huber**2)
        norm = np.sqrt(sq)
        w = np.where(robust, g.huber / np.where(robust, norm, 1.0), 1.0)
        cost = np.where(robust, 2 * g.huber * norm - g.huber**2, sq).sum()
        return r, w, float(cost)

    def normal_equations(p: np.ndarray, r: np.ndarray, w: np.ndarray):  # type: ignore[no-untyped-def]
        a, b = p[g.i], p[g.j]
        c, s = np.cos(a[:, 2]), np.sin(a[:, 2])
        dx, dy = b[:, 0] - a[:, 0], b[:, 1] - a[:, 1]
        zero, one = np.zeros_like(c), np.ones_like(c)
        ra = np.stack(
            [
                np.stack([-c, -s, -s * dx + c * dy], -1),
                np.stack([s, -c, -c * dx - s * dy], -1),
                np.stack([zero, zero, -one], -1),
            ],
            1,
        )
        rb = np.stack(
            [
                np.stack([c, s, zero], -1),
                np.stack([-s, c, zero], -1),
                np.stack([zero, zero, one], -1),
            ],
            1,
        )
        jac = [g.sqrt_info @ ra, g.sqrt_info @ rb]
        idx = [var_index[g.i], var_index[g.j]]
        rows, cols, vals = [], [], []
        grad = np.zeros(n_var)
        q = np.arange(3)
        for p1 in range(2):
            free = idx[p1] >= 0
            gp = w[:, None] * np.einsum("kmq,km->kq", jac[p1], r)
            np.add.at(grad, (3 * idx[p1][free, None] + q).ravel(), gp[free].ravel())
            for p2 in range(2):
                both = free & (idx[p2] >= 0)
                blk = w[both, None, None] * np.einsum("kma,kmb->kab", jac[p1][both], jac[p2][both])
                rows.append(np.broadcast_to(3 * idx[p1][both, None, None] + q[:, None], blk.shape))
                cols.append(np.broadcast_to(3 * idx[p2][both, None, None] + q, blk.shape))
                vals.append(blk)
        cat = [np.concatenate([x.ravel() for x in v]) for v in (vals, rows, cols)]
        return sp.csc_matrix((cat[0], (cat[1], cat[2])), shape=(n_var, n_var)), grad

    r, w, cost = residuals(poses)
    lam = opt.initial_lambda
    for _ in range(opt.max_iterations):
        h, grad = normal_equations(poses, r, w)
        diag = h.diagonal()
        improved = converged = False
        while lam <= opt.max_lambda:
            damped = h + sp.diags(lam * np.maximum(diag, 1e-9), format="csc")
            lu = spla.splu(
                damped,
                permc_spec="MMD_AT_PLUS_A",
                diag_pivot_thresh=0.0,
                options={"SymmetricMode": True},
            )
            step = lu.solve(-grad).reshape(-1, 3)
            cand = poses.copy()
            cand[1:] += step
            cand[1:, 2] = se2.wrap_angle(cand[1:, 2])
            r_c, w_c, cost_c = residuals(cand)
            if cost_c < cost:
                converged = (cost - cost_c) / cost < opt.function_tolerance
                poses, r, w, cost = cand, r_c, w_c, cost_c
                lam = max(lam / 10, 1e-12)
                improved = True
                break
            lam *= 10
        if not improved or converged:
            break
    g.poses[:] = poses


@pytest.mark.parametrize("iterations", [1, 4, 50])
def test_fixed_pattern_assembly_matches_the_coo_reference(iterations: int) -> None:
    rng = np.random.default_rng(7)
    _, g = _loop_graph(80, 3, 0.05)
    # Duplicate and reversed edges (both land in the same Hessian blocks) and robust edges.
    extra = rng.integers(0, len(g.i), 40)
    g.i, g.j = np.append(g.i, g.j[extra]), np.append(g.j, g.i[extra])
    g.z = np.vstack([g.z, se2.inverse(g.z[extra])])
    g.sqrt_info = np.vstack([g.sqrt_info, g.sqrt_info[extra]])
    g.huber = np.where(rng.random(len(g.i)) < 0.3, 2.0, 0.0)
    ref = SpaProblem(g.poses.copy(), g.i, g.j, g.z, g.sqrt_info, g.huber)
    opt = SolverOptions(max_iterations=iterations)
    summary = solve(g, opt)
    _reference_solve(ref, opt)
    assert summary.final_cost < summary.initial_cost
    assert np.abs(g.poses - ref.poses).max() < 1e-9


def test_poses_without_edges_and_fixed_poses() -> None:
    _, g = _loop_graph(40, 4, 0.02)
    # Two extra poses: one no edge touches (damping alone keeps the system regular), one fixed.
    g.poses = np.vstack([g.poses, [[50.0, 0.0, 0.0], [60.0, 0.0, 0.0]]])
    g.i, g.j = np.append(g.i, 41), np.append(g.j, 3)
    g.z = np.vstack([g.z, [[0.0, 0.0, 0.0]]])
    g.sqrt_info = np.vstack([g.sqrt_info, g.sqrt_info[:1]])
    g.huber = np.zeros(len(g.i))
    g.fixed = np.zeros(len(g.poses), dtype=bool)
    g.fixed[[0, 41]] = True
    summary = solve(g, SolverOptions())
    assert summary.final_cost < summary.initial_cost
    assert np.array_equal(g.poses[40:], [[50.0, 0.0, 0.0], [60.0, 0.0, 0.0]])
