"""Search windows and discretised scans shared by the two correlative matchers.

A correlative search rotates the scan once per angle of the window and turns every point into a
grid cell index; translations are then whole-cell offsets added to those indices, so scoring a
candidate is a sum of table lookups with no trigonometry (Olson; Hess et al. 2016, Eq. 9-12).
The angular step is chosen so the farthest point moves by at most one cell between neighbouring
angles: ``δθ = acos(1 - r² / (2 d_max²))`` with ``r`` the resolution and ``d_max`` the range of
the farthest point.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from numba import njit

from surveyor.core.arrays import F64

# Slightly below the one-cell step so rounding never leaves a gap (Cartographer uses the same).
_SAFETY_MARGIN = 1.0 - 1e-3


def angular_step(resolution: float, max_range: float) -> float:
    """Angle step moving a point at ``max_range`` by one cell of ``resolution``."""
    if max_range <= resolution:
        return math.pi / 4  # degenerate tiny scan: any coarse step is as good as another
    return _SAFETY_MARGIN * math.acos(1.0 - resolution**2 / (2.0 * max_range**2))


@dataclass(frozen=True, slots=True)
class SearchWindow:
    """Angles (offsets from the initial rotation) and, per angle, the cell-offset bounds."""

    angles: F64  # (A,)
    bounds: np.ndarray  # (A, 4) int64: min_x, max_x, min_y, max_y offsets in cells

    @property
    def num_candidates(self) -> int:
        b = self.bounds
        return int(((b[:, 1] - b[:, 0] + 1) * (b[:, 3] - b[:, 2] + 1)).sum())


def make_search_window(
    points: F64,
    resolution: float,
    linear_window: float,
    angular_window: float,
    range_quantile: float = 1.0,
) -> SearchWindow:
    """Angles covering ±``angular_window`` and offsets covering ±``linear_window`` metres.

    The angular step comes from the farthest point, or with ``range_quantile < 1`` from that
    quantile of the ranges: a few far returns then move by more than a cell per step, in
    exchange for proportionally fewer angles.
    """
    pts = np.asarray(points, dtype=np.float64)
    r = np.hypot(pts[:, 0], pts[:, 1])
    if len(pts) == 0:
        max_range = 0.0
    elif range_quantile >= 1.0:
        max_range = float(r.max())
    else:
        max_range = float(np.quantile(r, range_quantile))
    step = angular_step(resolution, max_range)
    n_ang = int(math.ceil(angular_window / step)) if angular_window > 0 else 0
    angles = np.arange(-n_ang, n_ang + 1, dtype=np.float64) * step
    n_lin = int(math.ceil(linear_window / resolution - 1e-9))
    bounds = np.tile(np.array([-n_lin, n_lin, -n_lin, n_lin], dtype=np.int64), (len(angles), 1))
    return SearchWindow(angles, bounds)


def shrink_to_grid(window: SearchWindow, scans: np.ndarray, nx: int, ny: int) -> SearchWindow:
    """Drop offsets at which a scan's bounding box would lie entirely outside the grid."""
    if scans.shape[1] == 0:
        return window
    sx = scans[:, :, 0]
    sy = scans[:, :, 1]
    b = window.bounds.copy()
    b[:, 0] = np.maximum(b[:, 0], -sx.max(axis=1))
    b[:, 1] = np.minimum(b[:, 1], nx - 1 - sx.min(axis=1))
    b[:, 2] = np.maximum(b[:, 2], -sy.max(axis=1))
    b[:, 3] = np.minimum(b[:, 3], ny - 1 - sy.min(axis=1))
    return SearchWindow(window.angles, b)


def discretise_scans(
    points: F64,
    initial_pose: F64,
    angles: F64,
    grid_origin: F64,
    resolution: float,
) -> np.ndarray:
    """``(A, N, 2)`` int32 cell indices ``(ix, iy)`` of the scan at each ``initial_pose`` +
    ``angles[a]`` rotation (points are in the frame ``initial_pose`` maps to the grid frame)."""
    pts = np.ascontiguousarray(np.asarray(points, dtype=np.float64)[:, :2])
    p0 = np.asarray(initial_pose, dtype=np.float64)
    o = np.asarray(grid_origin, dtype=np.float64)
    return _discretise(
        pts, p0[0], p0[1], p0[2], np.ascontiguousarray(angles), o[0], o[1], resolution
    )


@njit(cache=True)
def _discretise(pts, x0, y0, th0, angles, ox, oy, res):  # pragma: no cover - numba
    n = pts.shape[0]
    out = np.empty((angles.shape[0], n, 2), dtype=np.int32)
    inv = 1.0 / res
    for a in range(angles.shape[0]):
        c = math.cos(th0 + angles[a])
        s = math.sin(th0 + angles[a])
        for i in range(n):
            x = c * pts[i, 0] - s * pts[i, 1] + x0
            y = s * pts[i, 0] + c * pts[i, 1] + y0
            out[a, i, 0] = int(math.floor((x - ox) * inv))
            out[a, i, 1] = int(math.floor((y - oy) * inv))
    return out
