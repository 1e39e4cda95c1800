"""LiDAR + IMU without wheel odometry: the gyro turns local SLAM's prediction
(mapping.imu_rotation), measured against LiDAR only on a simulated run."""

from __future__ import annotations

import json
import math
from pathlib import Path

import numpy as np
import pytest
from typer.testing import CliRunner

from surveyor.cli.main import app
from surveyor.core.messages import Imu
from surveyor.eval.ate import ate
from surveyor.eval.choices import Alignment
from surveyor.io.tum import read_tum
from surveyor.mapping.imu_rotation import GyroYaw

runner = CliRunner()


def _imu(t: float, rate: float, virtual: bool = False) -> Imu:
    return Imu(t, "imu", np.array([0.0, 0.0, rate]), np.array([0.0, 0.0, 9.8]), None, virtual)


def test_gyro_yaw_integrates_and_learns_its_bias_from_matched_headings() -> None:
    g = GyroYaw(bias_window=1.0)
    bias, t = 0.02, np.arange(0.0, 60.0, 0.01)
    true_rate = 0.5 * np.sin(t / 3.0)
    heading = np.concatenate([[0.0], np.cumsum(0.5 * (true_rate[1:] + true_rate[:-1]) * 0.01)])
    for k, tk in enumerate(t):
        g.add(_imu(float(tk), float(true_rate[k] + bias)))
        if k % 10 == 0:  # a scan every 0.1 s, matched exactly
            g.add_matched_heading(float(tk), math.remainder(float(heading[k]), 2 * math.pi))
    assert g.bias == pytest.approx(bias, abs=1e-4)
    k0, k1 = 5000, 5010
    turn = g.yaw_between(float(t[k0]), float(t[k1]))
    assert turn == pytest.approx(heading[k1] - heading[k0], abs=1e-5)
    assert g.yaw_between(-5.0, 1.0) is None  # before the first sample: not covered
    g.add(_imu(70.0, 0.0, virtual=True))  # virtual messages carry no rate
    assert g.skipped == 1


def test_gyro_yaw_projects_on_the_measured_up_axis() -> None:
    """An IMU mounted with y up (the Husky's): the rate about y is the yaw rate."""
    g = GyroYaw()
    for k in range(200):
        g.add(Imu(k * 0.01, "imu", np.array([0.0, 0.3, 0.0]), np.array([0.0, 9.8, 0.0])))
    assert g.yaw_between(0.5, 1.5) == pytest.approx(0.3, abs=1e-9)


# Fast turns (2.5 rad/s) and a 180-beam LiDAR, 30 s of the office: the scan-to-scan rotation
# the laser alone must find is large. The IMU run levels nothing (use_imu_gravity_alignment
# off), so the difference between the runs is the gyro's rotation prediction alone.
SIM = ["--seed", "1", "--duration", "30", "--set", "robot.max_yaw_rate=2.5"]
SIM += ["--set", "robot.max_yaw_accel=8", "--set", "lidar.beams=180"]
RUNS = {
    "lidar": ["--no-odometry", "--no-imu"],
    "lidar_imu": ["--no-odometry", "--set", "local_slam.use_imu_gravity_alignment=false"],
}


@pytest.fixture(scope="module")
def runs(tmp_path_factory: pytest.TempPathFactory) -> dict[str, Path]:
    root = tmp_path_factory.mktemp("lidar_imu")
    r = runner.invoke(app, ["sim", "office", "-o", str(root / "sim"), *SIM])
    assert r.exit_code == 0, r.output
    out = {"sim": root / "sim"}
    for name, args in RUNS.items():
        r = runner.invoke(app, ["map", str(root / "sim"), "-o", str(root / name), "--quiet", *args])
        assert r.exit_code == 0, r.output
        out[name] = root / name
    return out


def test_report_names_the_prediction_source(runs: dict[str, Path]) -> None:
    lidar = json.loads((runs["lidar"] / "report.json").read_text())
    imu = json.loads((runs["lidar_imu"] / "report.json").read_text())
    assert lidar["prediction"] == {"source": "constant_velocity"}
    assert lidar["imu_topic"] is None
    p = imu["prediction"]
    assert p["source"] == "imu_rotation" and imu["imu_topic"] == "/imu"
    assert p["scans_turned_by_gyro"] >= imu["scans_used"] - 1
    # the simulated gyro's z bias is 0.001 rad/s
    assert p["gyro_bias_rad_s"] == pytest.approx(0.001, abs=5e-4)


def test_heading_rms_lower_with_the_imu(runs: dict[str, Path]) -> None:
    gt = read_tum(runs["sim"] / "ground_truth.tum")
    res = {k: ate(read_tum(runs[k] / "trajectory.tum"), gt, Alignment.SE2) for k in RUNS}
    rot = {k: r.summary()["rot_rmse_deg"] for k, r in res.items()}
    # measured: 0.74° LiDAR only, 0.50° with the gyro (ATE 0.04 m vs 0.12 m on this run)
    assert rot["lidar_imu"] < 0.85 * rot["lidar"], rot
