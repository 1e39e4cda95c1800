"""Local SLAM over a stream of sensor messages: the input side every 2D job shares.

Feed it scans, odometry, IMU and transforms in stamp order (``add_scan``, ``add_odometry``,
``add_imu``, ``add_transform``), then ``drain()`` at the end of the log. Scans wait (up to
``input.odometry_wait_seconds`` of log time) for odometry covering their stamp, so the
prediction interpolates odometry rather than extrapolating it; then each goes through the scan
input (filters, mount, range data) into
:class:`~surveyor.mapping.local_trajectory_builder.LocalTrajectoryBuilder`. What happens to
each local result is the subclass's: the map builder adds nodes to its pose graph
(:mod:`surveyor.mapping.map_builder`); localization matches them against a frozen map.
No I/O here.
"""

from __future__ import annotations

from collections import Counter
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

from surveyor.core import se2
from surveyor.core.arrays import F64
from surveyor.core.messages import Imu, LaserScan, Odometry, TransformStamped, WheelState
from surveyor.mapping.gravity_alignment import GravityEstimator
from surveyor.mapping.imu_rotation import GyroYaw
from surveyor.mapping.local_matchers import LocalMatchers
from surveyor.mapping.local_trajectory_builder import LocalResult, LocalTrajectoryBuilder
from surveyor.mapping.map_config import MapConfig
from surveyor.mapping.odometry_input import OdometryInput
from surveyor.mapping.odometry_lag import OdometryLagTracker
from surveyor.mapping.scan_input import ScanFilter, ScanInput
from surveyor.mapping.scan_queue import NONFINITE_SCAN_STAMP, ScanQueue
from surveyor.odometry.odometry_calibration import OdometryCalibration
from surveyor.odometry.pose_extrapolator import PoseExtrapolator
from surveyor.odometry.wheel_params import WheelParams

ScanProgress = Callable[[int, float], None]  # scans done, log seconds since the first scan
PhaseProgress = Callable[[str], None]  # the name of the phase starting


@dataclass
class MapInputs:
    """What the log offers (the runner decides it from the log's topics)."""

    odometry: bool = False  # Odometry or WheelState messages will come
    wheels: WheelParams | None = None  # robot geometry: integrate WheelState, fuse wheels
    fuse_imu: bool = False  # fuse IMU messages with the odometry for the prediction
    level_with_imu: bool = False  # level scans by the IMU's tilt
    rotate_with_imu: bool = False  # no odometry: the gyro turns the prediction (imu_rotation)
    scan_filter: ScanFilter | None = None  # point filters on each scan (sensor frame)


class LocalSlamStream:
    def __init__(
        self, config: MapConfig, inputs: MapInputs, progress: ScanProgress | None = None
    ) -> None:
        self.config = config
        self.progress = progress
        # Stamps at which a new trajectory starts (start_trajectory), oldest first.
        self.trajectory_starts: list[float] = []
        self._past_locals: list[LocalTrajectoryBuilder] = []  # of the trajectories before
        self.skipped: Counter[str] = Counter()
        # Per scan, in the order matched:
        self.scan_stamps: list[float] = []
        self.scan_local: list[F64] = []
        self.scan_mounts: list[F64] = []  # the scanner's pose on the robot
        self._open_inputs(inputs, _calibration(config))

    def _open_inputs(self, inputs: MapInputs, calibration: OdometryCalibration | None) -> None:
        """The input side of one log: odometry, IMU, scan input and a fresh local SLAM."""
        config = self.config
        c = config.input
        self.odometry: OdometryInput | None = None
        if inputs.odometry:
            fusion = c.fusion if inputs.fuse_imu else None
            self.odometry = OdometryInput(inputs.wheels, fusion)
        self.gravity: GravityEstimator | None = None
        if inputs.level_with_imu:
            o = config.local_slam
            self.gravity = GravityEstimator(
                o.imu_gravity_time_constant,
                compensate_motion=o.imu_gravity_motion_compensation,
                accel_tolerance=o.imu_gravity_accel_tolerance,
                max_yaw_rate=o.imu_gravity_max_yaw_rate,
                motion_wait=o.imu_gravity_motion_wait,
                motion_window=o.imu_gravity_motion_window,
            )
        self.gyro: GyroYaw | None = None
        if inputs.rotate_with_imu:
            self.gyro = GyroYaw(gravity_samples=c.fusion.imu.gravity_samples)
        self._imu_mounted = False
        self._odometry_mounted = False
        r = config.range
        self.scans = ScanInput(
            c.tracking_frame,
            r.min_range,
            r.max_range,
            r.missing_data_ray_length,
            inputs.scan_filter,
        )
        old = getattr(self, "local", None)
        self.local = self._fresh_local(calibration, None if old is None else old.matchers)
        buffer = self.odometry.buffer if self.odometry is not None else None
        self.lag_tracker: OdometryLagTracker | None = None
        if buffer is not None:
            if c.odometry_time_offset == "auto":
                self.lag_tracker = OdometryLagTracker(c.odometry_lag)
            else:
                buffer.time_offset = float(c.odometry_time_offset)
        self._waiting = ScanQueue(c.odometry_wait_seconds)
        self._first_stamp: float | None = None

    def start_log(self, inputs: MapInputs) -> None:
        """Another log from here on, a new trajectory in the same map: what is left of the
        last log is matched, and its input side (odometry, transforms, IMU, local SLAM) is
        replaced by a new one; only the matchers are kept (another robot may have another
        odometry: no calibration carried over)."""
        self.drain()
        self.local.submaps.restart()
        self._past_locals.append(self.local)
        self._open_inputs(inputs, _calibration(self.config))
        self.on_trajectory_start()

    # --- messages in ----------------------------------------------------------------------

    def add_transform(self, msg: TransformStamped) -> None:
        self.scans.add_transform(msg)

    def add_odometry(self, msg: Odometry | WheelState) -> None:
        if self.odometry is not None:
            if not self._odometry_mounted:
                self._mount_odometry(msg)
            self.odometry.add(msg)
            self._release_covered()

    def _mount_odometry(self, msg: Odometry | WheelState) -> None:
        """Put the odometry's body frame on the tracking frame, once the transform is known
        (odometry of the tracking frame itself needs none)."""
        assert self.odometry is not None
        body = msg.child_frame_id if isinstance(msg, Odometry) else msg.frame_id
        tracking = self.config.input.tracking_frame
        if body in ("", tracking):
            self._odometry_mounted = True
            return
        pose = self.scans.known_mount(body, msg.stamp)
        if pose is not None:
            self._odometry_mounted = True
            if np.any(np.abs(pose) > 1e-9):
                self.odometry.mount = se2.inverse(pose)

    def add_imu(self, msg: Imu) -> None:
        if not self._imu_mounted and (self.gravity is not None or self.gyro is not None):
            self._imu_mounted = True  # mounted sensor: its rotation is looked up once
            mount = self.scans.transform(msg.frame_id, msg.stamp)
            if mount is not None:  # else the IMU's axes are taken as the tracking frame's
                for user in (self.gravity, self.gyro):
                    if user is not None:
                        user.mount = mount[:3, :3]
                if self.gravity is not None and self.gravity.motion is not None:
                    self.gravity.motion.lever = mount[:2, 3]  # the IMU's position on the robot
        if self.gravity is not None:
            self.gravity.add(msg)
        if self.gyro is not None:
            self.gyro.add(msg)
        if self.odometry is not None:
            if self.odometry.fusion is not None:
                self.odometry.add(msg)
            self._release_covered()

    def add_scan(self, scan: LaserScan) -> None:
        if not np.isfinite(scan.stamp):
            self.skipped[NONFINITE_SCAN_STAMP] += 1
            return
        if self.odometry is None:
            self._match(scan)
            return
        for ready in self._waiting.push(scan):
            self._match(ready)

    def drain(self) -> None:
        """Match the scans still waiting for odometry or accumulating (the end of the log)."""
        if self.odometry is not None:
            self.odometry.flush()
        for scan in self._waiting.drain():
            self._match(scan)
        for res in self.local.flush():
            self._record(res)

    def _release_covered(self) -> None:
        assert self.odometry is not None
        for scan in self._waiting.covered(self.odometry.last_time):
            self._match(scan)

    # --- local SLAM -----------------------------------------------------------------------

    def start_trajectory(self) -> None:
        """A new trajectory from the next scan on: local SLAM starts afresh — new submaps, the
        pose at its local frame's origin, no motion or odometry carried over — as for a robot
        put down somewhere unknown; the pose graph links it in by a search everywhere. What
        local SLAM learnt of the robot (odometry calibration, matchers) is kept."""
        for res in self.local.flush():
            self._record(res)
        old = self.local
        old.submaps.restart()  # its submaps are finished: the new trajectory searches them
        self._past_locals.append(old)
        self.local = self._fresh_local(old.extrapolator.calibration, old.matchers)
        self.on_trajectory_start()

    def _fresh_local(
        self, calibration: OdometryCalibration | None, matchers: LocalMatchers | None
    ) -> LocalTrajectoryBuilder:
        """Local SLAM from scratch over this log's odometry and IMU (``matchers`` reused)."""
        buffer = self.odometry.buffer if self.odometry is not None else None
        return LocalTrajectoryBuilder(
            self.config.local_slam,
            PoseExtrapolator(buffer, calibration=calibration),
            gravity=self.gravity,
            matchers=matchers,
            imu_rotation=self.gyro,
        )

    def on_trajectory_start(self) -> None:
        """A new trajectory starts with the next scan (the subclass's)."""

    def _match(self, scan: LaserScan) -> None:
        if self._first_stamp is None:
            self._first_stamp = scan.stamp
        if self.trajectory_starts and scan.stamp >= self.trajectory_starts[0]:
            while self.trajectory_starts and scan.stamp >= self.trajectory_starts[0]:
                self.trajectory_starts.pop(0)
            self.start_trajectory()
        data, mount = self.scans.range_data(scan)
        self.scan_mounts.append(mount)
        for res in self.local.add_scan(data):
            self._record(res)
        if self.progress is not None:
            self.progress(len(self.scan_mounts), scan.stamp - self._first_stamp)

    def _record(self, res: LocalResult) -> None:
        self.scan_stamps.append(res.stamp)
        self.scan_local.append(res.local_pose)
        # Only scans with odometry around them: across an odometry gap there is nothing to align.
        if (
            self.lag_tracker is not None
            and np.isfinite(res.score)
            and self.local.extrapolator.uses_odometry_at(res.stamp)
        ):
            self.lag_tracker.add(res.stamp, float(res.local_pose[2]))
            if self.lag_tracker.due():
                self._update_odometry_lag()
        self.on_local_result(res)

    def on_local_result(self, res: LocalResult) -> None:
        """What the job does with each scan's local result (the subclass's)."""

    def on_odometry_shifted(self) -> None:
        """The odometry's time offset changed: whatever holds odometry poses re-reads them."""

    def _update_odometry_lag(self) -> None:
        assert self.lag_tracker is not None and self.odometry is not None
        buffer = self.odometry.buffer
        t, p = buffer.raw()
        lag = self.lag_tracker.update(t, p[:, 2], buffer.time_offset)
        if lag is None:
            return
        buffer.time_offset = lag
        self.local.extrapolator.odometry_changed()
        self.on_odometry_shifted()

    # --- what the report says -------------------------------------------------------------

    def input_warnings(self) -> list[str]:
        out = list(self.scans.warnings)
        buffer = self.odometry.buffer if self.odometry is not None else None
        # Worth a warning from 20 ms on; below that it is within a scan-matching step of zero.
        if buffer is not None and self.lag_tracker is not None and abs(buffer.time_offset) >= 0.02:
            out.append(
                f"the odometry lags the scans by {buffer.time_offset:+.3f} s (estimated from "
                "the matched scans); its stamps were shifted by that much"
            )
        return out

    def input_stats(self) -> dict[str, object]:
        """Counts of the input side and of local SLAM, for the report."""
        local = self.local
        every = [*self._past_locals, local]
        buffer = self.odometry.buffer if self.odometry is not None else None
        adopted = self.lag_tracker.adopted if self.lag_tracker is not None else None
        stamps = self.scan_stamps
        return {
            "scans_used": len(stamps),
            "log_seconds": stamps[-1] - stamps[0] if len(stamps) > 1 else 0.0,
            "points_filtered": dict(self.scans.points_filtered),
            **(
                self.odometry.stats()
                if self.odometry is not None
                else {"fusion": None, "odometry_samples_rejected": 0}
            ),
            "odometry_time_offset": buffer.time_offset if buffer is not None else None,
            "odometry_lag_confidence": adopted.confidence if adopted is not None else None,
            "hypotheses_chosen": dict(sum((b.hypotheses_chosen for b in every), Counter())),
            "prior_overruled": sum(b.prior_overruled for b in every),
            "turns_declined": sum(b.turns_declined for b in every),
            "heading_priors": sum(b.heading_priors for b in every),
            "scans_without_odometry": sum(b.scans_without_odometry for b in every),
            "prediction": self.prediction_source(),
            "late_scans": sum(b.late_scans for b in every),
            "gaps": sum(b.gaps for b in every),
            "odometry_calibration": (
                None if (cal := local.extrapolator.calibration) is None else cal.summary()
            ),
            "gravity_alignment": (
                {
                    "imu_messages": self.gravity.messages,
                    "max_tilt_deg": float(np.degrees(self.gravity.max_tilt)),
                }
                if self.gravity is not None
                else None
            ),
        }

    def prediction_source(self) -> dict[str, object]:
        """What predicted the scan poses: ``odometry`` (wheel odometry, ``fused`` with the IMU),
        ``imu_rotation`` (no odometry: gyro rotation, translation from the last matched scans)
        or ``constant_velocity`` (no odometry, no IMU: the last matched motion repeated)."""
        if self.odometry is not None:
            source = "odometry_fused_with_imu" if self.odometry.fusion is not None else "odometry"
            return {"source": source}
        if self.gyro is None:
            return {"source": "constant_velocity"}
        return {
            "source": "imu_rotation",
            "scans_turned_by_gyro": self.local.scans_with_imu_rotation,
            **self.gyro.stats(),
        }

    def scan_mount_poses(self) -> F64:
        return np.array(self.scan_mounts).reshape(-1, 3)


def _calibration(config: MapConfig) -> OdometryCalibration | None:
    o = config.local_slam.odometry_calibration
    return OdometryCalibration(o) if o.enabled else None
