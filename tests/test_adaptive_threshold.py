"""The adaptive correspondence threshold of the 3D odometry."""

from __future__ import annotations

import math

import numpy as np
import pytest

from surveyor.mapping3d.adaptive_threshold import AdaptiveThreshold
from surveyor.mapping3d.se3_kernels import se3_exp


def test_initial_value_until_a_deviation_exceeds_min_motion() -> None:
    t = AdaptiveThreshold(initial_threshold=2.0, min_motion=0.1, max_range=100.0)
    small = se3_exp(np.array([0.05, 0, 0, 0, 0, 0]))
    t.update(np.eye(4), small, motion=0.5)  # a near-perfect prediction: not counted
    assert t.value == 2.0
    t.update(np.eye(4), se3_exp(np.array([0.3, 0, 0, 0, 0, 0])), motion=0.0)
    assert t.value == pytest.approx(0.3)


def test_rotation_counts_by_its_reach_at_max_range() -> None:
    t = AdaptiveThreshold(2.0, 0.1, max_range=50.0)
    turn = se3_exp(np.array([0.1, 0, 0, 0, 0, 0.01]))
    assert t.deviation(np.eye(4), turn) == pytest.approx(0.1 + 100.0 * math.sin(0.005))
    t.update(np.eye(4), np.eye(4), motion=1.0)  # deviation 0: not counted
    t.update(np.eye(4), turn, motion=1.0)
    t.update(np.eye(4), turn @ turn, motion=1.0)
    d1, d2 = t.deviation(np.eye(4), turn), t.deviation(np.eye(4), turn @ turn)
    assert t.value == pytest.approx(math.sqrt((d1**2 + d2**2) / 2))


def test_the_deviation_is_measured_from_the_prediction() -> None:
    t = AdaptiveThreshold(2.0, 0.1, 100.0)
    pred = se3_exp(np.array([1.0, 2.0, 0, 0, 0, 0.5]))
    assert t.deviation(pred, pred) == pytest.approx(0.0, abs=1e-9)
