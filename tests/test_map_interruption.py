"""Stopping `surveyor map` part way (Ctrl-C or SIGTERM once): what was read is mapped, every
product and the state are written, the report says where it stopped, the exit code is 130."""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest
from typer.testing import CliRunner

from surveyor.cli.main import app
from surveyor.core.errors import InputError
from surveyor.io.state_file import read_arrays
from surveyor.io.tum import read_tum
from surveyor.mapping.map_state import MapState
from surveyor.pipelines.map_job import map_log


@pytest.fixture(scope="module")
def sim_log(tmp_path_factory: pytest.TempPathFactory) -> Path:
    out = tmp_path_factory.mktemp("interrupt_sim")
    r = CliRunner().invoke(app, ["sim", "office", "-o", str(out), "--duration", "20"])
    assert r.exit_code == 0, r.output
    return out / "sim.mcap"


def test_a_stopped_run_maps_and_writes_what_it_read(sim_log: Path, tmp_path: Path) -> None:
    calls = {"n": 0}

    def stop() -> bool:  # asked to stop after about half the log's messages
        calls["n"] += 1
        return calls["n"] > 2500

    result = map_log(sim_log, tmp_path, stop=stop)
    stopped = result.report["interrupted"]
    assert isinstance(stopped, dict) and stopped["log"] == str(sim_log)
    read = read_tum(tmp_path / "trajectory.tum")
    assert 20 < len(read) < 190 and len(read) == result.report["scans_used"]  # not all 201
    assert read.stamps[-1] == stopped["last_scan_stamp"]
    state = MapState.from_arrays(read_arrays(tmp_path / "state.npz"))
    assert len(state.node_stamp) == result.report["nodes"]
    for name in ("map.yaml", "map.pgm", "report.json", "config.yaml"):
        assert (tmp_path / name).exists(), name


def test_sigterm_stops_the_cli_gracefully(sim_log: Path, tmp_path: Path) -> None:
    """A real signal to a real process: one line says it stops, the products are written."""
    out = tmp_path / "run"
    cmd = [sys.executable, "-m", "surveyor.cli.main", "map", str(sim_log), "-o", str(out)]
    proc = subprocess.Popen([*cmd, "--quiet"], stdout=subprocess.PIPE, stderr=subprocess.STDOUT)
    deadline = time.monotonic() + 120
    # wait until it is matching scans (the profile line comes first), then ask it to stop
    assert proc.stdout is not None
    first = proc.stdout.readline().decode()
    assert "profile" in first, first
    time.sleep(1.0)
    os.kill(proc.pid, signal.SIGTERM)
    text = first + proc.communicate(timeout=max(1.0, deadline - time.monotonic()))[0].decode()
    assert proc.returncode in (130, 0), text  # 0: the log ended before the signal arrived
    report = json.loads((out / "report.json").read_text())
    if proc.returncode == 130:
        assert "SIGTERM: stopping reading" in text and report["interrupted"], text
    assert (out / "state.npz").exists() and (out / "map.pgm").exists()


def test_a_stopped_run_is_resumed_to_the_end_of_the_log(sim_log: Path, tmp_path: Path) -> None:
    """`--resume DIR`: the rest of the log, as a new trajectory linked into the stopped run's
    (optimized together); trajectory.tum then covers the whole log. Measured on this 20 s
    route: 0.0048 m mean against 0.0013 m uninterrupted (the 10 % target is missed here)."""
    from surveyor.eval.ate import ate_in_one_frame

    calls = {"n": 0}

    def stop() -> bool:
        calls["n"] += 1
        return calls["n"] > 2500

    map_log(sim_log, tmp_path / "stopped", stop=stop)
    result = map_log(sim_log, tmp_path / "resumed", resume=tmp_path / "stopped")
    old, new = result.report["trajectories"]
    assert old["from_state"] and not old["held"] and new["linked"]
    whole = read_tum(tmp_path / "resumed" / "trajectory.tum")
    truth = read_tum(sim_log.parent / "ground_truth.tum")
    assert len(whole) == len(truth)  # every scan of the log, once
    err = ate_in_one_frame([(whole, truth)])[0].summary()
    assert err["ate_mean_m"] < 0.03, err
    with pytest.raises(InputError, match="not stopped part way"):
        map_log(sim_log, tmp_path / "again", resume=tmp_path / "resumed")
