"""The one interface every log reader implements, and ``open_log`` which picks the reader."""

from __future__ import annotations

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


def open_log(path: str | Path, **options: object) -> LogReader:
    """Open a ROS 1 bag, ROS 2 bag (folder or .db3), MCAP or CARMEN log by its name/content."""
    p = Path(path)
    if not p.exists():
        raise InputError(str(p), "no such file or directory")
    name = p.name.lower()
    if name.endswith((".log", ".log.gz", ".clf", ".clf.gz", ".carmen", ".carmen.gz")):
        from surveyor.io.carmen import CarmenReader

        return CarmenReader(p, **options)  # type: ignore[arg-type]
    if name.endswith(".dat"):  # BreezySLAM rover logs
        from surveyor.io.rover_dat import RoverDatReader

        return RoverDatReader(p, **options)  # type: ignore[arg-type]
    from surveyor.io.rosbag import RosbagReader

    return RosbagReader(p, **options)  # type: ignore[arg-type]
