"""Point clouds of a 16-beam spinning LiDAR inside a box room, cast exactly (no simulator), and
a ROS 2 MCAP writer for hand-made PointCloud2 records — good ones and broken ones."""

from __future__ import annotations

from pathlib import Path

import numpy as np
from rosbags.rosbag2 import StoragePlugin
from rosbags.rosbag2 import Writer as Writer2
from rosbags.typesys import Stores, get_typestore

ROS2 = get_typestore(Stores.ROS2_HUMBLE)
ROOM = (np.array([-6.0, -4.0, 0.0]), np.array([10.0, 5.0, 3.0]))  # box corners (m)
PILLAR = (np.array([3.0, 1.0, 0.0]), np.array([3.6, 1.8, 3.0]))  # a box standing in the room


def _box_entry(o: np.ndarray, d: np.ndarray, lo: np.ndarray, hi: np.ndarray) -> np.ndarray:
    """Distance along each ray to where it enters a solid box (inf if it misses)."""
    with np.errstate(divide="ignore", invalid="ignore"):
        t1, t2 = (lo - o) / d, (hi - o) / d
    near = np.nanmax(np.minimum(t1, t2), axis=1)
    far = np.nanmin(np.maximum(t1, t2), axis=1)
    return np.where((far >= near) & (near > 0), near, np.inf)


def room_cloud(position: np.ndarray, yaw: float, columns: int = 360) -> np.ndarray:
    """Sensor-frame points (N, 3) of 16 beams (±15°) × ``columns`` from ``position``."""
    el = np.radians(np.linspace(-15.0, 15.0, 16))
    az = np.linspace(-np.pi, np.pi, columns, endpoint=False)
    e, a = np.meshgrid(el, az, indexing="ij")
    d = np.column_stack([(np.cos(e) * np.cos(a)).ravel(), (np.cos(e) * np.sin(a)).ravel()])
    d = np.column_stack([d, np.sin(e).ravel()])
    c, s = np.cos(yaw), np.sin(yaw)
    rot = np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])
    dw = d @ rot.T
    o = np.broadcast_to(position, dw.shape)
    lo, hi = ROOM
    with np.errstate(divide="ignore", invalid="ignore"):
        to_wall = np.where(dw > 0, (hi - o) / dw, np.where(dw < 0, (lo - o) / dw, np.inf))
        walls = to_wall.min(axis=1)
    t = np.minimum(walls, _box_entry(o, dw, *PILLAR))  # a closed room: every ray hits
    return (d * t[:, None]).astype(np.float32)


def pointcloud2(points: np.ndarray, stamp: float, extra: bool = False, fields=None):  # type: ignore[no-untyped-def]
    """A PointCloud2 of float32 x y z (``extra``: plus unknown uint16 fields in between)."""
    pf = ROS2.types["sensor_msgs/msg/PointField"]
    n = len(points)
    if extra:
        dt = np.dtype(
            [
                ("x", "<f4"),
                ("y", "<f4"),
                ("z", "<f4"),
                ("reflectivity", "<u2"),
                ("ambient", "<u2"),
                ("range_mm", "<u4"),
            ]
        )
    else:
        dt = np.dtype([("x", "<f4"), ("y", "<f4"), ("z", "<f4")])
    rec = np.zeros(n, dt)
    for j, c in enumerate("xyz"):
        rec[c] = points[:, j]
    codes = {"<f4": 7, "<u2": 4, "<u4": 6}
    if fields is None:
        fields = [
            pf(name=k, offset=dt.fields[k][1], datatype=codes[dt.fields[k][0].str], count=1)
            for k in dt.names
        ]
    sec = int(stamp)
    hdr = ROS2.types["std_msgs/msg/Header"](
        stamp=ROS2.types["builtin_interfaces/msg/Time"](sec=sec, nanosec=int((stamp - sec) * 1e9)),
        frame_id="lidar",
    )
    return ROS2.types["sensor_msgs/msg/PointCloud2"](
        header=hdr,
        height=1,
        width=n,
        fields=fields,
        is_bigendian=False,
        point_step=dt.itemsize,
        row_step=dt.itemsize * n,
        data=np.frombuffer(rec.tobytes(), np.uint8),
        is_dense=False,
    )


def write_clouds(path: Path, messages: list) -> Path:  # type: ignore[type-arg]
    """A ROS 2 bag folder (MCAP storage) with ``messages`` on ``/points``."""
    with Writer2(path, version=9, storage_plugin=StoragePlugin.MCAP) as w:
        c = w.add_connection("/points", "sensor_msgs/msg/PointCloud2", typestore=ROS2)
        for k, m in enumerate(messages):
            ns = m.header.stamp.sec * 1_000_000_000 + m.header.stamp.nanosec
            w.write(c, ns + k, ROS2.serialize_cdr(m, "sensor_msgs/msg/PointCloud2"))
    return path
