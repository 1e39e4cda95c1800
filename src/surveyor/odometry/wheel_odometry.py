"""Wheel odometry from ``WheelState`` messages: a whole log at once, or streaming.

A stream is one of two kinds, fixed by its first usable message:

- ``ticks``: cumulative left/right encoder counts → differential drive (seed 004 Eq. 9-11);
- ``speed``: speed (+ steering) → Ackermann bicycle model (seed 002 Eq. 2.2); a message without
  steering drives straight.

Messages of the other kind, without any reading, or with a stamp earlier than the last one
used are skipped and counted in ``dropped`` (reason → count); they never stop the run.
Poses are in the ``odom`` frame and start at ``pose0`` (the origin by default).
"""

from __future__ import annotations

import math
from collections import Counter
from collections.abc import Iterable, Sequence
from dataclasses import dataclass, field
from typing import Literal

import numpy as np
from numpy.typing import ArrayLike, NDArray

from surveyor.core import se3
from surveyor.core.arrays import F64
from surveyor.core.messages import Odometry, WheelState
from surveyor.odometry.ackermann import Hold, ackermann_increments
from surveyor.odometry.diff_drive import body_increments, wheel_increments_from_ticks
from surveyor.odometry.planar_integration import Integrator, integrate, integrate_step
from surveyor.odometry.wheel_params import WheelParams

WheelMode = Literal["ticks", "speed"]

NO_READING = "wheel state without ticks or speed"
OTHER_KIND = "wheel state of another kind than the stream's first"
OUT_OF_ORDER = "wheel state out of time order"


def state_mode(state: WheelState) -> WheelMode | None:
    """What a message can be integrated as: ``ticks``, ``speed`` or nothing (``None``)."""
    if state.left_ticks is not None and state.right_ticks is not None:
        return "ticks"
    if state.speed is not None and math.isfinite(state.speed):
        return "speed"
    return None


def _steering(state: WheelState) -> float:
    s = state.steering
    return float(s) if s is not None and math.isfinite(s) else 0.0


@dataclass(slots=True)
class WheelSeries:
    """The usable messages of a wheel stream as arrays (one row per kept message)."""

    mode: WheelMode | None
    stamps: F64
    left_ticks: NDArray[np.int64] | None = None
    right_ticks: NDArray[np.int64] | None = None
    speed: F64 | None = None
    steering: F64 | None = None  # None when no message had a steering angle
    dropped: Counter[str] = field(default_factory=Counter)


def wheel_series(states: Iterable[WheelState]) -> WheelSeries:
    mode: WheelMode | None = None
    dropped: Counter[str] = Counter()
    kept: list[WheelState] = []
    last = -math.inf
    for s in states:
        m = state_mode(s)
        if m is None:
            dropped[NO_READING] += 1
            continue
        if mode is None:
            mode = m
        elif m != mode:
            dropped[OTHER_KIND] += 1
            continue
        if s.stamp < last:
            dropped[OUT_OF_ORDER] += 1
            continue
        last = s.stamp
        kept.append(s)
    stamps = np.array([s.stamp for s in kept], dtype=np.float64)
    if mode == "ticks":
        left = np.array([s.left_ticks for s in kept], dtype=np.int64)
        right = np.array([s.right_ticks for s in kept], dtype=np.int64)
        return WheelSeries(mode, stamps, left_ticks=left, right_ticks=right, dropped=dropped)
    speed = np.array([s.speed for s in kept], dtype=np.float64)
    has_steer = any(s.steering is not None for s in kept)
    steer = np.array([_steering(s) for s in kept]) if has_steer else None
    return WheelSeries(mode, stamps, speed=speed, steering=steer, dropped=dropped)


def series_increments(
    series: WheelSeries,
    params: WheelParams,
    speed_hold: Hold = "end",
    steering_hold: Hold = "average",
) -> tuple[F64, F64]:
    """Body increments ``(ds, dth)`` between consecutive rows, ``N`` rows → ``N − 1``."""
    if len(series.stamps) < 2:
        return np.zeros(0), np.zeros(0)
    if series.mode == "ticks":
        assert series.left_ticks is not None and series.right_ticks is not None
        dl, dr = wheel_increments_from_ticks(series.left_ticks, series.right_ticks, params)
        return body_increments(dl, dr, params)
    assert series.speed is not None
    return ackermann_increments(
        series.stamps,
        series.speed,
        series.steering,
        params,
        speed_hold=speed_hold,
        steering_hold=steering_hold,
    )


def integrate_wheel_states(
    states: Sequence[WheelState],
    params: WheelParams | None = None,
    method: Integrator = "exact",
    pose0: ArrayLike | None = None,
    speed_hold: Hold = "end",
    steering_hold: Hold = "average",
) -> tuple[F64, F64]:
    """Stamps ``(N,)`` and odometry poses ``(N, 3)`` of the usable messages of ``states``."""
    params = params or WheelParams()
    series = wheel_series(states)
    p0 = np.zeros(3) if pose0 is None else np.asarray(pose0, dtype=np.float64)
    if len(series.stamps) == 0:
        return series.stamps, np.zeros((0, 3))
    ds, dth = series_increments(series, params, speed_hold, steering_hold)
    return series.stamps, integrate(p0, ds, dth, method)


class WheelOdometer:
    """Streaming wheel odometry: feed ``WheelState`` messages, get ``Odometry`` back.

    Gives the same poses as :func:`integrate_wheel_states` on the same messages. The twist is
    the mean velocity over the last interval (kept from the interval before when two messages
    share a stamp).
    """

    def __init__(
        self,
        params: WheelParams | None = None,
        method: Integrator = "exact",
        pose0: ArrayLike | None = None,
        speed_hold: Hold = "end",
        steering_hold: Hold = "average",
        frame_id: str = "odom",
        child_frame_id: str = "base_link",
    ) -> None:
        self.params = params or WheelParams()
        self.method: Integrator = method
        self.speed_hold: Hold = speed_hold
        self.steering_hold: Hold = steering_hold
        self.frame_id = frame_id
        self.child_frame_id = child_frame_id
        self.pose = np.zeros(3) if pose0 is None else np.asarray(pose0, dtype=np.float64).copy()
        self.mode: WheelMode | None = None
        self.dropped: Counter[str] = Counter()
        self.v = 0.0
        self.omega = 0.0
        self._last: WheelState | None = None

    def _increment(self, prev: WheelState, cur: WheelState) -> tuple[float, float]:
        if self.mode == "ticks":
            dl, dr = wheel_increments_from_ticks(
                [prev.left_ticks, cur.left_ticks], [prev.right_ticks, cur.right_ticks], self.params
            )
            ds, dth = body_increments(dl, dr, self.params)
        else:
            steer = None
            if prev.steering is not None or cur.steering is not None:
                steer = [_steering(prev), _steering(cur)]
            ds, dth = ackermann_increments(
                [prev.stamp, cur.stamp],
                [prev.speed, cur.speed],
                steer,
                self.params,
                speed_hold=self.speed_hold,
                steering_hold=self.steering_hold,
            )
        return float(ds[0]), float(dth[0])

    def update(self, state: WheelState) -> Odometry | None:
        """The odometry after ``state``; ``None`` for the first message and skipped ones."""
        m = state_mode(state)
        if m is None:
            self.dropped[NO_READING] += 1
            return None
        if self.mode is None:
            self.mode = m
        elif m != self.mode:
            self.dropped[OTHER_KIND] += 1
            return None
        prev = self._last
        if prev is not None and state.stamp < prev.stamp:
            self.dropped[OUT_OF_ORDER] += 1
            return None
        self._last = state
        if prev is None:
            return None
        ds, dth = self._increment(prev, state)
        self.pose = integrate_step(self.pose, ds, dth, self.method)
        dt = state.stamp - prev.stamp
        if dt > 0:
            self.v, self.omega = ds / dt, dth / dt
        return Odometry(
            stamp=state.stamp,
            frame_id=self.frame_id,
            child_frame_id=self.child_frame_id,
            position=np.array([self.pose[0], self.pose[1], 0.0]),
            orientation=se3.yaw_to_quat(self.pose[2]),
            linear_velocity=np.array([self.v, 0.0, 0.0]),
            angular_velocity=np.array([0.0, 0.0, self.omega]),
        )
