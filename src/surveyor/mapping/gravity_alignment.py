"""Gravity alignment of 2D range data from an IMU (Cartographer's gravity-aligned local frame).

A 2D scanner on a robot that rolls or pitches (ramps, braking, uneven floor) scans a tilted
plane: a wall at horizontal distance D along a beam that is tilted by ε out of the horizontal is
seen at range D / cos ε, so the scan looks stretched along the tilt axis. Cartographer rotates
each scan by the IMU's gravity estimate before projecting it to 2D; so does this module.

The tilt at a time comes from the IMU's own orientation when it reports one, else from the
strapdown orientation of :mod:`surveyor.odometry.imu_mechanization` (gyro integration with a
complementary tilt correction toward the measured specific force — the time constant is
Cartographer's ``imu_gravity_time_constant``: long, so that accelerating or braking, which tips
the measured specific force, hardly moves the estimate; during the first time constant the
correction is a running mean of the measured gravity instead). Only the tilt is used: it depends
on the direction of "up" in the tracking frame alone, not on the (drifting) yaw.

Leveling (:func:`level_range_data`): every point and the sensor origin, lying in the tracking
frame's xy plane (the scanner's mounting height is ignored, so a tilt error cannot shift the
whole scan), is rotated into the gravity-aligned frame with the same heading and projected onto
the horizontal plane: ``p' = (R_tilt · [x, y, 0])_xy`` with ``R_tilt = Ry(pitch)·Rx(roll)``
(ZYX angles, so the body x axis still projects onto x and the heading is unchanged).
"""

from __future__ import annotations

import math
from bisect import bisect_left
from dataclasses import replace

import numpy as np

from surveyor.core import se3
from surveyor.core.arrays import F64
from surveyor.core.messages import Imu
from surveyor.odometry.imu_mechanization import integrate_orientation
from surveyor.sensors.scan_points import RangeData

_BATCH = 256  # raw IMU samples integrated at a time (numba kernel on a batch, not per sample)
_STARTUP_CHUNK = 10  # samples per call while the start-up gain changes
_KEEP = 4096  # samples of tilt history kept (≈ 40 s at 100 Hz): scans wait ≤ a second or so


def tilt_from_up(up: F64) -> tuple[float, float]:
    """``(roll, pitch)`` (ZYX) of a body whose world "up" is ``up`` in body coordinates."""
    u0, u1, u2 = (float(v) for v in up)
    return math.atan2(u1, u2), math.atan2(-u0, math.hypot(u1, u2))


def tilt_matrix(roll: float, pitch: float) -> F64:
    """``Ry(pitch)·Rx(roll)``: body vectors into the level frame of the same heading."""
    cr, sr, cp, sp = math.cos(roll), math.sin(roll), math.cos(pitch), math.sin(pitch)
    return np.array([[cp, sp * sr, sp * cr], [0.0, cr, -sr], [-sp, cp * sr, cp * cr]])


def level_range_data(data: RangeData, roll: float, pitch: float) -> RangeData:
    """The scan projected onto the horizontal plane (see the module docstring)."""
    a = tilt_matrix(roll, pitch)[:2, :2].T  # row vectors: p' = p · Aᵀ
    return replace(
        data,
        origin=data.origin @ a,
        hits=data.hits @ a,
        misses=data.misses @ a,
    )


def _valid_orientation(q: F64 | None) -> bool:
    return q is not None and bool(np.all(np.isfinite(q))) and float(np.linalg.norm(q)) > 0.5


class GravityEstimator:
    """Streams IMU messages, answers the tilt of the tracking frame at a time.

    ``mount`` is the IMU's rotation in the tracking frame (3x3, IMU vectors → tracking frame).
    Messages must come in stamp order (the mapper's stream is); virtual IMU messages (gravity
    only, "at rest, upright" by construction) carry no tilt and are ignored.
    """

    def __init__(self, time_constant: float = 10.0, mount: F64 | None = None) -> None:
        self.tilt_gain = 1.0 / time_constant
        self.mount = np.eye(3) if mount is None else np.asarray(mount, dtype=np.float64)
        self.messages = 0
        self.skipped = 0
        self.max_tilt = 0.0  # largest tilt seen (rad), for the report
        self._t: list[float] = []
        self._up: list[F64] = []  # unit "up" in the tracking frame, per sample
        # raw samples waiting for integration: (stamp, gyro, accel)
        self._raw: list[tuple[float, F64, F64]] = []
        # last integrated sample, the start of the next batch: (stamp, gyro, accel, quaternion)
        self._state: tuple[float, F64, F64, F64] | None = None
        self._t0: float | None = None  # first IMU stamp

    def add(self, msg: Imu) -> None:
        if msg.virtual:
            return
        g = np.asarray(msg.angular_velocity, dtype=np.float64)
        a = np.asarray(msg.linear_acceleration, dtype=np.float64)
        t = float(msg.stamp)
        if not (math.isfinite(t) and np.all(np.isfinite(g)) and np.all(np.isfinite(a))):
            self.skipped += 1
            return
        if (self._raw and t < self._raw[-1][0]) or (self._t and t < self._t[-1]):
            self.skipped += 1  # out of order: the history must stay sorted
            return
        self.messages += 1
        if self._t0 is None:
            self._t0 = t
        q = None if msg.orientation is None else np.asarray(msg.orientation, dtype=np.float64)
        if q is not None and _valid_orientation(q):
            self._integrate()
            q = se3.quat_normalize(q)
            self._push(t, q)
            self._state = (t, g, a, q)  # gyro-only samples later continue from here
            self._t0 = -math.inf  # a reported orientation needs no start-up averaging
            return
        self._raw.append((t, g, a))
        if len(self._raw) >= _BATCH:
            self._integrate()

    def _push(self, t: float, q: F64) -> None:
        up = self.mount @ se3.quat_to_matrix(q)[2, :]  # world z in IMU axes → tracking axes
        up = up / np.linalg.norm(up)
        self._t.append(t)
        self._up.append(up)
        self.max_tilt = max(self.max_tilt, math.acos(min(1.0, abs(float(up[2])))))
        if len(self._t) > 2 * _KEEP:
            del self._t[:_KEEP], self._up[:_KEEP]

    def _integrate(self) -> None:
        while self._raw:
            # Start-up: the correction gain is 1 / (seconds since the first sample) until that
            # falls to 1 / time constant, i.e. a running mean of the measured gravity rather
            # than the first samples' reading held for a time constant (a robot that starts
            # off accelerating would read 3.5° of tilt at 0.6 m/s² and keep most of it).
            gain = self.tilt_gain
            n = len(self._raw)
            elapsed = self._raw[0][0] - (self._t0 if self._t0 is not None else self._raw[0][0])
            if elapsed * self.tilt_gain < 1.0:
                n = min(n, _STARTUP_CHUNK)
                gain = 1.0 / max(elapsed, 1e-3) if self._state is not None else gain
            self._integrate_chunk(self._raw[:n], gain)
            del self._raw[:n]

    def _integrate_chunk(self, raw: list[tuple[float, F64, F64]], gain: float) -> None:
        if self._state is None:
            t0 = None
            stamps = np.array([r[0] for r in raw])
            gyro = np.array([r[1] for r in raw])
            accel = np.array([r[2] for r in raw])
            q0 = None  # levelled from the first accelerometer samples
        else:
            t0, g0, a0, q0 = self._state
            stamps = np.array([t0] + [r[0] for r in raw])
            gyro = np.array([g0] + [r[1] for r in raw])
            accel = np.array([a0] + [r[2] for r in raw])
        q = integrate_orientation(stamps, gyro, accel, q0=q0, tilt_gain=gain)
        first = 0 if t0 is None else 1
        for k in range(first, len(stamps)):
            self._push(float(stamps[k]), q[k])
        self._state = (float(stamps[-1]), gyro[-1], accel[-1], q[-1])

    def up_at(self, t: float) -> F64 | None:
        """Unit "up" in the tracking frame at ``t`` (held beyond the ends), None before any IMU."""
        self._integrate()
        if not self._t:
            return None
        i = bisect_left(self._t, t)
        if i == 0:
            return self._up[0]
        if i == len(self._t):
            return self._up[-1]
        t0, t1 = self._t[i - 1], self._t[i]
        w = (t - t0) / (t1 - t0) if t1 > t0 else 1.0
        u = (1.0 - w) * self._up[i - 1] + w * self._up[i]
        return u / np.linalg.norm(u)

    def tilt_at(self, t: float) -> tuple[float, float] | None:
        """``(roll, pitch)`` of the tracking frame at ``t``; None before any IMU message."""
        up = self.up_at(t)
        return None if up is None else tilt_from_up(up)

    def level(self, data: RangeData) -> RangeData:
        """``data`` levelled by the tilt at its stamp (unchanged before any IMU message)."""
        tilt = self.tilt_at(data.stamp)
        return data if tilt is None else level_range_data(data, *tilt)
