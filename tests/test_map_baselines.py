"""``surveyor map --method hector|odometry``: the baselines write the products graph SLAM does."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest
from typer.testing import CliRunner

from surveyor.cli.main import app
from surveyor.io.map_files import read_map
from surveyor.io.tum import read_tum
from tests.conftest import LogMapper

runner = CliRunner()
# What every method writes; graph SLAM adds its saved state (state.npz, for localization) and
# the pose graph's poses before the refinement (scan_poses_graph.tum).
PRODUCTS = {
    "config.yaml",
    "map.yaml",
    "map.pgm",
    "map.png",
    "trajectory.tum",
    "scan_poses.tum",
    "report.json",
}
# graph SLAM only: its saved state, its graph poses, and the MCAP of its run (the baselines
# write no run.mcap yet)
GRAPH_ONLY = {"state.npz", "scan_poses_graph.tum", "run.mcap"}


@pytest.fixture(scope="module")
def sim(tmp_path_factory: pytest.TempPathFactory) -> Path:
    out = tmp_path_factory.mktemp("sim") / "office"
    r = runner.invoke(app, ["sim", "office", "-o", str(out), "--seed", "3", "--duration", "25"])
    assert r.exit_code == 0, r.output
    return out


def _ate(traj: Path, truth: Path) -> float:
    r = runner.invoke(app, ["eval", "ate", str(traj), str(truth), "--align", "se2", "--json"])
    assert r.exit_code == 0, r.output
    return float(json.loads(r.stdout)["ate_rmse_m"])


@pytest.mark.parametrize("method", ["hector", "odometry"])
def test_baseline_writes_the_products_graph_does(
    sim: Path, mapped_log: LogMapper, method: str
) -> None:
    graph = mapped_log(sim).out
    base = mapped_log(sim, "--method", method)
    graph_files = {p.name for p in graph.iterdir()}
    base_files = {p.name for p in base.out.iterdir()}
    assert graph_files >= PRODUCTS
    assert base_files == graph_files - GRAPH_ONLY
    report = base.report
    assert report["method"] == method
    assert json.loads((graph / "report.json").read_text())["method"] == "graph"
    assert report["scans_used"] == len(read_tum(graph / "trajectory.tum"))
    for name in ("trajectory.tum", "scan_poses.tum"):
        a, b = read_tum(graph / name), read_tum(base.out / name)
        np.testing.assert_array_equal(a.stamps, b.stamps)
    occ = read_map(base.out / "map.yaml")
    assert occ.resolution == pytest.approx(0.05)
    assert np.isfinite(occ.grid).sum() > 1000
    assert 0 < report["scans_inserted"] < report["scans_used"]
    assert f"{method}:" in base.output


def test_hector_follows_the_simulated_drive(sim: Path, mapped_log: LogMapper) -> None:
    """A short drive: Hector (no odometry) within a few cm of the truth, like graph SLAM."""
    base = mapped_log(sim, "--method", "hector").out
    ate = _ate(base / "trajectory.tum", sim / "ground_truth.tum")
    assert ate < 0.05, ate


def test_hector_options_only_with_hector(sim: Path, tmp_path: Path) -> None:
    args = ["map", str(sim), "-o", str(tmp_path / "x"), "--quiet"]
    r = runner.invoke(app, [*args, "--set", "hector.levels=2"])
    assert r.exit_code != 0 and "--method hector only" in r.output
    r = runner.invoke(app, [*args, "--method", "hector", "--set", "hector.nope=1"])
    assert r.exit_code != 0 and "nope" in r.output
    r = runner.invoke(app, [*args, "--method", "slam"])
    assert r.exit_code != 0 and "one of graph, hector, odometry" in r.output
