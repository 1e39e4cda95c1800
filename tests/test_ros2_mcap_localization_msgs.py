"""Localization outputs → ROS 2 MCAP: map, particle cloud and pose estimate read back intact."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest
from mcap.reader import make_reader
from rosbags.highlevel import AnyReader

from surveyor.core import se3
from surveyor.core.messages import (
    LaserScan,
    OccupancyGridMessage,
    PoseArray,
    PoseStamped,
    PoseWithCovarianceStamped,
    TransformStamped,
)
from surveyor.io.log_reader import open_log
from surveyor.io.ros2_mcap_writer import (
    POSE2D_COVARIANCE_INDICES,
    Ros2McapWriter,
    occupancy_grid_message,
    to_ros2,
)

T0 = 1_700_000_050.5
XYT = POSE2D_COVARIANCE_INDICES


def _read(path: Path) -> dict[str, list[tuple[int, object, str]]]:
    out: dict[str, list] = {}
    with AnyReader([path]) as r:
        for con, log_ns, raw in r.messages():
            out.setdefault(con.topic, []).append(
                (log_ns, r.deserialize(raw, con.msgtype), con.msgtype)
            )
    return out


def _yaw(q: object) -> float:
    return float(se3.quat_to_yaw([q.x, q.y, q.z, q.w]))  # type: ignore[attr-defined]


def _grid() -> OccupancyGridMessage:
    # 2 rows × 3 columns; row 0 is min y. Unknown as NaN and as a negative value.
    probs = np.array([[0.0, 0.5, np.nan], [1.0, 0.254, -1.0]])
    return occupancy_grid_message(probs, 0.05, (-1.5, 2.25, 0.3), T0)


def test_probabilities_become_ros_percent_and_unknown() -> None:
    m = _grid()
    assert (m.width, m.height, m.resolution, m.frame_id) == (3, 2, 0.05, "map")
    assert m.origin == (-1.5, 2.25, 0.3)
    assert m.data.dtype == np.int8
    assert m.data.tolist() == [0, 50, -1, 100, 25, -1]
    clipped = occupancy_grid_message(np.array([[1.7]]), 1.0, (0, 0, 0), 0.0, frame_id="world")
    assert clipped.data.tolist() == [100] and clipped.frame_id == "world"


def test_localization_messages_round_trip(tmp_path: Path) -> None:
    path = tmp_path / "run.mcap"
    poses = np.array([[1.0, 2.0, 0.0], [-0.5, 0.25, math.pi - 1e-3], [3.0, -4.0, -1.2]])
    cov = np.array([[0.04, 0.01, 0.002], [0.01, 0.09, -0.003], [0.002, -0.003, 0.0625]])
    est = np.array([1.25, -0.75, 2.5])
    with Ros2McapWriter(path) as w:
        w.write("/map", _grid())
        w.write("/particle_cloud", PoseArray(T0 + 0.1, "map", poses))
        w.write("/amcl_pose", PoseWithCovarianceStamped(T0 + 0.2, "map", est, cov))
    got = _read(path)
    assert {t: v[0][2] for t, v in got.items()} == {
        "/map": "nav_msgs/msg/OccupancyGrid",
        "/particle_cloud": "geometry_msgs/msg/PoseArray",
        "/amcl_pose": "geometry_msgs/msg/PoseWithCovarianceStamped",
    }

    log_ns, grid, _ = got["/map"][0]
    assert log_ns == 1_700_000_050_500_000_000
    assert grid.header.frame_id == "map"
    assert (grid.header.stamp.sec, grid.header.stamp.nanosec) == (1_700_000_050, 500_000_000)
    info = grid.info
    assert (info.width, info.height) == (3, 2)
    assert info.resolution == pytest.approx(0.05)
    assert (info.map_load_time.sec, info.map_load_time.nanosec) == (1_700_000_050, 500_000_000)
    assert (info.origin.position.x, info.origin.position.y) == (-1.5, 2.25)
    assert _yaw(info.origin.orientation) == pytest.approx(0.3)
    assert grid.data.tolist() == [0, 50, -1, 100, 25, -1]

    _, cloud, _ = got["/particle_cloud"][0]
    assert cloud.header.frame_id == "map"
    back = np.array([[p.position.x, p.position.y, _yaw(p.orientation)] for p in cloud.poses])
    np.testing.assert_allclose(back, poses, atol=1e-12)
    assert all(p.position.z == 0.0 for p in cloud.poses)

    _, amcl, _ = got["/amcl_pose"][0]
    p = amcl.pose.pose
    np.testing.assert_allclose([p.position.x, p.position.y, _yaw(p.orientation)], est)
    cov6 = amcl.pose.covariance.reshape(6, 6)
    np.testing.assert_array_equal(cov6[np.ix_(XYT, XYT)], cov)
    rest = cov6.copy()
    rest[np.ix_(XYT, XYT)] = 0.0
    assert not rest.any()  # z, roll, pitch rows/columns are zero, as AMCL writes them


def test_map_channel_is_latched(tmp_path: Path) -> None:
    path = tmp_path / "qos.mcap"
    with Ros2McapWriter(path) as w:
        w.write("/map", _grid())
        w.write("/particle_cloud", PoseArray(T0, "map", np.zeros((0, 3))))
    with path.open("rb") as f:
        channels = make_reader(f).get_summary().channels.values()  # type: ignore[union-attr]
    qos = {c.topic: c.metadata["offered_qos_profiles"] for c in channels}
    assert "durability: 1" in qos["/map"]  # transient local, as map_server publishes it
    assert "durability: 2" in qos["/particle_cloud"]
    assert not _read(path)["/particle_cloud"][0][1].poses  # an empty cloud is still written


def test_project_reader_reads_the_run_file(tmp_path: Path) -> None:
    """open_log on a localization run: scan, tf and the pose estimate come back; the map and
    particles (types it has no use for) are passed over without breaking the stream."""
    path = tmp_path / "run.mcap"
    q = se3.yaw_to_quat(0.0)
    scan = LaserScan(T0, "laser", -1.0, 0.5, np.array([1.0, 2.0, 3.0], dtype=np.float32))
    tfs = [
        TransformStamped(T0, "map", "odom", np.array([0.1, 0.2, 0.0]), q),
        TransformStamped(T0, "odom", "base_link", np.array([1.0, 0.0, 0.0]), q),
    ]
    cov = np.diag([0.25, 0.25, 0.1])
    with Ros2McapWriter(path) as w:
        w.write("/map", _grid())
        w.write("/scan", scan)
        w.write("/tf", tfs)
        w.write("/particle_cloud", PoseArray(T0, "map", np.zeros((2, 3))))
        w.write("/amcl_pose", PoseWithCovarianceStamped(T0, "map", np.array([1, 2, 0.5]), cov))
    with open_log(path) as r:
        got = list(r.messages())
    topics = [t for t, _ in got]
    assert "/map" not in topics and "/particle_cloud" not in topics
    assert topics.count("/scan") == 1 and topics.count("/tf") == 2
    pose = next(m for t, m in got if t == "/amcl_pose")
    assert isinstance(pose, PoseStamped) and pose.frame_id == "map"
    np.testing.assert_allclose(pose.position, [1.0, 2.0, 0.0])
    assert se3.quat_to_yaw(pose.orientation) == pytest.approx(0.5)


def test_malformed_messages_are_refused() -> None:
    g = _grid()
    short = OccupancyGridMessage(T0, "map", 0.05, 3, 2, (0.0, 0.0, 0.0), g.data[:5])
    with pytest.raises(ValueError, match="5 cells"):
        to_ros2(short)
    with pytest.raises(ValueError, match=r"\(N, 3\)"):
        to_ros2(PoseArray(T0, "map", np.zeros((3, 4))))
    with pytest.raises(ValueError, match=r"\(3, 3\)"):
        to_ros2(PoseWithCovarianceStamped(T0, "map", np.zeros(3), np.eye(6)))
