"""RosbagReader on the real logs (exact counts from data/README.md) and on synthetic logs."""

from __future__ import annotations

import functools
import sqlite3
from collections import Counter
from pathlib import Path

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st
from rosbags.rosbag1 import Writer as Writer1
from rosbags.rosbag2 import StoragePlugin
from rosbags.rosbag2 import Writer as Writer2
from rosbags.typesys import Stores, get_types_from_msg, get_typestore

from surveyor.core.errors import ConfigError, InputError
from surveyor.core.messages import (
    EchoMode,
    Imu,
    LaserScan,
    NavSatFix,
    Odometry,
    PointCloud,
    PoseStamped,
    TransformStamped,
    Twist,
    WheelState,
)
from surveyor.io.log_reader import LogReader, TopicInfo, open_log
from surveyor.io.pointcloud2 import (
    CloudLayout,
    PointField,
    decode_pointcloud2,
    point_time_offsets,
)
from surveyor.io.read_report import ReadReport
from surveyor.io.ros_convert import convert_multi_echo_scan, convert_pointcloud2
from surveyor.io.rosbag import RosbagReader
from tests.conftest import need

ROS2 = get_typestore(Stores.ROS2_HUMBLE)
ROS1 = get_typestore(Stores.ROS1_NOETIC)
# The Noetic store has no tf2_msgs; ROS 1 bags carry their definitions, so the writer needs it.
ROS1.register(
    get_types_from_msg("geometry_msgs/TransformStamped[] transforms", "tf2_msgs/msg/TFMessage")
)

# (file, {topic: (log records, surveyor kind)}) as documented in ../shared/data/README.md
REAL_LOGS = {
    "slam2d/intel.sort.bag": {
        "/scan": (13631, LaserScan),
        "/odom": (26915, Odometry),
        "/tf": (26915, TransformStamped),
        "/tf_static": (1, TransformStamped),
    },
    "slam2d/aces.sort.bag": {
        "/scan": (7374, LaserScan),
        "/odom": (7375, Odometry),
        "/tf": (7375, TransformStamped),
        "/tf_static": (1, TransformStamped),
    },
    "slam2d/fr079.sort.bag": {
        "/scan": (4934, LaserScan),
        "/odom": (8951, Odometry),
        "/tf": (8951, TransformStamped),
        "/tf_static": (1, TransformStamped),
    },
    "fusion/husky_imu_odom_gps.bag": {
        "/imu/data": (11865, Imu),
        "/husky_velocity_controller/odom": (3952, Odometry),
        "/fix": (989, NavSatFix),
    },
    "fusion/jackal_imu_odom.bag": {
        "/imu/data": (3061, Imu),
        "/jackal_velocity_controller/odom": (3060, Odometry),
    },
    "laser/hokuyo_scans.bag": {"/scan": (360, LaserScan)},
    "trajectories/nav2_turtlebot.mcap": {
        "/odom": (2639, Odometry),
        "/amcl_pose": (135, PoseStamped),
        "/tf": (5422, TransformStamped),
        "/tf_static": (1, TransformStamped),
    },
}


@functools.cache  # intel is read by several tests: decode each log once
def _read_all(path: Path) -> tuple[dict[str, TopicInfo], list[tuple[str, object]], ReadReport]:
    with open_log(path) as reader:
        assert isinstance(reader, LogReader)
        listed = {t.name: t for t in reader.topics()}
        return listed, list(reader.messages()), reader.report


@pytest.mark.parametrize("name", sorted(REAL_LOGS))
def test_real_log_counts(data_dir: Path, name: str) -> None:
    path = need(data_dir / name)
    expected = REAL_LOGS[name]
    listed, msgs, report = _read_all(path)
    assert set(listed) == set(expected)
    for topic, (count, cls) in expected.items():
        assert listed[topic].count == count
        assert listed[topic].kind == cls.__name__
    kinds = Counter((topic, type(msg)) for topic, msg in msgs)
    assert report.total_skipped == 0, report.summary()
    assert dict(report.read) == {t: n for t, (n, _) in expected.items()}
    for topic, (count, cls) in expected.items():
        yielded = kinds[(topic, cls)]
        # one item per record, except TF records which may carry several transforms
        assert yielded == count if cls is not TransformStamped else yielded >= count
    assert sum(kinds.values()) == sum(kinds[(t, c)] for t, (_, c) in expected.items())


def test_intel_scans_and_odometry(data_dir: Path) -> None:
    _, got, _ = _read_all(need(data_dir / "slam2d/intel.sort.bag"))
    scans = [m for t, m in got if t == "/scan"]
    odom = [m for t, m in got if t == "/odom"]
    assert len(scans) == 13631 and len(odom) == 26915
    s = scans[0]
    assert isinstance(s, LaserScan) and s.frame_id == "laser"
    assert s.ranges.dtype == np.float32 and s.ranges.shape == (180,)
    assert s.ranges.flags.writeable
    assert s.angle_min == pytest.approx(-np.pi / 2, abs=1e-6)
    assert s.angle_increment == pytest.approx(np.pi / 179, rel=1e-5)  # 180 beams over 180°
    assert s.range_max == pytest.approx(80.0) and s.intensities is None
    assert all(len(x.ranges) == 180 for x in scans)
    stamps = np.array([x.stamp for x in scans])
    assert stamps[0] == pytest.approx(976052857.337530017, abs=1e-6)
    assert stamps[-1] - stamps[0] == pytest.approx(2691.3, abs=0.1)
    assert np.all(np.diff(stamps) >= 0)
    finite = np.concatenate([x.ranges for x in scans[:100]])
    assert np.all((finite > 0) & (finite < 90))
    o = odom[0]
    assert (o.frame_id, o.child_frame_id) == ("odom", "base_link")
    assert np.linalg.norm(o.orientation) == pytest.approx(1.0)


def test_fr079_static_laser_offset(data_dir: Path) -> None:
    path = need(data_dir / "slam2d/fr079.sort.bag")
    with RosbagReader(path) as reader:
        static = [m for _, m in reader.messages(["/tf_static"])]
        dynamic = next(m for _, m in reader.messages(["/tf"]))
    assert len(static) == 1
    t = static[0]
    assert isinstance(t, TransformStamped) and t.static
    assert (t.parent, t.child) == ("base_link", "laser")
    np.testing.assert_allclose(t.translation, [0.04, 0.0, 0.0], atol=1e-9)
    np.testing.assert_allclose(t.rotation, [0, 0, 0, 1], atol=1e-9)
    assert isinstance(dynamic, TransformStamped) and not dynamic.static
    assert (dynamic.parent, dynamic.child) == ("odom", "base_link")


def test_leading_slash_stripped_and_imu_fields(data_dir: Path) -> None:
    path = need(data_dir / "fusion/husky_imu_odom_gps.bag")
    with RosbagReader(path) as reader:
        it = reader.messages(["/fix", "/imu/data"])
        fix = next(m for _, m in it if isinstance(m, NavSatFix))
        imu = next(m for _, m in reader.messages(["/imu/data"]))
    assert fix.frame_id == "gps"  # the log says "/gps"
    assert 42.3 < fix.latitude < 42.4 and -71.2 < fix.longitude < -71.1
    assert fix.covariance is not None and fix.covariance.shape == (3, 3)
    assert isinstance(imu, Imu) and imu.frame_id == "imu_link"
    assert imu.orientation is not None and np.linalg.norm(imu.orientation) == pytest.approx(1.0)
    assert 9.0 < np.linalg.norm(imu.linear_acceleration) < 10.6  # gravity


def test_nav2_mcap_poses(data_dir: Path) -> None:
    path = need(data_dir / "trajectories/nav2_turtlebot.mcap")
    with RosbagReader(path) as reader:
        assert reader.format == "mcap"
        poses = [m for _, m in reader.messages(["/amcl_pose"])]
        static = [m for _, m in reader.messages(["/tf_static"])]
    assert len(poses) == 135 and all(p.frame_id == "map" for p in poses)
    assert len(static) > 1 and all(t.static for t in static)  # one record, many transforms


def test_requested_topic_filter_and_unknown_topic(data_dir: Path) -> None:
    path = need(data_dir / "laser/hokuyo_scans.bag")
    with RosbagReader(path) as reader:
        msgs = list(reader.messages(["/scan", "/nope"]))
        assert len(msgs) == 360
        assert any("/nope" in p for p in reader.report.problems)
        s = msgs[0][1]
        assert isinstance(s, LaserScan) and len(s.ranges) == 681
        assert s.range_min == pytest.approx(0.02) and s.range_max == pytest.approx(5.6)
        assert s.intensities is None or len(s.intensities) == 681


# --- damaged input -------------------------------------------------------------------------


def test_truncated_bag_reads_what_is_there(data_dir: Path, tmp_path: Path) -> None:
    src = need(data_dir / "slam2d/intel.sort.bag")
    data = src.read_bytes()
    cut = tmp_path / "intel_cut.bag"
    cut.write_bytes(data[: int(len(data) * 0.6)])  # index and last 40 % of chunks gone
    with RosbagReader(cut) as reader:
        assert reader.recovered
        counts = {t.name: t.count for t in reader.topics()}
        got = list(reader.messages(["/scan"]))
        report = reader.report
    full = REAL_LOGS["slam2d/intel.sort.bag"]
    assert set(counts) == set(full)
    assert all(0 < counts[t] < full[t][0] for t in ("/scan", "/odom", "/tf"))
    assert 0.5 < sum(counts.values()) / 67462 < 0.65
    assert report.read["/scan"] == counts["/scan"] == len(got)
    assert report.skipped == Counter({"unreadable log data": 1})  # the cut-off tail
    assert all(str(cut) in p and "\n" not in p for p in report.problems)
    _, whole, _ = _read_all(src)
    first = [m for t, m in whole if t == "/scan"][: len(got)]
    for a, (_, b) in zip(first, got, strict=True):
        assert isinstance(a, LaserScan) and isinstance(b, LaserScan)
        assert a.stamp == b.stamp
        np.testing.assert_array_equal(a.ranges, b.ranges)


def test_unindexed_recording_reads_completely(data_dir: Path, tmp_path: Path) -> None:
    src = need(data_dir / "slam2d/aces.sort.bag")
    data = bytearray(src.read_bytes())
    at = data.index(b"index_pos=") + len(b"index_pos=")
    data[at : at + 8] = bytes(8)  # what a recording killed before closing the bag looks like
    expected = {t: n for t, (n, _) in REAL_LOGS["slam2d/aces.sort.bag"].items()}
    for name in ("unfinished.bag", "unfinished.bag.active"):
        path = tmp_path / name
        path.write_bytes(bytes(data))
        with RosbagReader(path) as reader:
            assert reader.recovered
            assert {t.name: t.count for t in reader.topics()} == expected
            kinds = Counter(type(m).__name__ for _, m in reader.messages())
            assert dict(reader.report.read) == expected
            assert reader.report.total_skipped == 0
        assert kinds["LaserScan"] == 7374 and kinds["Odometry"] == 7375


@pytest.mark.parametrize("compression", [None, "BZ2", "LZ4"])
def test_index_free_scan_of_every_chunk_compression(
    tmp_path: Path, compression: str | None
) -> None:
    path = tmp_path / "many_chunks.bag"
    w = Writer1(path)
    if compression:
        w.set_compression(getattr(Writer1.CompressionFormat, compression))
    w.chunk_threshold = 1500  # a few scans per chunk
    with w:
        c = w.add_connection("/scan", "sensor_msgs/msg/LaserScan", typestore=ROS1)
        for k in range(200):
            raw = ROS1.serialize_ros1(_scan(ROS1, 100 + k, [float(k), 1.0, 2.0]), c.msgtype)
            w.write(c, (100 + k) * 10**9, raw)
    data = bytearray(path.read_bytes())
    at = data.index(b"index_pos=") + len(b"index_pos=")
    data[at : at + 8] = bytes(8)
    whole = tmp_path / "whole.bag"
    whole.write_bytes(bytes(data))
    cut = tmp_path / "cut.bag"
    cut.write_bytes(bytes(data[: len(data) * 7 // 10]))
    with RosbagReader(whole) as r:
        ranges0 = [m.ranges[0] for _, m in r.messages()]
        assert r.recovered and r.report.total_skipped == 0
    assert ranges0 == [float(k) for k in range(200)]
    with RosbagReader(cut) as r:
        got = [m.ranges[0] for _, m in r.messages()]
        assert r.report.skipped == Counter({"unreadable log data": 1})
    assert 100 < len(got) < 200 and got == ranges0[: len(got)]


def test_truncated_mcap_and_garbage_files(data_dir: Path, tmp_path: Path) -> None:
    src = need(data_dir / "trajectories/nav2_turtlebot.mcap")
    cut = tmp_path / "cut.mcap"
    cut.write_bytes(src.read_bytes()[:300_000])
    garbage = tmp_path / "garbage.bag"
    garbage.write_bytes(np.random.default_rng(1).bytes(5000))
    empty = tmp_path / "empty.mcap"
    empty.write_bytes(b"")
    fake = tmp_path / "ros1.mcap"
    fake.write_bytes(b"#ROSBAG V2.0\n" + b"\0" * 100)
    for p in (cut, garbage, empty, fake):
        try:
            with RosbagReader(p) as r:
                list(r.messages())
                assert r.report.total_skipped > 0 or r.report.problems
        except InputError as e:
            assert str(p) in str(e)
    with pytest.raises(InputError, match="no such file"):
        RosbagReader(tmp_path / "missing.bag")
    with pytest.raises(ConfigError):
        RosbagReader(src, echo="loudest")


# --- synthetic logs ------------------------------------------------------------------------


def _hdr(store, sec: int, nsec: int, frame: str):  # type: ignore[no-untyped-def]
    t = store.types["builtin_interfaces/msg/Time"](sec=sec, nanosec=nsec)
    if store is ROS1:
        return store.types["std_msgs/msg/Header"](seq=0, stamp=t, frame_id=frame)
    return store.types["std_msgs/msg/Header"](stamp=t, frame_id=frame)


def _v3(store, x: float, y: float, z: float):  # type: ignore[no-untyped-def]
    return store.types["geometry_msgs/msg/Vector3"](x=x, y=y, z=z)


def _q(store, x: float, y: float, z: float, w: float):  # type: ignore[no-untyped-def]
    return store.types["geometry_msgs/msg/Quaternion"](x=x, y=y, z=z, w=w)


def _pose(store, p, q):  # type: ignore[no-untyped-def]
    pt = store.types["geometry_msgs/msg/Point"](x=p[0], y=p[1], z=p[2])
    return store.types["geometry_msgs/msg/Pose"](position=pt, orientation=_q(store, *q))


def _scan(store, sec: int, ranges: list[float]):  # type: ignore[no-untyped-def]
    return store.types["sensor_msgs/msg/LaserScan"](
        header=_hdr(store, sec, 0, "/laser"),
        angle_min=-1.0,
        angle_max=1.0,
        angle_increment=2.0 / max(len(ranges) - 1, 1),
        time_increment=0.0,
        scan_time=0.1,
        range_min=0.1,
        range_max=30.0,
        ranges=np.array(ranges, dtype=np.float32),
        intensities=np.array([], dtype=np.float32),
    )


def _multi_echo(store, echoes: list[list[float]], inten: list[list[float]] | None):  # type: ignore[no-untyped-def]
    echo = store.types["sensor_msgs/msg/LaserEcho"]
    return store.types["sensor_msgs/msg/MultiEchoLaserScan"](
        header=_hdr(store, 5, 0, "laser"),
        angle_min=0.0,
        angle_max=1.0,
        angle_increment=0.5,
        time_increment=0.0,
        scan_time=0.0,
        range_min=0.0,
        range_max=100.0,
        ranges=[echo(echoes=np.array(e, dtype=np.float32)) for e in echoes],
        intensities=[echo(echoes=np.array(e, dtype=np.float32)) for e in (inten or [])],
    )


def _imu(store, sec: int, with_orientation: bool):  # type: ignore[no-untyped-def]
    cov = np.zeros(9)
    if not with_orientation:
        cov[0] = -1.0
    return store.types["sensor_msgs/msg/Imu"](
        header=_hdr(store, sec, 0, "imu"),
        orientation=_q(store, 0, 0, 0, 1) if with_orientation else _q(store, 0, 0, 0, 0),
        orientation_covariance=cov,
        angular_velocity=_v3(store, 0.1, 0.2, 0.3),
        angular_velocity_covariance=np.zeros(9),
        linear_acceleration=_v3(store, 0, 0, 9.81),
        linear_acceleration_covariance=np.zeros(9),
    )


def _tf(store, sec: int, pairs: list[tuple[str, str]]):  # type: ignore[no-untyped-def]
    ts_t = store.types["geometry_msgs/msg/TransformStamped"]
    tr = store.types["geometry_msgs/msg/Transform"]
    return store.types["tf2_msgs/msg/TFMessage"](
        transforms=[
            ts_t(
                header=_hdr(store, sec, 0, parent),
                child_frame_id=child,
                transform=tr(translation=_v3(store, i, 0, 0), rotation=_q(store, 0, 0, 0, 1)),
            )
            for i, (parent, child) in enumerate(pairs)
        ]
    )


def _synthetic_ros2_messages(store):  # type: ignore[no-untyped-def]
    """(topic, type, log time s, message) of every supported type, plus an unsupported one."""
    ty = store.types
    return [
        ("/scan", "sensor_msgs/msg/LaserScan", 1, _scan(store, 1, [1.0, 2.0, float("nan")])),
        ("/imu", "sensor_msgs/msg/Imu", 2, _imu(store, 2, with_orientation=False)),
        ("/imu", "sensor_msgs/msg/Imu", 3, _imu(store, 3, with_orientation=True)),
        ("/tf", "tf2_msgs/msg/TFMessage", 4, _tf(store, 4, [("/odom", "/base_link"), ("a", "b")])),
        ("/tf_static", "tf2_msgs/msg/TFMessage", 4, _tf(store, 0, [("base_link", "laser")])),
        (
            "/cmd",
            "geometry_msgs/msg/TwistStamped",
            5,
            ty["geometry_msgs/msg/TwistStamped"](
                header=_hdr(store, 5, 0, "base_link"),
                twist=ty["geometry_msgs/msg/Twist"](
                    linear=_v3(store, 1, 0, 0), angular=_v3(store, 0, 0, 0.5)
                ),
            ),
        ),
        (
            "/wheels",
            "geometry_msgs/msg/Vector3Stamped",
            6,
            ty["geometry_msgs/msg/Vector3Stamped"](
                header=_hdr(store, 6, 0, "base_link"), vector=_v3(store, 2.5, -0.2, 0)
            ),
        ),
        (
            "/pose",
            "geometry_msgs/msg/PoseStamped",
            7,
            ty["geometry_msgs/msg/PoseStamped"](
                header=_hdr(store, 7, 0, "map"), pose=_pose(store, (1, 2, 3), (0, 0, 0, 1))
            ),
        ),
        (
            "/fix",
            "sensor_msgs/msg/NavSatFix",
            8,
            ty["sensor_msgs/msg/NavSatFix"](
                header=_hdr(store, 8, 0, "gps"),
                status=ty["sensor_msgs/msg/NavSatStatus"](status=0, service=1),
                latitude=48.1,
                longitude=11.5,
                altitude=500.0,
                position_covariance=np.eye(3).ravel() * 4.0,
                position_covariance_type=2,
            ),
        ),
        ("/echo", "sensor_msgs/msg/MultiEchoLaserScan", 9, _multi_echo(store, [[1, 2], []], None)),
        ("/chatter", "std_msgs/msg/String", 9, ty["std_msgs/msg/String"](data="hello")),
    ]


def _write_ros2(path: Path, storage: StoragePlugin, corrupt_scan: bool = True) -> Path:
    msgs = _synthetic_ros2_messages(ROS2)
    with Writer2(path, version=9, storage_plugin=storage) as w:
        conns = {}
        for topic, typ, t, msg in msgs:
            if topic not in conns:
                conns[topic] = w.add_connection(topic, typ, typestore=ROS2)
            w.write(conns[topic], int(t * 1e9), ROS2.serialize_cdr(msg, typ))
        if corrupt_scan:
            w.write(conns["/scan"], int(9.5e9), b"\x00\x01\x00\x00garbage")
    return path


def _check_synthetic(reader: RosbagReader, corrupt: bool) -> None:
    kinds = {t.name: t.kind for t in reader.topics()}
    assert kinds["/chatter"] == "" and kinds["/scan"] == "LaserScan"
    assert kinds["/echo"] == "LaserScan" and kinds["/wheels"] == "WheelState"
    got = list(reader.messages())
    topics = [t for t, _ in got]
    assert "/chatter" not in topics
    by = {t: [m for tt, m in got if tt == t] for t in set(topics)}
    scan = by["/scan"][0]
    assert isinstance(scan, LaserScan) and scan.frame_id == "laser" and scan.stamp == 1.0
    np.testing.assert_array_equal(scan.ranges[:2], [1.0, 2.0])
    assert np.isnan(scan.ranges[2]) and scan.scan_time == pytest.approx(0.1)
    imu_none, imu_q = by["/imu"]
    assert isinstance(imu_none, Imu) and imu_none.orientation is None
    assert isinstance(imu_q, Imu) and imu_q.orientation is not None
    np.testing.assert_allclose(imu_q.angular_velocity, [0.1, 0.2, 0.3])
    tfs = by["/tf"]
    assert [(t.parent, t.child, t.static) for t in tfs] == [
        ("odom", "base_link", False),
        ("a", "b", False),
    ]
    (st_,) = by["/tf_static"]
    assert isinstance(st_, TransformStamped) and st_.static and st_.stamp == 0.0
    (tw,) = by["/cmd"]
    assert isinstance(tw, Twist)
    np.testing.assert_allclose(tw.angular, [0, 0, 0.5])
    (wh,) = by["/wheels"]
    assert isinstance(wh, WheelState)
    assert wh.speed == pytest.approx(2.5) and wh.steering == pytest.approx(-0.2)
    (po,) = by["/pose"]
    assert isinstance(po, PoseStamped) and po.frame_id == "map"
    np.testing.assert_allclose(po.position, [1, 2, 3])
    (fx,) = by["/fix"]
    assert isinstance(fx, NavSatFix) and fx.covariance is not None
    np.testing.assert_allclose(fx.covariance, np.eye(3) * 4.0)
    (ec,) = by["/echo"]
    assert isinstance(ec, LaserScan)
    assert ec.ranges[0] == 1.0 and np.isnan(ec.ranges[1])
    # log order: receive times are increasing in the list we wrote
    first_index = {t: topics.index(t) for t in by}
    assert first_index["/scan"] < first_index["/imu"] < first_index["/cmd"] < first_index["/echo"]
    if corrupt:
        assert reader.report.skipped["undecodable message"] == 1
        assert reader.report.read["/scan"] == 1
        assert any("/scan #1" in p for p in reader.report.problems)
    else:
        assert reader.report.total_skipped == 0


@pytest.mark.parametrize("storage", [StoragePlugin.MCAP, StoragePlugin.SQLITE3])
def test_ros2_bag_round_trip(tmp_path: Path, storage: StoragePlugin) -> None:
    bag = _write_ros2(tmp_path / "bag", storage)
    with RosbagReader(bag) as r:
        assert r.format == "ros2"
        _check_synthetic(r, corrupt=True)
    inner = next(bag.glob("*.mcap" if storage is StoragePlugin.MCAP else "*.db3"))
    with RosbagReader(inner) as r:  # the storage file alone
        _check_synthetic(r, corrupt=True)
    with RosbagReader(bag / "metadata.yaml") as r:
        _check_synthetic(r, corrupt=True)


def test_types_missing_from_the_log_come_from_the_standard_store(tmp_path: Path) -> None:
    store = get_typestore(Stores.ROS2_HUMBLE)
    store.register(get_types_from_msg("int32 a\n", "my_msgs/msg/Thing"))
    bag = tmp_path / "bag"
    with Writer2(bag, version=9, storage_plugin=StoragePlugin.SQLITE3) as w:
        c1 = w.add_connection("/pose", "geometry_msgs/msg/PoseStamped", typestore=store)
        c2 = w.add_connection("/thing", "my_msgs/msg/Thing", typestore=store)
        msg = store.types["geometry_msgs/msg/PoseStamped"](
            header=_hdr(store, 3, 0, "map"), pose=_pose(store, (1, 0, 0), (0, 0, 0, 1))
        )
        w.write(c1, 1, store.serialize_cdr(msg, "geometry_msgs/msg/PoseStamped"))
        thing = store.types["my_msgs/msg/Thing"](a=1)
        w.write(c2, 2, store.serialize_cdr(thing, "my_msgs/msg/Thing"))
    # Drop the stored definitions, as ROS 2 before Iron never wrote them.
    with sqlite3.connect(next(bag.glob("*.db3"))) as con:
        con.execute("DELETE FROM message_definitions")
    with RosbagReader(bag) as r:
        kinds = {t.name: t.kind for t in r.topics()}
        assert kinds == {"/pose": "PoseStamped", "/thing": ""}
        got = list(r.messages())
    assert len(got) == 1 and isinstance(got[0][1], PoseStamped) and got[0][1].stamp == 3.0


def test_ros1_bag_round_trip(tmp_path: Path) -> None:
    path = tmp_path / "x.bag"
    with Writer1(path) as w:
        cs = w.add_connection("/scan", "sensor_msgs/msg/LaserScan", typestore=ROS1)
        ct = w.add_connection("/tf", "tf2_msgs/msg/TFMessage", typestore=ROS1)
        ci = w.add_connection("/imu", "sensor_msgs/msg/Imu", typestore=ROS1)
        for k in range(5):
            t = 10 + k
            scan = _scan(ROS1, t, [1.0 + k, 2.0, 3.0])
            w.write(cs, t * 10**9, ROS1.serialize_ros1(scan, "sensor_msgs/msg/LaserScan"))
            tf = _tf(ROS1, t, [("/odom", "/base_link")])
            w.write(ct, t * 10**9 + 1, ROS1.serialize_ros1(tf, "tf2_msgs/msg/TFMessage"))
        w.write(ci, 20 * 10**9, ROS1.serialize_ros1(_imu(ROS1, 20, False), "sensor_msgs/msg/Imu"))
        w.write(ci, 21 * 10**9, b"\x01\x02")  # truncated record
    with RosbagReader(path) as r:
        assert r.format == "ros1"
        got = list(r.messages())
        assert r.report.read == Counter({"/scan": 5, "/tf": 5, "/imu": 1})
        assert r.report.skipped["undecodable message"] == 1
    scans = [m for t, m in got if t == "/scan"]
    assert [s.ranges[0] for s in scans] == [1.0, 2.0, 3.0, 4.0, 5.0]
    assert all(s.frame_id == "laser" for s in scans)
    tfs = [m for t, m in got if t == "/tf"]
    assert all((x.parent, x.child) == ("odom", "base_link") for x in tfs)
    assert [t for t, _ in got][:4] == ["/scan", "/tf", "/scan", "/tf"]  # log order


# --- multi-echo ----------------------------------------------------------------------------


@pytest.mark.parametrize(
    ("mode", "expected"),
    [(EchoMode.FIRST, [1.0, 5.0]), (EchoMode.LAST, [3.0, 5.0]), (EchoMode.STRONGEST, [2.0, 5.0])],
)
def test_multi_echo_selection(mode: EchoMode, expected: list[float]) -> None:
    msg = _multi_echo(ROS2, [[1.0, 2.0, 3.0], [5.0], []], [[10.0, 90.0, 20.0], [7.0], []])
    raw = ROS2.serialize_cdr(msg, "sensor_msgs/msg/MultiEchoLaserScan")
    back = ROS2.deserialize_cdr(raw, "sensor_msgs/msg/MultiEchoLaserScan")
    (scan,) = convert_multi_echo_scan(back, mode)
    assert isinstance(scan, LaserScan)
    np.testing.assert_array_equal(scan.ranges[:2], expected)
    assert np.isnan(scan.ranges[2])  # a beam without echoes
    assert scan.intensities is not None and len(scan.intensities) == 3
    if mode is EchoMode.STRONGEST:
        assert scan.intensities[0] == 90.0


def test_multi_echo_mode_is_a_reader_option(tmp_path: Path) -> None:
    bag = tmp_path / "echo"
    msg = _multi_echo(ROS2, [[1.0, 4.0]], [[1.0, 9.0]])
    with Writer2(bag, version=9, storage_plugin=StoragePlugin.MCAP) as w:
        c = w.add_connection("/echo", "sensor_msgs/msg/MultiEchoLaserScan", typestore=ROS2)
        w.write(c, 1, ROS2.serialize_cdr(msg, "sensor_msgs/msg/MultiEchoLaserScan"))
    for mode, want in (("first", 1.0), ("last", 4.0), ("strongest", 4.0)):
        with RosbagReader(bag, echo=mode) as r:
            ((_, scan),) = list(r.messages())
            assert isinstance(scan, LaserScan) and scan.ranges[0] == want


# --- PointCloud2 layouts -------------------------------------------------------------------

_NP = {1: "i1", 2: "u1", 3: "i2", 4: "u2", 5: "i4", 6: "u4", 7: "f4", 8: "f8"}
STAMP_NS = 1_700_000_000_123_456_789
# time field: (name, PointField datatype, how its values relate to the offsets in seconds)
TIME_LAYOUTS = [
    ("time", 7, "rel_s"),  # Velodyne
    ("t", 6, "rel_ns"),  # Ouster
    ("offset_time", 6, "rel_ns"),  # Livox
    ("timestamp", 8, "abs_s"),  # Hesai / RoboSense
    ("timestamp", 8, "abs_ns"),  # livox_ros_driver2
]


@st.composite
def cloud_cases(draw: st.DrawFn) -> dict:
    xyz_type = draw(st.sampled_from([7, 8]))
    fields: list[tuple[str, int]] = [("x", xyz_type), ("y", xyz_type), ("z", xyz_type)]
    if draw(st.booleans()):
        fields.append(("intensity", draw(st.sampled_from([7, 2, 4]))))
    if draw(st.booleans()):
        fields.append(("ring", draw(st.sampled_from([2, 4]))))
    time_layout = draw(st.none() | st.sampled_from(TIME_LAYOUTS))
    if time_layout is not None:
        fields.append((time_layout[0], time_layout[1]))
    if draw(st.booleans()):
        fields.append(("noise", 5))  # a field surveyor does not use
    fields = draw(st.permutations(fields))
    placed = []
    off = 0
    for name, dt in fields:
        off += draw(st.integers(0, 3))  # PointCloud2 does not require alignment
        placed.append((name, off, dt))
        off += np.dtype(_NP[dt]).itemsize
    point_step = off + draw(st.integers(0, 6))
    height = draw(st.integers(1, 3))
    width = draw(st.integers(0, 9))
    row_step = width * point_step + draw(st.integers(0, 5))
    return {
        "placed": placed,
        "point_step": point_step,
        "row_step": row_step,
        "height": height,
        "width": width,
        "bigendian": draw(st.booleans()),
        "time": time_layout,
        "seed": draw(st.integers(0, 2**31)),
        "nan_share": draw(st.sampled_from([0.0, 0.3])),
    }


def _build_cloud(case: dict) -> tuple[np.ndarray, dict[str, np.ndarray], np.ndarray]:
    """Bytes of the cloud, the per-field values written (as (h, w) arrays) and the kept mask."""
    rng = np.random.default_rng(case["seed"])
    h, w = case["height"], case["width"]
    buf = np.zeros(h * case["row_step"] if h * w else 0, dtype=np.uint8)
    order = ">" if case["bigendian"] else "<"
    values: dict[str, np.ndarray] = {}
    offsets_s = rng.uniform(0.0, 0.1, size=(h, w))
    for name, _off, dt in case["placed"]:
        np_t = np.dtype(order + _NP[dt])
        if name in "xyz":
            v = rng.uniform(-50, 50, size=(h, w))
        elif name == "intensity":
            v = rng.integers(0, 255, size=(h, w))
        elif name == "ring":
            v = rng.integers(0, 128, size=(h, w))
        elif name == "noise":
            v = rng.integers(-1000, 1000, size=(h, w))
        else:
            kind = case["time"][2]
            v = {
                "rel_s": offsets_s,
                "rel_ns": np.round(offsets_s * 1e9),
                "abs_s": STAMP_NS * 1e-9 + offsets_s,
                "abs_ns": STAMP_NS + np.round(offsets_s * 1e9),
            }[kind]
        values[name] = v.astype(np_t)
    keep = rng.uniform(size=(h, w)) >= case["nan_share"]
    for name in "xyz":
        values[name] = values[name].copy()
    bad = np.flatnonzero(~keep.ravel())
    for k, i in enumerate(bad):
        values["xyz"[k % 3]].reshape(-1)[i] = np.nan if k % 2 else np.inf
    if h * w:
        for name, off, dt in case["placed"]:
            view = np.ndarray(
                shape=(h, w),
                dtype=np.dtype(order + _NP[dt]),
                buffer=buf,
                offset=off,
                strides=(case["row_step"], case["point_step"]),
            )
            view[...] = values[name]
    return buf, values, keep.ravel()


def _layout(case: dict) -> CloudLayout:
    return CloudLayout(
        fields=tuple(PointField(n, o, d, 1) for n, o, d in case["placed"]),
        height=case["height"],
        width=case["width"],
        point_step=case["point_step"],
        row_step=case["row_step"],
        is_bigendian=case["bigendian"],
    )


def _check_cloud(points, intensity, ring, times, case, values, keep) -> None:  # type: ignore[no-untyped-def]
    n_keep = int(keep.sum())
    assert points.shape == (n_keep, 3) and points.dtype == np.float32
    want = np.stack([values[c].reshape(-1)[keep] for c in "xyz"], axis=1).astype(np.float32)
    np.testing.assert_array_equal(points, want)
    if "intensity" in values:
        np.testing.assert_array_equal(intensity, values["intensity"].reshape(-1)[keep])
        assert intensity.dtype == np.float32
    else:
        assert intensity is None
    if "ring" in values:
        np.testing.assert_array_equal(ring, values["ring"].reshape(-1)[keep])
        assert ring.dtype == np.uint16
    else:
        assert ring is None
    if case["time"] is None:
        assert times is None
        return
    name, _, kind = case["time"]
    raw = values[name].reshape(-1)[keep]
    expect = {
        "rel_s": lambda: raw.astype(np.float64),
        "rel_ns": lambda: raw.astype(np.float64) * 1e-9,
        "abs_s": lambda: raw.astype(np.float64) - STAMP_NS * 1e-9,
        "abs_ns": lambda: (raw.astype(np.float64) - STAMP_NS) * 1e-9,
    }[kind]()
    assert times is not None and times.shape == (n_keep,)
    np.testing.assert_allclose(times, expect, atol=2e-6)
    assert np.all((times > -1e-5) & (times < 0.1 + 1e-5))


@settings(max_examples=150, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(cloud_cases())
def test_pointcloud2_any_layout(case: dict) -> None:
    buf, values, keep = _build_cloud(case)
    d = decode_pointcloud2(buf, _layout(case), STAMP_NS)
    _check_cloud(d.points, d.intensity, d.ring, d.times, case, values, keep)
    # and through rosbags' own message type and CDR encoding
    ty = ROS2.types
    msg = ty["sensor_msgs/msg/PointCloud2"](
        header=_hdr(ROS2, STAMP_NS // 10**9, STAMP_NS % 10**9, "/velodyne"),
        height=case["height"],
        width=case["width"],
        fields=[
            ty["sensor_msgs/msg/PointField"](name=n, offset=o, datatype=dt, count=1)
            for n, o, dt in case["placed"]
        ],
        is_bigendian=case["bigendian"],
        point_step=case["point_step"],
        row_step=case["row_step"],
        data=buf,
        is_dense=False,
    )
    raw = ROS2.serialize_cdr(msg, "sensor_msgs/msg/PointCloud2")
    (pc,) = convert_pointcloud2(ROS2.deserialize_cdr(raw, "sensor_msgs/msg/PointCloud2"))
    assert isinstance(pc, PointCloud) and pc.frame_id == "velodyne"
    assert pc.stamp == pytest.approx(STAMP_NS * 1e-9, abs=1e-6)
    _check_cloud(pc.points, pc.intensity, pc.ring, pc.times, case, values, keep)


def test_pointcloud2_bad_layouts_are_skipped_not_raised(tmp_path: Path) -> None:
    ty = ROS2.types
    pf = ty["sensor_msgs/msg/PointField"]

    def cloud(fields, point_step: int, n_bytes: int):  # type: ignore[no-untyped-def]
        return ty["sensor_msgs/msg/PointCloud2"](
            header=_hdr(ROS2, 1, 0, "lidar"),
            height=1,
            width=4,
            fields=fields,
            is_bigendian=False,
            point_step=point_step,
            row_step=4 * point_step,
            data=np.zeros(n_bytes, dtype=np.uint8),
            is_dense=True,
        )

    xyz = [pf(name=c, offset=4 * i, datatype=7, count=1) for i, c in enumerate("xyz")]
    good = cloud(xyz, 12, 48)
    no_z = cloud(xyz[:2], 12, 48)
    short = cloud(xyz, 12, 40)  # data shorter than width * point_step
    overlong = cloud(xyz, 8, 48)  # z ends beyond point_step
    bag = tmp_path / "clouds"
    with Writer2(bag, version=9, storage_plugin=StoragePlugin.MCAP) as w:
        c = w.add_connection("/points", "sensor_msgs/msg/PointCloud2", typestore=ROS2)
        for k, m in enumerate([good, no_z, short, overlong, good]):
            w.write(c, k, ROS2.serialize_cdr(m, "sensor_msgs/msg/PointCloud2"))
    with RosbagReader(bag) as r:
        got = [m for _, m in r.messages()]
        assert len(got) == 2 and all(isinstance(m, PointCloud) for m in got)
        assert got[0].points.shape == (4, 3)
        assert r.report.skipped["unconvertible message"] == 3
        assert len(r.report.problems) == 3


def test_organized_cloud_drops_nan_points() -> None:
    h, w = 2, 3
    pts = np.arange(h * w * 3, dtype=np.float32).reshape(h, w, 3)
    pts[0, 1] = np.nan
    pts[1, 2, 2] = np.nan
    buf = np.zeros(h * w * 16, dtype=np.uint8)
    view = np.ndarray((h, w, 3), dtype="<f4", buffer=buf, strides=(w * 16, 16, 4))
    view[...] = pts
    lay = CloudLayout(
        fields=tuple(PointField(c, 4 * i, 7) for i, c in enumerate("xyz")),
        height=h,
        width=w,
        point_step=16,
        row_step=w * 16,
    )
    d = decode_pointcloud2(buf, lay)
    assert d.points.shape == (4, 3)
    np.testing.assert_array_equal(d.points, pts.reshape(-1, 3)[[0, 2, 3, 4]])
    assert d.intensity is None and d.ring is None and d.times is None


def test_point_time_conventions() -> None:
    stamp_ns = 1_600_000_000_000_000_000
    rel = np.array([0.0, 0.05, 0.1])
    cases = [
        (rel.astype(np.float32), rel),  # float s relative (Velodyne)
        ((rel * 1e9).astype(np.uint32), rel),  # int ns relative (Ouster, Livox)
        (stamp_ns * 1e-9 + rel, rel),  # float s absolute (Hesai)
        ((stamp_ns + rel * 1e9).astype(np.uint64), rel),  # int ns absolute
        (stamp_ns + rel * 1e9, rel),  # float ns absolute (livox_ros_driver2)
        (rel * 1e9 + 50.0, rel + 50e-9),  # float ns relative
    ]
    for raw, want in cases:
        got = point_time_offsets(np.asarray(raw), stamp_ns)
        assert got is not None and got.dtype == np.float64
        np.testing.assert_allclose(got, want, atol=1e-6)
    # a clock starting near 0: absolute 0.5..0.6 s at stamp 0.5 s, and relative 0..0.1 s
    np.testing.assert_allclose(point_time_offsets(0.5 + rel, 500_000_000), rel, atol=1e-12)
    np.testing.assert_allclose(point_time_offsets(rel, 500_000_000), rel, atol=1e-12)
    # times on another clock (an hour away) cannot be offsets: say so instead of guessing
    assert point_time_offsets(stamp_ns * 1e-9 + 3600 + rel, stamp_ns) is None
    assert point_time_offsets(np.array([np.nan, 0.1]), stamp_ns) is None


def test_round_trip_with_surveyors_own_mcap_writer(tmp_path: Path) -> None:
    from surveyor.io.ros2_mcap_writer import Ros2McapWriter

    rng = np.random.default_rng(7)
    pts = rng.uniform(-5, 5, size=(50, 3)).astype(np.float32)
    written = [
        (
            "/scan",
            LaserScan(
                1.0, "laser", -1.5, 0.01, rng.uniform(0, 9, 300).astype(np.float32), 0.1, 30.0
            ),
        ),
        (
            "/odom",
            Odometry(1.1, "odom", "base_link", np.array([1.0, 2, 0]), np.array([0, 0, 0.6, 0.8])),
        ),
        ("/imu", Imu(1.2, "imu", np.array([0.1, 0, 0]), np.array([0, 0, 9.8]))),
        ("/fix", NavSatFix(1.3, "gps", 48.0, 11.0, 500.0, 0, np.eye(3))),
        ("/cmd", Twist(1.4, "base_link", np.array([1.0, 0, 0]), np.array([0, 0, 0.2]))),
        ("/pose", PoseStamped(1.5, "map", np.array([3.0, 4, 0]), np.array([0, 0, 0, 1.0]))),
        ("/wheels", WheelState(1.6, "base_link", speed=2.0, steering=0.1)),
        ("/wheels_half", WheelState(1.65, "base_link", speed=1.0)),
        ("/ticks", WheelState(1.7, "base_link", left_ticks=1234, right_ticks=-56)),
        (
            "/points",
            PointCloud(
                1.8,
                "lidar",
                pts,
                intensity=np.arange(50, dtype=np.float32),
                ring=(np.arange(50) % 16).astype(np.uint16),
                times=np.linspace(0, 0.1, 50),
            ),
        ),
        (
            "/tf",
            TransformStamped(
                1.9, "odom", "base_link", np.array([1.0, 0, 0]), np.array([0, 0, 0, 1.0])
            ),
        ),
    ]
    path = tmp_path / "own.mcap"
    with Ros2McapWriter(path) as w:
        for topic, msg in written:
            w.write(topic, msg)
    with RosbagReader(path) as r:
        got = dict(r.messages())
        assert r.report.total_skipped == 0, r.report.problems
    assert set(got) == {t for t, _ in written}
    for topic, want in written:
        have = got[topic]
        assert type(have) is type(want), topic
        for f in want.__slots__:
            a, b = getattr(want, f), getattr(have, f)
            if isinstance(a, np.ndarray) or isinstance(b, np.ndarray):
                np.testing.assert_allclose(b, a, rtol=1e-6, atol=1e-6, err_msg=f"{topic}.{f}")
            elif isinstance(a, float):
                assert b == pytest.approx(a, abs=1e-6), f"{topic}.{f}"
            else:
                assert b == a, f"{topic}.{f}"


def test_joint_states_other_than_wheel_counts_are_skipped(tmp_path: Path) -> None:
    js = ROS2.types["sensor_msgs/msg/JointState"]
    empty = np.zeros(0)
    msgs = [
        js(header=_hdr(ROS2, 1, 0, ""), name=["left_wheel", "right_wheel"],
           position=np.array([10.0, 12.0]), velocity=empty, effort=empty),
        js(header=_hdr(ROS2, 2, 0, ""), name=["wheel_left_joint", "wheel_right_joint"],
           position=np.array([0.5, 0.6]), velocity=empty, effort=empty),
    ]  # fmt: skip
    bag = tmp_path / "joints"
    with Writer2(bag, version=9, storage_plugin=StoragePlugin.MCAP) as w:
        c = w.add_connection("/joint_states", "sensor_msgs/msg/JointState", typestore=ROS2)
        for k, m in enumerate(msgs):
            w.write(c, k, ROS2.serialize_cdr(m, "sensor_msgs/msg/JointState"))
    with RosbagReader(bag) as r:
        got = [m for _, m in r.messages()]
        assert r.report.skipped == Counter({"unconvertible message": 1})
    assert len(got) == 1 and isinstance(got[0], WheelState)
    assert (got[0].left_ticks, got[0].right_ticks) == (10, 12)
