"""Checks on sensor stamps that decide how much a pipeline may trust them."""

from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike


def burst_fraction(stamps: ArrayLike, ratio: float = 0.2) -> float:
    """Share of consecutive gaps shorter than ``ratio`` × the median gap.

    A sensor stamped at capture time has steady gaps (near 0). Logs stamped at *delivery* time
    come in bursts, many stamps a small fraction of the median period
    apart, and any velocity or interpolation derived from such stamps is wrong.
    """
    t = np.sort(np.asarray(stamps, dtype=np.float64))
    if len(t) < 3:
        return 0.0
    gaps = np.diff(t)
    med = float(np.median(gaps))
    if med <= 0:
        return 1.0
    return float(np.mean(gaps < ratio * med))
