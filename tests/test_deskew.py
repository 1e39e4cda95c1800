"""Deskewing: a sweep taken under motion, with per-point times, comes out straight."""

from __future__ import annotations

import numpy as np
from hypothesis import given, settings
from hypothesis import strategies as st
from scipy.spatial import cKDTree

from surveyor.mapping3d.deskew import deskew, sweep_fractions
from surveyor.mapping3d.se3_kernels import scale_motion, se3_exp
from tests.lidar_scenes import motion, street, sweep

WORLD = street(np.random.default_rng(0))


def _offsets(points: np.ndarray, pose: np.ndarray) -> np.ndarray:
    """Distance of each point (sensor frame at ``pose``) to the noise-free scene."""
    local = (WORLD - pose[:3, 3]) @ pose[:3, :3]
    return cKDTree(local).query(points)[0]


def test_a_sweep_under_fast_motion_comes_out_straight() -> None:
    rng = np.random.default_rng(3)
    pose = motion(2.0, 10.0, up=1.8)
    moved = motion(1.0, 5.0)  # 10 m/s and 50 °/s at 10 Hz
    pts, times = sweep(WORLD, pose, moved, rng, noise=0.0)
    span = times.max() - times.min()
    # the sweep's motion over its own (measured) span, as LidarOdometry passes it
    fixed = deskew(pts, times, scale_motion(moved, span / 0.1))
    raw_err, err = _offsets(pts, pose), _offsets(fixed, pose)
    assert np.median(raw_err) > 0.1  # the distortion is real
    assert np.percentile(err, 95) < 0.01


def test_no_motion_and_no_time_change_nothing() -> None:
    pts = np.random.default_rng(4).normal(size=(100, 3))
    np.testing.assert_array_equal(deskew(pts, np.zeros(100), se3_exp(np.ones(6))), pts)
    np.testing.assert_allclose(deskew(pts, np.linspace(0, 0.1, 100), np.eye(4)), pts)


def test_times_are_normalised_to_the_sweep_whatever_their_origin() -> None:
    t = np.linspace(-0.05, 0.05, 11)  # stamp in the middle of the sweep
    np.testing.assert_allclose(sweep_fractions(t), np.linspace(-0.5, 0.5, 11))
    np.testing.assert_allclose(sweep_fractions(t * 1e9), np.linspace(-0.5, 0.5, 11))


@settings(max_examples=25, deadline=None)
@given(
    st.lists(st.floats(-0.5, 0.5), min_size=6, max_size=6).map(np.array),
    st.floats(0.0, 1.0),
)
def test_each_point_moves_by_the_motion_at_its_time(xi: np.ndarray, s: float) -> None:
    """A point at fraction ``s`` of the sweep is moved by exp(s log(motion))."""
    pts = np.random.default_rng(5).uniform(-10, 10, (50, 3))
    times = np.concatenate([[0.0, 1.0], np.full(48, s)])  # span 1: fractions are the times
    m = se3_exp(xi)
    got = deskew(pts, times, m)
    want = pts[2:] @ se3_exp(s * xi)[:3, :3].T + se3_exp(s * xi)[:3, 3]
    np.testing.assert_allclose(got[2:], want, atol=1e-9)
    np.testing.assert_allclose(got[0], pts[0], atol=1e-12)
    np.testing.assert_allclose(got[1], m[:3, :3] @ pts[1] + m[:3, 3], atol=1e-9)
