"""Regulated Pure Pursuit (Nav2's RPP) for car-like robots, with reverse segments.

Each step projects the robot (its rear-axle centre, ``base_link``) on the plan and takes the
*carrot*, the plan's point ``L`` further along it, with the lookahead ``L`` proportional to the
current speed (``|v|·lookahead_time``, clamped to ``[min_lookahead, max_lookahead]``). The arc
through the robot tangent to its heading and through the carrot ``(x, y)`` (robot frame) has
curvature ``κ = 2·y / (x² + y²)``; the bicycle model drives it with steering
``α = atan(κ·d)`` (``d`` the wheelbase), clamped to ``±max_steering`` (so the turning radius
never falls below ``AckermannLimits.min_turning_radius``) and rate-limited.

The speed starts from ``desired_speed`` and is regulated as RPP's:

* curvature: below a turning radius ``regulated_min_radius`` it scales by ``radius / min``;
* proximity: the highest footprint cost along the plan up to the carrot is turned back into a
  distance to the nearest obstacle by inverting costmap_2d's inflation decay
  ``cost = 252·exp(−factor·(dist − inscribed_radius))``; nearer than ``cost_scaling_dist`` it
  scales by ``cost_scaling_gain · dist / cost_scaling_dist``;
* both together never below ``min_regulated_speed``;
* approach: within ``approach_dist`` of the end of the current run (the goal or a cusp) it
  scales by ``remaining / approach_dist``, not below ``min_approach_speed``;
* then acceleration limits from the current speed, and ``max_speed``.

Within ``goal_tolerance`` of the plan's end the status is ``arrived`` and the speed brakes to
zero within ``max_accel``.

Before sending, the commanded arc is checked ahead (up to the carrot, at most
``collision_time`` at the commanded speed) with the :data:`PoseCost`; a collision stops.

Reverse: a plan may carry a direction flag per pose (+1/−1, see
:func:`~surveyor.navigation.control_types.direction_runs`); each run of one direction is
followed alone, in its direction (the carrot lies behind the robot when reversing; the same
``κ``, steering and ``ω = v·κ`` hold), and within ``cusp_tolerance`` of its end (along the
plan) the next run starts. The carrot may lie past a run's end: there it continues straight
along the run's last segment, so the approach to a cusp or the goal stays straight.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Literal

import numpy as np
from numpy.typing import ArrayLike
from pydantic import BaseModel, ConfigDict, Field

from surveyor.core.arrays import F64
from surveyor.navigation.control_types import (
    AckermannCommand,
    AckermannLimits,
    PoseCost,
    VelocityCommand,
    ackermann_to_velocity,
    arc_lengths,
    check_plan,
    direction_runs,
    point_at,
    project,
    rollout,
)
from surveyor.navigation.costmap import INSCRIBED, LETHAL

Status = Literal["tracking", "collision_ahead", "arrived"]


class PurePursuitOptions(BaseModel):
    model_config = ConfigDict(extra="forbid")

    desired_speed: float = Field(0.8, gt=0, description="m/s before regulation")
    lookahead_time: float = Field(1.5, gt=0, description="s: lookahead = |speed| · this")
    min_lookahead: float = Field(0.5, gt=0, description="m, shortest lookahead")
    max_lookahead: float = Field(2.0, gt=0, description="m, longest lookahead")
    regulated_min_radius: float = Field(
        2.5, gt=0, description="m: tighter arcs slow down in proportion"
    )
    use_curvature_regulation: bool = Field(True, description="slow down on tight arcs")
    use_proximity_regulation: bool = Field(True, description="slow down near obstacles")
    cost_scaling_dist: float = Field(0.6, gt=0, description="m: nearer obstacles slow down")
    cost_scaling_gain: float = Field(1.0, gt=0, le=1, description="slow-down per distance")
    inflation_cost_scaling_factor: float = Field(
        3.0, gt=0, description="1/m, the inflation layer's decay (to read costs as distances)"
    )
    inscribed_radius: float = Field(
        0.3, ge=0, description="m, the inflation layer's inscribed radius (same purpose)"
    )
    min_regulated_speed: float = Field(0.25, gt=0, description="m/s, regulation's floor")
    approach_dist: float = Field(0.6, gt=0, description="m before a run's end to slow down")
    min_approach_speed: float = Field(0.05, gt=0, description="m/s, approach's floor")
    collision_time: float = Field(1.0, gt=0, description="s of the arc ahead checked")
    collision_step: float = Field(0.05, gt=0, description="m between checked poses")
    cusp_tolerance: float = Field(0.1, gt=0, description="m before a cusp the next run starts")
    goal_tolerance: float = Field(0.05, gt=0, description="m before the plan's end: stop")
    prune_distance: float = Field(3.0, gt=0, description="m searched past the last progress")
    control_period: float = Field(0.05, gt=0, description="s between steps (rate limits)")


@dataclass(frozen=True, slots=True)
class PurePursuitResult:
    command: AckermannCommand
    velocity: VelocityCommand  # the same command as (v, w) of base_link
    status: Status
    carrot: F64  # (2,) map frame
    curvature: float  # 1/m of the arc to the carrot (before the steering clamp)
    lookahead: float  # m
    run: int  # index of the run of one direction being followed
    direction: int  # +1 forward, -1 reverse


class RegulatedPurePursuit:
    """Call :meth:`set_plan`, then :meth:`compute` once per ``control_period``."""

    def __init__(
        self,
        limits: AckermannLimits,
        pose_cost: PoseCost,
        options: PurePursuitOptions | None = None,
    ) -> None:
        self.limits = limits
        self.pose_cost = pose_cost
        self.options = options or PurePursuitOptions()
        self.set_plan(np.zeros((1, 2)))

    def set_plan(self, plan: ArrayLike, directions: ArrayLike | None = None) -> None:
        """A plan ``(N, 2)`` (or ``(N, 3)``; yaw unused) and optional flags ``(N,)`` ±1."""
        self._plan = check_plan(plan)
        n = len(self._plan)
        self._cum = arc_lengths(self._plan)
        flags = np.ones(n, np.int64) if directions is None else directions
        self._starts, self._signs = direction_runs(flags, n)
        self._run = 0
        self._progress = 0
        self._steering = 0.0

    def compute(self, pose: ArrayLike, speed: float) -> PurePursuitResult:
        """The command for the robot at ``pose`` ``(3,)`` driving at signed ``speed`` (m/s)."""
        pose = np.asarray(pose, dtype=np.float64).reshape(3)
        o, lim = self.options, self.limits
        s_robot, remaining = self._locate(pose)
        sign = int(self._signs[self._run])
        last_run = self._run == len(self._signs) - 1
        lookahead = float(np.clip(abs(speed) * o.lookahead_time, o.min_lookahead, o.max_lookahead))
        carrot = self._carrot(s_robot + lookahead)
        c, s = np.cos(pose[2]), np.sin(pose[2])
        dx, dy = carrot - pose[:2]
        x, y = c * dx + s * dy, -s * dx + c * dy
        d2 = x * x + y * y
        kappa = 2.0 * y / d2 if d2 > 1e-12 else 0.0
        steering = self._steer(kappa)
        dv = lim.max_accel * o.control_period
        if last_run and remaining <= o.goal_tolerance:  # brake to a stop within max_accel
            v_stop = float(np.clip(0.0, speed - dv, speed + dv))
            return self._result(v_stop, steering, "arrived", carrot, kappa, lookahead, sign)
        v = self._regulated_speed(kappa, s_robot, lookahead, remaining, sign)
        v_cmd = float(np.clip(sign * v, speed - dv, speed + dv))
        v_cmd = float(np.clip(v_cmd, -lim.max_speed, lim.max_speed))
        if self._collides(pose, v_cmd, steering, np.sqrt(d2)):
            return self._result(0.0, steering, "collision_ahead", carrot, kappa, lookahead, sign)
        return self._result(v_cmd, steering, "tracking", carrot, kappa, lookahead, sign)

    def _locate(self, pose: F64) -> tuple[float, float]:
        """Arc length of the robot's projection on its run and what remains of the run;
        moves on to the next run near a cusp."""
        while True:
            a, b = int(self._starts[self._run]), int(self._starts[self._run + 1])
            start = max(self._progress, a)
            stop = int(np.searchsorted(self._cum, self._cum[start] + self.options.prune_distance))
            proj = project(pose[:2], self._plan, self._cum, start, max(min(stop + 1, b), start + 1))
            remaining = float(self._cum[b] - proj.s)
            if self._run + 1 < len(self._signs) and remaining <= self.options.cusp_tolerance:
                self._run += 1
                self._progress = b
                continue
            self._progress = proj.segment
            return proj.s, remaining

    def _carrot(self, s_target: float) -> F64:
        """The run's point at arc length ``s_target``, straight on past the run's end."""
        a, b = int(self._starts[self._run]), int(self._starts[self._run + 1])
        if s_target <= self._cum[b] or b == a:
            return point_at(self._plan, self._cum, min(s_target, float(self._cum[b])))
        end = self._plan[b]
        tangent = end - self._plan[b - 1]
        n = float(np.hypot(*tangent))
        if n == 0.0:
            return end.copy()
        return end + (s_target - float(self._cum[b])) * tangent / n

    def _steer(self, kappa: float) -> float:
        """Steering for curvature ``kappa``: clamped to the lock, rate-limited; remembered."""
        lim = self.limits
        want = float(np.clip(np.arctan(kappa * lim.wheelbase), -lim.max_steering, lim.max_steering))
        step = lim.max_steering_rate * self.options.control_period
        self._steering = float(np.clip(want, self._steering - step, self._steering + step))
        return self._steering

    def _regulated_speed(
        self, kappa: float, s_robot: float, lookahead: float, remaining: float, sign: int
    ) -> float:
        o = self.options
        v = o.desired_speed
        if o.use_curvature_regulation and abs(kappa) > 1.0 / o.regulated_min_radius:
            v *= (1.0 / abs(kappa)) / o.regulated_min_radius
        if o.use_proximity_regulation:
            dist = self._obstacle_distance(s_robot, lookahead, sign)
            if dist < o.cost_scaling_dist:
                v *= o.cost_scaling_gain * dist / o.cost_scaling_dist
        v = min(max(v, o.min_regulated_speed), o.desired_speed)
        if remaining < o.approach_dist:
            v = min(v, max(v * remaining / o.approach_dist, o.min_approach_speed))
        return float(min(v, self.limits.max_speed))

    def _obstacle_distance(self, s_robot: float, lookahead: float, sign: int) -> float:
        """Distance to the nearest obstacle read from the highest cost along the run ahead."""
        o = self.options
        b = int(self._starts[self._run + 1])
        s_end = min(s_robot + lookahead, float(self._cum[b]))
        s = np.arange(s_robot, s_end + 1e-9, o.collision_step)
        if len(s) < 2:
            s = np.array([s_robot, s_robot + 1e-3])
        xy = point_at(self._plan, self._cum, s)
        heading = np.arctan2(*np.diff(xy, axis=0).T[::-1])
        heading = np.append(heading, heading[-1]) + (np.pi if sign < 0 else 0.0)
        cost = int(np.asarray(self.pose_cost(np.column_stack([xy, heading]))).max())
        if cost >= INSCRIBED:
            return 0.0
        if cost <= 0:
            return float("inf")
        decay = -np.log(cost / (INSCRIBED - 1.0)) / o.inflation_cost_scaling_factor
        return float(o.inscribed_radius + max(decay, 0.0))

    def _collides(self, pose: F64, v: float, steering: float, carrot_dist: float) -> bool:
        """Whether the arc driven with ``steering`` in the direction of ``v`` hits a lethal cost
        within the carrot's distance and ``collision_time`` (at least a regulated speed's)."""
        o = self.options
        reach = max(abs(v), o.min_regulated_speed) * o.collision_time
        dist = min(max(carrot_dist, o.collision_step), reach)
        direction = 1.0 if v > 0 else (-1.0 if v < 0 else float(self._signs[self._run]))
        kappa = float(np.tan(steering)) / self.limits.wheelbase
        s = np.arange(1, int(np.ceil(dist / o.collision_step)) + 1) * o.collision_step
        poses = rollout(pose, [direction], [direction * kappa], s)[0]
        return bool((np.asarray(self.pose_cost(poses)) >= LETHAL).any())

    def _result(
        self,
        v: float,
        steering: float,
        status: Status,
        carrot: F64,
        kappa: float,
        lookahead: float,
        sign: int,
    ) -> PurePursuitResult:
        cmd = AckermannCommand(v, steering)
        return PurePursuitResult(
            cmd,
            ackermann_to_velocity(cmd, self.limits.wheelbase),
            status,
            carrot,
            float(kappa),
            lookahead,
            self._run,
            sign,
        )
