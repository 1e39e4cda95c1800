"""Scan matchers on a synthetic room: least squares, real-time correlative, branch and bound."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from surveyor.core import se2
from surveyor.mapping.probability_grid import (
    MAX_PROBABILITY,
    MIN_PROBABILITY,
    VALUE_TO_PROBABILITY,
    ProbabilityGrid,
)
from surveyor.mapping.range_insertion import RangeDataInserter
from surveyor.mapping.scan_matching import (
    BranchAndBoundMatcher,
    BranchAndBoundOptions,
    LeastSquaresMatcher,
    LeastSquaresOptions,
    RealTimeCorrelativeMatcher,
)
from surveyor.mapping.scan_matching.discrete_scans import (
    angular_step,
    discretise_scans,
    make_search_window,
)
from surveyor.mapping.scan_matching.least_squares import interpolate
from surveyor.mapping.scan_matching.precomputation_grids import PrecomputationGrids, quantise
from tests.room_scans import build_grid, room_segments, scan_points, survey_poses

RES = 0.05
# Poses matched in the tests: inside the surveyed area, not among the survey poses.
TRUTHS = [np.array([3.7, 2.6, 0.3]), np.array([3.1, 3.3, -2.0]), np.array([4.2, 3.1, 1.4])]
# Prior weights low enough not to bias the pure alignment tests.
LOOSE = LeastSquaresOptions(translation_weight=1e-3, rotation_weight=1e-3)


def _room(shift: float) -> tuple[ProbabilityGrid, np.ndarray]:
    segs = room_segments(shift)
    g = ProbabilityGrid.centered(RES, np.array([4.0, 3.0]), 40)
    build_grid(g, RangeDataInserter(), segs, survey_poses(20))
    return g, segs


@pytest.fixture(scope="module")
def room():
    return _room(0.025)


def _errors(a: np.ndarray, b: np.ndarray) -> tuple[float, float]:
    e = se2.between(a, b)
    return math.hypot(e[0], e[1]), abs(math.degrees(e[2]))


# --- smoothed grid --------------------------------------------------------------------------


def test_bicubic_interpolates_cell_centres(room):
    g, _ = room
    idx = np.array([[20, 20], [30, 15], [60, 40], [100, 70]])
    m, _ = interpolate(g, g.cell_centers(idx))
    assert m == pytest.approx(VALUE_TO_PROBABILITY[g.values[idx[:, 1], idx[:, 0]]], abs=1e-6)


@settings(max_examples=50, deadline=None)
@given(st.floats(0.2, 7.8), st.floats(0.2, 5.8))
def test_bicubic_gradient_matches_finite_differences(x, y):
    g, _ = _ROOM_FOR_HYPOTHESIS
    h = 1e-6
    p = np.array([[x, y], [x + h, y], [x - h, y], [x, y + h], [x, y - h]])
    m, grad = interpolate(g, p)
    fd = np.array([(m[1] - m[2]) / (2 * h), (m[3] - m[4]) / (2 * h)])
    assert grad[0] == pytest.approx(fd, abs=1e-4, rel=1e-4)


_ROOM_FOR_HYPOTHESIS = _room(0.025)


# --- least squares --------------------------------------------------------------------------


@pytest.mark.parametrize("truth", TRUTHS)
@pytest.mark.parametrize("offset", [(0.1, 0.0, 3.0), (-0.06, 0.08, -3.0), (0.0, -0.1, 2.0)])
def test_least_squares_recovers_known_offset(room, truth, offset):
    g, segs = room
    pts = scan_points(truth, segs)
    start = se2.compose(truth, [offset[0], offset[1], math.radians(offset[2])])
    res = LeastSquaresMatcher(LOOSE).match(g, pts, start)
    dt, dth = _errors(truth, res.pose)
    assert dt < 0.01 and dth < 0.2, (dt, dth)
    assert res.cost < res.initial_cost
    assert res.converged


def test_least_squares_off_lattice_walls_within_half_a_cell():
    # Walls anywhere in their cells: the grid itself is only known to half a cell.
    g, segs = _room(0.013)
    for truth in TRUTHS:
        pts = scan_points(truth, segs)
        start = se2.compose(truth, [0.08, -0.05, math.radians(2.0)])
        dt, dth = _errors(truth, LeastSquaresMatcher(LOOSE).match(g, pts, start).pose)
        assert dt < 0.5 * RES and dth < 0.3


def test_least_squares_priors_pull_toward_the_prior(room):
    g, segs = room
    truth = TRUTHS[0]
    pts = scan_points(truth, segs)
    start = se2.compose(truth, [0.05, 0.03, math.radians(1.0)])
    # Cartographer's weights with the prior on the truth: converges onto it.
    res = LeastSquaresMatcher().match(g, pts, start, prior_pose=truth)
    dt, dth = _errors(truth, res.pose)
    assert dt < 0.005 and dth < 0.1
    # Overwhelming priors: the result stays at the prior, not at the scan's best fit.
    stiff = LeastSquaresOptions(translation_weight=1e5, rotation_weight=1e5)
    res = LeastSquaresMatcher(stiff).match(g, pts, start)
    dt, dth = _errors(start, res.pose)
    assert dt < 1e-4 and dth < 1e-3
    # A prior given with its angle a full turn away is the same prior.
    wrapped = start + np.array([0.0, 0.0, 2 * math.pi])
    res2 = LeastSquaresMatcher(stiff).match(g, pts, start, prior_pose=wrapped)
    assert _errors(res.pose, res2.pose)[0] < 1e-9


# --- real-time correlative ------------------------------------------------------------------


@pytest.mark.parametrize("truth", TRUTHS)
def test_real_time_correlative_finds_offset(room, truth):
    g, segs = room
    pts = scan_points(truth, segs)
    start = se2.compose(truth, [0.08, -0.06, math.radians(10.0)])
    res = RealTimeCorrelativeMatcher().match(g, pts, start)
    e = res.pose - truth
    # Translations are whole cells from the start: the nearest lattice point is <= 2.5 cm away.
    assert abs(e[0]) <= 0.03 and abs(e[1]) <= 0.03
    assert abs(math.degrees(se2.wrap_angle(e[2]))) < 0.5
    assert res.score > 0.7
    # Refinement reaches the exact pose.
    fine = LeastSquaresMatcher(LOOSE).match(g, pts, res.pose).pose
    dt, dth = _errors(truth, fine)
    assert dt < 0.01 and dth < 0.2


@pytest.mark.parametrize("truth", TRUTHS)
def test_real_time_correlative_reports_the_best_match_at_the_start_heading(room, truth):
    g, segs = room
    pts = scan_points(truth, segs)
    # Started 6° off: the best heading is near the truth, the unturned one keeps the 6°.
    start = se2.compose(truth, [0.04, 0.0, math.radians(6.0)])
    res = RealTimeCorrelativeMatcher().match(g, pts, start)
    assert res.unturned_pose is not None
    assert abs(se2.wrap_angle(res.unturned_pose[2] - start[2])) < 1e-3
    assert res.score > res.unturned_score + 0.05  # the scan asks for the turn, clearly
    assert abs(res.raw_turn + math.radians(6.0)) < math.radians(1.0)  # back to the truth
    # Started at the true heading: the unturned candidate is the best one, or nearly.
    res = RealTimeCorrelativeMatcher().match(g, pts, se2.compose(truth, [0.04, 0.0, 0.0]))
    assert res.unturned_pose is not None and res.score - res.unturned_score < 0.02


# --- branch and bound -----------------------------------------------------------------------


@pytest.fixture(scope="module")
def room_matcher(room):
    g, _ = room
    return BranchAndBoundMatcher(g)


@pytest.mark.parametrize("truth", TRUTHS)
def test_branch_and_bound_local_window(room, room_matcher, truth):
    g, segs = room
    pts = scan_points(truth, segs)
    start = se2.compose(truth, [1.6, -1.2, math.radians(25.0)])
    res = room_matcher.match(pts, start)
    assert res is not None and res.score > 0.6
    dt, dth = _errors(truth, res.pose)
    step = math.degrees(angular_step(RES, float(np.hypot(*pts.T).max())))
    assert dt < 1.5 * RES and dth < 2.5 * step
    dt, dth = _errors(truth, LeastSquaresMatcher(LOOSE).match(g, pts, res.pose).pose)
    assert dt < 0.01 and dth < 0.2


@pytest.mark.parametrize("truth", TRUTHS)
def test_branch_and_bound_global_search(room, room_matcher, truth):
    g, segs = room
    pts = scan_points(truth, segs)
    # The offset lattice starts at the grid centre, up to half a cell from the true pose; on
    # this synthetic map with one-cell-thin walls that alone can cost a third of the score.
    res = room_matcher.match_full_submap(pts, min_score=0.5)
    assert res is not None
    assert _errors(truth, res.pose)[0] < 1.5 * RES
    dt, dth = _errors(truth, LeastSquaresMatcher(LOOSE).match(g, pts, res.pose).pose)
    assert dt < 0.01 and dth < 0.2


def test_branch_and_bound_respects_min_score(room, room_matcher):
    g, segs = room
    pts = scan_points(TRUTHS[0], segs)
    assert room_matcher.match(pts, TRUTHS[0], min_score=0.99) is None
    # Far from anything it could match in its window: nothing above the default score.
    assert room_matcher.match(pts, TRUTHS[0] + np.array([30.0, 30.0, 0.0])) is None


def _brute_force_best(grid, pts, p0, lin, ang, quantile):
    """Exhaustive best score over the same discretised window, straight from the grid."""
    q = quantise(grid).astype(np.int64)
    ny, nx = q.shape
    w = make_search_window(pts, grid.resolution, lin, ang, quantile)
    scans = discretise_scans(pts, p0, w.angles, grid.origin, grid.resolution)
    n = int(w.bounds[0, 1])
    best = -1
    for a in range(len(w.angles)):
        for dx in range(-n, n + 1):
            cx = scans[a, :, 0] + dx
            for dy in range(-n, n + 1):
                cy = scans[a, :, 1] + dy
                ok = (cx >= 0) & (cx < nx) & (cy >= 0) & (cy < ny)
                best = max(best, int(q[cy[ok], cx[ok]].sum()))
    return MIN_PROBABILITY + (MAX_PROBABILITY - MIN_PROBABILITY) * best / (255.0 * len(pts))


@settings(max_examples=60, deadline=None)
@given(
    seed=st.integers(0, 2**31),
    depth=st.integers(1, 5),
    lag=st.sampled_from([None, 0, 1, 2]),
    lin=st.floats(0.0, 0.6),
    ang=st.floats(0.0, 0.7),
    min_score=st.sampled_from([0.0, 0.3]),
    dfs=st.booleans(),
    quantile=st.sampled_from([1.0, 0.5]),
)
def test_branch_and_bound_equals_brute_force(seed, depth, lag, lin, ang, min_score, dfs, quantile):
    rng = np.random.default_rng(seed)
    ny, nx = rng.integers(8, 30, 2)
    values = rng.integers(1, 32768, (ny, nx)).astype(np.uint16)
    values[rng.random((ny, nx)) < 0.3] = 0  # unknown cells
    values[rng.random((ny, nx)) < 0.5] = 1  # mostly free, so scores vary
    grid = ProbabilityGrid(RES, rng.uniform(-1, 1, 2), values=values)
    n_pts = int(rng.integers(1, 25))
    pts = rng.uniform(-0.6, 0.6, (n_pts, 2))
    center = grid.origin + 0.5 * RES * np.array([nx, ny])
    p0 = np.array([*(center + rng.uniform(-0.3, 0.3, 2)), rng.uniform(-math.pi, math.pi)])
    opts = BranchAndBoundOptions(
        linear_search_window=lin,
        angular_search_window=ang,
        branch_and_bound_depth=depth,
        angle_block_lag=lag,
        angular_step_range_quantile=quantile,
    )
    matcher = BranchAndBoundMatcher(grid, opts)
    if dfs:
        matcher.max_heap = 0  # forces the depth-first fallback almost at once
    res = matcher.match(pts, p0, min_score=min_score)
    best = _brute_force_best(grid, pts, p0, lin, ang, quantile)
    # A scan entirely off the grid is no candidate (shrink_to_grid): a zero best may be None.
    if best <= max(min_score, MIN_PROBABILITY) + 1e-12:
        assert res is None or res.score == pytest.approx(best, abs=1e-9)
        return
    assert res is not None
    assert res.score == pytest.approx(best, abs=1e-9)
    # The reported pose really scores that much.
    cells = grid.cell_index(se2.transform_points(res.pose, pts) + 1e-9)
    q = quantise(grid).astype(np.int64)
    ok = (cells[:, 0] >= 0) & (cells[:, 0] < nx) & (cells[:, 1] >= 0) & (cells[:, 1] < ny)
    at_pose = q[cells[ok, 1], cells[ok, 0]].sum()
    assert abs(MIN_PROBABILITY + 0.8 * at_pose / (255.0 * n_pts) - res.score) < 0.8 / n_pts


@settings(max_examples=40, deadline=None)
@given(seed=st.integers(0, 2**31), levels=st.integers(1, 5))
def test_precomputation_grids_equal_naive_max_filter(seed, levels):
    rng = np.random.default_rng(seed)
    ny, nx = rng.integers(1, 20, 2)
    values = rng.integers(0, 32768, (ny, nx)).astype(np.uint16)
    grid = ProbabilityGrid(RES, np.zeros(2), values=values)
    pre = PrecomputationGrids(grid, levels)
    q = quantise(grid)
    pad = pre.pad
    padded = np.zeros((ny + 2 * pad + 32, nx + 2 * pad + 32), dtype=np.uint8)
    padded[pad : pad + ny, pad : pad + nx] = q
    assert pre.levels.shape == (levels, ny + pad, nx + pad)
    for h in range(levels):
        w = 1 << h
        naive = np.zeros((ny + pad, nx + pad), dtype=np.uint8)
        for j in range(ny + pad):
            for i in range(nx + pad):
                naive[j, i] = padded[j : j + w, i : i + w].max()
        assert np.array_equal(pre.levels[h], naive), h


@given(st.floats(0.01, 0.2), st.floats(0.5, 80.0))
def test_angular_step_moves_the_farthest_point_at_most_one_cell(res, r):
    step = angular_step(res, r)
    assert 2 * r * math.sin(step / 2) <= res * (1 + 1e-9)
    assert 2 * r * math.sin(step / 2) > 0.99 * res
