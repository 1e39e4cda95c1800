"""Odometry drift as the KITTI odometry benchmark measures it: the relative pose error over
sub-sequences of fixed lengths (100 … 800 m on KITTI), in % of the length travelled and in
degrees per metre, averaged over every start frame and length.

Runs shorter than KITTI's lengths (a simulated loop, six KITTI frames) use the lengths that fit
(:data:`SHORT_LENGTHS`); the figure's meaning is the same, translational error per distance.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from surveyor.core import se3
from surveyor.core.errors import SurveyorError

KITTI_LENGTHS = (100.0, 200.0, 300.0, 400.0, 500.0, 600.0, 700.0, 800.0)
SHORT_LENGTHS = (1.0, 2.0, 5.0, 10.0, 20.0, 50.0)


@dataclass(slots=True)
class Drift:
    translation_pct: float  # mean translational error / length, %
    rotation_deg_per_m: float  # mean rotational error / length
    segments: int  # (start, length) pairs averaged
    lengths: tuple[float, ...]  # the lengths used (m)
    end_error_m: float  # the last pose's error after the first poses are made to agree
    distance_m: float  # path length of the reference

    def summary(self) -> dict[str, float | int | list[float]]:
        return {
            "drift_translation_pct": self.translation_pct,
            "drift_rotation_deg_per_m": self.rotation_deg_per_m,
            "segments": self.segments,
            "lengths_m": list(self.lengths),
            "end_error_m": self.end_error_m,
            "end_error_pct": 100.0 * self.end_error_m / max(self.distance_m, 1e-9),
            "distance_m": self.distance_m,
        }


def odometry_drift(
    est: NDArray[np.float64],
    ref: NDArray[np.float64],
    lengths: tuple[float, ...] | None = None,
    step: int = 1,
) -> Drift:
    """Drift of the estimated poses ``est`` (N, 4, 4) against ``ref`` (N, 4, 4), pose i of one
    with pose i of the other. ``lengths`` None: KITTI's where the run is long enough, else the
    short ones that fit. Start frames every ``step`` frames (KITTI: 10)."""
    est, ref = np.asarray(est, np.float64), np.asarray(ref, np.float64)
    if est.shape != ref.shape or est.ndim != 3 or len(est) < 2:
        raise SurveyorError("drift needs two pose arrays of the same length (at least 2)")
    d = np.concatenate([[0.0], np.cumsum(np.linalg.norm(np.diff(ref[:, :3, 3], axis=0), axis=1))])
    total = float(d[-1])
    if lengths is None:
        fit = tuple(x for x in KITTI_LENGTHS if x <= total)
        lengths = fit or tuple(x for x in SHORT_LENGTHS if x <= total) or (total,)
    t_err, r_err = [], []
    starts = np.arange(0, len(ref), max(step, 1))
    for length in lengths:  # one vectorised pass per length
        j = np.searchsorted(d, d[starts] + length - 1e-9, side="left")
        ok = j < len(ref)
        i, jj = starts[ok], j[ok]
        if not len(i):
            continue
        err = se3.inverse(se3.between(ref[i], ref[jj])) @ se3.between(est[i], est[jj])
        t_err.append(np.linalg.norm(err[:, :3, 3], axis=1) / length)
        r_err.append(np.degrees(se3.rotation_angle(err[:, :3, :3])) / length)
    if not t_err:
        raise SurveyorError(f"no sub-sequence of {lengths} m in a {total:.1f} m run")
    t, r = np.concatenate(t_err), np.concatenate(r_err)
    end = se3.inverse(se3.between(ref[0], ref[-1])) @ se3.between(est[0], est[-1])
    return Drift(
        float(100.0 * t.mean()),
        float(r.mean()),
        len(t),
        tuple(float(x) for x in lengths),
        float(np.linalg.norm(end[:3, 3])),
        total,
    )
