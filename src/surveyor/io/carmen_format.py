"""What the CARMEN log format defines: record names, per-laser topic/frame/PARAM names, the
topics each record becomes, and the token parsing every line shares.

Parsing helpers raise :class:`BadLine` on a line that cannot be read; the reader counts it and
goes on with the next line.
"""

from __future__ import annotations

import math
import re
from collections.abc import Mapping
from dataclasses import dataclass

import numpy as np

from surveyor.core import se3
from surveyor.core.messages import Message, Odometry, PoseStamped
from surveyor.io.log_reader import TopicInfo

RECORD_NAME = re.compile(r"^[A-Z][A-Z0-9_]*$")


@dataclass(frozen=True, slots=True)
class Laser:
    """Per-laser names: index 1 front, 2 rear, 3, 4 (CARMEN's laser numbering)."""

    scan: str
    raw: str
    frame: str
    odom: str
    pose: str
    param: str  # infix of the laser_* PARAMs
    robot_param: str  # infix of the robot_* PARAMs


LASERS = {
    1: Laser("/scan", "/raw_scan", "laser", "/odom_laser", "/laser_pose", "front_laser", "front"),
    2: Laser(
        "/rear_scan",
        "/raw_rear_scan",
        "rear_laser",
        "/odom_rear_laser",
        "/rear_laser_pose",
        "rear_laser",
        "rear",
    ),  # fmt: skip
    3: Laser("/scan3", "/raw_scan3", "laser3", "/odom_laser3", "/laser3_pose", "laser3", "laser3"),
    4: Laser("/scan4", "/raw_scan4", "laser4", "/odom_laser4", "/laser4_pose", "laser4", "laser4"),
}
OLD_LASER = {"FLASER": 1, "RLASER": 2, "LASER3": 3, "LASER4": 4}
ROBOT_LASER = {f"ROBOTLASER{k}": k for k in LASERS}
RAW_LASER = {f"RAWLASER{k}": k for k in LASERS}
FRAME_LASER = {lz.frame: k for k, lz in LASERS.items()}
Parsed = tuple[float, list[tuple[str, Message]]]  # a line's stamp and its messages


def stamp_resolution(token: str) -> float:
    """The step of a number printed in exponent form (``1.13486e+09`` → 1e4); 0 for other
    forms, whose trailing zeros ``%g`` may have trimmed (``12.5`` can be 12.500)."""
    mantissa, e, exp = token.lower().partition("e")
    if not e:
        return 0.0
    try:
        return 10.0 ** (int(exp) - len(mantissa.partition(".")[2]))
    except (ValueError, OverflowError):
        return 0.0


MAX_STAMP = float(2**32)  # s: ROS time's range (year 2106); larger stamps are damaged fields


class BadLine(Exception):
    """A line that cannot be parsed: ``reason`` is counted, ``detail`` only printed."""

    def __init__(self, reason: str, detail: str = "") -> None:
        super().__init__(reason)
        self.reason = reason
        self.detail = detail


def parse_floats(tok: list[str], what: str) -> list[float]:
    """The tokens as finite floats; ``what`` names the field in the reason."""
    try:
        vals = [float(t) for t in tok]
    except ValueError:
        raise BadLine(f"non-numeric value in {what}") from None
    if not all(math.isfinite(v) for v in vals):
        raise BadLine(f"NaN/inf in {what}")
    return vals


def parse_count(tok: list[str], k: int, what: str) -> int:
    """The non-negative count at ``tok[k]`` (of beams or remissions)."""
    try:
        n = int(tok[k])
    except (ValueError, IndexError):
        raise BadLine(f"{what} without a valid count") from None
    if n < 0:
        raise BadLine(f"{what} with a negative count")
    return n


def parse_ranges(tok: list[str], what: str) -> np.ndarray:
    """Range (or remission) tokens as float32."""
    try:
        return np.array(tok, dtype=np.float32)
    except ValueError:
        raise BadLine(f"non-numeric range in {what}") from None


def odometry_msg(stamp: float, pose: list[float], v: float = 0.0, w: float = 0.0) -> Odometry:
    """odom → base_link at ``pose`` (x, y, yaw), forward speed ``v``, yaw rate ``w``."""
    return Odometry(
        stamp=stamp,
        frame_id="odom",
        child_frame_id="base_link",
        position=np.array([pose[0], pose[1], 0.0]),
        orientation=se3.yaw_to_quat(pose[2]),
        linear_velocity=np.array([v, 0.0, 0.0]),
        angular_velocity=np.array([0.0, 0.0, w]),
    )


def pose_msg(stamp: float, frame: str, pose: list[float]) -> PoseStamped:
    """The planar ``pose`` (x, y, yaw) in ``frame``."""
    return PoseStamped(stamp, frame, np.array([pose[0], pose[1], 0.0]), se3.yaw_to_quat(pose[2]))


def record_topics(counts: Mapping[str, int]) -> list[TopicInfo]:
    """The topics that ``counts`` records of each name become (``kind`` empty: ignored)."""
    out: dict[str, TopicInfo] = {}

    def add(name: str, msgtype: str, n: int, kind: str) -> None:
        if name in out:
            out[name].count += n
        else:
            out[name] = TopicInfo(name, msgtype, n, kind)

    lasers: set[int] = set()
    for rec, n in sorted(counts.items()):
        if rec in OLD_LASER or rec in ROBOT_LASER:
            k = OLD_LASER.get(rec) or ROBOT_LASER[rec]
            lz = LASERS[k]
            lasers.add(k)
            add(lz.scan, rec, n, "LaserScan")
            add(lz.odom, rec, n, "Odometry")
            add(lz.pose, rec, n, "PoseStamped")
        elif rec in RAW_LASER:
            lasers.add(RAW_LASER[rec])
            add(LASERS[RAW_LASER[rec]].raw, rec, n, "LaserScan")
        elif rec == "ODOM":
            add("/odom", rec, n, "Odometry")
        elif rec == "TRUEPOS":
            add("/truepos", rec, n, "PoseStamped")
        elif rec != "PARAM":
            add(rec, rec, n, "")
    if lasers:
        add("/tf_static", "PARAM", len(lasers), "TransformStamped")
    return list(out.values())
