"""`surveyor localize` on simulated runs with exact ground truth: a map from one run (seed 1),
localization of another (seed 2, other noise, unmapped boxes and people), both methods; the
saved state round trip; bad input."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest
import yaml
from typer.testing import CliRunner

from surveyor.cli.main import app
from surveyor.core import se2
from surveyor.core.errors import InputError
from surveyor.core.se3 import se3_to_se2
from surveyor.io.state_file import read_arrays, write_arrays
from surveyor.io.tum import read_tum
from surveyor.localization.correction_filter import fit_correction
from surveyor.mapping.map_state import MapState

runner = CliRunner()
SECONDS = "50"  # most of the office route: long enough to map what the second run sees


@pytest.fixture(scope="module")
def runs(tmp_path_factory: pytest.TempPathFactory) -> dict[str, Path]:
    root = tmp_path_factory.mktemp("localize")
    out = {"s1": root / "s1", "s2": root / "s2", "map": root / "map"}
    for seed, name, extra in ((1, "s1", []), (2, "s2", ["--obstacles", "5", "--people", "3"])):
        _sim(out[name], seed, "--set", f"duration={SECONDS}", *extra)
    r = runner.invoke(app, ["map", str(out["s1"]), "-o", str(out["map"]), "--quiet"])
    assert r.exit_code == 0, r.output
    return out


def _world_to_map(slam_run: Path, sim_run: Path) -> np.ndarray:
    """The map frame of a SLAM run of ``sim_run`` in the simulator's world frame."""
    slam, truth = read_tum(slam_run / "trajectory.tum"), read_tum(sim_run / "ground_truth.tum")
    m, ok = truth.at(slam.stamps)
    return fit_correction(list(zip(se3_to_se2(m)[ok], slam.se2()[ok], strict=True)))


def _pose_errors(
    world_to_map: np.ndarray, run: Path, est_path: Path
) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """Per pose of the estimate: stamp, position error (m), heading error (°) and the true
    distance travelled (m), against the nearest true pose (a kidnapping makes the truth jump,
    so it is not interpolated)."""
    est, truth = read_tum(est_path), read_tum(run / "ground_truth.tum")
    i = np.clip(np.searchsorted(truth.stamps, est.stamps), 0, len(truth.stamps) - 1)
    g = se2.compose(world_to_map, truth.se2()[i])
    e = est.se2()
    d = np.hypot(*(g[:, :2] - e[:, :2]).T)
    dth = np.degrees(np.abs(np.angle(np.exp(1j * (g[:, 2] - e[:, 2])))))
    step = np.hypot(*np.diff(g[:, :2], axis=0).T)
    step[step > 1.0] = 0.0  # the kidnapping's jump is no travel
    return est.stamps, d, dth, np.concatenate([[0.0], np.cumsum(step)])


def _errors(runs: dict[str, Path], est_path: Path) -> tuple[float, float]:
    """ATE (m) and heading RMS (°) of a localization of seed 2 against its ground truth in the
    map frame, the map frame found from seed 1's own SLAM run."""
    _, d, dth, _ = _pose_errors(_world_to_map(runs["map"], runs["s1"]), runs["s2"], est_path)
    return float(np.sqrt(np.mean(d**2))), float(np.sqrt(np.mean(dth**2)))


def _sim(out: Path, seed: int, *extra: str) -> Path:
    r = runner.invoke(app, ["sim", "office", "-o", str(out), "--seed", str(seed), *extra])
    assert r.exit_code == 0, r.output
    return out


@pytest.mark.parametrize("method", ["frozen", "amcl"])
def test_localizes_another_run_with_unmapped_obstacles(
    runs: dict[str, Path], tmp_path: Path, method: str
) -> None:
    out = tmp_path / method
    args = ["localize", str(runs["map"]), str(runs["s2"]), "-o", str(out), "--quiet"]
    # An option of the method through --set, recorded in the report.
    key, value = {
        "frozen": ("correction_filter.gate_probability", 0.995),
        "amcl": ("max_particles", 2500),
    }[method]
    r = runner.invoke(
        app, [*args, "--method", method, "--initial-pose", "0,0,0", f"--set={key}={value}"]
    )
    assert r.exit_code == 0, r.output
    ate, heading = _errors(runs, out / "trajectory.tum")
    assert ate <= 0.05 and heading <= 1.0, (ate, heading)
    report = json.loads((out / "report.json").read_text())
    recorded = report["options"]
    for part in key.split("."):
        recorded = recorded[part]
    assert recorded == value
    if method == "frozen":
        f = report["frozen"]
        assert f["constraints_accepted"] > 0.5 * f["frozen_constraints"]
    assert report["scans_localized"] == report["scans_read"]
    gate = report["fusion"]["gate"]["pose"]
    assert gate["accepted"] > 0.9 * report["scans_localized"]
    for name in ("trajectory.tum", "fused.tum", "scan_poses.tum", "localization.png", "run.mcap"):
        assert (out / name).stat().st_size > 0, name


def test_global_localization_converges_within_10m(runs: dict[str, Path], tmp_path: Path) -> None:
    out = tmp_path / "global"
    args = ["localize", str(runs["map"]), str(runs["s2"]), "-o", str(out), "--quiet"]
    r = runner.invoke(app, [*args, "--global"])
    assert r.exit_code == 0, r.output
    _, d, _, travel = _pose_errors(
        _world_to_map(runs["map"], runs["s1"]), runs["s2"], out / "trajectory.tum"
    )
    assert d[0] > 0.5  # it did not start at the answer
    assert d[travel >= 10.0].max() < 0.2
    report = json.loads((out / "report.json").read_text())["amcl"]
    assert report["converged_after_m"] < 10.0
    assert report["particles"]["counts"][0] > 2000  # spread by the free area, not max_particles


def test_a_kidnapping_is_detected_and_recovered_within_15m(
    runs: dict[str, Path], tmp_path: Path
) -> None:
    """Seed 3 is carried off 11.7 m (from where it is at 20 s to where it was at 3 s, inside
    the mapped part) and drives on; the odometry does not notice."""
    run = _sim(
        tmp_path / "k3",
        3,
        "--set",
        f"duration={SECONDS}",
        "--obstacles",
        "5",
        "--people",
        "3",
        "--kidnap-at",
        "20",
        "--set",
        "kidnap.to=[4.0,7.8,-1.47]",
    )
    out = tmp_path / "kidnapped"
    args = ["localize", str(runs["map"]), str(run), "-o", str(out), "--quiet"]
    r = runner.invoke(app, [*args, "--initial-pose", "0,0,0"])
    assert r.exit_code == 0, r.output
    stamps, d, _, travel = _pose_errors(
        _world_to_map(runs["map"], runs["s1"]), run, out / "trajectory.tum"
    )
    kidnap = float(yaml.safe_load((run / "kidnap.yaml").read_text())["stamp"])
    at_kidnap = travel[np.searchsorted(stamps, kidnap)]
    assert d[stamps < kidnap].max() < 0.15 and d[stamps >= kidnap][0] > 5.0
    events = json.loads((out / "report.json").read_text())["amcl"]["events"]
    assert [e["event"] for e in events] == ["lost", "recovered"]
    assert kidnap <= events[0]["stamp"] and events[0]["travelled_m"] - at_kidnap < 3.0
    assert d[travel >= at_kidnap + 15.0].max() < 0.2  # recovered within 15 m, and stays


def test_a_car_localizes_with_the_ackermann_model(tmp_path: Path) -> None:
    car = ["--set", "robot.kind=ackermann", "--set", f"duration={SECONDS}"]
    s1, s2 = _sim(tmp_path / "c1", 1, *car), _sim(tmp_path / "c2", 2, *car, "--obstacles", "5")
    r = runner.invoke(app, ["map", str(s1), "-o", str(tmp_path / "map"), "--quiet"])
    assert r.exit_code == 0, r.output
    config = yaml.safe_load((s2 / "sim_config.yaml").read_text())["robot"]
    ackermann = ["robot_model_type=ackermann", f"wheelbase={config['wheelbase']}"]
    ackermann.append(f"max_steering_angle={config['max_steering']}")
    out = tmp_path / "loc"
    args = ["localize", str(tmp_path / "map"), str(s2), "-o", str(out), "--quiet"]
    r = runner.invoke(app, [*args, "--initial-pose", "0,0,0", *(f"--set={a}" for a in ackermann)])
    assert r.exit_code == 0, r.output
    _, d, dth, _ = _pose_errors(_world_to_map(tmp_path / "map", s1), s2, out / "trajectory.tum")
    assert np.sqrt(np.mean(d**2)) <= 0.10 and np.sqrt(np.mean(dth**2)) <= 2.0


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
