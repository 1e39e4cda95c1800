"""``sensor_msgs/PointCloud2`` payloads decoded into point, intensity, ring and time arrays.

Any field layout is read through one zero-copy structured view (built once per layout); the
per-point time channel is turned into offsets in seconds from the header stamp whatever the
driver's convention, see :func:`point_time_offsets`.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass
from functools import lru_cache
from typing import Any

import numpy as np
from numpy.typing import NDArray

# sensor_msgs/PointField datatype -> numpy kind + size
_PF_TYPES = {1: "i1", 2: "u1", 3: "i2", 4: "u2", 5: "i4", 6: "u4", 7: "f4", 8: "f8"}
INTENSITY_NAMES = ("intensity", "intensities", "i")
RING_NAMES = ("ring", "channel", "line")
TIME_NAMES = ("time", "t", "timestamp", "offset_time")
# Plausible spread of per-point times around the header stamp: a sweep lasts < 1 s.
_TIME_WINDOW_S = 1.0
_TIME_WINDOW_NS = 1_000_000_000


@dataclass(frozen=True, slots=True)
class PointField:
    name: str
    offset: int
    datatype: int
    count: int = 1


@dataclass(frozen=True, slots=True)
class CloudLayout:
    """What :func:`decode_pointcloud2` needs to know besides the bytes."""

    fields: tuple[PointField, ...]
    height: int
    width: int
    point_step: int
    row_step: int
    is_bigendian: bool = False


@dataclass(slots=True)
class DecodedCloud:
    points: NDArray[np.float32]  # (N, 3), NaN/inf points dropped
    intensity: NDArray[np.float32] | None
    ring: NDArray[np.uint16] | None
    times: NDArray[np.float64] | None  # offsets (s) from the stamp
    dropped: int = 0  # points left out for a non-finite coordinate


@dataclass(frozen=True, slots=True)
class _Plan:
    """How to read one field layout: a structured dtype over the used fields and their roles."""

    dtype: np.dtype
    xyz: tuple[str, str, str]
    intensity: str | None
    ring: str | None
    time: str | None


def _pick(fields: dict[str, PointField], names: Sequence[str]) -> PointField | None:
    for n in names:
        f = fields.get(n)
        if f is not None and f.datatype in _PF_TYPES:
            return f
    return None


@lru_cache(maxsize=64)  # layouts are per-driver constants: build each dtype once
def _plan(fields: tuple[PointField, ...], point_step: int, is_bigendian: bool) -> _Plan:
    by_name: dict[str, PointField] = {}
    for f in fields:
        by_name.setdefault(f.name, f)  # first wins if a driver repeats a name
    xyz = [_pick(by_name, (c,)) for c in "xyz"]
    if any(f is None for f in xyz):
        raise ValueError("cloud has no numeric x/y/z fields (has: " + ",".join(by_name) + ")")
    roles = {
        "intensity": _pick(by_name, INTENSITY_NAMES),
        "ring": _pick(by_name, RING_NAMES),
        "time": _pick(by_name, TIME_NAMES),
    }
    used = [f for f in xyz if f is not None] + [f for f in roles.values() if f is not None]
    order = ">" if is_bigendian else "<"
    formats = [order + _PF_TYPES[f.datatype] for f in used]
    itemsize = max(f.offset + np.dtype(fmt).itemsize for f, fmt in zip(used, formats, strict=True))
    if itemsize > point_step:
        raise ValueError(f"a field ends at byte {itemsize}, beyond point_step {point_step}")
    dt = np.dtype(
        {
            "names": [f.name for f in used],
            "formats": formats,
            "offsets": [f.offset for f in used],
            "itemsize": itemsize,
        }
    )
    names = tuple(f.name for f in xyz if f is not None)
    return _Plan(
        dtype=dt,
        xyz=(names[0], names[1], names[2]),
        intensity=roles["intensity"].name if roles["intensity"] else None,
        ring=roles["ring"].name if roles["ring"] else None,
        time=roles["time"].name if roles["time"] else None,
    )


def _cloud_view(data: Any, lay: CloudLayout, dt: np.dtype) -> np.ndarray:
    """Zero-copy ``(height, width)`` structured view honouring point_step and row_step."""
    buf = data if isinstance(data, np.ndarray) else np.frombuffer(data, dtype=np.uint8)
    rows, cols = (lay.height, lay.width) if lay.height * lay.width else (0, 0)
    if rows > 1 and lay.row_step < cols * lay.point_step:
        raise ValueError(f"row_step {lay.row_step} < width*point_step {cols * lay.point_step}")
    need = (rows - 1) * lay.row_step + (cols - 1) * lay.point_step + dt.itemsize if rows else 0
    if need > buf.size:
        raise ValueError(f"data holds {buf.size} bytes, the layout needs {need}")
    return np.ndarray(
        shape=(rows, cols),
        dtype=dt,
        buffer=buf,
        offset=0,
        strides=(max(lay.row_step, 1), max(lay.point_step, 1)),
    )


def point_time_offsets(raw: np.ndarray, stamp_ns_: int) -> NDArray[np.float64] | None:
    """Per-point times as offsets (s) from the stamp, whatever the driver's convention.

    Drivers disagree: Velodyne ``time`` is float seconds relative to the stamp, Ouster ``t`` and
    Livox ``offset_time`` are integer nanoseconds relative, Hesai/RoboSense ``timestamp`` is
    absolute float seconds, livox_ros_driver2 ``timestamp`` absolute float nanoseconds. A reading
    is plausible when it puts every point within 1 s of the stamp (a sweep is shorter); floats
    are tried as seconds, then as nanoseconds, integers as nanoseconds; relative vs. absolute is
    settled by which is closer to the stamp (which also copes with clocks starting near 0).
    ``None`` if nothing is plausible, e.g. times on another clock: they cannot be used for motion
    compensation then, and guessing would be worse.
    """
    if raw.size == 0:
        return np.zeros(0, dtype=np.float64)
    if raw.dtype.kind in "iu":
        v = raw.astype(np.int64)
        lo, hi = int(v.min()), int(v.max())
        rel = max(abs(lo), abs(hi))
        absolute = max(abs(lo - stamp_ns_), abs(hi - stamp_ns_))
        if min(rel, absolute) > _TIME_WINDOW_NS:
            return None
        # integer nanoseconds: subtract exactly in int64, scale last
        return v * 1e-9 if rel <= absolute else (v - stamp_ns_) * 1e-9
    f = raw.astype(np.float64)
    lo_f, hi_f = float(f.min()), float(f.max())
    if not (math.isfinite(lo_f) and math.isfinite(hi_f)):
        return None
    stamp_s = stamp_ns_ * 1e-9
    # Units first (seconds before nanoseconds), then, within a unit, the reference (relative or
    # absolute) that puts the points closer to the stamp.
    for scale in (1.0, 1e-9):
        rel = max(abs(lo_f * scale), abs(hi_f * scale))
        absolute = max(abs(lo_f * scale - stamp_s), abs(hi_f * scale - stamp_s))
        if min(rel, absolute) > _TIME_WINDOW_S:
            continue
        if rel <= absolute:
            return f * scale
        if scale == 1.0:
            return f - stamp_s
        return (f - float(stamp_ns_)) * 1e-9  # subtract before scaling: keeps precision
    return None


def decode_pointcloud2(data: Any, lay: CloudLayout, stamp_ns_: int = 0) -> DecodedCloud:
    """Points (and intensity, ring, per-point time when present) of any PointCloud2 layout.

    Points with a non-finite coordinate are dropped (organized clouds mark missing returns with
    NaN); the other channels are filtered with the same mask.
    """
    plan = _plan(lay.fields, lay.point_step, lay.is_bigendian)
    view = _cloud_view(data, lay, plan.dtype)
    n = view.size
    pts = np.empty((n, 3), dtype=np.float32)
    for j, name in enumerate(plan.xyz):
        pts[:, j] = view[name].reshape(n)
    keep = np.isfinite(pts).all(axis=1)
    all_kept = bool(keep.all())
    if not all_kept:
        pts = pts[keep]

    def channel(name: str | None) -> np.ndarray | None:
        if name is None:
            return None
        a = view[name].reshape(n)
        return a if all_kept else a[keep]

    inten = channel(plan.intensity)
    ring = channel(plan.ring)
    raw_t = channel(plan.time)
    return DecodedCloud(
        points=pts,
        intensity=None if inten is None else inten.astype(np.float32),
        ring=None if ring is None else ring.astype(np.uint16),
        times=None if raw_t is None else point_time_offsets(raw_t, stamp_ns_),
        dropped=n - len(pts),
    )
