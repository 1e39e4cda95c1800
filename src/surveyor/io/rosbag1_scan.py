"""Read a ROS 1 bag front to back, without its index: unfinished recordings and truncated copies.

``rosbags`` needs the index at the end of the file, which a recording cut short by a crash or a
partial copy does not have (``rosbag reindex`` would fix it, but needs ROS). This scanner walks
the records instead: chunks (none/bz2/lz4) holding connection and message records. A chunk cut
short is decompressed as far as its bytes go and its complete records are used.

:class:`Ros1Scan` offers the part of ``rosbags.highlevel.AnyReader`` that ``RosbagReader`` uses
(``connections``, ``typestore``, ``messages``, ``start_time``, ``end_time``, ``close``). Messages
come chunk by chunk, time-sorted within each chunk, which is log order for bags written by
``rosbag record``. Opening costs one extra pass (to list connections and count messages).
"""

from __future__ import annotations

import bz2
import struct
from collections.abc import Collection, Iterator
from dataclasses import dataclass
from pathlib import Path
from typing import Any, BinaryIO

import lz4.frame
from rosbags.typesys import Stores, get_types_from_msg, get_typestore
from rosbags.typesys.msg import normalize_msgtype

_MAGIC = b"#ROSBAG V2.0\n"
_OP_MSG, _OP_BAG, _OP_CHUNK, _OP_CONN = 0x02, 0x03, 0x05, 0x07
_MAX_HEADER = 1 << 20  # record headers are a few fields; larger means we are reading garbage
_U32 = struct.Struct("<I")
_TIME = struct.Struct("<II")


class DamagedBag(Exception):
    """Raised at the end of :meth:`Ros1Scan.messages` when the file stopped making sense."""


@dataclass
class ScanConnection:
    id: int
    topic: str
    msgtype: str  # rosbags spelling, "pkg/msg/Type"
    msgdef: str
    md5sum: str
    msgcount: int = 0


def _fields(buf: bytes | memoryview) -> dict[str, bytes]:
    out: dict[str, bytes] = {}
    pos, n = 0, len(buf)
    while pos + 4 <= n:
        (flen,) = _U32.unpack_from(buf, pos)
        field = bytes(buf[pos + 4 : pos + 4 + flen])
        if len(field) != flen or b"=" not in field:
            raise ValueError("malformed record header field")
        k, v = field.split(b"=", 1)
        out[k.decode("ascii", "replace")] = v
        pos += 4 + flen
    return out


def _records(buf: bytes) -> Iterator[tuple[int, int, int, int]]:
    """``(header start, header end, data start, data end)`` of each complete record of a chunk;
    stops quietly at a cut-off record."""
    pos, n = 0, len(buf)
    while pos + 8 <= n:
        (hlen,) = _U32.unpack_from(buf, pos)
        if hlen > _MAX_HEADER or pos + 8 + hlen > n:
            return
        (dlen,) = _U32.unpack_from(buf, pos + 4 + hlen)
        start = pos + 8 + hlen
        if start + dlen > n:
            return
        yield pos + 4, pos + 4 + hlen, start, start + dlen
        pos = start + dlen


def _op_conn_time(buf: bytes, h0: int, h1: int) -> tuple[int, int, int]:
    """``op``, ``conn`` and ``time`` (ns) fields of a record header, without building a dict:
    this runs once per message."""
    op = conn = t = -1
    pos = h0
    while pos + 4 <= h1:
        (flen,) = _U32.unpack_from(buf, pos)
        f0, f1 = pos + 4, pos + 4 + flen
        eq = buf.find(b"=", f0, f1)
        if eq < 0 or f1 > h1:
            raise ValueError("malformed record header field")
        name = buf[f0:eq]
        if name == b"op":
            op = buf[eq + 1]
        elif name == b"conn":
            (conn,) = _U32.unpack_from(buf, eq + 1)
        elif name == b"time":
            sec, nsec = _TIME.unpack_from(buf, eq + 1)
            t = sec * 1_000_000_000 + nsec
        pos = f1
    return op, conn, t


def _decompress(kind: str, data: bytes) -> bytes:
    """As much of the chunk as ``data`` holds (a cut chunk gives its complete prefix)."""
    if kind == "none":
        return data
    if kind == "bz2":
        return bz2.BZ2Decompressor().decompress(data)
    if kind == "lz4":
        return lz4.frame.LZ4FrameDecompressor().decompress(data)
    raise ValueError(f"unsupported chunk compression {kind!r}")


class Ros1Scan:
    """A ROS 1 bag read record by record; lists connections and counts messages on open."""

    def __init__(self, path: str | Path) -> None:
        self.path = Path(path)
        self.connections: list[ScanConnection] = []
        self.damage: str | None = None
        self.start_time = 0
        self.end_time = 0
        self._by_id: dict[int, ScanConnection] = {}
        self.typestore = get_typestore(Stores.EMPTY)
        counts: dict[int, int] = {}
        lo, hi = None, None
        for cid, t, _ in self._walk(set(), payload=False):
            counts[cid] = counts.get(cid, 0) + 1
            lo = t if lo is None or t < lo else lo
            hi = t if hi is None or t > hi else hi
        for c in self.connections:
            c.msgcount = counts.get(c.id, 0)
        self.start_time = lo or 0
        self.end_time = (hi + 1) if hi is not None else 0  # rosbags: end is one past the last
        self._register_types()

    def _register_types(self) -> None:
        typs: dict[str, Any] = {}
        for c in self.connections:
            try:
                typs.update(get_types_from_msg(c.msgdef, c.msgtype))
            except Exception:  # an unparsable definition: the type stays undefined
                continue
        try:
            self.typestore.register(typs)
        except Exception:
            # Conflicting definitions across connections: register what does not conflict.
            for name, fdef in typs.items():
                try:
                    self.typestore.register({name: fdef})
                except Exception:
                    continue

    def _connection(self, head: dict[str, bytes], data: memoryview) -> None:
        (cid,) = _U32.unpack_from(head["conn"])
        if cid in self._by_id:
            return
        info = _fields(data)
        conn = ScanConnection(
            id=cid,
            topic=head.get("topic", info.get("topic", b"")).decode("utf-8", "replace"),
            msgtype=normalize_msgtype(info["type"].decode("utf-8", "replace")),
            msgdef=info.get("message_definition", b"").decode("utf-8", "replace"),
            md5sum=info.get("md5sum", b"").decode("ascii", "replace"),
        )
        self._by_id[cid] = conn
        self.connections.append(conn)

    def _walk(
        self, wanted: Collection[int], payload: bool = True
    ) -> Iterator[tuple[int, int, bytes]]:
        """``(conn id, time ns, raw)`` of every message (of ``wanted`` ids, if any); ``raw`` is
        empty unless ``payload`` (the listing pass needs no copies)."""
        self.damage = None
        with self.path.open("rb") as f:
            if f.read(len(_MAGIC)) != _MAGIC:
                self.damage = "not a ROS 1 bag (file magic)"
                return
            size = self.path.stat().st_size
            while True:
                pos = f.tell()
                try:
                    rec = self._read_record(f, size)
                except ValueError as e:
                    self.damage = f"unreadable record at byte {pos}: {e}"
                    return
                if rec is None:
                    return
                op, head, data, complete = rec
                try:
                    if op == _OP_CHUNK:
                        raw = _decompress(head["compression"].decode(), data)
                        batch = list(self._chunk_messages(raw, wanted, payload))
                        batch.sort(key=lambda m: m[1])
                        yield from batch
                    elif op == _OP_CONN:
                        self._connection(head, memoryview(data))
                    elif op == _OP_MSG:  # unchunked bag
                        (cid,) = _U32.unpack_from(head["conn"])
                        sec, nsec = _TIME.unpack_from(head["time"])
                        if not wanted or cid in wanted:
                            yield cid, sec * 1_000_000_000 + nsec, data
                except (ValueError, KeyError, OSError, EOFError, RuntimeError, struct.error) as e:
                    self.damage = f"damaged record at byte {pos}: {e}"
                    return
                if not complete:
                    self.damage = f"file ends inside a record at byte {pos} ({size} bytes)"
                    return

    def _read_record(
        self, f: BinaryIO, size: int
    ) -> tuple[int, dict[str, bytes], bytes, bool] | None:
        b = f.read(4)
        if not b:
            return None
        if len(b) < 4:
            raise ValueError("file ends inside a record header")
        (hlen,) = _U32.unpack(b)
        if hlen > _MAX_HEADER:
            raise ValueError(f"record header of {hlen} bytes")
        hb = f.read(hlen)
        if len(hb) < hlen:
            raise ValueError("file ends inside a record header")
        head = _fields(hb)
        if len(head.get("op", b"")) != 1:
            raise ValueError("record header without an op code")
        op = head["op"][0]
        b = f.read(4)
        if len(b) < 4:
            raise ValueError("file ends before a record's data")
        (dlen,) = _U32.unpack(b)
        if op in (_OP_CHUNK, _OP_CONN, _OP_MSG):
            data = f.read(dlen)
            return op, head, data, len(data) == dlen
        if f.tell() + dlen > size:
            raise ValueError("file ends inside a record")
        f.seek(dlen, 1)  # index, chunk info, bag header: the scan does not need them
        return op, head, b"", True

    def _chunk_messages(
        self, raw: bytes, wanted: Collection[int], payload: bool
    ) -> Iterator[tuple[int, int, bytes]]:
        for h0, h1, d0, d1 in _records(raw):
            op, cid, t = _op_conn_time(raw, h0, h1)
            if op == _OP_MSG:
                if not wanted or cid in wanted:
                    yield cid, t, raw[d0:d1] if payload else b""
            elif op == _OP_CONN:
                self._connection(_fields(raw[h0:h1]), memoryview(raw)[d0:d1])

    def messages(
        self, connections: Collection[ScanConnection] = ()
    ) -> Iterator[tuple[ScanConnection, int, bytes]]:
        """Messages in file order (time-sorted per chunk); :class:`DamagedBag` at a bad end."""
        wanted = {c.id for c in connections}
        for cid, t, raw in self._walk(wanted):
            conn = self._by_id.get(cid)
            if conn is not None:
                yield conn, t, raw
        if self.damage:
            raise DamagedBag(self.damage)

    def close(self) -> None:
        self._by_id.clear()
