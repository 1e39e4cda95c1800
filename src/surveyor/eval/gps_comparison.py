"""Trajectory vs. GPS track in local ENU (seed 002 §3.3 comparator node, Table 4.1 figures).

Each usable GPS fix (see :mod:`surveyor.odometry.gps_enu` for the ENU conversion and the
status / covariance filter) is paired with the trajectory pose at the fix's stamp, interpolated
between poses less than ``max_time_gap`` apart; fixes outside the trajectory's time span or in
its gaps are counted as unmatched. The trajectory (in its own odom or map frame) is brought into
ENU by an SE(2) Umeyama fit over the matched pairs (``se2``), a given transform (``given``: the
seed's ``map → truth`` TF found by overlaying the tracks) or not at all (``none``, for a
trajectory that is already in ENU, e.g. a filter that fused the same GPS). The error is the
horizontal distance per fix; the summary is its mean, max and standard deviation as in
seed 002 Table 4.1.

Note the SE(2) fit is the best rigid overlay, so errors are a lower bound of what a
trajectory started from a known pose would show; it is the same for every trajectory compared.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np
from numpy.typing import ArrayLike

from surveyor.core import se2
from surveyor.core.arrays import F64
from surveyor.core.errors import InputError, SurveyorError
from surveyor.core.messages import NavSatFix
from surveyor.core.trajectory import Trajectory
from surveyor.eval.alignment import Alignment, align_transform
from surveyor.odometry.gps_enu import GpsTrack, fixes_to_enu


@dataclass
class GpsComparison:
    stamps: F64  # (M,) stamps of the matched fixes
    errors: F64  # (M,) horizontal error (m)
    estimate: F64  # (M, 2) trajectory positions at the fixes, after alignment (ENU)
    reference: F64  # (M, 2) GPS east/north
    transform: F64  # (3,) SE(2) x, y, yaw mapping the trajectory frame into ENU
    alignment: str
    fixes_unmatched: int

    @property
    def fixes_matched(self) -> int:
        return len(self.errors)

    def summary(self) -> dict[str, float | int]:
        e = self.errors
        if len(e) == 0:
            nan = float("nan")
            return dict(mean_m=nan, max_m=nan, std_m=nan, rmse_m=nan, median_m=nan, fixes=0)
        return dict(
            mean_m=float(e.mean()),
            max_m=float(e.max()),
            std_m=float(e.std()),
            rmse_m=float(np.sqrt(np.mean(e * e))),
            median_m=float(np.median(e)),
            fixes=len(e),
        )

    def align(self, poses: ArrayLike) -> F64:
        """Any ``(N, 3)`` poses of the compared trajectory's frame, mapped into ENU."""
        return se2.compose(self.transform, np.asarray(poses, dtype=np.float64))


def compare_to_gps(
    trajectory: Trajectory,
    track: GpsTrack,
    alignment: str | Alignment = "se2",
    transform: ArrayLike | None = None,
    max_time_gap: float = 0.5,
) -> GpsComparison:
    """Horizontal error of ``trajectory`` against ``track`` at every usable fix.

    ``alignment``: ``se2`` (Umeyama fit), ``none``, or ``given`` with ``transform`` = SE(2)
    ``(x, y, yaw)`` from the trajectory's frame into ENU.
    """
    mode = str(alignment)
    if mode not in ("se2", "none", "given"):
        raise SurveyorError(f"unknown GPS alignment {mode!r}; known: se2, none, given")
    if len(track) == 0:
        raise SurveyorError("no usable GPS fixes to compare against")
    mats, ok = trajectory.at(track.stamps, max_gap=max_time_gap)
    est = mats[ok][:, :2, 3]
    ref = track.enu[ok, :2]
    if mode == "given":
        if transform is None:
            raise SurveyorError("alignment 'given' needs a transform (x, y, yaw)")
        tf = np.asarray(transform, dtype=np.float64).reshape(3)
    elif mode == "none":
        tf = np.zeros(3)
    else:
        if len(est) < 2:
            raise SurveyorError(
                f"only {len(est)} GPS fix(es) fall within the trajectory: cannot align"
            )
        m, _ = align_transform(_xyz(est), _xyz(ref), Alignment.SE2)
        tf = np.array([m[0, 3], m[1, 3], np.arctan2(m[1, 0], m[0, 0])])
    aligned = se2.transform_points(tf, est) if len(est) else est
    err = np.linalg.norm(aligned - ref, axis=1)
    return GpsComparison(
        stamps=track.stamps[ok],
        errors=err,
        estimate=aligned,
        reference=ref,
        transform=tf,
        alignment=mode,
        fixes_unmatched=int((~ok).sum()),
    )


def _xyz(xy: F64) -> F64:
    return np.column_stack([xy, np.zeros(len(xy))])


def read_gps_track(
    path: str | Path,
    topic: str | None = None,
    origin: tuple[float, float, float] | None = None,
    min_status: int = 0,
    max_horizontal_std: float = 10.0,
) -> GpsTrack:
    """The GPS track of a log (``topic``: default the first NavSatFix topic)."""
    from surveyor.io.log_reader import open_log

    with open_log(path) as reader:
        if topic is None:
            names = [t.name for t in reader.topics() if t.kind == "NavSatFix"]
            if not names:
                raise InputError(str(path), "no NavSatFix topic")
            topic = names[0]
        fixes = (m for _, m in reader.messages([topic]) if isinstance(m, NavSatFix))
        return fixes_to_enu(fixes, origin, min_status, max_horizontal_std)


def compare_estimates(
    estimates: dict[str, Trajectory],
    track: GpsTrack,
    alignment: str = "se2",
    transform: ArrayLike | None = None,
    max_time_gap: float = 0.5,
    in_enu: frozenset[str] = frozenset(),
) -> dict[str, GpsComparison]:
    """:func:`compare_to_gps` for several trajectories; those named in ``in_enu`` (estimates
    that already live in ENU, e.g. a filter that fused this GPS) are compared unaligned."""
    out = {}
    for name, traj in estimates.items():
        if len(traj) == 0:
            continue
        mode = "none" if name in in_enu else alignment
        out[name] = compare_to_gps(traj, track, mode, transform, max_time_gap)
    return out
