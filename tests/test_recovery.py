"""Recovery behaviours: spin, back up, three-point turn and wait, on simulated robots."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from surveyor.core.errors import ConfigError
from surveyor.navigation.control_types import (
    AckermannLimits,
    DiffDriveLimits,
    point_pose_cost,
    rollout,
)
from surveyor.navigation.costmap import LETHAL, Costmap
from surveyor.navigation.recovery import BackUp, Spin, ThreePointTurn, ThreePointTurnOptions, Wait

DIFF = DiffDriveLimits(max_v=0.5, min_v=-0.3, max_w=1.0, acc_lim_v=1.0, acc_lim_w=2.0)
CAR = AckermannLimits(
    wheelbase=1.0, max_speed=1.0, max_steering=0.5, max_steering_rate=1.0, max_accel=1.0
)
DT = 0.05


def _free() -> Costmap:
    return Costmap.empty(20.0, 20.0, 0.05, (-10.0, -10.0))


def _run_diff(behaviour, pose: np.ndarray, steps: int = 2000):
    poses, cmds = [pose.astype(float)], []
    for _ in range(steps):
        out = behaviour.step(poses[-1], DT)
        cmds.append((out.command.v, out.command.w))
        poses.append(rollout(poses[-1], [out.command.v], [out.command.w], [DT])[0, 0])
        if out.status != "running":
            return np.array(poses), np.array(cmds), out
    raise AssertionError("behaviour did not end")


def _run_car(behaviour, pose: np.ndarray, steps: int = 4000):
    poses, cmds = [pose.astype(float)], []
    for _ in range(steps):
        out = behaviour.step(poses[-1], DT)
        v, a = out.command.speed, out.command.steering
        cmds.append((v, a))
        w = v * np.tan(a) / CAR.wheelbase
        poses.append(rollout(poses[-1], [v], [w], [DT])[0, 0])
        if out.status != "running":
            return np.array(poses), np.array(cmds), out
    raise AssertionError("behaviour did not end")


def _assert_diff_limits(cmds: np.ndarray) -> None:
    full = np.vstack([[0.0, 0.0], cmds])
    assert (full[:, 0] <= DIFF.max_v + 1e-12).all() and (full[:, 0] >= DIFF.min_v - 1e-12).all()
    assert (np.abs(full[:, 1]) <= DIFF.max_w + 1e-12).all()
    assert (np.abs(np.diff(full[:, 0])) <= DIFF.acc_lim_v * DT + 1e-9).all()
    assert (np.abs(np.diff(full[:, 1])) <= DIFF.acc_lim_w * DT + 1e-9).all()


@settings(max_examples=25, deadline=None)
@given(st.floats(-7.0, 7.0).filter(lambda a: abs(a) > 0.05), st.floats(-3.0, 3.0))
def test_spin_turns_by_the_angle_within_limits(angle: float, yaw0: float) -> None:
    spin = Spin(angle, DIFF, point_pose_cost(_free()))
    poses, cmds, out = _run_diff(spin, np.array([1.0, 2.0, yaw0]))
    assert out.status == "succeeded"
    turned = np.sum(np.angle(np.exp(1j * np.diff(poses[:, 2]))))
    assert abs(turned - angle) < 0.05
    assert np.allclose(poses[:, :2], [1.0, 2.0])  # in place
    assert (cmds[:, 0] == 0).all()
    _assert_diff_limits(cmds)


def test_spin_fails_before_the_footprint_hits() -> None:
    def cost(poses: np.ndarray) -> np.ndarray:  # a long robot that hits something at yaw 1.0
        return np.where(np.abs(poses[:, 2] - 1.0) < 0.1, LETHAL, 0).astype(np.uint8)

    poses, cmds, out = _run_diff(Spin(np.pi, DIFF, cost), np.zeros(3))
    assert out.status == "failed" and out.command.w == 0.0
    assert (cost(poses) < LETHAL).all()
    assert 0.05 < poses[-1, 2] < 0.9  # turned, and stopped a second of turning before it


def test_back_up_reverses_the_distance_within_limits() -> None:
    bu = BackUp(0.5, 0.25, DIFF, point_pose_cost(_free()))
    poses, cmds, out = _run_diff(bu, np.array([0.0, 0.0, np.pi / 4]))
    assert out.status == "succeeded"
    assert abs(np.hypot(*poses[-1, :2]) - 0.5) < 0.02
    assert poses[-1, 0] < 0 and poses[-1, 1] < 0  # behind the start
    assert cmds[:, 0].min() >= -0.25 - 1e-12 and (cmds[:, 1] == 0).all()
    _assert_diff_limits(cmds)


def test_back_up_fails_at_a_wall_behind_without_touching_it() -> None:
    cm = _free()
    ix, iy = cm.world_to_cell(np.array([[-0.6, -1.0]]))[0]
    cm.costs[iy : iy + 40, ix : ix + 2] = LETHAL  # wall at x in [-0.6, -0.5)
    cost = point_pose_cost(cm)
    poses, cmds, out = _run_diff(BackUp(2.0, 0.3, DIFF, cost), np.zeros(3))
    assert out.status == "failed"
    assert (cost(poses) < LETHAL).all()
    assert poses[:, 0].min() > -0.5


def test_back_up_needs_reverse() -> None:
    with pytest.raises(ConfigError):
        BackUp(0.5, 0.2, DiffDriveLimits(min_v=0.0), point_pose_cost(_free()))


def _assert_car_limits(cmds: np.ndarray) -> None:
    full = np.vstack([[0.0, 0.0], cmds])
    assert (np.abs(full[:, 0]) <= CAR.max_speed + 1e-12).all()
    assert (np.abs(full[:, 1]) <= CAR.max_steering + 1e-12).all()
    assert (np.abs(np.diff(full[:, 0])) <= CAR.max_accel * DT + 1e-9).all()
    assert (np.abs(np.diff(full[:, 1])) <= CAR.max_steering_rate * DT + 1e-9).all()


def _corridor(half_width: float) -> Costmap:
    cm = _free()
    y = cm.cell_to_world(np.column_stack([np.zeros(cm.shape[0]), np.arange(cm.shape[0])]))[:, 1]
    cm.costs[np.abs(y) >= half_width, :] = LETHAL
    return cm


@pytest.mark.parametrize("turn_left", [True, False])
def test_three_point_turn_reverses_heading_in_a_corridor(turn_left: bool) -> None:
    # 2.2 m between the walls: a U-turn needs twice the 1.83 m minimum radius.
    cost = point_pose_cost(_corridor(1.1))
    start = np.array([0.0, 0.0, 0.0])
    tpt = ThreePointTurn(CAR, cost, ThreePointTurnOptions(turn_left=turn_left))
    poses, cmds, out = _run_car(tpt, start)
    assert out.status == "succeeded", out.reason
    assert abs(abs(poses[-1, 2]) - np.pi) < 0.1
    assert (cost(poses) < LETHAL).all()
    assert tpt.leg == 2  # three legs
    signs = np.sign(cmds[np.abs(cmds[:, 0]) > 1e-9, 0])
    assert (np.diff(signs) != 0).sum() == 2  # forward, reverse, forward
    _assert_car_limits(cmds)


def test_more_legs_turn_in_a_narrower_corridor() -> None:
    cost = point_pose_cost(_corridor(0.9))
    tpt = ThreePointTurn(CAR, cost, ThreePointTurnOptions(max_legs=3))
    assert _run_car(tpt, np.zeros(3))[2].status == "failed"  # walls cut the legs short
    tpt = ThreePointTurn(CAR, cost, ThreePointTurnOptions(max_legs=5))
    poses, cmds, out = _run_car(tpt, np.zeros(3))
    assert out.status == "succeeded" and tpt.leg >= 3
    assert (cost(poses) < LETHAL).all()
    _assert_car_limits(cmds)


def test_three_point_turn_fails_in_a_too_narrow_corridor() -> None:
    cost = point_pose_cost(_corridor(0.6))
    poses, cmds, out = _run_car(ThreePointTurn(CAR, cost), np.zeros(3))
    assert out.status == "failed" and out.reason
    assert (cost(poses) < LETHAL).all()
    _assert_car_limits(cmds)


def test_three_point_turn_in_free_space_splits_the_turn() -> None:
    poses, cmds, out = _run_car(ThreePointTurn(CAR, point_pose_cost(_free())), np.zeros(3))
    assert out.status == "succeeded"
    assert abs(abs(poses[-1, 2]) - np.pi) < 0.1
    assert np.abs(poses[:, 1]).max() < 2 * CAR.min_turning_radius


def test_wait_stands_still_for_its_duration() -> None:
    w = Wait(1.0)
    outs = [w.step(np.zeros(3), 0.1) for _ in range(10)]
    assert [o.status for o in outs] == ["running"] * 9 + ["succeeded"]
    assert all(o.command.v == 0 and o.command.w == 0 for o in outs)
