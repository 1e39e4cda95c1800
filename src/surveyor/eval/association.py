"""Match two trajectories by timestamp (nearest neighbour within a tolerance, one-to-one)."""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray


def associate(
    a: NDArray[np.float64], b: NDArray[np.float64], max_diff: float = 0.01, offset: float = 0.0
) -> tuple[NDArray[np.intp], NDArray[np.intp]]:
    """Indices (ia, ib) pairing each stamp of ``a`` with the nearest stamp of ``b + offset``.

    Pairs further apart than ``max_diff`` are dropped; each ``b`` row is used at most once
    (the closest ``a`` wins), as in the TUM/evo association.
    """
    b = np.asarray(b, dtype=np.float64) + offset
    a = np.asarray(a, dtype=np.float64)
    if len(a) == 0 or len(b) == 0:
        return np.empty(0, np.intp), np.empty(0, np.intp)
    order = np.argsort(b, kind="stable")
    bs = b[order]
    k = np.clip(np.searchsorted(bs, a), 1, len(bs) - 1) if len(bs) > 1 else np.zeros(len(a), int)
    if len(bs) > 1:
        left = k - 1
        choose_left = np.abs(a - bs[left]) <= np.abs(bs[k] - a)
        k = np.where(choose_left, left, k)
    diff = np.abs(a - bs[k])
    ia = np.flatnonzero(diff <= max_diff)
    ib = order[k[ia]]
    # Resolve several a's claiming one b: keep the closest.
    d = diff[ia]
    srt = np.lexsort((d, ib))
    ib_s = ib[srt]
    first = np.ones(len(ib_s), dtype=bool)
    first[1:] = ib_s[1:] != ib_s[:-1]
    keep = np.sort(srt[first])
    return ia[keep], ib[keep]
