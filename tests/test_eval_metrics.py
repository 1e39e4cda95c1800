"""Relation metric, ATE and RPE on hand-built trajectories with known error."""

from __future__ import annotations

import numpy as np
import pytest

from surveyor.core import se2, se3
from surveyor.core.trajectory import Trajectory
from surveyor.eval.alignment import Alignment
from surveyor.eval.ate import ate
from surveyor.eval.relation_metric import relation_errors
from surveyor.eval.rpe import DeltaUnit, rpe
from surveyor.io.relations_file import Relations, read_relations


def _square_path(n: int = 200) -> tuple[np.ndarray, np.ndarray]:
    t = np.arange(n) * 0.1
    theta = np.linspace(0, 2 * np.pi, n, endpoint=False)
    poses = np.column_stack([5 * np.cos(theta), 5 * np.sin(theta), theta + np.pi / 2])
    return t, poses


def _relations_from(t: np.ndarray, poses: np.ndarray, i: np.ndarray, j: np.ndarray) -> Relations:
    rel = se2.between(poses[i], poses[j])
    return Relations(t[i], t[j], se3.se2_to_se3(rel))


def test_relation_metric_matches_independent_2d_computation() -> None:
    t, gt = _square_path()
    rng = np.random.default_rng(3)
    est = gt + rng.normal(scale=[0.02, 0.02, 0.01], size=gt.shape)
    i = np.arange(0, 190)
    j = i + rng.integers(1, 10, size=len(i))
    rel = _relations_from(t, gt, i, j)
    res = relation_errors(Trajectory.from_se2(t, est), rel).summary()
    # Independent: plain 2D formulas, no matrices.
    trans, rot = [], []
    for a, b in zip(i, j, strict=True):
        dx, dy = gt[b, :2] - gt[a, :2]
        c, s = np.cos(gt[a, 2]), np.sin(gt[a, 2])
        true = np.array([c * dx + s * dy, -s * dx + c * dy, gt[b, 2] - gt[a, 2]])
        ex, ey = est[b, :2] - est[a, :2]
        c, s = np.cos(est[a, 2]), np.sin(est[a, 2])
        got = np.array([c * ex + s * ey, -s * ex + c * ey, est[b, 2] - est[a, 2]])
        c, s = np.cos(true[2]), np.sin(true[2])
        d = got[:2] - true[:2]
        trans.append(np.hypot(c * d[0] + s * d[1], -s * d[0] + c * d[1]))
        rot.append(abs((got[2] - true[2] + np.pi) % (2 * np.pi) - np.pi))
    assert res["used"] == len(i) and res["missing"] == 0
    assert abs(res["abs_trans_mean_m"] - np.mean(trans)) < 1e-6
    assert abs(res["abs_trans_std_m"] - np.std(trans)) < 1e-6
    assert abs(res["abs_rot_mean_deg"] - np.degrees(np.mean(rot))) < 1e-6
    assert abs(res["abs_rot_std_deg"] - np.degrees(np.std(rot))) < 1e-6


def test_relation_metric_is_zero_on_ground_truth_and_counts_missing() -> None:
    t, gt = _square_path()
    i = np.arange(0, 100)
    rel = _relations_from(t, gt, i, i + 5)
    rel = Relations(
        np.append(rel.t1, 1e6), np.append(rel.t2, 1e6 + 1), np.vstack([rel.motion, rel.motion[:1]])
    )
    res = relation_errors(Trajectory.from_se2(t, gt), rel).summary()
    assert res["abs_trans_mean_m"] < 1e-9 and res["abs_rot_mean_deg"] < 1e-7
    assert res["missing"] == 1 and res["used"] == 100


def test_relation_stamps_between_rows_are_interpolated() -> None:
    t = np.array([0.0, 0.2, 0.4])
    poses = np.array([[0.0, 0, 0], [2.0, 0, 0], [4.0, 0, 0]])
    # True motion 0.1 s → 0.3 s is 2 m straight ahead: interpolation gives exactly that.
    rel = Relations(np.array([0.1]), np.array([0.3]), se3.se2_to_se3(np.array([[2.0, 0, 0]])))
    res = relation_errors(Trajectory.from_se2(t, poses), rel).summary()
    assert res["abs_trans_mean_m"] < 1e-12
    # A gap over 0.5 s is not interpolated: the relation is missing.
    far = Trajectory.from_se2(np.array([0.0, 1.0]), poses[:2])
    with pytest.raises(Exception, match="no relation"):
        relation_errors(far, Relations(np.array([0.5]), np.array([0.7]), rel.motion)).summary()


def test_ate_without_alignment_equals_known_offsets() -> None:
    t, gt = _square_path()
    offsets = np.linspace(0, 0.3, len(t))
    est = gt.copy()
    est[:, 0] += offsets
    res = ate(Trajectory.from_se2(t, est), Trajectory.from_se2(t, gt), Alignment.NONE).summary()
    assert abs(res["ate_rmse_m"] - np.sqrt(np.mean(offsets**2))) < 1e-9
    assert abs(res["ate_max_m"] - 0.3) < 1e-9
    assert abs(res["ate_mean_m"] - offsets.mean()) < 1e-9


@pytest.mark.parametrize("mode", [Alignment.SE2, Alignment.SE3, Alignment.SIM3])
def test_ate_alignment_removes_a_rigid_or_similarity_transform(mode: Alignment) -> None:
    t, gt = _square_path()
    ref = Trajectory.from_se2(t, gt)
    shift = se3.from_translation_quat(np.array([3.0, -2.0, 0.0]), se3.yaw_to_quat(0.8))
    mats = shift @ ref.matrices()
    if mode is Alignment.SIM3:
        mats[:, :3, 3] *= 1.7
    res = ate(Trajectory.from_matrices(t, mats), ref, mode)
    assert res.summary()["ate_rmse_m"] < 1e-9
    assert res.summary()["rot_rmse_deg"] < 1e-6
    if mode is Alignment.SIM3:
        assert abs(res.scale - 1 / 1.7) < 1e-9


def test_rpe_index_and_distance_deltas() -> None:
    t, gt = _square_path()
    est = gt.copy()
    est[100:, 1] += 0.5  # one jump between rows 99 and 100
    e, r = Trajectory.from_se2(t, est), Trajectory.from_se2(t, gt)
    res = rpe(e, r, 1, DeltaUnit.FRAMES, all_pairs=True).summary()
    assert res["used"] == len(t) - 1
    assert abs(res["rpe_trans_max_m"] - 0.5) < 1e-9
    step = np.linalg.norm(np.diff(gt[:, :2], axis=0), axis=1).mean()
    res_m = rpe(e, r, 10 * step - 1e-9, DeltaUnit.METERS).summary()
    assert 18 <= res_m["used"] <= 20


def test_read_relations_skips_bad_rows(tmp_path) -> None:
    p = tmp_path / "r.relations"
    p.write_text("1 2 0.5 0 0 0 0 0.1\nbad row here\n3 4 1 1\n5 6 0 0 0 0 0 nan\n")
    from surveyor.io.read_report import ReadReport

    rep = ReadReport(str(p))
    rel = read_relations(p, rep)
    assert len(rel) == 1 and rep.total_skipped == 3
    assert "record 2" in rep.problems[0]
    assert np.isclose(se3.quat_to_yaw(se3.matrix_to_quat(rel.motion[0, :3, :3])), 0.1)
