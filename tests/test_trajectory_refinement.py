"""The final trajectory refinement and the batch matcher it runs on."""

from __future__ import annotations

import numpy as np
import pytest

from surveyor.core import se2
from surveyor.mapping.probability_grid import ProbabilityGrid
from surveyor.mapping.range_insertion import RangeDataInserter, RangeDataInserterOptions
from surveyor.mapping.scan_matching.batch_matching import match_batch
from surveyor.mapping.scan_matching.least_squares import (
    LeastSquaresMatcher,
    LeastSquaresOptions,
    interpolate,
)
from surveyor.mapping.trajectory_refinement import RefinementOptions, refine_trajectory
from surveyor.sensors.scan_points import RangeData
from tests.room_scans import build_grid, room_segments, scan_points, survey_poses

OPTIONS = LeastSquaresOptions(
    occupied_space_weight=20.0, translation_weight=1.0, rotation_weight=1.0
)


def _room_grid(segments: np.ndarray) -> ProbabilityGrid:
    grid = ProbabilityGrid.centered(0.05, np.array([4.0, 3.0]))
    inserter = RangeDataInserter(RangeDataInserterOptions(insert_free_space=False))
    build_grid(grid, inserter, segments, survey_poses(20, seed=3))
    return grid


def _occupied_curvature(grid: ProbabilityGrid, pts: np.ndarray, pose: np.ndarray) -> np.ndarray:
    """Hessian of ½Σ(w/√N·(1 − M(T·p)))² by finite differences (steps 1 cm, 0.2°), PSD."""
    w = OPTIONS.occupied_space_weight / np.sqrt(len(pts))

    def cost(p: np.ndarray) -> float:
        m, _ = interpolate(grid, se2.transform_points(p, pts))
        return 0.5 * float((w * (1.0 - m)) ** 2 @ np.ones(len(m)))

    e = np.diag([0.01, 0.01, 0.0035])
    h = np.zeros((3, 3))
    c0 = cost(pose)
    for a in range(3):
        h[a, a] = (cost(pose + e[a]) - 2 * c0 + cost(pose - e[a])) / e[a, a] ** 2
    for a in range(3):
        for b in range(a + 1, 3):
            h[a, b] = h[b, a] = (
                cost(pose + e[a] + e[b]) - cost(pose + e[a]) - cost(pose + e[b]) + c0
            ) / (e[a, a] * e[b, b])
    ev, vec = np.linalg.eigh(h)
    return (vec * np.maximum(ev, 0.0)) @ vec.T


def test_batch_match_equals_one_by_one_and_returns_the_information() -> None:
    seg = room_segments()
    grid = _room_grid(seg)
    rng = np.random.default_rng(1)
    truth = survey_poses(12, seed=7)
    scans = [scan_points(p, seg, n=180) for p in truth]
    start = truth + np.column_stack(
        [rng.normal(0, 0.03, (12, 2)), rng.normal(0, np.radians(1.0), 12)]
    )
    counts = np.array([len(s) for s in scans])
    offsets = np.concatenate([[0], np.cumsum(counts)])
    batch = match_batch(grid, np.vstack(scans), offsets, start, OPTIONS)
    single = LeastSquaresMatcher(OPTIONS)
    for k in range(12):
        one = single.match(grid, scans[k], start[k])
        np.testing.assert_allclose(batch.poses[k], one.pose, atol=1e-9)
        np.testing.assert_allclose(
            batch.information[k],
            _occupied_curvature(grid, scans[k], batch.poses[k]),
            rtol=0.02,
            atol=0.02 * np.abs(batch.information[k]).max(),
        )
    # And the matches do their job: back near the truth.
    err = se2.between(truth, batch.poses)
    assert np.hypot(err[:, 0], err[:, 1]).max() < 0.02


def test_information_is_weak_along_a_corridor() -> None:
    walls = np.array([(-20.0, -1.0, 20.0, -1.0), (-20.0, 1.0, 20.0, 1.0)]) + 0.025
    grid = ProbabilityGrid.centered(0.05, np.zeros(2))
    inserter = RangeDataInserter(RangeDataInserterOptions(insert_free_space=False))
    poses = np.column_stack([np.linspace(-3, 3, 13), np.zeros(13), np.zeros(13)])
    build_grid(grid, inserter, walls, poses)
    pts = scan_points(np.zeros(3), walls, n=180)
    pts = pts[np.hypot(pts[:, 0], pts[:, 1]) < 8.0]  # the corridor's ends stay out of view
    info = match_batch(grid, pts, np.array([0, len(pts)]), np.zeros((1, 3)), OPTIONS).information[0]
    assert info[0, 0] < 0.1 * info[1, 1]


def test_batch_match_leaves_scans_without_points_where_they_are() -> None:
    grid = _room_grid(room_segments())
    start = np.array([[3.0, 3.0, 0.2], [3.5, 2.8, -1.0]])
    out = match_batch(grid, np.zeros((0, 2)), np.array([0, 0, 0]), start, OPTIONS)
    np.testing.assert_array_equal(out.poses, start)
    np.testing.assert_array_equal(out.information, 0.0)
    with pytest.raises(ValueError):
        match_batch(grid, np.zeros((0, 2)), np.array([0, 0]), start, OPTIONS)


def _two_passes(offset: np.ndarray) -> tuple[np.ndarray, np.ndarray, list[np.ndarray]]:
    """The same loop round the room twice; the second pass's estimate is off by ``offset``."""
    seg = room_segments()
    t = np.linspace(0, 2 * np.pi, 60, endpoint=False)
    lap = np.column_stack([4.0 + 1.4 * np.cos(t), 3.0 + 1.0 * np.sin(t), t + np.pi / 2])
    truth = np.vstack([lap, lap])
    scans = [scan_points(p, seg, n=180) for p in truth]
    est = truth.copy()
    est[60:] = se2.compose(offset, truth[60:])  # a rigid error of the whole second pass
    return truth, est, scans


def _pass_offset(poses: np.ndarray) -> float:
    """How far the second pass sits from the first (mean over matching poses, metres)."""
    d = se2.between(poses[:60], poses[60:])
    return float(np.hypot(d[:, 0], d[:, 1]).mean())


def test_refinement_brings_two_passes_together() -> None:
    truth, est, scans = _two_passes(np.array([0.04, -0.03, 0.0]))
    rows = np.arange(len(est))
    nodes = [RangeData(0.0, np.zeros(2), s, np.zeros((0, 2))) for s in scans]
    before = _pass_offset(est)
    out = refine_trajectory(est, scans, rows, nodes, RefinementOptions())
    after = _pass_offset(out.poses)
    assert before > 0.045
    assert after < 0.3 * before
    # The lap's own shape is kept: consecutive motions barely change.
    chain_before = se2.between(est[:-1], est[1:])
    chain_after = se2.between(out.poses[:-1], out.poses[1:])
    inner = np.r_[0:59, 60:119]  # not the jump between the passes
    change = chain_after[inner] - chain_before[inner]
    moved = np.hypot(change[:, 0], change[:, 1])
    assert np.median(moved) < 0.001
    assert moved.max() < 0.01
    assert len(out.shift_per_iteration) == RefinementOptions().iterations
    assert out.mean_correction > 0.01


def test_refinement_leaves_a_consistent_trajectory_alone() -> None:
    truth, _, scans = _two_passes(np.zeros(3))
    nodes = [RangeData(0.0, np.zeros(2), s, np.zeros((0, 2))) for s in scans]
    out = refine_trajectory(truth, scans, np.arange(len(truth)), nodes, RefinementOptions())
    err = se2.between(truth, out.poses)
    assert np.hypot(err[:, 0], err[:, 1]).max() < 0.01
    assert np.abs(err[:, 2]).max() < np.radians(0.3)


def test_refinement_without_returns_keeps_the_trajectory() -> None:
    n = 20
    poses = np.column_stack([np.linspace(0, 2, n), np.zeros(n), np.linspace(0, 0.5, n)])
    for pts in (np.zeros((0, 2)), np.array([[1.0, 0.0], [1.0, 0.1]])):  # none, or too few
        scans = [pts] * n
        nodes = [RangeData(0.0, np.zeros(2), pts, np.zeros((0, 2)))] * n
        out = refine_trajectory(poses, scans, np.arange(n), nodes, RefinementOptions())
        np.testing.assert_allclose(out.poses, poses, atol=1e-9)
    out = refine_trajectory(poses[:1], scans[:1], np.arange(1), nodes[:1], RefinementOptions())
    np.testing.assert_array_equal(out.poses, poses[:1])
    assert out.mean_correction == 0.0
