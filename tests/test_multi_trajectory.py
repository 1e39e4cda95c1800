"""Several trajectories in one map: a log cut into parts whose start poses are unknown
(`--split`, seed 000 Table 5), and two simulated robots in one world, one log each. Each part
must be linked in by the search in every finished submap, and the trajectories must agree
with the truth under one alignment (a part placed wrong relative to the others would show)."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
from typer.testing import CliRunner

from surveyor.cli.main import app
from surveyor.eval.ate import ate_in_one_frame
from surveyor.eval.map_compare import compare_maps
from surveyor.io.map_files import read_map
from surveyor.io.tum import read_tum
from surveyor.sim.worlds import get_world
from tests.conftest import LogMapper

DURATION = 60.0  # s of the office route per robot


@pytest.fixture(scope="module")
def robots(tmp_path_factory: pytest.TempPathFactory) -> Path:
    """``surveyor sim office --robots 2``: robot 1 starts half way round the route."""
    out = tmp_path_factory.mktemp("robots")
    args = ["sim", "office", "-o", str(out), "--robots", "2", "--seed", "3"]
    r = CliRunner().invoke(app, [*args, "--duration", str(DURATION)])
    assert r.exit_code == 0, r.output
    return out


def test_robots_start_apart_on_the_same_route() -> None:
    w = get_world("office")
    half = w.starting_at(0.5)
    assert np.array_equal(half.route, np.roll(w.route, -round(len(w.route) / 2), axis=0))
    assert np.linalg.norm(half.start_pose[:2] - w.start_pose[:2]) > 5.0
    assert np.array_equal(w.starting_at(0.0).route, w.route)


def test_two_robots_make_one_map(robots: Path, mapped_log: LogMapper) -> None:
    """Measured 0.0024 / 0.0026 m mean (0.010 m max) under one alignment; linked at once."""
    logs = [robots / f"robot_{k}" / "sim.mcap" for k in (0, 1)]
    run = mapped_log(logs[0], str(logs[1]), "--no-mcap")
    links = run.report["trajectories"]
    assert [t["trajectory"] for t in links] == [0, 1] and links[1]["linked"]
    pairs = [
        (read_tum(run.out / f"trajectory_{k}.tum"), read_tum(logs[k].parent / "ground_truth.tum"))
        for k in (0, 1)
    ]
    for err in ate_in_one_frame(pairs):
        s = err.summary()
        assert s["missing"] == 0 and s["ate_mean_m"] < 0.02 and s["ate_max_m"] < 0.05, s
    # No doubled walls: the joint map's walls lie on those of robot 0's map alone.
    alone = mapped_log(logs[0], "--no-mcap")
    c = compare_maps(read_map(alone.out / "map.yaml"), read_map(run.out / "map.yaml"))
    assert c.distance_b_to_a_p95_m < 0.1 and c.distance_a_to_b_p95_m < 0.1


def test_a_log_split_in_three_is_linked_into_one_map(robots: Path, mapped_log: LogMapper) -> None:
    """No odometry across the cuts, each part starts at an arbitrary pose; measured: both
    later parts linked within a second, the whole trajectory as good as unsplit."""
    log = robots / "robot_0" / "sim.mcap"
    run = mapped_log(log, "--split", "3", "--no-mcap")
    links = run.report["trajectories"]
    assert len(links) == 3 and all(t["linked"] for t in links[1:]), links
    truth = read_tum(log.parent / "ground_truth.tum")
    whole = ate_in_one_frame([(run.trajectory(), truth)])[0].summary()
    single = ate_in_one_frame([(mapped_log(log, "--no-mcap").trajectory(), truth)])[0].summary()
    assert whole["ate_mean_m"] < max(2 * single["ate_mean_m"], 0.01), (whole, single)
