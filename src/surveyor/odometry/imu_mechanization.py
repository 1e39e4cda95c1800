"""Strapdown IMU mechanization (seed 004 Fig. 9, Eq. 12-14): orientation, gravity, position.

Conventions: quaternions ``(x, y, z, w)`` rotate sensor-frame vectors into the world frame
(z up); gyro rates are in the sensor frame; the accelerometer measures specific force, so a
sensor at rest reads ``+g`` along the world's up axis.

1. Orientation: the gyro rates (minus bias) are integrated by the quaternion exponential map,
   ``q_{k+1} = q_k ⊗ exp(ω̄·Δt)`` with ``ω̄`` the mean rate of the interval's two samples
   (``exact``), or its first-order truncation ``[ω̄Δt/2, 1]`` renormalised (``first_order``).
   A complementary tilt correction then turns the predicted "up" direction a fraction
   ``tilt_gain·Δt`` of the way toward the measured specific force, only while ``|a| ≈ g``
   (the accelerometer then sees mostly gravity). The correction axis is horizontal, so it
   leaves yaw alone: yaw is the gyro's alone and drifts with its bias.
2. Gravity removal and frame change (Eq. 12): ``a_world = R(q)·(a_raw − b_a) − [0, 0, g]`` —
   the seed subtracts ``g`` before rotating; both must be expressed in one frame, and
   subtracting ``R(q)ᵀ·[0, 0, g]`` in the sensor frame (:func:`remove_gravity`) is the same.
3. Velocity and position (Eq. 13-14) by integrating ``a_world`` twice.

Double-integrated acceleration drifts quadratically: a constant residual acceleration ``b``
(accelerometer bias, or a tilt error ``δ`` leaking ``g·δ`` of gravity) gives a velocity
error ``b·t`` and a position error ``½·b·t²``. Seed 004 Fig. 15 shows it: the velocity does not
return to zero when the vehicle stops, the integrated position keeps growing after the stop
(4.2 cm estimated for 10 cm driven). Use the positions over seconds only, or fused with wheel
odometry or LiDAR; the orientation (above all its tilt) is what the IMU gives reliably.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Literal

import numpy as np
from numba import njit
from numpy.typing import ArrayLike, NDArray

from surveyor.core import se2, se3
from surveyor.core.arrays import F64
from surveyor.core.errors import SurveyorError
from surveyor.core.messages import Imu

GRAVITY = 9.80665
GyroIntegration = Literal["exact", "first_order"]
AccelIntegration = Literal["trapezoid", "euler"]


# ---------------------------------------------------------------------------------- orientation


def quat_exp(rotvec: ArrayLike) -> F64:
    """Unit quaternions ``(..., 4)`` of rotation vectors ``(..., 3)`` (axis · angle), exact."""
    rv = np.asarray(rotvec, dtype=np.float64)
    angle = np.linalg.norm(rv, axis=-1, keepdims=True)
    # sin(angle/2)/angle = sinc(angle / 2π) / 2: no division, exact at zero
    k = 0.5 * np.sinc(angle / (2.0 * np.pi))
    return np.concatenate([rv * k, np.cos(angle / 2.0)], axis=-1)


@njit(cache=True)
def _qmul(
    ax: float, ay: float, az: float, aw: float, bx: float, by: float, bz: float, bw: float
) -> tuple[float, float, float, float]:
    return (
        aw * bx + ax * bw + ay * bz - az * by,
        aw * by - ax * bz + ay * bw + az * bx,
        aw * bz + ax * by - ay * bx + az * bw,
        aw * bw - ax * bx - ay * by - az * bz,
    )


@njit(cache=True)
def _exp(rx: float, ry: float, rz: float, exact: bool) -> tuple[float, float, float, float]:
    if exact:
        a = math.sqrt(rx * rx + ry * ry + rz * rz)
        k = 0.5 - a * a / 48.0 if a < 1e-6 else math.sin(a / 2.0) / a
        return rx * k, ry * k, rz * k, math.cos(a / 2.0)
    n = math.sqrt(1.0 + 0.25 * (rx * rx + ry * ry + rz * rz))
    return 0.5 * rx / n, 0.5 * ry / n, 0.5 * rz / n, 1.0 / n


@njit(cache=True)
def _orientation_kernel(
    dt: F64,
    gyro: F64,
    accel: F64,
    q0: F64,
    exact: bool,
    tilt_gain: float,
    gravity: float,
    accel_tolerance: float,
) -> tuple[F64, NDArray[np.bool_]]:
    n = gyro.shape[0]
    out = np.empty((n, 4))
    corrected = np.zeros(n, dtype=np.bool_)
    x, y, z, w = q0[0], q0[1], q0[2], q0[3]
    out[0, 0], out[0, 1], out[0, 2], out[0, 3] = x, y, z, w
    for k in range(1, n):
        h = dt[k - 1]
        rx = 0.5 * (gyro[k - 1, 0] + gyro[k, 0]) * h
        ry = 0.5 * (gyro[k - 1, 1] + gyro[k, 1]) * h
        rz = 0.5 * (gyro[k - 1, 2] + gyro[k, 2]) * h
        ex, ey, ez, ew = _exp(rx, ry, rz, exact)
        x, y, z, w = _qmul(x, y, z, w, ex, ey, ez, ew)
        if tilt_gain > 0.0:
            a0, a1, a2 = accel[k, 0], accel[k, 1], accel[k, 2]
            na = math.sqrt(a0 * a0 + a1 * a1 + a2 * a2)
            if na > 0.0 and abs(na - gravity) < accel_tolerance:
                a0, a1, a2 = a0 / na, a1 / na, a2 / na
                # predicted "up" in the sensor frame: third row of R(q)
                u0 = 2.0 * (x * z - y * w)
                u1 = 2.0 * (y * z + x * w)
                u2 = 1.0 - 2.0 * (x * x + y * y)
                c0 = a1 * u2 - a2 * u1  # a × u: turning by +angle about it moves u toward a
                c1 = a2 * u0 - a0 * u2
                c2 = a0 * u1 - a1 * u0
                s = math.sqrt(c0 * c0 + c1 * c1 + c2 * c2)
                if s > 1e-12:
                    ang = math.atan2(s, a0 * u0 + a1 * u1 + a2 * u2) * min(1.0, tilt_gain * h)
                    f = ang / s
                    ex, ey, ez, ew = _exp(c0 * f, c1 * f, c2 * f, True)
                    x, y, z, w = _qmul(x, y, z, w, ex, ey, ez, ew)
                corrected[k] = True
        nq = math.sqrt(x * x + y * y + z * z + w * w)
        x, y, z, w = x / nq, y / nq, z / nq, w / nq
        out[k, 0], out[k, 1], out[k, 2], out[k, 3] = x, y, z, w
    return out, corrected


def level_quaternion(accel: ArrayLike) -> F64:
    """Roll and pitch (yaw 0) that make a resting sensor's specific force point up."""
    ax, ay, az = np.asarray(accel, dtype=np.float64).reshape(3)
    roll = math.atan2(ay, az)
    pitch = math.atan2(-ax, math.hypot(ay, az))
    return se3.from_rpy(roll, pitch, 0.0)


def _as_series(stamps: ArrayLike, *arrays: ArrayLike) -> tuple[F64, ...]:
    t = np.asarray(stamps, dtype=np.float64).reshape(-1)
    out = [t]
    for a in arrays:
        v = np.ascontiguousarray(np.asarray(a, dtype=np.float64).reshape(-1, 3))
        if len(v) != len(t):
            raise ValueError(f"{len(t)} stamps but {len(v)} samples")
        out.append(v)
    return tuple(out)


def integrate_orientation(
    stamps: ArrayLike,
    gyro: ArrayLike,
    accel: ArrayLike | None = None,
    *,
    q0: ArrayLike | None = None,
    gyro_bias: ArrayLike | None = None,
    method: GyroIntegration = "exact",
    tilt_gain: float = 0.5,
    gravity: float = GRAVITY,
    accel_tolerance: float = 0.2,
    level_samples: int = 10,
) -> F64:
    """Orientations ``(N, 4)`` (x y z w, sensor → world) from gyro rates.

    ``accel`` switches on the tilt correction (``tilt_gain`` per second, only on samples with
    ``||a| − g| < accel_tolerance`` m/s²). Without ``q0`` the start is level according to the
    mean of the first ``level_samples`` accelerometer samples (yaw 0) — a single sample's noise
    would tilt it, and every 1 mrad of tilt leaks 1 cm/s² of gravity into the accelerations —
    or the identity without ``accel``. Intervals with non-increasing stamps add no rotation.
    """
    if method not in ("exact", "first_order"):
        raise ValueError(f"unknown gyro integration {method!r}")
    if accel is None:
        t, g = _as_series(stamps, gyro)
        a = np.zeros_like(g)
        tilt_gain = 0.0
    else:
        t, g, a = _as_series(stamps, gyro, accel)
    if len(t) == 0:
        return np.zeros((0, 4))
    if gyro_bias is not None:
        g = g - np.asarray(gyro_bias, dtype=np.float64).reshape(1, 3)
    if q0 is not None:
        start = se3.quat_normalize(np.asarray(q0, dtype=np.float64).reshape(4))
    elif accel is not None and np.linalg.norm(a[: max(level_samples, 1)].mean(axis=0)) > 0:
        start = level_quaternion(a[: max(level_samples, 1)].mean(axis=0))
    else:
        start = np.array([0.0, 0.0, 0.0, 1.0])
    dt = np.clip(np.diff(t), 0.0, None)
    q, _ = _orientation_kernel(
        dt, g, a, start, method == "exact", float(tilt_gain), float(gravity), accel_tolerance
    )
    return q


# ------------------------------------------------------------------------------------ gyro bias


def standstill_mask(
    stamps: ArrayLike,
    gyro: ArrayLike,
    accel: ArrayLike,
    *,
    window: float = 0.5,
    gyro_std: float = 0.01,
    accel_std: float = 0.05,
    max_rate: float = 0.05,
) -> NDArray[np.bool_]:
    """Samples inside some ``window``-second stretch where the IMU looks at rest.

    At rest both sensors show only noise: every axis's standard deviation within the window is
    below ``gyro_std`` (rad/s) and ``accel_std`` (m/s²). A steady turn is just as quiet, so the
    mean rate must also stay below ``max_rate`` (rad/s, above any plausible gyro bias); a turn
    slower than that at a perfectly constant rate would still pass.
    """
    t, g, a = _as_series(stamps, gyro, accel)
    n = len(t)
    mask = np.zeros(n, dtype=bool)
    if n < 3:
        return mask
    dts = np.diff(t)
    step = float(np.median(dts[dts > 0])) if np.any(dts > 0) else 0.0
    w = int(max(3, round(window / step))) if step > 0 else n
    if w > n:
        return mask
    x = np.hstack([g, a])
    x = x - x.mean(axis=0)  # centred sums keep the variance from cancelling badly
    c1 = np.vstack([np.zeros((1, 6)), np.cumsum(x, axis=0)])
    c2 = np.vstack([np.zeros((1, 6)), np.cumsum(x * x, axis=0)])
    s1 = c1[w:] - c1[:-w]
    s2 = c2[w:] - c2[:-w]
    mean = s1 / w
    std = np.sqrt(np.clip(s2 / w - mean * mean, 0.0, None))
    g_mean = mean[:, :3] + g.mean(axis=0)
    quiet = (
        (std[:, :3] < gyro_std).all(axis=1)
        & (std[:, 3:] < accel_std).all(axis=1)
        & (np.linalg.norm(g_mean, axis=1) < max_rate)
    )
    # a sample is at rest when any quiet window covers it
    marks = np.zeros(n + 1)
    starts = np.flatnonzero(quiet)
    np.add.at(marks, starts, 1.0)
    np.add.at(marks, starts + w, -1.0)
    mask = np.cumsum(marks[:n]) > 0
    return mask


def estimate_gyro_bias(
    stamps: ArrayLike,
    gyro: ArrayLike,
    accel: ArrayLike,
    *,
    interval: tuple[float, float] | None = None,
    window: float = 0.5,
    gyro_std: float = 0.01,
    accel_std: float = 0.05,
    max_rate: float = 0.05,
) -> F64:
    """Gyro bias ``(3,)``: the mean rate while at rest.

    The rest samples are those within ``interval`` ``(t_start, t_end)`` when given, else the
    ones :func:`standstill_mask` finds. Raises ``SurveyorError`` when there are none.
    """
    t, g, a = _as_series(stamps, gyro, accel)
    if interval is not None:
        mask = (t >= interval[0]) & (t <= interval[1])
        where = f"in [{interval[0]}, {interval[1]}] s"
    else:
        mask = standstill_mask(
            t, g, a, window=window, gyro_std=gyro_std, accel_std=accel_std, max_rate=max_rate
        )
        where = f"in any {window} s window"
    if not mask.any():
        raise SurveyorError(f"no IMU samples at rest {where}: cannot estimate the gyro bias")
    return g[mask].mean(axis=0)


# --------------------------------------------------------------------- gravity and frame change


def body_to_world(quats: ArrayLike, vectors: ArrayLike) -> F64:
    """Sensor-frame vectors ``(N, 3)`` expressed in the world frame."""
    r = se3.quat_to_matrix(quats)
    return np.einsum("...ij,...j->...i", r, np.asarray(vectors, dtype=np.float64))


def gravity_in_sensor(quats: ArrayLike, gravity: float = GRAVITY) -> F64:
    """What an accelerometer at rest reads in each orientation: ``R(q)ᵀ·[0, 0, g]``."""
    r = se3.quat_to_matrix(quats)
    return gravity * r[..., 2, :]


def remove_gravity(quats: ArrayLike, accel: ArrayLike, gravity: float = GRAVITY) -> F64:
    """Eq. 12 in the sensor frame: motion acceleration ``a_raw − R(q)ᵀ·g`` (sensor axes)."""
    return np.asarray(accel, dtype=np.float64) - gravity_in_sensor(quats, gravity)


def world_acceleration(
    quats: ArrayLike,
    accel: ArrayLike,
    gravity: float = GRAVITY,
    accel_bias: ArrayLike | None = None,
) -> F64:
    """Eq. 12 plus the frame change: ``R(q)·(a_raw − b_a) − [0, 0, g]``, world axes."""
    a = np.asarray(accel, dtype=np.float64)
    if accel_bias is not None:
        a = a - np.asarray(accel_bias, dtype=np.float64)
    out = body_to_world(quats, a)
    out[..., 2] -= gravity
    return out


# ------------------------------------------------------------------------- double integration


def integrate_acceleration(
    stamps: ArrayLike,
    acc_world: ArrayLike,
    v0: ArrayLike | None = None,
    p0: ArrayLike | None = None,
    method: AccelIntegration = "trapezoid",
) -> tuple[F64, F64]:
    """Velocities and positions ``(N, 3)`` from world accelerations (Eq. 13-14).

    ``euler`` is the seed's ``v_k = v_{k−1} + a_k·Δt``, ``p_k = p_{k−1} + v_k·Δt``;
    ``trapezoid`` averages the interval's end values, exact for piecewise-linear
    acceleration. Either way errors grow with t² (see the module docstring).
    """
    t, a = _as_series(stamps, acc_world)
    v_start = np.zeros(3) if v0 is None else np.asarray(v0, dtype=np.float64).reshape(3)
    p_start = np.zeros(3) if p0 is None else np.asarray(p0, dtype=np.float64).reshape(3)
    dt = np.clip(np.diff(t), 0.0, None)[:, None]
    if method == "euler":
        dv = a[1:] * dt
    elif method == "trapezoid":
        dv = 0.5 * (a[1:] + a[:-1]) * dt
    else:
        raise ValueError(f"unknown acceleration integration {method!r}")
    vel = v_start + np.vstack([np.zeros((1, 3)), np.cumsum(dv, axis=0)])
    dp = vel[1:] * dt if method == "euler" else 0.5 * (vel[1:] + vel[:-1]) * dt
    pos = p_start + np.vstack([np.zeros((1, 3)), np.cumsum(dp, axis=0)])
    return vel, pos


@dataclass(slots=True)
class ImuTrack:
    stamps: F64  # (N,)
    orientation: F64  # (N, 4) x y z w, sensor → world
    acceleration: F64  # (N, 3) world frame, gravity removed
    velocity: F64  # (N, 3)
    position: F64  # (N, 3): drifts as t² — see the module docstring


def mechanize(
    stamps: ArrayLike,
    gyro: ArrayLike,
    accel: ArrayLike,
    *,
    q0: ArrayLike | None = None,
    v0: ArrayLike | None = None,
    p0: ArrayLike | None = None,
    gyro_bias: ArrayLike | None = None,
    accel_bias: ArrayLike | None = None,
    gravity: float = GRAVITY,
    tilt_gain: float = 0.5,
    accel_tolerance: float = 0.2,
    gyro_method: GyroIntegration = "exact",
    accel_method: AccelIntegration = "trapezoid",
) -> ImuTrack:
    """The whole strapdown chain of the module docstring on one IMU record."""
    t, g, a = _as_series(stamps, gyro, accel)
    q = integrate_orientation(
        t,
        g,
        a,
        q0=q0,
        gyro_bias=gyro_bias,
        method=gyro_method,
        tilt_gain=tilt_gain,
        gravity=gravity,
        accel_tolerance=accel_tolerance,
    )
    acc = world_acceleration(q, a, gravity, accel_bias)
    vel, pos = integrate_acceleration(t, acc, v0, p0, accel_method)
    return ImuTrack(t, q, acc, vel, pos)


# ------------------------------------------------------------------------------------------ yaw


def imu_arrays(messages: Sequence[Imu]) -> tuple[F64, F64, F64, F64]:
    """``stamps (N,)``, ``gyro (N, 3)``, ``accel (N, 3)``, ``orientation (N, 4)`` (zeros: none)."""
    n = len(messages)
    stamps = np.fromiter((m.stamp for m in messages), dtype=np.float64, count=n)
    gyro = np.array([m.angular_velocity for m in messages], dtype=np.float64).reshape(n, 3)
    accel = np.array([m.linear_acceleration for m in messages], dtype=np.float64).reshape(n, 3)
    orient = np.zeros((n, 4))
    for i, m in enumerate(messages):
        if m.orientation is not None:
            orient[i] = m.orientation
    return stamps, gyro, accel, orient


def yaw_from_imu(
    stamps: ArrayLike,
    gyro: ArrayLike,
    accel: ArrayLike,
    orientation: ArrayLike | None = None,
    *,
    gyro_bias: ArrayLike | None = None,
    tilt_gain: float = 0.5,
) -> F64:
    """Yaw ``(N,)`` in [-pi, pi): the IMU's own orientation where it gives one, else the gyro.

    Rows of ``orientation`` with a (near) zero quaternion mean "no orientation"; there the yaw
    continues from the nearest earlier reported yaw (or back from the first one) by the
    integrated gyro (tilt-corrected, so a tilted sensor's yaw is still the world yaw). With no
    orientation at all the yaw starts at 0. An IMU's yaw reference (magnetic north, power-on
    heading) is its own: compare yaw changes, not absolute yaw, with other sources.
    """
    t, g, a = _as_series(stamps, gyro, accel)
    n = len(t)
    valid = np.zeros(n, dtype=bool)
    q_imu = np.zeros((n, 4))
    if orientation is not None:
        q_imu = np.asarray(orientation, dtype=np.float64).reshape(-1, 4)
        if len(q_imu) != n:
            raise ValueError(f"{n} stamps but {len(q_imu)} orientations")
        valid = np.linalg.norm(q_imu, axis=1) > 0.5
    if valid.all() and n > 0:
        return se2.wrap_angle(se3.quat_to_yaw(q_imu))
    q0 = q_imu[np.argmax(valid)] if valid.any() else None
    gyro_yaw = np.unwrap(
        se3.quat_to_yaw(
            integrate_orientation(t, g, a, q0=q0, gyro_bias=gyro_bias, tilt_gain=tilt_gain)
        )
    )
    if not valid.any():
        return se2.wrap_angle(gyro_yaw)
    idx = np.where(valid, np.arange(n), -1)
    last = np.maximum.accumulate(idx)
    anchor = np.where(last >= 0, last, np.argmax(valid))
    anchor_yaw = se3.quat_to_yaw(q_imu[anchor])
    return se2.wrap_angle(anchor_yaw + gyro_yaw - gyro_yaw[anchor])
