"""IMU mechanization: gyro quaternion integration, tilt correction, bias, gravity, yaw."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st

from surveyor.core import se2, se3
from surveyor.core.errors import SurveyorError
from surveyor.core.messages import Imu
from surveyor.odometry.imu_mechanization import (
    GRAVITY,
    body_to_world,
    estimate_gyro_bias,
    gravity_in_sensor,
    imu_arrays,
    integrate_acceleration,
    integrate_orientation,
    level_quaternion,
    mechanize,
    quat_exp,
    remove_gravity,
    standstill_mask,
    world_acceleration,
    yaw_from_imu,
)
from tests.conftest import need


def _angle_between(qa: np.ndarray, qb: np.ndarray) -> np.ndarray:
    """Rotation angle (rad) between orientations, robust to the quaternion sign."""
    qa, qb = se3.quat_normalize(qa), se3.quat_normalize(qb)
    conj = qa * np.array([-1.0, -1.0, -1.0, 1.0])
    d = se3.quat_multiply(conj, qb)
    # atan2 of the vector and scalar parts: accurate for tiny angles, unlike arccos
    return 2.0 * np.arctan2(np.linalg.norm(d[..., :3], axis=-1), np.abs(d[..., 3]))


@given(
    st.lists(st.floats(-4.0, 4.0), min_size=3, max_size=3),
)
def test_quat_exp_is_the_axis_angle_rotation(rv: list[float]) -> None:
    v = np.array(rv)
    q = quat_exp(v)
    assert np.linalg.norm(q) == pytest.approx(1.0)
    angle = np.linalg.norm(v)
    if angle > 1e-6:
        axis = v / angle
        # the axis is fixed and a perpendicular vector turns by the angle
        r = se3.quat_to_matrix(q)
        assert r @ axis == pytest.approx(axis, abs=1e-9)
        assert math.acos(np.clip((np.trace(r) - 1) / 2, -1, 1)) == pytest.approx(
            min(angle % (2 * math.pi), 2 * math.pi - angle % (2 * math.pi)), abs=1e-6
        )
    assert quat_exp(np.zeros(3)).tolist() == [0.0, 0.0, 0.0, 1.0]


def test_constant_rate_about_a_fixed_axis_is_recovered_exactly() -> None:
    t = np.arange(0.0, 10.0, 0.01)
    w = np.array([0.3, -0.2, 0.9])
    gyro = np.tile(w, (len(t), 1))
    q = integrate_orientation(t, gyro)
    truth = quat_exp(np.outer(t, w))
    assert _angle_between(q, truth).max() < 1e-9
    q1 = integrate_orientation(t, gyro, method="first_order")
    # first order: small per-step angle error (|ω|dt)^3/12, over 1000 steps
    assert 1e-9 < _angle_between(q1, truth).max() < 1e-4


def _fine_reference(t_end: float, rate_fn, q0: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Orientation at 2 kHz with exact steps of the mid-step rate (the reference)."""
    h = 5e-4
    n = int(round(t_end / h))
    q = q0.copy()
    out_t, out_q = [0.0], [q.copy()]
    for k in range(n):  # test-only reference: 10k small quaternion products
        w = rate_fn((k + 0.5) * h)
        q = se3.quat_multiply(q, quat_exp(w * h))
        if (k + 1) % 20 == 0:
            out_t.append((k + 1) * h)
            out_q.append(q.copy())
    return np.array(out_t), np.array(out_q)


def test_a_synthetic_rotation_sequence_is_recovered() -> None:
    def rate(t: float) -> np.ndarray:  # tumbling about changing axes
        return np.array([0.8 * math.sin(1.3 * t), 0.5 * math.cos(0.7 * t), 0.6 + 0.4 * math.sin(t)])

    q0 = se3.from_rpy(0.1, -0.2, 0.5)
    t_ref, q_ref = _fine_reference(5.0, rate, q0)
    gyro = np.array([rate(t) for t in t_ref])  # a 100 Hz gyro
    q = integrate_orientation(t_ref, gyro, q0=q0)
    err = _angle_between(q, q_ref)
    assert err.max() < 1e-4
    # the sequence really rotates: far from the start by the end
    assert _angle_between(q[-1], q0) > 1.0


def test_tilt_correction_levels_a_wrongly_started_static_imu() -> None:
    t = np.arange(0.0, 20.0, 0.01)
    gyro = np.zeros((len(t), 3))
    accel = np.tile([0.0, 0.0, GRAVITY], (len(t), 1))
    q0 = se3.from_rpy(0.15, -0.1, 0.7)  # tilted, yawed
    q = integrate_orientation(t, gyro, accel, q0=q0, tilt_gain=0.5)
    up = se3.quat_to_matrix(q[-1])[:, 2]
    assert math.acos(up[2]) < 1e-3  # level again: tilt decays as exp(-0.5 t)
    # the correction is horizontal: yaw is left alone
    assert se3.quat_to_yaw(q[-1]) == pytest.approx(0.7, abs=0.01)
    # without the correction the tilt stays
    q_free = integrate_orientation(t, gyro, None, q0=q0)
    assert _angle_between(q_free[-1], q0) < 1e-12


def test_tilt_correction_waits_while_the_accelerometer_sees_more_than_gravity() -> None:
    t = np.arange(0.0, 5.0, 0.01)
    accel = np.tile([3.0, 0.0, GRAVITY], (len(t), 1))  # |a| = 10.26: accelerating
    q0 = se3.from_rpy(0.1, 0.0, 0.0)
    q = integrate_orientation(t, np.zeros((len(t), 3)), accel, q0=q0, accel_tolerance=0.2)
    assert _angle_between(q[-1], q0) < 1e-12


def test_level_start_from_the_first_accelerometer_sample() -> None:
    q_true = se3.from_rpy(0.2, -0.3, 0.0)
    f = gravity_in_sensor(q_true)
    q = level_quaternion(f)
    assert _angle_between(q, q_true) < 1e-9
    out = integrate_orientation([0.0, 0.1], np.zeros((2, 3)), np.array([f, f]))
    assert _angle_between(out[0], q_true) < 1e-9


def _rest_then_motion(seed: int, bias: np.ndarray) -> tuple[np.ndarray, ...]:
    rng = np.random.default_rng(seed)
    t = np.arange(0.0, 10.0, 0.01)
    moving = t >= 3.0
    gyro = bias + 0.002 * rng.standard_normal((len(t), 3))
    gyro[moving, 2] += 0.8 * np.sin(2.0 * t[moving])  # turning
    accel = np.array([0.0, 0.0, GRAVITY]) + 0.02 * rng.standard_normal((len(t), 3))
    accel[moving, 0] += 0.5 * np.cos(1.5 * t[moving])
    return t, gyro, accel, moving


def test_gyro_bias_is_estimated_at_standstill() -> None:
    bias = np.array([0.004, -0.003, 0.01])
    t, gyro, accel, moving = _rest_then_motion(1, bias)
    mask = standstill_mask(t, gyro, accel)
    assert mask[~moving].mean() > 0.95  # the rest is found
    assert not mask[t > 3.3].any()  # the motion is not
    est = estimate_gyro_bias(t, gyro, accel)
    assert np.abs(est - bias).max() < 0.0005  # noise 0.002 / sqrt(~300 samples)
    given_interval = estimate_gyro_bias(t, gyro, accel, interval=(0.5, 2.5))
    assert np.abs(given_interval - bias).max() < 0.0005
    # the bias-corrected yaw no longer drifts while at rest
    yaw = yaw_from_imu(t[~moving], gyro[~moving], accel[~moving], gyro_bias=est)
    raw = yaw_from_imu(t[~moving], gyro[~moving], accel[~moving])
    assert abs(yaw[-1]) < 0.005 < abs(raw[-1])


def test_no_standstill_is_a_typed_error() -> None:
    t, gyro, accel, _ = _rest_then_motion(2, np.zeros(3))
    with pytest.raises(SurveyorError, match="at rest"):
        estimate_gyro_bias(t[t > 3.5], gyro[t > 3.5], accel[t > 3.5])
    with pytest.raises(SurveyorError, match="at rest"):
        estimate_gyro_bias(t, gyro, accel, interval=(20.0, 30.0))


@given(st.floats(-3.0, 3.0), st.floats(-1.2, 1.2), st.floats(-math.pi, math.pi))
def test_gravity_removal_leaves_nothing_on_a_static_imu(
    roll: float, pitch: float, yaw: float
) -> None:
    q = se3.from_rpy(roll, pitch, yaw)
    f = gravity_in_sensor(q)  # what it reads at rest
    assert np.linalg.norm(f) == pytest.approx(GRAVITY)
    assert np.abs(remove_gravity(q, f)).max() < 1e-9
    assert np.abs(world_acceleration(q, f)).max() < 1e-9


def test_static_imu_mechanizes_to_a_standstill() -> None:
    rng = np.random.default_rng(3)
    q_true = se3.from_rpy(0.05, -0.08, 1.0)
    t = np.arange(0.0, 5.0, 0.01)
    f = gravity_in_sensor(q_true) + 0.01 * rng.standard_normal((len(t), 3))
    track = mechanize(t, 0.001 * rng.standard_normal((len(t), 3)), f)
    # gravity is gone: only noise and a small leak from the noisy level start are left
    assert np.abs(track.acceleration.mean(axis=0)).max() < 0.01
    assert np.abs(track.acceleration).mean() < 0.02
    # and yet the position wanders off quadratically: centimetres after seconds
    d = np.linalg.norm(track.position, axis=1)
    assert 0.001 < d[-1] < 0.2
    assert d[-1] > 2 * d[len(t) // 3]


def test_frame_change_to_the_world() -> None:
    q = se3.yaw_to_quat(math.pi / 2)  # sensor x points along world y
    a = np.array([[1.0, 0.0, GRAVITY]])
    assert world_acceleration(q[None], a)[0] == pytest.approx([0.0, 1.0, 0.0], abs=1e-12)
    assert body_to_world(q, [0.0, 2.0, 0.0]) == pytest.approx([-2.0, 0.0, 0.0], abs=1e-12)
    bias = np.array([0.5, 0.0, 0.0])
    assert world_acceleration(q[None], a + bias, accel_bias=bias)[0] == pytest.approx(
        [0.0, 1.0, 0.0], abs=1e-12
    )


def test_double_integration_of_constant_acceleration_and_its_quadratic_drift() -> None:
    t = np.arange(0.0, 10.0 + 1e-9, 0.1)
    a = np.tile([0.2, -0.1, 0.0], (len(t), 1))
    vel, pos = integrate_acceleration(t, a, v0=[1.0, 0.0, 0.0])
    assert vel[-1] == pytest.approx([3.0, -1.0, 0.0])
    assert pos[-1] == pytest.approx([10.0 + 0.5 * 0.2 * 100, -0.5 * 0.1 * 100, 0.0])
    _, pos_euler = integrate_acceleration(t, a, v0=[1.0, 0.0, 0.0], method="euler")
    # Eq. 13-14 (semi-implicit Euler) overshoots by a·t·dt/2
    assert pos_euler[-1, 0] - pos[-1, 0] == pytest.approx(0.5 * 0.2 * 10.0 * 0.1, rel=1e-6)
    # a residual bias b drifts as b t^2 / 2: 4x the error for 2x the time
    _, drift = integrate_acceleration(t, np.tile([0.01, 0.0, 0.0], (len(t), 1)))
    e5, e10 = drift[50, 0], drift[-1, 0]
    assert e10 == pytest.approx(0.5 * 0.01 * 100)
    assert e10 / e5 == pytest.approx(4.0)


def test_yaw_from_imu_prefers_the_reported_orientation() -> None:
    t = np.arange(0.0, 4.0, 0.01)
    gyro = np.tile([0.0, 0.0, 0.5], (len(t), 1))
    accel = np.tile([0.0, 0.0, GRAVITY], (len(t), 1))
    # the IMU's own filter: yaw 1 rad off the gyro track (its own reference)
    orient = se3.yaw_to_quat(1.0 + 0.5 * t)
    assert yaw_from_imu(t, gyro, accel, orient) == pytest.approx(se2.wrap_angle(1.0 + 0.5 * t))
    # without it, the gyro from yaw 0
    assert yaw_from_imu(t, gyro, accel) == pytest.approx(se2.wrap_angle(0.5 * t), abs=1e-9)
    # gaps (zero quaternions) continue from the last reported yaw with the gyro
    gappy = orient.copy()
    gappy[100:200] = 0.0
    gappy[:20] = 0.0
    out = yaw_from_imu(t, gyro, accel, gappy)
    assert np.abs(se2.wrap_angle(out - (1.0 + 0.5 * t))).max() < 1e-9
    # only a gyro-integrated yaw can follow a rate the orientation disagrees with
    gappy[100:200] = se3.yaw_to_quat(np.zeros(100))
    assert np.abs(se2.wrap_angle(yaw_from_imu(t, gyro, accel, gappy)[150] - 0.0)) < 1e-12


def test_yaw_of_a_tilted_imu_is_the_world_yaw() -> None:
    # a sensor pitched 0.3 rad on a vehicle turning at 0.5 rad/s about world z: its z gyro sees
    # only cos(0.3) of the turn; the orientation integration still gives the world yaw
    t = np.arange(0.0, 6.0, 0.01)
    tilt = se3.from_rpy(0.0, 0.3, 0.0)
    w_body = se3.quat_to_matrix(tilt).T @ np.array([0.0, 0.0, 0.5])
    gyro = np.tile(w_body, (len(t), 1))
    accel = np.tile(gravity_in_sensor(tilt), (len(t), 1))
    yaw = yaw_from_imu(t, gyro, accel)
    assert np.abs(se2.wrap_angle(yaw - 0.5 * t)).max() < 1e-3
    assert abs(np.unwrap(yaw)[-1] - 0.5 * math.cos(0.3) * t[-1]) > 0.1


def test_imu_arrays_mark_missing_orientations() -> None:
    msgs = [
        Imu(0.0, "imu", np.array([0.0, 0.0, 1.0]), np.array([0.0, 0.0, GRAVITY]), None),
        Imu(0.1, "imu", np.zeros(3), np.zeros(3), np.array([0.0, 0.0, 0.0, 1.0])),
    ]
    t, g, a, q = imu_arrays(msgs)
    assert t.tolist() == [0.0, 0.1] and g.shape == a.shape == (2, 3)
    assert q.tolist() == [[0, 0, 0, 0], [0, 0, 0, 1]]


def test_simulated_imu_yaw_tracks_the_ground_truth() -> None:
    from surveyor.sim.config import SimConfig
    from surveyor.sim.simulate import simulate
    from surveyor.sim.worlds import get_world

    class Sink:
        def __init__(self) -> None:
            self.imu: list[Imu] = []

        def write(self, topic: str, message: object, log_time: float | None = None) -> None:
            if isinstance(message, Imu):
                self.imu.append(message)

    cfg = SimConfig.model_validate(
        {"lidar": {"enabled": False}, "odometry": {"enabled": False}, "duration": 60.0}
    )
    sink = Sink()
    res = simulate(get_world("office"), cfg, seed=4, sink=sink)
    t, g, a, q = imu_arrays(sink.imu)
    truth = res.motion.pose_at(t - cfg.clock.start_time)[:, 2]
    yaw = yaw_from_imu(t, g, a, q, gyro_bias=cfg.imu.gyro_bias) + truth[0]
    err = np.abs(se2.wrap_angle(yaw - truth))
    assert np.abs(np.diff(np.unwrap(truth))).sum() > 3.0  # it turns
    assert err.max() < 0.02  # gyro noise and the held 200 Hz truth only
    raw = yaw_from_imu(t, g, a, q) + truth[0]
    assert np.abs(se2.wrap_angle(raw - truth))[-1] > 0.04  # the uncorrected bias drifts


def test_jackal_imu_yaw_is_plausible_against_its_wheel_odometry(data_dir: Path) -> None:
    from surveyor.core.messages import Odometry
    from surveyor.io.log_reader import open_log

    bag = need(data_dir / "fusion" / "jackal_imu_odom.bag")
    imu: list[Imu] = []
    odom: list[Odometry] = []
    with open_log(bag) as reader:
        for _, msg in reader.messages():
            if isinstance(msg, Imu):
                imu.append(msg)
            elif isinstance(msg, Odometry):
                odom.append(msg)
    assert len(imu) > 3000 and len(odom) > 3000
    t, g, a, q = imu_arrays(imu)
    assert (np.linalg.norm(q, axis=1) > 0.5).all()  # this IMU reports its orientation
    yaw = yaw_from_imu(t, g, a, q)
    yaw_gyro = yaw_from_imu(t, g, a)  # the gyro alone
    assert yaw.shape == (len(t),) and np.all(np.isfinite(yaw))
    assert np.all((yaw >= -math.pi) & (yaw < math.pi))
    # our gyro integration and the IMU's own filter agree on the yaw change over 61 s
    rel = np.unwrap(yaw) - np.unwrap(yaw)[0]
    rel_gyro = np.unwrap(yaw_gyro) - np.unwrap(yaw_gyro)[0]
    assert np.abs(rel - rel_gyro).max() < 0.05
    assert np.abs(rel).max() > 1.0  # and the robot turns
    # the wheel odometry (a skid-steered Jackal) turns the same way as the IMU
    ot = np.array([m.stamp for m in odom])
    w_odom = np.array([m.angular_velocity[2] for m in odom])
    w_imu = np.interp(ot, t[1:], np.diff(np.unwrap(yaw)) / np.diff(t))
    smooth = np.ones(25) / 25  # 0.5 s
    w_odom, w_imu = np.convolve(w_odom, smooth, "same"), np.convolve(w_imu, smooth, "same")
    turning = np.abs(w_imu) > 0.1
    assert turning.sum() > 500
    assert np.mean(np.sign(w_imu[turning]) == np.sign(w_odom[turning])) > 0.85
    assert np.corrcoef(w_imu, w_odom)[0, 1] > 0.4
