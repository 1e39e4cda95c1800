"""Core messages → ROS 2 MCAP: every type read back by rosbags' AnyReader with its values."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest
from mcap.reader import make_reader
from rosbags.highlevel import AnyReader

from surveyor.core import se3
from surveyor.core.messages import (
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
from surveyor.io.ros2_mcap_writer import Ros2McapWriter, stamp_ns, stamp_parts
from surveyor.sim.config import SimConfig
from surveyor.sim.simulate import simulate
from surveyor.sim.worlds import get_world

T0 = 1_700_000_123.25


def _read(path: Path) -> dict[str, list[tuple[int, object, str]]]:
    out: dict[str, list] = {}
    with AnyReader([path]) as r:
        for con, log_ns, raw in r.messages():
            out.setdefault(con.topic, []).append(
                (log_ns, r.deserialize(raw, con.msgtype), con.msgtype)
            )
    return out


def _hdr_ns(msg: object) -> int:
    st = msg.header.stamp  # type: ignore[attr-defined]
    return st.sec * 1_000_000_000 + st.nanosec


def test_stamp_conversion_carries_rounded_seconds() -> None:
    assert stamp_parts(12.5) == (12, 500_000_000)
    assert stamp_parts(2.9999999999) == (3, 0)
    assert stamp_ns(1.0) == 1_000_000_000


def test_every_type_round_trips(tmp_path: Path) -> None:
    path = tmp_path / "all.mcap"
    ranges = np.array([1.0, np.nan, np.inf, 2.5], dtype=np.float32)
    q = se3.yaw_to_quat(0.3)
    cov = np.diag([0.25, 0.25, 1.0])
    msgs = [
        ("/scan", LaserScan(T0, "laser", -1.0, 0.5, ranges, 0.1, 30.0, scan_time=0.1), T0 + 0.1),
        (
            "/odom",
            Odometry(
                T0,
                "odom",
                "base_link",
                np.array([1.0, 2.0, 0.0]),
                q,
                np.array([0.5, 0, 0]),
                np.array([0, 0, 0.1]),
            ),
            None,
        ),
        ("/imu", Imu(T0, "imu", np.array([0.0, 0.0, 0.2]), np.array([0.1, 0.0, 9.8])), None),
        ("/imu_q", Imu(T0, "imu", np.zeros(3), np.zeros(3), q), None),
        ("/fix", NavSatFix(T0, "gps", 48.1, 11.5, 520.0, 0, cov), None),
        (
            "/tf",
            [
                TransformStamped(T0, "odom", "base_link", np.array([1.0, 2.0, 0.0]), q),
                TransformStamped(T0, "map", "odom", np.zeros(3), np.array([0, 0, 0, 1.0])),
            ],
            None,
        ),
        (
            "/tf_static",
            TransformStamped(
                T0, "base_link", "laser", np.array([0.2, 0, 0]), np.array([0, 0, 0, 1.0]), True
            ),
            None,
        ),
        ("/cmd", Twist(T0, "base_link", np.array([0.4, 0, 0]), np.array([0, 0, -0.2])), None),
        ("/pose", PoseStamped(T0, "map", np.array([3.0, 4.0, 0.0]), q), None),
        ("/ticks", WheelState(T0, "base_link", left_ticks=-12, right_ticks=4096), None),
        ("/wheels", WheelState(T0, "base_link", speed=1.5, steering=-0.1), None),
        (
            "/cloud",
            PointCloud(
                T0,
                "velodyne",
                np.arange(12, dtype=np.float32).reshape(4, 3),
                intensity=np.array([1, 2, 3, 4], dtype=np.float32),
                ring=np.array([0, 1, 2, 3], dtype=np.uint16),
                times=np.array([0.0, 0.01, 0.02, 0.03]),
            ),
            None,
        ),
    ]
    with Ros2McapWriter(path) as w:
        for topic, m, log_time in msgs:
            w.write(topic, m, log_time)
        assert w.counts["/scan"] == 1
    got = _read(path)
    assert set(got) == {t for t, _, _ in msgs}
    types = {t: v[0][2] for t, v in got.items()}
    assert types == {
        "/scan": "sensor_msgs/msg/LaserScan",
        "/odom": "nav_msgs/msg/Odometry",
        "/imu": "sensor_msgs/msg/Imu",
        "/imu_q": "sensor_msgs/msg/Imu",
        "/fix": "sensor_msgs/msg/NavSatFix",
        "/tf": "tf2_msgs/msg/TFMessage",
        "/tf_static": "tf2_msgs/msg/TFMessage",
        "/cmd": "geometry_msgs/msg/TwistStamped",
        "/pose": "geometry_msgs/msg/PoseStamped",
        "/ticks": "sensor_msgs/msg/JointState",
        "/wheels": "geometry_msgs/msg/Vector3Stamped",
        "/cloud": "sensor_msgs/msg/PointCloud2",
    }
    log_ns, scan, _ = got["/scan"][0]
    assert _hdr_ns(scan) == stamp_ns(T0) and log_ns == stamp_ns(T0 + 0.1)
    assert scan.header.frame_id == "laser" and scan.angle_max == pytest.approx(0.5)
    np.testing.assert_array_equal(scan.ranges, ranges)
    assert scan.range_max == 30.0 and scan.scan_time == pytest.approx(0.1)
    odom = got["/odom"][0][1]
    assert odom.child_frame_id == "base_link" and odom.pose.pose.position.y == 2.0
    assert odom.pose.pose.orientation.z == pytest.approx(q[2])
    assert odom.twist.twist.angular.z == pytest.approx(0.1)
    assert got["/odom"][0][0] == stamp_ns(T0)  # log time defaults to the stamp
    imu = got["/imu"][0][1]
    assert imu.orientation_covariance[0] == -1.0 and imu.linear_acceleration.z == pytest.approx(9.8)
    assert got["/imu_q"][0][1].orientation_covariance[0] == 0.0
    fix = got["/fix"][0][1]
    assert (fix.latitude, fix.longitude, fix.altitude) == (48.1, 11.5, 520.0)
    assert fix.position_covariance_type == 2 and fix.position_covariance[8] == 1.0
    tf = got["/tf"][0][1]
    assert [(t.header.frame_id, t.child_frame_id) for t in tf.transforms] == [
        ("odom", "base_link"),
        ("map", "odom"),
    ]
    assert got["/tf_static"][0][1].transforms[0].transform.translation.x == pytest.approx(0.2)
    assert got["/cmd"][0][1].twist.angular.z == pytest.approx(-0.2)
    assert got["/pose"][0][1].pose.position.x == 3.0
    ticks = got["/ticks"][0][1]
    assert ticks.name == ["left_wheel", "right_wheel"]
    np.testing.assert_array_equal(ticks.position, [-12.0, 4096.0])
    vec = got["/wheels"][0][1].vector
    assert (vec.x, vec.y) == (1.5, pytest.approx(-0.1))
    cloud = got["/cloud"][0][1]
    names = [f.name for f in cloud.fields]
    assert names == ["x", "y", "z", "intensity", "ring", "time"] and cloud.width == 4
    dt = np.dtype(
        {
            "names": names,
            "formats": ["<f4"] * 4 + ["<u2", "<f4"],
            "offsets": [f.offset for f in cloud.fields],
            "itemsize": cloud.point_step,
        }
    )
    rec = np.frombuffer(cloud.data.tobytes(), dtype=dt)
    np.testing.assert_array_equal(rec["z"], [2, 5, 8, 11])
    np.testing.assert_array_equal(rec["ring"], [0, 1, 2, 3])
    np.testing.assert_allclose(rec["time"], [0, 0.01, 0.02, 0.03], rtol=1e-6)


def test_schemas_are_ros2msg_with_cdr_messages(tmp_path: Path) -> None:
    path = tmp_path / "s.mcap"
    with Ros2McapWriter(path) as w:
        w.write("/pose", PoseStamped(T0, "map", np.zeros(3), np.array([0, 0, 0, 1.0])))
    with path.open("rb") as f:
        summary = make_reader(f).get_summary()
    assert summary is not None
    (schema,) = summary.schemas.values()
    (channel,) = summary.channels.values()
    assert schema.encoding == "ros2msg" and schema.name == "geometry_msgs/msg/PoseStamped"
    assert b"geometry_msgs/Pose pose" in schema.data and b"MSG: std_msgs/Header" in schema.data
    assert channel.message_encoding == "cdr"


def test_one_topic_one_type(tmp_path: Path) -> None:
    with Ros2McapWriter(tmp_path / "x.mcap") as w:
        w.write("/a", WheelState(T0, speed=1.0))
        with pytest.raises(ValueError, match="carries"):
            w.write("/a", WheelState(T0, left_ticks=1, right_ticks=2))
        with pytest.raises(ValueError, match="no ROS 2 type"):
            w.write("/b", "not a message")  # type: ignore[arg-type]
    # what was written before the bad calls is still there
    assert len(_read(tmp_path / "x.mcap")["/a"]) == 1


def test_simulated_log_is_readable_with_expected_counts(tmp_path: Path) -> None:
    path = tmp_path / "sim.mcap"
    cfg = SimConfig.model_validate(
        {"duration": 6.0, "gps": {"enabled": True}, "clock": {"offsets": {"lidar": 0.025}}}
    )
    with Ros2McapWriter(path) as w:
        res = simulate(get_world("office"), cfg, seed=0, sink=w)
    got = _read(path)
    assert {t: len(v) for t, v in got.items()} == res.counts
    assert res.counts == {
        "/tf_static": 1,
        "/odom": 301,
        "/tf": 301,
        "/wheel_ticks": 301,
        "/imu": 601,
        "/gps/fix": 31,
        "/scan": 61,
    }
    for log_ns, scan, _ in got["/scan"]:
        assert abs(_hdr_ns(scan) - log_ns - 25_000_000) < 1_000  # the sensor clock runs early
    for log_ns, odom, _ in got["/odom"]:
        assert abs(_hdr_ns(odom) - log_ns) < 1_000
    logs = [log for v in got.values() for log, _, _ in v]
    assert min(logs) == stamp_ns(cfg.clock.start_time)
    assert math.isclose(max(logs) * 1e-9 - cfg.clock.start_time, 6.0, abs_tol=1e-6)
