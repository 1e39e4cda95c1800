"""The BARN score: clipped between 2 and 8 times the optimal time, 0 unless succeeded."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st

from surveyor.eval.barn_score import (
    optimal_time,
    reference_length,
    run_score,
    summarise,
)


def test_reference_length_goes_through_the_path():
    start, goal = np.array([-2.0, 3.0, 1.57]), np.array([-2.0, 13.0])
    path = np.array([[-2.0, 5.0], [-1.0, 6.0], [-2.0, 7.0]])
    expect = 2.0 + 2 * np.sqrt(2.0) + 6.0
    assert reference_length(start, path, goal) == pytest.approx(expect)


def test_score_bounds():
    t_opt = optimal_time(10.0)
    assert t_opt == pytest.approx(5.0)
    assert run_score(True, 3.0, t_opt) == pytest.approx(0.5)  # faster than 2 t_opt: clipped
    assert run_score(True, 20.0, t_opt) == pytest.approx(0.25)
    assert run_score(True, 99.0, t_opt) == pytest.approx(0.125)  # slower than 8 t_opt: clipped
    assert run_score(False, 3.0, t_opt) == 0.0


@given(st.floats(0.1, 500.0), st.floats(0.5, 50.0))
def test_score_is_between_an_eighth_and_a_half(seconds, t_opt):
    s = run_score(True, seconds, t_opt)
    assert 0.125 - 1e-12 <= s <= 0.5 + 1e-12


def test_summary_rates():
    s = summarise(["succeeded", "collided", "timeout", "succeeded"], [0.4, 0.0, 0.0, 0.2])
    assert s.mean_score == pytest.approx(0.15)
    assert (s.success_rate, s.collision_rate, s.timeout_rate) == (0.5, 0.25, 0.25)
