"""Laser models: numba kernels, parallel over particles, giving each particle's likelihood.

Both combine the beams as nav2_amcl does, ``p = 1 + Σ pz³`` per particle, rather than the
product Π pz of the textbook: an ad-hoc rule that keeps one scan from collapsing the particle
set onto a few particles (nav2: "works well, though..."). The caller multiplies the weights by
``p`` and normalises them (``weigh``).

Beams are chosen as nav2 does: every ``(n - 1) // (max_beams - 1)``-th beam (at least every
one); readings shorter than the minimum range count as max-range readings, and so do NaN (no
return) and anything at or beyond the maximum range.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from numba import njit, prange

from surveyor.core.arrays import F64
from surveyor.localization.amcl_options import AmclOptions
from surveyor.localization.likelihood_field import MapModel


@dataclass(frozen=True, slots=True)
class PreparedScan:
    ranges: F64  # (B,) used beams' ranges (m); max readings are exactly range_max
    angles: F64  # (B,) beam angles in base_link (sensor heading included)
    origin: F64  # (2,) sensor position in base_link
    range_max: float
    is_max: np.ndarray  # (B,) bool: a max-range (or no-return) reading


def prepare_scan(
    origin: F64,
    heading: float,
    angles: F64,
    ranges: F64,
    range_min: float,
    range_max: float,
    max_beams: int,
) -> PreparedScan:
    """The beams a model uses, as nav2 picks and cleans them."""
    r = np.asarray(ranges, dtype=np.float64)
    a = np.asarray(angles, dtype=np.float64)
    if r.shape != a.shape:
        raise ValueError(f"{len(r)} ranges but {len(a)} angles")
    step = max(1, (len(r) - 1) // (max_beams - 1)) if len(r) > 1 else 1
    r = r[::step]
    a = a[::step]
    is_max = ~(r < range_max) | (r <= range_min)  # NaN compares false: no return = max
    r = np.where(is_max, range_max, r)
    return PreparedScan(
        ranges=np.ascontiguousarray(r),
        angles=np.ascontiguousarray(a + heading),
        origin=np.asarray(origin, dtype=np.float64).reshape(2),
        range_max=float(range_max),
        is_max=is_max,
    )


def likelihood_field(
    particles: F64, scan: PreparedScan, m: MapModel, z_hit: float, z_rand: float
) -> F64:
    """``p = 1 + Σ pz³`` per particle; max-range beams are skipped (nav2)."""
    use = ~scan.is_max
    r = scan.ranges[use]
    a = scan.angles[use]
    ends = np.ascontiguousarray(
        np.column_stack([scan.origin[0] + r * np.cos(a), scan.origin[1] + r * np.sin(a)])
    )
    out = np.empty(len(particles))
    _likelihood_field(
        np.ascontiguousarray(particles, dtype=np.float64),
        ends,
        m.hit_field,
        m.hit_far,
        *m.grid_args(),
        z_hit,
        z_rand / scan.range_max,
        out,
    )
    return out


@njit(cache=True, parallel=True)
def _likelihood_field(
    poses, ends, field, far, ox, oy, oc, os_, res, z_hit, rand, out
):  # pragma: no cover - numba
    h, w = field.shape
    inv = 1.0 / res
    nb = ends.shape[0]
    pz_far = z_hit * far + rand
    for k in prange(poses.shape[0]):
        # the particle in the grid frame
        px = poses[k, 0] - ox
        py = poses[k, 1] - oy
        gx = (oc * px + os_ * py) * inv
        gy = (-os_ * px + oc * py) * inv
        th = poses[k, 2]
        c = math.cos(th) * oc + math.sin(th) * os_  # cos(θ - yaw0)
        s = math.sin(th) * oc - math.cos(th) * os_  # sin(θ - yaw0)
        c *= inv
        s *= inv
        p = 1.0
        for i in range(nb):
            ex = gx + c * ends[i, 0] - s * ends[i, 1]
            ey = gy + s * ends[i, 0] + c * ends[i, 1]
            if ex >= 0.0 and ey >= 0.0 and ex < w and ey < h:
                pz = z_hit * field[int(ey), int(ex)] + rand
            else:
                pz = pz_far  # off the map: as far as the field goes (nav2)
            p += pz * pz * pz
        out[k] = p


def beam(particles: F64, scan: PreparedScan, m: MapModel, o: AmclOptions) -> F64:
    """``p = 1 + Σ pz³`` per particle, each beam's pz the four-part mixture of Thrun's beam
    model (Table 6.1) as nav2 weighs it, expected ranges ray cast from the sensor."""
    out = np.empty(len(particles))
    _beam(
        np.ascontiguousarray(particles, dtype=np.float64),
        scan.origin,
        scan.angles,
        scan.ranges,
        scan.is_max,
        scan.range_max,
        m.clearance,
        *m.grid_args(),
        o.z_hit,
        o.z_short,
        o.z_max,
        o.z_rand,
        o.sigma_hit,
        o.lambda_short,
        out,
    )
    return out


def cast_rays(m: MapModel, starts: F64, angles: F64, max_range: float) -> F64:
    """Expected ranges (m) of rays from ``starts`` ``(N, 2)`` (map frame) at ``angles``
    (map frame): the distance to the first cell that is not free, ``max_range`` if none is
    nearer or the ray leaves the map. What the beam model casts, one ray at a time."""
    local = m.to_grid(np.column_stack([np.asarray(starts).reshape(-1, 2), angles]))
    inv = 1.0 / m.resolution
    n = len(local)
    t = np.zeros(n)
    _cast_wave(
        m.clearance,
        local[:, 0] * inv,
        local[:, 1] * inv,
        np.cos(local[:, 2]),
        np.sin(local[:, 2]),
        t,
        n,
        max_range * inv,
    )
    return t * m.resolution


@njit(cache=True)
def _cast_wave(clear, sx, sy, dx, dy, t, n, max_t):  # pragma: no cover - numba
    """Cast rays 0..n-1 (cell units) together, one step of each in turn: each ray's steps
    depend on each other (step, read the map, step again), so advancing several at once lets
    the processor overlap their memory reads. ``t`` (zeros in) gets the distances (cells).

    A step is a sphere-tracing jump while the nearest blocked cell is more than two cells away
    (a jump of clearance - √2 cannot enter one: the ray point and the blocked cell are each
    within √2/2 of their cell centres), else an exact move into the next cell along the ray.
    """
    h, w = clear.shape
    live = np.ones(n, dtype=np.bool_)
    alive = n
    while alive > 0:
        alive = 0
        for j in range(n):
            if not live[j]:
                continue
            tj = t[j]
            if tj >= max_t:
                t[j] = max_t
                live[j] = False
                continue
            px = sx[j] + tj * dx[j]
            py = sy[j] + tj * dy[j]
            if px < 0.0 or py < 0.0 or px >= w or py >= h:
                t[j] = max_t  # off the map: nothing in the way (nav2)
                live[j] = False
                continue
            ix = int(px)
            iy = int(py)
            d = clear[iy, ix]
            if d == 0:
                live[j] = False  # entered a blocked cell at tj
                continue
            alive += 1
            if d > 2:
                t[j] = tj + d - 1.415
                continue
            ddx = dx[j]
            ddy = dy[j]
            if ddx > 0.0:
                tx = (ix + 1.0 - px) / ddx
            elif ddx < 0.0:
                tx = (ix - px) / ddx
            else:
                tx = np.inf
            if ddy > 0.0:
                ty = (iy + 1.0 - py) / ddy
            elif ddy < 0.0:
                ty = (iy - py) / ddy
            else:
                ty = np.inf
            t[j] = tj + min(tx, ty) + 1e-6


_BLOCK = 16  # particles whose rays are cast together


@njit(cache=True, parallel=True)
def _beam(
    poses,
    origin,
    angles,
    ranges,
    is_max,
    range_max,
    clear,
    ox,
    oy,
    oc,
    os_,
    res,
    z_hit,
    z_short,
    z_max,
    z_rand,
    sigma_hit,
    lambda_short,
    out,
):  # pragma: no cover - numba
    inv = 1.0 / res
    max_t = range_max * inv
    denom = 2.0 * sigma_hit * sigma_hit
    rand = z_rand / range_max
    yaw0 = math.atan2(os_, oc)
    nb = ranges.shape[0]
    n = poses.shape[0]
    for blk in prange((n + _BLOCK - 1) // _BLOCK):
        a0 = blk * _BLOCK
        m = min(n, a0 + _BLOCK) - a0
        sx = np.empty(m)
        sy = np.empty(m)
        th = np.empty(m)
        dx = np.empty(m)
        dy = np.empty(m)
        t = np.empty(m)
        p = np.ones(m)
        for j in range(m):
            # the sensor in the grid frame (cells)
            px = poses[a0 + j, 0] - ox
            py = poses[a0 + j, 1] - oy
            th[j] = poses[a0 + j, 2] - yaw0
            c = math.cos(th[j])
            s = math.sin(th[j])
            sx[j] = (oc * px + os_ * py + c * origin[0] - s * origin[1]) * inv
            sy[j] = (-os_ * px + oc * py + s * origin[0] + c * origin[1]) * inv
        for i in range(nb):
            for j in range(m):
                dx[j] = math.cos(th[j] + angles[i])
                dy[j] = math.sin(th[j] + angles[i])
                t[j] = 0.0
            _cast_wave(clear, sx, sy, dx, dy, t, m, max_t)
            r = ranges[i]
            short = z_short * lambda_short * math.exp(-lambda_short * r)
            tail = z_max if is_max[i] else rand
            for j in range(m):
                z = r - t[j] * res
                pz = z_hit * math.exp(-(z * z) / denom) + tail
                if z < 0.0:
                    pz += short
                p[j] += pz * pz * pz
        for j in range(m):
            out[a0 + j] = p[j]


def weigh(weights: F64, likelihood: F64) -> tuple[F64, float]:
    """Weights times likelihoods, normalised, and their total before normalisation (the
    weighted mean likelihood, the weights summing to one): uniform if the total is zero."""
    w = weights * likelihood
    total = float(w.sum())
    if not (total > 0.0 and math.isfinite(total)):
        return np.full(len(weights), 1.0 / len(weights)), 0.0
    return w / total, total
