"""Recovery behaviours as small state machines (Nav2's spin, back up, wait; a three-point
turn for car-like robots).

Each behaviour is created with its goal, then :meth:`step` is called once per control period
with the robot's pose; it returns the command to send and a status: ``running`` until it ends
``succeeded`` or ``failed``. Commands respect the robot's limits (speed, yaw rate or steering,
and acceleration or steering rate from the previous command, which the robot is assumed to
follow), with one exception as in Nav2: a behaviour that fails because the
:data:`~surveyor.navigation.control_types.PoseCost` predicts a collision ahead stops at once.
A behaviour that reaches its goal brakes to a standstill within the limits, then succeeds.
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
    DiffDriveLimits,
    PoseCost,
    VelocityCommand,
    require_reverse,
    rollout,
)
from surveyor.navigation.costmap import LETHAL

Status = Literal["running", "succeeded", "failed"]


@dataclass(frozen=True, slots=True)
class RecoveryStep:
    command: VelocityCommand | AckermannCommand
    status: Status
    reason: str = ""  # why it failed


def _wrap(a: float) -> float:
    return float((a + np.pi) % (2.0 * np.pi) - np.pi)


def _toward(target: float, last: float, step: float) -> float:
    return float(np.clip(target, last - step, last + step))


def _collides(pose_cost: PoseCost, poses: F64) -> bool:
    return bool((np.asarray(pose_cost(poses)) >= LETHAL).any())


class Wait:
    """Stand still (zero commands) for ``duration`` s, then succeed."""

    def __init__(self, duration: float) -> None:
        if duration < 0:
            raise ValueError(f"wait duration must be >= 0, got {duration}")
        self.duration = float(duration)
        self.elapsed = 0.0

    def step(self, pose: ArrayLike, dt: float) -> RecoveryStep:
        self.elapsed += dt
        done = self.elapsed >= self.duration - 1e-9
        return RecoveryStep(VelocityCommand(0.0, 0.0), "succeeded" if done else "running")


class SpinOptions(BaseModel):
    model_config = ConfigDict(extra="forbid")

    yaw_tolerance: float = Field(0.02, gt=0, description="rad from the angle that counts")
    simulate_ahead_time: float = Field(1.0, gt=0, description="s of rotation checked ahead")
    check_steps: int = Field(10, ge=1, description="poses checked ahead")


class Spin:
    """Rotate a differential drive in place by ``angle`` rad (signed, may exceed 2π):
    yaw rate profile ``min(max_w, √(2·acc·remaining))`` (stops on the angle), acceleration
    limited; fails if the footprint, turning ahead, would hit a lethal cost."""

    def __init__(
        self,
        angle: float,
        limits: DiffDriveLimits,
        pose_cost: PoseCost,
        options: SpinOptions | None = None,
    ) -> None:
        self.angle = float(angle)
        self.limits = limits
        self.pose_cost = pose_cost
        self.options = options or SpinOptions()
        self.turned = 0.0
        self._yaw: float | None = None
        self._w = 0.0

    def step(self, pose: ArrayLike, dt: float) -> RecoveryStep:
        p = np.asarray(pose, dtype=np.float64).reshape(3)
        if self._yaw is not None:
            self.turned += _wrap(p[2] - self._yaw)
        self._yaw = float(p[2])
        lim, o = self.limits, self.options
        remaining = self.angle - self.turned
        dw = lim.acc_lim_w * dt
        if abs(remaining) <= o.yaw_tolerance:
            self._w = _toward(0.0, self._w, dw)
            done = self._w == 0.0
            return RecoveryStep(VelocityCommand(0.0, self._w), "succeeded" if done else "running")
        want = np.sign(remaining) * min(lim.max_w, np.sqrt(2.0 * lim.acc_lim_w * abs(remaining)))
        w = _toward(float(want), self._w, dw)
        direction = np.sign(w) if w != 0 else np.sign(remaining)
        t = np.linspace(0.0, o.simulate_ahead_time, o.check_steps + 1)
        ahead_angle = direction * np.minimum(max(abs(w), dw) * t, abs(remaining))
        ahead = np.column_stack([np.full_like(t, p[0]), np.full_like(t, p[1]), p[2] + ahead_angle])
        if _collides(self.pose_cost, ahead):
            self._w = 0.0
            return RecoveryStep(VelocityCommand(0.0, 0.0), "failed", "collision ahead")
        self._w = w
        return RecoveryStep(VelocityCommand(0.0, w), "running")


class BackUpOptions(BaseModel):
    model_config = ConfigDict(extra="forbid")

    distance_tolerance: float = Field(0.01, gt=0, description="m from the distance that counts")
    simulate_ahead_time: float = Field(1.0, gt=0, description="s of reversing checked behind")
    check_step: float = Field(0.05, gt=0, description="m between checked poses")


class BackUp:
    """Reverse straight by ``distance`` m at ``speed`` m/s (capped by ``-min_v``), braking onto
    the distance; fails if the footprint would hit a lethal cost behind (checked
    ``simulate_ahead_time`` at ``speed``, no further than the distance left)."""

    def __init__(
        self,
        distance: float,
        speed: float,
        limits: DiffDriveLimits,
        pose_cost: PoseCost,
        options: BackUpOptions | None = None,
    ) -> None:
        require_reverse(limits, "back up")
        if distance <= 0 or speed <= 0:
            raise ValueError(f"back up needs distance and speed > 0, got {distance}, {speed}")
        self.distance = float(distance)
        self.speed = min(float(speed), -limits.min_v)
        self.limits = limits
        self.pose_cost = pose_cost
        self.options = options or BackUpOptions()
        self.travelled = 0.0
        self._start: F64 | None = None
        self._v = 0.0

    def step(self, pose: ArrayLike, dt: float) -> RecoveryStep:
        p = np.asarray(pose, dtype=np.float64).reshape(3)
        if self._start is None:
            self._start = p.copy()
        self.travelled = float(np.hypot(*(p[:2] - self._start[:2])))
        lim, o = self.limits, self.options
        remaining = self.distance - self.travelled
        dv = lim.acc_lim_v * dt
        if remaining <= o.distance_tolerance:
            self._v = _toward(0.0, self._v, dv)
            done = self._v == 0.0
            return RecoveryStep(VelocityCommand(self._v, 0.0), "succeeded" if done else "running")
        v = _toward(-min(self.speed, np.sqrt(2.0 * lim.acc_lim_v * remaining)), self._v, dv)
        reach = min(self.speed * o.simulate_ahead_time, remaining)
        s = np.arange(0.0, reach + o.check_step, o.check_step)
        if _collides(self.pose_cost, rollout(p, [-1.0], [0.0], s)[0]):
            self._v = 0.0
            return RecoveryStep(VelocityCommand(0.0, 0.0), "failed", "collision behind")
        self._v = v
        return RecoveryStep(VelocityCommand(v, 0.0), "running")


class ThreePointTurnOptions(BaseModel):
    model_config = ConfigDict(extra="forbid")

    turn_left: bool = Field(True, description="first leg forward-left (else forward-right)")
    speed: float = Field(0.5, gt=0, description="m/s on each leg")
    leg_turn: float = Field(
        np.pi / 3, gt=0, description="rad a leg turns at most before the next (the last: all)"
    )
    max_legs: int = Field(3, ge=1, description="legs allowed (3: a three-point turn)")
    heading_tolerance: float = Field(0.1, gt=0, description="rad from the reversed heading")
    check_distance: float = Field(
        0.6, gt=0, description="m of the arc ahead kept free; an obstacle nearer ends the leg"
    )
    check_step: float = Field(0.05, gt=0, description="m between checked poses")
    min_leg_turn: float = Field(0.05, gt=0, description="rad a leg must turn, else stuck")


class ThreePointTurn:
    """Reverse a car-like robot's heading within its limits: forward at full lock one way,
    reverse at full lock the other way, forward again (each leg turns the same way), each
    leg ending when it has turned ``leg_turn`` or an obstacle comes within
    ``check_distance`` along its arc. Between legs the car stops and steers (rate-limited)
    before it drives. Fails when an obstacle is nearer than the car's braking distance, a
    leg turns less than ``min_leg_turn``, or ``max_legs`` legs do not reach the heading."""

    def __init__(
        self,
        limits: AckermannLimits,
        pose_cost: PoseCost,
        options: ThreePointTurnOptions | None = None,
    ) -> None:
        self.limits = limits
        self.pose_cost = pose_cost
        self.options = options or ThreePointTurnOptions()
        self.speed = min(self.options.speed, limits.max_speed)
        self.turned = 0.0  # rad, toward the turn's side (positive)
        self.leg = 0
        self._phase: Literal["steer", "drive", "brake"] = "steer"
        self._leg_start = 0.0
        self._yaw: float | None = None
        self._v = 0.0
        self._steer = 0.0

    def _leg_sign(self) -> int:
        return 1 if self.leg % 2 == 0 else -1  # forward on even legs, reverse on odd ones

    def _leg_steering(self) -> float:
        side = 1.0 if self.options.turn_left else -1.0
        return side * self._leg_sign() * self.limits.max_steering

    def step(self, pose: ArrayLike, dt: float) -> RecoveryStep:
        p = np.asarray(pose, dtype=np.float64).reshape(3)
        side = 1.0 if self.options.turn_left else -1.0
        if self._yaw is not None:
            self.turned += side * _wrap(p[2] - self._yaw)
        self._yaw = float(p[2])
        lim = self.limits
        dv, da = lim.max_accel * dt, lim.max_steering_rate * dt
        if self._phase == "steer":
            self._v = _toward(0.0, self._v, dv)
            self._steer = _toward(self._leg_steering(), self._steer, da)
            if self._v == 0.0 and self._steer == self._leg_steering():
                self._phase, self._leg_start = "drive", self.turned
            return self._send("running")
        if self._phase == "brake":
            self._v = _toward(0.0, self._v, dv)
            return self._send("running") if self._v != 0.0 else self._next_leg()
        return self._drive(p, dv)

    def _drive(self, p: F64, dv: float) -> RecoveryStep:
        o, lim = self.options, self.limits
        sign = self._leg_sign()
        kappa = float(np.tan(self._steer)) / lim.wheelbase
        brake_dist = self._v**2 / (2.0 * lim.max_accel)
        s = np.arange(1, int(np.ceil(o.check_distance / o.check_step)) + 1) * o.check_step
        cost = np.asarray(self.pose_cost(rollout(p, [sign], [sign * kappa], s)[0]))
        hit = np.flatnonzero(cost >= LETHAL)
        if len(hit) and s[hit[0]] <= brake_dist + o.check_step:
            self._v = 0.0
            return self._send("failed", "collision ahead")
        leg_goal = np.pi - self._leg_start  # what is left of the turn when the leg started
        if self.leg < o.max_legs - 1:
            leg_goal = min(leg_goal, o.leg_turn)
        left = leg_goal - (self.turned - self._leg_start)
        if len(hit) or left <= abs(kappa) * brake_dist:
            self._phase = "brake"
            self._v = _toward(0.0, self._v, dv)
            return self._send("running")
        self._v = _toward(sign * self.speed, self._v, dv)
        return self._send("running")

    def _next_leg(self) -> RecoveryStep:
        o = self.options
        if abs(np.pi - self.turned) <= o.heading_tolerance:
            return self._send("succeeded")
        if self.turned - self._leg_start < o.min_leg_turn:
            return self._send("failed", "stuck: a leg could not turn")
        if self.leg + 1 >= o.max_legs:
            return self._send("failed", f"heading not reversed in {o.max_legs} legs")
        self.leg += 1
        self._phase = "steer"
        return self._send("running")

    def _send(self, status: Status, reason: str = "") -> RecoveryStep:
        return RecoveryStep(AckermannCommand(self._v, self._steer), status, reason)
