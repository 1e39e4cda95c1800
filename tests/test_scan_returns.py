"""A scan's share of returning beams, and the few_returns profile it chooses."""

from __future__ import annotations

import numpy as np
from hypothesis import given
from hypothesis import strategies as st

from surveyor.core.messages import LaserScan
from surveyor.pipelines.profiles import ScanStampProperties, choose_map_profile
from surveyor.sensors.scan_returns import median_return_share, return_share


def _scan(ranges: list[float], range_max: float = 8.0) -> LaserScan:
    r = np.array(ranges, dtype=np.float32)
    return LaserScan(0.0, "laser", -np.pi, 2 * np.pi / max(len(r), 1), r, 0.1, range_max)


def test_no_return_is_out_of_limits_or_not_finite() -> None:
    scan = _scan([1.0, 8.0, np.inf, np.nan, 0.05, 7.9, 0.1, 20.0])
    assert return_share(scan) == 3 / 8  # 1.0, 7.9 and 0.1 (range_min itself counts)
    assert return_share(_scan([])) == 0.0
    assert median_return_share([]) is None
    assert median_return_share([0.1, 0.9, 0.2]) == 0.2


@given(st.lists(st.floats(0.0, 30.0, width=32), min_size=1, max_size=200))
def test_the_share_is_the_fraction_inside_the_limits(ranges: list[float]) -> None:
    share = return_share(_scan(ranges))
    inside = sum(1 for r in ranges if 0.1 <= np.float32(r) < 8.0)
    assert share == inside / len(ranges)


def test_few_returns_choose_their_profile_after_bursts_and_spacing() -> None:
    few = ScanStampProperties("/scan", 0.0, None, 0.09)
    choice = choose_map_profile("auto", few, 0.1)
    assert choice.name == "few_returns"
    assert choice.reasons[0].startswith("9% of a scan's beams return (median), under")
    assert (
        choose_map_profile("auto", ScanStampProperties("/scan", 0.0, None, 0.99), 0.1).name is None
    )
    assert choose_map_profile("auto", ScanStampProperties("/scan", 0.5, None, 0.09), 0.1).name == (
        "delivery_time_stamps"
    )
