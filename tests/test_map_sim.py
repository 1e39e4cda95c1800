"""2D SLAM on simulated worlds with exact ground truth (the issue's ATE ≤ 0.05 m bound)."""

from __future__ import annotations

import json
from collections.abc import Callable
from pathlib import Path

import numpy as np
import pytest
from typer.testing import CliRunner

from surveyor.cli.main import app
from surveyor.io.map_files import read_map
from surveyor.io.tum import read_tum
from tests.conftest import LogMapper

runner = CliRunner()
Simulate = Callable[[str], Path]


@pytest.fixture(scope="module")
def simulated(tmp_path_factory: pytest.TempPathFactory) -> Simulate:
    """``surveyor sim WORLD --seed 2`` once per world for the module's tests."""
    root = tmp_path_factory.mktemp("sim")
    done: dict[str, Path] = {}

    def sim(world: str) -> Path:
        if world not in done:
            r = runner.invoke(app, ["sim", world, "-o", str(root / world), "--seed", "2"])
            assert r.exit_code == 0, r.output
            done[world] = root / world
        return done[world]

    return sim


def _map_and_score(sim: Path, mapped_log: LogMapper, *extra: str) -> dict:
    """``surveyor map`` on the simulated log (once per session), scored against its truth."""
    out = mapped_log(sim, *extra).out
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
def test_sim_world_maps_within_5cm(simulated: Simulate, mapped_log: LogMapper, world: str) -> None:
    res = _map_and_score(simulated(world), mapped_log)
    assert res["ate_rmse_m"] <= 0.05, res
    rep = res["report"]
    assert rep["loop_closure_constraints"] > 0
    assert rep["nodes"] > 0 and rep["submaps"] >= 2
    grid = res["map"].grid
    known = np.isfinite(grid)
    assert known.mean() > 0.2
    assert (grid[known] > 0.65).sum() > 500  # walls were mapped


def test_laser_only_mapping_works_and_is_reported(
    simulated: Simulate, mapped_log: LogMapper
) -> None:
    res = _map_and_score(simulated("office"), mapped_log, "--no-odometry")
    assert res["report"]["odom_topic"] is None
    # Measured 0.73 m on this seed (odometry-aided: < 0.01 m); the bound catches a lost run.
    assert res["ate_rmse_m"] <= 1.0, res
