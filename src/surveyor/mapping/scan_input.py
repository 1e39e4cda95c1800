"""From a LaserScan to the range data local SLAM matches: point filters, the scanner's mount on
the robot (from the transform tree), and the scan's returns in the tracking frame."""

from __future__ import annotations

from collections import Counter
from dataclasses import replace
from typing import Protocol

import numpy as np

from surveyor.core.arrays import F64
from surveyor.core.errors import TransformError
from surveyor.core.messages import LaserScan, TransformStamped
from surveyor.core.transform_tree import TransformTree
from surveyor.sensors.filter_chain import FilterResult
from surveyor.sensors.scan_points import RangeData, scan_to_range_data


class ScanFilter(Protocol):
    def apply_scan(self, scan: LaserScan) -> FilterResult: ...


def filter_scan(chain: ScanFilter, scan: LaserScan, removed: Counter[str]) -> LaserScan:
    """The scan with the beams the filters remove turned into no-returns (NaN)."""
    res = chain.apply_scan(scan)
    for name, n in res.stats.removed:
        removed[name] += n
    keep = np.flatnonzero(scan.valid_mask())[res.stats.kept]
    ranges = np.full_like(scan.ranges, np.nan)
    ranges[keep] = scan.ranges[keep]
    return replace(scan, ranges=ranges)


class ScanInput:
    """Scans and transforms in, range data in the tracking frame out.

    Mounted sensors are static: each frame's pose on the robot is kept from its first successful
    lookup; while the tree has no transform to the tracking frame, the scanner is taken as
    mounted at the tracking frame's origin (one warning per frame).
    """

    def __init__(
        self,
        tracking_frame: str,
        min_range: float,
        max_range: float,
        missing_data_ray_length: float,
        scan_filter: ScanFilter | None = None,
    ) -> None:
        self.tracking_frame = tracking_frame
        self.ranges = (min_range, max_range, missing_data_ray_length)
        self.scan_filter = scan_filter
        self.tree = TransformTree(extrapolation=1.0, max_history=2000)
        self.points_filtered: Counter[str] = Counter()
        self.warnings: list[str] = []
        self._mounts: dict[str, F64] = {}
        self._unknown: set[str] = set()

    def add_transform(self, msg: TransformStamped) -> None:
        self.tree.add(msg)

    def mount(self, frame: str, stamp: float) -> F64:
        """The pose of ``frame`` in the tracking frame (x, y, yaw)."""
        cached = self._mounts.get(frame)
        if cached is not None:
            return cached
        try:
            pose = self.tree.lookup_2d(self.tracking_frame, frame, stamp)
        except TransformError as e:
            if frame not in self._unknown:
                self._unknown.add(frame)
                self.warnings.append(
                    f"no transform {self.tracking_frame} → {frame!r} ({e}); using the identity"
                )
            return np.zeros(3)
        self._mounts[frame] = pose
        return pose

    def known_mount(self, frame: str, stamp: float) -> F64 | None:
        """The pose of ``frame`` in the tracking frame (x, y, yaw), None (no warning) while the
        tree does not know it."""
        try:
            return self.tree.lookup_2d(self.tracking_frame, frame, stamp)
        except TransformError:
            return None

    def transform(self, frame: str, stamp: float) -> F64 | None:
        """The 4×4 pose of ``frame`` (an IMU's) in the tracking frame, None (and a warning)
        when the tree does not know it."""
        try:
            return self.tree.lookup(self.tracking_frame, frame, stamp)
        except TransformError as e:
            self.warnings.append(
                f"no transform {self.tracking_frame} → {frame!r} ({e}); the IMU's axes are "
                "taken as the tracking frame's for leveling"
            )
            return None

    def range_data(self, scan: LaserScan) -> tuple[RangeData, F64]:
        """The scan's returns in the tracking frame, and the scanner's mount pose."""
        if self.scan_filter is not None:
            scan = filter_scan(self.scan_filter, scan, self.points_filtered)
        mount = self.mount(scan.frame_id, scan.stamp)
        return scan_to_range_data(scan, mount, *self.ranges), mount
