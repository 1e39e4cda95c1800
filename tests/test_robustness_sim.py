"""The robustness suite's simulated cases, short form (benchmarks/robustness_sim.py has all of
them, over the whole route): the first 50 s of the office route with a 270° scanner, and laser
only. Scored against the simulator's exact truth (base_link at every scan), SE(2)-aligned."""

from __future__ import annotations

import math
from collections.abc import Callable
from pathlib import Path

import pytest
from typer.testing import CliRunner

from surveyor.cli.main import app
from surveyor.eval.ate import ate
from surveyor.eval.choices import Alignment
from surveyor.io.tum import read_tum
from tests.conftest import LogMapper, MapRun

DURATION = 50.0  # s of the office route: corridor, B1, B2 and back into the corridor
Simulate = Callable[..., Path]


@pytest.fixture(scope="module")
def simulated(tmp_path_factory: pytest.TempPathFactory) -> Simulate:
    """``simulated(*sets)``: ``surveyor sim office --seed 1 --duration 50 --set ...`` once."""
    root = tmp_path_factory.mktemp("robust_sim")
    done: dict[tuple[str, ...], Path] = {}

    def sim(*sets: str) -> Path:
        if sets not in done:
            out = root / f"{len(done):02d}"
            args = ["sim", "office", "-o", str(out), "--seed", "1", "--duration", str(DURATION)]
            r = CliRunner().invoke(app, [*args, *[a for s in sets for a in ("--set", s)]])
            assert r.exit_code == 0, r.output
            done[sets] = out
        return done[sets]

    return sim


def _ate(run: MapRun, sim: Path) -> dict[str, float]:
    s = ate(run.trajectory(), read_tum(sim / "ground_truth.tum"), Alignment.SE2).summary()
    assert s["missing"] == 0  # a pose for every scan
    return {k: float(v) for k, v in s.items() if k.startswith("ate_")}


def test_a_270_degree_scanner_maps_within_millimetres(
    simulated: Simulate, mapped_log: LogMapper
) -> None:
    """A 90° blind sector behind the robot (541 beams at 0.5°): scans taken before and after
    a turn through a door share less wall. Measured 0.0020 m mean, 0.017 m max."""
    sim = simulated(f"lidar.fov={math.radians(270)!r}", "lidar.beams=541")
    err = _ate(mapped_log(sim), sim)
    assert err["ate_mean_m"] < 0.004, err
    assert err["ate_max_m"] < 0.035, err


def test_laser_only_mapping_stays_on_the_route(simulated: Simulate, mapped_log: LogMapper) -> None:
    """No odometry: every motion guess comes from scan matching, predicted by the constant-
    velocity model. Measured 0.046 m mean: the first 1.5 s (the robot speeding up from rest)
    lag by up to 0.74 m; from 2.5 s on 0.027 m mean (0.11 m max). Half the last
    motion as the prediction (the delivery_time_stamps profile's) lags the start by 1.7 m and
    scores 0.165 m."""
    sim = simulated()
    run = mapped_log(sim, "--no-odometry")
    assert run.report["odom_topic"] is None
    err = _ate(run, sim)
    assert err["ate_mean_m"] < 0.08, err
