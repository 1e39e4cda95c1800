"""Fields many ROS message types share, as ``rosbags`` deserializes them, in surveyor's terms.

A ``std_msgs/Header`` becomes its stamp in float seconds and its frame id without a leading ``/``
(ROS 1 style, which tf2 and everything downstream drop); ``geometry_msgs`` vectors and
quaternions become float64 arrays; numeric sequences become native float32 arrays.
"""

from __future__ import annotations

from typing import Any

import numpy as np
from numpy.typing import NDArray


def stamp_ns(stamp: Any) -> int:
    """A ``builtin_interfaces/Time`` (``sec``, ``nanosec``) as exact integer nanoseconds."""
    return int(stamp.sec) * 1_000_000_000 + int(stamp.nanosec)


def stamp_seconds(stamp: Any) -> float:
    """A ``builtin_interfaces/Time`` as float seconds."""
    return stamp.sec + stamp.nanosec * 1e-9


def frame_name(frame_id: str) -> str:
    """A frame id as tf2 spells it: ROS 1 logs often carry ``/base_link``, tf2 ``base_link``."""
    return frame_id[1:] if frame_id[:1] == "/" else frame_id


def header_fields(header: Any) -> tuple[float, str]:
    """``(stamp in float seconds, frame id)`` of a ``std_msgs/Header``."""
    return stamp_seconds(header.stamp), frame_name(header.frame_id)


def header_fields_ns(header: Any) -> tuple[int, str]:
    """``(stamp in integer nanoseconds, frame id)`` of a ``std_msgs/Header``, for messages whose
    contents are timed relative to the exact stamp (per-point times of a point cloud)."""
    return stamp_ns(header.stamp), frame_name(header.frame_id)


def vec3(v: Any) -> NDArray[np.float64]:
    """A ``geometry_msgs/Vector3`` or ``Point`` as ``(x, y, z)``."""
    return np.array((v.x, v.y, v.z), dtype=np.float64)


def quat(q: Any) -> NDArray[np.float64]:
    """A ``geometry_msgs/Quaternion`` as ``(x, y, z, w)``."""
    return np.array((q.x, q.y, q.z, q.w), dtype=np.float64)


def f32(a: Any) -> NDArray[np.float32]:
    """A numeric sequence as a fresh native float32 array.

    rosbags hands out read-only views into the raw record (possibly big-endian for CDR); the copy
    lets downstream filters work in place.
    """
    return np.array(a, dtype=np.float32)
