"""DWB local controller: following plans on a simulated unicycle, stopping at walls, limits."""

from __future__ import annotations

import time

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from surveyor.navigation.control_types import (
    DiffDriveLimits,
    VelocityCommand,
    distance_to_polyline,
    point_pose_cost,
    rollout,
)
from surveyor.navigation.costmap import LETHAL, Costmap
from surveyor.navigation.dwb import DwbController, DwbOptions
from surveyor.navigation.goal_checker import GoalChecker

LIMITS = DiffDriveLimits(max_v=0.5, min_v=-0.2, max_w=1.5, acc_lim_v=2.5, acc_lim_w=3.2)
DT = 0.1


def _free(size: float = 12.0) -> Costmap:
    return Costmap.empty(size, size, 0.05, (-2.0, -6.0))


def _line(a: tuple[float, float], b: tuple[float, float], step: float = 0.05) -> np.ndarray:
    n = int(np.ceil(np.hypot(b[0] - a[0], b[1] - a[1]) / step))
    t = np.linspace(0.0, 1.0, n + 1)[:, None]
    return np.asarray(a) + t * (np.asarray(b) - np.asarray(a))


def _drive(costmap: Costmap, plan: np.ndarray, start: np.ndarray, steps: int = 300):
    """Run the controller in closed loop on a perfect unicycle; poses, commands, goal reached."""
    cost = point_pose_cost(costmap)
    ctl = DwbController(LIMITS, cost, DwbOptions(control_period=DT))
    ctl.set_plan(plan)
    checker = GoalChecker(xy_tolerance=0.1, yaw_tolerance=np.pi)
    pose, vel = start.astype(float), VelocityCommand(0.0, 0.0)
    poses, cmds = [pose], []
    reached = False
    for _ in range(steps):
        res = ctl.compute(pose, vel)
        vel = res.command
        cmds.append((vel.v, vel.w))
        pose = rollout(pose, [vel.v], [vel.w], [DT])[0, 0]
        poses.append(pose)
        if checker.is_reached(pose, np.array([*plan[-1], 0.0])):
            reached = True
            break
    return np.array(poses), np.array(cmds), reached, cost


def test_follows_a_straight_plan_to_the_goal() -> None:
    plan = _line((0.0, 0.0), (4.0, 0.0))
    poses, cmds, reached, cost = _drive(_free(), plan, np.array([0.0, 0.2, 0.3]))
    assert reached
    assert np.abs(poses[len(poses) // 2 :, 1]).max() < 0.05  # converged onto the line
    assert (cost(poses) < LETHAL).all()
    assert cmds[:, 0].max() > 0.45  # cruises near max_v


def test_follows_an_l_shaped_plan_without_collision() -> None:
    cm = _free()
    # A wall just outside the L's inner corner: cutting it would collide.
    ix, iy = cm.world_to_cell(np.array([[3.3, 0.3]]))[0]
    cm.costs[iy : iy + 60, ix : ix + 40] = LETHAL
    plan = np.vstack([_line((0.0, 0.0), (3.0, 0.0)), _line((3.0, 0.0), (3.0, 3.0))[1:]])
    poses, cmds, reached, cost = _drive(cm, plan, np.array([0.0, 0.0, 0.0]), steps=400)
    assert reached
    assert (cost(poses) < LETHAL).all()
    assert distance_to_polyline(poses[:, :2], plan).max() < 0.35  # never far from the L


def test_stops_in_front_of_a_wall_across_the_plan() -> None:
    cm = _free()
    ix, iy = cm.world_to_cell(np.array([[2.0, -1.0]]))[0]
    cm.costs[iy : iy + 40, ix : ix + 4] = LETHAL  # a wall at x in [2.0, 2.2), y in [-1, 1)
    plan = _line((0.0, 0.0), (4.0, 0.0))
    poses, cmds, reached, cost = _drive(cm, plan, np.array([0.0, 0.0, 0.0]), steps=120)
    assert not reached
    assert (cost(poses) < LETHAL).all()
    assert poses[:, 0].max() < 2.0
    assert poses[-1, 0] > 1.3  # it did drive up to the wall
    assert np.abs(cmds[-10:, 0]).max() < 0.05  # and stands there


def test_commands_stay_in_the_dynamic_window_and_the_limits() -> None:
    plan = np.vstack([_line((0.0, 0.0), (2.0, 0.0)), _line((2.0, 0.0), (2.0, -2.0))[1:]])
    _, cmds, _, _ = _drive(_free(), plan, np.array([0.0, 0.0, np.pi / 2]))
    full = np.vstack([[0.0, 0.0], cmds])
    assert (np.abs(np.diff(full[:, 0])) <= LIMITS.acc_lim_v * DT + 1e-9).all()
    assert (np.abs(np.diff(full[:, 1])) <= LIMITS.acc_lim_w * DT + 1e-9).all()
    assert (cmds[:, 0] <= LIMITS.max_v + 1e-12).all()
    assert (cmds[:, 0] >= LIMITS.min_v - 1e-12).all()
    assert (np.abs(cmds[:, 1]) <= LIMITS.max_w + 1e-12).all()


def test_no_collision_free_sample_stops_and_says_so() -> None:
    cm = _free()
    cm.costs[:] = LETHAL
    ctl = DwbController(LIMITS, point_pose_cost(cm))
    ctl.set_plan(_line((0.0, 0.0), (1.0, 0.0)))
    res = ctl.compute(np.zeros(3), VelocityCommand(0.3, 0.0))
    assert not res.feasible
    assert res.command == VelocityCommand(0.0, 0.0)
    assert res.valid_samples == 0


def test_one_pose_cost_call_for_all_samples() -> None:
    calls = []
    free = point_pose_cost(_free())

    def counting(poses: np.ndarray) -> np.ndarray:
        calls.append(poses.shape)
        return free(poses)

    ctl = DwbController(LIMITS, counting)
    ctl.set_plan(_line((0.0, 0.0), (3.0, 0.0)))
    res = ctl.compute(np.zeros(3), VelocityCommand(0.2, 0.0))
    assert calls == [(20 * 20 * 15, 3)]
    assert res.trajectory.shape == (15, 3)
    assert res.command.v > 0.2  # accelerates along the free plan


def test_rejects_bad_plans() -> None:
    ctl = DwbController(LIMITS, point_pose_cost(_free()))
    with pytest.raises(ValueError):
        ctl.set_plan(np.zeros((0, 2)))
    with pytest.raises(ValueError):
        ctl.set_plan(np.array([[0.0, np.nan]]))


def test_step_time_is_a_few_milliseconds() -> None:
    ctl = DwbController(LIMITS, point_pose_cost(_free()))
    ctl.set_plan(_line((0.0, 0.0), (5.0, 2.0)))
    ctl.compute(np.zeros(3), VelocityCommand(0.2, 0.1))
    t0 = time.perf_counter()
    for _ in range(50):
        ctl.compute(np.zeros(3), VelocityCommand(0.2, 0.1))
    per_step = (time.perf_counter() - t0) / 50
    assert per_step < 0.05  # generous on a shared machine; the figure is reported, not gated


@settings(max_examples=50, deadline=None)
@given(
    st.floats(-1.0, 1.0),
    st.floats(-2.0, 2.0),
    st.floats(-np.pi, np.pi),
)
def test_rollout_matches_fine_integration(v: float, w: float, yaw: float) -> None:
    start = np.array([0.3, -0.2, yaw])
    arc = rollout(start, [v], [w], [0.5, 1.0])[0]
    p = start.copy()
    h = 1e-3
    for _ in range(1000):  # midpoint rule over 1 s
        mid = p[2] + 0.5 * w * h
        p = p + h * np.array([v * np.cos(mid), v * np.sin(mid), w])
    assert np.allclose(arc[1, :2], p[:2], atol=1e-6)
    assert np.isclose(np.angle(np.exp(1j * (arc[1, 2] - p[2]))), 0.0, atol=1e-9)
