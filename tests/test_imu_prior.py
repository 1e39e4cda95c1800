"""The IMU's share in 3D mapping: the gyro's rotation between two scan stamps, turned into the
LiDAR's frame by the log's static transforms."""

from __future__ import annotations

import numpy as np
from hypothesis import given, settings
from hypothesis import strategies as st
from scipy.spatial.transform import Rotation

from surveyor.core import se3
from surveyor.core.messages import Imu
from surveyor.mapping3d.imu_prior import ImuPrior


def _imu(t: float, w: np.ndarray | list[float], a: list[float], virtual: bool = False) -> Imu:
    return Imu(t, "imu", np.asarray(w, float), np.asarray(a, float), virtual=virtual)


@given(st.floats(-1.0, 1.0), st.floats(-0.5, 0.5), st.floats(-0.5, 0.5))
@settings(max_examples=30, deadline=None)
def test_a_constant_rate_integrates_to_its_rotation(wz: float, wx: float, wy: float) -> None:
    w = np.array([wx, wy, wz])
    p = ImuPrior()
    for k in range(0, 41):  # 200 Hz over 0.2 s
        p.add(_imu(0.005 * k, w, [0, 0, 9.8]))
    assert p.rotation_since(0.0) is None  # the first scan has no interval
    r = p.rotation_since(0.1)
    assert r is not None
    np.testing.assert_allclose(r, Rotation.from_rotvec(w * 0.1).as_matrix(), atol=1e-9)


def test_the_mount_turns_the_rotation_into_the_lidar_frame() -> None:
    r_li = se3.quat_to_matrix(se3.from_rpy(0.3, -0.2, 1.0))
    p = ImuPrior(r_li)
    for k in range(0, 41):
        p.add(_imu(0.005 * k, [0.0, 0.0, 0.5], [0, 0, 9.8]))
    p.rotation_since(0.0)
    r = p.rotation_since(0.1)
    assert r is not None
    want = r_li @ Rotation.from_rotvec([0.0, 0.0, 0.05]).as_matrix() @ r_li.T
    np.testing.assert_allclose(r, want, atol=1e-9)


def test_a_virtual_or_silent_gyro_gives_no_prior() -> None:
    p = ImuPrior()
    for k in range(20):
        p.add(_imu(0.01 * k, [0, 0, 0.1], [0, 0, 9.8], virtual=True))
    p.rotation_since(0.0)
    assert p.rotation_since(0.1) is None
    q = ImuPrior()
    q.add(_imu(0.0, [0, 0, 0.1], [0, 0, 9.8]))
    q.add(_imu(0.5, [0, 0, 0.1], [0, 0, 9.8]))
    q.rotation_since(0.05)
    assert q.rotation_since(0.45) is None  # no sample for 0.5 s: no rotation to offer


def test_the_mapper_turns_the_gyro_into_the_lidar_frame_by_the_static_transforms() -> None:
    from surveyor.core.messages import TransformStamped
    from surveyor.mapping3d.map3d_config import Map3dConfig
    from surveyor.mapping3d.terrain_mapping import TerrainMapper
    from tests.room_clouds import room_cloud

    yaw90 = se3.yaw_to_quat(np.pi / 2)
    mapper = TerrainMapper(Map3dConfig())
    mapper.add_transform(TransformStamped(0.0, "base_link", "lidar", np.zeros(3), yaw90, True))
    mapper.add_transform(
        TransformStamped(0.0, "base_link", "imu", np.zeros(3), np.array([0, 0, 0, 1.0]), True)
    )
    mapper.add_imu(_imu(0.0, np.zeros(3), [0, 0, 9.8]))
    mapper.add_scan(0.0, room_cloud(np.array([0.0, 0.0, 1.0]), 0.0), frame_id="lidar")
    assert mapper.imu is not None
    np.testing.assert_allclose(mapper.imu.r_li, se3.quat_to_matrix(yaw90).T, atol=1e-12)
    assert "from the static transforms" in mapper.imu_mount
    # without a path between the frames: the identity, and the report says so
    other = TerrainMapper(Map3dConfig())
    other.add_imu(_imu(0.0, np.zeros(3), [0, 0, 9.8]))
    other.add_scan(0.0, room_cloud(np.array([0.0, 0.0, 1.0]), 0.0), frame_id="lidar")
    assert other.imu is not None and np.array_equal(other.imu.r_li, np.eye(3))
    assert "identity assumed" in other.imu_mount
