"""AMCL over a stream of sensor messages: odometry and transforms in, each scan handed to the
filter with the odometry pose at its stamp and the scanner's mount.

Between filter updates (which come only after update_min_d / update_min_a of motion) every scan
still gets a pose, the way nav2's map → odom transform gives one: the last update's map ← odom
correction composed with the odometry at the scan's stamp. No I/O here.
"""

from __future__ import annotations

import time
from collections import Counter, deque
from dataclasses import dataclass, field

import numpy as np

from surveyor.core import se2
from surveyor.core.arrays import F64
from surveyor.core.messages import Imu, LaserScan, Odometry, TransformStamped, WheelState
from surveyor.localization.amcl import Amcl, ScanObservation
from surveyor.mapping.odometry_input import OdometryInput
from surveyor.mapping.scan_input import ScanInput
from surveyor.odometry.wheel_params import WheelParams

NO_ODOMETRY = "scan without odometry at its stamp"
NONFINITE_STAMP = "scan with a non-finite stamp"


@dataclass
class ParticleSnapshot:
    stamp: float
    particles: F64  # (N, 3)
    label: str


@dataclass
class AmclTrack:
    """What the stream recorded, per scan and per filter update."""

    stamps: list[float] = field(default_factory=list)
    poses: list[F64] = field(default_factory=list)  # map pose of base_link, per scan
    covariances: list[F64] = field(default_factory=list)  # (3, 3), per scan
    update_stamps: list[float] = field(default_factory=list)
    update_ms: list[float] = field(default_factory=list)
    particle_counts: list[int] = field(default_factory=list)
    snapshots: list[ParticleSnapshot] = field(default_factory=list)
    mounts: list[F64] = field(default_factory=list)


class AmclStream:
    def __init__(
        self,
        amcl: Amcl,
        tracking_frame: str = "base_link",
        wheels: WheelParams | None = None,
        wait_seconds: float = 1.0,
        snapshot_every_s: float = 20.0,
    ) -> None:
        self.amcl = amcl
        self.odometry = OdometryInput(wheels)
        self.scans = ScanInput(tracking_frame, 0.0, float("inf"), 0.0)
        self.wait_seconds = wait_seconds
        self.snapshot_every_s = snapshot_every_s
        self.track = AmclTrack()
        self.skipped: Counter[str] = Counter()
        self._waiting: deque[LaserScan] = deque()
        self._map_to_odom: F64 | None = None
        self._covariance: F64 = np.full((3, 3), np.nan)

    def add_transform(self, msg: TransformStamped) -> None:
        self.scans.add_transform(msg)

    def add_odometry(self, msg: Odometry | WheelState) -> None:
        self.odometry.add(msg)
        while self._waiting and self.odometry.last_time >= self._waiting[0].stamp:
            self._update(self._waiting.popleft())

    def add_imu(self, msg: Imu) -> None:
        """IMU messages are not used by AMCL (the odometry carries the motion)."""

    def add_scan(self, scan: LaserScan) -> None:
        if not np.isfinite(scan.stamp):
            self.skipped[NONFINITE_STAMP] += 1
            return
        self._waiting.append(scan)
        while self._waiting and scan.stamp - self._waiting[0].stamp > self.wait_seconds:
            self._update(self._waiting.popleft())

    def drain(self) -> None:
        self.odometry.flush()
        while self._waiting:
            self._update(self._waiting.popleft())

    def _update(self, scan: LaserScan) -> None:
        buf = self.odometry.buffer
        if not len(buf) or not buf.covers(scan.stamp, tolerance=0.5):
            self.skipped[NO_ODOMETRY] += 1
            return
        odom = buf.at(scan.stamp)
        mount = self.scans.mount(scan.frame_id, scan.stamp)
        ranges = np.asarray(scan.ranges, dtype=np.float64)
        ranges = np.where(scan.valid_mask() | (ranges >= scan.range_max), ranges, np.nan)
        obs = ScanObservation(
            origin=mount[:2].copy(),
            heading=float(mount[2]),
            angles=scan.angles(),
            ranges=ranges,
            range_max=float(scan.range_max) if np.isfinite(scan.range_max) else 30.0,
            range_min=float(scan.range_min),
        )
        t0 = time.perf_counter()
        updated = self.amcl.update(odom, obs)
        if updated or self._map_to_odom is None:
            pose, cov = self.amcl.estimate()
            self._map_to_odom = se2.compose(pose, se2.inverse(odom))
            self._covariance = cov
        if updated:
            t = self.track
            t.update_ms.append(1000.0 * (time.perf_counter() - t0))
            t.update_stamps.append(scan.stamp)
            t.particle_counts.append(len(self.amcl.particles))
            self._maybe_snapshot(scan.stamp)
        self.track.stamps.append(scan.stamp)
        self.track.poses.append(se2.compose(self._map_to_odom, odom))
        self.track.covariances.append(self._covariance)
        self.track.mounts.append(mount)

    def _maybe_snapshot(self, stamp: float) -> None:
        snaps = self.track.snapshots
        first = self.track.stamps[0] if self.track.stamps else stamp
        if not snaps or stamp - snaps[-1].stamp >= self.snapshot_every_s:
            label = f"t = {stamp - first:.0f} s"
            snaps.append(ParticleSnapshot(stamp, self.amcl.particles.copy(), label))

    def poses(self) -> F64:
        return np.array(self.track.poses).reshape(-1, 3)
