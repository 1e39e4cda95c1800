"""Numba kernels of the occupancy octree's leaf updates: OctoMap's ``updateNode`` on a finest
cell (log-odds added and clamped, a coarse leaf on the way expanded), in bulk, and filling a
table with given leaves. Scan insertion is in ``octree_scan``.

An update of a finest cell inside a coarser leaf first expands that leaf along the path
(7 siblings per level keep the coarse value), as OctoMap's ``updateNodeRecurs`` does.
"""

from __future__ import annotations

import numpy as np
from numba import njit

from surveyor.mapping3d.octree_table import (
    COARSE,
    TREE_DEPTH,
    find,
    find_cover,
    insert_new,
    needs_room,
    pack,
    rehash,
    remove_slot,
    unpack,
)

ROOM = 1 + 7 * TREE_DEPTH  # slots one cell update may add (a full path expansion)


@njit(cache=True)
def _expand_path(
    codes: np.ndarray,
    vals: np.ndarray,
    stamps: np.ndarray,
    meta: np.ndarray,
    depth_count: np.ndarray,
    s: int,
    x: int,
    y: int,
    z: int,
) -> int:
    """Replace coarse leaf ``s`` covering cell (x, y, z) by its children down the path to the
    cell; every new leaf keeps the coarse value. Returns the cell's slot."""
    _, _, _, d = unpack(codes[s])
    v = vals[s]
    remove_slot(codes, meta, depth_count, s)
    cell = -1
    for level in range(d + 1, TREE_DEPTH + 1):
        shift = TREE_DEPTH - level
        px = (x >> (shift + 1)) << (shift + 1)
        py = (y >> (shift + 1)) << (shift + 1)
        pz = (z >> (shift + 1)) << (shift + 1)
        own = ((x >> shift) & 1) | (((y >> shift) & 1) << 1) | (((z >> shift) & 1) << 2)
        for i in range(8):
            if i == own and level < TREE_DEPTH:
                continue  # the path goes on below this child
            bx, by, bz = i & 1, (i >> 1) & 1, (i >> 2) & 1
            j = insert_new(
                codes,
                meta,
                depth_count,
                pack(px + (bx << shift), py + (by << shift), pz + (bz << shift), level),
            )
            vals[j] = v
            stamps[j] = 0
            if i == own:
                cell = j
    return cell


@njit(cache=True, inline="always")
def update_cell(
    codes: np.ndarray,
    vals: np.ndarray,
    stamps: np.ndarray,
    meta: np.ndarray,
    depth_count: np.ndarray,
    x: int,
    y: int,
    z: int,
    delta: float,
    stamp: int,
    cmin: float,
    cmax: float,
) -> int:
    """OctoMap's ``updateNode(key, log_odds)`` on finest cell (x, y, z): add ``delta`` and clamp
    to [cmin, cmax] (no change when already clamped in that direction). With ``stamp`` > 0 a
    cell already stamped so is left alone (returns 0); otherwise returns 1. The caller leaves
    room for a path expansion (``needs_room``)."""
    s = find(codes, pack(x, y, z, TREE_DEPTH))
    if s < 0:
        if meta[COARSE] > 0:
            s = find_cover(codes, meta, depth_count, x, y, z)
            if s >= 0:
                s = _expand_path(codes, vals, stamps, meta, depth_count, s, x, y, z)
        if s < 0:
            s = insert_new(codes, meta, depth_count, pack(x, y, z, TREE_DEPTH))
            vals[s] = np.float32(0.0)
    elif stamp > 0 and stamps[s] == stamp:
        return 0
    stamps[s] = stamp
    v = vals[s]
    if (delta >= 0 and v >= cmax) or (delta <= 0 and v <= cmin):
        return 1
    v = np.float32(v + np.float32(delta))
    if v < cmin:
        v = np.float32(cmin)
    elif v > cmax:
        v = np.float32(cmax)
    vals[s] = v
    return 1


@njit(cache=True)
def update_keys_kernel(
    codes: np.ndarray,
    vals: np.ndarray,
    stamps: np.ndarray,
    meta: np.ndarray,
    depth_count: np.ndarray,
    keys: np.ndarray,
    deltas: np.ndarray,
    cmin: float,
    cmax: float,
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """``update_cell`` for each row of ``keys`` (N,3) in order, ``deltas`` (N,) float32."""
    for i in range(keys.shape[0]):
        if needs_room(codes, meta, ROOM):
            codes, vals, stamps = rehash(codes, vals, stamps, meta, meta[0] + ROOM)
        update_cell(
            codes,
            vals,
            stamps,
            meta,
            depth_count,
            keys[i, 0],
            keys[i, 1],
            keys[i, 2],
            deltas[i],
            0,
            cmin,
            cmax,
        )
    return codes, vals, stamps


@njit(cache=True)
def fill_kernel(
    codes: np.ndarray,
    vals: np.ndarray,
    stamps: np.ndarray,
    meta: np.ndarray,
    depth_count: np.ndarray,
    new_codes: np.ndarray,
    new_vals: np.ndarray,
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Put leaves (codes absent from the table) with their log-odds into the table."""
    for i in range(new_codes.size):
        if needs_room(codes, meta, 1):
            codes, vals, stamps = rehash(
                codes, vals, stamps, meta, meta[0] + new_codes.size - i + ROOM
            )
        s = insert_new(codes, meta, depth_count, new_codes[i])
        vals[s] = new_vals[i]
        stamps[s] = 0
    return codes, vals, stamps
