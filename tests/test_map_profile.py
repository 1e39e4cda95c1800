"""`surveyor map` names the profile it chose and why, writes it to the report, and maps with
`--profile none` or a forced profile as asked; keys the user sets win over the profile."""

from __future__ import annotations

import json
from pathlib import Path

import pytest
import yaml
from typer.testing import CliRunner

from surveyor.cli.main import app

runner = CliRunner()


@pytest.fixture(scope="module")
def short_sim(tmp_path_factory: pytest.TempPathFactory) -> Path:
    out = tmp_path_factory.mktemp("profile_sim")
    r = runner.invoke(app, ["sim", "office", "-o", str(out), "--seed", "3", "--set", "duration=15"])
    assert r.exit_code == 0, r.output
    return out / "sim.mcap"


def _map(log: Path, out: Path, *args: str) -> tuple[str, dict, dict]:
    r = runner.invoke(app, ["map", str(log), "-o", str(out), "--quiet", *args])
    assert r.exit_code == 0, r.output
    report = json.loads((out / "report.json").read_text())
    return r.output, report, yaml.safe_load((out / "config.yaml").read_text())


def test_steady_stamps_choose_no_profile_and_say_why(short_sim: Path, tmp_path: Path) -> None:
    output, report, cfg = _map(short_sim, tmp_path / "auto")
    assert "profile none: 0% of the scan stamps on /scan come in bursts" in output
    assert report["profile"] is None and report["profile_keys"] == []
    assert report["profile_reasons"] and "bursts" in report["profile_reasons"][0]
    assert cfg["local_slam"]["without_odometry"]["late_scans"] is False
    assert report["imu_topic"] == "/imu"  # fused with the odometry


def test_a_forced_profile_sets_its_keys_except_the_users(short_sim: Path, tmp_path: Path) -> None:
    output, report, cfg = _map(
        short_sim,
        tmp_path / "forced",
        "--profile",
        "delivery_time_stamps",
        "--set",
        "local_slam.least_squares.translation_weight=8",
    )
    assert "profile delivery_time_stamps: asked for with --profile" in output
    assert report["profile"] == "delivery_time_stamps"
    assert "local_slam.without_odometry.late_scans" in report["profile_keys"]
    assert "local_slam.least_squares.translation_weight" not in report["profile_keys"]
    assert cfg["local_slam"]["without_odometry"]["late_scans"] is True
    assert cfg["input"]["odometry_constraints"] is False
    assert report["imu_topic"] is None  # the profile's fuse_imu: false holds for the topics too
    assert cfg["local_slam"]["least_squares"]["translation_weight"] == 8.0
    assert cfg["local_slam"]["least_squares"]["rotation_weight"] == 10.0


def test_unknown_profile_and_misspelt_key_are_one_line_errors(
    short_sim: Path, tmp_path: Path
) -> None:
    r = runner.invoke(app, ["map", str(short_sim), "-o", str(tmp_path / "a"), "--profile", "fast"])
    assert (
        r.exit_code == 2 and "no profile 'fast'" in r.output and "delivery_time_stamps" in r.output
    )
    r = runner.invoke(
        app,
        [
            "map",
            str(short_sim),
            "-o",
            str(tmp_path / "b"),
            "--set",
            "local_slam.voxel_filtersize=1",
        ],
    )
    assert r.exit_code == 2
    assert "unknown config key local_slam.voxel_filtersize" in r.output
    assert "local_slam.voxel_filter_size" in r.output
