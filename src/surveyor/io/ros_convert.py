"""ROS messages (as ``rosbags`` deserializes them) to ``core`` messages.

Each supported ROS type has a converter bound once per connection by :func:`make_converter`;
converters return a tuple of core messages (``TFMessage`` gives one per transform), so the hot
loop in the reader has no per-message branching on type.

Conventions worth knowing:

* stamps are the header stamp in float seconds; frame ids lose a leading ``/`` (ROS 1 style),
  both by :func:`surveyor.io.ros_fields.header_fields`;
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
  :func:`surveyor.io.pointcloud2.point_time_offsets`.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from functools import partial
from typing import Any

import numpy as np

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
from surveyor.io.pointcloud2 import CloudLayout, PointField, decode_pointcloud2
from surveyor.io.ros_fields import f32, frame_name, header_fields, header_fields_ns, quat, vec3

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


# --- laser -------------------------------------------------------------------------------------


def _laser_scan(m: Any, ranges: np.ndarray, inten: np.ndarray | None) -> LaserScan:
    """A LaserScan from the fields LaserScan and MultiEchoLaserScan share."""
    stamp, frame = header_fields(m.header)
    return LaserScan(
        stamp=stamp,
        frame_id=frame,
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
    inten = f32(m.intensities) if len(m.intensities) else None
    return (_laser_scan(m, f32(m.ranges), inten),)


def convert_multi_echo_scan(m: Any, echo: EchoMode) -> Converted:
    echo_ranges = [e.echoes for e in m.ranges]
    echo_inten = [e.echoes for e in m.intensities] if len(m.intensities) == len(m.ranges) else None
    ranges, inten = select_echo(echo_ranges, echo_inten, echo)
    if inten is not None and not len(inten):
        inten = None
    return (_laser_scan(m, ranges, inten),)


# --- point clouds ------------------------------------------------------------------------------


def convert_pointcloud2(m: Any) -> Converted:
    ns, frame = header_fields_ns(m.header)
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
            stamp=ns * 1e-9,  # from the exact stamp the per-point time offsets refer to
            frame_id=frame,
            points=d.points,
            intensity=d.intensity,
            ring=d.ring,
            times=d.times,
            dropped=d.dropped,
        ),
    )


# --- inertial, odometry, GNSS ------------------------------------------------------------------


def convert_imu(m: Any) -> Converted:
    stamp, frame = header_fields(m.header)
    q = m.orientation
    has_orientation = m.orientation_covariance[0] != -1.0 and (q.x or q.y or q.z or q.w)
    return (
        Imu(
            stamp=stamp,
            frame_id=frame,
            angular_velocity=vec3(m.angular_velocity),
            linear_acceleration=vec3(m.linear_acceleration),
            orientation=quat(q) if has_orientation else None,
            virtual=bool(m.angular_velocity_covariance[0] == -1.0),
        ),
    )


def convert_odometry(m: Any) -> Converted:
    stamp, frame = header_fields(m.header)
    p = m.pose.pose
    t = m.twist.twist
    return (
        Odometry(
            stamp=stamp,
            frame_id=frame,
            child_frame_id=frame_name(m.child_frame_id),
            position=vec3(p.position),
            orientation=quat(p.orientation),
            linear_velocity=vec3(t.linear),
            angular_velocity=vec3(t.angular),
        ),
    )


def convert_navsatfix(m: Any) -> Converted:
    stamp, frame = header_fields(m.header)
    # position_covariance_type 0 = COVARIANCE_TYPE_UNKNOWN: the matrix is meaningless.
    cov = None
    if int(m.position_covariance_type) != 0:
        cov = np.array(m.position_covariance, dtype=np.float64).reshape(3, 3)
    return (
        NavSatFix(
            stamp=stamp,
            frame_id=frame,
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
        stamp, parent = header_fields(ts.header)
        out.append(
            TransformStamped(
                stamp=stamp,
                parent=parent,
                child=frame_name(ts.child_frame_id),
                translation=vec3(tr.translation),
                rotation=quat(tr.rotation),
                static=static,
            )
        )
    return tuple(out)


def convert_twist_stamped(m: Any) -> Converted:
    stamp, frame = header_fields(m.header)
    tw = m.twist
    tw = getattr(tw, "twist", tw)  # TwistWithCovarianceStamped nests one level deeper
    return (
        Twist(
            stamp=stamp,
            frame_id=frame,
            linear=vec3(tw.linear),
            angular=vec3(tw.angular),
        ),
    )


def _measured(x: float) -> float | None:
    x = float(x)
    return None if math.isnan(x) else x


def convert_vector3_wheel(m: Any) -> Converted:
    stamp, frame = header_fields(m.header)
    v = m.vector
    return (
        WheelState(
            stamp=stamp,
            frame_id=frame,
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

    stamp, frame = header_fields(m.header)
    return (
        WheelState(
            stamp=stamp,
            frame_id=frame,
            left_ticks=ticks("left_wheel"),
            right_ticks=ticks("right_wheel"),
        ),
    )


def convert_ackermann(m: Any) -> Converted:
    stamp, frame = header_fields(m.header)
    d = m.drive
    return (
        WheelState(
            stamp=stamp,
            frame_id=frame,
            speed=_measured(d.speed),
            steering=_measured(d.steering_angle),
        ),
    )


def convert_pose(m: Any) -> Converted:
    stamp, frame = header_fields(m.header)
    p = m.pose
    p = getattr(p, "pose", p)  # PoseWithCovarianceStamped nests one level deeper
    return (
        PoseStamped(
            stamp=stamp,
            frame_id=frame,
            position=vec3(p.position),
            orientation=quat(p.orientation),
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
