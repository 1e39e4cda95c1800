"""Sparse pose adjustment: recovers ground truth, and agrees with a dense independent solve."""

from __future__ import annotations

import numpy as np
from scipy.optimize import least_squares

from surveyor.core import se2
from surveyor.mapping.pose_graph.spa_solver import PoseGraph2D, solve


def _loop_graph(n: int, seed: int, noise: float) -> tuple[np.ndarray, PoseGraph2D]:
    rng = np.random.default_rng(seed)
    th = np.linspace(0, 2 * np.pi, n, endpoint=False)
    gt = np.column_stack([10 * np.cos(th), 10 * np.sin(th), th + np.pi / 2])
    i = np.concatenate([np.arange(n - 1), rng.integers(0, n, 3 * n)])
    j = np.concatenate([np.arange(1, n), rng.integers(0, n, 3 * n)])
    keep = i != j
    i, j = i[keep], j[keep]
    z = se2.between(gt[i], gt[j]) + rng.normal(scale=[noise, noise, noise / 10], size=(len(i), 3))
    L = PoseGraph2D.diagonal_sqrt_info(np.full(len(i), 1 / noise), np.full(len(i), 10 / noise))
    init = gt.copy()
    init[1:] += rng.normal(scale=[0.5, 0.5, 0.05], size=(n - 1, 3))
    init[0] = gt[0]
    return gt, PoseGraph2D(init, i, j, z, L, np.zeros(len(i)))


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
