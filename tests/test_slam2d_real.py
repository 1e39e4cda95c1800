"""2D SLAM on a real Freiburg-benchmark log, scored by the relation metric (accuracy bound)."""

from __future__ import annotations

import json
from pathlib import Path

from typer.testing import CliRunner

from surveyor.cli.main import app
from tests.conftest import LogMapper, need

runner = CliRunner()


def _relations(trajectory: Path, relations: Path) -> dict:
    r = runner.invoke(app, ["eval", "relations", str(trajectory), str(relations), "--json"])
    assert r.exit_code == 0, r.output
    return json.loads(r.stdout)


def test_aces_maps_within_the_must_bound(data_dir: Path, mapped_log: LogMapper) -> None:
    rel = need(data_dir / "slam2d" / "aces.relations")
    run = mapped_log(need(data_dir / "slam2d" / "aces.sort.bag"))
    report = run.report
    assert report["scans_used"] == report["scans_read"] == 7374
    res = _relations(run.out / "trajectory.tum", rel)
    assert res["missing"] == 0
    assert res["abs_trans_mean_m"] <= 0.044, res  # issue #3's bound; Cartographer: 0.0375
    assert res["abs_rot_mean_deg"] <= 1.0, res


def test_fr079_at_the_laser_beats_cartographer_and_refinement_helps(
    data_dir: Path, mapped_log: LogMapper
) -> None:
    """fr079's relations are laser poses (the laser is 0.04 m off base_link), so it is scored at
    the laser too; and the final refinement must improve on the pose graph's trajectory."""
    log = need(data_dir / "slam2d" / "fr079.sort.bag")
    rel = need(data_dir / "slam2d" / "fr079.relations")
    run = mapped_log(log)
    refined = _relations(run.out / "scan_poses.tum", rel)
    graph = _relations(run.out / "scan_poses_graph.tum", rel)  # the pose graph's, unrefined
    assert refined["missing"] == 0
    assert refined["abs_trans_mean_m"] <= 0.0452, refined  # Cartographer's published 0.0452
    assert refined["abs_trans_mean_m"] < graph["abs_trans_mean_m"] - 0.002, (refined, graph)
    assert refined["abs_rot_mean_deg"] <= 0.538, refined  # Cartographer: 0.538°
