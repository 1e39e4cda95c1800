"""``burst_fraction``: the share of stamp gaps far below the median (delivery-time stamps)."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from surveyor.sensors.stamp_quality import burst_fraction


def _bursts(num_bursts: int, k: int, period: float = 0.1, spread: float = 1e-3) -> np.ndarray:
    """``k`` scans captured ``period`` apart but delivered together every ``k * period``:
    each burst's stamps ``spread`` apart."""
    starts = 100.0 + np.arange(num_bursts) * k * period
    return (starts[:, None] + np.arange(k)[None, :] * spread).ravel()


def test_steady_stamps_have_no_bursts() -> None:
    assert burst_fraction(100.0 + 0.1 * np.arange(500)) == 0.0


def test_jittered_stamps_have_no_bursts() -> None:
    rng = np.random.default_rng(3)
    t = 100.0 + 0.1 * np.arange(2000) + rng.uniform(-0.03, 0.03, 2000)  # ±30 % of the period
    assert burst_fraction(t) == 0.0


def test_pairs_delivered_together_are_half_the_gaps() -> None:
    # gaps alternate 1 ms, 199 ms: 2n - 1 gaps, n of them short
    n = 200
    t = _bursts(n, 2)
    assert burst_fraction(t) == pytest.approx(n / (2 * n - 1))


@pytest.mark.parametrize("k", [3, 4, 6])
def test_bursts_of_k_scans_give_k_minus_one_short_gaps_each(k: int) -> None:
    # Each burst has k - 1 tiny gaps, followed by one long gap to the next burst; the median
    # gap is a tiny one (k >= 3), so nothing counts as short against it: the fraction must be
    # measured against a median that is itself a burst gap.
    n = 100
    t = _bursts(n, k)
    gaps = np.diff(np.sort(t))
    expected = float(np.mean(gaps < 0.2 * np.median(gaps)))
    assert burst_fraction(t) == pytest.approx(expected)


def test_mostly_steady_with_some_bursts() -> None:
    # 300 steady gaps of 0.1 s, then 50 scans arriving 2 ms after the one before
    steady = 100.0 + 0.1 * np.arange(301)
    late = steady[:50] + 0.002
    t = np.concatenate([steady, late])
    # 350 gaps: each of the 50 split into 2 ms + 98 ms; 50 short ones
    assert burst_fraction(t) == pytest.approx(50 / 350)


def test_the_ratio_sets_what_is_short() -> None:
    t = np.cumsum(np.tile([0.1, 0.05], 100))  # median gap 0.075 s (half of each)
    assert burst_fraction(t, ratio=0.5) == 0.0  # 0.05 < 0.0375? no
    assert burst_fraction(t, ratio=0.7) == pytest.approx(100 / 199)  # 0.05 < 0.0525


@pytest.mark.parametrize("stamps", [[], [5.0], [5.0, 5.001]])
def test_fewer_than_three_stamps_say_nothing(stamps: list[float]) -> None:
    assert burst_fraction(stamps) == 0.0


def test_unsorted_stamps_are_sorted_first() -> None:
    t = _bursts(50, 2)
    rng = np.random.default_rng(1)
    shuffled = rng.permutation(t)
    assert burst_fraction(shuffled) == burst_fraction(t) == pytest.approx(50 / 99)
    # sorted, the steady stamps are steady; in log order they would have negative gaps
    assert burst_fraction(rng.permutation(0.1 * np.arange(100))) == 0.0


def test_zero_median_gap_is_all_bursts() -> None:
    assert burst_fraction([7.0, 7.0, 7.0, 7.0]) == 1.0
    assert burst_fraction([1.0, 1.0, 1.0, 2.0]) == 1.0  # median of (0, 0, 1) is 0


@settings(max_examples=200, deadline=None)
@given(
    period=st.floats(1e-3, 10.0),
    start=st.floats(-1e9, 1e9),
    n=st.integers(3, 300),
    scale=st.floats(1e-3, 1e3),
)
def test_steady_stamps_anywhere_at_any_rate_give_zero(
    period: float, start: float, n: int, scale: float
) -> None:
    t = start + period * np.arange(n)
    assert burst_fraction(t) == 0.0
    # a fraction of gaps: invariant to the time unit and origin
    b = _bursts(max(n // 3, 2), 3)
    assert burst_fraction(b * scale + start) == pytest.approx(burst_fraction(b))


@settings(max_examples=200, deadline=None)
@given(st.lists(st.floats(-1e6, 1e6), min_size=3, max_size=200))
def test_always_a_fraction_and_order_free(stamps: list[float]) -> None:
    f = burst_fraction(stamps)
    assert 0.0 <= f <= 1.0
    assert burst_fraction(stamps[::-1]) == f
