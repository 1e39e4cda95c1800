"""The navigator: goals in, commands out (Nav2's bt_navigator with its recovery tree, as code).

Per goal (waypoints in order): plan a global path, then each control period let the local
controller follow it and replan every ``replan_period``. When the controller finds no safe
command, or the robot makes no progress, the navigator runs the recovery behaviours in turn
(clearing the costmaps first, then e.g. spin, back up, wait), and plans again. A goal fails when
it cannot be planned to even after clearing (unreachable, inside an obstacle) or when the
recoveries are used up; the next goals are not tried then.

The planner, the controller and the recoveries are injected, so the same navigator drives a
differential-drive robot (grid planner + DWB) and a car (Hybrid-A* + Regulated Pure Pursuit).
"""

from __future__ import annotations

import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from typing import Literal, Protocol

import numpy as np
from pydantic import BaseModel, ConfigDict, Field

from surveyor.core.arrays import F64
from surveyor.core.errors import SurveyorError
from surveyor.navigation.control_types import AckermannCommand, VelocityCommand
from surveyor.navigation.goal_checker import GoalChecker
from surveyor.navigation.recovery import RecoveryStep

Command = VelocityCommand | AckermannCommand
Status = Literal["running", "succeeded", "failed"]


@dataclass(slots=True)
class PlannedPath:
    poses: F64
    directions: F64 | None = None


Planner = Callable[[F64, F64], PlannedPath]  # (start pose, goal pose) -> path; raises


@dataclass(frozen=True, slots=True)
class ControlOutput:
    command: Command
    feasible: bool  # a safe command was found (False: the robot must stop)
    arrived: bool = False  # the controller has reached the end of its plan


class Controller(Protocol):
    def set_plan(self, path: PlannedPath) -> None: ...

    def compute(self, pose: F64, velocity: F64) -> ControlOutput: ...


class Behaviour(Protocol):
    def step(self, pose: F64, dt: float) -> RecoveryStep: ...


class NavigatorOptions(BaseModel):
    model_config = ConfigDict(extra="forbid")
    # Seconds between global replans while following (Nav2's navigate_w_replanning: 1 Hz).
    replan_period: float = Field(1.0, gt=0.0)
    # Consecutive control periods without a safe command before the recoveries start.
    failures_before_recovery: int = Field(5, ge=1)
    # Progress checker (Nav2's SimpleProgressChecker): the robot must move this far (m) within
    # this many seconds while following, else it is stuck.
    progress_distance: float = Field(0.5, gt=0.0)
    progress_time: float = Field(10.0, gt=0.0)
    # Recovery rounds per goal before the goal fails.
    max_recoveries: int = Field(6, ge=0)


@dataclass
class NavigatorStats:
    plans: int = 0
    replans: int = 0
    planning_failures: int = 0
    recoveries: int = 0
    controller_seconds: list[float] = field(default_factory=list)
    events: list[dict[str, object]] = field(default_factory=list)


@dataclass(frozen=True, slots=True)
class NavStep:
    command: Command
    status: Status
    goal_index: int
    reason: str = ""


class Navigator:
    def __init__(
        self,
        planner: Planner,
        controller: Controller,
        goal_checker: GoalChecker,
        recoveries: Callable[[], list[Behaviour]],
        clear_costmaps: Callable[[], None],
        stop: Command,
        options: NavigatorOptions | None = None,
    ) -> None:
        self.options = options or NavigatorOptions()
        self.planner = planner
        self.controller = controller
        self.goal_checker = goal_checker
        self.make_recoveries = recoveries
        self.clear_costmaps = clear_costmaps
        self.stop = stop
        self.stats = NavigatorStats()
        self.goals: list[F64] = []
        self.index = 0
        self.path: PlannedPath | None = None
        self.status: Status = "running"
        self.reason = ""
        self._last_plan = -np.inf
        self._failures = 0
        self._recoveries_used = 0
        self._queue: list[Behaviour] = []
        self._progress_anchor: tuple[float, F64] | None = None

    def set_goals(self, goals: Sequence[F64]) -> None:
        """Goals (x, y, yaw) to reach in order; yaw NaN: any heading."""
        self.goals = [np.asarray(g, float).reshape(3) for g in goals]
        self.index = 0
        self.status = "running" if self.goals else "succeeded"
        self._new_goal()

    def _new_goal(self) -> None:
        self.path = None
        self._last_plan = -np.inf
        self._failures = 0
        self._recoveries_used = 0
        self._queue = []
        self._progress_anchor = None
        self.goal_checker.reset()

    def _event(self, now: float, kind: str, **detail: object) -> None:
        self.stats.events.append({"t": round(now, 3), "event": kind, **detail})

    def _fail(self, now: float, reason: str) -> NavStep:
        self.status, self.reason = "failed", reason
        self._event(now, "failed", goal=self.index, reason=reason)
        return NavStep(self.stop, "failed", self.index, reason)

    def _plan(self, now: float, pose: F64) -> bool:
        """Plan from ``pose`` to the current goal; False when it cannot be planned."""
        try:
            path = self.planner(pose, self.goals[self.index])
        except SurveyorError as e:
            self.stats.planning_failures += 1
            self._event(now, "planning_failed", goal=self.index, reason=str(e))
            self.reason = str(e)
            return False
        if self.path is None:
            self.stats.plans += 1
        else:
            self.stats.replans += 1
        self.path = path
        self.controller.set_plan(path)
        self._last_plan = now
        return True

    def step(self, now: float, pose: F64, velocity: F64, dt: float) -> NavStep:
        """The command for this control period (``dt`` s) with the robot at ``pose``."""
        if self.status != "running":
            return NavStep(self.stop, self.status, self.index, self.reason)
        goal = self.goals[self.index]
        target = goal if np.isfinite(goal[2]) else goal[:2]  # NaN yaw: any heading
        if self.goal_checker.is_reached(pose, target):
            self._event(now, "goal_reached", goal=self.index)
            self.index += 1
            if self.index == len(self.goals):
                self.status = "succeeded"
                return NavStep(self.stop, "succeeded", self.index - 1)
            self._new_goal()
            goal = self.goals[self.index]
        if self._queue:
            return self._recover(now, pose, dt)
        if self.path is None or now - self._last_plan >= self.options.replan_period:
            had_path = self.path is not None
            if not self._plan(now, pose) and not had_path:
                self.clear_costmaps()
                if not self._plan(now, pose):
                    return self._fail(now, f"goal {self.index}: {self.reason}")
        return self._follow(now, pose, velocity)

    def _follow(self, now: float, pose: F64, velocity: F64) -> NavStep:
        t0 = time.perf_counter()
        out = self.controller.compute(pose, velocity)
        self.stats.controller_seconds.append(time.perf_counter() - t0)
        self._failures = 0 if out.feasible else self._failures + 1
        stuck = self._no_progress(now, pose)
        if self._failures >= self.options.failures_before_recovery or stuck:
            return self._start_recovery(now, pose, "no progress" if stuck else "no safe command")
        return NavStep(out.command, "running", self.index)

    def _no_progress(self, now: float, pose: F64) -> bool:
        o = self.options
        if self._progress_anchor is None:
            self._progress_anchor = (now, pose[:2].copy())
            return False
        t0, p0 = self._progress_anchor
        if np.hypot(*(pose[:2] - p0)) >= o.progress_distance:
            self._progress_anchor = (now, pose[:2].copy())
            return False
        return now - t0 > o.progress_time

    def _start_recovery(self, now: float, pose: F64, why: str) -> NavStep:
        if self._recoveries_used >= self.options.max_recoveries:
            return self._fail(now, f"goal {self.index}: stuck ({why}) after recoveries")
        self._recoveries_used += 1
        self.stats.recoveries += 1
        self._event(now, "recovery", goal=self.index, why=why)
        self.clear_costmaps()
        behaviours = self.make_recoveries()
        # Each round runs the next behaviour of the list (Nav2's round-robin recovery node).
        self._queue = [behaviours[(self._recoveries_used - 1) % len(behaviours)]]
        self._failures = 0
        self._progress_anchor = None
        return NavStep(self.stop, "running", self.index)

    def _recover(self, now: float, pose: F64, dt: float) -> NavStep:
        r = self._queue[0].step(pose, dt)
        if r.status != "running":
            self._queue.pop(0)
            self.path = None  # plan again from where the behaviour left the robot
            self._event(now, "recovery_done", status=r.status, reason=r.reason)
        return NavStep(r.command, "running", self.index)
