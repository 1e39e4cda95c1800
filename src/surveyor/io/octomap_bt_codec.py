"""Numba codec of the data part of OctoMap's binary tree format (``.bt``).

The data is the tree in pre-order: each inner node is two bytes giving its eight children two
bits each (children 0-3 in the first byte, 4-7 in the second, child ``i`` at bits ``2i`` and
``2i + 1``): ``10`` free leaf, ``01`` occupied leaf, ``11`` inner node (its bytes follow,
before the next sibling's), ``00`` no child. Child ``i`` of a node at depth ``d`` holds the
keys whose bit ``15 - d`` is ``i & 1`` (x), ``i >> 1 & 1`` (y), ``i >> 2 & 1`` (z). The root
(depth 0) is always an inner node.

Leaves are named by the keys of their lowest finest cell (low ``16 - depth`` bits zero).
"""

from __future__ import annotations

import numpy as np
from numba import njit

TREE_DEPTH = 16
# decode errors
OK, TRUNCATED, TOO_DEEP = 0, 1, 2


@njit(cache=True)
def decode(data: np.ndarray, pos: int) -> tuple[np.ndarray, np.ndarray, np.ndarray, int, int, int]:
    """Leaves of the tree whose bytes start at ``data[pos]``: (keys (M,3) int64, depth (M,)
    int64, occupied (M,) bool, node count, end position, error code)."""
    cap = 1024
    keys = np.empty((cap, 3), dtype=np.int64)
    depth = np.empty(cap, dtype=np.int64)
    occ = np.empty(cap, dtype=np.bool_)
    stack = np.empty((8 * TREE_DEPTH + 1, 4), dtype=np.int64)
    stack[0, 0], stack[0, 1], stack[0, 2], stack[0, 3] = 0, 0, 0, 0
    top, m, nodes = 1, 0, 1
    inner = np.empty((8, 4), dtype=np.int64)
    while top > 0:
        top -= 1
        x, y, z, d = stack[top, 0], stack[top, 1], stack[top, 2], stack[top, 3]
        if pos + 2 > data.size:
            return keys[:m], depth[:m], occ[:m], nodes, pos, TRUNCATED
        b0, b1 = np.int64(data[pos]), np.int64(data[pos + 1])
        pos += 2
        half = 1 << (TREE_DEPTH - 1 - d)
        n_inner = 0
        for i in range(8):
            bits = ((b0 if i < 4 else b1) >> (2 * (i & 3))) & 3
            if bits == 0:
                continue
            nodes += 1
            cx, cy, cz = x + (i & 1) * half, y + ((i >> 1) & 1) * half, z + ((i >> 2) & 1) * half
            if bits == 3:
                if d + 1 >= TREE_DEPTH:
                    return keys[:m], depth[:m], occ[:m], nodes, pos, TOO_DEEP
                inner[n_inner, 0], inner[n_inner, 1], inner[n_inner, 2], inner[n_inner, 3] = (
                    cx,
                    cy,
                    cz,
                    d + 1,
                )
                n_inner += 1
                continue
            if m == cap:
                cap *= 2
                keys2 = np.empty((cap, 3), dtype=np.int64)
                keys2[:m] = keys[:m]
                keys = keys2
                depth2 = np.empty(cap, dtype=np.int64)
                depth2[:m] = depth[:m]
                depth = depth2
                occ2 = np.empty(cap, dtype=np.bool_)
                occ2[:m] = occ[:m]
                occ = occ2
            keys[m, 0], keys[m, 1], keys[m, 2] = cx, cy, cz
            depth[m] = d + 1
            occ[m] = bits == 2  # bit 2i+1 set: occupied
            m += 1
        for j in range(n_inner - 1, -1, -1):  # child 0 is read first
            stack[top] = inner[j]
            top += 1
    return keys[:m], depth[:m], occ[:m], nodes, pos, OK


@njit(cache=True)
def _spread16(v: int) -> int:
    """The 16 bits of ``v`` at bits 0, 3, 6, ... 45."""
    v &= 0xFFFF
    v = (v | (v << 16)) & 0x1F0000FF0000FF
    v = (v | (v << 8)) & 0x100F00F00F00F00F
    v = (v | (v << 4)) & 0x10C30C30C30C30C3
    return (v | (v << 2)) & 0x1249249249249249


@njit(cache=True)
def morton(keys: np.ndarray) -> np.ndarray:
    """Morton codes (uint64) of keys (M,3): per level the bits z y x, so sorting by them puts
    a node's children in child-index order (the file's pre-order)."""
    out = np.empty(keys.shape[0], dtype=np.uint64)
    for i in range(keys.shape[0]):
        c = _spread16(keys[i, 0]) | (_spread16(keys[i, 1]) << 1) | (_spread16(keys[i, 2]) << 2)
        out[i] = np.uint64(c)
    return out


@njit(cache=True)
def encode(
    keys: np.ndarray, depth: np.ndarray, occ: np.ndarray, prune: bool
) -> tuple[np.ndarray, int, int]:
    """Bytes of the tree with these leaves (sorted by ``morton``, not overlapping): (data,
    node count, index of a leaf found overlapping another or -1). With ``prune``, a node
    whose leaves cover it all with one state is written as one leaf (OctoMap writes after
    ``toMaxLikelihood`` and ``prune``)."""
    m = keys.shape[0]
    vol = np.zeros(m + 1, dtype=np.int64)  # prefix sums of leaf volumes (finest cells)
    n_occ = np.zeros(m + 1, dtype=np.int64)
    for i in range(m):
        vol[i + 1] = vol[i] + (np.int64(1) << (3 * (TREE_DEPTH - depth[i])))
        n_occ[i + 1] = n_occ[i] + occ[i]
    out = np.empty(max(64, 4 * m), dtype=np.uint8)
    n_out, nodes = 0, 1
    stack = np.empty((8 * TREE_DEPTH + 1, 6), dtype=np.int64)  # x, y, z, depth, lo, hi
    stack[0, 0], stack[0, 1], stack[0, 2], stack[0, 3], stack[0, 4], stack[0, 5] = 0, 0, 0, 0, 0, m
    top = 1
    inner = np.empty((8, 6), dtype=np.int64)
    if m == 0:
        return out[:0], 0, -1
    while top > 0:
        top -= 1
        x, y, z, d, lo, hi = (
            stack[top, 0],
            stack[top, 1],
            stack[top, 2],
            stack[top, 3],
            stack[top, 4],
            stack[top, 5],
        )
        shift = TREE_DEPTH - 1 - d
        half = 1 << shift
        child_vol = np.int64(1) << (3 * shift)
        b = np.zeros(2, dtype=np.int64)
        n_inner = 0
        a = lo
        for i in range(8):
            e = a
            while (
                e < hi
                and (
                    ((keys[e, 0] >> shift) & 1)
                    | (((keys[e, 1] >> shift) & 1) << 1)
                    | (((keys[e, 2] >> shift) & 1) << 2)
                )
                == i
            ):
                e += 1
            if e == a:
                continue
            nodes += 1
            full = vol[e] - vol[a] == child_vol
            k_occ = n_occ[e] - n_occ[a]
            if e - a == 1 and depth[a] == d + 1:
                bits = 2 if occ[a] else 1
            elif depth[a] <= d + 1:
                return out[:n_out], nodes, a  # a leaf this coarse must be alone in its node
            elif prune and full and (k_occ == 0 or k_occ == e - a):
                bits = 2 if k_occ > 0 else 1
            else:
                bits = 3
                cx, cy, cz = (
                    x + (i & 1) * half,
                    y + ((i >> 1) & 1) * half,
                    z + ((i >> 2) & 1) * half,
                )
                inner[n_inner, 0], inner[n_inner, 1], inner[n_inner, 2] = cx, cy, cz
                inner[n_inner, 3], inner[n_inner, 4], inner[n_inner, 5] = d + 1, a, e
                n_inner += 1
            b[i >> 2] |= bits << (2 * (i & 3))
            a = e
        if n_out + 2 > out.size:
            out2 = np.empty(2 * out.size, dtype=np.uint8)
            out2[:n_out] = out[:n_out]
            out = out2
        out[n_out], out[n_out + 1] = b[0], b[1]
        n_out += 2
        for j in range(n_inner - 1, -1, -1):
            stack[top] = inner[j]
            top += 1
    return out[:n_out], nodes, -1
