"""Voxel downsampling and the voxel hash map of the 3D odometry, against brute force."""

from __future__ import annotations

import numpy as np
from hypothesis import given, settings
from hypothesis import strategies as st
from scipy.spatial import cKDTree

from surveyor.mapping3d.voxel_downsample import voxel_downsample, voxel_downsample_indices
from surveyor.mapping3d.voxel_hash_map import VoxelHashMap


@settings(max_examples=30, deadline=None)
@given(st.integers(0, 2**32 - 1), st.floats(0.05, 2.0), st.integers(1, 3000))
def test_downsample_keeps_the_first_point_of_each_voxel(seed: int, size: float, n: int) -> None:
    pts = np.random.default_rng(seed).uniform(-20, 20, (n, 3))
    idx = voxel_downsample_indices(pts, size)
    cells = np.floor(pts / size).astype(np.int64)
    _, first = np.unique(cells, axis=0, return_index=True)
    np.testing.assert_array_equal(idx, np.sort(first))


def test_downsample_of_nothing_is_nothing() -> None:
    assert voxel_downsample(np.zeros((0, 3)), 0.5).shape == (0, 3)


def test_voxels_keep_at_most_max_points_and_the_first_ones() -> None:
    m = VoxelHashMap(1.0, 5)
    # the 8 corners of a cube inside one voxel: all further apart than voxel / sqrt(5)
    pts = np.array([[x, y, z] for x in (0.05, 0.95) for y in (0.05, 0.95) for z in (0.05, 0.95)])
    m.add_points(pts)
    m.add_points(pts + [3.0, 0.0, 0.0])
    assert len(m) == 2
    got = m.points()
    assert len(got) == 10
    np.testing.assert_allclose(got[:5], pts[:5])


def test_a_point_near_one_of_its_voxel_adds_nothing() -> None:
    m = VoxelHashMap(1.0, 20)  # spacing 1 / sqrt(20) = 0.224 m
    m.add_points(np.array([[0.5, 0.5, 0.5]]))
    m.add_points(np.array([[0.6, 0.5, 0.5], [0.5, 0.5, 0.8]]))  # 0.1 m: refused; 0.3 m: kept
    np.testing.assert_allclose(m.points(), [[0.5, 0.5, 0.5], [0.5, 0.5, 0.8]])


def test_far_voxels_are_removed_and_the_rest_still_found() -> None:
    rng = np.random.default_rng(1)
    pts = rng.uniform(-50, 50, (20000, 3))
    m = VoxelHashMap(1.0, 20)
    m.add_points(pts)
    m.remove_far(np.zeros(3), 20.0)
    kept = m.points()
    assert len(kept) > 0 and len(m) < 20000
    first_of_voxel = m.slots[: len(m), 0]
    assert np.linalg.norm(first_of_voxel, axis=1).max() <= 20.0
    q = rng.uniform(-15, 15, (500, 3))
    got, dist = m.nearest(q, 1.0)
    d_ref, i_ref = cKDTree(kept).query(q, distance_upper_bound=1.0)
    np.testing.assert_allclose(dist, d_ref, atol=1e-12)
    hit = np.isfinite(d_ref)
    np.testing.assert_allclose(got[hit], kept[i_ref[hit]])


@settings(max_examples=20, deadline=None)
@given(st.integers(0, 2**32 - 1), st.floats(0.1, 1.5), st.floats(0.05, 1.0))
def test_nearest_matches_a_kd_tree_within_the_search_ball(
    seed: int, size: float, radius: float
) -> None:
    """Exact within min(radius, voxel size): the search covers every voxel the ball touches."""
    rng = np.random.default_rng(seed)
    pts = rng.uniform(-5, 5, (3000, 3))
    m = VoxelHashMap(size, 1000)  # no voxel fills up (points closer than the spacing are not kept)
    m.add_points(pts)
    q = rng.uniform(-6, 6, (300, 3))
    r = min(radius, size)
    _, dist = m.nearest(q, r)
    d_ref, _ = cKDTree(m.points()).query(q, distance_upper_bound=r)
    np.testing.assert_allclose(dist, d_ref, atol=1e-12)


def test_the_map_grows_past_its_first_allocation() -> None:
    m = VoxelHashMap(0.1, 2)
    pts = np.random.default_rng(2).uniform(-30, 30, (50000, 3))
    m.update(pts[:25000], np.zeros(3), 1e9)
    m.update(pts[25000:], np.zeros(3), 1e9)
    _, dist = m.nearest(pts[::97], 0.05)
    np.testing.assert_array_equal(dist, 0.0)
