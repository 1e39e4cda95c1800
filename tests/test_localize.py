"""`surveyor localize` on simulated runs with exact ground truth: a map from one run (seed 1),
localization of another (seed 2, other noise, unmapped boxes and people), both methods; the
saved state round trip; bad input."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest
from typer.testing import CliRunner

from surveyor.cli.main import app
from surveyor.core import se2
from surveyor.core.errors import InputError
from surveyor.core.se3 import se3_to_se2
from surveyor.io.state_file import read_arrays, write_arrays
from surveyor.io.tum import read_tum
from surveyor.localization.frozen_map import fit_correction
from surveyor.mapping.map_state import MapState

runner = CliRunner()
SECONDS = "50"  # most of the office route: long enough to map what the second run sees


@pytest.fixture(scope="module")
def runs(tmp_path_factory: pytest.TempPathFactory) -> dict[str, Path]:
    root = tmp_path_factory.mktemp("localize")
    out = {"s1": root / "s1", "s2": root / "s2", "map": root / "map"}
    for seed, name, extra in ((1, "s1", []), (2, "s2", ["--obstacles", "5", "--people", "3"])):
        args = ["sim", "office", "-o", str(out[name]), "--seed", str(seed)]
        r = runner.invoke(app, [*args, "--set", f"duration={SECONDS}", *extra])
        assert r.exit_code == 0, r.output
    r = runner.invoke(app, ["map", str(out["s1"]), "-o", str(out["map"]), "--quiet"])
    assert r.exit_code == 0, r.output
    return out


def _errors(runs: dict[str, Path], est_path: Path) -> tuple[float, float]:
    """ATE (m) and heading RMS (°) of a localization of seed 2 against its ground truth in the
    map frame, the map frame found from seed 1's own SLAM run."""
    slam, truth1 = (
        read_tum(runs["map"] / "trajectory.tum"),
        read_tum(runs["s1"] / "ground_truth.tum"),
    )
    m1, ok1 = truth1.at(slam.stamps)
    world_to_map = fit_correction(list(zip(se3_to_se2(m1)[ok1], slam.se2()[ok1], strict=True)))
    est, truth2 = read_tum(est_path), read_tum(runs["s2"] / "ground_truth.tum")
    m2, ok2 = truth2.at(est.stamps)
    truth = se2.compose(world_to_map, se3_to_se2(m2)[ok2])
    e = est.se2()[ok2]
    d = np.hypot(*(truth[:, :2] - e[:, :2]).T)
    dth = np.degrees(np.abs(np.angle(np.exp(1j * (truth[:, 2] - e[:, 2])))))
    return float(np.sqrt(np.mean(d**2))), float(np.sqrt(np.mean(dth**2)))


@pytest.mark.parametrize("method", ["frozen", "amcl"])
def test_localizes_another_run_with_unmapped_obstacles(
    runs: dict[str, Path], tmp_path: Path, method: str
) -> None:
    out = tmp_path / method
    args = ["localize", str(runs["map"]), str(runs["s2"]), "-o", str(out), "--quiet"]
    r = runner.invoke(app, [*args, "--method", method, "--initial-pose", "0,0,0"])
    assert r.exit_code == 0, r.output
    ate, heading = _errors(runs, out / "trajectory.tum")
    assert ate <= 0.05 and heading <= 1.0, (ate, heading)
    report = json.loads((out / "report.json").read_text())
    assert report["scans_localized"] == report["scans_read"]
    gate = report["fusion"]["gate"]["pose"]
    assert gate["accepted"] > 0.9 * report["scans_localized"]
    for name in ("trajectory.tum", "fused.tum", "scan_poses.tum", "localization.png", "run.mcap"):
        assert (out / name).stat().st_size > 0, name


def test_saved_state_round_trips(runs: dict[str, Path], tmp_path: Path) -> None:
    arrays = read_arrays(runs["map"] / "state.npz")
    state = MapState.from_arrays(arrays)
    report = json.loads((runs["map"] / "report.json").read_text())
    assert len(state.submaps) == report["submaps"] and len(state.node_stamp) == report["nodes"]
    again = state.to_arrays()
    assert set(again) == set(arrays)
    for k, v in arrays.items():
        assert np.array_equal(again[k], v), k
    write_arrays(tmp_path / "copy.npz", again)
    assert MapState.from_arrays(read_arrays(tmp_path / "copy.npz")).config == state.config


def test_a_damaged_state_is_a_one_line_error(runs: dict[str, Path], tmp_path: Path) -> None:
    arrays = read_arrays(runs["map"] / "state.npz")
    arrays["node_stamp"] = arrays["node_stamp"][:-1]
    with pytest.raises(InputError, match="node_stamp has shape"):
        MapState.from_arrays(arrays, "x.npz")
    bad = tmp_path / "state.npz"
    bad.write_bytes(b"not an archive")
    with pytest.raises(InputError, match="not a readable array archive"):
        read_arrays(bad)


def test_bad_input_is_one_line_and_leaves_nothing(runs: dict[str, Path], tmp_path: Path) -> None:
    not_a_map = tmp_path / "map.yaml"
    not_a_map.write_text("hello: [1, 2\n")
    cases = [
        ([str(not_a_map), str(runs["s2"]), "--initial-pose", "0,0,0"], "map"),
        ([str(runs["map"]), str(runs["s2"]), "--initial-pose", "500,0,0"], "outside the map"),
        ([str(runs["map"]), str(runs["s2"]), "--initial-pose", "1,2"], "x,y,yaw"),
        ([str(runs["map"]), str(runs["s2"])], "--initial-pose"),
        ([str(runs["map"]), str(runs["s2"]), "--global", "--method", "nope"], "amcl or frozen"),
    ]
    for k, (args, words) in enumerate(cases):
        out = tmp_path / f"out{k}"
        r = runner.invoke(app, ["localize", *args, "-o", str(out)])
        assert r.exit_code == 2, r.output
        lines = [ln for ln in r.output.splitlines() if ln.strip()]
        assert len(lines) == 1 and words in lines[0], r.output
        assert not (out / "report.json").exists()


def test_a_log_without_scans_is_an_error(runs: dict[str, Path], tmp_path: Path) -> None:
    empty = tmp_path / "empty.log"
    empty.write_text("# a CARMEN log with no records\n")
    r = runner.invoke(
        app, ["localize", str(runs["map"]), str(empty), "-o", str(tmp_path / "o"), "--global"]
    )
    assert r.exit_code == 2 and "LaserScan" in r.output, r.output
