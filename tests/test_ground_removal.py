from __future__ import annotations

import math
import sys

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from hypothesis.extra import numpy as hnp

from surveyor.core.errors import MissingDependencyError
from surveyor.core.messages import PointCloud
from surveyor.sensors.ground_don import DonGroundOptions, _eig_sym3, _null_vector, don_ground
from surveyor.sensors.ground_grid import GridGroundOptions, grid_ground
from surveyor.sensors.ground_level import level_rotation, overhung
from surveyor.sensors.ground_patchwork import patchwork_ground
from surveyor.sensors.ground_removal import GroundRemovalOptions, ground_mask, split_ground
from tests.ground_scenes import Scene, lidar_cloud, precision_recall

H = 1.8
POSES = [(0.0, 0.0, 0.0), (12.0, 0.0, 0.0), (-10.0, -8.0, 2.5), (6.0, 4.5, 1.2)]


@pytest.fixture(scope="module")
def scene_clouds() -> list[tuple[np.ndarray, np.ndarray]]:
    return [lidar_cloud(Scene(), *pose, height=H, seed=i) for i, pose in enumerate(POSES)]


def _open_scene(**kw: object) -> Scene:
    """Terrain only (the given features), no boxes, poles or walls."""
    return Scene(boxes=np.zeros((0, 5)), poles=np.zeros((0, 4)), **kw)  # type: ignore[arg-type]


@pytest.mark.parametrize(
    ("method", "min_precision", "min_recall"), [("don", 0.98, 0.96), ("grid", 0.96, 0.92)]
)
def test_labelled_scene_precision_and_recall(scene_clouds, method, min_precision, min_recall):
    opt = GroundRemovalOptions(method=method, sensor_height=H)
    for (pts, labels), pose in zip(scene_clouds, POSES, strict=True):
        p, r = precision_recall(ground_mask(pts, opt), labels)
        assert p >= min_precision and r >= min_recall, (method, pose, p, r)


def test_ramp_and_curb_are_ground_with_don() -> None:
    # a 12 % ramp ahead and a 0.15 m curb at y = 5, nothing else: nearly everything is ground
    scene = _open_scene(ramp=(6.0, 20.0, 0.12), curb=(5.0, 0.15), hill=(0.0, 0.0, 0.0, 1.0))
    pts, labels = lidar_cloud(scene, height=H)
    assert (labels == 0).all()
    ground = don_ground(pts, DonGroundOptions(sensor_height=H))
    assert ground.mean() > 0.98
    on_ramp = (pts[:, 0] > 8.0) & (pts[:, 0] < 18.0) & (np.abs(pts[:, 1]) < 4.0)
    assert on_ramp.sum() > 200 and ground[on_ramp].mean() > 0.98
    curb_top = (pts[:, 1] > 5.3) & (pts[:, 1] < 9.0)
    assert curb_top.sum() > 200 and ground[curb_top].mean() > 0.97


def test_steep_slope_is_not_ground() -> None:
    # a 60 % ramp (31°) is beyond max_slope_deg = 15
    scene = _open_scene(ramp=(6.0, 9.0, 0.6), curb=(100.0, 0.0), hill=(0.0, 0.0, 0.0, 1.0))
    pts, _ = lidar_cloud(scene, height=H)
    steep = (pts[:, 0] > 6.5) & (pts[:, 0] < 8.5) & (np.abs(pts[:, 1]) < 3.0)
    assert steep.sum() > 30
    for mask in (don_ground(pts, DonGroundOptions(sensor_height=H)),):
        assert mask[steep].mean() < 0.1


@pytest.mark.parametrize("fn", [don_ground, grid_ground])
def test_boxes_poles_and_walls_are_obstacles(fn) -> None:
    boxes = np.array([[4.0, 5.0, -1.0, 1.0, 1.0], [-8.0, -7.6, -6.0, 6.0, 3.0]])
    poles = np.array([[0.0, 5.0, 0.1, 3.0], [3.0, -4.0, 0.15, 2.0]])
    scene = Scene(boxes=boxes, poles=poles, curb=(100.0, 0.0), hill=(0.0, 0.0, 0.0, 1.0))
    pts, labels = lidar_cloud(scene, height=H)
    opt = (DonGroundOptions if fn is don_ground else GridGroundOptions)(sensor_height=H)
    ground = fn(pts, opt)
    obstacle = labels == 1
    above_foot = obstacle & (pts[:, 2] > -H + 0.25)  # higher than a curb
    assert above_foot.sum() > 300
    assert ground[above_foot].mean() < 0.01
    assert ground[labels == 0].mean() > 0.95


@settings(max_examples=15, deadline=None)
@given(
    st.floats(-8.0, 8.0),
    st.floats(-8.0, 8.0),
    st.floats(0.8, 2.5),
    st.floats(-0.1, 0.1),
)
def test_tilted_plane_is_ground_and_levelled(roll_deg, pitch_deg, height, grade):
    # a plane seen from a tilted sensor (a robot on a slope), with a gentle ramp beyond the
    # 15 m the levelling looks at
    scene = _open_scene(ramp=(16.0, 40.0, grade), curb=(100.0, 0.0), hill=(0.0, 0.0, 0.0, 1.0))
    pts, _ = lidar_cloud(scene, height=height, azimuth_step_deg=1.0)
    r, p = math.radians(roll_deg), math.radians(pitch_deg)
    rx = np.array([[1, 0, 0], [0, math.cos(r), -math.sin(r)], [0, math.sin(r), math.cos(r)]])
    ry = np.array([[math.cos(p), 0, math.sin(p)], [0, 1, 0], [-math.sin(p), 0, math.cos(p)]])
    tilted = pts @ (rx @ ry).T
    rot, h = level_rotation(tilted.astype(np.float64), height)
    assert abs(h - height) < 0.1
    assert (tilted @ rot.T)[:, 2].std() < pts[:, 2].std() + 0.05  # levelled back
    ground = don_ground(tilted, DonGroundOptions(sensor_height=height))
    assert ground.mean() > 0.97


@pytest.mark.parametrize("method", ["don", "grid", "patchwork"])
def test_nan_inf_and_tiny_clouds_never_crash(method, scene_clouds) -> None:
    if method == "patchwork":
        pytest.importorskip("pypatchworkpp")
    opt = GroundRemovalOptions(method=method, sensor_height=H)
    for n in (0, 1, 2, 5):
        mask = ground_mask(np.zeros((n, 3), dtype=np.float32) - [0, 0, H], opt)
        assert mask.shape == (n,) and mask.dtype == bool
    bad = np.full((4, 3), np.nan)
    bad[1] = [np.inf, 0, 0]
    assert not ground_mask(bad, opt).any()
    pts, labels = scene_clouds[0]
    pts = pts.copy()
    pts[::7] = np.nan
    pts[3::11, 1] = -np.inf
    mask = ground_mask(pts, opt)
    finite = np.isfinite(pts).all(axis=1)
    assert not mask[~finite].any()
    assert mask[finite & (labels == 0)].mean() > 0.85


def test_patchwork_wrapper_runs_and_reports_a_missing_package(scene_clouds, monkeypatch) -> None:
    pytest.importorskip("pypatchworkpp")
    pts, labels = scene_clouds[0]
    p, r = precision_recall(patchwork_ground(pts), labels)
    assert p > 0.7 and r > 0.7  # a reference, measured in the benchmark
    monkeypatch.setitem(sys.modules, "pypatchworkpp", None)  # import raises ImportError
    with pytest.raises(MissingDependencyError, match="pypatchworkpp"):
        patchwork_ground(pts)


def test_split_ground_keeps_channels_with_points(scene_clouds) -> None:
    pts, _ = scene_clouds[0]
    n = len(pts)
    pts = pts.copy()
    pts[0] = np.nan
    cloud = PointCloud(
        stamp=1.0,
        frame_id="lidar",
        points=pts,
        intensity=np.arange(n, dtype=np.float32),
        ring=(np.arange(n) % 16).astype(np.uint16),
        times=np.linspace(0.0, 0.1, n),
    )
    ground, obstacles = split_ground(cloud, GroundRemovalOptions(sensor_height=H))
    assert len(ground.points) + len(obstacles.points) == n - 1
    for part in (ground, obstacles):
        idx = part.intensity.astype(np.int64)
        assert np.array_equal(part.points, pts[idx])
        assert np.array_equal(part.ring, cloud.ring[idx])
        assert np.array_equal(part.times, cloud.times[idx])


def test_overhung_marks_the_foot_of_a_column() -> None:
    pts = np.array([[0.05, 0.05, 0.0], [0.06, 0.04, 1.0], [1.0, 1.0, 0.0], [1.1, 1.1, 0.1]])
    assert overhung(pts, 0.25, 0.2).tolist() == [True, False, False, False]


def test_bad_grid_options_raise() -> None:
    with pytest.raises(ValueError, match="zone_edges"):
        grid_ground(np.zeros((5, 3)), GridGroundOptions(zone_edges=(1.0, 5.0), sectors=(4, 4)))


@settings(max_examples=60, deadline=None)
@given(hnp.arrays(np.float64, (6, 3), elements=st.floats(-3.0, 3.0)))
def test_closed_form_eigen_matches_numpy(a) -> None:
    cov = a.T @ a  # symmetric positive semi-definite
    vals = np.linalg.eigvalsh(cov)
    got = np.array(_eig_sym3(cov))
    scale = max(1.0, vals[-1])
    np.testing.assert_allclose(got, vals, atol=1e-7 * scale)
    for lam in (got[0], got[2]):
        gap = np.min(np.abs(np.delete(vals, np.argmin(np.abs(vals - lam))) - lam))
        if gap > 1e-3 * scale:  # a distinct eigenvalue has a well-defined eigenvector
            v = _null_vector(cov, lam)
            assert abs(np.linalg.norm(v) - 1.0) < 1e-9
            assert np.linalg.norm(cov @ v - lam * v) < 1e-5 * scale
