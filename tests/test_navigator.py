"""The navigator's state machine with stand-in planner, controller and recoveries."""

from __future__ import annotations

import numpy as np

from surveyor.navigation.control_types import VelocityCommand
from surveyor.navigation.goal_checker import GoalChecker
from surveyor.navigation.grid_planner import PlanFailure, PlanningError
from surveyor.navigation.navigator import (
    ControlOutput,
    Navigator,
    NavigatorOptions,
    PlannedPath,
)
from surveyor.navigation.recovery import RecoveryStep

STOP = VelocityCommand(0.0, 0.0)


class Line:
    def __init__(self) -> None:
        self.plans = 0

    def __call__(self, start, goal) -> PlannedPath:
        self.plans += 1
        return PlannedPath(np.array([start[:2], goal[:2]]))


class Toward:
    """Drives 0.5 m per call toward the plan's end; infeasible when told to be."""

    def __init__(self, feasible: bool = True) -> None:
        self.feasible = feasible
        self.end = np.zeros(2)

    def set_plan(self, path: PlannedPath) -> None:
        self.end = path.poses[-1, :2]

    def compute(self, pose, velocity) -> ControlOutput:
        return ControlOutput(VelocityCommand(0.5, 0.0), self.feasible)


class Done:
    def __init__(self) -> None:
        self.steps = 0

    def step(self, pose, dt) -> RecoveryStep:
        self.steps += 1
        return RecoveryStep(VelocityCommand(0.0, 1.0), "succeeded")


def _nav(planner, controller, recoveries=None, **opts) -> tuple[Navigator, list[int]]:
    cleared = []
    rec = recoveries or [Done()]
    nav = Navigator(
        planner,
        controller,
        GoalChecker(xy_tolerance=0.3),
        lambda: rec,
        lambda: cleared.append(1),
        STOP,
        NavigatorOptions(**opts),
    )
    return nav, cleared


def _drive(nav: Navigator, path: list[np.ndarray], dt: float = 0.1):
    out = []
    for k, p in enumerate(path):
        out.append(nav.step(k * dt, p, np.zeros(2), dt))
    return out


def test_waypoints_in_order_then_succeeded():
    planner = Line()
    nav, _ = _nav(planner, Toward())
    nav.set_goals([np.array([1.0, 0.0, np.nan]), np.array([2.0, 0.0, np.nan])])
    poses = [np.array([x, 0.0, 0.0]) for x in np.arange(0.0, 2.51, 0.25)]
    steps = _drive(nav, poses)
    assert steps[-1].status == "succeeded"
    reached = [e["goal"] for e in nav.stats.events if e["event"] == "goal_reached"]
    assert reached == [0, 1]
    assert planner.plans >= 2


def test_unreachable_goal_fails_with_the_reason_after_clearing():
    def never(start, goal):
        raise PlanningError(PlanFailure.NO_PATH, "walled in")

    nav, cleared = _nav(never, Toward())
    nav.set_goals([np.array([5.0, 0.0, np.nan])])
    s = nav.step(0.0, np.zeros(3), np.zeros(2), 0.1)
    assert s.status == "failed" and "walled in" in s.reason
    assert cleared == [1]  # cleared the costmaps once before giving up
    assert nav.stats.planning_failures == 2


def test_no_safe_command_starts_a_recovery_then_replans():
    planner = Line()
    rec = Done()
    nav, cleared = _nav(planner, Toward(feasible=False), [rec], failures_before_recovery=3)
    nav.set_goals([np.array([5.0, 0.0, np.nan])])
    steps = _drive(nav, [np.zeros(3)] * 6)
    assert rec.steps == 1 and nav.stats.recoveries == 1 and cleared
    assert steps[3].command == VelocityCommand(0.0, 1.0)  # the behaviour's command
    assert planner.plans == 2  # planned again after the behaviour


def test_recoveries_run_out_and_the_goal_fails():
    nav, _ = _nav(Line(), Toward(feasible=False), failures_before_recovery=1, max_recoveries=2)
    nav.set_goals([np.array([5.0, 0.0, np.nan])])
    steps = _drive(nav, [np.zeros(3)] * 12)
    assert steps[-1].status == "failed" and "stuck" in steps[-1].reason
    assert nav.stats.recoveries == 2


def test_no_progress_counts_as_stuck():
    nav, _ = _nav(Line(), Toward(), progress_time=1.0, progress_distance=0.5)
    nav.set_goals([np.array([5.0, 0.0, np.nan])])
    _drive(nav, [np.zeros(3)] * 15)  # the robot never moves although commands are feasible
    assert any(e["event"] == "recovery" and e["why"] == "no progress" for e in nav.stats.events)


def test_replans_on_its_period():
    planner = Line()
    nav, _ = _nav(planner, Toward(), replan_period=0.5)
    nav.set_goals([np.array([50.0, 0.0, np.nan])])
    _drive(nav, [np.array([0.1 * k, 0.0, 0.0]) for k in range(20)])  # 2 s
    assert nav.stats.plans == 1 and nav.stats.replans == 3
