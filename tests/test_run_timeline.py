"""The mapping run's timeline (report.json ``timeline``): a short simulated drive through
``surveyor map``, and what the recorder samples. No timing assertions: only that the series is
there, consistent and grows with the run."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest
from typer.testing import CliRunner

from surveyor.cli.main import app
from surveyor.mapping.map_config import MapConfig
from surveyor.pipelines.map_job import map_log
from surveyor.pipelines.run_timeline import RunTimeline, resident_bytes

runner = CliRunner()


@pytest.fixture(scope="module")
def short_drive(tmp_path_factory: pytest.TempPathFactory) -> Path:
    out = tmp_path_factory.mktemp("sim") / "office"
    r = runner.invoke(app, ["sim", "office", "-o", str(out), "--duration", "25"])
    assert r.exit_code == 0, r.output
    return out / "sim.mcap"


def test_map_report_has_a_sane_timeline(short_drive: Path, tmp_path: Path) -> None:
    res = map_log(short_drive, tmp_path, MapConfig(), timeline_every=40)
    tl = json.loads((tmp_path / "report.json").read_text())["timeline"]
    assert tl == json.loads(json.dumps(res.report["timeline"]))
    assert tl["every_scans"] == 40
    n = len(tl["scans"])
    assert n >= 5  # 250 scans every 40, and the end
    assert all(len(tl[c]) == n for c in RunTimeline.COLUMNS)
    scans = np.array(tl["scans"])
    assert np.all(np.diff(scans) > 0)
    assert scans[-1] == res.report["scans_used"]
    for col in ("log_seconds", "wall_seconds", "cpu_seconds", "nodes", "submaps", "constraints"):
        assert np.all(np.diff(tl[col]) >= 0), col
    assert tl["log_seconds"][-1] == pytest.approx(res.report["log_seconds"])
    assert tl["nodes"][-1] == res.report["nodes"]
    assert min(tl["rss_bytes"]) > 10 * 2**20  # a Python process with numpy: tens of MB at least
    assert tl["finish_wall_seconds"] >= tl["wall_seconds"][-1]
    assert tl["finish_rss_bytes"] > 0
    # The map's bytes: grids and scans held from the first sample on, nodes' points growing.
    assert tl["submap_grid_bytes"][-1] > 0
    assert tl["scan_bytes"][-1] > tl["scan_bytes"][0] > 0
    assert np.all(np.diff(tl["node_bytes"]) >= 0) and tl["node_bytes"][-1] > 0


def test_timeline_off_leaves_it_out(short_drive: Path, tmp_path: Path) -> None:
    res = map_log(short_drive, tmp_path, MapConfig(), timeline_every=0)
    assert res.report["timeline"] is None


def test_recorder_samples_every_n_scans_without_a_builder() -> None:
    tl = RunTimeline(every=10)
    for k in range(1, 36):
        tl(k, 0.1 * k)
    assert [row[0] for row in tl.rows] == [10, 20, 30]
    assert resident_bytes() > 0
    assert tl.to_report()["nodes"] == [0, 0, 0]
