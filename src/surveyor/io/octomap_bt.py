"""OctoMap's binary octree files (``.bt``, ``OcTree::readBinary`` / ``writeBinary``).

A ``.bt`` file is a text header then the tree's bytes (``octomap_bt_codec``)::

    # Octomap OcTree binary file
    # (comment lines)
    id OcTree
    size <nodes, inner ones included>
    res <finest cell edge, m>
    data
    <bytes>

The file keeps each leaf's state only (free or occupied, "maximum likelihood"); OctoMap reads
a free leaf as its lower clamping log-odds and an occupied one as its upper, as ``read_bt``
does. Leaves are plain arrays (``OctreeLeaves``), named by the keys of their lowest finest
cell, so this module needs no octree class.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from pathlib import Path

import numpy as np
from numpy.typing import NDArray

from surveyor.core.errors import InputError
from surveyor.io import octomap_bt_codec as codec

HEADER = "# Octomap OcTree binary file"
TREE_ID = "OcTree"
CLAMPING_MIN = 0.1192  # OctoMap's default clamping probabilities: what a read leaf holds
CLAMPING_MAX = 0.971


@dataclass(frozen=True)
class OctreeLeaves:
    """An octree as its leaves: ``keys`` (M,3) uint16 of each leaf's lowest finest cell,
    ``depth`` (M,) uint8 (16 = a finest cell of ``resolution`` m), ``log_odds`` (M,) float32."""

    resolution: float
    keys: NDArray[np.uint16]
    depth: NDArray[np.uint8]
    log_odds: NDArray[np.float32]


def _logodds(p: float) -> np.float32:
    return np.float32(math.log(p / (1.0 - p)))


def read_bt(
    path: str | Path, clamping_min: float = CLAMPING_MIN, clamping_max: float = CLAMPING_MAX
) -> OctreeLeaves:
    """The leaves of a ``.bt`` file; free leaves get logodds(clamping_min), occupied ones
    logodds(clamping_max). Raises InputError on a file that is not a valid OcTree."""
    try:
        data = Path(path).read_bytes()
    except OSError as e:
        raise InputError(str(path), f"cannot read: {e.strerror or e}") from e
    return parse_bt(data, str(path), clamping_min, clamping_max)


def _parse_header(data: bytes, source: str) -> tuple[int, float, int]:
    """(size, resolution, offset of the tree bytes) from a ``.bt`` header."""
    first, _, _ = data[:256].partition(b"\n")
    if not first.startswith(HEADER.encode()):
        raise InputError(source, f"not an OctoMap binary file (first line is not {HEADER!r})")
    pos = len(first) + 1
    fields: dict[str, str] = {}
    while pos < len(data):
        end = data.find(b"\n", pos)
        if end < 0:
            break
        line = data[pos:end].decode("ascii", errors="replace").strip()
        pos = end + 1
        if line.startswith("#") or not line:
            continue
        word, _, value = line.partition(" ")
        if word == "data":
            return _header_values(fields, source) + (pos,)
        fields[word] = value.strip()
    raise InputError(source, "header has no 'data' line")


def _header_values(fields: dict[str, str], source: str) -> tuple[int, float]:
    tree_id = fields.get("id", TREE_ID)
    if tree_id != TREE_ID:
        raise InputError(
            source, f"tree id {tree_id!r} is not {TREE_ID!r} (only occupancy OcTrees are read)"
        )
    for need in ("size", "res"):
        if need not in fields:
            raise InputError(source, f"header has no {need!r} line")
    try:
        size, res = int(fields["size"]), float(fields["res"])
    except ValueError as e:
        raise InputError(
            source, f"header size {fields['size']!r} / res {fields['res']!r} are not numbers"
        ) from e
    if size < 0 or not (math.isfinite(res) and res > 0.0):
        raise InputError(source, f"header size {size} / res {res} out of range")
    return size, res


def parse_bt(
    data: bytes,
    source: str = "<bytes>",
    clamping_min: float = CLAMPING_MIN,
    clamping_max: float = CLAMPING_MAX,
) -> OctreeLeaves:
    """``read_bt`` on the file's bytes; ``source`` names them in errors."""
    size, res, pos = _parse_header(data, source)
    if size == 0:
        return _leaves(
            res, np.zeros((0, 3)), np.zeros(0), np.zeros(0, dtype=bool), clamping_min, clamping_max
        )
    keys, depth, occ, nodes, _end, err = codec.decode(np.frombuffer(data, dtype=np.uint8), pos)
    if err == codec.TRUNCATED:
        raise InputError(
            source,
            f"tree data ends early (after {nodes} of {size} nodes)",
            record=f"byte {len(data)}",
        )
    if err == codec.TOO_DEEP:
        raise InputError(source, "tree data goes deeper than 16 levels")
    if nodes != size:
        raise InputError(source, f"header says {size} nodes, the data holds {nodes}")
    return _leaves(res, keys, depth, occ, clamping_min, clamping_max)


def _leaves(
    res: float, keys: np.ndarray, depth: np.ndarray, occ: np.ndarray, cmin: float, cmax: float
) -> OctreeLeaves:
    lo = np.where(occ, _logodds(cmax), _logodds(cmin)).astype(np.float32)
    return OctreeLeaves(res, keys.astype(np.uint16).reshape(-1, 3), depth.astype(np.uint8), lo)


def encode_bt(leaves: OctreeLeaves, occupancy_log_odds: float = 0.0, prune: bool = True) -> bytes:
    """The ``.bt`` bytes of ``leaves``: occupied where log-odds ≥ ``occupancy_log_odds``.
    With ``prune`` (what OctoMap's ``writeBinary`` does) nodes whose leaves share one state
    are written as one leaf. Leaves must not overlap (ValueError)."""
    keys = np.asarray(leaves.keys, dtype=np.int64).reshape(-1, 3)
    depth = np.asarray(leaves.depth, dtype=np.int64)
    occ = np.asarray(leaves.log_odds) >= occupancy_log_odds
    if (depth == 0).any():  # the root is always written as an inner node
        keys, depth, occ = _split_root(keys, depth, occ)
    order = np.argsort(codec.morton(keys), kind="stable")
    data, nodes, bad = codec.encode(keys[order], depth[order], occ[order], prune)
    if bad >= 0:
        k = keys[order][bad]
        raise ValueError(f"leaf at key {tuple(k)} depth {depth[order][bad]} overlaps another leaf")
    head = (
        f"{HEADER}\n# (feel free to add / change comments, but leave the first line as it is!)\n#\n"
    )
    head += f"id {TREE_ID}\nsize {nodes}\nres {leaves.resolution:g}\ndata\n"
    return head.encode() + data.tobytes()


def _split_root(
    keys: np.ndarray, depth: np.ndarray, occ: np.ndarray
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    root = depth == 0
    half = 1 << 15
    octants = (
        np.array([[i & 1, (i >> 1) & 1, (i >> 2) & 1] for i in range(8)], dtype=np.int64) * half
    )
    keys = np.concatenate((keys[~root], octants))
    depth = np.concatenate((depth[~root], np.ones(8, dtype=np.int64)))
    occ = np.concatenate((occ[~root], np.repeat(occ[root][:1], 8)))
    return keys, depth, occ


def write_bt(
    path: str | Path, leaves: OctreeLeaves, occupancy_log_odds: float = 0.0, prune: bool = True
) -> None:
    """Write ``leaves`` as a ``.bt`` file (see ``encode_bt``)."""
    Path(path).write_bytes(encode_bt(leaves, occupancy_log_odds, prune))
