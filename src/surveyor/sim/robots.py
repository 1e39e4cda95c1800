"""Robots that follow a route: pure pursuit on a differential-drive or Ackermann base.

The controller and the kinematics run at ``robot.rate`` (200 Hz by default) inside one numba
kernel. Controls are held constant over each step and each step is integrated exactly (a
circular arc), so ``Motion.pose_at`` gives the exact pose at any time, not an approximation.
Ackermann ``base_link`` is the rear-axle centre, so its yaw rate is ``v · tan(δ) / wheelbase``.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from numba import njit
from numpy.typing import NDArray

from surveyor.core import se2
from surveyor.core.arrays import F64
from surveyor.sim.config import RobotConfig
from surveyor.sim.route import Path

DIFF_DRIVE = 0
ACKERMANN = 1


@dataclass(slots=True)
class Motion:
    """Ground truth at the integration rate; controls at index k act over ``[t_k, t_k + dt)``."""

    kind: str
    dt: float
    t: F64  # (N,) seconds from the start
    pose: F64  # (N, 3) map frame
    v: F64  # (N,) m/s
    w: F64  # (N,) rad/s
    steer: F64  # (N,) rad (zero for differential drive)
    accel: F64  # (N,) m/s^2 longitudinal
    yaw_accel: F64  # (N,) rad/s^2
    distance: F64  # (N,) cumulative distance driven by base_link

    @property
    def duration(self) -> float:
        return float(self.t[-1])

    def index(self, t: F64) -> NDArray[np.int64]:
        k = np.floor(np.asarray(t, dtype=np.float64) / self.dt + 1e-9).astype(np.int64)
        return np.clip(k, 0, len(self.t) - 1)

    def pose_at(self, t: F64) -> F64:
        """Exact poses at times ``t`` (seconds from the start), shape ``(len(t), 3)``."""
        t = np.atleast_1d(np.asarray(t, dtype=np.float64))
        k = self.index(t)
        tau = np.clip(t - self.t[k], 0.0, None)
        return arc(self.pose[k], self.v[k] * tau, self.w[k] * tau)

    def sample(self, values: F64, t: F64) -> F64:
        """A held (piecewise constant) control signal at times ``t``."""
        return values[self.index(np.atleast_1d(t))]

    def distance_at(self, t: F64) -> F64:
        t = np.atleast_1d(np.asarray(t, dtype=np.float64))
        return np.interp(t, self.t, self.distance)

    def wheel_distances_at(self, t: F64, track_width: float) -> tuple[F64, F64]:
        """Cumulative left/right wheel travel (m) of a differential drive at times ``t``."""
        t = np.atleast_1d(np.asarray(t, dtype=np.float64))
        turn = np.concatenate([[0.0], np.cumsum(self.w[:-1] * self.dt)]) * (track_width / 2)
        ang = np.interp(t, self.t, turn)
        d = self.distance_at(t)
        return d - ang, d + ang


def arc(pose: F64, ds: F64, dth: F64) -> F64:
    """Poses after driving ``ds`` along an arc turning by ``dth`` (batched, exact)."""
    pose = np.asarray(pose, dtype=np.float64)
    ds = np.asarray(ds, dtype=np.float64)
    dth = np.asarray(dth, dtype=np.float64)
    half = dth / 2
    small = np.abs(half) < 1e-9
    chord = np.where(small, 1.0 - half * half / 6.0, np.sin(half) / np.where(small, 1.0, half))
    heading = pose[..., 2] + half
    x = pose[..., 0] + ds * chord * np.cos(heading)
    y = pose[..., 1] + ds * chord * np.sin(heading)
    return np.stack([x, y, se2.wrap_angle(pose[..., 2] + dth)], axis=-1)


@njit(cache=True)
def path_point_at(px: F64, py: F64, ps: F64, s: float) -> tuple[float, float]:
    n = len(ps)
    if s <= 0.0:
        return px[0], py[0]
    if s >= ps[n - 1]:
        return px[n - 1], py[n - 1]
    i = np.searchsorted(ps, s, side="right")
    a = (s - ps[i - 1]) / (ps[i] - ps[i - 1])
    return px[i - 1] + a * (px[i] - px[i - 1]), py[i - 1] + a * (py[i] - py[i - 1])


@njit(cache=True)
def project_on_path(
    px: F64, py: F64, ps: F64, x: float, y: float, s_lo: float, s_hi: float
) -> float:
    """Arc length of the path point nearest (x, y) among the parts within [s_lo, s_hi]."""
    best_d = np.inf
    best_s = s_lo
    i0 = max(np.searchsorted(ps, s_lo, side="right") - 1, 0)
    for i in range(i0, len(ps) - 1):
        if ps[i] > s_hi:
            break
        dx = px[i + 1] - px[i]
        dy = py[i + 1] - py[i]
        seg = ps[i + 1] - ps[i]
        u = ((x - px[i]) * dx + (y - py[i]) * dy) / (seg * seg)
        lo = max((s_lo - ps[i]) / seg, 0.0)
        hi = min((s_hi - ps[i]) / seg, 1.0)
        u = min(max(u, lo), hi)
        ex = px[i] + u * dx - x
        ey = py[i] + u * dy - y
        d = ex * ex + ey * ey
        if d < best_d:
            best_d = d
            best_s = ps[i] + u * seg
    return best_s


@njit(cache=True)
def _clip(a: float, lo: float, hi: float) -> float:
    return min(max(a, lo), hi)


@njit(cache=True)
def _drive(
    px: F64,
    py: F64,
    ps: F64,
    x0: float,
    y0: float,
    th0: float,
    kind: int,
    params: F64,
    dt: float,
    t_max: float,
    hold: bool,
    state: F64,
) -> tuple[F64, F64, F64, F64, F64, float]:
    """Run the controller from ``state`` (v, w, steering, route progress s); returns poses
    (N, 3), v, w, steer, accel (N,) and the final route progress."""
    speed, a_max, look, w_max, yaw_acc, wheelbase, d_max, d_rate, a_lat = params
    n_max = int(t_max / dt + 1e-6) + 1
    pose = np.zeros((n_max, 3))
    v_out = np.zeros(n_max)
    w_out = np.zeros(n_max)
    d_out = np.zeros(n_max)
    a_out = np.zeros(n_max)
    x, y, th = x0, y0, th0
    v, w, delta, s_prog = state[0], state[1], state[2], state[3]
    s_end = ps[len(ps) - 1]
    k = 0
    while True:
        pose[k, 0] = x
        pose[k, 1] = y
        pose[k, 2] = th
        if k == n_max - 1:  # out of time: the last sample holds the current state
            v_out[k] = v
            w_out[k] = w
            d_out[k] = delta
            break
        s_near = project_on_path(px, py, ps, x, y, s_prog - 0.2, s_prog + 2.0 * look + 0.5)
        s_prog = max(s_prog, s_near)
        remaining = s_end - s_prog
        stopping = remaining < 0.05
        tx, ty = path_point_at(px, py, ps, min(s_prog + look, s_end))
        c = math.cos(th)
        s = math.sin(th)
        ex = c * (tx - x) + s * (ty - y)
        ey = -s * (tx - x) + c * (ty - y)
        ld = max(math.hypot(ex, ey), 1e-6)
        alpha = math.atan2(ey, ex)
        kappa = 2.0 * math.sin(alpha) / max(ld, 0.5 * look)
        v_stop = math.sqrt(2.0 * a_max * max(remaining - 0.02, 0.0))
        v_old = v
        if kind == DIFF_DRIVE:
            turn_in_place = abs(alpha) > math.pi / 3
            if stopping or turn_in_place:
                v_des = 0.0
            else:
                v_des = min(speed, v_stop, w_max / max(abs(kappa), 1e-9))
            v += _clip(v_des - v, -a_max * dt, a_max * dt)
            if stopping:
                w_des = 0.0
            elif turn_in_place:
                w_des = _clip(2.5 * alpha, -w_max, w_max)
            else:
                w_des = _clip(v * kappa, -w_max, w_max)
            w += _clip(w_des - w, -yaw_acc * dt, yaw_acc * dt)
        else:
            d_des = _clip(math.atan(wheelbase * kappa), -d_max, d_max)
            delta += _clip(d_des - delta, -d_rate * dt, d_rate * dt)
            if stopping:
                v_des = 0.0
            else:
                k_abs = abs(math.tan(d_des)) / wheelbase
                v_curve = math.sqrt(a_lat / max(k_abs, 1e-9))
                v_des = max(min(speed, v_stop, v_curve), min(0.2, v_stop))
            v += _clip(v_des - v, -a_max * dt, a_max * dt)
            w = v * math.tan(delta) / wheelbase
        v_out[k] = v
        w_out[k] = w
        d_out[k] = delta
        a_out[k] = (v - v_old) / dt
        if stopping and v == 0.0 and abs(w) < 1e-12 and not hold:
            break
        # exact arc over one step
        half = 0.5 * w * dt
        chord = 1.0 - half * half / 6.0 if abs(half) < 1e-9 else math.sin(half) / half
        x += v * dt * chord * math.cos(th + half)
        y += v * dt * chord * math.sin(th + half)
        th = math.atan2(math.sin(th + w * dt), math.cos(th + w * dt))
        k += 1
    n = k + 1
    return pose[:n], v_out[:n], w_out[:n], d_out[:n], a_out[:n], s_prog


@dataclass(slots=True)
class DriveState:
    """Where a drive ended: the controller's state, to continue from (e.g. after a teleport)."""

    v: float = 0.0
    w: float = 0.0
    steer: float = 0.0
    s: float = 0.0  # progress along the path (m)


def motion_from(kind: str, dt: float, pose: F64, v: F64, w: F64, steer: F64, accel: F64) -> Motion:
    """A Motion from per-step states, with its times, yaw accelerations and distances."""
    n = len(v)
    t = np.arange(n) * dt
    yaw_accel = np.concatenate([[w[0] / dt], np.diff(w) / dt])
    distance = np.concatenate([[0.0], np.cumsum(v[:-1] * dt)])
    return Motion(kind, dt, t, pose, v, w, steer, accel, yaw_accel, distance)


def drive(
    path: Path,
    start: F64,
    cfg: RobotConfig,
    duration: float | None = None,
    state: DriveState | None = None,
) -> Motion:
    """Follow ``path`` from pose ``start``; for ``duration`` s, else until the path end."""
    return drive_from(path, start, cfg, duration, state)[0]


def drive_from(
    path: Path,
    start: F64,
    cfg: RobotConfig,
    duration: float | None = None,
    state: DriveState | None = None,
) -> tuple[Motion, DriveState]:
    """:func:`drive` from a controller ``state`` (default: at rest, at the path start);
    also returns the state it ended in."""
    kind = DIFF_DRIVE if cfg.kind == "diff_drive" else ACKERMANN
    st = state or DriveState()
    params = np.array(
        [
            cfg.speed,
            cfg.max_accel,
            cfg.lookahead,
            cfg.max_yaw_rate,
            cfg.max_yaw_accel,
            cfg.wheelbase,
            cfg.max_steering,
            cfg.max_steering_rate,
            cfg.max_lateral_accel,
        ]
    )
    hold = duration is not None
    # without a duration, a generous bound: the path at a tenth of the speed
    t_max = duration if duration is not None else 60.0 + 10.0 * path.length / cfg.speed
    pose, v, w, steer, accel, s_end = _drive(
        np.ascontiguousarray(path.points[:, 0]),
        np.ascontiguousarray(path.points[:, 1]),
        path.s,
        float(start[0]),
        float(start[1]),
        float(start[2]),
        kind,
        params,
        1.0 / cfg.rate,
        float(t_max),
        hold,
        np.array([st.v, st.w, st.steer, st.s], dtype=np.float64),
    )
    motion = motion_from(cfg.kind, 1.0 / cfg.rate, pose, v, w, steer, accel)
    return motion, DriveState(float(v[-1]), float(w[-1]), float(steer[-1]), float(s_end))
