"""Regulated Pure Pursuit on a simulated bicycle: circle tracking, limits, regulation, reverse
segments and cusps, collision stop."""

from __future__ import annotations

import numpy as np
import pytest

from surveyor.navigation.control_types import (
    AckermannLimits,
    direction_runs,
    distance_to_polyline,
    point_pose_cost,
    rollout,
)
from surveyor.navigation.costmap import LETHAL, Costmap
from surveyor.navigation.pure_pursuit import PurePursuitOptions, RegulatedPurePursuit

LIMITS = AckermannLimits(
    wheelbase=1.0, max_speed=1.5, max_steering=0.5, max_steering_rate=1.0, max_accel=1.0
)
DT = 0.05


def _free() -> Costmap:
    return Costmap.empty(30.0, 30.0, 0.05, (-15.0, -15.0))


def _circle(radius: float, n: int = 400) -> np.ndarray:
    a = np.linspace(-np.pi / 2, 1.5 * np.pi, n)  # starts at (0, -R) heading +x, counter-clockwise
    return np.column_stack([radius * np.cos(a), radius * np.sin(a)])


def _run(ctl: RegulatedPurePursuit, start: np.ndarray, steps: int):
    """Closed loop on a perfect bicycle (rear-axle reference); poses and results."""
    pose, speed = start.astype(float), 0.0
    poses, results = [pose], []
    for _ in range(steps):
        res = ctl.compute(pose, speed)
        results.append(res)
        speed, steering = res.command.speed, res.command.steering
        w = speed * np.tan(steering) / LIMITS.wheelbase
        pose = rollout(pose, [speed], [w], [DT])[0, 0]
        poses.append(pose)
        if res.status == "arrived" and speed == 0.0:
            break
    return np.array(poses), results


def test_tracks_a_circle_wider_than_the_turning_radius() -> None:
    radius = 4.0
    assert radius > LIMITS.min_turning_radius  # 1.83 m
    ctl = RegulatedPurePursuit(LIMITS, point_pose_cost(_free()))
    ctl.set_plan(_circle(radius))
    poses, results = _run(ctl, np.array([0.0, -radius + 0.3, 0.0]), 800)
    err = np.abs(np.hypot(poses[:, 0], poses[:, 1]) - radius)
    assert err[len(err) // 4 :].max() < 0.1  # bounded cross-track error once converged
    steer = np.array([r.command.steering for r in results])
    assert np.abs(steer).max() <= LIMITS.max_steering + 1e-12
    assert (np.abs(np.diff(steer)) <= LIMITS.max_steering_rate * DT + 1e-9).all()
    assert results[-1].status == "arrived"
    speed = np.array([r.command.speed for r in results])
    assert (np.abs(np.diff(np.r_[0.0, speed])) <= LIMITS.max_accel * DT + 1e-9).all()


def test_never_steers_beyond_the_lock_on_a_too_tight_circle() -> None:
    ctl = RegulatedPurePursuit(LIMITS, point_pose_cost(_free()))
    ctl.set_plan(_circle(1.0))  # tighter than the 1.83 m minimum radius
    poses, results = _run(ctl, np.array([0.0, -1.0, 0.0]), 300)
    steer = np.array([r.command.steering for r in results])
    assert np.abs(steer).max() <= LIMITS.max_steering + 1e-12
    assert np.isclose(np.abs(steer).max(), LIMITS.max_steering)  # it did ask for full lock
    assert (np.abs(np.array([r.curvature for r in results])) > 1 / 1.83).any()


def test_curvature_regulation_slows_on_tight_arcs() -> None:
    opts = PurePursuitOptions(desired_speed=1.0, regulated_min_radius=6.0)
    tight = RegulatedPurePursuit(LIMITS, point_pose_cost(_free()), opts)
    tight.set_plan(_circle(3.0))
    _, res_tight = _run(tight, np.array([0.0, -3.0, 0.0]), 200)
    wide = RegulatedPurePursuit(LIMITS, point_pose_cost(_free()), opts)
    wide.set_plan(_circle(12.0))
    _, res_wide = _run(wide, np.array([0.0, -12.0, 0.0]), 200)
    v_tight = np.mean([r.command.speed for r in res_tight[100:]])
    v_wide = np.mean([r.command.speed for r in res_wide[100:]])
    assert v_wide > 0.95
    assert 0.4 < v_tight < 0.6  # about radius / min radius = 0.5


def test_proximity_regulation_slows_near_obstacles() -> None:
    plan = np.column_stack([np.linspace(0, 10, 101), np.zeros(101)])
    near = _free()
    near.costs[:] = 128  # inflation cost everywhere: an obstacle about 0.52 m away
    speeds = []
    for cm in (_free(), near):
        ctl = RegulatedPurePursuit(
            LIMITS, point_pose_cost(cm), PurePursuitOptions(desired_speed=1.0)
        )
        ctl.set_plan(plan)
        _, res = _run(ctl, np.zeros(3), 60)
        speeds.append(res[-1].command.speed)
    assert speeds[0] > 0.95
    assert speeds[1] < 0.9 * speeds[0]
    assert speeds[1] >= PurePursuitOptions().min_regulated_speed - 1e-9


def test_stops_before_a_wall_across_the_plan() -> None:
    cm = _free()
    ix, iy = cm.world_to_cell(np.array([[5.0, -2.0]]))[0]
    cm.costs[iy : iy + 80, ix : ix + 4] = LETHAL
    cost = point_pose_cost(cm)
    ctl = RegulatedPurePursuit(LIMITS, cost)
    ctl.set_plan(np.column_stack([np.linspace(0, 10, 101), np.zeros(101)]))
    poses, results = _run(ctl, np.zeros(3), 400)
    assert (cost(poses) < LETHAL).all()
    assert poses[:, 0].max() < 5.0
    assert poses[-1, 0] > 4.0
    assert results[-1].status == "collision_ahead"
    assert results[-1].command.speed == 0.0


def test_follows_a_reverse_segment_and_switches_at_the_cusp() -> None:
    fwd = np.column_stack([np.linspace(0, 4, 41), np.zeros(41)])
    a = np.linspace(0, np.pi / 3, 30)[1:]
    back = np.column_stack([4.0 - 3.0 * np.sin(a), 3.0 * (1 - np.cos(a))])  # reversing, curving
    plan = np.vstack([fwd, back])
    flags = np.r_[np.ones(len(fwd)), -np.ones(len(back))]
    ctl = RegulatedPurePursuit(LIMITS, point_pose_cost(_free()))
    ctl.set_plan(plan, flags)
    poses, results = _run(ctl, np.zeros(3), 800)
    assert results[-1].status == "arrived"
    assert np.hypot(*(poses[-1, :2] - plan[-1])) < 0.15
    runs = np.array([r.run for r in results])
    speed = np.array([r.command.speed for r in results])
    assert (speed[runs == 0] >= 0).all()
    # After the cusp it brakes through zero within max_accel, then only reverses.
    brake = int(np.ceil(speed[runs == 1][0] / (LIMITS.max_accel * DT)))
    assert (speed[runs == 1][brake:] <= 0).all()
    assert (speed[runs == 1] < -0.2).any()  # really drove backwards
    assert poses[:, 0].max() > 3.85  # reached the cusp before reversing
    assert distance_to_polyline(poses[:, :2], plan).max() < 0.2
    assert abs(poses[-1, 2] + np.pi / 3) < 0.15  # backed along the arc: nose turned right


def test_direction_runs_split_at_cusps() -> None:
    starts, signs = direction_runs([1, 1, 1, -1, -1, 1], 6)
    assert starts.tolist() == [0, 2, 4, 5] and signs.tolist() == [1, -1, 1]
    starts, signs = direction_runs([1, -1, -1], 3)  # flag 0 is not used
    assert starts.tolist() == [0, 2] and signs.tolist() == [-1]
    with pytest.raises(ValueError):
        direction_runs([1, 0, 1], 3)
    with pytest.raises(ValueError):
        direction_runs([1, 1], 3)
