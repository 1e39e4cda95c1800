"""The array type aliases every layer uses (shapes are given where each is used)."""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

F64 = NDArray[np.float64]
F32 = NDArray[np.float32]
I64 = NDArray[np.int64]

__all__ = ["F32", "F64", "I64"]
