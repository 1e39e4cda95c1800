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
    _check_input(p)
    name = p.name.lower()
    if name.endswith((".log", ".log.gz", ".clf", ".clf.gz", ".carmen", ".carmen.gz")):
        from surveyor.io.carmen import CarmenReader

        return CarmenReader(p, **_accepted(CarmenReader, options))  # type: ignore[arg-type]
    if name.endswith(".dat"):  # BreezySLAM rover logs
        from surveyor.io.rover_dat import RoverDatReader

        return RoverDatReader(p, **_accepted(RoverDatReader, options))  # type: ignore[arg-type]
    from surveyor.io.rosbag import RosbagReader

    _check_bag_header(p)
    return RosbagReader(p, **_accepted(RosbagReader, options))  # type: ignore[arg-type]


_MAGICS = (b"#ROSBAG V2.0", b"\x89MCAP", b"SQLite format 3")
_NAMES = "ROS 1 bag, ROS 2 bag, MCAP or CARMEN log"


def _check_input(p: Path) -> None:
    """What is not a log at all, said plainly (before a reader's own puzzled message)."""
    if not p.exists():
        raise InputError(str(p), "no such file or directory")
    if p.is_dir():
        if not (p / "metadata.yaml").exists():
            raise InputError(
                str(p), "is a directory, not a log (a ROS 2 bag folder holds metadata.yaml)"
            )
        return
    if p.stat().st_size == 0:
        raise InputError(str(p), "empty file")


def _check_bag_header(p: Path) -> None:
    """A file for the bag reader must start like a ROS 1 bag, an MCAP or an sqlite3 bag."""
    if p.is_dir() or p.name == "metadata.yaml":  # a ROS 2 bag folder, or its metadata file
        return
    with p.open("rb") as f:
        head = f.read(16)
    if not head.startswith(_MAGICS):
        raise InputError(
            str(p),
            f"not a {_NAMES} (unrecognised content; CARMEN logs are read by their name: "
            "*.log, *.clf or *.carmen, optionally .gz)",
        )


def topic_list(topics: list[TopicInfo]) -> str:
    """``topics in the log: /scan [LaserScan], /x [?]`` for an error about a topic."""
    there = ", ".join(f"{t.name} [{t.kind or '?'}]" for t in topics)
    return "topics in the log: " + (there or "none")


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
