"""Exact ray casting against circles (cylinders cut by the scan plane), for one scan at a time.

A scan of ``B`` beams against ``N`` circles is cast circle by circle: each circle covers an
angular window ``bearing ± asin(r / d)`` seen from the sensor, and only the beams inside it
are tested exactly, so a scan costs ``O(N + beams hit)`` instead of ``O(B · N)``.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

from surveyor.core.arrays import F64
from surveyor.sim.lidar import cast_rays

WINDOW_PAD = 1e-9  # rad added to each circle's window so rounding never drops a grazing beam


@njit(cache=True)
def ray_circle_distance(
    ox: float, oy: float, dx: float, dy: float, cx: float, cy: float, r: float
) -> float:
    """Distance along the ray ``o + t·d`` (``|d| = 1``) to the circle's boundary, ``inf`` if
    missed: the smallest ``t ≥ 0`` with ``|o + t·d − c| = r``. From inside the circle that is
    where the ray leaves it, from on it 0; a tangent ray hits at its touching point.
    """
    qx = ox - cx
    qy = oy - cy
    b = qx * dx + qy * dy  # along the ray, t² + 2bt + c = 0
    h = qx * dy - qy * dx  # the centre's distance from the ray's line (signed)
    disc = (r - h) * (r + h)  # b² - c, without cancelling large squares
    if disc < 0.0:
        return np.inf
    root = math.sqrt(disc)
    q = math.hypot(qx, qy)
    c = (q - r) * (q + r)
    if c == 0.0:  # on the boundary
        return 0.0
    if c < 0.0:  # inside: where the ray leaves
        return -b + root
    if b >= 0.0:  # outside and pointing away
        return np.inf
    # outside, pointing towards: the nearer root, as c / (far root) to avoid cancellation
    return c / (-b + root)


@njit(cache=True)
def cast_rays_circles(ox: F64, oy: F64, angles: F64, circles: F64, max_range: float) -> F64:
    """Nearest circle hit per ray (rays from their own origins), ``inf`` beyond ``max_range``.

    Brute force over circles: the reference the windowed scan is tested against.
    """
    n = len(angles)
    out = np.empty(n)
    for i in range(n):
        dx = math.cos(angles[i])
        dy = math.sin(angles[i])
        best = np.inf
        for j in range(len(circles)):
            t = ray_circle_distance(
                ox[i], oy[i], dx, dy, circles[j, 0], circles[j, 1], circles[j, 2]
            )
            if t < best:
                best = t
        out[i] = best if best <= max_range else np.inf
    return out


@njit(cache=True)
def _test_beams(
    out: F64,
    k0: int,
    k1: int,
    ox: float,
    oy: float,
    yaw0: float,
    inc: float,
    cx: float,
    cy: float,
    r: float,
) -> None:
    for k in range(max(k0, 0), min(k1, len(out) - 1) + 1):
        a = yaw0 + k * inc
        t = ray_circle_distance(ox, oy, math.cos(a), math.sin(a), cx, cy, r)
        if t < out[k]:
            out[k] = t


@njit(cache=True)
def scan_circles(
    ox: float,
    oy: float,
    angle_min: float,
    increment: float,
    beams: int,
    circles: F64,
    max_range: float,
) -> F64:
    """Nearest circle hit of each beam ``k`` at world angle ``angle_min + k·increment`` from
    ``(ox, oy)``; ``inf`` where none is within ``max_range``."""
    out = np.full(beams, np.inf)
    for j in range(len(circles)):
        cx = circles[j, 0]
        cy = circles[j, 1]
        r = circles[j, 2]
        d = math.hypot(cx - ox, cy - oy)
        if d - r > max_range:
            continue
        if d <= r:  # the sensor is inside: every beam leaves through the boundary
            _test_beams(out, 0, beams - 1, ox, oy, angle_min, increment, cx, cy, r)
            continue
        half = math.asin(min(r / d, 1.0)) + WINDOW_PAD
        rel = math.atan2(cy - oy, cx - ox) - angle_min
        rel -= 2.0 * math.pi * math.floor(rel / (2.0 * math.pi))  # [0, 2π) past beam 0
        for shift in (-2.0 * math.pi, 0.0, 2.0 * math.pi):
            lo = math.ceil((rel + shift - half) / increment)
            hi = math.floor((rel + shift + half) / increment)
            if hi >= 0 and lo <= beams - 1:
                _test_beams(out, lo, hi, ox, oy, angle_min, increment, cx, cy, r)
    for k in range(beams):
        if out[k] > max_range:
            out[k] = np.inf
    return out


def scan_world(
    origin: F64,
    angle_min: float,
    increment: float,
    beams: int,
    segments: F64,
    circles: F64,
    max_range: float,
) -> F64:
    """True ranges of one scan from ``origin (x, y)`` against segments and circles."""
    x, y = float(origin[0]), float(origin[1])
    out = scan_circles(x, y, angle_min, increment, beams, circles, max_range)
    if len(segments):
        angles = angle_min + increment * np.arange(beams)
        seg = cast_rays(np.full(beams, x), np.full(beams, y), angles, segments, max_range)
        out = np.minimum(out, seg)
    return out
