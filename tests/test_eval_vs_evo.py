"""ATE/RPE cross-checked against evo (a dev-only dependency) on TUM RGB-D fr1/xyz."""

from __future__ import annotations

import numpy as np
import pytest

from surveyor.eval.alignment import Alignment
from surveyor.eval.ate import ate
from surveyor.eval.rpe import DeltaUnit, rpe
from surveyor.io.tum import read_tum
from tests.conftest import need

evo_sync = pytest.importorskip("evo.core.sync")
evo_metrics = pytest.importorskip("evo.core.metrics")
evo_file = pytest.importorskip("evo.tools.file_interface")


@pytest.fixture()
def fr1(data_dir):
    gt = need(data_dir / "trajectories" / "freiburg1_xyz-groundtruth.txt")
    est = need(data_dir / "trajectories" / "freiburg1_xyz-rgbdslam.txt")
    return gt, est


def _evo_pair(gt, est):
    ref = evo_file.read_tum_trajectory_file(str(gt))
    e = evo_file.read_tum_trajectory_file(str(est))
    return evo_sync.associate_trajectories(ref, e, max_diff=0.01)


@pytest.mark.parametrize("align", [Alignment.NONE, Alignment.SE3, Alignment.SIM3])
def test_ate_matches_evo(fr1, align: Alignment) -> None:
    gt, est = fr1
    ref, e = _evo_pair(gt, est)
    if align is not Alignment.NONE:
        e.align(ref, correct_scale=align is Alignment.SIM3)
    ape = evo_metrics.APE(evo_metrics.PoseRelation.translation_part)
    ape.process_data((ref, e))
    want = ape.get_all_statistics()
    got = ate(read_tum(est), read_tum(gt), align).summary()
    assert got["used"] == e.num_poses
    assert abs(got["ate_rmse_m"] - want["rmse"]) < 1e-6
    assert abs(got["ate_mean_m"] - want["mean"]) < 1e-6
    assert abs(got["ate_max_m"] - want["max"]) < 1e-6
    assert abs(got["ate_std_m"] - want["std"]) < 1e-6


def test_rpe_matches_evo(fr1) -> None:
    gt, est = fr1
    ref, e = _evo_pair(gt, est)
    for delta, unit, evo_unit in [
        (1, DeltaUnit.FRAMES, evo_metrics.Unit.frames),
        (0.1, DeltaUnit.METERS, evo_metrics.Unit.meters),
    ]:
        m = evo_metrics.RPE(
            evo_metrics.PoseRelation.translation_part, delta, evo_unit, all_pairs=False
        )
        m.process_data((ref, e))
        want = m.get_all_statistics()
        got = rpe(read_tum(est), read_tum(gt), delta, unit).summary()
        assert abs(got["rpe_trans_rmse_m"] - want["rmse"]) < 1e-6, unit
        assert abs(got["rpe_trans_max_m"] - want["max"]) < 1e-6, unit
        assert np.isfinite(got["rpe_rot_rmse_deg"])
