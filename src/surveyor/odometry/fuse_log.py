"""Run a log through odometry fusion: wheel-only, IMU-aided and filtered trajectories.

Three estimates from one pass over the log, all starting at the first wheel odometry pose:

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
this one runs them over a log. :class:`~surveyor.odometry.fused_odometer.FusedOdometer` is the
odom filter alone, streaming, for SLAM.
"""

from __future__ import annotations

import math
import time
from collections import Counter
from collections.abc import Callable, Iterable
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from surveyor.core import se3
from surveyor.core.arrays import F64
from surveyor.core.errors import InputError
from surveyor.core.messages import Imu, Message, NavSatFix, Odometry, PoseStamped
from surveyor.core.trajectory import Trajectory
from surveyor.io.log_reader import open_log
from surveyor.odometry.fusion_config import FusionConfig
from surveyor.odometry.fusion_inputs import (
    NONFINITE_IMU,
    VIRTUAL_IMU,
    ImuPlanar,
    WheelInput,
    finite_imu,
)
from surveyor.odometry.fusion_topics import FusionTopics, detect_topics
from surveyor.odometry.gps_enu import GpsToEnu, GpsTrack, GpsTrackBuilder
from surveyor.odometry.imu_aided import ImuRecord, imu_aided_trajectory
from surveyor.odometry.reorder_buffer import ReorderBuffer
from surveyor.odometry.rep105_fusion import Rep105Fusion

# FusionTopics and detect_topics are part of this module's API (fuse_messages takes topics)
__all__ = ["FusionResult", "FusionTopics", "detect_topics", "fuse_log", "fuse_messages"]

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


def fuse_messages(
    stream: Iterable[tuple[str, Message]],
    topics: FusionTopics,
    cfg: FusionConfig,
    progress: Progress | None = None,
    expected: int = 0,
) -> FusionResult:
    """Fuse ``(topic, message)`` pairs (log order) on the given topics. See the module doc."""
    t_wall = time.perf_counter()
    skipped: Counter[str] = Counter()
    used: Counter[str] = Counter()
    wheel_in = WheelInput(cfg, topics.odom_kind or "Odometry", skipped)
    imu_in = ImuPlanar(cfg.imu.up_axis, cfg.imu.gravity_samples)
    want_global = (cfg.fuse.gps and topics.gps is not None) or (
        cfg.fuse.pose and topics.pose is not None
    )
    fusion = Rep105Fusion(cfg, topics.imu is not None, want_global)
    gps = None
    if topics.gps is not None:
        g = cfg.gps
        gps = GpsTrackBuilder(GpsToEnu(g.origin, g.min_status, g.max_horizontal_std))
    imu_rec = ImuRecord()
    w_t: list[float] = []
    w_pose: list[F64] = []
    w_ds: list[float] = []
    f_pose: list[F64] = []
    g_t: list[float] = []
    g_pose: list[F64] = []
    first_stamp = last_stamp = math.nan

    def handle(topic: str, msg: Message) -> None:
        if topic == topics.odom:
            s = wheel_in.add(msg)
            if s is None:
                return
            used[topic] += 1
            fusion.wheel(s, from_odometer=topics.odom_kind == "WheelState")
            w_t.append(s.stamp)
            w_pose.append(s.pose)
            w_ds.append(s.ds)
            f_pose.append(fusion.odom.pose)
            if fusion.global_ready:
                assert fusion.global_ is not None
                g_t.append(s.stamp)
                g_pose.append(fusion.global_.pose)
        elif topic == topics.imu and isinstance(msg, Imu):
            if not finite_imu(msg):
                skipped[NONFINITE_IMU] += 1
                return
            if getattr(msg, "virtual", False):  # sensors.virtual_imu: gravity only, no rates
                skipped[VIRTUAL_IMU] += 1
                return
            used[topic] += 1
            imu_rec.add(msg, fusion.at_rest)
            rate, yaw = imu_in.add(msg, cfg.fuse.imu_orientation)
            fusion.imu(msg.stamp, rate, yaw, msg.linear_acceleration)
        elif topic == topics.gps and isinstance(msg, NavSatFix) and gps is not None:
            fix = gps.add(msg)
            if fix is not None:
                used[topic] += 1
                if cfg.fuse.gps:
                    fusion.gps(fix)
        elif topic == topics.pose and isinstance(msg, PoseStamped | Odometry):
            p = np.concatenate([msg.position, msg.orientation])
            if not np.all(np.isfinite(p)):
                skipped[NONFINITE_POSE] += 1
                return
            used[topic] += 1
            pose2d = np.array([msg.position[0], msg.position[1], se3.quat_to_yaw(msg.orientation)])
            fusion.pose(msg.stamp, pose2d)

    buf = ReorderBuffer(cfg.input.reorder_window)
    wanted = set(topics.used())
    for i, (topic, msg) in enumerate(stream, 1):
        if topic not in wanted:
            continue
        stamp = getattr(msg, "stamp", None)
        if stamp is None:
            continue
        if not math.isfinite(stamp):
            skipped[BAD_STAMP] += 1
            continue
        if not math.isfinite(first_stamp):
            first_stamp = stamp
        last_stamp = stamp if not math.isfinite(last_stamp) else max(last_stamp, stamp)
        for item in buf.push(stamp, (topic, msg)):
            handle(*item)
        if progress is not None and i % 500 == 0:
            progress(i, expected, last_stamp - first_stamp)
    for item in buf.flush():
        handle(*item)
    fusion.finish()

    if not w_t:
        raise InputError("", f"no usable wheel odometry on {topics.odom}")
    stamps = np.asarray(w_t)
    poses = np.asarray(w_pose)
    wheel = Trajectory.from_se2(stamps, poses)
    fused = Trajectory.from_se2(stamps, np.asarray(f_pose))
    info: dict[str, Any] = {}
    imu_aided = None
    if len(imu_rec) >= 2:
        imu_aided, bias, how = imu_aided_trajectory(
            stamps, np.asarray(w_ds), poses[0], imu_rec, cfg.fuse.imu_orientation
        )
        info["imu_aided_gyro_bias"] = {"rad_s": bias.tolist(), "from": how}
    fused_global = Trajectory.from_se2(np.asarray(g_t), np.asarray(g_pose).reshape(-1, 3))
    for reason, n in wheel_in.wheel_dropped.items():
        skipped[reason] += n
    if gps is not None:
        track = gps.track()
        for reason, n in track.dropped.items():
            skipped[reason] += n
    else:
        track = None
    gate = {"odom": fusion.odom.gate.stats.as_dict()}
    if fusion.global_ is not None:
        gate["global"] = fusion.global_.gate.stats.as_dict()
    mto = fusion.map_to_odom()
    info.update(
        {
            "filter_gyro_bias_rad_s": fusion.odom.gyro_bias,
            "rest_gyro_bias": fusion.bias.as_dict(),
            "imu_up_axis": imu_in.up.tolist() if imu_in.up is not None else None,
            "wheel_yaw_rates_fused": fusion.wheel_w_fused,
            "late_measurements": fusion.odom.late,
            "map_to_odom": mto.tolist() if mto is not None else None,
            "log_seconds": float(stamps[-1] - stamps[0]),
            "wall_seconds": time.perf_counter() - t_wall,
        }
    )
    info["real_time_factor"] = info["log_seconds"] / max(info["wall_seconds"], 1e-9)
    return FusionResult(
        wheel=wheel,
        imu_aided=imu_aided,
        fused=fused,
        fused_global=fused_global if want_global else None,
        gps=track,
        topics=topics,
        filter_kind=cfg.filter.kind,
        used=dict(used),
        skipped=dict(skipped),
        problems=[],
        gate=gate,
        info=info,
    )


def fuse_log(
    path: str | Path,
    cfg: FusionConfig | None = None,
    progress: Progress | None = None,
    require_gps: bool = False,
) -> FusionResult:
    """Open ``path`` (any log :func:`open_log` reads), pick topics, fuse. See the module doc.

    ``require_gps`` (or ``fuse.gps``) makes a log without a NavSatFix topic an error up front.
    """
    cfg = cfg or FusionConfig()
    t0 = time.perf_counter()
    with open_log(path) as reader:
        infos = reader.topics()
        topics = detect_topics(infos, cfg, str(path))
        if (require_gps or cfg.fuse.gps) and topics.gps is None:
            raise InputError(str(path), "no NavSatFix topic to compare with or fuse")
        counts = {t.name: t.count for t in infos}
        expected = sum(max(counts.get(t, 0), 0) for t in topics.used())
        try:
            result = fuse_messages(reader.messages(topics.used()), topics, cfg, progress, expected)
        except InputError as e:
            raise InputError(str(path), e.what) from None
        rep = reader.report
        result.info["messages_read"] = dict(rep.read)
        skipped = Counter(rep.skipped)
        skipped.update(result.skipped)
        result.skipped = dict(skipped)
        result.problems = list(rep.problems)
    result.info["wall_seconds"] = time.perf_counter() - t0
    result.info["real_time_factor"] = result.info["log_seconds"] / max(
        result.info["wall_seconds"], 1e-9
    )
    return result
