"""Predicts the tracking pose at a new scan time from odometry, or from past matched poses.

With odometry, the prediction is the last matched pose moved by the odometry delta between the
two scan times. Without odometry it repeats the last per-scan motion: per-scan rather than
per-second, because logs such as intel stamp scans at delivery time and velocities from stamps
are then wildly wrong.
"""

from __future__ import annotations

import numpy as np

from surveyor.core import se2
from surveyor.core.arrays import F64
from surveyor.odometry.odometry_buffer import OdometryBuffer
from surveyor.odometry.odometry_calibration import OdometryCalibration


class PoseExtrapolator:
    def __init__(
        self,
        odometry: OdometryBuffer | None = None,
        damping: float = 1.0,
        calibration: OdometryCalibration | None = None,
    ) -> None:
        self.odometry = odometry
        # Learns odometry's scale and drift from the matched poses and corrects the prediction.
        self.calibration = calibration
        self._calibrated_odom: F64 | None = None  # corrected odometry at the last pose
        self.damping = damping  # fraction of the last motion assumed to continue without odom
        self._last_pose: F64 | None = None
        self._last_delta = np.zeros(3)
        self._prev_pose: F64 | None = None  # the pose before the last, and the motion into it
        self._prev_delta = np.zeros(3)
        self._last_odom: F64 | None = None
        self._last_t = float("nan")
        # A pose taken as out of capture order (see add_late_pose), until the next in order.
        self._late_pose: F64 | None = None

    def uses_odometry_at(self, t: float) -> bool:
        return self.odometry is not None and self.odometry.covers(t, tolerance=0.5)

    def odometry_silence(self, t0: float, t1: float) -> float:
        """Longest stretch of ``[t0, t1]`` without odometry (all of it without odometry)."""
        if self.odometry is None:
            return t1 - t0
        return self.odometry.longest_silence(t0, t1)

    def odometry_at(self, t: float) -> F64 | None:
        """The odometry pose interpolated at ``t``, when odometry covers it."""
        if self.uses_odometry_at(t):
            assert self.odometry is not None
            return self.odometry.at(t)
        return None

    def predict(self, t: float) -> F64:
        if self._last_pose is None:
            return np.zeros(3)
        now = self.odometry_at(t)
        if self._last_odom is not None and now is not None:
            return se2.compose(self._last_pose, self._odometry_step(self._last_odom, now))
        return self.predict_from_poses()

    def _odometry_step(self, start: F64, end: F64) -> F64:
        step = se2.between(start, end)
        return step if self.calibration is None else self.calibration.correct(step)

    def measured_heading_drift(self) -> float | None:
        """Odometry's heading drift (rad/m) as the calibration measured it; None before it
        has (no calibration, or not enough motion compared yet)."""
        if self.calibration is None or not self.calibration.active:
            return None
        return self.calibration.parameters()[2]

    def heading_noise(self, t: float) -> float | None:
        """1σ (rad) of the predicted heading change from the last pose to ``t``, by the noise
        the calibration measured for odometry steps of that length and turn; None without it
        (no calibration yet, or no odometry over the step)."""
        step = self._calibrated_step_to(t)
        if step is None:
            return None
        assert self.calibration is not None
        return self.calibration.heading_noise(float(np.hypot(step[0], step[1])), float(step[2]))

    def note_heading_deviation(self, t: float, deviation: float) -> None:
        """A prior-free match of the scan at ``t`` turned ``deviation`` (rad) away from the
        predicted heading: data for the calibration's heading-noise model."""
        step = self._calibrated_step_to(t)
        if step is not None:
            assert self.calibration is not None
            self.calibration.add_heading_deviation(step, deviation)

    def _calibrated_step_to(self, t: float) -> F64 | None:
        """The raw odometry step from the last pose to ``t`` when a calibration would use it
        (None without a calibration, a last pose's odometry, or odometry at ``t``)."""
        if self.calibration is None or self._last_odom is None:
            return None
        now = self.odometry_at(t)
        return None if now is None else se2.between(self._last_odom, now)

    def graph_odometry(self, t: float) -> F64 | None:
        """The odometry pose for a graph node at ``t``: corrected by the calibration when that
        is on and ``t`` is the last pose's stamp, else as odometry reports it."""
        if self._calibrated_odom is not None and t == self._last_t:
            return self._calibrated_odom.copy()
        return self.odometry_at(t)

    def predict_from_poses(self, damping: float | None = None) -> F64:
        """The prediction without odometry: the last per-scan motion repeated, scaled by
        ``damping`` (default: the extrapolator's own)."""
        if self._last_pose is None:
            return np.zeros(3)
        d = self.damping if damping is None else damping
        return se2.compose(self._last_pose, d * self._last_delta)

    @property
    def last_time(self) -> float:
        """Stamp of the last matched pose (NaN before the first)."""
        return self._last_t

    def predict_with_rotation(self, dyaw: float, damping: float | None = None) -> F64:
        """The prediction without odometry when a gyro measured the heading change ``dyaw``
        since the last pose: the last per-scan translation (scaled by ``damping``) in the last
        pose's frame, turned by ``dyaw`` (Cartographer's extrapolator with an IMU)."""
        if self._last_pose is None:
            return np.zeros(3)
        d = self.damping if damping is None else damping
        step = np.array([d * self._last_delta[0], d * self._last_delta[1], dyaw])
        return se2.compose(self._last_pose, step)

    def predict_skipping_last(self, damping: float | None = None) -> F64 | None:
        """As :meth:`predict_from_poses` from the pose before the last, as if the last scan
        had not come: delivery-time stamps put a scan captured several scans earlier between
        two in order, and the motion into and out of it then misleads (None: no such pose)."""
        if self._late_pose is not None:
            # The chain already skips the late scan: the rival is that it was not late.
            return self._late_pose.copy()
        if self._prev_pose is None:
            return None
        d = self.damping if damping is None else damping
        return se2.compose(self._prev_pose, d * self._prev_delta)

    def is_backtrack(self, pose: F64, min_step: float, backtrack: float) -> bool:
        """Whether ``pose`` lies more than ``backtrack`` (m) behind the last pose along the
        last step's direction, that step being at least ``min_step`` long: a robot moving a few
        cm per scan does not reverse by decimetres between two scans, a late scan does."""
        if self._last_pose is None or self._late_pose is not None:
            # Two in a row behind: the robot did turn back, the chain must follow it.
            return False
        step = self._last_delta[:2]
        length = float(np.hypot(step[0], step[1]))
        if length < min_step:
            return False
        # Both steps in the frame of the pose before the last (the last step's own frame).
        c, s = np.cos(self._last_delta[2]), np.sin(self._last_delta[2])
        d = se2.between(self._last_pose, pose)[:2]
        along = ((c * d[0] - s * d[1]) * step[0] + (s * d[0] + c * d[1]) * step[1]) / length
        return bool(along < -backtrack)

    def add_late_pose(self, t: float, pose: F64) -> None:
        """A matched pose of a scan captured earlier than its stamp says: it is kept as the
        rival hypothesis for the next scan but does not move the in-order chain, so the next
        prediction continues the motion from before it."""
        self._late_pose = np.asarray(pose, dtype=np.float64).copy()

    def add_pose(self, t: float, pose: F64) -> None:
        self._late_pose = None
        odom = self.odometry_at(t)
        if self._last_pose is not None:
            self._prev_pose, self._prev_delta = self._last_pose, self._last_delta
            self._last_delta = se2.between(self._last_pose, pose)
            if self.calibration is not None:
                self._calibrate(odom)
        self._last_pose = np.asarray(pose, dtype=np.float64).copy()
        self._last_t = t
        self._last_odom = odom

    def _calibrate(self, odom: F64 | None) -> None:
        """Compare the odometry step into the new pose with the matched one, and carry the
        corrected odometry chain on."""
        assert self.calibration is not None
        if odom is None or self._last_odom is None:
            self._calibrated_odom = None
            return
        if self._calibrated_odom is None:
            self._calibrated_odom = self._last_odom.copy()
        self._calibrated_odom = se2.compose(
            self._calibrated_odom, self._odometry_step(self._last_odom, odom)
        )
        self.calibration.add(se2.between(self._last_odom, odom), self._last_delta)

    def odometry_changed(self) -> None:
        """Re-read the odometry at the last pose after the buffer's time offset changed."""
        if self._last_pose is not None:
            self._last_odom = self.odometry_at(self._last_t)
