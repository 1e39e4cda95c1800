"""Hector SLAM (the comparison baseline): its multi-resolution log-odds grid, the scan insertion
rule and thresholds, and tracking a drive through a synthetic room."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from surveyor.core import se2
from surveyor.mapping.hector_grid import GridPyramid, LogOddsGrid, log_odds
from surveyor.mapping.hector_slam import HectorOptions, HectorSlam, moved_enough
from tests.room_scans import room_segments, scan_points

SEGMENTS = room_segments(0.01)  # walls off the grid points: no lucky alignment


def drive(n: int = 150) -> np.ndarray:
    """A 3.5 m S-shaped drive through the room, 2.3 cm and up to 2° per scan."""
    t = np.linspace(0.0, 1.0, n)
    return np.stack(
        [2.0 + 3.5 * t, 3.0 + 0.6 * np.sin(2 * np.pi * t), 0.8 * np.sin(2 * np.pi * t)], axis=1
    )


def run(truth: np.ndarray, options: HectorOptions | None = None, odometry=None) -> HectorSlam:
    slam = HectorSlam(options, initial_pose=truth[0])
    for k, p in enumerate(truth):
        odom = None if odometry is None else odometry[k]
        slam.add_scan(scan_points(p, SEGMENTS), np.zeros(2), odom)
    return slam


@pytest.fixture(scope="module")
def tracked() -> tuple[np.ndarray, np.ndarray, HectorSlam]:
    truth = drive()
    slam = run(truth)
    return truth, np.array(slam.poses), slam


def test_tracks_a_short_drive_within_a_few_cm(tracked) -> None:
    truth, est, _ = tracked
    err = np.hypot(*(est[:, :2] - truth[:, :2]).T)
    yaw = np.degrees(np.abs(se2.wrap_angle(est[:, 2] - truth[:, 2])))
    assert err.max() < 0.05 and err.mean() < 0.03, (err.max(), err.mean())
    assert yaw.max() < 1.0, yaw.max()


def test_map_shows_the_room(tracked) -> None:
    """The finest level: occupied cells on the walls, free cells in the middle."""
    _, _, slam = tracked
    level = slam.grid.levels[0]
    p = level.value_and_gradient(np.array([[3.5, 0.01], [8.01, 3.0], [3.5, 3.0]]))[:, 0]
    assert p[0] > 0.8 and p[1] > 0.8 and p[2] < 0.2, p
    grid = level.to_probability_grid()
    assert grid.probability(np.array([[3.5, 0.01]]))[0] > 0.8


def test_odometry_guess_is_off_by_default_and_used_when_asked() -> None:
    """A fast drive (0.3 m and 0.15 rad per scan): with the odometry's motion as the first
    guess it is tracked; odometry is ignored unless asked."""
    truth = drive(12)
    assert not HectorOptions().use_odometry_guess
    with_guess = np.array(run(truth, HectorOptions(use_odometry_guess=True), truth).poses)
    assert np.hypot(*(with_guess[:, :2] - truth[:, :2]).T).max() < 0.05
    a = np.array(run(truth, odometry=truth + 1.0).poses)
    b = np.array(run(truth).poses)
    np.testing.assert_array_equal(a, b)


# --- the multi-resolution grid --------------------------------------------------------------


def random_grid(seed: int, resolution: float) -> LogOddsGrid:
    rng = np.random.default_rng(seed)
    g = LogOddsGrid(resolution, np.array([-1.0, 2.0]), (12, 15))
    g.values[:] = rng.uniform(-4.0, 4.0, g.shape).astype(np.float32)
    return g


@settings(max_examples=60, deadline=None)
@given(
    seed=st.integers(0, 1000),
    level=st.integers(0, 2),
    u=st.floats(0.0, 13.0),
    v=st.floats(0.0, 10.0),
)
def test_interpolation_gradient_matches_finite_differences(seed, level, u, v) -> None:
    """M is bilinear between grid points; its gradient is M's derivative (per metre) away from
    the cell lines, where the bilinear patch is smooth."""
    res = 0.05 * 2**level
    g = random_grid(seed, res)
    frac = np.array([u % 1.0, v % 1.0])
    if np.any(np.minimum(frac, 1.0 - frac) < 1e-3):
        return
    x = g.origin + res * np.array([u, v])
    h = 1e-6 * res
    pts = np.array([x, x + [h, 0], x - [h, 0], x + [0, h], x - [0, h]])
    m = g.value_and_gradient(pts)
    fd = np.array([(m[1, 0] - m[2, 0]) / (2 * h), (m[3, 0] - m[4, 0]) / (2 * h)])
    np.testing.assert_allclose(m[0, 1:], fd, rtol=1e-4, atol=1e-5)
    # Bilinear of the four probabilities around the point.
    i, j = int(u), int(v)
    p = g.probabilities().astype(np.float64)
    fx, fy = u - i, v - j
    want = (1 - fy) * ((1 - fx) * p[j, i] + fx * p[j, i + 1]) + fy * (
        (1 - fx) * p[j + 1, i] + fx * p[j + 1, i + 1]
    )
    assert m[0, 0] == pytest.approx(want, abs=1e-6)


@settings(max_examples=30, deadline=None)
@given(seed=st.integers(0, 1000), i=st.integers(0, 13), j=st.integers(0, 10))
def test_interpolation_is_the_cell_value_at_grid_points(seed, i, j) -> None:
    g = random_grid(seed, 0.1)
    x = g.origin + 0.1 * np.array([i, j], dtype=float)
    m = g.value_and_gradient(x[None])[0, 0]
    assert m == pytest.approx(1.0 / (1.0 + math.exp(-float(g.values[j, i]))), abs=1e-6)


def test_outside_the_grid_is_zero_as_in_hector() -> None:
    g = random_grid(0, 0.05)
    out = g.value_and_gradient(np.array([[-5.0, 0.0], [100.0, 100.0]]))
    np.testing.assert_array_equal(out, 0.0)


def test_pyramid_levels_double_the_cell_size() -> None:
    pyr = GridPyramid(0.05, 3, np.zeros(2), 4.0)
    assert [g.resolution for g in pyr.levels] == [0.05, 0.1, 0.2]


# --- insertion: the rule and the thresholds ---------------------------------------------------


def test_a_beam_frees_the_cells_it_crosses_and_occupies_its_end() -> None:
    g = LogOddsGrid(0.1, np.zeros(2), (10, 20))
    free, occ = log_odds(0.4), log_odds(0.9)
    g.insert(np.array([[1.0, 0.5]]), np.array([0.2, 0.5]), free, occ)
    row = g.values[5]
    np.testing.assert_allclose(row[2:10], free, rtol=1e-6)
    assert row[10] == pytest.approx(occ)
    assert row[11] == 0.0 and row[1] == 0.0
    assert (g.marks > 0).sum() == 9


def test_occupied_overrules_free_within_a_scan_and_cells_change_once() -> None:
    """Two beams of one scan: the first ends at x = 1.0, the second crosses that cell; the cell
    stays one occupied update, and the cells both beams cross get one free update."""
    g = LogOddsGrid(0.1, np.zeros(2), (10, 30))
    free, occ = log_odds(0.4), log_odds(0.9)
    g.insert(np.array([[1.0, 0.5], [2.0, 0.5]]), np.array([0.2, 0.5]), free, occ)
    row = g.values[5]
    assert row[10] == pytest.approx(occ)
    np.testing.assert_allclose(row[2:10], free, rtol=1e-6)
    np.testing.assert_allclose(row[11:20], free, rtol=1e-6)
    assert row[20] == pytest.approx(occ)
    g.insert(np.array([[1.0, 0.5]]), np.array([0.2, 0.5]), free, occ)  # a second scan adds
    assert g.values[5, 10] == pytest.approx(2 * occ)


def test_grid_grows_to_hold_far_returns() -> None:
    g = LogOddsGrid(0.1, np.zeros(2), (10, 10))
    g.insert(np.array([[5.0, -3.0]]), np.array([0.5, 0.5]), log_odds(0.4), log_odds(0.9))
    p = g.value_and_gradient(np.array([[5.0, -3.0]]))[0, 0]
    assert p > 0.8


def test_moved_enough() -> None:
    last = np.array([1.0, 2.0, 0.0])
    assert moved_enough(None, last, 0.4, 0.9)
    assert not moved_enough(last, last + [0.3, 0.2, 0.0], 0.4, 0.9)
    assert moved_enough(last, last + [0.3, 0.3, 0.0], 0.4, 0.9)
    assert not moved_enough(last, last + [0, 0, 0.85], 0.4, 0.9)
    assert moved_enough(last, np.array([1.0, 2.0, -0.95]), 0.4, 0.9)
    assert not moved_enough(np.array([0, 0, 3.1]), np.array([0, 0, -3.1]), 0.4, 0.9)


def test_scans_are_inserted_only_after_the_thresholds() -> None:
    """0.09 m per scan: inserted at 0, 5, 10 (0.45 m > 0.4 m each time); turning 0.2 rad per scan in
    place: every fifth scan (> 0.9 rad). Between insertions the map does not change."""
    straight = np.array([[2.0 + 0.09 * k, 3.0, 0.0] for k in range(12)])
    slam = run(straight)
    assert np.flatnonzero(slam.inserted).tolist() == [0, 5, 10]
    turning = np.array([[4.0, 3.0, 0.2 * k] for k in range(12)])
    slam = HectorSlam(initial_pose=turning[0])
    before = None
    for k, p in enumerate(turning):
        slam.add_scan(scan_points(p, SEGMENTS), np.zeros(2))
        now = slam.grid.levels[0].values.copy()
        if before is not None and not slam.inserted[-1]:
            np.testing.assert_array_equal(now, before)
        before = now
        assert slam.inserted[-1] == (k % 5 == 0), k
