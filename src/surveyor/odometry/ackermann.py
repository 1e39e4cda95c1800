"""Ackermann (car-like) kinematics with the bicycle approximation (seed 002 Eq. 2.2).

``base_link`` is the rear-axle centre (as in the simulator): the turning radius is
``R = d / tan α`` (Eq. 2.2a) and the yaw rate ``ω = V / R = V·tan α / d`` (Eq. 2.2c) for the
rear-axle speed ``V``; with the front (virtual) wheel's speed ``V_F`` it is
``ω = V_F·sin α / d`` (Eq. 2.2d).
"""

from __future__ import annotations

from typing import Literal

import numpy as np
from numpy.typing import ArrayLike

from surveyor.core.arrays import F64
from surveyor.core.errors import ConfigError
from surveyor.odometry.wheel_params import WheelParams

# Which sample's value stands for the interval between two samples:
# "end" — the later one: a speed measured over the interval ending at its stamp (encoders; the
#         simulator's /wheel_state speed), the default for speed;
# "start" — the earlier one, held until the next (commands; seed 002 Eq. 3.1 uses v_k over
#         [t_k, t_k+1));
# "average" — the mean of both ends (trapezoidal): right for an instantaneous reading such as a
#         steering angle sampled at both ends, the default for steering ("end" would hold
#         each angle over the whole interval leading up to it).
Hold = Literal["end", "start", "average"]


def yaw_rate(speed: ArrayLike, steering: ArrayLike, wheelbase: float) -> F64:
    """Yaw rate (rad/s) of the rear-axle centre at ``speed`` with front angle ``steering``."""
    return np.asarray(speed, dtype=np.float64) * np.tan(steering) / wheelbase


def yaw_rate_from_front(front_speed: ArrayLike, steering: ArrayLike, wheelbase: float) -> F64:
    """Eq. 2.2d: yaw rate from the speed of the (virtual) front wheel."""
    return np.asarray(front_speed, dtype=np.float64) * np.sin(steering) / wheelbase


def steering_for(v: ArrayLike, omega: ArrayLike, wheelbase: float) -> F64:
    """Inverse of :func:`yaw_rate`: the steering angle giving yaw rate ``omega`` at speed ``v``.

    At ``v = 0`` a non-zero ``omega`` cannot be driven; the limit ``±π/2`` (sign of ``omega``)
    is returned, and ``0`` when ``omega`` is zero too.
    """
    v = np.asarray(v, dtype=np.float64)
    omega = np.asarray(omega, dtype=np.float64)
    moving = v != 0.0
    ratio = omega * wheelbase / np.where(moving, v, 1.0)
    return np.where(moving, np.arctan(ratio), np.sign(omega) * (np.pi / 2.0))


def _held(values: F64, hold: Hold) -> F64:
    if hold == "end":
        return values[1:]
    if hold == "start":
        return values[:-1]
    if hold == "average":
        return 0.5 * (values[1:] + values[:-1])
    raise ConfigError(f"unknown hold {hold!r}; known: end, start, average")


def ackermann_increments(
    stamps: ArrayLike,
    speed: ArrayLike,
    steering: ArrayLike | None,
    params: WheelParams,
    *,
    speed_hold: Hold = "end",
    steering_hold: Hold = "average",
) -> tuple[F64, F64]:
    """Per-interval distance and heading change ``(ds, dth)``, ``N`` samples → ``N − 1``.

    ``steering`` ``None`` means a vehicle without a steering reading: it drives straight.
    Intervals with non-increasing stamps contribute nothing.
    """
    t = np.asarray(stamps, dtype=np.float64).reshape(-1)
    v = np.asarray(speed, dtype=np.float64).reshape(-1)
    if len(v) != len(t):
        raise ValueError(f"{len(t)} stamps but {len(v)} speeds")
    dt = np.clip(np.diff(t), 0.0, None)
    ds = _held(v, speed_hold) * dt
    if steering is None:
        return ds, np.zeros_like(ds)
    d = np.asarray(steering, dtype=np.float64).reshape(-1)
    if len(d) != len(t):
        raise ValueError(f"{len(t)} stamps but {len(d)} steering angles")
    # heading change = distance × curvature tan(α)/d over the interval
    return ds, ds * np.tan(_held(d, steering_hold)) / params.wheelbase
