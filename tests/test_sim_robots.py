"""Worlds and robots: routes are drivable, the robot follows them, Ackermann limits hold."""

from __future__ import annotations

import math

import numpy as np
import pytest

from surveyor.core.errors import ConfigError
from surveyor.sim.config import RobotConfig
from surveyor.sim.robots import drive
from surveyor.sim.route import route_path
from surveyor.sim.worlds import get_world, list_worlds


def _wall_distance(segments: np.ndarray, pts: np.ndarray) -> np.ndarray:
    a = segments[:, :2]
    ab = segments[:, 2:] - a
    u = np.clip(((pts[:, None] - a) * ab).sum(-1) / (ab * ab).sum(-1), 0, 1)
    return np.linalg.norm(a + u[..., None] * ab - pts[:, None], axis=-1).min(1)


def test_worlds_are_listed_and_unknown_names_fail() -> None:
    assert {"office", "corridor", "loop"} <= set(list_worlds())
    with pytest.raises(ConfigError, match="unknown world"):
        get_world("moon")


@pytest.mark.parametrize("name", ["office", "corridor", "loop"])
def test_world_routes_stay_clear_of_walls(name: str) -> None:
    w = get_world(name)
    assert w.segments.shape[1] == 4 and w.closed
    path = route_path(w)
    dense = np.vstack(
        [
            np.linspace(a, b, max(2, int(np.linalg.norm(b - a) / 0.05)))
            for a, b in zip(path.points[:-1], path.points[1:], strict=True)
        ]
    )
    assert _wall_distance(w.segments, dense).min() > 0.5
    xmin, ymin, xmax, ymax = w.bounds
    assert (dense[:, 0] > xmin).all() and (dense[:, 0] < xmax).all()
    assert (dense[:, 1] > ymin).all() and (dense[:, 1] < ymax).all()


def test_office_car_route_stays_clear_of_walls() -> None:
    w = get_world("office")
    car = w.for_robot("ackermann")
    assert car is not w and w.for_robot("diff_drive") is w
    np.testing.assert_array_equal(car.segments, w.segments)  # the same walls, another route
    path = route_path(car)
    assert path.length == pytest.approx(car.laps * car.route_length())
    assert _wall_distance(w.segments, path.points).min() > 0.45
    # no corner: the heading changes by a few degrees per 0.2 m step at most
    d = np.diff(np.vstack([car.route, car.route[:1]]), axis=0)
    turn = np.abs(np.diff(np.unwrap(np.arctan2(d[:, 1], d[:, 0]))))
    assert turn.max() < 0.1


def test_ackermann_drives_the_office_clear_of_walls() -> None:
    w = get_world("office")
    cfg = RobotConfig(kind="ackermann")
    car = w.for_robot(cfg.kind)
    m = drive(route_path(car), car.start_pose, cfg)
    # the whole run, checked at every integration step (ground truth, not the route)
    assert _wall_distance(w.segments, m.pose[:, :2]).min() > 0.2
    assert m.distance[-1] == pytest.approx(car.laps * car.route_length(), rel=0.03)
    assert np.abs(m.steer).max() < cfg.max_steering  # drivable: the steering never saturates
    gaps = np.linalg.norm(car.route[:, None, :] - m.pose[None, ::10, :2], axis=-1).min(axis=1)
    assert gaps.max() < 0.3


def test_world_sizes_match_their_description() -> None:
    def extent(n: str) -> tuple[float, float]:
        b = get_world(n).bounds
        return b[2] - b[0], b[3] - b[1]

    assert extent("office") == (30.0, 20.0)
    assert extent("corridor")[0] >= 60.0
    assert min(extent("loop")) >= 40.0


@pytest.mark.parametrize("name", ["office", "corridor", "loop"])
def test_diff_drive_visits_every_waypoint_without_touching_walls(name: str) -> None:
    w = get_world(name)
    m = drive(route_path(w), w.start_pose, RobotConfig())
    gaps = np.linalg.norm(w.route[:, None, :] - m.pose[None, :, :2], axis=-1).min(axis=1)
    assert gaps.max() < 0.3, f"waypoint missed by {gaps.max():.2f} m"
    assert _wall_distance(w.segments, m.pose[::5, :2]).min() > 0.3
    # it drives the whole route (laps included) and stops at the end
    assert m.distance[-1] == pytest.approx(w.laps * w.route_length(), rel=0.03)
    assert m.v[-1] == 0.0
    assert np.abs(m.v).max() <= RobotConfig().speed + 1e-9
    assert np.abs(m.w).max() <= RobotConfig().max_yaw_rate + 1e-9


def test_loop_route_revisits_its_start() -> None:
    w = get_world("loop")
    m = drive(route_path(w), w.start_pose, RobotConfig())
    start = m.pose[0, :2]
    d = np.linalg.norm(m.pose[:, :2] - start, axis=1)
    # far away half-way, back near the start later (a loop to close)
    assert d.max() > 25.0
    back = np.flatnonzero((d < 0.3) & (m.t > 0.5 * m.duration))
    assert len(back) > 0


def test_exact_poses_between_integration_steps() -> None:
    w = get_world("office")
    m = drive(route_path(w), w.start_pose, RobotConfig())
    np.testing.assert_allclose(m.pose_at(m.t[100:110]), m.pose[100:110], atol=1e-12)
    mid = m.pose_at(m.t[500:510] + 0.5 * m.dt)
    assert np.all(np.linalg.norm(mid[:, :2] - m.pose[500:510, :2], axis=1) <= m.v[500:510] * m.dt)


def test_ackermann_respects_steering_limit_and_rate() -> None:
    cfg = RobotConfig(kind="ackermann", max_steering=0.2, max_steering_rate=0.5, speed=1.5)
    w = get_world("loop")
    m = drive(route_path(w), w.start_pose, cfg, duration=60.0)
    assert np.abs(m.steer).max() <= 0.2 + 1e-12
    assert np.isclose(np.abs(m.steer).max(), 0.2)  # the 4 m corners need more: the limit binds
    assert np.abs(np.diff(m.steer)).max() <= 0.5 * m.dt + 1e-12
    # the path itself never curves tighter than the steering limit allows
    moving = m.v[:-1] > 0.05
    curvature = np.abs(m.w[:-1][moving] / m.v[:-1][moving])
    assert curvature.max() <= math.tan(0.2) / cfg.wheelbase + 1e-9
    assert m.duration == pytest.approx(60.0)


def test_duration_stops_or_holds() -> None:
    w = get_world("office")
    short = drive(route_path(w, 30.0), w.start_pose, RobotConfig(), duration=10.0)
    assert short.duration == pytest.approx(10.0)
    assert short.distance[-1] < 10.0
    # an open route ends; with a longer duration the robot waits there
    w.closed = False
    held = drive(route_path(w), w.start_pose, RobotConfig(), duration=200.0)
    assert held.duration == pytest.approx(200.0)
    assert np.all(held.v[held.t > 190.0] == 0.0)
