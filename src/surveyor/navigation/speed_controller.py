"""The speed controller of a car-like robot (seed 002 §3, its ``speed_controller`` node).

A local planner publishes ``(v, ω)`` (``cmd_vel``) at about 10 Hz; the car takes a wheel
speed and a steering angle, exactly at 50 Hz, and its acceleration and steering rate are
limited. :class:`SpeedController` converts and paces: every ``1 / output_rate`` s it moves
the last output toward the target of the last command received by at most
``max_accel / output_rate`` in speed and ``max_steering_rate / output_rate`` in steering.

Conversion (Eq. 3.6, from the bicycle model's Eq. 2.2d ``ω = V_F·sin α / d``): with ``d`` the
wheelbase and ``V_F`` the speed of the (virtual, bicycle) front wheel,
``α = arcsin(ω·d / V_F)``. The command's ``v`` is the speed of ``base_link``, the rear-axle
centre (as in :mod:`surveyor.odometry.ackermann`), which moves along the car's heading while
the front axle centre moves along the wheel's direction; the front wheel's speed is the
vector sum of ``v`` and the rotation ``ω·d`` of the front axle about the rear one, so
``V_F = √(v² + (ω·d)²)`` (signed as ``v``: reversing flips the steering for the same ω), and
then ``tan α = ω·d / v``. The angle is clamped to ``±max_steering``; the output speed is
``v`` (``speed_reference = "rear_axle"``) or ``V_F`` (``"front_wheel"``, for drives that take
the wheel's own speed). At a standstill a non-zero ``ω`` is unreachable: full lock that way.

When no command has arrived for ``timeout`` s the target speed is zero (the car brakes at
``max_accel`` to a stop) and the steering holds its last angle.
"""

from __future__ import annotations

from collections.abc import Iterable
from typing import Literal

import numpy as np
from pydantic import BaseModel, ConfigDict, Field

from surveyor.core.arrays import F64
from surveyor.navigation.control_types import AckermannCommand, AckermannLimits, VelocityCommand


class SpeedControllerOptions(BaseModel):
    model_config = ConfigDict(extra="forbid")

    output_rate: float = Field(50.0, gt=0, description="Hz of the commands sent to the car")
    timeout: float = Field(0.5, gt=0, description="s without a command before braking to stop")
    speed_reference: Literal["rear_axle", "front_wheel"] = Field(
        "rear_axle", description="whose speed the car is sent: base_link's or the front wheel's"
    )


def ackermann_target(
    command: VelocityCommand, limits: AckermannLimits, speed_reference: str = "rear_axle"
) -> AckermannCommand:
    """Eq. 3.6: the speed and steering angle that drive ``command`` (steering clamped)."""
    d = limits.wheelbase
    v, w = float(command.v), float(command.w)
    sign = -1.0 if v < 0 else 1.0
    v_front = sign * float(np.hypot(v, w * d))
    if v_front == 0.0:
        return AckermannCommand(0.0, 0.0)
    alpha = float(np.arcsin(np.clip(w * d / v_front, -1.0, 1.0)))
    alpha = float(np.clip(alpha, -limits.max_steering, limits.max_steering))
    speed = v_front if speed_reference == "front_wheel" else v
    return AckermannCommand(float(np.clip(speed, -limits.max_speed, limits.max_speed)), alpha)


class SpeedController:
    """Feed :meth:`receive` the planner's commands and call :meth:`advance` with the clock;
    outputs are stamped ``start + k / output_rate`` (k = 0, 1, ...), so the rate is exact."""

    def __init__(
        self,
        limits: AckermannLimits,
        options: SpeedControllerOptions | None = None,
        start: float = 0.0,
    ) -> None:
        self.limits = limits
        self.options = options or SpeedControllerOptions()
        self._start = float(start)
        self._k = 0  # index of the next output
        self._target = AckermannCommand(0.0, 0.0)
        self._received: float | None = None  # stamp of the last command
        self._sent = AckermannCommand(0.0, 0.0)

    @property
    def last_sent(self) -> AckermannCommand:
        return self._sent

    def receive(self, stamp: float, command: VelocityCommand) -> None:
        """A command from the planner at ``stamp`` (s); stamps must not go back."""
        if self._received is not None and stamp < self._received:
            raise ValueError(f"command stamp {stamp} before the previous {self._received}")
        self._received = float(stamp)
        self._target = ackermann_target(command, self.limits, self.options.speed_reference)

    def advance(self, now: float) -> list[tuple[float, AckermannCommand]]:
        """Every output due at or before ``now``: ``(stamp, command)`` in order."""
        period = 1.0 / self.options.output_rate
        out = []
        while (stamp := self._start + self._k * period) <= now:
            self._sent = self._step(stamp, period)
            out.append((stamp, self._sent))
            self._k += 1
        return out

    def _step(self, stamp: float, period: float) -> AckermannCommand:
        lim = self.limits
        stale = self._received is None or stamp - self._received > self.options.timeout
        target_speed = 0.0 if stale else self._target.speed
        target_steer = self._sent.steering if stale else self._target.steering
        dv = lim.max_accel * period
        da = lim.max_steering_rate * period
        speed = float(np.clip(target_speed, self._sent.speed - dv, self._sent.speed + dv))
        steer = float(np.clip(target_steer, self._sent.steering - da, self._sent.steering + da))
        speed = float(np.clip(speed, -lim.max_speed, lim.max_speed))
        steer = float(np.clip(steer, -lim.max_steering, lim.max_steering))
        return AckermannCommand(speed, steer)


def run_stream(
    limits: AckermannLimits,
    commands: Iterable[tuple[float, VelocityCommand]],
    until: float,
    options: SpeedControllerOptions | None = None,
    start: float = 0.0,
) -> tuple[F64, F64, F64]:
    """Replay time-ordered ``(stamp, command)`` pairs; output ``(stamps, speeds, steering)``
    up to ``until``. An output at a command's own stamp already uses that command."""
    ctl = SpeedController(limits, options, start)
    out: list[tuple[float, AckermannCommand]] = []
    for stamp, cmd in commands:
        out += ctl.advance(float(np.nextafter(stamp, -np.inf)))
        ctl.receive(stamp, cmd)
    out += ctl.advance(until)
    stamps = np.array([s for s, _ in out])
    speed = np.array([c.speed for _, c in out])
    steer = np.array([c.steering for _, c in out])
    return stamps, speed, steer
