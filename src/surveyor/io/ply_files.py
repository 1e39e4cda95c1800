"""PLY point files: read (ascii, binary_little_endian, binary_big_endian) and write.

The ``vertex`` element is read with all its scalar properties; ``x y z`` are required. Other
elements (faces, ...) are skipped: in ascii always, in binary when they come after the vertices
or have no list properties (a list-valued element before the vertices has no fixed size, and
such a file is refused). Written: x y z float32 and any extra per-point fields.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path
from typing import Literal

import numpy as np
from numpy.typing import NDArray

from surveyor.core.errors import InputError
from surveyor.io.point_files import PointData, checked_fields, read_bytes

_TYPES = {
    "char": "i1", "int8": "i1", "uchar": "u1", "uint8": "u1",
    "short": "i2", "int16": "i2", "ushort": "u2", "uint16": "u2",
    "int": "i4", "int32": "i4", "uint": "u4", "uint32": "u4",
    "float": "f4", "float32": "f4", "double": "f8", "float64": "f8",
}  # fmt: skip
_NAMES = {"i1": "char", "u1": "uchar", "i2": "short", "u2": "ushort", "i4": "int"}
_NAMES |= {"u4": "uint", "f4": "float", "f8": "double"}
_FORMATS = {"ascii": "", "binary_little_endian": "<", "binary_big_endian": ">"}


@dataclass
class _Element:
    name: str
    count: int
    props: list[tuple[str, str]]  # (name, numpy kind); kind "list" for list properties


def _parse_header(path: Path, raw: bytes) -> tuple[str, list[_Element], int]:
    end = raw.find(b"end_header")
    if not raw.startswith(b"ply") or end < 0:
        raise InputError(str(path), "not a PLY file (no 'ply' magic or no end_header)")
    stop = raw.find(b"\n", end)
    body = len(raw) if stop < 0 else stop + 1
    lines = raw[:end].decode("ascii", errors="replace").splitlines()[1:]
    fmt, elements = "", []
    for lineno, line in enumerate(lines, start=2):
        words = line.split()
        if not words or words[0] in ("comment", "obj_info"):
            continue
        try:
            if words[0] == "format":
                fmt = words[1]
                if fmt not in _FORMATS:
                    raise InputError(str(path), f"unknown format {fmt!r}", f"header line {lineno}")
            elif words[0] == "element":
                elements.append(_Element(words[1], int(words[2]), []))
                if elements[-1].count < 0:
                    raise ValueError("negative count")
            elif words[0] == "property" and words[1] == "list":
                elements[-1].props.append((words[4], "list"))
            elif words[0] == "property":
                elements[-1].props.append((words[2], _TYPES[words[1]]))
            else:
                raise InputError(str(path), f"unknown header line {line!r}", f"line {lineno}")
        except (IndexError, ValueError, KeyError):
            raise InputError(str(path), f"bad header line {line!r}", f"line {lineno}") from None
    if not fmt:
        raise InputError(str(path), "no format line in the header")
    return fmt, elements, body


def _vertex(path: Path, elements: list[_Element]) -> tuple[int, _Element]:
    for i, e in enumerate(elements):
        if e.name == "vertex":
            names = [n for n, _ in e.props]
            if not {"x", "y", "z"} <= set(names):
                raise InputError(str(path), f"vertex properties {names} lack x, y or z")
            if any(k == "list" for _, k in e.props):
                raise InputError(str(path), "list-valued vertex properties are not supported")
            return i, e
    raise InputError(str(path), "no vertex element")


def _to_data(table: dict[str, NDArray[np.generic]]) -> PointData:
    xyz = [table.pop(a) for a in ("x", "y", "z")]
    dtype = np.float64 if any(a.dtype == np.float64 for a in xyz) else np.float32
    return PointData(np.column_stack(xyz).astype(dtype), table)


def _read_ascii(path: Path, raw: bytes, body: int, elements: list[_Element]) -> PointData:
    vi, vertex = _vertex(path, elements)
    lines = raw[body:].split(b"\n")
    skip = sum(e.count for e in elements[:vi])
    rows = lines[skip : skip + vertex.count]
    np_props = len(vertex.props)
    try:
        values = np.array(b" ".join(rows).split(), dtype=np.float64)
    except ValueError:
        raise InputError(str(path), "a vertex value is not a number") from None
    if len(rows) < vertex.count or values.size != vertex.count * np_props:
        raise InputError(str(path), f"truncated or ragged: {vertex.count} vertices expected")
    values = values.reshape(vertex.count, np_props)
    return _to_data({n: values[:, j].astype(k) for j, (n, k) in enumerate(vertex.props)})


def _read_binary(path: Path, raw: bytes, body: int, fmt: str, elements: list[_Element]):
    vi, vertex = _vertex(path, elements)
    order = _FORMATS[fmt]
    offset = body
    for e in elements[:vi]:
        if any(k == "list" for _, k in e.props):
            raise InputError(str(path), f"list-valued element {e.name!r} before the vertices")
        offset += e.count * int(sum(np.dtype(k).itemsize for _, k in e.props))
    dtype = np.dtype([(n, order + k) for n, k in vertex.props])
    need = offset + vertex.count * dtype.itemsize
    if len(raw) < need:
        raise InputError(str(path), f"truncated: {len(raw)} bytes, the vertices need {need}")
    rec = np.frombuffer(raw, dtype=dtype, count=vertex.count, offset=offset)
    return _to_data({n: rec[n].astype(k) for n, k in vertex.props})


def read_ply(path: str | Path) -> PointData:
    """The vertices of a PLY file: x y z as points, every other scalar property in fields."""
    p = Path(path)
    raw = read_bytes(p)
    fmt, elements, body = _parse_header(p, raw)
    if fmt == "ascii":
        return _read_ascii(p, raw, body, elements)
    return _read_binary(p, raw, body, fmt, elements)


def write_ply(
    path: str | Path,
    points: NDArray[np.floating],
    fields: dict[str, NDArray[np.generic]] | None = None,
    fmt: Literal["binary_little_endian", "binary_big_endian", "ascii"] = "binary_little_endian",
) -> None:
    """Write x y z float32 and ``fields`` (1-D per-point arrays) as a PLY vertex element."""
    pts, extra = checked_fields(points, fields)
    cols: list[tuple[str, NDArray[np.generic]]] = [(a, pts[:, j]) for j, a in enumerate("xyz")]
    for name, v in extra.items():
        if v.ndim != 1 or v.dtype.str[1:] not in _NAMES:
            raise ValueError(f"PLY field {name!r}: needs a 1-D numeric array, got {v.dtype}")
        cols.append((name, v))
    head = [f"ply\nformat {fmt} 1.0\nelement vertex {len(pts)}\n"]
    head += [f"property {_NAMES[v.dtype.str[1:]]} {n}\n" for n, v in cols]
    head.append("end_header\n")
    header = "".join(head).encode("ascii")
    if fmt == "ascii":
        table = np.column_stack([v.astype(np.float64) for _, v in cols]) if len(pts) else None
        lines = [] if table is None else [" ".join(_fmt(v) for v in row) for row in table]
        Path(path).write_bytes(header + "".join(s + "\n" for s in lines).encode("ascii"))
        return
    order = _FORMATS[fmt]
    rec = np.empty(len(pts), dtype=[(n, order + v.dtype.str[1:]) for n, v in cols])
    for n, v in cols:
        rec[n] = v
    Path(path).write_bytes(header + rec.tobytes())


def _fmt(v: float) -> str:
    """Shortest text that reads back to the same float32/float64/int value."""
    return repr(float(v)) if not float(v).is_integer() else str(int(v))
