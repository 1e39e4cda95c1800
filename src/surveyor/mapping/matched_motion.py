"""The acceleration of a point on the robot from local SLAM's matched poses.

An accelerometer measures specific force: gravity plus the acceleration of the point it sits
on. On a robot driving in the plane that acceleration is horizontal, and read as gravity it
would be tilt (``atan(a / g)``: 7° for 2.5 rad/s at 0.5 m/s). In the robot's heading-aligned
frame it is ``a = dv/dt + ω × v`` for the point's velocity ``v`` in that frame: ``dv/dt`` is
speeding up and braking, ``ω × v`` the centripetal term; for a point off the tracking frame's
origin (``lever``), ``v`` includes ``ω × r`` and so ``a`` the lever-arm terms.

``v`` comes from the matched poses: the chord between two matches of the point's positions
``p_k + R(θ_k)·r``, over their time, in the frame of their mean heading, is the velocity at
their middle time — exactly so on an arc of constant curvature once divided by
``sinc(Δθ / 2)``. ``ω`` is the gyro's, at each IMU sample. Differencing positions twice
amplifies a match's position error, so the matches differenced are at least ``window`` s
apart; the errors of ``dv/dt`` telescope anyway: summed over time (what a long-time-constant
tilt filter does) they leave only the error of the velocities at the ends. No I/O here.
"""

from __future__ import annotations

import math
from collections import deque

import numpy as np

from surveyor.core.arrays import F64

_KNOTS = 256  # velocity knots kept: ≥ 6 s of scans at 40 Hz, more than samples ever wait


class MatchedMotion:
    """Matched poses in (stamp order), horizontal accelerations of the point ``lever`` out.

    ``lever``: the point's ``(x, y)`` in the tracking frame (an IMU's mounting position).
    ``window``: seconds at least between the matches differenced (the others are skipped): a
    match's position error ``σ`` gives ``dv/dt`` errors of about ``2.5·σ / window²``.
    ``max_gap``: seconds between two matches beyond which the motion between them is unknown
    (the velocity chain restarts).
    """

    def __init__(self, lever: F64 | None = None, window: float = 0.3, max_gap: float = 1.0) -> None:
        self.lever = np.zeros(2) if lever is None else np.asarray(lever, dtype=np.float64)[:2]
        self.window = window
        self.max_gap = max(max_gap, window)
        self._start = math.nan  # stamp of the current chain's first match
        self._last: tuple[float, F64, float] | None = None  # stamp, point, unwrapped heading
        # knots of the current chain: middle time, velocity in the heading-aligned frame there
        self._tau: deque[float] = deque(maxlen=_KNOTS)
        self._v: deque[F64] = deque(maxlen=_KNOTS)

    def add_pose(self, stamp: float, pose: F64) -> None:
        """A scan's matched pose ``(x, y, θ)`` of the tracking frame (local SLAM frame)."""
        t, theta = float(stamp), float(pose[2])
        if not (math.isfinite(t) and np.all(np.isfinite(pose[:3]))):
            return
        last = self._last
        if last is not None:
            theta = last[2] + math.remainder(theta - last[2], 2.0 * math.pi)
        c, s = math.cos(theta), math.sin(theta)
        point = np.asarray(pose[:2], dtype=np.float64) + np.array(
            [c * self.lever[0] - s * self.lever[1], s * self.lever[0] + c * self.lever[1]]
        )
        if last is not None and t - last[0] < self.window:
            return  # too close to the last match used: the difference would be mostly noise
        if last is None or t - last[0] > self.max_gap:  # a gap in the matches: start again
            for knots in (self._tau, self._v):
                knots.clear()
            self._start = t
        else:
            turn = theta - last[2]
            mid = 0.5 * (theta + last[2])
            chord = (point - last[1]) / ((t - last[0]) * float(np.sinc(turn / (2 * math.pi))))
            c, s = math.cos(mid), math.sin(mid)
            self._tau.append(0.5 * (t + last[0]))
            self._v.append(np.array([c * chord[0] + s * chord[1], -s * chord[0] + c * chord[1]]))
        self._last = (t, point, theta)

    @property
    def span(self) -> tuple[float, float] | None:
        """``(first, last)`` time the current chain gives an acceleration for, None before it
        has two velocities: from its first match (the first interval's acceleration held back
        to it) to the middle of its last two."""
        return (self._start, self._tau[-1]) if len(self._tau) >= 2 else None

    def acceleration(self, stamps: F64, yaw_rate: F64) -> F64:
        """``(n, 2)`` accelerations in the heading-aligned frame (x forward) at ``stamps``, the
        gyro's ``yaw_rate`` (rad/s) at each; the velocity and its change are held at the first
        or last interval's outside :attr:`span` (zeros without one)."""
        s = np.asarray(stamps, dtype=np.float64)
        w = np.asarray(yaw_rate, dtype=np.float64)
        if len(self._tau) < 2:
            return np.zeros((len(s), 2))
        tau, v = np.array(self._tau), np.array(self._v)
        j = np.clip(np.searchsorted(tau, s, side="right") - 1, 0, len(tau) - 2)
        dv = (v[j + 1] - v[j]) / (tau[j + 1] - tau[j])[:, None]
        f = np.clip((s - tau[j]) / (tau[j + 1] - tau[j]), 0.0, 1.0)[:, None]
        vel = (1.0 - f) * v[j] + f * v[j + 1]
        return dv + w[:, None] * np.column_stack([-vel[:, 1], vel[:, 0]])  # dv/dt + ω × v
