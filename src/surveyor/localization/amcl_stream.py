"""AMCL over a stream of sensor messages: odometry and transforms in, each scan handed to the
filter with the odometry pose at its stamp and the scanner's mount.

Between filter updates (which come only after update_min_d / update_min_a of motion) every scan
still gets a pose, the way nav2's map → odom transform gives one: the last update's map ← odom
correction composed with the odometry at the scan's stamp. No I/O here.
"""

from __future__ import annotations

import time
from collections import Counter
from dataclasses import dataclass, field

import numpy as np

from surveyor.core import se2
from surveyor.core.arrays import F64
from surveyor.core.messages import Imu, LaserScan, Odometry, TransformStamped, WheelState
from surveyor.localization.amcl import Amcl, ScanObservation
from surveyor.mapping.odometry_input import OdometryInput
from surveyor.mapping.scan_input import ScanInput
from surveyor.mapping.scan_queue import NONFINITE_SCAN_STAMP, ScanQueue
from surveyor.odometry.wheel_params import WheelParams

NO_ODOMETRY = "scan without odometry at its stamp"
# The filter counts as converged when its estimate's position and heading standard deviations are
# below these (m, rad); as lost when, once converged, the filter says so (its fit drop above
# AmclOptions.lost_fit_drop) or the position spread exceeds LOST_STD (m); and as recovered when
# converged again with the fit drop below half of lost_fit_drop (hysteresis: one bad scan among
# people is no lost-and-found pair).
CONVERGED_STD = (0.25, 0.25)
LOST_STD = 1.0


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
    # 1 - w_fast / w_slow after each filter update (≥ 0): how far the recent fit of the scans
    # has dropped below its long-term level; augmented MCL's random-particle probability
    fit_drop: list[float] = field(default_factory=list)
    snapshots: list[ParticleSnapshot] = field(default_factory=list)
    mounts: list[F64] = field(default_factory=list)
    odometry: list[F64] = field(default_factory=list)  # odom pose of base_link, per scan
    events: list[dict[str, float | str]] = field(default_factory=list)  # lost / recovered
    converged_at: float | None = None  # stamp of the first converged update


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
        self.snapshot_every_s = snapshot_every_s
        self.track = AmclTrack()
        self.skipped: Counter[str] = Counter()
        self._waiting = ScanQueue(wait_seconds)
        self._map_to_odom: F64 | None = None
        self._covariance: F64 = np.full((3, 3), np.nan)
        self._state = "searching"  # or "tracking", after convergence

    def add_transform(self, msg: TransformStamped) -> None:
        self.scans.add_transform(msg)

    def add_odometry(self, msg: Odometry | WheelState) -> None:
        self.odometry.add(msg)
        for scan in self._waiting.covered(self.odometry.last_time):
            self._update(scan)

    def add_imu(self, msg: Imu) -> None:
        """IMU messages are not used by AMCL (the odometry carries the motion)."""

    def add_scan(self, scan: LaserScan) -> None:
        if not np.isfinite(scan.stamp):
            self.skipped[NONFINITE_SCAN_STAMP] += 1
            return
        for ready in self._waiting.push(scan):
            self._update(ready)

    def drain(self) -> None:
        self.odometry.flush()
        for scan in self._waiting.drain():
            self._update(scan)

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
            angles=np.asarray(scan.angles, dtype=np.float64),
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
            t.fit_drop.append(self.amcl.fit_drop)
            self._maybe_snapshot(scan.stamp)
            self._watch(scan.stamp)
        self.track.stamps.append(scan.stamp)
        self.track.poses.append(se2.compose(self._map_to_odom, odom))
        self.track.covariances.append(self._covariance)
        self.track.mounts.append(mount)
        self.track.odometry.append(odom)

    def _watch(self, stamp: float) -> None:
        """Convergence, lost and recovered events from the spread and the random injection."""
        cov = self._covariance
        std_xy = float(np.sqrt(max(cov[0, 0] + cov[1, 1], 0.0)))
        std_yaw = float(np.sqrt(max(cov[2, 2], 0.0)))
        converged = std_xy < CONVERGED_STD[0] and std_yaw < CONVERGED_STD[1]
        calm = self.amcl.fit_drop < 0.5 * self.amcl.options.lost_fit_drop
        t = self.track
        if self._state == "searching" and converged and (calm or t.converged_at is None):
            self._state = "tracking"
            if t.converged_at is None:
                t.converged_at = stamp
            else:
                t.events.append({"event": "recovered", "stamp": stamp})
        elif self._state == "tracking" and (self.amcl.lost or std_xy > LOST_STD):
            self._state = "searching"
            t.events.append({"event": "lost", "stamp": stamp})

    def _maybe_snapshot(self, stamp: float) -> None:
        snaps = self.track.snapshots
        first = self.track.stamps[0] if self.track.stamps else stamp
        if not snaps or stamp - snaps[-1].stamp >= self.snapshot_every_s:
            label = f"t = {stamp - first:.0f} s"
            snaps.append(ParticleSnapshot(stamp, self.amcl.particles.copy(), label))

    def poses(self) -> F64:
        return np.array(self.track.poses).reshape(-1, 3)

    def amcl_events(self) -> dict[str, object]:
        """Convergence and lost/recovered events for the report, with the distance the robot
        had travelled (odometry) at each."""
        t = self.track
        odom = np.array(t.odometry).reshape(-1, 2 + 1)
        travel = np.concatenate([[0.0], np.cumsum(np.hypot(*np.diff(odom[:, :2], axis=0).T))])
        stamps = np.asarray(t.stamps)

        def at(stamp: float) -> float:
            return float(travel[min(np.searchsorted(stamps, stamp), len(travel) - 1)])

        first = float(stamps[0]) if len(stamps) else 0.0
        conv = t.converged_at
        return {
            "converged_after_s": None if conv is None else conv - first,
            "converged_after_m": None if conv is None else at(conv),
            "events": [{**e, "travelled_m": at(float(e["stamp"]))} for e in t.events],
            "random_particles_injected": self.amcl.stats.injected,
        }
