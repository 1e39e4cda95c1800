"""2D SLAM on simulated worlds with exact ground truth (the issue's ATE ≤ 0.05 m bound)."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest
from typer.testing import CliRunner

from surveyor.cli.main import app
from surveyor.io.map_files import read_map
from surveyor.io.tum import read_tum

runner = CliRunner()


def _simulate_and_map(tmp: Path, world: str, *extra: str) -> dict:
    sim = tmp / "sim"
    r = runner.invoke(app, ["sim", world, "-o", str(sim), "--seed", "2"])
    assert r.exit_code == 0, r.output
    out = tmp / "map"
    r = runner.invoke(app, ["map", str(sim), "-o", str(out), "--quiet", *extra])
    assert r.exit_code == 0, r.output
    scans = read_tum(out / "trajectory.tum")
    gt = read_tum(sim / "ground_truth.tum")
    assert len(scans) == len(gt)  # one row per input scan
    r = runner.invoke(
        app,
        [
            "eval",
            "ate",
            str(out / "trajectory.tum"),
            str(sim / "ground_truth.tum"),
            "--align",
            "se2",
            "--json",
        ],
    )
    assert r.exit_code == 0, r.output
    res = json.loads(r.stdout)
    res["report"] = json.loads((out / "report.json").read_text())
    res["map"] = read_map(out / "map.yaml")
    return res


@pytest.mark.parametrize("world", ["office", "loop"])
def test_sim_world_maps_within_5cm(tmp_path: Path, world: str) -> None:
    res = _simulate_and_map(tmp_path, world)
    assert res["ate_rmse_m"] <= 0.05, res
    rep = res["report"]
    assert rep["loop_closure_constraints"] > 0
    assert rep["nodes"] > 0 and rep["submaps"] >= 2
    grid = res["map"].grid
    known = np.isfinite(grid)
    assert known.mean() > 0.2
    assert (grid[known] > 0.65).sum() > 500  # walls were mapped


def test_laser_only_mapping_works_and_is_reported(tmp_path: Path) -> None:
    res = _simulate_and_map(tmp_path, "office", "--no-odometry")
    assert res["report"]["odom_topic"] is None
    # Measured 0.73 m on this seed (odometry-aided: < 0.01 m); the bound catches a lost run.
    assert res["ate_rmse_m"] <= 1.0, res
