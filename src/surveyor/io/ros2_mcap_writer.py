"""Write ``core`` messages as standard ROS 2 messages into a plain ``.mcap`` file.

Every channel has a ``ros2msg`` schema (the full message definition, as rosbag2 writes it) and
``cdr`` messages, so ``rosbags`` (``AnyReader``, ``Reader``), ``ros2 bag`` and Foxglove read the
file without any surveyor code.

Type mapping:

==============================  ===================================================================
core message                    ROS 2 message
==============================  ===================================================================
``LaserScan``                   ``sensor_msgs/msg/LaserScan``
``Odometry``                    ``nav_msgs/msg/Odometry`` (covariances zero: unknown)
``Imu``                         ``sensor_msgs/msg/Imu`` (no orientation:
                                ``orientation_covariance[0] = -1``, the ROS convention; a virtual
                                IMU also gets ``angular_velocity_covariance[0] = -1``: no rates
                                measured)
``NavSatFix``                   ``sensor_msgs/msg/NavSatFix`` (service GPS; covariance type
                                DIAGONAL_KNOWN/KNOWN when a covariance is given, else UNKNOWN)
``TransformStamped``            ``tf2_msgs/msg/TFMessage``; a list of them becomes one TFMessage
``Twist``                       ``geometry_msgs/msg/TwistStamped``
``PoseStamped``                 ``geometry_msgs/msg/PoseStamped``
``PointCloud``                  ``sensor_msgs/msg/PointCloud2`` (float32 x y z, then optional
                                float32 ``intensity``, uint16 ``ring``, float32 ``time`` offset)
``WheelState``                  with ticks: ``sensor_msgs/msg/JointState``, ``name =
                                [left_wheel, right_wheel]``, ``position`` = the encoder counts
                                (as float64; counts, not radians), ``velocity``/``effort`` empty.
                                without ticks: ``geometry_msgs/msg/Vector3Stamped`` with
                                ``x`` = speed (m/s), ``y`` = steering angle (rad), ``z`` = 0;
                                a missing value is written as NaN.
``OccupancyGridMessage``        ``nav_msgs/msg/OccupancyGrid`` (``info.map_load_time`` = the
                                stamp; latched QoS, as map_server publishes ``/map``)
``PoseArray``                   ``geometry_msgs/msg/PoseArray`` (planar: z = 0, yaw quaternions)
``PosePath``                    ``nav_msgs/msg/Path`` (one stamped planar pose per row)
``PoseWithCovarianceStamped``   ``geometry_msgs/msg/PoseWithCovarianceStamped``; the 3×3
                                x/y/yaw covariance fills rows/columns 0, 1, 5 of the 6×6, the
                                rest zero (z, roll, pitch are fixed in 2D, as AMCL writes it)
==============================  ===================================================================

Stamps: header stamps are the message's ``stamp``. The log time is the time the message was
"recorded": by default the stamp, but callers that model sensor clock offsets pass the true
time, as a recorder's clock would see it. One topic has one type; writing another type to it
raises ``ValueError``.
"""

from __future__ import annotations

import math
from collections import Counter
from collections.abc import Sequence
from pathlib import Path
from typing import Any, BinaryIO

import numpy as np
from mcap.writer import CompressionType, Writer
from rosbags.typesys import Stores, get_typestore

from surveyor.core.arrays import F64
from surveyor.core.messages import (
    Imu,
    LaserScan,
    Message,
    NavMessage,
    NavSatFix,
    OccupancyGridMessage,
    Odometry,
    PointCloud,
    PoseArray,
    PosePath,
    PoseStamped,
    PoseWithCovarianceStamped,
    TransformStamped,
    Twist,
    WheelState,
)
from surveyor.io.map_files import OccupancyMap

_TYPESTORE = get_typestore(Stores.ROS2_HUMBLE)

# rosbag2's default QoS (reliable, volatile) and the latched one /tf_static needs on playback
_QOS = """- history: 3
  depth: 0
  reliability: 1
  durability: {durability}
  deadline:
    sec: 2147483647
    nsec: 4294967295
  lifespan:
    sec: 2147483647
    nsec: 4294967295
  liveliness: 1
  liveliness_lease_duration:
    sec: 2147483647
    nsec: 4294967295
  avoid_ros_namespace_conventions: false
"""

Writable = Message | NavMessage | Sequence[TransformStamped]
# Rows/columns of x, y and yaw in a ROS 6×6 pose covariance (x y z, rot x y z).
POSE2D_COVARIANCE_INDICES = (0, 1, 5)
_LATCHED_TYPES = frozenset({"nav_msgs/msg/OccupancyGrid"})


def stamp_parts(stamp: float) -> tuple[int, int]:
    """``(sec, nanosec)`` of a float stamp, carrying a rounded-up second."""
    sec = math.floor(stamp)
    nsec = round((stamp - sec) * 1e9)
    if nsec >= 1_000_000_000:
        sec, nsec = sec + 1, nsec - 1_000_000_000
    return sec, nsec


def stamp_ns(stamp: float) -> int:
    sec, nsec = stamp_parts(stamp)
    return sec * 1_000_000_000 + nsec


class _Build:
    """Constructors of the rosbags message classes, looked up once."""

    def __init__(self) -> None:
        t = _TYPESTORE.types
        self.Time = t["builtin_interfaces/msg/Time"]
        self.Header = t["std_msgs/msg/Header"]
        self.Vector3 = t["geometry_msgs/msg/Vector3"]
        self.Point = t["geometry_msgs/msg/Point"]
        self.Quaternion = t["geometry_msgs/msg/Quaternion"]
        self.Pose = t["geometry_msgs/msg/Pose"]
        self.Twist = t["geometry_msgs/msg/Twist"]
        self.t = t

    def header(self, stamp: float, frame_id: str) -> Any:
        sec, nsec = stamp_parts(stamp)
        return self.Header(stamp=self.Time(sec=sec, nanosec=nsec), frame_id=frame_id)

    def vec(self, v: Sequence[float] | np.ndarray) -> Any:
        return self.Vector3(x=float(v[0]), y=float(v[1]), z=float(v[2]))

    def quat(self, q: Sequence[float] | np.ndarray) -> Any:
        return self.Quaternion(x=float(q[0]), y=float(q[1]), z=float(q[2]), w=float(q[3]))

    def pose(self, p: np.ndarray, q: np.ndarray) -> Any:
        point = self.Point(x=float(p[0]), y=float(p[1]), z=float(p[2]))
        return self.Pose(position=point, orientation=self.quat(q))

    def pose2d(self, x: float, y: float, yaw: float) -> Any:
        point = self.Point(x=float(x), y=float(y), z=0.0)
        q = self.Quaternion(x=0.0, y=0.0, z=math.sin(yaw / 2), w=math.cos(yaw / 2))
        return self.Pose(position=point, orientation=q)


_B = _Build()
_EMPTY_F64 = np.zeros(0, dtype=np.float64)


def _laser_scan(m: LaserScan) -> Any:
    n = len(m.ranges)
    inten = m.intensities if m.intensities is not None else np.zeros(0, dtype=np.float32)
    return _B.t["sensor_msgs/msg/LaserScan"](
        header=_B.header(m.stamp, m.frame_id),
        angle_min=float(m.angle_min),
        angle_max=float(m.angle_min + m.angle_increment * max(n - 1, 0)),
        angle_increment=float(m.angle_increment),
        time_increment=float(m.time_increment),
        scan_time=float(m.scan_time),
        range_min=float(m.range_min),
        range_max=float(m.range_max),
        ranges=np.ascontiguousarray(m.ranges, dtype=np.float32),
        intensities=np.ascontiguousarray(inten, dtype=np.float32),
    )


def _odometry(m: Odometry) -> Any:
    t = _B.t
    return t["nav_msgs/msg/Odometry"](
        header=_B.header(m.stamp, m.frame_id),
        child_frame_id=m.child_frame_id,
        pose=t["geometry_msgs/msg/PoseWithCovariance"](
            pose=_B.pose(m.position, m.orientation), covariance=np.zeros(36)
        ),
        twist=t["geometry_msgs/msg/TwistWithCovariance"](
            twist=_B.Twist(linear=_B.vec(m.linear_velocity), angular=_B.vec(m.angular_velocity)),
            covariance=np.zeros(36),
        ),
    )


def _imu(m: Imu) -> Any:
    ocov = np.zeros(9)
    if m.orientation is None:
        ocov[0] = -1.0
        q = (0.0, 0.0, 0.0, 1.0)
    else:
        q = m.orientation
    wcov = np.zeros(9)
    if m.virtual:  # a virtual IMU measures no rates: REP 145 "no estimate" marks it in the file
        wcov[0] = -1.0
    return _B.t["sensor_msgs/msg/Imu"](
        header=_B.header(m.stamp, m.frame_id),
        orientation=_B.quat(q),
        orientation_covariance=ocov,
        angular_velocity=_B.vec(m.angular_velocity),
        angular_velocity_covariance=wcov,
        linear_acceleration=_B.vec(m.linear_acceleration),
        linear_acceleration_covariance=np.zeros(9),
    )


def _navsatfix(m: NavSatFix) -> Any:
    t = _B.t
    if m.covariance is None:
        cov, ctype = np.zeros(9), 0
    else:
        c = np.asarray(m.covariance, dtype=np.float64).reshape(3, 3)
        diagonal = not np.any(c - np.diag(np.diag(c)))
        cov, ctype = c.reshape(9).copy(), 2 if diagonal else 3
    return t["sensor_msgs/msg/NavSatFix"](
        header=_B.header(m.stamp, m.frame_id),
        status=t["sensor_msgs/msg/NavSatStatus"](status=int(m.status), service=1),
        latitude=float(m.latitude),
        longitude=float(m.longitude),
        altitude=float(m.altitude),
        position_covariance=cov,
        position_covariance_type=ctype,
    )


def _transform(m: TransformStamped) -> Any:
    t = _B.t
    return t["geometry_msgs/msg/TransformStamped"](
        header=_B.header(m.stamp, m.parent),
        child_frame_id=m.child,
        transform=t["geometry_msgs/msg/Transform"](
            translation=_B.vec(m.translation), rotation=_B.quat(m.rotation)
        ),
    )


def _twist(m: Twist) -> Any:
    return _B.t["geometry_msgs/msg/TwistStamped"](
        header=_B.header(m.stamp, m.frame_id),
        twist=_B.Twist(linear=_B.vec(m.linear), angular=_B.vec(m.angular)),
    )


def _pose(m: PoseStamped) -> Any:
    return _B.t["geometry_msgs/msg/PoseStamped"](
        header=_B.header(m.stamp, m.frame_id), pose=_B.pose(m.position, m.orientation)
    )


def _wheels(m: WheelState) -> tuple[str, Any]:
    header = _B.header(m.stamp, m.frame_id)
    if m.left_ticks is not None or m.right_ticks is not None:
        pos = [np.nan if v is None else float(v) for v in (m.left_ticks, m.right_ticks)]
        msg = _B.t["sensor_msgs/msg/JointState"](
            header=header,
            name=["left_wheel", "right_wheel"],
            position=np.array(pos, dtype=np.float64),
            velocity=_EMPTY_F64,
            effort=_EMPTY_F64,
        )
        return "sensor_msgs/msg/JointState", msg
    speed = np.nan if m.speed is None else float(m.speed)
    steer = np.nan if m.steering is None else float(m.steering)
    vec = _B.Vector3(x=speed, y=steer, z=0.0)
    return "geometry_msgs/msg/Vector3Stamped", _B.t["geometry_msgs/msg/Vector3Stamped"](
        header=header, vector=vec
    )


def _point_cloud(m: PointCloud) -> Any:
    t = _B.t
    pf = t["sensor_msgs/msg/PointField"]
    n = len(m.points)
    cols: list[tuple[str, Any, int]] = [("x", np.float32, 7), ("y", np.float32, 7)]
    cols += [("z", np.float32, 7)]
    if m.intensity is not None:
        cols.append(("intensity", np.float32, 7))
    if m.ring is not None:
        cols.append(("ring", np.uint16, 4))
    if m.times is not None:
        cols.append(("time", np.float32, 7))
    dtype = np.dtype([(name, dt) for name, dt, _ in cols])
    rec = np.zeros(n, dtype=dtype)
    pts = np.asarray(m.points, dtype=np.float32).reshape(n, 3)
    rec["x"], rec["y"], rec["z"] = pts[:, 0], pts[:, 1], pts[:, 2]
    if m.intensity is not None:
        rec["intensity"] = m.intensity
    if m.ring is not None:
        rec["ring"] = m.ring
    if m.times is not None:
        rec["time"] = m.times
    fields = [
        pf(name=name, offset=dtype.fields[name][1], datatype=code, count=1)
        for name, _, code in cols
    ]
    return t["sensor_msgs/msg/PointCloud2"](
        header=_B.header(m.stamp, m.frame_id),
        height=1,
        width=n,
        fields=fields,
        is_bigendian=False,
        point_step=dtype.itemsize,
        row_step=dtype.itemsize * n,
        data=np.frombuffer(rec.tobytes(), dtype=np.uint8),
        is_dense=bool(np.isfinite(pts).all()),
    )


def occupancy_grid_message(
    grid_probabilities: F64,
    resolution: float,
    origin: tuple[float, float, float],
    stamp: float,
    frame_id: str = "map",
) -> OccupancyGridMessage:
    """The message of an ``(H, W)`` probability grid (row 0 = min y, NaN or negative unknown).

    Probabilities become percent 0..100 (rounded, above 1 clipped) and unknown cells -1, by
    :meth:`OccupancyMap.to_int8`, the conversion the rest of surveyor uses for ROS grids.
    """
    occ = OccupancyMap(np.asarray(grid_probabilities), resolution, origin)
    return OccupancyGridMessage(
        stamp=float(stamp),
        frame_id=frame_id,
        resolution=float(occ.resolution),
        width=occ.width,
        height=occ.height,
        origin=occ.origin,
        data=occ.to_int8().reshape(-1),
    )


def _occupancy_grid(m: OccupancyGridMessage) -> Any:
    data = np.ascontiguousarray(m.data, dtype=np.int8).reshape(-1)
    if data.size != m.width * m.height:
        raise ValueError(f"grid data holds {data.size} cells, not {m.width}×{m.height}")
    sec, nsec = stamp_parts(m.stamp)
    info = _B.t["nav_msgs/msg/MapMetaData"](
        map_load_time=_B.Time(sec=sec, nanosec=nsec),
        resolution=float(m.resolution),
        width=int(m.width),
        height=int(m.height),
        origin=_B.pose2d(*m.origin),
    )
    return _B.t["nav_msgs/msg/OccupancyGrid"](
        header=_B.header(m.stamp, m.frame_id), info=info, data=data
    )


def _pose_array(m: PoseArray) -> Any:
    p = np.asarray(m.poses, dtype=np.float64)
    if p.size == 0:
        p = p.reshape(0, 3)
    if p.ndim != 2 or p.shape[1] != 3:
        raise ValueError(f"PoseArray poses must be (N, 3) x y yaw, got shape {p.shape}")
    poses = [_B.pose2d(x, y, yaw) for x, y, yaw in p]
    return _B.t["geometry_msgs/msg/PoseArray"](header=_B.header(m.stamp, m.frame_id), poses=poses)


def _path(m: PosePath) -> Any:
    p = np.asarray(m.poses, dtype=np.float64).reshape(-1, 3)
    ps = _B.t["geometry_msgs/msg/PoseStamped"]
    stamps = np.asarray(m.stamps, dtype=np.float64)
    pairs = zip(stamps, p, strict=True)
    poses = [ps(header=_B.header(float(t), m.frame_id), pose=_B.pose2d(*q)) for t, q in pairs]
    return _B.t["nav_msgs/msg/Path"](header=_B.header(m.stamp, m.frame_id), poses=poses)


def _pose_with_covariance(m: PoseWithCovarianceStamped) -> Any:
    pose = np.asarray(m.pose, dtype=np.float64).reshape(3)
    cov3 = np.asarray(m.covariance, dtype=np.float64)
    if cov3.shape != (3, 3):
        raise ValueError(f"pose covariance must be (3, 3) of x y yaw, got shape {cov3.shape}")
    cov = np.zeros((6, 6))
    cov[np.ix_(POSE2D_COVARIANCE_INDICES, POSE2D_COVARIANCE_INDICES)] = cov3
    t = _B.t
    return t["geometry_msgs/msg/PoseWithCovarianceStamped"](
        header=_B.header(m.stamp, m.frame_id),
        pose=t["geometry_msgs/msg/PoseWithCovariance"](
            pose=_B.pose2d(*pose), covariance=cov.reshape(36)
        ),
    )


def to_ros2(message: Writable) -> tuple[str, Any]:
    """``(ROS 2 type name, rosbags message object)`` of a core message (or list of TFs)."""
    if isinstance(message, LaserScan):
        return "sensor_msgs/msg/LaserScan", _laser_scan(message)
    if isinstance(message, Odometry):
        return "nav_msgs/msg/Odometry", _odometry(message)
    if isinstance(message, Imu):
        return "sensor_msgs/msg/Imu", _imu(message)
    if isinstance(message, NavSatFix):
        return "sensor_msgs/msg/NavSatFix", _navsatfix(message)
    if isinstance(message, WheelState):
        return _wheels(message)
    if isinstance(message, Twist):
        return "geometry_msgs/msg/TwistStamped", _twist(message)
    if isinstance(message, PoseStamped):
        return "geometry_msgs/msg/PoseStamped", _pose(message)
    if isinstance(message, PointCloud):
        return "sensor_msgs/msg/PointCloud2", _point_cloud(message)
    if isinstance(message, OccupancyGridMessage):
        return "nav_msgs/msg/OccupancyGrid", _occupancy_grid(message)
    if isinstance(message, PoseArray):
        return "geometry_msgs/msg/PoseArray", _pose_array(message)
    if isinstance(message, PoseWithCovarianceStamped):
        return "geometry_msgs/msg/PoseWithCovarianceStamped", _pose_with_covariance(message)
    if isinstance(message, PosePath):
        return "nav_msgs/msg/Path", _path(message)
    if isinstance(message, TransformStamped):
        message = [message]
    if isinstance(message, Sequence) and all(isinstance(m, TransformStamped) for m in message):
        tfs = [_transform(m) for m in message]
        return "tf2_msgs/msg/TFMessage", _B.t["tf2_msgs/msg/TFMessage"](transforms=tfs)
    raise ValueError(f"no ROS 2 type for a {type(message).__name__}")


def _stamp_of(message: Writable) -> float:
    if isinstance(message, Sequence):
        if not message:
            raise ValueError("an empty list of transforms has no stamp")
        return message[0].stamp
    return message.stamp


class Ros2McapWriter:
    """Streams messages into an MCAP file; use as a context manager (or call ``close``)."""

    def __init__(self, path: str | Path, compression: str = "zstd", chunk_size: int = 1 << 20):
        self.path = Path(path)
        comp = {"zstd": CompressionType.ZSTD, "lz4": CompressionType.LZ4}
        comp["none"] = CompressionType.NONE
        if compression not in comp:
            raise ValueError(f"unknown mcap compression {compression!r} (zstd, lz4, none)")
        self._file: BinaryIO = self.path.open("wb")
        self._writer = Writer(self._file, chunk_size=chunk_size, compression=comp[compression])
        self._writer.start(profile="ros2", library="surveyor")
        self._schemas: dict[str, int] = {}
        self._channels: dict[str, tuple[int, str]] = {}
        self.counts: Counter[str] = Counter()
        self._closed = False

    def _channel(self, topic: str, typename: str) -> int:
        known = self._channels.get(topic)
        if known is not None:
            if known[1] != typename:
                raise ValueError(f"topic {topic} carries {known[1]}, cannot write a {typename}")
            return known[0]
        schema = self._schemas.get(typename)
        if schema is None:
            text, _ = _TYPESTORE.generate_msgdef(typename, ros_version=2)
            schema = self._writer.register_schema(typename, "ros2msg", text.encode())
            self._schemas[typename] = schema
        # 1 transient local (latched), 2 volatile: late subscribers on playback still get
        # the static transforms and the map
        latched = topic == "/tf_static" or typename in _LATCHED_TYPES
        durability = 1 if latched else 2
        qos = _QOS.format(durability=durability)
        cid = self._writer.register_channel(
            topic, "cdr", schema, metadata={"offered_qos_profiles": qos}
        )
        self._channels[topic] = (cid, typename)
        return cid

    def write(self, topic: str, message: Writable, log_time: float | None = None) -> None:
        """Append one message; ``log_time`` (float s) defaults to the message's stamp."""
        typename, ros = to_ros2(message)
        cid = self._channel(topic, typename)
        data = _TYPESTORE.serialize_cdr(ros, typename)
        log_ns = stamp_ns(_stamp_of(message) if log_time is None else log_time)
        self._writer.add_message(
            cid, log_time=log_ns, data=bytes(data), publish_time=log_ns, sequence=self.counts[topic]
        )
        self.counts[topic] += 1

    def close(self) -> None:
        if self._closed:
            return
        self._closed = True
        try:
            self._writer.finish()
        finally:
            self._file.close()

    def __enter__(self) -> Ros2McapWriter:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()
