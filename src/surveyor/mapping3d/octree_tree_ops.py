"""Whole-tree operations on leaf arrays (codes uint64, log-odds float32): OctoMap's prune and
expand, the inner nodes' values at a depth (the max of their children, as OctoMap keeps them),
and lookups of finest cells through the leaf table."""

from __future__ import annotations

import numpy as np
from numba import njit

from surveyor.mapping3d.octree_table import TREE_DEPTH, find, pack

_XYZ = np.uint64(0xFFFFFFFFFFFF)


def ancestor_codes(codes: np.ndarray, depth: int) -> np.ndarray:
    """Codes of the depth-``depth`` nodes holding the leaves ``codes`` (each deeper than it)."""
    shift = np.uint64(TREE_DEPTH - depth)
    axis_mask = np.uint64(((0xFFFF >> int(shift)) << int(shift)) & 0xFFFF)
    mask = (axis_mask << np.uint64(32)) | (axis_mask << np.uint64(16)) | axis_mask
    return (codes & _XYZ & mask) | (np.uint64(depth) << np.uint64(48))


def _groups(keys: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(order sorting ``keys``, start of each run of equal keys in that order, run lengths)."""
    order = np.argsort(keys, kind="stable")
    k = keys[order]
    starts = np.flatnonzero(np.concatenate(([True], k[1:] != k[:-1])))
    counts = np.diff(np.concatenate((starts, [k.size])))
    return order, starts, counts


def prune_leaves(codes: np.ndarray, vals: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """OctoMap's ``prune``: eight sibling leaves of equal log-odds become their parent leaf,
    bottom-up, so collapsed parents may collapse again. The root is never a leaf (OctoMap
    prunes depths 15..1); unlike OctoMap's loop, a level with nothing to prune does not stop
    the coarser levels from being tried."""
    depth = (codes >> np.uint64(48)).astype(np.int64)
    kept_c, kept_v = [codes[depth == 0]], [vals[depth == 0]]
    level_c, level_v = codes[depth == TREE_DEPTH], vals[depth == TREE_DEPTH]
    for d in range(TREE_DEPTH, 0, -1):
        if d < TREE_DEPTH:
            here = depth == d
            level_c = np.concatenate((level_c, codes[here]))
            level_v = np.concatenate((level_v, vals[here]))
        if level_c.size == 0:
            continue
        parents = ancestor_codes(level_c, d - 1)
        order, starts, counts = _groups(parents)
        v = level_v[order]
        same = np.minimum.reduceat(v, starts) == np.maximum.reduceat(v, starts)
        ok = (counts == 8) & same & (d > 1)
        members_ok = np.repeat(ok, counts)
        kept_c.append(level_c[order][~members_ok])
        kept_v.append(v[~members_ok])
        level_c = parents[order][starts[ok]]
        level_v = v[starts[ok]]
    return np.concatenate(kept_c), np.concatenate(kept_v)


def expand_leaves(
    codes: np.ndarray, vals: np.ndarray, min_depth: int = TREE_DEPTH
) -> tuple[np.ndarray, np.ndarray]:
    """Leaves coarser than ``min_depth`` split into their depth-``min_depth`` descendants,
    each with its parent's log-odds (OctoMap's ``expand`` when ``min_depth`` is 16)."""
    depth = (codes >> np.uint64(48)).astype(np.int64)
    out_c, out_v = [codes[depth >= min_depth]], [vals[depth >= min_depth]]
    for d in range(min_depth):
        here = depth == d
        if not here.any():
            continue
        n = 1 << (min_depth - d)  # descendants per axis
        step = 1 << (TREE_DEPTH - min_depth)
        o = np.arange(n, dtype=np.uint64) * np.uint64(step)
        ox, oy, oz = (a.ravel() for a in np.meshgrid(o, o, o, indexing="ij"))
        offsets = (ox << np.uint64(32)) | (oy << np.uint64(16)) | oz
        base = (codes[here] & _XYZ) | (np.uint64(min_depth) << np.uint64(48))
        out_c.append((base[:, None] + offsets[None, :]).ravel())
        out_v.append(np.repeat(vals[here], offsets.size))
    return np.concatenate(out_c), np.concatenate(out_v)


def inner_max(codes: np.ndarray, vals: np.ndarray, depth: int) -> tuple[np.ndarray, np.ndarray]:
    """The depth-``depth`` inner nodes (sorted codes) and their log-odds: the max over the
    leaves below each (OctoMap's inner nodes hold their children's max)."""
    deeper = (codes >> np.uint64(48)) > np.uint64(depth)
    parents = ancestor_codes(codes[deeper], depth)
    if parents.size == 0:
        return parents, vals[:0]
    order, starts, _ = _groups(parents)
    return parents[order][starts], np.maximum.reduceat(vals[deeper][order], starts)


@njit(cache=True)
def lookup_kernel(
    codes: np.ndarray,
    vals: np.ndarray,
    depth_count: np.ndarray,
    keys: np.ndarray,
    ok: np.ndarray,
    depth: int,
    inner_codes: np.ndarray,
    inner_vals: np.ndarray,
) -> np.ndarray:
    """Log-odds of the depth-``depth`` node holding each finest cell ``keys`` (N,3) (NaN when
    unknown or not ``ok``): the covering leaf at ``depth`` or coarser, else the inner node's
    value from ``inner_codes`` (sorted) / ``inner_vals``."""
    out = np.full(keys.shape[0], np.nan, dtype=np.float32)
    for i in range(keys.shape[0]):
        if not ok[i]:
            continue
        for d in range(depth, -1, -1):
            if depth_count[d] == 0:
                continue
            shift = TREE_DEPTH - d
            x, y, z = (
                (keys[i, 0] >> shift) << shift,
                (keys[i, 1] >> shift) << shift,
                (keys[i, 2] >> shift) << shift,
            )
            s = find(codes, pack(x, y, z, d))
            if s >= 0:
                out[i] = vals[s]
                break
        if np.isnan(out[i]) and inner_codes.size > 0:
            shift = TREE_DEPTH - depth
            c = pack(
                (keys[i, 0] >> shift) << shift,
                (keys[i, 1] >> shift) << shift,
                (keys[i, 2] >> shift) << shift,
                depth,
            )
            j = np.searchsorted(inner_codes, c)
            if j < inner_codes.size and inner_codes[j] == c:
                out[i] = inner_vals[j]
    return out
