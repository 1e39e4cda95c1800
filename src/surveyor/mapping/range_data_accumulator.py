"""Merge several consecutive range data into one before matching (Cartographer's
``num_accumulated_range_data``).

Some scanners publish each revolution as several partial messages, or scan so few points that
one message is a poor match. The accumulator collects ``num`` consecutive range data and merges
them into the tracking frame at the stamp of the *last* one: each part's points are moved by
the robot's motion from its own stamp to that last stamp (given by the caller, from the pose
extrapolator). Each part keeps its own sensor origin, so when the merged scan is inserted its
rays — hits and no-return misses alike — are cast from where they were really measured.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

from surveyor.core import se2
from surveyor.core.arrays import F64
from surveyor.sensors.scan_points import RangeData

# (t_part, t_last) → the tracking frame at t_part as a pose in the tracking frame at t_last
RelativeMotion = Callable[[float, float], F64]


@dataclass(slots=True)
class AccumulatedRangeData:
    merged: RangeData  # all parts in the tracking frame at the last stamp, last part's origin
    parts: list[RangeData]  # each part in that same frame, with its own origin
    part_poses: F64  # (n, 3): each part's tracking pose in that frame (the last is zero)
    sources: list[RangeData]  # the parts as they were added (each in its own tracking frame)


def merge_range_data(parts: list[RangeData], motion: RelativeMotion) -> AccumulatedRangeData:
    """``parts`` (oldest first) expressed in the tracking frame at the last part's stamp."""
    if not parts:
        raise ValueError("nothing to merge")
    last = parts[-1].stamp
    poses = np.zeros((len(parts), 3))
    moved: list[RangeData] = []
    for i, p in enumerate(parts):
        if i < len(parts) - 1:
            poses[i] = motion(p.stamp, last)
        moved.append(
            RangeData(
                p.stamp,
                se2.transform_points(poses[i], p.origin[None, :])[0],
                se2.transform_points(poses[i], p.hits),
                se2.transform_points(poses[i], p.misses),
            )
        )
    merged = RangeData(
        last,
        moved[-1].origin.copy(),
        np.concatenate([m.hits for m in moved]).reshape(-1, 2),
        np.concatenate([m.misses for m in moved]).reshape(-1, 2),
    )
    return AccumulatedRangeData(merged, moved, poses, list(parts))


class RangeDataAccumulator:
    """Collects ``num`` range data, then hands them over merged."""

    def __init__(self, num: int) -> None:
        if num < 1:
            raise ValueError(f"num_accumulated_range_data must be ≥ 1, got {num}")
        self.num = num
        self._parts: list[RangeData] = []

    def __len__(self) -> int:
        return len(self._parts)

    def add(self, data: RangeData) -> bool:
        """Keep ``data``; True when ``num`` parts are waiting to be merged."""
        self._parts.append(data)
        return len(self._parts) >= self.num

    def take(self, motion: RelativeMotion) -> AccumulatedRangeData | None:
        """The waiting parts merged (also fewer than ``num``, e.g. at the end), then empty."""
        if not self._parts:
            return None
        parts, self._parts = self._parts, []
        return merge_range_data(parts, motion)
