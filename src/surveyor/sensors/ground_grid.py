"""Ground removal by local plane fits in polar bins (the baseline; in the spirit of Patchwork).

The levelled cloud (:mod:`surveyor.sensors.ground_level`) is cut into concentric zones and,
within each zone, into azimuth sectors; zones get wider with range because the LiDAR's rings
do (a bin must hold more than one ring to have a plane). In each bin:

1. seeds: the points less than ``seed_height`` above the mean of the ``lowest`` lowest points;
2. a plane is fitted to the seeds by PCA, then refitted ``iterations`` times on the points
   within ``max_distance`` of the last plane (a one-ring bin is a line: the most level plane
   through it is taken, as in :mod:`surveyor.sensors.ground_don`);
3. the plane is ground if it is level enough (``max_slope_deg``) and not higher than the
   ground can rise at that range (``max_step + max_grade·ρ`` above the ground under the
   sensor); then the bin's points within ``max_distance`` of it are ground.

A 0.15 m curb inside a bin is within ``max_distance`` of the plane through both levels; a
12 % ramp is a tilted plane within the slope gate; a box standing in a bin is above the plane
fitted to the ground around it.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit
from numpy.typing import NDArray
from pydantic import BaseModel, ConfigDict, Field

from surveyor.sensors.ground_level import finite_rows, level_rotation, overhung

Mask = NDArray[np.bool_]


class GridGroundOptions(BaseModel):
    model_config = ConfigDict(extra="forbid")
    sensor_height: float = Field(
        1.73, gt=0.0, description="Height of the sensor above the ground it stands on (m)."
    )  # fmt: skip
    zone_edges: tuple[float, ...] = Field(
        (0.5, 4.0, 7.0, 10.0, 14.0, 20.0, 30.0, 45.0, 120.0), description="Zone boundaries "
        "(m, horizontal range, increasing); points nearer than the first are never ground. "
        "Widths grow like the ring spacing on the ground (range² · beam spacing / height)."
    )  # fmt: skip
    sectors: tuple[int, ...] = Field(
        (16, 32, 48, 64, 72, 72, 72, 48), description="Azimuth sectors per zone (one fewer "
        "entry than zone_edges): bins of a few metres along azimuth."
    )  # fmt: skip
    lowest: int = Field(10, ge=1, description="Lowest points whose mean starts the seeds.")
    seed_height: float = Field(
        0.3, gt=0.0, description="Seeds lie at most this far (m) above the lowest points' mean."
    )  # fmt: skip
    iterations: int = Field(3, ge=1, description="Plane refits on the points near the plane.")
    max_distance: float = Field(
        0.2, gt=0.0, description="Ground points lie within this distance (m) of the bin's "
        "plane: above sensor noise and a 0.15 m curb, below a box or a wall."
    )  # fmt: skip
    max_slope_deg: float = Field(
        15.0, gt=0.0, lt=90.0, description="Steepest bin plane still ground (deg, levelled)."
    )  # fmt: skip
    max_step: float = Field(0.2, ge=0.0, description="Height allowance of the rise gate (m).")
    max_grade: float = Field(
        0.1, ge=0.0, description="Ground at range ρ is at most max_step + max_grade·ρ above "
        "the ground under the sensor (mean grade between them)."
    )  # fmt: skip
    line_ratio: float = Field(
        0.02, gt=0.0, lt=1.0, description="Second/largest eigenvalue below this: a line."
    )  # fmt: skip
    column_radius: float = Field(
        0.15, ge=0.0, description="Overhang test: a point with another within this horizontal "
        "distance (m) and more than max_step above it is an obstacle's foot (0: off)."
    )  # fmt: skip
    level: bool = Field(True, description="Level the cloud on the ground near the sensor first.")


@njit(cache=True)
def _plane(pts, idx, line_ratio):  # pragma: no cover - numba
    """Upward unit normal and centroid of the points ``idx``; a line gets its most level plane."""
    c = np.zeros(3)
    for i in idx:
        c += pts[i]
    c /= idx.shape[0]
    cov = np.zeros((3, 3))
    for i in idx:
        d = pts[i] - c
        cov += np.outer(d, d)
    vals, vecs = np.linalg.eigh(cov)
    if idx.shape[0] < 3 or vals[1] < line_ratio * vals[2]:
        u = vecs[:, 2]
        n = np.array([0.0, 0.0, 1.0]) - u[2] * u
        norm = math.sqrt(n[0] ** 2 + n[1] ** 2 + n[2] ** 2)
        n = n / norm if norm > 1e-9 else np.array([1.0, 0.0, 0.0])
    else:
        n = vecs[:, 0].copy()
    if n[2] < 0.0:
        n = -n
    return n, c


@njit(cache=True)
def _fit_bins(pts, order, starts, rho, prm, out):  # pragma: no cover - numba
    lowest, seed_h, iters, max_d, cos_max, step, grade, line_ratio, h = prm
    for b in range(starts.shape[0] - 1):
        seg = order[starts[b] : starts[b + 1]]
        if seg.shape[0] < 2:
            continue
        z = pts[seg, 2]
        by_z = seg[np.argsort(z)]
        k = min(int(lowest), by_z.shape[0])
        z0 = 0.0
        for i in range(k):
            z0 += pts[by_z[i], 2]
        z0 /= k
        sel = by_z[pts[by_z, 2] < z0 + seed_h]
        if sel.shape[0] < 2:
            continue
        n, c = _plane(pts, sel, line_ratio)
        for _ in range(int(iters)):
            d = np.abs((pts[seg] - c) @ n)
            sel = seg[d < max_d]
            if sel.shape[0] < 2:
                break
            n, c = _plane(pts, sel, line_ratio)
        r = 0.0
        for i in seg:
            r += rho[i]
        r /= seg.shape[0]
        if n[2] < cos_max or c[2] + h > step + grade * r:
            continue
        d = np.abs((pts[seg] - c) @ n)
        for j in range(seg.shape[0]):
            if d[j] < max_d:
                out[seg[j]] = True


def bin_index(p: NDArray[np.float64], opt: GridGroundOptions) -> NDArray[np.int64]:
    """(N,) polar bin of each point (-1: nearer than the first or beyond the last edge)."""
    edges = np.asarray(opt.zone_edges, dtype=np.float64)
    sectors = np.asarray(opt.sectors, dtype=np.int64)
    if len(sectors) != len(edges) - 1 or np.any(np.diff(edges) <= 0) or np.any(sectors < 1):
        raise ValueError("zone_edges must increase and have one more entry than sectors")
    rho = np.hypot(p[:, 0], p[:, 1])
    zone = np.searchsorted(edges, rho, side="right") - 1
    inside = (zone >= 0) & (zone < len(sectors))
    zone = np.clip(zone, 0, len(sectors) - 1)
    frac = (np.arctan2(p[:, 1], p[:, 0]) + math.pi) / (2.0 * math.pi)
    sector = np.minimum((frac * sectors[zone]).astype(np.int64), sectors[zone] - 1)
    first = np.concatenate([[0], np.cumsum(sectors)[:-1]])
    return np.where(inside, first[zone] + sector, -1)


def grid_ground(points: NDArray[np.floating], opt: GridGroundOptions | None = None) -> Mask:
    """(N,) True for ground points of a cloud in the sensor frame (z up); NaN/inf rows False."""
    opt = opt or GridGroundOptions()
    finite = finite_rows(points)
    out = np.zeros(len(finite), dtype=bool)
    if not finite.any():
        return out
    p = np.asarray(points, dtype=np.float64)[finite, :3]
    if opt.level:
        rot, _ = level_rotation(p, opt.sensor_height)
        p = np.ascontiguousarray(p @ rot.T)
    bins = bin_index(p, opt)
    order = np.argsort(bins, kind="stable")
    order = order[bins[order] >= 0]
    n_bins = int(np.sum(opt.sectors))
    starts = np.searchsorted(bins[order], np.arange(n_bins + 1))
    cos_max = math.cos(math.radians(opt.max_slope_deg))
    prm = (opt.lowest, opt.seed_height, opt.iterations, opt.max_distance, cos_max)
    prm += (opt.max_step, opt.max_grade, opt.line_ratio, opt.sensor_height)
    ground = np.zeros(len(p), dtype=bool)
    rho = np.hypot(p[:, 0], p[:, 1])
    _fit_bins(p, order, starts, rho, tuple(float(v) for v in prm), ground)
    if opt.column_radius > 0.0:
        ground &= ~overhung(p, opt.column_radius, opt.max_step)
    out[finite] = ground
    return out
