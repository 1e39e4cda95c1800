"""The octree's leaf store: one flat open-addressing hash table (numba), no node objects.

A leaf is a cube at depth ``d`` (0 = the root, 16 = a finest cell) named by the key of its
lowest finest cell: the three 16-bit keys with their low ``16 - d`` bits zero. Its code packs
``d << 48 | x << 32 | y << 16 | z`` into one uint64. Leaves never overlap; a finest cell is
covered by at most one leaf, at depth 16 or coarser (pruned space, or a loaded ``.bt``).

The table is three parallel arrays (power-of-two length, linear probing):

- ``codes`` uint64: a leaf's code, ``EMPTY`` or ``TOMB`` (a removed leaf; probing goes on);
- ``vals`` float32: the leaf's log-odds;
- ``stamps`` uint8: the scan that last updated the leaf (so a scan updates a cell once).

``meta`` (int64[3]) holds the live leaf count, the used slots (live + tombstones) and the
count of leaves coarser than depth 16; ``depth_count`` (int64[17]) counts leaves per depth,
so a lookup only probes the coarser depths that hold leaves.
"""

from __future__ import annotations

import numpy as np
from numba import njit

from surveyor.core.arrays import I64

EMPTY = np.uint64(0xFFFFFFFFFFFFFFFF)
TOMB = np.uint64(0xFFFFFFFFFFFFFFFE)
TREE_DEPTH = 16
KEY_OFFSET = 32768  # key of the cell whose lowest corner is 0 m
LIVE, USED, COARSE = 0, 1, 2
MIN_CAPACITY = 1024
_MIX1 = np.uint64(0xBF58476D1CE4E5B9)
_MIX2 = np.uint64(0x94D049BB133111EB)
_LOW16 = np.uint64(0xFFFF)
BLOCK_BITS = 1


@njit(cache=True, inline="always")
def pack(x: int, y: int, z: int, depth: int) -> np.uint64:
    return (
        (np.uint64(depth) << np.uint64(48))
        | (np.uint64(x) << np.uint64(32))
        | (np.uint64(y) << np.uint64(16))
        | np.uint64(z)
    )


@njit(cache=True, inline="always")
def unpack(code: np.uint64) -> tuple[int, int, int, int]:
    z = np.int64(code & _LOW16)
    y = np.int64((code >> np.uint64(16)) & _LOW16)
    x = np.int64((code >> np.uint64(32)) & _LOW16)
    d = np.int64(code >> np.uint64(48))
    return x, y, z, d


@njit(cache=True, inline="always")
def _slot(code: np.uint64, mask: int) -> int:
    """Home slot: a hash of the cell's block of BLOCK_BITS bits per axis, then the cell's
    place in the block, so cells of a block share cache lines."""
    m = np.uint64((1 << BLOCK_BITS) - 1)
    b = np.uint64(BLOCK_BITS)
    local = (
        (code & m)
        | (((code >> np.uint64(16)) & m) << b)
        | (((code >> np.uint64(32)) & m) << (b + b))
    )
    h = code & ~(m | (m << np.uint64(16)) | (m << np.uint64(32)))  # splitmix64's finaliser
    h = (h ^ (h >> np.uint64(30))) * _MIX1
    h = (h ^ (h >> np.uint64(27))) * _MIX2
    h ^= h >> np.uint64(31)
    return np.int64(((h << (b * np.uint64(3))) | local) & np.uint64(mask))


@njit(cache=True, inline="always")
def find(codes: np.ndarray, code: np.uint64) -> int:
    """Slot of ``code``, or -1."""
    mask = codes.size - 1
    i = _slot(code, mask)
    while True:
        c = codes[i]
        if c == code:
            return i
        if c == EMPTY:
            return -1
        i = (i + 1) & mask


@njit(cache=True, inline="always")
def insert_new(
    codes: np.ndarray, meta: np.ndarray, depth_count: np.ndarray, code: np.uint64
) -> int:
    """Put ``code`` (known absent) into the table; returns its slot. The caller sets its
    value and stamp and keeps the load below one half (``needs_room``)."""
    mask = codes.size - 1
    i = _slot(code, mask)
    while True:
        c = codes[i]
        if c == EMPTY:
            meta[USED] += 1
            break
        if c == TOMB:
            break
        i = (i + 1) & mask
    codes[i] = code
    meta[LIVE] += 1
    d = np.int64(code >> np.uint64(48))
    depth_count[d] += 1
    if d < TREE_DEPTH:
        meta[COARSE] += 1
    return i


@njit(cache=True)
def remove_slot(codes: np.ndarray, meta: np.ndarray, depth_count: np.ndarray, slot: int) -> None:
    d = np.int64(codes[slot] >> np.uint64(48))
    codes[slot] = TOMB
    meta[LIVE] -= 1
    depth_count[d] -= 1
    if d < TREE_DEPTH:
        meta[COARSE] -= 1


@njit(cache=True, inline="always")
def needs_room(codes: np.ndarray, meta: np.ndarray, extra: int) -> bool:
    return (meta[USED] + extra) * 2 > codes.size


@njit(cache=True)
def rehash(
    codes: np.ndarray, vals: np.ndarray, stamps: np.ndarray, meta: np.ndarray, extra: int
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """A new table holding the live leaves, at most half full with ``extra`` more."""
    cap = MIN_CAPACITY
    while (meta[LIVE] + extra) * 2 > cap:
        cap *= 2
    new_codes = np.full(cap, EMPTY, dtype=np.uint64)
    new_vals = np.zeros(cap, dtype=np.float32)
    new_stamps = np.zeros(cap, dtype=np.uint8)
    mask = cap - 1
    for j in range(codes.size):
        c = codes[j]
        if c >= TOMB:
            continue
        i = _slot(c, mask)
        while new_codes[i] != EMPTY:
            i = (i + 1) & mask
        new_codes[i] = c
        new_vals[i] = vals[j]
        new_stamps[i] = stamps[j]
    meta[USED] = meta[LIVE]
    return new_codes, new_vals, new_stamps


@njit(cache=True)
def find_cover(
    codes: np.ndarray, meta: np.ndarray, depth_count: np.ndarray, x: int, y: int, z: int
) -> int:
    """Slot of the leaf covering finest cell (x, y, z) at depth 16 or coarser, or -1."""
    s = find(codes, pack(x, y, z, TREE_DEPTH))
    if s >= 0 or meta[COARSE] == 0:
        return s
    for d in range(TREE_DEPTH - 1, -1, -1):
        if depth_count[d] == 0:
            continue
        shift = TREE_DEPTH - d
        s = find(
            codes, pack((x >> shift) << shift, (y >> shift) << shift, (z >> shift) << shift, d)
        )
        if s >= 0:
            return s
    return -1


@njit(cache=True)
def live_slots(codes: np.ndarray) -> np.ndarray:
    n = 0
    for j in range(codes.size):
        if codes[j] < TOMB:
            n += 1
    out = np.empty(n, dtype=np.int64)
    n = 0
    for j in range(codes.size):
        if codes[j] < TOMB:
            out[n] = j
            n += 1
    return out


def empty_table(
    capacity: int = MIN_CAPACITY,
) -> tuple[np.ndarray, np.ndarray, np.ndarray, I64, I64]:
    """(codes, vals, stamps, meta, depth_count) of an empty table."""
    cap = MIN_CAPACITY
    while cap < capacity:
        cap *= 2
    return (
        np.full(cap, EMPTY, dtype=np.uint64),
        np.zeros(cap, dtype=np.float32),
        np.zeros(cap, dtype=np.uint8),
        np.zeros(3, dtype=np.int64),
        np.zeros(TREE_DEPTH + 1, dtype=np.int64),
    )


def pack_array(keys: np.ndarray, depth: np.ndarray) -> np.ndarray:
    """Codes (uint64) of leaves ``keys`` (M,3) uint16 at ``depth`` (M,)."""
    k = keys.astype(np.uint64)
    return (depth.astype(np.uint64) << 48) | (k[:, 0] << 32) | (k[:, 1] << 16) | k[:, 2]


def unpack_array(codes: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """(keys (M,3) uint16, depth (M,) uint8) of ``codes``."""
    keys = np.empty((codes.size, 3), dtype=np.uint16)
    keys[:, 0] = (codes >> 32) & 0xFFFF
    keys[:, 1] = (codes >> 16) & 0xFFFF
    keys[:, 2] = codes & 0xFFFF
    return keys, (codes >> 48).astype(np.uint8)


def mask_keys(keys: np.ndarray, depth: np.ndarray) -> np.ndarray:
    """``keys`` (M,3) with the bits below each leaf's depth cleared (its lowest cell)."""
    shift = (TREE_DEPTH - depth.astype(np.int64))[:, None]
    return ((keys.astype(np.int64) >> shift) << shift).astype(np.uint16)
