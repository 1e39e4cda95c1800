"""``surveyor map3d`` end to end: a simulated terrain drive (known poses, labels, occupancy)
mapped once per session; bad clouds skipped and counted; given poses; a stop; KITTI sweeps."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest
from typer.testing import CliRunner

from surveyor.cli.main import app
from surveyor.core.messages import LaserScan
from surveyor.core.trajectory import Trajectory
from surveyor.eval.occupancy_compare import cell_keys, occupied_cell_scores
from surveyor.eval.odometry_drift import odometry_drift
from surveyor.io.log_reader import open_log
from surveyor.io.octomap_bt import read_bt
from surveyor.io.ply_files import read_ply
from surveyor.io.sim3d_files import read_labels, read_occupancy
from surveyor.io.tum import read_tum, write_tum
from surveyor.mapping3d.map3d_config import Map3dConfig
from surveyor.pipelines.map3d_job import run_map3d
from tests.room_clouds import pointcloud2, room_cloud, write_clouds

SIM_SECONDS = 12.0


@pytest.fixture(scope="module")
def sim3d(tmp_path_factory: pytest.TempPathFactory) -> Path:
    out = tmp_path_factory.mktemp("sim3d")
    args = ["sim", "terrain", "-o", str(out), "--duration", str(SIM_SECONDS)]
    r = CliRunner().invoke(app, [*args, "--set", "tilted.enabled=false"])
    assert r.exit_code == 0, r.output
    return out


@pytest.fixture(scope="module")
def mapped(sim3d: Path, tmp_path_factory: pytest.TempPathFactory) -> tuple[Path, dict, list]:
    out = tmp_path_factory.mktemp("map3d")
    masks: list[np.ndarray] = []
    run = run_map3d(sim3d / "sim.mcap", out, observer=lambda f, o: masks.append(o.ground_mask))
    return out, run.report, masks


def _relative(traj: Trajectory) -> np.ndarray:
    m = traj.matrices()
    return np.linalg.inv(m[0]) @ m


def test_products_are_written_and_readable(mapped: tuple[Path, dict, list]) -> None:
    out, report, _ = mapped
    for name in ("map.bt", "cloud.ply", "trajectory.tum", "terrain_top.png", "terrain_view.png"):
        assert (out / name).stat().st_size > 0, name
    assert report["scans_mapped"] == len(read_tum(out / "trajectory.tum"))
    assert report["scans_mapped"] >= 10 * SIM_SECONDS - 2
    tree = read_bt(out / "map.bt")
    assert tree.resolution == pytest.approx(0.1) and len(tree.depth) > 1000
    cloud = read_ply(out / "cloud.ply")
    assert len(cloud) == report["cloud_points"] and set(np.unique(cloud.fields["ground"])) == {0, 1}
    with open_log(out / "scan2d.mcap") as r:  # the 2D stack's input: one LaserScan per scan
        scans = [m for _, m in r.messages(["/scan"])]
    assert len(scans) == report["scans_mapped"] and all(isinstance(m, LaserScan) for m in scans)
    assert np.isfinite(scans[-1].ranges).mean() > 0.3


def test_the_lidar_trajectory_follows_the_truth(sim3d: Path, mapped: tuple) -> None:
    out, _, _ = mapped
    est = read_tum(out / "trajectory.tum")
    truth, ok = read_tum(sim3d / "ground_truth.tum").at(est.stamps)
    assert ok.all()
    d = odometry_drift(_relative(est), np.linalg.inv(truth[0]) @ truth, lengths=(10.0,))
    assert d.distance_m > 10.0
    # 10 m segments from a standing start (measured 1.4 %); the full lap, bench-map3d, is
    # held to 1 % over 100 m
    assert d.translation_pct < 2.0
    assert d.end_error_m < 0.3


def test_ground_marks_match_the_labels(sim3d: Path, mapped: tuple) -> None:
    _, _, masks = mapped
    _, labels = read_labels(sim3d / "labels.npz")
    assert len(masks) == len(labels)
    ground = np.concatenate(labels) == 0
    marked = np.concatenate(masks)
    tp = int((ground & marked).sum())
    assert tp / marked.sum() >= 0.95  # precision
    assert tp / ground.sum() >= 0.95  # recall


def test_occupied_cells_match_the_true_occupancy(sim3d: Path, mapped: tuple) -> None:
    out, _, _ = mapped
    occ = read_occupancy(sim3d / "occupancy.npz")
    truth0 = read_tum(sim3d / "ground_truth.tum").matrices()[0]  # the map frame in the world
    tree = read_bt(out / "map.bt")
    lo = tree.log_odds
    fine = (tree.depth == 16) & (lo >= 0)
    centres = (tree.keys[fine].astype(np.float64) - 32768 + 0.5) * tree.resolution
    s = occupied_cell_scores(cell_keys(centres, occ.resolution, truth0), occ.observed_keys)
    # LiDAR odometry alone (no loop closure): 0.1-m cells are shifted by its pose error (about
    # 0.2 m and 1-2° after 12 m here), so end to end the map scores far below the 0.9 it
    # reaches with true poses (next test); measured 0.28
    assert s.f1 >= 0.2, s.summary()


def test_with_true_poses_the_terrain_map_scores_f1_over_0_9(sim3d: Path, tmp_path: Path) -> None:
    occ = read_occupancy(sim3d / "occupancy.npz")
    poses = read_tum(sim3d / "ground_truth_dense.tum")
    run = run_map3d(sim3d / "sim.mcap", tmp_path, poses=poses)
    centres, _ = run.mapper.octree.occupied_centers(depth=16)
    s = occupied_cell_scores(cell_keys(centres, occ.resolution), occ.observed_keys)
    assert s.f1 >= 0.9, s.summary()


def test_given_poses_place_scans_and_refuse_uncovered_stamps(sim3d: Path, tmp_path: Path) -> None:
    truth = read_tum(sim3d / "ground_truth_dense.tum")
    cut = truth.subset(np.flatnonzero(truth.stamps <= truth.stamps[0] + SIM_SECONDS / 4))
    write_tum(tmp_path / "quarter.tum", cut)
    cfg = Map3dConfig.model_validate({"ground": {"enabled": False}})  # the poses are checked
    run = run_map3d(sim3d / "sim.mcap", tmp_path / "out", cfg, read_tum(tmp_path / "quarter.tum"))
    r = run.report
    assert r["pose_source"] == "given trajectory"
    assert r["skipped"]["no pose for the scan"] > 0
    assert r["scans_mapped"] + r["skipped"]["no pose for the scan"] >= 10 * SIM_SECONDS - 2
    got = read_tum(tmp_path / "out" / "trajectory.tum")
    want, _ = cut.at(got.stamps)
    np.testing.assert_allclose(got.matrices(), want, atol=1e-6)


def test_a_stop_writes_what_was_mapped(sim3d: Path, tmp_path: Path) -> None:
    n = {"scans": 0}

    def stop() -> bool:
        n["scans"] += 1
        return n["scans"] >= 20

    run = run_map3d(sim3d / "sim.mcap", tmp_path, Map3dConfig(), stop=stop)
    assert run.report["interrupted"] and run.report["scans_mapped"] == 20
    assert len(read_tum(tmp_path / "trajectory.tum")) == 20 and (tmp_path / "map.bt").exists()


def test_bad_clouds_are_skipped_and_counted(tmp_path: Path) -> None:
    good = [
        pointcloud2(room_cloud(np.array([0.1 * k, 0.0, 1.0]), 0.0), 0.1 * k, extra=k % 2 == 1)
        for k in range(12)
    ]
    nan = np.full((50, 3), np.nan, np.float32)
    some_inf = room_cloud(np.array([1.25, 0.0, 1.0]), 0.0)
    some_inf[::7] = np.inf
    no_z = pointcloud2(room_cloud(np.zeros(3) + [0, 0, 1.0], 0.0), 1.31)
    no_z.fields = [f for f in no_z.fields if f.name != "z"]
    msgs = [*good[:6], pointcloud2(np.empty((0, 3), np.float32), 0.61), pointcloud2(nan, 0.62)]
    msgs += [no_z, pointcloud2(some_inf, 0.63), *good[6:]]
    bag = write_clouds(tmp_path / "bad", msgs)
    r = CliRunner().invoke(app, ["map3d", str(bag), "-o", str(tmp_path / "out"), "--quiet"])
    assert r.exit_code == 0, r.output
    rep = json.loads((tmp_path / "out" / "report.json").read_text())
    assert rep["scans_mapped"] == 13  # 12 good + the one with some inf points
    assert rep["skipped"]["cloud without a finite point"] == 2  # empty and all-NaN
    assert rep["skipped"]["unconvertible message"] == 1  # no z field
    # the inf points of one cloud, and the 50 of the all-NaN one
    assert rep["skipped"]["non-finite points dropped"] == int(np.ceil(len(some_inf) / 7)) + 50
    assert "skipped" in r.output


def test_kitti_sweeps_map(data_dir: Path, tmp_path: Path) -> None:
    folder = data_dir / "3d" / "kitti"
    if not folder.is_dir():
        pytest.skip(f"no KITTI sweeps at {folder}")
    cfg = Map3dConfig.model_validate(  # the trajectory is what is checked: a light map
        {"ground": {"enabled": False}, "terrain": {"insert_max_range": 15.0}}
    )
    run = run_map3d(folder, tmp_path, cfg)
    assert run.report["input_kind"] == "kitti" and run.report["scans_mapped"] == 6
    traj = read_tum(tmp_path / "trajectory.tum")
    assert np.allclose(np.diff(traj.stamps), 0.1)
    # the car drives forward (+x of the Velodyne) about 0.7 m per sweep
    steps = np.diff(traj.positions, axis=0)
    assert np.all(steps[:, 0] > 0.5) and np.all(np.abs(steps[:, 1:]) < 0.2)
