"""``surveyor sim``: outputs, reproducibility by seed, config handling, one-line errors."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import typer
from typer.testing import CliRunner

from surveyor.cli import sim_cmd
from surveyor.core.config import load_config
from surveyor.io.tum import read_tum
from surveyor.sim.config import SimConfig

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
