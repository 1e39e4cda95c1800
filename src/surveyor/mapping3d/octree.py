"""OccupancyOctree: an OctoMap-compatible 3D occupancy map (issue 16).

Semantics are OctoMap's ``OcTree``: finest cells of ``resolution`` m named by 16-bit keys per
axis (``key = floor(coord / resolution) + 32768``, tree depth 16), log-odds per cell clamped to
[logodds(clamping_min), logodds(clamping_max)], occupied when at or above
logodds(occupancy_threshold). A node coarser than a leaf holds the max of its children.

Storage is not a pointer tree but the leaves only, in one flat hash table
(``octree_table``): finest cells and coarser leaves (pruned space, or a loaded ``.bt``), so a
pruned file loads without expanding. Inner nodes exist implicitly; their values are derived
when a coarser query asks for them and cached until the next change.

Keys of a node in every array here are those of its lowest finest cell (the low
``16 - depth`` bits zero), not OctoMap's centred keys.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from surveyor.core.arrays import F32, F64
from surveyor.mapping3d import octree_kernels as K
from surveyor.mapping3d import octree_scan as S
from surveyor.mapping3d.octree_options import OctreeOptions, logodds
from surveyor.mapping3d.octree_table import (
    KEY_OFFSET,
    LIVE,
    TREE_DEPTH,
    empty_table,
    live_slots,
    mask_keys,
    pack_array,
    rehash,
    unpack_array,
)
from surveyor.mapping3d.octree_tree_ops import expand_leaves, inner_max, lookup_kernel, prune_leaves

U16 = NDArray[np.uint16]
UNKNOWN, FREE, OCCUPIED = -1, 0, 1
SCAN_BOX_CELLS = 1 << 28  # cells a scan marks with a bit (32 MB); beyond them, stamps


@dataclass(frozen=True)
class ScanInsertion:
    """What one ``insert_scan`` did (counts)."""

    points: int  # rows given
    nonfinite: int  # NaN/inf points skipped
    out_of_bounds: int  # endpoints outside the tree's 65536 cells per axis (skipped)
    clipped: int  # points beyond max_range: a free ray to max_range, no occupied cell
    occupied_cells: int  # cells updated as hits
    free_cells: int  # cells updated as misses


class OccupancyOctree:
    """OctoMap's ``OcTree`` on flat arrays; see the module docstring."""

    def __init__(self, options: OctreeOptions | None = None) -> None:
        self.options = options or OctreeOptions()
        o = self.options
        self.resolution = float(o.resolution)
        self.hit_log = float(np.float32(logodds(o.prob_hit)))
        self.miss_log = float(np.float32(logodds(o.prob_miss)))
        self.clamp_min_log = float(np.float32(logodds(o.clamping_min)))
        self.clamp_max_log = float(np.float32(logodds(o.clamping_max)))
        self.threshold_log = float(np.float32(logodds(o.occupancy_threshold)))
        self._codes, self._vals, self._stamps, self._meta, self._depth_count = empty_table()
        self._scans = 0
        self._inner: dict[int, tuple[np.ndarray, np.ndarray]] = {}
        self.last_insertion: ScanInsertion | None = None

    # --- building ---------------------------------------------------------------------------

    def insert_scan(
        self,
        points: F64 | F32,
        origin: F64 | F32,
        max_range: float | None = None,
        discretize: bool = False,
        ray_ends: F64 | F32 | None = None,
    ) -> ScanInsertion:
        """OctoMap's ``insertPointCloud(points, origin, max_range)``: ``points`` (N,3) in the
        map frame, ``origin`` (3,) the sensor there. ``max_range`` None takes the options'
        (-1 = none). ``discretize`` casts one ray per endpoint cell, to its centre (OctoMap's
        ``discretize`` flag; faster for dense clouds). ``ray_ends`` (N,3), nearer the origin
        than their points, end the free-space rays there instead (the cells between stay as
        they were). Returns the counts (also kept as ``last_insertion``)."""
        pts = np.ascontiguousarray(np.asarray(points, dtype=np.float32).reshape(-1, 3))
        org = np.ascontiguousarray(np.asarray(origin, dtype=np.float32).reshape(3))
        n = pts.shape[0]
        ends = pts if ray_ends is None else np.asarray(ray_ends, dtype=np.float32).reshape(-1, 3)
        if len(ends) != n:
            raise ValueError(f"{len(ends)} ray ends for {n} points")
        if discretize:
            pts = self._cell_centres_of(pts)
            ends = pts if ray_ends is None else ends
        rng = float(self.options.max_range if max_range is None else max_range)
        self._scans += 1
        stamp = (self._scans - 1) % 255 + 1
        if stamp == 1:
            self._stamps[:] = 0
        order = S.ray_order(pts, org)
        pts = pts[order]
        ends = np.ascontiguousarray(ends[order])
        self._codes, self._vals, self._stamps, stats = S.insert_scan_kernel(
            *self._table(),
            pts,
            ends,
            org,
            rng,
            self.resolution,
            self.hit_log,
            self.miss_log,
            self.clamp_min_log,
            self.clamp_max_log,
            stamp,
            SCAN_BOX_CELLS,
        )
        self._changed()
        nonfinite = (
            int(np.count_nonzero(~np.isfinite(points).all(axis=1)))
            if discretize
            else int(stats[S.NONFINITE])
        )
        self.last_insertion = ScanInsertion(
            n,
            nonfinite,
            int(stats[S.OUT_OF_BOUNDS]),
            int(stats[S.CLIPPED]),
            int(stats[S.OCCUPIED]),
            int(stats[S.FREE]),
        )
        return self.last_insertion

    def _cell_centres_of(self, pts: F32) -> F32:
        """One point per occupied endpoint cell, at its centre (OctoMap's discretised
        update); non-finite and out-of-bounds points are dropped."""
        keys, ok = self.keys_of(pts)
        uniq = np.unique(keys[ok], axis=0)
        return self.key_centres(uniq).astype(np.float32)

    def update_cells(self, keys: U16, hit: bool | float | F32) -> None:
        """OctoMap's ``updateNode`` on finest cells ``keys`` (N,3), in order (a repeated key
        is updated again): ``hit`` True/False adds the hit/miss log-odds, a number or (N,)
        array adds that log-odds; values are clamped."""
        k = np.ascontiguousarray(np.asarray(keys, dtype=np.int64).reshape(-1, 3))
        if isinstance(hit, bool | np.bool_):
            deltas = np.full(k.shape[0], self.hit_log if hit else self.miss_log, dtype=np.float32)
        else:
            deltas = np.broadcast_to(np.asarray(hit, dtype=np.float32), (k.shape[0],)).copy()
        self._codes, self._vals, self._stamps = K.update_keys_kernel(
            *self._table(), k, deltas, self.clamp_min_log, self.clamp_max_log
        )
        self._changed()

    @classmethod
    def from_leaves(
        cls,
        keys: U16,
        depth: NDArray[np.uint8],
        log_odds: F32,
        options: OctreeOptions | None = None,
    ) -> OccupancyOctree:
        """A tree holding these leaves (they must not overlap; keys are masked to their
        depth). ``options.resolution`` must be the leaves' (e.g. a ``.bt`` file's)."""
        tree = cls(options)
        tree._set_leaves(
            pack_array(mask_keys(np.asarray(keys), np.asarray(depth)), np.asarray(depth)),
            np.asarray(log_odds, dtype=np.float32),
        )
        return tree

    def prune(self) -> int:
        """OctoMap's ``prune``: collapse every eight equal sibling leaves into their parent,
        recursively. Cell values are unchanged. Returns how many leaves went."""
        codes, vals = self._leaf_codes()
        new_codes, new_vals = prune_leaves(codes, vals)
        self._set_leaves(new_codes, new_vals)
        return int(codes.size - new_codes.size)

    def expand(self, min_depth: int = TREE_DEPTH) -> int:
        """OctoMap's ``expand``: every leaf coarser than ``min_depth`` splits into its
        depth-``min_depth`` descendants (a depth-10 leaf is 262144 finest cells: mind the
        memory). Cell values are unchanged. Returns how many leaves were added."""
        codes, vals = self._leaf_codes()
        new_codes, new_vals = expand_leaves(codes, vals, min_depth)
        self._set_leaves(new_codes, new_vals)
        return int(new_codes.size - codes.size)

    def clear(self) -> None:
        self._codes, self._vals, self._stamps, self._meta, self._depth_count = empty_table()
        self._changed()

    # --- queries ----------------------------------------------------------------------------

    def keys_of(self, points: F64 | F32) -> tuple[NDArray[np.int64], NDArray[np.bool_]]:
        """Finest-cell keys (N,3) of ``points`` (as float32, like OctoMap) and whether each
        is inside the tree (finite and within 65536 cells per axis)."""
        p = np.asarray(points, dtype=np.float32).reshape(-1, 3).astype(np.float64)
        with np.errstate(invalid="ignore"):
            scaled = np.floor(p * (1.0 / self.resolution))
            ok = (
                np.isfinite(scaled).all(axis=1)
                & (scaled >= -KEY_OFFSET).all(axis=1)
                & (scaled < KEY_OFFSET).all(axis=1)
            )
        keys = np.where(ok[:, None], scaled, 0.0).astype(np.int64) + KEY_OFFSET
        return keys, ok

    def key_centres(
        self, keys: NDArray[np.integer], depth: int | NDArray[np.integer] = TREE_DEPTH
    ) -> F64:
        """Centres (N,3) in m of the nodes with lowest-cell ``keys`` (N,3) at ``depth``."""
        size = np.left_shift(1, TREE_DEPTH - np.asarray(depth, dtype=np.int64)).astype(np.float64)
        size = size[..., None] if size.ndim else size
        return (np.asarray(keys, dtype=np.float64) - KEY_OFFSET + 0.5 * size) * self.resolution

    def occupancy_at(
        self, points: F64 | F32, depth: int = TREE_DEPTH
    ) -> tuple[NDArray[np.int8], F32]:
        """State (-1 unknown / 0 free / 1 occupied) and log-odds (NaN when unknown) of the
        depth-``depth`` node holding each point (N,3); an inner node's value is the max of
        its children, as OctoMap's ``search(point, depth)`` returns."""
        keys, ok = self.keys_of(points)
        inner_c, inner_v = self._inner_nodes(depth)
        lo = lookup_kernel(
            self._codes, self._vals, self._depth_count, keys, ok, int(depth), inner_c, inner_v
        )
        state = np.full(lo.shape, UNKNOWN, dtype=np.int8)
        known = ~np.isnan(lo)
        state[known] = np.where(lo[known] >= self.threshold_log, OCCUPIED, FREE)
        return state, lo

    def nodes(self, depth: int | None = None) -> tuple[U16, NDArray[np.uint8], F32]:
        """Nodes seen with the tree cut at ``depth`` (None = 16): leaves at ``depth`` or
        coarser, and the inner nodes at ``depth`` (their children's max) as (keys, depth,
        log-odds), like OctoMap's leaf iterator with a max depth."""
        codes, vals = self._leaf_codes()
        if depth is None or depth >= TREE_DEPTH:
            keys, d = unpack_array(codes)
            return keys, d, vals
        shallow = (codes >> np.uint64(48)) <= np.uint64(depth)
        inner_c, inner_v = self._inner_nodes(depth)
        keys, d = unpack_array(np.concatenate((codes[shallow], inner_c)))
        return keys, d, np.concatenate((vals[shallow], inner_v))

    def occupied_centers(self, depth: int | None = None) -> tuple[F64, F64]:
        """Centres (M,3) and edge lengths (M,) in m of the occupied nodes (see ``nodes``)."""
        return self._centres(depth, occupied=True)

    def free_centers(self, depth: int | None = None) -> tuple[F64, F64]:
        """Centres (M,3) and edge lengths (M,) in m of the free nodes (see ``nodes``)."""
        return self._centres(depth, occupied=False)

    def leaves(self) -> tuple[U16, NDArray[np.uint8], F32]:
        """Every leaf as (keys (M,3) uint16 of its lowest cell, depth (M,) uint8, log-odds
        (M,) float32), sorted by depth then key: what the ``.bt`` writer takes."""
        return self.nodes(None)

    @property
    def num_leaves(self) -> int:
        return int(self._meta[LIVE])

    @property
    def memory_bytes(self) -> int:
        """Bytes the leaf table holds (codes, log-odds and stamps, empty slots included)."""
        return int(self._codes.nbytes + self._vals.nbytes + self._stamps.nbytes)

    def leaf_depth_counts(self) -> NDArray[np.int64]:
        """How many leaves sit at each depth 0..16."""
        return self._depth_count.copy()

    def bounds(self) -> tuple[F64, F64] | None:
        """(min corner, max corner) in m of all leaves, None when the tree is empty."""
        if self.num_leaves == 0:
            return None
        keys, d, _ = self.leaves()
        size = (np.int64(1) << (TREE_DEPTH - d.astype(np.int64)))[:, None]
        k = keys.astype(np.int64) - KEY_OFFSET
        return k.min(axis=0) * self.resolution, (k + size).max(axis=0) * self.resolution

    # --- internals --------------------------------------------------------------------------

    def _table(self) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        return self._codes, self._vals, self._stamps, self._meta, self._depth_count

    def _changed(self) -> None:
        self._inner.clear()

    def _leaf_codes(self) -> tuple[np.ndarray, np.ndarray]:
        slots = live_slots(self._codes)
        codes = self._codes[slots]
        order = np.argsort(codes)
        return codes[order], self._vals[slots][order]

    def _set_leaves(self, codes: np.ndarray, vals: F32) -> None:
        self.clear()
        self._codes, self._vals, self._stamps = rehash(*self._table()[:4], int(codes.size))
        self._codes, self._vals, self._stamps = K.fill_kernel(
            *self._table(), codes.astype(np.uint64), vals.astype(np.float32)
        )
        self._changed()

    def _inner_nodes(self, depth: int) -> tuple[np.ndarray, np.ndarray]:
        if not 0 <= depth <= TREE_DEPTH:
            raise ValueError(f"depth {depth} is outside 0..16")
        if depth == TREE_DEPTH:
            return np.zeros(0, dtype=np.uint64), np.zeros(0, dtype=np.float32)
        if depth not in self._inner:
            self._inner[depth] = inner_max(*self._leaf_codes(), depth)
        return self._inner[depth]

    def _centres(self, depth: int | None, occupied: bool) -> tuple[F64, F64]:
        keys, d, lo = self.nodes(depth)
        sel = (lo >= self.threshold_log) if occupied else (lo < self.threshold_log)
        d = d[sel].astype(np.int64)
        return self.key_centres(keys[sel], d), (np.int64(1) << (TREE_DEPTH - d)) * self.resolution
