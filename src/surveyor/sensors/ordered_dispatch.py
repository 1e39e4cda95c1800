"""Release messages of several sensors in stamp order, never crashing, never waiting forever.

Cartographer's ``OrderedMultiQueue`` (seed 000, Alg. 1) keeps one queue per sensor and
dispatches the oldest head once every queue holds data. It aborts on a message older than one
already dispatched ("Non-sorted data added to queue") and stalls while any expected sensor is
silent. :class:`OrderedDispatcher` keeps the idea and fixes both:

* a message is held until the newest stamp seen (the *watermark*) is ``reorder_window_s``
  past it, so messages delivered up to that much out of order are put back in order (counted
  as ``reordered`` when they arrived after a later message of their own stream);
* a message older than the last one released cannot be placed any more: it is dropped and
  counted (``dropped``), never raised;
* like Cartographer, the oldest message also waits for every other stream to have reached its
  stamp, but only while that stream has spoken within ``silent_timeout_s`` (of the watermark);
  a silent stream stops holding the others back and is waited for again as soon as it speaks.

Streams are topics, except ``/tf``-like topics, where each child frame is its own stream (TF
publishers interleave legitimately). Static transforms are timeless and pass straight through.
A single message far ahead of its stream (a corrupt stamp) does not move the watermark until
its stream confirms the jump, so it cannot flush everything else as "late".

Memory is bounded by the window (or the timeout while waiting for a lagging stream) times
the message rate. Counts always add up: ``pushed = released + dropped + buffered``.
"""

from __future__ import annotations

import heapq
from collections import Counter
from dataclasses import dataclass

from pydantic import BaseModel, ConfigDict, Field

from surveyor.core.messages import Message, TransformStamped


class DispatchOptions(BaseModel):
    model_config = ConfigDict(extra="forbid")

    reorder_window_s: float = Field(
        0.5, ge=0, description="hold messages this long (data time) to put them in order"
    )
    silent_timeout_s: float = Field(
        2.0, ge=0, description="stop waiting for a stream silent this long (data time)"
    )
    max_jump_s: float = Field(
        60.0, gt=0, description="a stamp this far ahead of its stream waits for confirmation"
    )


@dataclass(slots=True)
class _Stream:
    topic: str
    last_pushed: float = float("-inf")  # newest stamp pushed (jump candidates aside)
    candidate: float | None = None  # a stamp far ahead of the watermark, not yet confirmed


class OrderedDispatcher:
    """``push`` messages in arrival order, get them back in stamp order (non-decreasing)."""

    def __init__(self, options: DispatchOptions | None = None) -> None:
        self.options = options or DispatchOptions()
        self.dropped: Counter[str] = Counter()
        self.reordered: Counter[str] = Counter()
        self.pushed: Counter[str] = Counter()
        self.released: Counter[str] = Counter()
        self.max_buffered = 0
        self._streams: dict[str, _Stream] = {}
        self._heap: list[tuple[float, int, str, str, Message]] = []
        self._seq = 0
        self._watermark = float("-inf")
        self._last_released = float("-inf")

    @property
    def buffered(self) -> int:
        return len(self._heap)

    @property
    def last_released(self) -> float:
        return self._last_released

    def push(self, topic: str, msg: Message) -> list[tuple[str, Message]]:
        """Add one message; return the messages that can now be released, in order."""
        self.pushed[topic] += 1
        if isinstance(msg, TransformStamped) and msg.static:
            self.released[topic] += 1
            return [(topic, msg)]
        stamp = msg.stamp
        if stamp < self._last_released or stamp != stamp:  # too late to place (or NaN)
            self.dropped[topic] += 1
            return []
        key = f"{topic}\0{msg.child}" if isinstance(msg, TransformStamped) else topic
        s = self._streams.get(key)
        if s is None:
            s = self._streams[key] = _Stream(topic)
        self._track(s, stamp, topic)
        heapq.heappush(self._heap, (stamp, self._seq, key, topic, msg))
        self._seq += 1
        if len(self._heap) > self.max_buffered:
            self.max_buffered = len(self._heap)
        return self._release(final=False)

    def _track(self, s: _Stream, stamp: float, topic: str) -> None:
        """Update the stream's newest stamp and the watermark (jump candidates aside)."""
        jump = self.options.max_jump_s
        cand = s.candidate
        s.candidate = None
        if cand is not None and abs(stamp - cand) <= jump:
            pass  # the stream confirms its jump: from here on it is normal data
        elif self._watermark != float("-inf") and stamp - self._watermark > jump:
            s.candidate = stamp  # far ahead of everything: wait for the next message to agree
            return
        if stamp < s.last_pushed:
            self.reordered[topic] += 1
            return
        s.last_pushed = stamp
        if stamp > self._watermark:
            self._watermark = stamp

    def flush(self) -> list[tuple[str, Message]]:
        """Release everything still held (end of input)."""
        return self._release(final=True)

    def _ready(self, stamp: float, key: str) -> bool:
        opt = self.options
        w = self._watermark
        if stamp > w - opt.reorder_window_s:
            return False
        for k, s in self._streams.items():
            if k == key or s.last_pushed >= stamp:
                continue
            if w - s.last_pushed <= opt.silent_timeout_s:
                return False  # a live stream may still deliver something older
        return True

    def _release(self, final: bool) -> list[tuple[str, Message]]:
        out: list[tuple[str, Message]] = []
        heap = self._heap
        while heap:
            stamp, _, key, topic, msg = heap[0]
            if not final and not self._ready(stamp, key):
                break
            heapq.heappop(heap)
            self._last_released = stamp
            self.released[topic] += 1
            out.append((topic, msg))
        return out

    def counts(self) -> dict[str, dict[str, int]]:
        topics = sorted(self.pushed)
        return {
            t: {
                "pushed": self.pushed[t],
                "released": self.released[t],
                "dropped": self.dropped[t],
                "reordered": self.reordered[t],
            }
            for t in topics
        }
