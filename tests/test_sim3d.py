"""The 3D simulator: exact ray casting, labels, per-point times and motion distortion, the IMU,
true occupancy, the MCAP it writes read back, and ``surveyor sim terrain``."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest
import typer
from hypothesis import given, settings
from hypothesis import strategies as st
from typer.testing import CliRunner

from surveyor.cli import sim_cmd
from surveyor.cli.sim3d_cmd import WORLD_NAMES_3D
from surveyor.core import se3
from surveyor.core.messages import PointCloud
from surveyor.io.log_reader import open_log
from surveyor.io.ros2_mcap_writer import Ros2McapWriter
from surveyor.io.sim3d_files import read_labels, read_occupancy
from surveyor.io.tum import read_tum
from surveyor.sim.config3d import Imu3dConfig, Sim3dConfig, SpinningLidarConfig
from surveyor.sim.imu3d import true_imu
from surveyor.sim.lidar3d import cast_world, spinning_geometry, spinning_sweeps
from surveyor.sim.occupancy3d import pack_keys, surface_voxels, voxel_keys
from surveyor.sim.simulate3d import simulate3d
from surveyor.sim.terrain_drive import TerrainMotion
from surveyor.sim.terrain_layout import list_terrain_worlds, terrain_world
from surveyor.sim.terrain_world import RouteCurve, TerrainWorld

ROUTE = RouteCurve.through(np.array([(0.0, 0.0), (4.0, 0.0), (4.0, 4.0), (0.0, 4.0)]))


def _world(
    heights: np.ndarray | float = 0.3,
    boxes: list[tuple[float, ...]] | None = None,
    cylinders: list[tuple[float, ...]] | None = None,
    n: int = 201,
) -> TerrainWorld:
    """A world over [-10, 10]^2 at 0.1 m, flat at ``heights`` unless a grid is given."""
    h = np.full((n, n), heights) if np.isscalar(heights) else np.asarray(heights)
    return TerrainWorld(
        "test",
        -10.0,
        -10.0,
        0.1,
        h,
        np.array(boxes or [], dtype=float).reshape(-1, 8),
        np.array(cylinders or [], dtype=float).reshape(-1, 6),
        ROUTE,
    )


def _cast(world: TerrainWorld, origin: tuple[float, float, float], d: np.ndarray):
    d = np.atleast_2d(np.asarray(d, dtype=float))
    d = d / np.linalg.norm(d, axis=1, keepdims=True)
    return cast_world(world, np.tile(origin, (len(d), 1)), d, 100.0)


def _straight(speed: float, z: float = 1.0, duration: float = 1.0) -> TerrainMotion:
    """base_link driving along +x at ``speed`` from x = -5, level, at height ``z``."""
    dt = 0.001
    t = dt * np.arange(int(round(duration / dt)) + 1)
    pos = np.column_stack([-5.0 + speed * t, np.zeros_like(t), np.full_like(t, z)])
    return TerrainMotion(dt=dt, t=t, position=pos, rpy=np.zeros((len(t), 3)), distance=speed * t)


def test_flat_ground_gives_the_expected_range_per_beam() -> None:
    world = _world(0.3)
    dirs, _ = spinning_geometry(SpinningLidarConfig(azimuth_step=5.0))
    origin = (0.05, 0.02, 1.5)
    r, labels, _, cosines = _cast(world, origin, dirs.reshape(-1, 3))
    el = np.arcsin(dirs.reshape(-1, 3)[:, 2])
    down = el < 0
    expected = (1.5 - 0.3) / np.sin(-el[down])
    far = np.abs(dirs.reshape(-1, 3)[down, :2] * expected[:, None] + origin[:2]).max(axis=1)
    inside = far < 10.0  # the heightfield ends at ±10 m
    np.testing.assert_allclose(r[down][inside], expected[inside], atol=1e-9)
    assert np.all(np.isinf(r[down][~inside])) and np.all(np.isinf(r[~down]))
    assert np.all(labels[down][inside] == 0)
    np.testing.assert_allclose(cosines[down][inside], np.sin(-el[down][inside]), atol=1e-9)


@settings(max_examples=40, deadline=None)
@given(
    st.floats(-0.3, 0.3),
    st.floats(-0.3, 0.3),
    st.floats(0.0, 2 * math.pi),
    st.floats(-1.2, -0.05),
)
def test_sloped_plane_is_hit_exactly(
    gx: float, gy: float, azimuth: float, elevation: float
) -> None:
    """A plane is represented exactly by the triangulated heightfield: the hit is analytic."""
    grid = -10.0 + 0.1 * np.arange(201)
    xx, yy = np.meshgrid(grid, grid)
    world = _world(0.2 + gx * xx + gy * yy)
    o = np.array([0.33, -0.21, 2.5])
    d = np.array(
        [math.cos(elevation) * math.cos(azimuth), math.cos(elevation) * math.sin(azimuth)]
        + [math.sin(elevation)]
    )
    # o_z + t d_z = 0.2 + gx (o_x + t d_x) + gy (o_y + t d_y)
    t = (0.2 + gx * o[0] + gy * o[1] - o[2]) / (d[2] - gx * d[0] - gy * d[1])
    r, labels, _, _ = _cast(world, tuple(o), d)
    hit = o + t * d
    if t > 0 and np.all(np.abs(hit[:2]) < 9.99):
        assert r[0] == pytest.approx(t, abs=1e-8) and labels[0] == 0
    elif np.all(np.abs(hit[:2]) > 10.01) or t <= 0:
        assert np.isinf(r[0])


@pytest.mark.parametrize("origin", [(0.3, -0.2, 1.6), (-14.0, 3.0, 2.0)])
def test_bumpy_heightfield_matches_brute_force_marching(origin: tuple[float, float, float]) -> None:
    """The cell walk misses no cell: the first crossing found by 1 mm steps is the hit."""
    rng = np.random.default_rng(5)
    world = _world(rng.uniform(0.0, 1.2, (201, 201)))
    n = 60
    az = rng.uniform(-math.pi, math.pi, n) if origin[0] > -10 else rng.uniform(-1.0, 1.0, n)
    el = rng.uniform(-0.25, 0.05, n)
    d = np.column_stack([np.cos(el) * np.cos(az), np.cos(el) * np.sin(az), np.sin(el)])
    r, labels, _, _ = _cast(world, origin, d)
    t = np.arange(0.0, 30.0, 0.001)
    for k in range(n):
        p = np.asarray(origin) + t[:, None] * d[k]
        inside = np.all(np.abs(p[:, :2]) <= 10.0, axis=1)
        below = inside & (p[:, 2] <= world.height_at(p[:, 0], p[:, 1]))
        if below.any() and np.argmax(below) == np.argmax(inside):
            continue  # enters the grid under its edge: no surface crossed (no side walls)
        if below.any():
            assert r[k] == pytest.approx(t[np.argmax(below)], abs=2e-3) and labels[k] == 0
        else:
            assert np.isinf(r[k])


@settings(max_examples=40, deadline=None)
@given(st.floats(0.0, 2 * math.pi), st.floats(2.0, 6.0), st.floats(-0.35, 0.35))
def test_box_face_range(yaw: float, dist: float, across: float) -> None:
    """A ray from outside along the box's local -x axis meets the +x face at dist - half_x."""
    box = (1.0, -2.0, 0.4, 0.5, yaw, -1.0, 3.0, 0.6)
    world = _world(-5.0, boxes=[box])  # ground far below
    c, s = math.cos(yaw), math.sin(yaw)
    side = np.array([-s, c])
    start = np.array([1.0, -2.0]) + dist * np.array([c, s]) + across * side
    r, labels, refl, cosines = _cast(world, (start[0], start[1], 1.0), [(-c, -s, 0.0)])
    assert r[0] == pytest.approx(dist - 0.4, abs=1e-9)
    assert labels[0] == 1 and refl[0] == 0.6 and cosines[0] == pytest.approx(1.0)


@settings(max_examples=40, deadline=None)
@given(st.floats(-0.19, 0.19), st.floats(-1.0, 2.5))
def test_pole_range(offset: float, z: float) -> None:
    pole = (3.0, 0.0, 0.2, -1.0, 2.0, 0.9)
    world = _world(-5.0, cylinders=[pole])
    r, labels, _, _ = _cast(world, (0.0, offset, z), [(1.0, 0.0, 0.0)])
    if z <= 2.0:
        assert r[0] == pytest.approx(3.0 - math.sqrt(0.04 - offset**2), abs=1e-9)
        assert labels[0] == 1
    else:
        assert np.isinf(r[0])  # above the pole's top


def test_pole_cap_and_occlusion_order() -> None:
    wall = (6.0, 0.0, 0.1, 3.0, 0.0, -0.1, 3.0, 0.5)
    world = _world(0.0, boxes=[wall], cylinders=[(3.0, 0.0, 0.2, -0.1, 1.0, 0.9)])
    r, labels, _, _ = _cast(world, (3.0, 0.0, 2.0), [(0.0, 0.0, -1.0)])
    assert r[0] == pytest.approx(1.0) and labels[0] == 1  # the cap, not the ground below
    r, labels, _, _ = _cast(world, (0.0, 0.0, 0.5), [(1.0, 0.0, 0.0)])
    assert r[0] == pytest.approx(2.8) and labels[0] == 1  # the pole in front of the wall
    r, labels, _, _ = _cast(world, (0.0, 0.5, 0.5), [(1.0, 0.0, 0.0)])
    assert r[0] == pytest.approx(5.9) and labels[0] == 1  # the wall behind it


@pytest.fixture(scope="module")
def builtin() -> TerrainWorld:
    return terrain_world()


def test_builtin_world_and_route(builtin: TerrainWorld) -> None:
    assert list(WORLD_NAMES_3D) == list_terrain_worlds()
    assert 100.0 <= builtin.route.length <= 150.0
    s = np.linspace(0, builtin.route.length, 3000)
    assert builtin.footprint_clearance(builtin.route.point(s)) > 1.0
    (x0, y0, _), (x1, y1, _) = builtin.bounds
    assert x1 - x0 >= 40 and y1 - y0 >= 40
    # walls facing several directions: box yaws span more than one axis
    yaws = np.mod(builtin.boxes[:, 4], math.pi)
    assert np.ptp(np.round(yaws, 1)) > 0.5


def test_sweep_labels_times_and_frames(builtin: TerrainWorld) -> None:
    cfg = Sim3dConfig(duration=3.0)
    from surveyor.sim.terrain_drive import drive_terrain

    motion = drive_terrain(builtin, cfg.vehicle, 3.0)
    (sw,) = spinning_sweeps(builtin, motion, cfg.lidar, np.array([2.0]), np.random.default_rng(1))
    assert len(sw.points) > 5000
    assert np.all(np.diff(sw.times) >= 0) and sw.times[0] >= 0 and sw.times[-1] < 0.1
    assert sw.times[-1] > 0.09  # the sweep takes the whole rotation
    ground = sw.labels == 0
    assert 0.1 < ground.mean() < 0.9
    e = sw.endpoints
    gap = e[:, 2] - builtin.height_at(e[:, 0], e[:, 1])
    assert np.abs(gap[ground]).max() < 1e-6  # ground labels lie on the ground
    assert np.all(builtin.inside_obstacle(e[~ground], margin=-1e-6))  # obstacle labels on one
    assert np.all(gap[~ground] > -1e-6)
    # points are in the sensor frame at their own time: back in the world they meet the truth
    poses = motion.matrices_at(2.0 + sw.times, np.asarray(cfg.lidar.offset))
    world_pts = np.einsum("nij,nj->ni", poses[:, :3, :3], sw.points) + poses[:, :3, 3]
    err = np.linalg.norm(world_pts - e, axis=1)
    assert np.median(err) < 0.03 and err.max() < 0.15  # range noise 1.5 cm


def test_motion_distortion_is_the_motion_during_the_sweep() -> None:
    wall = (8.0, 0.0, 0.1, 9.0, 0.0, -1.0, 4.0, 0.5)  # face at x = 7.9
    world = _world(-5.0, boxes=[wall])
    base = dict(rings=1, elevation_min=0.0, elevation_max=0.0, azimuth_step=1.0)
    base |= dict(range_noise=0.0, offset=(0.0, 0.0, 0.0))
    moving = SpinningLidarConfig(**base)
    still = SpinningLidarConfig(**base, motion_distortion=False)
    motion = _straight(speed=10.0)
    rng = np.random.default_rng(0)
    (a,) = spinning_sweeps(world, motion, moving, np.array([0.0]), rng)
    (b,) = spinning_sweeps(world, motion, still, np.array([0.0]), rng)
    ahead_a = a.points[np.argmin(np.abs(np.arctan2(a.points[:, 1], a.points[:, 0])))]
    ahead_b = b.points[np.argmin(np.abs(np.arctan2(b.points[:, 1], b.points[:, 0])))]
    # straight ahead fires half a turn (0.05 s) after the stamp: 0.5 m closer at 10 m/s
    assert ahead_b[0] == pytest.approx(12.9, abs=1e-6)
    assert ahead_a[0] == pytest.approx(12.4, abs=1e-6)
    assert np.all(b.times == 0) and a.times.min() < 0.05 < a.times.max()  # the wall: ahead only
    # a static sensor's sweep has no distortion at all
    (c,) = spinning_sweeps(world, _straight(speed=0.0), moving, np.array([0.0]), rng)
    (d,) = spinning_sweeps(world, _straight(speed=0.0), still, np.array([0.0]), rng)
    np.testing.assert_allclose(c.points, d.points, atol=1e-5)


def test_imu_reads_gravity_tilted_and_the_turn_rate() -> None:
    m = _straight(speed=0.0)
    m.rpy[:, 1] = 0.2  # pitched nose down, at rest
    m.rpy[:, 2] = 0.5 * m.t  # turning on the spot at 0.5 rad/s
    cfg = Imu3dConfig(offset=(0.0, 0.0, 0.0))
    gyro, force = true_imu(m, cfg, np.array([0.3, 0.5]))
    r = se3.quat_to_matrix(se3.from_rpy(0.0, 0.2, 0.15))
    np.testing.assert_allclose(force[0], r.T @ [0, 0, cfg.gravity], atol=1e-6)
    # body rates of a yaw rate about world z seen from a pitched body
    np.testing.assert_allclose(gyro[1], [-0.5 * math.sin(0.2), 0.0, 0.5 * math.cos(0.2)], atol=1e-6)


def test_surface_voxels_of_flat_ground_are_one_layer() -> None:
    world = _world(0.25, n=41)  # [-10, -6]^2
    keys = surface_voxels(world, 0.1)
    assert np.all(keys[:, 2] == 2)
    assert len(keys) == 40 * 40
    box = (-8.0, -8.0, 0.55, 0.55, 0.0, 0.0, 1.05, 0.5)  # on the ground, 1.05 m tall
    keys = surface_voxels(_world(0.25, boxes=[box], n=41), 0.1)
    column = keys[(keys[:, 0] == -86) & (keys[:, 1] == -80)]  # the box's -x side, x = -8.55
    assert sorted(column[:, 2]) == list(range(2, 11))  # from the ground up to the top
    under = keys[(keys[:, 0] == -80) & (keys[:, 1] == -80)]
    assert list(under[:, 2]) == [10]  # the top only: no ground under the box
    assert len(voxel_keys(np.array([[0.01, 0.02, 0.03], [0.04, 0.05, 0.06]]), 0.1)) == 1


class _Tee:
    def __init__(self, writer: Ros2McapWriter) -> None:
        self.writer = writer
        self.clouds: list[PointCloud] = []

    def write(self, topic: str, message, log_time: float | None = None) -> None:  # type: ignore[no-untyped-def]
        if isinstance(message, PointCloud):
            self.clouds.append(message)
        self.writer.write(topic, message, log_time)


def test_mcap_reads_back_with_the_same_points_and_times(
    tmp_path: Path, builtin: TerrainWorld
) -> None:
    cfg = Sim3dConfig(duration=0.6)
    with Ros2McapWriter(tmp_path / "sim.mcap") as writer:
        tee = _Tee(writer)
        result = simulate3d(builtin, cfg, seed=3, sink=tee)
    assert result.counts["/points"] == len(tee.clouds) == len(result.labels) == 6
    assert result.counts["/scan_tilted"] == 24 and result.counts["/imu"] == 121
    with open_log(tmp_path / "sim.mcap") as reader:
        back = [m for _, m in reader.messages(["/points"])]
        topics = {t for t, _ in reader.messages()}
    assert topics == {"/points", "/scan_tilted", "/imu", "/tf_static"}
    assert len(back) == 6
    for sent, got, labels in zip(tee.clouds, back, result.labels, strict=True):
        assert got.stamp == pytest.approx(sent.stamp, abs=1e-6)
        np.testing.assert_array_equal(got.points, sent.points)
        np.testing.assert_array_equal(got.ring, sent.ring)
        assert got.times is not None and sent.times is not None
        np.testing.assert_allclose(got.times, sent.times, atol=1e-7)
        assert len(labels) == len(got.points)
    np.testing.assert_allclose(result.lidar_truth.stamps, [c.stamp for c in tee.clouds])
    # same seed, same points; another seed, other noise
    again = simulate3d(
        builtin, cfg, seed=3, sink=(tee2 := _Tee(Ros2McapWriter(tmp_path / "b.mcap")))
    )
    tee2.writer.close()
    np.testing.assert_array_equal(again.labels[2], result.labels[2])
    np.testing.assert_array_equal(tee2.clouds[2].points, tee.clouds[2].points)


def test_cli_writes_log_truth_labels_and_occupancy(tmp_path: Path) -> None:
    app = typer.Typer()
    sim_cmd.register(app)
    app.command("noop")(lambda: None)
    out = tmp_path / "t"
    r = CliRunner().invoke(
        app,
        ["sim", "terrain", "-o", str(out), "--duration", "0.5", "--set", "tilted.enabled=false"],
    )
    assert r.exit_code == 0, r.output
    assert "/points" in r.output and "true occupied voxels" in r.output
    gt = read_tum(out / "ground_truth.tum")
    base = read_tum(out / "ground_truth_base_link.tum")
    dense = read_tum(out / "ground_truth_dense.tum")
    assert len(dense) == 51 and np.allclose(np.diff(dense.stamps), 0.01, atol=1e-6)
    stamps, labels = read_labels(out / "labels.npz")
    assert len(gt) == len(base) == len(stamps) == len(labels) == 5
    np.testing.assert_allclose(gt.stamps, stamps, atol=1e-6)
    # the LiDAR sits 1.2 m above base_link
    np.testing.assert_allclose(
        np.linalg.norm(gt.positions - base.positions, axis=1), 1.2, atol=1e-6
    )
    occ = read_occupancy(out / "occupancy.npz")
    assert occ.resolution == 0.1 and len(occ.keys) > 100_000
    seen = np.isin(pack_keys(occ.observed_keys), pack_keys(occ.keys))
    assert seen.mean() > 0.99  # what the rays hit lies on the true surfaces
    bad = CliRunner().invoke(app, ["sim", "terrain", "-o", str(tmp_path / "x"), "--robots", "2"])
    assert bad.exit_code == 2 and "3D" in bad.output
