"""A DWA/DWB-style local controller for differential drive (Nav2's DWB, its critics' roles).

Each control step samples ``(v, w)`` on a grid over the *dynamic window*: the velocities
reachable from the current one within one control period under the acceleration limits,
intersected with the velocity limits. Every sample is driven at constant velocity for
``sim_time`` (exact arcs, :func:`~surveyor.navigation.control_types.rollout`); all samples'
poses go through one :data:`~surveyor.navigation.control_types.PoseCost` call, and a
trajectory touching a cost ``>= LETHAL`` anywhere is rejected. The others are scored by the
weighted sum of critics (lower is better), as DWB's:

* ``path_dist``: distance of the trajectory's end to the global plan (stay on the path);
* ``path_align``: distance to the plan of a point ``forward_point_distance`` ahead of the end
  along its heading (point along the path, not just be on it); off near the goal, where the
  plan ends and the point ahead leaves it;
* ``goal_dist``: distance of the end to the local goal, the plan's point ``lookahead`` ahead
  of the robot's projection on it (make progress; near the plan's end it is the goal itself,
  so the robot slows down to stop there);
* ``obstacle``: mean footprint cost along the trajectory over ``INSCRIBED`` (keep clear);
* ``oscillation``: a sample reversing the sign of the last command's ``v`` or ``w`` before
  the robot has moved ``oscillation_reset_dist`` or turned ``oscillation_reset_angle`` since
  the last reversal (no dithering);
* ``prefer_forward``: reversing costs 1, and turning costs ``|w| / max_w`` at low speed.

The plan is ``(N, 2)`` points in the map frame; the controller keeps its progress along it
(the robot's projection only moves forward, within ``prune_distance``), so a plan that
crosses itself is followed in order.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike
from pydantic import BaseModel, ConfigDict, Field

from surveyor.core.arrays import F64
from surveyor.navigation.control_types import (
    DiffDriveLimits,
    PoseCost,
    VelocityCommand,
    arc_lengths,
    check_plan,
    distance_to_polyline,
    point_at,
    project,
    rollout,
)
from surveyor.navigation.costmap import INSCRIBED, LETHAL


class DwbOptions(BaseModel):
    model_config = ConfigDict(extra="forbid")

    v_samples: int = Field(20, ge=1, description="linear velocities sampled in the window")
    w_samples: int = Field(20, ge=1, description="angular velocities sampled in the window")
    sim_time: float = Field(1.5, gt=0, description="s, how far ahead each sample is driven")
    sim_steps: int = Field(15, ge=1, description="poses per trajectory (dt = sim_time/steps)")
    control_period: float = Field(
        0.1, gt=0, description="s between steps: the window is what acceleration reaches in it"
    )
    lookahead: float = Field(1.5, gt=0, description="m along the plan to the local goal")
    prune_distance: float = Field(
        2.0, gt=0, description="m along the plan past the last progress searched for the robot"
    )
    forward_point_distance: float = Field(
        0.325, ge=0, description="m ahead of a trajectory's end where path_align measures"
    )
    path_dist_scale: float = Field(2.0, ge=0, description="weight per m off the plan")
    path_align_scale: float = Field(2.0, ge=0, description="weight per m of the point ahead")
    goal_dist_scale: float = Field(2.5, ge=0, description="weight per m to the local goal")
    obstacle_scale: float = Field(0.5, ge=0, description="weight of the mean cost / INSCRIBED")
    oscillation_scale: float = Field(1.0, ge=0, description="penalty of a too early reversal")
    oscillation_reset_dist: float = Field(0.05, gt=0, description="m that re-allow a reversal")
    oscillation_reset_angle: float = Field(0.2, gt=0, description="rad that re-allow one")
    prefer_forward_scale: float = Field(0.3, ge=0, description="weight of prefer_forward")
    slow_speed: float = Field(
        0.05, ge=0, description="m/s below which turning counts in prefer_forward"
    )


@dataclass(frozen=True, slots=True)
class DwbResult:
    command: VelocityCommand  # the best sample; (0, 0) when none is collision-free
    trajectory: F64  # (T, 3) its simulated poses (the current pose repeated if none)
    score: float  # its total cost (inf if none)
    feasible: bool  # whether any sample was collision-free
    local_goal: F64  # (2,) the point on the plan the step aimed at
    valid_samples: int  # how many of the samples were collision-free


class DwbController:
    """Sampling local controller following a global plan; call :meth:`set_plan`, then
    :meth:`compute` once per control period."""

    def __init__(
        self, limits: DiffDriveLimits, pose_cost: PoseCost, options: DwbOptions | None = None
    ) -> None:
        self.limits = limits
        self.options = options or DwbOptions()
        self.pose_cost = pose_cost
        o = self.options
        self._times = np.arange(1, o.sim_steps + 1) * (o.sim_time / o.sim_steps)
        self._plan = np.zeros((1, 2))
        self._cum = np.zeros(1)
        self._progress = 0  # the plan segment the robot was last projected on
        self._last = VelocityCommand(0.0, 0.0)
        self._anchor: F64 | None = None  # pose at the last reversal of v or w

    def set_plan(self, plan: ArrayLike) -> None:
        """A new global plan ``(N, 2)`` (map frame); progress along it restarts."""
        self._plan = check_plan(plan)
        self._cum = arc_lengths(self._plan)
        self._progress = 0

    def window(self, velocity: VelocityCommand) -> tuple[F64, F64]:
        """The sampled ``v`` and ``w`` values: the dynamic window around ``velocity``."""
        lim, o = self.limits, self.options
        dt = o.control_period
        v_lo = max(lim.min_v, min(velocity.v - lim.acc_lim_v * dt, lim.max_v))
        v_hi = min(lim.max_v, max(velocity.v + lim.acc_lim_v * dt, lim.min_v))
        w_lo = max(-lim.max_w, min(velocity.w - lim.acc_lim_w * dt, lim.max_w))
        w_hi = min(lim.max_w, max(velocity.w + lim.acc_lim_w * dt, -lim.max_w))
        vs = np.linspace(v_lo, v_hi, o.v_samples) if o.v_samples > 1 else np.array([v_hi])
        ws = np.linspace(w_lo, w_hi, o.w_samples) if o.w_samples > 1 else np.array([0.0])
        # Standing still and driving straight are always candidates when the window holds them.
        vs = np.where(np.abs(vs) == np.abs(vs).min(), np.clip(0.0, v_lo, v_hi), vs)
        ws = np.where(np.abs(ws) == np.abs(ws).min(), np.clip(0.0, w_lo, w_hi), ws)
        return vs, ws

    def compute(self, pose: ArrayLike, velocity: VelocityCommand) -> DwbResult:
        """The command for the robot at ``pose`` ``(3,)`` moving at ``velocity`` now."""
        pose = np.asarray(pose, dtype=np.float64).reshape(3)
        o = self.options
        local_goal, local_plan, goal_dist_to_end = self._local_plan(pose)
        vs, ws = self.window(velocity)
        v = np.repeat(vs, len(ws))
        w = np.tile(ws, len(vs))
        traj = rollout(pose, v, w, self._times)  # (K, T, 3)
        k, t = traj.shape[:2]
        costs = np.asarray(self.pose_cost(traj.reshape(-1, 3))).reshape(k, t)
        valid = ~(costs >= LETHAL).any(axis=1)
        if not valid.any():
            return DwbResult(
                VelocityCommand(0.0, 0.0), np.tile(pose, (t, 1)), np.inf, False, local_goal, 0
            )
        idx = np.flatnonzero(valid)
        end = traj[idx, -1]
        score = o.path_dist_scale * distance_to_polyline(end[:, :2], local_plan)
        if goal_dist_to_end > 2.0 * o.forward_point_distance:
            ahead = end[:, :2] + o.forward_point_distance * np.stack(
                [np.cos(end[:, 2]), np.sin(end[:, 2])], axis=1
            )
            score += o.path_align_scale * distance_to_polyline(ahead, local_plan)
        score += o.goal_dist_scale * np.hypot(*(end[:, :2] - local_goal).T)
        score += o.obstacle_scale * costs[idx].mean(axis=1) / INSCRIBED
        score += o.oscillation_scale * self._oscillation(pose, v[idx], w[idx])
        score += o.prefer_forward_scale * self._prefer_forward(v[idx], w[idx])
        best = int(np.argmin(score))
        i = idx[best]
        cmd = VelocityCommand(float(v[i]), float(w[i]))
        self._remember(pose, cmd)
        return DwbResult(cmd, traj[i], float(score[best]), True, local_goal, len(idx))

    def _local_plan(self, pose: F64) -> tuple[F64, F64, float]:
        """The local goal, the plan from the robot's projection up to it, and the distance
        along the plan from the projection to the plan's end."""
        plan, cum = self._plan, self._cum
        stop = int(np.searchsorted(cum, cum[self._progress] + self.options.prune_distance)) + 1
        proj = project(pose[:2], plan, cum, self._progress, stop)
        self._progress = proj.segment
        s_goal = min(proj.s + self.options.lookahead, float(cum[-1]))
        inner = (cum > proj.s) & (cum < s_goal)
        s = np.concatenate([[proj.s], cum[inner], [s_goal]])
        local = point_at(plan, cum, s)
        return local[-1], local, float(cum[-1] - proj.s)

    def _oscillation(self, pose: F64, v: F64, w: F64) -> F64:
        """1 for samples that reverse the last command too soon after the last reversal."""
        if self._anchor is None:
            return np.zeros(len(v))
        moved = np.hypot(*(pose[:2] - self._anchor[:2]))
        turned = abs((pose[2] - self._anchor[2] + np.pi) % (2 * np.pi) - np.pi)
        if moved >= self.options.oscillation_reset_dist:
            return np.zeros(len(v))
        if turned >= self.options.oscillation_reset_angle:
            return np.zeros(len(v))
        flip_v = (np.sign(v) * np.sign(self._last.v)) < 0
        flip_w = (np.sign(w) * np.sign(self._last.w)) < 0
        return (flip_v | flip_w).astype(np.float64)

    def _prefer_forward(self, v: F64, w: F64) -> F64:
        turning = (v >= 0) & (v < self.options.slow_speed)
        return np.where(v < 0, 1.0, np.where(turning, np.abs(w) / self.limits.max_w, 0.0))

    def _remember(self, pose: F64, cmd: VelocityCommand) -> None:
        last = self._last
        if cmd.v * last.v < 0 or cmd.w * last.w < 0:
            self._anchor = pose.copy()
        self._last = VelocityCommand(
            cmd.v if cmd.v != 0 else last.v, cmd.w if cmd.w != 0 else last.w
        )
