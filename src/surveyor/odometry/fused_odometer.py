"""Streaming wheel + IMU fusion for SLAM: the continuous ``odom → base_link`` filter of REP 105.

Feed ``Odometry`` (or raw ``WheelState``) and ``Imu`` messages as they come; each wheel message
that advances the estimate gives back an ``Odometry`` (frame ``odom``, child ``base_link``,
pose and twist). The heading follows the bias-corrected IMU yaw rate, the distance the wheels
(the wheel yaw rate is fused only before the IMU's up axis is known and in IMU dropouts,
``fuse.wheel_yaw_rate``). No GPS or absolute poses: this is the filter whose pose never jumps,
which is what a scan matcher's extrapolator wants.

It is :func:`surveyor.odometry.fusion_run.fuse_messages`'s ``fused`` trajectory, one message at a
time: the same :class:`~surveyor.odometry.rep105_fusion.Rep105Fusion` odom filter, the same
adapters and the same stamp re-sorting (``input.reorder_window``), so an estimate comes out
once that many seconds of newer stamps have arrived, and the IMU samples inside a wheel
interval are fused with the wheel message that closes it. (The batch window also holds the GPS
messages; that changes when messages leave it, and so their order only for messages later than
the window.)

Virtual IMU messages (``Imu.virtual``, gravity only) are dropped before anything else sees
them; unusable records are skipped and counted in :attr:`FusedOdometer.skipped`.
"""

from __future__ import annotations

import math
from collections import Counter

import numpy as np

from surveyor.core import se3
from surveyor.core.arrays import F64
from surveyor.core.messages import Imu, Message, Odometry, WheelState
from surveyor.odometry.fusion_config import FusionConfig
from surveyor.odometry.fusion_inputs import (
    NONFINITE_IMU,
    VIRTUAL_IMU,
    ImuPlanar,
    WheelInput,
    finite_imu,
)
from surveyor.odometry.reorder_buffer import ReorderBuffer
from surveyor.odometry.rep105_fusion import Rep105Fusion
from surveyor.odometry.wheel_params import WheelParams

BAD_STAMP = "non-finite header stamp"
UNSUPPORTED = "not an Odometry, WheelState or Imu message"
OTHER_WHEEL_TYPE = "wheel message of another type than the first"
OTHER_IMU_FRAME = "imu from another frame than the first"


class FusedOdometer:
    """``add(msg)`` wheel / IMU messages in (roughly) time order, get fused ``Odometry`` back.

    The first wheel message fixes the wheel input (``Odometry`` or ``WheelState``, integrated
    with ``wheels``, default ``cfg.wheels``), the first IMU message the IMU frame; messages of
    the other kind or frame are skipped and counted (feed one topic of each).
    """

    def __init__(
        self,
        cfg: FusionConfig | None = None,
        wheels: WheelParams | None = None,
        frame_id: str = "odom",
        child_frame_id: str = "base_link",
    ) -> None:
        cfg = cfg or FusionConfig()
        if wheels is not None:
            cfg = cfg.model_copy(update={"wheels": wheels})
        self.cfg = cfg
        self.frame_id = frame_id
        self.child_frame_id = child_frame_id
        self.used: Counter[str] = Counter()  # "wheel", "imu": messages that reached the filter
        self._skipped: Counter[str] = Counter()
        # use_imu_rate=True costs nothing without IMU messages: "auto" then fuses the wheel
        # yaw rate, as fuse_messages does for a log without an IMU topic
        self._fusion = Rep105Fusion(cfg, use_imu_rate=True, global_filter=False)
        self._imu = ImuPlanar(cfg.imu.up_axis, cfg.imu.gravity_samples)
        self._wheel: WheelInput | None = None
        self._wheel_type: type | None = None
        self._imu_frame: str | None = None
        self._buffer = ReorderBuffer(cfg.input.reorder_window)
        self._out: list[Odometry] = []

    # --- input ---------------------------------------------------------------------------------

    def add(self, msg: Message) -> Odometry | None:
        """The newest estimate this message released (``None`` if none): see :meth:`add_all`."""
        out = self.add_all(msg)
        return out[-1] if out else None

    def add_all(self, msg: Message) -> list[Odometry]:
        """Every estimate this message released, oldest first.

        Usually zero or one; more when a message ends a gap in the stream, since the re-sorting
        window then lets several buffered wheel messages through at once.
        """
        if not isinstance(msg, Odometry | WheelState | Imu):
            self._skipped[UNSUPPORTED] += 1
            return []
        if isinstance(msg, Imu) and msg.virtual:  # sensors.virtual_imu: gravity only, no rates
            self._skipped[VIRTUAL_IMU] += 1
            return []
        if not math.isfinite(msg.stamp):
            self._skipped[BAD_STAMP] += 1
            return []
        self._out = []
        for item in self._buffer.push(msg.stamp, msg):
            self._handle(item)
        return self._out

    def flush(self) -> list[Odometry]:
        """The end of the stream: the estimates still held back by the re-sorting window."""
        self._out = []
        for item in self._buffer.flush():
            self._handle(item)
        self._fusion.finish()
        return self._out

    def _handle(self, msg: Odometry | WheelState | Imu) -> None:
        if isinstance(msg, Imu):
            self._handle_imu(msg)
            return
        if self._wheel is None:
            self._wheel_type = type(msg)
            self._wheel = WheelInput(self.cfg, type(msg).__name__, self._skipped)
        elif type(msg) is not self._wheel_type:
            self._skipped[OTHER_WHEEL_TYPE] += 1
            return
        s = self._wheel.add(msg)
        if s is None:
            return
        self.used["wheel"] += 1
        self._fusion.wheel(s, from_odometer=self._wheel_type is WheelState)
        self._out.append(self._estimate(s.stamp))

    def _handle_imu(self, msg: Imu) -> None:
        if self._imu_frame is None:
            self._imu_frame = msg.frame_id
        elif msg.frame_id != self._imu_frame:
            self._skipped[OTHER_IMU_FRAME] += 1
            return
        if not finite_imu(msg):
            self._skipped[NONFINITE_IMU] += 1
            return
        self.used["imu"] += 1
        rate, yaw = self._imu.add(msg, self.cfg.fuse.imu_orientation)
        self._fusion.imu(msg.stamp, rate, yaw, msg.linear_acceleration)

    def _estimate(self, stamp: float) -> Odometry:
        x = self._fusion.odom.x
        return Odometry(
            stamp=stamp,
            frame_id=self.frame_id,
            child_frame_id=self.child_frame_id,
            position=np.array([x[0], x[1], 0.0]),
            orientation=se3.yaw_to_quat(float(x[2])),
            linear_velocity=np.array([x[3], 0.0, 0.0]),
            angular_velocity=np.array([0.0, 0.0, x[4]]),
        )

    # --- state and counts ----------------------------------------------------------------------

    @property
    def initialized(self) -> bool:
        return self._fusion.odom.initialized

    @property
    def pose(self) -> F64:
        """``(x, y, θ)`` in odom at the last fused wheel stamp."""
        return self._fusion.odom.pose

    @property
    def pose_covariance(self) -> F64:
        return self._fusion.odom.pose_covariance

    @property
    def gate_rejections(self) -> dict[str, int]:
        """Measurements the chi-squared gate rejected, per kind (``wheel``, ``imu_yaw_rate``,
        ``zero_velocity``, ...; every kind tested so far, zeros included)."""
        return {k: c["rejected"] for k, c in self.gate_stats.items()}

    @property
    def gate_stats(self) -> dict[str, dict[str, int]]:
        """Per measurement kind: accepted, rejected, forced (let through after a streak)."""
        return self._fusion.odom.gate.stats.as_dict()

    @property
    def skipped(self) -> dict[str, int]:
        """Records not used, per reason (this class's, the adapters', the wheel odometer's)."""
        out = Counter(self._skipped)
        if self._wheel is not None:
            out.update(self._wheel.wheel_dropped)
        return dict(out)

    @property
    def gyro_bias(self) -> float:
        """The rest / quiet-stretch gyro bias subtracted from the IMU yaw rate (rad/s)."""
        return self._fusion.bias.bias

    @property
    def imu_up_axis(self) -> F64 | None:
        """The IMU axis found to point up (sensor frame); ``None`` until known."""
        return None if self._imu.up is None else self._imu.up.copy()

    @property
    def late_measurements(self) -> int:
        """Measurements older than the filter time (fused at the filter time)."""
        return self._fusion.odom.late
