"""Summary statistics of error vectors, named the way the JSON outputs name them."""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray


def stats(values: NDArray[np.float64]) -> dict[str, float]:
    v = np.asarray(values, dtype=np.float64)
    if len(v) == 0:
        nan = float("nan")
        return dict(rmse=nan, mean=nan, median=nan, std=nan, min=nan, max=nan, sse=nan)
    return dict(
        rmse=float(np.sqrt(np.mean(v**2))),
        mean=float(np.mean(v)),
        median=float(np.median(v)),
        std=float(np.std(v)),
        min=float(np.min(v)),
        max=float(np.max(v)),
        sse=float(np.sum(v**2)),
    )
