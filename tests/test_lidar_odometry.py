"""LidarOdometry end to end: six KITTI sweeps, and synthetic streets with known motion.

About the KITTI figures: for frames 0-14 of sequence 00 the ground truth advances exactly
0.860 ± 0.001 m and turns 0.118° per frame, a constant-velocity fill-in, while every
registration of the sweeps (ours, kiss-icp, small_gicp's ICP and GICP) finds the car
accelerating from 0.69 to 0.74 m per frame. Against those poses any LiDAR odometry "drifts"
about 17 % of the distance in six frames; so the bound is checked against kiss-icp run on the
same sweeps, and the drift against the poses is checked to be no worse than kiss-icp's.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from surveyor.mapping3d.lidar_odometry import LidarOdometry
from surveyor.mapping3d.lidar_odometry_options import LidarOdometryOptions
from tests.conftest import need
from tests.lidar_scenes import motion, street, sweep


def _kitti(data_dir: Path) -> tuple[list[np.ndarray], np.ndarray]:
    d = data_dir / "3d" / "kitti"
    scans = [
        np.fromfile(need(d / f"{i:06d}.bin"), dtype=np.float32).reshape(-1, 4)[:, :3]
        for i in range(6)
    ]
    rows = np.loadtxt(need(d / "poses_velo_frames000000-000005.DERIVED.txt")).reshape(-1, 3, 4)
    poses = np.tile(np.eye(4), (len(rows), 1, 1))
    poses[:, :3] = rows
    return [s.astype(np.float64) for s in scans], poses


def _path_length(poses: np.ndarray) -> float:
    return float(np.linalg.norm(np.diff(poses[:, :3, 3], axis=0), axis=1).sum())


def _drift(estimate: np.ndarray, reference: np.ndarray) -> float:
    """End-point translation error as a fraction of the reference's path length."""
    end = np.linalg.norm(estimate[-1, :3, 3] - reference[-1, :3, 3])
    return float(end / _path_length(reference))


@pytest.fixture(scope="module")
def kitti_runs(data_dir: Path) -> dict[str, np.ndarray]:
    kiss = pytest.importorskip("kiss_icp.kiss_icp")
    from kiss_icp.config.parser import KISSConfig

    scans, truth = _kitti(data_dir)
    odo = LidarOdometry()
    ours = np.array([odo.register_frame(s) for s in scans])
    config = KISSConfig()
    config.mapping.voxel_size = config.data.max_range / 100.0  # what its loader derives
    config.registration.max_num_threads = 1
    k = kiss.KissICP(config)
    theirs = []
    for s in scans:
        k.register_frame(s, np.zeros(0))
        theirs.append(k.last_pose.copy())
    return {"ours": ours, "kiss": np.array(theirs), "truth": truth, "odo": odo}  # type: ignore[dict-item]


def test_kitti_drift_within_one_percent_of_kiss_icp(kitti_runs: dict) -> None:
    assert _drift(kitti_runs["ours"], kitti_runs["kiss"]) <= 0.01


def test_kitti_drift_against_the_poses_no_worse_than_kiss_icp(kitti_runs: dict) -> None:
    ours = _drift(kitti_runs["ours"], kitti_runs["truth"])
    theirs = _drift(kitti_runs["kiss"], kitti_runs["truth"])
    assert ours <= theirs + 0.01, (ours, theirs)


def test_kitti_ground_truth_is_a_constant_velocity_fill_in(kitti_runs: dict) -> None:
    """Why the poses cannot bound the drift: they move the same to the millimetre each frame,
    where both odometries see the car speed up by more than 3 cm per frame."""
    truth, ours, kiss = kitti_runs["truth"], kitti_runs["ours"], kitti_runs["kiss"]

    def steps(p: np.ndarray) -> np.ndarray:
        return np.linalg.norm(np.diff(p[:, :3, 3], axis=0), axis=1)

    assert np.ptp(steps(truth)) < 0.002
    assert steps(ours)[-1] - steps(ours)[0] > 0.03 and steps(kiss)[-1] - steps(kiss)[0] > 0.03


def test_kitti_diagnostics_describe_each_frame(kitti_runs: dict) -> None:
    odo = kitti_runs["odo"]
    assert [d.index for d in odo.diagnostics] == list(range(6))
    first, last = odo.diagnostics[0], odo.diagnostics[-1]
    assert first.iterations == 0 and first.threshold == 2.0
    assert all(d.converged for d in odo.diagnostics[1:])
    assert last.threshold < first.threshold and 0 < last.correspondences <= last.source_points
    assert last.source_points < last.frame_points < last.input_points
    assert len(odo.last_frame) == last.frame_points
    np.testing.assert_allclose(
        odo.last_frame_in_odom()[0],
        odo.poses[-1][:3, :3] @ odo.last_frame[0] + odo.poses[-1][:3, 3],
    )


WORLD = street(np.random.default_rng(11))


def _run_street(
    step: np.ndarray, frames: int, deskew: bool, seed: int = 12, **kw: object
) -> tuple[np.ndarray, np.ndarray, LidarOdometry]:
    rng = np.random.default_rng(seed)
    odo = LidarOdometry(LidarOdometryOptions(max_range=50.0, deskew=deskew))
    start = motion(-20.0, 0.0, up=1.8)
    pose, truth, est = start.copy(), [], []
    for k in range(frames):
        pts, times = sweep(WORLD, pose, step, rng)
        est.append(odo.register_frame(pts, times, stamp=0.1 * k, **kw))
        truth.append(np.linalg.solve(start, pose))
        pose = pose @ step
    return np.array(est), np.array(truth), odo


def test_a_fast_street_drive_with_deskewing_stays_on_the_truth() -> None:
    """10 m/s and 30 °/s at 10 Hz: deskewed, the error stays at the first (undeskewable)
    sweep's; without deskewing it grows every frame."""
    step = motion(1.0, 3.0)
    est, truth, _ = _run_street(step, 8, deskew=True)
    err = np.linalg.norm(est[:, :3, 3] - truth[:, :3, 3], axis=1)
    raw, _, _ = _run_street(step, 8, deskew=False)
    raw_err = np.linalg.norm(raw[:, :3, 3] - truth[:, :3, 3], axis=1)
    assert err.max() < 0.04 and err[-1] - err[2] < 0.01, err
    assert raw_err[-1] > 2 * err[-1], (raw_err, err)


def test_options_derive_from_the_range_and_check_it() -> None:
    o = LidarOdometryOptions(max_range=30.0)
    assert o.voxel == pytest.approx(0.3) and o.radius == 30.0
    assert LidarOdometryOptions(max_range=30.0, voxel_size=0.5).voxel == 0.5
    assert all(f.description for f in LidarOdometryOptions.model_fields.values())
    with pytest.raises(ValueError):
        LidarOdometryOptions(min_range=120.0)


def test_range_limits_and_bad_input() -> None:
    odo = LidarOdometry(LidarOdometryOptions(min_range=2.0, max_range=10.0, voxel_size=0.1))
    pts = np.array([[1.0, 0, 0], [5.0, 0, 0], [20.0, 0, 0]])
    odo.register_frame(pts)
    assert odo.diagnostics[0].frame_points == 1
    with pytest.raises(ValueError):
        odo.register_frame(np.zeros((5, 2)))
    with pytest.raises(ValueError):
        odo.register_frame(pts, times=np.zeros(2))
