from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from surveyor.core import se2, se3
from surveyor.core.messages import LaserScan, PointCloud, TransformStamped
from surveyor.core.transform_tree import TransformTree
from surveyor.sensors.cloud_to_scan import VirtualScanOptions
from surveyor.sensors.scan_merge import merge_to_cloud, merge_to_scan

# A convex room (base_link coordinates): every wall point is visible from anywhere inside, so
# two lasers together see what one laser at the base origin would.
ROOM = np.array([[-4.0, -2.5], [6.0, -3.0], [7.0, 2.0], [1.0, 3.5], [-5.0, 2.0]])


def ray_cast(origin: np.ndarray, angles: np.ndarray) -> np.ndarray:
    """Distance from ``origin`` to the room's walls along each world angle."""
    a, b = ROOM, np.roll(ROOM, -1, axis=0)
    d = np.stack([np.cos(angles), np.sin(angles)], axis=1)  # (R, 2)
    e = b - a  # (W, 2)
    w = a[None, :, :] - origin  # (1, W, 2)
    den = d[:, None, 0] * e[None, :, 1] - d[:, None, 1] * e[None, :, 0]
    t = (w[..., 0] * e[None, :, 1] - w[..., 1] * e[None, :, 0]) / den
    s = (w[..., 0] * d[:, None, 1] - w[..., 1] * d[:, None, 0]) / den
    t = np.where((t > 0) & (s >= 0) & (s <= 1), t, np.inf)
    return t.min(axis=1)


def wall_distance(p: np.ndarray) -> np.ndarray:
    a, b = ROOM, np.roll(ROOM, -1, axis=0)
    e = b - a
    s = np.clip(np.einsum("nwk,wk->nw", p[:, None, :] - a, e) / (e * e).sum(1), 0, 1)
    q = a + s[..., None] * e
    return np.linalg.norm(p[:, None, :] - q, axis=2).min(axis=1)


def simulated_scan(pose: np.ndarray, frame: str, stamp: float, fov: float, n: int) -> LaserScan:
    """What a laser at ``pose`` (x, y, yaw in base_link) reads in the room."""
    a_min = -fov / 2
    inc = fov / (n - 1)
    beam = a_min + inc * np.arange(n)
    r = ray_cast(pose[:2], pose[2] + beam).astype(np.float32)
    return LaserScan(stamp, frame, a_min, inc, r, range_min=0.05, range_max=30.0)


def static_tree(mounts: dict[str, np.ndarray]) -> TransformTree:
    tree = TransformTree()
    for frame, pose in mounts.items():
        t, q = se3.to_translation_quat(se3.se2_to_se3(pose))
        tree.add(TransformStamped(0.0, "base_link", frame, t, q, static=True))
    return tree


pose_st = st.tuples(st.floats(-0.6, 0.6), st.floats(-0.6, 0.6), st.floats(-math.pi, math.pi))


@settings(max_examples=25, deadline=None)
@given(pose_st, pose_st)
def test_merged_cloud_holds_both_lasers_points_on_the_walls(pa, pb) -> None:
    mounts = {"laser_front": np.array(pa), "laser_rear": np.array(pb)}
    tree = static_tree(mounts)
    sa = simulated_scan(mounts["laser_front"], "laser_front", 1.0, math.radians(270), 541)
    sb = simulated_scan(mounts["laser_rear"], "/laser_rear", 1.02, math.radians(270), 541)
    out = merge_to_cloud([sa, sb], tree, "base_link")
    assert out.skipped == []
    assert out.cloud.frame_id == "base_link" and out.cloud.stamp == 1.02
    expected = np.concatenate(
        [
            se2.transform_points(mounts[f], s.to_points())
            for f, s in zip(mounts, (sa, sb), strict=True)
        ]
    )
    np.testing.assert_allclose(out.cloud.points[:, :2], expected, atol=1e-5)
    assert np.abs(out.cloud.points[:, 2]).max() < 1e-6
    assert wall_distance(out.cloud.points[:, :2].astype(float)).max() < 1e-4
    assert np.bincount(out.source).tolist() == [len(sa.to_points()), len(sb.to_points())]
    np.testing.assert_allclose(out.cloud.times[out.source == 0], -0.02)


def test_merged_scan_reproduces_a_virtual_laser_at_the_base() -> None:
    mounts = {"laser_front": np.array([0.45, 0.1, 0.05]), "laser_rear": np.array([-0.5, -0.1, 3.1])}
    tree = static_tree(mounts)
    scans = [simulated_scan(m, f, 0.0, math.radians(270), 1081) for f, m in mounts.items()]
    opt = VirtualScanOptions(angle_increment=math.radians(1.0))
    merged = merge_to_scan(scans, tree, "base_link", opt)
    r = merged.scan.ranges.astype(float)
    assert merged.scan.frame_id == "base_link" and len(r) == 360
    assert np.isfinite(r).all(), "the two 270° lasers cover the whole circle"
    assert set(np.unique(merged.source)) == {0, 1}
    # Each beam's range lies within what a laser at the base origin sees over that beam's
    # ±half-step window (nearest return among points inside it).
    beam = opt.angle_min + opt.angle_increment * np.arange(360)
    window = beam[:, None] + opt.angle_increment * np.linspace(-0.5, 0.5, 41)[None, :]
    virtual = ray_cast(np.zeros(2), window.ravel()).reshape(window.shape)
    assert (r >= virtual.min(axis=1) - 1e-4).all()
    assert (r <= virtual.max(axis=1) + 1e-4).all()
    # Typical beams agree with the virtual laser's beam-centre reading to 0.5 % (the nearest
    # return in a 1° window of an oblique wall is a little short of the centre ray).
    centre = ray_cast(np.zeros(2), beam)
    assert np.median(np.abs(r - centre) / centre) < 0.005


def test_fixed_frame_compensates_motion_between_messages() -> None:
    tree = static_tree({"laser": np.array([0.2, 0.0, 0.0])})
    # base_link moves along x at 1 m/s, turning at 0.5 rad/s, in odom.
    for t in np.linspace(0.0, 1.0, 11):
        t_odom, q = se3.to_translation_quat(se3.se2_to_se3(np.array([t, 0.0, 0.5 * t])))
        tree.add(TransformStamped(float(t), "odom", "base_link", t_odom, q))
    # A fixed world point seen by the laser at t = 0.2 and at t = 0.8.
    world = np.array([[6.0, 1.0, 0.3]])
    clouds = []
    for t in (0.2, 0.8):
        laser_in_odom = tree.lookup("odom", "laser", t)
        p = se3.transform_points(se3.inverse(laser_in_odom), world)
        clouds.append(PointCloud(t, "laser", p.astype(np.float32)))
    truth = se3.transform_points(se3.inverse(tree.lookup("odom", "base_link", 0.8)), world)
    with_fixed = merge_to_cloud(clouds, tree, "base_link", fixed_frame="odom")
    np.testing.assert_allclose(with_fixed.cloud.points, np.repeat(truth, 2, axis=0), atol=1e-5)
    without = merge_to_cloud(clouds, tree, "base_link")
    assert np.linalg.norm(without.cloud.points[0] - truth[0]) > 0.3  # the 0.6 s of motion


def test_unknown_frames_are_skipped_and_intensities_padded() -> None:
    tree = static_tree({"laser": np.array([0.0, 0.0, 0.0])})
    scan = LaserScan(0.0, "laser", 0.0, 0.1, np.full(3, 2.0, np.float32), 0.1, 10.0)
    lost = PointCloud(0.0, "nowhere", np.ones((4, 3), np.float32))
    inten = np.array([7.0, 8.0], np.float32)
    cloud = PointCloud(0.0, "laser", np.array([[1, 0, 0], [0, 1, 0]], np.float32), inten)
    out = merge_to_cloud([scan, lost, cloud], tree, "base_link")
    assert len(out.skipped) == 1 and "nowhere" in out.skipped[0]
    assert len(out.cloud.points) == 5
    assert np.isnan(out.cloud.intensity[:3]).all()
    assert out.cloud.intensity[3:].tolist() == [7.0, 8.0]
    assert out.source.tolist() == [0, 0, 0, 2, 2]
    merged = merge_to_scan([lost], tree, "base_link", VirtualScanOptions())
    assert len(merged.skipped) == 1 and np.isinf(merged.scan.ranges).all()
    empty = PointCloud(0.0, "laser", np.zeros((0, 3), np.float32))
    assert len(merge_to_cloud([empty], tree, "base_link").cloud.points) == 0
    assert len(merge_to_cloud([], tree, "base_link").cloud.points) == 0


@pytest.mark.parametrize("z_band", [(-0.1, 0.1), (0.4, 0.6)])
def test_merge_to_scan_applies_height_band_in_target_frame(z_band) -> None:
    tree = TransformTree()
    t, q = np.array([0.0, 0.0, 0.5]), np.array([0.0, 0.0, 0.0, 1.0])
    tree.add(TransformStamped(0.0, "base_link", "laser_high", t, q, static=True))
    scan = LaserScan(0.0, "laser_high", -0.1, 0.1, np.full(3, 2.0, np.float32), 0.1, 10.0)
    opt = VirtualScanOptions(z_min=z_band[0], z_max=z_band[1])
    hits = np.isfinite(merge_to_scan([scan], tree, "base_link", opt).scan.ranges).sum()
    assert hits == (3 if z_band[0] <= 0.5 <= z_band[1] else 0)
