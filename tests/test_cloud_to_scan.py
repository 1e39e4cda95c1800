from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import example, given, settings
from hypothesis import strategies as st
from pydantic import ValidationError

from surveyor.core.messages import PointCloud
from surveyor.sensors.cloud_to_scan import VirtualScanOptions, cloud_to_scan, points_to_ranges

# One point: (beam, offset in [-0.45, 0.45] of a step, planar range, z). Beams are drawn often
# from a few (the wrap-around ones among them) so that beams hold several points.
beam = st.one_of(st.integers(0, 3), st.integers(357, 359), st.integers(0, 359))
point = st.tuples(beam, st.floats(-0.45, 0.45), st.floats(0.05, 40.0), st.floats(-2.0, 2.0))


@settings(max_examples=80, deadline=None)
@given(
    st.lists(point, min_size=0, max_size=300),
    st.floats(-2.0, 0.5),
    st.floats(0.0, 2.0),
    st.floats(0.0, 1.0),
    st.floats(5.0, 50.0),
)
@example([(0, 0.0, 1.0, 0.0), (1, 0.0, 19.0, 0.0)], 0.0, 0.0, 0.0, 19.0)  # a point on range_max
def test_virtual_ranges_are_the_minimum_range_per_beam(pts, z_lo, dz, r_min, r_max):
    opt = VirtualScanOptions(
        z_min=z_lo, z_max=z_lo + dz, angle_increment=math.pi / 180, range_min=r_min, range_max=r_max
    )
    assert opt.num_beams == 360
    beams = np.array([p[0] for p in pts], dtype=int)
    off = np.array([p[1] for p in pts])
    r = np.array([p[2] for p in pts])
    z = np.array([p[3] for p in pts])
    ang = opt.angle_min + (beams + off) * opt.angle_increment
    cloud = np.column_stack([r * np.cos(ang), r * np.sin(ang), z]) if pts else np.zeros((0, 3))
    if pts:
        # A point on a range bound to the last bit is in or out by rounding (the kernel compares
        # squared ranges): leave those out of a test about the per-beam minimum.
        rr0 = np.hypot(cloud[:, 0], cloud[:, 1])
        clear = (np.abs(rr0 - r_max) > 1e-9 * r_max) & (np.abs(rr0 - r_min) > 1e-9)
        cloud, beams, z = cloud[clear], beams[clear], z[clear]
        pts = [p for p, c in zip(pts, clear, strict=True) if c]
    ranges, idx = points_to_ranges(cloud, opt)
    # Reference built from how the points were made, not from the binning formula.
    rr = np.hypot(cloud[:, 0], cloud[:, 1])
    ok = (z >= opt.z_min) & (z <= opt.z_max) & (rr >= r_min) & (rr <= r_max) if pts else []
    expected = np.full(360, np.inf)
    if pts:
        np.minimum.at(expected, beams[ok], rr[ok])
    np.testing.assert_allclose(ranges, expected, rtol=1e-6)
    assert ranges.dtype == np.float32
    hit = idx >= 0
    assert np.array_equal(hit, np.isfinite(expected))
    np.testing.assert_allclose(rr[idx[hit]], expected[hit], rtol=1e-12)


def test_full_circle_wraps_and_partial_fov_drops() -> None:
    full = VirtualScanOptions(angle_increment=math.radians(10))
    assert full.num_beams == 36 and full.full_circle
    # Bearing +179.9° is nearest to the beam at -180° (index 0), not dropped.
    p = np.array([[math.cos(math.radians(179.9)), math.sin(math.radians(179.9)), 0.0]])
    ranges, idx = points_to_ranges(3 * p, full)
    assert idx[0] == 0 and ranges[0] == pytest.approx(3.0)
    assert np.isinf(ranges[1:]).all()

    # A 0..2π scan: bearings from atan2 in (-π, 0) wrap to the upper beams.
    upper = VirtualScanOptions(
        angle_min=0.0, angle_max=2 * math.pi, angle_increment=math.radians(1)
    )
    ranges, idx = points_to_ranges(np.array([[0.0, -2.0, 0.0]]), upper)
    assert upper.full_circle and idx[270] == 0 and np.isfinite(ranges).sum() == 1

    front = VirtualScanOptions(
        angle_min=-math.pi / 2, angle_max=math.pi / 2, angle_increment=math.radians(10)
    )
    assert front.num_beams == 18 and not front.full_circle
    behind = np.array([[-2.0, 0.1, 0.0], [2.0, 0.0, 0.0]])
    ranges, idx = points_to_ranges(behind, front)
    assert np.isfinite(ranges).sum() == 1 and ranges[9] == pytest.approx(2.0)


def test_cloud_to_scan_message_band_intensity_and_nan_beams() -> None:
    pts = np.array(
        [
            [2.0, 0.0, 0.5],  # in band, beam 0°
            [1.0, 0.0, 3.0],  # nearer but above the band
            [3.0, 0.0, 0.2],  # farther, same beam
            [0.0, 4.0, -0.1],  # beam 90°
        ],
        dtype=np.float32,
    )
    cloud = PointCloud(1.5, "velodyne", pts, intensity=np.array([10, 20, 30, 40], np.float32))
    opt = VirtualScanOptions(z_min=-0.2, z_max=1.0, empty_beam="nan")
    scan = cloud_to_scan(cloud, opt, frame_id="base_scan")
    assert scan.frame_id == "base_scan" and scan.stamp == 1.5 and len(scan.ranges) == 360
    beam0 = round((0.0 - scan.angle_min) / scan.angle_increment)
    beam90 = round((math.pi / 2 - scan.angle_min) / scan.angle_increment)
    assert scan.ranges[beam0] == pytest.approx(2.0) and scan.intensities[beam0] == 10
    assert scan.ranges[beam90] == pytest.approx(4.0) and scan.intensities[beam90] == 40
    assert np.isnan(scan.ranges).sum() == 358
    # Its points are the nearest in-band returns.
    np.testing.assert_allclose(scan.to_points(), [[2.0, 0.0], [0.0, 4.0]], atol=1e-6)


def test_two_dimensional_points_lie_at_z_zero() -> None:
    p = np.array([[1.0, 1.0], [2.0, 0.0]])
    assert np.isfinite(points_to_ranges(p, VirtualScanOptions())[0]).sum() == 2
    assert np.isfinite(points_to_ranges(p, VirtualScanOptions(z_min=0.1))[0]).sum() == 0


def test_bad_options_are_rejected() -> None:
    with pytest.raises(ValidationError):
        VirtualScanOptions(z_min=1.0, z_max=0.0)
    with pytest.raises(ValidationError):
        VirtualScanOptions(angle_increment=0.0)
    with pytest.raises(ValidationError):
        VirtualScanOptions(range_min=5.0, range_max=1.0)


def test_keep_mask_projects_only_the_kept_points() -> None:
    # two points on the same beam: the nearer is dropped (e.g. ground), the farther is seen
    pts = np.array([[2.0, 0.0, -1.5], [5.0, 0.0, 0.2], [0.0, 3.0, 0.1]])
    opt = VirtualScanOptions(angle_increment=math.radians(1))
    ranges, idx = points_to_ranges(pts, opt, keep=np.array([False, True, True]))
    assert idx[180] == 1 and ranges[180] == pytest.approx(5.0)
    assert idx[270] == 2 and np.isfinite(ranges).sum() == 2
    ranges_all, idx_all = points_to_ranges(pts, opt)
    assert idx_all[180] == 0
    cloud = PointCloud(
        stamp=0.0,
        frame_id="lidar",
        points=pts.astype(np.float32),
        intensity=np.array([7.0, 8.0, 9.0], dtype=np.float32),
    )
    scan = cloud_to_scan(cloud, opt, keep=np.array([False, True, False]))
    assert np.isfinite(scan.ranges).sum() == 1 and scan.intensities[180] == 8.0
    with pytest.raises(ValueError, match="keep"):
        points_to_ranges(pts, opt, keep=np.array([True]))
