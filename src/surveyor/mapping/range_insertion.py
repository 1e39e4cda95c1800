"""Insert one range scan into a probability grid: a hit at each return, misses along each ray.

The rays are traversed exactly (Amanatides-Woo voxel walk): every cell the segment from the
sensor origin to the end point crosses gets a miss. Cartographer approximates the same cell set
by supersampling the grid 1000x; the exact walk is cheaper and has no resolution parameter.

All hits are applied before any miss and every cell changes at most once per scan (the
``UPDATE_MARKER`` bit), so a wall cell crossed by a neighbouring grazing ray stays a hit.
Beams without a return (or beyond ``max_range``) become *misses*: their rays are cleared up to
``missing_data_ray_length`` and their end cell gets a miss, never a hit.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit
from pydantic import BaseModel, ConfigDict, Field

from surveyor.core.arrays import F64
from surveyor.mapping.probability_grid import (
    UPDATE_MARKER,
    ProbabilityGrid,
    compute_update_table,
    odds,
)


class RangeDataInserterOptions(BaseModel):
    """Cartographer's ``probability_grid_range_data_inserter`` defaults."""

    model_config = ConfigDict(extra="forbid")

    hit_probability: float = Field(0.55, gt=0.5, lt=1.0)
    miss_probability: float = Field(0.49, gt=0.0, lt=0.5)
    insert_free_space: bool = True
    # Beams with no return are cleared this far (Cartographer's missing_data_ray_length).
    missing_data_ray_length: float = Field(5.0, gt=0.0)


def split_returns(
    points: F64,
    origin: F64,
    min_range: float,
    max_range: float,
    missing_data_ray_length: float,
) -> tuple[F64, F64]:
    """Split ``(N, 2)`` end points into hits (within range) and shortened misses.

    Points farther than ``max_range`` from ``origin`` become misses placed at
    ``missing_data_ray_length`` along their ray; points closer than ``min_range`` are dropped.
    Non-finite points are dropped (use :func:`misses_from_directions` for beams without return).
    """
    pts = np.asarray(points, dtype=np.float64)[:, :2]
    o = np.asarray(origin, dtype=np.float64)[:2]
    d = pts - o
    r = np.hypot(d[:, 0], d[:, 1])
    ok = np.isfinite(r)
    hits = pts[ok & (r >= min_range) & (r <= max_range)]
    far = ok & (r > max_range)
    misses = o + d[far] * (missing_data_ray_length / r[far])[:, None]
    return np.ascontiguousarray(hits), np.ascontiguousarray(misses)


def misses_from_directions(origin: F64, angles: F64, length: float) -> F64:
    """End points of no-return beams at ``angles`` (grid frame), ``length`` from ``origin``."""
    a = np.asarray(angles, dtype=np.float64)
    o = np.asarray(origin, dtype=np.float64)[:2]
    return np.stack([o[0] + length * np.cos(a), o[1] + length * np.sin(a)], axis=1)


class RangeDataInserter:
    """Holds the hit/miss lookup tables (built once) and inserts scans into grids."""

    def __init__(self, options: RangeDataInserterOptions | None = None) -> None:
        self.options = options or RangeDataInserterOptions()
        self.hit_table = compute_update_table(odds(self.options.hit_probability))
        self.miss_table = compute_update_table(odds(self.options.miss_probability))

    def insert(
        self,
        grid: ProbabilityGrid,
        hits: F64,
        origin: F64,
        misses: F64 | None = None,
    ) -> int:
        """Insert returns ``hits`` and no-return end points ``misses`` (both ``(N, 2)`` in the
        grid frame) seen from ``origin``; grows the grid as needed. Returns cells updated."""
        h = np.ascontiguousarray(np.asarray(hits, dtype=np.float64)[:, :2])
        m = (
            np.zeros((0, 2), dtype=np.float64)
            if misses is None
            else np.ascontiguousarray(np.asarray(misses, dtype=np.float64)[:, :2])
        )
        o = np.asarray(origin, dtype=np.float64)[:2]
        if not self.options.insert_free_space:
            m = m[:0]
        allp = np.concatenate([h, m, o[None]], axis=0)
        good = np.isfinite(allp).all(axis=1)
        if not good.all():
            h = np.ascontiguousarray(h[np.isfinite(h).all(axis=1)])
            m = np.ascontiguousarray(m[np.isfinite(m).all(axis=1)])
            allp = allp[good]
        # A cell of margin so points exactly on the far edge stay inside.
        margin = grid.resolution
        grid.grow_to_include(allp.min(axis=0) - margin, allp.max(axis=0) + margin)
        return int(
            _insert_kernel(
                grid.values,
                grid.origin[0],
                grid.origin[1],
                grid.resolution,
                o[0],
                o[1],
                h,
                m,
                self.hit_table,
                self.miss_table,
                self.options.insert_free_space,
            )
        )


@njit(cache=True)
def _apply(values, ix, iy, table, touched, n):  # pragma: no cover - numba
    v = values[iy, ix]
    if v < UPDATE_MARKER:
        values[iy, ix] = table[v]
        touched[n] = iy * values.shape[1] + ix
        return n + 1
    return n


@njit(cache=True)
def _walk_ray(values, u0, v0, u1, v1, include_end, table, touched, n):  # pragma: no cover
    """Apply ``table`` to every cell the segment (u0,v0)→(u1,v1) (cell units) crosses."""
    ix = int(math.floor(u0))
    iy = int(math.floor(v0))
    ex = int(math.floor(u1))
    ey = int(math.floor(v1))
    du = u1 - u0
    dv = v1 - v0
    sx = 1 if du > 0 else -1
    sy = 1 if dv > 0 else -1
    inf = 1e300
    if du != 0.0:
        tdx = abs(1.0 / du)
        tmx = ((ix + 1 - u0) if du > 0 else (u0 - ix)) * tdx
    else:
        tdx = inf
        tmx = inf
    if dv != 0.0:
        tdy = abs(1.0 / dv)
        tmy = ((iy + 1 - v0) if dv > 0 else (v0 - iy)) * tdy
    else:
        tdy = inf
        tmy = inf
    steps = abs(ex - ix) + abs(ey - iy)
    for _ in range(steps):
        n = _apply(values, ix, iy, table, touched, n)
        # Count-based walk: guards keep it on the end cell even when float ties mislead tMax.
        if ix == ex:
            iy += sy
            tmy += tdy
        elif iy == ey or tmx < tmy:
            ix += sx
            tmx += tdx
        else:
            iy += sy
            tmy += tdy
    if include_end:
        n = _apply(values, ix, iy, table, touched, n)
    return n


@njit(cache=True)
def _insert_kernel(
    values, ox, oy, res, sx, sy, hits, misses, hit_table, miss_table, insert_free
):  # pragma: no cover - numba
    inv = 1.0 / res
    u0 = (sx - ox) * inv
    v0 = (sy - oy) * inv
    # Upper bound of touched cells: every ray visits |dx| + |dy| + 1 cells.
    cap = hits.shape[0] + 1
    if insert_free:
        for i in range(hits.shape[0]):
            cap += int(abs(math.floor((hits[i, 0] - ox) * inv) - math.floor(u0)))
            cap += int(abs(math.floor((hits[i, 1] - oy) * inv) - math.floor(v0))) + 1
        for i in range(misses.shape[0]):
            cap += int(abs(math.floor((misses[i, 0] - ox) * inv) - math.floor(u0)))
            cap += int(abs(math.floor((misses[i, 1] - oy) * inv) - math.floor(v0))) + 2
    touched = np.empty(cap, dtype=np.int64)
    n = 0
    for i in range(hits.shape[0]):
        ix = int(math.floor((hits[i, 0] - ox) * inv))
        iy = int(math.floor((hits[i, 1] - oy) * inv))
        n = _apply(values, ix, iy, hit_table, touched, n)
    if insert_free:
        for i in range(hits.shape[0]):
            n = _walk_ray(
                values,
                u0,
                v0,
                (hits[i, 0] - ox) * inv,
                (hits[i, 1] - oy) * inv,
                False,
                miss_table,
                touched,
                n,
            )
        for i in range(misses.shape[0]):
            n = _walk_ray(
                values,
                u0,
                v0,
                (misses[i, 0] - ox) * inv,
                (misses[i, 1] - oy) * inv,
                True,
                miss_table,
                touched,
                n,
            )
    nx = values.shape[1]
    for k in range(n):
        c = touched[k]
        values[c // nx, c % nx] -= UPDATE_MARKER
    return n
