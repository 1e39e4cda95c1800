"""Harder versions of a recorded log, for measuring how SLAM copes with what real logs do:
scans thinned to a low rate, stretches of the recording cut out (the robot drove on while
nothing was logged), and the laser mounted farther ahead of base_link.

The scanner's path stays the recorded one in every variant, so relations and poses measured at
the scanner still score the variant. Moving the laser ``lever_arm`` m ahead is done by moving
base_link as far back: odometry, the odom → base_link transforms and the laser's mounting are
rewritten to match. The variant is written as an MCAP file.
"""

from __future__ import annotations

from collections import Counter
from collections.abc import Sequence
from dataclasses import dataclass, field, replace
from pathlib import Path

import numpy as np

from surveyor.core import se2, se3
from surveyor.core.messages import LaserScan, Message, Odometry, TransformStamped
from surveyor.io.log_reader import open_log
from surveyor.io.ros2_mcap_writer import Ros2McapWriter

BASE = "base_link"


@dataclass(frozen=True, slots=True)
class LogVariant:
    """What the variant changes; the defaults change nothing."""

    scan_rate_hz: float | None = None  # at most one scan per 1/rate s is kept; None: all
    cuts: tuple[tuple[float, float], ...] = ()  # (start s after the first stamp, length s) left out
    lever_arm: float = 0.0  # m the laser is moved ahead of base_link (base_link moved back)


@dataclass
class VariantSummary:
    written: Counter[str] = field(default_factory=Counter)
    left_out: Counter[str] = field(default_factory=Counter)  # topic: messages not written
    cut_seconds: float = 0.0


def _shifted_pose(position: np.ndarray, orientation: np.ndarray, shift: float) -> np.ndarray:
    """parent → base_link' where base_link' sits ``shift`` m behind base_link (planar)."""
    yaw = se3.quat_to_yaw(orientation)
    return se2.compose(np.array([position[0], position[1], yaw]), np.array([-shift, 0.0, 0.0]))


def _moved_odometry(m: Odometry, shift: float) -> Odometry:
    pose = _shifted_pose(m.position, m.orientation, shift)
    v = m.linear_velocity.copy()
    v[1] -= m.angular_velocity[2] * shift  # a point behind the turning centre moves sideways
    return replace(
        m,
        position=np.array([pose[0], pose[1], m.position[2]]),
        orientation=se3.yaw_to_quat(pose[2]),
        linear_velocity=v,
    )


def _moved_transform(t: TransformStamped, shift: float) -> TransformStamped:
    if t.child == BASE:
        pose = _shifted_pose(t.translation, t.rotation, shift)
        return replace(
            t,
            translation=np.array([pose[0], pose[1], t.translation[2]]),
            rotation=se3.yaw_to_quat(pose[2]),
        )
    if t.parent == BASE:  # base_link' → child: base_link' is ``shift`` behind, so add it
        return replace(t, translation=t.translation + np.array([shift, 0.0, 0.0]))
    return t


def _moved(msg: Message, shift: float) -> Message:
    if shift == 0.0:
        return msg
    if isinstance(msg, Odometry) and msg.child_frame_id in (BASE, ""):
        return _moved_odometry(msg, shift)
    if isinstance(msg, TransformStamped):
        return _moved_transform(msg, shift)
    return msg


def _in_cut(stamp: float, first: float, cuts: Sequence[tuple[float, float]]) -> bool:
    return any(first + a <= stamp < first + a + n for a, n in cuts)


def write_log_variant(
    src: str | Path, dst: str | Path, variant: LogVariant, scan_topic: str | None = None
) -> VariantSummary:
    """Write ``variant`` of the log ``src`` to the MCAP file ``dst``."""
    summary = VariantSummary()
    summary.cut_seconds = float(sum(n for _, n in variant.cuts))
    period = 0.0 if variant.scan_rate_hz is None else 1.0 / variant.scan_rate_hz
    first: float | None = None
    last_scan = -np.inf
    with open_log(src) as reader, Ros2McapWriter(dst) as out:
        for topic, msg in reader.messages():
            stamp = float(getattr(msg, "stamp", 0.0))
            first = stamp if first is None else first
            static = isinstance(msg, TransformStamped) and msg.static
            if not static and _in_cut(stamp, first, variant.cuts):
                summary.left_out[topic] += 1
                continue
            if isinstance(msg, LaserScan) and (scan_topic is None or topic == scan_topic):
                if stamp - last_scan < period * 0.999:
                    summary.left_out[topic] += 1
                    continue
                last_scan = stamp
            out.write(topic, _moved(msg, variant.lever_arm))
            summary.written[topic] += 1
    return summary
