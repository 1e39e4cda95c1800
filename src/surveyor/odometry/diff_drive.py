"""Differential-drive kinematics (seed 004 Eq. 7-11): encoder ticks → wheel travel → body motion.

Wheel travel ``dl``/``dr`` is in metres (the seed's ``r·Δφ``), positive forward; the body moves
``ds = (dl + dr) / 2`` and turns ``dth = (dr − dl) / L`` with ``L = 2·half_track`` (counter-
clockwise positive, REP 103).
"""

from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike, NDArray

from surveyor.core import se2
from surveyor.core.arrays import F64
from surveyor.odometry.wheel_params import WheelParams

# Below these the step counts as straight / as turning in place (Eq. 9 / Eq. 10).
STRAIGHT_EPS = 1e-12  # rad of heading change
IN_PLACE_EPS = 1e-12  # m of travel


def tick_deltas(ticks: ArrayLike, wrap: int | None = None) -> NDArray[np.int64]:
    """Differences of a cumulative encoder count, undoing counter wrap-around.

    With a modulus ``M`` a difference is taken to the nearest representative in
    ``[-M/2, M/2)``: right for unsigned (0..M-1) and two's-complement counters alike, as long
    as a wheel turns less than half the counter range between two readings.
    """
    t = np.asarray(ticks, dtype=np.int64).reshape(-1)
    d = np.diff(t)
    if wrap is not None:
        d = (d + wrap // 2) % wrap - wrap // 2
    return d


def wheel_increments_from_ticks(
    left_ticks: ArrayLike, right_ticks: ArrayLike, params: WheelParams
) -> tuple[F64, F64]:
    """Left/right wheel travel (m) between consecutive readings: ``N`` counts → ``N − 1``."""
    m = params.metres_per_tick
    dl = tick_deltas(left_ticks, params.ticks_wrap) * (m * params.left_scale)
    dr = tick_deltas(right_ticks, params.ticks_wrap) * (m * params.right_scale)
    if len(dl) != len(dr):
        raise ValueError(f"left ({len(dl) + 1}) and right ({len(dr) + 1}) counts differ")
    return dl, dr


def body_increments(dl: ArrayLike, dr: ArrayLike, params: WheelParams) -> tuple[F64, F64]:
    """Distance ``ds`` (m) and heading change ``dth`` (rad) of the axle centre."""
    dl = np.asarray(dl, dtype=np.float64)
    dr = np.asarray(dr, dtype=np.float64)
    return (dl + dr) / 2.0, (dr - dl) / params.track_width


def forward_step(pose: ArrayLike, dl: ArrayLike, dr: ArrayLike, params: WheelParams) -> F64:
    """Pose after the wheels travelled ``dl``, ``dr``: the three cases of seed 004 Eq. 9-11.

    Broadcasts: ``pose (..., 3)`` with ``dl``/``dr`` of shape ``(...)``.

    - straight (``dl == dr``, Eq. 9): move ``ds`` along the heading;
    - rotation in place (``dl == −dr``, Eq. 10): turn by ``(dr − dl)/L``, no translation;
    - arc about the ICC at radius ``R = (L/2)(dr + dl)/(dr − dl)`` (Eq. 11): the standard form
      ``x += R(sin θ_t − sin θ_{t−1})``, ``y −= R(cos θ_t − cos θ_{t−1})`` (the signs in the
      seed's converted text are garbled). It is evaluated as the equal chord
      ``2R·sin(dth/2)`` along ``θ_{t−1} + dth/2``, which stays accurate when ``R`` is huge.
    """
    p = np.asarray(pose, dtype=np.float64)
    ds, dth = body_increments(dl, dr, params)
    ds, dth = np.broadcast_arrays(ds, dth)
    x, y, th = p[..., 0], p[..., 1], p[..., 2]
    straight = np.abs(dth) < STRAIGHT_EPS
    in_place = ~straight & (np.abs(ds) < IN_PLACE_EPS)
    half = dth / 2.0
    # arc: R = ds / dth, chord = 2 R sin(dth/2); the where() keeps the straight branch finite
    safe = np.where(straight, 1.0, dth)
    chord = np.where(straight, ds, 2.0 * (ds / safe) * np.sin(half))
    heading = np.where(straight, th, th + half)
    dx = np.where(in_place, 0.0, chord * np.cos(heading))
    dy = np.where(in_place, 0.0, chord * np.sin(heading))
    dtheta = np.where(straight, 0.0, dth)
    return np.stack([x + dx, y + dy, se2.wrap_angle(th + dtheta)], axis=-1)


def wheel_speeds_for(v: ArrayLike, omega: ArrayLike, params: WheelParams) -> tuple[F64, F64]:
    """Inverse kinematics (Eq. 7-8): wheel rim speeds (m/s) ``v ∓ ω·L/2`` for a body twist."""
    v = np.asarray(v, dtype=np.float64)
    omega = np.asarray(omega, dtype=np.float64)
    return v - omega * params.half_track, v + omega * params.half_track


def wheel_rpm_for(v: ArrayLike, omega: ArrayLike, params: WheelParams) -> tuple[F64, F64]:
    """Eq. 7-8 as the seed writes them: wheel speeds in rev/min (``9.55 = 60 / 2π``)."""
    vl, vr = wheel_speeds_for(v, omega, params)
    k = 60.0 / (2.0 * np.pi * params.wheel_radius)
    return vl * k, vr * k


def body_twist(v_left: ArrayLike, v_right: ArrayLike, params: WheelParams) -> tuple[F64, F64]:
    """Forward kinematics of speeds: ``(v, ω)`` of the axle centre from the wheel rim speeds."""
    return body_increments(v_left, v_right, params)
