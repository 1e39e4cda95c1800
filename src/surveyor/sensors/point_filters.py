"""Point filters on ``(N, 2)`` or ``(N, 3)`` arrays: range, ellipse, box, polygon, intensity,
voxel and adaptive voxel.

Mask filters return a boolean keep-mask; selection filters (voxel) return the survivors, with an
``*_indices`` twin giving their indices in the input so that intensities can follow. Geometric
masks look at x and y only (the scan plane), as Cartographer's range filter and seed 000's
ellipse filter do. A point with a NaN coordinate is never kept.

The range and ellipse masks are both single-pass numba loops over the points with the same
memory traffic, so their costs can be compared honestly (``benchmarks/bench_filters.py``).
"""

from __future__ import annotations

import functools
import math

import numpy as np
from numba import njit
from numpy.typing import ArrayLike, NDArray
from pydantic import BaseModel, ConfigDict

from surveyor.core.arrays import F64

Mask = NDArray[np.bool_]
Index = NDArray[np.intp]


# Range and ellipse masks run over the flat buffer with a literal column stride: LLVM then
# vectorises the interleaved x/y loads, which otherwise dominate. ``contract`` only allows fused
# multiply-adds; NaN semantics are kept (a NaN point fails every comparison).
_FM = {"contract"}


@njit(cache=True, fastmath=_FM, inline="always")
def _range_loop(flat, n, k, min2, max2, out):  # pragma: no cover - numba
    for i in range(n):
        x = flat[k * i]
        y = flat[k * i + 1]
        r2 = x * x + y * y
        out[i] = (r2 >= min2) & (r2 <= max2)


@njit(cache=True, fastmath=_FM)
def _range_mask(flat, n, k, prm, out):  # pragma: no cover - numba
    min2 = prm[0]
    max2 = prm[1]
    if k == 2:
        _range_loop(flat, n, 2, min2, max2, out)
    elif k == 3:
        _range_loop(flat, n, 3, min2, max2, out)
    elif k == 4:
        _range_loop(flat, n, 4, min2, max2, out)
    else:
        _range_loop(flat, n, k, min2, max2, out)


@njit(cache=True, fastmath=_FM)
def _range_mask_3d(flat, n, k, prm, out):  # pragma: no cover - numba
    min2 = prm[0]
    max2 = prm[1]
    for i in range(n):
        x = flat[k * i]
        y = flat[k * i + 1]
        z = flat[k * i + 2]
        r2 = x * x + y * y + z * z
        out[i] = (r2 >= min2) & (r2 <= max2)


@njit(cache=True, fastmath=_FM, inline="always")
def _ellipse_loop(flat, n, k, l11, l21, k1, l22, k2, inside, out):  # pragma: no cover - numba
    # q = |Lᵀ (p - centre)|², the centre folded into k1, k2 (see ellipse_filter): five fused
    # operations per point (bracketed so that w1 is two FMAs, not a product, an FMA and an
    # add) against the range test's two. ``inside`` is a compile-time literal at each call.
    for i in range(n):
        x = flat[k * i]
        y = flat[k * i + 1]
        w1 = l11 * x + (l21 * y + k1)
        w2 = l22 * y + k2
        q = w1 * w1 + w2 * w2
        out[i] = q <= 1.0 if inside else q > 1.0


@njit(cache=True, fastmath=_FM, inline="always")
def _ellipse_strides(flat, n, k, prm, inside, out):  # pragma: no cover - numba
    l11 = prm[0]
    l21 = prm[1]
    k1 = prm[2]
    l22 = prm[3]
    k2 = prm[4]
    if k == 2:
        _ellipse_loop(flat, n, 2, l11, l21, k1, l22, k2, inside, out)
    elif k == 3:
        _ellipse_loop(flat, n, 3, l11, l21, k1, l22, k2, inside, out)
    elif k == 4:
        _ellipse_loop(flat, n, 4, l11, l21, k1, l22, k2, inside, out)
    else:
        _ellipse_loop(flat, n, k, l11, l21, k1, l22, k2, inside, out)


# One kernel per side, so the call carries the same arguments as the range mask's.
@njit(cache=True, fastmath=_FM)
def _ellipse_mask_inside(flat, n, k, prm, out):  # pragma: no cover - numba
    _ellipse_strides(flat, n, k, prm, True, out)


@njit(cache=True, fastmath=_FM)
def _ellipse_mask_outside(flat, n, k, prm, out):  # pragma: no cover - numba
    _ellipse_strides(flat, n, k, prm, False, out)


@njit(cache=True)
def _polygon_mask(points, vx, vy, xmin, xmax, ymin, ymax, keep_inside, out):  # pragma: no cover
    m = vx.shape[0]
    for i in range(points.shape[0]):
        x = points[i, 0]
        y = points[i, 1]
        if not (x == x and y == y):
            out[i] = False
            continue
        inside = False
        # The bounding box rejects most points of a scan before the edge loop (footprints are
        # small next to a scan).
        if x >= xmin and x <= xmax and y >= ymin and y <= ymax:
            j = m - 1
            for k in range(m):
                # Even-odd rule: count edges crossed by the ray from (x, y) towards +x.
                if (vy[k] > y) != (vy[j] > y):
                    xc = vx[k] + (y - vy[k]) * (vx[j] - vx[k]) / (vy[j] - vy[k])
                    if x < xc:
                        inside = not inside
                j = k
        out[i] = inside == keep_inside


def _xy_points(points: ArrayLike) -> NDArray[np.floating]:
    p = np.asarray(points)
    if p.ndim != 2 or p.shape[1] < 2:
        raise ValueError(f"points must be (N, 2) or (N, 3), got shape {p.shape}")
    if p.dtype not in (np.float32, np.float64):
        p = p.astype(np.float64)
    return p


def _flat(points: ArrayLike) -> tuple[NDArray[np.floating], int, int]:
    """Row-major buffer, number of points and columns (copies only non-contiguous input)."""
    p = points if type(points) is np.ndarray else np.asarray(points)
    if p.dtype != np.float64 and p.dtype != np.float32:
        p = p.astype(np.float64)
    if p.ndim != 2 or p.shape[1] < 2:
        raise ValueError(f"points must be (N, 2) or (N, 3), got shape {p.shape}")
    if not p.flags.c_contiguous:
        p = np.ascontiguousarray(p)
    return p.reshape(-1), p.shape[0], p.shape[1]


# Kernel constants, in the points' precision (float32 clouds are tested in float32, as they are
# stored), cached: a scan filter is called with the same settings scan after scan, and for a
# few hundred points building the constants would cost more than the loop itself.
@functools.lru_cache(maxsize=64)
def _range_params(min_range: float, max_range: float, dtype: str) -> NDArray[np.floating]:
    lo = max(float(min_range), 0.0)
    prm = np.array((lo * lo, float(max_range) ** 2), dtype=dtype)
    prm.flags.writeable = False
    return prm


@functools.lru_cache(maxsize=64)
def _ellipse_params(
    a: float, b: float, center: tuple[float, float], angle: float, dtype: str
) -> NDArray[np.floating]:
    prm = np.array(ellipse_constants(a, b, center, angle), dtype=dtype)
    prm.flags.writeable = False
    return prm


def range_filter(points: F64, min_range: float, max_range: float, *, planar: bool = True) -> Mask:
    """Mask of points whose distance from the sensor origin lies in [min_range, max_range].

    ``planar`` measures in the x-y plane (Cartographer's circle); ``planar=False`` uses the 3D
    distance on ``(N, 3)`` points. Squared distances are compared: no square root per point.
    """
    flat, n, k = _flat(points)
    out = np.empty(n, dtype=np.bool_)
    prm = _range_params(min_range, max_range, flat.dtype.char)
    if planar or k < 3:
        _range_mask(flat, n, k, prm, out)
    else:
        _range_mask_3d(flat, n, k, prm, out)
    return out


@njit(cache=True)
def _box_mask(points, lo, hi, keep_inside, out):  # pragma: no cover - numba
    # Bitwise, not short-circuit, tests: no data-dependent branches to mispredict.
    d = lo.shape[0]
    for i in range(points.shape[0]):
        inside = True
        finite = True
        for j in range(d):
            v = points[i, j]
            finite &= v == v
            inside &= (v >= lo[j]) & (v <= hi[j])
        out[i] = finite & (inside == keep_inside)


def box_filter(points: F64, lower: F64, upper: F64, keep_inside: bool = True) -> Mask:
    """Points inside (or outside) the axis-aligned box [lower, upper].

    Bounds may have 2 or 3 entries; only the dimensions both the points and the bounds have are
    tested (a 2D box on a 3D cloud is a vertical prism).
    """
    p = _xy_points(points)
    lo, hi = np.asarray(lower, dtype=np.float64), np.asarray(upper, dtype=np.float64)
    d = min(p.shape[1], len(lo), len(hi))
    out = np.empty(len(p), dtype=np.bool_)
    _box_mask(p, np.ascontiguousarray(lo[:d]), np.ascontiguousarray(hi[:d]), bool(keep_inside), out)
    return out


def ellipse_constants(
    a: float, b: float, center: ArrayLike, angle: float
) -> tuple[float, float, float, float, float]:
    """``(l11, l21, k1, l22, k2)``: the ellipse test as ``w1² + w2² <= 1`` with
    ``w1 = l11 x + l21 y + k1`` and ``w2 = l22 y + k2``.

    For d = p - centre, (c dx + s dy)²/a² + (c dy - s dx)²/b² = dᵀ M d with
    M = [[qa, qb/2], [qb/2, qc]]; its Cholesky factor L (M = L Lᵀ) gives w = Lᵀ d: two affine
    maps and a sum of squares, the centre folded into k1 and k2.
    """
    if not (a > 0 and b > 0):
        raise ValueError(f"ellipse semi-axes must be positive, got a={a}, b={b}")
    cx, cy = float(center[0]), float(center[1])  # type: ignore[index]
    c, s = math.cos(angle), math.sin(angle)
    ia, ib = 1.0 / (a * a), 1.0 / (b * b)
    qa = c * c * ia + s * s * ib
    qb = 2.0 * c * s * (ia - ib)
    l11 = math.sqrt(qa)
    l21 = 0.5 * qb / l11
    l22 = math.sqrt(ia * ib / qa)  # det(M) = ia ib = (l11 l22)²
    return l11, l21, -(l11 * cx + l21 * cy), l22, -l22 * cy


def ellipse_filter(
    points: F64,
    a: float,
    b: float,
    keep_inside: bool = False,
    *,
    center: ArrayLike = (0.0, 0.0),
    angle: float = 0.0,
) -> Mask:
    """Points outside (default) or inside the ellipse of seed 000 Eq. 1-2.

    ``a`` and ``b`` are the semi-axes, ``center`` the centre (x0, y0) and ``angle`` the rotation
    (rad, counter-clockwise from +x) of the ``a`` axis. Seed 000 Fig. 15 ("centre (5, 0), rotated
    60° clockwise, axes 7 and 5") is ``center=(5, 0), angle=-pi/3, a=7, b=5``. The seed's Eq. 2
    is garbled in the text; this is the standard rotated-ellipse test.
    """
    flat, n, k = _flat(points)
    if type(center) is not tuple:  # the cache key must be hashable (arrays, lists are not)
        center = (float(center[0]), float(center[1]))  # type: ignore[index]
    prm = _ellipse_params(a, b, center, angle, flat.dtype.char)
    out = np.empty(n, dtype=np.bool_)
    (_ellipse_mask_inside if keep_inside else _ellipse_mask_outside)(flat, n, k, prm, out)
    return out


def polygon_filter(points: F64, polygon: ArrayLike, keep_inside: bool = False) -> Mask:
    """Points outside (default: a robot footprint to remove) or inside a simple polygon.

    ``polygon`` is ``(M, 2)`` vertices in order (either winding, not closed: the last vertex
    joins the first). Points exactly on an edge may fall either way.
    """
    p = _xy_points(points)
    v = np.asarray(polygon, dtype=np.float64)
    if v.ndim != 2 or v.shape[0] < 3 or v.shape[1] < 2:
        raise ValueError(f"polygon needs (M >= 3, 2) vertices, got shape {v.shape}")
    vx, vy = np.ascontiguousarray(v[:, 0]), np.ascontiguousarray(v[:, 1])
    out = np.empty(len(p), dtype=np.bool_)
    _polygon_mask(p, vx, vy, vx.min(), vx.max(), vy.min(), vy.max(), bool(keep_inside), out)
    return out


def intensity_filter(
    intensities: ArrayLike, min_intensity: float = -math.inf, max_intensity: float = math.inf
) -> Mask:
    """Returns whose intensity lies in [min_intensity, max_intensity]; NaN intensities fail."""
    i = np.asarray(intensities)
    return (i >= min_intensity) & (i <= max_intensity)


@njit(cache=True)
def _voxel_keys(points, size, keys):  # pragma: no cover - numba
    """One int64 key per point's voxel (row-major over the occupied extent).

    Returns the number of distinct keys possible (the extent's volume), or -1 when a point is
    not finite or the extent does not fit in an int64 key.
    """
    n, d = points.shape
    lo = np.empty(d, dtype=np.int64)
    hi = np.empty(d, dtype=np.int64)
    for j in range(d):
        lo[j] = np.iinfo(np.int64).max
        hi[j] = np.iinfo(np.int64).min
    for i in range(n):
        for j in range(d):
            v = points[i, j] / size
            if not (-4.0e18 < v < 4.0e18):  # also NaN
                return -1
            c = np.int64(math.floor(v))
            lo[j] = min(lo[j], c)
            hi[j] = max(hi[j], c)
    volume = 1.0
    for j in range(d):
        volume *= float(hi[j] - lo[j] + 1)
    if volume * max(n, 1) >= 2.0**62:
        return -1
    for i in range(n):
        key = np.int64(0)
        for j in range(d):
            key = key * (hi[j] - lo[j] + 1) + (np.int64(math.floor(points[i, j] / size)) - lo[j])
        keys[i] = key
    return np.int64(volume)


def voxel_filter_indices(points: F64, size: float) -> Index:
    """Indices (ascending) of one point per voxel: the first one in input order."""
    n = len(points)
    if n == 0 or size <= 0:
        return np.arange(n)
    p = np.asarray(points)
    keys = np.empty(n, dtype=np.int64)
    # Cells are floor(p / size) in the points' precision, as numpy computes them below.
    if p.dtype not in (np.float32, np.float64):
        p = p.astype(np.float64)
    volume = _voxel_keys(p, p.dtype.type(size), keys)
    if volume < 0:
        # Huge extents or non-finite points: unique over cell rows (slow, but total).
        cells = np.floor(p / size).astype(np.int64)
        _, first = np.unique(cells, axis=0, return_index=True)
        return np.sort(first)
    # key * n + index sorts by voxel, then input order: the first of each run is the survivor.
    order = np.sort(keys * n + np.arange(n, dtype=np.int64))
    vox = order // n
    first = np.empty(len(order), dtype=np.bool_)
    first[0] = True
    np.not_equal(vox[1:], vox[:-1], out=first[1:])
    return np.sort(order[first] % n)


def voxel_filter(points: F64, size: float) -> F64:
    """One point per voxel (the first one in input order), order preserved."""
    if len(points) == 0 or size <= 0:
        return points
    return points[voxel_filter_indices(points, size)]


class AdaptiveVoxelFilterOptions(BaseModel):
    model_config = ConfigDict(extra="forbid")
    max_length: float = 0.5
    min_num_points: int = 200
    max_range: float = 50.0


def adaptive_voxel_filter_indices(points: F64, opt: AdaptiveVoxelFilterOptions) -> Index:
    """Indices of the points :func:`adaptive_voxel_filter` keeps."""
    within = np.flatnonzero(range_filter(points, 0.0, opt.max_range))
    pts = points[within]
    if len(pts) <= opt.min_num_points:
        return within
    coarse = voxel_filter_indices(pts, opt.max_length)
    if len(coarse) >= opt.min_num_points:
        return within[coarse]
    low, high = 0.0, opt.max_length
    best = np.arange(len(pts))
    # Each halving of the bracket costs one voxel pass; 10 passes reach ~0.05 % of max_length.
    for _ in range(10):
        mid = 0.5 * (low + high)
        cand = voxel_filter_indices(pts, mid)
        if len(cand) >= opt.min_num_points:
            best, low = cand, mid
        else:
            high = mid
    return within[best]


def adaptive_voxel_filter(points: F64, opt: AdaptiveVoxelFilterOptions) -> F64:
    """Cartographer's adaptive voxel filter: the coarsest voxel keeping >= min_num_points.

    Binary search over voxel edge length in (0, max_length], as in Cartographer, but on the
    points within ``max_range`` only.
    """
    return points[adaptive_voxel_filter_indices(points, opt)]
