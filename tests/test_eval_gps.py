"""``surveyor eval gps TRAJECTORY LOG``: any trajectory against a log's GPS fixes (local ENU,
SE(2)-aligned over the time-matched pairs): synthetic tracks, a simulated log with GPS, the real
Husky bag."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest
from typer.testing import CliRunner

from surveyor.cli.main import app
from surveyor.core import se2
from surveyor.core.trajectory import Trajectory
from surveyor.eval.gps_error import gps_error
from surveyor.io.tum import read_tum, write_tum
from surveyor.odometry.gps_enu import GpsTrack
from tests.conftest import need

runner = CliRunner()


def _track(stamps: np.ndarray, en: np.ndarray) -> GpsTrack:
    enu = np.column_stack([en, np.zeros(len(en))])
    return GpsTrack(stamps, enu, np.full(len(stamps), np.nan), (48.0, 11.0, 500.0))


def _path(n: int = 400) -> tuple[np.ndarray, np.ndarray]:
    t = np.linspace(0.0, 100.0, n)
    poses = np.column_stack([10 * np.cos(t / 16), 6 * np.sin(t / 8), t / 16 + np.pi / 2])
    return t, poses


def test_rigid_copy_of_the_track_has_no_error_and_the_transform_is_found() -> None:
    t, poses = _path()
    tf = np.array([12.0, -3.0, 0.8])  # trajectory frame → ENU
    track = _track(t[::4] + 0.01, se2.transform_points(tf, poses[::4, :2]))
    # the fixes fall between poses: interpolation, not nearest pose
    res = gps_error(Trajectory.from_se2(t, poses), track)
    table = res.table()
    assert set(table) == {"mean_m", "max_m", "std_m", "fixes"}
    assert table["fixes"] == 100
    assert table["max_m"] < 0.01
    np.testing.assert_allclose(res.comparison.transform, tf, atol=1e-3)
    np.testing.assert_allclose(res.path_enu, se2.transform_points(tf, poses[:, :2]), atol=1e-2)


def test_a_bent_trajectory_shows_its_error_over_time() -> None:
    t, poses = _path()
    track = _track(t, poses[:, :2])
    bent = poses.copy()
    bent[200:, 1] += 2.0  # a 2 m jump halfway: no rigid fit removes it
    res = gps_error(Trajectory.from_se2(t, bent), track)
    s = res.summary()
    assert 0.7 < s["mean_m"] < 1.3  # both halves about 1 m off after the best fit
    assert s["max_m"] > s["mean_m"] and s["fixes"] == 400 and s["fixes_unmatched"] == 0
    # unaligned ("none"): the trajectory taken as already in ENU
    assert gps_error(Trajectory.from_se2(t, poses), track, "none").table()["max_m"] < 1e-9


def test_fixes_outside_the_trajectory_are_unmatched() -> None:
    t, poses = _path()
    track = _track(np.concatenate([t, t[-1] + 1 + t[:10]]), np.vstack([poses[:, :2]] * 2)[:410])
    res = gps_error(Trajectory.from_se2(t, poses), track)
    assert res.table()["fixes"] == 400 and res.summary()["fixes_unmatched"] == 10


@pytest.fixture(scope="module")
def gps_sim(tmp_path_factory: pytest.TempPathFactory) -> Path:
    """A simulated office run with GPS (0.5 m noise per axis, map x axis 40° from east)."""
    out = tmp_path_factory.mktemp("sim_gps") / "sim"
    args = ["sim", "office", "-o", str(out), "--seed", "3", "--duration", "40"]
    args += ["--set", "gps.enabled=true", "--set", "gps.heading=0.7"]
    r = runner.invoke(app, args)
    assert r.exit_code == 0, r.output
    return out


def test_simulated_ground_truth_against_its_gps(gps_sim: Path, tmp_path: Path) -> None:
    gt = gps_sim / "ground_truth.tum"
    r = runner.invoke(app, ["eval", "gps", str(gt), str(gps_sim), "--json", "-o", str(tmp_path)])
    assert r.exit_code == 0, r.output
    s = json.loads(r.stdout)
    # the truth is off by the GPS noise only: Rayleigh mean 0.5 m · √(π/2) = 0.63 m
    assert 0.5 < s["mean_m"] < 0.76, s
    assert s["fixes"] >= 190 and s["fixes_unmatched"] == 0
    assert abs(s["transform_xy_yaw"][2] - 0.7) < 0.02  # the map's heading in ENU
    assert (tmp_path / "gps_error.png").stat().st_size > 10_000
    assert json.loads((tmp_path / "gps_error.json").read_text()) == s
    # the table (no --json): mean, max, std, fixes
    r = runner.invoke(app, ["eval", "gps", str(gt), str(gps_sim)])
    assert r.exit_code == 0, r.output
    for key in ("mean_m", "max_m", "std_m", "fixes"):
        assert key in r.output
    # a trajectory drifting in heading (1°/s) is worse against the same fixes
    traj = read_tum(gt)
    p = traj.se2()
    drift = np.radians(1.0) * (traj.stamps - traj.stamps[0])
    bad = tmp_path / "drift.tum"
    write_tum(bad, Trajectory.from_se2(traj.stamps, se2.compose(np.zeros(3), _spin(p, drift))))
    r = runner.invoke(app, ["eval", "gps", str(bad), str(gps_sim), "--json"])
    assert r.exit_code == 0, r.output
    assert json.loads(r.stdout)["mean_m"] > s["mean_m"] + 0.3


def _spin(poses: np.ndarray, yaw: np.ndarray) -> np.ndarray:
    """Each pose rotated about the origin by its own angle."""
    c, s = np.cos(yaw), np.sin(yaw)
    x, y = poses[:, 0], poses[:, 1]
    return np.column_stack([c * x - s * y, s * x + c * y, poses[:, 2] + yaw])


def test_log_without_gps_is_one_line(tmp_path: Path) -> None:
    sim = tmp_path / "sim"
    r = runner.invoke(app, ["sim", "corridor", "-o", str(sim), "--duration", "3"])
    assert r.exit_code == 0, r.output
    r = runner.invoke(app, ["eval", "gps", str(sim / "ground_truth.tum"), str(sim)])
    assert r.exit_code == 2 and "no NavSatFix topic" in r.output


def test_husky_odometry_against_its_gps(tmp_path: Path, data_dir: Path) -> None:
    """The real Husky bag: `surveyor odometry`'s fused trajectory scored by `eval gps` gives the
    figures `surveyor odometry --gps` reports for it (the same comparison)."""
    bag = need(data_dir / "fusion" / "husky_imu_odom_gps.bag")
    out = tmp_path / "husky"
    r = runner.invoke(app, ["odometry", str(bag), "-o", str(out), "--quiet", "--gps"])
    assert r.exit_code == 0, r.output
    want = json.loads((out / "report.json").read_text())["gps_error"]["fused"]
    r = runner.invoke(
        app, ["eval", "gps", str(out / "fused.tum"), str(bag), "--json", "-o", str(out)]
    )
    assert r.exit_code == 0, r.output
    got = json.loads(r.stdout)
    for key in ("mean_m", "max_m", "std_m"):
        assert got[key] == pytest.approx(want[key], rel=1e-9), key
    assert got["fixes"] == want["fixes"] > 900
    assert got["mean_m"] < 10.0  # outdoors, ~400 s of wheel + IMU odometry
    assert (out / "gps_error.png").exists()
