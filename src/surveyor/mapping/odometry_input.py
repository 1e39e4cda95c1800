"""The odometry that predicts scan poses: the poses a robot published, wheel states integrated
here, or either fused with an IMU (REP 105's continuous odom → base_link filter), collected in
one time-indexed buffer.

Odometry is the motion of its body frame (an Odometry message's child frame, a wheel state's
frame). Where that is not the tracking frame, each pose is moved onto the tracking frame by the
tracking frame's pose on the body (``mount``): a turn in place about the body moves a tracking
frame mounted ahead of it sideways.
"""

from __future__ import annotations

import numpy as np

from surveyor.core import se2
from surveyor.core.arrays import F64
from surveyor.core.messages import Imu, Odometry, WheelState
from surveyor.odometry.fused_odometer import FusedOdometer
from surveyor.odometry.fusion_config import FusionConfig
from surveyor.odometry.odometry_buffer import OdometryBuffer
from surveyor.odometry.wheel_odometry import WheelOdometer
from surveyor.odometry.wheel_params import WheelParams


class OdometryInput:
    """``wheels``: integrate ``WheelState`` messages with this geometry (else only ``Odometry``
    poses are taken); ``fusion``: fuse odometry and IMU messages with this configuration."""

    def __init__(
        self, wheels: WheelParams | None = None, fusion: FusionConfig | None = None
    ) -> None:
        self.buffer = OdometryBuffer()
        # The tracking frame's pose (x, y, yaw) in the odometry's body frame; None: the same.
        self.mount: F64 | None = None
        self.wheels = WheelOdometer(wheels) if wheels is not None and fusion is None else None
        self.fusion = FusedOdometer(fusion, wheels=wheels) if fusion is not None else None

    def add(self, msg: Odometry | WheelState | Imu) -> None:
        if self.fusion is not None:
            for est in self.fusion.add_all(msg):
                self._put(est.stamp, est.pose2d)
        elif isinstance(msg, WheelState):
            if self.wheels is not None and (odo := self.wheels.update(msg)) is not None:
                self._put(odo.stamp, odo.pose2d)
        elif isinstance(msg, Odometry):
            self._put(msg.stamp, msg.pose2d)

    def _put(self, stamp: float, body: F64) -> None:
        pose = body if self.mount is None else se2.compose(np.asarray(body), self.mount)
        self.buffer.add(stamp, pose)

    def flush(self) -> None:
        """The fused estimates still held back for reordering (the end of the log)."""
        if self.fusion is not None:
            for est in self.fusion.flush():
                self._put(est.stamp, est.pose2d)

    @property
    def last_time(self) -> float:
        return self.buffer.last_time

    def stats(self) -> dict[str, object]:
        return {
            "fusion": (
                {"gate_rejections": self.fusion.gate_rejections, "skipped": self.fusion.skipped}
                if self.fusion is not None
                else None
            ),
            "odometry_samples_rejected": self.buffer.rejected,
        }
