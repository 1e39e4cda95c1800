"""Differential-drive kinematics: seed 004 Eq. 9-11 (three cases), ticks, inverse kinematics."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st

from surveyor.core import se2
from surveyor.odometry.diff_drive import (
    body_increments,
    body_twist,
    forward_step,
    tick_deltas,
    wheel_increments_from_ticks,
    wheel_rpm_for,
    wheel_speeds_for,
)
from surveyor.odometry.planar_integration import integrate
from surveyor.odometry.wheel_params import WheelParams

P = WheelParams(wheel_radius=0.05, half_track=0.2, ticks_per_rev=1000)
L = 2 * P.half_track

finite = st.floats(-5.0, 5.0, allow_nan=False)
angle = st.floats(-math.pi, math.pi - 1e-9, allow_nan=False)


def test_defaults_match_the_simulator() -> None:
    from surveyor.sim.config import OdometryConfig, RobotConfig

    robot, odo = RobotConfig(), OdometryConfig()
    d = WheelParams()
    assert d.wheel_radius == robot.wheel_radius
    assert d.track_width == robot.track_width
    assert d.wheelbase == robot.wheelbase
    assert d.ticks_per_rev == odo.ticks_per_rev
    assert WheelParams.for_sim(robot, odo) == d
    assert (d.left_scale, d.right_scale, d.ticks_wrap) == (1.0, 1.0, None)


def test_straight_case_eq9() -> None:
    pose = np.array([1.0, -2.0, 0.7])
    out = forward_step(pose, 0.3, 0.3, P)
    assert out == pytest.approx([1.0 + 0.3 * math.cos(0.7), -2.0 + 0.3 * math.sin(0.7), 0.7])
    # backwards too
    out = forward_step(pose, -0.3, -0.3, P)
    assert out == pytest.approx([1.0 - 0.3 * math.cos(0.7), -2.0 - 0.3 * math.sin(0.7), 0.7])


def test_rotation_in_place_case_eq10() -> None:
    pose = np.array([1.0, -2.0, 0.7])
    out = forward_step(pose, -0.05, 0.05, P)
    # Eq. 10: dθ = (r / L)(Δφr − Δφl), with travel r·Δφ = ±0.05 m
    assert out == pytest.approx([1.0, -2.0, 0.7 + 0.1 / L])
    out = forward_step(pose, 0.05, -0.05, P)
    assert out == pytest.approx([1.0, -2.0, 0.7 - 0.1 / L])


@pytest.mark.parametrize(("dl", "dr"), [(0.2, 0.3), (0.3, 0.1), (-0.1, 0.4), (-0.2, -0.05)])
def test_arc_case_eq11_about_the_icc(dl: float, dr: float) -> None:
    x, y, th = 0.5, 0.25, -2.0
    out = forward_step(np.array([x, y, th]), dl, dr, P)
    r = (L / 2) * (dr + dl) / (dr - dl)
    th_t = th + (dr - dl) / L
    expect = [x + r * (math.sin(th_t) - math.sin(th)), y - r * (math.cos(th_t) - math.cos(th))]
    assert out[:2] == pytest.approx(expect, abs=1e-12)
    assert out[2] == pytest.approx(se2.wrap_angle(th_t))
    # the pose is on the circle about the ICC, at the same radius as before
    icc = np.array([x - r * math.sin(th), y + r * math.cos(th)])
    assert np.linalg.norm(out[:2] - icc) == pytest.approx(abs(r), abs=1e-12)


def test_forward_step_broadcasts_over_mixed_cases() -> None:
    dl = np.array([0.1, -0.1, 0.1, 0.0])
    dr = np.array([0.1, 0.1, 0.3, 0.0])
    poses = np.array([[0, 0, 0.1], [1, 1, 1.0], [2, 0, -1.0], [3, 3, 3.0]])
    batch = forward_step(poses, dl, dr, P)
    for i in range(4):
        assert batch[i] == pytest.approx(forward_step(poses[i], dl[i], dr[i], P))
    assert batch[3] == pytest.approx(poses[3])  # no motion, no change


@given(angle, finite, st.floats(-1e-7, 1e-7))
def test_arc_tends_to_the_straight_case(th: float, d: float, eps: float) -> None:
    # a nearly straight step may not blow up: it leaves Eq. 9's line by at most ds·dth/2
    out = forward_step(np.array([0.0, 0.0, th]), d - eps, d + eps, P)
    straight = forward_step(np.array([0.0, 0.0, th]), d, d, P)
    assert np.all(np.isfinite(out))
    dth = 2 * eps / L
    assert np.linalg.norm(out[:2] - straight[:2]) <= abs(d * dth) / 2 * 1.001 + 1e-12


@given(angle, finite, finite)
def test_forward_step_equals_one_exact_integration_step(th: float, dl: float, dr: float) -> None:
    ds, dth = body_increments(dl, dr, P)
    ref = integrate([0.3, -0.2, th], [ds], [dth], "exact")[1]
    out = forward_step(np.array([0.3, -0.2, th]), dl, dr, P)
    assert out[:2] == pytest.approx(ref[:2], abs=1e-9)
    assert abs(se2.wrap_angle(out[2] - ref[2])) < 1e-9


@given(finite, st.floats(-10.0, 10.0))
def test_inverse_then_forward_kinematics_round_trip(v: float, w: float) -> None:
    vl, vr = wheel_speeds_for(v, w, P)
    v2, w2 = body_twist(vl, vr, P)
    assert float(v2) == pytest.approx(v, abs=1e-9)
    assert float(w2) == pytest.approx(w, abs=1e-9)


@given(finite, finite)
def test_forward_then_inverse_kinematics_round_trip(vl: float, vr: float) -> None:
    v, w = body_twist(vl, vr, P)
    vl2, vr2 = wheel_speeds_for(v, w, P)
    assert (float(vl2), float(vr2)) == pytest.approx((vl, vr), abs=1e-9)


def test_wheel_rpm_is_eq_7_8() -> None:
    v, w = 0.4, 0.8
    nl, nr = wheel_rpm_for(v, w, P)
    r = P.wheel_radius
    # the seed's constant 9.55 is 60 / 2π, rounded
    assert float(nr) == pytest.approx(9.55 * (v / r + L / (2 * r) * w), rel=1e-3)
    assert float(nl) == pytest.approx(9.55 * (v / r - L / (2 * r) * w), rel=1e-3)


def test_ticks_to_wheel_travel_with_calibration() -> None:
    p = P.model_copy(update={"left_scale": 1.01, "right_scale": 0.98})
    left = np.array([0, 1000, 1500, 1500])
    right = np.array([10, 1010, 10, 10])
    dl, dr = wheel_increments_from_ticks(left, right, p)
    rev = 2 * math.pi * P.wheel_radius
    assert dl == pytest.approx(np.array([1.0, 0.5, 0.0]) * rev * 1.01)
    assert dr == pytest.approx(np.array([1.0, -1.0, 0.0]) * rev * 0.98)
    with pytest.raises(ValueError, match="differ"):
        wheel_increments_from_ticks(left, right[:-1], p)


def test_unsigned_counter_wrap_around() -> None:
    p = P.model_copy(update={"ticks_wrap": 65536})
    forward = np.array([65000, 65500, 200, 900])  # wraps between the 2nd and 3rd reading
    backward = np.array([300, 100, 65300, 64800])
    assert tick_deltas(forward, 65536).tolist() == [500, 236, 700]
    assert tick_deltas(backward, 65536).tolist() == [-200, -336, -500]
    dl, dr = wheel_increments_from_ticks(forward, backward, p)
    assert dl == pytest.approx(np.array([500, 236, 700]) * P.metres_per_tick)
    assert dr == pytest.approx(np.array([-200, -336, -500]) * P.metres_per_tick)
    # without the modulus the wrap reads as a huge jump backwards
    assert tick_deltas(forward).tolist()[1] == 200 - 65500


def test_signed_counter_wrap_around() -> None:
    # int16 counters wrap from 32767 to -32768
    ticks = np.array([32700, 32767, -32768, -32700])
    assert tick_deltas(ticks, 65536).tolist() == [67, 1, 68]
    assert tick_deltas(ticks[::-1], 65536).tolist() == [-68, -1, -67]


@given(
    st.integers(0, 65535),
    st.lists(st.integers(-30000, 30000), min_size=1, max_size=20),
)
def test_wrap_recovers_any_motion_below_half_the_range(start: int, steps: list[int]) -> None:
    true = start + np.concatenate([[0], np.cumsum(steps)])
    read = true % 65536
    assert tick_deltas(read, 65536).tolist() == steps
