"""The robustness suite's short form (benchmarks/bench_robustness.py has all of it): a sparse
CARMEN log with its perfect odometry and with realistically corrupted odometry, the map's
consistency with the corrected poses' map, and a log with every stamp written as 0."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from surveyor.eval.ate import ate_in_order
from surveyor.eval.choices import Alignment
from surveyor.eval.map_compare import compare_maps
from surveyor.io.carmen_variant import read_flaser_poses, write_carmen_variant
from surveyor.io.map_files import read_map
from surveyor.sim.odometry_corruption import OdometryCorruption, corrupt_trajectory
from tests.conftest import LogMapper, need

# The share of the map's known area that the corrected poses' map knows too, once aligned: a
# corridor mapped twice or turned lies where the reference knows nothing. Consistent suite maps
# measure 0.85-0.94; aces with one 45° wrong turn mid-log (two rotated halves) measured 0.58.
MIN_KNOWN_IN_REFERENCE = 0.8
# The suite's must for the corrected logs mapped with their own (perfect) odometry: SLAM must
# not make them worse than this ATE at the scanner.
PERFECT_MUST_M = 0.05


@pytest.fixture(scope="module")
def aces(data_dir: Path) -> tuple[Path, np.ndarray]:
    src = need(data_dir / "carmen" / "aces-corrected.log.gz")
    return src, read_flaser_poses(src)[1]


@pytest.fixture(scope="module")
def corrupted_aces(
    aces: tuple[Path, np.ndarray], tmp_path_factory: pytest.TempPathFactory
) -> tuple[Path, np.ndarray]:
    """aces with 2 % scale, 0.5°/m heading bias, 5 % noise (seed 1); the odometry ends metres
    off (checked)."""
    src, truth = aces
    bad = corrupt_trajectory(truth, OdometryCorruption(), seed=1)
    assert np.max(np.hypot(*(bad[:, :2] - truth[:, :2]).T)) > 10.0
    log = tmp_path_factory.mktemp("robust") / "aces-corrupt-s1.log"
    write_carmen_variant(src, log, bad)
    return log, bad


def test_corrupted_odometry_on_a_sparse_log_is_corrected(
    aces: tuple[Path, np.ndarray], corrupted_aces: tuple[Path, np.ndarray], mapped_log: LogMapper
) -> None:
    """SLAM must bring the scanner within the better peer's 0.57 m (open_karto / GMapping)."""
    _, truth = aces
    run = mapped_log(corrupted_aces[0])
    assert run.report["profile"] == "sparse_scans"
    assert run.report["scan_spacing"]["step_m"] > 0.5
    trial = run.report["odometry_led_trial"]  # odometry led it astray: scan matching kept
    assert trial["kept"] == "scan_matched"
    assert trial["odometry_led"]["rate"] < trial["scan_matched"]["rate"]
    err = ate_in_order(run.trajectory("scan_poses.tum"), truth, Alignment.SE2).summary()
    assert err["ate_mean_m"] < 0.57


def test_perfect_odometry_on_a_sparse_log_is_not_made_worse(
    aces: tuple[Path, np.ndarray], mapped_log: LogMapper
) -> None:
    """The corrected poses as odometry: the odometry-led trial's map agrees with itself at
    more revisits, is kept, and stays within the must of the corrected poses."""
    src, truth = aces
    run = mapped_log(src)
    assert run.report["profile"] == "sparse_scans+odometry_led"
    assert run.report["odometry_led_trial"]["kept"] == "odometry_led"
    assert "odometry-led local SLAM kept" in run.output
    err = ate_in_order(run.trajectory("scan_poses.tum"), truth, Alignment.SE2).summary()
    assert err["ate_mean_m"] < PERFECT_MUST_M


def test_the_map_from_corrupted_odometry_matches_the_corrected_poses_map(
    aces: tuple[Path, np.ndarray], corrupted_aces: tuple[Path, np.ndarray], mapped_log: LogMapper
) -> None:
    """No doubled or turned corridor: the SLAM map covers the same known area as the scans
    inserted at the corrected poses, and its walls lie on that map's walls."""
    reference = mapped_log(aces[0], "--method", "odometry", "--no-mcap")
    slam = mapped_log(corrupted_aces[0])
    c = compare_maps(read_map(reference.out / "map.yaml"), read_map(slam.out / "map.yaml"))
    assert c.b_known_in_a >= MIN_KNOWN_IN_REFERENCE
    assert c.distance_b_to_a_p95_m < 0.4


def test_a_log_stamped_all_zero_maps_in_file_order(
    aces: tuple[Path, np.ndarray], mapped_log: LogMapper, tmp_path_factory: pytest.TempPathFactory
) -> None:
    src, truth = aces
    log = tmp_path_factory.mktemp("robust") / "aces-zero-stamps.log"
    write_carmen_variant(src, log, zero_stamps=True)
    run = mapped_log(log)
    assert run.report["scans_used"] == len(truth)
    assert any("every record is stamped 0 s" in p for p in run.report["problems"])
    err = ate_in_order(run.trajectory("scan_poses.tum"), truth, Alignment.SE2).summary()
    assert err["ate_mean_m"] < PERFECT_MUST_M  # the corrected poses are its odometry
