"""Ground removal by difference of normals (seed 002 §3.4, after Ioannou et al. 2012).

The seed's text only names the PCL steps (normal estimation, ``DifferenceOfNormals``, removal
of upward-facing surfaces) and its formulas are not in the conversion; this is the standard
DoN of Ioannou et al.: a normal is estimated at a small and at a large support radius, the DoN
magnitude is ``|n_small − n_large| / 2`` (0: the surface is as flat at both scales, 1: the
normals are opposite), and a point is ground when both normals are near-vertical (within the
maximum slope) and the DoN magnitude is small.

For a sparse spinning LiDAR these choices are made here (each has its option):

* Support radii grow with range: a neighbourhood must reach the next ring of the LiDAR on a
  vertical surface (a wall seen by one ring looks like a horizontal line), so each radius is
  the larger of a fixed radius and a number of beam spacings at the point's range.
* A neighbour more than ``max_step`` above the point is not in its support: a point's surface
  is what it stands on, not what stands on it (the ground beside a pole stays level).
* A neighbourhood that is a line (on the ground, the rings are farther apart than any useful
  radius) fits every plane through the line; the most level of them is taken, i.e. the normal
  is the vertical made perpendicular to the line. A ring on flat ground or on a ramp is then
  level (or as steep as the ring itself), a vertical run of points (a pole) is not.
* Gates against the lowest point of the 3x3 cells around the point (``cell``): more than
  ``max_height`` above it is never ground (a box's flat top); at most ``max_step`` above it,
  one level normal (either scale) is enough.
* Overhang: a point with another right above it (``column_radius``, more than ``max_step``
  higher) is the foot of a wall, a box or a pole, never ground.
* Rise: ground is at most ``max_step + max_grade·ρ`` above the ground under the sensor (a lone
  ring on a far wall, above the horizon, is not ground).

Curb and ramp against obstacles: a 0.15 m curb is below ``max_step``, so its face and the
points beside it, whose normals tilt across the step, are ground by the step rule, while a
box, a wall or a pole is taller than ``max_step``: its faces have points stacked above each
other (overhang) and steep normals. A 12 % ramp (6.8°) passes the slope gate
(``max_slope_deg`` 15°) at both scales, and its rise stays under the grade gate.

The cloud is levelled first (:mod:`surveyor.sensors.ground_level`).
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit
from numpy.typing import NDArray
from pydantic import BaseModel, ConfigDict, Field
from scipy.spatial import cKDTree

from surveyor.sensors.ground_level import (
    cell_ids,
    finite_rows,
    height_above_local_ground,
    level_rotation,
    overhung,
)

F64 = NDArray[np.float64]
Mask = NDArray[np.bool_]


class DonGroundOptions(BaseModel):
    model_config = ConfigDict(extra="forbid")
    sensor_height: float = Field(
        1.73, gt=0.0, description="Height of the sensor above the ground it stands on (m); a "
        "first guess for levelling, which measures the actual height from the cloud."
    )  # fmt: skip
    max_slope_deg: float = Field(
        15.0, gt=0.0, lt=90.0, description="Steepest surface still ground (deg from level, "
        "after levelling): above the 8.5° of a 15 % drivable slope, far below a wall's 90°."
    )  # fmt: skip
    max_don: float = Field(
        0.12, gt=0.0, le=1.0, description="Largest |n_small − n_large| / 2 on ground: "
        "sin(half the angle between the two normals); 0.12 allows 14° between the scales."
    )  # fmt: skip
    beam_spacing_deg: float = Field(
        2.0, gt=0.0, description="Vertical angle between adjacent LiDAR beams (VLP-16: 2°); "
        "sets how far apart the rings are on a vertical surface at a given range."
    )  # fmt: skip
    small_radius: float = Field(0.25, gt=0.0, description="Smallest small-scale radius (m).")
    large_radius: float = Field(0.8, gt=0.0, description="Smallest large-scale radius (m).")
    small_beams: float = Field(
        1.3, gt=0.0, description="Small-scale radius in beam spacings at the point's range: "
        "above 1, so that a vertical surface shows two rings at the small scale too."
    )  # fmt: skip
    large_beams: float = Field(
        3.0, gt=0.0, description="Large-scale radius in beam spacings at the point's range."
    )  # fmt: skip
    max_radius: float = Field(3.0, gt=0.0, description="Cap on both radii (m), for far points.")
    voxel: float = Field(
        0.2, gt=0.0, description="Normals are computed on a voxel-grid sample of the cloud "
        "(centroids) of this size (m) and given to every point of the voxel: the rings are "
        "dense along azimuth, so this bounds the neighbours without losing the ring spacing."
    )  # fmt: skip
    neighbours: int = Field(
        32, ge=4, description="Nearest voxels asked for per normal (the large radius cuts them)."
    )  # fmt: skip
    line_ratio: float = Field(
        0.02, gt=0.0, lt=1.0, description="A neighbourhood whose second eigenvalue is below "
        "this fraction of the largest is a line (one ring): the most level normal is taken."
    )  # fmt: skip
    max_step: float = Field(
        0.2, ge=0.0, description="A point this high (m) above the local ground, with a level "
        "large-scale normal, is ground: a curb face (≈ 0.15 m) is, a box face is not."
    )  # fmt: skip
    max_height: float = Field(
        0.45, gt=0.0, description="A point higher (m) than this above the lowest point of the "
        "3x3 cells around it is never ground (the flat top of a box); 0.15 m of step plus 15 % "
        "slope over the ~2 m that separate a point from that lowest point."
    )  # fmt: skip
    column_radius: float = Field(
        0.15, ge=0.0, description="Overhang test: a point with another within this horizontal "
        "distance (m) and more than max_step above it is the foot of a wall, a pole or a box "
        "(the rings fire at one azimuth, so a vertical surface stacks its points), not ground; "
        "small, to keep the ground right in front of a wall (0: off)."
    )  # fmt: skip
    max_grade: float = Field(
        0.1, ge=0.0, description="Ground at horizontal range ρ is at most max_step + "
        "max_grade·ρ above the ground under the sensor (the mean grade between them): "
        "a lone ring on a far wall, above the horizon, is not ground."
    )  # fmt: skip
    cell: float = Field(1.0, gt=0.0, description="Cell size (m) of the local-ground grid.")
    level: bool = Field(True, description="Level the cloud on the ground near the sensor first.")
    workers: int = Field(-1, description="Threads of the KD-tree queries (-1: all cores).")


def voxel_centroids(points: F64, size: float) -> tuple[F64, NDArray[np.int64]]:
    """Centroids (M, 3) of the occupied voxels and each point's voxel index (N,)."""
    inverse = cell_ids(points, size)
    counts = np.bincount(inverse)
    sums = np.zeros((len(counts), 3))
    np.add.at(sums, inverse, points)
    return sums / counts[:, None], inverse


@njit(cache=True)
def _null_vector(a, lam):  # pragma: no cover - numba
    """Unit vector v with (a − lam·I) v ≈ 0: the longest cross product of two rows."""
    a00, a11, a22 = a[0, 0] - lam, a[1, 1] - lam, a[2, 2] - lam
    a01, a02, a12 = a[0, 1], a[0, 2], a[1, 2]
    # rows r0 = (a00, a01, a02), r1 = (a01, a11, a12), r2 = (a02, a12, a22)
    c = np.empty((3, 3))
    c[0, 0], c[0, 1], c[0, 2] = a01 * a12 - a02 * a11, a02 * a01 - a00 * a12, a00 * a11 - a01 * a01
    c[1, 0], c[1, 1], c[1, 2] = a01 * a22 - a02 * a12, a02 * a02 - a00 * a22, a00 * a12 - a01 * a02
    c[2, 0], c[2, 1], c[2, 2] = a11 * a22 - a12 * a12, a12 * a02 - a01 * a22, a01 * a12 - a11 * a02
    best, best_n = 0, -1.0
    for i in range(3):
        n = c[i, 0] ** 2 + c[i, 1] ** 2 + c[i, 2] ** 2
        if n > best_n:
            best, best_n = i, n
    if best_n <= 0.0:
        return np.array([0.0, 0.0, 1.0])
    return c[best] / math.sqrt(best_n)


@njit(cache=True)
def _eig_sym3(a):  # pragma: no cover - numba
    """Eigenvalues (ascending) of a symmetric 3x3 matrix, closed form (trigonometric)."""
    q = (a[0, 0] + a[1, 1] + a[2, 2]) / 3.0
    p1 = a[0, 1] ** 2 + a[0, 2] ** 2 + a[1, 2] ** 2
    p2 = (a[0, 0] - q) ** 2 + (a[1, 1] - q) ** 2 + (a[2, 2] - q) ** 2 + 2.0 * p1
    if p2 <= 1e-30:
        return q, q, q
    p = math.sqrt(p2 / 6.0)
    b00, b11, b22 = (a[0, 0] - q) / p, (a[1, 1] - q) / p, (a[2, 2] - q) / p
    b01, b02, b12 = a[0, 1] / p, a[0, 2] / p, a[1, 2] / p
    det = (
        b00 * (b11 * b22 - b12 * b12)
        - b01 * (b01 * b22 - b12 * b02)
        + b02 * (b01 * b12 - b11 * b02)
    )
    r = min(1.0, max(-1.0, det / 2.0))
    phi = math.acos(r) / 3.0
    hi = q + 2.0 * p * math.cos(phi)
    lo = q + 2.0 * p * math.cos(phi + 2.0 * math.pi / 3.0)
    return lo, 3.0 * q - hi - lo, hi


@njit(cache=True)
def _normal(pts, nbr, dist, radius, top, line_ratio, out):  # pragma: no cover - numba
    m = 0
    sx = sy = sz = sxx = sxy = sxz = syy = syz = szz = 0.0
    for k in range(nbr.shape[0]):
        j = nbr[k]
        if dist[k] <= radius and pts[j, 2] <= top:
            x = pts[j, 0]
            y = pts[j, 1]
            z = pts[j, 2]
            sx += x
            sy += y
            sz += z
            sxx += x * x
            sxy += x * y
            sxz += x * z
            syy += y * y
            syz += y * z
            szz += z * z
            m += 1
    if m < 2:
        out[:] = np.nan
        return
    cx, cy, cz = sx / m, sy / m, sz / m
    cov = np.empty((3, 3))
    cov[0, 0] = sxx / m - cx * cx
    cov[0, 1] = cov[1, 0] = sxy / m - cx * cy
    cov[0, 2] = cov[2, 0] = sxz / m - cx * cz
    cov[1, 1] = syy / m - cy * cy
    cov[1, 2] = cov[2, 1] = syz / m - cy * cz
    cov[2, 2] = szz / m - cz * cz
    lo, mid, hi = _eig_sym3(cov)
    if m < 3 or mid < line_ratio * hi:
        u = _null_vector(cov, hi)  # the line: the most level normal is the vertical minus u
        nx, ny, nz = -u[2] * u[0], -u[2] * u[1], 1.0 - u[2] * u[2]
        norm = math.sqrt(nx * nx + ny * ny + nz * nz)
        if norm < 1e-9:
            out[0], out[1], out[2] = 1.0, 0.0, 0.0
            return
        out[0], out[1], out[2] = nx / norm, ny / norm, nz / norm
    else:
        n = _null_vector(cov, lo)
        out[0], out[1], out[2] = n[0], n[1], n[2]
    if out[2] < 0.0:
        out[:] = -out


@njit(cache=True)
def _two_scale_normals(
    pts, nbr, dist, r_small, r_large, above, line_ratio, n_s, n_l
):  # pragma: no cover - numba
    for i in range(pts.shape[0]):
        top = pts[i, 2] + above
        _normal(pts, nbr[i], dist[i], r_small[i], top, line_ratio, n_s[i])
        _normal(pts, nbr[i], dist[i], r_large[i], top, line_ratio, n_l[i])


def two_scale_normals(centroids: F64, opt: DonGroundOptions) -> tuple[F64, F64]:
    """Upward unit normals (M, 3) at the small and the large radius (NaN: fewer than 2 points).

    A neighbour more than ``max_step`` above the centre is left out of its support: a point's
    surface is what it stands on, not what stands on it (the ground beside a pole or a wall
    stays level; a wall or a pole keeps the points below it and stays vertical).
    """
    rho = np.hypot(centroids[:, 0], centroids[:, 1])
    spacing = math.radians(opt.beam_spacing_deg) * rho
    r_s = np.minimum(np.maximum(opt.small_radius, opt.small_beams * spacing), opt.max_radius)
    r_l = np.minimum(np.maximum(opt.large_radius, opt.large_beams * spacing), opt.max_radius)
    r_l = np.maximum(r_l, r_s)
    k = min(opt.neighbours, len(centroids))
    tree = cKDTree(centroids)
    dist, nbr = tree.query(
        centroids, k=k, distance_upper_bound=float(r_l.max()), workers=opt.workers
    )
    dist = np.asarray(dist, dtype=np.float64).reshape(len(centroids), k)
    nbr = np.asarray(nbr, dtype=np.int64).reshape(len(centroids), k)
    nbr[~np.isfinite(dist)] = 0  # missing neighbours: their infinite distance keeps them out
    n_s = np.empty((len(centroids), 3))
    n_l = np.empty((len(centroids), 3))
    _two_scale_normals(centroids, nbr, dist, r_s, r_l, opt.max_step, opt.line_ratio, n_s, n_l)
    return n_s, n_l


def don_ground(points: NDArray[np.floating], opt: DonGroundOptions | None = None) -> Mask:
    """(N,) True for ground points of a cloud in the sensor frame (z up); NaN/inf rows False."""
    opt = opt or DonGroundOptions()
    finite = finite_rows(points)
    out = np.zeros(len(finite), dtype=bool)
    if finite.sum() < 3:
        return out
    p = np.asarray(points, dtype=np.float64)[finite, :3]
    if opt.level:
        rot, _ = level_rotation(p, opt.sensor_height)
        p = p @ rot.T
    cen, vox = voxel_centroids(p, opt.voxel)
    n_s, n_l = two_scale_normals(cen, opt)
    with np.errstate(invalid="ignore"):
        cos_max = math.cos(math.radians(opt.max_slope_deg))
        level_s = n_s[:, 2] >= cos_max
        level_l = n_l[:, 2] >= cos_max
        don = 0.5 * np.linalg.norm(n_s - n_l, axis=1)
        flat = level_s & level_l & (don <= opt.max_don)
    h = height_above_local_ground(p, opt.cell)
    rise = p[:, 2] + opt.sensor_height
    low = (h <= opt.max_height) & (
        rise <= opt.max_step + opt.max_grade * np.hypot(p[:, 0], p[:, 1])
    )
    ground = low & (flat[vox] | ((h <= opt.max_step) & (level_s | level_l)[vox]))
    if opt.column_radius > 0.0:
        ground &= ~overhung(p, opt.column_radius, opt.max_step)
    out[finite] = ground
    return out
