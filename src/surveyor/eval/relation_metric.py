"""The relation-based metric of Kümmerle et al. (2009) used by the Freiburg SLAM benchmark.

For every ground-truth relation (t1, t2, δ*), with estimated poses x1, x2 at those stamps:
``e = δ*⁻¹ ∘ (x1⁻¹ ∘ x2)``; the benchmark reports mean ± std of |trans(e)| (m) and of the
rotation angle of e (deg), and the same for their squares.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from surveyor.core import se3
from surveyor.core.errors import SurveyorError
from surveyor.core.trajectory import Trajectory
from surveyor.io.relations_file import Relations


@dataclass(slots=True)
class RelationErrors:
    t1: NDArray[np.float64]
    t2: NDArray[np.float64]
    trans: NDArray[np.float64]  # m, per used relation
    rot: NDArray[np.float64]  # rad, per used relation
    missing: int

    def summary(self) -> dict[str, float | int]:
        t, r = self.trans, np.degrees(self.rot)
        if len(t) == 0:
            raise SurveyorError("no relation could be evaluated (stamps not in the trajectory)")
        return {
            "abs_trans_mean_m": float(t.mean()),
            "abs_trans_std_m": float(t.std()),
            "abs_rot_mean_deg": float(r.mean()),
            "abs_rot_std_deg": float(r.std()),
            "sq_trans_mean_m2": float((t**2).mean()),
            "sq_trans_std_m2": float((t**2).std()),
            "sq_rot_mean_deg2": float((r**2).mean()),
            "sq_rot_std_deg2": float((r**2).std()),
            "abs_trans_max_m": float(t.max()),
            "abs_rot_max_deg": float(r.max()),
            "used": len(t),
            "missing": self.missing,
        }

    def rows(self) -> NDArray[np.float64]:
        """Per-relation rows ``t1 t2 trans_err_m rot_err_deg`` for export."""
        return np.column_stack([self.t1, self.t2, self.trans, np.degrees(self.rot)])


def relation_errors(traj: Trajectory, rel: Relations, max_gap: float = 0.5) -> RelationErrors:
    traj = traj.sorted()
    x1, ok1 = traj.at(rel.t1, max_gap=max_gap)
    x2, ok2 = traj.at(rel.t2, max_gap=max_gap)
    ok = ok1 & ok2
    est = se3.between(x1[ok], x2[ok])
    e = se3.inverse(rel.motion[ok]) @ est
    trans = np.linalg.norm(e[:, :3, 3], axis=1)
    rot = se3.rotation_angle(e[:, :3, :3])
    return RelationErrors(rel.t1[ok], rel.t2[ok], trans, rot, int((~ok).sum()))
