"""The one interface every log reader implements, and ``open_log`` which picks the reader."""

from __future__ import annotations

import inspect
from collections.abc import Iterator
from dataclasses import dataclass
from pathlib import Path
from typing import Protocol, runtime_checkable

from surveyor.core.errors import InputError
from surveyor.core.messages import Message
from surveyor.io.read_report import ReadReport


@dataclass(slots=True)
class TopicInfo:
    name: str
    msgtype: str  # the log's own type name, e.g. "sensor_msgs/msg/LaserScan" or "FLASER"
    count: int  # messages in the log (as the index says; -1 when unknown before reading)
    kind: str  # the surveyor message class it becomes ("LaserScan", ...) or "" if unsupported


@runtime_checkable
class LogReader(Protocol):
    path: Path
    report: ReadReport

    def topics(self) -> list[TopicInfo]: ...

    def messages(self, topics: list[str] | None = None) -> Iterator[tuple[str, Message]]:
        """Messages as ``(topic, message)`` in log time order, streaming (constant memory)."""
        ...

    def close(self) -> None: ...

    def __enter__(self) -> LogReader: ...

    def __exit__(self, *exc: object) -> None: ...


def _accepted(cls: type, options: dict[str, object]) -> dict[str, object]:
    # Options are per format (``echo`` means nothing to a CARMEN log): pass on what it takes.
    params = inspect.signature(cls.__init__).parameters
    return {k: v for k, v in options.items() if k in params}


def open_log(path: str | Path, **options: object) -> LogReader:
    """Open a ROS 1 bag, ROS 2 bag (folder or .db3), MCAP or CARMEN log by its name/content.

    Options a format does not know are ignored, so callers can pass one set for any log."""
    p = Path(path)
    if not p.exists():
        raise InputError(str(p), "no such file or directory")
    name = p.name.lower()
    if name.endswith((".log", ".log.gz", ".clf", ".clf.gz", ".carmen", ".carmen.gz")):
        from surveyor.io.carmen import CarmenReader

        return CarmenReader(p, **_accepted(CarmenReader, options))  # type: ignore[arg-type]
    if name.endswith(".dat"):  # BreezySLAM rover logs
        from surveyor.io.rover_dat import RoverDatReader

        return RoverDatReader(p, **_accepted(RoverDatReader, options))  # type: ignore[arg-type]
    from surveyor.io.rosbag import RosbagReader

    return RosbagReader(p, **_accepted(RosbagReader, options))  # type: ignore[arg-type]


def timed_messages(
    reader: LogReader, topics: list[str] | None = None
) -> Iterator[tuple[str, Message, float]]:
    """``(topic, message, receive_time)`` from any reader.

    Readers that know when each record was logged (bags, MCAP) provide ``timed_messages``; for
    the others (CARMEN, rover logs) the header stamp stands in for the receive time, which makes
    receive-time clock estimates uninformative (and detectably so: stamp - receive is 0).
    """
    timed = getattr(reader, "timed_messages", None)
    if timed is not None:
        yield from timed(topics)
        return
    for topic, msg in reader.messages(topics):
        yield topic, msg, msg.stamp
