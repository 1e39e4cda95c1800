"""Hector SLAM's map (Kohlbrecher et al. 2011): a pyramid of log-odds occupancy grids.

Each level holds log-odds values at *integer* grid coordinates: the value of cell ``(i, j)`` sits
at the world point ``origin + (i, j) * resolution`` and the map is continuous in between by
bilinear interpolation of the occupancy probabilities of the four surrounding cells (Hector's
``interpMapValueWithDerivatives``); its gradient is the derivative of that bilinear patch. A scan
is inserted with Hector's rule: along every beam the crossed cells get a free update and the end
cell an occupied one, each cell at most once per scan, an occupied update overruling a free one
of the same scan. Beams with no return are not inserted (Hector's data container holds only
returns). Level ``k`` has cells ``2**k`` times the finest level's; every level sees every scan.

The levels grow when a scan reaches beyond them (by at least half their size, like
:class:`~surveyor.mapping.probability_grid.ProbabilityGrid`), where Hector has a fixed size.
No I/O here; the kernels are numba.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit
from numpy.typing import NDArray

from surveyor.core.arrays import F64
from surveyor.mapping.probability_grid import ProbabilityGrid, probability_to_value

F32 = NDArray[np.float32]
I32 = NDArray[np.int32]
LOG_ODDS_LIMIT = 50.0  # Hector stops adding occupied updates at this log-odds


def log_odds(p: float) -> float:
    return math.log(p / (1.0 - p))


class LogOddsGrid:
    """One level of the pyramid; ``marks[j, i]`` is the update index of the cell's last change
    (0: never observed)."""

    __slots__ = ("resolution", "origin", "values", "marks", "_index")

    def __init__(self, resolution: float, origin: F64, shape: tuple[int, int]) -> None:
        if resolution <= 0:
            raise ValueError(f"resolution must be positive, got {resolution}")
        self.resolution = float(resolution)
        self.origin = np.asarray(origin, dtype=np.float64)[:2].copy()
        self.values: F32 = np.zeros(shape, dtype=np.float32)
        self.marks: I32 = np.zeros(shape, dtype=np.int32)
        self._index = 0  # scans inserted so far

    @classmethod
    def centered(cls, resolution: float, center: F64, size: float) -> LogOddsGrid:
        n = max(int(math.ceil(size / resolution)), 4)
        return cls(
            resolution, np.asarray(center, dtype=np.float64)[:2] - 0.5 * n * resolution, (n, n)
        )

    @property
    def shape(self) -> tuple[int, int]:
        return self.values.shape  # type: ignore[return-value]

    def to_map(self, points: F64) -> F64:
        """World ``(N, 2)`` → continuous grid coordinates (cell units)."""
        return (np.asarray(points, dtype=np.float64)[:, :2] - self.origin) / self.resolution

    def grow_to_include(self, lo: F64, hi: F64) -> bool:
        """Reallocate so the box ``[lo, hi]`` (world) lies inside with a cell to spare."""
        ny, nx = self.values.shape
        size = np.array([nx, ny], dtype=np.int64)
        a = np.floor((np.asarray(lo) - self.origin) / self.resolution).astype(np.int64) - 2
        b = np.ceil((np.asarray(hi) - self.origin) / self.resolution).astype(np.int64) + 2
        need_lo = np.maximum(-a, 0)
        need_hi = np.maximum(b - (size - 1), 0)
        if not (need_lo.any() or need_hi.any()):
            return False
        grow_lo = np.where(need_lo > 0, np.maximum(need_lo, size // 2), 0)
        grow_hi = np.where(need_hi > 0, np.maximum(need_hi, size // 2), 0)
        new = size + grow_lo + grow_hi
        values = np.zeros((int(new[1]), int(new[0])), dtype=np.float32)
        marks = np.zeros((int(new[1]), int(new[0])), dtype=np.int32)
        values[grow_lo[1] : grow_lo[1] + ny, grow_lo[0] : grow_lo[0] + nx] = self.values
        marks[grow_lo[1] : grow_lo[1] + ny, grow_lo[0] : grow_lo[0] + nx] = self.marks
        self.values, self.marks = values, marks
        self.origin = self.origin - grow_lo * self.resolution
        return True

    def insert(self, hits: F64, origin: F64, free: float, occupied: float) -> None:
        """One scan: ``hits`` ``(N, 2)`` world returns seen from the world point ``origin``;
        ``free`` / ``occupied`` are the log-odds updates."""
        h = np.ascontiguousarray(np.asarray(hits, dtype=np.float64)[:, :2])
        o = np.asarray(origin, dtype=np.float64)[:2]
        if len(h) == 0:
            return
        allp = np.vstack([h, o[None]])
        self.grow_to_include(allp.min(axis=0), allp.max(axis=0))
        self._index += 1
        u = self.to_map(h)
        uo = self.to_map(o[None])[0]
        _insert_kernel(
            self.values, self.marks, uo[0], uo[1], u, 2 * self._index - 1, free, occupied
        )

    def value_and_gradient(self, points: F64) -> F64:
        """``(N, 3)``: the interpolated probability M and its gradient (per metre, world axes)
        at world ``points``; 0 outside the grid, as in Hector."""
        u = np.ascontiguousarray(self.to_map(points))
        out = _interpolate(self.values, u)
        out[:, 1:] /= self.resolution
        return out

    def probabilities(self) -> F32:
        """Occupancy probability per cell (0.5 where never observed)."""
        return (1.0 / (1.0 + np.exp(-self.values.astype(np.float64)))).astype(np.float32)

    def to_probability_grid(self) -> ProbabilityGrid:
        """The level as a :class:`ProbabilityGrid` (cropped to the observed cells): each value
        becomes the cell around its grid point, unobserved cells unknown."""
        p = self.probabilities().astype(np.float64)
        values = np.where(self.marks > 0, probability_to_value(p), 0).astype(np.uint16)
        origin = self.origin - 0.5 * self.resolution
        return ProbabilityGrid(self.resolution, origin, values=values).cropped()


class GridPyramid:
    """``levels`` log-odds grids, level ``k`` at ``resolution * 2**k``; level 0 is the map."""

    def __init__(self, resolution: float, levels: int, center: F64, size: float) -> None:
        if levels < 1:
            raise ValueError(f"levels must be at least 1, got {levels}")
        self.levels = [LogOddsGrid.centered(resolution * 2**k, center, size) for k in range(levels)]

    def insert(self, hits: F64, origin: F64, free: float, occupied: float) -> None:
        for g in self.levels:
            g.insert(hits, origin, free, occupied)


@njit(cache=True)
def _prob(values, j, i):  # pragma: no cover - numba
    return 1.0 / (1.0 + math.exp(-float(values[j, i])))


@njit(cache=True)
def interpolate_point(values, u, v):  # pragma: no cover - numba
    """(M, dM/du, dM/dv) at grid coordinates (u, v); zeros outside the grid."""
    ny, nx = values.shape
    i = int(math.floor(u))
    j = int(math.floor(v))
    if i < 0 or j < 0 or i + 1 >= nx or j + 1 >= ny:
        return 0.0, 0.0, 0.0
    fx = u - i
    fy = v - j
    p00 = _prob(values, j, i)
    p10 = _prob(values, j, i + 1)
    p01 = _prob(values, j + 1, i)
    p11 = _prob(values, j + 1, i + 1)
    m = (1.0 - fy) * ((1.0 - fx) * p00 + fx * p10) + fy * ((1.0 - fx) * p01 + fx * p11)
    du = (1.0 - fy) * (p10 - p00) + fy * (p11 - p01)
    dv = (1.0 - fx) * (p01 - p00) + fx * (p11 - p10)
    return m, du, dv


@njit(cache=True)
def _interpolate(values, uv):  # pragma: no cover - numba
    out = np.empty((uv.shape[0], 3))
    for k in range(uv.shape[0]):
        m, du, dv = interpolate_point(values, uv[k, 0], uv[k, 1])
        out[k, 0] = m
        out[k, 1] = du
        out[k, 2] = dv
    return out


@njit(cache=True)
def _set_free(values, marks, i, j, mark, free):  # pragma: no cover - numba
    if marks[j, i] < mark:
        values[j, i] += free
        marks[j, i] = mark


@njit(cache=True)
def _set_occupied(values, marks, i, j, mark, free, occupied):  # pragma: no cover - numba
    occ_mark = mark + 1
    if marks[j, i] < occ_mark:
        if marks[j, i] == mark:  # freed by another beam of this scan: undo that first
            values[j, i] -= free
        if values[j, i] < LOG_ODDS_LIMIT:
            values[j, i] += occupied
        marks[j, i] = occ_mark


@njit(cache=True)
def _insert_kernel(values, marks, u0, v0, ends, mark, free, occupied):  # pragma: no cover
    """Bresenham from the rounded origin cell to each rounded end cell: free cells on the way,
    the end cell occupied (marks ``mark`` = freed this scan, ``mark + 1`` = occupied)."""
    x0 = int(math.floor(u0 + 0.5))
    y0 = int(math.floor(v0 + 0.5))
    for k in range(ends.shape[0]):
        x1 = int(math.floor(ends[k, 0] + 0.5))
        y1 = int(math.floor(ends[k, 1] + 0.5))
        dx = abs(x1 - x0)
        dy = abs(y1 - y0)
        sx = 1 if x1 > x0 else -1
        sy = 1 if y1 > y0 else -1
        x = x0
        y = y0
        err = dx - dy
        while x != x1 or y != y1:
            _set_free(values, marks, x, y, mark, free)
            e2 = 2 * err
            if e2 > -dy:
                err -= dy
                x += sx
            if e2 < dx:
                err += dx
                y += sy
        _set_occupied(values, marks, x1, y1, mark, free, occupied)
