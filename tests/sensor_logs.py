"""Logs with known sensor problems, for the sensors/ and preprocess tests.

* :func:`write_intel_imu_log`: seed 000's case on real data: the first minutes of
  ``intel.sort.bag`` (``/scan``, ``/odom``) plus an IMU synthesized from the odometry's yaw
  rate (with noise and bias) whose clock runs 207,314,117 s ahead of the LiDAR's;
* :func:`shuffled_sensor_messages`: a synthetic stream in which 5 % of the scans arrive out of
  order (some within the reorder window, some beyond it) and the IMU is silent for 60 s,
  with the counts a correct pipeline must report.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np

from surveyor.core import se3
from surveyor.core.messages import Imu, LaserScan, Message, Odometry
from surveyor.io.ros2_mcap_writer import Ros2McapWriter
from surveyor.io.rosbag import RosbagReader

IMU_CLOCK_AHEAD_S = 207_314_117.0  # seed 000 §5.1: 1,712,023,723 - 1,504,709,606
IMU_RATE_HZ = 100.0
IMU_START_DELAY_S = 0.35  # the IMU starts this long after the LiDAR: "first" is wrong by it


@dataclass
class IntelImuLog:
    path: Path
    true_imu_offset: float  # seconds to add to the IMU stamps to put them on the LiDAR clock
    imu_period: float
    scans: int
    imus: int


def _intel_head(bag: Path, seconds: float) -> tuple[list[tuple[str, Message]], float]:
    out: list[tuple[str, Message]] = []
    t0 = None
    with RosbagReader(bag) as r:
        for topic, msg in r.messages(["/scan", "/odom"]):
            if t0 is None:
                t0 = msg.stamp
            if msg.stamp - t0 > seconds:
                break
            out.append((topic, msg))
    assert t0 is not None
    return out, t0


def write_intel_imu_log(
    bag: Path, path: Path, seconds: float = 300.0, receive: str = "stamps", seed: int = 0
) -> IntelImuLog:
    """Write the seed 000 test log as MCAP.

    ``receive="stamps"``: every log time is the message's own header stamp (what a recorder
    copying stamps writes; the IMU records land 207 million s later, at the end of the log).
    ``receive="latency"``: log times are true arrival times on the LiDAR's clock, the IMU's
    19 ms earlier after sensing than the scans' (so receive times alone are off by 19 ms).
    """
    rng = np.random.default_rng(seed)
    msgs, t0 = _intel_head(bag, seconds)
    odom = [m for t, m in msgs if isinstance(m, Odometry)]
    t_odom = np.array([m.stamp for m in odom])
    yaw = np.unwrap(np.array([m.pose2d[2] for m in odom]))
    keep = np.concatenate([[True], np.diff(t_odom) > 0])
    t_odom, yaw = t_odom[keep], yaw[keep]
    # The IMU's true yaw rate: the odometry heading, low-passed (a real robot's heading is
    # smooth; the log's bursty delivery stamps are not), differentiated.
    dt = 1.0 / IMU_RATE_HZ
    t_imu = np.arange(t0 + IMU_START_DELAY_S, t_odom[-1] - 1.0, dt)
    heading = np.interp(t_imu, t_odom, yaw)
    width = 5  # 0.11 s moving average
    smooth = np.convolve(np.pad(heading, width, mode="edge"), np.ones(2 * width + 1), "valid")
    smooth /= 2 * width + 1
    rate = np.gradient(smooth, t_imu)
    gyro_z = rate + 0.01 * rng.standard_normal(len(t_imu)) + 0.004
    acc = np.array([0.0, 0.0, 9.81]) + 0.02 * rng.standard_normal((len(t_imu), 3))
    imus = [
        Imu(float(t + IMU_CLOCK_AHEAD_S), "imu", np.array([0.0, 0.0, w]), a, None)
        for t, w, a in zip(t_imu, gyro_z, acc, strict=True)
    ]
    n_scans = 0
    with Ros2McapWriter(path) as w:
        for topic, m in msgs:
            n_scans += isinstance(m, LaserScan)
            lat = 0.0 if receive == "stamps" else 0.02 + 0.002 * rng.standard_normal()
            w.write(topic, m, log_time=m.stamp + lat)
        for t, m in zip(t_imu, imus, strict=True):
            if receive == "stamps":
                w.write("/imu", m, log_time=m.stamp)
            else:
                w.write("/imu", m, log_time=t + 0.001 + 0.0005 * rng.standard_normal())
    return IntelImuLog(path, -IMU_CLOCK_AHEAD_S, dt, n_scans, len(imus))


# --- a synthetic stream with shuffled scans and a silent IMU ------------------------------------


@dataclass
class ShuffledStream:
    messages: list[tuple[str, Message, float]]  # (topic, message, receive time) in log order
    reordered: dict[str, int]  # what a correct dispatcher reports
    dropped: dict[str, int]
    silent: tuple[float, float]  # the IMU says nothing in this span
    n_scans: int
    n_imu: int


def _scan(t: float) -> LaserScan:
    return LaserScan(t, "laser", -1.0, 0.01, np.full(201, 3.0, dtype=np.float32), 0.1, 30.0)


def shuffled_sensor_messages(
    window: float, duration: float = 200.0, seed: int = 0, fraction: float = 0.05
) -> ShuffledStream:
    """Scans at 10 Hz, odometry at 50 Hz, IMU at 100 Hz silent for 60 s from t0 + 70 s.

    ``fraction`` of the scans is delivered late: half of them by 0.4 x ``window`` (still put
    back in order: ``reordered``), half by 3 x ``window`` (too late to place: ``dropped``).
    Receive times are the (possibly delayed) delivery times; stamps are true.
    """
    rng = np.random.default_rng(seed)
    t0 = 1_600_000_000.0
    events: list[tuple[float, int, str, Message]] = []
    t_scan = t0 + np.arange(0.0, duration, 0.1)
    t_odom = t0 + np.arange(0.0, duration, 0.02)
    silent = (t0 + 70.0, t0 + 130.0)
    t_imu = t0 + np.arange(0.0, duration, 0.01)
    t_imu = t_imu[(t_imu < silent[0]) | (t_imu >= silent[1])]
    n_late = int(round(fraction * len(t_scan)))
    # Late scans away from the ends and from the moments the IMU stops and resumes (while the
    # dispatcher still waits for a stream that just went quiet, "too late" comes later), and
    # spaced so that their delays do not interact.
    candidates = np.arange(20, len(t_scan) - 80, 7)
    tc = t_scan[candidates]
    near = (np.abs(tc - silent[0]) < 6.0) | (np.abs(tc - silent[1]) < 6.0)
    candidates = candidates[~near]
    late = rng.choice(candidates, n_late, replace=False)
    small = set(late[: n_late // 2].tolist())
    big = set(late[n_late // 2 :].tolist())
    for i, t in enumerate(t_scan):
        delay = 0.4 * window if i in small else 3.0 * window if i in big else 0.0
        events.append((t + delay, 2, "/scan", _scan(t)))
    q = se3.yaw_to_quat(0.0)
    for t in t_odom:
        odom = Odometry(t, "odom", "base_link", np.zeros(3), q.copy())
        events.append((t, 1, "/odom", odom))
    for t in t_imu:
        imu = Imu(t, "imu", np.array([0.0, 0.0, 0.1]), np.array([0.0, 0.0, 9.8]))
        events.append((t, 0, "/imu", imu))
    events.sort(key=lambda e: (e[0], e[1]))
    messages = [(topic, m, recv) for recv, _, topic, m in events]
    return ShuffledStream(
        messages=messages,
        reordered={"/scan": len(small)},
        dropped={"/scan": len(big)},
        silent=silent,
        n_scans=len(t_scan),
        n_imu=len(t_imu),
    )
