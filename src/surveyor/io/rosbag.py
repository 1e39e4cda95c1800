"""ROS 1 bags, ROS 2 bags (sqlite3 or MCAP folders) and plain ``.mcap`` files via ``rosbags``.

Types are deserialized with the definitions stored in the log; a type the log does not define
is taken from a standard typestore (ROS 1 Noetic for ROS 1 bags, ROS 2 Humble otherwise, or the
``typestore`` given). Messages come in log (receive-time) order, as the log stores them; the
sensors layer reorders by header stamp where that matters.

Damaged input never raises out of :meth:`RosbagReader.messages`: a record that does not
deserialize or convert is skipped and counted; if the log stops being readable part-way, the
messages the index still promised are counted as skipped. A ROS 1 bag without a usable index
(a recording killed before it closed the bag, a truncated copy, ``*.bag.active``) is read front
to back by :mod:`surveyor.io.rosbag1_scan` and its cut-off tail counted as one skipped record.
Everything else ``rosbags`` raises while opening becomes an :class:`InputError` naming the file.
"""

from __future__ import annotations

import contextlib
import re
from collections import Counter
from collections.abc import Callable, Iterator
from pathlib import Path
from typing import Any

from rosbags.highlevel import AnyReader
from rosbags.interfaces import Nodetype
from rosbags.typesys import Stores, get_typestore
from rosbags.typesys.store import Typestore

from surveyor.core.errors import ConfigError, InputError
from surveyor.core.messages import EchoMode, Message
from surveyor.io.log_reader import TopicInfo
from surveyor.io.read_report import ReadReport
from surveyor.io.ros_convert import KINDS, Converter, make_converter
from surveyor.io.rosbag1_scan import Ros1Scan

_ROS1_MAGIC = b"#ROSBAG V2.0"
_MCAP_MAGIC = b"\x89MCAP"
_TUPLE_REPR = re.compile(r"\('([^']*)',\)")  # rosbags formats nested args as "('why',)"

# Convert errors that mean "this record is not what its type promised", not a bug in surveyor.
_CONVERT_ERRORS = (ValueError, TypeError, IndexError, KeyError, AttributeError, OverflowError)


def _sniff(path: Path) -> str:
    """``"ros1"``, ``"mcap"`` or ``"ros2"`` (a bag folder or an sqlite3 file)."""
    if path.is_dir():
        return "ros2"
    with path.open("rb") as f:
        head = f.read(16)
    if head.startswith(_ROS1_MAGIC):
        return "ros1"
    if head.startswith(_MCAP_MAGIC):
        return "mcap"
    if head.startswith(b"SQLite format 3"):
        return "ros2"
    return "unknown"


def _normalise(path: Path) -> tuple[Path, str]:
    if path.is_file() and path.name == "metadata.yaml":
        path = path.parent  # people point at the bag's metadata file; rosbags wants the folder
    fmt = _sniff(path)
    if fmt == "mcap" and path.suffix != ".mcap":
        raise InputError(str(path), "MCAP file without a .mcap suffix: rename it to *.mcap")
    if fmt == "unknown":
        what = "ROS 1 bag" if path.suffix == ".bag" else "ROS 1/ROS 2 bag or MCAP file"
        raise InputError(str(path), f"not a {what} (unrecognised file header)")
    return path, fmt


def _used_types(desc: Any) -> Iterator[str]:
    """Type names a field descriptor refers to: ``(NAME, t)`` or ``(ARRAY|SEQUENCE, (sub, n))``."""
    kind, rest = desc
    if kind == Nodetype.NAME:
        yield rest
    elif kind in (Nodetype.ARRAY, Nodetype.SEQUENCE):
        yield from _used_types(rest[0])


def _type_closure(store: Typestore, name: str, out: dict[str, Any]) -> bool:
    """Collect ``name`` and every type it uses from ``store``; False if any is missing."""
    if name in out:
        return True
    fdef = store.fielddefs.get(name)
    if fdef is None:
        return False
    out[name] = fdef
    ok = True
    for _field, desc in fdef[1]:
        for used in _used_types(desc):
            ok = _type_closure(store, used, out) and ok
    return ok


class RosbagReader:
    """LogReader over one ROS 1 bag, ROS 2 bag or MCAP file.

    ``echo`` picks the return of ``MultiEchoLaserScan`` beams (first, last or strongest).
    ``typestore`` replaces the standard store used for types the log does not define.
    """

    def __init__(
        self,
        path: str | Path,
        typestore: Typestore | None = None,
        echo: EchoMode | str = EchoMode.FIRST,
    ) -> None:
        self.path = Path(path)
        try:
            self.echo = EchoMode(echo)
        except ValueError:
            choices = ", ".join(m.value for m in EchoMode)
            raise ConfigError(f"echo must be one of {choices}, not {echo!r}") from None
        self.report = ReadReport(str(self.path))
        if not self.path.exists():
            raise InputError(str(self.path), "no such file or directory")
        bag_path, self.format = _normalise(self.path)
        fallback = typestore or get_typestore(
            Stores.ROS1_NOETIC if self.format == "ros1" else Stores.ROS2_HUMBLE
        )
        self._reader: AnyReader | Ros1Scan | None = None
        self.recovered = False  # True when a ROS 1 bag was read without its index
        if self.format == "ros1" and bag_path.suffix != ".bag":
            # rosbags picks its ROS 1 reader by suffix; "x.bag.active" is an unfinished recording.
            self._reader = self._scan(bag_path, "no .bag suffix")
        else:
            try:
                reader = AnyReader([bag_path], default_typestore=fallback)
                reader.open()
                self._reader = reader
            except Exception as e:  # rosbags raises many types on damaged files; none may leak
                if self.format != "ros1":
                    raise InputError(str(self.path), f"cannot open: {_why(e)}") from None
                self._reader = self._scan(bag_path, _why(e))
        self._check_connections()
        self.undefined_types = self._fill_missing_types(fallback)
        self._connections = list(self._reader.connections)

    def _scan(self, path: Path, why: str) -> Ros1Scan:
        """The index-free ROS 1 reader, for bags whose index is missing or damaged."""
        try:
            scan = Ros1Scan(path)
        except OSError as e:
            raise InputError(str(self.path), f"cannot open: {why}; {_why(e)}") from None
        if scan.damage and not any(c.msgcount for c in scan.connections):
            raise InputError(str(self.path), f"cannot open: {why}; {scan.damage}")
        self.recovered = True
        self._note(f"{why.rstrip('.')}; read front to back without the index")
        return scan

    def _check_connections(self) -> None:
        """A ROS 2 bag's ``metadata.yaml`` is taken as written: a topic or type that is no
        string (``name: .inf``) or a count that is no integer (``message_count:``) is an error
        naming the topic, not a TypeError later."""
        assert self._reader is not None
        for c in self._reader.connections:
            if not isinstance(c.topic, str) or not isinstance(c.msgtype, str):
                what = f"topic {c.topic!r} of type {c.msgtype!r}"
                self.close()
                raise InputError(str(self.path), f"cannot open: {what}: both must be names")
            if not isinstance(c.msgcount, int) or isinstance(c.msgcount, bool):
                self.close()
                raise InputError(
                    str(self.path), f"cannot open: topic {c.topic} has message count {c.msgcount!r}"
                )

    # -- types ------------------------------------------------------------------------------

    def _fill_missing_types(self, fallback: Typestore) -> set[str]:
        """Register from ``fallback`` the types some connections use but the log lacks.

        rosbags only falls back to a default store when no connection carries a definition;
        mixed logs (some MCAP writers) need it per type. Returns the types still undefined.
        """
        assert self._reader is not None
        store = self._reader.typestore
        missing = {c.msgtype for c in self._reader.connections if c.msgtype not in store.fielddefs}
        undefined: set[str] = set()
        for name in sorted(missing):
            closure: dict[str, Any] = {}
            if not _type_closure(fallback, name, closure):
                undefined.add(name)
                continue
            try:
                store.register({k: v for k, v in closure.items() if k not in store.fielddefs})
            except Exception as e:  # a definition conflicting with the log's: leave it out
                self.report.problems.append(f"{self.path}: type {name} not usable: {_why(e)}")
                undefined.add(name)
        return undefined

    def _kind(self, msgtype: str) -> str:
        if msgtype in self.undefined_types:
            return ""
        return KINDS.get(msgtype, "")

    # -- LogReader --------------------------------------------------------------------------

    def topics(self) -> list[TopicInfo]:
        counts: Counter[tuple[str, str]] = Counter()
        for c in self._connections:
            counts[(c.topic, c.msgtype)] += c.msgcount
        return [
            TopicInfo(name=t, msgtype=ty, count=n, kind=self._kind(ty))
            for (t, ty), n in sorted(counts.items())
        ]

    @property
    def start_time(self) -> float:
        """Log (receive) time of the first message, in seconds."""
        return self._open_reader().start_time * 1e-9

    @property
    def end_time(self) -> float:
        return self._open_reader().end_time * 1e-9

    def _open_reader(self) -> AnyReader | Ros1Scan:
        if self._reader is None:
            raise InputError(str(self.path), "reader is closed")
        return self._reader

    def messages(self, topics: list[str] | None = None) -> Iterator[tuple[str, Message]]:
        """``(topic, message)`` in log order; TF messages give one item per transform.

        ``report.read`` counts log records per topic (a TFMessage counts once). Requested topics
        that are absent or of an unsupported type are noted in ``report.problems``.
        """
        for topic, msg, _receive in self.timed_messages(topics):
            yield topic, msg

    def timed_messages(
        self, topics: list[str] | None = None
    ) -> Iterator[tuple[str, Message, float]]:
        """As :meth:`messages`, with each record's log (receive) time in seconds as well.

        The log time is what the recorder's clock said when the message arrived; the sensors
        layer compares it with header stamps to estimate sensor clock offsets.
        """
        reader = self._open_reader()
        conns = self._select(topics)
        if not conns:
            return
        deser = self._deserializer(reader)
        plan: dict[int, tuple[str, str, Converter]] = {}
        for c in conns:
            conv = make_converter(c.msgtype, c.topic, self.echo)
            assert conv is not None  # _select keeps convertible connections only
            plan[c.id] = (c.topic, c.msgtype, conv)
        seen: Counter[str] = Counter()
        report = self.report
        it = reader.messages(connections=conns)
        while True:
            try:
                conn, t_ns, raw = next(it)
            except StopIteration:
                break
            except Exception as e:  # damaged chunk/index: the rest of the log is unreachable
                self._count_unreached(conns, seen, e)
                break
            topic, msgtype, conv = plan[conn.id]
            i = seen[topic]
            seen[topic] = i + 1
            try:
                obj = deser(raw, msgtype)
            except Exception as e:  # rosbags' generated decoders raise struct/index/unicode...
                report.skip("undecodable message", f"{topic} #{i}", _why(e))
                continue
            try:
                out = conv(obj)
            except _CONVERT_ERRORS as e:
                report.skip("unconvertible message", f"{topic} #{i}", _why(e))
                continue
            report.count(topic)
            receive = t_ns * 1e-9
            for msg in out:
                yield topic, msg, receive

    def _deserializer(self, reader: AnyReader | Ros1Scan) -> Callable[[bytes, str], object]:
        # Bound methods of the typestore skip AnyReader's per-call dispatch and re-wrapping.
        store = reader.typestore
        return store.deserialize_ros1 if self.format == "ros1" else store.deserialize_cdr

    def _select(self, topics: list[str] | None) -> list[Any]:
        wanted = None if topics is None else set(topics)
        conns = [
            c
            for c in self._connections
            if (wanted is None or c.topic in wanted) and self._kind(c.msgtype)
        ]
        if wanted is not None:
            have = {c.topic: c.msgtype for c in self._connections}
            for t in sorted(wanted):
                if t not in have:
                    self._note(f"requested topic {t} is not in the log")
                elif not self._kind(have[t]):
                    self._note(f"requested topic {t} has unsupported type {have[t]}")
        return conns

    def _note(self, text: str) -> None:
        line = f"{self.path}: {text}"
        if (
            line not in self.report.problems
            and len(self.report.problems) < self.report.max_problems
        ):
            self.report.problems.append(line)

    def _count_unreached(self, conns: list[Any], seen: Counter[str], err: Exception) -> None:
        expected: Counter[str] = Counter()
        for c in conns:
            expected[c.topic] += c.msgcount
        lost = sum(max(0, n - seen[t]) for t, n in expected.items())
        where = ", ".join(
            f"{t} after #{seen[t]}" for t in sorted(expected) if expected[t] > seen[t]
        )
        self.report.skip("unreadable log data", where or None, _why(err), n=max(lost, 1))

    def close(self) -> None:
        if self._reader is not None:
            try:
                self._reader.close()
            finally:
                self._reader = None

    def __enter__(self) -> RosbagReader:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()

    def __del__(self) -> None:
        # Readers hold file handles (and sqlite connections); do not rely on the caller alone.
        with contextlib.suppress(Exception):
            self.close()


def _why(e: BaseException) -> str:
    """One short line from an exception, flattening rosbags' nested argument tuples."""

    def flat(x: object) -> list[str]:
        if isinstance(x, tuple | list):
            return [s for y in x for s in flat(y)]
        return [str(x)]

    text = " ".join(flat(e.args)).strip() or type(e).__name__
    text = " ".join(_TUPLE_REPR.sub(r"\1", text).split())
    return text if len(text) <= 160 else text[:157] + "..."
