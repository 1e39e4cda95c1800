"""Gravity alignment: a tilted 2D scanner's scan levelled by the IMU's tilt before matching."""

from __future__ import annotations

import math
from dataclasses import replace
from pathlib import Path

import numpy as np
from hypothesis import given, settings
from hypothesis import strategies as st

from surveyor.core import se2, se3
from surveyor.core.messages import Imu, LaserScan
from surveyor.eval.alignment import Alignment
from surveyor.eval.ate import ate
from surveyor.io.ros2_mcap_writer import Ros2McapWriter
from surveyor.mapping.gravity_alignment import (
    GravityEstimator,
    level_range_data,
    tilt_from_up,
    tilt_matrix,
)
from surveyor.mapping.map_config import MapConfig
from surveyor.mapping.probability_grid import ProbabilityGrid
from surveyor.mapping.range_insertion import RangeDataInserter
from surveyor.mapping.scan_matching.least_squares import LeastSquaresMatcher, LeastSquaresOptions
from surveyor.pipelines.map_job import map_log
from surveyor.sensors.scan_points import RangeData, scan_to_range_data
from surveyor.sim.config import SimConfig
from surveyor.sim.lidar import cast_rays
from surveyor.sim.simulate import simulate
from surveyor.sim.worlds import get_world
from tests.room_scans import build_grid, room_segments, survey_poses

G = 9.80665
angle = st.floats(-1.2, 1.2)


@given(angle, angle)
def test_tilt_of_the_up_vector_inverts_the_tilt_matrix(roll: float, pitch: float) -> None:
    up = tilt_matrix(roll, pitch)[2]  # world up in body axes: third row of body → level
    np.testing.assert_allclose(tilt_from_up(up), (roll, pitch), atol=1e-12)
    np.testing.assert_allclose(
        tilt_matrix(roll, pitch), se3.quat_to_matrix(se3.from_rpy(roll, pitch, 0.0)), atol=1e-12
    )


def test_leveling_a_pitched_scan_shortens_it_along_x() -> None:
    pts = np.array([[2.0, 0.0], [0.0, 3.0], [1.0, 1.0]])
    data = RangeData(0.0, np.zeros(2), pts, pts[:1] * 2)
    out = level_range_data(data, 0.0, 0.2)
    np.testing.assert_allclose(out.hits, pts * [math.cos(0.2), 1.0])
    np.testing.assert_allclose(out.misses, [[4.0 * math.cos(0.2), 0.0]])
    np.testing.assert_array_equal(level_range_data(data, 0.0, 0.0).hits, pts)


def _imu(t: float, gyro=(0.0, 0.0, 0.0), accel=(0.0, 0.0, G), q=None, virtual=False) -> Imu:
    return Imu(t, "imu", np.asarray(gyro, float), np.asarray(accel, float), q, virtual)


def test_reported_orientation_gives_the_tilt_whatever_the_yaw() -> None:
    est = GravityEstimator()
    assert est.tilt_at(1.0) is None  # no IMU yet: scans stay as they are
    est.add(_imu(1.0, q=se3.from_rpy(0.05, -0.1, 2.5)))
    est.add(_imu(2.0, q=se3.from_rpy(0.15, 0.1, -1.0)))
    np.testing.assert_allclose(est.tilt_at(0.0), (0.05, -0.1), atol=1e-12)  # held before
    np.testing.assert_allclose(est.tilt_at(2.0), (0.15, 0.1), atol=1e-12)
    np.testing.assert_allclose(est.tilt_at(1.5), (0.1, 0.0), atol=2e-3)  # interpolated


def test_tilt_estimated_from_gyro_and_accelerometer() -> None:
    """No orientation reported: gyro integration + tilt correction (imu_mechanization)."""
    rng = np.random.default_rng(1)
    # At rest, tilted: levelled by the accelerometer's running mean from the start.
    est = GravityEstimator(time_constant=10.0)
    r = tilt_matrix(0.08, -0.12)
    for k in range(200):
        a = r.T @ [0.0, 0.0, G] + rng.normal(0, 0.02, 3)
        est.add(_imu(k * 0.01, rng.normal(0, 0.002, 3), a))
    np.testing.assert_allclose(est.tilt_at(1.99), (0.08, -0.12), atol=2e-3)
    # Rocking in pitch, 0.1 rad at 1 rad/s: the gyro follows it, the accelerometer keeps it level.
    est = GravityEstimator(time_constant=10.0)
    worst = 0.0
    for k in range(1000):
        t = k * 0.01
        pitch = 0.1 * math.sin(t)
        gyro = [0.0, 0.1 * math.cos(t), 0.0]
        est.add(_imu(t, gyro, tilt_matrix(0.0, pitch).T @ [0.0, 0.0, G]))
        if k % 50 == 49:
            roll_e, pitch_e = est.tilt_at(t)
            worst = max(worst, abs(pitch_e - pitch), abs(roll_e))
    assert worst < 3e-3, worst


def test_imu_mounting_rotation_and_virtual_messages() -> None:
    # IMU yawed 90° on the robot: its roll (about its x axis) is the robot's pitch.
    est = GravityEstimator(mount=se3.quat_to_matrix(se3.yaw_to_quat(math.pi / 2)))
    est.add(_imu(0.0, q=se3.from_rpy(0.1, 0.0, 0.0)))
    np.testing.assert_allclose(est.tilt_at(0.0), (0.0, 0.1), atol=1e-12)
    est = GravityEstimator()
    est.add(_imu(0.0, accel=(1.0, 0.0, 9.0), virtual=True))  # says nothing of the tilt
    assert est.tilt_at(0.0) is None and est.messages == 0


# ------------------------------------------------------------ the robot's own acceleration


def _drive(
    est: GravityEstimator,
    seconds: float,
    speed,
    yaw_rate: float,
    tilt: tuple[float, float] = (0.0, 0.0),
    matches: bool = True,
    match_noise: float = 0.0,
) -> list[tuple[float, float, float]]:
    """A robot with the body tilt ``tilt`` on flat ground, ``speed(t)`` forward (m/s) and a
    constant ``yaw_rate``: 100 Hz IMU (exact), a scan at 10 Hz levelled (the tilt asked)
    and then matched (its true pose, plus ``match_noise`` m of noise, given to the estimator).
    Returns (t, roll, pitch) per scan."""
    rng = np.random.default_rng(3)
    dt = 0.001
    t = np.arange(0.0, seconds + dt, dt)
    v = speed(t)
    a = np.gradient(v, dt)
    heading = yaw_rate * t
    step = 0.5 * (v[1:] + v[:-1]) * dt
    mid = 0.5 * (heading[1:] + heading[:-1])
    x = np.concatenate([[0.0], np.cumsum(step * np.cos(mid))])
    y = np.concatenate([[0.0], np.cumsum(step * np.sin(mid))])
    body = tilt_matrix(*tilt).T  # level frame → body frame
    out = []
    for k in range(0, len(t), 10):  # 100 Hz
        force = body @ [a[k], v[k] * yaw_rate, G]  # specific force: motion + gravity
        est.add(_imu(t[k], body @ [0.0, 0.0, yaw_rate], force))
        if k % 100 == 0:  # a scan
            out.append((t[k], *est.tilt_at(t[k])))
            if matches:
                noise = rng.normal(0.0, match_noise, 3) * [1.0, 1.0, 0.1]  # m, m, rad
                est.add_matched_pose(t[k], np.array([x[k], y[k], heading[k]]) + noise)
    return out


def _worst(rows: list[tuple[float, float, float]], after: float, truth=(0.0, 0.0)) -> float:
    return max(math.hypot(r - truth[0], p - truth[1]) for t, r, p in rows if t >= after)


@settings(max_examples=15, deadline=None)
@given(st.floats(0.2, 1.5), st.floats(-2.5, 2.5))
def test_turning_at_constant_speed_on_flat_ground_reads_no_tilt(v: float, w: float) -> None:
    rows = _drive(GravityEstimator(), 20.0, lambda t: np.full_like(t, v), w)
    # (the first scans, before two velocities are matched, see the turn as tilt)
    assert _worst(rows, 1.0) < math.radians(0.01), (_worst(rows, 1.0), v * w)


def test_noisy_matches_tilt_it_little() -> None:
    # 1 cm of noise per match: ~0.3 m/s² per acceleration; summed, the errors telescope
    rows = _drive(GravityEstimator(), 30.0, lambda t: np.full_like(t, 1.0), 2.0, match_noise=0.01)
    assert _worst(rows, 10.0) < math.radians(0.25), math.degrees(_worst(rows, 10.0))


def test_speeding_up_and_braking_reads_no_tilt() -> None:
    def speed(t):
        return 0.8 + 0.6 * np.sin(0.7 * t)  # ±0.42 m/s²: 2.5° if read as tilt

    rows = _drive(GravityEstimator(), 30.0, speed, 0.0)
    assert _worst(rows, 1.0) < math.radians(0.05)
    rows = _drive(GravityEstimator(compensate_motion=False), 30.0, speed, 0.0)
    assert _worst(rows, 1.0) > math.radians(0.5)  # the time constant alone does not do it


def test_without_the_motion_turns_are_not_taken_as_tilt() -> None:
    def speed(t):
        return np.full_like(t, 1.0)

    # no matches: the samples wait, then level only while the yaw rate is small
    rows = _drive(GravityEstimator(), 20.0, speed, 1.0, matches=False)
    assert _worst(rows, 0.0) < 1e-6
    old = GravityEstimator(compensate_motion=False, max_yaw_rate=math.inf, accel_tolerance=1.0)
    assert _worst(_drive(old, 20.0, speed, 1.0), 1.0) > math.radians(4.0)  # atan(1 / g): 5.8°


@settings(max_examples=15, deadline=None)
@given(st.floats(-0.2, 0.2), st.floats(-0.2, 0.2), st.floats(0.0, 1.2), st.floats(-2.0, 2.0))
def test_a_tilted_robot_reads_its_tilt_standing_or_turning(
    roll: float, pitch: float, v: float, w: float
) -> None:
    rows = _drive(GravityEstimator(), 20.0, lambda t: np.full_like(t, v), w, (roll, pitch))
    assert _worst(rows, 1.0, (roll, pitch)) < math.radians(0.01), _worst(rows, 1.0, (roll, pitch))
    standing = _drive(GravityEstimator(), 3.0, np.zeros_like, 0.0, (roll, pitch))
    assert _worst(standing, 0.0, (roll, pitch)) < 1e-6


# ----------------------------------------------------------------- a tilted scan in the room


def tilted_ranges(laser: np.ndarray, roll: float, pitch: float, angles: np.ndarray, segments):
    """What a scanner at ``laser`` (x, y, yaw), its scan plane tilted, measures: each beam
    meets the (vertical) walls at horizontal distance D along its horizontal direction, at
    range D / cos(elevation)."""
    n = len(angles)
    d = np.column_stack([np.cos(angles), np.sin(angles), np.zeros(n)]) @ tilt_matrix(roll, pitch).T
    horizontal = np.hypot(d[:, 0], d[:, 1])
    world = laser[2] + np.arctan2(d[:, 1], d[:, 0])
    dist = cast_rays(np.full(n, laser[0]), np.full(n, laser[1]), world, segments, 30.0)
    return dist / horizontal, dist


def test_tilted_scan_matches_right_only_when_levelled() -> None:
    segs = room_segments(0.025)
    grid = ProbabilityGrid.centered(0.05, np.array([4.0, 3.0]), 40)
    build_grid(grid, RangeDataInserter(), segs, survey_poses(20))
    truth = np.array([3.7, 2.6, 0.3])
    roll, pitch = 0.0, 0.15  # 8.6° nose up: ranges along x read 1.1 % long
    n = 360
    angles = -math.pi + 2 * math.pi / n * np.arange(n)
    ranges, dist = tilted_ranges(truth, roll, pitch, angles, segs)
    scan = LaserScan(10.0, "laser", -math.pi, 2 * math.pi / n, ranges, 0.1, 30.0)
    raw = scan_to_range_data(scan, np.zeros(3), 0.0, 30.0, 5.0)
    est = GravityEstimator()
    est.add(_imu(9.9, q=se3.from_rpy(roll, pitch, 1.0)))
    levelled = est.level(raw)
    # The ranges: levelled, each hit lies at its wall's horizontal distance.
    np.testing.assert_allclose(np.hypot(*levelled.hits.T), dist, rtol=1e-9)
    assert np.max(np.hypot(*raw.hits.T) / dist) > 1.01
    # The pose: a pure scan fit (no prior) from the truth.
    fit = LeastSquaresMatcher(LeastSquaresOptions(translation_weight=0.0, rotation_weight=0.0))
    good = fit.match(grid, levelled.hits, truth).pose
    bad = fit.match(grid, raw.hits, truth).pose
    # Measured: 0.3 mm / 0.000° levelled, 23 mm / 0.23° as scanned.
    assert math.hypot(*(good[:2] - truth[:2])) < 0.002
    assert abs(good[2] - truth[2]) < math.radians(0.05)
    assert math.hypot(*(bad[:2] - truth[:2])) > 0.01
    assert abs(bad[2] - truth[2]) > math.radians(0.1)


# ---------------------------------------------------------- mapping a pitched robot, end to end


class _Collect:
    def __init__(self) -> None:
        self.items: list = []

    def write(self, topic: str, message, log_time: float | None = None) -> None:
        self.items.append((topic, message, log_time))


def _pitched_office_log(out: Path, pitch: float, seconds: float):
    """The simulated office with the robot (scanner and IMU) pitched by ``pitch`` throughout;
    the IMU reports no orientation, only its rotated gyro and accelerometer readings."""
    cfg = SimConfig.model_validate({"duration": seconds})
    world = get_world("office")
    sink = _Collect()
    res = simulate(world, cfg, seed=2, sink=sink)
    t0 = cfg.clock.start_time
    tilt = tilt_matrix(0.0, pitch)
    rng = np.random.default_rng(7)
    out.mkdir(parents=True, exist_ok=True)
    with Ros2McapWriter(out / "sim.mcap") as w:
        for topic, msg, log_time in sink.items:
            if isinstance(msg, LaserScan):
                base = res.motion.pose_at(np.array([msg.stamp - t0]))[0]
                mount = tilt @ np.array([*cfg.lidar.offset[:2], 0.0])  # the scanner, tipped
                laser = np.array([*se2.transform_points(base, mount[None, :2])[0], base[2]])
                a = msg.angle_min + msg.angle_increment * np.arange(len(msg.ranges))
                r, dist = tilted_ranges(laser, 0.0, pitch, a, world.segments)
                r = r + rng.normal(0.0, cfg.lidar.range_noise, len(r))
                msg = replace(msg, ranges=np.where(np.isfinite(dist), r, np.inf).astype(np.float32))
            elif isinstance(msg, Imu):
                msg = replace(
                    msg,
                    angular_velocity=tilt.T @ msg.angular_velocity,
                    linear_acceleration=tilt.T @ msg.linear_acceleration,
                )
            w.write(topic, msg, log_time)
    return res.scan_truth


def test_mapping_a_pitched_robot_needs_gravity_alignment(tmp_path: Path) -> None:
    truth = _pitched_office_log(tmp_path / "sim", 0.15, 30.0)
    out = {}
    for on in (True, False):
        cfg = MapConfig.model_validate({"local_slam": {"use_imu_gravity_alignment": on}})
        r = map_log(tmp_path / "sim" / "sim.mcap", tmp_path / f"map_{on}", cfg)
        assert len(r.trajectory) == len(truth)
        out[on] = (float(np.sqrt(np.mean(ate(r.trajectory, truth, Alignment.SE2).trans ** 2))), r)
    rep = out[True][1].report["gravity_alignment"]
    assert rep["imu_topic"] == "/imu" and rep["imu_messages"] > 2000
    assert abs(rep["max_tilt_deg"] - math.degrees(0.15)) < 1.0
    assert out[False][1].report["gravity_alignment"] is None
    # Measured: 0.010 m levelled (0.013 m for the same run without any tilt), 0.034 m not.
    assert out[True][0] <= 0.02, out
    assert out[False][0] >= 2.0 * out[True][0], out
