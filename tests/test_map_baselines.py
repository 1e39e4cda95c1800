"""``surveyor map --method hector|odometry``: the baselines write the products graph SLAM does."""

from __future__ import annotations

import json
from collections import Counter
from pathlib import Path

import numpy as np
import pytest
from PIL import Image
from rosbags.typesys import Stores, get_typestore
from typer.testing import CliRunner

from surveyor.cli.main import app
from surveyor.io.map_files import read_map
from surveyor.io.tum import read_tum
from tests.conftest import MAP_MCAP_SCHEMAS, LogMapper, mcap_messages

runner = CliRunner()
TYPES = get_typestore(Stores.ROS2_HUMBLE)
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
# graph SLAM only: its saved state and its graph poses (every method writes run.mcap)
GRAPH_ONLY = {"state.npz", "scan_poses_graph.tum"}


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


@pytest.mark.parametrize("method", ["hector", "odometry"])
def test_baseline_writes_the_viewing_products_graph_does(
    sim: Path, mapped_log: LogMapper, method: str
) -> None:
    """run.mcap (valid, the standard schemas, /map, /scan, /tf, /trajectory of the baseline's
    own poses) and map.png with overlays; --no-mcap and --plain-map are honoured alike."""
    base = mapped_log(sim, "--method", method)
    msgs = mcap_messages(base.out / "run.mcap")
    assert {t: s for t, s, *_ in msgs} == MAP_MCAP_SCHEMAS
    counts = Counter(t for t, *_ in msgs)
    n = base.report["scans_used"]
    assert counts["/tf"] == counts["/scan"] == n == len(base.trajectory())
    assert counts["/map"] == counts["/tf_static"] == counts["/trajectory"] == 1
    # /trajectory is this method's trajectory, not graph SLAM's
    path = next(m for m in msgs if m[0] == "/trajectory")
    poses = TYPES.deserialize_cdr(path[2], path[1]).poses
    xy = np.array([[p.pose.position.x, p.pose.position.y] for p in poses])
    np.testing.assert_allclose(xy, base.trajectory().se2()[:, :2], atol=1e-4)
    plain = mapped_log(sim, "--method", method, "--no-mcap", "--plain-map").out
    assert not (plain / "run.mcap").exists()
    overlay, bare = Image.open(base.out / "map.png"), Image.open(plain / "map.png")
    assert overlay.size != bare.size  # the figure (axes, margins) vs one pixel per cell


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
