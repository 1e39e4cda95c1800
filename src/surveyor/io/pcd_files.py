"""PCD (v0.7) point files: read ascii, binary and binary_compressed; write ascii and binary.

The header holds VERSION, FIELDS, SIZE, TYPE (I/U/F), COUNT, WIDTH, HEIGHT, VIEWPOINT, POINTS
and DATA, in this order. ``binary`` stores point records one after the other;
``binary_compressed`` stores two uint32 (compressed, uncompressed size) and LZF data that
decompresses to the fields one after the other (all x, then all y, ...). Fields named ``_``
are padding and dropped. ``x y z`` are required; a field with COUNT > 1 is read as (N, count).
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path
from typing import Literal

import numpy as np
from numpy.typing import NDArray

from surveyor.core.errors import InputError
from surveyor.io.lzf import lzf_decompress
from surveyor.io.point_files import PointData, checked_fields, read_bytes

_KEYS = ("FIELDS", "SIZE", "TYPE", "COUNT", "WIDTH", "HEIGHT", "VIEWPOINT", "POINTS", "DATA")
_KINDS = {"I": "i", "U": "u", "F": "f"}


@dataclass
class _Header:
    names: list[str]
    kinds: list[str]  # numpy kind with size, e.g. "f4"
    counts: list[int]
    points: int
    data: str
    body: int  # byte offset of the data

    def dtype(self) -> np.dtype:
        return np.dtype([(f"{n}_{i}", "<" + k, (c,)) for i, (n, k, c) in enumerate(self._cols())])

    def _cols(self) -> list[tuple[str, str, int]]:
        return list(zip(self.names, self.kinds, self.counts, strict=True))


def _split_header(path: Path, raw: bytes) -> tuple[dict[str, list[str]], int]:
    values: dict[str, list[str]] = {}
    pos = 0
    while "DATA" not in values:
        nl = raw.find(b"\n", pos)
        if nl < 0:
            raise InputError(str(path), "the header ends before its DATA line")
        line = raw[pos:nl].decode("ascii", errors="replace").strip()
        pos = nl + 1
        if not line or line.startswith("#"):
            continue
        key, *rest = line.split()
        if key not in ("VERSION", *_KEYS):
            raise InputError(str(path), f"unknown header line {line!r}")
        values[key] = rest
    return values, pos


def _parse_header(path: Path, raw: bytes) -> _Header:
    v, body = _split_header(path, raw)
    missing = [k for k in ("FIELDS", "SIZE", "TYPE", "DATA") if k not in v]
    if missing:
        raise InputError(str(path), f"header lacks {', '.join(missing)}")
    names = v["FIELDS"]
    counts = v.get("COUNT", ["1"] * len(names))
    if not len(names) == len(v["SIZE"]) == len(v["TYPE"]) == len(counts):
        raise InputError(str(path), "FIELDS, SIZE, TYPE and COUNT differ in length")
    try:
        kinds = [_KINDS[t] + s for t, s in zip(v["TYPE"], v["SIZE"], strict=True)]
        for k in kinds:
            np.dtype(k)
        cnt = [int(c) for c in counts]
        width = int(v.get("WIDTH", ["0"])[0])
        height = int(v.get("HEIGHT", ["1"])[0])
        n = int(v["POINTS"][0]) if "POINTS" in v else width * height
    except (KeyError, TypeError, ValueError, IndexError):
        raise InputError(str(path), "bad SIZE/TYPE/COUNT/WIDTH/HEIGHT/POINTS values") from None
    if not {"x", "y", "z"} <= set(names):
        raise InputError(str(path), f"fields {names} lack x, y or z")
    if n < 0 or min(cnt, default=1) < 1 or (width * height != n and "WIDTH" in v):
        raise InputError(str(path), f"POINTS {n} does not match WIDTH x HEIGHT {width}x{height}")
    data = (v["DATA"] or [""])[0].lower()
    if data not in ("ascii", "binary", "binary_compressed"):
        raise InputError(str(path), f"unknown DATA {data!r}")
    return _Header(names, kinds, cnt, n, data, body)


def _records(path: Path, raw: bytes, h: _Header) -> NDArray[np.void]:
    dt = h.dtype()
    if h.data == "binary":
        need = h.body + h.points * dt.itemsize
        if len(raw) < need:
            raise InputError(str(path), f"truncated: {len(raw)} bytes, the points need {need}")
        return np.frombuffer(raw, dtype=dt, count=h.points, offset=h.body)
    if h.data == "binary_compressed":
        return _compressed(path, raw, h, dt)
    text = raw[h.body :].split()
    per = sum(h.counts)
    if len(text) < h.points * per:
        raise InputError(str(path), f"truncated: {len(text)} values, {h.points * per} expected")
    try:
        values = np.array(text[: h.points * per], dtype=np.float64).reshape(h.points, per)
    except ValueError:
        raise InputError(str(path), "a value is not a number") from None
    rec = np.empty(h.points, dtype=dt)
    col = 0
    for name, c in zip(dt.names or (), h.counts, strict=True):
        rec[name] = values[:, col : col + c]
        col += c
    return rec


def _compressed(path: Path, raw: bytes, h: _Header, dt: np.dtype) -> NDArray[np.void]:
    if len(raw) < h.body + 8:
        raise InputError(str(path), "truncated: no compressed-size words")
    csize, usize = (int(s) for s in np.frombuffer(raw, "<u4", count=2, offset=h.body))
    data = raw[h.body + 8 : h.body + 8 + csize]
    if len(data) < csize or usize != h.points * dt.itemsize:
        raise InputError(str(path), f"compressed sizes {csize}/{usize} do not fit the file")
    try:
        flat = lzf_decompress(data, usize)
    except ValueError as e:
        raise InputError(str(path), f"corrupt LZF data: {e}") from None
    rec = np.empty(h.points, dtype=dt)
    off = 0
    for name in dt.names or ():
        sub = dt.fields[name][0] if dt.fields else None
        assert sub is not None
        size = h.points * sub.itemsize
        col = np.frombuffer(flat, dtype=sub.base, count=h.points * sub.shape[0], offset=off)
        rec[name] = col.reshape(h.points, sub.shape[0])
        off += size
    return rec


def read_pcd(path: str | Path) -> PointData:
    """The points of a PCD file: x y z as points, every other non-padding field in fields."""
    p = Path(path)
    raw = read_bytes(p)
    h = _parse_header(p, raw)
    rec = _records(p, raw, h)
    table: dict[str, NDArray[np.generic]] = {}
    for (name, kind, c), col in zip(h._cols(), rec.dtype.names or (), strict=True):
        if name == "_" or name in table:
            continue
        a = rec[col].astype(kind)
        table[name] = a[:, 0] if c == 1 else a
    xyz = [table.pop(a) for a in ("x", "y", "z")]
    dtype = np.float64 if any(a.dtype == np.float64 for a in xyz) else np.float32
    return PointData(np.column_stack(xyz).astype(dtype), table)


def write_pcd(
    path: str | Path,
    points: NDArray[np.floating],
    fields: dict[str, NDArray[np.generic]] | None = None,
    data: Literal["binary", "ascii"] = "binary",
) -> None:
    """Write x y z float32 and ``fields`` ((N,) or (N, count) numeric) as a v0.7 PCD."""
    pts, extra = checked_fields(points, fields)
    cols: list[tuple[str, NDArray[np.generic]]] = [
        (a, pts[:, j : j + 1]) for j, a in enumerate("xyz")
    ]
    for name, v in extra.items():
        if v.dtype.kind not in "iuf" or v.dtype.itemsize not in (1, 2, 4, 8):
            raise ValueError(f"PCD field {name!r}: needs a numeric array, got {v.dtype}")
        cols.append((name, v.reshape(len(pts), 1 if v.ndim == 1 else v.shape[1])))
    n = len(pts)
    header = (
        "# .PCD v0.7 - Point Cloud Data file format\nVERSION 0.7\n"
        f"FIELDS {' '.join(c for c, _ in cols)}\n"
        f"SIZE {' '.join(str(v.dtype.itemsize) for _, v in cols)}\n"
        f"TYPE {' '.join(v.dtype.kind.upper() for _, v in cols)}\n"
        f"COUNT {' '.join(str(v.shape[1]) for _, v in cols)}\n"
        f"WIDTH {n}\nHEIGHT 1\nVIEWPOINT 0 0 0 1 0 0 0\nPOINTS {n}\nDATA {data}\n"
    ).encode("ascii")
    if data == "ascii":
        table = np.column_stack([v.astype(np.float64) for _, v in cols]) if n else None
        rows = [] if table is None else [" ".join(map(_fmt, row)) for row in table]
        Path(path).write_bytes(header + "".join(r + "\n" for r in rows).encode("ascii"))
        return
    rec = np.empty(
        n, dtype=[(f"c{i}", "<" + v.dtype.str[1:], (v.shape[1],)) for i, (_, v) in enumerate(cols)]
    )
    for i, (_, v) in enumerate(cols):
        rec[f"c{i}"] = v
    Path(path).write_bytes(header + rec.tobytes())


def _fmt(v: float) -> str:
    return repr(float(v)) if not float(v).is_integer() else str(int(v))
