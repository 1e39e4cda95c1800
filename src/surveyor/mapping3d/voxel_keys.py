"""Voxel keys and an open-addressing hash table of them, as numba kernels.

A voxel ``(i, j, k)`` (integer cell coordinates, ``floor(p / size)``) is packed into one int64
key, 21 bits per axis: cells within ±2^20 of the origin (±524 km at 0.5 m voxels) are distinct.
The table is two arrays of a power-of-two length: ``keys`` (``EMPTY`` where unused) and
``values`` (an int64 payload per key, e.g. a slot index), probed linearly.
"""

from __future__ import annotations

import numpy as np
from numba import njit

EMPTY = np.int64(-1)
_OFFSET = 1 << 20
_MASK21 = (1 << 21) - 1


@njit(cache=True)
def pack_cell(i: int, j: int, k: int) -> int:
    """One int64 key of the cell ``(i, j, k)``."""
    return (
        (np.int64((i + _OFFSET) & _MASK21) << 42)
        | (np.int64((j + _OFFSET) & _MASK21) << 21)
        | np.int64((k + _OFFSET) & _MASK21)
    )


@njit(cache=True)
def _hash(key: int, mask: int) -> int:
    h = np.uint64(key) * np.uint64(0x9E3779B97F4A7C15)
    return np.int64((h ^ (h >> np.uint64(29))) & np.uint64(mask))


@njit(cache=True)
def table_position(keys: np.ndarray, key: int) -> int:
    """Index in ``keys`` holding ``key``, or the free index where it would go."""
    mask = keys.shape[0] - 1
    pos = _hash(key, mask)
    while keys[pos] != key and keys[pos] != EMPTY:
        pos = (pos + 1) & mask
    return pos


@njit(cache=True)
def table_get(keys: np.ndarray, values: np.ndarray, key: int) -> int:
    """The value stored for ``key``, or -1 when it is absent."""
    pos = table_position(keys, key)
    if keys[pos] == EMPTY:
        return -1
    return values[pos]


def table_capacity(count: int) -> int:
    """A power of two at least twice ``count`` (the table stays at most half full)."""
    return 1 << max(4, int(2 * max(count, 1) - 1).bit_length())


@njit(cache=True)
def cell_of(p: np.ndarray, inv_size: float) -> tuple[int, int, int]:
    """Integer cell coordinates of the point ``p`` in a grid of cell size ``1 / inv_size``."""
    return (
        int(np.floor(p[0] * inv_size)),
        int(np.floor(p[1] * inv_size)),
        int(np.floor(p[2] * inv_size)),
    )
