"""Probability grid storage, odds tables, ray-cast insertion and active submaps."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from surveyor.core import se2
from surveyor.mapping.probability_grid import (
    MAX_PROBABILITY,
    MIN_PROBABILITY,
    UNKNOWN_VALUE,
    UPDATE_MARKER,
    VALUE_TO_PROBABILITY,
    ProbabilityGrid,
    compute_update_table,
    odds,
    probability_from_odds,
    probability_to_value,
)
from surveyor.mapping.range_insertion import (
    RangeDataInserter,
    RangeDataInserterOptions,
    _walk_ray,
    split_returns,
)
from surveyor.mapping.submaps import ActiveSubmaps, SubmapsOptions
from tests.room_scans import build_grid, room_segments, scan_points, survey_poses

RES = 0.05


# --- storage and tables ---------------------------------------------------------------------


def test_value_probability_round_trip_and_limits():
    p = np.linspace(MIN_PROBABILITY, MAX_PROBABILITY, 1001)
    v = probability_to_value(p)
    assert v.min() == 1 and v.max() == 32767
    assert np.abs(VALUE_TO_PROBABILITY[v] - p).max() < 1.5e-5
    assert probability_to_value(0.0) == 1 and probability_to_value(1.0) == 32767
    assert VALUE_TO_PROBABILITY[UNKNOWN_VALUE] == pytest.approx(MIN_PROBABILITY)


def test_update_table_applies_odds_and_clamps():
    hit = compute_update_table(odds(0.55))
    assert (hit >= UPDATE_MARKER).all()
    plain = (hit - UPDATE_MARKER).astype(np.int64)
    # First observation of an unknown cell takes the update's own probability.
    assert VALUE_TO_PROBABILITY[plain[UNKNOWN_VALUE]] == pytest.approx(0.55, abs=1e-4)
    v = probability_to_value(0.6)
    expected = probability_from_odds(odds(float(VALUE_TO_PROBABILITY[v])) * odds(0.55))
    assert VALUE_TO_PROBABILITY[plain[v]] == pytest.approx(expected, abs=1e-4)
    # Monotone and clamped at the top: repeated hits saturate at MAX_PROBABILITY.
    assert (np.diff(plain[1:]) >= 0).all()
    assert VALUE_TO_PROBABILITY[plain[32767]] == pytest.approx(MAX_PROBABILITY, abs=1e-6)
    miss = (compute_update_table(odds(0.49)) - UPDATE_MARKER).astype(np.int64)
    assert VALUE_TO_PROBABILITY[miss[1]] == pytest.approx(MIN_PROBABILITY, abs=1e-6)
    assert (miss[1:] <= np.arange(1, 32768)).all()


def test_grow_keeps_cells_at_their_world_position():
    g = ProbabilityGrid.centered(RES, np.array([1.0, 2.0]), 20)
    origin0 = g.origin.copy()
    pts = np.array([[1.01, 2.02], [0.56, 1.53]])
    idx = g.cell_index(pts)
    g.values[idx[:, 1], idx[:, 0]] = [1000, 2000]
    assert g.grow_to_include(np.array([-3.0, -1.0]), np.array([6.0, 2.4]))
    idx2 = g.cell_index(pts)
    assert list(g.values[idx2[:, 1], idx2[:, 0]]) == [1000, 2000]
    assert (g.values != 0).sum() == 2
    lo, hi = g.extent[:2], g.extent[2:]
    assert (lo <= [-3.0, -1.0]).all() and (hi > [6.0, 2.4]).all()
    # The origin stays on the original cell lattice.
    steps = (g.origin - origin0) / RES
    assert np.allclose(steps, np.round(steps), atol=1e-9)
    assert not g.grow_to_include(np.array([0.0, 0.0]), np.array([1.0, 1.0]))


def test_cropped_keeps_only_observed_cells():
    g = ProbabilityGrid.centered(RES, np.zeros(2), 50)
    g.values[10, 12] = 5
    g.values[30, 40] = 7
    c = g.cropped()
    assert c.shape == (21, 29)
    assert c.probability(g.cell_centers(np.array([[12, 10], [40, 30]]))) == pytest.approx(
        VALUE_TO_PROBABILITY[[5, 7]]
    )


# --- insertion ------------------------------------------------------------------------------


@pytest.fixture(scope="module")
def room_grid():
    segs = room_segments()
    g = ProbabilityGrid.centered(RES, np.array([4.0, 3.0]), 40)
    build_grid(g, RangeDataInserter(), segs, survey_poses(20))
    return g, segs


def test_insertion_marks_walls_occupied_interior_free_outside_unknown(room_grid):
    g, segs = room_grid
    # The returns of new scans from the surveyed area land on occupied cells.
    for p in survey_poses(5, seed=11):
        walls = se2.transform_points(p, scan_points(p, segs))
        assert np.median(g.probability(walls)) > 0.85
        assert (g.probability(walls) > 0.5).mean() > 0.97
    free = np.array([[3.5, 3.0], [1.0, 1.0], [7.0, 5.0], [4.0, 5.5], [2.2, 2.0]])
    # 20 misses at odds 0.49/0.51 each: p ≈ 0.31.
    assert (g.probability(free) < 0.35).all()
    p = g.probabilities()
    outside = g.cell_index(np.array([[-0.4, -0.4], [8.4, 6.4]]))
    assert np.isnan(p[outside[:, 1], outside[:, 0]]).all()
    # Inside the closed box nothing was ever seen.
    inside_box = g.cell_index(np.array([[5.8, 1.6]]))
    assert g.values[inside_box[0, 1], inside_box[0, 0]] == UNKNOWN_VALUE
    assert (g.values < UPDATE_MARKER).all()


def test_each_cell_updated_once_per_scan():
    segs = room_segments()
    pose = np.array([3.0, 3.0, 0.3])
    # 7200 beams: every cell near the sensor is crossed by many rays.
    pts = se2.transform_points(pose, scan_points(pose, segs, n=7200))
    ins = RangeDataInserter()
    g = ProbabilityGrid.centered(RES, pose[:2], 40)
    ins.insert(g, pts, pose[:2])
    first_miss = int(ins.miss_table[UNKNOWN_VALUE]) - UPDATE_MARKER
    first_hit = int(ins.hit_table[UNKNOWN_VALUE]) - UPDATE_MARKER
    known = g.values[g.values != UNKNOWN_VALUE]
    assert set(np.unique(known)) <= {first_miss, first_hit}
    # Hits win over misses from grazing rays in the same scan.
    end = g.cell_index(pts)
    assert (g.values[end[:, 1], end[:, 0]] == first_hit).all()
    near = g.cell_index(pose[None, :2] + [[0.3, 0.0]])
    assert g.values[near[0, 1], near[0, 0]] == first_miss


def test_repeated_scans_clamp_at_probability_limits():
    segs = room_segments()
    pose = np.array([3.0, 3.0, 0.0])
    pts = se2.transform_points(pose, scan_points(pose, segs))
    ins = RangeDataInserter()
    g = ProbabilityGrid.centered(RES, pose[:2], 40)
    for _ in range(300):
        ins.insert(g, pts, pose[:2])
    end = g.cell_index(pts)
    assert g.values[end[:, 1], end[:, 0]].max() == 32767
    probs = g.probabilities()
    assert np.nanmax(probs) == pytest.approx(MAX_PROBABILITY, abs=1e-6)
    assert np.nanmin(probs) == pytest.approx(MIN_PROBABILITY, abs=1e-6)


def test_misses_clear_without_hits_and_split_returns():
    origin = np.array([0.0, 0.0])
    pts = np.array([[1.0, 0.0], [0.0, 50.0], [0.05, 0.0], [np.nan, 1.0]])
    hits, misses = split_returns(pts, origin, 0.1, 30.0, 5.0)
    assert np.allclose(hits, [[1.0, 0.0]])
    assert np.allclose(misses, [[0.0, 5.0]])
    ins = RangeDataInserter()
    g = ProbabilityGrid.centered(RES, origin, 20)
    ins.insert(g, hits, origin, misses)
    first_miss = int(ins.miss_table[0]) - UPDATE_MARKER
    ray = g.cell_index(np.stack([np.zeros(50), np.linspace(0.01, 4.99, 50)], axis=1))
    assert (g.values[ray[:, 1], ray[:, 0]] == first_miss).all()
    beyond = g.cell_index(np.array([[0.0, 5.1]]))
    assert g.values[beyond[0, 1], beyond[0, 0]] == UNKNOWN_VALUE
    g2 = ProbabilityGrid.centered(RES, origin, 20)
    RangeDataInserter(RangeDataInserterOptions(insert_free_space=False)).insert(
        g2, hits, origin, misses
    )
    assert (g2.values != UNKNOWN_VALUE).sum() == 1


@settings(max_examples=200, deadline=None)
@given(
    st.floats(0.0, 20.0),
    st.floats(0.0, 20.0),
    st.floats(0.0, 20.0),
    st.floats(0.0, 20.0),
)
def test_ray_walk_visits_exactly_a_connected_path_covering_the_segment(u0, v0, u1, v1):
    n = 21
    values = np.zeros((n, n), dtype=np.uint16)
    table = np.full(32768, UPDATE_MARKER + 1, dtype=np.uint16)
    touched = np.empty(200, dtype=np.int64)
    u1 = min(u1, 20.999)
    v1 = min(v1, 20.999)
    u0 = min(u0, 20.999)
    v0 = min(v0, 20.999)
    k = _walk_ray(values, u0, v0, u1, v1, True, table, touched, 0)
    cells = {(int(c % n), int(c // n)) for c in touched[:k]}
    assert len(cells) == k  # no cell twice
    ex, ey = math.floor(u1), math.floor(v1)
    sx, sy = math.floor(u0), math.floor(v0)
    assert k == abs(ex - sx) + abs(ey - sy) + 1
    assert (sx, sy) in cells and (ex, ey) in cells
    # Every cell the segment passes through (dense samples, away from cell corners) is visited.
    t = np.linspace(0.0, 1.0, 4001)
    su = u0 + t * (u1 - u0)
    sv = v0 + t * (v1 - v0)
    fu = su - np.floor(su)
    fv = sv - np.floor(sv)
    clear = np.minimum(np.minimum(fu, 1 - fu), np.minimum(fv, 1 - fv)) > 1e-6
    sampled = set(
        zip(np.floor(su[clear]).astype(int), np.floor(sv[clear]).astype(int), strict=True)
    )
    assert sampled <= cells


# --- submaps --------------------------------------------------------------------------------


def test_active_submaps_follow_cartographer_schedule():
    segs = room_segments()
    active = ActiveSubmaps(SubmapsOptions(num_range_data=3))
    poses = survey_poses(14, seed=3)
    seen: list[list[tuple[int, int, bool]]] = []
    for p in poses:
        pts = se2.transform_points(p, scan_points(p, segs, n=90))
        inserted = active.insert(pts, p[:2])
        assert len(active.submaps) <= 2
        assert active.matching_submap is active.submaps[0]
        seen.append([(s.index, s.num_range_data, s.finished) for s in inserted])
    assert seen[0] == [(0, 1, False)]
    assert seen[2] == [(0, 3, False)]
    assert seen[3] == [(0, 4, False), (1, 1, False)]
    assert seen[5] == [(0, 6, True), (1, 3, False)]  # finished at 2 * num_range_data
    assert seen[6] == [(1, 4, False), (2, 1, False)]  # a new one replaces the finished one
    assert active.num_created == 5
    assert np.allclose(active.submaps[0].local_pose, [*poses[9][:2], 0.0])


def test_finished_submap_is_cropped_and_frozen():
    segs = room_segments()
    active = ActiveSubmaps(SubmapsOptions(num_range_data=2))
    first = None
    for p in survey_poses(4, seed=5):
        inserted = active.insert(se2.transform_points(p, scan_points(p, segs, n=90)), p[:2])
        first = first or inserted[0]
    assert first.finished
    assert (first.grid.values[0] != 0).any() and (first.grid.values[:, 0] != 0).any()
    assert (first.grid.values[-1] != 0).any() and (first.grid.values[:, -1] != 0).any()
    with pytest.raises(RuntimeError):
        first.insert(active.inserter, np.zeros((1, 2)), np.zeros(2))


def test_restart_finishes_the_active_submaps_and_starts_afresh():
    segs = room_segments()
    active = ActiveSubmaps(SubmapsOptions(num_range_data=3))
    poses = survey_poses(6, seed=4)
    for p in poses[:4]:
        old = active.insert(se2.transform_points(p, scan_points(p, segs, n=90)), p[:2])
    active.restart()
    assert all(s.finished for s in old) and active.matching_submap is None
    p = poses[4]
    new = active.insert(se2.transform_points(p, scan_points(p, segs, n=90)), p[:2])
    assert [(s.index, s.num_range_data) for s in new] == [(2, 1)]
