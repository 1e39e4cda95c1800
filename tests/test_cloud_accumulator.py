"""The accumulated 3D cloud: one point per voxel over all scans, the first one seen kept."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from surveyor.mapping3d.cloud_accumulator import CloudAccumulator


def _cells(points: np.ndarray, voxel: float) -> set[tuple[int, int, int]]:
    return {tuple(c) for c in np.floor(points / voxel).astype(np.int64)}


@given(st.integers(1, 6), st.integers(0, 2**31 - 1))
@settings(max_examples=30, deadline=None)
def test_one_point_per_voxel_of_all_scans(n_scans: int, seed: int) -> None:
    rng = np.random.default_rng(seed)
    acc = CloudAccumulator(0.25, batch_points=300)  # small batches: merging is exercised
    scans = [rng.uniform(-2, 2, (200, 3)).astype(np.float32) for _ in range(n_scans)]
    for s in scans:
        acc.add(s)
    pts, labels = acc.cloud()
    assert len(pts) == len(labels) == len(acc)
    every = np.vstack(scans)
    assert _cells(pts, 0.25) == _cells(every, 0.25)  # every voxel seen, none invented
    assert len(_cells(pts, 0.25)) == len(pts)  # one point each
    # each kept point is one of the input points
    rows = {tuple(p) for p in every.tolist()}
    assert all(tuple(p) in rows for p in pts.tolist())


def test_the_first_point_and_its_label_win() -> None:
    acc = CloudAccumulator(1.0)
    acc.add(np.array([[0.2, 0.2, 0.2]], np.float32), np.array([1], np.uint8))
    acc.add(np.array([[0.7, 0.7, 0.7], [3.5, 0.1, 0.1]], np.float32), np.array([0, 0], np.uint8))
    pts, labels = acc.cloud()
    order = np.argsort(pts[:, 0])
    np.testing.assert_allclose(pts[order], [[0.2, 0.2, 0.2], [3.5, 0.1, 0.1]], rtol=1e-6)
    assert labels[order].tolist() == [1, 0]


def test_empty_scans_and_bad_voxel() -> None:
    acc = CloudAccumulator(0.1)
    acc.add(np.empty((0, 3), np.float32))
    assert len(acc) == 0
    with pytest.raises(ValueError):
        CloudAccumulator(0.0)
