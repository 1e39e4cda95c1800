"""What local controllers, the speed controller and recovery behaviours share.

* :data:`PoseCost`: the collision check, a callable from poses ``(N, 3)`` (map frame) to the
  costmap cost under the robot's footprint at each pose (``0..255``, costmap_2d values of
  :mod:`surveyor.navigation.costmap`; ``>= LETHAL`` is a collision). Controllers take it as a
  callable so they know nothing of the footprint's shape: a footprint module, or
  :func:`point_pose_cost` for a robot described by its inscribed circle on an inflated map.
* :class:`VelocityCommand` ``(v, w)`` for differential drive (``cmd_vel``) and
  :class:`AckermannCommand` ``(speed, steering)`` for car-like robots.
* The robots' limits, :class:`DiffDriveLimits` and :class:`AckermannLimits`.
* :func:`rollout`: constant-command arcs, the motion model the controllers simulate with.
* Plan geometry on a polyline ``(N, 2)``: arc lengths, projection, points and distances.

Frames: ``base_link`` is the point whose velocity ``v`` is commanded (the axle centre of a
differential drive, the rear-axle centre of a car-like robot, as in
:mod:`surveyor.odometry.ackermann`); ``w`` is its yaw rate.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

import numpy as np
from numba import njit
from numpy.typing import ArrayLike, NDArray
from pydantic import BaseModel, ConfigDict, Field

from surveyor.core.arrays import F64, I64
from surveyor.core.errors import ConfigError
from surveyor.navigation.costmap import INSCRIBED, LETHAL, NO_INFORMATION, Costmap

PoseCost = Callable[[F64], NDArray[np.uint8]]


@dataclass(frozen=True, slots=True)
class VelocityCommand:
    v: float  # m/s along base_link's x (negative = reverse)
    w: float  # rad/s, counter-clockwise positive


@dataclass(frozen=True, slots=True)
class AckermannCommand:
    speed: float  # m/s of the rear-axle centre (negative = reverse)
    steering: float  # rad, the (virtual, bicycle-model) front wheel's angle; left positive


class DiffDriveLimits(BaseModel):
    model_config = ConfigDict(extra="forbid")

    max_v: float = Field(0.5, gt=0, description="m/s, forward speed limit")
    min_v: float = Field(
        0.0, le=0, description="m/s, lowest speed: negative allows reversing that fast"
    )
    max_w: float = Field(1.0, gt=0, description="rad/s, yaw rate limit either way")
    acc_lim_v: float = Field(2.5, gt=0, description="m/s^2, linear acceleration limit")
    acc_lim_w: float = Field(3.2, gt=0, description="rad/s^2, angular acceleration limit")


class AckermannLimits(BaseModel):
    model_config = ConfigDict(extra="forbid")

    wheelbase: float = Field(1.0, gt=0, description="m, rear axle to front axle")
    max_speed: float = Field(1.0, gt=0, description="m/s, speed limit either way")
    max_steering: float = Field(
        0.5, gt=0, lt=np.pi / 2, description="rad, largest front-wheel angle either way"
    )
    max_steering_rate: float = Field(1.0, gt=0, description="rad/s, how fast the wheels turn")
    max_accel: float = Field(1.0, gt=0, description="m/s^2, linear acceleration limit")

    @property
    def min_turning_radius(self) -> float:
        """m, the rear-axle centre's turning radius at full lock: ``d / tan(max_steering)``."""
        return self.wheelbase / float(np.tan(self.max_steering))


def ackermann_to_velocity(cmd: AckermannCommand, wheelbase: float) -> VelocityCommand:
    """The ``(v, w)`` a car-like command drives: ``w = v·tan(α) / d`` (bicycle model)."""
    return VelocityCommand(cmd.speed, cmd.speed * float(np.tan(cmd.steering)) / wheelbase)


def point_pose_cost(
    costmap: Costmap, inscribed_is_lethal: bool = True, outside: int = NO_INFORMATION
) -> PoseCost:
    """A :data:`PoseCost` for a round robot: the cost of the cell under the pose's centre.

    On a map inflated by the robot's inscribed radius, ``INSCRIBED`` at the centre means the
    circle touches an obstacle, so ``inscribed_is_lethal`` reports it as ``LETHAL``. Poses off
    the map cost ``outside`` (unknown by default, which is a collision).
    """

    def cost(poses: F64) -> NDArray[np.uint8]:
        c = costmap.cost_at(np.asarray(poses, dtype=np.float64).reshape(-1, 3)[:, :2], outside)
        if inscribed_is_lethal:
            c = np.where(c == INSCRIBED, np.uint8(LETHAL), c)
        return c

    return cost


def rollout(pose: ArrayLike, v: ArrayLike, w: ArrayLike, times: ArrayLike) -> F64:
    """Poses ``(K, T, 3)`` after driving each constant ``(v[k], w[k])`` for ``times[t]`` from
    ``pose`` ``(3,)``: exact arcs (the chord of length ``v·t·sinc(w·t/2)`` at heading
    ``θ + w·t/2``), straight lines when ``w = 0``."""
    p = np.asarray(pose, dtype=np.float64).reshape(3)
    v = np.atleast_1d(np.asarray(v, dtype=np.float64))[:, None]
    w = np.atleast_1d(np.asarray(w, dtype=np.float64))[:, None]
    t = np.atleast_1d(np.asarray(times, dtype=np.float64))[None, :]
    half = 0.5 * w * t
    chord = v * t * np.sinc(half / np.pi)  # np.sinc(x) = sin(πx)/(πx)
    heading = p[2] + half
    out = np.empty((v.shape[0], t.shape[1], 3))
    out[..., 0] = p[0] + chord * np.cos(heading)
    out[..., 1] = p[1] + chord * np.sin(heading)
    out[..., 2] = (p[2] + w * t + np.pi) % (2.0 * np.pi) - np.pi
    return out


def check_plan(plan: ArrayLike) -> F64:
    """The plan's points ``(N, 2)`` as float64 (extra columns such as yaw are dropped)."""
    p = np.asarray(plan, dtype=np.float64)
    if p.ndim != 2 or p.shape[1] < 2 or len(p) == 0:
        raise ValueError(f"a plan is (N, 2) points with N >= 1, got shape {p.shape}")
    if not np.all(np.isfinite(p[:, :2])):
        raise ValueError("a plan's points must be finite")
    return np.ascontiguousarray(p[:, :2])


def arc_lengths(plan: F64) -> F64:
    """Cumulative distance ``(N,)`` along the polyline from its first point."""
    if len(plan) < 2:
        return np.zeros(len(plan))
    return np.concatenate([[0.0], np.cumsum(np.hypot(*np.diff(plan, axis=0).T))])


@dataclass(frozen=True, slots=True)
class Projection:
    segment: int  # index i of the nearest segment [plan[i], plan[i+1]]
    s: float  # arc length of the nearest point from the plan's start (m)
    distance: float  # from the query point to the polyline (m)


def project(
    xy: ArrayLike, plan: F64, cum: F64, start: int = 0, stop: int | None = None
) -> Projection:
    """The point of segments ``start..stop-1`` nearest ``xy`` (the plan's only point if N=1)."""
    q = np.asarray(xy, dtype=np.float64)[:2]
    if len(plan) < 2:
        return Projection(0, 0.0, float(np.hypot(*(q - plan[0]))))
    stop = len(plan) - 1 if stop is None else min(stop, len(plan) - 1)
    start = min(max(start, 0), stop - 1)
    a, b = plan[start:stop], plan[start + 1 : stop + 1]
    d = b - a
    ll = np.einsum("ij,ij->i", d, d)
    t = np.clip(np.einsum("ij,ij->i", q - a, d) / np.where(ll > 0, ll, 1.0), 0.0, 1.0)
    near = a + t[:, None] * d
    dist = np.hypot(near[:, 0] - q[0], near[:, 1] - q[1])
    i = int(np.argmin(dist))
    seg = start + i
    return Projection(seg, float(cum[seg] + t[i] * np.sqrt(ll[i])), float(dist[i]))


def point_at(plan: F64, cum: F64, s: ArrayLike) -> F64:
    """Points ``(..., 2)`` at arc lengths ``s`` along the plan (clamped to its ends)."""
    s = np.asarray(s, dtype=np.float64)
    if len(plan) < 2:
        return np.broadcast_to(plan[0], (*s.shape, 2)).copy()
    return np.stack([np.interp(s, cum, plan[:, 0]), np.interp(s, cum, plan[:, 1])], axis=-1)


def distance_to_polyline(points: ArrayLike, plan: F64) -> F64:
    """Distance ``(K,)`` of each point ``(K, 2)`` to the polyline ``(M, 2)``."""
    q = np.ascontiguousarray(np.asarray(points, dtype=np.float64).reshape(-1, 2))
    return _polyline_distance(q, np.ascontiguousarray(plan, dtype=np.float64))


@njit(cache=True)
def _polyline_distance(q: F64, plan: F64) -> F64:  # pragma: no cover - compiled
    out = np.empty(len(q))
    m = len(plan)
    for k in range(len(q)):
        best = np.inf
        for i in range(max(m - 1, 1)):
            ax, ay = plan[i, 0], plan[i, 1]
            dx, dy = (plan[i + 1, 0] - ax, plan[i + 1, 1] - ay) if m > 1 else (0.0, 0.0)
            rx, ry = q[k, 0] - ax, q[k, 1] - ay
            ll = dx * dx + dy * dy
            t = 0.0 if ll <= 0.0 else min(max((rx * dx + ry * dy) / ll, 0.0), 1.0)
            ex, ey = rx - t * dx, ry - t * dy
            best = min(best, ex * ex + ey * ey)
        out[k] = np.sqrt(best)
    return out


def direction_runs(directions: ArrayLike, n: int) -> tuple[I64, I64]:
    """The runs of a plan of ``n`` poses driven in one direction: ``(starts, signs)``.

    ``directions[i]`` (+1 forward, −1 reverse) is the direction of the motion that reaches pose
    ``i`` (as a Hybrid-A* node carries the primitive that reached it; ``directions[0]`` is not
    used). Pose ``i`` is a cusp where ``directions[i + 1] != directions[i]``. ``starts``
    ``(R + 1,)`` are the runs' first poses closed by ``n - 1``: run ``r`` spans poses
    ``starts[r]..starts[r + 1]`` (a cusp ends one run and starts the next), driven with sign
    ``signs[r]``.
    """
    d = np.asarray(directions, dtype=np.int64).reshape(-1)
    if len(d) != n:
        raise ValueError(f"{len(d)} direction flags for a plan of {n} poses")
    if not np.all(np.isin(d, (-1, 1))):
        raise ValueError("direction flags must be +1 (forward) or -1 (reverse)")
    if n < 2:
        return np.zeros(2, np.int64), d[:1].copy()
    cusps = np.flatnonzero(d[2:] != d[1:-1]) + 1
    starts = np.concatenate([[0], cusps, [n - 1]]).astype(np.int64)
    return starts, d[starts[:-1] + 1].copy()


def require_reverse(limits: DiffDriveLimits, what: str) -> None:
    """ConfigError unless the limits let the robot reverse (``min_v < 0``)."""
    if limits.min_v >= 0.0:
        raise ConfigError(f"{what} reverses, but min_v = {limits.min_v} forbids reversing")
