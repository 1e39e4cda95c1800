"""Everything between a log reader and SLAM: field repair, clock sync, ordering, virtual IMU.

Two passes over a log (the passes themselves are run by :mod:`surveyor.pipelines.log_source`;
this module never reads a log):

1. A first pass collects every topic's stamps (:class:`~surveyor.sensors.clock_sync.
   SampleCollector`); :func:`plan_stream` estimates each topic's clock offset from them
   (:mod:`surveyor.sensors.clock_sync`) and how late a single pass would deliver each topic.
2. :meth:`SensorPipeline.run` streams ``(topic, message, receive_time)`` through, per message,
   :mod:`~surveyor.sensors.field_repair`, the clock offset, the
   :mod:`~surveyor.sensors.ordered_dispatch` queue and :mod:`~surveyor.sensors.virtual_imu`,
   and yields ``(topic, message)`` in stamp order.

A log in receive-time order whose corrected stamps are far out of that order (a sensor clock
off by minutes, and the recorder copying header stamps into log times) would lose those
messages in the bounded reorder window. :func:`plan_stream` measures that (``late``); the log
source then reads each topic with its own reader and merges the topics by corrected stamp, so
the dispatcher only sees the disorder within a topic.
"""

from __future__ import annotations

from collections import Counter
from collections.abc import Callable, Iterable, Iterator, Mapping
from dataclasses import dataclass, field
from typing import Any

import numpy as np
from pydantic import BaseModel, ConfigDict, Field

from surveyor.core.messages import Imu, Message
from surveyor.sensors.clock_sync import (
    ClockOffset,
    ClockSyncOptions,
    TopicSamples,
    apply,
    default_reference,
    estimate_clock_offsets,
)
from surveyor.sensors.field_repair import FieldRepair, RepairOptions
from surveyor.sensors.filter_chain import FilterChainOptions
from surveyor.sensors.ordered_dispatch import DispatchOptions, OrderedDispatcher
from surveyor.sensors.virtual_imu import DEFAULT_TOPIC, VirtualImu, VirtualImuOptions

Timed = tuple[str, Message, float]
Progress = Callable[[int, int], None]  # (records read, records in the log or -1)


class SensorOptions(BaseModel):
    """The ``sensors:`` section of a job's configuration."""

    model_config = ConfigDict(extra="forbid")

    clock: ClockSyncOptions = Field(default_factory=ClockSyncOptions)
    dispatch: DispatchOptions = Field(default_factory=DispatchOptions)
    repair: RepairOptions = Field(default_factory=RepairOptions)
    virtual_imu: VirtualImuOptions = Field(default_factory=VirtualImuOptions)
    topics: list[str] | None = Field(None, description="topics to process; default: all read")
    # Point filters on each scan (sensor frame) before mapping; with ``filters_file`` they are
    # read from that YAML (its ``filters:`` list) and re-read whenever it changes during a run.
    filters: FilterChainOptions = Field(default_factory=FilterChainOptions)
    filters_file: str | None = None

    def resolved(self, kinds: Mapping[str, str]) -> SensorOptions:
        """A copy with the defaults that depend on the log filled in from ``topic -> kind``."""
        out = self.model_copy(deep=True)
        if out.clock.reference_topic is None:
            out.clock.reference_topic = default_reference(kinds)
        if out.virtual_imu.topic is None:
            imus = sorted(t for t, k in kinds.items() if k == Imu.__name__)
            out.virtual_imu.topic = imus[0] if imus else DEFAULT_TOPIC
        return out


@dataclass
class SensorReport:
    clock_offsets: dict[str, ClockOffset] = field(default_factory=dict)
    messages_in: Counter[str] = field(default_factory=Counter)
    messages_out: Counter[str] = field(default_factory=Counter)
    dropped: Counter[str] = field(default_factory=Counter)  # late for the dispatcher
    reordered: Counter[str] = field(default_factory=Counter)
    repaired: Counter[str] = field(default_factory=Counter)  # per kind of repair
    removed: Counter[str] = field(default_factory=Counter)  # by the repair, per topic
    virtual_imu: int = 0
    virtual_imu_replaced: int = 0
    virtual_imu_topic: str | None = None
    max_buffered: int = 0
    merged_by_topic: bool = False

    def to_dict(self) -> dict[str, Any]:
        return {
            "clock_offsets": {t: o.seconds for t, o in sorted(self.clock_offsets.items())},
            "clock_sync": {t: o.to_dict() for t, o in sorted(self.clock_offsets.items())},
            "messages_in": dict(sorted(self.messages_in.items())),
            "messages_out": dict(sorted(self.messages_out.items())),
            "dropped": dict(sorted(self.dropped.items())),
            "reordered": dict(sorted(self.reordered.items())),
            "repaired": dict(sorted(self.repaired.items())),
            "removed": dict(sorted(self.removed.items())),
            "virtual_imu": self.virtual_imu,
            "virtual_imu_replaced": self.virtual_imu_replaced,
            "virtual_imu_topic": self.virtual_imu_topic,
            "max_buffered": self.max_buffered,
            "merged_by_topic": self.merged_by_topic,
        }


def offset_seconds(offsets: Mapping[str, ClockOffset | float]) -> dict[str, float]:
    """Per topic, the clock offset in seconds (estimates or given numbers alike)."""
    return {t: (o.seconds if isinstance(o, ClockOffset) else float(o)) for t, o in offsets.items()}


class SensorPipeline:
    """Repair → clock offset → ordered dispatch → virtual IMU, streaming."""

    def __init__(self, options: SensorOptions | None = None) -> None:
        self.options = options or SensorOptions()
        self.report = SensorReport()

    def run(
        self, messages: Iterable[Timed], offsets: Mapping[str, ClockOffset | float] | None = None
    ) -> Iterator[tuple[str, Message]]:
        """``(topic, message)`` in stamp order; counts land in :attr:`report` as it goes."""
        opt = self.options
        rep = self.report
        offs = offset_seconds(offsets or {})
        if offsets:
            rep.clock_offsets = {
                t: o if isinstance(o, ClockOffset) else ClockOffset(float(o), "given", 1.0)
                for t, o in offsets.items()
            }
        fixer = FieldRepair(opt.repair)
        dispatcher = OrderedDispatcher(opt.dispatch)
        virtual = VirtualImu(opt.virtual_imu)
        rep.virtual_imu_topic = virtual.topic if opt.virtual_imu.enabled != "off" else None
        wanted = None if opt.topics is None else set(opt.topics)
        rep.dropped, rep.reordered = dispatcher.dropped, dispatcher.reordered
        rep.repaired, rep.removed = fixer.repaired, fixer.removed
        out_counts = rep.messages_out
        in_counts = rep.messages_in
        try:
            for topic, msg, receive in messages:
                if wanted is not None and topic not in wanted:
                    continue
                in_counts[topic] += 1
                fixed = fixer.repair(topic, msg, receive)
                if fixed is None:
                    continue
                if offs:
                    apply(topic, fixed, offs)
                for t, m in dispatcher.push(topic, fixed):
                    for item in virtual.process(t, m):
                        out_counts[item[0]] += 1
                        yield item
            for t, m in dispatcher.flush():
                for item in virtual.process(t, m):
                    out_counts[item[0]] += 1
                    yield item
            for item in virtual.flush():
                out_counts[item[0]] += 1
                yield item
        finally:
            rep.virtual_imu = virtual.generated
            rep.virtual_imu_replaced = virtual.replaced
            rep.max_buffered = dispatcher.max_buffered


# --- prescan -----------------------------------------------------------------------------------


@dataclass
class PrescanResult:
    samples: dict[str, TopicSamples]
    offsets: dict[str, ClockOffset]
    kinds: dict[str, str]  # topic -> core message kind
    late: dict[str, int]  # topic -> messages a single pass would deliver too late to place
    records: int = 0

    @property
    def needs_merge(self) -> bool:
        return any(self.late.values())


def late_messages(
    samples: Mapping[str, TopicSamples], offsets: Mapping[str, float], window_s: float
) -> dict[str, int]:
    """Per topic: messages that arrive while the topic as a whole trails the log by > window.

    A topic "trails" when the newest corrected stamp it has delivered so far is more than
    ``window_s`` behind the newest of all topics: in a single pass in log order it would reach
    the dispatcher too late. Single late messages of an otherwise punctual topic do not count
    (reading topic by topic would not help them; the dispatcher handles them).
    """
    topics = [t for t, s in samples.items() if s.order is not None and len(s.order)]
    if not topics:
        return {}
    seq = np.concatenate([samples[t].order for t in topics])  # type: ignore[misc]
    stamps = np.concatenate([samples[t].stamps + offsets.get(t, 0.0) for t in topics])
    frontier = np.concatenate(
        [np.maximum.accumulate(samples[t].stamps + offsets.get(t, 0.0)) for t in topics]
    )
    which = np.concatenate([np.full(len(samples[t].stamps), i) for i, t in enumerate(topics)])
    idx = np.argsort(seq, kind="stable")
    s, f, w = stamps[idx], frontier[idx], which[idx]
    newest_before = np.concatenate([[-np.inf], np.maximum.accumulate(s)[:-1]])
    late = newest_before - f > window_s
    counts = np.bincount(w[late], minlength=len(topics))
    return {t: int(counts[i]) for i, t in enumerate(topics)}


def plan_stream(
    samples: dict[str, TopicSamples],
    kinds: dict[str, str],
    options: SensorOptions | None = None,
    records: int = 0,
) -> PrescanResult:
    """Clock offsets and late-message counts from a first pass's samples (``topic -> kind``)."""
    opt = options or SensorOptions()
    clock = opt.clock
    if clock.reference_topic is None:
        clock = clock.model_copy(update={"reference_topic": default_reference(kinds)})
    offsets = estimate_clock_offsets(samples, clock)
    seconds = {t: o.seconds for t, o in offsets.items()}
    late = late_messages(samples, seconds, opt.dispatch.reorder_window_s)
    return PrescanResult(samples, offsets, kinds, late, records)
