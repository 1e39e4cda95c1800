"""The robustness suite's short form (benchmarks/bench_robustness.py has all of it): a sparse
CARMEN log with realistically corrupted odometry, and one with every stamp written as 0."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from surveyor.eval.ate import ate_in_order
from surveyor.eval.choices import Alignment
from surveyor.io.carmen_variant import read_flaser_poses, write_carmen_variant
from surveyor.sim.odometry_corruption import OdometryCorruption, corrupt_trajectory
from tests.conftest import LogMapper, need


@pytest.fixture(scope="module")
def aces(data_dir: Path) -> tuple[Path, np.ndarray]:
    src = need(data_dir / "carmen" / "aces-corrected.log.gz")
    return src, read_flaser_poses(src)[1]


def test_corrupted_odometry_on_a_sparse_log_is_corrected(
    aces: tuple[Path, np.ndarray], mapped_log: LogMapper, tmp_path_factory: pytest.TempPathFactory
) -> None:
    """2 % scale, 0.5°/m heading bias, 5 % noise: the odometry ends metres off (checked), SLAM
    must bring the scanner within the better peer's 0.57 m (open_karto / GMapping, seed 1)."""
    src, truth = aces
    bad = corrupt_trajectory(truth, OdometryCorruption(), seed=1)
    assert np.max(np.hypot(*(bad[:, :2] - truth[:, :2]).T)) > 10.0
    log = tmp_path_factory.mktemp("robust") / "aces-corrupt-s1.log"
    write_carmen_variant(src, log, bad)
    run = mapped_log(log)
    assert run.report["profile"] == "sparse_scans"
    assert run.report["scan_spacing"]["step_m"] > 0.5
    err = ate_in_order(run.trajectory("scan_poses.tum"), truth, Alignment.SE2).summary()
    assert err["ate_mean_m"] < 0.57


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
    assert err["ate_mean_m"] < 0.5
