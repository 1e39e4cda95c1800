from __future__ import annotations

import numpy as np
from hypothesis import given, settings
from hypothesis import strategies as st
from hypothesis.extra.numpy import arrays

from surveyor.sensors.point_filters import (
    AdaptiveVoxelFilterOptions,
    adaptive_voxel_filter,
    adaptive_voxel_filter_indices,
    box_filter,
    ellipse_filter,
    intensity_filter,
    polygon_filter,
    range_filter,
    voxel_filter,
    voxel_filter_indices,
)

pts2 = arrays(np.float64, st.tuples(st.integers(0, 300), st.just(2)), elements=st.floats(-20, 20))


@settings(max_examples=60, deadline=None)  # the first example may include numba compilation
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


# --- rotated ellipse, polygon, intensity (issue #4 item 5) -----------------------------------

coords = st.floats(-20, 20, allow_nan=False)
pts_any = arrays(np.float64, st.tuples(st.integers(0, 400), st.just(2)), elements=coords)


def ellipse_q(points: np.ndarray, a: float, b: float, center, angle: float) -> np.ndarray:
    """Closed form (seed 000 Eq. 1-2): rotate p - centre by -angle, then x'²/a² + y'²/b²."""
    d = points[:, :2] - np.asarray(center)
    c, s = np.cos(angle), np.sin(angle)
    u = c * d[:, 0] + s * d[:, 1]
    v = -s * d[:, 0] + c * d[:, 1]
    return (u / a) ** 2 + (v / b) ** 2


@settings(max_examples=150, deadline=None)
@given(
    pts_any,
    st.floats(0.05, 15),
    st.floats(0.05, 15),
    st.tuples(st.floats(-8, 8), st.floats(-8, 8)),
    st.floats(-4, 4),
    st.booleans(),
)
def test_rotated_ellipse_filter_equals_closed_form(points, a, b, center, angle, keep_inside):
    q = ellipse_q(points, a, b, center, angle)
    expected = q <= 1.0 if keep_inside else q > 1.0
    sure = np.abs(q - 1.0) > 1e-9 * np.maximum(1.0, q)  # exclude rounding ties on the rim
    got = ellipse_filter(points, a, b, keep_inside, center=center, angle=angle)
    assert got.dtype == np.bool_ and got.shape == (len(points),)
    assert np.array_equal(got[sure], expected[sure])
    # Extra columns (z, intensity), a non-contiguous view and float32 give the same answer.
    z = np.column_stack([points, np.ones((len(points), 2))])
    assert np.array_equal(
        ellipse_filter(z, a, b, keep_inside, center=center, angle=angle)[sure], expected[sure]
    )
    assert np.array_equal(
        ellipse_filter(z[:, :3], a, b, keep_inside, center=center, angle=angle)[sure],
        expected[sure],
    )
    p32 = points.astype(np.float32)
    q32 = ellipse_q(p32.astype(np.float64), a, b, center, angle)
    sure32 = np.abs(q32 - 1.0) > 1e-4 * np.maximum(1.0, q32)
    exp32 = q32 <= 1.0 if keep_inside else q32 > 1.0
    got32 = ellipse_filter(p32, a, b, keep_inside, center=center, angle=angle)
    assert np.array_equal(got32[sure32], exp32[sure32])


def test_ellipse_of_seed_fig15() -> None:
    # Centre (5, 0), rotated 60° clockwise, semi-axes 7 and 5: points along each axis.
    c, ang = np.array([5.0, 0.0]), -np.pi / 3
    major = np.array([np.cos(ang), np.sin(ang)])
    minor = np.array([-np.sin(ang), np.cos(ang)])
    p = np.array([c, c + 6.9 * major, c + 7.1 * major, c - 4.9 * minor, c - 5.1 * minor])
    inside = ellipse_filter(p, 7.0, 5.0, keep_inside=True, center=c, angle=ang)
    assert inside.tolist() == [True, True, False, True, False]
    assert (ellipse_filter(p, 7.0, 5.0, center=c, angle=ang) == ~inside).all()
    # Unrotated, centred at the origin: the original signature still works.
    assert ellipse_filter(np.array([[0.39, 0.0], [0.0, 0.21]]), 0.4, 0.2).tolist() == [False, True]


def test_nan_points_are_never_kept() -> None:
    p = np.array([[np.nan, 0.0], [0.0, np.nan], [50.0, 0.0]])
    assert ellipse_filter(p, 1, 1).tolist() == [False, False, True]
    assert ellipse_filter(p, 1, 1, keep_inside=True).tolist() == [False, False, False]
    assert range_filter(p, 0, np.inf).tolist() == [False, False, True]
    square = np.array([[-1, -1], [1, -1], [1, 1], [-1, 1]])
    assert polygon_filter(p, square).tolist() == [False, False, True]
    assert box_filter(p, [-1, -1], [1, 1], keep_inside=False).tolist() == [False, False, True]


def test_range_filter_planar_and_3d_and_float32() -> None:
    p = np.array([[3.0, 0.0, 4.0], [1.0, 0.0, 0.0], [0.0, 2.0, 0.0]], dtype=np.float32)
    assert range_filter(p, 0.0, 2.5).tolist() == [False, True, True]
    assert range_filter(p, 0.0, 2.5, planar=False).tolist() == [False, True, True]
    assert range_filter(p, 4.5, 5.5, planar=False).tolist() == [True, False, False]
    assert range_filter(p, 1.5, 10).tolist() == [True, False, True]


def convex_polygon(angles: list[float], rx: float, ry: float, rot: float) -> np.ndarray:
    a = np.sort(np.asarray(angles))
    v = np.column_stack([rx * np.cos(a), ry * np.sin(a)])
    c, s = np.cos(rot), np.sin(rot)
    return v @ np.array([[c, s], [-s, c]])


@settings(max_examples=100, deadline=None)
@given(
    pts_any,
    st.lists(st.floats(0, 2 * np.pi - 1e-3), min_size=3, max_size=12, unique=True),
    st.floats(1, 15),
    st.floats(1, 15),
    st.floats(-3, 3),
    st.booleans(),
    st.booleans(),
)
def test_polygon_filter_matches_half_plane_reference_on_convex(
    points, angles, rx, ry, rot, keep_inside, reverse
):
    v = convex_polygon(angles, rx, ry, rot)
    e = np.roll(v, -1, axis=0) - v  # counter-clockwise edges
    lengths = np.linalg.norm(e, axis=1)
    if lengths.min() < 1e-3:
        return  # degenerate polygon
    area2 = np.sum(v[:, 0] * np.roll(v[:, 1], -1) - np.roll(v[:, 0], -1) * v[:, 1])
    if area2 < 1e-3:
        return
    rel = points[:, None, :] - v[None, :, :]
    cross = (e[None, :, 0] * rel[:, :, 1] - e[None, :, 1] * rel[:, :, 0]) / lengths
    inside = (cross > 0).all(axis=1)
    sure = (np.abs(cross) > 1e-9).all(axis=1)
    poly = v[::-1] if reverse else v  # winding must not matter
    got = polygon_filter(points, poly, keep_inside)
    expected = inside if keep_inside else ~inside
    assert np.array_equal(got[sure], expected[sure])


def test_polygon_filter_nonconvex_footprint() -> None:
    # An L-shaped footprint: the notch at (0.5, 0.5) is outside.
    L = np.array([[0, 0], [1, 0], [1, 0.4], [0.4, 0.4], [0.4, 1], [0, 1]], dtype=float)
    p = np.array([[0.2, 0.2], [0.8, 0.2], [0.2, 0.8], [0.7, 0.7], [2, 2], [-0.1, 0.5]])
    assert polygon_filter(p, L, keep_inside=True).tolist() == [1, 1, 1, 0, 0, 0]
    assert polygon_filter(p, L).tolist() == [0, 0, 0, 1, 1, 1]  # default: remove the body
    p3 = np.column_stack([p, np.arange(len(p))]).astype(np.float32)
    assert polygon_filter(p3, L).tolist() == [0, 0, 0, 1, 1, 1]


def test_intensity_filter() -> None:
    i = np.array([5.0, 10.0, 50.0, np.nan, 200.0])
    assert intensity_filter(i, 10.0).tolist() == [False, True, True, False, True]
    assert intensity_filter(i, 10.0, 100.0).tolist() == [False, True, True, False, False]


@settings(max_examples=40, deadline=None)
@given(pts2, st.floats(0.05, 2.0))
def test_voxel_indices_select_voxel_filter_points(points: np.ndarray, size: float) -> None:
    idx = voxel_filter_indices(points, size)
    assert np.array_equal(points[idx], voxel_filter(points, size))
    assert np.all(np.diff(idx) > 0)


def test_voxel_filter_wide_extent_falls_back_to_rows() -> None:
    # Cells too many to pack in one int64 key: the row-unique path gives the same answer.
    p = np.array([[-1e12, 0.0], [1e12, 0.0], [1e12, 0.0], [0.0, 1e12]])
    assert voxel_filter_indices(p, 1e-6).tolist() == [0, 1, 3]


def test_adaptive_voxel_indices_match_points() -> None:
    rng = np.random.default_rng(1)
    pts = rng.uniform(-60, 60, size=(4000, 2))
    opt = AdaptiveVoxelFilterOptions(max_length=2.0, min_num_points=300, max_range=50)
    idx = adaptive_voxel_filter_indices(pts, opt)
    assert np.array_equal(pts[idx], adaptive_voxel_filter(pts, opt))
    assert np.linalg.norm(pts[idx], axis=1).max() <= 50


@settings(max_examples=60, deadline=None)
@given(
    arrays(np.float64, st.tuples(st.integers(0, 200), st.sampled_from([2, 3])), elements=coords),
    st.lists(st.floats(-10, 10), min_size=3, max_size=3),
    st.lists(st.floats(0, 10), min_size=3, max_size=3),
    st.sampled_from([2, 3]),
    st.booleans(),
)
def test_box_filter_matches_numpy_reference(points, lower, size, dims, keep_inside) -> None:
    lo = np.array(lower[:dims])
    hi = lo + np.array(size[:dims])
    d = min(points.shape[1], dims)
    inside = np.all((points[:, :d] >= lo[:d]) & (points[:, :d] <= hi[:d]), axis=1)
    got = box_filter(points, lo, hi, keep_inside=keep_inside)
    assert np.array_equal(got, inside if keep_inside else ~inside)
