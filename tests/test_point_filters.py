from __future__ import annotations

import numpy as np
from hypothesis import given, settings
from hypothesis import strategies as st
from hypothesis.extra.numpy import arrays

from surveyor.sensors.point_filters import (
    AdaptiveVoxelFilterOptions,
    adaptive_voxel_filter,
    box_filter,
    ellipse_filter,
    range_filter,
    voxel_filter,
)

pts2 = arrays(np.float64, st.tuples(st.integers(0, 300), st.just(2)), elements=st.floats(-20, 20))


@settings(max_examples=60)
@given(pts2, st.floats(0.05, 2.0))
def test_voxel_filter_keeps_one_point_per_occupied_voxel(points: np.ndarray, size: float) -> None:
    out = voxel_filter(points, size)
    cells_in = {tuple(c) for c in np.floor(points / size).astype(int)}
    cells_out = [tuple(c) for c in np.floor(out / size).astype(int)]
    assert len(cells_out) == len(set(cells_out)) == len(cells_in)
    # Survivors are input points, in input order.
    idx = [int(np.flatnonzero((points == p).all(axis=1))[0]) for p in out]
    assert idx == sorted(idx)


def test_adaptive_voxel_filter_reaches_min_points() -> None:
    rng = np.random.default_rng(0)
    pts = rng.uniform(-10, 10, size=(5000, 2))
    opt = AdaptiveVoxelFilterOptions(max_length=2.0, min_num_points=300, max_range=50)
    out = adaptive_voxel_filter(pts, opt)
    assert len(out) >= 300
    assert len(out) < 1000  # but not much finer than needed
    small = pts[:100]
    assert len(adaptive_voxel_filter(small, opt)) == 100


def test_range_box_and_ellipse_filters() -> None:
    p = np.array([[0.1, 0.0], [1.0, 0.0], [5.0, 5.0], [0.3, 0.1]])
    assert range_filter(p, 0.2, 3.0).tolist() == [False, True, False, True]
    assert box_filter(p, np.array([0, -1]), np.array([2, 1])).tolist() == [True, True, False, True]
    # Robot body 0.4 x 0.2 m half-axes: points on it are removed.
    assert ellipse_filter(p, 0.4, 0.2).tolist() == [False, True, True, False]
