"""Re-sorting messages by header stamp within a short window: logs store receive order, a
filter must see measurement order."""

from __future__ import annotations

import heapq
import math
from collections.abc import Iterator
from typing import Any


class ReorderBuffer:
    """Hands items back in stamp order, holding each until ``window`` s of newer stamps came."""

    def __init__(self, window: float) -> None:
        self.window = window
        self._heap: list[tuple[float, int, Any]] = []
        self._seq = 0
        self._newest = -math.inf

    def push(self, stamp: float, item: Any) -> Iterator[Any]:
        heapq.heappush(self._heap, (stamp, self._seq, item))
        self._seq += 1
        self._newest = max(self._newest, stamp)
        while self._heap and self._heap[0][0] <= self._newest - self.window:
            yield heapq.heappop(self._heap)[2]

    def flush(self) -> Iterator[Any]:
        while self._heap:
            yield heapq.heappop(self._heap)[2]
