"""Odometry of the body frame moved onto a tracking frame mounted elsewhere on the robot."""

from __future__ import annotations

import math

import numpy as np
from hypothesis import given, settings
from hypothesis import strategies as st

from surveyor.core import se2, se3
from surveyor.core.messages import TransformStamped
from surveyor.io.carmen_format import odometry_msg
from surveyor.mapping.local_slam_stream import LocalSlamStream, MapInputs
from surveyor.mapping.map_config import MapConfig
from surveyor.mapping.odometry_input import OdometryInput


def test_a_turn_in_place_moves_a_tracking_frame_mounted_ahead_sideways() -> None:
    """base_link turns 90° in place; a laser 0.2 m ahead of it goes from (0.2, 0) to (0, 0.2)."""
    odo = OdometryInput()
    odo.mount = np.array([0.2, 0.0, 0.0])
    odo.add(odometry_msg(0.0, [0.0, 0.0, 0.0]))
    odo.add(odometry_msg(1.0, [0.0, 0.0, math.pi / 2]))
    np.testing.assert_allclose(odo.buffer.at(0.0), [0.2, 0.0, 0.0], atol=1e-12)
    np.testing.assert_allclose(odo.buffer.at(1.0), [0.0, 0.2, math.pi / 2], atol=1e-12)


def _laser_mount(x: float, yaw: float) -> TransformStamped:
    return TransformStamped(
        0.0,
        "base_link",
        "laser",
        np.array([x, 0.0, 0.0]),
        se3.yaw_to_quat(yaw),
        static=True,
    )


@settings(max_examples=25, deadline=None)
@given(
    x=st.floats(-0.5, 0.5),
    yaw=st.floats(-math.pi, math.pi),
    body=st.tuples(st.floats(-20, 20), st.floats(-20, 20), st.floats(-math.pi, math.pi)),
)
def test_the_stream_tracks_the_frame_it_is_told_to(
    x: float, yaw: float, body: tuple[float, float, float]
) -> None:
    """With input.tracking_frame = laser and odometry of base_link, the prediction's odometry
    is the laser's pose: base_link's composed with the mount from the transform tree."""
    cfg = MapConfig.model_validate({"input": {"tracking_frame": "laser"}})
    stream = LocalSlamStream(cfg, MapInputs(odometry=True))
    stream.add_transform(_laser_mount(x, yaw))
    stream.add_odometry(odometry_msg(0.0, list(body)))
    assert stream.odometry is not None
    want = se2.compose(np.array(body), np.array([x, 0.0, yaw]))
    got = stream.odometry.buffer.at(0.0)
    np.testing.assert_allclose(got[:2], want[:2], atol=1e-9)
    assert abs(se2.wrap_angle(got[2] - want[2])) < 1e-9


def test_odometry_of_the_tracking_frame_is_taken_as_it_is() -> None:
    """The default: odometry of base_link, tracking base_link; a laser mount changes nothing."""
    stream = LocalSlamStream(MapConfig(), MapInputs(odometry=True))
    stream.add_transform(_laser_mount(0.3, 0.0))
    stream.add_odometry(odometry_msg(0.0, [1.0, 2.0, 0.5]))
    assert stream.odometry is not None and stream.odometry.mount is None
    np.testing.assert_allclose(stream.odometry.buffer.at(0.0), [1.0, 2.0, 0.5], atol=1e-12)
