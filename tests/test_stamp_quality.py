"""``burst_fraction``: the share of stamp gaps far below the median (delivery-time stamps)."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from surveyor.sensors.stamp_quality import burst_fraction

PERIOD = 0.1  # s between captures
SPREAD = 1e-3  # s between the stamps of scans delivered together
BLOCK = 12  # scans per block; each block may hold one burst


def _with_bursts(num_blocks: int, k: int) -> np.ndarray:
    """Steady ``PERIOD`` stamps, except that in each block ``k`` consecutive scans are held
    back and delivered together with the last of them (stamped ``SPREAD`` apart): each burst
    turns ``k`` steady gaps into ``k - 1`` short ones and one long one."""
    t = 100.0 + PERIOD * np.arange(num_blocks * BLOCK + 1)
    for b in range(num_blocks):
        i = b * BLOCK + 1
        t[i : i + k] = t[i + k - 1] + SPREAD * np.arange(k)
    return t


def test_steady_stamps_have_no_bursts() -> None:
    assert burst_fraction(100.0 + PERIOD * np.arange(500)) == 0.0


def test_jittered_stamps_have_no_bursts() -> None:
    rng = np.random.default_rng(3)
    t = 100.0 + PERIOD * np.arange(2000) + rng.uniform(-0.03, 0.03, 2000)  # ±30 % of a period
    assert burst_fraction(t) == 0.0


@pytest.mark.parametrize("k", [2, 3, 5])
def test_bursts_of_k_scans_count_k_minus_one_short_gaps_each(k: int) -> None:
    blocks = 30
    t = _with_bursts(blocks, k)
    assert burst_fraction(t) == pytest.approx((k - 1) * blocks / (len(t) - 1))


def test_the_ratio_sets_what_is_short() -> None:
    # 300 steady gaps; 30 of them split by an extra stamp into 0.03 s + 0.07 s
    steady = 100.0 + PERIOD * np.arange(301)
    t = np.sort(np.concatenate([steady, steady[:300:10] + 0.03]))
    assert burst_fraction(t, ratio=0.2) == 0.0  # nothing below 0.02 s
    assert burst_fraction(t, ratio=0.5) == pytest.approx(30 / 330)  # the 0.03 s gaps
    assert burst_fraction(t, ratio=0.8) == pytest.approx(60 / 330)  # and the 0.07 s ones


def test_a_gap_of_exactly_ratio_times_the_median_is_not_short() -> None:
    # gaps of 1 s, and 10 gaps of 1 s split into 0.25 s + 0.75 s (exact in binary)
    t = np.sort(np.concatenate([np.arange(101.0), np.arange(0.0, 100.0, 10.0) + 0.25]))
    assert burst_fraction(t, ratio=0.25) == 0.0
    assert burst_fraction(t, ratio=0.26) == pytest.approx(10 / 110)


@pytest.mark.parametrize("stamps", [[], [5.0], [5.0, 5.001], [5.0, 5.0]])
def test_fewer_than_three_stamps_say_nothing(stamps: list[float]) -> None:
    assert burst_fraction(stamps) == 0.0


def test_unsorted_stamps_are_sorted_first() -> None:
    rng = np.random.default_rng(1)
    t = _with_bursts(20, 3)
    assert burst_fraction(rng.permutation(t)) == burst_fraction(t) == pytest.approx(40 / 240)
    assert burst_fraction(rng.permutation(PERIOD * np.arange(100))) == 0.0


def test_zero_median_gap_is_all_bursts() -> None:
    assert burst_fraction([7.0, 7.0, 7.0, 7.0]) == 1.0
    assert burst_fraction([1.0, 1.0, 1.0, 2.0]) == 1.0  # gaps (0, 0, 1): median 0


@pytest.mark.xfail(
    strict=True,
    reason="when half the gaps or more are burst gaps, the median is one of them and the "
    "bursts no longer count as short (0.0 for a log delivered entirely in pairs); a "
    "reference period of (t_last - t_first) / (n - 1) would give (k - 1) / k",
)
@pytest.mark.parametrize("k", [2, 3])
def test_a_log_delivered_entirely_in_bursts_of_k(k: int) -> None:
    starts = 100.0 + k * PERIOD * np.arange(200)
    t = (starts[:, None] + SPREAD * np.arange(k)[None, :]).ravel()
    assert burst_fraction(t) == pytest.approx((k - 1) / k, abs=0.01)


@settings(max_examples=200, deadline=None)
@given(
    period=st.floats(1e-3, 10.0),
    start=st.floats(-1e9, 1e9),
    n=st.integers(3, 300),
    jitter=st.floats(0.0, 0.3),
    seed=st.integers(0, 2**32 - 1),
)
def test_steady_stamps_at_any_rate_and_origin_give_zero(
    period: float, start: float, n: int, jitter: float, seed: int
) -> None:
    rng = np.random.default_rng(seed)
    t = start + period * (np.arange(n) + rng.uniform(-jitter, jitter, n))
    assert burst_fraction(t) == 0.0


@settings(max_examples=100, deadline=None)
@given(
    k=st.integers(2, 5),
    blocks=st.integers(1, 40),
    scale=st.floats(1e-2, 1e2),
    start=st.floats(-1e5, 1e5),
)
def test_bursts_at_any_time_unit_and_origin(k: int, blocks: int, scale: float, start: float):
    t = _with_bursts(blocks, k)
    t = (t - t[0]) * scale + start  # another clock: the fraction of gaps is the same
    assert burst_fraction(t) == pytest.approx((k - 1) * blocks / (len(t) - 1))


@settings(max_examples=200, deadline=None)
@given(st.lists(st.floats(-1e6, 1e6), min_size=3, max_size=200))
def test_always_a_fraction_whatever_the_order(stamps: list[float]) -> None:
    f = burst_fraction(stamps)
    assert 0.0 <= f <= 1.0
    assert burst_fraction(stamps[::-1]) == f
