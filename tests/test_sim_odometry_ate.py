"""End to end through the CLI: simulated odometry drifts, more so with more configured noise."""

from __future__ import annotations

import json
from pathlib import Path

from typer.testing import CliRunner

from surveyor.cli.main import app

runner = CliRunner()


def _ate_of_odometry(out: Path, noise: float) -> float:
    r = runner.invoke(
        app,
        [
            "sim",
            "loop",
            "-o",
            str(out),
            "--seed",
            "3",
            "--duration",
            "40",
            "--set",
            f"odometry.wheel_noise={noise}",
            "--set",
            f"odometry.wheel_bias=[0.0, {noise / 10}]",
            "--set",
            "odometry.wheel_scale_error=[0.0, 0.0]",
        ],
    )
    assert r.exit_code == 0, r.output
    r = runner.invoke(
        app, ["trajectory", str(out / "sim.mcap"), "--topic", "/odom", "-o", str(out / "odom.tum")]
    )
    assert r.exit_code == 0, r.output
    r = runner.invoke(
        app,
        [
            "eval",
            "ate",
            str(out / "odom.tum"),
            str(out / "ground_truth.tum"),
            "--align",
            "se2",
            "--max-diff",
            "0.011",
            "--json",
        ],
    )
    assert r.exit_code == 0, r.output
    res = json.loads(r.stdout.strip().splitlines()[-1])
    assert res["used"] > 300 and res["aligned_with"] == "se2"
    return float(res["ate_rmse_m"])


def test_odometry_error_is_nonzero_and_grows_with_noise(tmp_path: Path) -> None:
    low = _ate_of_odometry(tmp_path / "low", 0.005)
    high = _ate_of_odometry(tmp_path / "high", 0.05)
    assert 0.0 < low < high
    assert high > 2 * low


def test_ground_truth_scores_zero_against_itself(tmp_path: Path) -> None:
    out = tmp_path / "gt"
    assert runner.invoke(app, ["sim", "office", "-o", str(out), "--duration", "10"]).exit_code == 0
    gt = str(out / "ground_truth.tum")
    r = runner.invoke(app, ["eval", "ate", gt, gt, "--json"])
    assert r.exit_code == 0
    assert json.loads(r.stdout)["ate_rmse_m"] < 1e-9
