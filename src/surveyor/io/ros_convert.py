"""ROS messages (as ``rosbags`` deserializes them) to ``core`` messages.

Each supported ROS type has a converter bound once per connection by :func:`make_converter`;
converters return a tuple of core messages (``TFMessage`` gives one per transform), so the hot
loop in the reader has no per-message branching on type.

Conventions worth knowing:

* stamps are the header stamp in float seconds; frame ids lose a leading ``/`` (ROS 1 style);
* ``geometry_msgs/Vector3Stamped`` is read as wheel state: ``vector.x`` = speed (m/s),
  ``vector.y`` = steering angle (rad), ``vector.z`` ignored;
  ``ackermann_msgs/AckermannDriveStamped`` (when the log defines it) maps ``drive.speed`` and
  ``drive.steering_angle`` the same way; NaN means "not measured" and becomes ``None``;
* ``sensor_msgs/JointState`` with joints named ``left_wheel`` and ``right_wheel`` carries
  encoder counts in ``position`` (what :mod:`surveyor.io.ros2_mcap_writer` writes) and becomes
  ``WheelState(left_ticks, right_ticks)``; other joint states (arms, wheel angles in radians)
  are not wheel counts and are skipped as unconvertible;
* ``sensor_msgs/Imu`` orientation is ``None`` when ``orientation_covariance[0] == -1``
  (REP 145: "no estimate") or the quaternion is all zeros; ``angular_velocity_covariance[0]
  == -1`` (no rates measured, how surveyor writes a virtual IMU) sets ``virtual``;
* ``PointCloud2`` per-point times become offsets in seconds from the header stamp, see
  :func:`point_time_offsets`.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from functools import lru_cache, partial
from typing import Any

import numpy as np
from numpy.typing import NDArray

from surveyor.core.messages import (
    EchoMode,
    Imu,
    LaserScan,
    Message,
    NavSatFix,
    Odometry,
    PointCloud,
    PoseStamped,
    TransformStamped,
    Twist,
    WheelState,
    select_echo,
)

Converted = tuple[Message, ...]
Converter = Callable[[Any], Converted]

# ROS type name (rosbags spelling) -> surveyor message class name it becomes.
KINDS: dict[str, str] = {
    "sensor_msgs/msg/LaserScan": "LaserScan",
    "sensor_msgs/msg/MultiEchoLaserScan": "LaserScan",
    "sensor_msgs/msg/PointCloud2": "PointCloud",
    "sensor_msgs/msg/Imu": "Imu",
    "nav_msgs/msg/Odometry": "Odometry",
    "sensor_msgs/msg/NavSatFix": "NavSatFix",
    "tf2_msgs/msg/TFMessage": "TransformStamped",
    "tf/msg/tfMessage": "TransformStamped",  # ROS 1 before tf2 (pre-Hydro bags)
    "geometry_msgs/msg/TwistStamped": "Twist",
    "geometry_msgs/msg/TwistWithCovarianceStamped": "Twist",
    "geometry_msgs/msg/Vector3Stamped": "WheelState",
    "ackermann_msgs/msg/AckermannDriveStamped": "WheelState",
    "sensor_msgs/msg/JointState": "WheelState",
    "geometry_msgs/msg/PoseStamped": "PoseStamped",
    "geometry_msgs/msg/PoseWithCovarianceStamped": "PoseStamped",
}


def stamp_ns(stamp: Any) -> int:
    return int(stamp.sec) * 1_000_000_000 + int(stamp.nanosec)


def _sec(stamp: Any) -> float:
    return stamp.sec + stamp.nanosec * 1e-9


def _frame(frame_id: str) -> str:
    # ROS 1 logs often carry "/base_link"; tf2 and everything downstream use "base_link".
    return frame_id[1:] if frame_id[:1] == "/" else frame_id


def _vec3(v: Any) -> NDArray[np.float64]:
    return np.array((v.x, v.y, v.z), dtype=np.float64)


def _quat(q: Any) -> NDArray[np.float64]:
    return np.array((q.x, q.y, q.z, q.w), dtype=np.float64)


def _f32(a: Any) -> NDArray[np.float32]:
    # rosbags hands out read-only views into the raw record (possibly big-endian for CDR);
    # copy to native float32 so downstream filters may work in place.
    return np.array(a, dtype=np.float32)


# --- laser -------------------------------------------------------------------------------------


def _laser_scan(m: Any, ranges: np.ndarray, inten: np.ndarray | None) -> LaserScan:
    """A LaserScan from the fields LaserScan and MultiEchoLaserScan share."""
    return LaserScan(
        stamp=_sec(m.header.stamp),
        frame_id=_frame(m.header.frame_id),
        angle_min=float(m.angle_min),
        angle_increment=float(m.angle_increment),
        ranges=ranges,
        range_min=float(m.range_min),
        range_max=float(m.range_max),
        intensities=inten,
        time_increment=float(m.time_increment),
        scan_time=float(m.scan_time),
    )


def convert_laser_scan(m: Any) -> Converted:
    inten = _f32(m.intensities) if len(m.intensities) else None
    return (_laser_scan(m, _f32(m.ranges), inten),)


def convert_multi_echo_scan(m: Any, echo: EchoMode) -> Converted:
    echo_ranges = [e.echoes for e in m.ranges]
    echo_inten = [e.echoes for e in m.intensities] if len(m.intensities) == len(m.ranges) else None
    ranges, inten = select_echo(echo_ranges, echo_inten, echo)
    if inten is not None and not len(inten):
        inten = None
    return (_laser_scan(m, ranges, inten),)


# --- point clouds ------------------------------------------------------------------------------

# sensor_msgs/PointField datatype -> numpy kind + size
_PF_TYPES = {1: "i1", 2: "u1", 3: "i2", 4: "u2", 5: "i4", 6: "u4", 7: "f4", 8: "f8"}
INTENSITY_NAMES = ("intensity", "intensities", "i")
RING_NAMES = ("ring", "channel", "line")
TIME_NAMES = ("time", "t", "timestamp", "offset_time")
# Plausible spread of per-point times around the header stamp: a sweep lasts < 1 s.
_TIME_WINDOW_S = 1.0
_TIME_WINDOW_NS = 1_000_000_000


@dataclass(frozen=True, slots=True)
class PointField:
    name: str
    offset: int
    datatype: int
    count: int = 1


@dataclass(frozen=True, slots=True)
class CloudLayout:
    """What :func:`decode_pointcloud2` needs to know besides the bytes."""

    fields: tuple[PointField, ...]
    height: int
    width: int
    point_step: int
    row_step: int
    is_bigendian: bool = False


@dataclass(slots=True)
class DecodedCloud:
    points: NDArray[np.float32]  # (N, 3), NaN/inf points dropped
    intensity: NDArray[np.float32] | None
    ring: NDArray[np.uint16] | None
    times: NDArray[np.float64] | None  # offsets (s) from the stamp


@dataclass(frozen=True, slots=True)
class _Plan:
    """How to read one field layout: a structured dtype over the used fields and their roles."""

    dtype: np.dtype
    xyz: tuple[str, str, str]
    intensity: str | None
    ring: str | None
    time: str | None


def _pick(fields: dict[str, PointField], names: Sequence[str]) -> PointField | None:
    for n in names:
        f = fields.get(n)
        if f is not None and f.datatype in _PF_TYPES:
            return f
    return None


@lru_cache(maxsize=64)  # layouts are per-driver constants: build each dtype once
def _plan(fields: tuple[PointField, ...], point_step: int, is_bigendian: bool) -> _Plan:
    by_name: dict[str, PointField] = {}
    for f in fields:
        by_name.setdefault(f.name, f)  # first wins if a driver repeats a name
    xyz = [_pick(by_name, (c,)) for c in "xyz"]
    if any(f is None for f in xyz):
        raise ValueError("cloud has no numeric x/y/z fields (has: " + ",".join(by_name) + ")")
    roles = {
        "intensity": _pick(by_name, INTENSITY_NAMES),
        "ring": _pick(by_name, RING_NAMES),
        "time": _pick(by_name, TIME_NAMES),
    }
    used = [f for f in xyz if f is not None] + [f for f in roles.values() if f is not None]
    order = ">" if is_bigendian else "<"
    formats = [order + _PF_TYPES[f.datatype] for f in used]
    itemsize = max(f.offset + np.dtype(fmt).itemsize for f, fmt in zip(used, formats, strict=True))
    if itemsize > point_step:
        raise ValueError(f"a field ends at byte {itemsize}, beyond point_step {point_step}")
    dt = np.dtype(
        {
            "names": [f.name for f in used],
            "formats": formats,
            "offsets": [f.offset for f in used],
            "itemsize": itemsize,
        }
    )
    names = tuple(f.name for f in xyz if f is not None)
    return _Plan(
        dtype=dt,
        xyz=(names[0], names[1], names[2]),
        intensity=roles["intensity"].name if roles["intensity"] else None,
        ring=roles["ring"].name if roles["ring"] else None,
        time=roles["time"].name if roles["time"] else None,
    )


def _cloud_view(data: Any, lay: CloudLayout, dt: np.dtype) -> np.ndarray:
    """Zero-copy ``(height, width)`` structured view honouring point_step and row_step."""
    buf = data if isinstance(data, np.ndarray) else np.frombuffer(data, dtype=np.uint8)
    rows, cols = (lay.height, lay.width) if lay.height * lay.width else (0, 0)
    if rows > 1 and lay.row_step < cols * lay.point_step:
        raise ValueError(f"row_step {lay.row_step} < width*point_step {cols * lay.point_step}")
    need = (rows - 1) * lay.row_step + (cols - 1) * lay.point_step + dt.itemsize if rows else 0
    if need > buf.size:
        raise ValueError(f"data holds {buf.size} bytes, the layout needs {need}")
    return np.ndarray(
        shape=(rows, cols),
        dtype=dt,
        buffer=buf,
        offset=0,
        strides=(max(lay.row_step, 1), max(lay.point_step, 1)),
    )


def point_time_offsets(raw: np.ndarray, stamp_ns_: int) -> NDArray[np.float64] | None:
    """Per-point times as offsets (s) from the stamp, whatever the driver's convention.

    Drivers disagree: Velodyne ``time`` is float seconds relative to the stamp, Ouster ``t`` and
    Livox ``offset_time`` are integer nanoseconds relative, Hesai/RoboSense ``timestamp`` is
    absolute float seconds, livox_ros_driver2 ``timestamp`` absolute float nanoseconds. A reading
    is plausible when it puts every point within 1 s of the stamp (a sweep is shorter); floats
    are tried as seconds, then as nanoseconds, integers as nanoseconds; relative vs. absolute is
    settled by which is closer to the stamp (which also copes with clocks starting near 0).
    ``None`` if nothing is plausible, e.g. times on another clock: they cannot be used for motion
    compensation then, and guessing would be worse.
    """
    if raw.size == 0:
        return np.zeros(0, dtype=np.float64)
    if raw.dtype.kind in "iu":
        v = raw.astype(np.int64)
        lo, hi = int(v.min()), int(v.max())
        rel = max(abs(lo), abs(hi))
        absolute = max(abs(lo - stamp_ns_), abs(hi - stamp_ns_))
        if min(rel, absolute) > _TIME_WINDOW_NS:
            return None
        # integer nanoseconds: subtract exactly in int64, scale last
        return v * 1e-9 if rel <= absolute else (v - stamp_ns_) * 1e-9
    f = raw.astype(np.float64)
    lo_f, hi_f = float(f.min()), float(f.max())
    if not (math.isfinite(lo_f) and math.isfinite(hi_f)):
        return None
    stamp_s = stamp_ns_ * 1e-9
    # Units first (seconds before nanoseconds), then, within a unit, the reference (relative or
    # absolute) that puts the points closer to the stamp.
    for scale in (1.0, 1e-9):
        rel = max(abs(lo_f * scale), abs(hi_f * scale))
        absolute = max(abs(lo_f * scale - stamp_s), abs(hi_f * scale - stamp_s))
        if min(rel, absolute) > _TIME_WINDOW_S:
            continue
        if rel <= absolute:
            return f * scale
        if scale == 1.0:
            return f - stamp_s
        return (f - float(stamp_ns_)) * 1e-9  # subtract before scaling: keeps precision
    return None


def decode_pointcloud2(data: Any, lay: CloudLayout, stamp_ns_: int = 0) -> DecodedCloud:
    """Points (and intensity, ring, per-point time when present) of any PointCloud2 layout.

    Points with a non-finite coordinate are dropped (organized clouds mark missing returns with
    NaN); the other channels are filtered with the same mask.
    """
    plan = _plan(lay.fields, lay.point_step, lay.is_bigendian)
    view = _cloud_view(data, lay, plan.dtype)
    n = view.size
    pts = np.empty((n, 3), dtype=np.float32)
    for j, name in enumerate(plan.xyz):
        pts[:, j] = view[name].reshape(n)
    keep = np.isfinite(pts).all(axis=1)
    all_kept = bool(keep.all())
    if not all_kept:
        pts = pts[keep]

    def channel(name: str | None) -> np.ndarray | None:
        if name is None:
            return None
        a = view[name].reshape(n)
        return a if all_kept else a[keep]

    inten = channel(plan.intensity)
    ring = channel(plan.ring)
    raw_t = channel(plan.time)
    return DecodedCloud(
        points=pts,
        intensity=None if inten is None else inten.astype(np.float32),
        ring=None if ring is None else ring.astype(np.uint16),
        times=None if raw_t is None else point_time_offsets(raw_t, stamp_ns_),
    )


def convert_pointcloud2(m: Any) -> Converted:
    h = m.header
    ns = stamp_ns(h.stamp)
    lay = CloudLayout(
        fields=tuple(
            PointField(f.name, int(f.offset), int(f.datatype), int(f.count)) for f in m.fields
        ),
        height=int(m.height),
        width=int(m.width),
        point_step=int(m.point_step),
        row_step=int(m.row_step),
        is_bigendian=bool(m.is_bigendian),
    )
    d = decode_pointcloud2(m.data, lay, ns)
    return (
        PointCloud(
            stamp=ns * 1e-9,
            frame_id=_frame(h.frame_id),
            points=d.points,
            intensity=d.intensity,
            ring=d.ring,
            times=d.times,
        ),
    )


# --- inertial, odometry, GNSS ------------------------------------------------------------------


def convert_imu(m: Any) -> Converted:
    h = m.header
    q = m.orientation
    has_orientation = m.orientation_covariance[0] != -1.0 and (q.x or q.y or q.z or q.w)
    return (
        Imu(
            stamp=_sec(h.stamp),
            frame_id=_frame(h.frame_id),
            angular_velocity=_vec3(m.angular_velocity),
            linear_acceleration=_vec3(m.linear_acceleration),
            orientation=_quat(q) if has_orientation else None,
            virtual=bool(m.angular_velocity_covariance[0] == -1.0),
        ),
    )


def convert_odometry(m: Any) -> Converted:
    h = m.header
    p = m.pose.pose
    t = m.twist.twist
    return (
        Odometry(
            stamp=_sec(h.stamp),
            frame_id=_frame(h.frame_id),
            child_frame_id=_frame(m.child_frame_id),
            position=_vec3(p.position),
            orientation=_quat(p.orientation),
            linear_velocity=_vec3(t.linear),
            angular_velocity=_vec3(t.angular),
        ),
    )


def convert_navsatfix(m: Any) -> Converted:
    h = m.header
    # position_covariance_type 0 = COVARIANCE_TYPE_UNKNOWN: the matrix is meaningless.
    cov = None
    if int(m.position_covariance_type) != 0:
        cov = np.array(m.position_covariance, dtype=np.float64).reshape(3, 3)
    return (
        NavSatFix(
            stamp=_sec(h.stamp),
            frame_id=_frame(h.frame_id),
            latitude=float(m.latitude),
            longitude=float(m.longitude),
            altitude=float(m.altitude),
            status=int(m.status.status),
            covariance=cov,
        ),
    )


# --- transforms, twists, wheels, poses ---------------------------------------------------------


def convert_tf(m: Any, static: bool) -> Converted:
    out = []
    for ts in m.transforms:
        tr = ts.transform
        out.append(
            TransformStamped(
                stamp=_sec(ts.header.stamp),
                parent=_frame(ts.header.frame_id),
                child=_frame(ts.child_frame_id),
                translation=_vec3(tr.translation),
                rotation=_quat(tr.rotation),
                static=static,
            )
        )
    return tuple(out)


def convert_twist_stamped(m: Any) -> Converted:
    h = m.header
    tw = m.twist
    tw = getattr(tw, "twist", tw)  # TwistWithCovarianceStamped nests one level deeper
    return (
        Twist(
            stamp=_sec(h.stamp),
            frame_id=_frame(h.frame_id),
            linear=_vec3(tw.linear),
            angular=_vec3(tw.angular),
        ),
    )


def _measured(x: float) -> float | None:
    x = float(x)
    return None if math.isnan(x) else x


def convert_vector3_wheel(m: Any) -> Converted:
    h = m.header
    v = m.vector
    return (
        WheelState(
            stamp=_sec(h.stamp),
            frame_id=_frame(h.frame_id),
            speed=_measured(v.x),
            steering=_measured(v.y),
        ),
    )


WHEEL_JOINTS = ("left_wheel", "right_wheel")


def convert_joint_state_wheels(m: Any) -> Converted:
    names = list(m.name)
    if not all(j in names for j in WHEEL_JOINTS) or len(m.position) != len(names):
        raise ValueError("JointState without left_wheel/right_wheel encoder counts")

    def ticks(joint: str) -> int | None:
        v = float(m.position[names.index(joint)])
        return None if math.isnan(v) else round(v)

    h = m.header
    return (
        WheelState(
            stamp=_sec(h.stamp),
            frame_id=_frame(h.frame_id),
            left_ticks=ticks("left_wheel"),
            right_ticks=ticks("right_wheel"),
        ),
    )


def convert_ackermann(m: Any) -> Converted:
    h = m.header
    d = m.drive
    return (
        WheelState(
            stamp=_sec(h.stamp),
            frame_id=_frame(h.frame_id),
            speed=_measured(d.speed),
            steering=_measured(d.steering_angle),
        ),
    )


def convert_pose(m: Any) -> Converted:
    h = m.header
    p = m.pose
    p = getattr(p, "pose", p)  # PoseWithCovarianceStamped nests one level deeper
    return (
        PoseStamped(
            stamp=_sec(h.stamp),
            frame_id=_frame(h.frame_id),
            position=_vec3(p.position),
            orientation=_quat(p.orientation),
        ),
    )


def is_static_tf_topic(topic: str) -> bool:
    return topic.rstrip("/").rsplit("/", 1)[-1] == "tf_static"


def make_converter(msgtype: str, topic: str, echo: EchoMode = EchoMode.FIRST) -> Converter | None:
    """The converter for one connection, or ``None`` if surveyor has no use for the type."""
    simple: dict[str, Converter] = {
        "sensor_msgs/msg/LaserScan": convert_laser_scan,
        "sensor_msgs/msg/Imu": convert_imu,
        "nav_msgs/msg/Odometry": convert_odometry,
        "sensor_msgs/msg/NavSatFix": convert_navsatfix,
        "geometry_msgs/msg/TwistStamped": convert_twist_stamped,
        "geometry_msgs/msg/TwistWithCovarianceStamped": convert_twist_stamped,
        "geometry_msgs/msg/Vector3Stamped": convert_vector3_wheel,
        "ackermann_msgs/msg/AckermannDriveStamped": convert_ackermann,
        "geometry_msgs/msg/PoseStamped": convert_pose,
        "geometry_msgs/msg/PoseWithCovarianceStamped": convert_pose,
        "sensor_msgs/msg/PointCloud2": convert_pointcloud2,
        "sensor_msgs/msg/JointState": convert_joint_state_wheels,
    }
    if msgtype in simple:
        return simple[msgtype]
    if msgtype == "sensor_msgs/msg/MultiEchoLaserScan":
        return partial(convert_multi_echo_scan, echo=echo)
    if msgtype in ("tf2_msgs/msg/TFMessage", "tf/msg/tfMessage"):
        return partial(convert_tf, static=is_static_tf_topic(topic))
    return None
