"""2D occupancy probability grid stored as uint16, with the odds-update lookup tables.

Storage follows Cartographer's idea, but stores *probability* (not correspondence cost):

- ``values[iy, ix]`` is a uint16; 0 means unknown, 1..32767 map linearly onto
  ``[MIN_PROBABILITY, MAX_PROBABILITY]`` = [0.1, 0.9]. The clamp is a module constant (as in
  Cartographer) because every lookup table and matcher depends on it.
- Cell ``(ix, iy)`` covers ``origin + [ix, ix + 1) x [iy, iy + 1) * resolution`` in the grid's
  frame (the local SLAM frame for submaps); row index is y, so an image of
  ``values`` has y pointing *down* and must be flipped for display.
- An update (hit or miss) is one table lookup ``values[c] = table[values[c]]``. Tables add
  ``UPDATE_MARKER`` (bit 15) so a cell touched once in a scan is skipped for the rest of that
  scan; the inserter clears the marker afterwards. Hits are applied before misses, so a cell
  that is both the end of one ray and crossed by another counts as a hit (Cartographer's rule).

uint16 keeps a submap at 2 bytes/cell (a 60 m x 60 m submap at 5 cm is 2.9 MB) and makes an
update a single gather, which is what the numba inserter needs to be fast.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

from surveyor.core.arrays import F32, F64

MIN_PROBABILITY = 0.1
MAX_PROBABILITY = 0.9
UNKNOWN_VALUE = 0
MAX_VALUE = 32767
UPDATE_MARKER = 32768
TABLE_SIZE = 32768

U16 = NDArray[np.uint16]


def odds(p: float | F64) -> float | F64:
    return p / (1.0 - p)


def probability_from_odds(o: float | F64) -> float | F64:
    return o / (o + 1.0)


def probability_to_value(p: float | F64) -> NDArray[np.int64]:
    """Probability → stored value in 1..32767 (clamped to the probability limits first)."""
    p = np.clip(np.asarray(p, dtype=np.float64), MIN_PROBABILITY, MAX_PROBABILITY)
    scaled = (p - MIN_PROBABILITY) * ((MAX_VALUE - 1) / (MAX_PROBABILITY - MIN_PROBABILITY))
    return np.rint(scaled).astype(np.int64) + 1


def _value_to_probability_table() -> F32:
    v = np.arange(TABLE_SIZE, dtype=np.float64)
    p = MIN_PROBABILITY + (v - 1.0) * ((MAX_PROBABILITY - MIN_PROBABILITY) / (MAX_VALUE - 1))
    # Unknown cells score like the least likely occupied cell, as Cartographer's matchers do.
    p[UNKNOWN_VALUE] = MIN_PROBABILITY
    return p.astype(np.float32)


VALUE_TO_PROBABILITY: F32 = _value_to_probability_table()
"""``VALUE_TO_PROBABILITY[v]`` for a stored value ``v`` (unknown → MIN_PROBABILITY)."""


def compute_update_table(odds_update: float) -> U16:
    """Table applying one odds multiplication: ``new = clamp(odds(p) * odds_update)`` + marker.

    An unknown cell takes the probability of the update itself (first observation).
    """
    p = VALUE_TO_PROBABILITY.astype(np.float64)
    new_p = probability_from_odds(odds(p) * odds_update)
    table = probability_to_value(new_p)
    table[UNKNOWN_VALUE] = probability_to_value(probability_from_odds(odds_update))
    return (table + UPDATE_MARKER).astype(np.uint16)


class ProbabilityGrid:
    """A growable probability grid; ``values`` is reallocated when data falls outside it."""

    __slots__ = ("resolution", "origin", "values")

    def __init__(
        self,
        resolution: float,
        origin: tuple[float, float] | F64 = (0.0, 0.0),
        shape: tuple[int, int] = (100, 100),
        values: U16 | None = None,
    ) -> None:
        if resolution <= 0:
            raise ValueError(f"resolution must be positive, got {resolution}")
        self.resolution = float(resolution)
        self.origin = np.asarray(origin, dtype=np.float64).copy()
        if values is None:
            values = np.zeros(shape, dtype=np.uint16)
        self.values: U16 = np.ascontiguousarray(values, dtype=np.uint16)

    @classmethod
    def centered(cls, resolution: float, center: F64, num_cells: int = 100) -> ProbabilityGrid:
        """An empty ``num_cells``² grid whose middle is ``center`` (new submaps start so)."""
        half = 0.5 * num_cells * resolution
        origin = np.asarray(center, dtype=np.float64)[:2] - half
        return cls(resolution, origin, (num_cells, num_cells))

    @property
    def shape(self) -> tuple[int, int]:
        """(ny, nx)."""
        return self.values.shape  # type: ignore[return-value]

    @property
    def extent(self) -> F64:
        """``[xmin, ymin, xmax, ymax]`` of the grid area."""
        ny, nx = self.values.shape
        lo = self.origin
        return np.array([lo[0], lo[1], lo[0] + nx * self.resolution, lo[1] + ny * self.resolution])

    def cell_index(self, points: F64) -> NDArray[np.int64]:
        """``(N, 2)`` integer ``(ix, iy)`` of the cells holding ``(N, 2)`` points."""
        pts = np.asarray(points, dtype=np.float64)
        return np.floor((pts[:, :2] - self.origin) / self.resolution).astype(np.int64)

    def cell_centers(self, index: NDArray[np.int64]) -> F64:
        return self.origin + (np.asarray(index, dtype=np.float64) + 0.5) * self.resolution

    def probability(self, points: F64) -> F64:
        """Probability at the cells holding ``points`` (unknown or outside → MIN_PROBABILITY)."""
        idx = self.cell_index(points)
        ny, nx = self.values.shape
        inside = (idx[:, 0] >= 0) & (idx[:, 0] < nx) & (idx[:, 1] >= 0) & (idx[:, 1] < ny)
        out = np.full(len(idx), MIN_PROBABILITY, dtype=np.float64)
        v = self.values[idx[inside, 1], idx[inside, 0]]
        out[inside] = VALUE_TO_PROBABILITY[v]
        return out

    def probabilities(self, unknown: float = np.nan) -> F32:
        """The whole grid as float32 probabilities, ``unknown`` where never observed."""
        p = VALUE_TO_PROBABILITY[self.values & 0x7FFF]
        return np.where(self.values == UNKNOWN_VALUE, np.float32(unknown), p).astype(np.float32)

    def known_mask(self) -> NDArray[np.bool_]:
        return self.values != UNKNOWN_VALUE

    def grow_to_include(self, xy_min: F64, xy_max: F64) -> bool:
        """Reallocate so that the box ``[xy_min, xy_max]`` lies inside; True when it grew.

        Each violated side grows by at least half the current size, so a submap growing as the
        robot drives reallocates O(log size) times, not once per scan.
        """
        res = self.resolution
        ny, nx = self.values.shape
        lo = np.floor((np.asarray(xy_min, dtype=np.float64) - self.origin) / res).astype(np.int64)
        hi = np.floor((np.asarray(xy_max, dtype=np.float64) - self.origin) / res).astype(np.int64)
        size = np.array([nx, ny], dtype=np.int64)
        need_lo = np.maximum(-lo, 0)
        need_hi = np.maximum(hi - (size - 1), 0)
        if not (need_lo.any() or need_hi.any()):
            return False
        grow_lo = np.where(need_lo > 0, np.maximum(need_lo + 8, size // 2), 0)
        grow_hi = np.where(need_hi > 0, np.maximum(need_hi + 8, size // 2), 0)
        new_size = size + grow_lo + grow_hi
        new = np.zeros((int(new_size[1]), int(new_size[0])), dtype=np.uint16)
        new[grow_lo[1] : grow_lo[1] + ny, grow_lo[0] : grow_lo[0] + nx] = self.values
        self.values = new
        self.origin = self.origin - grow_lo * res
        return True

    def known_bounds(self) -> tuple[int, int, int, int] | None:
        """``(ix_min, iy_min, ix_max, iy_max)`` of observed cells (inclusive), None if empty."""
        known = self.known_mask()
        cols = np.flatnonzero(known.any(axis=0))
        if len(cols) == 0:
            return None
        rows = np.flatnonzero(known.any(axis=1))
        return int(cols[0]), int(rows[0]), int(cols[-1]), int(rows[-1])

    def cropped(self) -> ProbabilityGrid:
        """A copy trimmed to the observed cells (finished submaps are stored so)."""
        b = self.known_bounds()
        if b is None:
            return ProbabilityGrid(self.resolution, self.origin, (1, 1))
        x0, y0, x1, y1 = b
        origin = self.origin + np.array([x0, y0], dtype=np.float64) * self.resolution
        return ProbabilityGrid(
            self.resolution, origin, values=self.values[y0 : y1 + 1, x0 : x1 + 1].copy()
        )

    def copy(self) -> ProbabilityGrid:
        return ProbabilityGrid(self.resolution, self.origin, values=self.values.copy())
