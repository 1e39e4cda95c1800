"""The kidnapped robot: the truth jumps once, odometry, encoders and IMU do not see it."""

from __future__ import annotations

from collections import defaultdict

import numpy as np
import pytest

from surveyor.core import se2
from surveyor.core.config import load_config
from surveyor.core.errors import ConfigError
from surveyor.sim.config import SimConfig
from surveyor.sim.geometry import min_distance_to_segments, polyline_segments
from surveyor.sim.simulate import SimResult, simulate
from surveyor.sim.worlds import get_world

AT = 20.0


class ListSink:
    def __init__(self) -> None:
        self.by_topic: dict[str, list] = defaultdict(list)

    def write(self, topic, message, log_time=None) -> None:
        self.by_topic[topic].append(message)


def _kidnapped(
    world: str, kind: str = "diff_drive", **kidnap: object
) -> tuple[SimResult, ListSink]:
    cfg = SimConfig.model_validate(
        {"duration": 45.0, "robot": {"kind": kind}, "kidnap": {"at": AT, **kidnap}}
    )
    sink = ListSink()
    return simulate(get_world(world), cfg, seed=2, sink=sink), sink


@pytest.fixture(scope="module")
def office() -> tuple[SimResult, ListSink]:
    return _kidnapped("office")


def test_ground_truth_jumps_once_at_the_stamp(office) -> None:
    res, _ = office
    k = res.kidnap
    assert k is not None and k.time == pytest.approx(AT)
    assert k.distance > 10.0  # far away: another part of the office
    m = res.motion
    np.testing.assert_allclose(m.pose_at(np.array([k.time]))[0], k.after, atol=1e-12)
    just_before = m.pose_at(np.array([k.time - 1e-6]))[0]
    np.testing.assert_allclose(just_before[:2], k.before[:2], atol=1e-5)
    # the scans' ground truth (the TUM file) has exactly one step of that size, at the stamp
    gt = res.scan_truth.se2()
    steps = np.linalg.norm(np.diff(gt[:, :2], axis=0), axis=1)
    i = int(np.argmax(steps))
    assert steps[i] == pytest.approx(k.distance, abs=0.15)
    assert res.scan_truth.stamps[i + 1] - res.config.clock.start_time == pytest.approx(AT)
    assert np.sort(steps)[-2] < 0.15  # no other jump: 1 m/s at 10 Hz
    # the default target lies on the route, facing along it
    route = polyline_segments(get_world("office").route, closed=True)
    assert min_distance_to_segments(k.after[None, :2], route)[0] < 1e-9


def test_odometry_does_not_see_the_jump(office) -> None:
    res, sink = office
    k = res.kidnap
    odo = res.odometry.se2()
    t = res.odometry.stamps - res.config.clock.start_time
    steps = np.linalg.norm(np.diff(odo[:, :2], axis=0), axis=1)
    assert steps.max() < 1.1 * res.config.robot.speed / res.config.odometry.rate
    # odometry over [at - 1, at + 1] is the true motion without the teleport
    i0, i1 = np.searchsorted(t, [AT - 1.0, AT + 1.0])
    m = res.motion
    before = se2.between(m.pose_at(t[i0 : i0 + 1])[0], k.before)
    after = se2.between(k.after, m.pose_at(t[i1 : i1 + 1])[0])
    true_rel = se2.compose(before, after)
    odo_rel = se2.between(odo[i0], odo[i1])
    assert np.linalg.norm(true_rel[:2] - odo_rel[:2]) < 0.05
    assert abs(se2.wrap_angle(true_rel[2] - odo_rel[2])) < 0.02
    # encoders count on smoothly through the stamp
    ticks = np.array([(w.left_ticks, w.right_ticks) for w in sink.by_topic["/wheel_ticks"]])
    assert np.abs(np.diff(ticks, axis=0)).max() < 2 * 2048 / (2 * np.pi * 0.1) / 50
    # and the IMU reads no impulse: its acceleration stays within the robot's limits
    acc = np.array([m_.linear_acceleration[:2] for m_ in sink.by_topic["/imu"]])
    assert np.abs(acc[:, 0]).max() < res.config.robot.max_accel + 0.15


def test_the_robot_drives_on_along_the_route_from_the_new_place(office) -> None:
    res, _ = office
    k = res.kidnap
    m = res.motion
    later = m.t > k.time + 3.0
    route = polyline_segments(get_world("office").route, closed=True)
    assert min_distance_to_segments(m.pose[later, :2], route).max() < 0.35
    assert m.distance[-1] > 0.9 * (res.duration - 5.0) * res.config.robot.speed
    assert res.min_wall_clearance > 0.3 and res.warnings == []


def test_kidnap_to_a_given_pose() -> None:
    res, _ = _kidnapped("office", to=[26.0, 10.2, 3.0])
    k = res.kidnap
    np.testing.assert_allclose(k.after, [26.0, 10.2, 3.0])
    np.testing.assert_allclose(res.motion.pose_at(np.array([k.time]))[0], k.after)
    route = polyline_segments(get_world("office").route, closed=True)
    last = res.motion.pose[res.motion.t > k.time + 8.0, :2]
    assert min_distance_to_segments(last, route).max() < 0.35
    assert res.min_wall_clearance > 0.3


def test_ackermann_kidnap_stays_on_its_car_route() -> None:
    res, _ = _kidnapped("office", kind="ackermann")
    assert res.car_route and res.kidnap.distance > 10.0
    assert res.min_wall_clearance > 0.3 and res.warnings == []


def test_without_a_kidnap_nothing_changes() -> None:
    cfg = SimConfig.model_validate({"duration": 10.0, "lidar": {"enabled": False}})
    res = simulate(get_world("office"), cfg, seed=2)
    assert res.kidnap is None
    steps = np.linalg.norm(np.diff(res.motion.pose[:, :2], axis=0), axis=1)
    assert steps.max() < 0.01


def test_kidnap_config() -> None:
    cfg = load_config(SimConfig, overrides=["kidnap.at=40", "kidnap.to=[1, 2, 0.5]"])
    assert cfg.kidnap is not None and cfg.kidnap.at == 40 and cfg.kidnap.to == (1.0, 2.0, 0.5)
    assert load_config(SimConfig).kidnap is None
    with pytest.raises(ConfigError):
        load_config(SimConfig, overrides=["kidnap.at=40", "duration=30"])
    with pytest.raises(ConfigError):
        load_config(SimConfig, overrides=["kidnap.to=[1, 2, 0]"])  # no time
