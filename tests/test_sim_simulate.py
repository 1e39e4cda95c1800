"""The whole simulator: reproducibility, drifting odometry, clocks, IMU/GPS/encoder physics."""

from __future__ import annotations

from collections import defaultdict
from pathlib import Path

import numpy as np
import pymap3d
import pytest

from surveyor.core import se2
from surveyor.core.config import load_config
from surveyor.core.errors import ConfigError
from surveyor.io.ros2_mcap_writer import Ros2McapWriter
from surveyor.sim.config import SimConfig
from surveyor.sim.simulate import SimResult, odometry_in_map, simulate
from surveyor.sim.worlds import get_world


class ListSink:
    def __init__(self) -> None:
        self.by_topic: dict[str, list] = defaultdict(list)
        self.log_times: dict[str, list[float]] = defaultdict(list)
        self.order: list[float] = []

    def write(self, topic, message, log_time=None) -> None:
        self.by_topic[topic].append(message)
        self.log_times[topic].append(log_time)
        self.order.append(log_time)


def _cfg(**sections: object) -> SimConfig:
    return SimConfig.model_validate(sections)


@pytest.fixture(scope="module")
def office() -> tuple[SimResult, ListSink]:
    sink = ListSink()
    res = simulate(get_world("office"), SimConfig(), seed=5, sink=sink)
    return res, sink


def test_default_office_run(office) -> None:
    res, sink = office
    assert 100.0 < res.duration < 180.0
    assert res.path_length > 100.0
    assert res.warnings == []
    c = res.counts
    assert c["/scan"] == len(res.scan_truth) == int(res.duration * 10) + 1
    assert c["/odom"] == c["/tf"] == c["/wheel_ticks"] == int(res.duration * 50) + 1
    assert c["/imu"] == int(res.duration * 100) + 1
    assert c["/tf_static"] == 1 and "/gps/fix" not in c
    assert np.all(np.diff(sink.order) >= 0), "messages must be handed over in time order"
    assert len(sink.by_topic["/scan"][0].ranges) == 360


def test_same_seed_same_log_different_seed_different_log(tmp_path: Path) -> None:
    cfg = _cfg(duration=8.0, gps={"enabled": True})
    world = get_world("loop")
    files = []
    for name, seed in [("a", 3), ("b", 3), ("c", 4)]:
        path = tmp_path / f"{name}.mcap"
        with Ros2McapWriter(path) as w:
            res = simulate(world, cfg, seed=seed, sink=w)
        files.append((path.read_bytes(), res))
    (a, ra), (b, rb), (c, rc) = files
    assert a == b
    np.testing.assert_array_equal(ra.scan_truth.positions, rb.scan_truth.positions)
    assert a != c
    # the noise differs, the truth does not: it depends on the route only
    np.testing.assert_array_equal(ra.scan_truth.positions, rc.scan_truth.positions)


def _odometry_rmse(res: SimResult) -> tuple[float, float]:
    """(RMSE, endpoint error) of odometry vs truth, odometry anchored at the start pose."""
    est = odometry_in_map(res)
    gt = res.motion.pose_at(res.odometry.stamps - res.config.clock.start_time)
    err = np.linalg.norm(est[:, :2] - gt[:, :2], axis=1)
    return float(np.sqrt(np.mean(err**2))), float(err[-1])


@pytest.mark.parametrize("kind", ["diff_drive", "ackermann"])
def test_odometry_drifts_more_with_more_noise(kind: str) -> None:
    world = get_world("loop")
    base = {"lidar": {"enabled": False}, "imu": {"enabled": False}, "duration": 60.0}
    exact = {
        "wheel_scale_error": (0.0, 0.0),
        "wheel_bias": (0.0, 0.0),
        "wheel_noise": 0.0,
        "speed_scale_error": 0.0,
        "speed_bias": 0.0,
        "speed_noise": 0.0,
        "steering_bias": 0.0,
        "steering_noise": 0.0,
    }
    default = SimConfig().odometry
    loud = {
        "wheel_scale_error": tuple(5 * v for v in default.wheel_scale_error),
        "wheel_bias": tuple(5 * v for v in default.wheel_bias),
        "wheel_noise": 5 * default.wheel_noise,
        "speed_scale_error": 5 * default.speed_scale_error,
        "speed_noise": 5 * default.speed_noise,
        "steering_bias": 5 * default.steering_bias,
        "steering_noise": 5 * default.steering_noise,
    }
    robot = {"kind": kind}
    rmse = {}
    for name, odo in [("exact", exact), ("default", {}), ("loud", loud)]:
        res = simulate(world, _cfg(**base, robot=robot, odometry=odo), seed=1)
        rmse[name] = _odometry_rmse(res)
    # noise-free odometry is nearly exact: differential drive integrates exact wheel travel (as
    # one arc per 20 ms interval, where the robot drove four 5 ms arcs),
    # Ackermann holds the steering reading over each 20 ms interval
    assert rmse["exact"][0] < (1e-4 if kind == "diff_drive" else 0.05)
    assert rmse["default"][0] > 0.05 and rmse["default"][1] > 0.05
    assert rmse["loud"][0] > 3 * rmse["default"][0]


def test_wheel_ticks_count_the_distance(office) -> None:
    res, sink = office
    cfg = res.config
    last = sink.by_topic["/wheel_ticks"][-1]
    per_metre = cfg.odometry.ticks_per_rev / (2 * np.pi * cfg.robot.wheel_radius)
    travelled = 0.5 * (last.left_ticks + last.right_ticks) / per_metre
    scale = 1 + np.mean(cfg.odometry.wheel_scale_error)
    assert travelled == pytest.approx(res.path_length * scale, rel=0.01)
    assert all(isinstance(m.left_ticks, int) for m in sink.by_topic["/wheel_ticks"][:5])


def test_ackermann_wheel_state_reports_speed_and_steering() -> None:
    sink = ListSink()
    cfg = _cfg(robot={"kind": "ackermann"}, duration=40.0, lidar={"enabled": False})
    res = simulate(get_world("loop"), cfg, seed=0, sink=sink)
    ws = sink.by_topic["/wheel_state"]
    assert "/wheel_ticks" not in sink.by_topic and len(ws) == res.counts["/odom"]
    t = np.array([m.stamp for m in ws]) - cfg.clock.start_time
    speed = np.array([m.speed for m in ws])
    steer = np.array([m.steering for m in ws])
    true_steer = res.motion.sample(res.motion.steer, t)
    assert np.abs(steer - true_steer - cfg.odometry.steering_bias).max() < 5 * 0.005
    moving = t > 5.0
    assert np.abs(speed[moving] - res.motion.sample(res.motion.v, t)[moving]).mean() < 0.05


def test_clock_offsets_shift_header_stamps_only() -> None:
    offsets = {"lidar": 0.05, "imu": -0.02, "odometry": 0.011, "wheels": 0.3, "gps": -0.4}
    cfg = _cfg(duration=5.0, clock={"offsets": offsets}, gps={"enabled": True})
    sink = ListSink()
    res = simulate(get_world("office"), cfg, seed=0, sink=sink)
    for topic, key in [
        ("/scan", "lidar"),
        ("/imu", "imu"),
        ("/odom", "odometry"),
        ("/wheel_ticks", "wheels"),
        ("/gps/fix", "gps"),
    ]:
        stamps = np.array([m.stamp for m in sink.by_topic[topic]])
        log = np.array(sink.log_times[topic])
        np.testing.assert_allclose(stamps - log, offsets[key], atol=1e-6)
    tf_stamps = np.array([m[0].stamp for m in sink.by_topic["/tf"]])
    np.testing.assert_allclose(tf_stamps - np.array(sink.log_times["/tf"]), 0.011, atol=1e-6)
    # ground truth is on the true clock: the log times of the scans
    np.testing.assert_allclose(res.scan_truth.stamps, sink.log_times["/scan"], atol=1e-9)


def test_imu_matches_the_acceleration_of_the_true_path() -> None:
    quiet = {"gyro_noise": 0.0, "gyro_bias": (0, 0, 0), "accel_noise": 0.0, "accel_bias": (0, 0, 0)}
    cfg = _cfg(duration=60.0, imu=quiet | {"rate": 200.0}, lidar={"enabled": False})
    sink = ListSink()
    res = simulate(get_world("loop"), cfg, seed=0, sink=sink)
    imu = sink.by_topic["/imu"]
    acc = np.array([m.linear_acceleration for m in imu])
    gyro = np.array([m.angular_velocity for m in imu])
    np.testing.assert_allclose(acc[:, 2], 9.80665)
    # second difference of the true positions, rotated into the body frame, smoothed over 0.5 s
    t = np.array([m.stamp for m in imu]) - cfg.clock.start_time
    p = res.motion.pose_at(t)
    dt = 1.0 / 200.0  # not from the stamps: 1.7e9 s floats resolve only 0.24 us
    a_world = np.gradient(np.gradient(p[:, :2], dt, axis=0), dt, axis=0)
    c, s = np.cos(p[:, 2]), np.sin(p[:, 2])
    a_body = np.column_stack(
        [c * a_world[:, 0] + s * a_world[:, 1], -s * a_world[:, 0] + c * a_world[:, 1]]
    )
    k = np.ones(100) / 100
    smooth = lambda x: np.convolve(x, k, mode="valid")  # noqa: E731
    for axis in (0, 1):
        diff = smooth(acc[:, axis]) - smooth(a_body[:, axis])
        assert np.abs(diff[10:-10]).max() < 0.05
    assert np.abs(acc[:, 1]).max() > 0.2  # the corners are there
    yaw = np.unwrap(p[:, 2])
    np.testing.assert_allclose(np.cumsum(gyro[:-1, 2]) * dt, yaw[1:] - yaw[0], atol=1e-6)


def test_imu_biases_and_noise() -> None:
    cfg = _cfg(duration=30.0, lidar={"enabled": False})
    sink = ListSink()
    res = simulate(get_world("corridor"), cfg, seed=0, sink=sink)
    imu = sink.by_topic["/imu"]
    t = np.array([m.stamp for m in imu]) - cfg.clock.start_time
    gyro = np.array([m.angular_velocity for m in imu])
    resid = gyro[:, 2] - res.motion.sample(res.motion.w, t)
    assert resid.mean() == pytest.approx(cfg.imu.gyro_bias[2], abs=4 * 0.002 / np.sqrt(len(t)))
    assert resid.std() == pytest.approx(cfg.imu.gyro_noise, rel=0.1)
    assert imu[0].orientation is None


def test_gps_fixes_around_the_origin_with_noise_and_outages() -> None:
    gps = {"enabled": True, "heading": 0.7, "outages": [(10.0, 20.0)], "horizontal_noise": 0.5}
    cfg = _cfg(duration=40.0, gps=gps, lidar={"enabled": False})
    sink = ListSink()
    res = simulate(get_world("loop"), cfg, seed=0, sink=sink)
    fixes = sink.by_topic["/gps/fix"]
    t = np.array([m.stamp for m in fixes]) - cfg.clock.start_time
    assert not np.any((t >= 10.0) & (t <= 20.0))
    assert len(fixes) == int(40 * 5) + 1 - int(10 * 5) - 1
    lat0, lon0, h0 = cfg.gps.origin
    lat = np.array([m.latitude for m in fixes])
    lon = np.array([m.longitude for m in fixes])
    alt = np.array([m.altitude for m in fixes])
    e, n, _ = pymap3d.geodetic2enu(lat, lon, alt, lat0, lon0, h0)
    xy = res.motion.pose_at(t)[:, :2]
    c, s = np.cos(0.7), np.sin(0.7)
    true_en = np.column_stack([c * xy[:, 0] - s * xy[:, 1], s * xy[:, 0] + c * xy[:, 1]])
    err = np.column_stack([e, n]) - true_en
    assert np.abs(err.mean(axis=0)).max() < 0.15
    assert err.std(axis=0) == pytest.approx([0.5, 0.5], rel=0.2)
    assert fixes[0].covariance[0, 0] == pytest.approx(0.25)


def test_static_transforms_and_odom_tf(office) -> None:
    res, sink = office
    static = sink.by_topic["/tf_static"][0]
    children = {t.child: t for t in static}
    assert set(children) == {"laser", "imu"}
    np.testing.assert_allclose(children["laser"].translation[:2], res.config.lidar.offset[:2])
    assert all(t.static and t.parent == "base_link" for t in static)
    tf = sink.by_topic["/tf"][100][0]
    odom = sink.by_topic["/odom"][100]
    assert (tf.parent, tf.child) == ("odom", "base_link")
    np.testing.assert_array_equal(tf.translation, odom.position)


def test_odometry_starts_at_zero_and_ground_truth_starts_on_route(office) -> None:
    res, sink = office
    first = sink.by_topic["/odom"][0]
    np.testing.assert_array_equal(first.position, 0.0)
    world = get_world("office")
    np.testing.assert_allclose(res.scan_truth.se2()[0], world.start_pose)
    # odometry stays near the truth for a while: it drifts, it does not jump
    rel = se2.between(world.start_pose, res.motion.pose_at(np.array([10.0])))[0]
    odo = sink.by_topic["/odom"][500].pose2d
    assert np.linalg.norm(rel[:2] - odo[:2]) < 0.2


def test_config_overrides_and_unknown_keys() -> None:
    cfg = load_config(SimConfig, overrides=["lidar.beams=90", "clock.offsets.imu=0.1"])
    assert cfg.lidar.beams == 90 and cfg.clock.offsets.imu == 0.1
    with pytest.raises(ConfigError):
        load_config(SimConfig, overrides=["lidar.beems=90"])
    with pytest.raises(ConfigError):
        load_config(SimConfig, overrides=["lidar.min_range=40"])
    sink = ListSink()
    simulate(get_world("corridor"), cfg.model_copy(update={"duration": 1.0}), sink=sink)
    assert len(sink.by_topic["/scan"][0].ranges) == 90


def test_ackermann_on_a_route_too_tight_for_it_warns() -> None:
    cfg = _cfg(robot={"kind": "ackermann"}, lidar={"enabled": False}, imu={"enabled": False})
    world = get_world("office")
    world.car_route = None  # the office route turns on the spot
    res = simulate(world, cfg.model_copy(update={"duration": 60.0}), seed=0)
    assert not res.car_route
    assert res.min_wall_clearance < 0.25
    assert any("wall" in w for w in res.warnings)
