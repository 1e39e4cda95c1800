"""Absolute trajectory error after Umeyama alignment (SE(2), SE(3) or Sim(3))."""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from surveyor.core import se3
from surveyor.core.errors import SurveyorError
from surveyor.core.trajectory import Trajectory
from surveyor.eval.alignment import Alignment, align_transform, apply_alignment
from surveyor.eval.association import associate
from surveyor.eval.error_stats import stats


@dataclass(slots=True)
class AteResult:
    stamps: NDArray[np.float64]
    trans: NDArray[np.float64]  # m
    rot: NDArray[np.float64]  # rad
    aligned_with: Alignment
    transform: NDArray[np.float64]
    scale: float
    missing: int

    def summary(self) -> dict[str, float | int | str]:
        t = stats(self.trans)
        r = stats(np.degrees(self.rot))
        return {
            "ate_rmse_m": t["rmse"],
            "ate_mean_m": t["mean"],
            "ate_median_m": t["median"],
            "ate_std_m": t["std"],
            "ate_min_m": t["min"],
            "ate_max_m": t["max"],
            "rot_rmse_deg": r["rmse"],
            "rot_mean_deg": r["mean"],
            "rot_max_deg": r["max"],
            "aligned_with": self.aligned_with.value,
            "scale": self.scale,
            "used": len(self.trans),
            "missing": self.missing,
        }


def ate(
    est: Trajectory,
    ref: Trajectory,
    align: Alignment = Alignment.SE3,
    max_diff: float = 0.01,
    offset: float = 0.0,
) -> AteResult:
    ia, ib = associate(est.stamps, ref.stamps, max_diff=max_diff, offset=offset)
    if len(ia) < 2:
        raise SurveyorError(
            f"only {len(ia)} poses matched by timestamp (max_diff {max_diff} s): "
            "check the clocks or raise --max-diff"
        )
    e = est.subset(ia).matrices()
    r = ref.subset(ib).matrices()
    m, s = align_transform(e[:, :3, 3], r[:, :3, 3], align)
    e = apply_alignment(e, m, s)
    trans = np.linalg.norm(e[:, :3, 3] - r[:, :3, 3], axis=1)
    rot = se3.rotation_angle(np.swapaxes(r[:, :3, :3], 1, 2) @ e[:, :3, :3])
    return AteResult(est.stamps[ia], trans, rot, align, m, s, len(est) - len(ia))


def ate_in_order(est: Trajectory, ref_poses: NDArray[np.float64], align: Alignment) -> AteResult:
    """ATE of ``est`` (time-sorted) against planar ``ref_poses`` ``(N, 3)`` paired by order: for
    logs whose stamps cannot pair them (coarse or all-zero stamps kept in file order)."""
    est = est.sorted()
    ref = np.asarray(ref_poses, dtype=np.float64).reshape(-1, 3)
    if len(est) != len(ref):
        raise SurveyorError(f"{len(est)} poses to pair in order with {len(ref)} reference poses")
    truth = Trajectory(
        est.stamps.copy(),
        np.column_stack([ref[:, :2], np.zeros(len(ref))]),
        se3.yaw_to_quat(ref[:, 2]),
    )
    return ate(est, truth, align, max_diff=0.0)


def ate_in_one_frame(
    pairs: Sequence[tuple[Trajectory, Trajectory]], align: Alignment = Alignment.SE2
) -> list[AteResult]:
    """ATE of several trajectories of one map, each against its reference (stamps associated
    within each pair), under ONE alignment fitted to all of them: a trajectory placed wrong
    relative to the others shows, where aligning each alone would hide it."""
    matched = []
    for est, ref in pairs:
        ia, ib = associate(est.stamps, ref.stamps, max_diff=0.01)
        matched.append((est, ia, est.subset(ia).matrices(), ref.subset(ib).matrices()))
    e_all = np.concatenate([m[2] for m in matched])
    r_all = np.concatenate([m[3] for m in matched])
    if len(e_all) < 2:
        raise SurveyorError("fewer than two poses matched by timestamp")
    m, s = align_transform(e_all[:, :3, 3], r_all[:, :3, 3], align)
    out = []
    for est, ia, e, r in matched:
        e = apply_alignment(e, m, s)
        trans = np.linalg.norm(e[:, :3, 3] - r[:, :3, 3], axis=1)
        rot = se3.rotation_angle(np.swapaxes(r[:, :3, :3], 1, 2) @ e[:, :3, :3])
        out.append(AteResult(est.stamps[ia], trans, rot, align, m, s, len(est) - len(ia)))
    return out
