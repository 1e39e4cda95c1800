"""Exact ray casting against a terrain world: heightfield, oriented boxes and vertical cylinders.

The heightfield is a grid of vertex heights; each cell is two triangles split along the
diagonal from its (0, 0) to its (1, 1) corner, so the surface is piecewise planar and each
ray/cell test is exact. Rays walk the grid cells in order (a 2D DDA) inside coarse blocks
whose maximum height lets a ray skip a whole block it passes above. Boxes (walls are thin
boxes) and cylinders are intersected analytically. The heightfield has no side faces: a ray
entering the grid below its edge height meets the surface only where it crosses it from above.

Each ray gets its range (``inf`` when nothing is hit within ``max_range``), a label (0 =
ground, 1 = obstacle), the reflectivity of what it hit and ``|cos|`` of its incidence angle.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit, prange

from surveyor.core.arrays import F64

GROUND = 0
OBSTACLE = 1
BLOCK = 8  # cells per coarse block side
_EPS = 1e-9

# Box rows: cx, cy, half_x, half_y, yaw, z_min, z_max, reflectivity.
# Cylinder rows: cx, cy, radius, z_min, z_max, reflectivity.


def block_max(heights: F64, block: int = BLOCK) -> F64:
    """Maximum vertex height of every ``block`` x ``block`` cell block (borders included)."""
    ny, nx = heights.shape
    by = (ny - 2) // block + 1
    bx = (nx - 2) // block + 1
    out = np.full((by, bx), -np.inf)
    for j in range(by):  # a few thousand blocks, once per world
        for i in range(bx):
            sub = heights[j * block : (j + 1) * block + 1, i * block : (i + 1) * block + 1]
            out[j, i] = sub.max()
    return out


@njit(cache=True)
def _cell_hit(o, d, hgt, x0, y0, res, ci, cj, ta, tb):  # type: ignore[no-untyped-def]
    """First hit in ``[ta, tb]`` of the two triangles of cell (ci, cj), or inf."""
    h00 = hgt[cj, ci]
    h10 = hgt[cj, ci + 1]
    h01 = hgt[cj + 1, ci]
    h11 = hgt[cj + 1, ci + 1]
    u0 = (o[0] - (x0 + ci * res)) / res
    v0 = (o[1] - (y0 + cj * res)) / res
    du = d[0] / res
    dv = d[1] / res
    best = math.inf
    for tri in range(2):
        if tri == 0:  # z = h00 + (h10 - h00) u + (h01 - h00) v, where u + v <= 1
            a = o[2] - (h00 + (h10 - h00) * u0 + (h01 - h00) * v0)
            b = d[2] - ((h10 - h00) * du + (h01 - h00) * dv)
        else:  # z = h11 + (h01 - h11)(1 - u) + (h10 - h11)(1 - v), where u + v >= 1
            a = o[2] - (h11 + (h01 - h11) * (1 - u0) + (h10 - h11) * (1 - v0))
            b = d[2] + ((h01 - h11) * du + (h10 - h11) * dv)
        if b == 0.0:
            continue
        t = -a / b
        if t < ta - 1e-7 or t > tb + 1e-7 or t >= best:
            continue
        s = u0 + du * t + v0 + dv * t
        if (tri == 0 and s <= 1.0 + 1e-9) or (tri == 1 and s >= 1.0 - 1e-9):
            best = t
    return best


@njit(cache=True)
def _dda_setup(o, d, x0, y0, size, nx, ny, t):  # type: ignore[no-untyped-def]
    """Cell of the point at ``t`` and the ray parameters of its next x and y boundaries."""
    px = o[0] + d[0] * t
    py = o[1] + d[1] * t
    i = min(max(int(math.floor((px - x0) / size)), 0), nx - 1)
    j = min(max(int(math.floor((py - y0) / size)), 0), ny - 1)
    if d[0] > _EPS:
        tx = (x0 + (i + 1) * size - o[0]) / d[0]
    elif d[0] < -_EPS:
        tx = (x0 + i * size - o[0]) / d[0]
    else:
        tx = math.inf
    if d[1] > _EPS:
        ty = (y0 + (j + 1) * size - o[1]) / d[1]
    elif d[1] < -_EPS:
        ty = (y0 + j * size - o[1]) / d[1]
    else:
        ty = math.inf
    return i, j, tx, ty


@njit(cache=True)
def _fine_walk(o, d, hgt, x0, y0, res, bi, bj, ta, tb):  # type: ignore[no-untyped-def]
    """First terrain hit of the ray inside coarse block (bi, bj) between ``ta`` and ``tb``."""
    nx = hgt.shape[1] - 1
    ny = hgt.shape[0] - 1
    bx0 = x0 + bi * BLOCK * res
    by0 = y0 + bj * BLOCK * res
    cnx = min(BLOCK, nx - bi * BLOCK)
    cny = min(BLOCK, ny - bj * BLOCK)
    i, j, tx, ty = _dda_setup(o, d, bx0, by0, res, cnx, cny, 0.5 * (ta + min(tb, ta + 1e-6)))
    step_i = 1 if d[0] > 0 else -1
    step_j = 1 if d[1] > 0 else -1
    dtx = res / abs(d[0]) if abs(d[0]) > _EPS else math.inf
    dty = res / abs(d[1]) if abs(d[1]) > _EPS else math.inf
    t = ta
    while t <= tb:
        t_exit = min(tx, ty, tb)
        hit = _cell_hit(o, d, hgt, x0, y0, res, bi * BLOCK + i, bj * BLOCK + j, t, t_exit)
        if hit < math.inf:
            return hit
        if t_exit >= tb:
            break
        t = t_exit
        if tx < ty:
            i += step_i
            tx += dtx
        else:
            j += step_j
            ty += dty
        if i < 0 or j < 0 or i >= cnx or j >= cny:
            break
    return math.inf


@njit(cache=True)
def _ground_hit(o, d, hgt, bmax, top, x0, y0, res, tmax):  # type: ignore[no-untyped-def]
    """Range to the terrain (highest point ``top``) along unit ``d`` from ``o``, or inf."""
    xe = x0 + (hgt.shape[1] - 1) * res
    ye = y0 + (hgt.shape[0] - 1) * res
    t0, t1 = 0.0, tmax
    for k, (lo, hi) in enumerate(((x0, xe), (y0, ye))):
        if abs(d[k]) < _EPS:
            if o[k] < lo or o[k] > hi:
                return math.inf
            continue
        a = (lo - o[k]) / d[k]
        b = (hi - o[k]) / d[k]
        t0 = max(t0, min(a, b))
        t1 = min(t1, max(a, b))
    if t0 >= t1:
        return math.inf
    size = BLOCK * res
    nbx, nby = bmax.shape[1], bmax.shape[0]
    i, j, tx, ty = _dda_setup(o, d, x0, y0, size, nbx, nby, 0.5 * (t0 + min(t1, t0 + 1e-6)))
    step_i = 1 if d[0] > 0 else -1
    step_j = 1 if d[1] > 0 else -1
    dtx = size / abs(d[0]) if abs(d[0]) > _EPS else math.inf
    dty = size / abs(d[1]) if abs(d[1]) > _EPS else math.inf
    t = t0
    while t <= t1:
        t_exit = min(tx, ty, t1)
        z_low = o[2] + d[2] * (t_exit if d[2] < 0 else t)
        z_in = o[2] + d[2] * t
        if d[2] >= 0 and z_in > top:
            return math.inf  # rising above the highest terrain: it can never come back down
        if z_low <= bmax[j, i]:
            hit = _fine_walk(o, d, hgt, x0, y0, res, i, j, t, t_exit)
            if hit < math.inf:
                return hit
        if t_exit >= t1:
            break
        t = t_exit
        if tx < ty:
            i += step_i
            tx += dtx
        else:
            j += step_j
            ty += dty
        if i < 0 or j < 0 or i >= nbx or j >= nby:
            break
    return math.inf


@njit(cache=True)
def _box_hit(o, d, box, c, s):  # type: ignore[no-untyped-def]
    """``(t, |cos incidence|)`` of the first hit on a box (yaw cos ``c``, sin ``s``), or inf."""
    px, py = o[0] - box[0], o[1] - box[1]
    # the ray's closest approach in the plane is farther than the box's circumradius: a miss
    a = d[0] * d[0] + d[1] * d[1]
    cross = px * d[1] - py * d[0]
    if cross * cross > (box[2] * box[2] + box[3] * box[3]) * a + 1e-12:
        return math.inf, 0.0
    lo = (c * px + s * py, -s * px + c * py, o[2])
    ld = (c * d[0] + s * d[1], -s * d[0] + c * d[1], d[2])
    lims = ((-box[2], box[2]), (-box[3], box[3]), (box[5], box[6]))
    t_near, t_far, axis = -math.inf, math.inf, 0
    for k in range(3):
        a, b = lims[k]
        if abs(ld[k]) < _EPS:
            if lo[k] < a or lo[k] > b:
                return math.inf, 0.0
            continue
        ta = (a - lo[k]) / ld[k]
        tb = (b - lo[k]) / ld[k]
        if ta > tb:
            ta, tb = tb, ta
        if ta > t_near:
            t_near, axis = ta, k
        t_far = min(t_far, tb)
    if t_near > t_far or t_near <= 0.0:
        return math.inf, 0.0
    return t_near, abs(ld[axis])


@njit(cache=True)
def _cylinder_hit(o, d, cyl):  # type: ignore[no-untyped-def]
    """``(t, |cos incidence|)`` of the first hit on a capped vertical cylinder, or inf."""
    px, py = o[0] - cyl[0], o[1] - cyl[1]
    r = cyl[2]
    best, cos_best = math.inf, 0.0
    a = d[0] * d[0] + d[1] * d[1]
    cross = px * d[1] - py * d[0]
    if cross * cross > r * r * a + 1e-12:  # passes farther than r in the plane: side and cap
        return best, cos_best
    if a > _EPS:
        b = 2.0 * (px * d[0] + py * d[1])
        c = px * px + py * py - r * r
        disc = b * b - 4 * a * c
        if disc >= 0 and c > 0:
            t = (-b - math.sqrt(disc)) / (2 * a)
            z = o[2] + d[2] * t
            if t > 0 and cyl[3] <= z <= cyl[4]:
                nx, ny = (px + d[0] * t) / r, (py + d[1] * t) / r
                best, cos_best = t, abs(nx * d[0] + ny * d[1])
    if abs(d[2]) > _EPS:
        t = (cyl[4] - o[2]) / d[2]
        if 0 < t < best:
            qx, qy = px + d[0] * t, py + d[1] * t
            if qx * qx + qy * qy <= r * r:
                best, cos_best = t, abs(d[2])
    return best, cos_best


@njit(cache=True, parallel=True)
def cast_rays(  # type: ignore[no-untyped-def]
    origins, dirs, max_range, hgt, bmax, x0, y0, res, ground_refl, boxes, cylinders
):
    """Ranges, labels, reflectivities and ``|cos incidence|`` of unit rays ``(N, 3)``."""
    n = origins.shape[0]
    top = bmax.max()
    cos_yaw = np.cos(boxes[:, 4])
    sin_yaw = np.sin(boxes[:, 4])
    ranges = np.full(n, np.inf)
    labels = np.zeros(n, np.uint8)
    refl = np.zeros(n)
    cosines = np.zeros(n)
    for k in prange(n):
        o = origins[k]
        d = dirs[k]
        best, lab, rf, cs = max_range, OBSTACLE, 0.0, 0.0
        for b in range(boxes.shape[0]):
            t, cb = _box_hit(o, d, boxes[b], cos_yaw[b], sin_yaw[b])
            if t < best:
                best, rf, cs = t, boxes[b, 7], cb
        for c in range(cylinders.shape[0]):
            t, cc = _cylinder_hit(o, d, cylinders[c])
            if t < best:
                best, rf, cs = t, cylinders[c, 5], cc
        tg = _ground_hit(o, d, hgt, bmax, top, x0, y0, res, best)
        if tg < best:
            best, lab, rf = tg, GROUND, ground_refl
            cs = _ground_cosine(d, hgt, x0, y0, res, o[0] + d[0] * tg, o[1] + d[1] * tg)
        if best < max_range:
            ranges[k], labels[k], refl[k], cosines[k] = best, lab, rf, cs
    return ranges, labels, refl, cosines


@njit(cache=True)
def _ground_cosine(d, hgt, x0, y0, res, x, y):  # type: ignore[no-untyped-def]
    """``|cos|`` between ``d`` and the terrain normal of the cell at (x, y)."""
    i = min(max(int((x - x0) / res), 0), hgt.shape[1] - 2)
    j = min(max(int((y - y0) / res), 0), hgt.shape[0] - 2)
    gx = (hgt[j, i + 1] - hgt[j, i] + hgt[j + 1, i + 1] - hgt[j + 1, i]) / (2 * res)
    gy = (hgt[j + 1, i] - hgt[j, i] + hgt[j + 1, i + 1] - hgt[j, i + 1]) / (2 * res)
    norm = math.sqrt(gx * gx + gy * gy + 1.0)
    return abs(-gx * d[0] - gy * d[1] + d[2]) / norm
