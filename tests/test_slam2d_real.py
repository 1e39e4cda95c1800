"""2D SLAM on a real Freiburg-benchmark log, scored by the relation metric (accuracy bound)."""

from __future__ import annotations

import json
from pathlib import Path

from typer.testing import CliRunner

from surveyor.cli.main import app
from tests.conftest import need

runner = CliRunner()


def test_aces_maps_within_the_must_bound(data_dir: Path, tmp_path: Path) -> None:
    log = need(data_dir / "slam2d" / "aces.sort.bag")
    rel = need(data_dir / "slam2d" / "aces.relations")
    out = tmp_path / "aces"
    r = runner.invoke(app, ["map", str(log), "-o", str(out), "--quiet"])
    assert r.exit_code == 0, r.output
    report = json.loads((out / "report.json").read_text())
    assert report["scans_used"] == report["scans_read"] == 7374
    r = runner.invoke(app, ["eval", "relations", str(out / "trajectory.tum"), str(rel), "--json"])
    assert r.exit_code == 0, r.output
    res = json.loads(r.stdout)
    assert res["missing"] == 0
    assert res["abs_trans_mean_m"] <= 0.044, res  # issue #3's bound; Cartographer: 0.0375
    assert res["abs_rot_mean_deg"] <= 1.0, res
