"""The input side every job shares: open a log, pick its topics, and stream its messages
repaired, clock-corrected and in stamp order through the sensors layer.

A log in receive-time order whose corrected stamps are far out of that order (a sensor clock off
by minutes) would lose those messages in the dispatcher's bounded reorder window; the first pass
measures that, and the stream is then read topic by topic, one reader each, merged by corrected
stamp (:class:`MergedLog`), so the dispatcher only sees the disorder within a topic.
"""

from __future__ import annotations

import heapq
from collections import Counter
from collections.abc import Callable, Iterable, Iterator, Mapping
from contextlib import contextmanager
from pathlib import Path
from typing import Any

from surveyor.core.arrays import F64
from surveyor.core.errors import InputError
from surveyor.core.messages import EchoMode, LaserScan, Message, Odometry
from surveyor.io.log_reader import LogReader, TopicInfo, open_log, timed_messages, topic_list
from surveyor.io.read_report import ReadReport
from surveyor.sensors.clock_sync import ClockOffset, SampleCollector
from surveyor.sensors.scan_returns import return_share
from surveyor.sensors.sensor_pipeline import (
    PrescanResult,
    SensorOptions,
    SensorPipeline,
    offset_seconds,
    plan_stream,
)

Timed = tuple[str, Message, float]
Progress = Callable[[int, int], None]  # (records read, records in the log or -1)


def prescan_log(
    reader: LogReader,
    options: SensorOptions | None = None,
    progress: Progress | None = None,
) -> PrescanResult:
    """One pass over ``reader``: clock offsets, topic kinds and how late messages would be."""
    opt = options or SensorOptions()
    col = SampleCollector()
    infos = _topic_infos(reader)
    kinds: dict[str, str] = {t.name: t.kind for t in infos if t.kind}
    total = sum(max(t.count, 0) for t in infos if t.kind) or -1
    for n, (topic, msg, receive) in enumerate(timed_messages(reader, opt.topics), 1):
        col.add(topic, msg, receive)
        kinds.setdefault(topic, type(msg).__name__)
        if progress is not None and n % 5000 == 0:
            progress(reader.report.total_read, total)
    if progress is not None:
        progress(reader.report.total_read, total)
    return plan_stream(col.samples(), kinds, opt, reader.report.total_read)


def prescan(reader: LogReader, options: SensorOptions | None = None) -> dict[str, ClockOffset]:
    """The clock offsets of every topic of ``reader`` (one pass)."""
    return prescan_log(reader, options).offsets


def _topic_infos(reader: LogReader) -> list[TopicInfo]:
    try:
        return reader.topics()
    except Exception:  # a reader that cannot list topics up front still streams
        return []


class MergedLog:
    """One reader per topic, merged by corrected stamp: ``timed_messages()`` like a reader.

    For logs whose receive order is far from the corrected stamp order. Each topic's stream
    stays in its own log order (the dispatcher fixes disorder within a topic).
    """

    def __init__(
        self,
        open_reader: Callable[[], LogReader],
        topics: Iterable[str],
        offsets: Mapping[str, ClockOffset | float],
    ) -> None:
        self._open = open_reader
        self.topics = sorted(topics)
        self._offsets = offset_seconds(offsets)
        self._readers: list[LogReader] = []

    @property
    def reports(self) -> list[ReadReport]:
        return [r.report for r in self._readers]

    def total_read(self) -> int:
        return sum(r.report.total_read for r in self._readers)

    def timed_messages(self) -> Iterator[Timed]:
        streams = []
        try:
            for i, topic in enumerate(self.topics):
                reader = self._open()
                self._readers.append(reader)
                streams.append(_keyed(reader, topic, self._offsets.get(topic, 0.0), i))
            for _key, _i, _k, topic, msg, receive in heapq.merge(*streams):
                yield topic, msg, receive
        finally:
            self.close()

    def close(self) -> None:
        for r in self._readers:
            r.close()

    def __enter__(self) -> MergedLog:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()


def _keyed(
    reader: LogReader, topic: str, offset: float, rank: int
) -> Iterator[tuple[float, int, int, str, Message, float]]:
    """One topic's messages keyed by corrected stamp (rank and count break ties)."""
    for k, (t, m, r) in enumerate(timed_messages(reader, [topic])):
        yield m.stamp + offset, rank, k, t, m, r


def time_window(
    stream: Iterable[tuple[str, Message]], start: float | None, end: float | None
) -> Iterator[tuple[str, Message]]:
    """The messages stamped within [first + start, first + end) of the stream's first stamp
    (static transforms pass always: they hold for the whole log)."""
    if start is None and end is None:
        yield from stream
        return
    first: float | None = None
    for topic, msg in stream:
        if getattr(msg, "static", False):
            yield topic, msg
            continue
        if first is None:
            first = msg.stamp
        rel = msg.stamp - first
        if (start is None or rel >= start) and (end is None or rel < end):
            yield topic, msg


class LogSource:
    """An opened log: its topics by kind, topic choice, and the sensor-layer stream.

    Use as a context manager. :meth:`stream` runs both passes (clock estimate, then the
    repaired stream); afterwards :attr:`read_report` and :attr:`sensor_report` say what was
    read, skipped and repaired.
    """

    def __init__(self, path: str | Path, echo: EchoMode = EchoMode.FIRST) -> None:
        self.path = Path(path)
        self.echo = echo
        self.reader = open_log(self.path, echo=echo)
        try:
            self.infos: list[TopicInfo] = self.reader.topics()
        except BaseException:
            self.reader.close()  # the caller never gets the source to close
            raise
        self.kinds: dict[str, str] = {t.name: t.kind for t in self.infos}
        self.merged: MergedLog | None = None
        self.sensors: SensorPipeline | None = None

    def __enter__(self) -> LogSource:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()

    def close(self) -> None:
        self.reader.close()

    def pick(self, kind: str, wanted: str | None = None) -> str | None:
        """``wanted`` when it is a ``kind`` topic (else an error naming the ones there are);
        with no ``wanted``, the first ``kind`` topic, or None when the log has none."""
        if wanted is not None:
            if wanted not in self.kinds:
                raise InputError(
                    str(self.path), f"topic {wanted!r} is not in the log ({self.topic_list})"
                )
            if self.kinds[wanted] != kind:
                held = self.kinds[wanted] or "unsupported"
                raise InputError(
                    str(self.path),
                    f"topic {wanted!r} holds {held} messages, not {kind} ({self.topic_list})",
                )
            return wanted
        return next((n for n, k in self.kinds.items() if k == kind), None)

    @property
    def topic_list(self) -> str:
        """``topics in the log: /a [LaserScan], ...``, for errors about topics."""
        return topic_list(self.infos)

    def topics_of(self, kind: str) -> list[str]:
        return [n for n, k in self.kinds.items() if k == kind]

    def count(self, topic: str) -> int:
        """Messages on ``topic`` as the log's index says (-1 when unknown)."""
        return next((t.count for t in self.infos if t.name == topic), -1)

    def stamps(self, topic: str) -> list[float]:
        """Every header stamp on ``topic`` (an extra pass over that topic alone)."""
        with self._side_pass():
            return [m.stamp for _, m in self.reader.messages([topic])]

    def scan_stamps_and_returns(self, topic: str) -> tuple[list[float], list[float]]:
        """Every header stamp on the LaserScan ``topic`` and each scan's share of beams with a
        return (one extra pass over that topic alone)."""
        stamps: list[float] = []
        shares: list[float] = []
        with self._side_pass():
            for _, m in self.reader.messages([topic]):
                stamps.append(m.stamp)
                if isinstance(m, LaserScan):
                    shares.append(return_share(m))
        return stamps, shares

    def odometry_poses(self, topic: str) -> tuple[list[float], list[F64]]:
        """Stamps and planar poses of the Odometry messages on ``topic`` (an extra pass)."""
        stamps: list[float] = []
        poses: list[F64] = []
        with self._side_pass():
            for _, m in self.reader.messages([topic]):
                if isinstance(m, Odometry):
                    stamps.append(m.stamp)
                    poses.append(m.pose2d)
        return stamps, poses

    @contextmanager
    def _side_pass(self) -> Iterator[None]:
        """A pass before the stream: what the reader counts in it (read, skipped, problems)
        is forgotten, so the report counts each message once (a damaged record met in three
        passes is one record lost, not three)."""
        rep = self.reader.report
        read, skipped, problems = Counter(rep.read), Counter(rep.skipped), list(rep.problems)
        try:
            yield
        finally:
            rep.read, rep.skipped, rep.problems = read, skipped, problems

    def stream(self, options: SensorOptions, topics: list[str]) -> Iterator[tuple[str, Message]]:
        """``(topic, message)`` of ``topics`` through the sensors layer, in stamp order. Every
        topic's clock is estimated (and reported), also those not streamed."""
        self.sensors = SensorPipeline(
            options.resolved(self.kinds).model_copy(update={"topics": topics})
        )
        with self._side_pass():
            pre = prescan_log(self.reader, self.sensors.options.model_copy(update={"topics": None}))
        source: Iterable[Timed]
        if any(pre.late.get(t, 0) for t in topics):
            self.merged = MergedLog(
                lambda: open_log(self.path, echo=self.echo), topics, pre.offsets
            )
            source = self.merged.timed_messages()
        else:
            source = timed_messages(self.reader, topics)
        yield from self.sensors.run(source, pre.offsets)

    @property
    def read_report(self) -> ReadReport:
        if self.merged is None:
            return self.reader.report
        out = ReadReport(str(self.path))
        for r in self.merged.reports:
            out.merge(r)
        return out

    @property
    def sensor_report(self) -> dict[str, Any]:
        if self.sensors is None:
            return {}
        self.sensors.report.merged_by_topic = self.merged is not None
        return self.sensors.report.to_dict()
