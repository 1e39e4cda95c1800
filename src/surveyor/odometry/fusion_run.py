"""Odometry fusion over a message stream: wheel-only, IMU-aided and filtered trajectories.

Three estimates from one pass over the stream, all starting at the first wheel odometry pose:

- ``wheel``: the wheel odometry as the robot published it (``Odometry`` poses), or as
  :class:`~surveyor.odometry.wheel_odometry.WheelOdometer` integrates raw ``WheelState``
  messages (encoder ticks, speed + steering) when the log has no odometry topic;
- ``imu_aided``: dead reckoning with the wheel speed along the IMU yaw
  (:func:`~surveyor.odometry.imu_mechanization.yaw_from_imu`, gyro bias from the samples taken
  while the wheels stood still);
- ``fused``: the EKF or UKF (:mod:`surveyor.odometry.ekf`, :mod:`surveyor.odometry.ukf`) fusing
  wheel speed, IMU yaw rate (and, if asked, IMU orientation) with chi-squared gating.

REP 105 has two filters, which :class:`~surveyor.odometry.rep105_fusion.Rep105Fusion`
composes: the *odom* filter (``odom → base_link``) takes only continuous inputs, so its pose
never jumps — that is ``fused``; the *global* filter (``map → base_link``, publishing
``map → odom``) takes the same inputs plus GPS in local ENU and/or absolute poses (SLAM, AMCL),
as seed 002 §3.3.1's second EKF. Its trajectory is ``fused_global``, in the map (= ENU)
frame. GPS that the global filter fused is no independent check of it: compare ``fused`` (no
GPS) with the GPS for an honest odometry figure.

Messages are re-sorted by header stamp in a short window (``input.reorder_window``), since logs
store receive order. Records that cannot be used (non-finite values, stamps going back) are
skipped and counted; nothing raises on bad data.

The pieces live in their own modules: :mod:`~surveyor.odometry.fusion_topics` (which
topics), :mod:`~surveyor.odometry.reorder_buffer`, :mod:`~surveyor.odometry.fusion_inputs`
(IMU and wheel adapters), :mod:`~surveyor.odometry.rest_gyro_bias`,
:mod:`~surveyor.odometry.rep105_fusion` (the filters) and :mod:`~surveyor.odometry.imu_aided`;
this one runs them over a stream. Opening a log is the job's
(:mod:`surveyor.pipelines.odometry_job`). :class:`~surveyor.odometry.fused_odometer.FusedOdometer`
is the odom filter alone, streaming, for SLAM.
"""

from __future__ import annotations

import math
import time
from collections import Counter
from collections.abc import Callable, Iterable
from dataclasses import dataclass
from typing import Any

import numpy as np

from surveyor.core import se3
from surveyor.core.arrays import F64
from surveyor.core.errors import InputError
from surveyor.core.messages import Imu, Message, NavSatFix, Odometry, PoseStamped
from surveyor.core.trajectory import Trajectory
from surveyor.odometry.fusion_config import FusionConfig
from surveyor.odometry.fusion_inputs import (
    NONFINITE_IMU,
    VIRTUAL_IMU,
    ImuPlanar,
    WheelInput,
    finite_imu,
)
from surveyor.odometry.fusion_topics import FusionTopics
from surveyor.odometry.gps_enu import GpsToEnu, GpsTrack, GpsTrackBuilder
from surveyor.odometry.imu_aided import ImuRecord, imu_aided_trajectory
from surveyor.odometry.reorder_buffer import ReorderBuffer
from surveyor.odometry.rep105_fusion import Rep105Fusion

__all__ = ["FusionResult", "FusionRun", "FusionTopics", "fuse_messages"]

Progress = Callable[[int, int, float], None]  # (messages done, messages expected, log seconds)

NONFINITE_POSE = "pose with non-finite values"
BAD_STAMP = "non-finite header stamp"


@dataclass
class FusionResult:
    wheel: Trajectory  # odom frame, as the wheel odometry had it
    imu_aided: Trajectory | None  # odom frame; None without an IMU
    fused: Trajectory  # odom filter (wheel + IMU, no GPS), odom frame
    fused_global: Trajectory | None  # global filter (+ GPS / poses), map frame (ENU with GPS)
    gps: GpsTrack | None  # every usable fix in ENU (for comparison), None without GPS topic
    topics: FusionTopics
    filter_kind: str
    used: dict[str, int]  # messages that reached the fusion, per topic
    skipped: dict[str, int]  # per reason (the reader's, the fusion's, the wheel odometer's)
    problems: list[str]
    gate: dict[str, dict[str, dict[str, int]]]  # filter → measurement kind → counts
    info: dict[str, Any]  # gyro bias, IMU up axis, late measurements, wall time, ...

    def report(self) -> dict[str, Any]:
        return {
            "topics": {
                "odometry": self.topics.odom,
                "odometry_kind": self.topics.odom_kind,
                "imu": self.topics.imu,
                "gps": self.topics.gps,
                "pose": self.topics.pose,
            },
            "filter": self.filter_kind,
            "messages_used": self.used,
            "messages_skipped": self.skipped,
            "problems": self.problems,
            "gate": self.gate,
            "gate_rejections": {
                name: {k: c["rejected"] for k, c in kinds.items()}
                for name, kinds in self.gate.items()
            },
            "poses": {
                "wheel": len(self.wheel),
                "imu_aided": len(self.imu_aided) if self.imu_aided is not None else 0,
                "fused": len(self.fused),
                "fused_global": len(self.fused_global) if self.fused_global is not None else 0,
            },
            **self.info,
        }


class FusionRun:
    """One fusion pass: :meth:`handle` each message in stamp order, then :meth:`result`."""

    def __init__(self, topics: FusionTopics, cfg: FusionConfig) -> None:
        self.topics = topics
        self.cfg = cfg
        self.t_wall = time.perf_counter()
        self.skipped: Counter[str] = Counter()
        self.used: Counter[str] = Counter()
        self.wheel_in = WheelInput(cfg, topics.odom_kind or "Odometry", self.skipped)
        self.imu_in = ImuPlanar(cfg.imu.up_axis, cfg.imu.gravity_samples)
        self.want_global = (cfg.fuse.gps and topics.gps is not None) or (
            cfg.fuse.pose and topics.pose is not None
        )
        self.fusion = Rep105Fusion(cfg, topics.imu is not None, self.want_global)
        self.gps: GpsTrackBuilder | None = None
        if topics.gps is not None:
            g = cfg.gps
            self.gps = GpsTrackBuilder(GpsToEnu(g.origin, g.min_status, g.max_horizontal_std))
        self.imu_rec = ImuRecord()
        self.w_t: list[float] = []  # per wheel sample: stamp, wheel pose, distance,
        self.w_pose: list[F64] = []
        self.w_ds: list[float] = []
        self.f_pose: list[F64] = []  # odom filter pose
        self.g_t: list[float] = []  # global filter pose, once it has started
        self.g_pose: list[F64] = []

    def handle(self, topic: str, msg: Message) -> None:
        """One message (in stamp order) to the input it belongs to."""
        t = self.topics
        if topic == t.odom:
            self._wheel(topic, msg)
        elif topic == t.imu and isinstance(msg, Imu):
            self._imu(topic, msg)
        elif topic == t.gps and isinstance(msg, NavSatFix) and self.gps is not None:
            fix = self.gps.add(msg)
            if fix is not None:
                self.used[topic] += 1
                if self.cfg.fuse.gps:
                    self.fusion.gps(fix)
        elif topic == t.pose and isinstance(msg, PoseStamped | Odometry):
            self._pose(topic, msg)

    def _wheel(self, topic: str, msg: Message) -> None:
        s = self.wheel_in.add(msg)
        if s is None:
            return
        fusion = self.fusion
        self.used[topic] += 1
        fusion.wheel(s, from_odometer=self.topics.odom_kind == "WheelState")
        self.w_t.append(s.stamp)
        self.w_pose.append(s.pose)
        self.w_ds.append(s.ds)
        self.f_pose.append(fusion.odom.pose)
        if fusion.global_ready:
            assert fusion.global_ is not None
            self.g_t.append(s.stamp)
            self.g_pose.append(fusion.global_.pose)

    def _imu(self, topic: str, msg: Imu) -> None:
        if not finite_imu(msg):
            self.skipped[NONFINITE_IMU] += 1
            return
        if getattr(msg, "virtual", False):  # sensors.virtual_imu: gravity only, no rates
            self.skipped[VIRTUAL_IMU] += 1
            return
        self.used[topic] += 1
        self.imu_rec.add(msg, self.fusion.at_rest)
        rate, yaw = self.imu_in.add(msg, self.cfg.fuse.imu_orientation)
        self.fusion.imu(msg.stamp, rate, yaw, msg.linear_acceleration)

    def _pose(self, topic: str, msg: PoseStamped | Odometry) -> None:
        p = np.concatenate([msg.position, msg.orientation])
        if not np.all(np.isfinite(p)):
            self.skipped[NONFINITE_POSE] += 1
            return
        self.used[topic] += 1
        pose2d = np.array([msg.position[0], msg.position[1], se3.quat_to_yaw(msg.orientation)])
        self.fusion.pose(msg.stamp, pose2d)

    def result(self) -> FusionResult:
        """The trajectories and counts once every message was handled (the filters flushed)."""
        self.fusion.finish()
        if not self.w_t:
            raise InputError("", f"no usable wheel odometry on {self.topics.odom}")
        stamps = np.asarray(self.w_t)
        poses = np.asarray(self.w_pose)
        info: dict[str, Any] = {}
        imu_aided = None
        if len(self.imu_rec) >= 2:
            imu_aided, bias, how = imu_aided_trajectory(
                stamps, np.asarray(self.w_ds), poses[0], self.imu_rec, self.cfg.fuse.imu_orientation
            )
            info["imu_aided_gyro_bias"] = {"rad_s": bias.tolist(), "from": how}
        fused_global = Trajectory.from_se2(
            np.asarray(self.g_t), np.asarray(self.g_pose).reshape(-1, 3)
        )
        track = self._dropped()
        info.update(self._info(stamps))
        return FusionResult(
            wheel=Trajectory.from_se2(stamps, poses),
            imu_aided=imu_aided,
            fused=Trajectory.from_se2(stamps, np.asarray(self.f_pose)),
            fused_global=fused_global if self.want_global else None,
            gps=track,
            topics=self.topics,
            filter_kind=self.cfg.filter.kind,
            used=dict(self.used),
            skipped=dict(self.skipped),
            problems=[],
            gate=self._gate(),
            info=info,
        )

    def _dropped(self) -> GpsTrack | None:
        """Adds the wheel odometer's and the GPS's drops to the skips; the GPS track."""
        for reason, n in self.wheel_in.wheel_dropped.items():
            self.skipped[reason] += n
        if self.gps is None:
            return None
        track = self.gps.track()
        for reason, n in track.dropped.items():
            self.skipped[reason] += n
        return track

    def _gate(self) -> dict[str, dict[str, dict[str, int]]]:
        gate = {"odom": self.fusion.odom.gate.stats.as_dict()}
        if self.fusion.global_ is not None:
            gate["global"] = self.fusion.global_.gate.stats.as_dict()
        return gate

    def _info(self, stamps: F64) -> dict[str, Any]:
        fusion = self.fusion
        mto = fusion.map_to_odom()
        info: dict[str, Any] = {
            "filter_gyro_bias_rad_s": fusion.odom.gyro_bias,
            "rest_gyro_bias": fusion.bias.as_dict(),
            "imu_up_axis": self.imu_in.up.tolist() if self.imu_in.up is not None else None,
            "wheel_yaw_rates_fused": fusion.wheel_w_fused,
            "late_measurements": fusion.odom.late,
            "map_to_odom": mto.tolist() if mto is not None else None,
            "log_seconds": float(stamps[-1] - stamps[0]),
            "wall_seconds": time.perf_counter() - self.t_wall,
        }
        info["real_time_factor"] = info["log_seconds"] / max(info["wall_seconds"], 1e-9)
        return info


def fuse_messages(
    stream: Iterable[tuple[str, Message]],
    topics: FusionTopics,
    cfg: FusionConfig,
    progress: Progress | None = None,
    expected: int = 0,
) -> FusionResult:
    """Fuse ``(topic, message)`` pairs (log order) on the given topics. See the module doc."""
    run = FusionRun(topics, cfg)
    buf = ReorderBuffer(cfg.input.reorder_window)
    wanted = set(topics.used())
    first_stamp = last_stamp = math.nan
    for i, (topic, msg) in enumerate(stream, 1):
        if topic not in wanted:
            continue
        stamp = getattr(msg, "stamp", None)
        if stamp is None:
            continue
        if not math.isfinite(stamp):
            run.skipped[BAD_STAMP] += 1
            continue
        if not math.isfinite(first_stamp):
            first_stamp = stamp
        last_stamp = stamp if not math.isfinite(last_stamp) else max(last_stamp, stamp)
        for item in buf.push(stamp, (topic, msg)):
            run.handle(*item)
        if progress is not None and i % 500 == 0:
            progress(i, expected, last_stamp - first_stamp)
    for item in buf.flush():
        run.handle(*item)
    return run.result()
