"""Footprints: radii, the cells under a footprint at a pose, and batch costs / collisions."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from surveyor.core.errors import ConfigError
from surveyor.navigation.costmap import FREE, INSCRIBED, LETHAL, NO_INFORMATION, Costmap
from surveyor.navigation.footprint import (
    circumscribed_radius,
    footprint_cells,
    footprint_cost,
    inscribed_radius,
    poses_collide,
    rectangle_footprint,
)

JACKAL = rectangle_footprint(0.508, 0.430)


def _placed(fp: np.ndarray, pose: np.ndarray) -> np.ndarray:
    c, s = math.cos(pose[2]), math.sin(pose[2])
    return fp @ np.array([[c, s], [-s, c]]) + pose[:2]


def _overlap_depth(poly: np.ndarray, cells: np.ndarray, origin: np.ndarray, res: float):
    """Per cell, how deep (m) its square and a convex polygon overlap along the least
    overlapping separating axis: > 0 overlap, 0 touch, < 0 apart (the separating-axis test)."""
    centres = origin + (cells + 0.5) * res
    edges = np.roll(poly, -1, axis=0) - poly
    axes = [np.array([1.0, 0.0]), np.array([0.0, 1.0])]
    axes += [np.array([-e[1], e[0]]) / np.hypot(*e) for e in edges]
    depth = np.full(len(cells), np.inf)
    for a in axes:
        p = poly @ a
        c = centres @ a
        half = 0.5 * res * (abs(a[0]) + abs(a[1]))
        depth = np.minimum(depth, np.minimum(p.max() - (c - half), (c + half) - p.min()))
    return depth


def test_rectangle_radii() -> None:
    assert inscribed_radius(JACKAL) == pytest.approx(0.215)
    assert circumscribed_radius(JACKAL) == pytest.approx(math.hypot(0.254, 0.215))
    shifted = rectangle_footprint(0.508, 0.430, centre_offset_x=0.1)
    assert shifted[:, 0].max() == pytest.approx(0.354)
    assert inscribed_radius(shifted) == pytest.approx(0.154)  # the rear edge came nearer
    assert circumscribed_radius(shifted) == pytest.approx(math.hypot(0.354, 0.215))
    with pytest.raises(ConfigError):
        rectangle_footprint(0.0, 0.4)
    with pytest.raises(ConfigError):
        inscribed_radius(np.zeros((2, 2)))


def test_grid_aligned_rectangle_covers_exactly_its_cells() -> None:
    cm = Costmap.empty(4.0, 4.0, 0.05, (0.0, 0.0))
    fp = rectangle_footprint(0.5, 0.4)
    cells = footprint_cells(cm, np.array([1.0, 1.0, 0.0]), fp)
    assert len(cells) == 10 * 8  # edges on cell borders: the cells beyond are not under it
    assert cells[:, 0].min() == 15 and cells[:, 0].max() == 24
    assert cells[:, 1].min() == 16 and cells[:, 1].max() == 23
    turned = footprint_cells(cm, np.array([1.0, 1.0, math.pi / 2]), fp)
    assert len(turned) == 80
    assert np.ptp(turned[:, 0]) == 7 and np.ptp(turned[:, 1]) == 9
    assert len(np.unique(turned, axis=0)) == 80


def test_cost_touching_a_lethal_cell_is_lethal_and_one_cell_away_is_not() -> None:
    cm = Costmap.empty(4.0, 4.0, 0.05, (0.0, 0.0))
    cm.costs[20, 30] = LETHAL  # x in [1.50, 1.55), y in [1.00, 1.05)
    front = 0.254
    touching = np.array([1.51 - front, 1.02, 0.0])  # front edge 1 cm into the lethal cell
    one_away = np.array([1.49 - front - 0.05, 1.02, 0.0])  # front edge inside cell 28
    costs = footprint_cost(cm, np.stack([touching, one_away]), JACKAL)
    assert costs.tolist() == [LETHAL, FREE]
    assert poses_collide(cm, np.stack([touching, one_away]), JACKAL).tolist() == [True, False]
    # the lethal cell is only under the robot's side when turned 90°: then it is clear
    assert footprint_cost(cm, np.array([[1.51 - front, 1.02, math.pi / 2]]), JACKAL)[0] == FREE


def test_unknown_and_off_map_cells_count_as_asked() -> None:
    cm = Costmap.empty(2.0, 2.0, 0.05, (0.0, 0.0))
    cm.costs[20, 20] = NO_INFORMATION
    cm.costs[10, 10] = 100
    pose = np.array([[1.0, 1.0, 0.3], [0.5, 0.5, 0.0], [0.05, 1.0, 0.0]])
    assert footprint_cost(cm, pose, JACKAL).tolist() == [NO_INFORMATION, 100, NO_INFORMATION]
    free_unknown = footprint_cost(cm, pose, JACKAL, unknown_cost=FREE)
    assert free_unknown.tolist() == [FREE, 100, FREE]
    walls = footprint_cost(cm, pose, JACKAL, unknown_cost=FREE, outside_cost=LETHAL)
    assert walls.tolist() == [FREE, 100, LETHAL]
    assert poses_collide(cm, pose, JACKAL).tolist() == [True, False, True]
    assert poses_collide(cm, pose, JACKAL, allow_unknown=True).tolist() == [False] * 3
    with pytest.raises(ConfigError):
        footprint_cost(cm, pose, JACKAL, unknown_cost=300)


def test_circular_check_reads_the_centre_cell() -> None:
    cm = Costmap.empty(1.0, 1.0, 0.05, (0.0, 0.0))
    cm.costs[10, 10] = INSCRIBED
    cm.costs[10, 12] = LETHAL
    poses = np.array([[0.52, 0.52, 0.0], [0.62, 0.52, 0.0], [0.72, 0.52, 0.0]])
    assert poses_collide(cm, poses).tolist() == [False, True, False]
    assert poses_collide(cm, poses, inscribed_at_centre=True).tolist() == [True, True, False]


def test_batch_cost_is_the_max_over_the_cells() -> None:
    rng = np.random.default_rng(3)
    cm = Costmap(rng.integers(0, 200, (80, 90)).astype(np.uint8), 0.05, (-1.0, -2.0))
    cm.costs[rng.random(cm.shape) < 0.002] = LETHAL
    poses = np.c_[rng.uniform(-1, 3.5, 300), rng.uniform(-2, 2, 300), rng.uniform(-4, 4, 300)]
    got = footprint_cost(cm, poses, JACKAL, outside_cost=7)
    for pose, cost in zip(poses, got, strict=True):
        cells = footprint_cells(cm, pose, JACKAL)
        inside = cm.inside(cells)
        want = cm.costs[cells[inside, 1], cells[inside, 0]].max(initial=0)
        if not inside.all():
            want = max(want, 7)
        assert cost == want


@settings(max_examples=150, deadline=None)
@given(
    x=st.floats(-5, 5),
    y=st.floats(-5, 5),
    yaw=st.floats(-7, 7),
    length=st.floats(0.05, 1.5),
    width=st.floats(0.05, 1.0),
    offset=st.floats(-0.3, 0.3),
    res=st.sampled_from([0.025, 0.05, 0.1, 0.3]),
)
def test_cells_are_those_overlapping_the_polygon(
    x: float, y: float, yaw: float, length: float, width: float, offset: float, res: float
) -> None:
    cm = Costmap.empty(1.0, 1.0, res, (-0.37, 0.21))
    fp = rectangle_footprint(length, width, offset)
    pose = np.array([x, y, yaw])
    cells = footprint_cells(cm, pose, fp)
    poly = _placed(fp, pose)
    o = np.asarray(cm.origin)
    # inside the polygon's bounding box
    lo = np.floor((poly.min(axis=0) - o) / res - 1e-9).astype(int)
    hi = np.floor((poly.max(axis=0) - o) / res + 1e-9).astype(int)
    assert np.all(cells >= lo) and np.all(cells <= hi)
    assert len(np.unique(cells, axis=0)) == len(cells)
    # exactly the cells whose square overlaps the polygon's area (up to rounding)
    gx, gy = np.meshgrid(np.arange(lo[0] - 1, hi[0] + 2), np.arange(lo[1] - 1, hi[1] + 2))
    box = np.stack([gx.ravel(), gy.ravel()], axis=1)
    depth = _overlap_depth(poly, box, o, res)
    chosen = {tuple(c) for c in cells}
    assert {tuple(c) for c in box[depth > 1e-7]} <= chosen
    assert chosen <= {tuple(c) for c in box[depth > -1e-7]}
    # and every point of the polygon lies in one of the cells
    rng = np.random.default_rng(0)
    uv = rng.uniform(-0.5, 0.5, (200, 2)) * [length, width] + [offset, 0.0]
    assert {tuple(c) for c in cm.world_to_cell(_placed(uv, pose))} <= chosen
