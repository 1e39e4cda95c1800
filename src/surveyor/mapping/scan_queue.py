"""Scans waiting for odometry that covers their stamp, so a job can interpolate odometry at each
scan instead of extrapolating it. A scan leaves the queue when odometry reaches its stamp, or
when a scan ``wait_seconds`` (log time) newer arrives — then it goes on without."""

from __future__ import annotations

from collections import deque

from surveyor.core.messages import LaserScan

NONFINITE_SCAN_STAMP = "scan with a non-finite stamp"


class ScanQueue:
    def __init__(self, wait_seconds: float) -> None:
        self.wait_seconds = wait_seconds
        self._waiting: deque[LaserScan] = deque()

    def push(self, scan: LaserScan) -> list[LaserScan]:
        """Queue ``scan``; returns the scans that waited long enough, oldest first."""
        self._waiting.append(scan)
        out = []
        while self._waiting and scan.stamp - self._waiting[0].stamp > self.wait_seconds:
            out.append(self._waiting.popleft())
        return out

    def covered(self, odometry_until: float) -> list[LaserScan]:
        """The scans the odometry now covers (stamped at or before ``odometry_until``)."""
        out = []
        while self._waiting and odometry_until >= self._waiting[0].stamp:
            out.append(self._waiting.popleft())
        return out

    def drain(self) -> list[LaserScan]:
        """Every scan still waiting (the end of the log)."""
        out = list(self._waiting)
        self._waiting.clear()
        return out
