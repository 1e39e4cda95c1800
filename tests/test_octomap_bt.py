"""OctoMap's .bt files (issue 16): geb079.bt round-trips byte for byte, our files load in
octomap-python with the same leaves, and bad files raise InputError saying what is wrong."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from surveyor.core.errors import InputError
from surveyor.io.octomap_bt import OctreeLeaves, encode_bt, parse_bt, read_bt, write_bt
from surveyor.mapping3d.octree import OccupancyOctree
from surveyor.mapping3d.octree_options import OctreeOptions
from tests.conftest import need

K0 = 32768


def _leaf_set(leaves: OctreeLeaves) -> set[tuple[int, int, int, int, bool]]:
    return {
        (int(k[0]), int(k[1]), int(k[2]), int(d), bool(v >= 0))
        for k, d, v in zip(leaves.keys, leaves.depth, leaves.log_odds, strict=True)
    }


def _rows(leaves: OctreeLeaves) -> np.ndarray:
    """Leaves as sorted rows (x, y, z, depth, occupied)."""
    a = np.column_stack([leaves.keys.astype(np.int64), leaves.depth, leaves.log_odds >= 0])
    return a[np.lexsort(a.T[::-1])]


def _octomap_leaf_set(om: object) -> set[tuple[int, int, int, int, bool]]:
    out = set()
    for it in om.begin_leafs():  # type: ignore[attr-defined]
        k, d = (
            it.getKey(),
            it.getDepth(),
        )  # centred keys; a key is not unpacked (reads past its end)
        half = 1 << (15 - d) if d < 16 else 0
        out.add((k[0] - half, k[1] - half, k[2] - half, d, it.getValue() >= 0))
    return out


def test_geb079_round_trips_with_the_same_leaves_and_bytes(data_dir: Path) -> None:
    path = need(data_dir / "3d/octomap/geb079.bt")
    leaves = read_bt(path)
    assert leaves.resolution == 0.08 and leaves.keys.shape == (428144, 3)
    assert leaves.depth.min() == 13  # pruned free space stays pruned
    data = encode_bt(leaves)
    assert data == path.read_bytes()
    again = parse_bt(data)
    assert np.array_equal(_rows(again), _rows(leaves))
    tree = OccupancyOctree.from_leaves(
        leaves.keys, leaves.depth, leaves.log_odds, OctreeOptions(resolution=0.08)
    )
    assert tree.num_leaves == 428144 and tree.leaf_depth_counts()[13] == 232


def test_our_bt_loads_in_octomap_with_the_same_leaves(tmp_path: Path) -> None:
    octomap = pytest.importorskip("octomap")
    rng = np.random.default_rng(3)
    d = rng.normal(size=(3000, 3))
    pts = d / np.linalg.norm(d, axis=1, keepdims=True) * rng.uniform(0.5, 3.0, (3000, 1))
    tree = OccupancyOctree(OctreeOptions(resolution=0.1))
    tree.insert_scan(pts, np.zeros(3))
    keys, depth, lo = tree.leaves()
    write_bt(tmp_path / "ours.bt", OctreeLeaves(0.1, keys, depth, lo))
    om = octomap.OcTree(0.1)
    assert om.readBinary(str(tmp_path / "ours.bt").encode())
    ours = read_bt(tmp_path / "ours.bt")
    assert om.getNumLeafNodes() == len(ours.depth)
    assert _octomap_leaf_set(om) == _leaf_set(ours)
    occupied = {(k[0], k[1], k[2]) for k in keys[lo >= 0].tolist()}
    assert {
        (k[0], k[1], k[2])
        for k, d_, o in zip(ours.keys.tolist(), ours.depth, ours.log_odds >= 0, strict=True)
        if o and d_ == 16
    } <= occupied
    # octomap writes the same tree it read back to the same bytes
    om.writeBinary(str(tmp_path / "octomap.bt").encode())
    assert (tmp_path / "octomap.bt").read_bytes() == (tmp_path / "ours.bt").read_bytes()


@settings(max_examples=40, deadline=None)
@given(st.data())
def test_leaves_survive_encoding(data: st.DataObject) -> None:
    cells = data.draw(
        st.lists(st.tuples(*[st.integers(0, 15)] * 3), min_size=1, max_size=200, unique=True)
    )
    keys = np.array(cells, dtype=np.int64) + K0
    occ = np.array(data.draw(st.lists(st.booleans(), min_size=len(cells), max_size=len(cells))))
    coarse = data.draw(st.booleans())  # add a depth-12 leaf beside the cells
    if coarse:
        keys = np.vstack([keys, [[K0 + 16, K0, K0]]])
        occ = np.append(occ, False)
    depth = np.full(len(keys), 16, dtype=np.uint8)
    depth[-1] = 12 if coarse else 16
    leaves = OctreeLeaves(
        0.05, keys.astype(np.uint16), depth, np.where(occ, 3.5, -2.0).astype(np.float32)
    )
    back = parse_bt(encode_bt(leaves, prune=False), clamping_min=0.1192, clamping_max=0.971)
    assert _leaf_set(back) == _leaf_set(leaves) and back.resolution == 0.05
    pruned = parse_bt(encode_bt(leaves))
    assert len(pruned.depth) <= len(leaves.depth)


def test_an_empty_tree_is_a_header_only() -> None:
    empty = OctreeLeaves(
        0.1, np.zeros((0, 3), np.uint16), np.zeros(0, np.uint8), np.zeros(0, np.float32)
    )
    data = encode_bt(empty)
    assert data.endswith(b"size 0\nres 0.1\ndata\n") and parse_bt(data).keys.shape == (0, 3)


def _good() -> bytes:
    leaves = OctreeLeaves(
        0.1,
        np.array([[K0, K0, K0]], np.uint16),
        np.array([16], np.uint8),
        np.array([1.0], np.float32),
    )
    return encode_bt(leaves)


@pytest.mark.parametrize(
    ("data", "what"),
    [
        (b"# Octomap OcTree text file\n", "not an OctoMap binary file"),
        (_good().replace(b"id OcTree", b"id ColorOcTree"), "'ColorOcTree' is not 'OcTree'"),
        (_good().replace(b"\ndata\n", b"\n"), "no 'data' line"),
        (_good().replace(b"res 0.1\n", b""), "no 'res' line"),
        (_good().replace(b"size 17", b"size x"), "not numbers"),
        (_good().replace(b"size 17", b"size 18"), "says 18 nodes, the data holds 17"),
        (_good()[:-3], "ends early"),
        (_good().replace(b"res 0.1", b"res -1"), "out of range"),
    ],
)
def test_bad_files_raise_input_error_saying_what(data: bytes, what: str, tmp_path: Path) -> None:
    path = tmp_path / "bad.bt"
    path.write_bytes(data)
    with pytest.raises(InputError, match=what) as e:
        read_bt(path)
    assert e.value.path == str(path)
    with pytest.raises(InputError, match="cannot read"):
        read_bt(tmp_path / "missing.bt")
