"""Gravity alignment of 2D range data from an IMU (Cartographer's gravity-aligned local frame).

A 2D scanner on a robot that rolls or pitches (ramps, braking, uneven floor) scans a tilted
plane: a wall at horizontal distance D along a beam that is tilted by ε out of the horizontal is
seen at range D / cos ε, so the scan looks stretched along the tilt axis. Cartographer rotates
each scan by the IMU's gravity estimate before projecting it to 2D; so does this module.

The tilt at a time comes from the IMU's own orientation when it reports one, else from the
strapdown orientation of :mod:`surveyor.odometry.imu_mechanization` (gyro integration with a
complementary tilt correction toward the measured gravity; the time constant is Cartographer's
``imu_gravity_time_constant``; during the first time constant the correction is a running mean
of the measured gravity instead). Only the tilt is used: it depends on the direction of "up" in
the tracking frame alone, not on the (drifting) yaw.

The accelerometer measures gravity plus the robot's own acceleration, and a horizontal
acceleration ``a`` reads as ``atan(a / g)`` of tilt: turning (``ω × v``), speeding up and
braking would tip the scans on flat ground. So the motion is taken out first: the accelerations
of the IMU's point on the robot from local SLAM's matched poses (:mod:`.matched_motion`), fed by
:meth:`GravityEstimator.add_matched_pose`. The IMU samples wait for the matches that cover them
(about one scan period); a scan asked about meanwhile gets the last corrected tilt turned by the
gyro alone. Samples no match covers (before the first scans, across gaps) correct the tilt only
while the yaw rate is small (no centripetal term). Braking in a straight line cannot be told
from a tilt without the matches; the long time constant is what is left against it.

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
from surveyor.mapping.matched_motion import MatchedMotion
from surveyor.odometry.imu_mechanization import integrate_orientation
from surveyor.sensors.scan_points import RangeData

_BATCH = 256  # raw IMU samples integrated at a time (numba kernel on a batch, not per sample)
_STARTUP_CHUNK = 10  # samples per call while the start-up gain changes
_KEEP = 4096  # samples of tilt history kept (≈ 40 s at 100 Hz): scans wait ≤ a second or so
_Z = np.array([0.0, 0.0, 1.0])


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

    Motion (see the module docstring): with ``compensate_motion``, samples wait (at most
    ``motion_wait`` s behind the newest) until the matched poses (:meth:`add_matched_pose`)
    cover their stamp, and the accelerometer corrects the tilt with the motion's acceleration
    taken out (velocities from matches at least ``motion_window`` s apart). Samples the motion
    does not cover correct it only while the yaw rate is below ``max_yaw_rate``. Either way,
    only while ``||a| − g|`` < ``accel_tolerance``.
    """

    def __init__(
        self,
        time_constant: float = 10.0,
        mount: F64 | None = None,
        *,
        compensate_motion: bool = True,
        accel_tolerance: float = 0.2,
        max_yaw_rate: float = 0.2,
        motion_wait: float = 1.0,
        motion_window: float = 0.25,
    ) -> None:
        self.tilt_gain = 1.0 / time_constant
        self.mount = np.eye(3) if mount is None else np.asarray(mount, dtype=np.float64)
        self.motion = (
            MatchedMotion(window=motion_window, max_gap=motion_wait) if compensate_motion else None
        )
        self.accel_tolerance = accel_tolerance
        self.max_yaw_rate = max_yaw_rate
        self.motion_wait = motion_wait
        self.messages = 0
        self.skipped = 0
        self.compensated = 0  # samples corrected with the matched motion taken out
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
            self._integrate(everything=True)
            q = se3.quat_normalize(q)
            self._push(t, q)
            self._state = (t, g, a, q)  # gyro-only samples later continue from here
            self._t0 = -math.inf  # a reported orientation needs no start-up averaging
            return
        self._raw.append((t, g, a))
        if len(self._raw) % _BATCH == 0:  # (those waiting for the motion are tried again later)
            self._integrate()

    def add_matched_pose(self, stamp: float, pose: F64) -> None:
        """A scan's matched pose (tracking frame in the local SLAM frame): the motion."""
        if self.motion is not None:
            self.motion.add_pose(stamp, pose)

    def _push(self, t: float, q: F64) -> None:
        up = self._up_of(q)
        self._t.append(t)
        self._up.append(up)
        self.max_tilt = max(self.max_tilt, math.acos(min(1.0, abs(float(up[2])))))
        if len(self._t) > 2 * _KEEP:
            del self._t[:_KEEP], self._up[:_KEEP]

    def _up_of(self, q: F64) -> F64:
        up = self.mount @ se3.quat_to_matrix(q)[2, :]  # world z in IMU axes → tracking axes
        return up / np.linalg.norm(up)

    def _ready(self) -> int:
        """How many of the waiting samples can be integrated: those the matched motion covers,
        and those that waited ``motion_wait`` for it (all without motion compensation)."""
        if self.motion is None or not self._raw:
            return len(self._raw)
        stamps = np.array([r[0] for r in self._raw])
        until = stamps[-1] - self.motion_wait
        span = self.motion.span
        if span is not None:
            until = max(until, span[1])
        return int(np.searchsorted(stamps, until, side="right"))

    def _integrate(self, everything: bool = False) -> None:
        ready = len(self._raw) if everything else self._ready()
        while ready > 0:
            # Start-up: the correction gain is 1 / (seconds since the first sample) until that
            # falls to 1 / time constant, i.e. a running mean of the measured gravity rather
            # than the first samples' reading held for a time constant.
            gain = self.tilt_gain
            n = ready
            elapsed = self._raw[0][0] - (self._t0 if self._t0 is not None else self._raw[0][0])
            if elapsed * self.tilt_gain < 1.0:
                n = min(n, _STARTUP_CHUNK)
                gain = 1.0 / max(elapsed, 1e-3) if self._state is not None else gain
            self._integrate_chunk(self._raw[:n], gain)
            del self._raw[:n]
            ready -= n

    def _gravity_reading(self, stamps: F64, gyro: F64, accel: F64) -> tuple[F64, int]:
        """The accelerometer samples as readings of gravity (IMU frame): the matched motion's
        acceleration taken out where it covers them; elsewhere zero (no reading: the filter
        skips it) while the robot turns faster than ``max_yaw_rate``; and how many the matched
        motion covers."""
        span = None if self.motion is None else self.motion.span
        known = np.zeros(len(stamps), dtype=bool)
        if span is not None and self.motion is not None:
            known = (stamps >= span[0]) & (stamps <= span[1])
        # The motion is horizontal: into the tracking frame by the current tilt, its ω the
        # gyro's rate about "up"; with no tilt yet, the tilt of the readings themselves (a
        # fixed point, reached in a few rounds).
        up = self._up_of(self._state[3]) if self._state is not None else _Z
        out = accel
        for _ in range(1 if self._state is not None or not np.any(known) else 4):
            yaw_rate = gyro @ self.mount.T @ up
            out = accel.copy()
            if np.any(known) and self.motion is not None:
                m = np.zeros((int(known.sum()), 3))  # heading-aligned level frame
                m[:, :2] = self.motion.acceleration(stamps[known], yaw_rate[known])
                out[known] -= m @ tilt_matrix(*tilt_from_up(up)) @ self.mount
            out[~known & (np.abs(yaw_rate) > self.max_yaw_rate)] = 0.0
            mean = self.mount @ out.mean(axis=0)
            up = mean / np.linalg.norm(mean) if np.linalg.norm(mean) > 0.0 else _Z
        return out, int(known.sum())

    def _integrate_chunk(self, raw: list[tuple[float, F64, F64]], gain: float) -> None:
        stamps = np.array([r[0] for r in raw])
        gyro = np.array([r[1] for r in raw])
        accel, known = self._gravity_reading(stamps, gyro, np.array([r[2] for r in raw]))
        self.compensated += known
        if self._state is not None:  # the batch starts at the last integrated sample
            t0, g0, a0, q0 = self._state
            stamps = np.concatenate([[t0], stamps])
            gyro, accel = np.vstack([g0, gyro]), np.vstack([a0, accel])
        q = integrate_orientation(
            stamps,
            gyro,
            accel,
            q0=None if self._state is None else self._state[3],  # else level from the first
            tilt_gain=gain,
            accel_tolerance=self.accel_tolerance,
        )
        for k in range(0 if self._state is None else 1, len(stamps)):
            self._push(float(stamps[k]), q[k])
        self._state = (float(stamps[-1]), gyro[-1], accel[-1], q[-1])

    def _waiting_ups(self) -> tuple[list[float], list[F64]]:
        """The samples still waiting, turned by the gyro alone from the last integrated one."""
        if not self._raw:
            return [], []
        stamps = np.array([r[0] for r in self._raw])
        gyro = np.array([r[1] for r in self._raw])
        if self._state is None:
            # Nothing integrated yet: "up" is the mean gravity reading, each sample's turned
            # by the gyro into the first sample's axes (the start-up running mean, at once).
            accel, _ = self._gravity_reading(stamps, gyro, np.array([r[2] for r in self._raw]))
            r = se3.quat_to_matrix(integrate_orientation(stamps, gyro))  # sample → first axes
            mean = np.einsum("kij,kj->i", r, accel)
            if not np.linalg.norm(mean) > 0.0:  # no reading: the tracking frame's own z
                return list(stamps), [_Z] * len(stamps)
            ups = np.einsum("kji,j->ki", r, mean / np.linalg.norm(mean)) @ self.mount.T
            return list(stamps), list(ups / np.linalg.norm(ups, axis=1, keepdims=True))
        t0, g0, _, q0 = self._state
        q = integrate_orientation(np.concatenate([[t0], stamps]), np.vstack([g0, gyro]), q0=q0)
        return list(stamps), [self._up_of(x) for x in q[1:]]

    def up_at(self, t: float) -> F64 | None:
        """Unit "up" in the tracking frame at ``t`` (held beyond the ends), None before any IMU."""
        self._integrate()
        ts, ups = self._t, self._up
        if self._raw and (not ts or t > ts[-1]):
            wt, wu = self._waiting_ups()
            ts, ups = ts[-1:] + wt, ups[-1:] + wu
        if not ts:
            return None
        i = bisect_left(ts, t)
        if i == 0:
            return ups[0]
        if i == len(ts):
            return ups[-1]
        t0, t1 = ts[i - 1], ts[i]
        w = (t - t0) / (t1 - t0) if t1 > t0 else 1.0
        u = (1.0 - w) * ups[i - 1] + w * ups[i]
        return u / np.linalg.norm(u)

    def tilt_at(self, t: float) -> tuple[float, float] | None:
        """``(roll, pitch)`` of the tracking frame at ``t``; None before any IMU message."""
        up = self.up_at(t)
        return None if up is None else tilt_from_up(up)

    def level(self, data: RangeData) -> RangeData:
        """``data`` levelled by the tilt at its stamp (unchanged before any IMU message)."""
        tilt = self.tilt_at(data.stamp)
        return data if tilt is None else level_range_data(data, *tilt)
