"""``surveyor sim``: outputs, reproducibility by seed, config handling, one-line errors."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import typer
import yaml
from typer.testing import CliRunner

from surveyor.cli import sim_cmd
from surveyor.core.config import load_config
from surveyor.io.tum import read_tum
from surveyor.sim.config import SimConfig
from surveyor.sim.geometry import min_distance_to_segments
from surveyor.sim.worlds import get_world

app = typer.Typer()
sim_cmd.register(app)
app.command("noop")(lambda: None)  # a second command keeps "sim" a sub-command
runner = CliRunner()


def _run(*args: str):
    return runner.invoke(app, ["sim", *args])


def test_sim_writes_log_truth_and_config(tmp_path: Path) -> None:
    out = tmp_path / "run"
    r = _run(
        "office", "-o", str(out), "--seed", "7", "--duration", "12", "--set", "lidar.beams=180"
    )
    assert r.exit_code == 0, r.output
    assert "/scan" in r.output and "path" in r.output
    gt = read_tum(out / "ground_truth.tum")
    assert len(gt) == 121  # one pose per scan, 10 Hz for 12 s
    np.testing.assert_allclose(np.diff(gt.stamps), 0.1, atol=1e-6)
    cfg = load_config(SimConfig, out / "sim_config.yaml")
    assert cfg.lidar.beams == 180 and cfg.duration == 12.0
    assert (out / "sim.mcap").stat().st_size > 10_000


def test_same_seed_gives_byte_identical_outputs(tmp_path: Path) -> None:
    outs = []
    for name, seed in [("a", "1"), ("b", "1"), ("c", "2")]:
        out = tmp_path / name
        assert _run("loop", "-o", str(out), "--seed", seed, "--duration", "5").exit_code == 0
        outs.append(out)
    a, b, c = outs
    assert (a / "ground_truth.tum").read_bytes() == (b / "ground_truth.tum").read_bytes()
    assert (a / "sim.mcap").read_bytes() == (b / "sim.mcap").read_bytes()
    assert (a / "sim.mcap").read_bytes() != (c / "sim.mcap").read_bytes()


def test_config_file_and_errors(tmp_path: Path) -> None:
    conf = tmp_path / "c.yaml"
    conf.write_text("robot:\n  kind: ackermann\nlidar:\n  rate: 5\nduration: 4\n")
    r = _run("loop", "-o", str(tmp_path / "o"), "--config", str(conf))
    assert r.exit_code == 0, r.output
    assert "/wheel_state" in r.output
    assert len(read_tum(tmp_path / "o" / "ground_truth.tum")) == 21
    bad = _run("atlantis", "-o", str(tmp_path / "x"))
    assert bad.exit_code == 2 and "unknown world" in bad.output
    bad = _run("office", "-o", str(tmp_path / "x"), "--set", "lidar.beamz=3")
    assert bad.exit_code == 2 and "lidar.beamz" in bad.output


def test_obstacles_kidnap_and_ackermann_through_the_cli(tmp_path: Path) -> None:
    out = tmp_path / "run"
    r = _run(
        "office",
        "-o",
        str(out),
        "--seed",
        "4",
        "--duration",
        "30",
        "--set",
        "robot.kind=ackermann",
        "--set",
        "random_obstacles=5",
        "--people",
        "2",
        "--kidnap-at",
        "12",
    )
    assert r.exit_code == 0, r.output
    assert "obstacles placed: 5 of 5 random_obstacles, 2 of 2 people" in r.output
    assert "kidnapped at 12.00 s" in r.output and "car route" in r.output
    obstacles = yaml.safe_load((out / "obstacles.yaml").read_text())
    assert obstacles["placed"] == {"obstacles": 0, "random_obstacles": 5, "people": 2}
    assert [o["kind"] for o in obstacles["obstacles"]] == ["box"] * 5 + ["person"] * 2
    assert len(obstacles["obstacles"][0]["polygon"]) == 4
    kidnap = yaml.safe_load((out / "kidnap.yaml").read_text())
    cfg = load_config(SimConfig, out / "sim_config.yaml")
    assert cfg.kidnap is not None and cfg.kidnap.at == 12.0 and cfg.random_obstacles == 5
    assert kidnap["stamp"] == cfg.clock.start_time + 12.0
    # the TUM ground truth jumps from one pose to the other at the stamp
    gt = read_tum(out / "ground_truth.tum")
    i = int(np.searchsorted(gt.stamps, kidnap["stamp"] - 1e-3))
    np.testing.assert_allclose(gt.se2()[i], kidnap["to"], atol=1e-6)
    assert np.linalg.norm(gt.positions[i, :2] - gt.positions[i - 1, :2]) > 10.0
    assert np.linalg.norm(gt.positions[i - 1, :2] - kidnap["from"][:2]) < 0.15
    walls = get_world("office").segments
    d = min_distance_to_segments(gt.positions[:, :2], walls)
    assert d.min() > 0.2
    # the same folder without a kidnap loses the stale kidnap.yaml
    assert _run("office", "-o", str(out), "--duration", "2").exit_code == 0
    assert not (out / "kidnap.yaml").exists()
    assert yaml.safe_load((out / "obstacles.yaml").read_text())["obstacles"] == []
