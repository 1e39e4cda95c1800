"""Occupied-cell precision / recall / F1 of a 3D map against true voxels."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from surveyor.core import se3
from surveyor.eval.occupancy_compare import cell_keys, occupied_cell_scores


@given(st.integers(0, 2**31 - 1), st.integers(1, 200), st.integers(0, 200))
@settings(max_examples=40, deadline=None)
def test_scores_count_common_cells(seed: int, n_true: int, n_extra: int) -> None:
    rng = np.random.default_rng(seed)
    true = np.unique(rng.integers(-50, 50, (n_true, 3)), axis=0)
    keep = true[: len(true) // 2 + 1]
    extra = rng.integers(100, 200, (n_extra, 3))  # never true
    s = occupied_cell_scores(np.vstack([keep, extra]), true)
    assert s.common == len(keep)
    assert s.recall == pytest.approx(len(keep) / len(true))
    assert s.precision == pytest.approx(
        len(keep) / len(np.unique(np.vstack([keep, extra]), axis=0))
    )
    assert 0.0 <= s.f1 <= 1.0


def test_a_perfect_map_scores_one_and_a_region_cuts_both_sides() -> None:
    true = np.array([[0, 0, 0], [1, 0, 0], [5, 5, 5]])
    assert occupied_cell_scores(true, true).f1 == 1.0
    s = occupied_cell_scores(true[:2], true, region=(np.zeros(3), np.full(3, 2)))
    assert (s.precision, s.recall, s.true) == (1.0, 1.0, 2)


def test_cell_keys_move_centres_into_the_truth_frame() -> None:
    centers = np.array([[0.05, 0.05, 0.05], [0.15, 0.05, 0.05]])
    t = se3.from_translation_quat(np.array([1.0, 0.0, 0.0]), np.array([0, 0, 0, 1.0]))
    assert cell_keys(centers, 0.1).tolist() == [[0, 0, 0], [1, 0, 0]]
    assert cell_keys(centers, 0.1, t).tolist() == [[10, 0, 0], [11, 0, 0]]
