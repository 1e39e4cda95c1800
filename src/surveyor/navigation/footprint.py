"""Robot footprints and their costs on a costmap (Nav2's footprint collision checking).

A footprint is a polygon ``(M, 2)`` in the robot frame (x forward, y left, metres), its
vertices in order (either winding). The cells *under* a footprint at a pose are the cells whose
square overlaps the polygon's area: per cell row, the polygon's x-extent inside the row's strip
(exact for convex polygons; a concave polygon's notches are filled row by row, so the check
stays conservative). Nav2's ``footprintCost`` rasterizes the outline only and relies on the
centre cell's inflation for the inside; here the whole area is read, so an obstacle inside a
large footprint is not missed.

Costs under a footprint combine by ``max``; unknown cells (``NO_INFORMATION``) and cells off
the map count as the costs the caller chooses (by default ``NO_INFORMATION``, above
``LETHAL``, so unknown space is never taken for free space unless asked).
"""

from __future__ import annotations

import numpy as np
from numba import njit

from surveyor.core.arrays import F64, I64
from surveyor.core.errors import ConfigError
from surveyor.navigation.costmap import INSCRIBED, LETHAL, NO_INFORMATION, Costmap

# Cells that only touch the polygon along an edge or at a corner are not under it: bounds
# are pulled in by this fraction of a cell before flooring.
_TOUCH_EPS = 1e-9


def rectangle_footprint(length: float, width: float, centre_offset_x: float = 0.0) -> F64:
    """A ``length × width`` rectangle (counter-clockwise, ``(4, 2)``) whose centre lies at
    ``(centre_offset_x, 0)`` in the robot frame (e.g. > 0 when the robot's origin is its rear
    axle)."""
    if not (length > 0 and width > 0 and np.isfinite(length) and np.isfinite(width)):
        raise ConfigError(f"footprint length and width must be positive, got {length}, {width}")
    hl, hw = 0.5 * length, 0.5 * width
    return np.array(
        [
            [centre_offset_x + hl, hw],
            [centre_offset_x - hl, hw],
            [centre_offset_x - hl, -hw],
            [centre_offset_x + hl, -hw],
        ]
    )


def check_footprint(footprint: F64) -> F64:
    """The footprint as a float ``(M, 2)`` array with ``M ≥ 3`` finite vertices."""
    fp = np.asarray(footprint, dtype=np.float64)
    if fp.ndim != 2 or fp.shape[1] != 2 or len(fp) < 3 or not np.all(np.isfinite(fp)):
        raise ConfigError(f"a footprint is (M >= 3, 2) finite vertices, got shape {fp.shape}")
    return fp


def _edge_distances(fp: F64) -> F64:
    """Distance from the robot origin to each edge (segment) of the polygon."""
    a = fp
    b = np.roll(fp, -1, axis=0)
    d = b - a
    dd = np.einsum("ij,ij->i", d, d)
    t = np.clip(-np.einsum("ij,ij->i", a, d) / np.where(dd > 0, dd, 1.0), 0.0, 1.0)
    closest = a + t[:, None] * d
    return np.hypot(closest[:, 0], closest[:, 1])


def inscribed_radius(footprint: F64) -> float:
    """Radius of the largest origin-centred circle inside the footprint (the nearest edge),
    as Nav2's ``calculateMinAndMaxDistances``."""
    return float(_edge_distances(check_footprint(footprint)).min())


def circumscribed_radius(footprint: F64) -> float:
    """Radius of the smallest origin-centred circle holding the footprint (the farthest
    vertex)."""
    fp = check_footprint(footprint)
    return float(np.hypot(fp[:, 0], fp[:, 1]).max())


@njit(cache=True)
def _row_spans(px: F64, py: F64, iy_out: I64, x0_out: I64, x1_out: I64) -> int:
    """Cell spans under a polygon given in cell units (``(p - origin) / resolution``).

    Writes row ``iy_out[k]`` and inclusive columns ``x0_out[k]..x1_out[k]``; returns the row
    count (the outputs must hold ``ceil(height) + 2`` rows).
    """
    m = len(px)
    ymin = py.min()
    ymax = py.max()
    iy0 = int(np.floor(ymin + _TOUCH_EPS))
    iy1 = int(np.ceil(ymax - _TOUCH_EPS)) - 1
    if iy1 < iy0:
        iy1 = iy0
    rows = 0
    for iy in range(iy0, iy1 + 1):
        ya = max(float(iy), ymin)
        yb = min(float(iy + 1), ymax)
        lo = np.inf
        hi = -np.inf
        for k in range(m):
            ax, ay = px[k], py[k]
            bx, by = px[(k + 1) % m], py[(k + 1) % m]
            dy = by - ay
            if dy == 0.0:
                if ya <= ay <= yb:
                    lo = min(lo, ax, bx)
                    hi = max(hi, ax, bx)
                continue
            ta = (ya - ay) / dy
            tb = (yb - ay) / dy
            t0 = max(0.0, min(ta, tb))
            t1 = min(1.0, max(ta, tb))
            if t0 <= t1:
                xa = ax + t0 * (bx - ax)
                xb = ax + t1 * (bx - ax)
                lo = min(lo, xa, xb)
                hi = max(hi, xa, xb)
        if lo > hi:
            continue
        ix0 = int(np.floor(lo + _TOUCH_EPS))
        ix1 = int(np.ceil(hi - _TOUCH_EPS)) - 1
        if ix1 < ix0:
            ix1 = ix0
        iy_out[rows] = iy
        x0_out[rows] = ix0
        x1_out[rows] = ix1
        rows += 1
    return rows


@njit(cache=True)
def _place(fp: F64, pose: F64, ox: float, oy: float, res: float, px: F64, py: F64) -> None:
    """The footprint's vertices at ``pose`` in cell units, written to ``px``, ``py``."""
    c = np.cos(pose[2])
    s = np.sin(pose[2])
    for k in range(len(fp)):
        px[k] = (pose[0] + c * fp[k, 0] - s * fp[k, 1] - ox) / res
        py[k] = (pose[1] + s * fp[k, 0] + c * fp[k, 1] - oy) / res


@njit(cache=True)
def _footprint_costs(
    costs: np.ndarray,
    ox: float,
    oy: float,
    res: float,
    fp: F64,
    poses: F64,
    unknown_cost: int,
    outside_cost: int,
    max_rows: int,
) -> np.ndarray:
    h, w = costs.shape
    out = np.empty(len(poses), np.uint8)
    iy_b = np.empty(max_rows, np.int64)
    x0_b = np.empty(max_rows, np.int64)
    x1_b = np.empty(max_rows, np.int64)
    px = np.empty(len(fp))
    py = np.empty(len(fp))
    # no cell can give more than this: stop reading a footprint once it is reached
    cap = max(LETHAL, unknown_cost, outside_cost)
    for i in range(len(poses)):
        _place(fp, poses[i], ox, oy, res, px, py)
        rows = _row_spans(px, py, iy_b, x0_b, x1_b)
        best = 0
        for r in range(rows):
            iy = iy_b[r]
            if iy < 0 or iy >= h:
                best = max(best, outside_cost)
                continue
            a = x0_b[r]
            b = x1_b[r]
            if a < 0 or b >= w:
                best = max(best, outside_cost)
                a = max(a, 0)
                b = min(b, w - 1)
            for ix in range(a, b + 1):
                c = int(costs[iy, ix])
                if c == NO_INFORMATION:
                    c = unknown_cost
                if c > best:
                    best = c
            if best >= cap:
                break
        out[i] = best
    return out


def _max_rows(footprint: F64, resolution: float) -> int:
    return int(np.ceil(2.0 * circumscribed_radius(footprint) / resolution)) + 3


def _as_poses(poses: F64) -> F64:
    p = np.ascontiguousarray(np.asarray(poses, dtype=np.float64).reshape(-1, 3))
    if not np.all(np.isfinite(p)):
        raise ConfigError("poses must be finite (x, y, yaw)")
    return p


def footprint_cells(costmap: Costmap, pose: F64, footprint: F64) -> I64:
    """Cells ``(K, 2)`` as (ix, iy) under the footprint at ``pose``, off-map cells included."""
    fp = check_footprint(footprint)
    p = _as_poses(pose)[0]
    n = _max_rows(fp, costmap.resolution)
    iy_b, x0_b, x1_b = (np.empty(n, np.int64) for _ in range(3))
    px, py = np.empty(len(fp)), np.empty(len(fp))
    _place(fp, p, *costmap.origin, costmap.resolution, px, py)
    rows = _row_spans(px, py, iy_b, x0_b, x1_b)
    lengths = x1_b[:rows] - x0_b[:rows] + 1
    iy = np.repeat(iy_b[:rows], lengths)
    starts = np.repeat(x0_b[:rows] - np.cumsum(lengths) + lengths, lengths)
    ix = starts + np.arange(int(lengths.sum()))
    return np.stack([ix, iy], axis=1)


def footprint_cost(
    costmap: Costmap,
    poses: F64,
    footprint: F64,
    *,
    unknown_cost: int = NO_INFORMATION,
    outside_cost: int | None = None,
) -> np.ndarray:
    """The highest cost ``uint8 (N,)`` under the footprint at each pose ``(N, 3)``.

    ``unknown_cost``: what a ``NO_INFORMATION`` cell counts as (``FREE`` to plan through
    unknown space, ``LETHAL`` to treat it as an obstacle). ``outside_cost``: what a cell off
    the map counts as (default: as unknown).
    """
    fp = np.ascontiguousarray(check_footprint(footprint))
    p = _as_poses(poses)
    outside = unknown_cost if outside_cost is None else outside_cost
    for name, v in (("unknown_cost", unknown_cost), ("outside_cost", outside)):
        if not 0 <= int(v) <= NO_INFORMATION:
            raise ConfigError(f"{name} must be a cost in 0..255, got {v}")
    return _footprint_costs(
        costmap.costs,
        float(costmap.origin[0]),
        float(costmap.origin[1]),
        float(costmap.resolution),
        fp,
        p,
        int(unknown_cost),
        int(outside),
        _max_rows(fp, costmap.resolution),
    )


def poses_collide(
    costmap: Costmap,
    poses: F64,
    footprint: F64 | None = None,
    *,
    inscribed_at_centre: bool = False,
    allow_unknown: bool = False,
) -> np.ndarray:
    """Whether each pose ``(N, 3)`` collides: ``bool (N,)``.

    With a footprint: some cell under it is ``LETHAL``. Without (a circular robot whose
    radius the inflation's inscribed radius is): the centre cell is ``LETHAL``, or, with
    ``inscribed_at_centre``, ``INSCRIBED`` or more — the circle then reaches an obstacle.
    ``inscribed_at_centre`` also applies with a footprint, as an extra centre check.
    ``allow_unknown``: unknown and off-map cells do not collide (Smac's ``allow_unknown``);
    otherwise they do.
    """
    p = _as_poses(poses)
    unknown = 0 if allow_unknown else NO_INFORMATION
    hit = np.zeros(len(p), bool)
    if footprint is not None:
        hit |= footprint_cost(costmap, p, footprint, unknown_cost=unknown) >= LETHAL
    centre = costmap.cost_at(p[:, :2], outside=NO_INFORMATION).astype(np.int64)
    centre[centre == NO_INFORMATION] = unknown
    hit |= centre >= (INSCRIBED if inscribed_at_centre else LETHAL)
    return hit
