"""Any trajectory (SLAM, localization, odometry) against a log's GPS track (``surveyor eval gps``).

The GPS fixes are in local ENU metres about the first usable fix (:mod:`surveyor.odometry.gps_enu`:
the status / covariance filter and the pymap3d conversion); the trajectory is paired with each
fix at the fix's stamp and brought into ENU by an SE(2) fit over those time-matched pairs
(:func:`surveyor.eval.gps_comparison.compare_to_gps`, as ``surveyor odometry --gps`` does). The
figures are seed 002's Table 4.1: mean, max and standard deviation of the horizontal error, and
the number of fixes compared. The SE(2) fit is the best rigid overlay, so the errors are a lower
bound of what a trajectory started from a known pose would show.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from surveyor.core.arrays import F64
from surveyor.core.trajectory import Trajectory
from surveyor.eval.gps_comparison import GpsComparison, compare_to_gps
from surveyor.odometry.gps_enu import GpsTrack


@dataclass
class GpsError:
    comparison: GpsComparison  # per matched fix: stamp, error, aligned estimate, GPS position
    track: GpsTrack  # every usable fix (ENU), what was dropped, the origin
    path_enu: F64  # (N, 2) the whole trajectory after the alignment, east/north

    def table(self) -> dict[str, float | int]:
        """Seed 002's Table 4.1 row: mean, max, std (m) and the number of fixes compared."""
        s = self.comparison.summary()
        return {
            "mean_m": s["mean_m"],
            "max_m": s["max_m"],
            "std_m": s["std_m"],
            "fixes": s["fixes"],
        }

    def summary(self) -> dict[str, object]:
        """The table, then what else the comparison knows (for ``--json`` and gps_error.json)."""
        c, s = self.comparison, self.comparison.summary()
        span = float(c.stamps[-1] - c.stamps[0]) if len(c.stamps) > 1 else 0.0
        return {
            **self.table(),
            "rmse_m": s["rmse_m"],
            "median_m": s["median_m"],
            "fixes_unmatched": c.fixes_unmatched,
            "fixes_dropped": dict(self.track.dropped),
            "seconds_compared": span,
            "alignment": c.alignment,
            "transform_xy_yaw": [float(v) for v in c.transform],
            "origin_lat_lon_alt": list(self.track.origin) if self.track.origin else None,
        }


def gps_error(
    trajectory: Trajectory,
    track: GpsTrack,
    alignment: str = "se2",
    max_time_gap: float = 0.5,
) -> GpsError:
    """The horizontal error of ``trajectory`` at every usable fix of ``track``.

    ``alignment``: ``se2`` (fit over the time-matched pairs) or ``none`` (the trajectory is in
    ENU already, e.g. a filter that fused this GPS). ``max_time_gap``: a fix is paired only
    where trajectory poses less than this far apart (s) surround its stamp.
    """
    comp = compare_to_gps(trajectory, track, alignment, max_time_gap=max_time_gap)
    xy = np.asarray(trajectory.se2(), dtype=np.float64).reshape(-1, 3)
    return GpsError(comp, track, comp.align(xy)[:, :2])
