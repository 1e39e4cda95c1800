"""How far the robot moves between consecutive scans, from the odometry at the scan stamps.

Scan matching, submaps and loop-closure search are sized for scans a few centimetres apart;
logs that kept one scan per metre or per tens of degrees need other sizes. This measures which
kind a log is before mapping, so the choice is made from the log and reported.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike

from surveyor.core import se2

# Steps below both are the robot standing: they say nothing of how far apart moving scans are.
STANDING_M = 0.005
STANDING_RAD = np.radians(0.5)


@dataclass(frozen=True, slots=True)
class ScanSpacing:
    """Median motion between consecutive scans while the robot moves."""

    step_m: float  # median distance between consecutive moving scans
    turn_rad: float  # median |turn| between consecutive moving scans
    moving_scans: int  # consecutive scan pairs the medians are over

    def describe(self) -> str:
        return (
            f"scans {self.step_m:.3f} m and {np.degrees(self.turn_rad):.1f}° apart "
            f"(medians over {self.moving_scans} moving pairs)"
        )


def scan_spacing(
    scan_stamps: ArrayLike, odom_stamps: ArrayLike, odom_poses: ArrayLike
) -> ScanSpacing | None:
    """The spacing of the scans by the odometry interpolated at their stamps; None when the
    odometry covers fewer than two moving scan pairs."""
    ts = np.sort(np.asarray(scan_stamps, dtype=np.float64))
    to = np.asarray(odom_stamps, dtype=np.float64)
    po = np.asarray(odom_poses, dtype=np.float64).reshape(-1, 3)
    if len(to) < 2 or len(ts) < 3:
        return None
    order = np.argsort(to, kind="stable")
    to, po = to[order], po[order]
    ts = ts[(ts >= to[0]) & (ts <= to[-1])]
    if len(ts) < 3:
        return None
    at = se2.interpolate_trajectory(to, po, ts)
    inc = se2.between(at[:-1], at[1:])
    step = np.hypot(inc[:, 0], inc[:, 1])
    turn = np.abs(inc[:, 2])
    moving = (step > STANDING_M) | (turn > STANDING_RAD)
    if moving.sum() < 2:
        return None
    return ScanSpacing(
        float(np.median(step[moving])), float(np.median(turn[moving])), int(moving.sum())
    )
