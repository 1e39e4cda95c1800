"""How much of each scan returns: the share of its beams with a range inside the scanner's
limits. A scan in open space, or from a short-range scanner, has most of its beams at no
return, and its match rests on the few walls it sees."""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

from surveyor.core.messages import LaserScan


def return_share(scan: LaserScan) -> float:
    """Share of ``scan``'s beams with a finite range within [range_min, range_max) (0 when it
    has no beams)."""
    r = np.asarray(scan.ranges, dtype=np.float64)
    if len(r) == 0:
        return 0.0
    ok = np.isfinite(r) & (r >= scan.range_min) & (r < scan.range_max)
    return float(np.count_nonzero(ok)) / len(r)


def median_return_share(shares: Sequence[float]) -> float | None:
    """The median of the scans' return shares (None without scans)."""
    return float(np.median(shares)) if len(shares) else None
