"""``surveyor odometry`` end to end: real Jackal log, simulated Ackermann run, bad input."""

from __future__ import annotations

import json
from pathlib import Path

import pytest
from typer.testing import CliRunner

from surveyor.cli.main import app
from surveyor.io.tum import read_tum
from tests.conftest import need

runner = CliRunner()


def test_jackal_log_runs_with_expected_counts(tmp_path: Path, data_dir: Path) -> None:
    bag = need(data_dir / "fusion" / "jackal_imu_odom.bag")
    out = tmp_path / "jackal"
    r = runner.invoke(app, ["odometry", str(bag), "-o", str(out), "--quiet"])
    assert r.exit_code == 0, r.output
    rep = json.loads((out / "report.json").read_text())
    odom = "/jackal_velocity_controller/odom"
    assert rep["messages_read"] == {"/imu/data": 3061, odom: 3060}
    assert rep["messages_used"] == {"/imu/data": 3061, odom: 3060}
    assert rep["messages_skipped"] == {}
    assert rep["topics_used"] == [odom, "/imu/data"]
    assert set(rep["gate_rejections"]["odom"]) >= {"wheel", "imu_yaw_rate", "zero_velocity"}
    assert "gps_error" not in rep
    # the Jackal stands still for its first second: its gyro bias (~0.04 rad/s) is found then
    assert rep["rest_gyro_bias"]["rest_samples"] > 30
    assert 0.02 < rep["rest_gyro_bias"]["rad_s"] < 0.06
    for name in ("wheel", "imu_aided", "fused"):
        assert len(read_tum(out / f"{name}.tum")) == 3060
    assert (out / "config.yaml").exists()
    assert not (out / "odometry.png").exists()
    # a log without GPS cannot be compared with GPS: one line, exit 2
    r = runner.invoke(app, ["odometry", str(bag), "-o", str(out), "--quiet", "--gps"])
    assert r.exit_code == 2
    assert "no NavSatFix topic" in r.output


def test_simulated_ackermann_run_through_wheel_states(tmp_path: Path) -> None:
    sim = tmp_path / "sim"
    r = runner.invoke(
        app,
        [
            "sim",
            "loop",
            "-o",
            str(sim),
            "--duration",
            "40",
            "--set",
            "robot.kind=ackermann",
            "--set",
            "lidar.enabled=false",
            "--set",
            "gps.enabled=true",
        ],
    )
    assert r.exit_code == 0, r.output
    out = tmp_path / "odo"
    args = ["odometry", str(sim), "-o", str(out), "--quiet", "--gps", "--filter", "ukf"]
    # raw speed + steering through the WheelOdometer instead of the sim's /odom
    r = runner.invoke(app, [*args, "--odom-topic", "/wheel_state"])
    assert r.exit_code == 0, r.output
    rep = json.loads((out / "report.json").read_text())
    assert rep["filter"] == "ukf"
    assert rep["topics"]["odometry_kind"] == "WheelState"
    assert rep["messages_read"] == {"/wheel_state": 2001, "/imu": 4001, "/gps/fix": 201}
    assert rep["messages_used"]["/wheel_state"] == 2000  # the first only starts the odometer
    gps = rep["gps_error"]
    assert gps["fixes_used"] == 201 and gps["fixes_dropped"] == {}
    for name in ("wheel", "imu_aided", "fused"):
        assert set(gps[name]) >= {"mean_m", "max_m", "std_m"}
        # 40 s of odometry drift less than the sim's 0.5 m GPS noise: all near that noise
        assert 0.3 < gps[name]["mean_m"] < 1.0
    assert (out / "odometry.png").stat().st_size > 10_000
    assert len(read_tum(out / "fused.tum")) == 2000


@pytest.mark.parametrize(
    ("extra", "message"),
    [
        (["--set", "filter.kind=pf"], "filter.kind"),
        (["--odom-topic", "/nope"], "/nope"),
        (["--set", "bogus.key=1"], "bogus"),
    ],
)
def test_bad_options_give_one_line(tmp_path: Path, data_dir: Path, extra: list, message: str):
    bag = need(data_dir / "fusion" / "jackal_imu_odom.bag")
    r = runner.invoke(app, ["odometry", str(bag), "-o", str(tmp_path / "x"), "--quiet", *extra])
    assert r.exit_code == 2, r.output
    assert message in r.output and "Traceback" not in r.output


def test_missing_input_is_one_line(tmp_path: Path) -> None:
    r = runner.invoke(app, ["odometry", str(tmp_path / "none.bag"), "-o", str(tmp_path / "o")])
    assert r.exit_code == 2
    assert "no such file" in r.output
