"""OccupancyOctree (issue 16): OctoMap's update rules, ray clearing, max range, prune/expand,
coarse queries, and the same cells as octomap-python on OctoMap's own scan."""

from __future__ import annotations

import bz2
import math
from pathlib import Path

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from pydantic import ValidationError

from surveyor.mapping3d.octree import FREE, OCCUPIED, UNKNOWN, OccupancyOctree
from surveyor.mapping3d.octree_options import OctreeOptions, logodds
from surveyor.mapping3d.octree_table import pack_array
from surveyor.mapping3d.octree_tree_ops import expand_leaves
from tests.conftest import need

RES = 0.1
K0 = 32768  # key of the cell [0, res)


def tree(**kw: float) -> OccupancyOctree:
    return OccupancyOctree(OctreeOptions(resolution=RES, **kw))


def test_options_are_octomaps_defaults_and_checked() -> None:
    o = OctreeOptions()
    assert (o.resolution, o.prob_hit, o.prob_miss) == (0.1, 0.7, 0.4)
    assert (o.clamping_min, o.clamping_max, o.occupancy_threshold, o.max_range) == (
        0.1192,
        0.971,
        0.5,
        -1.0,
    )
    assert all(f.description for f in OctreeOptions.model_fields.values())
    with pytest.raises(ValidationError):
        OctreeOptions(clamping_min=0.6)
    with pytest.raises(ValidationError):
        OctreeOptions(max_range=-3.0)


def test_log_odds_add_up_and_clamp_like_octomap() -> None:
    t = tree()
    cell = np.array([[K0 + 5, K0, K0]])
    t.update_cells(cell, True)
    _, lo = t.occupancy_at(t.key_centres(cell))
    assert lo[0] == np.float32(logodds(0.7))
    for _ in range(20):
        t.update_cells(cell, True)
    state, lo = t.occupancy_at(t.key_centres(cell))
    assert state[0] == OCCUPIED and lo[0] == np.float32(logodds(0.971))
    for _ in range(40):
        t.update_cells(cell, False)
    state, lo = t.occupancy_at(t.key_centres(cell))
    assert state[0] == FREE and lo[0] == np.float32(logodds(0.1192))
    t.update_cells(cell, 0.25)  # a given log-odds is added as it is
    assert t.occupancy_at(t.key_centres(cell))[1][0] == np.float32(
        np.float32(logodds(0.1192)) + np.float32(0.25)
    )


def test_a_ray_frees_the_cells_it_crosses_and_occupies_its_end() -> None:
    t = tree()
    s = t.insert_scan(np.array([[1.05, 0.05, 0.05]]), np.array([0.05, 0.05, 0.05]))
    assert (s.occupied_cells, s.free_cells) == (1, 10)
    xs = (np.arange(-2, 14) + 0.5) * RES
    state, lo = t.occupancy_at(
        np.column_stack([xs, np.full_like(xs, 0.05), np.full_like(xs, 0.05)])
    )
    assert list(state) == [UNKNOWN] * 2 + [FREE] * 10 + [OCCUPIED] + [UNKNOWN] * 3
    assert np.all(lo[2:12] == np.float32(logodds(0.4)))


def test_a_scan_updates_a_cell_once_and_occupied_wins() -> None:
    t = tree()
    origin = np.array([0.05, 0.05, 0.05])
    # 50 rays through the same cells; one ends in a cell another one crosses
    pts = np.array([[2.05, 0.05, 0.05]] * 50 + [[1.05, 0.05, 0.05]])
    t.insert_scan(pts, origin)
    state, lo = t.occupancy_at(
        np.array([[1.05, 0.05, 0.05], [0.55, 0.05, 0.05], [2.05, 0.05, 0.05]])
    )
    assert list(state) == [OCCUPIED, FREE, OCCUPIED]
    assert lo[0] == lo[2] == np.float32(logodds(0.7)) and lo[1] == np.float32(logodds(0.4))


def test_points_beyond_max_range_clear_up_to_it_and_mark_nothing() -> None:
    t = tree()
    s = t.insert_scan(
        np.array([[5.05, 0.05, 0.05], [0.85, 0.05, 0.05]]),
        np.array([0.05, 0.05, 0.05]),
        max_range=1.0,
    )
    assert s.clipped == 1
    xs = (np.arange(0, 20) + 0.5) * RES
    state, _ = t.occupancy_at(np.column_stack([xs, np.full_like(xs, 0.05), np.full_like(xs, 0.05)]))
    assert state[8] == OCCUPIED  # the point within range
    assert (state[:8] == FREE).all() and state[
        9
    ] == FREE  # the clipped ray ends at 1.05 m (excluded)
    assert (state[10:] == UNKNOWN).all()
    assert (
        tree(max_range=1.0).insert_scan(np.array([[5.05, 0.05, 0.05]]), np.zeros(3)).occupied_cells
        == 0
    )


def test_non_finite_points_are_skipped_and_counted() -> None:
    t = tree()
    pts = np.array([[1.0, 0.0, 0.0], [np.nan, 0.0, 0.0], [np.inf, 1.0, 1.0], [0.0, 1.0, 0.0]])
    s = t.insert_scan(pts, np.zeros(3))
    assert s.nonfinite == 2 and s.occupied_cells == 2 and t.last_insertion == s


def _random_tree(data: st.DataObject) -> OccupancyOctree:
    t = tree()
    n = data.draw(st.integers(1, 300))
    corner = data.draw(st.integers(0, 3))
    keys = (
        np.array(data.draw(st.lists(st.tuples(*[st.integers(0, 7)] * 3), min_size=n, max_size=n)))
        + K0
        + 8 * corner
    )
    hits = np.array(data.draw(st.lists(st.booleans(), min_size=n, max_size=n)))
    for _ in range(3):  # repeated updates saturate cells, so whole octants become equal
        t.update_cells(keys[hits], True)
        t.update_cells(keys[~hits], False)
    return t


def _cells(t: OccupancyOctree) -> dict[int, float]:
    keys, depth, lo = t.leaves()
    codes, vals = expand_leaves(pack_array(keys, depth), lo)
    return dict(zip(codes.tolist(), vals.tolist(), strict=True))


@settings(max_examples=40, deadline=None)
@given(st.data())
def test_prune_and_expand_keep_every_cell(data: st.DataObject) -> None:
    t = _random_tree(data)
    before, n = _cells(t), t.num_leaves
    removed = t.prune()
    assert t.num_leaves == n - removed and _cells(t) == before
    assert t.prune() == 0  # pruning is idempotent
    keys, depth, lo = t.leaves()
    parents = pack_array(keys & np.uint16(0xFFFE), depth)  # the same for eight finest siblings
    fine = depth == 16
    if fine.any():  # no eight equal finest siblings are left
        _, inv, cnt = np.unique(parents[fine], return_inverse=True, return_counts=True)
        full = cnt[inv] == 8
        for p in np.unique(inv[full]):
            assert len(set(lo[fine][inv == p].tolist())) > 1
    added = t.expand()
    assert t.num_leaves == n - removed + added and _cells(t) == before
    assert t.leaf_depth_counts()[:16].sum() == 0


@settings(max_examples=25, deadline=None)
@given(st.data())
def test_updates_inside_pruned_leaves_expand_them(data: st.DataObject) -> None:
    t = _random_tree(data)
    u = OccupancyOctree.from_leaves(*t.leaves(), OctreeOptions(resolution=RES))
    t.prune()
    keys = (
        np.array(data.draw(st.lists(st.tuples(*[st.integers(0, 40)] * 3), min_size=1, max_size=30)))
        + K0
    )
    t.update_cells(keys, False)
    u.update_cells(keys, False)
    assert _cells(t) == _cells(u)


def test_coarse_queries_hold_the_max_of_the_children() -> None:
    t = tree()
    t.update_cells(np.array([[K0, K0, K0]]), True)
    t.update_cells(np.array([[K0 + 1, K0, K0], [K0 + 3, K0 + 3, K0 + 3]]), False)
    p = t.key_centres(np.array([[K0 + 1, K0, K0]]))
    assert t.occupancy_at(p)[0][0] == FREE
    state, lo = t.occupancy_at(p, depth=15)
    assert state[0] == OCCUPIED and lo[0] == np.float32(logodds(0.7))
    assert (
        t.occupancy_at(t.key_centres(np.array([[K0 + 3, K0 + 3, K0 + 3]])), depth=15)[0][0] == FREE
    )
    centres, sizes = t.occupied_centers(depth=14)
    assert sizes.tolist() == [4 * RES] and np.allclose(centres, [[0.2, 0.2, 0.2]])
    assert t.occupied_centers()[1].tolist() == [RES] and len(t.free_centers()[0]) == 2
    lo_corner, hi_corner = t.bounds()  # type: ignore[misc]
    assert np.allclose(lo_corner, 0.0) and np.allclose(hi_corner, 0.4)
    assert tree().bounds() is None and t.memory_bytes > 0


def _octomap_cells(om: object) -> tuple[np.ndarray, np.ndarray]:
    """octomap-python's leaves as finest-cell codes and log-odds (its keys are centred)."""
    rows = []
    for it in om.begin_leafs():  # type: ignore[attr-defined]
        k = it.getKey()  # (unpacking a key reads past its end)
        rows.append((k[0], k[1], k[2], it.getDepth(), it.getValue()))
    rows = np.array(rows)
    keys, depth = rows[:, :3].astype(np.int64), rows[:, 3].astype(np.int64)
    half = np.where(depth < 16, 1 << np.maximum(15 - depth, 0), 0)
    return expand_leaves(
        pack_array((keys - half[:, None]).astype(np.uint16), depth.astype(np.uint8)),
        rows[:, 4].astype(np.float32),
    )


def read_scan_dat(path: Path) -> np.ndarray:
    """OctoMap's ``scan.dat``: one ``x y z`` per line (sensor frame, sensor at the origin); a
    ``NODE x y z roll pitch yaw`` line (log2graph's format) would start a new scan."""
    with bz2.open(path, "rt") as f:
        rows = [line.split() for line in f if line.strip() and not line.startswith("NODE")]
    return np.array(rows, dtype=np.float64)


def test_scan_dat_gives_octomaps_cells(data_dir: Path) -> None:
    octomap = pytest.importorskip("octomap")
    pts = read_scan_dat(need(data_dir / "3d/octomap/scan.dat.bz2"))
    ours = tree()
    ours.insert_scan(pts, np.zeros(3))
    om = octomap.OcTree(RES)
    om.insertPointCloud(pts, np.zeros(3))
    oc, ov = _octomap_cells(om)
    keys, depth, lo = ours.leaves()
    mc = pack_array(keys, depth)
    occ_om, occ_us = set(oc[ov >= 0].tolist()), set(mc[lo >= 0].tolist())
    free_om, free_us = set(oc[ov < 0].tolist()), set(mc[lo < 0].tolist())
    occ_agree = len(occ_om & occ_us) / len(occ_om | occ_us)
    free_agree = len(free_om & free_us) / len(free_om | free_us)
    assert occ_agree >= 0.99 and free_agree >= 0.99, (occ_agree, free_agree)
    assert math.isclose(float(np.sort(lo).sum()), float(np.sort(ov).sum()), rel_tol=1e-5)


def test_a_full_block_of_equal_cells_prunes_to_one_leaf_and_queries_through_it() -> None:
    t = tree()
    g = np.arange(4) + K0
    block = np.stack(np.meshgrid(g, g, g, indexing="ij"), axis=-1).reshape(-1, 3)
    t.update_cells(block, True)
    t.update_cells(np.array([[K0 + 4, K0, K0]]), False)
    assert t.prune() == 63 and t.num_leaves == 2
    keys, depth, _ = t.leaves()
    assert sorted(depth.tolist()) == [14, 16]
    state, lo = t.occupancy_at(t.key_centres(block))
    assert (state == OCCUPIED).all() and (lo == np.float32(logodds(0.7))).all()
    t.update_cells(np.array([[K0 + 1, K0 + 2, K0 + 3]]), False)  # expands the path: 7 + 7 siblings
    assert t.num_leaves == 2 + 7 + 7
    assert t.occupancy_at(t.key_centres(np.array([[K0 + 1, K0 + 2, K0 + 3]])))[1][0] == np.float32(
        np.float32(logodds(0.7)) + np.float32(logodds(0.4))
    )


def _room_scan(origin: np.ndarray, n: int, seed: int) -> np.ndarray:
    """``n`` points on the inside of a 12 x 8 x 3 m box seen from ``origin``."""
    rng = np.random.default_rng(seed)
    d = rng.normal(size=(n, 3))
    d /= np.linalg.norm(d, axis=1, keepdims=True)
    lo, hi = np.array([-6.0, -4.0, 0.0]), np.array([6.0, 4.0, 3.0])
    with np.errstate(divide="ignore"):
        t = np.where(d > 0, (hi - origin) / d, (lo - origin) / d)
    return origin + d * t.min(axis=1)[:, None]


@pytest.mark.parametrize(("max_range", "discretize"), [(-1.0, False), (3.0, False), (-1.0, True)])
def test_several_scans_give_octomaps_cells_and_values(max_range: float, discretize: bool) -> None:
    """Three overlapping scans (OctoMap prunes between them, so later updates land in its
    collapsed nodes; ours prunes after the second), with a max range or discretised."""
    octomap = pytest.importorskip("octomap")
    ours, om = tree(), octomap.OcTree(RES)
    for i, o in enumerate(([0.31, 0.12, 1.1], [1.53, -0.71, 0.9], [-2.02, 1.48, 1.7])):
        origin = np.array(o)
        pts = _room_scan(origin, 4000, i)
        ours.insert_scan(pts, origin, max_range=max_range, discretize=discretize)
        om.insertPointCloud(pts, origin, maxrange=max_range, discretize=discretize)
        if i == 1:
            assert ours.prune() > 0
    oc, ov = _octomap_cells(om)
    keys, depth, lo = ours.leaves()
    mc, mv = expand_leaves(pack_array(keys, depth), lo)
    order_o, order_m = np.argsort(oc), np.argsort(mc)
    assert np.array_equal(oc[order_o], mc[order_m])
    assert np.array_equal(ov[order_o], mv[order_m])


def test_a_scan_into_a_loaded_pruned_map_matches_octomap(data_dir: Path) -> None:
    """geb079.bt has free space pruned up to depth 13: a scan's updates expand those leaves
    along their paths, as OctoMap's updateNode does."""
    octomap = pytest.importorskip("octomap")
    from surveyor.io.octomap_bt import read_bt

    path = need(data_dir / "3d/octomap/geb079.bt")
    leaves = read_bt(path)
    ours = OccupancyOctree.from_leaves(
        leaves.keys, leaves.depth, leaves.log_odds, OctreeOptions(resolution=0.08)
    )
    om = octomap.OcTree(0.08)
    assert om.readBinary(str(path).encode())
    origin = np.array([2.0, 0.5, 1.0])
    pts = _room_scan(origin, 3000, 7)
    ours.insert_scan(pts, origin)
    om.insertPointCloud(pts, origin)
    assert ours.leaf_depth_counts()[13] > 0  # coarse leaves away from the scan stay coarse
    oc, ov = _octomap_cells(om)
    keys, depth, lo = ours.leaves()
    mc, mv = expand_leaves(pack_array(keys, depth), lo)
    order_o, order_m = np.argsort(oc), np.argsort(mc)
    assert np.array_equal(oc[order_o], mc[order_m])
    assert np.array_equal(ov[order_o], mv[order_m])
