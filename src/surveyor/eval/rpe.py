"""Relative pose error over index or travelled-distance deltas (the evo/TUM definition)."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from surveyor.core import se3
from surveyor.core.errors import SurveyorError
from surveyor.core.trajectory import Trajectory
from surveyor.eval.association import associate
from surveyor.eval.choices import DeltaUnit
from surveyor.eval.error_stats import stats


def pair_indices(
    positions: NDArray[np.float64], delta: float, unit: DeltaUnit, all_pairs: bool = False
) -> tuple[NDArray[np.intp], NDArray[np.intp]]:
    n = len(positions)
    if unit is DeltaUnit.FRAMES:
        d = int(delta)
        if d < 1:
            raise SurveyorError("an index delta must be >= 1")
        i = np.arange(0, n - d) if all_pairs else np.arange(0, n, d)[:-1]
        i = i[i + d < n]
        return i, i + d
    if delta <= 0:
        raise SurveyorError("a distance delta must be > 0")
    steps = np.linalg.norm(np.diff(positions, axis=0), axis=1)
    dist = np.concatenate([[0.0], np.cumsum(steps)])
    if all_pairs:
        j = np.searchsorted(dist, dist + delta, side="left")
        ok = j < n
        return np.flatnonzero(ok), j[ok]
    firsts, seconds = [], []
    i = 0
    while True:  # one iteration per pair: O(N / pairs), not a per-point hot loop
        j = int(np.searchsorted(dist, dist[i] + delta, side="left"))
        if j >= n:
            break
        firsts.append(i)
        seconds.append(j)
        i = j
    return np.asarray(firsts, dtype=np.intp), np.asarray(seconds, dtype=np.intp)


@dataclass(slots=True)
class RpeResult:
    trans: NDArray[np.float64]
    rot: NDArray[np.float64]
    delta: float
    unit: DeltaUnit

    def summary(self) -> dict[str, float | int | str]:
        t = stats(self.trans)
        r = stats(np.degrees(self.rot))
        return {
            "rpe_trans_rmse_m": t["rmse"],
            "rpe_trans_mean_m": t["mean"],
            "rpe_trans_median_m": t["median"],
            "rpe_trans_std_m": t["std"],
            "rpe_trans_max_m": t["max"],
            "rpe_rot_rmse_deg": r["rmse"],
            "rpe_rot_mean_deg": r["mean"],
            "rpe_rot_max_deg": r["max"],
            "delta": self.delta,
            "delta_unit": self.unit.value,
            "used": len(self.trans),
        }


def rpe(
    est: Trajectory,
    ref: Trajectory,
    delta: float = 1.0,
    unit: DeltaUnit = DeltaUnit.FRAMES,
    all_pairs: bool = False,
    max_diff: float = 0.01,
    pairs_from_reference: bool = False,
) -> RpeResult:
    """Pairs are spaced along the estimate by default (as evo does), or along the reference."""
    ia, ib = associate(est.stamps, ref.stamps, max_diff=max_diff)
    e = est.subset(ia).matrices()
    r = ref.subset(ib).matrices()
    spaced = r if pairs_from_reference else e
    i, j = pair_indices(spaced[:, :3, 3], delta, unit, all_pairs)
    if len(i) == 0:
        raise SurveyorError(f"no pose pairs {delta} {unit.value} apart")
    err = se3.inverse(se3.between(r[i], r[j])) @ se3.between(e[i], e[j])
    return RpeResult(
        np.linalg.norm(err[:, :3, 3], axis=1), se3.rotation_angle(err[:, :3, :3]), delta, unit
    )
