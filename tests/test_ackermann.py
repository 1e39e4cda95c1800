"""Ackermann bicycle model (seed 002 Eq. 2.2) and its per-interval increments."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st

from surveyor.core.errors import ConfigError
from surveyor.odometry.ackermann import (
    ackermann_increments,
    steering_for,
    yaw_rate,
    yaw_rate_from_front,
)
from surveyor.odometry.planar_integration import integrate
from surveyor.odometry.wheel_params import WheelParams

P = WheelParams(wheelbase=2.5)


def test_yaw_rate_is_speed_over_turning_radius() -> None:
    v, delta, d = 3.0, 0.2, 2.5
    r = d / math.tan(delta)  # Eq. 2.2a
    assert float(yaw_rate(v, delta, d)) == pytest.approx(v / r)  # Eq. 2.2c
    # Eq. 2.2d: the virtual front wheel moves at V / cos(α) and gives the same yaw rate
    assert float(yaw_rate_from_front(v / math.cos(delta), delta, d)) == pytest.approx(v / r)
    assert float(yaw_rate(v, -delta, d)) == pytest.approx(-v / r)
    assert float(yaw_rate(-v, delta, d)) == pytest.approx(-v / r)  # reversing turns the other way


@given(
    st.floats(0.05, 20.0) | st.floats(-20.0, -0.05),
    st.floats(-1.4, 1.4),
)
def test_steering_for_inverts_yaw_rate(v: float, delta: float) -> None:
    w = yaw_rate(v, delta, 2.5)
    assert float(steering_for(v, w, 2.5)) == pytest.approx(delta, abs=1e-9)


def test_steering_for_at_standstill() -> None:
    out = steering_for(np.array([0.0, 0.0, 0.0]), np.array([0.5, -0.5, 0.0]), 2.5)
    assert out.tolist() == pytest.approx([math.pi / 2, -math.pi / 2, 0.0])
    assert np.all(np.isfinite(out))


def test_constant_speed_and_steering_drive_the_bicycle_circle() -> None:
    v, delta = 2.0, 0.3
    t = np.arange(0.0, 20.0, 0.5)  # a coarse step: exact integration does not care
    ds, dth = ackermann_increments(t, np.full(len(t), v), np.full(len(t), delta), P)
    assert ds == pytest.approx(np.full(len(t) - 1, v * 0.5))
    assert dth == pytest.approx(ds * math.tan(delta) / P.wheelbase)
    poses = integrate([0.0, 0.0, 0.0], ds, dth, "exact")
    r = P.wheelbase / math.tan(delta)
    # rear-axle centre on the circle of radius R about (0, R)
    assert np.linalg.norm(poses[:, :2] - [0.0, r], axis=1) == pytest.approx(np.full(len(t), r))
    euler = integrate([0.0, 0.0, 0.0], ds, dth, "euler")
    assert np.abs(np.linalg.norm(euler[:, :2] - [0.0, r], axis=1) - r).max() > 0.05


def test_holds_pick_which_sample_stands_for_an_interval() -> None:
    t = np.array([0.0, 1.0, 3.0])
    v = np.array([1.0, 2.0, 4.0])
    steer = np.array([0.0, 0.2, 0.4])
    ds, _ = ackermann_increments(t, v, None, P)  # default: the speed measured up to the stamp
    assert ds.tolist() == pytest.approx([2.0, 8.0])
    ds, _ = ackermann_increments(t, v, None, P, speed_hold="start")
    assert ds.tolist() == pytest.approx([1.0, 4.0])
    ds, _ = ackermann_increments(t, v, None, P, speed_hold="average")
    assert ds.tolist() == pytest.approx([1.5, 6.0])
    ds, dth = ackermann_increments(t, v, steer, P)  # default: the mean of the steering ends
    assert dth.tolist() == pytest.approx((ds * np.tan([0.1, 0.3]) / P.wheelbase).tolist())
    _, dth = ackermann_increments(t, v, steer, P, steering_hold="end")
    assert dth.tolist() == pytest.approx((ds * np.tan([0.2, 0.4]) / P.wheelbase).tolist())
    with pytest.raises(ConfigError, match="unknown hold"):
        ackermann_increments(t, v, steer, P, steering_hold="later")  # type: ignore[arg-type]


def test_no_steering_drives_straight_and_bad_stamps_add_nothing() -> None:
    t = np.array([0.0, 1.0, 0.5, 2.0])  # one step back in time
    ds, dth = ackermann_increments(t, np.ones(4), None, P)
    assert ds.tolist() == pytest.approx([1.0, 0.0, 1.5])
    assert dth.tolist() == [0.0, 0.0, 0.0]
    with pytest.raises(ValueError, match="speeds"):
        ackermann_increments(t, np.ones(3), None, P)
    with pytest.raises(ValueError, match="steering"):
        ackermann_increments(t, np.ones(4), np.zeros(2), P)
